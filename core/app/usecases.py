"""The use cases, as functions of a plan: solve, sweep, score, replay, build a distribution.

Both front ends call these and nothing else of the engine for these tasks: the command
line parses flags into a :class:`~camplan.core.plan.Plan` and the window edits one, so the
same plan gives the same answer wherever it is asked. Long work is a generator, like
:func:`camplan.core.solver.solve`: each yield is a progress record, a partial result and a
cancellation point (through the ``threading.Event`` given as ``cancel``).
"""

from __future__ import annotations

import dataclasses
import json
import threading
from collections.abc import Generator, Iterable
from dataclasses import dataclass, field
from importlib import resources

import numpy as np

from camplan.core.app import failures as _failures
from camplan.core.errors import CamplanError, ParameterError
from camplan.core.io.layout import Layout
from camplan.core.logs import occupancy
from camplan.core.logs.options import OccupancyOptions
from camplan.core.logs.venue import scan_geometry
from camplan.core.model.constraints import Constraints
from camplan.core.model.field import Field, venue
from camplan.core.model.field import preset as field_preset
from camplan.core.model.parameters import Model, Raster
from camplan.core.model.scenario import FIELD_KEYS, MODEL_KEYS, Scenario
from camplan.core.plan import Plan, SolverOptions
from camplan.core.replay import (
    REPLAY_METHODS,
    REPLAY_RATE_HZ,
    ReplayChoice,
    ReplayData,
    check_logs,
)
from camplan.core.replay import replay as _replay
from camplan.core.replay import replay_steps as _replay_read
from camplan.core.replay.stages import Ranked, Searching, SearchStage
from camplan.core.solver import Progress, Result, SweepProgress, SweepTable, run
from camplan.core.steps import mapped
from camplan.core.vision.views import Optic


@dataclass
class Solved:
    """A solve's outcome: the solver's record and the plan's new layout, scored."""

    result: Result
    layout: Layout

    @property
    def plan(self) -> Plan:
        return self.layout.plan

    @property
    def feasible(self) -> bool:
        return self.layout.feasible


def _options(plan: Plan, seed, restarts, pose=None, robust=None, keep=None) -> SolverOptions:
    """The plan's solver options with the seed, restart count, pose, robust mode and
    whether the orientations are kept given (None, or for pose and robust KEEP: keep the
    plan's; robust "" turns it off)."""
    o = plan.options
    return SolverOptions(
        o.seed if seed is None else seed,
        o.restarts if restarts is None else restarts,
        o.pose if pose is None or pose is KEEP else (pose or None),
        o.robust if robust is None or robust is KEEP else (robust or None),
        o.keep_orientation if keep is None else bool(keep),
    )


def _ids(fixed_ids: list, n: int) -> list:
    """Fixed cameras keep their ids; the others get the smallest free ones, in order."""
    used = set(fixed_ids)
    out = list(fixed_ids)
    k = 1
    while len(out) < n:
        if k not in used:
            out.append(k)
        k += 1
    return out


def solver_info(result: Result) -> dict:
    """What the layout file records of a solve (``solver`` key)."""
    info = result.solver_dict()
    if result.active or result.violations or result.snapped:
        info.update(
            active_constraints=result.active,
            violations=result.violations,
            snapped=None if result.snapped is None else result.snapped.to_dict(),
        )
    return info


def _solved_layout(plan: Plan, result: Result, optics, fixed_ids, options, info) -> Layout:
    n = len(result.cameras)
    new = plan.replace(
        cameras=result.cameras,
        fixed=result.fixed,
        ids=_ids(fixed_ids, n),
        optics=tuple(result.optics or optics),
        options=options,
    )
    # the general solve scored its result at the plan's coverage and margin: not again
    return Layout.of(new, value=result.value, solver=info, report=result.report)


def solve_steps(
    plan: Plan,
    n_cameras: int | None = None,
    *,
    seed: int | None = None,
    restarts: int | None = None,
    new_optic: Optic | None = None,
    cancel: threading.Event | None = None,
) -> Generator[Progress, None, Solved]:
    """Optimise ``plan``'s free cameras; a generator of solver progress returning
    :class:`Solved`.

    ``n_cameras`` (default the plan's count) includes the fixed cameras. Every camera
    keeps the lens and orientation it has in the plan; added cameras get ``new_optic``,
    or the one the plan's free cameras share (see :meth:`Plan.shared_optic`). The seed
    and the number of restarts default to the plan's options. Cancelling returns the best
    layout so far.
    """
    problem = plan.problem(n_cameras, new_optic)
    options = _options(plan, seed, restarts)
    optics, fixed_ids = list(problem.optics), list(problem.fixed_ids)
    result = yield from problem.solve_steps(len(optics), seed=options.seed,
                                            restarts=options.restarts, cancel=cancel)  # fmt: skip
    layout = _solved_layout(plan, result, optics, fixed_ids, options, solver_info(result))
    if layout.calibration_unmet and not result.cancelled:
        layout = _calibrated_candidate(plan, result, optics, fixed_ids, options, layout)
    return Solved(result, layout)


