"""The smoothed lost share, the replay's loss with a gradient (each view's edge and each
robot's shadow smoothed over a width), and its annealed Fletcher-Reeves descent.
"""

from __future__ import annotations

import time
from collections.abc import Generator
from dataclasses import dataclass

import numpy as np

from camplan.core.kernels import smooth as smooth_kernels
from camplan.core.kernels import views as view_kernels
from camplan.core.kernels.convention import Robots, columns
from camplan.core.model.constraints import Constraints, Parametrisation, step_scale
from camplan.core.model.scenario import Scenario
from camplan.core.replay.data import ReplayData, mirrored, thinned
from camplan.core.replay.exact import RobotShape, in_robot, replay, team_heights
from camplan.core.replay.stages import DescentStage
from camplan.core.steps import run, until
from camplan.core.vision.views import camera_inputs, optics_list, view_report

# -- the smoothed lost share: the replay's loss with a gradient --------------------------------
#: The widths (mm) the smoothing is annealed through, widest first. Down to 25 mm: on the
#: tuning matches (seeds 100-129, four cameras, four splits of 6 fitted and 24 held out,
#: the samples mirrored) stopping there gave a lower held-out share than going on to 12,
#: 6 and 3 mm (0.934 % against 0.950 %, never higher in a split) in a median 1.5 s
#: against 2.4 s; the narrow stages lowered the fitted share (on three 2-minute matches
#: 4.29 % at 12 mm, 4.26 % at 6, 4.21 % at 3), which the held-out matches did not follow.
#: Narrower widths are the ``widths`` of :func:`optimize_loss`.
SMOOTH_WIDTHS_MM = (200.0, 100.0, 50.0, 25.0)


#: How far (mm, in every variable) the descent may take a camera from its start. Without
#: it, the descent on three simulated 2-minute matches ran to cameras on the field's side
#: lines: a lower lost share on those matches (4.03 % against 4.41 %) and a far higher
#: one on others (5.80 % against 4.64 %; measured with the first, logistic smoothing).
#: Chosen on simulated matches (seeds 100-111) kept apart from the benchmark's: 400 mm
#: gave a lower held-out share than 600 mm with two cameras and with four, and than 300
#: mm with four.
TRUST_MM = 400.0


#: A stage ends when three iterations in a row lower the smoothed share by less than this
#: share of itself. 1e-9 ran every stage to its 60 iterations for the same layouts (the
#: exact share moves in steps of one sample in tens of thousands), 8-11x slower.
SMOOTH_RTOL = 1e-3


#: Evaluations per line search of the descent (the E''' solver allows 25). Past the widest
#: stages the smoothed share is nearly flat between samples, and a line search that asks
#: for the strong Wolfe curvature spent its 25 evaluations without moving: on simulated
#: matches (seeds 100-129, four cameras, four splits) 8 gave nearly the same layouts (held-out
#: share 0.979 % against 0.980 %) in a median 8.3 s against 12.5 s.
SMOOTH_LINE_EVALS = 8


#: The descent fits the smoothed share on the samples thinned to at most this rate (every
#: k-th, k the nearest whole number to the replay's rate over this); the exact share that
#: picks its stages and is reported is always that of every sample. Samples 1/60 s apart
#: are nearly the same game (the ball moves at most ~0.1 m between them): on simulated
#: matches (seeds 100-129, four cameras, four splits) fitting on every 4th sample of the
#: 60 Hz replay gave the same held-out share (0.980 % against 0.979 % fitting on all) in
#: a median 1.6 s against 4.9 s.
SMOOTH_RATE_HZ = 15.0


