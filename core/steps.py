"""The one protocol for long work, driven. A long job (a solve, a sweep, a log's reading,
a replay, a search) is a generator: it yields typed progress records and returns its
result; a cancel event it was given makes it return its best so far. These three drive
one, so that no caller writes the ``next`` / ``StopIteration`` loop again:

- :func:`run` to its end, each record handed to a callback;
- :func:`mapped`: its records turned into others (or dropped) on the way up;
- :func:`until`: its records passed on until a stop condition holds after one, then
  closed.
"""

from __future__ import annotations

from collections.abc import Callable, Generator
from typing import Any, TypeVar

_R = TypeVar("_R")


def run(gen: Generator[Any, Any, _R], on_progress: Callable[[Any], Any] | None = None) -> _R:
    """Drive ``gen`` to its end, calling ``on_progress(record)`` for each record; its
    result. If ``on_progress`` raises (a closed pipe, Ctrl-C), the generator is closed
    before the error goes on: its threads stop and its ``finally`` blocks run."""
    try:
        while True:
            try:
                p = next(gen)
            except StopIteration as stop:
                return stop.value
            if on_progress is not None:
                on_progress(p)
    finally:
        gen.close()


def mapped(gen: Generator[Any, Any, _R], fn: Callable[[Any], Any]) -> Generator[Any, None, _R]:
    """``gen`` with each record ``p`` yielded as ``fn(p)`` (none when that is None);
    returns ``gen``'s result. Closed, it closes ``gen``."""
    try:
        while True:
            try:
                p = next(gen)
            except StopIteration as stop:
                return stop.value
            q = fn(p)
            if q is not None:
                yield q
    finally:
        gen.close()


def until(gen: Generator[Any, Any, _R],
          stop: Callable[[], bool]) -> Generator[Any, None, tuple[bool, _R | None]]:  # fmt: skip
    """``gen``'s records, each passed on, until ``stop()`` holds after one: then ``gen``
    is closed and (True, None) returned; else (False, ``gen``'s result)."""
    try:
        while True:
            try:
                p = next(gen)
            except StopIteration as end:
                return False, end.value
            yield p
            if stop():
                return True, None
    finally:
        gen.close()
