"""The window's long jobs in the worker: optimise, sweep, replay, reading logs and building
distributions. Every job is a use case of :mod:`camplan.core.usecases` on the document's
plan, run by :class:`~camplan.gui.worker.Worker`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, ClassVar

import numpy as np
from PySide6.QtWidgets import QFileDialog, QMessageBox

from camplan.core import Distribution, usecases
from camplan.core.errors import CamplanError
from camplan.core.logs.options import LoadProgress, OccupancyOptions
from camplan.core.logs.samplecache import SampleCache
from camplan.core.logs.sampling import read_log_steps
from camplan.core.records import SearchStage
from camplan.core.replay import (
    current_words,
    descent_words,
    grid_words,
    mirror_words,
    ranked_words,
)
from camplan.core.solver import Progress, camera_order
from camplan.core.words import mm, restarts_done, search_note, solve_progress
from camplan.gui.worker import Worker

if TYPE_CHECKING:
    from camplan.gui.window import MainWindow


class WindowJobs:
    """Starting, following and finishing the window's jobs: an object the window owns
    (``window.jobs``); a job's state the rest of the window reads (the worker, the last
    results and errors) stays on the window."""

    def __init__(self, win: MainWindow):
        self.win = win
        self.swept: usecases.Swept | None = None  # the last sweep, to apply one of its counts
        self._scan_text = ""  # what the logs scanned hold, said again after a build

    # -- jobs in the worker ------------------------------------------------------------------
    def _start(self, job: str, make, on_progress, on_done) -> bool:
        if self.win.worker is not None:
            self.win.show_error("another job is running; cancel it first")
            return False
        self.win.job = job
        w = Worker(make, parent=self.win)
        w.sigProgress.connect(on_progress)
        w.sigDone.connect(on_done)
        w.sigFailed.connect(self._job_failed)
        w.finished.connect(self._job_ended)
        self.win.worker = w
        win = self.win
        for panel in (win.optimise, win.sweep, win.distribution, win.replay_panel,
                      win.failures_panel):  # fmt: skip
            panel.busy(True)
        w.start()
        return True

    def _job_failed(self, message: str) -> None:
        self.win.show_error(message)
        self.win.on_cameras_changed()  # a search drew its cameras live: the plan's again
        self.win.show_value()  # and its header: the plan's again
        if self.win.job in ("replay", "replay-optimise"):  # its note said it was still going
            self.win.replay_panel.note.setText(f"Stopped: {message.splitlines()[0]}")
            self.win.replay_panel.progress.setValue(0)

    def _job_ended(self) -> None:
        w = self.win.worker
        self.win.worker = None
        self.win.job = None
        win = self.win
        for panel in (win.optimise, win.sweep, win.distribution, win.replay_panel,
                      win.failures_panel):  # fmt: skip
            panel.busy(False)
        if w is not None:
            w.deleteLater()

    def cancel_job(self) -> None:
        if self.win.worker is not None:
            self.win.worker.cancel()
            self.win.statusBar().showMessage("Cancelling: the best result so far is kept", 3000)

    def _cameras_asked(self) -> int | None:
        """The Optimise panel's camera count, or None (said) when fewer than the fixed."""
        n = self.win.optimise.n.value()
        n_fixed = int(self.win.doc.fixed.sum()) if len(self.win.doc.fixed) else 0
        if n_fixed > n:
            self.win.show_error(f"{n_fixed} cameras are fixed, more than the {n} asked for")
            return None
        return n

    def start_optimise(self) -> None:
        """Optimise the document's plan (its lenses, constraints, coverage, fixed cameras)."""
        n = self._cameras_asked()
        if n is None:
            return
        plan = self.win.doc.plan
        seed, restarts = self.win.optimise.seed.value(), self.win.optimise.restarts.value()
        self.win.optimise.reset_plot()
        self.win.optimise.best.setText("Best objective: –")

        def make(cancel):
            gen = usecases.solve_steps(plan, n, seed=seed, restarts=restarts, cancel=cancel)
            return _with_history(gen)

        self.win.files.save_params()
        self._optimise_key = self.win.doc.problem_key()
        self._start("optimise", make, self._optimise_progress, self._optimise_done)

    def _optimise_progress(self, item: Charted) -> None:
        p, values, best = item.progress, item.values, item.best
        k = min(len(values), len(best))
        self.win.optimise.set_points(values[:k], best[:k])
        self.win.optimise.progress.setValue(_restarts_done(p))
        self.win.optimise.best.setText(f"Best objective: {mm(p.best_value)}   ({restarts_done(p)})")
        n_fixed = int(self.win.doc.fixed.sum()) if len(self.win.doc.fixed) else 0
        flags = np.arange(len(p.best_cameras)) < n_fixed
        self.win.view.setCameras(p.best_cameras, flags, list(range(1, len(p.best_cameras) + 1)))
        if p.best_optics is not None:  # the cameras turn: their footprints follow live
            self.win.layers.refresh_views(p.best_cameras, p.best_optics)
        self.win.show_value(p.best_value, ", optimising: the best so far")

    #: why a result is not applied: the plan it was solved for is no longer the open one
    STALE = ("The plan changed while {what} (another plan was opened, or its field, model, "
             "distribution, constraints, coverage, lenses or fixed cameras were edited): "
             "{result} was not applied. {again}")  # fmt: skip

    def _optimise_done(self, solved) -> None:
        result = solved.result
        self.win.optimise.progress.setValue(1000)
        d = self.win.doc
        if d.problem_key() != getattr(self, "_optimise_key", None):
            text = self.STALE.format(what="it was optimised", result="the optimised layout",
                                     again="Optimise again.")  # fmt: skip
            self.win.optimise.best.setText(text)
            self.win.on_cameras_changed()  # the progress drew other cameras
            self.win.show_error(text)
            return
        note = " (cancelled: best so far)" if result.cancelled else ""
        head = solved.layout.headline
        d = self.win.doc  # the plan's own layout, before the result replaces it
        before = None if d.scoring or len(d.cameras) != len(solved.layout.cameras) else (
            d.headline)  # fmt: skip
        worse = before is not None and head.objective > before.objective * (1 + 1e-9)
        self.win.optimise.best.setText(
            f"Objective {mm(head.objective)}, E''' {mm(head.value)}{note}   "
            f"{result.restarts} restarts, {result.iterations} "
            f"iterations, {result.elapsed_s:.2f} s"
            + ("" if head.met else "\nCOVERAGE NOT MET (the header's tooltip says where)")
            + (f"\nWORSE than the plan's layout before ({mm(before.objective)}): Edit > Undo "
               "brings it back; more restarts may do better" if worse and before else "")
        )  # fmt: skip
        if result.active:
            self.win.optimise.best.setText(
                self.win.optimise.best.text() + "\nActive: " + "; ".join(result.active[:4])
            )
        if not solved.feasible:
            self.win.optimise.best.setText(
                self.win.optimise.best.text()
                + "\nNOT MET: "
                + "; ".join(solved.layout.violations[:4])
            )
        self.win.doc.apply_layout(solved.layout, "Apply optimised layout")
        self.win.last_result = result
        self.win.last_solved = solved
        self._say_if_infeasible(solved.layout)

    def _say_if_infeasible(self, layout) -> None:
        if not layout.feasible:
            self.win.show_error(
                "The optimised layout breaks a mounting constraint (drawn in red): "
                + "; ".join(layout.violations)
            )

    def start_failures(self) -> None:
        """Score the document's plan with each camera removed in turn (in the worker)."""
        d = self.win.doc
        if len(d.cameras) < 2:
            self.win.show_error("single failures need a plan of at least 2 cameras")
            return
        plan = d.plan

        def make(cancel):
            return usecases.failures_steps(plan, cancel=cancel)

        self._start("failures", make, lambda _p: None, self._failures_done)

    def start_tolerance(self) -> None:
        """Check the placement errors set in the Failures tab on the document's plan (in
        the worker): random errors of every camera at once, and each camera's limits."""
        d = self.win.doc
        if not len(d.cameras):
            self.win.show_error("placement errors need a plan with cameras")
            return
        plan, kw = d.plan, self.win.failures_panel.tolerance_args()
        seed = plan.options.seed

        def make(cancel):
            return usecases.tolerance_steps(plan, kw.pop("position_mm"), kw.pop("angle_deg"),
                                            seed=seed, cancel=cancel, **kw)  # fmt: skip

        self._start("tolerance", make, self.win.failures_panel.show_progress, self._tolerance_done)

    def _tolerance_done(self, tol) -> None:
        self.win.failures_panel.show_tolerance(tol)
        self.win.last_tolerance = (self.win.doc.plan, tol)

    def _failures_done(self, result) -> None:
        rows, _ = result
        self.win.failures_panel.show_rows(self.win.doc.layout(), rows)
        self.win.last_failures = (self.win.doc.plan, rows)

    def start_sweep(self) -> None:
        """Solve the document's plan for a range of camera counts."""
        a, b = self.win.sweep.n_from.value(), self.win.sweep.n_to.value()
        if b < a:
            self.win.show_error("Camera count: 'to N' is smaller than 'from N'")
            return
        plan = self.win.doc.plan
        restarts, seed = self.win.sweep.restarts.value(), self.win.optimise.seed.value()
        ns = list(range(a, b + 1))
        self._sweep_key = self.win.doc.problem_key()

        def make(cancel):
            return usecases.sweep_steps(plan, ns, seed=seed, restarts=restarts, cancel=cancel)

        self._start("sweep", make, self._sweep_progress, self._sweep_done)

    def _sweep_progress(self, sp) -> None:
        p = sp.progress
        self.win.sweep.progress.setValue(
            int(1000 * (sp.index + min(p.completed + 1, p.restarts) / p.restarts) / sp.count)
        )

    def _sweep_done(self, swept) -> None:
        self.win.sweep.progress.setValue(1000)
        self.swept = swept
        self.swept_key = getattr(self, "_sweep_key", None)
        self.win.sweep.show_table(swept.table)
        # the tab's fit and NOT MET lines can be scrolled out of a small dock: the status
        # bar says them too
        self.win.statusBar().showMessage(self.win.sweep.fit.text().replace("\n", "; "))

    def apply_sweep_n(self, n: int) -> None:
        swept = self.swept
        try:
            if swept is None:
                raise CamplanError("run the sweep first")
            if self.win.doc.problem_key() != getattr(self, "swept_key", None):
                raise CamplanError(self.STALE.format(
                    what="or since it was swept", result=f"the sweep's layout of N = {n}",
                    again="Run the sweep again."))  # fmt: skip
            layout = swept.layout(n)
        except CamplanError as e:
            self.win.show_error(str(e))
            return
        self.win.optimise.n.setValue(n)
        self.win.doc.apply_layout(layout, f"Apply sweep N = {n}")

    # -- replay ------------------------------------------------------------------------------
    def choose_replay_logs_dialog(self) -> None:
        paths, _ = QFileDialog.getOpenFileNames(
            self.win,
            "Logs to replay",
            self.win.files._folder("logs"),
            "SSL logs (*.log *.log.gz *.gz);;All (*)",
        )
        if paths:
            self.win.files._remember_folder("logs", paths[0])
            self.set_replay_logs(paths)

    def set_replay_logs(self, paths: list) -> None:
        self.win.replay_logs = list(paths)
        self.win.replay_panel.files.setText("\n".join(Path(p).name for p in paths))
        self.win.replay_panel.run.setEnabled(bool(paths) and self.win.worker is None)
        self.win.replay_panel.optimise.setEnabled(bool(paths) and self.win.worker is None)

    def start_replay(self) -> None:
        if not self.win.replay_logs:
            return
        plans = [("this layout", self.win.doc.plan)]
        logs, venue = list(self.win.replay_logs), self.win.replay_panel.venue.isChecked()
        uncalibrated = venue and self.win.replay_panel.uncalibrated.isChecked()

        def make(cancel):
            try:
                return (yield from usecases.replay_steps(
                    plans, logs, venue=venue, venue_uncalibrated=uncalibrated, cancel=cancel,
                    jobs=_cores()))  # fmt: skip
            except CamplanError:
                if cancel.is_set():  # cut short before a sample was read: nothing to show
                    return None
                raise

        self._start("replay", make, self._replay_progress, self._replay_done)

    def _replay_progress(self, p) -> None:
        frac = (p.index + (p.bytes_read / p.total_bytes if p.total_bytes else 1)) / p.files
        self.win.replay_panel.progress.setValue(int(1000 * frac))

    def _replay_done(self, replayed) -> None:
        if replayed is None:
            self.win.replay_panel.note.setText("Cancelled before any sample was read.")
            return
        results = [(r, value) for _name, r, value in replayed.rows]
        self.win.replay_panel.progress.setValue(1000)
        self.win.replay_panel.show_results(results, replayed.scored)
        self.win.last_replay_warnings = list(replayed.data.warnings)
        if replayed.data.warnings:  # a log cut short, another field's log: said, not hidden
            self.win.replay_panel.note.setText(_read_with_warnings(replayed.data.warnings))
            self.win.statusBar().showMessage("; ".join(replayed.data.warnings), 15000)
        self.win.view.overlays.setVenueCameras(replayed.venue_cameras, replayed.venue_optics)
        if replayed.venue_notes:  # cameras left out, image sizes guessed: said, not hidden
            self.win.last_replay_warnings += replayed.venue_notes
            self.win.replay_panel.note.setText(_read_with_warnings(self.win.last_replay_warnings))
        self.win.last_replay = replayed
        if results:
            self.win.layers.loss_map = results[0][0].loss_map
            self.win.layers.show("loss")
            self.win.layers.refresh_layer()

    def start_replay_optimise(self) -> None:
        """Optimise the document's plan with the Optimise panel's cameras, seed and
        restarts, rank the restarts by their replay of the chosen logs and polish the best
        (the replay panel's method): ``camplan optimize --replay-log``, in the worker."""
        n = self._cameras_asked()
        if not self.win.replay_logs or n is None:
            return
        plan, logs = self.win.doc.plan, list(self.win.replay_logs)
        seed, restarts = self.win.optimise.seed.value(), self.win.optimise.restarts.value()
        method = self.win.replay_panel.method.currentData()
        mirror = self.win.replay_panel.mirror.isChecked()
        self.win.replay_panel.note.setText("Optimising E''' first…")
        self.win.statusBar().showMessage("Optimising E''' first…")

        self.win.optimise.reset_plot()
        self.win.optimise.best.setText("Best objective: –")
        self.win._solve_history = None
        self.win._search_warnings = []

        def make(cancel):
            layout, choice, data = yield from _with_history(usecases.replay_objective_steps(
                plan, logs, n, method, seed=seed, restarts=restarts, cancel=cancel, jobs=_cores(),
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

        self.win.files.save_params()
        self._start("replay-optimise", make, self._replay_optimise_progress,
                    self._replay_optimise_done)  # fmt: skip

    def _replay_optimise_progress(self, p) -> None:
        panel = self.win.replay_panel
        if isinstance(p, Charted):  # the E''' solve: its chart and live cameras, as Optimise's
            self._optimise_progress(p)
            self.win._solve_history = (p.values, p.best)
            panel.note.setText(f"Optimising E''': {solve_progress(p.progress)}")
            self.win.statusBar().showMessage(panel.note.text())
            return
        self._draw_solve_history()
        if isinstance(p, LoadProgress):
            self._replay_progress(p)
            panel.note.setText("Reading the logs…")
        elif isinstance(p, SearchStage):
            self.win._search_warnings = list(
                p.warnings
            )  # what reading warned of: every stage says it
            frac, text = search_note(p)
            if frac is not None:
                panel.progress.setValue(int(1000 * frac))
            warned = self.win._search_warnings
            panel.note.setText(text + ("\n" + _read_with_warnings(warned) if warned else ""))
            if p.cameras is not None:  # where the search is: the cameras move on the field
                lost = p.drawn_share
                if lost is not None:  # the header says what the drawn layout loses
                    of = " of the samples mirrored" if p.mirrored else ""
                    self.win.value_label.setText(
                        f"Lost share {100 * lost:.2f} %{of} for the layout drawn "
                        f"(searching on the replay; E''' when it ends)"
                    )
                cams = np.asarray(p.cameras)
                n_fixed = int(self.win.doc.fixed.sum()) if len(self.win.doc.fixed) else 0
                order = camera_order(cams, n_fixed)  # numbered as the result will be
                cams = cams[order]
                optics = [p.optics[i] for i in order] if p.optics else None
                flags = np.arange(len(cams)) < n_fixed
                self.win.view.setCameras(cams, flags, list(range(1, len(cams) + 1)))
                self.win.layers.refresh_views(cams, optics)
        # the tab's note can be scrolled out of a small dock: the status bar says it too
        self.win.statusBar().showMessage(panel.note.text().replace("\n", " "))

    def _draw_solve_history(self) -> None:
        """Once the E''' solve is over, its whole chart: the worker forwards only the latest
        record, and the solve's last may have been dropped for a reading's."""
        if self.win._solve_history is not None:
            values, best = self.win._solve_history
            k = min(len(values), len(best))
            self.win.optimise.set_points(values[:k], best[:k])
            self.win._solve_history = None
            self.win.optimise.progress.setValue(1000)
            if k:
                self.win.optimise.best.setText(
                    f"Best objective: {mm(best[k - 1])}; now the search on the replay (Replay tab)"
                )

    def _replay_optimise_done(self, got) -> None:
        self._draw_solve_history()
        layout, choice, replayed = got
        self.win.optimise.progress.setValue(1000)
        self.win.optimise.best.setText(
            f"E''': {layout.value:.4f} mm for the layout optimised on the replay (Replay tab)"
        )
        if choice is None:
            self.win.doc.apply_layout(layout, "Apply optimised layout")
            self.win.replay_panel.note.setText(
                "Cancelled before the replay: the best E''' layout so far is applied."
            )
        else:
            how = (
                f"the compass search ({choice.polish['evaluations']} replays)"
                if choice.polish["method"] == "compass"
                else "the smoothed descent "
                f"({descent_words(choice.polish, replayed.data.period_s)})"
            )
            applied = not choice.worse_than_current or self._apply_worse(choice)
            if applied:
                self.win.doc.apply_layout(layout, "Apply layout optimised on the replay")
            self._replay_done(replayed)  # its row (and the plan's before) in the table
            self.win.replay_panel.note.setText(
                f"Lost share {100 * choice.before['lost_share']:.2f} % for the best E''', "
                f"{100 * choice.lost_share:.2f} % after ranking {ranked_words(choice.ranked)} "
                f"and {how}{grid_words(choice.polish)}{mirror_words(choice.polish)}"
                + (" (cancelled: best so far)" if choice.polish.get("cancelled") else "")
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
                    "\n" + _read_with_warnings(replayed.data.warnings)
                    if replayed.data.warnings
                    else ""
                )  # fmt: skip
            )
        self.win.last_replay_choice = choice
        self.win.show_value()  # the header said what the drawn layout lost
        self.win.statusBar().showMessage(
            self.win.replay_panel.note.text().replace("\n", " "), 15000
        )
        self._say_if_infeasible(layout)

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
        if self.win.prompts is not None:
            return bool(self.win.prompts.apply_worse(text))
        box = QMessageBox(QMessageBox.Icon.Warning, "camplan", text.split("\n")[0], parent=self.win)
        box.setInformativeText(text.split("\n", 2)[2])
        apply = box.addButton("Apply it anyway", QMessageBox.ButtonRole.AcceptRole)
        keep = box.addButton("Keep the plan's layout", QMessageBox.ButtonRole.RejectRole)
        box.setDefaultButton(keep)
        box.exec()
        return box.clickedButton() is apply

    def clear_replay(self) -> None:
        """The layout changed: the replay's figures were for the old one."""
        if self.win.last_replay is None and self.win.layers.loss_map is None:
            return
        self.win.last_replay = None
        self.win.layers.loss_map = None
        self.win.replay_panel.show_results([])
        self.win.replay_panel.note.setText("The layout changed: replay again for its figures.")
        self.win.view.overlays.setVenueCameras(None)
        if self.win.layers.key() == "loss":
            self.win.layers.refresh_layer()

    # -- distributions -----------------------------------------------------------------------
    def choose_logs_dialog(self) -> None:
        paths, _ = QFileDialog.getOpenFileNames(
            self.win,
            "Game logs",
            self.win.files._folder("logs"),
            "SSL logs (*.log *.log.gz *.gz);;All (*)",
        )
        if paths:
            self.win.files._remember_folder("logs", paths[0])
            self.scan_logs(paths)

    def scan_logs(self, paths: list) -> None:
        """Read what the logs hold (teams, duration, damage) before building from them."""
        self.win.log_paths = list(paths)
        self.win.distribution.files.setText("\n".join(Path(p).name for p in paths))
        self.win.distribution.summary.setPlainText("Reading…")

        def make(cancel):
            return _scan(paths, cancel)

        self._start("scan", make, self._load_progress, self._scan_done)

    def _load_progress(self, p) -> None:
        frac = (p.index + (p.bytes_read / p.total_bytes if p.total_bytes else 1)) / p.files
        self.win.distribution.progress.setValue(int(1000 * frac))

    def _scan_done(self, summaries) -> None:
        self.win.distribution.progress.setValue(1000)
        names = []
        lines = []
        for s in summaries:
            if isinstance(s, str):
                lines.append(s)
                continue
            lines.append(
                f"{Path(s.path).name}: {s.duration_s:.1f} s, running "
                f"{s.running_s:.1f} s, {s.messages['total']} messages"
            )
            for t in s.teams:
                if t["name"] not in names:
                    names.append(t["name"])
                lines.append(
                    f"  {t['name']}: yellow {t['yellow_s']:.0f} s, blue {t['blue_s']:.0f} s"
                )
            lines.extend(f"  warning: {w}" for w in s.warnings)
        self.win.distribution.set_teams(names)
        self._scan_text = "\n".join(lines)
        self.win.distribution.summary.setPlainText(self._scan_text)
        self.win.distribution.build.setEnabled(bool(self.win.log_paths))

    def build_distribution(self) -> None:
        if not self.win.log_paths:
            return
        o = self.win.distribution.options()
        try:
            opts = OccupancyOptions(**o)
        except CamplanError as e:
            self.win.show_error(str(e))
            return
        plan = self.win.doc.plan
        sigma = self.win.distribution.sigma.value()
        paths = list(self.win.log_paths)

        def make(cancel):
            return usecases.distribution_steps(
                paths, plan, opts, sigma_mm=sigma, cancel=cancel, jobs=_cores(), cache=SampleCache()
            )

        self._start("distribution", make, self._load_progress, self._distribution_done)

    def _distribution_done(self, result) -> None:
        self.win.distribution.progress.setValue(1000)
        self.win.doc.set_distribution(result.distribution)
        # what the logs hold, then this build's figures (not every build's so far)
        text = self._scan_text
        counted = int(result.distribution.counts.sum())
        extra = [f"Built: {counted} robot samples."] + [f"warning: {w}" for w in result.warnings]
        self.win.distribution.summary.setPlainText(text + "\n\n" + "\n".join(extra))
        if result.warnings:
            self.win.statusBar().showMessage("; ".join(result.warnings), 10000)
        self.win.last_distribution_warnings = list(result.warnings)
        self.win.layers.show("distribution")

    def load_grid_dialog(self) -> None:
        path, _ = QFileDialog.getOpenFileName(
            self.win,
            "Distribution",
            self.win.files._folder("distribution"),
            "Distributions (*.npz *.csv);;All (*)",
        )
        if path:
            self.win.files._remember_folder("distribution", path)
            self.load_distribution_file(path)

    def load_distribution_file(self, path: str) -> bool:
        try:
            if path.lower().endswith(".csv"):
                from camplan.core.solver import run

                result = run(usecases.distribution_steps([path], self.win.doc.plan))
                self.win.doc.set_distribution(result.distribution)
            else:
                self.win.doc.set_distribution(Distribution.load(path), path)
        except CamplanError as e:
            self.win.show_error(str(e))
            return False
        return True

    def save_distribution_dialog(self) -> bool:
        if self.win.doc.scenario.distribution.source == "uniform":
            self.win.show_error("the plan's distribution is uniform: there is no grid to save")
            return False
        path, _ = QFileDialog.getSaveFileName(
            self.win,
            "Save distribution",
            self.win.files._folder("distribution"),
            "Distributions (*.npz)",
        )
        return bool(path) and self.save_distribution_to(path)

    def save_distribution_to(self, path: str) -> bool:
        """Write the plan's distribution grid; the plan then refers to that file."""
        if self.win.files.writes_over_input(path, "distribution"):
            return False
        try:
            self.win.doc.scenario.distribution.save(path)
        except (CamplanError, OSError) as e:
            self.win.show_error(f"{path}: could not save ({e})")
            return False
        self.win.doc.mark_distribution_saved(path)
        self.win.files._remember_folder("distribution", path)
        self.win.statusBar().showMessage(f"Saved {path}", 4000)
        return True


def _restarts_done(p) -> int:
    """The solver's progress record as a progress bar's value (0..1000): the restarts
    ended and a part of the next for its iterations (restarts may run side by side)."""
    return int(1000 * min(p.completed + min(p.iteration, 60) / 61, p.restarts) / p.restarts)


def _read_with_warnings(warnings: list) -> str:
    """The replay tab's line for what reading the logs warned of."""
    return f"Read with {len(warnings)} warning(s): " + "; ".join(warnings)


@dataclass(frozen=True)
class Charted:
    """A solver's progress record with the chart so far: every iteration's objective and
    the best so far (lists that only grow; the window reads a prefix of them)."""

    kind: ClassVar[str] = "chart"

    progress: Progress
    values: list
    best: list


def _with_history(gen):
    """Wrap a solver generator: yield a :class:`Charted` for each of the solver's progress
    records, and any other record (a log's reading, a stage of a search) as it is.

    The worker forwards only the latest record to the window, so the records carry the
    whole history (lists that only grow; the window reads a prefix of them).
    """
    values, best = [], []
    while True:
        try:
            p = next(gen)
        except StopIteration as stop:
            return stop.value
        if not isinstance(p, Progress):
            yield p
            continue
        if p.ended:  # not an iteration: the bar and the text, no point on the curve
            yield Charted(p, values, best)
            continue
        values.append(p.value)
        best.append(p.best_value)
        yield Charted(p, values, best)


def _scan(paths, cancel):
    out = []
    for i, p in enumerate(paths):
        if cancel.is_set():
            break
        try:
            occ = yield from read_log_steps(p, None, index=i, files=len(paths), cache=SampleCache())
        except CamplanError as e:
            out.append(f"{Path(p).name}: {e}")
            continue
        out.append(occ.summary)
    return out


def _cores() -> int:
    """Logs read at once by the window's jobs: the machine's cores."""
    import os

    return max(1, os.cpu_count() or 1)