def _calibrated_candidate(plan, result, optics, fixed_ids, options, layout) -> Layout:
    """ssl-vision's requirements (every camera "ok", the least seam) are held as
    coverage is: the solve's best layout misses them, so its restarts' layouts are ranked
    by what they miss (coverage holes, then the ssl-vision requirements missed), then by
    their objective, and the first that misses none is taken, said in the solver record
    (``solver.ssl_vision``). When none meets them the best layout is kept, and it says
    what it misses (never silently broken)."""
    best = None
    for k, (_f, cams, _truss) in enumerate(result.candidates):
        cand_optics = (result.candidate_optics[k] if k < len(result.candidate_optics)
                       else optics) or optics  # fmt: skip
        holes = bool(result.restart_holes[k]) if k < len(result.restart_holes) else False
        trial = plan.replace(cameras=cams, fixed=result.fixed, ids=_ids(fixed_ids, len(cams)),
                             optics=tuple(cand_optics), options=options)  # fmt: skip
        lay = Layout.of(trial)
        key = (holes or not lay.report.met, len(lay.calibration_unmet) > 0, lay.report.objective)
        if not lay.violations and (best is None or key < best[0]):
            best = (key, lay, k)
    info = dict(layout.solver or {})
    if best is None or best[0][:2] != (False, False):
        info["ssl_vision"] = {"met": False, "restart": None,
                              "words": "no restart's layout meets ssl-vision's requirements: "
                              "the best layout is kept, and says what it misses"}  # fmt: skip
        return Layout.of(layout.plan, value=layout.value, solver=info, report=layout.report)
    _, lay, k = best
    info["ssl_vision"] = {
        "met": True,
        "restart": k,
        "objective_of_the_best": layout.report.objective,
        "words": f"restart {k + 1}'s layout, the best that meets ssl-vision's requirements "
        f"(the best objective, {layout.report.objective:.4f} mm, misses them)",
    }
    for name in ("active_constraints", "violations", "snapped"):
        info.pop(name, None)
    return Layout.of(lay.plan, solver=info, report=lay.report)


def solve(plan: Plan, n_cameras: int | None = None, **kwargs) -> Solved:
    """:func:`solve_steps` run to its end."""

    return run(solve_steps(plan, n_cameras, **kwargs))


@dataclass
class Swept:
    """A sweep's outcome: the table and the plan it was made for (to apply a row)."""

    table: SweepTable
    plan: Plan
    options: SolverOptions
    new_optic: Optic | None = None

    def layout(self, n: int) -> Layout:
        """The layout of the row with ``n`` cameras, in the plan (lenses, constraints)."""
        row = next((r for r in self.table.rows if r.n == n), None)
        if row is None:
            raise ParameterError("cameras", f"the sweep has no result for N = {n}")
        problem = self.plan.problem(n, self.new_optic)
        return _solved_layout(self.plan, row.result, list(problem.optics),
                              list(problem.fixed_ids), self.options,
                              solver_info(row.result))  # fmt: skip


def sweep_steps(
    plan: Plan,
    ns: Iterable[int],
    *,
    seed: int | None = None,
    restarts: int | None = None,
    new_optic: Optic | None = None,
    cancel: threading.Event | None = None,
) -> Generator[SweepProgress, None, Swept]:
    """Solve ``plan`` for every camera count in ``ns`` (with its lenses, constraints,
    coverage and fixed cameras) and fit E''' = a exp(-b N)."""
    ns = [int(n) for n in ns]
    if not ns:
        raise ParameterError("cameras", "the sweep needs at least one camera count")
    # One optic per camera slot: the largest N's list; a smaller N uses its prefix.
    problem = plan.problem(max(ns), new_optic)
    n_fixed = len(problem.fixed)
    if min(ns) < max(n_fixed, 1):
        raise ParameterError(
            "cameras", f"N = {min(ns)} is fewer than the {n_fixed} fixed cameras of the plan"
        )
    options = _options(plan, seed, restarts)
    table = yield from problem.sweep_steps(ns, seed=options.seed, restarts=options.restarts,
                                           cancel=cancel)  # fmt: skip
    return Swept(table, plan, options, new_optic)


