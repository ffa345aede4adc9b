"""Does the paper's surrogate E''' rank layouts like the replayed lost share does?

    .venv/bin/python benchmarks/replay_vs_risk.py [--minutes 3] [--keep game.log]

Writes a SIMULATED game (not real data: 5 against 5 on the f180-2006 field, robots on
smooth random paths, the ball dribbled at a robot's front and passed between robots,
tracker packets at 50 Hz, referee running), builds the robot distribution from it, then
for N = 1..8 optimises a layout on that distribution and replays the game against it.
Also, for N = 4, compares all restart layouts: E''' against lost share.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from camplan.core import Scenario
from camplan.core.logs import REFEREE, TRACKER, LogWriter
from camplan.core.occupancy import OccupancyOptions, distribution_steps
from camplan.core.replay import replay, replay_steps
from camplan.core.solver import optimize, run
from camplan.resources import ssl_referee_pb2, ssl_tracker_pb2

T0 = 1_700_000_000 * 10**9


def simulate(path: Path, minutes: float, seed: int = 0) -> None:
    rng = np.random.default_rng(seed)
    n = 10
    hx, hy = 2350.0, 1600.0
    freq = rng.uniform(0.05, 0.25, (n, 2, 3))
    phase = rng.uniform(0, 2 * np.pi, (n, 2, 3))
    amp = rng.uniform(0.2, 0.5, (n, 2, 3))
    centre = np.column_stack([np.where(np.arange(n) < 5, -800.0, 800.0), rng.uniform(-400, 400, n)])

    def pos(t):
        s = (amp * np.sin(2 * np.pi * freq * t + phase)).sum(axis=2)
        p = centre + s * np.array([hx, hy])
        return np.clip(p, [-hx, -hy], [hx, hy])

    dt = 0.02
    steps = int(minutes * 60 / dt)
    owner, next_pass, pass_from, pass_t = 0, 2.0, None, 0.0
    ball = np.zeros(2)
    with LogWriter(path) as w:
        for k in range(steps):
            t = k * dt
            p = pos(t)
            vel = (pos(t + dt) - p) / dt
            if t >= next_pass:  # pass to another robot
                pass_from = ball.copy()
                owner = int(rng.integers(0, n))
                pass_t = t
                next_pass = t + rng.uniform(1.0, 4.0)
            heading = vel[owner] / max(np.hypot(*vel[owner]), 1e-6)
            at_feet = p[owner] + heading * (90 + 21.5 + 5)
            if pass_from is not None and t - pass_t < 0.5:
                f = (t - pass_t) / 0.5
                ball = (1 - f) * pass_from + f * at_feet
            else:
                ball = at_feet
            # no robot stands on the ball: others keep clear of it (the owner touches it)
            for i in range(n):
                d = p[i] - ball
                dist = float(np.hypot(*d))
                if i != owner and dist < 121.5:
                    p[i] = ball + (d / dist if dist > 0 else np.array([1.0, 0.0])) * 121.5
            pkt = ssl_tracker_pb2.TrackerWrapperPacket(uuid="sim", source_name="simulated")
            fr = pkt.tracked_frame
            fr.timestamp = T0 / 1e9 + t
            for i in range(n):
                r = fr.robots.add()
                r.robot_id.id = i % 5
                r.robot_id.team_color = 1 if i < 5 else 2
                r.pos.x, r.pos.y = p[i] / 1000
            b = fr.balls.add()
            b.pos.x, b.pos.y, b.pos.z = ball[0] / 1000, ball[1] / 1000, 0.0
            w.write(T0 + int(t * 1e9), TRACKER, pkt)
            if k % 5 == 0:
                ref = ssl_referee_pb2.Referee(stage=1 if t < minutes * 30 else 4, command=2)
                ref.yellow.name, ref.blue.name = "Sim Yellow", "Sim Blue"
                ref.blue_team_on_positive_half = t < minutes * 30
                w.write(T0 + int(t * 1e9) + 1000, REFEREE, ref)


def spearman(a, b) -> float:
    ra = np.argsort(np.argsort(a))
    rb = np.argsort(np.argsort(b))
    return float(np.corrcoef(ra, rb)[0, 1])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--minutes", type=float, default=3.0)
    ap.add_argument("--keep", help="write the simulated log here")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(args.keep) if args.keep else Path(tmp) / "simulated.log"
        simulate(log, args.minutes)
        base = Scenario.from_preset("f180-2006")
        dist = run(distribution_steps([log], base.raster, OccupancyOptions())).distribution
        sc = base.with_distribution(dist)
        data = run(replay_steps([log]))
        counted = int((data.running & data.ball_ok).sum())
        print(f"simulated game: {args.minutes:g} min, {data.samples} samples, {counted} counted")
        print("| N | E''' (mm) | replayed lost share |")
        print("|---|---|---|")
        es, ls = [], []
        for n in range(1, 9):
            r = optimize(sc, n, seed=0)
            rp = replay(sc, r.cameras, None, data)
            es.append(r.value)
            ls.append(rp.lost_share)
            print(f"| {n} | {r.value:.3f} | {100 * rp.lost_share:.2f} % |")
        print(f"Spearman rank correlation over N = 1..8: {spearman(es, ls):.3f}")
        r4 = optimize(sc, 4, seed=1, restarts=30)
        e4, l4 = [], []
        for f, cams, _ in r4.candidates:
            e4.append(f)
            l4.append(replay(sc, cams, None, data).lost_share)
        best_e = int(np.argmin(e4))
        print(
            f"N = 4, {len(e4)} restart layouts: E''' {min(e4):.3f}..{max(e4):.3f} mm, lost "
            f"share {100 * min(l4):.2f}..{100 * max(l4):.2f} %; Spearman "
            f"{spearman(e4, l4):.3f}; the best E''' layout has lost share "
            f"{100 * l4[best_e]:.2f} % (rank {1 + sorted(l4).index(l4[best_e])} of "
            f"{len(l4)} by lost share)"
        )


if __name__ == "__main__":
    main()
