"""The Camera count panel: E''' against N, the fit a exp(-b N), applying a chosen N."""

from __future__ import annotations

import math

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
from camplan.core.words import fit_words
from camplan.gui.panels._widgets import ispin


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
        self.restarts = ispin(1, MAX_RESTARTS, 16)  # the optimise panel's and the CLI's cap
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
        # the counts whose layout does not meet the coverage requirement: crossed in red
        self.not_met = self.plot.plot([], [], pen=None, symbol="x", symbolSize=14,
                                      symbolPen=pg.mkPen((215, 25, 28), width=2))  # fmt: skip
        self.fit_curve = self.plot.plot([], [], pen=pg.mkPen((120, 170, 230), width=2))
        lay.addWidget(self.plot, 1)
        self.table = None
        self.run.clicked.connect(self.sigRun)
        self.cancel.clicked.connect(self.sigCancel)
        self.apply.clicked.connect(lambda: self.sigApply.emit(self.apply_n.value()))

    def show_table(self, table) -> None:
        """A sweep's table: its points, the fit and the counts that miss a requirement."""
        self.progress.setValue(1000)
        self.table = table
        ns = [r.n for r in table.rows]
        vs = [r.value for r in table.rows]
        self.points.setData(ns, vs)
        # whole camera counts on the axis
        self.plot.getAxis("bottom").setTicks([[(n, str(n)) for n in ns]] if ns else None)
        if ns and math.isfinite(table.a):
            x = np.linspace(min(ns), max(ns), 100)
            self.fit_curve.setData(x, table.a * np.exp(-table.b * x))
            self.fit.setText(f"fit: {fit_words(table.a, table.b, 3)} mm")
        else:
            self.fit_curve.setData([], [])
            self.fit.setText("fit: needs two or more N with E''' > 0")
        short = [r for r in table.rows if r.result.coverage and not r.result.coverage["met"]]
        broken = [r for r in table.rows if r.result.violations]
        bad = sorted({r.n for r in short + broken})
        self.not_met.setData(bad, [r.value for r in table.rows if r.n in bad])
        if short:
            self.fit.setText(
                self.fit.text()
                + "\nCOVERAGE NOT MET with N = "
                + ", ".join(str(r.n) for r in short)
                + " (red crosses)"
            )
        if broken:
            self.fit.setText(
                self.fit.text()
                + "\nMOUNTING CONSTRAINTS NOT MET with N = "
                + ", ".join(f"{r.n} ({len(r.result.violations)})" for r in broken)
                + " (red crosses; the layout of each says which)"
            )
        if short or broken:
            self.fit.setStyleSheet("color: rgb(215, 25, 28);")
        else:
            self.fit.setStyleSheet("")
        self.apply.setEnabled(bool(ns))
        if ns:
            self.apply_n.setRange(min(ns), max(ns))

    def asked(self) -> tuple[int, int, int]:
        """The camera counts from and to, and the restarts of each."""
        return self.n_from.value(), self.n_to.value(), self.restarts.value()

    def show_progress(self, permille: int) -> None:
        self.progress.setValue(permille)

    def verdict(self) -> str:
        """The fit and what is not met, on one line."""
        return self.fit.text().replace("\n", "; ")

    def busy(self, on: bool) -> None:
        self.run.setEnabled(not on)
        self.cancel.setEnabled(on)
