"""The replay as the objective: the restarts' layouts ranked by their replayed lost share,
and the best polished by a compass search on it (or the smoothed descent), inside the
mounting constraints and never at the price of a coverage hole.
"""

from __future__ import annotations

import time
from collections.abc import Generator
from dataclasses import replace
from typing import Any

import numpy as np

from camplan.core import pool
from camplan.core.errors import ParameterError
from camplan.core.model.constraints import Constraints, Parametrisation, step_scale
from camplan.core.model.scenario import Scenario
from camplan.core.replay.choice import (
    CURRENT,
    GridSearch,
    ReplayChoice,
    ReplayPolish,
    Shares,
    ranked_words,
    why_worse,
)
from camplan.core.replay.data import ReplayData, mirrored
from camplan.core.replay.exact import replay
from camplan.core.replay.smooth import optimize_loss_steps
from camplan.core.replay.stages import CompassPass, GridSearched, Ranked, SearchStage
from camplan.core.search.compass import Pass, compass_search, halving
from camplan.core.solver.problem import Problem
from camplan.core.steps import mapped
from camplan.core.vision.views import optics_list, view_report

#: Replays the search on the mounting grid may spend after snapping (see
#: :func:`_grid_search`).
GRID_MAX_EVALS = 60


def _grid_search(param, cams, cur, score, grid_mm, max_evals, stopped):
    """A compass search on the mounting grid, from snapped ``cams`` scored ``cur``: each
    free coordinate one grid step either way (along the truss for a truss camera), then
    snapped again; a move is kept when it lowers ``score`` ((coverage holes, lost share,
    objective)), until a pass over the coordinates moves nothing or ``max_evals``
    replays are spent. Snapping after a search that ran off the grid can undo part of
    what it gained; this takes back what a grid step can. Returns (cameras, score,
    replays)."""
    scale = step_scale(param)

    def trial(at, q, sign, step):
        v = param.variables(at)
        v[q] += sign * step * scale[q]
        moved = param.snap(param.cameras(param.project(v)))
        if np.array_equal(moved, at):
            return None  # the step rounds back to where it is: no replay
        return moved, score(moved)

    from camplan.core.solver import run

    search = compass_search(cams, cur, len(param.variables(cams)), trial,
                            lambda s, c: s < c, (grid_mm,), max_evals, stopped)  # fmt: skip
    cur, cams, evals = run(search)
    return cams, cur, evals


#: How :func:`rank_and_polish` polishes the best ranked restart: the compass search on
#: the exact lost share, or the smoothed share's gradient descent.
REPLAY_METHODS = ("compass", "descent")


#: What the replay record keeps of every ranked layout: its restart (None: the solver's
#: own result, ranked too when its polish or its grid moved it off every restart's
#: layout; "plan": the plan's current layout), its E''' (mm), its coverage holes and its
#: lost share.
RANKED_KEYS = ("restart", "value", "coverage_holes", "lost_share")


def _truss_of(cons, cams) -> list | None:
    """The truss each camera hangs on (the nearest), or None without trusses."""
    if not cons.trusses:
        return None
    out = []
    for c in np.asarray(cams, float):
        d = [float(np.hypot(*(t.at(t.param(c[:2])) - c[:2]))) for t in cons.trusses]
        out.append(int(np.argmin(d)))
    return out


