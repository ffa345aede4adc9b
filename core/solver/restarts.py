"""Restarts side by side: the driver that runs them on a pool of threads (or one after the
other) and merges their outcomes in the restarts' order, so that a result does not
depend on the number of threads; and the generic driver of a generator.
"""

from __future__ import annotations

import dataclasses
import threading
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from camplan.core import pool
from camplan.core.solver.records import Progress
from camplan.core.steps import (
    mapped,
    run,  # noqa: F401 (the solver's interface: solver.run)
)


class RestartBest(NamedTuple):
    """The best layout a restart reached: its objective ``f``, its variables ``v``, the
    parametrisation they are of (None in the lensless solve, whose variables are the free
    cameras' x, y) and whether it leaves coverage holes."""

    f: float
    v: np.ndarray
    param: Any
    holes: bool


class RestartStep(NamedTuple):
    """One iteration of restart ``r`` as it reports it: its objective ``f`` and cameras,
    the restart's best so far and the evaluations it has spent."""

    r: int
    iteration: int
    f: float
    cameras: np.ndarray
    best: RestartBest | None
    evaluations: int


@dataclass
class RestartOutcome:
    """A restart's end: whether it was cancelled, its best layout, its iterates
    ``history`` ((r, iteration, f) each), the iterations and evaluations it spent, the
    objective where it ended ``f`` and whether that layout has coverage holes, and its
    ``candidate`` for the polish and the replay ((f, cameras, truss of each camera or
    None)) with the optics it chose (a solve that turns the cameras)."""

    cancelled: bool
    best: RestartBest
    history: list
    iterations: int
    evaluations: int
    f: float
    candidate: tuple
    holes: bool = False
    optics: list | None = field(default=None)


def better_than(holes: bool, f: float, best: RestartBest | None) -> bool:
    """Whether (holes, f) beats ``best``: a layout without coverage holes beats every
    layout with holes (coverage is a requirement), then the objective."""
    return best is None or (holes, f) < (best.holes, best.f)


def descend(gen, r: int, it: int, best: RestartBest | None, param, history: list, halt,
            step, end, cameras, evaluations):  # fmt: skip
    """Restart ``r``'s descent ``gen`` driven to its end or to a halt: each iterate
    ``step(item)`` -> (f, v, holes) is counted from ``it``, kept in ``history``, taken as
    the restart's best (on ``param``) when :func:`better_than` it, and yielded as a
    :class:`RestartStep` (``cameras(v)``, ``evaluations()``); ``end(value)`` -> (f, v,
    holes) of the descent's result. Returns (f, v, holes, it, best, cancelled): at a halt,
    the last iterate's."""
    while True:
        try:
            item = next(gen)
        except StopIteration as stop:
            f, v, holes = end(stop.value)
            return f, v, holes, it, best, False
        f, v, holes = step(item)
        it += 1
        history.append((r, it, f))
        if better_than(holes, f, best):
            best = RestartBest(f, v.copy(), param, holes)
        yield RestartStep(r, it, f, cameras(v), best, evaluations())
        if halt.is_set():
            gen.close()
            return f, v, holes, it, best, True


def restart_optics(param, v):
    """The optics at variables ``v`` of a parametrisation that turns the cameras (its
    ``optics_of``); None for one that only moves them."""
    of = getattr(param, "optics_of", None)
    return None if of is None else of(v)


# -- restarts on threads ------------------------------------------------------------------------
#: A restart's pruning (a layout with holes stops its continuation when its E''' alone is no
#: better than the best layout without) compares it with the restarts at least this many
#: places before it (and with itself): a fixed rule, so that the result is the same on any
#: number of threads, and one that lets a restart run beside the ones just before it.
PRUNE_LAG = 3


def solver_threads(restarts: int | None = None) -> int:
    """Threads for the restarts of a solve (see :func:`camplan.core.pool.threads`):
    ``CAMPLAN_THREADS`` where set (1: one at a time), else the cores this process may
    use; never more than the restarts. Each thread runs whole restarts (seconds of work,
    not a parallel region per kernel call), so a busy machine slows them as it slows one
    thread; the result does not depend on the count."""
    return pool.threads(restarts)


class _Halt:
    """Whether restarts should stop: the caller's cancel event, or the driver's own (the
    solve was closed, or a restart failed)."""

    def __init__(self, cancel):
        self.cancel = cancel
        self.own = threading.Event()

    def abandoned(self) -> bool:
        """Nobody will read the restarts' events any more: the solve was closed, or the
        program is ending (its main thread has finished, and the interpreter would wait
        for these threads before it collects an unclosed solve)."""
        return self.own.is_set() or pool.exiting()

    def is_set(self) -> bool:
        return self.abandoned() or (self.cancel is not None and self.cancel.is_set())


