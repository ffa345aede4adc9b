"""The Model panel: r_R, z_R, r_B, the camera height and the raster step."""

from __future__ import annotations

import math

import numpy as np
from PySide6.QtCore import Signal
from PySide6.QtWidgets import (
    QFormLayout,
    QLabel,
    QWidget,
)

from camplan.core.errors import CamplanError
from camplan.core.model.parameters import Model
from camplan.gui.panels._widgets import spin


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
        self.camera_height = spin(
            200, 30_000, 4000, 100, 0, tip="Camera height z_C (applied to every camera not fixed)"
        )
        self.step = spin(5, 1000, 50, 5, 0, tip="Raster step of robot positions")
        for label, w in (
            ("Robot radius r_R", self.r_R),
            ("Robot height z_R", self.z_R),
            ("Ball radius r_B", self.r_B),
            ("Camera height z_C", self.camera_height),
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
            (self.camera_height, m.camera_height),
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
            model = Model(
                self.r_R.value(), self.z_R.value(), self.r_B.value(), self.camera_height.value()
            )
            if model == sc.model and self.step.value() == sc.raster.step:
                return
            self.doc.set_model(model, grid_step=self.step.value())
        except CamplanError as e:
            self.sigError.emit(str(e))
            self.refresh()
