"""Reading logs in worker processes: a pool that starts, feeds and stops them (with the
command or the window), passes their progress on and gives their results in task order.
"""

from __future__ import annotations

import pickle
import threading

from camplan.core.steps import run

# -- reading several logs at once, each in a process -------------------------------------------
_PROGRESS = None  # in a worker process: the queue its progress records go to


def report(progress) -> None:
    """From a worker process started by :func:`run_parallel`: send a progress record."""
    if _PROGRESS is not None:
        _PROGRESS.put(("progress", None, progress))


def report_all(gen):
    """In a worker process: drive a reading generator, sending its progress to the parent
    (:func:`report`); returns its result."""
    return run(gen, report)


def _take(counter, n: int):
    """The next task's index (shared by the processes), or None when none is left."""
    with counter.get_lock():
        k = counter.value
        if k >= n:
            return None
        counter.value = k + 1
        return k


def _die_with_parent(parent: int | None) -> None:
    """A worker ends when the process that started it does (killed, SIGTERMed, gone): on
    Linux the kernel sends it SIGKILL then (PR_SET_PDEATHSIG); and a parent that ended
    before that was asked is seen here, and the worker ends at once."""
    import os
    import signal
    import sys

    # a forked worker has its parent's SIGTERM handler (SIGTERM as Ctrl-C, for the command):
    # here SIGTERM, which its parent stops it with, just ends it
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if hasattr(signal, "pthread_sigmask"):  # held back while it was started: see below
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGTERM})
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # 1: PR_SET_PDEATHSIG
        except (OSError, AttributeError):  # pragma: no cover - no prctl: the parent stops us
            pass
    if parent is not None and os.getppid() != parent:
        os._exit(1)


def _worker_loop(worker, tasks, counter, out, parent=None) -> None:
    """A worker process: run ``worker`` on the next task left until none is."""
    global _PROGRESS
    _die_with_parent(parent)
    _PROGRESS = out
    while True:
        k = _take(counter, len(tasks))
        if k is None:
            return
        try:
            result = worker(tasks[k])
        except BaseException as e:  # sent to the parent, which raises it
            try:
                # the queue pickles in a thread of its own, and the parent unpickles:
                # an exception that does not make the round trip is sent as its text
                pickle.loads(pickle.dumps(e))
            except Exception:
                e = RuntimeError(f"{type(e).__name__}: {e}")
            out.put(("error", k, e))
            if not isinstance(e, Exception):
                return
            continue
        out.put(("done", k, result))


#: How worker processes start: "spawn" (a fresh interpreter, safe in a process with threads
#: such as the window's) or "fork" (a copy of this process, with its imports and compiled
#: kernels: a worker starts in milliseconds rather than the ~0.6 s of importing camplan and
#: numba and loading the framing kernel again). The command line asks for fork
#: (:func:`set_worker_start`); it is used only on Linux and only while this process runs no
#: other Python thread, else spawn. (numpy's OpenBLAS threads stop themselves around a fork.)
_START = {"method": "spawn"}


def set_worker_start(method: str) -> None:
    """How --jobs workers start: "spawn" (the default) or "fork" (see :data:`_START`)."""
    if method not in ("spawn", "fork"):
        raise ValueError(f"worker start method {method!r}: expected 'spawn' or 'fork'")
    _START["method"] = method


def _worker_context():
    """The multiprocessing context the workers start in (see :data:`_START`)."""
    import multiprocessing as mp
    import sys

    if (
        _START["method"] == "fork"
        and sys.platform.startswith("linux")
        and threading.active_count() == 1
        and "fork" in mp.get_all_start_methods()
    ):
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()  # a forked worker must not write this process's buffer again
            except (AttributeError, OSError, ValueError):
                pass
        return mp.get_context("fork")
    return mp.get_context("spawn")


def _start_ignoring_interrupts(procs: list, started: list) -> None:
    """Start the worker processes with Ctrl-C (SIGINT) ignored in them: this process
    stops them when it is interrupted, and one interrupted while it starts Python would
    print a fatal error. (An ignored signal stays ignored in the new program.)

    SIGTERM is held back (blocked) while they start: a forked worker would otherwise
    have this process's handler (SIGTERM as Ctrl-C) until it sets its own, and one
    stopped at once (this process failed on the first log) printed a traceback. A
    worker takes SIGTERM again once its own handler is set; this process, once the
    workers are started (a SIGTERM that came meanwhile then arrives)."""
    import signal

    main = threading.current_thread() is threading.main_thread()
    old = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    mask = hasattr(signal, "pthread_sigmask")
    held = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGTERM}) if mask else None
    try:
        for p in procs:
            p.start()
            started.append(p)
    finally:
        if held is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, held)
        if main:
            signal.signal(signal.SIGINT, old)


def run_parallel(worker, tasks: list, jobs: int, cancel=None, inline=None):
    """Run ``worker(task)`` (a module-level function) for every task in up to ``jobs``
    processes (spawned fresh, or forked from a command-line process without threads: see
    :data:`_START`); a generator of the workers' progress records (see :func:`report`)
    returning their results in task order. With ``inline`` (task -> a generator of
    progress returning the same result as ``worker``) this process reads tasks too,
    beside ``jobs`` - 1 workers: it is not left waiting, and one process fewer is started.

    ``cancel`` (a threading.Event) or Ctrl-C stops every worker at once; the tasks not
    finished then give None. A worker's error is raised here; a worker that dies
    (killed, out of memory) is an error naming what was left to read."""
    import queue as _queue

    ctx = _worker_context()
    out = ctx.Queue()
    counter = ctx.Value("q", 0)
    n = max(1, min(jobs, len(tasks)))
    if inline is not None:
        n -= 1
    import os

    procs = [
        ctx.Process(
            target=_worker_loop, args=(worker, tasks, counter, out, os.getpid()), daemon=True
        )  # fmt: skip
        for _ in range(n)
    ]
    results: list = [None] * len(tasks)
    left = set(range(len(tasks)))
    finished = False
    mine = None  # (index, generator) of the task this process reads
    pulling = inline is not None
    started: list = []
    try:
        _start_ignoring_interrupts(procs, started)
        while left:
            if cancel is not None and cancel.is_set():
                return results
            if mine is None and pulling:
                k = _take(counter, len(tasks))
                if k is None:
                    pulling = False
                else:
                    mine = (k, inline(tasks[k]))
            if mine is not None:
                try:
                    yield next(mine[1])
                except StopIteration as stop:
                    results[mine[0]] = stop.value
                    left.discard(mine[0])
                    mine = None
            try:
                if mine is not None or pulling:
                    kind, k, value = out.get_nowait()
                else:
                    kind, k, value = out.get(timeout=0.1)
            except _queue.Empty:
                dead = [p for p in procs if p.exitcode not in (None, 0)]
                if dead:
                    raise RuntimeError(
                        f"a worker process ended with exit code {dead[0].exitcode} while "
                        f"reading {', '.join(str(tasks[i][0]) for i in sorted(left))}"
                    ) from None
                continue
            if kind == "progress":
                yield value
            elif kind == "done":
                results[k] = value
                left.discard(k)
            else:
                raise value
        finished = True
        return results
    finally:
        if mine is not None:
            mine[1].close()
        for p in started:
            if not finished and p.is_alive():
                p.terminate()
        for p in started:
            p.join(timeout=5)
            if p.is_alive():  # pragma: no cover - a worker that ignores SIGTERM
                p.kill()
                p.join()
        out.cancel_join_thread()
        out.close()
