"""camplan's main window: the field view in the middle, panels around it."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from PySide6.QtCore import QSettings, Qt
from PySide6.QtGui import QAction, QKeySequence
from PySide6.QtWidgets import (
    QComboBox,
    QDockWidget,
    QFrame,
    QHBoxLayout,
    QLabel,
    QMainWindow,
    QMessageBox,
    QScrollArea,
    QStyle,
    QTabWidget,
    QVBoxLayout,
    QWidget,
)

from camplan.core import __version__, usecases
from camplan.core.vision.views import risk_map_views
from camplan.core.words import Headline, mm
from camplan.gui.collector import MainThreadCollection
from camplan.gui.document import Document
from camplan.gui.field_view import FieldView
from camplan.gui.files import PlanFiles, ScriptedPrompts  # noqa: F401 (ScriptedPrompts: public)
from camplan.gui.jobs import WindowJobs
from camplan.gui.layers import LAYERS, FieldLayers
from camplan.gui.panels import (
    CamerasPanel,
    DistributionPanel,
    FailuresPanel,
    FieldPanel,
    ModelPanel,
    MountPanel,
    OptimisePanel,
    ReplayPanel,
    SweepPanel,
)
from camplan.gui.panels._widgets import ElidedLabel
from camplan.gui.worker import Worker


class MainWindow(QMainWindow):
    """The field in the middle, the plan's panels around it; the document holds the plan."""

    def __init__(self, settings: QSettings | None = None):
        super().__init__()
        # Cycles are collected in this thread only while the window is open: a Qt object
        # freed by the collector in a job's thread deadlocks (gui/collector.py).
        self._collection: MainThreadCollection | None = MainThreadCollection.shared()
        self._collection.hold()
        self.settings = settings or QSettings("camplan", "camplan")
        self.doc = Document(self)
        self.files = PlanFiles(self)  # new, open, save, exports, recent files, settings
        self.jobs = WindowJobs(self)  # optimise, sweep, replay, logs, distributions, failures
        self.worker: Worker | None = None
        self.job: str | None = None
        self.last_error: str | None = None
        self.import_notes: list = []  # what the last import of ssl-vision settings said
        self.log_paths: list = []
        self._preview = None
        self._drag_token = 0
        self.last_preview = None  # (cameras, E''') of the last drag picture from the background
        self.setWindowTitle("camplan")
        # Answers to the questions the window asks (unsaved changes, a missing distribution);
        # None: ask with dialogs. Scripts and tests give an object with discard(),
        # distribution(error) and save_distribution(path).
        self.prompts = None
        self.error_log: list = []  # every message shown, oldest first
        self._error_box: QMessageBox | None = None  # the message box open, if any
        self._error_shown = 0

        # centre: the header (the objective, E''', coverage) on a line of its own, a strip
        # with the layer choice, then the field
        centre = QWidget()
        v = QVBoxLayout(centre)
        v.setContentsMargins(4, 4, 4, 4)
        self.value_label = ElidedLabel(lines=2)  # a second line before anything is cut
        f = self.value_label.font()
        f.setPointSizeF(f.pointSizeF() * 1.2)
        f.setBold(True)
        self.value_label.setFont(f)
        v.addWidget(self.value_label)
        strip = QHBoxLayout()
        strip.addWidget(QLabel("Show"))
        self.layer = QComboBox()
        self.layer.addItems(LAYERS)
        strip.addWidget(self.layer)
        strip.addStretch(1)
        v.addLayout(strip)
        self.view = FieldView()
        v.addWidget(self.view, 1)
        self.layers = FieldLayers(self.doc, self.view, self.layer)
        self.setCentralWidget(centre)

        # panels
        self.optimise = OptimisePanel()
        self.distribution = DistributionPanel(self.doc)
        self.field_panel = FieldPanel(self.doc)
        self.model_panel = ModelPanel(self.doc)
        self.mount = MountPanel(self.doc)
        self._placing: tuple[str, Any] | None = None
        self.cameras = CamerasPanel(self.doc)
        self.sweep = SweepPanel()
        self.replay_panel = ReplayPanel()
        self.failures_panel = FailuresPanel()
        self.last_failures: tuple | None = None  # (plan, rows) of the last failures scored
        self.last_tolerance: tuple | None = None  # (plan, Tolerance) of the last check
        self.failure_shown: tuple | None = None  # (index, plan without that camera, report)
        self.replay_logs: list = []
        self.last_replay = None
        self.last_replay_choice = None  # the last optimise on the replay (ReplayChoice)
        self.last_replay_warnings: list = []  # what reading the replay's logs warned of
        self._solve_history: tuple | None = None  # the E''' chart's lists while solved
        self.last_result = None  # the last optimise's solver Result
        self.last_solved = None  # the last optimise's Solved (its layout and result)
        self.last_distribution_warnings: list = []  # what the last build warned of
        self._search_warnings: list = []  # what reading warned of, while the search runs
        tabs = QTabWidget()
        # Every panel scrolls, so that the window fits a 1280 x 720 screen.
        tabs.addTab(_scrolling(self.optimise), "Optimise")
        tabs.addTab(_scrolling(self.mount), "Lenses && mounting")
        tabs.addTab(_scrolling(self.distribution), "Distribution")
        tabs.addTab(_scrolling(self.field_panel), "Field")
        tabs.addTab(_scrolling(self.model_panel), "Model")
        self.side_tabs = tabs
        right = QDockWidget("Plan", self)
        right.setObjectName("plan")
        right.setWidget(tabs)
        right.setFeatures(
            QDockWidget.DockWidgetFeature.DockWidgetMovable
            | QDockWidget.DockWidgetFeature.DockWidgetFloatable
        )
        self.addDockWidget(Qt.DockWidgetArea.RightDockWidgetArea, right)
        bottom_tabs = QTabWidget()
        bottom_tabs.addTab(_scrolling(self.cameras), "Cameras")
        bottom_tabs.addTab(_scrolling(self.sweep), "Camera count")
        bottom_tabs.addTab(_scrolling(self.replay_panel), "Replay")
        bottom_tabs.addTab(_scrolling(self.failures_panel), "Failures")
        self.bottom_tabs = bottom_tabs
        bottom = QDockWidget("Cameras", self)
        bottom.setObjectName("cameras")
        bottom.setWidget(bottom_tabs)
        bottom.setFeatures(right.features())
        self.addDockWidget(Qt.DockWidgetArea.BottomDockWidgetArea, bottom)
        # The plan dock runs down to the window's bottom, the cameras dock under the field
        # only: at 1280 x 720 the trusses' list was below the fold of Lenses & mounting.
        self.setCorner(Qt.Corner.BottomRightCorner, Qt.DockWidgetArea.RightDockWidgetArea)
        # The plan dock shows all its tabs, and every panel at its narrowest whole (the
        # Lenses & mounting panel's coverage words were cut off on the right), with room
        # for a vertical scroll bar; the window never squeezes it below that.
        panels = (self.optimise, self.mount, self.distribution, self.field_panel,
                  self.model_panel)  # fmt: skip
        widest = max(pn.minimumSizeHint().width() for pn in panels)
        bar = self.style().pixelMetric(QStyle.PixelMetric.PM_ScrollBarExtent)
        right.setMinimumWidth(max(380, tabs.tabBar().sizeHint().width() + 12, widest + bar + 12))
        self.plan_dock, self.cameras_dock = right, bottom
        self.resizeDocks([right], [430], Qt.Orientation.Horizontal)
        self.resizeDocks([bottom], [200], Qt.Orientation.Vertical)
        self.view.setMinimumSize(320, 240)

        self.status_pos = QLabel()
        self.statusBar().addPermanentWidget(self.status_pos)
        self._make_menus()
        self._connect()
        self.files.restore_settings()
        self.on_scenario_changed()
        self.on_cameras_changed()

    # -- wiring ------------------------------------------------------------------------------
    def _make_menus(self) -> None:
        m = self.menuBar().addMenu("&File")

        def act(menu, text, slot, key=None):
            a = QAction(text, self)
            if key is not None:
                a.setShortcut(key)
            a.triggered.connect(slot)
            menu.addAction(a)
            return a

        act(m, "&New", self.files.new_plan, QKeySequence.StandardKey.New)
        act(m, "&Open layout…", self.files.open_layout_dialog, QKeySequence.StandardKey.Open)
        self.template_menu = m.addMenu("New from &template")
        self.template_menu.setToolTipsVisible(True)
        for t in usecases.templates():
            a = self.template_menu.addAction(t["name"])
            a.setToolTip(t["description"])
            a.triggered.connect(lambda _=False, k=t["key"]: self.files.new_from_template(k))
        self.recent_menu = m.addMenu("Open &recent")
        act(m, "&Import ssl-vision settings…", self.files.import_settings_dialog)
        m.addSeparator()
        act(m, "&Save layout", self.files.save_layout, QKeySequence.StandardKey.Save)
        act(m, "Save &distribution…", self.jobs.save_distribution_dialog)
        act(m, "Save layout &as…", self.files.save_layout_as, QKeySequence.StandardKey.SaveAs)
        act(m, "Export &CSV for the crew…", self.files.export_csv_dialog)
        act(m, "Export crew &sheet (PNG or PDF)…", self.files.export_sheet_dialog)
        act(m, "Export field &view as PNG…", self.files.export_view_dialog)
        m.addSeparator()
        act(m, "&Quit", self.close, QKeySequence.StandardKey.Quit)
        e = self.menuBar().addMenu("&Edit")
        undo = self.doc.undo_stack.createUndoAction(self, "&Undo")
        undo.setShortcut(QKeySequence.StandardKey.Undo)
        redo = self.doc.undo_stack.createRedoAction(self, "&Redo")
        redo.setShortcut(QKeySequence.StandardKey.Redo)
        e.addAction(undo)
        e.addAction(redo)
        pm = self.menuBar().addMenu("&Plan")
        self.act_optimise = act(pm, "&Optimise", self.jobs.start_optimise, QKeySequence("Ctrl+R"))
        self.act_cancel = act(
            pm, "&Cancel the running job", self.jobs.cancel_job, QKeySequence("Esc")
        )
        self.act_delete = act(
            pm,
            "&Delete the selected cameras",
            self.cameras._remove,
            QKeySequence.StandardKey.Delete,
        )
        self.act_fit = act(pm, "&Fit the field in view", self.view.fitField, QKeySequence("Ctrl+0"))
        self.act_cancel.setShortcutContext(Qt.ShortcutContext.WindowShortcut)
        h = self.menuBar().addMenu("&Help")
        act(h, "&About camplan", self.about)

    def _connect(self) -> None:
        d = self.doc
        d.sigScenarioChanged.connect(self.on_scenario_changed)
        d.sigCamerasChanged.connect(self.on_cameras_changed)
        d.sigValueChanged.connect(self.on_value_changed)
        d.sigScoreChanged.connect(self.on_score_changed)
        d.scorer().sigDone.connect(self._preview_done)
        d.sigPlanChanged.connect(self._title)
        d.undo_stack.cleanChanged.connect(self._title)
        self.layer.currentIndexChanged.connect(self.layers.refresh_layer)
        self.view.sigCameraDragged.connect(self.on_drag)
        self.view.sigCameraDropped.connect(self.on_drop)
        self.view.sigHover.connect(self.on_hover)
        self.optimise.sigOptimise.connect(self.jobs.start_optimise)
        self.optimise.sigCancel.connect(self.jobs.cancel_job)
        self.sweep.sigRun.connect(self.jobs.start_sweep)
        self.sweep.sigCancel.connect(self.jobs.cancel_job)
        self.sweep.sigApply.connect(self.jobs.apply_sweep_n)
        self.distribution.sigUniform.connect(lambda: self.doc.set_distribution(None))
        self.distribution.sigLoadLogs.connect(self.jobs.choose_logs_dialog)
        self.distribution.sigLoadGrid.connect(self.jobs.load_grid_dialog)
        self.distribution.sigBuild.connect(self.jobs.build_distribution)
        self.distribution.sigCancel.connect(self.jobs.cancel_job)
        self.replay_panel.sigChoose.connect(self.jobs.choose_replay_logs_dialog)
        self.replay_panel.sigRun.connect(self.jobs.start_replay)
        self.replay_panel.sigOptimise.connect(self.jobs.start_replay_optimise)
        self.replay_panel.sigCancel.connect(self.jobs.cancel_job)
        d.sigNote.connect(lambda text: self.statusBar().showMessage(text, 20000))
        self.failures_panel.sigRun.connect(self.jobs.start_failures)
        self.failures_panel.sigTolerance.connect(self.jobs.start_tolerance)
        self.failures_panel.sigShow.connect(self.show_failure)
        d.sigPlanChanged.connect(self._plan_changed_failures)
        for p in (self.field_panel, self.model_panel, self.cameras, self.mount, self.doc):
            p.sigError.connect(self.show_error)
        d.sigConstraintsChanged.connect(self.on_constraints_changed)
        self.mount.sigApplyOptics.connect(lambda o: self.doc.set_optics(o, text="Set lens"))
        self.mount.sigApplySelected.connect(self.apply_optics_to_selected)
        self.mount.sigPlace.connect(self.start_placing)
        self.cameras.table.itemSelectionChanged.connect(self.show_selected_optic)
        self.cameras.table.itemSelectionChanged.connect(
            lambda: self.view.setSelected(self.cameras.selected_rows())
        )
        self.view.sigCameraClicked.connect(lambda i: self.cameras.select_rows([i]))
        d.sigCamerasChanged.connect(self.jobs.clear_replay)
        d.sigCamerasChanged.connect(self.show_selected_optic)
        self.view.sigClicked.connect(self.on_field_clicked)

    # -- observing the document --------------------------------------------------------------
    def on_scenario_changed(self) -> None:
        self.view.setField(self.doc.scenario.field)
        self.layers.refresh_layer()

    def on_cameras_changed(self) -> None:
        d = self.doc
        self.view.setCameras(d.cameras, d.fixed, d.ids)
        self.view.setViolations(d.violating_cameras())
        self.layers.refresh_views()
        self.layers.refresh_layer()

    def on_score_changed(self) -> None:
        """A score computed in the background arrived: the pictures that depend on it."""
        self.view.setViolations(self.doc.violating_cameras())
        self.layers.refresh_views()
        self.layers.refresh_layer()

    def _plan_changed_failures(self) -> None:
        """A changed plan: the failure table and a failure shown no longer describe it."""
        self.failures_panel.clear()
        self.last_failures = None
        self.last_tolerance = None
        if self.failure_shown is not None:
            self.failure_shown = None
            self.layers.refresh_views()
            self.layers.refresh_layer()

    def show_failure(self, index: int) -> None:
        """The field as it is when camera ``index`` (0-based) has failed: the layer and the
        footprints without it (-1: the intact plan again)."""
        from camplan.core.failures import without

        d = self.doc
        if index < 0 or index >= len(d.cameras):
            self.failure_shown = None
            self.view.setSelected([])
            self.layers.refresh_views()
            self.layers.refresh_layer()
            self.show_value()
            return
        rest = without(d.plan, index)
        layout = usecases.score(rest)
        risk = risk_map_views(rest.scenario, rest.cameras, rest.optics, rest.coverage_margin)
        self.failure_shown = (index, rest, layout.report)
        self.view.setSelected([index])
        self.layers.refresh_views(rest.cameras, rest.optics, holes=layout.report.holes)
        if self.layers.key() in ("risk", "coverage", "pixels"):
            self.layers.refresh_layer(cams=rest.cameras, rep=layout.report, risk=risk)
        self.show_value(layout.headline, f": camera {d.ids[index]} failed",
                        shown=len(rest.cameras))  # fmt: skip

    def on_constraints_changed(self) -> None:
        self.view.overlays.setConstraints(self.doc.constraints)
        self.layers.refresh_views()

    def show_selected_optic(self) -> None:
        """The lens panel shows the lens of the first selected camera (else of the plan's
        cameras)."""
        d = self.doc
        rows = sorted({i.row() for i in self.cameras.table.selectedIndexes()})
        rows = [r for r in rows if r < len(d.optics)]
        optic = d.optics[rows[0]] if rows else (d.plan.shared_optic() if len(d.optics) else None)
        self.mount.show_optic(optic)

    def apply_optics_to_selected(self, optic) -> None:
        rows = sorted({i.row() for i in self.cameras.table.selectedIndexes()})
        if not rows:
            self.show_error("select cameras in the Cameras table first")
            return
        self.doc.set_optics(optic, rows, text="Set lens of selected cameras")

    # -- placing constraints with the mouse --------------------------------------------------
    #: the shapes placed with the mouse, in words
    SHAPE_WORDS = {"truss": "truss", "region": "allowed region", "forbidden": "forbidden zone"}

    def start_placing(self, kind: str) -> None:
        self._placing = (kind, None)
        what = self.SHAPE_WORDS.get(kind, kind)
        self.statusBar().showMessage(f"Click the first point of the {what} on the field", 8000)

    def on_field_clicked(self, x: float, y: float) -> None:
        if self._placing is None:
            return
        kind, first = self._placing
        if first is None:
            self._placing = (kind, (x, y))
            self.view.overlays.setPending((x, y))
            what = self.SHAPE_WORDS.get(kind, kind)
            self.statusBar().showMessage(f"Click the second point of the {what}", 8000)
            return
        self._placing = None
        self.view.overlays.setPending(None)
        (x1, y1) = first
        step = 10.0  # placed shapes snap to whole centimetres
        r = [round(v / step) * step for v in (x1, y1, x, y)]
        if kind == "truss":
            values = r
        else:
            values = [min(r[0], r[2]), min(r[1], r[3]), max(r[0], r[2]), max(r[1], r[3])]
        self.mount.add_shape(kind, values)
        # the prompt to click is over: say what was placed instead of leaving it up
        what = self.SHAPE_WORDS.get(kind, kind)
        self.statusBar().showMessage(
            f"Placed the {what}: " + ", ".join(f"{v:g}" for v in values) + " mm", 8000
        )

    def on_value_changed(self, value: float) -> None:
        self.show_value()

    def show_value(
        self, value: Headline | float | None = None, note: str = "", shown: int | None = None
    ) -> None:
        """The header: ``value`` is a layout's :class:`Headline` (the objective minimised,
        E''' beside it, coverage), an objective alone (while the solver runs: its best so
        far), or None for the plan's own; ``shown``: the figures are of that many of the
        plan's cameras (a failure). In warning colour when coverage or a mounting
        constraint is not met; a text too long for the window is elided, whole in the
        tooltip."""
        n = len(self.doc.cameras)
        if self.doc.scoring and not note:
            self._set_header(f"Objective: scoring...   ({n} cameras)", False,
                             "The changed plan is being scored in the background.")  # fmt: skip
            return
        head = self.doc.headline if value is None else value
        bad = list(self.doc.violations)
        tip = [
            "Objective: what the solver minimises, E''' + the price of coverage holes (by "
            "the area they leave unseen; none when coverage is met). E''': the paper's risk, "
            "the sum over raster points of the occlusion length min_i d_i weighted by the "
            "robot distribution (mm)."
        ]
        if isinstance(head, Headline):
            text = head.text()
            warn = not head.met
            if head.holes_words:
                tip.append("Coverage not met: " + head.holes_words)
        elif head is None or not math.isfinite(float(head)):
            text, warn = "Objective –", False
        else:
            text, warn = f"Objective {mm(float(head))}", False
        if bad:
            more = f" (+{len(bad) - 1} more)" if len(bad) > 1 else ""
            text += f"   NOT MET: {bad[0]}{more}"
            tip.append("Constraints not met:\n" + "\n".join(bad))
        calib = self.doc.calibration_unmet()
        if calib:  # ssl-vision's requirements the plan asks for and misses
            more = f" (+{len(calib) - 1} more)" if len(calib) > 1 else ""
            text += f"   {calib[0].split(':', 1)[0]}{more}"
            tip.append("ssl-vision's requirements not met:\n" + "\n".join(calib))
        notes = list(self.doc.fixed_notes)
        if notes:  # said, not hidden: where the venue has them, they are not judged
            text += f"   note: fixed camera(s) outside the constraints ({len(notes)})"
            tip.append("Fixed cameras, not judged (where the venue has them):\n"
                       + "\n".join(notes))  # fmt: skip
        held = self.doc.plan.distribution_note
        if held:  # a plan on one team's robots guards the ball against half of them
            text += "   note: the distribution holds one team's robots"
            tip.append("Robot distribution: " + held)
        count = f"{n} cameras" if shown is None else f"{shown} of {n} cameras"
        self._set_header(f"{text}   ({count}{note})", warn or bool(bad) or bool(calib),
                         "\n".join(tip))  # fmt: skip

    def _set_header(self, text: str, warn: bool, tip: str) -> None:
        label = self.value_label  # an ElidedLabel: text() is the whole text, always
        if text != label.text():
            label.setText(text)
        style = "color: rgb(215, 25, 28);" if warn else ""
        if style != label.styleSheet():  # (a style set again restyles the label: 0.3 ms)
            label.setStyleSheet(style)
        label.setToolTip(text + "\n\n" + tip)

    # -- dragging and hovering ---------------------------------------------------------------
    def on_drag(self, index: int, x: float, y: float) -> None:
        # The camera slides along its allowed mounting places (truss pieces, regions).
        x, y = self.doc.allowed_position(index, x, y)
        cams = self.doc.cameras.copy()
        cams[index, :2] = (x, y)
        self._preview = cams
        self.view.moveMarker(index, x, y)
        if self.doc.background():
            # Too slow for a frame: the background scorer computes the newest position's
            # pictures (positions that arrive meanwhile replace each other); the
            # footprints follow the mouse at once.
            self._drag_token += 1
            layer = self.layers.key()
            d = self.doc
            sc, optics = d.scenario, d.optics

            def pictures(cams=cams, layer=layer):
                rep = d.report_of(cams, optics)
                risk = (risk_map_views(sc, cams, optics, d.coverage_margin) if layer == "risk"
                        else None)  # fmt: skip
                return cams, rep, risk

            d.scorer().request("preview", self._drag_token, pictures)
        else:
            rep = self.doc.report_of(cams)  # once: the header's, and the layer's
            # (where the holes lie is named in the tooltip once the camera is dropped)
            self.show_value(self.doc.headline_of(rep, regions=False), ", dragging")
            if self.layers.key() != "distribution":
                self.layers.refresh_layer(cams=cams, rep=rep)
        if self.doc.has_lenses():
            self.layers.refresh_views(cams)

    def _preview_done(self, kind: str, token: int, result) -> None:
        """The pictures of a dragged position, computed in the background."""
        if kind != "preview" or token != self._drag_token or self._preview is None:
            return  # an older position, or the drag has ended
        cams, rep, risk = result
        self.last_preview = (cams, rep.value)
        self.show_value(self.doc.headline_of(rep), ", dragging")
        if self.layers.key() != "distribution":
            self.layers.refresh_layer(cams=cams, rep=rep, risk=risk)
            if risk is not None:
                self.layers.preview_risk = risk

    def on_drop(self, index: int, x: float, y: float) -> None:
        self._preview = None
        self._drag_token += 1  # a preview still being computed is not shown
        if self.doc._scorer is not None:
            self.doc._scorer.drop("preview")
        self.layers.preview_risk = None
        x, y = self.doc.allowed_position(index, x, y)
        self.doc.move_camera(index, x, y)

    def on_hover(self, x: float, y: float) -> None:
        sc = self.doc.scenario
        r = sc.raster
        i = int(round((x - r.x[0]) / r.step))
        j = int(round((y - r.y[0]) / r.step))
        text = f"x {x:7.0f}  y {y:7.0f} mm"
        if 0 <= i < r.nx and 0 <= j < r.ny:
            p = sc.distribution.p[i, j]
            # Never a map computed for the hover: the current layout's is cached, and while
            # dragging the one the risk layer drew is used (else the layout's, marked).
            note = ""
            if not len(self.doc.cameras):
                d = 0.0
            elif self._preview is not None and self.layers.preview_risk is not None:
                d = self.layers.preview_risk[i, j]
            else:
                d = self.doc.risk()[i, j]
                note = " (before the drag)" if self._preview is not None else ""
                if self.doc.scoring:
                    note = " (the previous plan's; scoring)"
            text += f"   P_R {p:.2e}   min_i d_i {d:.1f} mm{note}"
        self.status_pos.setText(text)
        self.view.setToolTip(text)

    def show_error(self, message: str) -> None:
        """One message box at a time: while one is open a newer message replaces its text
        and the earlier ones are in its details (``error_log`` keeps them all)."""
        self.last_error = message
        self.error_log.append(message)
        first = message.splitlines()[0] if len(message) < 400 else message[:400]
        box = self._error_box
        if box is None:
            box = QMessageBox(QMessageBox.Icon.Warning, "camplan", first, parent=self)
            box.setAttribute(Qt.WidgetAttribute.WA_DeleteOnClose)
            box.finished.connect(self._error_box_closed)
            self._error_box, self._error_shown = box, len(self.error_log) - 1
            if "\n" in message:
                box.setDetailedText(message)
            box.open()
        else:
            box.setText(first)
            n = len(self.error_log) - self._error_shown
            box.setInformativeText(f"({n} messages since this box opened; all in the details)")
            box.setDetailedText("\n\n".join(self.error_log[self._error_shown :]))
        self.statusBar().showMessage(message.splitlines()[-1] if message else "", 8000)

    def _error_box_closed(self, *_):
        self._error_box = None

    def about(self) -> None:
        QMessageBox.about(
            self,
            "camplan",
            f"camplan {__version__}\nMinimum-risk camera "
            "layouts for RoboCup SSL venues (Narita, Murakami, Naruse).",
        )

    def _title(self, *_args) -> None:
        name = Path(self.doc.path).name if self.doc.path else "untitled"
        mark = "*" if self.doc.is_dirty() else ""
        self.setWindowTitle(f"camplan – {name}{mark}")

    def fit_screen(self) -> None:
        """Size the window for the screen it opens on: at least 1280 x 720 where the screen
        allows (85 % of a larger one), never larger than its available area, centred; the
        plan dock at its minimum width or a third of the window."""
        from PySide6.QtGui import QGuiApplication

        screen = self.screen() or QGuiApplication.primaryScreen()
        if screen is None:
            return
        avail = screen.availableGeometry()
        w = min(avail.width(), max(1280, int(0.85 * avail.width())))
        h = min(avail.height(), max(720, int(0.85 * avail.height())))
        self.resize(w, h)
        self.move(avail.x() + (avail.width() - w) // 2, avail.y() + (avail.height() - h) // 2)
        dock = max(self.plan_dock.minimumWidth(), w // 3)
        self.resizeDocks([self.plan_dock], [dock], Qt.Orientation.Horizontal)
        self.resizeDocks([self.cameras_dock], [max(200, h // 4)], Qt.Orientation.Vertical)

    def geometry_report(self) -> dict:
        """The window's, the plan dock's and the screen's geometry (px), for checks."""
        screen = self.screen()
        avail = screen.availableGeometry() if screen is not None else None
        g, f = self.geometry(), self.frameGeometry()
        return {
            "window": [g.x(), g.y(), g.width(), g.height()],
            "frame": [f.x(), f.y(), f.width(), f.height()],
            "plan_dock": [self.plan_dock.width(), self.plan_dock.height()],
            "plan_dock_minimum": self.plan_dock.minimumWidth(),
            "screen": None
            if avail is None
            else [avail.x(), avail.y(), avail.width(), avail.height()],  # fmt: skip
            "header": self.value_label.text(),
        }

    def closeEvent(self, event) -> None:
        if not self.files.confirm_discard():
            event.ignore()
            return
        if self.worker is not None:
            w = self.worker
            w.stop_and_wait()
            self.worker = None
        self.doc.close()
        s = self.settings
        s.setValue("window/geometry", self.saveGeometry())
        s.setValue("window/state", self.saveState())
        self.files.save_params()
        s.sync()
        super().closeEvent(event)
        if self._collection is not None:
            self._collection.release()
            self._collection = None


def _scrolling(panel: QWidget) -> QScrollArea:
    """``panel`` in a scroll area: it keeps its size and scrolls when the window is small."""
    area = QScrollArea()
    area.setWidget(panel)
    area.setWidgetResizable(True)
    area.setFrameShape(QFrame.Shape.NoFrame)
    area.setMinimumHeight(80)
    return area
