"""The window's files: new, open, save (with the distribution), exports, recent files and
settings, and the questions asked before discarding work."""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

from PySide6.QtWidgets import (
    QFileDialog,
    QMessageBox,
)

from camplan.core import Distribution, usecases
from camplan.core.errors import CamplanError
from camplan.core.io.layout import Layout
from camplan.core.model.field import DEFAULT_PRESET, venue
from camplan.core.plan import DistributionMissing
from camplan.gui.crew_sheet import export_crew_sheet

if TYPE_CHECKING:
    from camplan.gui.window import MainWindow

MAX_RECENT = 8
#: The plan a first start opens, and File > New: the default venue's template, the plan
#: the command line starts on without --preset or --plan.
DEFAULT_TEMPLATE = venue(DEFAULT_PRESET).template


class PlanFiles:
    """The window's files: an object the window owns (``window.files``), acting on the
    window's document and asking through its prompts or dialogs."""

    def __init__(self, win: MainWindow):
        self.win = win

    # -- files -------------------------------------------------------------------------------
    def confirm_discard(self) -> bool:
        """True when the current plan may be replaced: saved, or the user says so."""
        if not self.win.doc.is_dirty():
            return True
        if self.win.prompts is not None:
            choice = self.win.prompts.discard()
            return self.save_layout() if choice == "save" else choice == "discard"
        answer = QMessageBox.question(
            self.win,
            "camplan",
            "The plan has unsaved changes. Save them first?",
            QMessageBox.StandardButton.Save
            | QMessageBox.StandardButton.Discard
            | QMessageBox.StandardButton.Cancel,
            QMessageBox.StandardButton.Save,
        )
        if answer == QMessageBox.StandardButton.Save:
            return self.save_layout()
        return answer == QMessageBox.StandardButton.Discard

    def new_plan(self) -> None:
        """File > New: the default template (SSL Division A)."""
        self.new_from_template(DEFAULT_TEMPLATE)

    def new_from_template(self, key: str) -> bool:
        """File > New from template: start an unsaved plan from ``key``."""
        if not self.confirm_discard():
            return False
        try:
            layout = usecases.from_template(key)
        except CamplanError as e:
            self.win.show_error(str(e))
            return False
        self.win.doc.open_layout(layout)
        self.win.doc.path = None
        self.show_plan_options(count_only=True)
        self.win._title()
        return True

    def import_settings_dialog(self) -> None:
        """File > Import ssl-vision settings: a venue's calibrated cameras as a new plan."""
        if not self.confirm_discard():
            return
        path, _ = QFileDialog.getOpenFileName(
            self.win, "Import ssl-vision settings", self._folder("settings"),
            "ssl-vision settings (*.xml);;All (*)")  # fmt: skip
        if path:
            self.import_settings(path)

    def import_settings(self, path: str, uncalibrated: bool = False) -> bool:
        """Start an unsaved plan on the cameras ssl-vision's settings file ``path`` holds
        (as ``camplan evaluate --cameras-from-ssl-vision`` scores them: the file's field,
        the plan's distribution where it fits that field, else a uniform one, said); the
        cameras left out and the file's warnings are said in one message. A file that
        cannot be read leaves the current plan as it was."""
        current = self.win.doc.scenario.distribution
        dist = None if current.source == "uniform" else current
        notes: list = []
        try:
            try:
                layout, said, warns = usecases.settings_layout(
                    path, distribution=dist, uncalibrated=uncalibrated, image_hint=""
                )
            except CamplanError:
                if dist is None:
                    raise
                layout, said, warns = usecases.settings_layout(
                    path, uncalibrated=uncalibrated, image_hint=""
                )
                notes.append(f"the robot distribution ({dist.source}) does not fit the file's "
                             "field: scored on a uniform distribution")  # fmt: skip
        except CamplanError as e:
            self.win.show_error(str(e))
            return False
        self._remember_folder("settings", path)
        self.win.doc.open_layout(layout)
        self.win.doc.path = None
        self.show_plan_options(count_only=True)
        self.win._title()
        notes = said + [f"warning: {w}" for w in warns] + notes
        self.win.import_notes = notes
        n = len(layout.ids)
        head = (f"Imported {n} camera{'s' if n != 1 else ''} of {path} (ssl-vision ids "
                + ", ".join(str(i) for i in layout.ids) + ")")  # fmt: skip
        if notes:
            self.win.show_error(head + ":\n" + "\n".join(notes))
        else:
            self.win.statusBar().showMessage(head, 15000)
        return True

    def last_plan(self) -> str | None:
        """The plan file last opened or saved, if it is still there."""
        v = self.win.settings.value("plan/last")
        return str(v) if v and Path(str(v)).is_file() else None

    def open_layout_dialog(self) -> None:
        if not self.confirm_discard():
            return
        path, _ = QFileDialog.getOpenFileName(
            self.win, "Open layout", self._folder("layout"), "Layouts (*.json);;All (*)"
        )
        if path:
            self.open_layout_file(path)

    def ask_distribution(self, error) -> tuple[str, str | None]:
        """A plan's distribution is missing: ("file", path), ("uniform", None) or
        ("cancel", None)."""
        if self.win.prompts is not None:
            return self.win.prompts.distribution(error)
        text = error.window_text() if isinstance(error, DistributionMissing) else str(error)
        box = QMessageBox(QMessageBox.Icon.Warning, "camplan", text, parent=self.win)
        choose = box.addButton("Choose the file…", QMessageBox.ButtonRole.AcceptRole)
        uniform = box.addButton("Use a uniform distribution", QMessageBox.ButtonRole.ActionRole)
        box.addButton(QMessageBox.StandardButton.Cancel)
        box.exec()
        if box.clickedButton() is choose:
            path, _ = QFileDialog.getOpenFileName(
                self.win, "Distribution", self._folder("distribution"), "Distributions (*.npz)"
            )
            return ("file", path) if path else ("cancel", None)
        if box.clickedButton() is uniform:
            return ("uniform", None)
        return ("cancel", None)

    def open_layout_file(self, path: str, quiet: bool = False) -> bool:
        """Open a plan; a file that cannot be read gets a message (``quiet``: none, for
        start-up) and the current plan is untouched."""
        from camplan.core.plan import DistributionMissing

        dist, uniform, asked = None, False, None
        while True:
            try:
                layout = Layout.load(path, distribution=dist, uniform=uniform)
                break
            except DistributionMissing as e:
                if quiet:
                    self.win.last_error = str(e)
                    return False
                kind, dpath = self.ask_distribution(e)
                asked = e
                if kind == "cancel":
                    return False
                uniform = kind == "uniform"
                if dpath:
                    try:
                        dist = Distribution.load(dpath)
                    except CamplanError as e2:
                        self.win.show_error(str(e2))
                        return False
            except CamplanError as e:
                if quiet:
                    self.win.last_error = str(e)
                else:
                    self.win.show_error(str(e))  # the current work is untouched
                return False
            except (RecursionError, MemoryError, ValueError) as e:
                self.win.last_error = f"{path}: cannot be read ({type(e).__name__})"
                if not quiet:
                    self.win.show_error(self.win.last_error)
                return False
        self._remember_folder("layout", path)
        self.win.doc.open_layout(layout, path)
        if asked is not None:  # scored on another distribution than the file names: unsaved
            self.win.doc.undo_stack.resetClean()
            d = layout.scenario.distribution
            if dist is not None and asked.sha256 and d.sha256 != asked.sha256:
                self.win.show_error(
                    f"The distribution chosen, {dist.source}, is not the one the plan was made "
                    f"with: its grid differs (sha256 {d.sha256[:12]}..., the plan's "
                    f"{asked.sha256[:12]}...). The plan is scored on it and marked unsaved."
                )
            else:
                self.win.statusBar().showMessage(
                    "The plan is scored on "
                    + ("a uniform distribution" if dist is None else dist.source)
                    + " instead of the one it names: marked unsaved.", 15000)  # fmt: skip
        self.show_plan_options()
        self._add_recent(path)
        self.win.settings.setValue("plan/last", str(Path(path).resolve()))
        self.win._title()
        for w in layout.extra.get("warnings", []):
            self.win.statusBar().showMessage(w, 8000)
        return True

    def show_plan_options(self, count_only: bool = False) -> None:
        """The Optimise panel takes the plan's camera count, seed and restarts (a template
        gives only its count: the user's own solver settings stay)."""
        plan = self.win.doc.plan
        self.win.optimise.n.setValue(max(1, plan.n_cameras))
        # another plan: the last optimise's chart and lines were of the plan before
        if self.win.worker is None:
            self.win.optimise.reset_plot()
            self.win.optimise.progress.setValue(0)
            self.win.optimise.best.setText("Best objective: –")
        if count_only:
            return
        self.win.optimise.seed.setValue(plan.options.seed)
        self.win.optimise.restarts.setValue(plan.options.restarts)

    def save_layout(self) -> bool:
        if not self.win.doc.path:
            return self.save_layout_as()
        return self.save_layout_to(self.win.doc.path)

    def save_layout_as(self) -> bool:
        path, _ = QFileDialog.getSaveFileName(
            self.win, "Save layout", self._folder("layout"), "Layouts (*.json)"
        )
        return bool(path) and self.save_layout_to(path)

    def ask_save_distribution(self, suggested: str) -> bool:
        """The distribution was built here and is in no file: save it beside the plan?"""
        if self.win.prompts is not None:
            return self.win.prompts.save_distribution(suggested)
        answer = QMessageBox.question(
            self.win,
            "camplan",
            "The plan's robot distribution was built in this window and is not saved. "
            f"Save it beside the plan as {Path(suggested).name}? (Without it the plan "
            "cannot be scored again.)",
            QMessageBox.StandardButton.Yes | QMessageBox.StandardButton.No,
            QMessageBox.StandardButton.Yes,
        )
        return answer == QMessageBox.StandardButton.Yes

    def writes_over_input(self, path: str, writes: str) -> bool:
        """Whether writing ``path`` (``writes``: "layout", "distribution" or "export")
        would replace a file the plan is read from: the open plan (but for saving the
        layout), its robot distribution (but for saving the distribution), the logs. If
        so it says so, and the caller writes nothing: camplan never writes over an input."""
        d = self.win.doc
        inputs = []
        if writes != "layout" and d.path:
            inputs.append((d.path, "the open plan"))
        if writes != "distribution" and d.plan.distribution_file:
            inputs.append((d.plan.distribution_file, "the plan's robot distribution"))
        inputs += [(p, "a log the distribution is built from") for p in self.win.log_paths]
        inputs += [(p, "a log of the replay") for p in self.win.replay_logs]
        real = os.path.realpath(path)
        for f, what in inputs:
            if os.path.realpath(f) == real:
                self.win.show_error(
                    f"{path} is {what}: camplan never writes over an input. Choose another file."
                )
                return True
        return False

    def save_layout_to(self, path: str) -> bool:
        d = self.win.doc
        if self.writes_over_input(path, "layout"):
            return False
        if d.scenario.distribution.source != "uniform" and d.plan.distribution_file is None:
            beside = str(Path(path).with_suffix("")) + ".distribution.npz"
            if d.scenario.distribution.meta.get("asked_to_save") is None:
                d.scenario.distribution.meta["asked_to_save"] = True  # asked once
                if self.ask_save_distribution(beside) and not self.win.jobs.save_distribution_to(
                    beside
                ):
                    return False
        try:
            layout = d.layout()
            if not layout.feasible:
                self.win.statusBar().showMessage(
                    "Saved with constraints not met: " + "; ".join(layout.violations), 8000
                )
            layout.save(path)
        except (CamplanError, OSError, ValueError) as e:
            self.win.show_error(f"{path}: could not save ({e})")
            return False
        d.path = path
        d.undo_stack.setClean()
        self.win.settings.setValue("plan/last", str(Path(path).resolve()))
        self._remember_folder("layout", path)
        self._add_recent(path)
        self.win._title()
        if layout.feasible:
            self.win.statusBar().showMessage(f"Saved {path}", 4000)
        return True

    def export_csv_dialog(self) -> None:
        path, _ = QFileDialog.getSaveFileName(
            self.win, "Export CSV", self._folder("export"), "CSV (*.csv)"
        )
        if path:
            self._export(lambda: self.win.doc.layout().save_csv(path), path)

    def export_sheet_dialog(self) -> None:
        path, _ = QFileDialog.getSaveFileName(
            self.win, "Export crew sheet", self._folder("export"), "PDF (*.pdf);;PNG (*.png)"
        )
        if path:
            self._export(lambda: self.export_sheet(path), path)

    def export_sheet(self, path: str) -> None:
        title = (
            f"camplan: {len(self.win.doc.cameras)} cameras over {self.win.doc.scenario.field.name}"
        )
        export_crew_sheet(self.win.doc.layout(), path, title)

    def export_view_dialog(self) -> None:
        path, _ = QFileDialog.getSaveFileName(
            self.win, "Export field view", self._folder("export"), "PNG (*.png)"
        )
        if path:
            self._export(lambda: self.export_view(path), path)

    def export_view(self, path: str) -> None:
        from camplan.gui.images import write_image

        write_image(self.win.view.grab(), path)

    def _export(self, fn, path) -> None:
        if self.writes_over_input(path, "export"):
            return
        try:
            fn()
        except (CamplanError, OSError) as e:
            self.win.show_error(f"{path}: {e}")
            return
        self._remember_folder("export", path)
        self.win.statusBar().showMessage(f"Wrote {path}", 4000)

    # -- settings ----------------------------------------------------------------------------
    def _folder(self, kind: str) -> str:
        return str(self.win.settings.value(f"folders/{kind}", str(Path.home())))

    def _remember_folder(self, kind: str, path: str) -> None:
        self.win.settings.setValue(f"folders/{kind}", str(Path(path).parent))

    def recent_files(self) -> list:
        v = self.win.settings.value("recent", [])
        if isinstance(v, str):  # QSettings gives one entry back as a plain string
            return [v]
        return [str(p) for p in v] if isinstance(v, (list, tuple)) else []

    def _add_recent(self, path: str) -> None:
        path = str(Path(path).resolve())
        recent = [p for p in self.recent_files() if p != path]
        self.win.settings.setValue("recent", [path, *recent][:MAX_RECENT])
        self.fill_recent()

    def fill_recent(self) -> None:
        self.win.recent_menu.clear()
        for p in self.recent_files():
            a = self.win.recent_menu.addAction(p)
            a.triggered.connect(lambda _=False, p=p: self.open_layout_file(p))
        self.win.recent_menu.setEnabled(bool(self.recent_files()))

    def save_params(self) -> None:
        s = self.win.settings
        s.setValue("params/cameras", self.win.optimise.n.value())
        s.setValue("params/restarts", self.win.optimise.restarts.value())
        s.setValue("params/seed", self.win.optimise.seed.value())

    def restore_settings(self) -> None:
        s = self.win.settings
        geo = s.value("window/geometry")
        if geo is not None:
            self.win.restoreGeometry(geo)
        else:
            self.win.fit_screen()  # a first start: a size from the screen it opens on
        state = s.value("window/state")
        if state is not None:
            self.win.restoreState(state)
        for key, widget in (
            ("cameras", self.win.optimise.n),
            ("restarts", self.win.optimise.restarts),
            ("seed", self.win.optimise.seed),
        ):
            v = s.value(f"params/{key}")
            if v is not None:
                try:
                    widget.setValue(int(v))
                except (TypeError, ValueError):
                    pass
        self.fill_recent()


class ScriptedPrompts:
    """Answers the window's questions without dialogs (headless runs, tests); records them.

    ``discard``: "save", "discard" or "cancel"; ``distribution``: ("file", path),
    ("uniform", None) or ("cancel", None); ``save_distribution``: True or False;
    ``apply_worse``: apply a layout optimised on the replay that replays worse than the
    plan's own (True) or keep the plan's (False).
    """

    def __init__(self, discard="discard", distribution=("cancel", None), save_distribution=True,
                 apply_worse=True):  # fmt: skip
        self.answers = {
            "discard": discard,
            "distribution": distribution,
            "save_distribution": save_distribution,
            "apply_worse": apply_worse,
        }
        self.asked: list = []

    def discard(self):
        self.asked.append(("discard", None))
        return self.answers["discard"]

    def distribution(self, error):
        self.asked.append(("distribution", str(error)))
        return self.answers["distribution"]

    def save_distribution(self, path):
        self.asked.append(("save_distribution", path))
        return self.answers["save_distribution"]

    def apply_worse(self, text):
        self.asked.append(("apply_worse", text))
        return self.answers["apply_worse"]
