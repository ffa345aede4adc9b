"""The window's model: the scenario being planned and its cameras, with undo.

Widgets observe this object's signals; it never calls into widgets.
"""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import QObject, Signal
from PySide6.QtGui import QUndoCommand, QUndoStack

from camplan.core import Distribution, Scenario, risk_map
from camplan.core.constraints import Constraints
from camplan.core.field import Field
from camplan.core.layout import Layout
from camplan.core.model import Model, Raster
from camplan.core.views import Optic, risk_map_views, view_report


class _CamerasCommand(QUndoCommand):
    """Replace the cameras (positions, fixed flags, ids, optics) as one undoable step."""

    def __init__(self, doc, before, after, text):
        super().__init__(text)
        self.doc, self.before, self.after = doc, before, after

    def redo(self):
        self.doc._set_cameras(*self.after)

    def undo(self):
        self.doc._set_cameras(*self.before)


class _ConstraintsCommand(QUndoCommand):
    def __init__(self, doc, before, after, text):
        super().__init__(text)
        self.doc, self.before, self.after = doc, before, after

    def redo(self):
        self.doc._set_constraints(self.after)

    def undo(self):
        self.doc._set_constraints(self.before)


class Document(QObject):
    """Field, model, raster, distribution, cameras with their optics, and constraints.

    Signals
    -------
    sigScenarioChanged : the field, model, raster or distribution changed.
    sigCamerasChanged : the cameras changed (positions, count, fixed flags, optics).
    sigConstraintsChanged : the mounting constraints or the coverage requirement changed.
    sigValueChanged(float) : E''' of the current cameras, recomputed.
    """

    sigScenarioChanged = Signal()
    sigCamerasChanged = Signal()
    sigConstraintsChanged = Signal()
    sigValueChanged = Signal(float)

    def __init__(self, parent=None):
        super().__init__(parent)
        self.undo_stack = QUndoStack(self)
        self.preset = "f180-2006"
        self.scenario = Scenario.from_preset(self.preset)
        self.cameras = np.empty((0, 3))
        self.fixed = np.zeros(0, bool)
        self.ids: list = []
        self.optics: list = []
        self.constraints = Constraints()
        self.coverage_k = 1
        self.value = float("nan")
        self.report = None
        self._risk = None  # (key, risk map) of the current cameras, scenario and optics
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
        self.scenario = Scenario(sc.field, model, raster, dist)
        if model.camera_height != old_h and len(self.cameras):
            cams = self.cameras.copy()
            cams[~self.fixed, 2] = model.camera_height
            self._set_cameras(cams, self.fixed, self.ids, self.optics, emit_scenario=True)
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
    def _set_cameras(self, cams, fixed, ids, optics, emit_scenario=False) -> None:
        self.cameras = np.array(cams, dtype=float).reshape(-1, 3)
        self.fixed = np.array(fixed, dtype=bool).reshape(-1)
        self.ids = list(ids)
        self.optics = list(optics) if optics is not None else [Optic()] * len(self.cameras)
        if emit_scenario:
            self.sigScenarioChanged.emit()
        self.sigCamerasChanged.emit()
        self._rescore()

    def _state(self):
        return (self.cameras.copy(), self.fixed.copy(), list(self.ids), list(self.optics))

    def apply(self, cams, fixed=None, ids=None, text="Change cameras", optics=None) -> None:
        """Replace the cameras as one undoable step."""
        cams = self.scenario.cameras_array(cams)
        n = len(cams)
        fixed = np.zeros(n, bool) if fixed is None else np.asarray(fixed, bool)
        ids = list(range(1, n + 1)) if ids is None else list(ids)
        if optics is None:
            optics = (self.optics + [self.optics[-1] if self.optics else Optic()] * n)[:n]
        self.undo_stack.push(_CamerasCommand(self, self._state(), (cams, fixed, ids, optics), text))

    def move_camera(
        self, index: int, x: float, y: float, z: float | None = None, text: str = "Move camera"
    ) -> None:
        cams = self.cameras.copy()
        cams[index, 0], cams[index, 1] = x, y
        if z is not None:
            cams[index, 2] = z
        after = (cams, self.fixed.copy(), list(self.ids), list(self.optics))
        self.undo_stack.push(_CamerasCommand(self, self._state(), after, text))

    def set_fixed(self, index: int, fixed: bool) -> None:
        f = self.fixed.copy()
        f[index] = fixed
        after = (self.cameras.copy(), f, list(self.ids), list(self.optics))
        self.undo_stack.push(
            _CamerasCommand(self, self._state(), after, "Fix camera" if fixed else "Free camera")
        )

    def set_optics(self, optic: Optic, indices=None, text="Set lens") -> None:
        """Give cameras (default: all) this lens and orientation, as one undoable step."""
        optics = list(self.optics)
        for i in range(len(optics)) if indices is None else indices:
            optics[i] = optic
        after = (self.cameras.copy(), self.fixed.copy(), list(self.ids), optics)
        self.undo_stack.push(_CamerasCommand(self, self._state(), after, text))

    # -- constraints -------------------------------------------------------------------------
    def _set_constraints(self, state) -> None:
        self.constraints, self.coverage_k = state
        self.sigConstraintsChanged.emit()
        self._rescore()

    def set_constraints(
        self, cons: Constraints, k: int | None = None, text: str = "Change constraints"
    ) -> None:
        after = (cons, self.coverage_k if k is None else int(k))
        self.undo_stack.push(
            _ConstraintsCommand(self, (self.constraints, self.coverage_k), after, text)
        )

    # -- values ------------------------------------------------------------------------------
    def preview(self, index: int, x: float, y: float) -> float:
        """E''' with camera ``index`` at (x, y), without changing the document (for drags)."""
        cams = self.cameras.copy()
        cams[index, 0], cams[index, 1] = x, y
        return view_report(self.scenario, cams, self.optics, self.coverage_k).value

    def _rescore(self) -> None:
        if len(self.cameras):
            self.report = view_report(self.scenario, self.cameras, self.optics, self.coverage_k)
            self.value = self.report.value
        else:
            self.report = None
            self.value = float("nan")
        self.sigValueChanged.emit(self.value)

    def has_lenses(self) -> bool:
        return any(o.lens is not None for o in self.optics)

    def risk(self, cams=None):
        """The risk map for display: with lenses, NaN where no camera sees the point."""
        current = cams is None
        key = (id(self.scenario), self.cameras.tobytes(), tuple(self.optics)) if current else None
        if current and self._risk is not None and self._risk[0] == key:
            return self._risk[1]
        cams = self.cameras if current else cams
        if not len(cams):
            out = np.zeros(self.scenario.raster.shape)
        elif self.has_lenses():
            out = risk_map_views(self.scenario, cams, self.optics)
        else:
            out = risk_map(self.scenario, cams)[0]
        if current:  # the hover read-out asks for it on every mouse move
            self._risk = (key, out)
        return out

    # -- files -------------------------------------------------------------------------------
    def layout(self) -> Layout:
        return Layout(
            self.scenario,
            self.cameras,
            self.fixed,
            self.ids,
            value=self.value,
            solver=self.solver_info,
            optics=self.optics,
            constraints=self.constraints,
            coverage_k=self.coverage_k,
        )

    def open_layout(self, layout: Layout, path: str | None = None) -> None:
        """Restore field, model, cameras and constraints from a layout."""
        self.scenario = layout.scenario
        self.preset = layout.scenario.field.name
        self.solver_info = layout.solver
        self.path = path
        self.constraints = layout.constraints
        self.coverage_k = layout.coverage_k
        self.sigScenarioChanged.emit()
        self.sigConstraintsChanged.emit()
        after = (layout.cameras, layout.fixed, layout.ids, list(layout.optics))
        self.undo_stack.push(_CamerasCommand(self, self._state(), after, "Open layout"))
