"""The results of the window's jobs, kept beside the document: the last optimise, sweep,
failures, placement check, replay and distribution build, each with what it was computed
for, so that a result is applied or shown only while it still describes the open plan."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


@dataclass
class Results:
    """What the window's jobs computed last (None: not run, or no longer valid)."""

    #: the last optimise's Solved (its layout and the solver's Result)
    solved: Any = None
    #: the last sweep (usecases.Swept) and the problem key it was swept for
    swept: Any = None
    swept_key: Any = None
    #: (plan, rows) of the last single failures scored
    failures: tuple | None = None
    #: (plan, Tolerance) of the last placement check
    tolerance: tuple | None = None
    #: (index, plan without that camera, report) of the failure shown on the field
    failure_shown: tuple | None = None
    #: the last replay (usecases.Replayed) and the last optimise on the replay (ReplayChoice)
    replay: Any = None
    replay_choice: Any = None
    #: what reading the replay's logs warned of (and the venue's cameras' notes)
    replay_warnings: list = field(default_factory=list)
    #: what the last distribution build warned of
    distribution_warnings: list = field(default_factory=list)

    @property
    def result(self):
        """The last optimise's solver Result."""
        return None if self.solved is None else self.solved.result

    def plan_changed(self) -> bool:
        """The plan changed: the failures and the check no longer describe it. True when a
        failure was shown on the field (the field is to be drawn again)."""
        shown = self.failure_shown is not None
        self.failures = self.tolerance = self.failure_shown = None
        return shown
