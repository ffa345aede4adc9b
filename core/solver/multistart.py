"""The multi-start solve (Sect. 4.2): :func:`solve` checks its inputs when called and
hands the work to the paper's problem (:mod:`.lensless`: cameras that see everything, no
constraints) or to the general one (:mod:`.general`); :func:`optimize` runs it to its
end.

Stopping rule ("repeat while E''' decreases"): a restart ends when the relative
decrease of E''' over an iteration stays below ``rtol`` (default 1e-6) for three
iterations in a row, when the projected gradient vanishes, when a line search along
steepest descent finds no decrease, or after ``max_iter`` iterations.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Generator

import numpy as np

from camplan.core.errors import ParameterError
from camplan.core.model.constraints import Constraints
from camplan.core.model.parameters import MAX_CAMERAS, check_camera_height
from camplan.core.model.scenario import Scenario
from camplan.core.solver.general import ROBUST, PoseOptions, solve_general
from camplan.core.solver.lensless import solve_lensless
from camplan.core.solver.records import Progress, Result
from camplan.core.solver.restarts import run
from camplan.core.validate import DEFAULT_RESTARTS, MAX_RESTARTS, MAX_SEED, coverage_k, whole
from camplan.core.vision.views import (
    Optic,
    optics_list,
)
from camplan.core.vision.views import coverage_margin as check_margin

DEFAULT_RTOL = 1e-6


DEFAULT_MAX_ITER = 500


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
    turns: bool = False,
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
    turns : bool
        Also choose which way each free camera's sensor lies: the image's long side as its
        optic has it, or a quarter turn on (restarts start from both, see
        :func:`camplan.core.solver.general._lies`); cameras with a square image, or none,
        are never turned. A plan's solve does this unless its options keep the
        orientation (:class:`camplan.core.plan.SolverOptions`).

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
    if coverage > n_cameras:  # with or without lenses: no layout can meet it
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
        return solve_lensless(sc, n_cameras, seed, restarts, fixed_c, rtol, int(max_iter), cancel)
    return solve_general(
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
        bool(turns),
    )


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