def score(plan: Plan, solver: dict | None = None) -> Layout:
    """``plan``'s cameras scored: E''', the objective with the hole penalty, coverage,
    holes, pixels and the constraints they break (``layout.violations``)."""
    return Layout.of(plan, solver=solver)


def replay(plan: Plan, data, name: str = "this layout", shape=None, dropout_s=None):
    """Replay the logged games in ``data`` against ``plan``'s cameras (see
    :func:`camplan.core.replay.replay`): robots as ``shape`` (a RobotShape; default a
    75 mm flat front, heights from the log or z_R), dropouts of ``dropout_s``."""

    kw = {} if dropout_s is None else {"dropout_s": dropout_s}
    return _replay(
        plan.scenario, plan.cameras, list(plan.optics), data, name=name, ids=plan.ids,
        shape=shape, **kw,
    )  # fmt: skip


def distribution_steps(
    paths: list,
    plan: Plan,
    options=None,
    *,
    sigma_mm: float = 0.0,
    field: Field | None = None,
    cancel: threading.Event | None = None,
    jobs: int = 1,
    cache=None,
):
    """Build a robot distribution from logs (or CSV positions, or saved grids) on
    ``plan``'s raster; a generator of reading progress returning the occupancy result;
    ``jobs`` logs at once, each in a process; ``cache``: a
    :class:`~camplan.core.logs.samplecache.SampleCache` of the logs' samples (None: none).

    The logs' field geometry is compared with ``field`` (default the plan's) and every
    difference is added to ``result.warnings``; the distribution's ``meta`` records
    the warnings and the field.
    """

    fld = field or plan.scenario.field
    result = yield from occupancy.distribution_steps(
        paths,
        plan.scenario.raster,
        OccupancyOptions() if options is None else options,
        sigma_mm=sigma_mm,
        cancel=cancel,
        jobs=jobs,
        cache=cache,
    )
    result.warnings.extend(occupancy.field_warnings(result.summaries, fld))
    result.warnings.extend(occupancy.robots_warnings(result.distribution, fld))
    result.distribution.meta["warnings"] = result.warnings
    result.distribution.meta["field"] = fld.to_dict()
    return result


def with_distribution(plan: Plan, distribution, distribution_file: str | None = None) -> Plan:
    """``plan`` on ``distribution`` (None: uniform), with the file it lies in if saved.
    A distribution on another raster area than the plan's is refused (ParameterError);
    another step of the same area is the distribution's to give."""
    sc = plan.scenario
    if distribution is not None:
        r = sc.raster
        problem = distribution.area_problem((r.xmin, r.xmax, r.ymin, r.ymax), sc.field.name)
        if problem:
            raise ParameterError("distribution", problem)
    new = Scenario(
        sc.field,
        sc.model,
        sc.raster if distribution is None else distribution.raster,
        distribution,
        sc.search_range if distribution is None or distribution.raster == sc.raster else None,
    )
    return plan.replace(scenario=new, distribution_file=distribution_file)


class _Keep:
    """Marks a keyword of :func:`revise` that was not given (None can be a value)."""

    def __repr__(self) -> str:
        return "KEEP"


KEEP = _Keep()


def optic_with(base: Optic, lens=KEEP, orientation=None) -> Optic:
    """``base`` with its lens and/or orientation replaced."""
    return Optic(base.lens if lens is KEEP else lens, orientation or base.orientation)


