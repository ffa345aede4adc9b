"""The window's model: the plan being made, with undo.

The document is a :class:`~camplan.core.plan.Plan` plus the undo stack. Every change
(field, model, height, raster, lens, orientation, constraints, coverage, distribution,
cameras) replaces the plan as one undoable command, and every derived picture (the
score with coverage, holes and pixels, and the risk map) is recomputed *before* the
change is announced, so an observer never sees half a state. Widgets observe this
object's signals; it never calls into widgets.

A plan whose scoring would take longer than a frame (more camera-raster point pairs
than :data:`SYNC_PAIRS`: a fine raster, many cameras) is scored in the background by a
:class:`~camplan.gui.scorer.Scorer`, coalesced (only the latest plan is scored): the
change is announced at once with :attr:`Document.scoring` set and the previous pictures
still shown, and ``sigScoreChanged`` follows when the score of the plan arrives. What
leaves the window (:meth:`Document.layout`: save, export, the crew sheet) is always the
current plan's score, computed on the spot if it has not arrived yet.
"""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import QObject, Signal
from PySide6.QtGui import QUndoCommand, QUndoStack

from camplan.core import Distribution, Scenario
from camplan.core.app import usecases
from camplan.core.errors import CamplanError, ParameterError
from camplan.core.io.layout import Layout
from camplan.core.model.field import Field
from camplan.core.model.parameters import Model
from camplan.core.plan import Plan, PlanParts
from camplan.core.vision.views import (
    Optic,
    ViewObjective,
    coverage_area,
    optics_list,
    risk_map_views,
)
from camplan.core.words import Headline, headline
from camplan.gui.scorer import Scorer

#: Camera-raster point pairs above which the plan is scored in the background (about a
#: frame of scoring: the report with coverage and pixels costs 5-10 ns per pair).
SYNC_PAIRS = 1_500_000


class _PlanCommand(QUndoCommand):
    """Replace the plan (and the record of the solve that made it) as one undoable step."""

    def __init__(self, doc, before, after, text):
        super().__init__(text)
        self.doc, self.before, self.after = doc, before, after

    def redo(self):
        self.doc._set_state(*self.after)

    def undo(self):
        self.doc._set_state(*self.before)


