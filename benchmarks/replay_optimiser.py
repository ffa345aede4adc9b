"""Optimise the replayed loss itself: the smoothed lost share's gradient descent against
ranking the restarts and a compass search, at equal wall time, on held-out games.

    .venv/bin/python benchmarks/replay_optimiser.py [--cameras 2,4] [--games 30] [--fit 6]
        [--minutes 3] [--splits 6] [--seed 200]

SIMULATED matches (tests/simgame.py's SimMatch; not real data). Each split draws ``--fit``
of the matches at random to fit on (their distribution for E''', their replay for the
loss) and judges the layouts on all the others, which neither method has seen (many, so
that the judging itself is not what decides). Division B,
the paper's model (cameras that see the whole field) at 4 m. Both methods start from the
same E''' optimum (16 restarts). Two uses of the descent: from the E''' optimum
(``optimize_loss``, its defaults), and from the restart layout ranked best by replay
(``rank_and_polish(polish="descent")``). After each, today's ranking + compass search
(``rank_and_polish``) is allowed as many replays as fit in that one's time (measured in
the same run), counting the ranking of the restarts, and stops earlier where it
converges. Both search on the samples mirrored (their default); after the descent from
the E''' optimum the compass search as it was before that default (``mirror=False``) is
timed too. The matches' seeds (default 200 on) are not the ones the descent's trust
region, its stopping rule and the mirroring were chosen on (100-129).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from camplan.core import Scenario  # noqa: E402
from camplan.core.logs.occupancy import OccupancyOptions, distribution_steps  # noqa: E402
from camplan.core.replay import optimize_loss, rank_and_polish, replay, replay_steps  # noqa: E402
from camplan.core.solver import optimize, run  # noqa: E402
from tests.simgame import SimMatch  # noqa: E402

METHODS = (
    "E'''",
    "descent",
    "compass at its time",
    "compass, not mirrored, at its time",
    "rank + descent",
    "compass at its time ",
)


def one(sc, n, train, test):
    """Per method: (fitted %, held-out %, seconds, replays allowed / used by a compass)."""

    def lost(cams, data):
        return 100 * replay(sc, cams, None, data).lost_share

    start = optimize(sc, n, seed=0, restarts=16)
    replay(sc, start.cameras, None, train)  # compile outside the timings
    t0 = time.perf_counter()
    for _ in range(3):
        replay(sc, start.cameras, None, train)
    t_eval = (time.perf_counter() - t0) / 3

    def compass_for(seconds, mirror=True):
        budget = max(1, int(seconds / t_eval) - len(start.candidates))
        t0 = time.perf_counter()
        c = rank_and_polish(sc, start, train, max_evals=budget, mirror=mirror)
        return c.cameras, time.perf_counter() - t0, (budget, c.polish["evaluations"])

    t0 = time.perf_counter()
    grad = optimize_loss(sc, start.cameras, train).cameras
    t_grad = time.perf_counter() - t0
    t0 = time.perf_counter()
    ranked = rank_and_polish(sc, start, train, polish="descent").cameras
    t_rank = time.perf_counter() - t0
    out = {"E'''": (start.cameras, start.elapsed_s, None), "descent": (grad, t_grad, None)}
    out["compass at its time"] = compass_for(t_grad)
    out["compass, not mirrored, at its time"] = compass_for(t_grad, mirror=False)
    out["rank + descent"] = (ranked, t_rank, None)
    out["compass at its time "] = compass_for(t_rank)
    return {m: (lost(c, train), lost(c, test), t, b) for m, (c, t, b) in out.items()}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cameras", default="2,4", help="camera counts, comma-separated")
    ap.add_argument("--minutes", type=float, default=3.0)
    ap.add_argument("--games", type=int, default=30, help="matches in all")
    ap.add_argument("--fit", type=int, default=6, help="matches to fit on; the rest judge")
    ap.add_argument("--splits", type=int, default=6)
    ap.add_argument("--seed", type=int, default=200, help="the first match's seed")
    args = ap.parse_args()
    counts = [int(c) for c in args.cameras.split(",")]
    opts = OccupancyOptions(rate_hz=60.0)
    base = Scenario.from_preset("ssl-div-b", camera_height=4000)
    rng = np.random.default_rng(0)
    rows: dict = {n: [] for n in counts}
    with tempfile.TemporaryDirectory() as tmp:
        logs = []
        for k in range(args.games):
            p = Path(tmp) / f"match{args.seed + k}.log"
            SimMatch(duration_s=60 * args.minutes, seed=args.seed + k).write(p)
            logs.append(p)
        half = args.fit
        print(
            f"SIMULATED: {args.games} SimMatch matches (seeds {args.seed}-"
            f"{args.seed + args.games - 1}, {args.minutes:g} min each), Division B, cameras "
            f"at 4 m seeing the whole field; {args.splits} random splits: {half} matches to "
            f"fit on, the other {args.games - half} to judge\n"
        )
        for sp in range(args.splits):
            perm = rng.permutation(args.games)
            fit, held = sorted(perm[:half]), sorted(perm[half:])
            dist = run(
                distribution_steps([logs[i] for i in fit], base.raster, OccupancyOptions())
            ).distribution
            sc = base.with_distribution(dist)
            train = run(replay_steps([logs[i] for i in fit], opts))
            test = run(replay_steps([logs[i] for i in held], opts))
            for n in counts:
                r = one(sc, n, train, test)
                rows[n].append(r)
                fits = " ".join(str(args.seed + i) for i in fit)
                print(
                    f"split {sp} (fit on {fits}), {n} cameras, fitted / held-out share:\n    "
                    + "\n    ".join(
                        f"{m.strip()}: {r[m][0]:.3f} / {r[m][1]:.3f} % ({r[m][2]:.1f} s"
                        + (f"; {r[m][3][0]} replays allowed, {r[m][3][1]} used)" if r[m][3]
                           else ")")
                        for m in METHODS
                    ),
                    flush=True,
                )  # fmt: skip
    print(
        "\n| cameras | layout | lost share, fitted (mean) | lost share, held out (mean) "
        "| time (median) |"
    )
    print("|---|---|---|---|---|")
    for n in counts:
        for m in METHODS:
            fit_ = statistics.mean(r[m][0] for r in rows[n])
            held_ = statistics.mean(r[m][1] for r in rows[n])
            t = statistics.median(r[m][2] for r in rows[n])
            print(f"| {n} | {m.strip()} | {fit_:.3f} % | {held_:.3f} % | {t:.1f} s |")
    print()
    for n in counts:
        for a, b in (("descent", "compass at its time"),
                     ("descent", "compass, not mirrored, at its time"),
                     ("rank + descent", "compass at its time ")):  # fmt: skip
            d = [r[a][1] - r[b][1] for r in rows[n]]
            wins = sum(x < 0 for x in d)
            print(
                f"{n} cameras: held-out share, {a} minus {b.strip()}: mean "
                f"{statistics.mean(d):+.3f} points, per split {', '.join(f'{x:+.3f}' for x in d)}"
                f"; {a} lower in {wins} of {len(d)}"
            )


if __name__ == "__main__":
    main()