def revise(
    plan: Plan | None = None,
    *,
    preset: str | None = None,
    field: Field | None = None,
    settings: dict | None = None,
    grid_step: float | None = None,
    distribution=KEEP,
    distribution_file: str | None = None,
    fixed_cameras=None,
    lens=KEEP,
    orientation=None,
    coverage: int | None = None,
    coverage_area=KEEP,
    coverage_margin: float | None = None,
    trusses=None,
    regions=None,
    forbidden=None,
    min_spacing: float | None = None,
    snap: float | None = None,
    height_range=KEEP,
    seed: int | None = None,
    restarts: int | None = None,
    pose=KEEP,
    robust=KEEP,
    keep_orientation: bool | None = None,
    require_calibration: bool | None = None,
    min_seam_mm=KEEP,
    resample: bool = False,
) -> Plan:
    """A plan with the given parts changed; every other part is ``plan``'s (default: the
    f180-2006 plan with no cameras). The one place a plan is built from a user's choices.

    ``settings`` holds field dimensions and model parameters by name (``length``,
    ``r_R``, ``camera_height``...). A change of camera height moves every camera that is
    not fixed to it. ``distribution`` None means uniform. ``fixed_cameras`` (K, 2 or 3)
    replace the plan's fixed cameras. ``lens`` (None: no lens) and ``orientation`` apply
    to every camera that is not fixed and to the new fixed ones. The constraint keywords
    replace the plan's value of each. A raster change (field, step) with a non-uniform
    distribution on the old raster is an error (say which distribution to use), unless
    ``resample``: then the distribution is resampled onto the new raster by area
    (:meth:`Distribution.resampled`; no longer the file it was read from).
    """
    import dataclasses as dc

    base = plan if plan is not None else Plan(Scenario.from_preset("f180-2006"))
    sc = base.scenario
    settings = dict(settings or {})
    unknown = set(settings) - FIELD_KEYS - MODEL_KEYS
    if unknown:
        raise ParameterError(
            sorted(unknown)[0], "is neither a field dimension nor a model parameter"
        )
    fset = {k: v for k, v in settings.items() if k in FIELD_KEYS}
    mset = {k: v for k, v in settings.items() if k in MODEL_KEYS}
    fld = field if field is not None else field_preset(preset) if preset else sc.field
    if fset:
        fld = fld.replace(**fset)
    model = Model(**{**sc.model.to_dict(), **mset}) if mset else sc.model
    dist_given = distribution is not KEEP
    if dist_given and distribution is not None:
        raster = distribution.raster
        # the field's raster area (the plan's own while the field keeps its size)
        area = (
            (sc.raster.xmin, sc.raster.xmax, sc.raster.ymin, sc.raster.ymax)
            if fld.area == sc.field.area
            else fld.area
        )
        problem = distribution.area_problem(area, fld.name)
        if problem:
            raise ParameterError("distribution", problem)
    else:
        step = sc.raster.step if grid_step is None else grid_step
        raster = (
            sc.raster
            if fld.area == sc.field.area and step == sc.raster.step
            else Raster(*fld.area, step=step)
        )
    if dist_given:
        dist = distribution
        dist_file = distribution_file if distribution is not None else None
    else:
        dist = None if sc.distribution.source == "uniform" else sc.distribution
        dist_file = base.distribution_file
        if dist is not None and dist.raster != raster and resample:
            dist, dist_file = dist.resampled(raster), None
        elif dist is not None and dist.raster != raster:
            raise ParameterError(
                "distribution",
                f"{dist.source!r} lies on the {sc.raster.nx} x {sc.raster.ny} raster of the "
                f"plan; the new field or step needs another one (choose a distribution or "
                "uniform)",
            )
    same_dist = dist is sc.distribution or (dist is None and sc.distribution.source == "uniform")
    if fld == sc.field and model == sc.model and raster == sc.raster and same_dist:
        new_sc = sc  # unchanged: observers need not redraw the field
    else:
        new_sc = Scenario(
            fld, model, raster, dist, sc.search_range if raster == sc.raster else None
        )

    cams = np.array(base.cameras, dtype=float).reshape(-1, 3)
    fixed = np.array(base.fixed, bool)
    ids = list(base.ids)
    optics = list(base.optics)
    if model.camera_height != sc.model.camera_height and len(cams):
        cams[~fixed, 2] = model.camera_height
    if fixed_cameras is not None:
        fc = (
            new_sc.cameras_array(fixed_cameras, "fixed") if len(fixed_cameras) else np.empty((0, 3))
        )
        fo = optic_with(base.shared_optic(), lens, orientation)
        keep = ~fixed
        cams = np.vstack([fc, cams[keep]]) if len(fc) else cams[keep]
        optics = [fo] * len(fc) + [o for o, k in zip(optics, keep) if k]
        free_ids = [i for i, k in zip(ids, keep) if k]
        ids = _ids([], len(fc) + len(free_ids))
        fixed = np.arange(len(cams)) < len(fc)
    elif lens is not KEEP or orientation is not None:
        optics = [o if f else optic_with(o, lens, orientation) for o, f in zip(optics, fixed)]
    c = base.constraints
    cons = Constraints(
        trusses=list(c.trusses) if trusses is None else list(trusses),
        regions=list(c.regions) if regions is None else list(regions),
        forbidden=list(c.forbidden) if forbidden is None else list(forbidden),
        min_spacing=c.min_spacing if min_spacing is None else min_spacing,
        snap=c.snap if snap is None else snap,
        height_range=c.height_range if height_range is KEEP else height_range,
    )
    options = _options(base, seed, restarts, pose, robust, keep_orientation)
    return dc.replace(
        base,
        scenario=new_sc,
        cameras=cams,
        fixed=fixed,
        ids=tuple(ids),
        optics=tuple(optics),
        constraints=cons,
        coverage_k=base.coverage_k if coverage is None else coverage,
        coverage_area=base.coverage_area if coverage_area is KEEP else coverage_area,
        coverage_margin=base.coverage_margin if coverage_margin is None else coverage_margin,
        options=options,
        distribution_file=dist_file,
        require_calibration=(
            base.require_calibration if require_calibration is None else bool(require_calibration)
        ),  # fmt: skip
        min_seam_mm=base.min_seam_mm if min_seam_mm is KEEP else min_seam_mm,
    )


