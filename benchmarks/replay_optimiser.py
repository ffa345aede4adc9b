"""Optimise the replayed loss itself: the smoothed lost share's gradient descent against
ranking the restarts and a compass search, at equal wall time, on held-out games.

    .venv/bin/python benchmarks/replay_optimiser.py [--cameras 2] [--minutes 2]

SIMULATED matches (tests/simgame.py's SimMatch; not real data): the layouts are fitted on
the first half of the matches (their distribution for E''', their replay for the loss)
and judged on the second half, which neither method has seen. Division B, the paper's
model (cameras
that see the whole field) at 4 m. The compass search gets as many replays as fit in the
time the gradient descent took (measured in the same run).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from camplan.core import Scenario  # noqa: E402
from camplan.core.occupancy import OccupancyOptions, distribution_steps  # noqa: E402
from camplan.core.replay import optimize_loss, rank_and_polish, replay, replay_steps  # noqa: E402
from camplan.core.solver import optimize, run  # noqa: E402
from tests.simgame import SimMatch  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cameras", type=int, default=2)
    ap.add_argument("--minutes", type=float, default=2.0)
    ap.add_argument("--games", type=int, default=6, help="matches: half to fit, half to judge")
    ap.add_argument("--starts", type=int, default=4, help="descents: from the best restarts")
    args = ap.parse_args()
    opts = OccupancyOptions(rate_hz=60.0)
    with tempfile.TemporaryDirectory() as tmp:
        logs = []
        for seed in range(args.games):
            p = Path(tmp) / f"match{seed}.log"
            SimMatch(duration_s=60 * args.minutes, seed=seed).write(p)
            logs.append(p)
        base = Scenario.from_preset("ssl-div-b", camera_height=4000)
        half = args.games // 2
        dist = run(distribution_steps(logs[:half], base.raster, OccupancyOptions())).distribution
        sc = base.with_distribution(dist)
        train = run(replay_steps(logs[:half], opts))
        test = run(replay_steps(logs[half:], opts))
        start = optimize(sc, args.cameras, seed=0, restarts=16)
        replay(sc, start.cameras, None, train)  # compile outside the timings
        t0 = time.perf_counter()
        top = sorted(start.candidates, key=lambda c: c[0])[1 : args.starts]
        grad = optimize_loss(sc, start.cameras, train, starts=[c[1] for c in top])
        t_grad = time.perf_counter() - t0
        t0 = time.perf_counter()
        for _ in range(3):
            replay(sc, start.cameras, None, train)
        t_eval = (time.perf_counter() - t0) / 3
        budget = max(1, int(t_grad / t_eval) - len(start.candidates))
        t0 = time.perf_counter()
        comp = rank_and_polish(sc, start, train, max_evals=budget)
        t_comp = time.perf_counter() - t0

    def lost(cams, data):
        return 100 * replay(sc, cams, None, data).lost_share

    print(
        f"{args.cameras} cameras at 4 m, Division B, SimMatch matches 0-{half - 1} to fit "
        f"({train.samples} samples at 60 Hz), {half}-{args.games - 1} to judge "
        f"({test.samples} samples):\n"
    )
    print("| layout | lost share, fitted matches | lost share, held-out matches | time |")
    print("|---|---|---|---|")
    print(
        f"| E''' optimum ({len(start.candidates)} restarts) | {lost(start.cameras, train):.2f} % "
        f"| {lost(start.cameras, test):.2f} % | {start.elapsed_s:.1f} s |"
    )
    print(
        f"| rank the restarts + compass search (allowed {budget} replays, the descent's "
        f"time; used {comp.polish['evaluations']}) | "
        f"{lost(comp.cameras, train):.2f} % | {lost(comp.cameras, test):.2f} % | {t_comp:.1f} s |"
    )
    widths = ", ".join(format(w, "g") for w in dict.fromkeys(s["width_mm"] for s in grad.stages))
    print(
        f"| smoothed lost share, gradient descent from the {args.starts} best restarts "
        f"(widths {widths} mm) | "
        f"{lost(grad.cameras, train):.2f} % | {lost(grad.cameras, test):.2f} % | {t_grad:.1f} s |"
    )
    print("\nstages (width: smoothed -> exact lost share on the fitted matches):")
    for s in grad.stages:
        print(f"  {s['width_mm']:g} mm: {100 * s['smoothed']:.2f} % -> {100 * s['exact']:.2f} % "
              f"({s['iterations']} iterations)")  # fmt: skip


if __name__ == "__main__":
    main()
