"""Real cameras at the speed of the paper's case: the limited-view kernels per pair.

Prints, for the Division A field on the 50 mm raster (272 x 193 points), the time per
camera-raster point pair of

- the paper's kernel (value and gradient, no views),
- the limited-view kernel (value, hole penalty and gradient) for straight-down,
  yaw-turned and tilted cameras,
- the coverage and pixel maps (view_maps) and the limited-view risk map,

medians of repeated calls in one process, compilation excluded (reported apart), and
the ratio of each to the paper's kernel measured in the same run.

    python benchmarks/bench_views.py [--cameras 4] [--repeat 30]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from camplan.core import Scenario, _kernels
from camplan.core._convention import columns
from camplan.core.camera import Orientation, lens_by_name
from camplan.core.views import Optic, ViewObjective, risk_map_views, view_report


def median_s(fn, repeat: int) -> float:
    fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cameras", type=int, default=4)
    ap.add_argument("--repeat", type=int, default=30)
    args = ap.parse_args()
    n = args.cameras
    sc = Scenario.from_preset("ssl-div-a", camera_height=6000)
    pairs = n * sc.raster.nx * sc.raster.ny
    rng = np.random.default_rng(0)
    cams = np.column_stack(
        [rng.uniform(-5000, 5000, n), rng.uniform(-3500, 3500, n), np.full(n, 6000.0)]
    )
    t0 = time.perf_counter()
    lens = lens_by_name("2/3in-2448x2048-f6")
    ViewObjective(sc, [Optic(lens)] * n, 1)(cams)
    view_report(sc, cams, [Optic(lens)] * n)
    print(f"compilation (first calls, cache as found): {time.perf_counter() - t0:.2f} s")
    print(
        f"ssl-div-a, {sc.raster.nx} x {sc.raster.ny} raster (50 mm), {n} cameras: "
        f"{pairs} camera-point pairs per call; medians of {args.repeat} calls\n"
    )
    A, B, dA = sc.model.coefficients(cams[:, 2])
    k = sc.kernel
    cx, cy, _ = columns(cams)

    def paper():
        _kernels.risk_value_grad(k.xr, k.yr, k.PT, cx, cy, A, B, dA, dA * sc.model.r_R)

    t_paper = median_s(paper, args.repeat)
    print(f"paper kernel (value + gradient):     {1e9 * t_paper / pairs:7.2f} ns per pair")
    rows = []
    for name, ori in (
        ("straight down", Orientation()),
        ("yaw 90", Orientation(0, 90, 0)),
        ("tilted (pitch 15, yaw 30)", Orientation(15, 30, 0)),
    ):
        optics = [Optic(lens, ori)] * n
        obj = ViewObjective(sc, optics, 1)
        t = median_s(lambda obj=obj: obj(cams), args.repeat)
        rows.append((f"limited view, {name}", t))
        if name == "yaw 90":
            t_maps = median_s(lambda o=optics: view_report(sc, cams, o), args.repeat)
            rows.append(("view report (coverage, pixels, holes)", t_maps))
            t_rmap = median_s(lambda o=optics: risk_map_views(sc, cams, o), args.repeat)
            rows.append(("limited-view risk map", t_rmap))
    for name, t in rows:
        print(
            f"{name + ':':37s}{1e9 * t / pairs:7.2f} ns per pair, {t / t_paper:5.1f}x the paper's"
        )


if __name__ == "__main__":
    main()