def view_factor(sc: Scenario, cameras, optics, data: ReplayData, width_mm: float):
    """How much each camera's view holds the ball, smoothed across the view's edge:
    ((N, S) factors in 0..1, (N, S, 3) the gradient of their log by the camera's x, y, z).

    For a camera with a lens the ball's margin m is how far inside the nearer edge of the
    view it lies, in mm at its own height (the solver's outside-distance with its sign
    turned: m = (1 - s) (z_c - r_B) min(tan of the half angles), s the larger image
    coordinate over its half field of view; the replay's view test is s <= 1, m >= 0).
    The factor is sigma(m / width), sigma the smoothed share's step (0 at -width, 1 at
    +width), so it tends to the replay's hard test as the width goes to 0. A camera
    without a lens sees every known ball (factor 1); a ball behind a camera, or not
    known, has factor 0. A lens with distortion k scores the distorted image point: s is
    rho (the distorted radius over the undistorted one, ssl-vision's model) times the
    pinhole's, and its gradient carries rho's change along the radius.
    """
    cams, _, _cols, (U, V, AX, TU, TV, LIM, _, K) = camera_inputs(sc, cameras, optics)
    n, S = len(cams), data.samples
    ok = data.ball_ok.astype(float)
    vf = np.tile(ok, (n, 1))
    gl = np.zeros((n, S, 3))
    rb = sc.model.r_B
    for c in np.flatnonzero(LIM):
        w = np.column_stack([data.ball[:, 0] - cams[c, 0], data.ball[:, 1] - cams[c, 1],
                             np.full(S, rb - cams[c, 2])])  # fmt: skip
        depth = w @ AX[c]
        front = depth > 0
        dd = np.where(front, depth, 1.0)
        nu, nv = w @ U[c], w @ V[c]
        su, sv = np.abs(nu) / (TU[c] * dd), np.abs(nv) / (TV[c] * dd)
        on_u = su >= sv
        s = np.where(on_u, su, sv)
        # ds/dw of the chosen image coordinate; the camera moves w by -1
        sign = np.where(on_u, np.sign(nu) / TU[c], np.sign(nv) / TV[c])
        axis = np.where(on_u[:, None], U[c], V[c])
        nn = np.where(on_u, nu, nv)
        ds_dw = sign[:, None] * (axis * dd[:, None] - nn[:, None] * AX[c]) / (dd**2)[:, None]
        if K[c] != 0.0:
            xu, xv = nu / dd, nv / dd
            r = np.hypot(xu, xv)
            rho, drho = _rho_arrays(r, float(TU[c]), float(TV[c]), float(K[c]))
            front &= np.isfinite(rho)
            rho = np.where(np.isfinite(rho), rho, 1.0)
            # s = rho(r) s_pinhole: ds = rho ds_pinhole + s_pinhole rho' dr, with
            # dr/dw = (x_u dx_u/dw + x_v dx_v/dw) / r and dx/dw = (axis - x a) / depth
            dxu = (U[c] - xu[:, None] * AX[c]) / dd[:, None]
            dxv = (V[c] - xv[:, None] * AX[c]) / dd[:, None]
            with np.errstate(divide="ignore", invalid="ignore"):
                along = (xu[:, None] * dxu + xv[:, None] * dxv) / r[:, None]
            dr = np.where((r > 0)[:, None], along, 0.0)
            ds_dw = rho[:, None] * ds_dw + (s * drho)[:, None] * dr
            s = s * rho
        t = min(TU[c], TV[c])
        lever = (cams[c, 2] - rb) * t
        m = (1.0 - s) * lever
        sig, dsig = _smoothstep_array(m / width_mm)
        dm = lever * ds_dw  # dm/dc = -lever ds/dc = lever ds/dw ...
        dm[:, 2] += (1.0 - s) * t  # ... plus the lever's own change with z_c
        keep = front & (sig > 0) & data.ball_ok
        vf[c] = np.where(keep, sig, 0.0)
        f = np.where(keep, dsig / np.where(keep, sig, 1.0) / width_mm, 0.0)
        gl[c] = f[:, None] * dm
    return vf, gl


def _rho_arrays(r: np.ndarray, tu: float, tv: float, k: float) -> tuple[np.ndarray, np.ndarray]:
    """The kernels' distortion ratio r_d / r_u and its derivative by r_u for a camera of
    half-angle tangents tu, tv (:func:`camplan.core.kernels.views._rho_in`) over an
    array."""
    return view_kernels.rho_many(np.ascontiguousarray(r, dtype=np.float64), tu, tv, k)


def _smoothstep_array(z):
    """The kernels' smooth step (0 at z <= -1, 1 at z >= 1, a C2 quintic) and its
    derivative, over an array of any shape (:func:`smooth_kernels.smoothstep_many`)."""
    z = np.asarray(z, float)
    out, der = smooth_kernels.smoothstep_many(np.ascontiguousarray(z.ravel()))
    return out.reshape(z.shape), der.reshape(z.shape)


