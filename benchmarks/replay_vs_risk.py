"""Does the paper's surrogate E''' rank layouts like the replay does? (simulated games)

    .venv/bin/python benchmarks/replay_vs_risk.py [--games 4] [--minutes 2] [--boot 300]

For each of several SIMULATED matches (tests/simgame.py's SimMatch, different seeds:
not real data), builds the robot distribution from the match's log (Division B field,
the paper's model: cameras at 4 m that see the whole field), then

- across camera counts: for N = 1..6 optimises a layout on that distribution and
  replays the match against it (lost share, with the ball-in-robot samples left out,
  and dropouts of 0.2 s or more per minute);
- within one count: every restart layout of N = 3 (16 restarts);

and prints the Spearman rank correlation of E''' with the lost share and with the
dropout rate, with 90 % bootstrap intervals: the match's samples are resampled in
blocks of 10 s (with replacement, as many blocks as the match has) and each layout's
figures recomputed on the resampled samples, so the interval shows how much the
correlation owes to which stretches of play were logged.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from camplan.core import Scenario  # noqa: E402
from camplan.core.logs.occupancy import OccupancyOptions, distribution_steps  # noqa: E402
from camplan.core.replay import in_robot, replay_steps, seen_matrix  # noqa: E402
from camplan.core.solver import optimize, run  # noqa: E402
from tests.simgame import SimMatch  # noqa: E402

BLOCK_S = 10.0


def ranks(a) -> np.ndarray:
    """Ranks with ties given their average rank."""
    a = np.asarray(a, float)
    order = np.argsort(a, kind="stable")
    r = np.empty(len(a))
    r[order] = np.arange(len(a), dtype=float)
    for v in np.unique(a):
        sel = a == v
        r[sel] = r[sel].mean()
    return r


def spearman(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    if np.ptp(a) == 0 or np.ptp(b) == 0:
        return float("nan")
    return float(np.corrcoef(ranks(a), ranks(b))[0, 1])


def run_lengths(lost: np.ndarray, log: np.ndarray) -> np.ndarray:
    """Lengths of the runs of consecutive True in ``lost`` within one log (vectorised
    :func:`camplan.core.replay.lost_runs`)."""
    x = lost.astype(np.int8)
    brk = np.ones(len(x) + 1, bool)
    brk[1:-1] = (x[1:] != x[:-1]) | (log[1:] != log[:-1])
    edges = np.flatnonzero(brk)
    lengths = np.diff(edges)
    return lengths[x[edges[:-1]] == 1]


def figures(lost, counted, log, running, period, idx):
    """Lost share and dropouts per minute on the samples ``idx`` (in that order)."""
    c = counted[idx]
    lo = lost[idx]
    share = float(lo.sum() / c.sum()) if c.sum() else 0.0
    runs = run_lengths(lo & c, log[idx])
    drops = int((runs * period >= 0.2 - 1e-9).sum())
    minutes = running[idx].sum() * period / 60.0
    return share, (drops / minutes if minutes else 0.0)


def blocks(n_samples: int, period: float, rng, boot: int):
    per = max(1, int(round(BLOCK_S / period)))
    starts = np.arange(0, n_samples, per)
    for _ in range(boot):
        pick = rng.choice(starts, size=len(starts), replace=True)
        yield np.concatenate([np.arange(s, min(s + per, n_samples)) for s in pick])


def study(seed: int, minutes: float, boot: int, tmp: Path) -> dict:
    log = tmp / f"match{seed}.log"
    SimMatch(duration_s=60 * minutes, seed=seed).write(log)
    base = Scenario.from_preset("ssl-div-b", camera_height=4000)
    dist = run(distribution_steps([log], base.raster, OccupancyOptions())).distribution
    sc = base.with_distribution(dist)
    data = run(replay_steps([log], OccupancyOptions(rate_hz=60.0)))
    inside = in_robot(sc, data)
    counted = data.running & data.ball_ok & ~inside
    layouts = []  # (group, E''', lost (S,) bool)
    for n in range(1, 7):
        r = optimize(sc, n, seed=seed)
        seen = seen_matrix(sc, r.cameras, None, data).any(axis=1)
        layouts.append(("N", r.value, counted & ~seen))
    r3 = optimize(sc, 3, seed=seed + 100, restarts=16)
    for f, cams, _ in r3.candidates:
        seen = seen_matrix(sc, cams, None, data).any(axis=1)
        layouts.append(("3", f, counted & ~seen))
    full = np.arange(data.samples)
    out = {"seed": seed, "samples": data.samples, "in_robot": float(inside[data.ball_ok].mean())}
    rng = np.random.default_rng(seed)
    resamples = list(blocks(data.samples, data.period_s, rng, boot))
    for group in ("N", "3"):
        rows = [lay for lay in layouts if lay[0] == group]
        es = [e for _, e, _ in rows]

        def corr(idx, rows=rows, es=es):
            args = (counted, data.log, data.running, data.period_s, idx)
            f = [figures(lo, *args) for *_, lo in rows]
            return spearman(es, [a for a, _ in f]), spearman(es, [b for _, b in f]), f

        rl, rd, f = corr(full)
        boots = np.array([corr(idx)[:2] for idx in resamples])
        out[group] = {
            "E": es,
            "lost": [a for a, _ in f],
            "drops": [b for _, b in f],
            "rho_lost": rl,
            "rho_drops": rd,
            "ci_lost": tuple(np.nanpercentile(boots[:, 0], [5, 95])),
            "ci_drops": tuple(np.nanpercentile(boots[:, 1], [5, 95])),
        }
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--games", type=int, default=4)
    ap.add_argument("--minutes", type=float, default=2.0)
    ap.add_argument("--boot", type=int, default=300, help="bootstrap resamples")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        results = [study(seed, args.minutes, args.boot, Path(tmp)) for seed in range(args.games)]
    print(f"{args.games} simulated matches (SimMatch seeds 0-{args.games - 1}), "
          f"{args.minutes:g} min each, Division B, the paper's model at 4 m; Spearman rank "
          f"correlation of E''' with the replayed figures, 90 % bootstrap intervals over "
          f"{BLOCK_S:g} s blocks ({args.boot} resamples)\n")  # fmt: skip
    print(
        "| match | ball in a robot | across N = 1..6: lost share | dropouts/min "
        "| within N = 3 (16 restarts): lost share | dropouts/min |"
    )
    print("|---|---|---|---|---|---|")

    def cell(d, key):
        lo, hi = d[f"ci_{key}"]
        return f"{d[f'rho_{key}']:+.2f} [{lo:+.2f}, {hi:+.2f}]"

    for r in results:
        cells = [cell(r[g], k) for g in ("N", "3") for k in ("lost", "drops")]
        print(f"| {r['seed']} | {100 * r['in_robot']:.2f} % | " + " | ".join(cells) + " |")
    print()
    for r in results:
        n = r["N"]
        trip = zip(n["E"], n["lost"], n["drops"])
        row = ", ".join(
            f"N={k + 1}: {e:.2f} mm / {100 * lo:.2f} % / {d:.1f}"
            for k, (e, lo, d) in enumerate(trip)
        )
        print(f"match {r['seed']} (E''' / lost share / dropouts per min): {row}")
        w = r["3"]
        print(f"  N = 3 restarts: E''' {min(w['E']):.3f}..{max(w['E']):.3f} mm, lost share "
              f"{100 * min(w['lost']):.2f}..{100 * max(w['lost']):.2f} %")  # fmt: skip


if __name__ == "__main__":
    main()
