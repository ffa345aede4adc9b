"""The default solve against scipy's L-BFGS-B over camplan's own gradient. Prints figures;
asserts nothing.

    .venv/bin/pip install scipy   # the reference only: camplan does not need it
    CAMPLAN_THREADS=1 .venv/bin/python benchmarks/bench_solve.py [--runs 5] [--busy N]

On the paper's case (f180-2006, uniform distribution, 50 mm raster), for N = 5 and 9:
``optimize(sc, N, seed=s)`` (Fletcher-Reeves from 16 random starts, the default) against
``scipy.optimize.minimize(..., method="L-BFGS-B", jac=True)`` from 16 random starts in the
same box over ``camplan.core.value_and_gradient``; the best value each reaches and the
wall time, medians over ``--runs`` seeds, the two alternating, and the ratio pair by
pair. ``--busy N`` starts N busy processes for the measurement.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from busy import busy_processes  # benchmarks/busy.py (run as a script, its folder is on the path)

from camplan.core import Scenario, optimize, value_and_gradient


def lbfgsb(sc, n, seed, starts=16):
    """The best of ``starts`` L-BFGS-B descents from random (x, y) in the search range."""
    from scipy.optimize import minimize

    sr = sc.search_range
    lo = np.tile([sr.xmin, sr.ymin], n)
    hi = np.tile([sr.xmax, sr.ymax], n)
    rng = np.random.default_rng(seed)
    evals = 0

    def fun(v):
        nonlocal evals
        evals += 1
        f, g = value_and_gradient(sc, v.reshape(n, 2))
        return f, g[:, :2].ravel()

    best = np.inf
    for _ in range(starts):
        r = minimize(fun, rng.uniform(lo, hi), jac=True, method="L-BFGS-B",
                     bounds=list(zip(lo, hi)))  # fmt: skip
        best = min(best, float(r.fun))
    return best, evals


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5, help="seeds (pairs) per N")
    ap.add_argument("--busy", type=int, default=0, help="busy background processes")
    args = ap.parse_args()
    with busy_processes(args.busy):
        run(args)


def run(args):
    sc = Scenario.from_preset("f180-2006")
    optimize(sc, 3, seed=0, restarts=1)  # compiled kernels loaded before timing
    lbfgsb(sc, 3, 0, starts=1)
    print(f"{args.busy} busy process(es); medians of {args.runs} seeds, pairs alternating")
    for n in (5, 9):
        t_fr, t_lb, ratios, v_fr, v_lb, evals = [], [], [], [], [], []
        for seed in range(args.runs):
            t0 = time.perf_counter()
            r = optimize(sc, n, seed=seed)
            t_fr.append(time.perf_counter() - t0)
            v_fr.append(r.value)
            t0 = time.perf_counter()
            v, e = lbfgsb(sc, n, seed)
            t_lb.append(time.perf_counter() - t0)
            v_lb.append(v)
            evals.append((r.evaluations, e))
            ratios.append(t_fr[-1] / t_lb[-1])
        print(
            f"N = {n}: optimize {statistics.median(t_fr):.3f} s (best {min(v_fr):.5f} mm, "
            f"median {statistics.median(v_fr):.5f}; {statistics.median(e[0] for e in evals):.0f}"
            f" evaluations); L-BFGS-B x16 {statistics.median(t_lb):.3f} s (best "
            f"{min(v_lb):.5f} mm, median {statistics.median(v_lb):.5f}; "
            f"{statistics.median(e[1] for e in evals):.0f} evaluations); optimize / L-BFGS-B "
            f"{statistics.median(ratios):.2f} ({min(ratios):.2f}-{max(ratios):.2f})"
        )


if __name__ == "__main__":
    main()