def smoothed_lost(
    sc: Scenario, cameras, optics, data: ReplayData, width_mm: float, shape=None,
    counted=None, want_grad: bool = True,
):  # fmt: skip
    """The replay's lost share made smooth, and its gradient (N, 3) by x, y, z.

    Camera c sees the ball of a sample with v_c = prod over robots of sigma(clearance /
    width), the clearance being how far the camera-ball segment passes from the robot's
    shape (negative through it), sigma a smooth step from 0 at -1 to 1 at +1 (so a robot
    farther than the width from the segment has no effect); the ball is lost with
    prod over cameras of (1 - v_c); the share is the mean over the counted samples
    (default: running, ball known, not inside a robot). Whether the ball lies in a view is
    smoothed across the view's edge at the same width (:func:`view_factor`), which
    multiplies v_c. As the width goes to zero this is the exact replayed lost share.
    """
    shape = shape or RobotShape()
    cams = sc.cameras_array(cameras)
    opt = optics_list(optics, len(cams))
    if counted is None:
        counted = data.running & data.ball_ok & ~in_robot(sc, data, shape)
    vf, gl = view_factor(sc, cams, opt, data, width_mm)
    crowd = Robots(np.ascontiguousarray(data.robots), data.nrob, sc.model.r_R, shape.front_mm,
                   team_heights(sc, shape))  # fmt: skip
    value, gx, gy, gz = smooth_kernels.smooth_lost(
        columns(cams), vf, gl, np.ascontiguousarray(data.ball), counted, crowd, sc.model.r_B,
        float(width_mm), want_grad)  # fmt: skip
    return float(value), np.column_stack([gx, gy, gz])


@dataclass
class LossChoice:
    """The layout the smoothed-loss descent ends at, and how it got there."""

    cameras: np.ndarray
    # exact replayed lost share of ``cameras`` on the data it was fitted on (its mirror
    # images when ``mirrored``; so are ``before`` and the stages' ``exact``)
    lost_share: float
    before: float  # exact lost share of the start
    stages: list  # per width: {"width_mm", "smoothed", "exact", "iterations"}
    elapsed_s: float
    every: int = 1  # the smoothed share was fitted on every ``every``-th sample
    mirrored: bool = False  # fitted and judged on the samples :func:`mirrored`


def optimize_loss(*args, on_stage=None, **kwargs) -> LossChoice:
    """:func:`optimize_loss_steps` run to its end, each stage handed to ``on_stage``."""
    return run(optimize_loss_steps(*args, **kwargs), on_stage)


