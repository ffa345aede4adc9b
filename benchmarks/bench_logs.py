"""Benchmark of the log reader (issue: robot distributions from logs). Prints figures.

    .venv/bin/python benchmarks/bench_logs.py [--mb 200] [--keep PATH]

Writes a simulated log (never real data: 22 robots on the ssl-div-a field, four cameras
at 60 Hz in a 2 x 2 tiling with overlap, referee at 10 Hz, geometry at 1 Hz; one minute
of play repeated with shifted receiver timestamps up to the requested size), then reads
it in fresh processes and reports throughput and peak resident memory for
(a) `logs info` (framing, protobuf decoding, summary) and (b) a full distribution.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from camplan.core.logs import _HEADER, MAGIC, REFEREE, VISION_2014
from camplan.resources import ssl_referee_pb2, ssl_vision_pb2

T0 = 1_700_000_000 * 10**9


def one_minute():
    """(t_ns, type, payload bytes) for one simulated minute."""
    rng = np.random.default_rng(0)
    n_robots = 22
    phase = rng.uniform(0, 2 * math.pi, (n_robots, 2))
    speed = rng.uniform(0.1, 0.5, (n_robots, 2))
    cams = [(cid, sx, sy) for cid, (sx, sy) in enumerate([(-1, -1), (1, -1), (-1, 1), (1, 1)])]
    out = []
    for k in range(60 * 60):  # 60 Hz frames
        t = k / 60.0
        xy = np.stack(
            [
                5500 * np.sin(speed[:, 0] * t + phase[:, 0]),
                4000 * np.sin(speed[:, 1] * t + phase[:, 1]),
            ],
            axis=1,
        )
        for cid, sx, sy in cams:
            pkt = ssl_vision_pb2.SSL_WrapperPacket()
            det = pkt.detection
            det.frame_number, det.camera_id = k, cid
            det.t_capture = T0 / 1e9 + t
            det.t_sent = det.t_capture + 0.003
            det.t_capture_camera = t
            for i, (x, y) in enumerate(xy):
                if sx * x < -300 or sy * y < -300:  # this camera's quarter plus overlap
                    continue
                r = (det.robots_yellow if i < 11 else det.robots_blue).add()
                r.robot_id, r.x, r.y = i % 11, float(x), float(y)
                r.confidence, r.orientation, r.height = 0.95, 0.3, 150.0
                r.pixel_x, r.pixel_y = 320.0, 240.0
            b = det.balls.add()
            b.x, b.y, b.confidence, b.area = 0.0, 0.0, 0.9, 80
            b.pixel_x, b.pixel_y = 300.0, 200.0
            out.append((T0 + int(t * 1e9) + cid * 1000, VISION_2014, pkt.SerializeToString()))
        if k % 6 == 0:
            ref = ssl_referee_pb2.Referee(
                packet_timestamp=int(T0 / 1000 + t * 1e6),
                stage=1,
                command=2 if t > 1 else 1,
                command_counter=3,
            )
            ref.yellow.name, ref.blue.name = "Simulated Yellow", "Simulated Blue"
            ref.blue_team_on_positive_half = True
            out.append((T0 + int(t * 1e9) + 500, REFEREE, ref.SerializeToString()))
        if k % 60 == 0:
            pkt = ssl_vision_pb2.SSL_WrapperPacket()
            f = pkt.geometry.field
            f.field_length, f.field_width, f.boundary_width = 12000, 9000, 300
            for cid, sx, sy in cams:
                c = pkt.geometry.calib.add()
                c.camera_id = cid
                c.derived_camera_world_tx, c.derived_camera_world_ty = sx * 3000.0, sy * 2250.0
                c.derived_camera_world_tz = 6000.0
            out.append((T0 + int(t * 1e9) + 700, VISION_2014, pkt.SerializeToString()))
    return out


def write_log(path: Path, megabytes: float) -> tuple[int, int]:
    minute = one_minute()
    size = sum(16 + len(p) for _, _, p in minute)
    reps = max(1, math.ceil(megabytes * 1e6 / size))
    n = 0
    with open(path, "wb") as fh:
        fh.write(MAGIC + (1).to_bytes(4, "big"))
        for r in range(reps):
            shift = r * 60 * 10**9
            fh.write(b"".join(_HEADER.pack(t + shift, mt, len(p)) + p for t, mt, p in minute))
            n += len(minute)
    return path.stat().st_size, n


CHILD = r"""
import json, resource, sys, time
from camplan.core import Scenario
from camplan.core.occupancy import OccupancyOptions, read_log_steps
from camplan.core.solver import run
mode, path = sys.argv[1], sys.argv[2]
raster = Scenario.from_preset("ssl-div-a").raster if mode == "distribution" else None
t = time.perf_counter()
occ = run(read_log_steps(path, raster, OccupancyOptions(source="vision")))
el = time.perf_counter() - t
print(json.dumps({"s": el, "messages": occ.summary.messages["total"],
                  "counted": occ.summary.samples.get("counted", 0),
                  "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--mb", type=float, default=200.0, help="size of the generated log")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--keep", help="write the log here and keep it")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(args.keep) if args.keep else Path(tmp) / "bench.log"
        t = time.perf_counter()
        size, n = write_log(path, args.mb)
        print(
            f"simulated log: {size / 1e6:.1f} MB, {n} messages "
            f"(written in {time.perf_counter() - t:.1f} s)"
        )
        base = subprocess.run(
            [
                sys.executable,
                "-c",
                "import resource, camplan.core.occupancy;"
                "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss/1024)",
            ],
            capture_output=True,
            text=True,
            check=True,
        )
        print(
            f"resident memory of a process that has only imported camplan: "
            f"{float(base.stdout):.0f} MB"
        )
        for mode in ("info", "distribution"):
            runs = []
            for _ in range(args.repeat):
                p = subprocess.run(
                    [sys.executable, "-c", CHILD, mode, str(path)],
                    capture_output=True,
                    text=True,
                    check=True,
                    env=dict(os.environ),
                )
                runs.append(json.loads(p.stdout))
            secs = sorted(r["s"] for r in runs)
            med = secs[len(secs) // 2]
            rss = max(r["rss_mb"] for r in runs)
            print(
                f"{mode:>12}: median {med:.2f} s over {args.repeat} runs -> "
                f"{size / 1e6 / med:.1f} MB/s, {runs[0]['messages'] / med:,.0f} messages/s; "
                f"peak RSS {rss:.0f} MB"
                + (f"; {runs[0]['counted']} robot samples" if mode == "distribution" else "")
            )


if __name__ == "__main__":
    main()
