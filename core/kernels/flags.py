"""The kernels' compiler flags, and where numba keeps their compiled code.

numba's on-disk cache checks only the file that defines a kernel: a change to a kernel it
calls in another file would go unseen, and a stale compiled caller would be loaded. So
the cache folder is keyed on the fingerprint of every kernel module's source (and of
numba's and Python's versions): any change to any kernel gives a fresh folder, and the
kernels are free to live one module per idea. Importing this module sets the folder
before any kernel is defined; every kernel module imports its flags from here.

The folder is ``NUMBA_CACHE_DIR``/<fingerprint> when that is set (the packaged app sets
it), else ``__pycache__/numba/<fingerprint>`` beside the kernels when that can be
written, else the user's cache folder (``$XDG_CACHE_HOME/camplan/numba/<fingerprint>``).
Folders of other fingerprints beside it are removed once they are a week old.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import sys
import time
from pathlib import Path
from typing import Any

import numba

#: The kernel modules whose sources key the cache (every one that defines a kernel).
KERNEL_MODULES = ("risk", "views", "replay", "smooth", "labels", "restart", "framing", "tables")
#: Folders of other fingerprints are removed when they are older than this (s).
STALE_S = 7 * 24 * 3600


def fingerprint(here: Path | None = None) -> str:
    """The kernel modules' sources (in folder ``here``, default this package's), this
    module's and the calling convention's, with numba's and Python's versions, hashed."""
    h = hashlib.sha256()
    here = Path(__file__).parent if here is None else here
    for name in ("flags", "convention", *KERNEL_MODULES):
        h.update(name.encode())
        try:
            h.update((here / f"{name}.py").read_bytes())
        except OSError:  # no source to read (numba then cannot cache it either)
            h.update(b"?")
    h.update(f"{numba.__version__} {sys.version_info[:3]}".encode())
    return h.hexdigest()[:16]


def _writable(folder: Path) -> bool:
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = folder / f".probe-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
        return True
    except OSError:
        return False


def _prune(base: Path, keep: str) -> None:
    """Remove the folders of other fingerprints under ``base`` that are a week old."""
    now = time.time()
    try:
        entries = list(base.iterdir())
    except OSError:
        return
    for d in entries:
        if d.name == keep or len(d.name) != 16 or d.name.strip("0123456789abcdef"):
            continue  # not a fingerprint's folder
        if not d.is_dir():
            continue
        try:
            if now - d.stat().st_mtime > STALE_S:
                shutil.rmtree(d, ignore_errors=True)
        except OSError:
            pass


def cache_folder() -> Path | None:
    """Where the kernels' compiled code is kept (None: nowhere writable; numba then
    compiles at every start, which still works)."""
    fp = fingerprint()
    given = os.environ.get("NUMBA_CACHE_DIR")
    if given and Path(given).name == fp:  # set so by this module in a parent process
        return Path(given) if _writable(Path(given)) else None
    if given:
        bases = [Path(given)]
    else:
        user = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
        bases = [Path(__file__).parent / "__pycache__" / "numba", user / "camplan" / "numba"]
    for base in bases:
        if _writable(base / fp):
            _prune(base, fp)
            return base / fp
    return None


def _use_cache_folder() -> bool:
    folder = cache_folder()
    if folder is None:
        return False
    # in the environment too: numba reads its configuration from it again whenever a
    # NUMBA_ variable changes, and the log readers' worker processes inherit it
    os.environ["NUMBA_CACHE_DIR"] = str(folder)
    numba.config.CACHE_DIR = str(folder)  # type: ignore[attr-defined]
    return True


#: Whether the kernels are cached (the folder could be written).
CACHED = _use_cache_folder()

#: The one place where the kernels' compiler flags are set. nogil: the GUI calls
#: these from a worker thread; cache: the second start does not compile again.
FLAGS: dict[str, Any] = {
    "cache": CACHED,
    "nogil": True,
    # fastmath without "nnan" and "ninf": the kernels use inf sentinels and NaN fills, which
    # those two would let the compiler assume away.
    "fastmath": {"nsz", "arcp", "contract", "afn", "reassoc"},
    "error_model": "numpy",
    "boundscheck": False,
}
#: The point test of a view (and what is computed alongside it) is compiled without
#: fastmath: it must give the same bit wherever it is used (a point exactly on a view's
#: edge), and fastmath lets each caller fuse and reorder it differently.
EXACT_FLAGS: dict[str, Any] = {**FLAGS, "fastmath": False}
#: The kernels that loop over rows or chunks of samples (once numba ``prange`` regions) are
#: serial too: each call runs on the thread that makes it. camplan's parallel work is
#: coarse (whole restarts of a solve, layouts of a ranking, draws of a tolerance study and
#: cameras' limits: see core/pool.py), because a parallel region per kernel call
#: waits for every one of its threads to be scheduled, and on a busy machine that cost
#: more than the work (2-2.7x one thread with two busy processes on two cores).
#: Serial kernels are nogil and keep no state, so any number of threads may call them at
#: once (numba's workqueue threading layer, which must not be entered twice at once, is
#: never used).
PARALLEL_FLAGS: dict[str, Any] = dict(FLAGS)
