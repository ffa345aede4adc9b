"""Benchmark of the core engine (issue: core engine). Prints figures; asserts nothing.

    .venv/bin/python benchmarks/bench_core.py [--quick] [--evaluate-only] [--busy N]

``--busy N`` starts N busy processes (a loop each) for the measurement, as a user's
machine that does other things; they are stopped at the end.

1. E''' for N = 9 on the paper raster (111 x 81): median time per call of the numba
   kernel and of a vectorised NumPy version, and their ratio, in the same run.
2. Default `optimize` for N = 9: wall time (compiled kernels) and how close its E''' is
   to the best of 300 random-start runs.
3. The sweep N = 2..9 with the paper's parameters and a uniform distribution, and the fit.
Compilation is measured separately, in fresh processes with an empty and then a warm
numba cache.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
import timeit

import numpy as np
from busy import busy_processes  # benchmarks/busy.py (run as a script, its folder is on the path)

from camplan.core import Scenario, evaluate
from camplan.core.kernels import risk as risk_kernels
from camplan.core.solver import DEFAULT_RESTARTS, optimize, sweep


def numpy_risk(xr, yr, P, cx, cy, A, B):
    """E''' in vectorised NumPy, with the same nearest-camera shortcut as the kernel."""
    dx2 = (xr[None, :] - cx[:, None]) ** 2
    dy2 = (yr[None, :] - cy[:, None]) ** 2
    m = (dx2[:, :, None] + dy2[:, None, :]).min(axis=0)
    d = A * np.sqrt(m) + B
    return float((np.maximum(d, 0.0) * P).sum())


def numpy_risk_direct(xr, yr, P, cx, cy, zc, r_R, z_R, r_B):
    """E''' in vectorised NumPy, straight from Eqs. 3-8 and 11: d for every camera, then min."""
    u_R = np.sqrt(
        (xr[None, :, None] - cx[:, None, None]) ** 2 + (yr[None, None, :] - cy[:, None, None]) ** 2
    )
    z = zc[:, None, None]
    u_B = z * (u_R + r_R) / (z - z_R) * (1 - 2 * r_B / z)
    d = np.maximum(u_B - u_R - r_R - r_B, 0.0)
    return float((d.min(axis=0) * P).sum())


def loop_peak(sc, cx, cy, reps=200):
    """Seconds per evaluation of the kernel's nearest-camera loop alone (every row of the
    raster, the kernel's own function, called from compiled code, reps times over)."""
    from numba import njit

    @njit(cache=False, nogil=True)
    def rows(dx2, dy2, reps):
        nx = dx2.shape[1]
        m0 = np.empty(nx, np.float32)
        m1 = np.empty(nx, np.float32)
        s = 0
        for _ in range(reps):
            for j in range(dy2.shape[1]):
                s += risk_kernels._nearest_row(dx2, dy2, j, m0, m1)
        return s

    dx2, dy2 = risk_kernels._squares(sc.kernel.xr, sc.kernel.yr, cx, cy)
    rows(dx2, dy2, 1)
    return median_call(lambda: rows(dx2, dy2, reps), 5) / reps


def median_call(fn, number, repeat=15):
    return statistics.median(timeit.repeat(fn, number=number, repeat=repeat)) / number


def compile_times():
    code = (
        "import time; t=time.perf_counter(); import numpy as np; "
        "from camplan.core import Scenario, evaluate, value_and_gradient; "
        "sc=Scenario.from_preset('f180-2006'); c=np.zeros((2,2)); "
        "evaluate(sc,c); value_and_gradient(sc,c); print(time.perf_counter()-t)"
    )
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        out = [
            float(
                subprocess.run(
                    [sys.executable, "-c", code],
                    env=env,
                    check=True,
                    capture_output=True,
                    text=True,
                ).stdout
            )
            for _ in range(2)
        ]
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="fewer repeats (smoke test)")
    ap.add_argument("--evaluate-only", action="store_true", help="part 1 only")
    ap.add_argument("--busy", type=int, default=0, help="busy background processes")
    args = ap.parse_args()
    with busy_processes(args.busy):
        run(args)


