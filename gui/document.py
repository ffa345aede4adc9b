"""The window's model: the scenario being planned and its cameras, with undo.

Widgets observe this object's signals; it never calls into widgets.
"""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import QObject, Signal
from PySide6.QtGui import QUndoCommand, QUndoStack

from camplan.core import Distribution, Scenario, risk_map
from camplan.core.field import Field
from camplan.core.layout import Layout
from camplan.core.model import Model, Raster
from camplan.core.risk import evaluate


class _CamerasCommand(QUndoCommand):
    """Replace the cameras (positions, fixed flags, ids) as one undoable step."""

    def __init__(self, doc, before, after, text):
        super().__init__(text)
        self.doc, self.before, self.after = doc, before, after

    def redo(self):
        self.doc._set_cameras(*self.after)

    def undo(self):
        self.doc._set_cameras(*self.before)


class Document(QObject):
    """Field, model, raster, distribution and cameras, and what follows from them.

    Signals
    -------
    sigScenarioChanged : the field, model, raster or distribution changed.
    sigCamerasChanged : the cameras changed (positions, count, fixed flags).
    sigValueChanged(float) : E''' of the current cameras, recomputed.
    """

    sigScenarioChanged = Signal()
    sigCamerasChanged = Signal()
    sigValueChanged = Signal(float)

    def __init__(self, parent=None):
        super().__init__(parent)
        self.undo_stack = QUndoStack(self)
        self.preset = "f180-2006"
        self.scenario = Scenario.from_preset(self.preset)
        self.cameras = np.empty((0, 3))
        self.fixed = np.zeros(0, bool)
        self.ids: list = []
        self.value = float("nan")
        self.solver_info: dict | None = None
        self.path: str | None = None  # layout file last saved or opened

    # -- scenario ----------------------------------------------------------------------------
    def set_scenario(self, scenario: Scenario, preset: str | None = None) -> None:
        self.scenario = scenario
        if preset:
            self.preset = preset
        self.sigScenarioChanged.emit()
        self._rescore()

    def set_field(self, field: Field, preset: str | None = None) -> None:
        sc = self.scenario
        raster = Raster(*field.area, step=sc.raster.step)
        dist = sc.distribution if sc.distribution.source != "uniform" else None
        if dist is not None and dist.raster != raster:
            dist = None  # a loaded distribution lies on the old raster: back to uniform
        self.set_scenario(Scenario(field, sc.model, raster, dist), preset)

    def set_model(self, model: Model, grid_step: float | None = None) -> None:
        sc = self.scenario
        raster = sc.raster
        dist = sc.distribution if sc.distribution.source != "uniform" else None
        if grid_step is not None and grid_step != raster.step:
            raster = Raster(*sc.field.area, step=grid_step)
            dist = None
        old_h = sc.model.camera_height
        new = Scenario(sc.field, model, raster, dist)
        self.scenario = new
        if model.camera_height != old_h and len(self.cameras):
            cams = self.cameras.copy()
            cams[~self.fixed, 2] = model.camera_height
            self._set_cameras(cams, self.fixed, self.ids, emit_scenario=True)
        else:
            self.sigScenarioChanged.emit()
            self._rescore()

    def set_distribution(self, dist: Distribution | None) -> None:
        sc = self.scenario
        if dist is None:
            self.set_scenario(Scenario(sc.field, sc.model, sc.raster, None))
        else:
            self.set_scenario(Scenario(sc.field, sc.model, dist.raster, dist))

    # -- cameras -----------------------------------------------------------------------------
    def _set_cameras(self, cams, fixed, ids, emit_scenario=False) -> None:
        self.cameras = np.array(cams, dtype=float).reshape(-1, 3)
        self.fixed = np.array(fixed, dtype=bool).reshape(-1)
        self.ids = list(ids)
        if emit_scenario:
            self.sigScenarioChanged.emit()
        self.sigCamerasChanged.emit()
        self._rescore()

    def _state(self):
        return (self.cameras.copy(), self.fixed.copy(), list(self.ids))

    def apply(self, cams, fixed=None, ids=None, text="Change cameras") -> None:
        """Replace the cameras as one undoable step."""
        cams = self.scenario.cameras_array(cams)
        n = len(cams)
        fixed = np.zeros(n, bool) if fixed is None else np.asarray(fixed, bool)
        ids = list(range(1, n + 1)) if ids is None else list(ids)
        self.undo_stack.push(_CamerasCommand(self, self._state(), (cams, fixed, ids), text))

    def move_camera(
        self, index: int, x: float, y: float, z: float | None = None, text: str = "Move camera"
    ) -> None:
        cams = self.cameras.copy()
        cams[index, 0], cams[index, 1] = x, y
        if z is not None:
            cams[index, 2] = z
        self.undo_stack.push(
            _CamerasCommand(self, self._state(), (cams, self.fixed.copy(), list(self.ids)), text)
        )

    def set_fixed(self, index: int, fixed: bool) -> None:
        f = self.fixed.copy()
        f[index] = fixed
        self.undo_stack.push(
            _CamerasCommand(
                self,
                self._state(),
                (self.cameras.copy(), f, list(self.ids)),
                "Fix camera" if fixed else "Free camera",
            )
        )

    def preview(self, index: int, x: float, y: float) -> float:
        """E''' with camera ``index`` at (x, y), without changing the document (for drags)."""
        cams = self.cameras.copy()
        cams[index, 0], cams[index, 1] = x, y
        return evaluate(self.scenario, cams)

    def _rescore(self) -> None:
        self.value = evaluate(self.scenario, self.cameras) if len(self.cameras) else float("nan")
        self.sigValueChanged.emit(self.value)

    def risk(self, cams=None):
        cams = self.cameras if cams is None else cams
        if not len(cams):
            return np.zeros(self.scenario.raster.shape)
        return risk_map(self.scenario, cams)[0]

    # -- files -------------------------------------------------------------------------------
    def layout(self) -> Layout:
        return Layout(
            self.scenario,
            self.cameras,
            self.fixed,
            self.ids,
            value=self.value,
            solver=self.solver_info,
        )

    def open_layout(self, layout: Layout, path: str | None = None) -> None:
        """Restore field, model and cameras from a layout (one undoable step for cameras)."""
        self.scenario = layout.scenario
        self.preset = layout.scenario.field.name
        self.solver_info = layout.solver
        self.path = path
        self.sigScenarioChanged.emit()
        self.undo_stack.push(
            _CamerasCommand(
                self, self._state(), (layout.cameras, layout.fixed, layout.ids), "Open layout"
            )
        )
