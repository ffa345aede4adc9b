"""The compass search: camplan's one derivative-free search.

Three searches use it: the polish of the best restarts of a solve with real views (the
objective E''' with the coverage requirement), the replay search on the exact lost share,
and the search on the mounting grid after snapping. They differ only in what a step is
(a move in the solver's variables, clipped and projected; or snapped to the grid), how
two scores compare, and the step sizes.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any, NamedTuple


class Move(NamedTuple):
    """A move the compass search took: the trials scored so far, the new score and point."""

    evaluations: int
    score: Any
    point: Any


class Pass(NamedTuple):
    """A pass over the variables ended, at step ``step``: the trials scored so far, the
    score and the point it ended at."""

    step: float
    evaluations: int
    score: Any
    point: Any


def compass_search(
    point: Any,
    score: Any,
    n: int,
    trial: Callable[[Any, int, float, float], tuple[Any, Any] | None],
    better: Callable[[Any, Any], bool],
    steps: Iterable[float],
    max_evals: int,
    stop: Callable[[], bool] | None = None,
):
    """A compass search from ``point`` (scored ``score``) over ``n`` variables.

    For each step size of ``steps`` in turn: passes over the variables, variable q trying
    ``trial(point, q, +1.0, step)`` then ``-1.0`` (a (new point, its score) pair, or None
    for a move that goes nowhere: not counted); the first trial that is ``better(its
    score, the current score)`` is taken and the pass goes on with the next variable. A
    step size is kept while a pass takes a move, then the next one is used. At most
    ``max_evals`` trials are scored; ``stop()``, once true, ends the search before the
    next trial.

    A generator: yields a :class:`Move` after every move taken and a :class:`Pass` after
    every pass (the last one too, when the budget or ``stop`` ends it), both frozen
    records; returns ``(score, point, evaluations)``.
    """
    evals = 0
    for step in steps:
        improved = True
        while improved:
            if evals >= max_evals or (stop is not None and stop()):
                return score, point, evals
            improved = False
            for q in range(n):
                for sign in (1.0, -1.0):
                    if evals >= max_evals or (stop is not None and stop()):
                        yield Pass(step, evals, score, point)
                        return score, point, evals
                    got = trial(point, q, sign, step)
                    if got is None:
                        continue
                    candidate, s = got
                    evals += 1
                    if better(s, score):
                        point, score, improved = candidate, s, True
                        yield Move(evals, score, point)
                        break
            yield Pass(step, evals, score, point)
    return score, point, evals


def halving(start: float, smallest: float):
    """``start``, ``start / 2``, ... while at least ``smallest``: the steps of a search
    that halves its step when a pass moves nothing."""
    step = float(start)
    while step >= smallest:
        yield step
        step /= 2
