"""What a lens' distortion costs the limited-view kernels (issue 39, item 4).

For the Division A field on the 50 mm raster and four cameras with the league's
Blackfly S and 5 mm lens at 6 m (yaw 90, covering the field), and for a random layout of
N cameras (holes: the hole penalty's path), prints the time of

- the objective with its gradient (risk_fov_value_grad),
- the coverage and pixel maps (view_maps),
- the replay's view test (replay_seen, one ball at every raster point),

with the lens' k = 0 (the pinhole, the reference measured in the same run), the
catalogue's -0.0045, and 0.1 and 0.3 (wider lenses as venue calibrations give them):
medians of repeated calls in one process, compilation excluded (reported apart), and
each figure's ratio to k = 0.

    python benchmarks/bench_distortion.py [--repeat 30] [--cameras 8]
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np
from bench_views import median_s  # this folder's: the same medians

from camplan.core import Scenario
from camplan.core.kernels import replay as replay_kernels
from camplan.core.kernels import views as view_kernels
from camplan.core.kernels.convention import Robots, columns
from camplan.core.model.camera import Orientation, lens_by_name
from camplan.core.vision.views import Optic, ViewObjective

KS = (0.0, -0.0045, 0.1, 0.3)


def figures(sc, cams, lens, ori, repeat):
    """(objective, maps, replay) seconds per call for ``cams`` with ``lens``."""
    optics = [Optic(lens, ori)] * len(cams)
    obj = ViewObjective(sc, optics, 1)
    k = sc.kernel
    X, Y = np.meshgrid(k.xr, k.yr)
    ball = np.column_stack([X.ravel(), Y.ravel()])
    ok = np.ones(len(ball), bool)
    out = np.empty((len(cams), len(ball)), bool)
    crowd = Robots.absent(len(ball))
    cols = columns(cams)
    return (
        median_s(lambda: obj(cams), repeat),
        median_s(lambda: view_kernels.view_maps(k.xr, k.yr, cols, obj.arrays, obj.h), repeat),
        median_s(
            lambda: replay_kernels.replay_seen(
                cols, obj.arrays, ball, ok, crowd, sc.model.r_B, out
            ),
            repeat,
        ),
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=30)
    ap.add_argument("--cameras", type=int, default=8, help="cameras of the random layout")
    args = ap.parse_args()
    sc = Scenario.from_preset("ssl-div-a", camera_height=6000)
    f5 = lens_by_name("BFS-U3-51S5C-C-f5")
    ori = Orientation(0, 90, 0)
    cover = np.array(
        [[-3300, -2400, 6000], [3300, -2400, 6000], [-3300, 2400, 6000], [3300, 2400, 6000.0]]
    )
    rng = np.random.default_rng(0)
    n = args.cameras
    rand = np.column_stack(
        [rng.uniform(-5000, 5000, n), rng.uniform(-3500, 3500, n), np.full(n, 6000.0)]
    )
    t0 = time.perf_counter()
    for kk in KS:
        figures(sc, cover[:1], dataclasses.replace(f5, distortion=kk), ori, 1)
    print(f"compilation (first calls, cache as found): {time.perf_counter() - t0:.2f} s")
    print(f"ssl-div-a, {sc.raster.nx} x {sc.raster.ny} raster (50 mm), {f5.name} at 6 m, "
          f"yaw 90; medians of {args.repeat} calls; ratio to k = 0 in the same run\n")  # fmt: skip
    for name, cams in (("4 cameras covering the field", cover),
                       (f"{n} random cameras (holes)", rand)):  # fmt: skip
        print(name)
        print(f"{'k':>8s} {'objective+gradient':>26s} {'coverage+pixel maps':>26s} "
              f"{'replay view test':>26s}")  # fmt: skip
        ref = None
        for kk in KS:
            got = figures(sc, cams, dataclasses.replace(f5, distortion=kk), ori, args.repeat)
            ref = got if ref is None else ref
            cells = [f"{1e3 * t:8.3f} ms ({t / r:4.2f}x)" for t, r in zip(got, ref)]
            print(f"{kk:8.4f} " + " ".join(f"{c:>26s}" for c in cells))
        print()


if __name__ == "__main__":
    main()
