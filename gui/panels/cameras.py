"""The Cameras panel: the cameras as a table bound both ways to the markers."""

from __future__ import annotations

import math

import numpy as np
from PySide6.QtCore import Qt, Signal
from PySide6.QtWidgets import (
    QAbstractItemView,
    QHBoxLayout,
    QHeaderView,
    QLabel,
    QPushButton,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

from camplan.core.errors import CamplanError
from camplan.core.model.parameters import MAX_CAMERAS
from camplan.gui.panels._widgets import compact_rows, spin


class CamerasPanel(QWidget):
    """The cameras as an editable table, bound both ways to the markers."""

    COLS = ["id", "x (mm)", "y (mm)", "z (mm)", "fixed", "lens", "ssl-vision"]
    sigError = Signal(str)

    def __init__(self, doc, parent=None):
        super().__init__(parent)
        self.doc = doc
        lay = QVBoxLayout(self)
        self.table = QTableWidget(0, len(self.COLS))
        self.table.setHorizontalHeaderLabels(self.COLS)
        self.table.horizontalHeader().setSectionResizeMode(QHeaderView.ResizeMode.Stretch)
        self.table.verticalHeader().setVisible(False)
        compact_rows(self.table)
        self.table.setSelectionBehavior(QAbstractItemView.SelectionBehavior.SelectRows)
        lay.addWidget(self.table)
        row = QHBoxLayout()
        self.add = QPushButton("Add camera")
        self.remove = QPushButton("Remove selected (Del)")
        row.addWidget(self.add)
        row.addWidget(self.remove)
        row.addStretch(1)
        row.addWidget(QLabel("Camera height"))
        self.camera_height = spin(
            200, 30_000, 4000, 100, 0, tip="Height z_C of every camera that is not fixed "
            "(the lens' optical centre above the floor); also in the Model tab"
        )  # fmt: skip
        self.camera_height.editingFinished.connect(self._height_edited)
        row.addWidget(self.camera_height)
        lay.addLayout(row)
        self._updating = False
        self.table.itemChanged.connect(self._edited)
        self.add.clicked.connect(self._add)
        self.remove.clicked.connect(self._remove)
        doc.sigCamerasChanged.connect(self.refresh)
        if hasattr(doc, "sigScoreChanged"):  # ssl-vision's ids come with the score
            doc.sigScoreChanged.connect(self.refresh)
        doc.sigScenarioChanged.connect(self._show_height)
        self.refresh()
        self._show_height()

    def _show_height(self) -> None:
        self.camera_height.blockSignals(True)
        self.camera_height.setValue(self.doc.scenario.model.camera_height)
        self.camera_height.blockSignals(False)

    def _height_edited(self) -> None:
        h = self.camera_height.value()
        if h != self.doc.scenario.model.camera_height:
            self.doc.revise("Camera height", settings={"camera_height": h})

    def selected_rows(self) -> list:
        return sorted({i.row() for i in self.table.selectedIndexes()})

    def select_rows(self, rows) -> None:
        """Select these cameras' rows (a click on a marker)."""
        self.table.clearSelection()
        mode = self.table.selectionMode()
        self.table.setSelectionMode(QAbstractItemView.SelectionMode.MultiSelection)
        for r in rows:
            self.table.selectRow(r)
        self.table.setSelectionMode(mode)

    def refresh(self, cameras=None) -> None:
        doc = self.doc
        cams = doc.cameras if cameras is None else cameras
        self._updating = True
        self.table.setRowCount(len(cams))
        for i, c in enumerate(cams):
            cid = doc.ids[i] if i < len(doc.ids) else i + 1
            fixed = bool(doc.fixed[i]) if i < len(doc.fixed) else False
            item = QTableWidgetItem(str(cid))
            item.setFlags(item.flags() & ~Qt.ItemFlag.ItemIsEditable)
            self.table.setItem(i, 0, item)
            for k in range(3):
                self.table.setItem(i, k + 1, QTableWidgetItem(f"{c[k] + 0.0:.1f}"))
            chk = QTableWidgetItem()
            chk.setFlags(
                (chk.flags() | Qt.ItemFlag.ItemIsUserCheckable) & ~Qt.ItemFlag.ItemIsEditable
            )
            chk.setCheckState(Qt.CheckState.Checked if fixed else Qt.CheckState.Unchecked)
            self.table.setItem(i, 4, chk)
            optic = doc.optics[i] if i < len(doc.optics) else None
            if optic is None or optic.lens is None:
                text = "none (sees all)"
            else:
                ln = optic.lens
                text = ln.name or f"{ln.hfov_deg:.0f} x {ln.vfov_deg:.0f} deg"
                o = optic.orientation
                if (o.pitch, o.yaw, o.roll) != (0, 0, 0):
                    text += f", p/y/r {o.pitch:g}/{o.yaw:g}/{o.roll:g}"
            lens_item = QTableWidgetItem(text)
            lens_item.setFlags(lens_item.flags() & ~Qt.ItemFlag.ItemIsEditable)
            if optic is not None and optic.lens is not None:
                ln = optic.lens
                source = ln.distortion_source or (
                    "none known to camplan: the pinhole" if not ln.distortion else "typed in"
                )
                lens_item.setToolTip(
                    f"{ln.hfov_deg:.1f} x {ln.vfov_deg:.1f} deg, {ln.resolution[0]} x "
                    f"{ln.resolution[1]} px; distortion k {ln.distortion:g} ({source})"
                )
            self.table.setItem(i, 5, lens_item)
            words, why = self._ssl_words(i, len(cams))
            sv_item = QTableWidgetItem(words)
            sv_item.setToolTip(why)
            sv_item.setFlags(sv_item.flags() & ~Qt.ItemFlag.ItemIsEditable)
            self.table.setItem(i, 6, sv_item)
        self._updating = False

    def _ssl_words(self, i: int, n: int) -> tuple[str, str]:
        """Camera i's ssl-vision id and verdict ("0: ok") and why, once scored; "-" for
        a count ssl-vision cannot tile, "" while it is being scored."""
        sv = self.doc.ssl_vision() if hasattr(self.doc, "ssl_vision") else None
        if sv is None or len(sv.ids) != n or i >= n:
            return "", ""
        sid, f = sv.ids[i], sv.feasibility[i]
        if sid is None:
            return "-", sv.note
        if f is None:
            return f"{sid}", "no lens: nothing to calibrate"
        return f"{sid}: {f.verdict}", f.why

    def _edited(self, item: QTableWidgetItem) -> None:
        if self._updating:
            return
        i, col = item.row(), item.column()
        doc = self.doc
        if col == 4:
            doc.set_fixed(i, item.checkState() == Qt.CheckState.Checked)
            return
        try:
            v = float(item.text().replace(",", "."))
            if not math.isfinite(v):
                raise ValueError
        except ValueError:
            self.sigError.emit(f"camera {doc.ids[i]}: {item.text()!r} is not a number")
            self.refresh()
            return
        c = doc.cameras[i].copy()
        c[col - 1] = v
        try:
            doc.scenario.cameras_array(c[None])
        except CamplanError as e:
            self.sigError.emit(str(e))
            self.refresh()
            return
        doc.move_camera(i, c[0], c[1], c[2], text="Edit camera")

    def _add(self) -> None:
        doc = self.doc
        if len(doc.cameras) >= MAX_CAMERAS:
            return
        new = np.array([[0.0, 0.0, doc.scenario.model.camera_height]])
        cams = np.vstack([doc.cameras, new]) if len(doc.cameras) else new
        ids = [*doc.ids, max(doc.ids, default=0) + 1]
        doc.apply(cams, np.append(doc.fixed, False), ids, text="Add camera")

    def _remove(self) -> None:
        doc = self.doc
        rows = sorted({i.row() for i in self.table.selectedIndexes()})
        if not rows or len(rows) >= len(doc.cameras):
            return
        keep = [i for i in range(len(doc.cameras)) if i not in rows]
        doc.apply(
            doc.cameras[keep], doc.fixed[keep], [doc.ids[i] for i in keep], text="Remove camera"
        )