def optimize_loss_steps(
    sc: Scenario,
    cameras,
    data: ReplayData,
    optics=None,
    constraints=None,
    fixed=None,
    widths=SMOOTH_WIDTHS_MM,
    shape=None,
    max_iter: int = 60,
    starts=None,
    trust_mm: float | None = None,
    rtol: float = SMOOTH_RTOL,
    truss_of=None,
    cancel=None,
    line_evals: int = SMOOTH_LINE_EVALS,
    coverage_k: int = 1,
    fit_rate_hz: float | None = SMOOTH_RATE_HZ,
    mirror: bool = True,
    coverage_area=None,
    coverage_margin: float = 0.0,
) -> Generator[DescentStage, None, LossChoice]:
    """Minimise the smoothed lost share by Fletcher-Reeves from ``cameras`` (the E'''
    optimum, say) and from each of ``starts`` (more layouts, e.g. the solver's next best
    restarts), annealing the width through ``widths``, inside the mounting constraints
    (the solver's own parametrisation) and within ``trust_mm`` of each start in every
    variable (default :data:`TRUST_MM`; None: anywhere); keeps the layout with the
    lowest exact lost share seen at the end of a stage. ``truss_of``: the truss of every
    camera (the solver's ``Result.truss_of``), else they are dealt out in turn.
    ``cancel`` (a threading.Event), once set, ends the descent at its next iteration
    with the best layout so far. A generator: it yields each stage as it ends (a
    :class:`~camplan.core.replay.stages.DescentStage`, with the cameras where it ended) and
    returns the :class:`LossChoice`. A
    start that loses no sample is returned as it is (nothing to descend). Each line
    search evaluates the smoothed share at most ``line_evals`` times. A stage's layout
    that leaves more of the plan's coverage (at overlap ``coverage_k``) unseen than the
    start does is never kept, whatever it loses. The smoothed share is fitted on the
    samples :func:`thinned` to ``fit_rate_hz`` (default :data:`SMOOTH_RATE_HZ`; None:
    all); the exact shares (the stages', the result's) are of every sample. ``mirror``
    (default): the samples fitted on and the exact shares are :func:`mirrored` (dealt to
    the field's four symmetries), so the result's ``lost_share`` is of those, not of the
    logs as they are."""
    if trust_mm is None:
        trust_mm = TRUST_MM

    t0 = time.perf_counter()
    shape = shape or RobotShape()
    cons = constraints if constraints is not None else Constraints()
    cams = sc.cameras_array(cameras)
    n = len(cams)
    opt = optics_list(optics, n)
    free = np.ones(n, bool) if fixed is None else ~np.asarray(fixed, bool)
    assignment = None
    if truss_of is not None and cons.trusses:
        assignment = [truss_of[i] for i in np.flatnonzero(free)]
    param = Parametrisation(cams, free, cons, sc.search_range, assignment)
    fit, every = thinned(data, fit_rate_hz)
    judged = data
    if mirror:  # the thinned samples are dealt to the mirrors in turn, and so are all
        fit, judged = mirrored(fit), mirrored(data, every)
    counted = fit.running & fit.ball_ok & ~in_robot(sc, fit, shape)

    def exact(c):
        """(coverage holes, exact lost share)."""
        holes = len(view_report(sc, c, opt, coverage_k, coverage_area,
                                margin=coverage_margin).holes)  # fmt: skip
        return holes, replay(sc, c, opt, judged, shape=shape).lost_share

    best_c, (holes0, best_l) = cams.copy(), exact(cams)
    before = best_l

    stages: list = []
    for first in [cams] + [sc.cameras_array(c) for c in (starts or [])]:
        if (cancel is not None and cancel.is_set()) or best_l == 0.0:
            break
        v = param.variables(first)

        def smooth(c, w):
            return smoothed_lost(sc, c, opt, fit, w, shape, counted)

        scale = step_scale(param)
        lo = np.maximum(param.lo, v - trust_mm * scale)
        hi = np.minimum(param.hi, v + trust_mm * scale)
        c, lost = yield from _anneal(param, v, lo, hi, widths, max_iter, rtol, cons, exact,
                                     stages, smooth, cancel, tuple(opt), line_evals,
                                     holes0)  # fmt: skip
        if c is not None and lost < best_l:
            best_c, best_l = c, lost
    return LossChoice(best_c, best_l, before, stages, time.perf_counter() - t0, every, mirror)


def _anneal(param, v, lo, hi, widths, max_iter, rtol, cons, exact, stages, smooth, cancel,
            optics, line_evals, max_holes):  # fmt: skip
    """One annealed descent from variables v, yielding each stage as it ends (with its
    cameras and ``optics``); returns (best cameras, their exact lost share), of the
    stages' layouts with at most ``max_holes`` coverage holes."""
    from camplan.core.search import descent

    best_c, best_l = None, np.inf
    for step, w in enumerate(widths, 1):
        if cancel is not None and cancel.is_set():
            break

        def fun(x, w=w):
            f, g = smooth(param.cameras(x), w)
            return f, param.gradient(g)

        gen = descent.fletcher_reeves(fun, v, lo, hi, rtol, max_iter, 0.5 * w,
                               project=param.project if cons.projects else None,
                               line_evals=line_evals)  # fmt: skip
        last: list = []
        stopped, got = run(until(gen, lambda: cancel is not None and cancel.is_set()),
                           last.append)  # fmt: skip
        if stopped:
            its, f, v = last[-1]  # the last iterate, as good as any before it
        else:
            f, v, its = got
        c = param.cameras(v)
        holes, lost = exact(c)
        stage = DescentStage(width_mm=w, smoothed=float(f), exact=lost, iterations=its,
                             coverage_holes=holes, step=step, steps=len(widths),
                             cameras=c.copy(), optics=optics)  # fmt: skip
        stages.append(stage.record())
        yield stage  # with its cameras, to show them
        if holes <= max_holes and lost < best_l:
            best_c, best_l = c.copy(), lost
    return best_c, best_l