class _Restarts:
    """The outcomes of a solve's restarts as they complete (each a dict, or None for a
    restart not run), and ``before(r)``: the best of the restarts ``PRUNE_LAG`` or more
    places before r, waiting for them to complete (None while there is none)."""

    def __init__(self, n: int, halt: _Halt):
        self.outcomes: list = [None] * n
        self.done = [threading.Event() for _ in range(n)]
        self.halt = halt

    def finish(self, r: int, outcome) -> None:
        self.outcomes[r] = outcome
        self.done[r].set()

    def before(self, r: int):
        best = None
        for q in range(r - PRUNE_LAG + 1):
            while not self.done[q].wait(0.05):
                if self.halt.is_set():
                    return best
            got = self.outcomes[q] and self.outcomes[q].best
            if got and better_than(got.holes, got.f, best):
                best = got
        return best


class _Done(NamedTuple):
    """Restart ``r`` ran to its end (not cancelled)."""

    r: int


def _ran_out(out: RestartOutcome | None) -> bool:
    return out is not None and not out.cancelled


def drive_restarts(one, n: int, cancel, threads: int):
    """Run the restarts ``one(r, restarts, halt)`` (generators of per-iteration events
    (r, event), returning the restart's outcome) for r in range(n): in order on this
    thread when ``threads`` is 1, else on a pool of that many threads, their events passed
    on as they come. Yields the events, and a _Done when a restart has run to its end;
    returns the _Restarts with every outcome."""
    halt = _Halt(cancel)
    book = _Restarts(n, halt)
    if threads <= 1:
        for r in range(n):
            if halt.is_set() and r:  # the first restart runs to its first iteration at least
                break
            out = yield from one(r, book, halt)
            book.finish(r, out)
            if _ran_out(out):
                yield _Done(r)
        return book
    import queue

    # Bounded: the restarts run at most a few iterations ahead of the one reading them (a
    # cancel stops them there), and a full queue never blocks a restart once halted.
    events: queue.Queue = queue.Queue(maxsize=4 * threads)

    def put(item) -> bool:
        while True:
            try:
                events.put(item, timeout=0.05)
                return True
            except queue.Full:
                if halt.abandoned():
                    return False

    def task(r):
        try:
            if halt.is_set() and r:  # the first restart runs to its first iteration at least
                book.finish(r, None)
                return
            gen = one(r, book, halt)
            try:
                while True:
                    if not put(("event", next(gen))):
                        gen.close()
                        book.finish(r, None)
                        return
            except StopIteration as stop:
                book.finish(r, stop.value)
        except BaseException as e:  # noqa: BLE001  (handed to the solve's thread)
            book.finish(r, None)
            put(("error", e))
        finally:
            put(("ended", r))

    ex = pool.executor(threads, "camplan-restart")
    try:
        for r in range(n):
            ex.submit(task, r)
        ended = 0
        while ended < n:
            kind, what = events.get()
            if kind == "event":
                yield what
            elif kind == "error":
                halt.own.set()
                raise what
            else:
                ended += 1
                if _ran_out(book.outcomes[what]):
                    yield _Done(what)
    finally:
        halt.own.set()  # a solve closed early: its restarts stop at their next iteration
        ex.shutdown(wait=True)
    return book


@dataclass
class _Merged:
    """The outcomes of a solve's restarts merged in the restarts' order (so the same on
    any number of threads): every restart's iterates, the counts, the best layout
    (:func:`better_than`), the outcomes of the restarts that ran to their end, and whether
    any did not."""

    history: list
    iterations: int
    evaluations: int
    best: Any
    ended: list
    cancelled: bool


def merge_restarts(book: _Restarts) -> _Merged:
    m = _Merged([], 0, 0, None, [], False)
    for out in book.outcomes:
        if out is None:  # never started (cancelled, or the solve was closed)
            m.cancelled = True
            continue
        m.history.extend(out.history)
        m.iterations += out.iterations
        m.evaluations += out.evaluations
        if better_than(out.best.holes, out.best.f, m.best):
            m.best = out.best
        if out.cancelled:
            m.cancelled = True
            continue
        m.ended.append(out)
    return m


def progress_of(drive, restarts: int, evals: dict, full=None):
    """The restarts' events as Progress records (the best so far over the events seen,
    for the eye: the result is merged in the restarts' order); returns drive's value.
    ``full``: the cameras of a best of the lensless solve (its variables)."""
    best: RestartBest | None = None
    completed = 0
    last: dict = {}  # restart -> its last record
    latest: Progress | None = None  # the last record (the best so far)

    def record(item):
        nonlocal best, completed, latest
        if isinstance(item, _Done):
            completed += 1
            if item.r in last and latest is not None:  # its last iterate, the best so far
                own = last[item.r]
                return dataclasses.replace(latest, restart=own.restart, iteration=own.iteration,
                                           value=own.value, cameras=own.cameras,
                                           completed=completed, ended=True)  # fmt: skip
            return None
        r, it_r, f, cams, local, ev_r = item  # a RestartStep
        evals[r] = ev_r
        if local is not None and better_than(local.holes, local.f, best):
            best = local
        assert best is not None
        if full is not None:
            p = Progress(r, restarts, it_r, f, best.f, cams, full(best.v),
                         sum(evals.values()), completed=completed)  # fmt: skip
        else:
            p = Progress(r, restarts, it_r, f, best.f, cams, best.param.cameras(best.v),
                         sum(evals.values()), restart_optics(best.param, best.v),
                         completed)  # fmt: skip
        last[r] = latest = p
        return p

    return (yield from mapped(drive, record))
