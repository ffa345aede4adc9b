"""Coarse work on threads: whole units (a restart, a tolerance draw, a ranked layout).

The kernels are serial and release the GIL (see ``kernels.flags.PARALLEL_FLAGS``), so units
that each take milliseconds or more run side by side on threads. A parallel region per
kernel call would wait for all of its threads to be scheduled at every call; a unit of
this size waits once. Results come back in the units' order, so they do not depend on
how many threads ran them.
"""

from __future__ import annotations

import os
import threading
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from typing import TypeVar

T = TypeVar("T")
R = TypeVar("R")

#: Set when the program is ending (see :func:`executor`).
_EXITING = threading.Event()
_hooked = False


def serial_blas() -> None:
    """One BLAS thread for numpy, unless the user's environment names a number: call it
    before numpy is imported (the command line does, first thing).

    camplan's matrix products are small (3 x 3 rotations, a raster's resampling), and
    OpenBLAS's threads, started at numpy's import, cost about 0.1 s of processor time each
    process and compete with the work on a busy machine. Worker processes inherit it.
    """
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def executor(n: int, prefix: str):
    """A thread pool of ``n`` threads named ``prefix_i``. At the program's end, before the
    interpreter waits for the pool's threads, :func:`exiting` turns true, so that work a
    caller dropped without closing it (a solve left unclosed) can see it and stop."""
    from concurrent.futures import ThreadPoolExecutor

    global _hooked
    if not _hooked:
        _hooked = True
        try:
            # Threading's exit hooks run last-registered first: this one is registered after
            # concurrent.futures registered the hook that joins the pools' threads.
            threading._register_atexit(_EXITING.set)  # type: ignore[attr-defined]
        except (AttributeError, RuntimeError):  # another Python, or already at its end
            pass
    return ThreadPoolExecutor(n, thread_name_prefix=prefix)


def exiting() -> bool:
    """The program is ending: its main thread has returned and nobody will read a
    result any more."""
    return _EXITING.is_set() or not threading.main_thread().is_alive()


#: The most threads camplan uses for one job.
MAX_THREADS = 64


def threads(units: int | None = None) -> int:
    """Threads for a job of ``units`` units: ``CAMPLAN_THREADS`` where set (1: one at a
    time, on the calling thread), else the cores this process may use; never more than
    the units."""
    n = thread_setting()
    if n is None:
        try:
            n = len(os.sched_getaffinity(0))
        except AttributeError:
            n = os.cpu_count() or 1
    n = max(1, min(n, MAX_THREADS))
    return n if units is None else max(1, min(n, units))


def thread_setting() -> int | None:
    """``CAMPLAN_THREADS`` as a number of threads (None: not set). A value that is not a
    whole number from 1 to :data:`MAX_THREADS` is refused (ValueError naming the
    variable: the command line checks it before any work, as it checks a flag)."""
    raw = os.environ.get("CAMPLAN_THREADS", "").strip()
    if not raw:
        return None
    if raw.isdigit() and 1 <= int(raw) <= MAX_THREADS:
        return int(raw)
    raise ValueError(
        f"CAMPLAN_THREADS: must be a whole number of threads from 1 to {MAX_THREADS} "
        f"(1: one at a time), got {raw[:40]!r}"
    )


def ordered(
    fn: Callable[[T], R], items: Iterable[T], n_threads: int | None = None, stop=None
) -> Iterator[R]:
    """``fn(item)`` for each item, in the items' order, computed up to ``n_threads`` at a
    time (default :func:`threads`; 1: on the caller's thread, one after the other).

    A generator: an item's result is yielded once it and every item before it are done.
    ``stop`` (a callable), once true, starts no further item (those started are still
    finished and yielded). Closing the generator waits for the items started. An
    exception in ``fn`` is raised at that item's place, after the items before it.
    """
    work = list(items)
    n = threads(len(work)) if n_threads is None else max(1, min(n_threads, max(len(work), 1)))
    if n <= 1:
        for item in work:
            if stop is not None and stop():
                return
            yield fn(item)
        return
    pool = executor(n, "camplan-work")
    try:
        pending: deque = deque()
        it = iter(work)
        exhausted = False

        def top_up() -> None:
            nonlocal exhausted
            while not exhausted and len(pending) < 2 * n:
                if stop is not None and stop():
                    exhausted = True
                    return
                try:
                    item = next(it)
                except StopIteration:
                    exhausted = True
                    return
                pending.append(pool.submit(fn, item))

        top_up()
        while pending:
            result = pending.popleft().result()
            top_up()
            yield result
    finally:
        for f in pending:
            f.cancel()
        pool.shutdown(wait=True)
