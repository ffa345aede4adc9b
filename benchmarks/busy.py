"""Busy background processes for a benchmark's ``--busy N``: a user's machine is never
idle. Each is a loop in a Python process of its own, stopped when the block ends."""

from __future__ import annotations

import contextlib
import subprocess
import sys


@contextlib.contextmanager
def busy_processes(n: int):
    """``n`` busy processes for the duration of the block (killed at its end, however it
    ends: a benchmark's own child processes, so none is left behind)."""
    procs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(n)]
    try:
        yield procs
    finally:
        for p in procs:
            p.kill()
        for p in procs:
            p.wait()
