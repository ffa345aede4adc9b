"""What the presenters share: the chart's records, the words for a stale result and for
what reading warned of, the cores a job's logs are read on."""

from __future__ import annotations

import os
from dataclasses import dataclass

from camplan.core.solver import Progress
from camplan.core.steps import mapped

#: why a result is not applied: the plan it was solved for is no longer the open one
STALE = ("The plan changed while {what} (another plan was opened, or its field, model, "
         "distribution, constraints, coverage, lenses or fixed cameras were edited): "
         "{result} was not applied. {again}")  # fmt: skip


def restarts_permille(p: Progress) -> int:
    """The solver's progress record as a progress bar's value (0..1000): the restarts
    ended and a part of the next for its iterations (restarts may run side by side)."""
    return int(1000 * min(p.completed + min(p.iteration, 60) / 61, p.restarts) / p.restarts)


def read_permille(p) -> int:
    """A reading's progress record (LoadProgress) as a progress bar's value: the files
    read and the part of the one being read."""
    frac = (p.index + (p.bytes_read / p.total_bytes if p.total_bytes else 1)) / p.files
    return int(1000 * frac)


def read_with_warnings(warnings: list) -> str:
    """The line for what reading the logs warned of."""
    return f"Read with {len(warnings)} warning(s): " + "; ".join(warnings)


@dataclass(frozen=True)
class Charted:
    """A solver's progress record with the chart so far: every iteration's objective and
    the best so far (lists that only grow; the window reads a prefix of them)."""

    progress: Progress
    values: list
    best: list


def with_history(gen):
    """Wrap a solver generator: yield a :class:`Charted` for each of the solver's progress
    records, and any other record (a log's reading, a stage of a search) as it is.

    The worker forwards only the latest record to the window, so the records carry the
    whole history (lists that only grow; the window reads a prefix of them).
    """
    values: list = []
    best: list = []

    def chart(p):
        if not isinstance(p, Progress):
            return p
        if not p.ended:  # an iteration: a point on the curve (else the bar and the text)
            values.append(p.value)
            best.append(p.best_value)
        return Charted(p, values, best)

    return mapped(gen, chart)


def cores() -> int:
    """Logs read at once by the window's jobs: the machine's cores."""
    return max(1, os.cpu_count() or 1)