class Document(PlanParts, QObject):
    """The plan, its score, and the undo stack.

    Signals
    -------
    sigScenarioChanged : the field, model, raster or distribution changed.
    sigCamerasChanged : the cameras changed (positions, count, fixed flags, optics).
    sigConstraintsChanged : the mounting constraints or the coverage requirement changed.
    sigValueChanged(float) : E''' of the current cameras, recomputed.
    sigPlanChanged : anything in the plan changed (after the signals above).
    sigScoreChanged : a score computed in the background arrived (:attr:`scoring` is
        now False; value, report, violations and risk map are the plan's).
    sigError(str) : a change was refused (the message says why); the plan is unchanged.
    sigNote(str) : what a change did besides what was asked (a distribution resampled).
    """

    sigScenarioChanged = Signal()
    sigCamerasChanged = Signal()
    sigConstraintsChanged = Signal()
    sigValueChanged = Signal(float)
    sigPlanChanged = Signal()
    sigError = Signal(str)
    sigNote = Signal(str)  # what a change did besides what was asked, for the status bar
    sigScoreChanged = Signal()

    def __init__(self, parent=None):
        super().__init__(parent)
        self.undo_stack = QUndoStack(self)
        self.plan = Plan(Scenario.from_preset("f180-2006"))
        self.solver_info: dict | None = None
        self.layout_obj: Layout | None = None
        self.value = float("nan")
        self.report = None
        self._risk = None  # (key, risk map) of the current plan
        self.path: str | None = None  # layout file last saved or opened
        self.note: str = ""  # what the last change did besides what was asked
        self.sync_pairs = SYNC_PAIRS
        self.scoring = False  # True while the plan's score is computed in the background
        self._score_token = 0
        self._scorer: Scorer | None = None
        self._view_scoring: tuple | None = None  # (key, ViewObjective) of report_of

    @property
    def preset(self) -> str:
        return self.plan.scenario.field.name

    @property
    def violations(self) -> list:
        return [] if self.layout_obj is None else list(self.layout_obj.violations)

    @property
    def fixed_notes(self) -> list:
        """What the fixed cameras would break were they judged (not violations)."""
        return [] if self.layout_obj is None else list(self.layout_obj.fixed_notes)

    def violating_cameras(self) -> list:
        """Indices of the cameras named in the violations (each a constraints.Finding)."""
        return sorted({c for v in self.violations for c in v.cameras})

    def problem_key(self) -> tuple:
        """What a solve of the plan depends on besides its free cameras' positions: its
        field, model, raster and distribution, constraints, coverage, the free cameras'
        optic and the fixed cameras. A job's result is applied only while it is the same
        (not after another plan was opened or the problem was edited meanwhile)."""
        p = self.plan
        fixed = np.asarray(p.fixed, bool)
        cams = np.asarray(p.cameras, float).reshape(-1, 3)
        return (
            id(p.scenario),
            id(p.constraints),
            p.coverage_k,
            str(p.coverage_area),
            p.coverage_margin,
            p.shared_optic(),
            tuple(map(tuple, np.round(cams[fixed], 6))),
            tuple(o for o, f in zip(p.optics, fixed) if f),
        )

    def is_dirty(self) -> bool:
        return not self.undo_stack.isClean()

    # -- changing the plan -------------------------------------------------------------------
    def _set_state(self, plan: Plan, solver_info) -> None:
        old = self.plan
        self.plan = plan
        self.solver_info = solver_info
        self._rescore()  # derived pictures first: observers see a whole state
        if old.scenario is not plan.scenario:
            self.sigScenarioChanged.emit()
        if (
            old.constraints is not plan.constraints
            or old.coverage_k != plan.coverage_k
            or old.coverage_area != plan.coverage_area
            or old.coverage_margin != plan.coverage_margin
        ):
            self.sigConstraintsChanged.emit()
        self.sigCamerasChanged.emit()
        self.sigValueChanged.emit(self.value)
        self.sigPlanChanged.emit()

    def push(self, plan: Plan, text: str, solver_info=None, keep_solver: bool = False) -> None:
        """Make ``plan`` the document's plan as one undoable step named ``text``."""
        info = self.solver_info if keep_solver else solver_info
        self.undo_stack.push(_PlanCommand(self, (self.plan, self.solver_info), (plan, info), text))

    def reset(self, plan: Plan, path: str | None = None, solver_info=None) -> None:
        """Start afresh on ``plan`` (New, Open): the undo stack is emptied and clean."""
        self.undo_stack.clear()
        self.path = path
        self._set_state(plan, solver_info)
        self.undo_stack.setClean()

    def set_scenario(self, scenario: Scenario, preset: str | None = None) -> None:
        self.push(self.plan.with_scenario(scenario), "Change field and model")

    def set_field(self, field: Field, preset: str | None = None) -> None:
        """Another field; a distribution on the old raster is resampled onto the new one
        by area (said in ``note`` and by ``sigNote``)."""
        self.note = ""
        plan = usecases.revise(self.plan, field=field, resample=True)
        self._note_resampled(plan)
        self.push(plan, f"Field {field.name}")

    def set_model(self, model: Model, grid_step: float | None = None) -> None:
        """Model parameters (the camera height moves every camera not fixed) and step."""
        self.note = ""
        settings = model.to_dict()
        plan = usecases.revise(self.plan, settings=settings, grid_step=grid_step, resample=True)
        self._note_resampled(plan)
        self.push(plan, "Change model")

    def _note_resampled(self, plan: Plan) -> None:
        old, new = self.plan.scenario.distribution, plan.scenario.distribution
        if new is old or new.source == "uniform" or "resampled_from" not in new.meta:
            return
        if new.meta["resampled_from"] == old.meta.get("resampled_from"):
            return
        r, was = new.raster, new.meta["resampled_from"]
        kept = 100 * was["kept"]
        self.note = (
            f"The distribution {new.source!r} was resampled by area from the "
            f"{was['shape'][0]} x {was['shape'][1]} raster ({was['step']:g} mm) onto the new "
            f"{r.nx} x {r.ny} raster ({r.step:g} mm)"
            + (f"; {100 - kept:.1f} % of it lay outside and was dropped" if kept < 99.95 else "")
            + ". Save it (File > Save distribution) to keep it with the plan."
        )
        self.sigNote.emit(self.note)

    def set_distribution(self, dist: Distribution | None, path: str | None = None) -> None:
        """Score on ``dist`` (None: uniform), read from or saved to ``path`` if any."""
        plan = usecases.with_distribution(self.plan, dist, path)
        self.push(plan, "Uniform distribution" if dist is None else "Set distribution")

    def mark_distribution_saved(self, path: str) -> None:
        """The plan's distribution now lies in ``path`` (not a change of the problem).
        Every state in the undo stack on the same distribution learns its file too: an
        undo and redo past "Set distribution" must not bring back a plan that names none
        (saved later, it would record no file, and could not be opened again)."""
        dist = self.plan.scenario.distribution
        self.plan = self.plan.replace(distribution_file=path)
        for i in range(self.undo_stack.count()):
            cmd = self.undo_stack.command(i)
            if not isinstance(cmd, _PlanCommand):
                continue
            for side in ("before", "after"):
                plan, info = getattr(cmd, side)
                if plan.scenario.distribution is dist and plan.distribution_file != path:
                    setattr(cmd, side, (plan.replace(distribution_file=path), info))
        if self.layout_obj is not None:  # the same problem and score, now with its file
            self.layout_obj.plan = self.plan

    # -- cameras -----------------------------------------------------------------------------
    def apply(self, cams, fixed=None, ids=None, text="Change cameras", optics=None) -> None:
        """Replace the cameras as one undoable step."""
        cams = self.scenario.cameras_array(cams)
        n = len(cams)
        fixed = np.zeros(n, bool) if fixed is None else np.asarray(fixed, bool)
        ids = list(range(1, n + 1)) if ids is None else list(ids)
        if optics is None:
            optics = self.plan.optics_for(n)
        plan = self.plan.replace(cameras=cams, fixed=fixed, ids=ids, optics=tuple(optics))
        self.push(plan, text)

    def apply_layout(self, layout: Layout, text: str) -> None:
        """A solved layout of this plan (optimise, sweep) as one undoable step."""
        self.push(layout.plan, text, solver_info=layout.solver)

    def move_camera(
        self, index: int, x: float, y: float, z: float | None = None, text: str = "Move camera"
    ) -> None:
        cams = self.cameras.copy()
        cams[index, 0], cams[index, 1] = x, y
        if z is not None:
            cams[index, 2] = z
        self.push(self.plan.replace(cameras=cams), text)

    def set_fixed(self, index: int, fixed: bool) -> None:
        f = self.fixed.copy()
        f[index] = fixed
        self.push(self.plan.replace(fixed=f), "Fix camera" if fixed else "Free camera")

    def set_optics(self, optic: Optic, indices=None, text="Set lens") -> None:
        """Give cameras (default: all) this lens and orientation, as one undoable step."""
        optics = list(self.optics)
        for i in range(len(optics)) if indices is None else indices:
            optics[i] = optic
        self.push(self.plan.replace(optics=tuple(optics)), text)

    # -- constraints -------------------------------------------------------------------------
    def revise(self, text: str, **changes) -> bool:
        """Change parts of the plan through :func:`camplan.core.app.usecases.revise`, as one
        undoable step; nothing when nothing changes. A bad value is reported on
        ``sigError`` and changes nothing (returns False)."""
        try:
            plan = usecases.revise(self.plan, **changes)
        except CamplanError as e:
            self.sigError.emit(str(e))
            return False
        if (
            plan.constraints.to_dict() == self.plan.constraints.to_dict()
            and plan.coverage_k == self.plan.coverage_k
            and plan.coverage_area == self.plan.coverage_area
            and plan.coverage_margin == self.plan.coverage_margin
            and plan.scenario is self.plan.scenario
            and np.array_equal(plan.cameras, self.plan.cameras)
            and plan.optics == self.plan.optics
            and plan.options == self.plan.options
            and plan.require_calibration == self.plan.require_calibration
            and plan.min_seam_mm == self.plan.min_seam_mm
        ):
            return True
        self.push(plan, text)
        return True

    def allowed_position(self, index: int, x: float, y: float) -> tuple[float, float]:
        """Where camera ``index`` may hang nearest to (x, y): on an allowed piece of a truss,
        in a region and out of the forbidden zones (fixed cameras go where they are put)."""
        if self.fixed[index] or self.constraints.empty:
            return x, y
        q = self.constraints.nearest_allowed([x, y])
        return float(q[0]), float(q[1])

    # -- values ------------------------------------------------------------------------------
    def preview(self, index: int, x: float, y: float) -> Headline:
        """The headline with camera ``index`` at (x, y), without changing the document
        (for drags; no gradient is computed)."""
        cams = self.cameras.copy()
        cams[index, 0], cams[index, 1] = x, y
        return self.headline_of(self.report_of(cams))

    def report_of(self, cams, optics=None):
        """The plan's coverage and E''' report of ``cams`` (with ``optics``, default the
        plan's), at the plan's coverage requirement."""
        optics = self.optics if optics is None else optics
        # the scoring's inputs (required area, weights) are made once per plan and optics,
        # not on every drag event; the report is view_report's
        key = (self.scenario, tuple(optics), self.coverage_k, self.coverage_area,
               self.coverage_margin)  # fmt: skip
        if self._view_scoring is None or self._view_scoring[0] != key:
            obj = ViewObjective(self.scenario, optics_list(optics, len(optics)),
                                self.coverage_k, coverage_area(self.coverage_area),
                                margin=self.coverage_margin)  # fmt: skip
            self._view_scoring = (key, obj)
        return self._view_scoring[1].report(self.scenario.cameras_array(cams))

    def headline_of(self, rep, regions: bool = True) -> Headline:
        """The headline of a report of this plan's cameras (moved or not); ``regions``
        False: without naming where the holes are (see :func:`headline`)."""
        return headline(rep, rep.value, self.plan.has_lenses, None, self.plan.options.robust,
                        regions)  # fmt: skip

    @property
    def headline(self) -> Headline | None:
        """The plan's headline (the objective minimised, E''', coverage); None without
        cameras."""
        return None if self.layout_obj is None else self.layout_obj.headline

    def pairs(self, n: int | None = None) -> int:
        """Camera-raster point pairs of a score with ``n`` cameras (default the plan's)."""
        n = len(self.cameras) if n is None else n
        return int(self.scenario.raster.nx * self.scenario.raster.ny * max(n, 1))

    def background(self, n: int | None = None) -> bool:
        """Whether scoring takes longer than a frame and goes to the background scorer."""
        return self.pairs(n) > self.sync_pairs

    def scorer(self) -> Scorer:
        if self._scorer is None:
            self._scorer = Scorer(self)
            self._scorer.sigDone.connect(self._scored)
            self._scorer.sigFailed.connect(self._score_failed)
        return self._scorer

    def close(self) -> None:
        """Stop the background scorer (the window is closing)."""
        if self._scorer is not None:
            self._scorer.stop()

    def _rescore(self) -> None:
        self._score_token += 1
        if len(self.cameras) and self.background():
            # The previous pictures stay until the new score arrives (marked scoring).
            self.scoring = True
            plan, info = self.plan, self.solver_info
            self.scorer().request("score", self._score_token, lambda: _score(plan, info))
            return
        self.scoring = False
        self._risk = None
        if len(self.cameras):
            self._apply_score(usecases.score(self.plan, self.solver_info), None)
        else:
            self.layout_obj = None
            self.report = None
            self.value = float("nan")

    def _apply_score(self, layout: Layout, risk) -> None:
        self.layout_obj = layout
        self.report = layout.report
        self.value = layout.value
        self._risk = risk

    def _scored(self, kind: str, token: int, result) -> None:
        if kind != "score" or token != self._score_token or not self.scoring:
            return  # an older plan's score, or one already computed on the spot
        self.scoring = False
        self._apply_score(*result)
        self.sigScoreChanged.emit()
        self.sigValueChanged.emit(self.value)

    def _score_failed(self, kind: str, token: int, message: str) -> None:
        if kind == "score" and token == self._score_token:
            self.scoring = False
            self.sigError.emit(message)

    def settle(self) -> None:
        """Make the score the current plan's now (computed here if it has not arrived)."""
        if self.scoring:
            self._score_token += 1  # the background answer, when it comes, is not needed
            self.scoring = False
            self._apply_score(usecases.score(self.plan, self.solver_info), None)
            self.sigScoreChanged.emit()
            self.sigValueChanged.emit(self.value)

    def has_lenses(self) -> bool:
        return self.plan.has_lenses

    def risk(self, cams=None):
        """The risk map for display: with lenses, NaN where no camera sees the point."""
        current = cams is None
        shape = self.scenario.raster.shape
        if current and self._risk is not None and self._risk.shape == shape:
            return self._risk  # while scoring in the background: the previous plan's
        if current and self.scoring:
            return np.full(shape, np.nan)  # another raster's map: nothing to show yet
        cams = self.cameras if current else cams
        if not len(cams):
            out = np.zeros(self.scenario.raster.shape)
        else:
            out = risk_map_views(self.scenario, cams, self.optics, self.coverage_margin)
        if current:  # the hover read-out asks for it on every mouse move
            self._risk = out
        return out

    # -- files -------------------------------------------------------------------------------
    def layout(self) -> Layout:
        self.settle()
        if self.layout_obj is None:
            raise ParameterError("cameras", "the plan has no cameras yet")
        return self.layout_obj

    def calibration_unmet(self) -> list:
        """The ssl-vision requirements of the plan its cameras miss, in the reports' words
        (nothing asked, or not scored yet: none)."""
        lay = self.layout_obj
        p = self.plan
        if lay is None or not (p.require_calibration or p.min_seam_mm is not None):
            return []
        return lay.calibration_unmet

    def ssl_vision(self):
        """ssl-vision's view of the plan's cameras (ids, tiles, calibration, seams), of
        its current score; None without cameras."""
        lay = self.layout_obj
        return None if lay is None else lay.ssl_vision

    def open_layout(self, layout: Layout, path: str | None = None) -> None:
        """Start on the plan of ``layout`` (undo does not reach back past it)."""
        self.reset(layout.plan, path, layout.solver)


def _score(plan: Plan, solver_info):
    """The background scoring of ``plan``: its scored layout (with ssl-vision's view of
    its cameras, when they have lenses) and the risk map to show."""
    layout = usecases.score(plan, solver_info)
    if any(o.lens is not None for o in plan.optics):
        _ = layout.ssl_vision  # made here, not on the window's thread
    return layout, risk_map_views(plan.scenario, plan.cameras, plan.optics, plan.coverage_margin)
