"""The solve with real cameras: limited views and the coverage requirement, heights,
orientations, mounting constraints and robust figures, its restarts polished by a
compass search.
"""

from __future__ import annotations

import math
import time
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any

import numpy as np

from camplan.core.errors import ParameterError
from camplan.core.kernels.convention import optics_arrays
from camplan.core.model.camera import Orientation
from camplan.core.model.constraints import Finding, Parametrisation, step_scale
from camplan.core.search import descent
from camplan.core.search.compass import Move, compass_search
from camplan.core.solver.numbering import camera_order, renumber
from camplan.core.solver.records import Polish, Progress, Result, Robust, Snapped
from camplan.core.solver.restarts import (
    RestartBest,
    RestartOutcome,
    better_than,
    descend,
    drive_restarts,
    merge_restarts,
    progress_of,
    restart_optics,
    solver_threads,
)
from camplan.core.steps import mapped
from camplan.core.vision.risk import checked_value_and_gradient
from camplan.core.vision.views import (
    COVERAGE_WEIGHTS,
    REQUIRED_WEIGHT,
    SOLVER_SLACK_MM,
    STAGE_STEP_WEIGHT,
    Optic,
    ViewObjective,
    any_limited,
    view_report,
)

#: With real views, the best restarts are polished by a compass search (see :func:`compass_polish`).
POLISH_CANDIDATES = 2


POLISH_STEPS_MM = (400.0, 200.0, 100.0, 50.0, 25.0)


POLISH_MAX_EVALS = 400


#: Solver variables per degree of pitch, yaw or roll: a degree turns a camera's view at
#: 6 m by about 100 mm on the floor, so a unit of angle moves the view about as far as a
#: unit (mm) of position does.
ANGLE_UNITS = 100.0


ROBUST = ("n-1", "worst")


@dataclass(frozen=True)
class PoseOptions:
    """Which angles of the free cameras are optimised with their positions, and within
    which ranges (degrees; ``yaw_range`` None: free)."""

    roll: bool = False
    pitch_range: tuple = (-35.0, 35.0)
    yaw_range: tuple | None = None

    def __post_init__(self):
        lo, hi = (float(v) for v in self.pitch_range)
        if not (-89.0 < lo <= hi < 89.0):
            raise ParameterError(
                "pitch-range", f"{lo:g},{hi:g} must be MIN <= MAX strictly within -89..89 deg"
            )
        object.__setattr__(self, "pitch_range", (lo, hi))
        if self.yaw_range is not None:
            ylo, yhi = (float(v) for v in self.yaw_range)
            if not (math.isfinite(ylo) and math.isfinite(yhi) and ylo <= yhi):
                raise ParameterError("yaw-range", f"{ylo:g},{yhi:g} must be MIN <= MAX")
            object.__setattr__(self, "yaw_range", (ylo, yhi))

    @property
    def names(self) -> tuple:
        return ("pitch", "yaw", "roll") if self.roll else ("pitch", "yaw")

    def to_dict(self) -> dict:
        return {
            "roll": self.roll,
            "pitch_range": list(self.pitch_range),
            "yaw_range": None if self.yaw_range is None else list(self.yaw_range),
        }


