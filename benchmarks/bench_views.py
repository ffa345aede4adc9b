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

from camplan.core import Scenario
from camplan.core.kernels import replay as replay_kernels
from camplan.core.kernels import risk as risk_kernels
from camplan.core.kernels import views as view_kernels
from camplan.core.kernels.convention import Robots, columns
from camplan.core.model.camera import Orientation, lens_by_name
from camplan.core.vision.views import Optic, ViewObjective, risk_map_views, view_report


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
    ap.add_argument("--seeds", type=int, default=3, help="seeds per solve (default 3)")
    ap.add_argument("--no-solve", action="store_true", help="only the kernels")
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
    cx, cy, cz = columns(cams)

    def paper():
        risk_kernels.risk_value_grad(k.xr, k.yr, k.PT, cx, cy, A, B, dA, dA * sc.model.r_R)

    t_paper = median_s(paper, args.repeat)
    print(f"paper kernel (value + gradient):     {1e9 * t_paper / pairs:7.2f} ns per pair")
    rows = []
    # a layout that covers the field (as near the optimum) and random ones (as at a start)
    f5 = [Optic(lens_by_name("BFS-U3-51S5C-C-f5"))] * 4
    cover = np.array(
        [[-3300, -2400, 6000], [3300, -2400, 6000], [-3300, 2400, 6000], [3300, 2400, 6000.0]]
    )
    obj4 = ViewObjective(sc, f5, 1)
    t = median_s(lambda: obj4(cover), args.repeat)
    share = view_report(sc, cover, f5).share
    pairs4 = 4 * sc.raster.nx * sc.raster.ny
    rows.append(
        (f"limited view, 4 covering cameras ({100 * share:.0f} % seen)", t * pairs / pairs4)
    )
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

            def maps(views=obj.arrays, h=obj.h):
                view_kernels.view_maps(k.xr, k.yr, columns(cams), views, h)

            rows.append(("coverage and pixel maps (view_maps)", median_s(maps, args.repeat)))
            t_rep = median_s(lambda o=optics: view_report(sc, cams, o), args.repeat)
            rows.append(("whole view report (objective, maps, holes list)", t_rep))
            rows.append(
                (
                    "replay view test, ball at every raster point",
                    replay_view(sc, cams, obj, args.repeat),
                )
            )
            t_rmap = median_s(lambda o=optics: risk_map_views(sc, cams, o), args.repeat)
            rows.append(("limited-view risk map", t_rmap))
    for name, t in rows:
        label = name if "covering" in name else f"{name} (random cameras, holes)"
        print(f"{label + ':':62s}{1e9 * t / pairs:6.2f} ns per pair, {t / t_paper:5.1f}x")
    if not args.no_solve:
        solves(args.seeds)


def replay_view(sc, cams, obj, repeat: int) -> float:
    """The replay kernel's view test alone (no robots): one sample per raster point, so
    that its camera-sample pairs are the other kernels' camera-point pairs."""
    X, Y = np.meshgrid(sc.kernel.xr, sc.kernel.yr)
    ball = np.column_stack([X.ravel(), Y.ravel()])
    S = len(ball)
    ok = np.ones(S, bool)
    out = np.empty((len(cams), S), bool)
    cols, crowd = columns(cams), Robots.absent(S)

    def run():
        replay_kernels.replay_seen(cols, obj.arrays, ball, ok, crowd, sc.model.r_B, out)

    return median_s(run, repeat)


def _solve(argv_plan, seed):
    from camplan.core import usecases
    from camplan.core.cli.args import plan_from_args
    from camplan.core.cli.parser import build_parser

    args = build_parser().parse_args(["optimize", *argv_plan, "--seed", str(seed)])
    plan, new_optic = plan_from_args(args, None)
    t0 = time.perf_counter()
    solved = usecases.solve(plan, args.cameras, new_optic=new_optic)
    return time.perf_counter() - t0, solved.layout.report.objective


def solves(seeds: int) -> None:
    """The solves of the issue: the real cases against the lensless ones, in one process."""
    div_a = ["--preset", "ssl-div-a", "--height", "6000", "--grid-step", "50"]
    plain = ["--camera", "none"]  # no lens: the default camera is the catalogue's
    lens4 = ["--camera", "2/3in-2448x2048-f6", "--orientation", "0,90,0"]
    real8 = [
        "--fov", "70,55", "--resolution", "1920,1200", "--coverage", "2",
        "--height-range", "3500,6000",
        "--truss=-6000,-2500,6000,-2500,5000", "--truss=-6000,2500,6000,2500,5000",
    ]  # fmt: skip
    cases = [
        ("4 cameras, no lens", [*div_a, "--cameras", "4", *plain]),
        ("4 cameras, 2/3in-2448x2048-f6, yaw 90", [*div_a, "--cameras", "4", *lens4]),
        ("8 cameras, no lens", [*div_a, "--cameras", "8", *plain]),
        ("8 cameras, fov 70x55, k 2, heights 3.5-6 m, trusses at 5 m",
         [*div_a, "--cameras", "8", *real8]),
    ]  # fmt: skip
    print(f"\nsolves (ssl-div-a, 50 mm raster, 16 restarts; seeds 0-{seeds - 1}; medians):")
    out = {}
    for name, argv in cases:
        runs = [_solve(argv, seed) for seed in range(seeds)]
        med = statistics.median(t for t, _ in runs)
        objs = [f for _, f in runs]
        out[name] = (med, objs)
        print(f"  {name:58s} {med:6.2f} s; objective " + ", ".join(f"{f:.3f}" for f in objs))
    for real, plain, target in (
        (cases[1][0], cases[0][0], 3.0),
        (cases[3][0], cases[2][0], 6.0),
    ):
        r = out[real][0] / out[plain][0]
        objs = out[real][1]
        spread = 100 * (max(objs) / min(objs) - 1)
        print(
            f"  {real}: {r:.2f}x the lensless solve (target at most {target:g}x); "
            f"worst seed {spread:.2f} % above the best seed"
        )


if __name__ == "__main__":
    main()