@dataclass
class Replayed:
    """A replay's outcome: the logs' samples and, per layout, its replay and objective."""

    data: ReplayData
    rows: list  # (name, ReplayResult, E''' in mm)
    venue_missing: bool = False  # venue cameras asked for, but the log has no calibration
    venue_cameras: np.ndarray | None = None  # (N, 3) the venue's cameras, when replayed
    venue_optics: list | None = None  # their views (Optic), as calibrated
    venue_notes: list = field(default_factory=list)  # cameras left out, image sizes guessed
    #: per row, its cameras scored (:class:`Layout`: coverage and the objective minimised),
    #: so that a layout that leaves part of the field unseen is not reported as fine
    scored: list = field(default_factory=list)

    def to_dict(self) -> dict:
        """The replay report (``camplan replay --json``): per layout its replay, its
        objective (E''', with the hole penalty, and what a solve minimises), its
        coverage (as in a layout file, without the list of holes) and the mounting
        constraints it breaks (``feasible``, ``violations``)."""
        layouts = []
        for i, (_name, r, value) in enumerate(self.rows):
            d = r.to_dict()
            d["objective"] = {"name": "E'''", "value": value, "unit": "mm"}
            if i < len(self.scored):
                lay = self.scored[i]
                d["objective"]["with_hole_penalty"] = lay.report.objective
                d["objective"]["minimised"] = lay.headline.to_dict()
                # E''' is of the layout's own plan's distribution: rows side by side say which
                d["objective"]["distribution"] = lay.scenario.distribution.describe()
                d["coverage"] = lay.report.coverage_dict(max_holes=0)
                d["feasible"] = lay.feasible
                d["violations"] = list(lay.violations)
            layouts.append(d)
        data = self.data
        return {
            "layouts": layouts,
            "logs": data.paths,
            "sources": data.sources,
            "samples": data.samples,
            "period_s": data.period_s,
            "counted_samples": self.rows[0][1].counted_samples if self.rows else 0,
            "all_time": data.all_time,
            "warnings": data.warnings,
        }


def replay_steps(
    plans: list,
    logs: list,
    options=None,
    *,
    venue: bool = False,
    venue_scenario: Scenario | None = None,
    venue_uncalibrated: bool = False,
    cancel: threading.Event | None = None,
    shape=None,
    dropout_s: float | None = None,
    jobs: int = 1,
):
    """Replay the logged games against every ``(name, plan)`` in ``plans`` (and, with
    ``venue``, the venue's own cameras from the first log's calibration, scored in
    ``venue_scenario`` or the first plan's, each with its view as calibrated; cameras at
    ssl-vision's default calibration left out unless ``venue_uncalibrated``); a generator
    of reading progress returning :class:`Replayed`."""

    sc = plans[0][1].scenario if plans else venue_scenario or Scenario.of_venue()
    fields: list = []  # every layout's field is compared with the logs', each once
    for _name, plan in plans:
        if plan.scenario.field not in fields:
            fields.append(plan.scenario.field)
    data = yield from _replay_read(
        logs,
        options or OccupancyOptions(rate_hz=REPLAY_RATE_HZ),
        z_R=sc.model.z_R,
        cancel=cancel,
        jobs=jobs,
        field=(fields if len(fields) > 1 else fields[0]) if fields else sc.field,
    )
    kw = {"shape": shape, "dropout_s": dropout_s}
    scored = [score(plan) for _name, plan in plans]
    rows = [(name, replay(plan, data, name=name, **kw), s.value) for (name, plan), s in
            zip(plans, scored)]  # fmt: skip
    missing = False
    vcams = voptics = None
    notes: list = []
    if venue:
        scan = scan_geometry(logs[0])
        found = scan.cameras(uncalibrated=venue_uncalibrated)
        notes = [f"{logs[0]}: {n}" for n in found.notes()]
        if found.ids:
            vplan = Plan(sc, found.positions, ids=found.ids, optics=tuple(found.optics))
            vcams, voptics = vplan.cameras, list(vplan.optics)
            name = f"venue cameras of {logs[0]}"
            scored.append(score(vplan))
            rows.append((name, replay(vplan, data, name=name, **kw), scored[-1].value))
        else:
            missing = True
    return Replayed(data, rows, missing, vcams, voptics, notes, scored)


