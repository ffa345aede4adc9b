"""Start-up time of the window (issue: installable app). Prints figures; asserts nothing.

    .venv/bin/python benchmarks/bench_startup.py [--app PATH] [--repeat 3]

Measures, in fresh processes, the wall time of `camplan gui --screenshot` (start the
program, build the window on the default plan, render it offscreen, write the PNG, exit):
an upper bound of the time until the window appears. Cold: an empty numba cache, so the
kernels compile. Warm: the same cache again. Also `camplan --version`.
With --app, times a packaged app (dist/camplan/camplan) instead of the installed command.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def timed(cmd, env) -> float:
    t = time.perf_counter()
    subprocess.run(cmd, env=env, check=True, capture_output=True)
    return time.perf_counter() - t


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--app", help="the command to time (default: camplan next to python)")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    app = args.app or str(Path(sys.executable).with_name("camplan"))
    tmp = Path(tempfile.mkdtemp(prefix="camplan-startup-"))
    env = dict(
        os.environ,
        QT_QPA_PLATFORM="offscreen",
        NUMBA_CACHE_DIR=str(tmp / "numba"),
        XDG_CACHE_HOME=str(tmp / "cache"),
    )
    shot = [app, "gui", "--screenshot", str(tmp / "w.png")]
    try:
        cold = timed(shot, env)
        warm = [timed(shot, env) for _ in range(args.repeat)]
        version = [timed([app, "--version"], env) for _ in range(args.repeat)]
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(f"app: {app}")
    print(f"window on screen and saved, cold (empty numba cache, kernels compile): {cold:.2f} s")
    print(
        f"window on screen and saved, warm: median {statistics.median(warm):.2f} s "
        f"over {len(warm)} runs (min {min(warm):.2f}, max {max(warm):.2f})"
    )
    print(f"camplan --version: median {statistics.median(version):.2f} s")


if __name__ == "__main__":
    main()