class _PoseParam:
    """A :class:`Parametrisation` of positions followed by the free cameras' angles (in
    :data:`ANGLE_UNITS` per degree), from their given orientations."""

    def __init__(self, param: Parametrisation, optics: list, pose: PoseOptions):
        self.param = param
        self.pose = pose
        self.optics = list(optics)
        self.m = param.size
        self.angle_of = [(int(i), name) for i in param.free_idx for name in pose.names]
        lo, hi = [], []
        for _, name in self.angle_of:
            if name == "yaw":
                r = pose.yaw_range
                lo.append(-np.inf if r is None else r[0] * ANGLE_UNITS)
                hi.append(np.inf if r is None else r[1] * ANGLE_UNITS)
            else:  # pitch and roll share the range
                lo.append(pose.pitch_range[0] * ANGLE_UNITS)
                hi.append(pose.pitch_range[1] * ANGLE_UNITS)
        self.lo = np.concatenate([param.lo, lo])
        self.hi = np.concatenate([param.hi, hi])
        self.slots = list(param.slots) + self.angle_of
        self.truss_of = param.truss_of
        self.base = param.base

    @property
    def size(self) -> int:
        return len(self.slots)

    def truss(self, i):
        return self.param.truss(i)

    def cameras(self, v):
        return self.param.cameras(v[: self.m])

    def optics_of(self, v) -> list:
        out = list(self.optics)
        angles: dict = {}
        for (i, name), val in zip(self.angle_of, v[self.m :]):
            angles.setdefault(i, {})[name] = float(val) / ANGLE_UNITS
        for i, a in angles.items():
            o = out[i]
            d = o.orientation.to_dict()
            d.update(a)
            out[i] = Optic(o.lens, Orientation(**d))
        return out

    def variables(self, cams, optics=None):
        optics = self.optics if optics is None else optics
        ang = [getattr(optics[i].orientation, name) * ANGLE_UNITS for i, name in self.angle_of]
        ang = np.clip(np.array(ang, dtype=float), self.lo[self.m :], self.hi[self.m :])
        return np.concatenate([self.param.variables(cams), ang])

    def random(self, rng):
        return np.concatenate([self.param.random(rng), self.variables(self.base)[self.m :]])

    def project(self, v):
        return np.concatenate(
            [
                self.param.project(v[: self.m]),
                np.clip(v[self.m :], self.lo[self.m :], self.hi[self.m :]),
            ]
        )

    def gradient(self, g_xyz, g_angles):
        """Variables' gradient from the gradient by x, y, z (N, 3) and by the angles
        (N, 3: pitch, yaw, roll, per degree)."""
        k = {"pitch": 0, "yaw": 1, "roll": 2}
        ga = [g_angles[i, k[name]] / ANGLE_UNITS for i, name in self.angle_of]
        return np.concatenate([self.param.gradient(g_xyz), ga])

    def active(self, v):
        out = self.param.active(v[: self.m])
        for (i, name), val, lo, hi in zip(
            self.angle_of, v[self.m :], self.lo[self.m :], self.hi[self.m :]
        ):
            if val <= lo or val >= hi:
                out.append(Finding("angle-limit", i, measure=val / ANGLE_UNITS, detail=name))
        return out

    def snap(self, cams):
        return self.param.snap(cams)


class _Lie:
    """A :class:`Parametrisation` whose cameras keep the optics one restart chose for
    them (each free camera's sensor as given or turned a quarter: see :func:`_lies`);
    everything else is the parametrisation's."""

    def __init__(self, param: Parametrisation, optics: list):
        self.param = param
        self.lie_optics = list(optics)

    def __getattr__(self, name):
        return getattr(self.param, name)

    def optics_of(self, v) -> list:
        return list(self.lie_optics)


def _turnable(o: Optic) -> bool:
    """Whether turning the camera's sensor a quarter changes what it sees: a lens whose
    image is not square."""
    if o.lens is None:
        return False
    tu, tv = o.lens.tan_half
    return abs(tu - tv) > 1e-9 * max(tu, tv)


def _quarter_turned(o: Optic, pose: PoseOptions | None) -> Optic | None:
    """``o`` with its yaw a quarter turn on (the image's long side the other way), in
    (-90, 90] for a camera that looks straight down (a half turn sees the same), else in
    (-180, 180]; None when the yaw range of ``pose`` holds neither quarter turn."""
    r = o.orientation
    fold = 180.0 if r.is_down else 360.0  # the turn that sees the same
    for step in (90.0, -90.0):
        yaw = (r.yaw + step) % fold
        if yaw > fold / 2:
            yaw -= fold
        if pose is not None and pose.yaw_range is not None:
            lo, hi = pose.yaw_range
            k = math.ceil((lo - yaw) / fold)  # the first turn of it at or above lo
            yaw += k * fold
            if yaw > hi:
                continue
        return Optic(o.lens, Orientation(r.pitch, yaw, r.roll))
    return None


def _lies(optics: list, free: np.ndarray, pose, r: int, tile) -> list:
    """The optics restart ``r`` starts from: which way each free camera's sensor lies
    (the image's long side as given, or a quarter turn on), a choice the solver makes
    rather than a default the user must know to change. Restarts 0, 4, 8, ... keep the
    plan's; 6, 14, ... turn every camera; the others lay each long side along the tiles
    of ``tile`` (the tiles' width and height, mm: those of the restart's tiled start, or
    of the coverage tiling of the field). Cameras whose image is square, and fixed
    cameras, are never turned."""
    out = list(optics)
    turn = [int(i) for i in np.flatnonzero(free) if _turnable(optics[int(i)])]
    if not turn or r % 4 == 0:
        return out
    if r % 8 == 6:
        picks = [True] * len(turn)
    else:
        tw, th = tile
        picks = []
        for i in turn:
            o = optics[i]
            tu, tv = o.lens.tan_half
            U, V, _ = o.orientation.axes()
            long = U if tu >= tv else V
            picks.append((abs(long[0]) >= abs(long[1])) != (tw >= th))
    for i, pick in zip(turn, picks):
        if pick:
            out[i] = _quarter_turned(optics[i], pose) or optics[i]
    return out


