"""A solve for each camera count of a range, and E''' = a exp(-b N) fitted to the results
(Fig. 12).
"""

from __future__ import annotations

import functools
import math
import threading
from collections.abc import Generator, Iterable
from dataclasses import dataclass

import numpy as np

from camplan.core.errors import ParameterError
from camplan.core.model.scenario import Scenario
from camplan.core.solver.multistart import solve
from camplan.core.solver.records import Progress, Result
from camplan.core.solver.restarts import run
from camplan.core.steps import mapped
from camplan.core.validate import DEFAULT_RESTARTS


def fit_exponential(ns: Iterable[int], values: Iterable[float]) -> tuple[float, float]:
    """Least-squares fit of E = a exp(-b N) to the values themselves (Gauss-Newton).

    Started from the straight-line fit of log E. Applied to the paper's Table 2 this
    gives a = 16.01 (the paper's a) and b = 0.355 (the paper prints 0.38).
    """
    n = np.asarray(list(ns), dtype=np.float64)
    e = np.asarray(list(values), dtype=np.float64)
    if n.size < 2 or n.size != e.size:
        raise ParameterError("sweep", "the fit needs at least two camera counts")
    if np.any(e <= 0) or not np.all(np.isfinite(e)):
        raise ParameterError("sweep", "the fit needs positive finite E''' values")
    slope, intercept = np.polyfit(n, np.log(e), 1)
    a, b = math.exp(intercept), -slope
    for _ in range(100):
        ex = np.exp(-b * n)
        r = e - a * ex
        J = np.column_stack([ex, -a * n * ex])
        step, *_ = np.linalg.lstsq(J, r, rcond=None)
        a, b = a + step[0], b + step[1]
        if np.all(np.abs(step) <= 1e-12 * (1 + np.abs([a, b]))):
            break
    return float(a), float(b)


@dataclass
class SweepRow:
    n: int
    result: Result

    @property
    def value(self) -> float:
        return self.result.value


@dataclass
class SweepTable:
    rows: list
    a: float
    b: float
    cancelled: bool = False

    def to_dict(self) -> dict:
        return {
            "rows": [
                {
                    "n": r.n,
                    "value": r.value,
                    "unit": "mm",
                    "elapsed_s": r.result.elapsed_s,
                    "cameras": r.result.cameras.round(3).tolist(),
                    "objective": r.result.objective if r.result.objective is not None else r.value,
                    "coverage": r.result.coverage,
                    "feasible": not r.result.violations,
                    "violations": list(r.result.violations),
                }
                for r in self.rows
            ],
            # None when fewer than two counts were solved (strict JSON: no NaN)
            "fit": {
                "a": self.a if math.isfinite(self.a) else None,
                "b": self.b if math.isfinite(self.b) else None,
                "model": "E''' = a exp(-b N)",
            },
            "cancelled": self.cancelled,
        }


@dataclass(frozen=True)
class SweepProgress:
    """A sweep's progress: the solve of ``n`` cameras (``index`` of ``count`` counts)
    and that solve's own progress record."""

    n: int
    index: int  # position of n in the sweep
    count: int
    progress: Progress


def sweep_steps(
    sc: Scenario,
    ns: Iterable[int],
    *,
    seed: int = 0,
    restarts: int = DEFAULT_RESTARTS,
    fixed=None,
    cancel: threading.Event | None = None,
    optics_for=None,
    **kwargs,
) -> Generator[SweepProgress, None, SweepTable]:
    """Solve for every camera count in ``ns``; a generator like :func:`solve`.

    ``optics_for(n)``, when given, returns the optics of the n cameras of each count;
    the other keywords are passed to :func:`solve`.
    """
    ns = [int(n) for n in ns]
    if not ns:
        raise ParameterError("cameras", "the sweep needs at least one camera count")
    rows = []
    cancelled = False
    for idx, n in enumerate(ns):
        if optics_for is not None:
            kwargs["optics"] = optics_for(n)
        gen = solve(sc, n, seed=seed, restarts=restarts, fixed=fixed, cancel=cancel, **kwargs)
        result = yield from mapped(gen, functools.partial(SweepProgress, n, idx, len(ns)))
        rows.append(SweepRow(n, result))
        if result.cancelled:
            cancelled = True
            break
    a = b = math.nan
    ok = [r for r in rows if r.value > 0]
    if len(ok) >= 2:
        a, b = fit_exponential([r.n for r in ok], [r.value for r in ok])
    return SweepTable(rows, a, b, cancelled)


def sweep(
    sc: Scenario,
    ns: Iterable[int],
    *,
    seed: int = 0,
    restarts: int = DEFAULT_RESTARTS,
    fixed=None,
    on_progress=None,
    **kwargs,
) -> SweepTable:
    """Solve for every N in ``ns`` and fit E''' = a exp(-b N); see :func:`sweep_steps`."""
    return run(
        sweep_steps(sc, ns, seed=seed, restarts=restarts, fixed=fixed, **kwargs), on_progress
    )
