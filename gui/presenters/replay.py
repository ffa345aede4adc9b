"""The Replay panel's jobs: replay the chosen logs against the plan's layout (and the
venue's own cameras), and optimise on them (E''' first, then the restarts ranked by their
replay and the best polished)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from camplan.core.app import usecases
from camplan.core.app.narration import (
    current_words,
    descent_words,
    grid_words,
    mirror_words,
    search_note,
    solve_progress,
)
from camplan.core.errors import CamplanError
from camplan.core.logs.options import LoadProgress
from camplan.core.replay import ranked_words
from camplan.core.replay.stages import SearchStage
from camplan.core.solver import camera_order
from camplan.core.words import mm
from camplan.gui.document import Document
from camplan.gui.header import Header
from camplan.gui.layers import FieldLayers
from camplan.gui.messages import Messages
from camplan.gui.panels import OptimizePanel, ReplayPanel
from camplan.gui.presenters.common import (
    Charted,
    cores,
    read_permille,
    read_with_warnings,
    with_history,
)
from camplan.gui.presenters.optimize import OptimizePresenter
from camplan.gui.presenters.runner import JobRunner
from camplan.gui.results import Results


class ReplayPresenter:
    """Replays and the optimise on the replay; the E''' solve of the latter is drawn by
    ``optimize`` (its panel, its chart, its cameras live)."""

    def __init__(self, doc: Document, panel: ReplayPanel, optimize: OptimizePresenter,
                 runner: JobRunner, results: Results, layers: FieldLayers, header: Header,
                 messages: Messages, before_run: Callable[[], None] = lambda: None):  # fmt: skip
        self.doc = doc
        self.panel = panel
        self.optimize = optimize
        self.optimize_panel: OptimizePanel = optimize.panel
        self.runner = runner
        self.results = results
        self.layers = layers
        self.header = header
        self.messages = messages
        self.before_run = before_run
        self.logs: list = []  # the logs chosen
        self._solve_history: tuple | None = None  # the E''' chart's lists while solved
        self._search_warnings: list = []  # what reading warned of, while the search runs

    def set_logs(self, paths: list) -> None:
        """The logs to replay."""
        self.logs = list(paths)
        self.panel.show_logs([Path(p).name for p in paths], self.runner.idle)

    # -- a replay ----------------------------------------------------------------------------
    def start(self) -> None:
        """Replay the chosen logs against the plan's layout (in the worker)."""
        if not self.logs:
            return
        plans = [("this layout", self.doc.plan)]
        logs = list(self.logs)
        venue, uncalibrated = self.panel.venue_asked()

        def make(cancel):
            try:
                return (yield from usecases.replay_steps(
                    plans, logs, venue=venue, venue_uncalibrated=uncalibrated, cancel=cancel,
                    jobs=cores()))  # fmt: skip
            except CamplanError:
                if cancel.is_set():  # cut short before a sample was read: nothing to show
                    return None
                raise

        self.runner.start("replay", make, self._progress, self._done, self._failed)

    def _progress(self, p) -> None:
        self.panel.show_progress(read_permille(p))

    def _failed(self, message: str) -> None:
        self.panel.show_stopped(message)  # its note said it was still going

    def _done(self, replayed) -> None:
        if replayed is None:
            self.panel.show_note("Cancelled before any sample was read.")
            return
        results = [(r, value) for _name, r, value in replayed.rows]
        self.panel.show_progress(1000)
        self.panel.show_results(results, replayed.scored)
        warned = list(replayed.data.warnings)
        if warned:  # a log cut short, another field's log: said, not hidden
            self.panel.show_note(read_with_warnings(warned))
            self.messages.note("; ".join(warned), 15000)
        self.layers.show_venue_cameras(replayed.venue_cameras, replayed.venue_optics)
        if replayed.venue_notes:  # cameras left out, image sizes guessed: said, not hidden
            warned += replayed.venue_notes
            self.panel.show_note(read_with_warnings(warned))
        self.results.replay_warnings = warned
        self.results.replay = replayed
        if results:
            self.layers.show_loss(results[0][0].loss_map)

    def clear(self) -> None:
        """The layout changed: the replay's figures were for the old one."""
        had = self.results.replay is not None
        self.results.replay = None
        if not self.layers.clear_loss() and not had:
            return
        self.layers.show_venue_cameras(None)
        self.panel.show_results([])
        self.panel.show_note("The layout changed: replay again for its figures.")

    # -- optimising on the replay ------------------------------------------------------------
    def start_optimize(self) -> None:
        """Optimise the document's plan with the Optimise panel's cameras, seed and
        restarts, rank the restarts by their replay of the chosen logs and polish the best
        (the panel's method): ``camplan optimize --replay-log``, in the worker."""
        n = self.optimize.cameras_asked()
        if not self.logs or n is None:
            return
        plan, logs = self.doc.plan, list(self.logs)
        _, seed, restarts = self.optimize_panel.asked()
        method, mirror = self.panel.search_asked()
        self.panel.show_note("Optimising E''' first…")
        self.messages.note("Optimising E''' first…")
        self.optimize_panel.clear()
        self._solve_history = None
        self._search_warnings = []

        def make(cancel):
            layout, choice, data = yield from with_history(usecases.replay_objective_steps(
                plan, logs, n, method, seed=seed, restarts=restarts, cancel=cancel, jobs=cores(),
                mirror=mirror,
            ))  # fmt: skip
            replayed = None
            if choice is not None:  # the chosen layout's replay, for the table and the map,
                name = "optimised on the replay"  # beside the plan's own: before and after
                r = usecases.replay(layout.plan, data, name=name)
                rows, scored = [(name, r, layout.value)], [layout]
                if plan.n_cameras:  # scored too: its coverage and constraints are said
                    was = "the plan's layout before"
                    scored.append(usecases.score(plan))
                    rows.append((was, usecases.replay(plan, data, name=was), scored[-1].value))
                replayed = usecases.Replayed(data, rows, scored=scored)
            return layout, choice, replayed

        self.before_run()
        self.runner.start("replay-optimise", make, self._optimize_progress,
                          self._optimize_done, self._failed)  # fmt: skip

    def _optimize_progress(self, p) -> None:
        if isinstance(p, Charted):  # the E''' solve: its chart and live cameras, as Optimise's
            self.optimize.show_progress(p)
            self._solve_history = (p.values, p.best)
            self.panel.show_note(f"Optimising E''': {solve_progress(p.progress)}")
            self.messages.note(self.panel.note_text())
            return
        self._draw_solve_history()
        if isinstance(p, LoadProgress):
            self._progress(p)
            self.panel.show_note("Reading the logs…")
        elif isinstance(p, SearchStage):
            self._search_warnings = list(p.warnings)  # what reading warned of: every stage says it
            frac, text = search_note(p)
            if frac is not None:
                self.panel.show_progress(int(1000 * frac))
            warned = self._search_warnings
            self.panel.show_note(text + ("\n" + read_with_warnings(warned) if warned else ""))
            if p.cameras is not None:  # where the search is: the cameras move on the field
                lost = p.drawn_share
                if lost is not None:  # the header says what the drawn layout loses
                    of = " of the samples mirrored" if p.mirrored else ""
                    self.header.say(
                        f"Lost share {100 * lost:.2f} %{of} for the layout drawn "
                        f"(searching on the replay; E''' when it ends)"
                    )
                cams = np.asarray(p.cameras)
                n_fixed = int(self.doc.fixed.sum()) if len(self.doc.fixed) else 0
                order = camera_order(cams, n_fixed)  # numbered as the result will be
                cams = cams[order]
                optics = [p.optics[i] for i in order] if p.optics else None
                self.layers.show_cameras(cams, optics)
        # the tab's note can be scrolled out of a small dock: the status bar says it too
        self.messages.note(self.panel.note_text().replace("\n", " "))

    def _draw_solve_history(self) -> None:
        """Once the E''' solve is over, its whole chart: the worker forwards only the latest
        record, and the solve's last may have been dropped for a reading's."""
        if self._solve_history is not None:
            values, best = self._solve_history
            self._solve_history = None
            k = min(len(values), len(best))
            text = (f"Best objective: {mm(best[k - 1])}; now the search on "
                    "the replay (Replay tab)") if k else ""  # fmt: skip
            self.optimize.show_chart(values, best, text)

    def _optimize_done(self, got) -> None:
        self._draw_solve_history()
        layout, choice, replayed = got
        self.optimize_panel.show_result(
            f"E''': {layout.value:.4f} mm for the layout optimised on the replay (Replay tab)"
        )
        if choice is None:
            self.doc.apply_layout(layout, "Apply optimised layout")
            self.panel.show_note(
                "Cancelled before the replay: the best E''' layout so far is applied."
            )
        else:
            polish = choice.polish
            how = (
                f"the compass search ({polish.evaluations} replays)"
                if polish.method == "compass"
                else f"the smoothed descent ({descent_words(polish, replayed.data.period_s)})"
            )
            applied = not choice.worse_than_current or self._apply_worse(choice)
            if applied:
                self.doc.apply_layout(layout, "Apply layout optimised on the replay")
            self._done(replayed)  # its row (and the plan's before) in the table
            self.panel.show_note(
                f"Lost share {100 * choice.before['lost_share']:.2f} % for the best E''', "
                f"{100 * choice.lost_share:.2f} % after ranking {ranked_words(choice.ranked)} "
                f"and {how}{grid_words(polish)}{mirror_words(polish)}"
                + (" (cancelled: best so far)" if polish.cancelled else "")
                + "."
                + (
                    ""
                    if not choice.worse_than_current
                    else (
                        "\nIt replays worse than the plan's layout before: "
                        + current_words(choice)
                        + ("; applied as asked." if applied else "; the plan's layout is kept.")
                    )
                )
                + (
                    "\n" + read_with_warnings(replayed.data.warnings)
                    if replayed.data.warnings
                    else ""
                )  # fmt: skip
            )
        self.results.replay_choice = choice
        self.header.show()  # the header said what the drawn layout lost
        self.messages.note(self.panel.note_text().replace("\n", " "), 15000)
        self.optimize.say_if_infeasible(layout)

    def _apply_worse(self, choice) -> bool:
        """Ask before applying a layout that replays worse than the plan's own: both side
        by side, and why. True: apply it."""
        cur = choice.current
        text = (
            "The layout optimised on the replay replays worse than the plan's layout:\n\n"
            f"{'':18}{'before':>12}{'optimised':>12}\n"
            f"{'lost share':18}{100 * cur['lost_share']:>11.2f}%"
            f"{100 * choice.lost_share:>11.2f}%\n"
            f"{'coverage holes':18}{cur['coverage_holes']:>12d}"
            f"{cur['chosen_coverage_holes']:>12d}\n"
            f"{'E' + chr(39) * 3 + ' (mm)':18}{cur['value']:>12.3f}{choice.value:>12.3f}\n\n"
            f"Why: {cur['why']}."
        )
        return self.messages.ask_apply_worse(text)