def _angle_gradient(optics: list, ga: np.ndarray) -> np.ndarray:
    """(N, 3) gradient by pitch, yaw, roll (per degree) from the gradient by the axes."""
    out = np.zeros((len(optics), 3))
    for i, o in enumerate(optics):
        if o.lens is not None:
            out[i] = np.einsum("kac,ac->k", o.orientation.axes_jacobian(), ga[i].reshape(3, 3))
    return out


class _GeneralObjective:
    """The objective over a :class:`Parametrisation` (or its :class:`_PoseParam`): plain
    E''' or E''' with real views; with ``robust``, the mean ("n-1") or the largest
    ("worst") of it over the intact layout and every layout with one camera removed.

    ``view`` prices the intact layout's coverage at its weight (a stage of the solver's
    continuation, see :data:`camplan.core.vision.views.COVERAGE_WEIGHTS`); a layout with a
    camera removed is allowed holes and keeps the lightest price. :meth:`final` gives an
    evaluated point's objective at the requirement's own price and whether it has holes.
    ``barrier``: a layout of the intact cameras with holes is worth inf (:meth:`value`),
    so that a search from a layout without holes stays without them.
    """

    def __init__(self, sc, param, view, robust=None, optics=None, coverage=1, area=None,
                 barrier=False):  # fmt: skip
        self.sc = sc
        self.param = param
        self.view = view
        self.robust = robust
        self.barrier = barrier
        self.pose = isinstance(param, _PoseParam)
        self.evaluations = 0
        self.parts: list = []  # the last evaluation's (intact, each failure) objectives
        self._memo: OrderedDict = OrderedDict()  # v -> (intact E''', intact short, parts)
        self._memo_required: OrderedDict = OrderedDict()  # v -> intact at REQUIRED_WEIGHT
        self._required = None
        self.optics, self.coverage, self.area = optics, coverage, area
        n = len(param.base)
        self.subsets = [np.arange(n)]
        if robust is not None and n >= 2:
            self.subsets += [np.delete(np.arange(n), i) for i in range(n)]
        self.views = [view] * len(self.subsets)
        if view is not None and len(self.subsets) > 1:
            self.views = [view]
            self.views += [
                ViewObjective(
                    sc,
                    [optics[j] for j in keep],
                    coverage,
                    area,
                    weight=COVERAGE_WEIGHTS[0],
                    margin=view.margin,
                )  # fmt: skip
                for keep in self.subsets[1:]
            ]

    def full(self, v):
        return self.param.cameras(v)

    def optics_of(self, v):
        return self.param.optics_of(v) if self.pose else None

    def chosen_optics(self, v):
        """The optics at ``v``: those the pose gives, or those a restart chose
        (:class:`_Lie`), else None (the solve's own)."""
        return restart_optics(self.param, v)

    def _one(self, q, cams, optics, want_grad):
        """(objective, gradient (n, 3), gradient by the axes (n, 9), E''', short)."""
        keep = self.subsets[q]
        sub = cams[keep]
        view = self.views[q]
        n = len(cams)
        g = np.zeros((n, 3))
        ga = np.zeros((n, 9))
        if view is None:
            f, gs = checked_value_and_gradient(self.sc, sub)
            g[keep] = gs
            return float(f), g, ga, float(f), 0.0
        if optics is None:
            U, V, AX = (a for a in view.arrays[:3])
        else:
            U, V, AX = optics_arrays([optics[j] for j in keep])[:3]
        r = view.with_axes(sub, U, V, AX, want_grad=want_grad)
        g[keep] = np.column_stack([r[2], r[3], r[4]])
        ga[keep] = r[6]
        return float(r[1]), g, ga, float(r[0]), float(r[5])

    def _remember(self, v, res) -> None:
        self._memo[np.asarray(v, float).tobytes()] = (res[0][3], res[0][4], [r[0] for r in res])
        while len(self._memo) > 32:
            self._memo.popitem(last=False)

    def final(self, v) -> tuple[float, bool]:
        """(the objective at the requirement's own price, whether the intact layout has
        holes) of ``v``: from the evaluation at v when there was one (a layout without
        holes costs its E''' at any price), else evaluated at that price."""
        key = np.asarray(v, float).tobytes()
        got = self._memo.get(key)
        if got is None:
            self.value(v)
            got = self._memo[key]
        risk, short, parts = got
        if self.view is None:
            return _combine(parts, self.robust), False
        if short == 0.0 or self.view.at_required:
            intact = risk if short == 0.0 else parts[0]
            return _combine([intact] + parts[1:], self.robust), short > 0.0
        req = self._memo_required.get(key)
        if req is None:
            if self._required is None:
                self._required = _GeneralObjective(
                    self.sc, self.param, self.view.at(REQUIRED_WEIGHT), self.robust,
                    self.optics, self.coverage, self.area)  # fmt: skip
            self._required.value(v)
            self.evaluations += 1
            req = self._memo_required[key] = self._required.parts[0]
            while len(self._memo_required) > 32:
                self._memo_required.popitem(last=False)
        return _combine([req] + parts[1:], self.robust), True

    def risk(self, v) -> float:
        """The intact layout's E''' (over the points it sees) at an evaluated ``v``."""
        key = np.asarray(v, float).tobytes()
        if key not in self._memo:
            self.value(v)
        return self._memo[key][0]

    def value(self, v) -> float:
        """The objective alone (no gradient); inf for holes behind a ``barrier``."""
        self.evaluations += 1
        cams = self.param.cameras(v)
        optics = self.optics_of(v)
        res = [self._one(q, cams, optics, False) for q in range(len(self.subsets))]
        self._remember(v, res)
        parts = [r[0] for r in res]
        self.parts = parts
        if self.barrier and res[0][4] > 0.0:
            return math.inf
        return _combine(parts, self.robust)

    def __call__(self, v):
        self.evaluations += 1
        cams = self.param.cameras(v)
        optics = self.optics_of(v)
        res = [self._one(q, cams, optics, True) for q in range(len(self.subsets))]
        self._remember(v, res)
        parts = [r[0] for r in res]
        self.parts = parts
        if self.robust == "worst" and len(res) > 1:
            # The descent follows a smooth maximum (log-sum-exp, see _combine); its
            # gradient weighs each part's by its softmax weight.
            f = _combine(parts, self.robust)
            w = _softmax_weights(parts)
            g = sum(wk * r[1] for wk, r in zip(w, res))
            ga = sum(wk * r[2] for wk, r in zip(w, res))
        else:
            f = _combine(parts, self.robust)
            g = sum(r[1] for r in res) / len(res)
            ga = sum(r[2] for r in res) / len(res)
        if self.pose:
            return float(f), self.param.gradient(g, _angle_gradient(optics, ga))
        return float(f), self.param.gradient(g)


