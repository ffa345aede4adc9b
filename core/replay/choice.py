"""What the replay's search chose and how: the chosen layout (:class:`ReplayChoice`) and
its polish (:class:`ReplayPolish`), as :func:`~camplan.core.replay.search.rank_and_polish`
returns them and the layout file keeps them (``solver.replay``)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Shares:
    """The lost share before and after a search (of the samples it searched on)."""

    lost_share_before: float
    lost_share_after: float

    def to_dict(self) -> dict:
        return {"lost_share_before": self.lost_share_before,
                "lost_share_after": self.lost_share_after}  # fmt: skip


@dataclass(frozen=True)
class GridSearch:
    """The compass search on the mounting grid after snapping (:func:`_grid_search`)."""

    evaluations: int  # the replays it spent
    lost_share_snapped: float  # of the layout snapped, before the search
    lost_share_after: float

    def to_dict(self) -> dict:
        return {"evaluations": self.evaluations, "lost_share_snapped": self.lost_share_snapped,
                "lost_share_after": self.lost_share_after}  # fmt: skip


@dataclass(frozen=True)
class ReplayPolish:
    """How :func:`rank_and_polish` polished the best ranked layout: its method, the lost
    share of the logs' samples before and after, what it spent; the layout file keeps it
    as ``solver.replay.polish`` (:meth:`to_dict`)."""

    method: str  # "compass" or "descent" (REPLAY_METHODS)
    lost_share_before: float  # of the logs' samples as they are
    lost_share_after: float
    elapsed_s: float
    cancelled: bool
    #: the compass search's replays (compass only)
    evaluations: int | None = None
    #: per width of the smoothed share: {"width_mm", "smoothed", "exact", "iterations"}
    #: (descent only), and the samples' thinning it was fitted on
    stages: list | None = None
    fitted_every: int | None = None
    #: the mounting grid the layout was snapped to (when the search had left it), and the
    #: search on it after
    snapped_mm: float | None = None
    grid_search: GridSearch | None = None
    #: the search ran on the samples mirrored; their shares before and after
    mirrored: bool = False
    searched: Shares | None = None

    def to_dict(self) -> dict:
        """The layout file's record, key for key as it has always been written."""
        if self.method == "compass":
            out: dict[str, Any] = {"method": "compass", "cancelled": self.cancelled,
                                   "evaluations": self.evaluations,
                                   "lost_share_before": self.lost_share_before,
                                   "lost_share_after": self.lost_share_after,
                                   "elapsed_s": self.elapsed_s}  # fmt: skip
        else:
            out = {"method": self.method, "lost_share_before": self.lost_share_before,
                   "lost_share_after": self.lost_share_after, "stages": self.stages,
                   "fitted_every": self.fitted_every, "elapsed_s": self.elapsed_s,
                   "cancelled": self.cancelled}  # fmt: skip
        if self.snapped_mm is not None:
            out["snapped_mm"] = self.snapped_mm
        if self.grid_search is not None:
            out["grid_search"] = self.grid_search.to_dict()
        out["mirrored"] = self.mirrored
        if self.searched is not None:
            out["searched"] = self.searched.to_dict()
        return out


@dataclass
class ReplayChoice:
    """What :func:`rank_and_polish` chose and how (the ``solver.replay`` record)."""

    cameras: np.ndarray  # in the solver's order (fixed first, then by x and y)
    value: float  # E''' of the chosen layout
    lost_share: float  # the exact replayed lost share of ``cameras``
    before: dict  # the gradient solver's best by E''': {"value", "lost_share", "coverage_holes"}
    ranked: list  # per restart candidate, best first: RANKED_KEYS
    polish: ReplayPolish  # how the best ranked was polished
    active: list = field(default_factory=list)  # constraints that bind at ``cameras``
    # per camera of ``cameras``: the lens and orientation it was scored with (the chosen
    # restart's own, in a run that turns the cameras)
    optics: list | None = None
    # with a mounting grid: {"grid_mm", "objective_before", "objective_after"} (the E'''
    # objective off and on the grid), as the solver records its own snapping
    snapped: dict | None = None
    # the plan's layout before the search, as given (``current``): {"value",
    # "coverage_holes", "lost_share", "ranked" (whether it took part in the ranking),
    # "why_not_ranked", "worse" (the chosen layout replays worse than it: more coverage
    # holes, or as many and a higher lost share), "why" (in words, when worse)}
    current: dict | None = None

    @property
    def worse_than_current(self) -> bool:
        """The chosen layout replays worse than the plan's current one (coverage first)."""
        return bool(self.current and self.current.get("worse"))


#: ``ranked[].restart`` of the plan's current layout.
CURRENT = "plan"


def ranked_words(ranked: list) -> str:
    """'6 restart layouts' (and '(and the solver's own)', '(and the plan's current
    layout)' when those were ranked too)."""
    restarts = sum(isinstance(r["restart"], int) for r in ranked)
    extra = [w for key, w in ((None, "the solver's own"), (CURRENT, "the plan's current layout"))
             if any(r["restart"] == key for r in ranked)]  # fmt: skip
    return f"{restarts} restart layouts" + (f" (and {' and '.join(extra)})" if extra else "")


def why_worse(cur: dict, chosen: tuple, record: ReplayPolish) -> str:
    """Why the layout chosen replays worse than the plan's current one, coverage first."""
    holes, _ = chosen
    if holes < cur["coverage_holes"]:
        return (f"the current layout leaves {cur['coverage_holes']} coverage holes and the "
                f"chosen {holes}: coverage comes first")  # fmt: skip
    if not cur["ranked"]:
        return f"the current layout was not ranked: {cur['why_not_ranked']}"
    why = []
    if record.snapped_mm:
        why.append(f"snapping to the {record.snapped_mm:g} mm mounting grid moved it")
    if record.mirrored:
        got = None if record.searched is None else record.searched.lost_share_after
        there = f" ({100 * got:.2f} % lost there)" if got is not None else ""
        why.append("the search lowered the share of the samples mirrored" + there
                   + ", not of the logs as they are")  # fmt: skip
    return "; ".join(why) or "the search ended there (the descent fits on samples thinned to 15 Hz)"
