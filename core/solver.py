"""Fletcher-Reeves conjugate gradient over camera positions, with multi-start (Sect. 4.2).

The solver is a plain generator, :func:`solve`, that yields a :class:`Progress`
record after every iteration and returns a :class:`Result`; every yield is a
progress report, a partial result and a cancellation point. :func:`optimize`
runs it to the end. :func:`sweep` solves for a range of camera counts and fits
E''' = a exp(-b N) (Fig. 12).

Stopping rule ("repeat while E''' decreases"): a restart ends when the
relative decrease of E''' over an iteration stays below ``rtol`` (default
1e-6) for three iterations in a row, when the projected gradient vanishes, when
a line search along steepest descent finds no decrease, or after ``max_iter``
iterations.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from collections import OrderedDict
from collections.abc import Generator, Iterable
from dataclasses import dataclass, field
from typing import Any, ClassVar, NamedTuple, TypeVar

import numpy as np

from camplan.core import _pool
from camplan.core.errors import ParameterError
from camplan.core.kernels import occlusion as _kernels
from camplan.core.kernels.convention import columns, optics_arrays
from camplan.core.model.camera import Orientation
from camplan.core.model.constraints import Constraints, Finding, Parametrisation, step_scale
from camplan.core.model.parameters import MAX_CAMERAS, check_camera_height
from camplan.core.model.scenario import Scenario
from camplan.core.search import descent
from camplan.core.search.compass import compass_search
from camplan.core.validate import DEFAULT_RESTARTS, MAX_RESTARTS, MAX_SEED, coverage_k, whole  # noqa: F401  (DEFAULT_RESTARTS: its old home)
from camplan.core.vision.risk import _value_and_gradient
from camplan.core.vision.views import (
    COVERAGE_WEIGHTS,
    REQUIRED_WEIGHT,
    SOLVER_SLACK_MM,
    STAGE_STEP_WEIGHT,
    Optic,
    ViewObjective,
    any_limited,
    optics_list,
    view_report,
)
from camplan.core.vision.views import coverage_margin as check_margin

DEFAULT_RTOL = 1e-6
DEFAULT_MAX_ITER = 500
#: With real views, the best restarts are polished by a compass search (see :func:`_compass`).
POLISH_CANDIDATES = 2
POLISH_STEPS_MM = (400.0, 200.0, 100.0, 50.0, 25.0)
POLISH_MAX_EVALS = 400


@dataclass(frozen=True)
class Progress:
    """One solver iteration, as reported to whoever drives :func:`solve`."""

    kind: ClassVar[str] = "solve-iteration"

    restart: int  # 0-based index of the current restart
    restarts: int
    iteration: int  # iteration within the restart
    value: float  # E''' of the current cameras (mm)
    best_value: float  # best E''' over all restarts so far
    cameras: np.ndarray  # (N, 3) current cameras
    best_cameras: np.ndarray  # (N, 3) best cameras so far
    evaluations: int  # objective evaluations so far, all restarts
    best_optics: list | None = None  # with the orientations optimised: the best's optics
    #: Restarts run to their end so far. Restarts may run side by side (see
    #: :func:`solver_threads`), so ``restart`` is the one this record is about, not a count.
    completed: int = 0
    #: This record says that ``restart`` ended (its last iterate again, not a new iteration).
    ended: bool = False


@dataclass(frozen=True)
class Polish:
    """The compass polish of the best restarts (real views): how many were polished, the
    evaluations it spent and the objective (mm) before and after."""

    kind: ClassVar[str] = "polish"
    candidates: int
    evaluations: int
    before: float
    after: float

    def to_dict(self) -> dict:
        return {"candidates": self.candidates, "evaluations": self.evaluations,
                "before": self.before, "after": self.after}  # fmt: skip


@dataclass(frozen=True)
class Robust:
    """A robust solve's figure: the ``mode`` (n-1 or worst), the value it minimised, the
    intact layout's objective and, per camera in the layout's order, the objective with
    that camera failed (mm)."""

    kind: ClassVar[str] = "robust"
    mode: str
    value: float
    intact: float
    failures: tuple[float, ...]

    def to_dict(self) -> dict:
        return {"mode": self.mode, "value": self.value, "intact": self.intact,
                "failures": list(self.failures)}  # fmt: skip


@dataclass(frozen=True)
class Snapped:
    """The result rounded to the ``grid_mm`` mounting grid: the objective (mm) before
    and after."""

    kind: ClassVar[str] = "snapped"
    grid_mm: float
    objective_before: float
    objective_after: float

    def to_dict(self) -> dict:
        return {"grid_mm": self.grid_mm, "objective_before": self.objective_before,
                "objective_after": self.objective_after}  # fmt: skip


@dataclass
class Result:
    """The best layout found and how it was found."""

    cameras: np.ndarray  # (N, 3) mm
    value: float  # E''' (mm)
    fixed: np.ndarray  # (N,) bool
    seed: int
    restarts: int  # restarts completed
    iterations: int  # iterations over all restarts
    evaluations: int
    elapsed_s: float
    history: list = field(default_factory=list)  # (restart, iteration, value) per iteration
    restart_values: list = field(default_factory=list)  # final objective of every restart
    cancelled: bool = False
    objective: float | None = None  # E''' + the coverage requirement's price (real views)
    active: list = field(default_factory=list)  # constraints that bind, in words
    violations: list = field(default_factory=list)  # constraints not met (should be empty)
    truss_of: list | None = None  # truss index of every camera, or None
    snapped: Snapped | None = None
    optics: list | None = None  # per camera (lens, orientation), when given
    # every restart's final layout: (objective, cameras (N, 3), truss index per camera)
    candidates: list = field(default_factory=list)
    # per candidate: the optics of its cameras, in its cameras' order (``optics`` is in
    # the result's order; in a run that turns the cameras, each restart has its own)
    candidate_optics: list = field(default_factory=list)
    # the compass polish of the best restarts (real views)
    polish: Polish | None = None
    # with robust: the figure minimised, the intact objective and each failure's
    robust: Robust | None = None
    # per completed restart: whether its layout left required points unseen (real views)
    restart_holes: list = field(default_factory=list)
    # the view report of ``cameras`` with ``optics`` at the plan's coverage and margin (the
    # general solve's, which a layout of this result reuses); None for the lensless solve
    report: Any = field(default=None, repr=False, compare=False)
    # real views: the result's coverage, {"k", "share", "met", "hole_count"}; None without
    coverage: dict | None = None

    def solver_dict(self) -> dict:
        out = {
            "name": "fletcher-reeves",
            "seed": self.seed,
            "restarts": self.restarts,
            "iterations": self.iterations,
            "evaluations": self.evaluations,
            "elapsed_s": round(self.elapsed_s, 4),
            "cancelled": self.cancelled,
        }
        if self.polish is not None:
            out["polish"] = self.polish.to_dict()
        if self.robust is not None:
            out["robust"] = self.robust.to_dict()
        if self.restart_holes:
            out["restarts_with_holes"] = int(sum(self.restart_holes))
        return out


class _Objective:
    """E''' and its gradient as a function of the free cameras' (x, y), flattened."""

    def __init__(self, sc: Scenario, cameras: np.ndarray, free: np.ndarray):
        self.sc = sc
        self.cameras = cameras.copy()
        self.free = free
        self.A, self.B, dA = sc.model.coefficients(cameras[:, 2])
        self.dA = dA
        self.dB = dA * sc.model.r_R
        self.evaluations = 0

    def full(self, v: np.ndarray) -> np.ndarray:
        c = self.cameras.copy()
        c[self.free, :2] = v.reshape(-1, 2)
        return c

    def __call__(self, v: np.ndarray) -> tuple[float, np.ndarray]:
        self.evaluations += 1
        c = self.full(v)
        sc = self.sc
        f, gx, gy, _ = _kernels.risk_value_grad(
            sc.kernel.xr,
            sc.kernel.yr,
            sc.kernel.PT,
            *columns(c)[:2],
            self.A,
            self.B,
            self.dA,
            self.dB,
        )
        g = np.column_stack([gx, gy])[self.free].ravel()
        return f, g


def _check_counts(n_cameras, restarts, seed):
    whole("n_cameras", n_cameras, 1, MAX_CAMERAS)
    whole("restarts", restarts, 1, MAX_RESTARTS)
    whole("seed", seed, 0, MAX_SEED)


def solve(
    sc: Scenario,
    n_cameras: int,
    *,
    seed: int = 0,
    restarts: int = DEFAULT_RESTARTS,
    fixed=None,
    rtol: float = DEFAULT_RTOL,
    max_iter: int = DEFAULT_MAX_ITER,
    cancel: threading.Event | None = None,
    lens=None,
    optics=None,
    coverage: int = 1,
    constraints=None,
    coverage_area=None,
    coverage_margin: float = 0.0,
    pose: PoseOptions | None = None,
    robust: str | None = None,
) -> Generator[Progress, None, Result]:
    """Minimise E''' over the positions of ``n_cameras`` cameras; a generator.

    Parameters
    ----------
    sc : Scenario
    n_cameras : int
        Total number of cameras, fixed ones included.
    seed : int
        Seed of the pseudo-random starts; the same seed gives the same layout.
    restarts : int
        Number of random starts; the best result is kept.
    fixed : array (K, 2) or (K, 3), optional
        Cameras that are never moved. They count towards ``n_cameras``.
    rtol, max_iter
        Stopping rule, see the module docstring.
    cancel : threading.Event, optional
        When set, the solver stops at its next iteration and returns the best so far.
    lens : Lens, optional
        The lens of every camera (straight down); cameras then count only where they see
        (see :mod:`camplan.core.vision.views`). Without it, the paper's model.
    optics : list of Optic, optional
        Per camera (fixed ones first) lens and orientation; overrides ``lens``.
    coverage : int
        Required overlap k: required points seen by fewer than k cameras are penalised.
    constraints : Constraints, optional
        Trusses, regions, forbidden zones, spacing, snapping, height range
        (see :mod:`camplan.core.model.constraints`).
    coverage_area : (xmin, xmax, ymin, ymax), optional
        Where coverage is required; default the playing area.
    coverage_margin : float
        A camera counts only this far (mm) inside its view (see
        :func:`camplan.core.vision.views.margin_tangents`); the solver keeps
        :data:`~camplan.core.vision.views.SOLVER_SLACK_MM` more, and scores the result with it.
    pose : PoseOptions, optional
        Also optimise each free camera's pitch and yaw (and roll), from its given
        orientation, within the ranges; the gradient goes through the projection.
    robust : "n-1" or "worst", optional
        Minimise the mean ("n-1") or the largest ("worst") of the objective over the
        intact layout and every layout with one camera removed.

    Yields
    ------
    Progress
        After every iteration.

    Returns
    -------
    Result
        Via ``StopIteration.value``; :func:`optimize` unwraps it.
    """
    _check_counts(n_cameras, restarts, seed)
    rtol = float(rtol)
    if not rtol >= 0 or not math.isfinite(rtol):
        raise ParameterError("rtol", f"must be a non-negative number, got {rtol!r}")
    fixed_c = (
        np.empty((0, 3)) if fixed is None or len(fixed) == 0 else sc.cameras_array(fixed, "fixed")
    )
    if fixed_c.shape[0] > n_cameras:
        raise ParameterError(
            "fixed", f"{fixed_c.shape[0]} fixed cameras but only {n_cameras} in all"
        )

    if optics is None and lens is not None:
        optics = Optic(lens)
    opt = optics_list(optics, n_cameras)
    cons = constraints if constraints is not None else Constraints()
    coverage_k(coverage)
    if cons.height_range:
        check_camera_height("height-range", cons.height_range[0], sc.model)
    for t in cons.trusses:
        if t.z is not None:
            check_camera_height("truss z", t.z, sc.model)
    cons.check_feasible()
    cons.check_area(sc.search_range)
    if any(o.limited for o in opt) and coverage > n_cameras:
        raise ParameterError(
            "coverage",
            f"k = {coverage} needs every point seen by {coverage} cameras, but there are only "
            f"{n_cameras}",
        )
    if pose is not None and not any(o.limited for o in opt):
        raise ParameterError(
            "optimize-orientation",
            "needs cameras with a lens (without one, where a camera looks does not matter)",
        )
    if robust is not None and robust not in ROBUST:
        raise ParameterError("robust", f"{robust!r}: choose n-1 or worst")
    if robust is not None and n_cameras < 2:
        raise ParameterError("robust", "needs at least 2 cameras (a failure leaves one)")
    # Inputs are checked above, when solve() is called, not at the first next().
    if cons.empty and not any(o.limited for o in opt) and robust is None:
        return _solve(sc, n_cameras, seed, restarts, fixed_c, rtol, int(max_iter), cancel)
    return _solve_general(
        sc,
        n_cameras,
        seed,
        restarts,
        fixed_c,
        rtol,
        int(max_iter),
        cancel,
        opt,
        int(coverage),
        cons,
        coverage_area,
        pose,
        robust,
        check_margin(coverage_margin),
    )


def _solve(sc, n_cameras, seed, restarts, fixed_c, rtol, max_iter, cancel):
    k = fixed_c.shape[0]
    t0 = time.perf_counter()
    sr = sc.search_range
    n_free = n_cameras - k
    lo = np.tile(sr.lower, n_free)
    hi = np.tile(sr.upper, n_free)
    base = np.vstack(
        [fixed_c, np.column_stack([np.zeros((n_free, 2)), np.full(n_free, sc.model.camera_height)])]
    )
    free = np.arange(n_cameras) >= k
    fun = _Objective(sc, base, free)
    # A camera's first move in a restart: a tenth of the search range's shorter side.
    initial_move = 0.1 * max(min(sr.xmax - sr.xmin, sr.ymax - sr.ymin), 1.0)

    def one(r, book, halt):
        """Restart r on an objective of its own (its evaluations are its own)."""
        fun_r = _Objective(sc, base, free)
        rng = np.random.default_rng([seed, r])
        v0 = rng.uniform(lo, hi) if n_free else np.empty(0)
        local = None  # (f, v, None, False): the best of this restart's iterates
        history_r: list = []
        cancelled = False
        it = 0
        if n_free:
            gen = descent.fletcher_reeves(fun_r, v0, lo, hi, rtol, max_iter, initial_move)
            try:
                while True:
                    it, f, v = next(gen)
                    history_r.append((r, it, f))
                    if local is None or f < local[0]:
                        local = (f, v.copy(), None, False)
                    yield (r, it, f, fun_r.full(v), local, fun_r.evaluations)
                    if halt.is_set():
                        cancelled = True
                        break
            except StopIteration as stop:
                f, v, _ = stop.value
            else:
                gen.close()
            if cancelled and local is None:
                local = (fun_r(v0)[0], v0.copy(), None, False)
        else:
            v = v0
            f = fun_r(v)[0]
        if not cancelled and (local is None or f < local[0]):
            local = (f, v.copy(), None, False)
        cams = _canonical_order(fun_r.full(v), k)
        return {"cancelled": cancelled, "best": local, "history": history_r,
                "iterations": len(history_r), "evaluations": fun_r.evaluations,
                "f": float(f), "candidate": (float(f), cams, None)}  # fmt: skip

    n_restarts = restarts if n_free else 1
    book = yield from _progress_of(_drive(one, n_restarts, cancel, solver_threads(n_restarts)),
                                   restarts, {}, full=fun.full)  # fmt: skip
    merged = _merge(book)
    history, iterations, evaluations = merged.history, merged.iterations, merged.evaluations
    best_f, best_v = merged.best[0], merged.best[1]
    restart_values = [out["f"] for out in merged.ended]
    candidates = [out["candidate"] for out in merged.ended]
    done = len(merged.ended)
    cancelled = merged.cancelled or (cancel is not None and cancel.is_set())
    cameras = _canonical_order(fun.full(best_v), k)
    return Result(
        cameras=cameras,
        value=float(best_f),
        fixed=~free,
        seed=int(seed),
        restarts=done,
        iterations=iterations,
        evaluations=evaluations,
        elapsed_s=time.perf_counter() - t0,
        history=history,
        restart_values=restart_values,
        candidates=candidates,
        cancelled=cancelled,
    )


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

    def _one(self, q, cams, optics, want_grad):
        """(objective, gradient (n, 3), gradient by the axes (n, 9), E''', short)."""
        keep = self.subsets[q]
        sub = cams[keep]
        view = self.views[q]
        n = len(cams)
        g = np.zeros((n, 3))
        ga = np.zeros((n, 9))
        if view is None:
            f, gs = _value_and_gradient(self.sc, sub)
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


def _better(holes: bool, f: float, best) -> bool:
    """Whether (holes, f) beats ``best`` (f, v, param, holes): a layout without coverage
    holes beats every layout with holes (coverage is a requirement), then the objective."""
    return best is None or (holes, f) < (best[3], best[0])


def _optics_of(param, v):
    return param.optics_of(v) if isinstance(param, _PoseParam) else None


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


def _tiled_start(rng, sc, n: int, k: int = 1) -> np.ndarray:
    """(n, 2) positions drawn from a coverage-aware tiling of the raster area.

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

    def score(cols: int) -> float:
        rows = -(-tiles // cols)
        return abs(math.log((w / cols) / (h / rows))) + 0.25 * (cols * rows - tiles)

    cols = min(range(1, tiles + 1), key=score)
    rows = -(-tiles // cols)
    tw, th = w / cols, h / rows
    centres = np.array(
        [[xmin + tw * (i + 0.5), ymin + th * (j + 0.5)] for j in range(rows) for i in range(cols)]
    )
    pick = list(rng.permutation(len(centres))[:tiles]) * k
    pick += list(rng.choice(len(centres), size=n - len(pick)))
    pick = rng.permutation(np.array(pick, dtype=np.int64))
    jitter = rng.uniform(-0.15, 0.15, (n, 2)) * [tw, th]
    return centres[pick] + jitter


def _compass(value, param, v, f, steps_mm, max_evals, cancel):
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
    while True:
        try:
            event = next(search)
        except StopIteration as done:
            return done.value
        if event[0] == "move":
            yield event[1:]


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


# -- restarts on threads ------------------------------------------------------------------------
#: A restart's pruning (a layout with holes stops its continuation when its E''' alone is no
#: better than the best layout without) compares it with the restarts at least this many
#: places before it (and with itself): a fixed rule, so that the result is the same on any
#: number of threads, and one that lets a restart run beside the ones just before it.
PRUNE_LAG = 3


def solver_threads(restarts: int | None = None) -> int:
    """Threads for the restarts of a solve (see :func:`camplan.core._pool.threads`):
    ``CAMPLAN_THREADS`` where set (1: one at a time), else the cores this process may
    use; never more than the restarts. Each thread runs whole restarts (seconds of work,
    not a parallel region per kernel call), so a busy machine slows them as it slows one
    thread; the result does not depend on the count."""
    return _pool.threads(restarts)


class _Halt:
    """Whether restarts should stop: the caller's cancel event, or the driver's own (the
    solve was closed, or a restart failed)."""

    def __init__(self, cancel):
        self.cancel = cancel
        self.own = threading.Event()

    def abandoned(self) -> bool:
        """Nobody will read the restarts' events any more: the solve was closed, or the
        program is ending (its main thread has finished, and the interpreter would wait
        for these threads before it collects an unclosed solve)."""
        return self.own.is_set() or _pool.exiting()

    def is_set(self) -> bool:
        return self.abandoned() or (self.cancel is not None and self.cancel.is_set())


class _Restarts:
    """The outcomes of a solve's restarts as they complete (each a dict, or None for a
    restart not run), and ``before(r)``: the best of the restarts ``PRUNE_LAG`` or more
    places before r, waiting for them to complete (None while there is none)."""

    def __init__(self, n: int, halt: _Halt):
        self.outcomes: list = [None] * n
        self.done = [threading.Event() for _ in range(n)]
        self.halt = halt

    def finish(self, r: int, outcome) -> None:
        self.outcomes[r] = outcome
        self.done[r].set()

    def before(self, r: int):
        best = None
        for q in range(r - PRUNE_LAG + 1):
            while not self.done[q].wait(0.05):
                if self.halt.is_set():
                    return best
            got = self.outcomes[q] and self.outcomes[q]["best"]
            if got and _better(got[3], got[0], best):
                best = got
        return best


class _Done(NamedTuple):
    """Restart ``r`` ran to its end (not cancelled)."""

    r: int


def _ran_out(out) -> bool:
    return out is not None and not out["cancelled"]


def _drive(one, n: int, cancel, threads: int):
    """Run the restarts ``one(r, restarts, halt)`` (generators of per-iteration events
    (r, event), returning the restart's outcome) for r in range(n): in order on this
    thread when ``threads`` is 1, else on a pool of that many threads, their events passed
    on as they come. Yields the events, and a _Done when a restart has run to its end;
    returns the _Restarts with every outcome."""
    halt = _Halt(cancel)
    book = _Restarts(n, halt)
    if threads <= 1:
        for r in range(n):
            if halt.is_set() and r:  # the first restart runs to its first iteration at least
                break
            out = yield from one(r, book, halt)
            book.finish(r, out)
            if _ran_out(out):
                yield _Done(r)
        return book
    import queue

    # Bounded: the restarts run at most a few iterations ahead of the one reading them (a
    # cancel stops them there), and a full queue never blocks a restart once halted.
    events: queue.Queue = queue.Queue(maxsize=4 * threads)

    def put(item) -> bool:
        while True:
            try:
                events.put(item, timeout=0.05)
                return True
            except queue.Full:
                if halt.abandoned():
                    return False

    def task(r):
        try:
            if halt.is_set() and r:  # the first restart runs to its first iteration at least
                book.finish(r, None)
                return
            gen = one(r, book, halt)
            try:
                while True:
                    if not put(("event", next(gen))):
                        gen.close()
                        book.finish(r, None)
                        return
            except StopIteration as stop:
                book.finish(r, stop.value)
        except BaseException as e:  # noqa: BLE001  (handed to the solve's thread)
            book.finish(r, None)
            put(("error", e))
        finally:
            put(("ended", r))

    pool = _pool.executor(threads, "camplan-restart")
    try:
        for r in range(n):
            pool.submit(task, r)
        ended = 0
        while ended < n:
            kind, what = events.get()
            if kind == "event":
                yield what
            elif kind == "error":
                halt.own.set()
                raise what
            else:
                ended += 1
                if _ran_out(book.outcomes[what]):
                    yield _Done(what)
    finally:
        halt.own.set()  # a solve closed early: its restarts stop at their next iteration
        pool.shutdown(wait=True)
    return book


@dataclass
class _Merged:
    """The outcomes of a solve's restarts merged in the restarts' order (so the same on
    any number of threads): every restart's iterates, the counts, the best layout
    (:func:`_better`), the outcomes of the restarts that ran to their end, and whether
    any did not."""

    history: list
    iterations: int
    evaluations: int
    best: Any
    ended: list
    cancelled: bool


def _merge(book: _Restarts) -> _Merged:
    m = _Merged([], 0, 0, None, [], False)
    for out in book.outcomes:
        if out is None:  # never started (cancelled, or the solve was closed)
            m.cancelled = True
            continue
        m.history.extend(out["history"])
        m.iterations += out["iterations"]
        m.evaluations += out["evaluations"]
        if _better(out["best"][3], out["best"][0], m.best):
            m.best = out["best"]
        if out["cancelled"]:
            m.cancelled = True
            continue
        m.ended.append(out)
    return m


def _progress_of(drive, restarts: int, evals: dict, full=None):
    """The restarts' events as Progress records (the best so far over the events seen,
    for the eye: the result is merged in the restarts' order); returns drive's value.
    ``full``: the cameras of a best (f, v, None, False) of the lensless solve."""
    best = None
    completed = 0
    last: dict = {}  # restart -> its last record
    latest: Progress | None = None  # the last record (the best so far)
    try:
        while True:
            try:
                item = next(drive)
            except StopIteration as stop:
                return stop.value
            if isinstance(item, _Done):
                completed += 1
                if item.r in last and latest is not None:  # its last iterate, the best so far
                    own = last[item.r]
                    yield dataclasses.replace(latest, restart=own.restart, iteration=own.iteration,
                                              value=own.value, cameras=own.cameras,
                                              completed=completed, ended=True)  # fmt: skip
                continue
            r, it_r, f, cams, local, ev_r = item
            evals[r] = ev_r
            if local is not None and _better(local[3], local[0], best):
                best = local
            assert best is not None
            if full is not None:
                p = Progress(r, restarts, it_r, f, best[0], cams, full(best[1]),
                             sum(evals.values()), completed=completed)  # fmt: skip
            else:
                p = Progress(r, restarts, it_r, f, best[0], cams, best[2].cameras(best[1]),
                             sum(evals.values()), _optics_of(best[2], best[1]),
                             completed)  # fmt: skip
            last[r] = latest = p
            yield p
    finally:
        drive.close()


def _solve_general(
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
):

    k = fixed_c.shape[0]
    t0 = time.perf_counter()
    sr = sc.search_range
    n_free = n_cameras - k
    zdef = sc.model.camera_height
    if constraints.height_range:
        zdef = float(np.clip(zdef, *constraints.height_range))
    base = np.vstack([fixed_c, np.column_stack([np.zeros((n_free, 2)), np.full(n_free, zdef)])])
    free = np.arange(n_cameras) >= k
    view = None
    if any_limited(optics):  # a little further inside than asked: see SOLVER_SLACK_MM
        view = ViewObjective(sc, optics, coverage, coverage_area, margin=margin + SOLVER_SLACK_MM)
    initial_move = 0.1 * max(min(sr.xmax - sr.xmin, sr.ymax - sr.ymin), 1.0)
    stages = COVERAGE_WEIGHTS if view is not None else (REQUIRED_WEIGHT,)

    def one(r, book, halt):
        """Restart r: yields (r, event) per iteration; returns its outcome (a dict)."""
        rng = np.random.default_rng([seed, r])
        if view is not None and n_free and r % 2 == 1:
            # Every other restart starts from a jittered tiling of the field, so that some
            # starts already see everything: with real lenses, uniform random starts
            # often begin (and end) in a basin with holes.
            xy = _tiled_start(rng, sc, n_free, coverage if (r // 2) % 2 == 0 else 1)
            param = Parametrisation(base, free, constraints, sr, _nearest_pieces(constraints, xy))
            if pose is not None:
                param = _PoseParam(param, optics, pose)
            start = param.base.copy()
            start[free, :2] = xy
            v0 = param.project(param.variables(start))
        else:
            assignment = _assignment(rng, constraints, n_free)
            param = Parametrisation(base, free, constraints, sr, assignment)
            if pose is not None:
                param = _PoseParam(param, optics, pose)
            v0 = param.random(rng) if n_free else np.empty(0)
        v = v0
        local = None  # (f, v, param, holes): the best of this restart's layouts
        history_r: list = []
        it_r = evals = 0  # iterations and evaluations of this restart, over its stages
        cancelled = False
        fun = None
        f, holes = math.inf, True
        # The continuation (views.COVERAGE_WEIGHTS): a descent at each price of the
        # coverage requirement in turn while the layout still has holes. Every figure
        # reported is at the requirement's own price (fun.final).
        for weight in stages:
            stage_view = None if view is None else view.at(weight, STAGE_STEP_WEIGHT)
            fun = _GeneralObjective(sc, param, stage_view, robust, optics, coverage,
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
                try:
                    while True:
                        _, _, v = next(gen)
                        f, holes = fun.final(v)
                        it_r += 1
                        history_r.append((r, it_r, f))
                        if _better(holes, f, local):
                            local = (f, v.copy(), param, holes)
                        yield (r, it_r, f, param.cameras(v), local, evals + fun.evaluations)
                        if halt.is_set():
                            cancelled = True
                            break
                except StopIteration as stop:
                    v = stop.value[1]
                    f, holes = fun.final(v)
                else:
                    gen.close()
            evals += fun.evaluations
            if cancelled or not holes:
                break
            if robust is None:
                ref = book.before(r)
                if local is not None and _better(local[3], local[0], ref):
                    ref = local
                if ref is not None and not ref[3] and fun.risk(v) >= ref[0]:
                    break  # its E''' alone, holes unseen, is no better than a layout without
        if not cancelled and _better(holes, f, local):
            local = (f, v.copy(), param, holes)
        if local is None:
            local = (f, v.copy(), param, holes)
        return {
            "cancelled": cancelled, "best": local, "history": history_r, "iterations": it_r,
            "evaluations": evals, "f": float(f), "holes": bool(holes),
            "candidate": (float(f), param.cameras(v), list(param.truss_of)),
            "optics": fun.optics_of(v) if fun is not None else None,
        }  # fmt: skip

    n_restarts = restarts if n_free else 1
    threads = solver_threads(n_restarts)
    best = None  # (f, v, param, holes): the best so far, as shown while solving
    shown_evals: dict = {}
    book = yield from _progress_of(_drive(one, n_restarts, cancel, threads), restarts,
                                   shown_evals)  # fmt: skip
    merged = _merge(book)
    history, iterations, evaluations = merged.history, merged.iterations, merged.evaluations
    best = merged.best
    restart_values = [out["f"] for out in merged.ended]
    restart_holes = [out["holes"] for out in merged.ended]  # whether it has coverage holes
    candidates = [out["candidate"] for out in merged.ended]
    cand_optics = [out["optics"] for out in merged.ended]  # with pose: each one's optics
    done = len(merged.ended)
    cancelled = merged.cancelled or (cancel is not None and cancel.is_set())
    polish = None
    if (view is not None or robust is not None) and n_free and not cancelled and candidates:
        polish = {"candidates": 0, "evaluations": 0, "before": float(best[0])}
        # Layouts without holes first (coverage is a requirement), then by objective.
        top = sorted(range(len(candidates)),
                     key=lambda i: (restart_holes[i], candidates[i][0]))  # fmt: skip
        for ci in top[:POLISH_CANDIDATES]:
            f0, cams0, truss0 = candidates[ci]
            assignment = None
            if constraints.trusses:
                assignment = [truss0[i] for i in np.flatnonzero(free)]
            pp = Parametrisation(cams0, free, constraints, sr, assignment)
            start_optics = cand_optics[ci] or optics
            if pose is not None:
                pp = _PoseParam(pp, start_optics, pose)
            # From a layout without holes the search stays without them (a barrier).
            pfun = _GeneralObjective(sc, pp, view, robust, optics, coverage, coverage_area,
                                     barrier=not restart_holes[ci])  # fmt: skip
            gen = _compass(pfun.value, pp, pp.variables(cams0), f0, POLISH_STEPS_MM,
                           POLISH_MAX_EVALS, cancel)  # fmt: skip
            holes = restart_holes[ci]
            try:
                while True:
                    e, f, v = next(gen)
                    f, holes = pfun.final(v)
                    if _better(holes, f, best):
                        best = (f, v.copy(), pp, holes)
                    yield Progress(
                        restarts - 1,
                        restarts,
                        e,
                        f,
                        best[0],
                        pp.cameras(v),
                        best[2].cameras(best[1]),
                        evaluations + polish["evaluations"] + e,
                        _optics_of(best[2], best[1]),
                        done,
                    )
            except StopIteration as stop:
                f, v, e = stop.value
                if e:
                    f, holes = pfun.final(v)
            if _better(holes, f, best):
                best = (f, v.copy(), pp, holes)
            polish["candidates"] += 1
            polish["evaluations"] += e
            if cancel is not None and cancel.is_set():
                cancelled = True
                break
        evaluations += polish["evaluations"]
        polish["after"] = float(best[0])
    f_best, v_best, param, _ = best
    cams = param.cameras(v_best)
    active = param.active(v_best)
    final_optics = param.optics_of(v_best) if isinstance(param, _PoseParam) else optics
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
        shown = None if view is None else ViewObjective(sc, optics, coverage, coverage_area,
                                                        margin=margin)  # fmt: skip
        rfun = _GeneralObjective(sc, param, shown, robust, optics, coverage, coverage_area)
        v_end = param.variables(cams, final_optics) if isinstance(param, _PoseParam) else (
            param.variables(cams))  # fmt: skip
        rfun.value(v_end)
        robust_value = _robust_figure(rfun.parts, robust)
        order0 = _order(cams, k)
        robust_info = Robust(
            mode=robust,
            value=float(robust_value),
            intact=float(rfun.parts[0]),
            # the objective with camera i (in the layout's order) removed
            failures=tuple(float(rfun.parts[1 + int(old)]) for old in order0),
        )
    order = _order(cams, k)
    cams = cams[order]
    written_optics = [final_optics[i] for i in order]
    # scored once, in the order written: the layout made of this result takes this report
    rep = view_report(sc, cams, written_optics, coverage, coverage_area, margin=margin)
    truss_of = [param.truss_of[i] for i in order]
    remap = {int(old): new for new, old in enumerate(order)}
    active = [_renumber(a, remap) for a in active]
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


def camera_order(cameras, n_fixed):
    """How a layout's cameras are numbered: indices, fixed cameras first as given, then
    the free ones by x, then y."""
    cameras = np.asarray(cameras)
    free = np.arange(n_fixed, len(cameras))
    o = np.lexsort((cameras[free, 1], cameras[free, 0]))
    return np.concatenate([np.arange(n_fixed), free[o]]).astype(int)


_order = camera_order


def _renumber(finding: Finding, remap) -> Finding:
    """A finding of the solve about its cameras, after they were put in the layout's order
    (``remap``: old index -> new, 0-based)."""
    return finding.renumbered(remap)


def _canonical_order(cameras: np.ndarray, n_fixed: int) -> np.ndarray:
    """Fixed cameras first as given, then the free ones by x, then y (as SSL-Vision numbers)."""
    free = cameras[n_fixed:]
    order = np.lexsort((free[:, 1], free[:, 0]))
    return np.vstack([cameras[:n_fixed], free[order]])


_R = TypeVar("_R")


def run(gen: Generator[Any, None, _R], on_progress=None) -> _R:
    """Drive a solver generator to its end, calling ``on_progress(progress)`` for each
    record. If ``on_progress`` raises (a closed pipe, Ctrl-C), the generator is closed
    before the error goes on: its threads stop and its ``finally`` blocks run."""
    try:
        while True:
            try:
                p = next(gen)
            except StopIteration as stop:
                return stop.value
            if on_progress is not None:
                on_progress(p)
    finally:
        gen.close()


def optimize(
    sc: Scenario,
    n_cameras: int,
    *,
    seed: int = 0,
    restarts: int = DEFAULT_RESTARTS,
    fixed=None,
    on_progress=None,
    **kwargs,
) -> Result:
    """Best layout of ``n_cameras`` cameras for scenario ``sc``; see :func:`solve`."""
    return run(
        solve(sc, n_cameras, seed=seed, restarts=restarts, fixed=fixed, **kwargs), on_progress
    )


def fit_exponential(ns: Iterable[int], values: Iterable[float]) -> tuple[float, float]:
    """Least-squares fit of E = a exp(-b N) to the values themselves (Gauss-Newton).

    Started from the straight-line fit of log E. Applied to the paper's Table 2 this
    gives a = 16.01 (the paper's a) and b = 0.355 (the paper prints 0.38).
    """
    n = np.asarray(list(ns), dtype=np.float64)
    e = np.asarray(list(values), dtype=np.float64)
    if n.size < 2 or n.size != e.size:
        raise ParameterError("sweep", "the fit needs at least two camera counts")
    if np.any(e <= 0) or not np.all(np.isfinite(e)):
        raise ParameterError("sweep", "the fit needs positive finite E''' values")
    slope, intercept = np.polyfit(n, np.log(e), 1)
    a, b = math.exp(intercept), -slope
    for _ in range(100):
        ex = np.exp(-b * n)
        r = e - a * ex
        J = np.column_stack([ex, -a * n * ex])
        step, *_ = np.linalg.lstsq(J, r, rcond=None)
        a, b = a + step[0], b + step[1]
        if np.all(np.abs(step) <= 1e-12 * (1 + np.abs([a, b]))):
            break
    return float(a), float(b)


@dataclass
class SweepRow:
    n: int
    result: Result

    @property
    def value(self) -> float:
        return self.result.value


@dataclass
class SweepTable:
    rows: list
    a: float
    b: float
    cancelled: bool = False

    def to_dict(self) -> dict:
        return {
            "rows": [
                {
                    "n": r.n,
                    "value": r.value,
                    "unit": "mm",
                    "elapsed_s": r.result.elapsed_s,
                    "cameras": r.result.cameras.round(3).tolist(),
                    "objective": r.result.objective if r.result.objective is not None else r.value,
                    "coverage": r.result.coverage,
                }
                for r in self.rows
            ],
            # None when fewer than two counts were solved (strict JSON: no NaN)
            "fit": {
                "a": self.a if math.isfinite(self.a) else None,
                "b": self.b if math.isfinite(self.b) else None,
                "model": "E''' = a exp(-b N)",
            },
            "cancelled": self.cancelled,
        }


@dataclass(frozen=True)
class SweepProgress:
    """A sweep's progress: the solve of ``n`` cameras (``index`` of ``count`` counts)
    and that solve's own progress record."""

    kind: ClassVar[str] = "sweep-count"
    n: int
    index: int  # position of n in the sweep
    count: int
    progress: Progress


def sweep_steps(
    sc: Scenario,
    ns: Iterable[int],
    *,
    seed: int = 0,
    restarts: int = DEFAULT_RESTARTS,
    fixed=None,
    cancel: threading.Event | None = None,
    optics_for=None,
    **kwargs,
) -> Generator[SweepProgress, None, SweepTable]:
    """Solve for every camera count in ``ns``; a generator like :func:`solve`.

    ``optics_for(n)``, when given, returns the optics of the n cameras of each count;
    the other keywords are passed to :func:`solve`.
    """
    ns = [int(n) for n in ns]
    if not ns:
        raise ParameterError("cameras", "the sweep needs at least one camera count")
    rows = []
    cancelled = False
    for idx, n in enumerate(ns):
        if optics_for is not None:
            kwargs["optics"] = optics_for(n)
        gen = solve(sc, n, seed=seed, restarts=restarts, fixed=fixed, cancel=cancel, **kwargs)
        while True:
            try:
                p = next(gen)
            except StopIteration as stop:
                result = stop.value
                break
            yield SweepProgress(n, idx, len(ns), p)
        rows.append(SweepRow(n, result))
        if result.cancelled:
            cancelled = True
            break
    a = b = math.nan
    ok = [r for r in rows if r.value > 0]
    if len(ok) >= 2:
        a, b = fit_exponential([r.n for r in ok], [r.value for r in ok])
    return SweepTable(rows, a, b, cancelled)


def sweep(
    sc: Scenario,
    ns: Iterable[int],
    *,
    seed: int = 0,
    restarts: int = DEFAULT_RESTARTS,
    fixed=None,
    on_progress=None,
    **kwargs,
) -> SweepTable:
    """Solve for every N in ``ns`` and fit E''' = a exp(-b N); see :func:`sweep_steps`."""
    return run(
        sweep_steps(sc, ns, seed=seed, restarts=restarts, fixed=fixed, **kwargs), on_progress
    )
