"""The paper's problem: cameras that see the whole field, E''' of their (x, y) by Fletcher-
Reeves from several starts.
"""

from __future__ import annotations

import time

import numpy as np

from camplan.core.kernels import restart as restart_kernels
from camplan.core.kernels import risk as risk_kernels
from camplan.core.kernels.convention import columns
from camplan.core.model.scenario import Scenario
from camplan.core.search import descent
from camplan.core.solver.numbering import canonical_order
from camplan.core.solver.records import Result
from camplan.core.solver.restarts import (
    RestartBest,
    RestartOutcome,
    RestartStep,
    descend,
    drive_restarts,
    merge_restarts,
    progress_of,
    solver_threads,
)

#: Evaluations per line search (as :func:`camplan.core.search.descent.fletcher_reeves`).
LINE_EVALS = 25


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
        f, gx, gy, _ = risk_kernels.risk_value_grad(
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

    def problem(self) -> tuple:
        """The objective as the compiled restart takes it
        (:func:`camplan.core.kernels.restart.fletcher_reeves_restart`)."""
        sc, c = self.sc, self.cameras
        return (sc.kernel.xr, sc.kernel.yr, sc.kernel.PT, np.ascontiguousarray(c[:, 0]),
                np.ascontiguousarray(c[:, 1]), np.flatnonzero(self.free), self.A, self.B,
                self.dA, self.dB)  # fmt: skip


#: A restart is compiled whole (no Python step per iteration) up to this many camera-point
#: pairs per evaluation: a cancel is then seen when the restart ends, a few tenths of a
#: second at most; above it, the descent is the Python one, which sees it every iteration.
COMPILED_PAIRS = 2_000_000


def solve_lensless(sc, n_cameras, seed, restarts, fixed_c, rtol, max_iter, cancel):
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
    compiled = sc.kernel.xr.size * sc.kernel.yr.size * n_cameras <= COMPILED_PAIRS
    # A camera's first move in a restart: a tenth of the search range's shorter side.
    initial_move = 0.1 * max(min(sr.xmax - sr.xmin, sr.ymax - sr.ymin), 1.0)

    def one(r, book, halt):
        """Restart r on an objective of its own (its evaluations are its own)."""
        fun_r = _Objective(sc, base, free)
        rng = np.random.default_rng([seed, r])
        v0 = rng.uniform(lo, hi) if n_free else np.empty(0)
        local: RestartBest | None = None  # the best of this restart's iterates
        history_r: list = []
        cancelled = False
        if n_free and compiled:
            # the whole descent in one compiled call; its iterates reported after it
            f, v, _, evaluations, fs, vs = restart_kernels.fletcher_reeves_restart(
                fun_r.problem(), v0, lo, hi, rtol, max_iter, initial_move, LINE_EVALS
            )
            fun_r.evaluations += int(evaluations)
            for it in range(fs.size):
                history_r.append((r, it + 1, float(fs[it])))
                if local is None or fs[it] < local.f:
                    local = RestartBest(float(fs[it]), vs[it].copy(), None, False)
                yield RestartStep(r, it + 1, float(fs[it]), fun_r.full(vs[it]), local,
                                  fun_r.evaluations)  # fmt: skip
            f = float(f)
        elif n_free:
            gen = descent.fletcher_reeves(fun_r, v0, lo, hi, rtol, max_iter, initial_move)
            f, v, _, _, local, cancelled = yield from descend(
                gen, r, 0, local, None, history_r, halt,
                step=lambda item: (item.value, item.point, False),
                end=lambda value: (value[0], value[1], False), cameras=fun_r.full,
                evaluations=lambda: fun_r.evaluations)  # fmt: skip
            if cancelled and local is None:
                local = RestartBest(fun_r(v0)[0], v0.copy(), None, False)
        else:
            v = v0
            f = fun_r(v)[0]
        if not cancelled and (local is None or f < local.f):
            local = RestartBest(f, v.copy(), None, False)
        assert local is not None
        cams = canonical_order(fun_r.full(v), k)
        return RestartOutcome(cancelled, local, history_r, len(history_r), fun_r.evaluations,
                              float(f), (float(f), cams, None))  # fmt: skip

    n_restarts = restarts if n_free else 1
    drive = drive_restarts(one, n_restarts, cancel, solver_threads(n_restarts))
    book = yield from progress_of(drive, restarts, {}, full=fun.full)
    merged = merge_restarts(book)
    history, iterations, evaluations = merged.history, merged.iterations, merged.evaluations
    best_f, best_v = merged.best.f, merged.best.v
    restart_values = [out.f for out in merged.ended]
    candidates = [out.candidate for out in merged.ended]
    done = len(merged.ended)
    cancelled = merged.cancelled or (cancel is not None and cancel.is_set())
    cameras = canonical_order(fun.full(best_v), k)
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
