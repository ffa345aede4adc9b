"""What a solve reports and returns: a progress record per iteration, and the result with
its polish, robust figure and snapping.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Progress:
    """One solver iteration, as reported to whoever drives :func:`solve`."""

    restart: int  # 0-based index of the current restart
    restarts: int
    iteration: int  # iteration within the restart
    value: float  # E''' of the current cameras (mm)
    best_value: float  # best E''' over all restarts so far
    cameras: np.ndarray  # (N, 3) current cameras
    best_cameras: np.ndarray  # (N, 3) best cameras so far
    evaluations: int  # objective evaluations so far, all restarts
    best_optics: list | None = None  # with the orientations optimised: the best's optics
    #: Restarts run to their end so far. Restarts may run side by side (see
    #: :func:`solver_threads`), so ``restart`` is the one this record is about, not a count.
    completed: int = 0
    #: This record says that ``restart`` ended (its last iterate again, not a new iteration).
    ended: bool = False


@dataclass(frozen=True)
class Polish:
    """The compass polish of the best restarts (real views): how many were polished, the
    evaluations it spent and the objective (mm) before and after."""

    candidates: int
    evaluations: int
    before: float
    after: float

    def to_dict(self) -> dict:
        return {"candidates": self.candidates, "evaluations": self.evaluations,
                "before": self.before, "after": self.after}  # fmt: skip


@dataclass(frozen=True)
class Robust:
    """A robust solve's figure: the ``mode`` (n-1 or worst), the value it minimised, the
    intact layout's objective and, per camera in the layout's order, the objective with
    that camera failed (mm)."""

    mode: str
    value: float
    intact: float
    failures: tuple[float, ...]

    def to_dict(self) -> dict:
        return {"mode": self.mode, "value": self.value, "intact": self.intact,
                "failures": list(self.failures)}  # fmt: skip


@dataclass(frozen=True)
class Snapped:
    """The result rounded to the ``grid_mm`` mounting grid: the objective (mm) before
    and after."""

    grid_mm: float
    objective_before: float
    objective_after: float

    def to_dict(self) -> dict:
        return {"grid_mm": self.grid_mm, "objective_before": self.objective_before,
                "objective_after": self.objective_after}  # fmt: skip


@dataclass
class Result:
    """The best layout found and how it was found."""

    cameras: np.ndarray  # (N, 3) mm
    value: float  # E''' (mm)
    fixed: np.ndarray  # (N,) bool
    seed: int
    restarts: int  # restarts completed
    iterations: int  # iterations over all restarts
    evaluations: int
    elapsed_s: float
    history: list = field(default_factory=list)  # (restart, iteration, value) per iteration
    restart_values: list = field(default_factory=list)  # final objective of every restart
    cancelled: bool = False
    objective: float | None = None  # E''' + the coverage requirement's price (real views)
    active: list = field(default_factory=list)  # constraints that bind, in words
    violations: list = field(default_factory=list)  # constraints not met (should be empty)
    truss_of: list | None = None  # truss index of every camera, or None
    snapped: Snapped | None = None
    optics: list | None = None  # per camera (lens, orientation), when given
    # every restart's final layout: (objective, cameras (N, 3), truss index per camera)
    candidates: list = field(default_factory=list)
    # per candidate: the optics of its cameras, in its cameras' order (``optics`` is in
    # the result's order; in a run that turns the cameras, each restart has its own)
    candidate_optics: list = field(default_factory=list)
    # the compass polish of the best restarts (real views)
    polish: Polish | None = None
    # with robust: the figure minimised, the intact objective and each failure's
    robust: Robust | None = None
    # per completed restart: whether its layout left required points unseen (real views)
    restart_holes: list = field(default_factory=list)
    # the view report of ``cameras`` with ``optics`` at the plan's coverage and margin (the
    # general solve's, which a layout of this result reuses); None for the lensless solve
    report: Any = field(default=None, repr=False, compare=False)
    # real views: the result's coverage, {"k", "share", "met", "hole_count"}; None without
    coverage: dict | None = None

    def solver_dict(self) -> dict:
        out = {
            "name": "fletcher-reeves",
            "seed": self.seed,
            "restarts": self.restarts,
            "iterations": self.iterations,
            "evaluations": self.evaluations,
            "elapsed_s": round(self.elapsed_s, 4),
            "cancelled": self.cancelled,
        }
        if self.polish is not None:
            out["polish"] = self.polish.to_dict()
        if self.robust is not None:
            out["robust"] = self.robust.to_dict()
        if self.restart_holes:
            out["restarts_with_holes"] = int(sum(self.restart_holes))
        return out