def _same_layout(a, b) -> bool:
    """The same cameras, in any order."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.shape != b.shape:
        return False
    return bool(np.array_equal(a[np.lexsort(a.T[::-1])], b[np.lexsort(b.T[::-1])]))


def rank_and_polish(*args, on_stage=None, **kwargs) -> ReplayChoice:
    """:func:`rank_and_polish_steps` run to its end, each stage it yields handed to
    ``on_stage`` (the same arguments otherwise)."""
    from camplan.core.solver import run

    return run(rank_and_polish_steps(*args, **kwargs), on_stage)


def rank_and_polish_steps(
    sc: Scenario | Problem,
    result,
    data: ReplayData,
    optics=None,
    constraints=None,
    max_evals: int = 300,
    step_mm: float = 200.0,
    min_step_mm: float = 10.0,
    polish: str = "compass",
    cancel=None,
    coverage_k: int = 1,
    mirror: bool = True,
    coverage_area=None,
    current=None,
    coverage_margin: float = 0.0,
) -> Generator[SearchStage, None, ReplayChoice]:
    """Rank the solver's restart candidates by replayed lost share (then E'''), and polish
    the best with a derivative-free compass search on the lost share.

    ``current``: the plan's layout as the user has it, (cameras (N, 3), optics), ranked
    too (``restart`` "plan") when it has the solve's camera count, the same fixed
    cameras and meets the mounting constraints; either way the choice records it
    (``ReplayChoice.current``) and whether the chosen layout replays worse than it, and
    why.

    The lost share is piecewise constant in the camera positions, so a gradient does not
    exist; the compass search tries +-step on every free coordinate (in the solver's own
    variables, so trusses, regions and spacing still hold), keeps any move that lowers
    (coverage holes, lost share, E'''), and halves the step when none does: a layout
    never opens a hole in the plan's coverage (at overlap ``coverage_k``) to lose fewer
    samples, and the ranking puts fewer holes first. ``polish="descent"``
    polishes the best instead by :func:`optimize_loss` (the smoothed share's gradient
    descent, within its trust region of the ranked layout). ``cancel`` (a
    threading.Event), once set, stops the ranking and the polish at the next replay or
    iteration: the best layout so far is returned, ``polish.cancelled`` True.
    A generator: it yields a record of :mod:`camplan.core.replay.stages` as the search goes
    (its ``cameras`` and ``optics``: the layout it is at, in the ranked restart's order)
    and returns the :class:`ReplayChoice`: a :class:`~camplan.core.replay.stages.Ranked` once
    the restarts are ranked, a
    :class:`~camplan.core.replay.stages.CompassPass` after every pass of the compass search over
    the coordinates, a :class:`~camplan.core.replay.stages.DescentStage` as each stage of the
    descent ends, and with a mounting grid a
    :class:`~camplan.core.replay.stages.GridSearched` once the search on it ends.

    ``mirror`` (default): the restarts are ranked on ``data``, and the polish (compass,
    descent, the grid's search) searches on its :func:`mirrored` samples, so that what a
    few logs happened to hold counts less than what the game makes likely; the stages'
    shares are of those samples. The result's ``lost_share`` and the polish record's
    ``lost_share_before``/``_after`` are of ``data`` as it is; the record says
    ``"mirrored"``, and gives the searched samples' shares under ``"searched"``.

    ``sc`` may be the solve's :class:`~camplan.core.solver.problem.Problem` (with the
    layout's optics): its scenario, optics, constraints and coverage requirement are then
    the search's, and those keywords are not given.
    """
    if polish not in REPLAY_METHODS:
        raise ParameterError("replay-method", f"{polish!r}: choose compass or descent")
    if isinstance(sc, Problem):
        problem = sc
        sc, optics, constraints = problem.scenario, list(problem.optics), problem.constraints
        coverage_k, coverage_area = problem.coverage, problem.coverage_area
        coverage_margin = problem.coverage_margin

    search = _Search(sc, result, data, optics, constraints, coverage_k, coverage_area,
                     coverage_margin, mirror, cancel)  # fmt: skip
    layouts = search.layouts()
    mine = search.current(current, layouts)
    ranked = search.rank(layouts)
    best = ranked[0]
    yield Ranked(layouts=len(ranked), lost_share=float(best["lost_share"]),
                 words=ranked_words(ranked), cameras=best["cameras"].copy(),
                 optics=tuple(best["optics"]))  # fmt: skip
    if polish == "descent":
        cams, lost, record = yield from search.descent(best)
    else:
        cams, lost, record = yield from search.compass(best, max_evals, step_mm, min_step_mm)
    return (yield from search.finish(best, ranked, mine, cams, lost, record))


class _Search:
    """One search on the replay (:func:`rank_and_polish_steps`): what it is asked, how a
    layout scores, and its steps: the layouts to rank, the plan's current one, the
    ranking, the compass search or the descent from the best, and the choice."""

    def __init__(self, sc, result, data, optics, constraints, coverage_k, coverage_area,
                 coverage_margin, mirror, cancel):  # fmt: skip
        self.sc, self.result, self.data = sc, result, data
        self.cons = constraints if constraints is not None else Constraints()
        self.n = n = len(result.cameras)
        self.opt = optics_list(result.optics if result.optics is not None else optics, n)
        self.coverage_k, self.coverage_area = coverage_k, coverage_area
        self.coverage_margin = coverage_margin
        self.mirror, self.cancel = mirror, cancel
        self.searched = mirrored(data) if mirror else data
        self.free = (~np.asarray(result.fixed, bool) if len(result.fixed) == n
                     else np.ones(n, bool))  # fmt: skip

    def report(self, cams, o):
        return view_report(self.sc, cams, o, self.coverage_k, self.coverage_area,
                           margin=self.coverage_margin)  # fmt: skip

    def score(self, cams, o, on=None):
        """(coverage holes, lost share, E''' objective) of ``cams`` with optics ``o`` (the
        lost share of the samples searched, or of ``on``): lower is better, in that order."""
        rep = self.report(cams, o)
        on = self.searched if on is None else on
        return len(rep.holes), replay(self.sc, cams, o, on).lost_share, rep.objective

    def stopped(self) -> bool:
        return self.cancel is not None and self.cancel.is_set()

    def layouts(self) -> list:
        """The layouts to rank: each restart's cameras with its own optics (in its
        cameras' order: the result's are in the written layout's order, and in a run that
        turns the cameras, the best's), and the solver's own result when its polish (or
        its grid) moved it off every restart's layout: what plain optimize writes is
        ranked too (restart None)."""
        result, n, opt = self.result, self.n, self.opt
        own = list(getattr(result, "candidate_optics", None) or [])
        layouts: list[tuple[int | str | None, Any, Any, list]] = [
            (k, cams, truss_of, optics_list(own[k], n) if k < len(own) and own[k] else opt)
            for k, (_f, cams, truss_of) in enumerate(result.candidates or [])
        ]
        if not any(_same_layout(cams, result.cameras) for _, cams, _, _ in layouts):
            layouts.append((None, result.cameras, result.truss_of, opt))
        return layouts

    def current(self, current, layouts: list) -> dict | None:
        """The plan's layout as the user has it (``current``: cameras, optics), recorded,
        and ranked too (appended to ``layouts``) where it can be."""
        if current is None:
            return None
        sc, result, n, cons = self.sc, self.result, self.n, self.cons
        cur_cams = sc.cameras_array(current[0])
        cur_opt = optics_list(list(current[1]), len(cur_cams))
        rep = self.report(cur_cams, cur_opt)
        mine: dict[str, Any] = {"value": float(rep.value), "coverage_holes": len(rep.holes),
               "lost_share": replay(sc, cur_cams, cur_opt, self.data).lost_share,
               "ranked": False, "why_not_ranked": None}  # fmt: skip
        fixed_now = np.asarray(result.fixed, bool)
        if len(cur_cams) != n:
            mine["why_not_ranked"] = f"it has {len(cur_cams)} cameras, the solve {n}"
        elif not np.allclose(cur_cams[fixed_now], result.cameras[fixed_now]):
            mine["why_not_ranked"] = "its fixed cameras are not the solve's"
        else:
            bad = cons.violations(cur_cams, free=~fixed_now)
            if bad:
                mine["why_not_ranked"] = f"it breaks a mounting constraint ({bad[0]})"
            elif not any(_same_layout(c, cur_cams) for _, c, _, _ in layouts):
                mine["ranked"] = True
                layouts.append((CURRENT, cur_cams, _truss_of(cons, cur_cams), cur_opt))
        return mine

    def rank(self, layouts: list) -> list[dict]:
        """The layouts replayed side by side on threads, in their order, then ranked:
        fewer coverage holes first, then the lost share, then the objective. A cancel
        starts no further layout; the first is always ranked."""
        sc, data = self.sc, self.data

        def ranked_one(layout) -> dict:
            k, cams, truss_of, o = layout
            rep = self.report(cams, o)
            return {
                "restart": k,
                "value": float(rep.value),
                "coverage_holes": len(rep.holes),
                "lost_share": replay(sc, cams, o, data).lost_share,
                "objective": float(rep.objective),
                "cameras": cams,
                "truss_of": truss_of,
                "optics": o,
            }

        asked = [0]

        def no_more() -> bool:
            asked[0] += 1
            return asked[0] > 1 and self.stopped()

        ranked: list[dict] = list(pool.ordered(ranked_one, layouts, stop=no_more))
        ranked.sort(key=lambda c: (c["coverage_holes"], c["lost_share"], c["objective"]))
        return ranked

    def assignment(self, best) -> list | None:
        """The truss each free camera of the best ranked layout hangs on (None without)."""
        if best["truss_of"] is not None and self.cons.trusses:
            return [best["truss_of"][i] for i in np.flatnonzero(self.free)]
        return None

    def descent(self, best):
        """The smoothed share's descent from the best ranked layout (a generator of its
        stages, returning (cameras, lost share, the polish record))."""
        got = yield from optimize_loss_steps(
            self.sc, best["cameras"].copy(), self.data, best["optics"], self.cons,
            fixed=~self.free, truss_of=best["truss_of"], cancel=self.cancel,
            coverage_k=self.coverage_k, mirror=self.mirror, coverage_area=self.coverage_area,
            coverage_margin=self.coverage_margin)  # fmt: skip
        return got.cameras, got.lost_share, ReplayPolish(
            method="descent", lost_share_before=float(got.before),
            lost_share_after=float(got.lost_share), stages=got.stages, fitted_every=got.every,
            elapsed_s=got.elapsed_s, cancelled=self.stopped())  # fmt: skip

    def compass(self, best, max_evals: int, step_mm: float, min_step_mm: float):
        """The compass search on the exact lost share from the best ranked layout (a
        generator of its passes, returning (cameras, lost share, the polish record))."""
        t0 = time.perf_counter()
        base, opt_best = best["cameras"].copy(), best["optics"]
        param = Parametrisation(base, self.free, self.cons, self.sc.search_range,
                                self.assignment(best))  # fmt: skip
        v = param.variables(base)
        cur = self.score(param.cameras(v), opt_best)
        start = cur
        scale = step_scale(param)

        def trial(at, q, sign, step):
            t = at.copy()
            t[q] += sign * step * scale[q]
            t = param.project(t)
            return t, self.score(param.cameras(t), opt_best)

        search = compass_search(v, cur, len(v), trial, lambda s, c: s < c,
                                halving(step_mm, min_step_mm), max_evals,
                                self.stopped)  # fmt: skip

        def said(event):  # every pass over the coordinates is said as the search goes
            if not isinstance(event, Pass):
                return None
            step, n_evals, at_score, at = event
            return CompassPass(step_mm=float(step), lost_share=float(at_score[1]),
                               evaluations=int(n_evals), max_evaluations=int(max_evals),
                               cameras=param.cameras(at), optics=tuple(opt_best))  # fmt: skip

        cur, v, evals = yield from mapped(search, said)
        return param.cameras(v), cur[1], ReplayPolish(
            method="compass", cancelled=self.stopped(), evaluations=evals,
            lost_share_before=float(start[1]), lost_share_after=float(cur[1]),
            elapsed_s=time.perf_counter() - t0)  # fmt: skip

    def finish(self, best, ranked, mine, cams, lost, record: ReplayPolish):
        """The chosen cameras as the solver hands out its own: snapped to the mounting
        grid (then searched on it, :func:`_grid_search`), fixed cameras first then by x
        and y, with the constraints that bind there. The lost share and E''' are those of
        these cameras. A generator (the grid search's stage), returning the choice."""
        from camplan.core.solver import camera_order, renumber

        sc, cons, free, opt_best = self.sc, self.cons, self.free, best["optics"]
        param = Parametrisation(cams, free, cons, sc.search_range, self.assignment(best))
        grid = None
        if cons.snap > 0:
            snapped = param.snap(cams)
            grid = {"grid_mm": float(cons.snap),
                    "objective_before": float(self.report(cams, opt_best).objective)}  # fmt: skip
            if not np.array_equal(snapped, cams):
                cur = self.score(snapped, opt_best)
                cams, after, evals = _grid_search(param, snapped, cur,
                                                  lambda c: self.score(c, opt_best), cons.snap,
                                                  GRID_MAX_EVALS, self.stopped)  # fmt: skip
                lost = after[1]
                gs = GridSearch(evaluations=evals, lost_share_snapped=float(cur[1]),
                                lost_share_after=float(lost))  # fmt: skip
                record = replace(record, snapped_mm=float(cons.snap),
                                 lost_share_after=float(lost), grid_search=gs)  # fmt: skip
                yield GridSearched(grid_mm=float(cons.snap), **gs.to_dict(),
                                   cameras=cams.copy(), optics=tuple(opt_best))  # fmt: skip
        active = param.active(param.variables(cams))
        order = camera_order(cams, int((~free).sum()))
        remap = {int(old): new for new, old in enumerate(order)}
        cams = cams[order]
        written = [opt_best[i] for i in order]
        rep = self.report(cams, written)
        if grid is not None:
            grid["objective_after"] = float(rep.objective)
        record = replace(record, mirrored=bool(self.mirror))
        if self.mirror:  # the searched samples' shares apart; the logs' own ones in the record
            searched = Shares(record.lost_share_before, record.lost_share_after)
            lost = replay(sc, cams, written, self.data).lost_share
            record = replace(record, searched=searched,
                             lost_share_before=float(best["lost_share"]),
                             lost_share_after=float(lost))  # fmt: skip
        if mine is not None:
            chosen = (len(rep.holes), float(lost))
            mine["chosen_coverage_holes"] = len(rep.holes)
            mine["worse"] = chosen > (mine["coverage_holes"], mine["lost_share"])
            mine["why"] = why_worse(mine, chosen, record) if mine["worse"] else None
        result = self.result
        before = self.score(result.cameras, self.opt, self.data)[:2]
        return ReplayChoice(
            cameras=cams,
            value=float(rep.value),
            lost_share=float(lost),
            before=dict(zip(("coverage_holes", "lost_share"), before), value=float(result.value)),
            ranked=[{k: c[k] for k in RANKED_KEYS} for c in ranked],
            polish=record,
            active=[renumber(a, remap) for a in active],
            optics=written,
            snapped=grid,
            current=mine,
        )
