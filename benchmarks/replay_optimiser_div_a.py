"""The replay objective on an organiser's case: Division A with a catalogue lens, two
trusses and a forbidden zone. Ranking + the smoothed descent against ranking + the
compass search at the descent's time, fitted on some simulated matches and judged on
the others.

    .venv/bin/python benchmarks/replay_optimiser_div_a.py [--games 12] [--fit 3]
        [--minutes 1] [--splits 4] [--seed 400]

SIMULATED matches (tests/simgame.py's SimMatch on a 12 x 9 m field, 11 robots a side;
not real data). The plan: 4 cameras with the 1/1.8in-1280x1024-f4 lens at 6 m, turned
90 degrees, on trusses at y = +-3000 mm, no camera over x = -4000..-2000 mm, coverage
required (k = 1). Each split draws ``--fit`` matches to fit on (their distribution for
E''', their replay for the loss) and judges on all the others. Both searches rank the
same 6 E''' restarts by replay (coverage holes first) and polish the best; the compass
search is allowed as many replays as fit in the descent's time (measured in the same
run). Both search on the samples mirrored (their default); the compass search as it was
before that default (``mirror=False``) is timed too, with the same allowance.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from camplan.core import usecases  # noqa: E402
from camplan.core.cli import main as cli  # noqa: E402
from camplan.core.io.layout import Layout  # noqa: E402
from camplan.core.logs.occupancy import OccupancyOptions, distribution_steps  # noqa: E402
from camplan.core.replay import rank_and_polish, replay, replay_steps  # noqa: E402
from camplan.core.solver import run  # noqa: E402
from tests.simgame import MatchParams, SimMatch  # noqa: E402

PLAN_ARGS = [
    "--cameras", "4", "--preset", "ssl-div-a", "--height", "6000",
    "--camera", "1/1.8in-1280x1024-f4", "--orientation", "0,90,0",
    "--truss=-6000,-3000,6000,-3000", "--truss=-6000,3000,6000,3000",
    "--forbid=-4000,-5000,-2000,5000", "--grid-step", "200", "--restarts", "6", "--quiet",
]  # fmt: skip


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--games", type=int, default=12)
    ap.add_argument("--fit", type=int, default=3)
    ap.add_argument("--minutes", type=float, default=1.0)
    ap.add_argument("--splits", type=int, default=4)
    ap.add_argument("--seed", type=int, default=400)
    args = ap.parse_args()
    div_a = MatchParams(field_length=12000.0, field_width=9000.0, robots_per_team=11)
    opts = OccupancyOptions(rate_hz=60.0)
    rng = np.random.default_rng(0)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "plan.json"
        assert cli(["optimize", *PLAN_ARGS, "--out", str(path)]) == 0
        base = Layout.load(path).plan
        logs = []
        for k in range(args.games):
            p = Path(tmp) / f"a{args.seed + k}.log"
            SimMatch(duration_s=60 * args.minutes, seed=args.seed + k, params=div_a).write(p)
            logs.append(p)
        print(
            f"SIMULATED: {args.games} SimMatch Division A matches (seeds {args.seed}-"
            f"{args.seed + args.games - 1}, {args.minutes:g} min each); {args.splits} splits: "
            f"{args.fit} to fit on, the other {args.games - args.fit} to judge\n"
        )
        for sp in range(args.splits):
            perm = rng.permutation(args.games)
            fit, held = sorted(perm[: args.fit]), sorted(perm[args.fit :])
            dist = run(distribution_steps([logs[i] for i in fit], base.scenario.raster,
                                          OccupancyOptions())).distribution  # fmt: skip
            plan = usecases.with_distribution(base, dist)
            sc = plan.scenario
            train = run(replay_steps([logs[i] for i in fit], opts))
            test = run(replay_steps([logs[i] for i in held], opts))
            solved = usecases.solve(plan, 4)
            optics = solved.layout.optics

            def lost(cams, data, optics=optics, sc=sc):
                return 100 * replay(sc, cams, optics, data).lost_share

            lost(solved.layout.cameras, train)  # compile outside the timings
            t0 = time.perf_counter()
            for _ in range(3):
                lost(solved.layout.cameras, train)
            t_eval = (time.perf_counter() - t0) / 3
            t0 = time.perf_counter()
            desc, _ = usecases.replay_objective(plan, solved, train, method="descent")
            t_desc = time.perf_counter() - t0
            budget = max(1, int(t_desc / t_eval) - len(solved.result.candidates))
            t0 = time.perf_counter()
            comp = rank_and_polish(sc, solved.result, train, optics, plan.constraints,
                                   max_evals=budget, coverage_k=plan.coverage_k)  # fmt: skip
            t_comp = time.perf_counter() - t0
            t0 = time.perf_counter()
            plain = rank_and_polish(sc, solved.result, train, optics, plan.constraints,
                                    max_evals=budget, coverage_k=plan.coverage_k,
                                    mirror=False)  # fmt: skip
            t_plain = time.perf_counter() - t0
            r = {
                "E'''": (lost(solved.layout.cameras, train), lost(solved.layout.cameras, test),
                         solved.result.elapsed_s),
                "rank + descent": (lost(desc.cameras, train), lost(desc.cameras, test), t_desc),
                "rank + compass at its time": (lost(comp.cameras, train),
                                               lost(comp.cameras, test), t_comp),
                "rank + compass, not mirrored, at its time": (
                    lost(plain.cameras, train), lost(plain.cameras, test), t_plain),
            }  # fmt: skip
            rows.append(r)
            fits = " ".join(str(args.seed + i) for i in fit)
            print(f"split {sp} (fit on {fits}), fitted / held-out share:\n    " + "\n    ".join(
                f"{m}: {a:.3f} / {b:.3f} % ({t:.1f} s)" for m, (a, b, t) in r.items()
            ) + f"\n    compass: {budget} replays allowed, {comp.polish['evaluations']} used",
                  flush=True)  # fmt: skip
    print("\n| layout | lost share, fitted (mean) | held out (mean) | time (median) |")
    print("|---|---|---|---|")
    for m in rows[0]:
        print(
            f"| {m} | {statistics.mean(r[m][0] for r in rows):.3f} % | "
            f"{statistics.mean(r[m][1] for r in rows):.3f} % | "
            f"{statistics.median(r[m][2] for r in rows):.1f} s |"
        )
    for other in ("rank + compass at its time", "rank + compass, not mirrored, at its time"):
        d = [r["rank + descent"][1] - r[other][1] for r in rows]
        print(
            f"\nheld-out share, rank + descent minus {other}: mean "
            f"{statistics.mean(d):+.3f} points, per split {', '.join(f'{x:+.3f}' for x in d)}; "
            f"descent lower in {sum(x < 0 for x in d)} of {len(d)}"
        )


if __name__ == "__main__":
    main()
