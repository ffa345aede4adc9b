"""camplan's main window: the field view in the middle, panels around it."""

from __future__ import annotations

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

from camplan.core import __version__
from camplan.core.app import usecases
from camplan.core.vision.views import risk_map_views
from camplan.gui.collector import MainThreadCollection
from camplan.gui.document import Document
from camplan.gui.field_view import FieldView
from camplan.gui.files import PlanFiles, ScriptedPrompts  # noqa: F401 (ScriptedPrompts: public)
from camplan.gui.header import Header
from camplan.gui.layers import LAYERS, FieldLayers
from camplan.gui.messages import Messages
from camplan.gui.panels import (
    CamerasPanel,
    DistributionPanel,
    FailuresPanel,
    FieldPanel,
    ModelPanel,
    MountPanel,
    OptimizePanel,
    ReplayPanel,
    SweepPanel,
)
from camplan.gui.panels._widgets import ElidedLabel
from camplan.gui.presenters import (
    DistributionPresenter,
    FailuresPresenter,
    JobRunner,
    OptimizePresenter,
    ReplayPresenter,
    SweepPresenter,
)
from camplan.gui.results import Results


class MainWindow(QMainWindow):
    """The field in the middle, the plan's panels around it; the document holds the plan,
    ``results`` what its jobs computed, a presenter per job (``optimize_job``,
    ``sweep_job``, ``replay_job``, ``failures_job``, ``distribution_job``) runs it
    through ``runner`` and shows it on its panel; ``files`` opens and saves, ``messages``
    says and asks. The window composes them and keeps only the drag and the hover."""

    def __init__(self, settings: QSettings | None = None):
        super().__init__()
        # Cycles are collected in this thread only while the window is open: a Qt object
        # freed by the collector in a job's thread deadlocks (gui/collector.py).
        self._collection: MainThreadCollection | None = MainThreadCollection.shared()
        self._collection.hold()
        self.settings = settings or QSettings("camplan", "camplan")
        self.doc = Document(self)
        self.results = Results()  # what the jobs computed last, beside the document
        self.messages = Messages(self, self.statusBar())
        self._preview = None
        self._drag_token = 0
        self.last_preview = None  # (cameras, E''') of the last drag picture from the background
        self.setWindowTitle("camplan")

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
        self.header = Header(self.doc, self.value_label)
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
        self.optimize = OptimizePanel()
        self.distribution = DistributionPanel(self.doc)
        self.field_panel = FieldPanel(self.doc)
        self.model_panel = ModelPanel(self.doc)
        self.mount = MountPanel(self.doc)
        self._placing: tuple[str, Any] | None = None
        self.cameras = CamerasPanel(self.doc)
        self.sweep = SweepPanel()
        self.replay_panel = ReplayPanel()
        self.failures_panel = FailuresPanel()
        self._compose()
        tabs = QTabWidget()
        # Every panel scrolls, so that the window fits a 1280 x 720 screen.
        tabs.addTab(_scrolling(self.optimize), "Optimise")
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
        panels = (self.optimize, self.mount, self.distribution, self.field_panel,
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
        self.files.recent_menu = self.recent_menu
        self._connect()
        self._restore_geometry()
        self.files.restore_params()
        self.on_scenario_changed()
        self.layers.show_plan()

    def _compose(self) -> None:
        """The window's parts: its files, the job runner and a presenter per job."""
        d, r, m = self.doc, self.results, self.messages
        self.files = PlanFiles(d, m, self.settings, self, self.optimize,
                               grab_view=self.view.grab)  # fmt: skip
        busy = (self.optimize, self.sweep, self.distribution, self.replay_panel,
                self.failures_panel)  # fmt: skip
        self.runner = JobRunner(self, m, busy, restore=self._restore_after_failure)
        keep = self.files.save_params  # a run keeps the Optimise panel's settings
        self.optimize_job = OptimizePresenter(d, self.optimize, self.runner, r, self.layers,
                                              self.header, m, before_run=keep)  # fmt: skip
        self.sweep_job = SweepPresenter(d, self.sweep, self.optimize, self.runner, r, m)
        self.replay_job = ReplayPresenter(d, self.replay_panel, self.optimize_job, self.runner,
                                          r, self.layers, self.header, m,
                                          before_run=keep)  # fmt: skip
        self.failures_job = FailuresPresenter(d, self.failures_panel, self.runner, r,
                                              self.layers, self.header, m)  # fmt: skip
        self.distribution_job = DistributionPresenter(d, self.distribution, self.runner, r,
                                                      self.layers, m)  # fmt: skip
        self.files.log_inputs = lambda: (
            [(p, "a log the distribution is built from") for p in self.distribution_job.paths]
            + [(p, "a log of the replay") for p in self.replay_job.logs])  # fmt: skip

    def _restore_after_failure(self) -> None:
        """A job failed: the plan's cameras and header again (it may have drawn others)."""
        self.layers.show_plan()
        self.header.show()

    def _restore_geometry(self) -> None:
        s = self.settings
        geo = s.value("window/geometry")
        if geo is not None:
            self.restoreGeometry(geo)
        else:
            self.fit_screen()  # a first start: a size from the screen it opens on
        state = s.value("window/state")
        if state is not None:
            self.restoreState(state)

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
        act(m, "Save &distribution…", self.files.save_distribution_dialog)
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
        self.act_optimize = act(pm, "&Optimise", self.optimize_job.start, QKeySequence("Ctrl+R"))
        self.act_cancel = act(pm, "&Cancel the running job", self.runner.cancel,
                              QKeySequence("Esc"))  # fmt: skip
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
        d.sigCamerasChanged.connect(self.layers.show_plan)
        d.sigValueChanged.connect(self.on_value_changed)
        d.sigScoreChanged.connect(self.on_score_changed)
        d.scorer().sigDone.connect(self._preview_done)
        d.sigPlanChanged.connect(self._title)
        d.undo_stack.cleanChanged.connect(self._title)
        self.layer.currentIndexChanged.connect(self.layers.refresh_layer)
        self.view.sigCameraDragged.connect(self.on_drag)
        self.view.sigCameraDropped.connect(self.on_drop)
        self.view.sigHover.connect(self.on_hover)
        f = self.files
        f.sigPathChanged.connect(self._title)
        f.sigPlanOpened.connect(self.optimize_job.plan_opened)
        self.optimize.sigOptimise.connect(self.optimize_job.start)
        self.sweep.sigRun.connect(self.sweep_job.start)
        self.sweep.sigApply.connect(self.sweep_job.apply_n)
        self.distribution.sigUniform.connect(lambda: self.doc.set_distribution(None))
        self.distribution.sigLoadLogs.connect(self._choose_logs)
        self.distribution.sigLoadGrid.connect(f.load_grid_dialog)
        self.distribution.sigBuild.connect(self.distribution_job.build)
        self.replay_panel.sigChoose.connect(self._choose_replay_logs)
        self.replay_panel.sigRun.connect(self.replay_job.start)
        self.replay_panel.sigOptimise.connect(self.replay_job.start_optimize)
        for panel in (self.optimize, self.sweep, self.distribution, self.replay_panel):
            panel.sigCancel.connect(self.runner.cancel)
        d.sigNote.connect(lambda text: self.messages.note(text, 20000))
        self.failures_panel.sigRun.connect(self.failures_job.start)
        self.failures_panel.sigTolerance.connect(self.failures_job.start_tolerance)
        self.failures_panel.sigShow.connect(self.failures_job.show)
        d.sigPlanChanged.connect(self.failures_job.plan_changed)
        for p in (self.field_panel, self.model_panel, self.cameras, self.mount, self.doc):
            p.sigError.connect(self.messages.error)
        d.sigConstraintsChanged.connect(self.on_constraints_changed)
        self.mount.sigApplyOptics.connect(lambda o: self.doc.set_optics(o, text="Set lens"))
        self.mount.sigApplySelected.connect(self.apply_optics_to_selected)
        self.mount.sigPlace.connect(self.start_placing)
        self.cameras.table.itemSelectionChanged.connect(self.show_selected_optic)
        self.cameras.table.itemSelectionChanged.connect(
            lambda: self.view.setSelected(self.cameras.selected_rows())
        )
        self.view.sigCameraClicked.connect(lambda i: self.cameras.select_rows([i]))
        d.sigCamerasChanged.connect(self.replay_job.clear)
        d.sigCamerasChanged.connect(self.show_selected_optic)
        self.view.sigClicked.connect(self.on_field_clicked)

    def _choose_logs(self) -> None:
        paths = self.files.ask_logs("Game logs")
        if paths:
            self.distribution_job.scan_logs(paths)

    def _choose_replay_logs(self) -> None:
        paths = self.files.ask_logs("Logs to replay")
        if paths:
            self.replay_job.set_logs(paths)

    # -- observing the document --------------------------------------------------------------
    def on_scenario_changed(self) -> None:
        self.view.setField(self.doc.scenario.field)
        self.layers.refresh_layer()

    def on_score_changed(self) -> None:
        """A score computed in the background arrived: the pictures that depend on it."""
        self.view.setViolations(self.doc.violating_cameras())
        self.layers.refresh_views()
        self.layers.refresh_layer()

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
            self.messages.error("select cameras in the Cameras table first")
            return
        self.doc.set_optics(optic, rows, text="Set lens of selected cameras")

    # -- placing constraints with the mouse --------------------------------------------------
    #: the shapes placed with the mouse, in words
    SHAPE_WORDS = {"truss": "truss", "region": "allowed region", "forbidden": "forbidden zone"}

    def start_placing(self, kind: str) -> None:
        self._placing = (kind, None)
        what = self.SHAPE_WORDS.get(kind, kind)
        self.messages.note(f"Click the first point of the {what} on the field", 8000)

    def on_field_clicked(self, x: float, y: float) -> None:
        if self._placing is None:
            return
        kind, first = self._placing
        if first is None:
            self._placing = (kind, (x, y))
            self.view.overlays.setPending((x, y))
            what = self.SHAPE_WORDS.get(kind, kind)
            self.messages.note(f"Click the second point of the {what}", 8000)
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
        self.messages.note(
            f"Placed the {what}: " + ", ".join(f"{v:g}" for v in values) + " mm", 8000
        )

    def on_value_changed(self, value: float) -> None:
        self.header.show()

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
            self.header.show(self.doc.headline_of(rep, regions=False), ", dragging")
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
        self.header.show(self.doc.headline_of(rep), ", dragging")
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
        """Say ``message`` in the window's message box (:meth:`Messages.error`)."""
        self.messages.error(message)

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
        self.runner.stop_and_wait()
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