# -- the replay as the objective ----------------------------------------------------------------
def replay_objective(
    plan: Plan,
    solved: Solved,
    data: ReplayData,
    logs: Iterable = (),
    method: str = "compass",
    *,
    cancel: threading.Event | None = None,
    on_stage=None,
    mirror: bool = True,
) -> tuple[Layout, ReplayChoice]:
    """:func:`replay_objective_search` run to its end, each stage of the search handed
    to ``on_stage``."""
    return run(replay_objective_search(plan, solved, data, logs, method, cancel=cancel,
                                       mirror=mirror), on_stage)  # fmt: skip


def replay_objective_search(
    plan: Plan,
    solved: Solved,
    data: ReplayData,
    logs: Iterable = (),
    method: str = "compass",
    *,
    cancel: threading.Event | None = None,
    mirror: bool = True,
) -> Generator[SearchStage, None, tuple[Layout, ReplayChoice]]:
    """The replayed lost share of ``data`` as the objective (``optimize --replay-log``):
    ``solved``'s restart layouts ranked by it, the best polished by ``method`` (see
    :func:`camplan.core.replay.rank_and_polish_steps`, which ``cancel`` is handed to; no
    layout is kept that leaves more of the plan's coverage unseen than a better-covering
    one). ``mirror``: the polish searches on the samples mirrored (the field's four
    symmetries; ``rank_and_polish``'s ``mirror``). A generator of the search's stages
    (:mod:`camplan.core.replay.stages`), returning (the layout, with ``solver["replay"]``
    recording the search; the ReplayChoice). The layout is scored like any other: check
    ``feasible``."""
    from camplan.core.replay import rank_and_polish_steps

    layout = solved.layout
    problem = plan.problem(len(layout.cameras)).with_optics(layout.optics)
    choice = yield from rank_and_polish_steps(
        problem, solved.result, data, polish=method, cancel=cancel, mirror=mirror,
        current=(plan.cameras, plan.optics) if plan.n_cameras else None,
    )  # fmt: skip
    solver = dict(layout.solver or {})
    # what the E''' solve recorded of its own layout does not describe this one
    for key in ("active_constraints", "violations", "snapped"):
        solver.pop(key, None)
    solver["replay"] = {
        "logs": [str(p) for p in logs],
        "method": method,
        "mirrored": bool(mirror),
        "lost_share": choice.lost_share,
        "before": choice.before,
        "ranked": choice.ranked,
        "polish": choice.polish.to_dict(),
        "warnings": list(data.warnings),
        "current": choice.current,
    }
    chosen = layout.plan.replace(cameras=choice.cameras)
    if choice.optics is not None:  # each camera with the lens and turn it was scored with
        chosen = chosen.replace(optics=tuple(choice.optics))
    out = Layout.of(chosen, value=choice.value, solver=solver)
    # as solver_info records a solve: the three together whenever one of them says something
    # (the violations are never hidden: the command line refuses to write such a layout)
    if choice.active or out.violations or choice.snapped:
        solver.update(active_constraints=list(choice.active),
                      violations=list(out.violations), snapped=choice.snapped)  # fmt: skip
        out = Layout.of(out.plan, value=choice.value, solver=solver)
    return out, choice


def replay_objective_steps(
    plan: Plan,
    logs: list,
    n_cameras: int | None = None,
    method: str = "compass",
    *,
    seed: int | None = None,
    restarts: int | None = None,
    cancel: threading.Event | None = None,
    jobs: int = 1,
    mirror: bool = True,
):
    """:func:`solve_steps`, the logs read at the replay's rate, then
    :func:`replay_objective`; a generator of progress (the solver's, the reading's,
    a :class:`~camplan.core.replay.stages.Searching` as the search starts, then the search's own
    stages as they end (:mod:`camplan.core.replay.stages`), each with its ``warnings`` (what
    reading the logs warned of) and ``mirrored`` (its share is of the mirrored samples): see
    ``on_stage`` of :func:`camplan.core.replay.rank_and_polish`) returning
    (Layout, ReplayChoice or None, the ReplayData read or None).

    Cancelled while solving or reading, the E''' optimum so far is returned (no choice,
    no data); while ranking or polishing, the best layout so far."""
    if method not in REPLAY_METHODS:
        raise ParameterError("replay-method", f"{method!r}: choose compass or descent")
    check_logs(logs)  # before the solve: a log that cannot be replayed is said at once
    solved = yield from solve_steps(plan, n_cameras, seed=seed, restarts=restarts,
                                    cancel=cancel)  # fmt: skip
    if cancel is not None and cancel.is_set():
        return solved.layout, None, None
    try:
        data = yield from _replay_read(
            logs,
            OccupancyOptions(rate_hz=REPLAY_RATE_HZ),
            z_R=plan.scenario.model.z_R,
            cancel=cancel,
            jobs=jobs,
            field=plan.scenario.field,
        )
    except CamplanError:
        if cancel is not None and cancel.is_set():  # cut short: "no sample times were read"
            return solved.layout, None, None
        raise
    if cancel is not None and cancel.is_set():
        return solved.layout, None, None
    warned = tuple(data.warnings)
    yield Searching(method=method, samples=int(data.samples), warnings=warned,
                    mirrored=bool(mirror))  # fmt: skip

    # every stage says the warnings (a reader may drop some), and whether its share is of
    # the mirrored samples (not the ranking's); it runs here, on the reader's thread
    search = replay_objective_search(plan, solved, data, logs, method, cancel=cancel,
                                     mirror=mirror)  # fmt: skip
    try:
        layout, choice = yield from mapped(search, lambda st: dataclasses.replace(
            st, warnings=warned, mirrored=bool(mirror) and not isinstance(st, Ranked)))  # fmt: skip
    finally:
        search.close()
    return layout, choice, data


