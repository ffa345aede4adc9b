"""The side panels: field, model, distribution, optimiser, cameras, camera count."""

from __future__ import annotations

import math

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import Qt, Signal
from PySide6.QtWidgets import (
    QAbstractItemView,
    QCheckBox,
    QComboBox,
    QDoubleSpinBox,
    QFormLayout,
    QGroupBox,
    QHBoxLayout,
    QHeaderView,
    QLabel,
    QPlainTextEdit,
    QProgressBar,
    QPushButton,
    QSpinBox,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

from camplan.core.cli.reports import coverage_lines
from camplan.core.errors import CamplanError
from camplan.core.field import PRESETS
from camplan.core.model import MAX_CAMERAS, Model


def spin(lo, hi, value, step=10.0, decimals=0, suffix=" mm", tip=None) -> QDoubleSpinBox:
    s = QDoubleSpinBox()
    s.setRange(lo, hi)
    s.setDecimals(decimals)
    s.setSingleStep(step)
    s.setValue(value)
    s.setSuffix(suffix)
    s.setKeyboardTracking(False)
    s.setAccelerated(True)
    if tip:
        s.setToolTip(tip)
    return s


def ispin(lo, hi, value, tip=None) -> QSpinBox:
    s = QSpinBox()
    s.setRange(lo, hi)
    s.setValue(value)
    s.setKeyboardTracking(False)
    if tip:
        s.setToolTip(tip)
    return s


class FieldPanel(QWidget):
    """Preset and every field dimension."""

    DIMENSIONS = [
        ("length", "Length (x)"),
        ("width", "Width (y)"),
        ("margin_touch", "Margin beyond touch lines"),
        ("margin_goal", "Margin behind goal lines"),
        ("goal_width", "Goal width"),
        ("goal_depth", "Goal depth"),
        ("defense_depth", "Defense area depth"),
        ("defense_width", "Defense area width"),
        ("center_circle_radius", "Centre circle radius"),
    ]

    sigError = Signal(str)

    def __init__(self, doc, parent=None):
        super().__init__(parent)
        self.doc = doc
        form = QFormLayout(self)
        self.preset = QComboBox()
        self.preset.addItems(list(PRESETS))
        self.preset.setToolTip("Field preset from the rules; every number below can be edited")
        form.addRow("Preset", self.preset)
        self.spins = {}
        for key, label in self.DIMENSIONS:
            s = spin(0, 50_000, 0, step=50)
            s.editingFinished.connect(self._apply)
            self.spins[key] = s
            form.addRow(label, s)
        self.rounded = QCheckBox("Rounded defense area (2006 rules)")
        self.rounded.toggled.connect(self._apply)
        form.addRow("", self.rounded)
        self.preset.currentTextChanged.connect(self._preset_chosen)
        doc.sigScenarioChanged.connect(self.refresh)
        self.refresh()

    def refresh(self) -> None:
        f = self.doc.scenario.field
        for w in (self.preset, self.rounded, *self.spins.values()):
            w.blockSignals(True)
        if f.name in PRESETS:
            self.preset.setCurrentText(f.name)
        for key, s in self.spins.items():
            s.setValue(getattr(f, key))
        self.rounded.setChecked(f.defense_rounded)
        for w in (self.preset, self.rounded, *self.spins.values()):
            w.blockSignals(False)

    def _preset_chosen(self, name: str) -> None:
        self.doc.set_field(PRESETS[name], preset=name)

    def _apply(self) -> None:
        f = self.doc.scenario.field
        values = {k: s.value() for k, s in self.spins.items()}
        if all(values[k] == getattr(f, k) for k in values) and (
            self.rounded.isChecked() == f.defense_rounded
        ):
            return
        try:
            new = f.replace(**values, defense_rounded=self.rounded.isChecked())
        except CamplanError as e:
            self.sigError.emit(str(e))
            self.refresh()
            return
        self.doc.set_field(new)


class ModelPanel(QWidget):
    """r_R, z_R, r_B, camera height, raster step."""

    sigError = Signal(str)

    def __init__(self, doc, parent=None):
        super().__init__(parent)
        self.doc = doc
        form = QFormLayout(self)
        self.r_R = spin(1, 1000, 90, 5, 1, tip="Robot radius r_R")
        self.z_R = spin(1, 2000, 150, 5, 1, tip="Robot height z_R")
        self.r_B = spin(1, 500, 21.5, 0.5, 1, tip="Ball radius r_B")
        self.height = spin(
            200, 30_000, 4000, 100, 0, tip="Camera height z_C (applied to every camera not fixed)"
        )
        self.step = spin(5, 1000, 50, 5, 0, tip="Raster step of robot positions")
        for label, w in (
            ("Robot radius r_R", self.r_R),
            ("Robot height z_R", self.z_R),
            ("Ball radius r_B", self.r_B),
            ("Camera height z_C", self.height),
            ("Raster step", self.step),
        ):
            form.addRow(label, w)
            w.editingFinished.connect(self._apply)
        self.info = QLabel()
        self.info.setWordWrap(True)
        form.addRow(self.info)
        doc.sigScenarioChanged.connect(self.refresh)
        self.refresh()

    def refresh(self) -> None:
        sc = self.doc.scenario
        m = sc.model
        for w, v in (
            (self.r_R, m.r_R),
            (self.z_R, m.z_R),
            (self.r_B, m.r_B),
            (self.height, m.camera_height),
            (self.step, sc.raster.step),
        ):
            w.blockSignals(True)
            w.setValue(v)
            w.blockSignals(False)
        A, B, _ = m.coefficients(np.array([m.camera_height]))
        u0 = -B[0] / A[0] if A[0] > 0 else math.inf
        self.info.setText(
            f"Raster {sc.raster.nx} x {sc.raster.ny} points.\n"
            f"d = {A[0]:.6f} u_R {B[0]:+.2f} mm: a robot hides the ball only "
            f"beyond {u0:.0f} mm from the camera."
        )

    def _apply(self) -> None:
        sc = self.doc.scenario
        try:
            model = Model(self.r_R.value(), self.z_R.value(), self.r_B.value(), self.height.value())
            if model == sc.model and self.step.value() == sc.raster.step:
                return
            self.doc.set_model(model, grid_step=self.step.value())
        except CamplanError as e:
            self.sigError.emit(str(e))
            self.refresh()


class DistributionPanel(QWidget):
    """Where the robot distribution comes from; log options; what was read."""

    sigUniform = Signal()
    sigLoadLogs = Signal()
    sigLoadGrid = Signal()
    sigBuild = Signal()
    sigCancel = Signal()

    def __init__(self, doc, parent=None):
        super().__init__(parent)
        self.doc = doc
        lay = QVBoxLayout(self)
        self.source = QLabel()
        self.source.setWordWrap(True)
        lay.addWidget(self.source)
        row = QHBoxLayout()
        self.uniform = QPushButton("Uniform")
        self.logs = QPushButton("Load logs…")
        self.grid = QPushButton("Load grid / CSV…")
        for b in (self.uniform, self.logs, self.grid):
            row.addWidget(b)
        lay.addLayout(row)
        box = QGroupBox("From logs")
        form = QFormLayout(box)
        self.files = QLabel("no logs chosen")
        self.files.setWordWrap(True)
        form.addRow("Logs", self.files)
        self.team = QComboBox()
        self.team.addItems(["all", "yellow", "blue"])
        self.team.setToolTip("Robots of which team count: both, a colour, or a team by name")
        form.addRow("Team", self.team)
        self.mirror = QCheckBox("Mirror so that the team always defends -x")
        self.mirror.setChecked(True)
        form.addRow(self.mirror)
        self.running = QCheckBox("Only running game time")
        self.running.setChecked(True)
        form.addRow(self.running)
        self.src = QComboBox()
        self.src.addItems(["auto", "vision", "tracker"])
        form.addRow("Positions from", self.src)
        self.sigma = spin(0, 2000, 0, 25, 0, tip="Gaussian smoothing (0: none)")
        form.addRow("Smoothing sigma", self.sigma)
        self.build = QPushButton("Build distribution")
        self.build.setEnabled(False)
        form.addRow(self.build)
        lay.addWidget(box)
        prow = QHBoxLayout()
        self.progress = QProgressBar()
        self.progress.setRange(0, 1000)
        self.progress.setValue(0)
        self.cancel = QPushButton("Cancel")
        self.cancel.setEnabled(False)
        prow.addWidget(self.progress, 1)
        prow.addWidget(self.cancel)
        lay.addLayout(prow)
        self.summary = QPlainTextEdit()
        self.summary.setReadOnly(True)
        self.summary.setPlaceholderText("What the logs hold appears here.")
        lay.addWidget(self.summary, 1)
        self.uniform.clicked.connect(self.sigUniform)
        self.logs.clicked.connect(self.sigLoadLogs)
        self.grid.clicked.connect(self.sigLoadGrid)
        self.build.clicked.connect(self.sigBuild)
        self.cancel.clicked.connect(self.sigCancel)
        doc.sigScenarioChanged.connect(self.refresh)
        self.refresh()

    def refresh(self) -> None:
        d = self.doc.scenario.distribution
        self.source.setText(
            f"Robot distribution: <b>{d.source}</b> "
            f"({d.p.shape[0]} x {d.p.shape[1]}, sha256 {d.sha256[:10]}…)"
        )

    def set_teams(self, names: list) -> None:
        current = self.team.currentText()
        self.team.clear()
        self.team.addItems(["all", "yellow", "blue", *names])
        if current in ["all", "yellow", "blue", *names]:
            self.team.setCurrentText(current)

    def options(self) -> dict:
        return {
            "team": self.team.currentText(),
            "mirror": self.mirror.isChecked(),
            "running_only": self.running.isChecked(),
            "source": self.src.currentText(),
        }

    def busy(self, on: bool) -> None:
        self.cancel.setEnabled(on)
        for b in (self.uniform, self.logs, self.grid):
            b.setEnabled(not on)
        self.build.setEnabled(not on and self.files.text() != "no logs chosen")


class OptimisePanel(QWidget):
    """Number of cameras, restarts, seed; run, cancel, progress, convergence plot."""

    sigOptimise = Signal()
    sigCancel = Signal()

    def __init__(self, parent=None):
        super().__init__(parent)
        lay = QVBoxLayout(self)
        form = QFormLayout()
        self.n = ispin(1, MAX_CAMERAS, 9, "Number of cameras, fixed ones included")
        self.restarts = ispin(1, 10_000, 16, "Random starts; the best result is kept")
        self.seed = ispin(0, 2**31 - 1, 0, "Seed of the random starts (same seed, same layout)")
        form.addRow("Cameras", self.n)
        form.addRow("Restarts", self.restarts)
        form.addRow("Seed", self.seed)
        lay.addLayout(form)
        row = QHBoxLayout()
        self.run = QPushButton("Optimise")
        self.run.setDefault(True)
        self.cancel = QPushButton("Cancel")
        self.cancel.setEnabled(False)
        row.addWidget(self.run)
        row.addWidget(self.cancel)
        lay.addLayout(row)
        self.progress = QProgressBar()
        self.progress.setRange(0, 1000)
        self.progress.setValue(0)
        lay.addWidget(self.progress)
        self.best = QLabel("Best E''': –")
        self.best.setTextInteractionFlags(Qt.TextInteractionFlag.TextSelectableByMouse)
        lay.addWidget(self.best)
        self.plot = pg.PlotWidget(background=None)
        self.plot.setLabel("bottom", "iteration (all restarts)")
        self.plot.setLabel("left", "E'''", units="mm")
        self.plot.getAxis("left").enableAutoSIPrefix(False)
        self.plot.setMinimumHeight(180)
        self.plot.addLegend(offset=(-10, 10))
        self.curve = self.plot.plot([], [], pen=pg.mkPen((120, 170, 230), width=1), name="current")
        self.best_curve = self.plot.plot(
            [], [], pen=pg.mkPen((235, 90, 40), width=2), name="best so far"
        )
        lay.addWidget(self.plot, 1)
        self.run.clicked.connect(self.sigOptimise)
        self.cancel.clicked.connect(self.sigCancel)
        self.reset_plot()

    def reset_plot(self) -> None:
        self.curve.setData([], [])
        self.best_curve.setData([], [])

    def set_points(self, values: list, best: list) -> None:
        """E''' of every iteration so far (all restarts in a row) and the best so far."""
        x = np.arange(len(values))
        self.curve.setData(x, values)
        self.best_curve.setData(x, best)

    def busy(self, on: bool) -> None:
        self.run.setEnabled(not on)
        self.cancel.setEnabled(on)


class CamerasPanel(QWidget):
    """The cameras as an editable table, bound both ways to the markers."""

    COLS = ["id", "x (mm)", "y (mm)", "z (mm)", "fixed", "lens"]
    sigError = Signal(str)

    def __init__(self, doc, parent=None):
        super().__init__(parent)
        self.doc = doc
        lay = QVBoxLayout(self)
        self.table = QTableWidget(0, len(self.COLS))
        self.table.setHorizontalHeaderLabels(self.COLS)
        self.table.horizontalHeader().setSectionResizeMode(QHeaderView.ResizeMode.Stretch)
        self.table.verticalHeader().setVisible(False)
        self.table.setSelectionBehavior(QAbstractItemView.SelectionBehavior.SelectRows)
        lay.addWidget(self.table)
        row = QHBoxLayout()
        self.add = QPushButton("Add camera")
        self.remove = QPushButton("Remove selected")
        row.addWidget(self.add)
        row.addWidget(self.remove)
        row.addStretch(1)
        lay.addLayout(row)
        self._updating = False
        self.table.itemChanged.connect(self._edited)
        self.add.clicked.connect(self._add)
        self.remove.clicked.connect(self._remove)
        doc.sigCamerasChanged.connect(self.refresh)
        self.refresh()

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
                self.table.setItem(i, k + 1, QTableWidgetItem(f"{c[k]:.1f}"))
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
            self.table.setItem(i, 5, lens_item)
        self._updating = False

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


class SweepPanel(QWidget):
    """E''' against the number of cameras, the fit a exp(-b N), and applying a chosen N."""

    sigRun = Signal()
    sigCancel = Signal()
    sigApply = Signal(int)

    def __init__(self, parent=None):
        super().__init__(parent)
        lay = QHBoxLayout(self)
        left = QVBoxLayout()
        form = QFormLayout()
        self.n_from = ispin(1, MAX_CAMERAS, 2)
        self.n_to = ispin(1, MAX_CAMERAS, 9)
        self.restarts = ispin(1, 10_000, 16)
        form.addRow("From N", self.n_from)
        form.addRow("To N", self.n_to)
        form.addRow("Restarts", self.restarts)
        left.addLayout(form)
        row = QHBoxLayout()
        self.run = QPushButton("Run sweep")
        self.cancel = QPushButton("Cancel")
        self.cancel.setEnabled(False)
        row.addWidget(self.run)
        row.addWidget(self.cancel)
        left.addLayout(row)
        self.progress = QProgressBar()
        self.progress.setRange(0, 1000)
        self.progress.setValue(0)
        left.addWidget(self.progress)
        self.fit = QLabel("fit: –")
        self.fit.setTextInteractionFlags(Qt.TextInteractionFlag.TextSelectableByMouse)
        left.addWidget(self.fit)
        arow = QHBoxLayout()
        self.apply_n = ispin(1, MAX_CAMERAS, 9)
        self.apply = QPushButton("Apply this N")
        self.apply.setEnabled(False)
        arow.addWidget(self.apply_n)
        arow.addWidget(self.apply)
        left.addLayout(arow)
        left.addStretch(1)
        lay.addLayout(left)
        self.plot = pg.PlotWidget(background=None)
        self.plot.setLabel("bottom", "number of cameras N")
        self.plot.setLabel("left", "E'''", units="mm")
        self.plot.getAxis("left").enableAutoSIPrefix(False)
        self.points = self.plot.plot([], [], pen=None, symbol="o", symbolBrush=(235, 90, 40))
        self.fit_curve = self.plot.plot([], [], pen=pg.mkPen((120, 170, 230), width=2))
        lay.addWidget(self.plot, 1)
        self.table = None
        self.run.clicked.connect(self.sigRun)
        self.cancel.clicked.connect(self.sigCancel)
        self.apply.clicked.connect(lambda: self.sigApply.emit(self.apply_n.value()))

    def show_table(self, table) -> None:
        self.table = table
        ns = [r.n for r in table.rows]
        vs = [r.value for r in table.rows]
        self.points.setData(ns, vs)
        if ns and math.isfinite(table.a):
            x = np.linspace(min(ns), max(ns), 100)
            self.fit_curve.setData(x, table.a * np.exp(-table.b * x))
            self.fit.setText(f"fit: E''' = {table.a:.3f} exp(-{table.b:.3f} N) mm")
        else:
            self.fit_curve.setData([], [])
            self.fit.setText("fit: needs two or more N with E''' > 0")
        self.apply.setEnabled(bool(ns))
        if ns:
            self.apply_n.setRange(min(ns), max(ns))

    def busy(self, on: bool) -> None:
        self.run.setEnabled(not on)
        self.cancel.setEnabled(on)


class MountPanel(QWidget):
    """Lens and orientation of the cameras, coverage, heights and where cameras may hang."""

    sigApplyOptics = Signal(object)  # an Optic for every camera
    sigApplySelected = Signal(object)  # an Optic for the cameras selected in the table
    sigPlace = Signal(str)  # "truss", "region", "forbidden": place the next one by clicking
    sigError = Signal(str)

    KINDS = [
        ("truss", "Truss line x1,y1,x2,y2[,z]"),
        ("region", "Allowed region xmin,ymin,xmax,ymax"),
        ("forbidden", "Forbidden zone xmin,ymin,xmax,ymax"),
    ]

    def __init__(self, doc, parent=None):
        from PySide6.QtWidgets import QLineEdit, QListWidget

        from camplan.core.camera import catalogue

        super().__init__(parent)
        self.doc = doc
        lay = QVBoxLayout(self)
        lens_box = QGroupBox("Lens and orientation")
        form = QFormLayout(lens_box)
        self.catalogue = catalogue()
        self.lens = QComboBox()
        self.lens.addItem("none: sees the whole field (the paper)")
        self.lens.addItems(list(self.catalogue))
        self.lens.addItem("custom")
        form.addRow("Camera", self.lens)
        self.hfov = spin(1, 178, 80, 1, 1, " deg")
        self.vfov = spin(1, 178, 60, 1, 1, " deg")
        self.res_w = ispin(1, 100_000, 1920)
        self.res_h = ispin(1, 100_000, 1200)
        row = QHBoxLayout()
        row.addWidget(self.hfov)
        row.addWidget(self.vfov)
        form.addRow("FOV h, v", row)
        row = QHBoxLayout()
        row.addWidget(self.res_w)
        row.addWidget(self.res_h)
        form.addRow("Pixels w, h", row)
        self.pitch = spin(-88, 88, 0, 1, 1, " deg")
        self.yaw = spin(-360, 360, 0, 5, 1, " deg")
        self.roll = spin(-88, 88, 0, 1, 1, " deg")
        row = QHBoxLayout()
        for w in (self.pitch, self.yaw, self.roll):
            row.addWidget(w)
        form.addRow("Pitch, yaw, roll", row)
        self.apply_lens = QPushButton("Apply to every camera")
        self.apply_selected = QPushButton("Apply to the selected cameras")
        self.apply_selected.setToolTip("The cameras selected in the Cameras table")
        row = QHBoxLayout()
        row.addWidget(self.apply_lens)
        row.addWidget(self.apply_selected)
        form.addRow(row)
        lay.addWidget(lens_box)

        cov = QGroupBox("Coverage and heights")
        cform = QFormLayout(cov)
        self.k = ispin(1, 8, 1, "Every point of the playing area must be seen by k cameras")
        cform.addRow("Required overlap k", self.k)
        self.heights = QCheckBox("Optimise heights within")
        self.zmin = spin(200, 30_000, 3500, 100)
        self.zmax = spin(200, 30_000, 6000, 100)
        row = QHBoxLayout()
        row.addWidget(self.zmin)
        row.addWidget(self.zmax)
        cform.addRow(self.heights, row)
        self.info = QLabel()
        self.info.setWordWrap(True)
        cform.addRow(self.info)
        lay.addWidget(cov)

        mount = QGroupBox("Where cameras may hang")
        mlay = QVBoxLayout(mount)
        self.list = QListWidget()
        self.list.setMinimumHeight(70)
        mlay.addWidget(self.list)
        row = QHBoxLayout()
        self.kind = QComboBox()
        for key, label in self.KINDS:
            self.kind.addItem(label, key)
        self.values = QLineEdit()
        self.values.setPlaceholderText("numbers in mm, comma-separated")
        self.add = QPushButton("Add")
        row.addWidget(self.kind)
        row.addWidget(self.values, 1)
        row.addWidget(self.add)
        mlay.addLayout(row)
        row = QHBoxLayout()
        self.place = QPushButton("Place with the mouse (2 clicks)")
        self.remove = QPushButton("Remove selected")
        row.addWidget(self.place)
        row.addWidget(self.remove)
        mlay.addLayout(row)
        sform = QFormLayout()
        self.spacing = spin(0, 20_000, 0, 100, tip="Least distance between cameras (0: none)")
        self.snap = spin(0, 5_000, 0, 50, tip="Mounting grid the result snaps to (0: none)")
        sform.addRow("Minimum spacing", self.spacing)
        sform.addRow("Snap to grid", self.snap)
        mlay.addLayout(sform)
        lay.addWidget(mount)
        lay.addStretch(1)

        self.lens.currentIndexChanged.connect(self._lens_chosen)
        self.apply_lens.clicked.connect(self._apply_lens)
        self.apply_selected.clicked.connect(lambda: self._apply_lens(selected=True))
        self.add.clicked.connect(self._add_typed)
        self.remove.clicked.connect(self._remove)
        self.place.clicked.connect(lambda: self.sigPlace.emit(self.kind.currentData()))
        self.k.valueChanged.connect(self._apply_constraints)
        self.heights.toggled.connect(self._apply_constraints)
        for w in (self.zmin, self.zmax, self.spacing, self.snap):
            w.editingFinished.connect(self._apply_constraints)
        doc.sigConstraintsChanged.connect(self.refresh)
        doc.sigValueChanged.connect(self.refresh_info)
        self._lens_chosen()
        self.refresh()

    def optic(self):
        from camplan.core.camera import Lens, Orientation
        from camplan.core.views import Optic

        ori = Orientation(self.pitch.value(), self.yaw.value(), self.roll.value())
        i = self.lens.currentIndex()
        if i == 0:
            return Optic(None, ori)
        name = self.lens.currentText()
        if name in self.catalogue:
            return Optic(self.catalogue[name], ori)
        return Optic(
            Lens(self.hfov.value(), self.vfov.value(), (self.res_w.value(), self.res_h.value())),
            ori,
        )

    def show_optic(self, optic) -> None:
        """Show ``optic`` (the lens and orientation of the selected cameras, or of the
        plan's cameras); the plan changes only when Apply is pressed."""
        if optic is None:
            return
        widgets = (self.lens, self.hfov, self.vfov, self.res_w, self.res_h)
        for w in (*widgets, self.pitch, self.yaw, self.roll):
            w.blockSignals(True)
        lens = optic.lens
        if lens is None:
            self.lens.setCurrentIndex(0)
        elif lens.name in self.catalogue and self.catalogue[lens.name] == lens:
            self.lens.setCurrentText(lens.name)
        else:
            self.lens.setCurrentText("custom")
        if lens is not None:
            self.hfov.setValue(lens.hfov_deg)
            self.vfov.setValue(lens.vfov_deg)
            self.res_w.setValue(lens.resolution[0])
            self.res_h.setValue(lens.resolution[1])
        o = optic.orientation
        self.pitch.setValue(o.pitch)
        self.yaw.setValue(o.yaw)
        self.roll.setValue(o.roll)
        for w in (*widgets, self.pitch, self.yaw, self.roll):
            w.blockSignals(False)
        custom = self.lens.currentText() == "custom"
        for w in (self.hfov, self.vfov, self.res_w, self.res_h):
            w.setEnabled(custom)

    def _lens_chosen(self, *_):
        name = self.lens.currentText()
        custom = name == "custom"
        for w in (self.hfov, self.vfov, self.res_w, self.res_h):
            w.setEnabled(custom)
        if name in self.catalogue:
            lens = self.catalogue[name]
            self.hfov.setValue(lens.hfov_deg)
            self.vfov.setValue(lens.vfov_deg)
            self.res_w.setValue(lens.resolution[0])
            self.res_h.setValue(lens.resolution[1])

    def _apply_lens(self, selected: bool = False):
        try:
            optic = self.optic()
        except CamplanError as e:
            self.sigError.emit(str(e))
            return
        (self.sigApplySelected if selected else self.sigApplyOptics).emit(optic)

    def current_constraints(self, **changes):
        from camplan.core.constraints import Constraints

        c = self.doc.constraints
        values = {
            "trusses": list(c.trusses),
            "regions": list(c.regions),
            "forbidden": list(c.forbidden),
            "min_spacing": self.spacing.value(),
            "snap": self.snap.value(),
            "height_range": (self.zmin.value(), self.zmax.value())
            if self.heights.isChecked()
            else None,
        }
        values.update(changes)
        return Constraints(**values)

    def _apply_constraints(self, *_):
        try:
            cons = self.current_constraints()
        except CamplanError as e:
            self.sigError.emit(str(e))
            self.refresh()
            return
        if (
            cons.to_dict() != self.doc.constraints.to_dict()
            or self.k.value() != self.doc.coverage_k
        ):
            self.doc.set_constraints(cons, self.k.value())

    def add_shape(self, kind: str, values) -> None:
        from camplan.core.constraints import Truss, Zone

        c = self.doc.constraints
        try:
            if kind == "truss":
                cons = self.current_constraints(trusses=[*c.trusses, Truss.parse(values)])
            elif kind == "region":
                cons = self.current_constraints(regions=[*c.regions, Zone.parse(values)])
            else:
                cons = self.current_constraints(forbidden=[*c.forbidden, Zone.parse(values)])
        except CamplanError as e:
            self.sigError.emit(str(e))
            return
        self.doc.set_constraints(cons, self.k.value(), text=f"Add {kind}")

    def _add_typed(self):
        text = self.values.text().strip()
        try:
            vals = [float(v) for v in text.split(",")]
        except ValueError:
            self.sigError.emit(f"{text!r}: expected comma-separated numbers in mm")
            return
        self.add_shape(self.kind.currentData(), vals)
        self.values.clear()

    def _remove(self):
        row = self.list.currentRow()
        if row < 0:
            return
        kind, idx = self._rows[row]
        c = self.doc.constraints
        lists = {
            "truss": list(c.trusses),
            "region": list(c.regions),
            "forbidden": list(c.forbidden),
        }
        lists[kind].pop(idx)
        cons = self.current_constraints(
            trusses=lists["truss"], regions=lists["region"], forbidden=lists["forbidden"]
        )
        self.doc.set_constraints(cons, text=f"Remove {kind}")

    def refresh(self):
        c = self.doc.constraints
        for w in (self.k, self.heights, self.zmin, self.zmax, self.spacing, self.snap):
            w.blockSignals(True)
        self.k.setValue(self.doc.coverage_k)
        self.heights.setChecked(c.height_range is not None)
        if c.height_range:
            self.zmin.setValue(c.height_range[0])
            self.zmax.setValue(c.height_range[1])
        self.spacing.setValue(c.min_spacing)
        self.snap.setValue(c.snap)
        for w in (self.k, self.heights, self.zmin, self.zmax, self.spacing, self.snap):
            w.blockSignals(False)
        self.list.clear()
        self._rows = []
        for k, t in enumerate(c.trusses):
            self.list.addItem(
                f"truss {k + 1}: ({t.x1:g}, {t.y1:g}) to ({t.x2:g}, {t.y2:g})"
                + (f" at {t.z:g} mm" if t.z is not None else "")
            )
            self._rows.append(("truss", k))
        for kind, zones in (("region", c.regions), ("forbidden", c.forbidden)):
            for k, z in enumerate(zones):
                p = z.poly
                self.list.addItem(
                    f"{'allowed region' if kind == 'region' else 'forbidden zone'} "
                    f"{k + 1}: x {p[:, 0].min():g}..{p[:, 0].max():g}, "
                    f"y {p[:, 1].min():g}..{p[:, 1].max():g}"
                )
                self._rows.append((kind, k))
        self.refresh_info()

    def refresh_info(self, *_):
        rep = self.doc.report
        if rep is None or not self.doc.has_lenses():
            self.info.setText("Cameras without a lens see the whole field (the paper's model).")
            return
        text = "\n".join(coverage_lines(rep))
        self.info.setText(text)


class ReplayPanel(QWidget):
    """Replay logged games against the current layout (and the venue's own cameras)."""

    sigChoose = Signal()
    sigRun = Signal()
    sigCancel = Signal()

    COLS = ["layout", "ball lost", "intervals", "longest", "E''' (mm)"]

    def __init__(self, parent=None):
        super().__init__(parent)
        lay = QHBoxLayout(self)
        left = QVBoxLayout()
        self.files = QLabel("no logs chosen")
        self.files.setWordWrap(True)
        left.addWidget(self.files)
        self.choose = QPushButton("Choose logs…")
        self.venue = QCheckBox("Also the venue's cameras from the log")
        self.venue.setChecked(True)
        row = QHBoxLayout()
        self.run = QPushButton("Replay")
        self.run.setEnabled(False)
        self.cancel = QPushButton("Cancel")
        self.cancel.setEnabled(False)
        row.addWidget(self.run)
        row.addWidget(self.cancel)
        self.progress = QProgressBar()
        self.progress.setRange(0, 1000)
        self.progress.setValue(0)
        for w in (self.choose, self.venue):
            left.addWidget(w)
        left.addLayout(row)
        left.addWidget(self.progress)
        left.addStretch(1)
        lay.addLayout(left)
        self.table = QTableWidget(0, len(self.COLS))
        self.table.setHorizontalHeaderLabels(self.COLS)
        self.table.horizontalHeader().setSectionResizeMode(QHeaderView.ResizeMode.Stretch)
        self.table.verticalHeader().setVisible(False)
        self.table.setEditTriggers(QAbstractItemView.EditTrigger.NoEditTriggers)
        lay.addWidget(self.table, 2)
        self.choose.clicked.connect(self.sigChoose)
        self.run.clicked.connect(self.sigRun)
        self.cancel.clicked.connect(self.sigCancel)
        self.results = []

    def show_results(self, results: list) -> None:
        """``results``: (ReplayResult, E''') per layout."""
        self.results = results
        self.table.setRowCount(len(results))
        for i, (r, e) in enumerate(results):
            vals = [
                r.name,
                f"{100 * r.lost_share:.2f} % of {r.counted_samples} samples",
                str(r.lost_intervals),
                f"{r.longest_lost_s:.1f} s",
                f"{e:.4f}",
            ]
            for k, v in enumerate(vals):
                self.table.setItem(i, k, QTableWidgetItem(v))

    def busy(self, on: bool) -> None:
        self.cancel.setEnabled(on)
        self.choose.setEnabled(not on)
        self.run.setEnabled(not on and self.files.text() != "no logs chosen")
