"""The window's presenters: one per job (optimise, sweep, replay, failures, distribution),
each talking to its panel only through the panel's methods, keeping its results on the
:class:`~camplan.gui.results.Results` beside the document, running its jobs through the
one :class:`~camplan.gui.presenters.runner.JobRunner`; none of them knows the window."""

from camplan.gui.presenters.distribution import DistributionPresenter
from camplan.gui.presenters.failures import FailuresPresenter
from camplan.gui.presenters.optimize import OptimizePresenter
from camplan.gui.presenters.replay import ReplayPresenter
from camplan.gui.presenters.runner import JobRunner
from camplan.gui.presenters.sweep import SweepPresenter

__all__ = [
    "DistributionPresenter",
    "FailuresPresenter",
    "JobRunner",
    "OptimizePresenter",
    "ReplayPresenter",
    "SweepPresenter",
]