# -- failures and tolerances ---------------------------------------------------------------------
def failures_steps(
    plan: Plan,
    logs: list | None = None,
    options=None,
    *,
    cancel: threading.Event | None = None,
):
    """``plan`` scored with each camera removed in turn (see
    :func:`camplan.core.app.failures.failures`); with ``logs``, each also replayed against the
    logged games (read first: a generator of reading progress). Returns the rows."""
    data = None
    if logs:
        data = yield from _replay_read(
            logs,
            # (default: replay's own rate, so that a failure's lost share is the one a
            # replay of its layout gives)
            options or OccupancyOptions(rate_hz=REPLAY_RATE_HZ),
            z_R=plan.scenario.model.z_R,
            field=plan.scenario.field,
            cancel=cancel,
        )
    return _failures.failures(plan, data), data


def camera_limits(
    plan: Plan, keep_share: float | None = None, loss: float = _failures.TOLERANCE_LOSS
) -> list[dict]:
    """Per camera the largest position and aiming errors that keep the coverage
    requirement and the objective within ``loss`` (see
    :func:`camplan.core.app.failures.camera_limits`); what the crew sheet prints."""
    return _failures.camera_limits(plan, keep_share, loss)


def tolerance(plan: Plan, position_mm: float, angle_deg: float, **kwargs):
    """Placement errors of ``plan`` (see :func:`camplan.core.app.failures.tolerance`)."""
    return _failures.tolerance(plan, position_mm, angle_deg, **kwargs)


def tolerance_steps(plan: Plan, position_mm: float, angle_deg: float, **kwargs):
    """Placement errors of ``plan`` as a generator of progress (see
    :func:`camplan.core.app.failures.tolerance_steps`); returns the Tolerance (None when
    cancelled)."""
    return _failures.tolerance_steps(plan, position_mm, angle_deg, **kwargs)


# -- templates ------------------------------------------------------------------------------------
def templates() -> list[dict]:
    """The plans a new plan can start from (``resources/templates``): key, name, description."""
    out = []
    folder = resources.files("camplan.resources") / "templates"
    for ref in folder.iterdir():
        if not ref.name.endswith(".json"):
            continue
        meta = json.loads(ref.read_text(encoding="utf-8")).get("template", {})
        out.append(
            {
                "key": ref.name[: -len(".json")],
                "name": meta.get("name", ref.name),
                "description": meta.get("description", ""),
                "order": meta.get("order", 99),
            }
        )
    return sorted(out, key=lambda t: (t["order"], t["name"]))


def from_template(key: str) -> Layout:
    """The layout of template ``key`` (see :func:`templates`)."""
    keys = [t["key"] for t in templates()]
    if key not in keys:
        raise ParameterError(
            "template", f"unknown template {key!r}; choose one of {', '.join(keys)}"
        )
    ref = resources.files("camplan.resources") / "templates" / f"{key}.json"
    with resources.as_file(ref) as path:
        layout = Layout.load(path)
    layout.extra.pop("template", None)
    return layout


def venue_plan(preset: str | None = None) -> Plan:
    """The plan a venue's preset starts on (None: the default preset,
    :data:`~camplan.core.model.field.DEFAULT_PRESET`): its template's, the one the window's
    File > New from template opens, so that the command line's ``--preset`` and the window
    solve the same problem (field, camera height, raster, lenses and orientations,
    coverage, solver options)."""
    return from_template(venue(preset).template).plan


