"""The first build of a distribution on every log shape the archives hold. Prints figures.

    .venv/bin/python benchmarks/bench_shapes.py [--mb 250] [--repeat 3] [--busy N]
                                                [--only TEXT]

Each shape of tests/logshapes.py (written there from the published message definitions,
by an encoder that shares no code with camplan's reader; all simulated) is written to a
temporary file of ``--mb`` MB, then read by the whole command a user types first,

    camplan distribution LOG --preset ssl-div-a --no-cache --quiet --out D.npz

in a fresh process with an empty cache folder (``XDG_CACHE_HOME``), ``--repeat`` times.
It prints the median wall time and MB/s of the file, and the same net of the command's
start-up (the same command on a log of a few frames, measured in the same run: Python,
imports, the compiled kernels' load). The project's own benchmark log
(benchmarks/bench_logs.py, written by the protobuf runtime) is measured with them.
``CAMPLAN_THREADS=1``; ``--busy N`` runs N busy processes throughout. Run it with the
Python of an environment that holds what a user's install holds (scipy, for one, makes
numba import ``scipy.linalg`` at its start: 0.7 s more a command).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # tests.logshapes

from bench_logs import write_log  # noqa: E402  (benchmarks/, on the path as a script)
from busy import busy_processes  # noqa: E402

from tests import logshapes  # noqa: E402


def command(log: Path, out: Path, cache: Path) -> float:
    env = {**os.environ, "XDG_CACHE_HOME": str(cache), "CAMPLAN_THREADS": "1"}
    env.pop("PYTHONDONTWRITEBYTECODE", None)  # Python's .pyc written, as on a user's machine
    t = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "camplan.core.cli", "distribution", str(log), "--preset",
         "ssl-div-a", "--no-cache", "--quiet", "--out", str(out)],
        check=True, stdout=subprocess.DEVNULL, env=env,
    )  # fmt: skip
    return time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--mb", type=float, default=250.0, help="size of each log")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--busy", type=int, default=0, help="busy background processes")
    ap.add_argument("--only", default="", help="only the shapes whose name holds this")
    args = ap.parse_args()
    shapes = [("the benchmark log (bench_logs.py)", None)]
    shapes += [(s.name, s) for s in logshapes.SHAPES]
    shapes = [(n, s) for n, s in shapes if args.only.lower() in n.lower()]
    with tempfile.TemporaryDirectory() as tmp, busy_processes(args.busy):
        tmp = Path(tmp)
        tiny = tmp / "tiny.log"
        logshapes.write(logshapes.SHAPES[0], tiny, 0.01, block_s=1.0)
        command(tiny, tmp / "d.npz", tmp / "cache-warm")  # numba's cache filled
        starts = [command(tiny, tmp / "d.npz", tmp / f"c{k}") for k in range(args.repeat)]
        start = statistics.median(starts)
        print(f"{os.cpu_count()} cores, {args.busy} busy background process(es), "
              f"CAMPLAN_THREADS=1; {args.mb:g} MB per log, median of {args.repeat}")  # fmt: skip
        print(f"start-up (the same command on a log of 60 frames): median {start:.2f} s "
              f"({', '.join(f'{s:.2f}' for s in starts)})")  # fmt: skip
        print(f"{'shape':<52} {'MB':>6} {'wall s':>7} {'MB/s':>6} {'net MB/s':>9}")
        for name, shape in shapes:
            log = tmp / "shape.log"
            if shape is None:
                size, _ = write_log(log, args.mb)
            else:
                size = logshapes.write(shape, log, args.mb)["bytes"]
            walls = [command(log, tmp / "d.npz", tmp / f"cache-{name[:3]}-{k}")
                     for k in range(args.repeat)]  # fmt: skip
            wall = statistics.median(walls)
            mb = size / 1e6
            print(f"{name:<52} {mb:6.0f} {wall:7.2f} {mb / wall:6.0f} "
                  f"{mb / max(wall - start, 1e-9):9.0f}", flush=True)  # fmt: skip
            log.unlink()


if __name__ == "__main__":
    main()
