"""The Optimise panel: camera count, restarts, seed, progress and the convergence plot."""

from __future__ import annotations

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import Qt, Signal
from PySide6.QtWidgets import (
    QFormLayout,
    QHBoxLayout,
    QLabel,
    QProgressBar,
    QPushButton,
    QVBoxLayout,
    QWidget,
)

from camplan.core.model.parameters import MAX_CAMERAS
from camplan.core.validate import MAX_RESTARTS
from camplan.gui.panels._widgets import ispin


class OptimizePanel(QWidget):
    """Number of cameras, restarts, seed; run, cancel, progress, convergence plot."""

    sigOptimise = Signal()
    sigCancel = Signal()

    def __init__(self, parent=None):
        super().__init__(parent)
        lay = QVBoxLayout(self)
        form = QFormLayout()
        self.n = ispin(1, MAX_CAMERAS, 9, "Number of cameras, fixed ones included")
        self.restarts = ispin(1, MAX_RESTARTS, 16, "Random starts; the best result is kept")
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
        self.best = QLabel("Best objective: –")
        self.best.setTextInteractionFlags(Qt.TextInteractionFlag.TextSelectableByMouse)
        # a long result line (a worse layout, an active constraint) wraps in the dock
        # rather than widening the panel past it (Cancel and the chart went behind a scroll
        # bar at 1280 x 720)
        self.best.setWordWrap(True)
        self.best.setMinimumWidth(1)
        lay.addWidget(self.best)
        self.plot = pg.PlotWidget(background=None)
        self.plot.setLabel("bottom", "iteration (all restarts)")
        self.plot.setLabel("left", "objective", units="mm")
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
        """No run yet: no curves, and the axes of none (not the last run's ranges, which
        an empty plot would keep), following the next run's points again."""
        self.curve.setData([], [])
        self.best_curve.setData([], [])
        box = self.plot.getViewBox()
        box.setRange(xRange=(0.0, 1.0), yRange=(0.0, 1.0), padding=0.0)
        box.enableAutoRange()

    def set_points(self, values: list, best: list) -> None:
        """E''' of every iteration so far (all restarts in a row) and the best so far."""
        x = np.arange(len(values))
        self.curve.setData(x, values)
        self.best_curve.setData(x, best)

    # -- what a presenter asks and shows ---------------------------------------------------
    def asked(self) -> tuple[int, int, int]:
        """The cameras, the seed and the restarts asked for."""
        return self.n.value(), self.seed.value(), self.restarts.value()

    def take_options(self, n: int, seed: int | None = None, restarts: int | None = None) -> None:
        """Show a plan's camera count (and its seed and restarts, when given)."""
        self.n.setValue(n)
        if seed is not None:
            self.seed.setValue(seed)
        if restarts is not None:
            self.restarts.setValue(restarts)

    def clear(self) -> None:
        """No run shown: no chart, no progress, no result."""
        self.reset_plot()
        self.progress.setValue(0)
        self.best.setText("Best objective: –")

    def show_progress(self, permille: int, text: str | None = None) -> None:
        """The progress bar at ``permille`` of 1000, and the result line's ``text``."""
        self.progress.setValue(permille)
        if text is not None:
            self.best.setText(text)

    def show_result(self, text: str | None = None) -> None:
        """A run ended: the bar full and its result in words (None: the line as it is)."""
        self.progress.setValue(1000)
        if text is not None:
            self.best.setText(text)

    def busy(self, on: bool) -> None:
        self.run.setEnabled(not on)
        self.cancel.setEnabled(on)
