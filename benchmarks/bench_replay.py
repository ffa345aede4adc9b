"""Benchmark of the replay kernel (issue: replay). Prints figures; asserts nothing.

    .venv/bin/python benchmarks/bench_replay.py
    .venv/bin/python benchmarks/bench_replay.py --memory-mb 200   (peak memory of a replay)

100 000 sample times x 22 robots x 8 cameras (random positions on the ssl-div-a field,
robots often right next to the ball), straight-down cameras with a lens: median time of
the numba kernel (one thread) against a vectorised NumPy version of the
same test, measured in the same run; compilation measured separately.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from camplan.core import Scenario
from camplan.core.model.camera import Lens
from camplan.core.replay import ReplayData, seen_matrix
from camplan.core.vision.views import Optic


def make(S=100_000, R=22, seed=0):
    rng = np.random.default_rng(seed)
    ball = rng.uniform([-6600, -4800], [6600, 4800], (S, 2))
    robots = np.empty((S, R, 5))  # x, y, height, orientation (none: round robots), colour
    near = 3  # three robots close to the ball, the rest anywhere
    ang = rng.uniform(0, 2 * np.pi, (S, near))
    dist = rng.uniform(111.5, 300, (S, near))
    robots[:, :near, 0] = ball[:, None, 0] + dist * np.cos(ang)
    robots[:, :near, 1] = ball[:, None, 1] + dist * np.sin(ang)
    robots[:, near:, :2] = rng.uniform([-6600, -4800], [6600, 4800], (S, R - near, 2))
    robots[:, :, 2] = 150.0
    robots[:, :, 3] = np.nan
    robots[:, :, 4] = 0.0
    return ReplayData(
        t_s=np.arange(S) * 0.1,
        log=np.zeros(S, int),
        running=np.ones(S, bool),
        ball=ball,
        ball_ok=np.ones(S, bool),
        robots=robots,
        nrob=np.full(S, R, np.int64),
        period_s=0.1,
    )


def numpy_seen(cams, lens_tan, ball, robots, r_R, r_B):
    """Vectorised NumPy: the same view test and segment-cylinder test, all at once."""
    S = ball.shape[0]
    out = np.zeros((S, len(cams)), bool)
    top = 2 * r_B
    for c, (cx, cy, cz) in enumerate(cams):
        depth = cz - r_B
        inview = (np.abs(ball[:, 0] - cx) <= lens_tan[0] * depth) & (
            np.abs(ball[:, 1] - cy) <= lens_tan[1] * depth
        )
        ex = (ball[:, 0] - cx)[:, None]
        ey = (ball[:, 1] - cy)[:, None]
        ee = ex**2 + ey**2
        h = robots[:, :, 2]
        t_h = np.clip((cz - h) / (cz - top), 0.0, None)
        dx = cx - robots[:, :, 0]
        dy = cy - robots[:, :, 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(ee > 0, -(dx * ex + dy * ey) / ee, 1.0)
        t = np.clip(np.maximum(t, t_h), None, 1.0)
        qx, qy = dx + t * ex, dy + t * ey
        hit = (h > top) & (t_h <= 1.0) & (qx**2 + qy**2 <= r_R**2)
        out[:, c] = inview & ~hit.any(axis=1)
    return out


def main():
    sc = Scenario.from_preset("ssl-div-a", grid_step=200)
    lens = Lens(95, 80, (1920, 1200))
    xs = [-4950, -1650, 1650, 4950]
    cams = np.array([[x, y, 6000.0] for y in (-2400, 2400) for x in xs])
    small = make(S=200)
    t0 = time.perf_counter()
    seen_matrix(sc, cams, Optic(lens), small)
    compile_s = time.perf_counter() - t0
    data = make()
    got = seen_matrix(sc, cams, Optic(lens), data)
    ref = numpy_seen(cams, lens.tan_half, data.ball, data.robots, sc.model.r_R, sc.model.r_B)
    agree = float((got == ref).mean())
    t_k = []
    for _ in range(7):
        t = time.perf_counter()
        seen_matrix(sc, cams, Optic(lens), data)
        t_k.append(time.perf_counter() - t)
    t_n = []
    for _ in range(3):
        t = time.perf_counter()
        numpy_seen(cams, lens.tan_half, data.ball, data.robots, sc.model.r_R, sc.model.r_B)
        t_n.append(time.perf_counter() - t)
    print(
        f"replay: {data.samples} samples x {data.robots.shape[1]} robots x {len(cams)} "
        f"cameras; ball hidden from a camera in {100 * (1 - got.mean()):.1f} % of the pairs"
    )
    print(f"  first call (compilation, or loading the numba cache): {compile_s:.2f} s")
    print(
        f"  numba kernel (one thread): median {statistics.median(t_k):.3f} s "
        f"of 7 (min {min(t_k):.3f})"
    )
    print(f"  vectorised NumPy: median {statistics.median(t_n):.3f} s of 3")
    print(
        f"  ratio NumPy / kernel: {statistics.median(t_n) / statistics.median(t_k):.1f}x; "
        f"the two agree on {100 * agree:.4f} % of sample-camera pairs"
    )


CHILD = r"""
import json, resource, sys, time
from camplan.core.cli import main
t = time.perf_counter()
code = main(["replay", "--venue", "--log", sys.argv[1], "--preset", "ssl-div-a", "--quiet",
             "--json"], stdout=open("/dev/null", "w"))
print(json.dumps({"code": code, "s": time.perf_counter() - t,
                  "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def memory(megabytes: float) -> None:
    """Peak resident memory of `camplan replay` (60 Hz) on a simulated log of this size,
    in a fresh process, against a process that only reads the log's summary."""
    import json
    import subprocess
    import sys
    import tempfile
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    from bench_logs import CHILD as INFO_CHILD
    from bench_logs import write_log

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "replay.log"
        size, n = write_log(path, megabytes)

        def child(*argv):
            r = subprocess.run([sys.executable, "-c", *argv], capture_output=True, text=True)
            return json.loads(r.stdout)

        rep = child(CHILD, str(path))
        info = child(INFO_CHILD, "info", str(path))
    print(
        f"replay of a {size / 1e6:.0f} MB simulated log ({n} messages, 60 Hz samples): "
        f"{rep['s']:.1f} s, peak resident {rep['rss_mb']:.0f} MB (target under 300 MB); "
        f"reading the log's summary alone: {info['rss_mb']:.0f} MB"
    )


if __name__ == "__main__":
    import sys

    if len(sys.argv) > 2 and sys.argv[1] == "--memory-mb":
        memory(float(sys.argv[2]))
    else:
        main()
