"""Benchmark of the log reader (issue: robot distributions from logs). Prints figures.

    .venv/bin/python benchmarks/bench_logs.py [--mb 200] [--keep PATH]

Writes a simulated log (never real data: 22 robots on the ssl-div-a field, four cameras
at 60 Hz in a 2 x 2 tiling with overlap, referee at 10 Hz, geometry at 1 Hz; one minute
of play repeated with shifted receiver timestamps up to the requested size), then reads
it in fresh processes and reports throughput and peak resident memory for `logs info`
and a distribution (uncompressed and from `.log.gz`), against decoding every frame (the
reader before lazy decoding) and against the cameras' sampler in Python (the sampler
before its kernel) in the same run; two logs read with --jobs 1 and --jobs 2;
and a second build from the sample cache against the first.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from camplan.core.logs.reader import _HEADER, MAGIC, REFEREE, VISION_2014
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
import json, os, resource, sys, time
from camplan.core import Scenario
from camplan.core.logs.reader import LogReader
from camplan.core.logs.occupancy import OccupancyOptions, distribution_steps, read_log_steps
from camplan.core.logs.samplecache import SampleCache
from camplan.core.logs.reader import _framing_kernel
from camplan.core.logs.sampling import _read
from camplan.core.logs.binning import bin_samples
from camplan.core.logs.workers import set_worker_start
from camplan.core.solver import run
mode, jobs, paths = sys.argv[1], int(sys.argv[2]), sys.argv[3:]
raster = Scenario.from_preset("ssl-div-a").raster
opts = OccupancyOptions(source="vision", team=os.environ.get("BENCH_TEAM", "all"))
set_worker_start("fork")  # as the command line does (--jobs workers forked from it)
t = time.perf_counter()
_framing_kernel()  # numba loads the compiled kernels: reported apart
from collections import Counter
from camplan.core.logs.store import KernelVision
KernelVision(1, Counter()).sample(0, 1, 0)  # (the cameras' tables' one entry point)
load = time.perf_counter() - t
if mode == "load":
    print(json.dumps({"load_s": load}))
    sys.exit()
t = time.perf_counter()
if mode == "info":
    occ = run(read_log_steps(paths[0], None, opts))
elif mode == "all-frames":  # the reference: every frame decoded, as before lazy decoding
    reader = LogReader(paths[0])
    occ = bin_samples(run(_read(reader, opts, 0, 1, 4096, None, True)), raster, opts)
elif mode == "python-sampler":  # the reference: the cameras' frames in Python (PythonVision)
    reader = LogReader(paths[0])
    occ = bin_samples(run(_read(reader, opts, 0, 1, 4096, None, False, False)), raster, opts)
elif mode == "cached":
    occ = run(read_log_steps(paths[0], raster, opts, cache=SampleCache()))
else:
    res = run(distribution_steps(paths, raster, opts, jobs=jobs))
    occ = type("O", (), {"summary": res.summaries[0]})()
el = time.perf_counter() - t
# the peak resident memory of this process since it started (VmHWM: not the parent's
# pages before exec, which ru_maxrss counts)
hwm = [l for l in open("/proc/self/status") if l.startswith("VmHWM")][0].split()[1]
print(json.dumps({"s": el, "load_s": load, "messages": occ.summary.messages["total"],
                  "counted": occ.summary.samples.get("counted", 0),
                  "rss_mb": int(hwm) / 1024}))
"""


def child(mode, paths, jobs=1, env=None):
    p = subprocess.run(
        [sys.executable, "-c", CHILD, mode, str(jobs), *map(str, paths)],
        capture_output=True,
        text=True,
        check=True,
        env={**os.environ, **(env or {})},
    )
    return json.loads(p.stdout)


