"""The Failures panel: the plan scored with each camera removed in turn."""

from __future__ import annotations

from PySide6.QtCore import Signal
from PySide6.QtWidgets import (
    QAbstractItemView,
    QHBoxLayout,
    QLabel,
    QPushButton,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

from camplan.gui.panels._widgets import result_table


class FailuresPanel(QWidget):
    """What the plan is worth when one camera dies mid-match; pick a row to see the field
    without that camera.

    Signals
    -------
    sigRun : score the failures of the current plan.
    sigShow(int) : show the map without camera row ``i`` (-1: the intact plan).
    """

    sigRun = Signal()
    sigShow = Signal(int)

    COLS = ["camera failed", "E''' (mm)", "with hole penalty", "coverage", "raster points short"]

    def __init__(self, parent=None):
        super().__init__(parent)
        lay = QHBoxLayout(self)
        left = QVBoxLayout()
        self.run = QPushButton("Score single failures")
        self.run.setToolTip("Score the plan with each camera removed in turn")
        left.addWidget(self.run)
        self.note = QLabel("Not scored for this plan yet.")
        self.note.setWordWrap(True)
        left.addWidget(self.note)
        left.addStretch(1)
        lay.addLayout(left)
        self.table = result_table(self.COLS)
        self.table.setSelectionBehavior(QAbstractItemView.SelectionBehavior.SelectRows)
        self.table.setSelectionMode(QAbstractItemView.SelectionMode.SingleSelection)
        lay.addWidget(self.table, 3)
        self.rows: list = []
        self.run.clicked.connect(self.sigRun)
        self.table.itemSelectionChanged.connect(self._selected)

    def show_rows(self, intact, rows: list) -> None:
        """``intact``: the plan's own layout; ``rows``: those of
        :func:`camplan.core.failures.failures`."""
        self.rows = list(rows)
        self.table.blockSignals(True)
        self.table.clearSelection()
        self.table.setRowCount(len(rows) + 1)
        rep = intact.report
        cells = [["none (intact)", intact.value, rep.objective, rep.share, len(rep.holes)]]
        cells += [
            [
                f"camera {r['camera']}",
                r["value"],
                r["with_hole_penalty"],
                r["coverage_share"],
                r["hole_count"],
            ]
            for r in rows
        ]
        for i, (name, e, obj, share, holes) in enumerate(cells):
            texts = [name, f"{e:.3f}", f"{obj:.3f}", f"{100 * share:.1f} %", str(holes)]
            for j, t in enumerate(texts):
                self.table.setItem(i, j, QTableWidgetItem(t))
        self.table.blockSignals(False)
        worst = max(rows, key=lambda r: r["with_hole_penalty"]) if rows else None
        self.note.setText(
            ""
            if worst is None
            else f"Worst single failure: camera {worst['camera']} (coverage "
            f"{100 * worst['coverage_share']:.1f} %). Pick a row to see the field without it."
        )

    def clear(self) -> None:
        """The plan changed: the rows no longer describe it."""
        self.rows = []
        self.table.blockSignals(True)
        self.table.setRowCount(0)
        self.table.blockSignals(False)
        self.note.setText("Not scored for this plan yet.")

    def select(self, i: int) -> None:
        """Select failure ``i`` (0-based camera row; -1: the intact plan)."""
        self.table.selectRow(i + 1)

    def _selected(self) -> None:
        rows = sorted({ix.row() for ix in self.table.selectedIndexes()})
        self.sigShow.emit(rows[0] - 1 if rows else -1)
