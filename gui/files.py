"""The window's files: new, open, save (with the distribution), exports, recent files and
settings, and the questions asked before discarding work."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

from PySide6.QtCore import QObject, QSettings, Signal
from PySide6.QtWidgets import QFileDialog, QMenu, QMessageBox, QWidget

from camplan.core import Distribution
from camplan.core.app import usecases
from camplan.core.errors import CamplanError
from camplan.core.io.layout import Layout
from camplan.core.model.field import DEFAULT_PRESET, venue
from camplan.core.plan import DistributionMissing
from camplan.gui.crew_sheet import export_crew_sheet
from camplan.gui.document import Document
from camplan.gui.messages import Messages
from camplan.gui.panels import OptimizePanel

MAX_RECENT = 8
#: The plan a first start opens, and File > New: the default venue's template, the plan
#: the command line starts on without --preset or --plan.
DEFAULT_TEMPLATE = venue(DEFAULT_PRESET).template


class PlanFiles(QObject):
    """The window's files and their dialogs: an object the window owns (``window.files``),
    acting on the document and asking through ``messages``' prompts or dialogs (parented
    to ``parent``); ``settings`` keeps the folders, the recent files and the Optimise
    panel's settings; ``grab_view`` gives the field view's picture for its export.

    Signals
    -------
    sigPathChanged() : the plan's file changed (opened, saved, a new plan): the title.
    sigPlanOpened(bool) : another plan is open (True: a template's or an import's, which
        gives only its camera count).
    """

    sigPathChanged = Signal()
    sigPlanOpened = Signal(bool)

    def __init__(self, doc: Document, messages: Messages, settings: QSettings,
                 parent: QWidget, optimise: OptimizePanel, recent_menu: QMenu | None = None,
                 grab_view: Callable | None = None):  # fmt: skip
        super().__init__(parent)
        self.doc = doc
        self.messages = messages
        self.settings = settings
        self.dialog_parent = parent
        self.optimize = optimise
        self.recent_menu = recent_menu
        self.grab_view = grab_view
        #: the logs the window reads, as (path, what it is): never written over
        self.log_inputs: Callable[[], list] = lambda: []
        self.import_notes: list = []  # what the last import of ssl-vision settings said

    # -- files -------------------------------------------------------------------------------
    def confirm_discard(self) -> bool:
        """True when the current plan may be replaced: saved, or the user says so."""
        if not self.doc.is_dirty():
            return True
        if self.messages.prompts is not None:
            choice = self.messages.prompts.discard()
            return self.save_layout() if choice == "save" else choice == "discard"
        answer = QMessageBox.question(
            self.dialog_parent,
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
            self.messages.error(str(e))
            return False
        self.doc.open_layout(layout)
        self.doc.path = None
        self.show_plan_options(count_only=True)
        self.sigPathChanged.emit()
        return True

    def import_settings_dialog(self) -> None:
        """File > Import ssl-vision settings: a venue's calibrated cameras as a new plan."""
        if not self.confirm_discard():
            return
        path, _ = QFileDialog.getOpenFileName(
            self.dialog_parent, "Import ssl-vision settings", self._folder("settings"),
            "ssl-vision settings (*.xml);;All (*)")  # fmt: skip
        if path:
            self.import_settings(path)

    def import_settings(self, path: str, uncalibrated: bool = False) -> bool:
        """Start an unsaved plan on the cameras ssl-vision's settings file ``path`` holds
        (as ``camplan evaluate --cameras-from-ssl-vision`` scores them: the file's field,
        the plan's distribution where it fits that field, else a uniform one, said); the
        cameras left out and the file's warnings are said in one message. A file that
        cannot be read leaves the current plan as it was."""
        current = self.doc.scenario.distribution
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
            self.messages.error(str(e))
            return False
        self._remember_folder("settings", path)
        self.doc.open_layout(layout)
        self.doc.path = None
        self.show_plan_options(count_only=True)
        self.sigPathChanged.emit()
        notes = said + [f"warning: {w}" for w in warns] + notes
        self.import_notes = notes
        n = len(layout.ids)
        head = (f"Imported {n} camera{'s' if n != 1 else ''} of {path} (ssl-vision ids "
                + ", ".join(str(i) for i in layout.ids) + ")")  # fmt: skip
        if notes:
            self.messages.error(head + ":\n" + "\n".join(notes))
        else:
            self.messages.note(head, 15000)
        return True

    def last_plan(self) -> str | None:
        """The plan file last opened or saved, if it is still there."""
        v = self.settings.value("plan/last")
        return str(v) if v and Path(str(v)).is_file() else None

    def open_layout_dialog(self) -> None:
        if not self.confirm_discard():
            return
        path, _ = QFileDialog.getOpenFileName(
            self.dialog_parent, "Open layout", self._folder("layout"), "Layouts (*.json);;All (*)"
        )
        if path:
            self.open_layout_file(path)

    def ask_distribution(self, error) -> tuple[str, str | None]:
        """A plan's distribution is missing: ("file", path), ("uniform", None) or
        ("cancel", None)."""
        if self.messages.prompts is not None:
            return self.messages.prompts.distribution(error)
        text = error.window_text() if isinstance(error, DistributionMissing) else str(error)
        box = QMessageBox(QMessageBox.Icon.Warning, "camplan", text, parent=self.dialog_parent)
        choose = box.addButton("Choose the file…", QMessageBox.ButtonRole.AcceptRole)
        uniform = box.addButton("Use a uniform distribution", QMessageBox.ButtonRole.ActionRole)
        box.addButton(QMessageBox.StandardButton.Cancel)
        box.exec()
        if box.clickedButton() is choose:
            path, _ = QFileDialog.getOpenFileName(
                self.dialog_parent, "Distribution", self._folder("distribution"),
                "Distributions (*.npz)")  # fmt: skip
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
                    self.messages.failed_quietly(str(e))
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
                        self.messages.error(str(e2))
                        return False
            except CamplanError as e:
                if quiet:
                    self.messages.failed_quietly(str(e))
                else:
                    self.messages.error(str(e))  # the current work is untouched
                return False
            except (RecursionError, MemoryError, ValueError) as e:
                said = f"{path}: cannot be read ({type(e).__name__})"
                if quiet:
                    self.messages.failed_quietly(said)
                else:
                    self.messages.error(said)
                return False
        self._remember_folder("layout", path)
        self.doc.open_layout(layout, path)
        if asked is not None:  # scored on another distribution than the file names: unsaved
            self.doc.undo_stack.resetClean()
            d = layout.scenario.distribution
            if dist is not None and asked.sha256 and d.sha256 != asked.sha256:
                self.messages.error(
                    f"The distribution chosen, {dist.source}, is not the one the plan was made "
                    f"with: its grid differs (sha256 {d.sha256[:12]}..., the plan's "
                    f"{asked.sha256[:12]}...). The plan is scored on it and marked unsaved."
                )
            else:
                self.messages.note(
                    "The plan is scored on "
                    + ("a uniform distribution" if dist is None else dist.source)
                    + " instead of the one it names: marked unsaved.", 15000)  # fmt: skip
        self.show_plan_options()
        self._add_recent(path)
        self.settings.setValue("plan/last", str(Path(path).resolve()))
        self.sigPathChanged.emit()
        for w in layout.extra.get("warnings", []):
            self.messages.note(w, 8000)
        return True

    def show_plan_options(self, count_only: bool = False) -> None:
        """Say that another plan is open (``count_only``: a template's or an import's, whose
        camera count alone the Optimise panel takes: the user's own solver settings stay)."""
        self.sigPlanOpened.emit(count_only)

    def save_layout(self) -> bool:
        if not self.doc.path:
            return self.save_layout_as()
        return self.save_layout_to(self.doc.path)

    def save_layout_as(self) -> bool:
        path, _ = QFileDialog.getSaveFileName(
            self.dialog_parent, "Save layout", self._folder("layout"), "Layouts (*.json)"
        )
        return bool(path) and self.save_layout_to(path)

    def ask_save_distribution(self, suggested: str) -> bool:
        """The distribution was built here and is in no file: save it beside the plan?"""
        if self.messages.prompts is not None:
            return self.messages.prompts.save_distribution(suggested)
        answer = QMessageBox.question(
            self.dialog_parent,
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
        d = self.doc
        inputs = []
        if writes != "layout" and d.path:
            inputs.append((d.path, "the open plan"))
        if writes != "distribution" and d.plan.distribution_file:
            inputs.append((d.plan.distribution_file, "the plan's robot distribution"))
        inputs += self.log_inputs()
        real = os.path.realpath(path)
        for f, what in inputs:
            if os.path.realpath(f) == real:
                self.messages.error(
                    f"{path} is {what}: camplan never writes over an input. Choose another file."
                )
                return True
        return False

    def save_layout_to(self, path: str) -> bool:
        d = self.doc
        if self.writes_over_input(path, "layout"):
            return False
        if d.scenario.distribution.source != "uniform" and d.plan.distribution_file is None:
            beside = str(Path(path).with_suffix("")) + ".distribution.npz"
            if d.scenario.distribution.meta.get("asked_to_save") is None:
                d.scenario.distribution.meta["asked_to_save"] = True  # asked once
                if self.ask_save_distribution(beside) and not self.save_distribution_to(beside):
                    return False
        try:
            layout = d.layout()
            if not layout.feasible:
                self.messages.note(
                    "Saved with constraints not met: " + "; ".join(layout.violations), 8000
                )
            layout.save(path)
        except (CamplanError, OSError, ValueError) as e:
            self.messages.error(f"{path}: could not save ({e})")
            return False
        d.path = path
        d.undo_stack.setClean()
        self.settings.setValue("plan/last", str(Path(path).resolve()))
        self._remember_folder("layout", path)
        self._add_recent(path)
        self.sigPathChanged.emit()
        if layout.feasible:
            self.messages.note(f"Saved {path}", 4000)
        return True

    def export_csv_dialog(self) -> None:
        path, _ = QFileDialog.getSaveFileName(
            self.dialog_parent, "Export CSV", self._folder("export"), "CSV (*.csv)"
        )
        if path:
            self._export(lambda: self.doc.layout().save_csv(path), path)

    def export_sheet_dialog(self) -> None:
        path, _ = QFileDialog.getSaveFileName(
            self.dialog_parent, "Export crew sheet", self._folder("export"),
            "PDF (*.pdf);;PNG (*.png)")  # fmt: skip
        if path:
            self._export(lambda: self.export_sheet(path), path)

    def export_sheet(self, path: str) -> None:
        title = f"camplan: {len(self.doc.cameras)} cameras over {self.doc.scenario.field.name}"
        export_crew_sheet(self.doc.layout(), path, title)

    def export_view_dialog(self) -> None:
        path, _ = QFileDialog.getSaveFileName(
            self.dialog_parent, "Export field view", self._folder("export"), "PNG (*.png)"
        )
        if path:
            self._export(lambda: self.export_view(path), path)

    def export_view(self, path: str) -> None:
        from camplan.gui.images import write_image

        if self.grab_view is None:
            raise CamplanError("no field view to export")
        write_image(self.grab_view(), path)

    def _export(self, fn, path) -> None:
        if self.writes_over_input(path, "export"):
            return
        try:
            fn()
        except (CamplanError, OSError) as e:
            self.messages.error(f"{path}: {e}")
            return
        self._remember_folder("export", path)
        self.messages.note(f"Wrote {path}", 4000)

    # -- settings ----------------------------------------------------------------------------
    def _folder(self, kind: str) -> str:
        return str(self.settings.value(f"folders/{kind}", str(Path.home())))

    def _remember_folder(self, kind: str, path: str) -> None:
        self.settings.setValue(f"folders/{kind}", str(Path(path).parent))

    def recent_files(self) -> list:
        v = self.settings.value("recent", [])
        if isinstance(v, str):  # QSettings gives one entry back as a plain string
            return [v]
        return [str(p) for p in v] if isinstance(v, (list, tuple)) else []

    def _add_recent(self, path: str) -> None:
        path = str(Path(path).resolve())
        recent = [p for p in self.recent_files() if p != path]
        self.settings.setValue("recent", [path, *recent][:MAX_RECENT])
        self.fill_recent()

    def fill_recent(self) -> None:
        menu = self.recent_menu
        if menu is None:
            return
        menu.clear()
        for p in self.recent_files():
            a = menu.addAction(p)
            a.triggered.connect(lambda _=False, p=p: self.open_layout_file(p))
        menu.setEnabled(bool(self.recent_files()))

    def save_params(self) -> None:
        s = self.settings
        n, seed, restarts = self.optimize.asked()
        s.setValue("params/cameras", n)
        s.setValue("params/restarts", restarts)
        s.setValue("params/seed", seed)

    def restore_params(self) -> None:
        """The Optimise panel's settings and the recent files, as the last session left them."""
        got = {}
        for key in ("cameras", "restarts", "seed"):
            v = self.settings.value(f"params/{key}")
            if v is not None:
                try:
                    got[key] = int(v)
                except (TypeError, ValueError):
                    pass
        n, seed, restarts = self.optimize.asked()
        self.optimize.take_options(got.get("cameras", n), got.get("seed", seed),
                                   got.get("restarts", restarts))  # fmt: skip
        self.fill_recent()

    # -- the robot distribution's files and the logs -----------------------------------------
    def ask_logs(self, title: str) -> list:
        """Logs chosen in a dialog (none: cancelled)."""
        paths, _ = QFileDialog.getOpenFileNames(
            self.dialog_parent, title, self._folder("logs"),
            "SSL logs (*.log *.log.gz *.gz);;All (*)")  # fmt: skip
        if paths:
            self._remember_folder("logs", paths[0])
        return list(paths)

    def load_grid_dialog(self) -> None:
        path, _ = QFileDialog.getOpenFileName(
            self.dialog_parent, "Distribution", self._folder("distribution"),
            "Distributions (*.npz *.csv);;All (*)")  # fmt: skip
        if path:
            self._remember_folder("distribution", path)
            self.load_distribution_file(path)

    def load_distribution_file(self, path: str) -> bool:
        """The plan's distribution from a grid (.npz) or from a CSV of robot positions."""
        try:
            if path.lower().endswith(".csv"):
                from camplan.core.solver import run

                result = run(usecases.distribution_steps([path], self.doc.plan))
                self.doc.set_distribution(result.distribution)
            else:
                self.doc.set_distribution(Distribution.load(path), path)
        except CamplanError as e:
            self.messages.error(str(e))
            return False
        return True

    def save_distribution_dialog(self) -> bool:
        if self.doc.scenario.distribution.source == "uniform":
            self.messages.error("the plan's distribution is uniform: there is no grid to save")
            return False
        path, _ = QFileDialog.getSaveFileName(
            self.dialog_parent, "Save distribution", self._folder("distribution"),
            "Distributions (*.npz)")  # fmt: skip
        return bool(path) and self.save_distribution_to(path)

    def save_distribution_to(self, path: str) -> bool:
        """Write the plan's distribution grid; the plan then refers to that file."""
        if self.writes_over_input(path, "distribution"):
            return False
        try:
            self.doc.scenario.distribution.save(path)
        except (CamplanError, OSError) as e:
            self.messages.error(f"{path}: could not save ({e})")
            return False
        self.doc.mark_distribution_saved(path)
        self._remember_folder("distribution", path)
        self.messages.note(f"Saved {path}", 4000)
        return True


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