#: The smooth maximum of "worst": log-sum-exp at a temperature of this share of the
#: largest part; it lies within temperature * log(N + 1) above the true maximum.
WORST_TEMPERATURE = 0.01


def _combine(parts: list, robust) -> float:
    """The robust objective the solver minimises: the mean ("n-1"), or a smooth maximum
    ("worst"; the reported figure is the true maximum, :func:`_robust_figure`)."""
    if robust == "worst" and len(parts) > 1:
        p = np.asarray(parts, float)
        m = float(p.max())
        tau = WORST_TEMPERATURE * max(abs(m), 1e-9)
        return m + tau * float(np.log(np.exp((p - m) / tau).sum()))
    return float(sum(parts) / len(parts))


def _robust_figure(parts: list, robust) -> float:
    """What the robust mode reports: the mean, or the largest of the parts."""
    return float(max(parts)) if robust == "worst" else float(sum(parts) / len(parts))


def _softmax_weights(parts: list) -> np.ndarray:
    p = np.asarray(parts, float)
    m = float(p.max())
    tau = WORST_TEMPERATURE * max(abs(m), 1e-9)
    e = np.exp((p - m) / tau)
    return e / e.sum()


def _assignment(rng, cons, n_free):
    """Which allowed truss piece each free camera hangs on: every piece once while cameras
    last, the rest at random weighted by piece length.

    A truss cut by a forbidden zone has a piece on each side of it; a camera stays on its
    piece during a descent (its t is bounded by the piece's ends), so it never enters the
    zone, and the restarts try the different pieces.
    """
    if not cons.trusses:
        return None
    pieces = cons.pieces()
    L = len(pieces)
    w = np.array([max((b - a) * cons.trusses[k].length, 1e-9) for k, a, b in pieces])
    first = list(rng.permutation(L))[:n_free]
    rest = list(rng.choice(L, size=max(0, n_free - L), p=w / w.sum()))
    out = [pieces[int(a)] for a in first + rest]
    rng.shuffle(out)
    return out


