"""What a solve is asked, as one value: the :class:`Problem` a plan makes
(:meth:`camplan.core.plan.Plan.problem`) and hands to the solve, the sweep and the search
on the replay, instead of spelling out its scenario, cameras, optics, constraints and
requirements into each of them."""

from __future__ import annotations

import dataclasses
import threading
from collections.abc import Generator, Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np

from camplan.core.model.constraints import Constraints
from camplan.core.model.scenario import Scenario
from camplan.core.solver.general import PoseOptions
from camplan.core.solver.multistart import solve
from camplan.core.solver.records import Progress, Result
from camplan.core.solver.sweeping import SweepProgress, SweepTable, sweep_steps


@dataclass(frozen=True)
class Problem:
    """The field and the robots (``scenario``), the cameras that stay where they are
    (``fixed``, (k, 3) mm, with their ids ``fixed_ids``), the optics of every camera slot
    (the fixed cameras' first; a solve of n cameras takes the first n), the mounting
    ``constraints``, the coverage requirement (``coverage`` cameras over
    ``coverage_area``, ``coverage_margin`` inside the views), the orientations optimised
    (``pose``) or turned by the restarts (``turns``), and the ``robust`` objective."""

    scenario: Scenario
    fixed: np.ndarray
    optics: tuple
    fixed_ids: tuple = ()
    constraints: Constraints | None = None
    coverage: int = 1
    coverage_area: Any = None
    coverage_margin: float = 0.0
    pose: PoseOptions | None = None
    robust: str | None = None
    turns: bool = False

    def with_optics(self, optics) -> Problem:
        """The same problem with the slots' optics ``optics`` (a layout's own)."""
        return dataclasses.replace(self, optics=tuple(optics))

    def _kwargs(self) -> dict:
        return {"fixed": self.fixed, "coverage": self.coverage,
                "coverage_area": self.coverage_area, "coverage_margin": self.coverage_margin,
                "constraints": self.constraints, "pose": self.pose,
                "turns": self.turns}  # fmt: skip

    def solve_steps(self, n: int, *, seed: int, restarts: int,
                    cancel: threading.Event | None = None,
                    ) -> Generator[Progress, None, Result]:  # fmt: skip
        """Solve for ``n`` cameras (the fixed ones included): :func:`solve` as a
        generator."""
        return solve(self.scenario, n, seed=seed, restarts=restarts, cancel=cancel,
                     optics=list(self.optics[:n]), robust=self.robust,
                     **self._kwargs())  # fmt: skip

    def sweep_steps(self, ns: Iterable[int], *, seed: int, restarts: int,
                    cancel: threading.Event | None = None,
                    ) -> Generator[SweepProgress, None, SweepTable]:  # fmt: skip
        """Solve for every camera count in ``ns``, each with the first n slots' optics,
        and fit E''' = a exp(-b N): :func:`sweep_steps`. The sweep compares the counts
        on E''' with the coverage requirement; it does not take ``robust``."""
        return sweep_steps(self.scenario, ns, seed=seed, restarts=restarts, cancel=cancel,
                           optics_for=lambda n: list(self.optics[:n]),
                           **self._kwargs())  # fmt: skip
