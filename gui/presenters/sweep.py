"""The Camera count panel's job: solve the document's plan for a range of camera counts,
and apply one count's layout while the sweep still describes the plan."""

from __future__ import annotations

from camplan.core.app import usecases
from camplan.core.errors import CamplanError
from camplan.gui.document import Document
from camplan.gui.messages import Messages
from camplan.gui.panels import OptimizePanel, SweepPanel
from camplan.gui.presenters.common import STALE
from camplan.gui.presenters.runner import JobRunner
from camplan.gui.results import Results


class SweepPresenter:
    """The sweep, with the Optimise panel's seed; its result on ``results``."""

    def __init__(self, doc: Document, panel: SweepPanel, optimize_panel: OptimizePanel,
                 runner: JobRunner, results: Results, messages: Messages):  # fmt: skip
        self.doc = doc
        self.panel = panel
        self.optimize_panel = optimize_panel
        self.runner = runner
        self.results = results
        self.messages = messages
        self._key: tuple | None = None  # the problem the running sweep was started on

    def start(self) -> None:
        """Solve the document's plan for each camera count asked, in the worker."""
        a, b, restarts = self.panel.asked()
        if b < a:
            self.messages.error("Camera count: 'to N' is smaller than 'from N'")
            return
        plan = self.doc.plan
        seed = self.optimize_panel.asked()[1]
        ns = list(range(a, b + 1))
        self._key = self.doc.problem_key()

        def make(cancel):
            return usecases.sweep_steps(plan, ns, seed=seed, restarts=restarts, cancel=cancel)

        self.runner.start("sweep", make, self._progress, self._done)

    def _progress(self, sp) -> None:
        p = sp.progress
        self.panel.show_progress(
            int(1000 * (sp.index + min(p.completed + 1, p.restarts) / p.restarts) / sp.count)
        )

    def _done(self, swept) -> None:
        self.results.swept = swept
        self.results.swept_key = self._key
        self.panel.show_table(swept.table)
        # the tab's fit and NOT MET lines can be scrolled out of a small dock: the status
        # bar says them too
        self.messages.note(self.panel.verdict())

    def apply_n(self, n: int) -> None:
        """Apply the sweep's layout of ``n`` cameras, while the sweep describes the plan."""
        swept = self.results.swept
        try:
            if swept is None:
                raise CamplanError("run the sweep first")
            if self.doc.problem_key() != self.results.swept_key:
                raise CamplanError(STALE.format(
                    what="or since it was swept", result=f"the sweep's layout of N = {n}",
                    again="Run the sweep again."))  # fmt: skip
            layout = swept.layout(n)
        except CamplanError as e:
            self.messages.error(str(e))
            return
        self.optimize_panel.take_options(n)
        self.doc.apply_layout(layout, f"Apply sweep N = {n}")