def _tiling(sc, n: int, k: int = 1) -> tuple[float, float]:
    """The width and height (mm) of the tiles of a coverage-aware tiling of the raster
    area for n cameras and coverage k: n // k tiles, closest to square."""
    w = sc.raster.xmax - sc.raster.xmin
    h = sc.raster.ymax - sc.raster.ymin
    k = max(1, min(int(k), n))
    tiles = max(1, n // k)

    def score(cols: int) -> float:
        rows = -(-tiles // cols)
        return abs(math.log((w / cols) / (h / rows))) + 0.25 * (cols * rows - tiles)

    cols = min(range(1, tiles + 1), key=score)
    rows = -(-tiles // cols)
    return w / cols, h / rows


def _tiled_start(rng, sc, n: int, k: int = 1) -> tuple[np.ndarray, tuple[float, float]]:
    """(n, 2) positions drawn from a coverage-aware tiling of the raster area, and the
    tiles' width and height (mm).

    With coverage k, every point must be seen by k cameras: the area is split into
    cols x rows = n // k tiles, closest to square, and each tile's centre gets k cameras
    (the n % k left over go to tiles drawn at random), so that a start already sees
    everything k times when the views are as large as the tiles. Each camera is jittered
    by up to 15 % of a tile; the order is random.
    """
    xmin, xmax, ymin, ymax = sc.raster.xmin, sc.raster.xmax, sc.raster.ymin, sc.raster.ymax
    w, h = xmax - xmin, ymax - ymin
    k = max(1, min(int(k), n))
    tiles = n // k
    tw, th = _tiling(sc, n, k)
    cols, rows = round(w / tw), round(h / th)
    centres = np.array(
        [[xmin + tw * (i + 0.5), ymin + th * (j + 0.5)] for j in range(rows) for i in range(cols)]
    )
    pick = list(rng.permutation(len(centres))[:tiles]) * k
    pick += list(rng.choice(len(centres), size=n - len(pick)))
    pick = rng.permutation(np.array(pick, dtype=np.int64))
    jitter = rng.uniform(-0.15, 0.15, (n, 2)) * [tw, th]
    return centres[pick] + jitter, (tw, th)


def compass_polish(value, param, v, f, steps_mm, max_evals, cancel):
    """Compass search from v (objective f): tries +-step on every variable in turn (in the
    parametrisation's own variables, so trusses, regions and spacing hold; a truss
    coordinate moves by step mm along its truss), keeps the first move that lowers the
    objective, and goes to the next smaller step when none does.

    With real views and coverage k > 1 a descent can stop where two cameras pull the same
    camera over holes on either side of it; moving another camera first frees it, which
    the gradient of the hole penalty (on the nearest camera only) does not see and single
    moves do. Yields (evaluations, f, v) after each improvement; returns (f, v, evaluations).
    """
    scale = step_scale(param)

    def trial(v, q, sign, step):
        t = v.copy()
        t[q] = float(np.clip(t[q] + sign * step * scale[q], param.lo[q], param.hi[q]))
        t = param.project(t)
        return t, value(t)

    search = compass_search(
        v, f, len(v), trial, lambda s, cur: s < cur - 1e-12 * max(abs(cur), 1.0), steps_mm,
        max_evals, None if cancel is None else cancel.is_set,
    )  # fmt: skip
    return (yield from mapped(search, lambda event: event if isinstance(event, Move) else None))


def _nearest_pieces(cons, xy):
    """For trusses: the allowed piece nearest to each start position (else None)."""
    if not cons.trusses:
        return None
    out = []
    for p in xy:
        best = None
        for k, a, b in cons.pieces():
            t = cons.trusses[k]
            q = t.at(float(np.clip(t.param(p), a, b)))
            d = float(np.hypot(*(q - p)))
            if best is None or d < best[0]:
                best = (d, (k, a, b))
        out.append(best[1])
    return out


def solve_general(
    sc,
    n_cameras,
    seed,
    restarts,
    fixed_c,
    rtol,
    max_iter,
    cancel,
    optics,
    coverage,
    constraints,
    coverage_area,
    pose=None,
    robust=None,
    margin=0.0,
    turns=False,
):

    t0 = time.perf_counter()
    solve = _GeneralSolve(sc, n_cameras, seed, fixed_c, rtol, max_iter, optics, coverage,
                          constraints, coverage_area, pose, robust, margin, turns)  # fmt: skip
    n_restarts = restarts if solve.n_free else 1
    drive = drive_restarts(solve.restart, n_restarts, cancel, solver_threads(n_restarts))
    book = yield from progress_of(drive, restarts, {})
    merged = merge_restarts(book)
    cancelled = merged.cancelled or (cancel is not None and cancel.is_set())
    best, polish, cancelled = yield from solve.polish(merged, restarts, cancel, cancelled)
    return solve.result(merged, best, polish, cancelled, t0)


class _GeneralSolve:
    """A solve with real cameras (views, constraints, orientations, robust figures): its
    fields are what it is asked and what follows from it (the base layout, the free
    cameras, the view objective, the coverage stages); its methods are its steps, a
    restart (:meth:`restart`), the polish of the best restarts (:meth:`polish`) and the
    result (:meth:`result`)."""

    def __init__(self, sc, n_cameras, seed, fixed_c, rtol, max_iter, optics, coverage,
                 constraints, coverage_area, pose, robust, margin, turns):  # fmt: skip
        self.sc, self.seed, self.rtol, self.max_iter = sc, seed, rtol, max_iter
        self.optics, self.coverage, self.constraints = optics, coverage, constraints
        self.coverage_area, self.pose, self.robust = coverage_area, pose, robust
        self.margin, self.turns = margin, turns
        self.k = k = fixed_c.shape[0]
        self.sr = sr = sc.search_range
        self.n_free = n_free = n_cameras - k
        zdef = sc.model.camera_height
        if constraints.height_range:
            zdef = float(np.clip(zdef, *constraints.height_range))
        self.base = np.vstack([fixed_c, np.column_stack([np.zeros((n_free, 2)),
                                                          np.full(n_free, zdef)])])  # fmt: skip
        self.free = np.arange(n_cameras) >= k
        self.view = None
        if any_limited(optics):  # a little further inside than asked: see SOLVER_SLACK_MM
            self.view = ViewObjective(sc, optics, coverage, coverage_area,
                                      margin=margin + SOLVER_SLACK_MM)  # fmt: skip
        self.initial_move = 0.1 * max(min(sr.xmax - sr.xmin, sr.ymax - sr.ymin), 1.0)
        self.stages = COVERAGE_WEIGHTS if self.view is not None else (REQUIRED_WEIGHT,)

    def restart(self, r, book, halt):
        """Restart r: yields a RestartStep per iteration; returns its RestartOutcome."""
        sc, n_free, optics, free, pose = self.sc, self.n_free, self.optics, self.free, self.pose
        turns, view, base, constraints = self.turns, self.view, self.base, self.constraints
        sr, stages, robust, coverage = self.sr, self.stages, self.robust, self.coverage
        coverage_area, rtol, max_iter = self.coverage_area, self.rtol, self.max_iter
        initial_move, seed = self.initial_move, self.seed
        rng = np.random.default_rng([seed, r])

        def with_lie(param, tile=None):
            """The parametrisation with this restart's optics (see _lies), and them."""
            tile = tile or _tiling(sc, max(n_free, 1), coverage)
            r_optics = _lies(optics, free, pose, r, tile) if turns else optics
            if pose is not None:
                return _PoseParam(param, r_optics, pose), r_optics
            if any(a is not b for a, b in zip(r_optics, optics)):
                return _Lie(param, r_optics), r_optics
            return param, optics

        if view is not None and n_free and r % 2 == 1:
            # Every other restart starts from a jittered tiling of the field, so that some
            # starts already see everything: with real lenses, uniform random starts
            # often begin (and end) in a basin with holes.
            xy, tile = _tiled_start(rng, sc, n_free, coverage if (r // 2) % 2 == 0 else 1)
            param = Parametrisation(base, free, constraints, sr, _nearest_pieces(constraints, xy))
            param, r_optics = with_lie(param, tile)
            start = param.base.copy()
            start[free, :2] = xy
            v0 = param.project(param.variables(start))
        else:
            assignment = _assignment(rng, constraints, n_free)
            param = Parametrisation(base, free, constraints, sr, assignment)
            param, r_optics = with_lie(param)
            v0 = param.random(rng) if n_free else np.empty(0)
        r_view = view if view is None or r_optics is optics else view.with_optics(r_optics)
        v = v0
        local: RestartBest | None = None  # the best of this restart's layouts
        history_r: list = []
        it_r = evals = 0  # iterations and evaluations of this restart, over its stages
        cancelled = False
        fun = None
        f, holes = math.inf, True
        # The continuation (views.COVERAGE_WEIGHTS): a descent at each price of the
        # coverage requirement in turn while the layout still has holes. Every figure
        # reported is at the requirement's own price (fun.final).
        for weight in stages:
            stage_view = None if r_view is None else r_view.at(weight, STAGE_STEP_WEIGHT)
            fun = _GeneralObjective(sc, param, stage_view, robust, r_optics, coverage,
                                    coverage_area)  # fmt: skip
            fun(v)
            f, holes = fun.final(v)
            if n_free:
                # The size of a first step: trusses are parametrised on [0, 1].
                move = initial_move if not constraints.trusses else 0.1
                gen = descent.fletcher_reeves(
                    fun,
                    v,
                    param.lo,
                    param.hi,
                    rtol,
                    max_iter,
                    move,
                    project=param.project if constraints.projects else None,
                )

                def step(item, fun=fun):  # every figure at the requirement's own price
                    f, holes = fun.final(item.point)
                    return f, item.point, holes

                def end(value, fun=fun):
                    f, holes = fun.final(value[1])
                    return f, value[1], holes

                f, v, holes, it_r, local, cancelled = yield from descend(
                    gen,
                    r,
                    it_r,
                    local,
                    param,
                    history_r,
                    halt,
                    step,
                    end,
                    param.cameras,
                    lambda fun=fun, spent=evals: spent + fun.evaluations,
                )
            evals += fun.evaluations
            if cancelled or not holes:
                break
            if robust is None:
                ref = book.before(r)
                if local is not None and better_than(local.holes, local.f, ref):
                    ref = local
                if ref is not None and not ref.holes and fun.risk(v) >= ref.f:
                    break  # its E''' alone, holes unseen, is no better than a layout without
        if not cancelled and better_than(holes, f, local):
            local = RestartBest(f, v.copy(), param, holes)
        if local is None:
            local = RestartBest(f, v.copy(), param, holes)
        return RestartOutcome(
            cancelled, local, history_r, it_r, evals, float(f),
            (float(f), param.cameras(v), list(param.truss_of)), holes=bool(holes),
            optics=fun.chosen_optics(v) if fun is not None else None)  # fmt: skip

    def polish(self, merged, restarts: int, cancel, cancelled: bool):
        """The compass polish of the best restarts (real views, or a robust objective): a
        generator of its progress, returning (the best, the polish record or None,
        whether it was cancelled)."""
        sc, n_free, optics, free, pose = self.sc, self.n_free, self.optics, self.free, self.pose
        view, constraints, sr, robust = self.view, self.constraints, self.sr, self.robust
        coverage, coverage_area = self.coverage, self.coverage_area
        best = merged.best
        evaluations, done = merged.evaluations, len(merged.ended)
        candidates = [out.candidate for out in merged.ended]
        restart_holes = [out.holes for out in merged.ended]
        cand_optics = [out.optics for out in merged.ended]
        polish = None
        if not ((view is not None or robust is not None) and n_free and not cancelled
                and candidates):  # fmt: skip
            return best, polish, cancelled
        polish = {"candidates": 0, "evaluations": 0, "before": float(best.f)}
        # Layouts without holes first (coverage is a requirement), then by objective.
        top = sorted(range(len(candidates)),
                     key=lambda i: (restart_holes[i], candidates[i][0]))  # fmt: skip
        for ci in top[:POLISH_CANDIDATES]:
            f0, cams0, truss0 = candidates[ci]
            assignment = None
            if constraints.trusses:
                assignment = [truss0[i] for i in np.flatnonzero(free)]
            pp: Any = Parametrisation(cams0, free, constraints, sr, assignment)
            start_optics = cand_optics[ci] or optics
            pview = view
            if pose is not None:
                pp = _PoseParam(pp, start_optics, pose)
            elif start_optics is not optics:  # the sensors as that restart laid them
                pp = _Lie(pp, start_optics)
                pview = None if view is None else view.with_optics(start_optics)
            # From a layout without holes the search stays without them (a barrier).
            pfun = _GeneralObjective(sc, pp, pview, robust, start_optics, coverage,
                                     coverage_area, barrier=not restart_holes[ci])  # fmt: skip
            gen = compass_polish(pfun.value, pp, pp.variables(cams0), f0, POLISH_STEPS_MM,
                           POLISH_MAX_EVALS, cancel)  # fmt: skip
            holes = restart_holes[ci]

            def moved(item, pp=pp, pfun=pfun):
                """A move of the compass search: the best kept, said as Progress."""
                nonlocal best, holes
                e, f, v = item
                f, holes = pfun.final(v)
                if better_than(holes, f, best):
                    best = RestartBest(f, v.copy(), pp, holes)
                return Progress(restarts - 1, restarts, e, f, best.f, pp.cameras(v),
                                best.param.cameras(best.v),
                                evaluations + polish["evaluations"] + e,
                                restart_optics(best.param, best.v), done)  # fmt: skip

            f, v, e = yield from mapped(gen, moved)
            if e:
                f, holes = pfun.final(v)
            if better_than(holes, f, best):
                best = RestartBest(f, v.copy(), pp, holes)
            polish["candidates"] += 1
            polish["evaluations"] += e
            if cancel is not None and cancel.is_set():
                cancelled = True
                break
        polish["after"] = float(best.f)
        return best, polish, cancelled

    def result(self, merged, best, polish, cancelled: bool, t0: float) -> Result:
        """The solve's Result: the best layout snapped, ordered as written, scored once."""
        sc, optics, free, view = self.sc, self.optics, self.free, self.view
        constraints, robust, coverage = self.constraints, self.robust, self.coverage
        coverage_area, seed, k, margin = self.coverage_area, self.seed, self.k, self.margin
        history, iterations = merged.history, merged.iterations
        evaluations = merged.evaluations + (polish["evaluations"] if polish else 0)
        restart_values = [out.f for out in merged.ended]
        restart_holes = [out.holes for out in merged.ended]
        candidates = [out.candidate for out in merged.ended]
        cand_optics = [out.optics for out in merged.ended]
        done = len(merged.ended)
        f_best, v_best, param, _ = best
        cams = param.cameras(v_best)
        active = param.active(v_best)
        final_optics = restart_optics(param, v_best) or optics
        snapped_before = None
        if constraints.snap > 0:
            snapped_before = float(f_best)
            cams = param.snap(cams)
            if isinstance(param, _PoseParam):
                active = param.active(param.variables(cams, final_optics))
            else:
                active = param.active(param.variables(cams))
        robust_info = None
        if robust is not None:
            # reported at the plan's own margin, as the result is scored (no solver slack)
            shown = None if view is None else ViewObjective(
                sc, final_optics, coverage, coverage_area, margin=margin)  # fmt: skip
            rfun = _GeneralObjective(sc, param, shown, robust, final_optics, coverage,
                                     coverage_area)  # fmt: skip
            v_end = param.variables(cams, final_optics) if isinstance(param, _PoseParam) else (
                param.variables(cams))  # fmt: skip
            rfun.value(v_end)
            robust_value = _robust_figure(rfun.parts, robust)
            order0 = camera_order(cams, k)
            robust_info = Robust(
                mode=robust,
                value=float(robust_value),
                intact=float(rfun.parts[0]),
                # the objective with camera i (in the layout's order) removed
                failures=tuple(float(rfun.parts[1 + int(old)]) for old in order0),
            )
        order = camera_order(cams, k)
        cams = cams[order]
        written_optics = [final_optics[i] for i in order]
        # scored once, in the order written: the layout made of this result takes this report
        rep = view_report(sc, cams, written_optics, coverage, coverage_area, margin=margin)
        truss_of = [param.truss_of[i] for i in order]
        remap = {int(old): new for new, old in enumerate(order)}
        active = [renumber(a, remap) for a in active]
        violations = constraints.violations(cams, truss_of, free=free[order])
        snapped = None
        if snapped_before is not None:
            snapped = Snapped(float(constraints.snap), snapped_before, float(rep.objective))
        return Result(
            cameras=cams,
            value=float(rep.value),
            fixed=~free,
            seed=int(seed),
            restarts=done,
            iterations=iterations,
            evaluations=evaluations,
            elapsed_s=time.perf_counter() - t0,
            history=history,
            restart_values=restart_values,
            candidates=candidates,
            candidate_optics=[co if co is not None else optics for co in cand_optics],
            cancelled=cancelled,
            objective=float(rep.objective),
            active=active,
            violations=violations,
            truss_of=truss_of,
            snapped=snapped,
            optics=written_optics,
            polish=None if polish is None else Polish(**polish),
            robust=robust_info,
            restart_holes=restart_holes if view is not None else [],
            coverage=None
            if view is None
            else {
                "k": int(coverage),
                "share": float(rep.share),
                "met": bool(rep.met),
                "hole_count": int(len(rep.holes)),
            },  # fmt: skip
            report=rep,
        )
