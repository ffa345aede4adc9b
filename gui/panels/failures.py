"""The Failures panel: the plan scored with each camera removed in turn, and the check of
placement errors (how exactly the crew must hang each camera)."""

from __future__ import annotations

from PySide6.QtCore import Signal
from PySide6.QtGui import QColor
from PySide6.QtWidgets import (
    QAbstractItemView,
    QGridLayout,
    QGroupBox,
    QHBoxLayout,
    QHeaderView,
    QLabel,
    QPushButton,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

from camplan.core.io.crew import tolerance_words
from camplan.core.vision.views import FAILURE_WEIGHT, REQUIRED_WEIGHT
from camplan.gui.panels._widgets import ispin, result_table, spin


class FailuresPanel(QWidget):
    """What the plan is worth when one camera dies mid-match (pick a row to see the field
    without that camera), and what placement errors do to it.

    Signals
    -------
    sigRun : score the failures of the current plan.
    sigShow(int) : show the map without camera row ``i`` (-1: the intact plan).
    sigTolerance : check the placement errors set in the panel (see :meth:`tolerance_args`).
    """

    sigRun = Signal()
    sigShow = Signal(int)
    sigTolerance = Signal()

    COLS = ["camera failed", "E''' (mm)", "with hole penalty", "robust part", "coverage",
            "raster points short"]  # fmt: skip
    TOL_COLS = ["camera", "tolerance, and what a larger error breaks"]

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
        box = QGroupBox("Placement errors")
        grid = QGridLayout(box)
        self.position = spin(0, 2000, 50, 10, tip="every camera moved by up to this, "
                             "horizontally and in height, in each random draw")  # fmt: skip
        self.angle = spin(0, 45, 1.0, 0.1, 1, " °", "pitch and yaw turned by up to this")
        self.draws = ispin(1, 100_000, 200, "random draws of every camera's errors at once")
        self.loss = spin(0, 1000, 5, 1, 1, " %", "each camera's tolerance keeps the coverage "
                         "requirement and the objective at most this much higher")  # fmt: skip
        for k, (name, w) in enumerate((("Position ±", self.position), ("Aim ±", self.angle),
                                       ("Draws", self.draws),
                                       ("Objective may rise", self.loss))):  # fmt: skip
            grid.addWidget(QLabel(name), k // 2, 2 * (k % 2))
            grid.addWidget(w, k // 2, 2 * (k % 2) + 1)
        self.check = QPushButton("Check placement errors")
        self.check.setToolTip(
            "Random errors of every camera at once (seeded: the plan's seed), and per "
            "camera the largest error that keeps the coverage and the objective"
        )
        grid.addWidget(self.check, 2, 0, 1, 4)
        left.addWidget(box)
        self.tol_note = QLabel("")
        self.tol_note.setWordWrap(True)
        left.addWidget(self.tol_note)
        left.addStretch(1)
        lay.addLayout(left, 2)
        self.table = result_table(self.COLS)
        self.table.setSelectionBehavior(QAbstractItemView.SelectionBehavior.SelectRows)
        self.table.setSelectionMode(QAbstractItemView.SelectionMode.SingleSelection)
        lay.addWidget(self.table, 3)
        self.tol_table = result_table(self.TOL_COLS)
        self.tol_table.setWordWrap(True)
        self.tol_table.horizontalHeader().setSectionResizeMode(
            0, QHeaderView.ResizeMode.ResizeToContents
        )
        lay.addWidget(self.tol_table, 3)
        self.rows: list = []
        self.tolerance = None
        self.run.clicked.connect(self.sigRun)
        self.check.clicked.connect(self.sigTolerance)
        self.table.itemSelectionChanged.connect(self._selected)

    def tolerance_args(self) -> dict:
        """The placement errors set: keywords of :func:`camplan.core.app.usecases.tolerance`."""
        return {
            "position_mm": self.position.value(),
            "angle_deg": self.angle.value(),
            "draws": self.draws.value(),
            "loss": self.loss.value() / 100.0,
        }

    def show_rows(self, intact, rows: list) -> None:
        """``intact``: the plan's own layout; ``rows``: those of
        :func:`camplan.core.app.failures.failures`."""
        self.rows = list(rows)
        self.table.blockSignals(True)
        self.table.clearSelection()
        self.table.setRowCount(len(rows) + 1)
        rep = intact.report
        # holes priced as the failures' are (a failure is allowed holes)
        cells = [["none (intact)", intact.value, rep.objective, rep.objective_at(FAILURE_WEIGHT),
                  rep.share, len(rep.holes)]]  # fmt: skip
        cells += [
            [
                f"camera {r['camera']}",
                r["value"],
                r["with_hole_penalty"],
                r["robust_part"],
                r["coverage_share"],
                r["hole_count"],
            ]
            for r in rows
        ]
        for i, (name, e, obj, part, share, holes) in enumerate(cells):
            texts = [name, f"{e:.3f}", f"{obj:.3f}", f"{part:.3f}", f"{100 * share:.1f} %",
                     str(holes)]  # fmt: skip
            for j, t in enumerate(texts):
                self.table.setItem(i, j, QTableWidgetItem(t))
            if holes:  # short of the coverage required: never shown as if it were fine
                self.table.item(i, 4).setForeground(QColor(200, 30, 30))
        self.table.blockSignals(False)
        worst = max(rows, key=lambda r: r["with_hole_penalty"]) if rows else None
        broken = list(intact.violations)
        self.note.setText(
            ""
            if worst is None
            else (f"The plan itself breaks {len(broken)} mounting constraint(s): "
                  + "; ".join(broken) + ". " if broken else "")
            + f"Worst single failure: camera {worst['camera']} (coverage "
            f"{100 * worst['coverage_share']:.1f} %). Pick a row to see the field without it. "
            "'With hole penalty' is what the header would show for that layout; 'robust "
            f"part' prices its holes at 1/{REQUIRED_WEIGHT / FAILURE_WEIGHT:g} of that, as a "
            "robust solve counts a failure."
        )  # fmt: skip
        self.note.setStyleSheet("color: rgb(200, 30, 30);" if broken else "")

    def show_progress(self, p) -> None:
        """A :class:`camplan.core.app.failures.ToleranceProgress`."""
        what = "random draws" if p.stage == "draws" else "cameras' limits"
        self.tol_note.setText(f"Checking placement errors: {p.done} of {p.total} {what}…")

    def show_tolerance(self, tol) -> None:
        """A :class:`camplan.core.app.failures.Tolerance` (None: cancelled)."""
        self.tolerance = tol
        if tol is None:
            self.tol_note.setText("Placement errors: cancelled.")
            self.tol_table.setRowCount(0)
            return
        o, c = tol.objective, tol.coverage
        self.tol_note.setText(
            f"{tol.draws} draws of every camera within ±{tol.position_mm:g} mm and "
            f"±{tol.angle_deg:g}° at once: objective median {o['median']:.3f} mm, 95th "
            f"percentile {o['p95']:.3f} mm (intact {o['intact']:.3f}); coverage 5th "
            f"percentile {100 * c['p05']:.1f} %; {100 * c['draws_met']:.0f} % of the draws "
            "meet the coverage requirement."
            + ("" if c["draws_met"] >= 1.0 else " Hang and aim within these errors and coverage "
               "may not be met: see each camera's tolerance below.")
        )  # fmt: skip
        # some draws short of the coverage required: a warning, not a plain note
        self.tol_note.setStyleSheet("" if c["draws_met"] >= 1.0 else "color: rgb(200, 30, 30);")
        self.tol_table.setRowCount(len(tol.cameras))
        for i, row in enumerate(tol.cameras):
            self.tol_table.setItem(i, 0, QTableWidgetItem(f"camera {row['camera']}"))
            item = QTableWidgetItem(tolerance_words(row))
            item.setToolTip(item.text())
            self.tol_table.setItem(i, 1, item)
        self.tol_table.resizeRowsToContents()

    def clear(self) -> None:
        """The plan changed: the rows no longer describe it."""
        self.rows = []
        self.table.blockSignals(True)
        self.table.setRowCount(0)
        self.table.blockSignals(False)
        self.note.setText("Not scored for this plan yet.")
        self.tolerance = None
        self.tol_table.setRowCount(0)
        self.tol_note.setText("")
        self.tol_note.setStyleSheet("")

    def select(self, i: int) -> None:
        """Select failure ``i`` (0-based camera row; -1: the intact plan)."""
        self.table.selectRow(i + 1)

    def _selected(self) -> None:
        rows = sorted({ix.row() for ix in self.table.selectedIndexes()})
        self.sigShow.emit(rows[0] - 1 if rows else -1)

    def busy(self, on: bool) -> None:
        self.run.setEnabled(not on)
        self.check.setEnabled(not on)
