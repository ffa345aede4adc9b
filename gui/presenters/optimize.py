"""The Optimise panel's job: solve the document's plan in the worker, its chart and its
best cameras live, the result applied to the plan (or said stale)."""

from __future__ import annotations

from collections.abc import Callable

from camplan.core.app import usecases
from camplan.core.app.narration import restarts_done
from camplan.core.words import mm
from camplan.gui.document import Document
from camplan.gui.header import Header
from camplan.gui.layers import FieldLayers
from camplan.gui.messages import Messages
from camplan.gui.panels import OptimizePanel
from camplan.gui.presenters.common import STALE, Charted, restarts_permille, with_history
from camplan.gui.presenters.runner import JobRunner
from camplan.gui.results import Results


class OptimizePresenter:
    """Optimise: the document's plan (its lenses, constraints, coverage, fixed cameras)
    with the panel's cameras, seed and restarts; ``before_run`` keeps the panel's
    settings for the next start."""

    def __init__(self, doc: Document, panel: OptimizePanel, runner: JobRunner,
                 results: Results, layers: FieldLayers, header: Header, messages: Messages,
                 before_run: Callable[[], None] = lambda: None):  # fmt: skip
        self.doc = doc
        self.panel = panel
        self.runner = runner
        self.results = results
        self.layers = layers
        self.header = header
        self.messages = messages
        self.before_run = before_run
        self._key: tuple | None = None  # the problem the running solve was started on

    def cameras_asked(self) -> int | None:
        """The panel's camera count, or None (said) when fewer than the fixed."""
        n = self.panel.asked()[0]
        n_fixed = int(self.doc.fixed.sum()) if len(self.doc.fixed) else 0
        if n_fixed > n:
            self.messages.error(f"{n_fixed} cameras are fixed, more than the {n} asked for")
            return None
        return n

    def start(self) -> None:
        """Optimise the document's plan in the worker."""
        n = self.cameras_asked()
        if n is None:
            return
        plan = self.doc.plan
        _, seed, restarts = self.panel.asked()
        self.panel.clear()

        def make(cancel):
            gen = usecases.solve_steps(plan, n, seed=seed, restarts=restarts, cancel=cancel)
            return with_history(gen)

        self.before_run()
        self._key = self.doc.problem_key()
        self.runner.start("optimise", make, self.show_progress, self._done)

    def show_progress(self, item: Charted) -> None:
        """A solve's progress: the chart, the bar, the best so far on the field and in the
        header (the replay's E''' solve shows its own here too)."""
        p, values, best = item.progress, item.values, item.best
        k = min(len(values), len(best))
        self.panel.set_points(values[:k], best[:k])
        text = f"Best objective: {mm(p.best_value)}   ({restarts_done(p)})"
        self.panel.show_progress(restarts_permille(p), text)
        # the cameras turn with optimised aim: their footprints follow live
        self.layers.show_cameras(p.best_cameras, p.best_optics,
                                 footprints=p.best_optics is not None)  # fmt: skip
        self.header.show(p.best_value, ", optimising: the best so far")

    def show_chart(self, values: list, best: list, text: str) -> None:
        """A solve's whole chart once it is over, and its line."""
        k = min(len(values), len(best))
        self.panel.set_points(values[:k], best[:k])
        self.panel.show_result(text if k else None)

    def _done(self, solved) -> None:
        result = solved.result
        d = self.doc
        if d.problem_key() != self._key:
            text = STALE.format(what="it was optimised", result="the optimised layout",
                                again="Optimise again.")  # fmt: skip
            self.panel.show_result(text)
            self.layers.show_plan()  # the progress drew other cameras
            self.messages.error(text)
            return
        note = " (cancelled: best so far)" if result.cancelled else ""
        head = solved.layout.headline
        # the plan's own layout, before the result replaces it
        before = None if d.scoring or len(d.cameras) != len(solved.layout.cameras) else (
            d.headline)  # fmt: skip
        worse = before is not None and head.objective > before.objective * (1 + 1e-9)
        text = (
            f"Objective {mm(head.objective)}, E''' {mm(head.value)}{note}   "
            f"{result.restarts} restarts, {result.iterations} "
            f"iterations, {result.elapsed_s:.2f} s"
            + ("" if head.met else "\nCOVERAGE NOT MET (the header's tooltip says where)")
            + (f"\nWORSE than the plan's layout before ({mm(before.objective)}): Edit > Undo "
               "brings it back; more restarts may do better" if worse and before else "")
        )  # fmt: skip
        if result.active:
            text += "\nActive: " + "; ".join(result.active[:4])
        if not solved.feasible:
            text += "\nNOT MET: " + "; ".join(solved.layout.violations[:4])
        self.panel.show_result(text)
        d.apply_layout(solved.layout, "Apply optimised layout")
        self.results.solved = solved
        self.say_if_infeasible(solved.layout)

    def say_if_infeasible(self, layout) -> None:
        if not layout.feasible:
            self.messages.error(
                "The optimised layout breaks a mounting constraint (drawn in red): "
                + "; ".join(layout.violations)
            )

    def plan_opened(self, count_only: bool) -> None:
        """Another plan: the panel takes its camera count, seed and restarts (a template
        gives only its count: the user's own solver settings stay); the last run's chart
        and lines were of the plan before."""
        plan = self.doc.plan
        if count_only:
            self.panel.take_options(max(1, plan.n_cameras))
        else:
            self.panel.take_options(max(1, plan.n_cameras), plan.options.seed,
                                    plan.options.restarts)  # fmt: skip
        if self.runner.idle:
            self.panel.clear()