def median(values):
    v = sorted(values)
    return v[len(v) // 2]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--mb", type=float, default=200.0, help="size of the generated log")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--keep", help="write the log here and keep it")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        path = Path(args.keep) if args.keep else tmp / "bench.log"
        t = time.perf_counter()
        size, n = write_log(path, args.mb)
        print(
            f"simulated log: {size / 1e6:.1f} MB, {n} messages "
            f"(written in {time.perf_counter() - t:.1f} s)"
        )
        second = tmp / "second.log"  # another log (another sha256), copied in chunks
        shutil.copyfile(path, second)
        with open(second, "r+b") as fh:
            fh.seek(-1, 2)
            last = fh.read(1)
            fh.seek(-1, 2)
            fh.write(bytes([last[0] ^ 1]))
        gz = tmp / "bench.log.gz"
        t = time.perf_counter()
        subprocess.run(["gzip", "-6", "-k", "-c", str(path)], stdout=gz.open("wb"), check=True)
        print(f"gzip -6: {gz.stat().st_size / 1e6:.1f} MB (in {time.perf_counter() - t:.1f} s)")
        base = subprocess.run(
            [
                sys.executable,
                "-c",
                "import camplan.core.logs.occupancy;"
                "print([int(l.split()[1]) / 1024 for l in open('/proc/self/status')"
                " if l.startswith('VmHWM')][0])",
            ],
            capture_output=True,
            text=True,
            check=True,
        )
        print(
            f"resident memory of a process that has only imported camplan: "
            f"{float(base.stdout):.0f} MB"
        )
        rows = {}
        for label, mode, paths, jobs in (
            ("logs info", "info", [path], 1),
            ("distribution, every frame decoded (reference)", "all-frames", [path], 1),
            ("distribution, the sampler in Python (reference)", "python-sampler", [path], 1),
            ("distribution", "distribution", [path], 1),
            ("distribution from .log.gz", "distribution", [gz], 1),
        ):
            runs = [child(mode, paths, jobs) for _ in range(args.repeat)]
            med = median(r["s"] for r in runs)
            rows[label] = med
            rss = max(r["rss_mb"] for r in runs)
            print(
                f"{label:>48}: median {med:.2f} s -> {size / 1e6 / med:.1f} MB/s "
                f"(uncompressed), {runs[0]['messages'] / med:,.0f} messages/s; "
                f"peak RSS {rss:.0f} MB"
            )
        ref = rows["distribution, every frame decoded (reference)"]
        print(f"lazy decoding: {ref / rows['distribution']:.2f}x decoding every frame")
        py = rows["distribution, the sampler in Python (reference)"]
        print(f"the kernel's sampler: {py / rows['distribution']:.2f}x the sampler in Python")
        loads = [child("load", [], 1)["load_s"] for _ in range(args.repeat)]
        print(
            f"loading the compiled kernels (once a process, not in the figures above): "
            f"median {median(loads):.2f} s"
        )

        # two logs, one process at a time and two at once (wall time of the whole build)
        pairs = []
        for _ in range(args.repeat):
            one = child("distribution", [path, second], 1)["s"]
            two = child("distribution", [path, second], 2)["s"]
            pairs.append((one, two))
        one, two = median(p[0] for p in pairs), median(p[1] for p in pairs)
        ratios = sorted(a / b for a, b in pairs)
        print(
            f"two logs: --jobs 1 {one:.2f} s, --jobs 2 {two:.2f} s: {one / two:.2f}x "
            f"(pairs: {', '.join(f'{r:.2f}' for r in ratios)})"
        )

        # the same, as whole commands (start-up, imports, writing the file included)
        pairs = []
        for _ in range(args.repeat):
            walls = []
            for jobs in (1, 2):
                t = time.perf_counter()
                subprocess.run(
                    [sys.executable, "-m", "camplan.core.cli", "distribution", str(path),
                     str(second), "--preset", "ssl-div-a", "--no-cache", "--quiet",
                     "--out", str(tmp / "d.npz"), "--jobs", str(jobs)],
                    check=True, stdout=subprocess.DEVNULL,
                )  # fmt: skip
                walls.append(time.perf_counter() - t)
            pairs.append(tuple(walls))
        one, two = median(p[0] for p in pairs), median(p[1] for p in pairs)
        ratios = sorted(a / b for a, b in pairs)
        print(
            f"two logs, whole `camplan distribution` commands: --jobs 1 {one:.2f} s, "
            f"--jobs 2 {two:.2f} s: {one / two:.2f}x "
            f"(pairs: {', '.join(f'{r:.2f}' for r in ratios)})"
        )

        # the sample cache: a first build fills it, a second (another team) reuses it
        firsts, seconds = [], []
        for k in range(args.repeat):
            env = {"XDG_CACHE_HOME": str(tmp / f"cache{k}")}
            firsts.append(child("cached", [path], 1, env)["s"])
            seconds.append(child("cached", [path], 1, {**env, "BENCH_TEAM": "yellow"})["s"])
        f, s2 = median(firsts), median(seconds)
        print(
            f"sample cache: first build {f:.2f} s, second (another team) {s2:.3f} s "
            f"= {100 * s2 / f:.1f} % of the first"
        )


if __name__ == "__main__":
    main()
