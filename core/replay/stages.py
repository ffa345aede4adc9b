"""The records the search on the replay reports as it goes: one frozen type per stage.

The replay's searches (:func:`camplan.core.replay.rank_and_polish`) and the use case that
runs them (:func:`camplan.core.app.usecases.replay_objective_steps`) hand these to their
callers. The front ends dispatch on the type, never on a record's keys; what a record
says in words is :mod:`camplan.core.words` (``search_note`` for the window,
``search_line`` for the command line).

Every stage carries the layout it is at (``cameras``, ``optics``: in the ranked restart's
order, to be drawn as the search goes), what reading the logs warned of (``warnings``)
and whether its share is of the mirrored samples (``mirrored``). ``drawn_share`` is the
lost share of the layout drawn, where the stage has one.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass(frozen=True, kw_only=True)
class SearchStage:
    """What every stage of the search on the replay carries."""

    cameras: np.ndarray | None = field(default=None, compare=False, repr=False)
    optics: tuple[Any, ...] | None = field(default=None, compare=False, repr=False)
    warnings: tuple[str, ...] = ()
    mirrored: bool = False

    @property
    def drawn_share(self) -> float | None:
        """The lost share of the layout this stage is at (None: the stage has none)."""
        return None


@dataclass(frozen=True, kw_only=True)
class Searching(SearchStage):
    """The logs are read and the search begins: ``method`` (compass or descent) on
    ``samples`` sample times."""

    method: str
    samples: int


@dataclass(frozen=True, kw_only=True)
class Ranked(SearchStage):
    """The restarts' layouts are ranked: ``layouts`` of them, the best losing
    ``lost_share``; ``words`` is :func:`camplan.core.replay.ranked_words` of them."""

    layouts: int
    lost_share: float
    words: str

    @property
    def drawn_share(self) -> float:
        return self.lost_share


@dataclass(frozen=True, kw_only=True)
class CompassPass(SearchStage):
    """A pass of the compass search over the coordinates, at step ``step_mm``: the share
    after it and the replays spent of ``max_evaluations``."""

    step_mm: float
    lost_share: float
    evaluations: int
    max_evaluations: int

    @property
    def drawn_share(self) -> float:
        return self.lost_share


@dataclass(frozen=True, kw_only=True)
class GridSearched(SearchStage):
    """The search on the ``grid_mm`` mounting grid ended: the share once snapped, the
    share after the search, and the replays it took."""

    grid_mm: float
    evaluations: int
    lost_share_snapped: float
    lost_share_after: float

    @property
    def drawn_share(self) -> float:
        return self.lost_share_after


@dataclass(frozen=True, kw_only=True)
class DescentStage(SearchStage):
    """A stage of the smoothed descent ended: the smoothing width, the smoothed and the
    exact lost share there, its iterations and coverage holes; ``step`` of ``steps`` is
    the stage's place among the widths of its start."""

    width_mm: float
    smoothed: float
    exact: float
    iterations: int
    coverage_holes: int
    step: int
    steps: int

    @property
    def drawn_share(self) -> float:
        return self.exact

    def record(self) -> dict:
        """The stage as the result's ``polish.stages`` keeps it (and the layout file)."""
        return {"width_mm": self.width_mm, "smoothed": self.smoothed, "exact": self.exact,
                "iterations": self.iterations, "coverage_holes": self.coverage_holes}  # fmt: skip