# -- a venue's own cameras ---------------------------------------------------------------------
#: How the command line's user gives the real image size of venue cameras (the window's
#: words differ: see its import).
IMAGE_HINT = "--camera NAME gives the real one"


def venue_layout(source, sc: Scenario, venue_cams, extra: dict, total: int,
                 whose: str = "the log's", height_key: str = "derived_camera_world_tz",
                 uncalibrated: bool = False, image_hint: str = IMAGE_HINT):  # fmt: skip
    """The scored layout of a venue's cameras (``venue_cams``, a
    :class:`camplan.core.logs.venue.VenueCameras`, from a log or a settings file) in
    ``sc``, each camera's ssl-vision id its own id (of ``total`` cameras), and the notes
    on the cameras left out or guessed; a UsageError when none can be scored or one
    hangs no higher than the robots."""
    from camplan.core.errors import UsageError
    from camplan.core.io.layout import Layout

    notes = [f"{source}: {n}" for n in venue_cams.notes(image_hint)]
    if not venue_cams.ids:
        raise UsageError(
            f"{source}: none of {whose} {len(venue_cams.cameras)} calibrated cameras can be "
            "scored" + ("" if uncalibrated else
                        "; --uncalibrated scores default-calibrated ones")
            + ("" if not notes else " (" + "; ".join(notes) + ")")
        )  # fmt: skip
    ids, cams = venue_cams.ids, venue_cams.positions
    for cid, (_, _, z) in zip(ids, cams):
        if not z > sc.model.z_R:
            raise UsageError(
                f"{source}: camera {cid} has {height_key} = {z:g} mm, "
                f"not above the robots (z_R = {sc.model.z_R:g} mm)"
            )
    extra = {**extra, "venue_cameras": [c.words() for c in venue_cams.cameras]}
    # every venue camera says whether it is at ssl-vision's defaults ("uncalibrated")
    extra["uncalibrated_cameras"] = [c.camera_id for c in venue_cams.cameras
                                     if c.uncalibrated and c.optic is not None]  # fmt: skip
    plan = Plan(sc, np.array(cams, dtype=float), ids=ids, optics=tuple(venue_cams.optics),
                ssl_vision_known=tuple((int(i), int(i)) for i in ids),
                ssl_vision_total=int(total))  # fmt: skip
    return Layout.of(plan, extra=extra), notes


def settings_layout(path, preset: str | None = None, distribution=None, image=None,
                    uncalibrated: bool = False, image_hint: str = IMAGE_HINT):  # fmt: skip
    """The venue's cameras as ssl-vision's settings file ``path`` holds their calibration,
    scored on the file's field (``preset``: that venue's field instead, where the file's
    differs said): (layout, notes, warnings). Cameras never calibrated or never connected
    are left out and named, or with ``uncalibrated`` scored where ssl-vision's defaults
    place them and flagged; ``image``: the image size of cameras the file gives none."""
    from camplan.core.io import sslxml
    from camplan.core.logs.venue import GeometryScan
    from camplan.core.model.field import DEFAULT_PRESET

    got = sslxml.read_settings(path)
    warns = list(got.warnings)
    if preset:
        sc = Scenario.of_venue(preset, distribution=distribution)
        if got.field is not None:
            warns += [f"{path}: {d}" for d in sslxml.field_differences(got.field, sc.field)]
    elif got.field is not None:
        raster = distribution.raster if distribution is not None else Raster(*got.field.area)
        sc = Scenario(got.field, Model(), raster, distribution)
    else:
        sc = Scenario.of_venue(DEFAULT_PRESET, distribution=distribution)
        warns.append(f"{path}: no Field Configuration with a Field Length and Field Width; "
                     f"using {DEFAULT_PRESET}")  # fmt: skip
    scan = GeometryScan(None, {}, [], raw=got.raw)
    venue_cams = scan.cameras(image=image, uncalibrated=uncalibrated)
    said = []
    for c in got.cameras:
        if c.calibration is None or c.problem:
            said.append(f"{path}: {c.thread} (line {c.line}): {c.problem}")
        elif c.never_connected and not uncalibrated:
            said.append(f"{path}: {c.thread} (line {c.line}): never connected (no image size, "
                        "ssl-vision's default calibration)")  # fmt: skip
    total = got.cameras_total if got.cameras_total is not None else len(got.cameras)
    layout, notes = venue_layout(path, sc, venue_cams, {"cameras_from_ssl_vision": str(path)},
                                 total, "the file's", "its position (-R^T t) at z",
                                 uncalibrated, image_hint)  # fmt: skip
    return layout, said + notes, warns