def run(args):
    n_best = 30 if args.quick else 300

    cold, warm = compile_times()
    print(
        f"compilation: first call in a fresh process {cold:.2f} s with an empty numba cache, "
        f"{warm:.2f} s with a warm cache (import included)"
    )

    sc = Scenario.from_preset("f180-2006")
    rng = np.random.default_rng(0)
    cams = rng.uniform([-2750, -2000], [2750, 2000], (9, 2))
    cx, cy = cams[:, 0].copy(), cams[:, 1].copy()
    A, B, _ = sc.model.coefficients(np.full(9, sc.model.camera_height))
    xr, yr, P = sc.raster.x, sc.raster.y, sc.distribution.p
    ref = numpy_risk(xr, yr, P, cx, cy, A[0], B[0])
    got = risk_kernels.risk_value(sc.kernel.xr, sc.kernel.yr, sc.kernel.PT, cx, cy, A, B)
    assert abs(got - ref) <= 1e-6 * ref, (got, ref)
    t_kernel = median_call(
        lambda: risk_kernels.risk_value(sc.kernel.xr, sc.kernel.yr, sc.kernel.PT, cx, cy, A, B),
        2000,
    )
    t_api = median_call(lambda: evaluate(sc, cams), 2000)
    t_numpy = median_call(lambda: numpy_risk(xr, yr, P, cx, cy, A[0], B[0]), 50)
    zc = np.full(9, sc.model.camera_height)
    m = sc.model
    direct = numpy_risk_direct(xr, yr, P, cx, cy, zc, m.r_R, m.z_R, m.r_B)
    assert abs(direct - ref) <= 1e-9 * ref
    t_direct = median_call(
        lambda: numpy_risk_direct(xr, yr, P, cx, cy, zc, m.r_R, m.z_R, m.r_B), 20
    )
    v_api = evaluate(sc, cams)
    pairs = 9 * sc.kernel.xr.size * sc.kernel.yr.size
    t_loop = loop_peak(sc, cx, cy)
    print(f"\n1. E''' for N = 9 on the {sc.raster.nx} x {sc.raster.ny} raster (median of 15)")
    print(f"   evaluate() API    {t_api * 1e6:8.1f} us per public call (input checks included)")
    print(f"   numba kernel      {t_kernel * 1e6:8.1f} us per evaluation, "
          f"{t_kernel * 1e9 / pairs:.3f} ns per camera-point pair")  # fmt: skip
    print(f"   its nearest-camera loop alone, rows resident in cache (the loop's peak): "
          f"{t_loop * 1e9 / pairs:.3f} ns per pair")  # fmt: skip
    print(
        f"   NumPy, Eqs. 3-11 vectorised as written (d per camera, then min): "
        f"{t_direct * 1e6:.1f} us; evaluate() {t_direct / t_api:.1f}x faster"
    )
    print(f"   evaluate() {v_api!r} mm, NumPy (float64) {direct!r} mm: apart by "
          f"{abs(v_api - direct):.2g} mm, {abs(v_api - direct) / direct:.2g} of it (the "
          "kernel compares squared distances in float32)")  # fmt: skip
    print(
        f"   NumPy with the kernel's shortcut (nearest camera, one sqrt per point): "
        f"{t_numpy * 1e6:.1f} us; evaluate() {t_numpy / t_api:.1f}x faster"
    )

    if args.evaluate_only:
        return
    optimize(sc, 9, seed=0, restarts=1)  # compiled already; warm the caches
    times, values = [], []
    for seed in range(5):
        t0 = time.perf_counter()
        r = optimize(sc, 9, seed=seed)
        times.append(time.perf_counter() - t0)
        values.append(r.value)
    t0 = time.perf_counter()
    best = optimize(sc, 9, seed=1000, restarts=n_best)
    t_best = time.perf_counter() - t0
    best_v = min(best.value, *values)
    print(f"\n2. default optimize, N = 9 ({DEFAULT_RESTARTS} restarts), seeds 0-4")
    print(
        f"   wall time: median {statistics.median(times):.3f} s "
        f"(min {min(times):.3f}, max {max(times):.3f})"
    )
    print(f"   best of {n_best} random-start runs: E''' = {best.value:.5f} mm ({t_best:.1f} s)")
    for seed, v in enumerate(values):
        print(f"   seed {seed}: E''' = {v:.5f} mm, {100 * (v / best_v - 1):.3f} % above the best")

    print("\n3. sweep N = 2..9, paper parameters, uniform distribution")
    t0 = time.perf_counter()
    table = sweep(sc, range(2, 10), seed=0)
    print(f"   ({time.perf_counter() - t0:.2f} s)")
    print("   N   E''' (mm)")
    for row in table.rows:
        print(f"   {row.n}   {row.value:.3f}")
    print(f"   fit E''' = a exp(-b N): a = {table.a:.3f}, b = {table.b:.3f}")


if __name__ == "__main__":
    main()
