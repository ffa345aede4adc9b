"""camplan's main window: the field view in the middle, panels around it."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from PySide6.QtCore import QSettings, Qt
from PySide6.QtGui import QAction, QKeySequence
from PySide6.QtWidgets import (
    QComboBox,
    QDockWidget,
    QFileDialog,
    QHBoxLayout,
    QLabel,
    QMainWindow,
    QMessageBox,
    QTabWidget,
    QVBoxLayout,
    QWidget,
)

from camplan.core import Distribution, __version__, usecases
from camplan.core.errors import CamplanError
from camplan.core.layout import Layout
from camplan.core.occupancy import OccupancyOptions, read_log_steps
from camplan.gui.crew_sheet import export_crew_sheet
from camplan.gui.document import Document
from camplan.gui.field_view import FieldView
from camplan.gui.panels import (
    CamerasPanel,
    DistributionPanel,
    FieldPanel,
    ModelPanel,
    MountPanel,
    OptimisePanel,
    ReplayPanel,
    SweepPanel,
)
from camplan.gui.worker import Worker

LAYERS = (
    "Robot distribution P_R",
    "Risk map min_i d_i (mm)",
    "Coverage: cameras seeing each point",
    "Pixel size (mm per pixel)",
    "Replay: where the ball was lost",
)
MAX_RECENT = 8


class MainWindow(QMainWindow):
    def __init__(self, settings: QSettings | None = None):
        super().__init__()
        self.settings = settings or QSettings("camplan", "camplan")
        self.doc = Document(self)
        self.worker: Worker | None = None
        self.job = None
        self.last_error: str | None = None
        self.log_paths: list = []
        self._preview = None
        self.setWindowTitle("camplan")
        # Answers to the questions the window asks (unsaved changes, a missing distribution);
        # None: ask with dialogs. Scripts and tests give an object with discard(),
        # distribution(error) and save_distribution(path).
        self.prompts = None

        # centre: a strip with the layer choice and E''', then the field
        centre = QWidget()
        v = QVBoxLayout(centre)
        v.setContentsMargins(4, 4, 4, 4)
        strip = QHBoxLayout()
        strip.addWidget(QLabel("Show"))
        self.layer = QComboBox()
        self.layer.addItems(LAYERS)
        strip.addWidget(self.layer)
        strip.addStretch(1)
        self.value_label = QLabel()
        self.value_label.setTextInteractionFlags(Qt.TextInteractionFlag.TextSelectableByMouse)
        f = self.value_label.font()
        f.setPointSizeF(f.pointSizeF() * 1.3)
        f.setBold(True)
        self.value_label.setFont(f)
        strip.addWidget(self.value_label)
        v.addLayout(strip)
        self.view = FieldView()
        v.addWidget(self.view, 1)
        self.setCentralWidget(centre)

        # panels
        self.optimise = OptimisePanel()
        self.distribution = DistributionPanel(self.doc)
        self.field_panel = FieldPanel(self.doc)
        self.model_panel = ModelPanel(self.doc)
        self.mount = MountPanel(self.doc)
        self._placing = None
        self.cameras = CamerasPanel(self.doc)
        self.sweep = SweepPanel()
        self.replay_panel = ReplayPanel()
        self.replay_logs: list = []
        self.loss_map = None
        tabs = QTabWidget()
        tabs.addTab(self.optimise, "Optimise")
        tabs.addTab(self.mount, "Lenses && mounting")
        tabs.addTab(self.distribution, "Distribution")
        tabs.addTab(self.field_panel, "Field")
        tabs.addTab(self.model_panel, "Model")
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
        bottom_tabs.addTab(self.cameras, "Cameras")
        bottom_tabs.addTab(self.sweep, "Camera count")
        bottom_tabs.addTab(self.replay_panel, "Replay")
        self.bottom_tabs = bottom_tabs
        bottom = QDockWidget("Cameras", self)
        bottom.setObjectName("cameras")
        bottom.setWidget(bottom_tabs)
        bottom.setFeatures(right.features())
        self.addDockWidget(Qt.DockWidgetArea.BottomDockWidgetArea, bottom)
        self.resizeDocks([right], [430], Qt.Orientation.Horizontal)
        self.resizeDocks([bottom], [230], Qt.Orientation.Vertical)

        self.status_pos = QLabel()
        self.statusBar().addPermanentWidget(self.status_pos)
        self._make_menus()
        self._connect()
        self._restore_settings()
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

        act(m, "&New", self.new_plan, QKeySequence.StandardKey.New)
        act(m, "&Open layout…", self.open_layout_dialog, QKeySequence.StandardKey.Open)
        self.recent_menu = m.addMenu("Open &recent")
        m.addSeparator()
        act(m, "&Save layout", self.save_layout, QKeySequence.StandardKey.Save)
        act(m, "Save &distribution…", self.save_distribution_dialog)
        act(m, "Save layout &as…", self.save_layout_as, QKeySequence.StandardKey.SaveAs)
        act(m, "Export &CSV for the crew…", self.export_csv_dialog)
        act(m, "Export crew &sheet (PNG or PDF)…", self.export_sheet_dialog)
        act(m, "Export field &view as PNG…", self.export_view_dialog)
        m.addSeparator()
        act(m, "&Quit", self.close, QKeySequence.StandardKey.Quit)
        e = self.menuBar().addMenu("&Edit")
        undo = self.doc.undo_stack.createUndoAction(self, "&Undo")
        undo.setShortcut(QKeySequence.StandardKey.Undo)
        redo = self.doc.undo_stack.createRedoAction(self, "&Redo")
        redo.setShortcut(QKeySequence.StandardKey.Redo)
        e.addAction(undo)
        e.addAction(redo)
        h = self.menuBar().addMenu("&Help")
        act(h, "&About camplan", self.about)

    def _connect(self) -> None:
        d = self.doc
        d.sigScenarioChanged.connect(self.on_scenario_changed)
        d.sigCamerasChanged.connect(self.on_cameras_changed)
        d.sigValueChanged.connect(self.on_value_changed)
        d.sigPlanChanged.connect(self._title)
        d.undo_stack.cleanChanged.connect(self._title)
        self.layer.currentIndexChanged.connect(self.refresh_layer)
        self.view.sigCameraDragged.connect(self.on_drag)
        self.view.sigCameraDropped.connect(self.on_drop)
        self.view.sigHover.connect(self.on_hover)
        self.optimise.sigOptimise.connect(self.start_optimise)
        self.optimise.sigCancel.connect(self.cancel_job)
        self.sweep.sigRun.connect(self.start_sweep)
        self.sweep.sigCancel.connect(self.cancel_job)
        self.sweep.sigApply.connect(self.apply_sweep_n)
        self.distribution.sigUniform.connect(lambda: self.doc.set_distribution(None))
        self.distribution.sigLoadLogs.connect(self.choose_logs_dialog)
        self.distribution.sigLoadGrid.connect(self.load_grid_dialog)
        self.distribution.sigBuild.connect(self.build_distribution)
        self.distribution.sigCancel.connect(self.cancel_job)
        self.replay_panel.sigChoose.connect(self.choose_replay_logs_dialog)
        self.replay_panel.sigRun.connect(self.start_replay)
        self.replay_panel.sigCancel.connect(self.cancel_job)
        for p in (self.field_panel, self.model_panel, self.cameras, self.mount):
            p.sigError.connect(self.show_error)
        d.sigConstraintsChanged.connect(self.on_constraints_changed)
        self.mount.sigApplyOptics.connect(lambda o: self.doc.set_optics(o, text="Set lens"))
        self.mount.sigApplySelected.connect(self.apply_optics_to_selected)
        self.mount.sigPlace.connect(self.start_placing)
        self.cameras.table.itemSelectionChanged.connect(self.show_selected_optic)
        d.sigCamerasChanged.connect(self.show_selected_optic)
        self.view.sigClicked.connect(self.on_field_clicked)

    # -- observing the document --------------------------------------------------------------
    def on_scenario_changed(self) -> None:
        self.view.setField(self.doc.scenario.field)
        self.refresh_layer()

    def on_cameras_changed(self) -> None:
        d = self.doc
        self.view.setCameras(d.cameras, d.fixed, d.ids)
        self.view.setViolations(d.violating_cameras())
        self.refresh_views()
        self.refresh_layer()

    def on_constraints_changed(self) -> None:
        self.view.overlays.setConstraints(self.doc.constraints)
        self.refresh_views()

    def refresh_views(self, cams=None) -> None:
        """Footprints (floor and robot-top height) and coverage holes."""
        from camplan.core.camera import footprint

        d = self.doc
        cams = d.cameras if cams is None else cams
        floor, top = [], []
        for c, o in zip(cams, d.optics):
            if o.lens is None:
                continue
            try:
                floor.append(
                    footprint(c, o.lens, o.orientation, d.scenario.model.r_B, max_range=30_000)
                )
                top.append(
                    footprint(c, o.lens, o.orientation, d.scenario.model.z_R, max_range=30_000)
                )
            except CamplanError:
                continue
        self.view.overlays.setFootprints(floor, top)
        holes = d.report.holes if (d.report is not None and d.has_lenses()) else None
        self.view.overlays.setHoles(holes)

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
    def start_placing(self, kind: str) -> None:
        self._placing = (kind, None)
        self.statusBar().showMessage(f"Click the first point of the {kind} on the field", 8000)

    def on_field_clicked(self, x: float, y: float) -> None:
        if self._placing is None:
            return
        kind, first = self._placing
        if first is None:
            self._placing = (kind, (x, y))
            self.view.overlays.setPending((x, y))
            self.statusBar().showMessage(f"Click the second point of the {kind}", 8000)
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

    def on_value_changed(self, value: float) -> None:
        self.show_value(value)

    def show_value(self, value: float, note: str = "") -> None:
        n = len(self.doc.cameras)
        text = "E''' = –" if not math.isfinite(value) else f"E''' = {value:.4f} mm"
        self.value_label.setText(f"{text}   ({n} cameras{note})")

    def refresh_layer(self, *_args, cams=None) -> None:
        sc = self.doc.scenario
        idx = self.layer.currentIndex()
        if idx == 4:
            grid = self.loss_map if self.loss_map is not None else np.zeros(sc.raster.shape)
            if grid.shape != sc.raster.shape:
                grid = np.zeros(sc.raster.shape)
            self.view.setLayer(
                grid, sc.raster, "lost samples (replay)", vmax=max(1.0, float(grid.max()))
            )
            return
        if idx >= 2:
            from camplan.core.views import view_report

            d = self.doc
            rep = (
                (d.report if cams is None else view_report(sc, cams, d.optics, d.coverage_k))
                if len(d.cameras)
                else None
            )
            if rep is None:
                self.view.setLayer(np.zeros(sc.raster.shape), sc.raster, "")
            elif idx == 2:
                self.view.setLayer(
                    rep.counts.astype(float),
                    sc.raster,
                    "cameras seeing",
                    vmax=max(2.0, float(rep.counts.max())),
                )
            else:
                self.view.setLayer(rep.mm_per_px, sc.raster, "mm per pixel")
            return
        if idx == 0:
            # Relative to uniform, so that 1 means "as often as anywhere on average".
            rel = sc.distribution.p * sc.distribution.p.size
            self.view.setLayer(
                rel, sc.raster, "P_R relative to uniform", vmax=max(2.0, float(rel.max()))
            )
        else:
            self.view.setLayer(self.doc.risk(cams), sc.raster, "min_i d_i (mm)")

    # -- dragging and hovering ---------------------------------------------------------------
    def on_drag(self, index: int, x: float, y: float) -> None:
        # The camera slides along its allowed mounting places (truss pieces, regions).
        x, y = self.doc.allowed_position(index, x, y)
        cams = self.doc.cameras.copy()
        cams[index, :2] = (x, y)
        self._preview = cams
        self.view.moveMarker(index, x, y)
        self.show_value(self.doc.preview(index, x, y), ", dragging")
        if self.layer.currentIndex() >= 1:
            self.refresh_layer(cams=cams)
        if self.doc.has_lenses():
            self.refresh_views(cams)

    def on_drop(self, index: int, x: float, y: float) -> None:
        self._preview = None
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
            d = self.doc.risk(self._preview)[i, j] if len(self.doc.cameras) else 0.0
            text += f"   P_R {p:.2e}   min_i d_i {d:.1f} mm"
        self.status_pos.setText(text)
        self.view.setToolTip(text)

    # -- jobs in the worker ------------------------------------------------------------------
    def _start(self, job: str, make, on_progress, on_done) -> bool:
        if self.worker is not None:
            self.show_error("another job is running; cancel it first")
            return False
        self.job = job
        w = Worker(make, parent=self)
        w.sigProgress.connect(on_progress)
        w.sigDone.connect(on_done)
        w.sigFailed.connect(self._job_failed)
        w.finished.connect(self._job_ended)
        self.worker = w
        for panel in (self.optimise, self.sweep, self.distribution, self.replay_panel):
            panel.busy(True)
        w.start()
        return True

    def _job_failed(self, message: str) -> None:
        self.show_error(message)

    def _job_ended(self) -> None:
        w = self.worker
        self.worker = None
        self.job = None
        for panel in (self.optimise, self.sweep, self.distribution, self.replay_panel):
            panel.busy(False)
        if w is not None:
            w.deleteLater()

    def cancel_job(self) -> None:
        if self.worker is not None:
            self.worker.cancel()
            self.statusBar().showMessage("Cancelling: the best result so far is kept", 3000)

    def start_optimise(self) -> None:
        """Optimise the document's plan (its lenses, constraints, coverage, fixed cameras)."""
        d = self.doc
        n = self.optimise.n.value()
        n_fixed = int(d.fixed.sum()) if len(d.fixed) else 0
        if n_fixed > n:
            self.show_error(f"{n_fixed} cameras are fixed, more than the {n} asked for")
            return
        plan = d.plan
        seed, restarts = self.optimise.seed.value(), self.optimise.restarts.value()
        self.optimise.reset_plot()
        self.optimise.best.setText("Best E''': –")

        def make(cancel):
            gen = usecases.solve_steps(plan, n, seed=seed, restarts=restarts, cancel=cancel)
            return _with_history(gen)

        self._save_params()
        self._start("optimise", make, self._optimise_progress, self._optimise_done)

    def _optimise_progress(self, item) -> None:
        p, values, best = item
        k = min(len(values), len(best))
        self.optimise.set_points(values[:k], best[:k])
        self.optimise.progress.setValue(
            int(1000 * (p.restart + min(p.iteration, 60) / 60) / p.restarts)
        )
        self.optimise.best.setText(
            f"Best E''': {p.best_value:.4f} mm   (restart "
            f"{p.restart + 1} of {p.restarts}, iteration {p.iteration})"
        )
        n_fixed = int(self.doc.fixed.sum()) if len(self.doc.fixed) else 0
        flags = np.arange(len(p.best_cameras)) < n_fixed
        self.view.setCameras(p.best_cameras, flags, list(range(1, len(p.best_cameras) + 1)))
        self.show_value(p.best_value, ", optimising")

    def _optimise_done(self, solved) -> None:
        result = solved.result
        self.optimise.progress.setValue(1000)
        note = " (cancelled: best so far)" if result.cancelled else ""
        self.optimise.best.setText(
            f"Best E''': {result.value:.4f} mm{note}   "
            f"{result.restarts} restarts, {result.iterations} "
            f"iterations, {result.elapsed_s:.2f} s"
        )
        if result.active:
            self.optimise.best.setText(
                self.optimise.best.text() + "\nActive: " + "; ".join(result.active[:4])
            )
        if not solved.feasible:
            self.optimise.best.setText(
                self.optimise.best.text() + "\nNOT MET: " + "; ".join(solved.layout.violations[:4])
            )
        self.doc.apply_layout(solved.layout, "Apply optimised layout")
        self.last_result = result
        self.last_solved = solved
        if not solved.feasible:
            self.show_error(
                "The optimised layout breaks a mounting constraint (drawn in red): "
                + "; ".join(solved.layout.violations)
            )

    def start_sweep(self) -> None:
        """Solve the document's plan for a range of camera counts."""
        a, b = self.sweep.n_from.value(), self.sweep.n_to.value()
        if b < a:
            self.show_error("Camera count: 'to N' is smaller than 'from N'")
            return
        plan = self.doc.plan
        restarts, seed = self.sweep.restarts.value(), self.optimise.seed.value()
        ns = list(range(a, b + 1))

        def make(cancel):
            return usecases.sweep_steps(plan, ns, seed=seed, restarts=restarts, cancel=cancel)

        self._start("sweep", make, self._sweep_progress, self._sweep_done)

    def _sweep_progress(self, sp) -> None:
        p = sp.progress
        self.sweep.progress.setValue(
            int(1000 * (sp.index + (p.restart + 1) / p.restarts) / sp.count)
        )

    def _sweep_done(self, swept) -> None:
        self.sweep.progress.setValue(1000)
        self.swept = swept
        self.sweep.show_table(swept.table)

    def apply_sweep_n(self, n: int) -> None:
        swept = getattr(self, "swept", None)
        try:
            if swept is None:
                raise CamplanError("run the sweep first")
            layout = swept.layout(n)
        except CamplanError as e:
            self.show_error(str(e))
            return
        self.optimise.n.setValue(n)
        self.doc.apply_layout(layout, f"Apply sweep N = {n}")

    # -- replay ------------------------------------------------------------------------------
    def choose_replay_logs_dialog(self) -> None:
        paths, _ = QFileDialog.getOpenFileNames(
            self, "Logs to replay", self._folder("logs"), "SSL logs (*.log *.log.gz *.gz);;All (*)"
        )
        if paths:
            self._remember_folder("logs", paths[0])
            self.set_replay_logs(paths)

    def set_replay_logs(self, paths: list) -> None:
        self.replay_logs = list(paths)
        self.replay_panel.files.setText("\n".join(Path(p).name for p in paths))
        self.replay_panel.run.setEnabled(bool(paths) and self.worker is None)

    def start_replay(self) -> None:
        if not self.replay_logs:
            return
        d = self.doc
        sc, cams, optics, ids = d.scenario, d.cameras.copy(), list(d.optics), list(d.ids)
        value = d.value
        logs, venue = list(self.replay_logs), self.replay_panel.venue.isChecked()

        def make(cancel):
            return _replay_job(sc, cams, optics, ids, value, logs, venue, cancel)

        self._start("replay", make, self._replay_progress, self._replay_done)

    def _replay_progress(self, p) -> None:
        frac = (p.index + (p.bytes_read / p.total_bytes if p.total_bytes else 1)) / p.files
        self.replay_panel.progress.setValue(int(1000 * frac))

    def _replay_done(self, results) -> None:
        self.replay_panel.progress.setValue(1000)
        self.replay_panel.show_results(results)
        if results:
            self.loss_map = results[0][0].loss_map
            self.layer.setCurrentIndex(4)
            self.refresh_layer()

    # -- distributions -----------------------------------------------------------------------
    def choose_logs_dialog(self) -> None:
        paths, _ = QFileDialog.getOpenFileNames(
            self, "Game logs", self._folder("logs"), "SSL logs (*.log *.log.gz *.gz);;All (*)"
        )
        if paths:
            self._remember_folder("logs", paths[0])
            self.scan_logs(paths)

    def scan_logs(self, paths: list) -> None:
        """Read what the logs hold (teams, duration, damage) before building from them."""
        self.log_paths = list(paths)
        self.distribution.files.setText("\n".join(Path(p).name for p in paths))
        self.distribution.summary.setPlainText("Reading…")

        def make(cancel):
            return _scan(paths, cancel)

        self._start("scan", make, self._load_progress, self._scan_done)

    def _load_progress(self, p) -> None:
        frac = (p.index + (p.bytes_read / p.total_bytes if p.total_bytes else 1)) / p.files
        self.distribution.progress.setValue(int(1000 * frac))

    def _scan_done(self, summaries) -> None:
        self.distribution.progress.setValue(1000)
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
        self.distribution.set_teams(names)
        self.distribution.summary.setPlainText("\n".join(lines))
        self.distribution.build.setEnabled(bool(self.log_paths))

    def build_distribution(self) -> None:
        if not self.log_paths:
            return
        o = self.distribution.options()
        try:
            opts = OccupancyOptions(**o)
        except CamplanError as e:
            self.show_error(str(e))
            return
        plan = self.doc.plan
        sigma = self.distribution.sigma.value()
        paths = list(self.log_paths)

        def make(cancel):
            return usecases.distribution_steps(paths, plan, opts, sigma_mm=sigma, cancel=cancel)

        self._start("distribution", make, self._load_progress, self._distribution_done)

    def _distribution_done(self, result) -> None:
        self.distribution.progress.setValue(1000)
        self.doc.set_distribution(result.distribution)
        text = self.distribution.summary.toPlainText()
        counted = int(result.distribution.counts.sum())
        extra = [f"Built: {counted} robot samples."] + [f"warning: {w}" for w in result.warnings]
        self.distribution.summary.setPlainText(text + "\n\n" + "\n".join(extra))
        if result.warnings:
            self.statusBar().showMessage("; ".join(result.warnings), 10000)
        self.last_distribution_warnings = list(result.warnings)
        self.layer.setCurrentIndex(0)

    def load_grid_dialog(self) -> None:
        path, _ = QFileDialog.getOpenFileName(
            self,
            "Distribution",
            self._folder("distribution"),
            "Distributions (*.npz *.csv);;All (*)",
        )
        if path:
            self._remember_folder("distribution", path)
            self.load_distribution_file(path)

    def load_distribution_file(self, path: str) -> bool:
        try:
            if path.lower().endswith(".csv"):
                from camplan.core.solver import run

                result = run(usecases.distribution_steps([path], self.doc.plan))
                self.doc.set_distribution(result.distribution)
            else:
                self.doc.set_distribution(Distribution.load(path), path)
        except CamplanError as e:
            self.show_error(str(e))
            return False
        return True

    def save_distribution_dialog(self) -> bool:
        if self.doc.scenario.distribution.source == "uniform":
            self.show_error("the plan's distribution is uniform: there is no grid to save")
            return False
        path, _ = QFileDialog.getSaveFileName(
            self, "Save distribution", self._folder("distribution"), "Distributions (*.npz)"
        )
        return bool(path) and self.save_distribution_to(path)

    def save_distribution_to(self, path: str) -> bool:
        """Write the plan's distribution grid; the plan then refers to that file."""
        try:
            self.doc.scenario.distribution.save(path)
        except (CamplanError, OSError) as e:
            self.show_error(f"{path}: could not save ({e})")
            return False
        self.doc.mark_distribution_saved(path)
        self._remember_folder("distribution", path)
        self.statusBar().showMessage(f"Saved {path}", 4000)
        return True

    # -- files -------------------------------------------------------------------------------
    def confirm_discard(self) -> bool:
        """True when the current plan may be replaced: saved, or the user says so."""
        if not self.doc.is_dirty():
            return True
        if self.prompts is not None:
            choice = self.prompts.discard()
            return self.save_layout() if choice == "save" else choice == "discard"
        answer = QMessageBox.question(
            self,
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
        from camplan.gui.app import default_layout

        if not self.confirm_discard():
            return
        self.doc.open_layout(default_layout())
        self.doc.path = None
        self._title()

    def open_layout_dialog(self) -> None:
        if not self.confirm_discard():
            return
        path, _ = QFileDialog.getOpenFileName(
            self, "Open layout", self._folder("layout"), "Layouts (*.json);;All (*)"
        )
        if path:
            self.open_layout_file(path)

    def ask_distribution(self, error) -> tuple[str, str | None]:
        """A plan's distribution is missing: ("file", path), ("uniform", None) or
        ("cancel", None)."""
        if self.prompts is not None:
            return self.prompts.distribution(error)
        box = QMessageBox(QMessageBox.Icon.Warning, "camplan", str(error), parent=self)
        choose = box.addButton("Choose the file…", QMessageBox.ButtonRole.AcceptRole)
        uniform = box.addButton("Use a uniform distribution", QMessageBox.ButtonRole.ActionRole)
        box.addButton(QMessageBox.StandardButton.Cancel)
        box.exec()
        if box.clickedButton() is choose:
            path, _ = QFileDialog.getOpenFileName(
                self, "Distribution", self._folder("distribution"), "Distributions (*.npz)"
            )
            return ("file", path) if path else ("cancel", None)
        if box.clickedButton() is uniform:
            return ("uniform", None)
        return ("cancel", None)

    def open_layout_file(self, path: str) -> bool:
        from camplan.core.plan import DistributionMissing

        dist, uniform = None, False
        while True:
            try:
                layout = Layout.load(path, distribution=dist, uniform=uniform)
                break
            except DistributionMissing as e:
                kind, dpath = self.ask_distribution(e)
                if kind == "cancel":
                    return False
                uniform = kind == "uniform"
                if dpath:
                    try:
                        dist = Distribution.load(dpath)
                    except CamplanError as e2:
                        self.show_error(str(e2))
                        return False
            except CamplanError as e:
                self.show_error(str(e))  # the current work is untouched
                return False
            except (RecursionError, MemoryError, ValueError) as e:
                self.show_error(f"{path}: cannot be read ({type(e).__name__})")
                return False
        self._remember_folder("layout", path)
        self.doc.open_layout(layout, path)
        self.show_plan_options()
        self._add_recent(path)
        self._title()
        for w in layout.extra.get("warnings", []):
            self.statusBar().showMessage(w, 8000)
        return True

    def show_plan_options(self) -> None:
        """The Optimise panel takes the plan's camera count, seed and restarts."""
        plan = self.doc.plan
        self.optimise.n.setValue(max(1, plan.n_cameras))
        self.optimise.seed.setValue(plan.options.seed)
        self.optimise.restarts.setValue(plan.options.restarts)

    def save_layout(self) -> bool:
        if not self.doc.path:
            return self.save_layout_as()
        return self.save_layout_to(self.doc.path)

    def save_layout_as(self) -> bool:
        path, _ = QFileDialog.getSaveFileName(
            self, "Save layout", self._folder("layout"), "Layouts (*.json)"
        )
        return bool(path) and self.save_layout_to(path)

    def ask_save_distribution(self, suggested: str) -> bool:
        """The distribution was built here and is in no file: save it beside the plan?"""
        if self.prompts is not None:
            return self.prompts.save_distribution(suggested)
        answer = QMessageBox.question(
            self,
            "camplan",
            "The plan's robot distribution was built in this window and is not saved. "
            f"Save it beside the plan as {Path(suggested).name}? (Without it the plan "
            "cannot be scored again.)",
            QMessageBox.StandardButton.Yes | QMessageBox.StandardButton.No,
            QMessageBox.StandardButton.Yes,
        )
        return answer == QMessageBox.StandardButton.Yes

    def save_layout_to(self, path: str) -> bool:
        d = self.doc
        if d.scenario.distribution.source != "uniform" and d.plan.distribution_file is None:
            beside = str(Path(path).with_suffix("")) + ".distribution.npz"
            if d.scenario.distribution.meta.get("asked_to_save") is None:
                d.scenario.distribution.meta["asked_to_save"] = True  # asked once
                if self.ask_save_distribution(beside) and not self.save_distribution_to(beside):
                    return False
        try:
            layout = d.layout()
            if not layout.feasible:
                self.statusBar().showMessage(
                    "Saved with constraints not met: " + "; ".join(layout.violations), 8000
                )
            layout.save(path)
        except (CamplanError, OSError, ValueError) as e:
            self.show_error(f"{path}: could not save ({e})")
            return False
        d.path = path
        d.undo_stack.setClean()
        self._remember_folder("layout", path)
        self._add_recent(path)
        self._title()
        if layout.feasible:
            self.statusBar().showMessage(f"Saved {path}", 4000)
        return True

    def export_csv_dialog(self) -> None:
        path, _ = QFileDialog.getSaveFileName(
            self, "Export CSV", self._folder("export"), "CSV (*.csv)"
        )
        if path:
            self._export(lambda: self.doc.layout().save_csv(path), path)

    def export_sheet_dialog(self) -> None:
        path, _ = QFileDialog.getSaveFileName(
            self, "Export crew sheet", self._folder("export"), "PDF (*.pdf);;PNG (*.png)"
        )
        if path:
            self._export(lambda: self.export_sheet(path), path)

    def export_sheet(self, path: str) -> None:
        title = f"camplan: {len(self.doc.cameras)} cameras over {self.doc.scenario.field.name}"
        export_crew_sheet(self.doc.layout(), path, title)

    def export_view_dialog(self) -> None:
        path, _ = QFileDialog.getSaveFileName(
            self, "Export field view", self._folder("export"), "PNG (*.png)"
        )
        if path:
            self._export(lambda: self.export_view(path), path)

    def export_view(self, path: str) -> None:
        tmp = Path(path).with_name(f".{Path(path).name}.tmp")
        if not self.view.grab().save(str(tmp), "PNG"):
            raise CamplanError(f"{path}: could not write the picture")
        tmp.replace(path)

    def _export(self, fn, path) -> None:
        try:
            fn()
        except (CamplanError, OSError) as e:
            self.show_error(f"{path}: {e}")
            return
        self._remember_folder("export", path)
        self.statusBar().showMessage(f"Wrote {path}", 4000)

    def show_error(self, message: str) -> None:
        self.last_error = message
        box = QMessageBox(
            QMessageBox.Icon.Warning,
            "camplan",
            message.splitlines()[0] if len(message) < 400 else message[:400],
            parent=self,
        )
        if "\n" in message:
            box.setDetailedText(message)
        box.setAttribute(Qt.WidgetAttribute.WA_DeleteOnClose)
        box.open()
        self.statusBar().showMessage(message.splitlines()[-1] if message else "", 8000)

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

    # -- settings ----------------------------------------------------------------------------
    def _folder(self, kind: str) -> str:
        return str(self.settings.value(f"folders/{kind}", str(Path.home())))

    def _remember_folder(self, kind: str, path: str) -> None:
        self.settings.setValue(f"folders/{kind}", str(Path(path).parent))

    def recent_files(self) -> list:
        v = self.settings.value("recent", [])
        return [v] if isinstance(v, str) else list(v or [])

    def _add_recent(self, path: str) -> None:
        path = str(Path(path).resolve())
        recent = [p for p in self.recent_files() if p != path]
        self.settings.setValue("recent", [path, *recent][:MAX_RECENT])
        self._fill_recent()

    def _fill_recent(self) -> None:
        self.recent_menu.clear()
        for p in self.recent_files():
            a = self.recent_menu.addAction(p)
            a.triggered.connect(lambda _=False, p=p: self.open_layout_file(p))
        self.recent_menu.setEnabled(bool(self.recent_files()))

    def _save_params(self) -> None:
        s = self.settings
        s.setValue("params/cameras", self.optimise.n.value())
        s.setValue("params/restarts", self.optimise.restarts.value())
        s.setValue("params/seed", self.optimise.seed.value())

    def _restore_settings(self) -> None:
        s = self.settings
        geo = s.value("window/geometry")
        if geo is not None:
            self.restoreGeometry(geo)
        state = s.value("window/state")
        if state is not None:
            self.restoreState(state)
        for key, widget in (
            ("cameras", self.optimise.n),
            ("restarts", self.optimise.restarts),
            ("seed", self.optimise.seed),
        ):
            v = s.value(f"params/{key}")
            if v is not None:
                try:
                    widget.setValue(int(v))
                except (TypeError, ValueError):
                    pass
        self._fill_recent()

    def closeEvent(self, event) -> None:
        if not self.confirm_discard():
            event.ignore()
            return
        if self.worker is not None:
            w = self.worker
            w.stop_and_wait()
            self.worker = None
        s = self.settings
        s.setValue("window/geometry", self.saveGeometry())
        s.setValue("window/state", self.saveState())
        self._save_params()
        s.sync()
        super().closeEvent(event)


def _with_history(gen):
    """Wrap a solver generator: yield (progress, all values so far, all best so far).

    The worker forwards only the latest record to the window, so the records carry the
    whole history (lists that only grow; the window reads a prefix of them).
    """
    values, best = [], []
    while True:
        try:
            p = next(gen)
        except StopIteration as stop:
            return stop.value
        values.append(p.value)
        best.append(p.best_value)
        yield p, values, best


def _replay_job(sc, cams, optics, ids, value, logs, venue, cancel):
    """Worker job: read the logs, replay the layout (and the venue's cameras)."""
    from camplan.core import occupancy
    from camplan.core.replay import replay, replay_steps, venue_cameras
    from camplan.core.views import view_report

    data = yield from replay_steps(logs, z_R=sc.model.z_R, cancel=cancel)
    out = [(replay(sc, cams, optics, data, name="this layout", ids=ids), value)]
    if venue:
        scan = occupancy.scan_geometry(logs[0])
        if scan.calibrations:
            vids, vc, vopt = venue_cameras(scan)
            e = view_report(sc, vc, vopt).value
            out.append((replay(sc, vc, vopt, data, name="venue cameras (log)", ids=vids), e))
    return out


def _scan(paths, cancel):
    out = []
    for i, p in enumerate(paths):
        if cancel.is_set():
            break
        try:
            occ = yield from read_log_steps(p, None, index=i, files=len(paths))
        except CamplanError as e:
            out.append(f"{Path(p).name}: {e}")
            continue
        out.append(occ.summary)
    return out


class ScriptedPrompts:
    """Answers the window's questions without dialogs (headless runs, tests); records them.

    ``discard``: "save", "discard" or "cancel"; ``distribution``: ("file", path),
    ("uniform", None) or ("cancel", None); ``save_distribution``: True or False.
    """

    def __init__(self, discard="discard", distribution=("cancel", None), save_distribution=True):
        self.answers = {
            "discard": discard,
            "distribution": distribution,
            "save_distribution": save_distribution,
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
