"""The Failures panel's jobs: the plan scored with each camera removed in turn, and the
placement errors checked; a failure shown on the field."""

from __future__ import annotations

from camplan.core.app import usecases
from camplan.core.app.failures import without
from camplan.core.vision.views import risk_map_views
from camplan.gui.document import Document
from camplan.gui.header import Header
from camplan.gui.layers import FieldLayers
from camplan.gui.messages import Messages
from camplan.gui.panels import FailuresPanel
from camplan.gui.presenters.runner import JobRunner
from camplan.gui.results import Results


class FailuresPresenter:
    """Single failures and placement errors of the document's plan; results on
    ``results``, each with the plan it was computed for."""

    def __init__(self, doc: Document, panel: FailuresPanel, runner: JobRunner,
                 results: Results, layers: FieldLayers, header: Header,
                 messages: Messages):  # fmt: skip
        self.doc = doc
        self.panel = panel
        self.runner = runner
        self.results = results
        self.layers = layers
        self.header = header
        self.messages = messages

    def start(self) -> None:
        """Score the document's plan with each camera removed in turn (in the worker)."""
        if len(self.doc.cameras) < 2:
            self.messages.error("single failures need a plan of at least 2 cameras")
            return
        plan = self.doc.plan

        def make(cancel):
            return usecases.failures_steps(plan, cancel=cancel)

        self.runner.start("failures", make, lambda _p: None, self._failures_done)

    def _failures_done(self, result) -> None:
        rows, _ = result
        self.panel.show_rows(self.doc.layout(), rows)
        self.results.failures = (self.doc.plan, rows)

    def start_tolerance(self) -> None:
        """Check the placement errors set in the panel on the document's plan (in the
        worker): random errors of every camera at once, and each camera's limits."""
        if not len(self.doc.cameras):
            self.messages.error("placement errors need a plan with cameras")
            return
        plan, kw = self.doc.plan, self.panel.tolerance_args()
        seed = plan.options.seed

        def make(cancel):
            return usecases.tolerance_steps(plan, kw.pop("position_mm"), kw.pop("angle_deg"),
                                            seed=seed, cancel=cancel, **kw)  # fmt: skip

        self.runner.start("tolerance", make, self.panel.show_progress, self._tolerance_done)

    def _tolerance_done(self, tol) -> None:
        self.panel.show_tolerance(tol)
        self.results.tolerance = (self.doc.plan, tol)

    def plan_changed(self) -> None:
        """A changed plan: the table and a failure shown no longer describe it."""
        self.panel.clear()
        if self.results.plan_changed():
            self.layers.refresh_views()
            self.layers.refresh_layer()

    def show(self, index: int) -> None:
        """The field as it is when camera ``index`` (0-based) has failed: the layer and the
        footprints without it (-1: the intact plan again)."""
        d = self.doc
        if index < 0 or index >= len(d.cameras):
            self.results.failure_shown = None
            self.layers.select([])
            self.layers.refresh_views()
            self.layers.refresh_layer()
            self.header.show()
            return
        rest = without(d.plan, index)
        layout = usecases.score(rest)
        risk = risk_map_views(rest.scenario, rest.cameras, rest.optics, rest.coverage_margin)
        self.results.failure_shown = (index, rest, layout.report)
        self.layers.select([index])
        self.layers.refresh_views(rest.cameras, rest.optics, holes=layout.report.holes)
        if self.layers.key() in ("risk", "coverage", "pixels"):
            self.layers.refresh_layer(cams=rest.cameras, rep=layout.report, risk=risk)
        self.header.show(layout.headline, f": camera {d.ids[index]} failed",
                         shown=len(rest.cameras))  # fmt: skip
