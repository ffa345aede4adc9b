"""The Replay panel: logs to replay, venue cameras, results."""

from __future__ import annotations

from PySide6.QtCore import Signal
from PySide6.QtGui import QColor
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QHBoxLayout,
    QLabel,
    QProgressBar,
    QPushButton,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

from camplan.gui.panels._widgets import result_table


class ReplayPanel(QWidget):
    """Replay logged games against the current layout (and the venue's own cameras)."""

    sigChoose = Signal()
    sigRun = Signal()
    sigCancel = Signal()
    sigOptimise = Signal()

    COLS = ["layout", "ball lost", "intervals", "longest", "dropouts / min", "ball in a robot",
            "E''' (mm)", "sightings per camera", "coverage"]  # fmt: skip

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
        self.venue.setToolTip("each with its view as the log's calibration gives it")
        # cameras left at ssl-vision's default calibration were never calibrated: left out
        # unless asked for (replay --venue --uncalibrated)
        self.uncalibrated = QCheckBox("…and the uncalibrated ones (ssl-vision's default)")
        self.uncalibrated.setChecked(False)
        self.venue.toggled.connect(self.uncalibrated.setEnabled)
        row = QHBoxLayout()
        self.run = QPushButton("Replay")
        self.run.setEnabled(False)
        self.cancel = QPushButton("Cancel")
        self.cancel.setEnabled(False)
        row.addWidget(self.run)
        row.addWidget(self.cancel)
        # Optimise on the logs: the Optimise panel's cameras, seed and restarts, the
        # restarts ranked by these logs' replay and the best polished (optimize --replay-log)
        orow = QHBoxLayout()
        self.optimize = QPushButton("Optimise on these logs")
        self.optimize.setEnabled(False)
        self.optimize.setToolTip(
            "Optimise E''' with the Optimise panel's settings, rank the restart layouts by "
            "their replayed lost share on these logs, and polish the best"
        )
        self.method = QComboBox()
        self.method.addItem("compass search", "compass")
        self.method.addItem("smoothed descent", "descent")
        self.method.setToolTip(
            "How the best ranked layout is polished: a compass search on the exact lost "
            "share, or the smoothed lost share's gradient descent"
        )
        orow.addWidget(self.optimize)
        orow.addWidget(self.method)
        self.mirror = QCheckBox("Search with the samples mirrored")
        self.mirror.setChecked(True)
        self.mirror.setToolTip(
            "The polish searches on the logs' samples dealt in turn to the field's four "
            "mirror images, so that a few logs stand better for games to come (a lower "
            "lost share on simulated matches it was not fitted on); the shares it reports "
            "at the end are of the logs as they are"
        )
        self.progress = QProgressBar()
        self.progress.setRange(0, 1000)
        self.progress.setValue(0)
        for w in (self.choose, self.venue, self.uncalibrated):
            left.addWidget(w)
        left.addLayout(row)
        left.addLayout(orow)
        left.addWidget(self.mirror)
        left.addWidget(self.progress)
        self.note = QLabel("")
        self.note.setWordWrap(True)
        left.addWidget(self.note)
        left.addStretch(1)
        lay.addLayout(left)
        self.table = result_table(self.COLS)
        lay.addWidget(self.table, 2)
        self.choose.clicked.connect(self.sigChoose)
        self.run.clicked.connect(self.sigRun)
        self.optimize.clicked.connect(self.sigOptimise)
        self.cancel.clicked.connect(self.sigCancel)
        self.results = []

    def show_results(self, results: list, scored: list | None = None) -> None:
        """``results``: (ReplayResult, E''') per layout; ``scored``: per layout its
        :class:`~camplan.core.io.layout.Layout`, whose coverage and broken mounting
        constraints the last column says."""
        self.results = results
        self.note.setText("")
        self.table.setRowCount(len(results))
        for i, (r, e) in enumerate(results):
            lay = scored[i] if scored and i < len(scored) else None
            h = None if lay is None else lay.headline
            broken = [] if lay is None else list(lay.violations)
            shares = ", ".join(
                f"{c['id']}: {100 * c['share']:.0f} %" for c in r.to_dict()["cameras"]
            )
            vals = [
                r.name,
                f"{100 * r.lost_share:.2f} % of {r.counted_samples} samples"
                if r.counted_samples
                else f"none counted: {r.uncounted}",
                str(r.lost_intervals),
                f"{r.longest_lost_s:.2f} s",
                f"{r.dropouts} ({r.dropouts_per_minute:.2f}/min)",
                f"{100 * r.ball_in_robot_share:.2f} % (left out)",
                f"{e:.4f}",
                shares,
                ""
                if h is None
                else h.coverage_brief
                + (f"; {len(broken)} constraint(s) NOT MET" if broken else ""),
            ]
            for k, v in enumerate(vals):
                self.table.setItem(i, k, QTableWidgetItem(v))
            if h is not None:  # the whole sentences (where the holes are) in the tooltip
                cell = self.table.item(i, len(vals) - 1)
                cell.setToolTip("\n".join([h.lines()[1]] + [f"NOT MET: {v}" for v in broken]))
                if (h.lensed and not h.met) or broken:  # never shown as if it were fine
                    cell.setForeground(QColor(200, 30, 30))

    # -- what a presenter asks and shows ---------------------------------------------------
    def venue_asked(self) -> tuple[bool, bool]:
        """Replay the venue's cameras too; and the uncalibrated ones among them."""
        venue = self.venue.isChecked()
        return venue, venue and self.uncalibrated.isChecked()

    def search_asked(self) -> tuple[str, bool]:
        """The polish's method and whether it searches on the samples mirrored."""
        return self.method.currentData(), self.mirror.isChecked()

    def show_logs(self, names: list, idle: bool) -> None:
        """The logs chosen (``idle``: no job runs, so they can be replayed now)."""
        self.files.setText("\n".join(names) if names else "no logs chosen")
        self.run.setEnabled(bool(names) and idle)
        self.optimize.setEnabled(bool(names) and idle)

    def show_note(self, text: str) -> None:
        self.note.setText(text)

    def note_text(self) -> str:
        return self.note.text()

    def show_progress(self, permille: int) -> None:
        self.progress.setValue(permille)

    def show_stopped(self, message: str) -> None:
        """The job failed: its first line, the bar empty."""
        self.note.setText(f"Stopped: {message.splitlines()[0]}")
        self.progress.setValue(0)

    def busy(self, on: bool) -> None:
        self.cancel.setEnabled(on)
        self.choose.setEnabled(not on)
        chosen = self.files.text() != "no logs chosen"
        self.run.setEnabled(not on and chosen)
        self.optimize.setEnabled(not on and chosen)
        self.method.setEnabled(not on)
        self.mirror.setEnabled(not on)
