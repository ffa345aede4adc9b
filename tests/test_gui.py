"""The window, offscreen, through pytest-qt."""

import json
import re

import numpy as np
import pytest
from PySide6.QtCore import QSettings, Qt

from camplan.core import Scenario, evaluate
from camplan.core.io.layout import Layout
from camplan.gui.window import ScriptedPrompts
from tests.simgame import SimGame


@pytest.fixture
def settings(tmp_path):
    return QSettings(str(tmp_path / "settings.ini"), QSettings.Format.IniFormat)


@pytest.fixture
def win(qtbot, settings):
    from camplan.gui.app import make_window

    w = make_window(None, settings)
    w.prompts = ScriptedPrompts()
    # These tests were written on the paper's case (fast: no lenses, 50 mm raster).
    assert w.files.new_from_template("paper-f180-2006")
    qtbot.addWidget(w)
    w.resize(1300, 850)
    w.show()
    yield w
    if w.worker is not None:
        w.worker.stop_and_wait()


def run_job(qtbot, win, start, timeout=60_000):
    """Start a job in the window's worker and wait until the window has taken its result."""
    start()
    assert win.worker is not None, win.last_error
    qtbot.waitUntil(lambda: win.worker is None, timeout=timeout)


def test_a_fresh_window_opens_on_division_a_then_on_the_last_plan(qtbot, settings, tmp_path):
    from camplan.core import usecases
    from camplan.gui.app import make_window

    w = make_window(None, settings)
    qtbot.addWidget(w)
    d = w.doc
    assert d.scenario.field.name == "ssl-div-a" and len(d.cameras) == 2
    assert all(o.lens.name == "BFS-U3-51S5C-C-f5" for o in d.optics)
    assert d.value == pytest.approx(usecases.from_template("ssl-div-a").value)
    assert d.report.share == 1.0 and not d.is_dirty()
    names = [a.text() for a in w.template_menu.actions()]
    assert names == [
        "SSL Division A: 2 cameras at 6 m",
        "SSL Division B: 1 camera at 6 m",
        "Paper: F180 2006, 9 cameras at 4 m",
    ]
    w.template_menu.actions()[1].trigger()
    assert d.scenario.field.name == "ssl-div-b" and len(d.cameras) == 1
    assert w.files.save_layout_to(str(tmp_path / "b.json"))
    w.close()
    again = make_window(None, settings)
    qtbot.addWidget(again)
    assert again.doc.path == str(tmp_path / "b.json")
    assert again.doc.scenario.field.name == "ssl-div-b"


def test_window_opens_on_a_ready_plan(win):
    d = win.doc
    assert d.scenario.field.name == "f180-2006" and d.scenario.distribution.source == "uniform"
    assert len(d.cameras) == 9 and len(win.view.markers) == 9
    assert d.value == pytest.approx(evaluate(Scenario.from_preset("f180-2006"), d.cameras))
    assert f"{d.value:.4f}" in win.value_label.text()
    assert win.cameras.table.rowCount() == 9


def test_optimise_through_the_worker(qtbot, win):
    win.optimise.n.setValue(4)
    win.optimise.restarts.setValue(3)
    run_job(qtbot, win, win.jobs.start_optimise)
    r = win.last_result
    assert not r.cancelled and r.restarts == 3
    d = win.doc
    assert len(d.cameras) == 4 and np.allclose(d.cameras, r.cameras)
    assert d.value == pytest.approx(evaluate(d.scenario, d.cameras))
    assert win.optimise.curve.getData()[0] is not None
    assert len(win.optimise.curve.getData()[1]) == r.iterations
    assert win.optimise.best.text().startswith("Objective ")
    # another plan opened: the chart and the lines of this one's optimise are gone
    assert win.files.new_from_template("ssl-div-a")
    assert win.optimise.best.text() == "Best objective: –"
    assert win.optimise.progress.value() == 0
    data = win.optimise.curve.getData()
    assert data[0] is None or len(data[0]) == 0


def test_the_window_jobs_handlers_run_on_the_window_thread(qtbot, win, monkeypatch):
    """The jobs are an object the window owns (not a QObject): the worker's progress and
    its result still reach their handlers on the window's thread, never the worker's
    (a widget touched from another thread corrupts Qt)."""
    import threading

    jobs = win.jobs
    where = []
    for name in ("_optimise_progress", "_optimise_done"):
        real = getattr(jobs, name)

        def spy(item, real=real, name=name):
            where.append((name, threading.current_thread() is threading.main_thread()))
            return real(item)

        monkeypatch.setattr(jobs, name, spy)
    win.optimise.n.setValue(3)
    win.optimise.restarts.setValue(2)
    run_job(qtbot, win, jobs.start_optimise)
    assert {n for n, _ in where} == {"_optimise_progress", "_optimise_done"}
    assert all(on_main for _, on_main in where)
    assert win.worker is None and win.last_result.restarts == 2


def test_cancel_keeps_the_best_so_far(qtbot, win):
    win.optimise.n.setValue(9)
    win.optimise.restarts.setValue(5000)
    win.jobs.start_optimise()
    w = win.worker
    ended = []
    w.sigProgress.connect(lambda item: ended.append(item.progress.completed))
    # cancel once a restart has run to its end (restarts may run side by side)
    qtbot.waitUntil(lambda: bool(ended) and ended[-1] >= 1, timeout=30_000)
    win.jobs.cancel_job()
    # Not qtbot.waitSignal on the worker's signals: pytest-qt's blocker is not a QObject,
    # and a signal from another thread could reach it after it was freed (a segfault).
    qtbot.waitUntil(lambda: win.worker is None, timeout=30_000)  # a bound for a hang only
    r = win.last_result
    assert r.cancelled and 0 < r.restarts < 5000
    assert win.doc.value == pytest.approx(r.value)


@pytest.mark.slow
def test_drag_updates_value_live_and_on_drop(qtbot, win):
    d = win.doc
    before = d.cameras.copy()
    win.layer.setCurrentIndex(1)  # risk map, redrawn while dragging
    win.view.markerDragged(2, 300.0, -400.0, False)
    expected = evaluate(d.scenario, np.vstack([before[:2], [[300, -400, 4000]], before[3:]]))
    qtbot.waitUntil(lambda: "dragging" in win.value_label.text(), timeout=2000)
    assert f"{expected:.4f}" in win.value_label.text()
    win.view.markerDragged(2, 300.0, -400.0, True)
    assert d.cameras[2].tolist() == [300.0, -400.0, 4000.0]
    assert d.value == pytest.approx(expected)
    assert f"{expected:.4f}" in win.value_label.text()
    # undo and redo the move
    d.undo_stack.undo()
    assert np.array_equal(d.cameras, before)
    assert win.view.markers[2].pos().x() == pytest.approx(before[2, 0])
    d.undo_stack.redo()
    assert d.cameras[2, 0] == 300.0


def test_table_edit_moves_the_marker_and_undo(win):
    t = win.cameras.table
    t.item(0, 1).setText("1234.5")
    assert win.doc.cameras[0, 0] == 1234.5
    assert win.view.markers[0].pos().x() == pytest.approx(1234.5)
    t.item(0, 4).setCheckState(Qt.CheckState.Checked)
    assert win.doc.fixed[0] and win.view.markers[0].fixed
    win.doc.undo_stack.undo()
    win.doc.undo_stack.undo()
    assert win.doc.cameras[0, 0] != 1234.5 and not win.doc.fixed[0]
    t.item(1, 2).setText("not a number")
    assert "not a number" in win.last_error


def test_fixed_marker_does_not_move(win):
    win.doc.set_fixed(0, True)
    m = win.view.markers[0]

    class Ev:
        def button(self):
            return Qt.MouseButton.LeftButton

        def ignore(self):
            self.ignored = True

    ev = Ev()
    m.mouseDragEvent(ev)
    assert ev.ignored


def test_save_and_reopen_give_the_same_layout(tmp_path, win, settings):
    path = tmp_path / "plan.json"
    win.doc.move_camera(0, 111.0, 222.0)
    assert win.files.save_layout_to(str(path))
    saved = json.loads(path.read_text())
    assert saved["cameras"][0]["x"] == 111.0
    before = win.doc.cameras.copy()
    win.doc.move_camera(0, -5.0, -5.0)
    assert win.files.open_layout_file(str(path))
    np.testing.assert_allclose(win.doc.cameras, before, atol=1e-3)
    assert win.doc.value == pytest.approx(Layout.load(path).value)
    assert str(path.resolve()) in win.files.recent_files()


def test_bad_file_gets_a_message_and_keeps_the_work(tmp_path, win):
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "camplan-layout", "version": 1}')
    before = win.doc.cameras.copy()
    assert not win.files.open_layout_file(str(bad))
    assert "field" in win.last_error and str(bad) in win.last_error
    assert np.array_equal(win.doc.cameras, before)


def test_logs_load_through_the_worker(qtbot, tmp_path, win):
    log = SimGame().write(tmp_path / "game.log")
    run_job(qtbot, win, lambda: win.jobs.scan_logs([str(log)]))
    teams = [win.distribution.team.itemText(i) for i in range(win.distribution.team.count())]
    assert "Alpha" in teams and "Beta" in teams
    assert "Alpha" in win.distribution.summary.toPlainText()
    win.distribution.team.setCurrentText("Beta")
    win.distribution.src.setCurrentText("vision")
    assert not win.distribution.mirror.isChecked()  # off by default, as on the command line
    win.distribution.mirror.setChecked(True)
    run_job(qtbot, win, win.jobs.build_distribution)
    dist = win.doc.scenario.distribution
    truth = SimGame().expected_counts(
        win.doc.scenario.raster, source="vision", team="Beta", mirror=True
    )
    np.testing.assert_array_equal(dist.counts, truth)
    assert win.doc.value == pytest.approx(evaluate(win.doc.scenario, win.doc.cameras))


@pytest.mark.slow
def test_the_window_builds_from_cached_samples_after_another_choice(
    qtbot, tmp_path, win, monkeypatch
):
    """The window reads two logs in processes and keeps their samples; building
    again with another team or mirroring reads no log, and every build is the core's
    distribution for the same options (also after the options change back)."""
    from camplan.core.logs.occupancy import OccupancyOptions, distribution_steps
    from camplan.core.solver import run as drive

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    root = tmp_path / "xdg" / "camplan" / "samples"
    a = SimGame().write(tmp_path / "a.log")
    b = SimGame(seed=1, colour_swap=True).write(tmp_path / "b.log")
    run_job(qtbot, win, lambda: win.jobs.scan_logs([str(a), str(b)]))
    win.distribution.src.setCurrentText("vision")
    raster = win.doc.scenario.raster

    def core(**opts):
        return drive(distribution_steps([a, b], raster, OccupancyOptions(**opts))).distribution

    import camplan.core.logs.sampling as sampling

    entries = None
    read = []  # the read loop over a log's messages, run in this process (one log of the
    real_read = sampling._read_log  # two is read here, beside one worker process)
    for team, mirror in (("Beta", True), ("Alpha", False), ("yellow", True), ("Beta", True)):
        if entries is not None:  # after the first build: the samples come from the cache
            monkeypatch.setattr(sampling, "_read_log",
                                lambda *a, **k: read.append(1) or real_read(*a, **k))  # fmt: skip
        win.distribution.team.setCurrentText(team)
        win.distribution.mirror.setChecked(mirror)
        run_job(qtbot, win, win.jobs.build_distribution)
        assert read == []  # (before the core's own build below, which reads the logs)
        monkeypatch.setattr(sampling, "_read_log", real_read)
        dist = win.doc.scenario.distribution
        o = win.distribution.options()
        assert (o["team"], o["mirror"]) == (team, mirror)
        np.testing.assert_array_equal(dist.counts, core(**o).counts)
        assert win.doc.value == pytest.approx(evaluate(win.doc.scenario, win.doc.cameras))
        text = win.distribution.summary.toPlainText()
        assert text.count("Built:") == 1 and f"Built: {int(dist.counts.sum())} " in text
        # an entry written again would be a new file (written beside, then renamed)
        now = [(e, e.stat().st_ino) for e in sorted(root.glob("*.samples"))]
        if entries is None:
            entries = now
        else:  # the same files, used again: no log was read again
            assert now == entries
    assert len(entries) >= 2


def test_sweep_and_apply_n(qtbot, win):
    win.sweep.n_from.setValue(2)
    win.sweep.n_to.setValue(4)
    win.sweep.restarts.setValue(2)
    run_job(qtbot, win, win.jobs.start_sweep)
    t = win.sweep.table
    assert [r.n for r in t.rows] == [2, 3, 4]
    assert "exp(-" in win.sweep.fit.text()
    win.jobs.apply_sweep_n(3)
    assert len(win.doc.cameras) == 3
    assert win.doc.value == pytest.approx(t.rows[1].value)
    win.jobs.apply_sweep_n(4)  # another count of the same sweep: the same problem
    assert len(win.doc.cameras) == 4
    assert win.doc.value == pytest.approx(t.rows[2].value)
    # Before: a zone added after the sweep vanished when a count was applied (and after
    # Open, the whole swept plan replaced the opened one). Now the sweep is stale.
    errors = len(win.error_log)
    win.mount.add_shape("forbidden", [-200, 800, 200, 1000])
    plan = win.doc.plan
    win.jobs.apply_sweep_n(3)
    assert win.doc.plan is plan and len(win.error_log) == errors + 1
    assert "the sweep's layout of N = 3 was not applied" in win.last_error
    assert "Run the sweep again" in win.last_error
    win.doc.undo_stack.undo()  # back to the problem it was swept on: it applies again
    win.jobs.apply_sweep_n(2)
    assert len(win.doc.cameras) == 2 and win.doc.value == pytest.approx(t.rows[0].value)


def test_a_robust_plan_dragged_says_its_objective_is_not_the_robust_one(qtbot, win, tmp_path):
    # Before: the header went from the mean over failures (58.66 mm) to plain E" (19.49
    # mm) after a small drag, both called "Objective".
    from camplan.core.cli import main
    from camplan.core.words import mm

    path = tmp_path / "r.json"
    argv = ["optimize", "--preset", "ssl-div-a", "--cameras", "3", "--camera",
            "BFS-U3-51S5C-C-f6", "--height", "6000", "--orientation", "0,0,0", "--robust", "n-1",
            "--restarts", "1", "--grid-step", "200", "--quiet", "--out", str(path)]  # fmt: skip
    assert main(argv) == (0 if Layout.load(path).headline.met else 3)
    assert win.files.open_layout_file(str(path))
    robust = Layout.load(path).solver["robust"]["value"]
    assert f"Objective {mm(robust)}   " in win.value_label.text()
    c = win.doc.cameras[0]
    win.on_drop(0, float(c[0]) + 50.0, float(c[1]))
    qtbot.waitUntil(lambda: not win.doc.scoring, timeout=10_000)
    text = win.value_label.text() + win.value_label.toolTip()
    assert "the robust n-1 figure is not recomputed after an edit" in text
    assert f"Objective {mm(win.doc.report.objective)} (without" in text
    win.doc.undo_stack.undo()
    qtbot.waitUntil(lambda: not win.doc.scoring, timeout=10_000)
    assert f"Objective {mm(robust)}   " in win.value_label.text()
    assert "not recomputed" not in win.value_label.text()


def test_a_result_for_a_plan_no_longer_open_is_not_applied(qtbot, win):
    # Before: a plan opened while another was optimised received that plan's result
    # (its trusses, distribution and lens), and Save wrote it into the opened file.
    win.optimise.n.setValue(3)
    win.optimise.restarts.setValue(4)
    win.jobs.start_optimise()
    assert win.worker is not None
    # (the job's end is handled on this thread: it cannot land before these lines)
    assert win.files.new_from_template("ssl-div-a")
    opened = win.doc.plan
    errors = len(win.error_log)
    qtbot.waitUntil(lambda: win.worker is None, timeout=60_000)
    assert win.doc.plan is opened and len(win.doc.cameras) == len(opened.cameras)
    assert len(win.error_log) == errors + 1
    assert "the optimised layout was not applied. Optimise again." in win.last_error
    assert [tuple(m.pos().toTuple()) for m in win.view.markers] == [
        (float(c[0]), float(c[1])) for c in opened.cameras
    ]
    # a drag while it runs changes no part of the problem: the result is applied
    win.optimise.n.setValue(3)
    win.jobs.start_optimise()
    win.on_drop(0, 100.0, 100.0)
    qtbot.waitUntil(lambda: win.worker is None, timeout=60_000)
    assert len(win.doc.cameras) == 3 and win.doc.solver_info is not None
    assert len(win.error_log) == errors + 1


def test_close_mid_run_stops_the_worker(qtbot, settings):
    from camplan.gui.app import make_window

    w = make_window(None, settings)
    qtbot.addWidget(w)
    w.show()
    w.optimise.restarts.setValue(5000)
    w.jobs.start_optimise()
    worker = w.worker
    seen: list = []  # (not qtbot.waitSignal: see test_cancel_keeps_the_best_so_far)
    worker.sigProgress.connect(lambda item: seen.append(1))
    qtbot.waitUntil(lambda: bool(seen), timeout=30_000)
    before = w.doc.cameras.copy()
    w.optimise.seed.setValue(77)  # changed while the job runs: saved by the close itself
    w.close()
    assert worker.isFinished() and w.worker is None
    assert int(settings.value("params/seed")) == 77  # (start_optimise saved the old one)
    assert np.array_equal(w.doc.cameras, before)  # the stopped solve was not applied


def test_settings_survive_a_restart(qtbot, settings):
    from camplan.gui.app import make_window

    a = make_window(None, settings)
    qtbot.addWidget(a)
    a.optimise.n.setValue(6)
    a.optimise.seed.setValue(42)
    a.close()
    b = make_window(None, settings)
    qtbot.addWidget(b)
    assert b.optimise.seed.value() == 42
    assert b.settings.value("window/geometry") is not None


@pytest.mark.slow
def test_screenshot_and_exports_are_real_pictures(tmp_path, win):
    from PySide6.QtGui import QImage

    from camplan.gui.app import write_screenshot

    shot = tmp_path / "shot.png"
    sheet_png, sheet_pdf, view_png = (tmp_path / n for n in ("s.png", "s.pdf", "v.png"))
    win.files.export_sheet(str(sheet_png))
    win.files.export_sheet(str(sheet_pdf))
    win.files.export_view(str(view_png))
    assert sheet_pdf.read_bytes()[:5] == b"%PDF-"
    write_screenshot(win, str(shot), (1200, 800))
    for path in (shot, sheet_png, view_png):
        img = QImage(str(path))
        assert img.width() > 300 and img.height() > 300
        arr = np.frombuffer(
            img.convertToFormat(QImage.Format.Format_RGB32).constBits(), np.uint8
        ).reshape(img.height(), img.width(), 4)[..., :3]
        assert arr.std() > 20, f"{path.name} looks blank"
        assert len(np.unique(arr.reshape(-1, 3)[::97], axis=0)) > 20


def test_lenses_and_mounting_in_the_window(qtbot, win):
    from camplan.core.vision.views import view_report

    m = win.mount
    m.lens.setCurrentText("1/1.8in-1280x1024-f4")
    m._apply_lens()
    d = win.doc
    assert all(o.lens is not None and o.lens.resolution == (1280, 1024) for o in d.optics)
    rep = view_report(d.scenario, d.cameras, d.optics)
    assert d.value == pytest.approx(rep.value)
    assert "playing area seen" in m.info.text()
    assert len(win.view.overlays.items["footprints"]) == 2 * len(d.cameras)
    assert "1/1.8in" in win.cameras.table.item(0, 5).text()
    # one camera gets another lens, turned 90 degrees
    # (selecting a camera shows its lens; the panel changes the plan only when applied)
    win.cameras.table.selectRow(1)
    assert m.lens.currentText() == "1/1.8in-1280x1024-f4"
    m.lens.setCurrentText("2/3in-2448x2048-f6")
    m.yaw.setValue(90)
    assert d.optics[1].lens.resolution == (1280, 1024)
    m._apply_lens(selected=True)
    assert d.optics[1].lens.resolution == (2448, 2048) and d.optics[1].orientation.yaw == 90
    assert d.optics[0].lens.resolution == (1280, 1024)
    assert "p/y/r 0/90/0" in win.cameras.table.item(1, 5).text()
    d.undo_stack.undo()
    assert d.optics[1].lens.resolution == (1280, 1024)
    m.yaw.setValue(0)
    m.lens.setCurrentText("1/1.8in-1280x1024-f4")
    # a truss typed in, a forbidden zone placed with two clicks
    m.kind.setCurrentIndex(0)
    m.values.setText("-2000,1000,2000,1000")
    m._add_typed()
    m.kind.setCurrentIndex(2)
    win.start_placing("forbidden")
    assert win.statusBar().currentMessage() == (
        "Click the first point of the forbidden zone on the field"
    )
    win.on_field_clicked(-300.0, -2000.0)
    assert win.statusBar().currentMessage() == "Click the second point of the forbidden zone"
    win.on_field_clicked(300.0, 2000.0)
    # the prompt is not left up once the zone is placed
    placed = win.statusBar().currentMessage()
    assert placed == "Placed the forbidden zone: -300, -2000, 300, 2000 mm"
    c = d.constraints
    assert len(c.trusses) == 1 and len(c.forbidden) == 1
    assert c.forbidden[0].poly[:, 0].min() == -300 and m.list.count() == 2
    assert len(win.view.overlays.items["constraints"]) >= 3
    d.undo_stack.undo()
    assert len(d.constraints.forbidden) == 0
    d.undo_stack.redo()
    # optimise on the truss through the worker
    win.optimise.n.setValue(2)
    win.optimise.restarts.setValue(2)
    run_job(qtbot, win, win.jobs.start_optimise)
    assert np.allclose(d.cameras[:, 1], 1000.0)
    assert all(o.lens is not None for o in d.optics)
    for layer in (2, 3):
        win.layer.setCurrentIndex(layer)
    path = win.settings.fileName() + ".layout.json"
    assert win.files.save_layout_to(path)
    back = Layout.load(path)
    assert len(back.constraints.trusses) == 1 and back.optics[0].lens is not None


def test_replay_panel(qtbot, tmp_path, win):
    from camplan.core.replay import replay
    from camplan.core.solver import run

    log = SimGame().write(tmp_path / "game.log")
    win.jobs.set_replay_logs([str(log)])
    run_job(qtbot, win, win.jobs.start_replay)
    res = win.replay_panel.results
    # The window replays through the same use case as `camplan replay`: same names.
    assert [r.name for r, _ in res] == ["this layout", f"venue cameras of {log}"]
    from camplan.core import usecases

    data = run(usecases.replay_steps([("this layout", win.doc.plan)], [log])).data
    assert data.period_s == pytest.approx(1 / 60)  # the replay's default rate
    want = replay(win.doc.scenario, win.doc.cameras, win.doc.optics, data)
    assert res[0][0].lost_share == pytest.approx(want.lost_share)
    assert res[0][0].ball_in_robot_share == pytest.approx(want.ball_in_robot_share)
    assert res[0][0].dropouts == want.dropouts
    assert "/min" in win.replay_panel.table.item(0, 4).text()
    assert "left out" in win.replay_panel.table.item(0, 5).text()
    assert win.replay_panel.table.rowCount() == 2
    assert "%" in win.replay_panel.table.item(0, 1).text()
    assert win.layer.currentIndex() == 4 and win.layers.loss_map is not None
    # the last column says each layout's coverage, in the core's words for the same plan
    core = run(usecases.replay_steps([("this layout", win.doc.plan)], [log], venue=True))
    col = len(win.replay_panel.COLS) - 1
    assert win.replay_panel.COLS[col] == "coverage"
    for i in range(2):
        h = core.scored[i].headline
        assert win.replay_panel.table.item(i, col).text() == h.coverage_brief
        assert win.replay_panel.table.item(i, col).toolTip() == h.lines()[1]
    assert win.replay_panel.table.item(0, col).text() == "no lens"
    # with a lens and an overlap of 5 cameras that leave part of the field short, the row
    # says so (in red, the holes in its tooltip), as the core scores the plan after the edits
    win.mount.lens.setCurrentText("1/1.8in-1280x1024-f4")
    win.mount._apply_lens()
    win.mount.k.setValue(5)
    assert win.doc.plan.coverage_k == 5
    run_job(qtbot, win, win.jobs.start_replay)
    want = usecases.score(win.doc.plan).headline
    assert want.lensed and not want.met
    cell = win.replay_panel.table.item(0, col)
    assert cell.text() == want.coverage_brief == f"{100 * want.share:.1f} % NOT MET (k = 5)"
    assert cell.toolTip() == want.lines()[1] and cell.toolTip().startswith("COVERAGE NOT MET")
    assert cell.foreground().color().red() > 150
    again = run(usecases.replay_steps([("this layout", win.doc.plan)], [log]))
    assert win.replay_panel.results[0][1] == pytest.approx(again.rows[0][2])
    # the overlap undone: coverage is met again, and the next replay says so
    win.doc.undo_stack.undo()
    assert win.doc.plan.coverage_k == 1
    run_job(qtbot, win, win.jobs.start_replay)
    met = usecases.score(win.doc.plan).headline
    cell = win.replay_panel.table.item(0, col)
    assert met.met and cell.text() == met.coverage_brief == "100.0 % met (k = 1)"
    assert cell.toolTip().startswith("coverage met: ") and cell.foreground().color().red() < 150
    # a layout that breaks a mounting constraint: said in the column too, each in the tooltip
    from camplan.core.model.constraints import Constraints, Zone

    c = win.doc.plan.constraints
    fenced = win.doc.plan.replace(constraints=Constraints(
        regions=[Zone.rect(-100.0, -100.0, 100.0, 100.0)], min_spacing=c.min_spacing))  # fmt: skip
    lay = usecases.score(fenced)
    assert lay.violations and lay.headline.met
    win.replay_panel.show_results(win.replay_panel.results[:1], [lay])
    cell = win.replay_panel.table.item(0, col)
    assert cell.text() == f"100.0 % met (k = 1); {len(lay.violations)} constraint(s) NOT MET"
    assert cell.toolTip().splitlines()[1:] == [f"NOT MET: {v}" for v in lay.violations]
    assert cell.foreground().color().red() > 150


# -- issue 10: the window solves exactly the plan it shows ---------------------------------------
DIV_A_ARGS = [
    "--preset", "ssl-div-a", "--height", "6000", "--camera", "1/1.8in-1280x1024-f4",
    "--orientation", "0,90,0", "--keep-orientation", "--truss=-6000,-3000,6000,-3000",
    "--truss=-6000,3000,6000,3000",
    "--forbid=-4000,-5000,-2000,5000", "--grid-step", "200", "--restarts", "3", "--quiet",
]  # fmt: skip


@pytest.fixture
def div_a_plan(tmp_path):
    from camplan.core.cli import main

    path = tmp_path / "plan.json"
    assert main(["optimize", "--cameras", "4", *DIV_A_ARGS, "--out", str(path)]) == 0
    return path


def _feasible_on_trusses(doc):
    zone = doc.constraints.forbidden[0]
    for c, o in zip(doc.cameras, doc.optics):
        assert abs(abs(c[1]) - 3000) < 1e-6 and not zone.contains(c[:2], tol=-1.0)
        assert o.lens.name == "1/1.8in-1280x1024-f4" and o.orientation.yaw == 90
    assert doc.violations == []


def test_open_then_optimise_keeps_lenses_and_constraints(qtbot, win, div_a_plan):
    from camplan.core import usecases
    from camplan.core.io.layout import Layout

    assert win.files.open_layout_file(str(div_a_plan))
    d = win.doc
    # The lens panel shows the plan's lens, not "none".
    assert win.mount.lens.currentText() == "1/1.8in-1280x1024-f4"
    assert win.mount.yaw.value() == 90
    # A lens picked but never applied is not used.
    win.mount.lens.setCurrentIndex(0)
    win.optimise.n.setValue(4)
    win.optimise.seed.setValue(1)
    run_job(qtbot, win, win.jobs.start_optimise)
    _feasible_on_trusses(d)
    core = usecases.solve(Layout.load(div_a_plan).plan, 4, seed=1, restarts=3)
    assert d.value == pytest.approx(core.layout.value, rel=1e-9)
    np.testing.assert_allclose(d.cameras, core.layout.cameras)
    assert d.report.objective == pytest.approx(core.layout.report.objective, rel=1e-9)


@pytest.mark.slow
def test_optimise_on_the_replay_equals_the_core_then_undo_and_the_other_method(
    qtbot, tmp_path, win, div_a_plan
):
    """The replay panel's "Optimise on these logs" is ``optimize --replay-log``: the
    opened Division A plan (lens, trusses, zone) solved with the Optimise panel's settings,
    its restarts ranked by the replay of a simulated Division A match and the best
    polished by the chosen method, as the core does it for the same plan; the layout
    applied (feasible), its replay in the window is the search's figure, undo restores
    the opened layout, and the compass search from there is the core's too."""
    from dataclasses import replace

    from camplan.core import usecases
    from camplan.core.records import CompassPass, DescentStage, Ranked, SearchStage
    from camplan.core.replay import SMOOTH_WIDTHS_MM
    from camplan.core.solver import run
    from camplan.core.words import search_note
    from camplan.gui.jobs import Charted
    from tests.simgame import MatchParams, SimMatch

    div_a = MatchParams(field_length=12000.0, field_width=9000.0, robots_per_team=11)
    log = str(SimMatch(duration_s=15.0, seed=2, params=div_a).write(tmp_path / "a.log"))
    assert win.files.open_layout_file(str(div_a_plan))
    d = win.doc
    opened = d.cameras.copy()
    assert not win.replay_panel.optimise.isEnabled()
    win.jobs.set_replay_logs([log])
    assert win.replay_panel.optimise.isEnabled()
    win.optimise.n.setValue(4)
    win.optimise.seed.setValue(1)
    win.optimise.restarts.setValue(3)
    win.replay_panel.method.setCurrentIndex(1)
    seen, notes, bests, show = [], [], [], win.jobs._replay_optimise_progress
    headers = []

    def follow(p):  # what the window was told as the job went, and what it said
        seen.append(p)
        show(p)
        notes.append(win.replay_panel.note.text())
        bests.append(win.optimise.best.text())
        if isinstance(p, SearchStage) and p.cameras is not None:
            headers.append((p, win.value_label.text()))

    win.jobs._replay_optimise_progress = follow
    run_job(qtbot, win, win.jobs.start_replay_optimise, timeout=120_000)
    plan = Layout.load(div_a_plan).plan
    want, choice, data = run(usecases.replay_objective_steps(plan, [log], 4, "descent", seed=1,
                                                       restarts=3))  # fmt: skip
    # live: the E''' solve's chart, then the ranking and the descent's stages as they end
    solve_items = [p for p in seen if isinstance(p, Charted)]
    assert solve_items and len(win.optimise.curve.getData()[0]) == len(solve_items[-1].values)
    stages = [p for p in seen if isinstance(p, SearchStage)]
    ranked = Ranked(
        layouts=4,  # the 3 restarts and the plan's own layout
        lost_share=choice.ranked[0]["lost_share"],
        words="3 restart layouts (and the plan's current layout)",
    )
    # the worker forwards the latest record at most every 50 ms: the ranking's may be
    # dropped for the first stage's, but what arrives is the search's own (the cameras and
    # optics, shown as it goes, are not compared)
    assert all(replace(p, warnings=()) == ranked for p in stages if isinstance(p, Ranked))
    assert search_note(ranked)[1] == (
        "Ranked 3 restart layouts (and the plan's current layout): the best loses "
        f"{100 * ranked.lost_share:.2f} % of "
        "samples. Polishing it…"
    )
    last = [p for p in stages if isinstance(p, DescentStage)][-1]  # the last always arrives
    assert last.record() == choice.polish["stages"][-1]
    assert last.width_mm == SMOOTH_WIDTHS_MM[-1] == 25.0
    assert (last.step, last.steps) == (4, 4) and search_note(last)[0] == 1.0
    # the header gives the drawn layout's share, saying when it is the mirrored samples'
    p, text = headers[-1]
    assert p is last and text.startswith(
        f"Lost share {100 * last.exact:.2f} % of the samples mirrored for the layout drawn"
    )
    for p, text in headers:
        assert ("of the samples mirrored" in text) == (not isinstance(p, Ranked))
    assert any(f"Smoothed descent: {100 * last.exact:.2f} % lost at width 25 mm" in t
               for t in notes)  # fmt: skip
    # the solve's end: its bar full and its best said, before the search's end
    assert win.optimise.progress.value() == 1000
    best_solved = min(solve_items[-1].best)
    assert f"Best objective: {best_solved:.4f} mm; now the search on the replay (Replay tab)" in (
        bests
    )
    assert win.statusBar().currentMessage() == win.replay_panel.note.text()
    np.testing.assert_allclose(d.cameras, want.cameras)
    assert d.value == pytest.approx(want.value, rel=1e-9)
    got = win.last_replay_choice
    assert got.polish["method"] == "descent" and got.lost_share == choice.lost_share
    assert got.ranked == choice.ranked and len(got.ranked) == 4  # 3 restarts, the plan's
    assert [r["restart"] for r in got.ranked].count("plan") == 1
    _feasible_on_trusses(d)
    note = win.replay_panel.note.text()
    assert f"{100 * choice.lost_share:.2f} % after ranking 3 restart layouts" in note
    assert re.search(r"smoothed descent \(4 stages, [0-9.]+ s, fitted at 15 Hz\)", note), note
    assert f"E''': {want.value:.4f} mm for the layout optimised" in win.optimise.best.text()
    head = d.headline  # the header: the plan's objective, E''' and coverage, not the search's
    assert win.value_label.text().startswith(head.text())
    # the chosen layout's replay is shown at once, beside the plan's before: the rows, the
    # chosen one's loss map
    shown = win.replay_panel.results
    assert [r.name for r, _ in shown] == ["optimised on the replay", "the plan's layout before"]
    assert shown[0][0].lost_share == choice.lost_share
    assert shown[0][0].dropouts == usecases.replay(want.plan, data).dropouts
    assert shown[1][0].lost_share == pytest.approx(choice.current["lost_share"])
    assert win.layers.loss_map is shown[0][0].loss_map and win.replay_panel.table.rowCount() == 2
    # both rows say their coverage, as the core scores the chosen layout and the plan before
    col = len(win.replay_panel.COLS) - 1
    for i, lay in enumerate((want, usecases.score(plan))):
        assert win.replay_panel.table.item(i, col).text() == lay.headline.coverage_brief != ""
    run_job(qtbot, win, win.jobs.start_replay)
    assert win.replay_panel.results[0][0].lost_share == pytest.approx(choice.lost_share)
    d.undo_stack.undo()
    np.testing.assert_allclose(d.cameras, opened)
    assert win.replay_panel.table.rowCount() == 0 and win.layers.loss_map is None  # stale: cleared
    win.replay_panel.method.setCurrentIndex(0)
    run_job(qtbot, win, win.jobs.start_replay_optimise, timeout=120_000)
    want, choice, data = run(usecases.replay_objective_steps(plan, [log], 4, "compass", seed=1,
                                                       restarts=3))  # fmt: skip
    np.testing.assert_allclose(d.cameras, want.cameras)
    assert win.last_replay_choice.polish["method"] == "compass"
    assert win.last_replay_choice.lost_share == choice.lost_share
    assert "compass search (" in win.replay_panel.note.text()
    passes = [p for p in seen if isinstance(p, CompassPass)]
    assert passes and passes[-1].evaluations == choice.polish["evaluations"]
    assert passes[-1].max_evaluations == 300
    assert any(f"Compass search: {100 * passes[-1].lost_share:.2f} % lost after "
               f"{passes[-1].evaluations} replays" in t for t in notes)  # fmt: skip
    assert search_note(passes[-1])[0] == passes[-1].evaluations / 300
    _feasible_on_trusses(d)
    # the search with the samples mirrored (the default, as in the core), then without
    assert passes[-1].mirrored is True and "(samples mirrored)…" in search_note(passes[-1])[1]
    assert win.last_replay_choice.polish["searched"] == choice.polish["searched"]
    assert "searched with the samples mirrored (" in win.replay_panel.note.text()
    win.replay_panel.mirror.setChecked(False)
    seen.clear()
    plan_now = d.plan  # the compass search's layout is the plan's now (it is ranked too)
    run_job(qtbot, win, win.jobs.start_replay_optimise, timeout=120_000)
    want, choice, data = run(usecases.replay_objective_steps(plan_now, [log], 4, "compass",
                                                       seed=1, restarts=3,
                                                       mirror=False))  # fmt: skip
    np.testing.assert_allclose(d.cameras, want.cameras)
    got = win.last_replay_choice
    assert got.polish["mirrored"] is False and got.lost_share == choice.lost_share
    assert got.polish["evaluations"] == choice.polish["evaluations"]
    assert "mirrored" not in win.replay_panel.note.text()
    assert all(not p.mirrored for p in seen if isinstance(p, SearchStage))
    _feasible_on_trusses(d)


def test_the_search_on_the_replay_moves_the_cameras_live_and_a_failure_puts_them_back(
    qtbot, tmp_path, win, monkeypatch
):
    """Each stage of the search draws its cameras on the field; a search that fails after
    a stage leaves the plan's cameras drawn (and the plan unchanged), not the stage's."""
    from camplan.core import usecases
    from camplan.core.errors import CamplanError
    from camplan.core.records import Ranked, SearchStage
    from camplan.core.solver import camera_order
    from tests.simgame import SimMatch

    log = str(SimMatch(duration_s=10.0, seed=2).write(tmp_path / "b.log"))
    real = usecases.replay_objective_search
    drawn, losses = [], []

    def failing(plan, solved, data, logs=(), method="compass", *, cancel=None, mirror=True):
        for st in real(plan, solved, data, logs, method, cancel=cancel, mirror=mirror):
            yield st
            if isinstance(st, Ranked):
                drawn.append(st.cameras.copy())
                losses.append(st.lost_share)
                raise CamplanError("the search broke after the ranking")

    monkeypatch.setattr(usecases, "replay_objective_search", failing)
    win.jobs.set_replay_logs([log])
    win.optimise.n.setValue(2)
    win.optimise.restarts.setValue(3)
    before = win.doc.cameras.copy()
    shown = []
    show = win.jobs._replay_optimise_progress

    headers = []

    def follow(p):
        show(p)
        if isinstance(p, SearchStage) and p.cameras is not None:
            shown.append([(m.pos().x(), m.pos().y()) for m in win.view.markers])
            headers.append(win.value_label.text())

    win.jobs._replay_optimise_progress = follow
    run_job(qtbot, win, win.jobs.start_replay_optimise)
    assert "the search broke after the ranking" in win.last_error
    n_fixed = int(win.doc.fixed.sum()) if len(win.doc.fixed) else 0
    live = drawn[-1][camera_order(drawn[-1], n_fixed)]  # numbered as the result would be
    np.testing.assert_allclose(shown[-1], live[:, :2])  # the stage's, live
    np.testing.assert_array_equal(win.doc.cameras, before)
    now = [(m.pos().x(), m.pos().y()) for m in win.view.markers]
    np.testing.assert_allclose(now, before[:, :2])
    assert headers[-1].startswith(f"Lost share {100 * losses[-1]:.2f} % for the layout drawn")
    assert win.value_label.text().startswith(win.doc.headline.text())  # the plan's


def test_the_replay_tab_says_what_reading_warned_of_and_when_a_job_stopped(qtbot, tmp_path,
                                                                            win):  # fmt: skip
    """A Division B log replayed on the window's F180 plan: the tab and the status bar say
    the log's field is another size (the core's warning, word for word); an optimise on
    a log that cannot be replayed is refused before any restart is solved, and the tab
    says it stopped instead of showing the last progress."""
    from camplan.core import usecases
    from camplan.core.records import SearchStage
    from tests.simgame import SimMatch

    log = str(SimMatch(duration_s=5.0, seed=2).write(tmp_path / "b.log"))
    win.jobs.set_replay_logs([log])
    run_job(qtbot, win, win.jobs.start_replay)
    core = run_core_replay(usecases, win.doc.plan, log, venue=True)
    want = core.data.warnings + core.venue_notes  # what reading warned of, then the venue's
    assert any("the log's field differs from" in w for w in want)
    assert any("gives a position but no rotation" in w for w in core.venue_notes)
    assert win.last_replay_warnings == want
    note = win.replay_panel.note.text()
    assert note == f"Read with {len(want)} warning(s): " + "; ".join(want)
    assert win.replay_panel.table.rowCount() == len(win.last_replay.rows) >= 1
    # optimising on it: every stage's note says the warning too, not only the last
    notes, show = [], win.jobs._replay_optimise_progress

    def follow(p):
        show(p)
        if isinstance(p, SearchStage):
            notes.append(win.replay_panel.note.text())

    win.jobs._replay_optimise_progress = follow
    win.optimise.n.setValue(2)
    win.optimise.restarts.setValue(2)
    run_job(qtbot, win, win.jobs.start_replay_optimise)
    read = core.data.warnings  # the optimise replays the layouts only, not the venue's
    line = f"Read with {len(read)} warning(s): " + "; ".join(read)
    assert notes and all(t.endswith("\n" + line) for t in notes), notes
    assert win.replay_panel.note.text().endswith("\n" + line)
    win.jobs._replay_optimise_progress = show
    bad = tmp_path / "text.log"
    bad.write_text("not a log at all")
    win.jobs.set_replay_logs([log, str(bad)])
    win.optimise.n.setValue(2)
    before = win.doc.cameras.copy()
    run_job(qtbot, win, win.jobs.start_replay_optimise)
    assert "text.log" in win.last_error and "not an SSL log" in win.last_error
    assert win.replay_panel.note.text().startswith("Stopped: ")
    assert "not an SSL log" in win.replay_panel.note.text()
    assert len(win.optimise.curve.getData()[0] or []) == 0  # no restart was solved
    np.testing.assert_array_equal(win.doc.cameras, before)


def run_core_replay(usecases, plan, log, venue=False):
    from camplan.core.solver import run

    return run(usecases.replay_steps([("this layout", plan)], [log], venue=venue))


def test_a_cancelled_optimise_on_the_replay_applies_the_best_so_far(qtbot, tmp_path, win,
                                                                     monkeypatch):  # fmt: skip
    """Cancel while the restarts are ranked: the window applies the layout ranked best so
    far (the first restart's, unpolished), says it was cancelled, and shows that layout's
    replay; cancelled before the logs are read, it applies the best E''' layout."""
    from camplan.core import usecases
    from tests.simgame import SimMatch

    log = str(SimMatch(duration_s=10.0, seed=2).write(tmp_path / "b.log"))
    real = usecases.replay_objective_search

    def cancelled_at_once(plan, solved, data, logs=(), method="compass", *, cancel=None,
                          mirror=True):  # fmt: skip
        win.worker.cancel_event.set()  # as the Cancel button does, once the search started
        assert cancel.is_set()  # the search is told
        return (yield from real(plan, solved, data, logs, method, cancel=cancel,
                                mirror=mirror))  # fmt: skip

    monkeypatch.setattr(usecases, "replay_objective_search", cancelled_at_once)
    win.jobs.set_replay_logs([log])
    win.optimise.n.setValue(2)
    win.optimise.restarts.setValue(3)
    run_job(qtbot, win, win.jobs.start_replay_optimise)
    got = win.last_replay_choice
    assert got.polish["cancelled"] is True and len(got.ranked) == 1
    assert got.polish["evaluations"] == 0
    assert "(cancelled: best so far)" in win.replay_panel.note.text()
    assert win.replay_panel.results[0][0].lost_share == got.lost_share
    np.testing.assert_allclose(win.doc.cameras, got.cameras)
    read = usecases._replay_read

    def cancelled_while_reading(logs, options, z_R, cancel=None, jobs=1, field=None):
        cancel.set()
        return (yield from read(logs, options, z_R=z_R, cancel=cancel, jobs=jobs, field=field))

    monkeypatch.setattr(usecases, "_replay_read", cancelled_while_reading)
    run_job(qtbot, win, win.jobs.start_replay)  # the plain replay, cancelled: no error, no row
    assert win.last_error is None  # a cancel is not an error
    assert "Cancelled before any sample was read." in win.replay_panel.note.text()
    plan = win.doc.plan
    run_job(qtbot, win, win.jobs.start_replay_optimise)
    assert win.last_replay_choice is None, win.last_error
    assert "Cancelled before the replay" in win.replay_panel.note.text()
    want = usecases.solve(plan, 2, seed=win.optimise.seed.value(), restarts=3)
    np.testing.assert_allclose(win.doc.cameras, want.layout.cameras)
    assert win.replay_panel.table.rowCount() == 0  # the first layout's replay was cleared


def test_sweep_and_apply_keep_the_plan(qtbot, win, div_a_plan):
    from camplan.core import usecases
    from camplan.core.io.layout import Layout

    assert win.files.open_layout_file(str(div_a_plan))
    win.sweep.n_from.setValue(2)
    win.sweep.n_to.setValue(3)
    win.sweep.restarts.setValue(2)
    run_job(qtbot, win, win.jobs.start_sweep)
    win.jobs.apply_sweep_n(3)
    d = win.doc
    assert len(d.cameras) == 3
    _feasible_on_trusses(d)
    from camplan.core.solver import run

    core = run(usecases.sweep_steps(Layout.load(div_a_plan).plan, [2, 3], restarts=2))
    assert d.value == pytest.approx(core.layout(3).value, rel=1e-9)
    d.undo_stack.undo()
    assert len(d.cameras) == 4


def test_drag_slides_along_the_allowed_truss_piece(qtbot, win, div_a_plan):
    assert win.files.open_layout_file(str(div_a_plan))
    d = win.doc
    i = int(np.argmin(d.cameras[:, 0]))  # a camera on the left piece
    y = d.cameras[i, 1]
    win.on_drag(i, -3000.0, y + 700)  # into the forbidden strip, off the truss
    assert win._preview[i, :2] == pytest.approx([-4000.0, y])
    win.on_drop(i, -3000.0, y + 700)
    assert d.cameras[i, :2] == pytest.approx([-4000.0, y]) and d.violations == []
    # A camera placed into the zone by typing is flagged and drawn red.
    d.move_camera(i, -3000.0, y, text="Edit camera")
    assert d.violations and i in d.violating_cameras()
    assert win.view.markers[i].bad
    assert "NOT MET: camera" in win.value_label.text()
    d.undo_stack.undo()
    assert not d.violations and not win.view.markers[i].bad


def test_derived_pictures_are_fresh_when_a_change_is_announced(qtbot, win):
    from camplan.core.vision.views import view_report

    d = win.doc
    win.mount.lens.setCurrentText("1/1.8in-1280x1024-f4")
    win.mount._apply_lens()
    seen = []

    def check():
        rep = view_report(d.scenario, d.cameras, d.optics, d.coverage_k)
        seen.append((d.report.share, rep.share, len(d.report.holes), len(rep.holes)))

    d.sigCamerasChanged.connect(check)
    d.sigScenarioChanged.connect(check)
    win.model_panel.camera_height.setValue(1500)
    win.model_panel._apply()
    assert seen and all(a == b and h == k for a, b, h, k in seen)
    assert np.all(d.cameras[~d.fixed, 2] == 1500)
    # The holes drawn are the report's.
    assert len(win.view.overlays.items.get("holes", [])) >= (1 if len(d.report.holes) else 0)


def test_undo_covers_the_plan_and_unsaved_changes_are_marked(qtbot, win, tmp_path):
    d = win.doc
    cams = d.cameras.copy()
    d.move_camera(0, 100.0, 100.0)
    assert win.windowTitle().endswith("*")
    win.field_panel.preset.setCurrentText("ssl-div-b")
    assert d.scenario.field.name == "ssl-div-b"
    d.undo_stack.undo()  # undoes the preset, not the camera move
    assert d.scenario.field.name == "f180-2006" and d.cameras[0, 0] == 100.0
    win.model_panel.r_R.setValue(80)
    win.model_panel._apply()
    assert d.scenario.model.r_R == 80
    d.undo_stack.undo()
    assert d.scenario.model.r_R == 90
    # New asks first; "cancel" keeps the plan.
    win.prompts.answers["discard"] = "cancel"
    win.files.new_plan()
    assert d.cameras[0, 0] == 100.0 and ("discard", None) in win.prompts.asked
    assert win.files.save_layout_to(str(tmp_path / "p.json"))
    assert not win.windowTitle().endswith("*") and "p.json" in win.windowTitle()
    # Opening a plan empties the undo stack: undo never mixes two plans.
    assert win.files.open_layout_file(str(tmp_path / "p.json"))
    assert not d.undo_stack.canUndo()
    d.undo_stack.undo()
    assert d.cameras[0, 0] == 100.0
    np.testing.assert_allclose(d.cameras[1:], cams[1:], atol=1e-3)


def test_distribution_round_trip_through_the_window(qtbot, win, tmp_path):
    from camplan.core import Distribution
    from camplan.core.cli import main

    sc = Scenario.from_preset("f180-2006", grid_step=100)
    p = np.ones(sc.raster.shape)
    p[:12] = 9.0
    Distribution(sc.raster.x, sc.raster.y, p, source="made").save(tmp_path / "D.npz")
    plan = tmp_path / "p.json"
    argv = [
        "optimize",
        "--preset",
        "f180-2006",
        "--cameras",
        "3",
        "--distribution",
        str(tmp_path / "D.npz"),
    ]
    assert main([*argv, "--restarts", "2", "--quiet", "--out", str(plan)]) == 0
    value = json.loads(plan.read_text())["objective"]["value"]
    assert win.files.open_layout_file(str(plan))
    assert win.doc.value == pytest.approx(value, rel=1e-6)
    out = tmp_path / "sub" / "q.json"
    out.parent.mkdir()
    assert win.files.save_layout_to(str(out))
    assert win.files.open_layout_file(str(out))
    assert win.doc.value == pytest.approx(value, rel=1e-6)
    assert Layout.load(out).value == pytest.approx(value, rel=1e-6)
    # Gone: the window asks; "uniform" scores on a uniform distribution.
    (tmp_path / "D.npz").unlink()
    win.prompts.answers["distribution"] = ("cancel", None)
    assert not win.files.open_layout_file(str(out))
    win.prompts.answers["distribution"] = ("uniform", None)
    assert win.files.open_layout_file(str(out))
    assert win.doc.scenario.distribution.source == "uniform"


def test_the_window_never_writes_over_the_plans_own_files(qtbot, win, tmp_path):
    # Before: File > Save as (or an export) onto the plan's distribution replaced it, and
    # the plan could not be scored again.
    from camplan.core import Distribution
    from camplan.core.cli import main

    sc = Scenario.from_preset("f180-2006", grid_step=100)
    p = np.ones(sc.raster.shape)
    p[:12] = 9.0
    dist = tmp_path / "D.npz"
    Distribution(sc.raster.x, sc.raster.y, p, source="made").save(dist)
    plan = tmp_path / "p.json"
    argv = [
        "optimize",
        "--preset",
        "f180-2006",
        "--cameras",
        "3",
        "--distribution",
        str(dist),
        "--restarts",
        "2",
    ]
    assert main([*argv, "--quiet", "--out", str(plan)]) == 0
    assert win.files.open_layout_file(str(plan))
    kept = {f: f.read_bytes() for f in (dist, plan)}
    errors = len(win.error_log)
    log = tmp_path / "game.log"
    log.write_bytes(b"a log")
    win.log_paths = [str(log)]
    refused = [
        lambda: win.files.save_layout_to(str(dist)),
        lambda: win.files.save_layout_to(str(log)),
        lambda: win.jobs.save_distribution_to(str(plan)),
        lambda: win.files._export(lambda: win.doc.layout().save_csv(str(plan)), str(plan)),
        lambda: win.files._export(lambda: win.files.export_sheet(str(dist)), str(dist)),
    ]
    for k, write in enumerate(refused):
        assert not write()
        assert len(win.error_log) == errors + k + 1
        assert "camplan never writes over an input" in win.last_error
    assert "the plan's robot distribution" in win.error_log[errors]
    assert "a log the distribution is built from" in win.error_log[errors + 1]
    assert "the open plan" in win.error_log[errors + 2]
    assert {f: f.read_bytes() for f in kept} == kept and log.read_bytes() == b"a log"
    # what is the user's to replace: the plan itself (Save), the distribution's own file
    assert win.files.save_layout_to(str(plan)) and win.jobs.save_distribution_to(str(dist))
    assert win.files.open_layout_file(str(plan))
    assert win.doc.plan.distribution_file == str(dist)


def test_the_window_refuses_a_distribution_of_another_field(qtbot, win, tmp_path, settings):
    # Before: its raster replaced the field's, and the header said coverage met where the
    # raster did not reach.
    import argparse

    from camplan.core import Distribution
    from camplan.gui.app import make_window

    def saved(preset, name):
        sc = Scenario.from_preset(preset, grid_step=100)
        path = tmp_path / name
        p = np.ones(sc.raster.shape)
        p[: sc.raster.nx // 3] = 5.0
        Distribution(sc.raster.x, sc.raster.y, p, source=name).save(path)
        return path

    div_b, f180 = saved("ssl-div-b", "b.npz"), saved("f180-2006", "f.npz")
    plan, errors = win.doc.plan, len(win.error_log)
    assert win.doc.scenario.field.name == "f180-2006"
    assert not win.jobs.load_distribution_file(str(div_b))
    assert len(win.error_log) == errors + 1
    assert "lies on a raster over x -4800..4800, y -3300..3300 mm" in win.last_error
    assert "field 'f180-2006' needs" in win.last_error
    assert win.doc.plan is plan  # nothing changed, nothing to undo
    # this field's own distribution (another step) is taken, and scores as the core does
    assert win.jobs.load_distribution_file(str(f180))
    assert win.doc.scenario.raster.step == 100.0
    from camplan.core import usecases

    mine = usecases.with_distribution(plan, Distribution.load(f180), str(f180))
    assert win.doc.value == pytest.approx(usecases.score(mine).value, rel=1e-9)
    win.doc.undo_stack.undo()
    assert win.doc.plan.scenario.distribution is plan.scenario.distribution
    # `camplan gui --distribution b.npz` opens on the field it was built for
    args = argparse.Namespace(layout=None, distribution=str(div_b), preset=None, layer=None)
    built = Distribution.load(div_b)
    built.meta["field"] = {"name": "ssl-div-b"}
    built.save(div_b)
    other = make_window(args, settings)
    qtbot.addWidget(other)
    assert other.doc.scenario.field.name == "ssl-div-b"
    assert (
        other.doc.scenario.raster.shape
        == Scenario.from_preset("ssl-div-b", grid_step=100).raster.shape
    )
    other.close()


def test_a_csv_of_positions_loads_in_the_window_as_the_core_builds_it(qtbot, win, tmp_path):
    # Before: Load grid / CSV with a CSV crashed (no sampling options were passed on).
    from camplan.core import usecases
    from camplan.core.solver import run as drive

    pos = tmp_path / "p.csv"
    pos.write_text("x_mm,y_mm,weight\n0,0,2\n-1000,500,1\n1200,-300,1\n")
    plan, errors = win.doc.plan, len(win.error_log)
    assert win.jobs.load_distribution_file(str(pos))
    assert len(win.error_log) == errors
    core = drive(usecases.distribution_steps([str(pos)], plan)).distribution
    got = win.doc.scenario.distribution
    np.testing.assert_array_equal(got.p, core.p)
    assert got.counts.sum() == 4
    assert win.doc.value == pytest.approx(
        usecases.score(usecases.with_distribution(plan, core)).value, rel=1e-12
    )


def test_a_built_distribution_is_saved_beside_the_plan(qtbot, win, tmp_path):
    from camplan.core import Distribution

    sc = win.doc.scenario
    p = np.ones(sc.raster.shape)
    p[:5] = 4.0
    win.doc.set_distribution(Distribution(sc.raster.x, sc.raster.y, p, source="built from logs"))
    win.doc.move_camera(0, 100.0, 50.0)
    value = win.doc.value
    assert win.files.save_layout_to(str(tmp_path / "p.json"))
    assert ("save_distribution", str(tmp_path / "p.distribution.npz")) in win.prompts.asked
    assert (tmp_path / "p.distribution.npz").is_file()
    back = Layout.load(tmp_path / "p.json")
    assert back.value == pytest.approx(value, rel=1e-6)
    assert json.loads((tmp_path / "p.json").read_text())["distribution"]["path"] == (
        "p.distribution.npz"
    )
    # Before: undo past "Set distribution" and redo brought back a plan that named no file;
    # saved again without a question, it could not be opened. Now it keeps the file.
    for _ in range(2):
        win.doc.undo_stack.undo()
    assert win.doc.scenario.distribution.source != "built from logs"
    for _ in range(2):
        win.doc.undo_stack.redo()
    assert win.doc.plan.distribution_file == str(tmp_path / "p.distribution.npz")
    asked = len(win.prompts.asked)
    assert win.files.save_layout_to(str(tmp_path / "p.json"))
    assert len(win.prompts.asked) == asked  # nothing to ask: the file is known
    assert json.loads((tmp_path / "p.json").read_text())["distribution"]["path"] == (
        "p.distribution.npz"
    )
    assert win.files.open_layout_file(str(tmp_path / "p.json"))
    assert win.doc.value == pytest.approx(Layout.load(tmp_path / "p.json").value, rel=1e-9)


@pytest.mark.slow
def test_headless_window_run_equals_the_command_line(tmp_path, div_a_plan):
    import subprocess
    import sys

    from camplan.core.cli import main

    code = main(["optimize", "--plan", str(div_a_plan), "--seed", "2", "--quiet", "--out",
                 str(tmp_path / "cli.json")])  # fmt: skip
    assert code == 0
    r = subprocess.run(
        [sys.executable, "-m", "camplan.gui.launch", "gui", "--layout", str(div_a_plan),
         "--optimize", "4", "--seed", "2", "--save", str(tmp_path / "gui.json")],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    a = json.loads((tmp_path / "cli.json").read_text())
    b = json.loads((tmp_path / "gui.json").read_text())
    assert b["objective"]["value"] == pytest.approx(a["objective"]["value"], rel=1e-3)
    assert b["feasible"] and b["constraints"] == a["constraints"]
    assert [c["lens"] for c in b["cameras"]] == [c["lens"] for c in a["cameras"]]


def test_a_log_on_another_field_warns_in_the_window(qtbot, win, tmp_path):
    """A log of another field warns in the window as on the command line."""
    from camplan.core.model.field import PRESETS

    log = SimGame().write(tmp_path / "game.log")  # its geometry is the f180-2006 field
    win.doc.set_field(PRESETS["ssl-div-b"], "ssl-div-b")
    run_job(qtbot, win, lambda: win.jobs.scan_logs([str(log)]))
    run_job(qtbot, win, win.jobs.build_distribution)
    assert any("differs from ssl-div-b" in w for w in win.last_distribution_warnings)
    assert "differs from ssl-div-b" in win.distribution.summary.toPlainText()
    assert win.doc.scenario.distribution.meta["field"]["name"] == "ssl-div-b"


def test_quit_asks_before_discarding(qtbot, win):
    win.doc.move_camera(0, 123.0, 45.0)
    win.prompts.answers["discard"] = "cancel"
    assert not win.close()  # the close is refused: the plan stays
    assert win.isVisible() and win.doc.cameras[0, 0] == 123.0
    win.prompts.answers["discard"] = "discard"
    assert win.close()


def test_mounting_edits_go_through_revise_and_undo(qtbot, win):
    d = win.doc
    m = win.mount
    m.spacing.setValue(800)
    m._apply_constraints()
    assert d.constraints.min_spacing == 800
    m.k.setValue(2)
    assert d.coverage_k == 2
    scenario = d.scenario
    m.add_shape("forbidden", [-100, -100, 100, 100])
    assert len(d.constraints.forbidden) == 1 and d.scenario is scenario  # no field redraw
    d.undo_stack.undo()
    d.undo_stack.undo()
    assert d.coverage_k == 1 and not d.constraints.forbidden and d.constraints.min_spacing == 800


@pytest.mark.slow
def test_headless_sweep_and_apply(tmp_path, div_a_plan):
    import subprocess
    import sys

    out = tmp_path / "swept.json"
    r = subprocess.run(
        [sys.executable, "-m", "camplan.gui.launch", "gui", "--layout", str(div_a_plan),
         "--sweep", "2-3", "--apply", "3", "--restarts", "2", "--save", str(out)],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    d = json.loads(out.read_text())
    assert len(d["cameras"]) == 3 and d["feasible"]
    for c in d["cameras"]:
        assert abs(abs(c["y"]) - 3000) < 1e-3 and not (-3999 < c["x"] < -2001)
        assert c["lens"]["name"] == "1/1.8in-1280x1024-f4" and c["orientation"]["yaw"] == 90


# -- issue 12: the window as an organiser uses it ------------------------------------------------
def test_window_fits_1280_by_720(qtbot, win):
    hint = win.minimumSizeHint()
    assert hint.width() <= 1280 and hint.height() <= 720
    win.resize(1280, 720)
    qtbot.wait(10)
    assert win.height() <= 720 and win.width() <= 1280


def test_layers_scales_and_legend(qtbot, win, monkeypatch):
    from camplan.core import Distribution

    d = win.doc
    sc = d.scenario
    p = np.ones(sc.raster.shape)
    p[:10] = 50.0
    d.set_distribution(Distribution(sc.raster.x, sc.raster.y, p, source="made"))
    win.layer.setCurrentIndex(0)
    lo, hi = win.view.image.levels
    rel = d.scenario.distribution.p * p.size
    assert lo == -2 and hi == pytest.approx(max(1.0, np.log10(rel.max())))
    np.testing.assert_allclose(win.view.image.image, np.log10(np.maximum(rel, 0.01)))
    # the colour bar keeps its range while a camera is dragged
    win.layer.setCurrentIndex(1)
    before = tuple(win.view.image.levels)
    win.on_drag(0, 0.0, 0.0)
    assert tuple(win.view.image.levels) == before
    win.on_drop(0, 0.0, 0.0)
    # coverage: whole numbers in their own colours
    win.mount.lens.setCurrentText("1/1.8in-1280x1024-f4")
    win.mount._apply_lens()
    given = _ticks_given(monkeypatch, win.view.colorbar.axis)
    win.layer.setCurrentIndex(2)
    n = len(d.cameras)
    assert tuple(win.view.image.levels) == (-0.5, n + 0.5)
    assert given[-1] == [[(k, str(k)) for k in range(n + 1)]]  # the colour bar's ticks
    # pixels: the 6 px ball is a line
    win.layer.setCurrentIndex(3)
    assert win.view.isocurve is not None
    assert win.view.isocurve.level == pytest.approx(2 * d.scenario.model.r_B / 6)
    # the legend names what is drawn
    win.mount.add_shape("truss", [-2000, 1000, 2000, 1000])
    win.mount.add_shape("forbidden", [-300, -300, 300, 300])
    shown = win.view.overlays.shown
    for name in ("seen on the floor", "truss (dot: first end)", "forbidden zone (hatched)"):
        assert name in shown


def test_the_layer_is_drawn_in_the_colour_bars_colours_over_the_field(qtbot, win):
    """Each raster cell of the layer's picture is the colour bar's colour for its value,
    mixed over the field's green at the layer's opacity."""
    from PySide6.QtGui import QColor

    from camplan.gui.field_view import FIELD_GREEN, LAYER_OPACITY

    win.layer.setCurrentIndex(1)
    item = win.view.image
    item.render()
    grid = item.image  # (nx, ny) as given
    lo, hi = item.levels
    lut = np.asarray(item.lut, float)
    n = len(lut)
    q = item.qimage
    assert (q.width(), q.height()) == grid.shape
    ground = np.array([FIELD_GREEN.red(), FIELD_GREEN.green(), FIELD_GREEN.blue()], float)
    for i, j in [(0, 0), (grid.shape[0] // 2, grid.shape[1] // 3), (grid.shape[0] - 1, 5)]:
        at = int(np.clip((grid[i, j] - lo) * n / (hi - lo), 0, n - 1))
        want = np.rint(LAYER_OPACITY * lut[at, :3] + (1 - LAYER_OPACITY) * ground)
        got = QColor(q.pixel(i, j))
        assert (got.red(), got.green(), got.blue()) == tuple(int(v) for v in want)
        assert got.alpha() == 255  # drawn opaque: the opacity is in the colour
    assert item.opacity() == 1.0


def test_the_colour_bar_title_fits_the_bar_and_its_tooltip_is_whole(qtbot, win):
    # Before: at 1280x720 the distribution's title was longer than the bar and ran over
    # the tick labels at both ends.
    axis = win.view.colorbar.axis
    win.layer.setCurrentIndex(0)
    full = win.view.bar_label
    assert full.startswith("P_R relative to uniform")
    for size, whole in (((1280, 720), False), ((1900, 1200), True)):
        win.resize(*size)
        qtbot.wait(150)  # the layouts settle
        shown = axis.labelText
        assert axis.label.boundingRect().width() <= axis.size().height()  # along the bar
        assert axis.toolTip() == full
        if whole:
            assert shown == full
        else:  # shortened by whole words before its key to the bottom colour, which is
            # kept whole, its bracket balanced (before: "(lo…; below 0.01x: ...)")
            key = "; below 0.01x: bottom colour)"
            assert full.endswith(key)
            head, _, tail = shown.partition("\u2026")
            assert tail in (key, " (" + key[2:]) and full.startswith(head)
            assert full[len(head)] in " (;"  # cut between words
            assert shown.count("(") == shown.count(")")
            assert len(shown) > len(key) + 10  # still says what it is
    # another layer: its own title, whole or elided, never the one before
    win.layer.setCurrentIndex(1)
    assert win.view.bar_label == "min_i d_i (mm)" == axis.labelText == axis.toolTip()
    # where no camera sees, the key to the top colour is kept whole; the title before it
    # is what is shortened
    sc = win.doc.scenario
    grid = np.ones(sc.raster.shape)
    grid[0, 0] = np.nan
    long = "mm per pixel (white line, tick: 12.5 mm/px = a 6 px ball) at the floor, all cameras"
    win.resize(1280, 720)
    qtbot.wait(150)
    win.view.setLayer(grid, sc.raster, long)
    assert win.view.bar_label == long + " (unseen: top colour)" == axis.toolTip()
    shown = axis.labelText
    assert shown.endswith("\u2026 (unseen: top colour)") and long.startswith(shown[:10])
    assert axis.label.boundingRect().width() <= axis.size().height()


class _Drag:
    """A left-button drag event as pyqtgraph's scene gives one (for the legend)."""

    def __init__(self, pos, last):
        self._pos, self._last, self.accepted = pos, last, False

    def button(self):
        return Qt.MouseButton.LeftButton

    def pos(self):
        return self._pos

    def lastPos(self):
        return self._last

    def accept(self):
        self.accepted = True

    def isAccepted(self):
        return self.accepted


def _legend_shown(qtbot, win):
    """The window's overlays, with a forbidden zone drawn (the legend then shows)."""
    ov = win.view.overlays
    win.mount.add_shape("forbidden", [-200, 800, 200, 1000])
    qtbot.wait(50)
    assert ov.legend.isVisible()
    return ov


def test_the_legend_moves_off_a_camera_and_stays_where_the_user_drags_it(qtbot, win):
    # Before: the legend sat in the bottom left whatever lay under it (a truss's end, a
    # camera at 1280 x 720).
    from PySide6.QtCore import QPointF

    ov = _legend_shown(qtbot, win)
    assert ov.legend_place == (1, "bottom left")
    assert ov.legend_covers(1, "bottom left") == 0
    # a camera under the legend: it moves to a place that hides nothing
    spot = ov.legend_rect(1, "bottom left").center()
    win.on_drop(0, spot.x(), spot.y())
    qtbot.wait(50)
    cam = win.doc.cameras[0]
    assert ov.legend_rect(1, "bottom left").contains(QPointF(cam[0], cam[1]))
    assert ov.legend_place != (1, "bottom left")
    assert ov.legend_covers(*ov.legend_place) == 0
    marker = win.view.markers[0].sceneBoundingRect()
    assert not ov.legend.sceneBoundingRect().intersects(marker)
    # coverage holes under it: it moves again (the holes drawn are the window's own
    # afterwards: put back below)
    here = ov.legend_rect(*ov.legend_place).center()
    before = ov.legend_place
    ov.setHoles(np.array([[here.x(), here.y()]]))
    assert ov.legend_place != before and ov.legend_covers(*ov.legend_place) == 0
    ov.setHoles(np.zeros((0, 2)))
    # a tie keeps it where it is; back where nothing is under the first choice, it returns
    place = ov.legend_place
    win.on_drop(0, 0.0, -500.0)
    qtbot.wait(50)
    assert ov.legend_place == place  # still hides nothing there: it does not jump
    # dragged by the user, it stays where it was put, whatever moves under it (a resize
    # keeps it at its distance from the corner pyqtgraph anchors it to)
    ov.legend.mouseDragEvent(_Drag(QPointF(40, 30), QPointF(0, 0)))
    assert ov.legend.moved
    at = ov.legend.pos()
    spot = ov.legend.mapRectToItem(win.view.plotItem.vb, ov.legend.boundingRect())
    inside = win.view.plotItem.vb.mapToView(spot.center())
    win.on_drop(0, inside.x(), inside.y())
    qtbot.wait(50)
    assert ov.legend.pos() == at


class _Hover:
    def __init__(self, leaving):
        self.leaving = leaving

    def isExit(self):
        return self.leaving


def test_a_legend_that_must_lie_over_a_camera_lets_it_show_through(qtbot, win):
    # Before: where every place of the legend hid a camera (an 8-camera plan at 1280 x 720),
    # it stayed on a tie, over a camera that could then not be seen.
    from PySide6.QtCore import QPointF

    ov = _legend_shown(qtbot, win)
    assert not ov.legend.see_through
    assert ov.legend.opacity() == 1.0 and not ov.legend_hides_camera()
    # a camera under every place the legend can take
    spots = {}
    for choice in ov.LEGEND_CHOICES:
        c = ov.legend_rect(*choice).center()
        spots[(round(c.x()), round(c.y()))] = None
    cams = np.array([[x, y, 4000.0] for x, y in spots])
    win.doc.apply(cams, text="Crowd the legend")
    qtbot.wait(50)
    assert len(win.view.markers) == len(cams)
    assert all(ov.legend_covers(*c) >= 3 for c in ov.LEGEND_CHOICES)
    assert ov.legend_hides_camera()  # no place is free: it lies over a camera ...
    assert ov.legend.see_through and ov.legend.opacity() == ov.legend.SEE_THROUGH
    assert "over a camera" in ov.legend.toolTip()
    # whole while the pointer is over it, see-through again when it leaves
    ov.legend.hoverEvent(_Hover(leaving=False))
    assert ov.legend.opacity() == 1.0
    ov.legend.hoverEvent(_Hover(leaving=True))
    assert ov.legend.opacity() == ov.legend.SEE_THROUGH
    # a plan with a free place: the legend goes there, whole
    win.doc.apply(np.array([[0.0, 0.0, 4000.0], [500.0, 0.0, 4000.0]]), text="Two cameras")
    qtbot.wait(50)
    assert ov.legend_covers(*ov.legend_place) == 0 and not ov.legend_hides_camera()
    assert not ov.legend.see_through and ov.legend.opacity() == 1.0
    assert "over a camera" not in ov.legend.toolTip()
    # undo: the crowded plan again, and the legend see-through again
    win.doc.undo_stack.undo()
    qtbot.wait(50)
    assert len(win.view.markers) == len(cams)
    assert ov.legend_hides_camera() and ov.legend.opacity() == ov.legend.SEE_THROUGH
    # dragged by the user over a camera, it stays there, see-through
    win.doc.undo_stack.redo()
    qtbot.wait(50)
    assert ov.legend.opacity() == 1.0
    spot = ov.legend.mapRectToItem(win.view.plotItem.vb, ov.legend.boundingRect())
    inside = win.view.plotItem.vb.mapToView(spot.center())
    win.on_drop(0, inside.x(), inside.y())
    qtbot.wait(50)
    assert ov.legend.opacity() == 1.0  # it moved off the camera (a place is free)
    ov.legend.mouseDragEvent(_Drag(QPointF(40, 30), QPointF(0, 0)))
    assert ov.legend.moved
    marker = win.view.markers[0].sceneBoundingRect()
    at = ov.legend.sceneBoundingRect()
    ov.legend.mouseDragEvent(_Drag(marker.center(), at.center()))
    win.view.setCameras(win.doc.cameras, win.doc.fixed, win.doc.ids)
    assert ov.legend_hides_camera() and ov.legend.opacity() == ov.legend.SEE_THROUGH


def test_a_long_header_takes_a_second_line_before_it_is_cut(qtbot):
    # Before: at 1280 px a plan's header read "... NOT MET: c…", the constraint it breaks
    # cut off (the whole text was in its tooltip only).
    from camplan.gui.panels._widgets import ElidedLabel

    label = ElidedLabel(lines=2)
    qtbot.addWidget(label)
    label.show()
    parts = ["Objective 37,161 mm", "E''' 16.5230 mm", "Coverage 96.6 % NOT MET (k = 1)",
             "NOT MET: camera 5 lies in forbidden zone 1 (+3 more)", "(8 cameras)"]  # fmt: skip
    text = "   ".join(parts)
    label.setText(text)
    fm = label.fontMetrics()
    one = label.sizeHint().height()
    for width, rows in ((fm.horizontalAdvance(text) + 20, 1),
                        (fm.horizontalAdvance("   ".join(parts[:3])) + 20, 2)):  # fmt: skip
        label.resize(width, 60)
        qtbot.wait(10)
        shown = label.shown_lines()
        assert len(shown) == rows and not label.elided()
        assert "   ".join(shown) == text  # broken between the header's parts, nothing cut
        assert label.sizeHint().height() == one + (rows - 1) * fm.lineSpacing()
    assert shown[0] == "   ".join(parts[:3])
    # narrower still: the second line is elided, the whole text stays text()
    label.resize(fm.horizontalAdvance(parts[0] + "   " + parts[1]) + 10, 60)
    qtbot.wait(10)
    shown = label.shown_lines()
    assert len(shown) == 2 and shown[1].endswith("\u2026") and label.elided()
    assert label.text() == text
    # one line (the default) elides at once
    single = ElidedLabel(text)
    qtbot.addWidget(single)
    single.resize(300, 30)
    assert len(single.shown_lines()) == 1 and single.elided()


def test_loss_map_is_summed_over_cells(win):
    d = win.doc
    grid = np.zeros(d.scenario.raster.shape)
    grid[10, 10] = 3
    grid[11, 12] = 2
    win.layers.loss_map = grid
    full, cell = win.layers.loss_grid()
    assert cell == 250.0 and full.max() == 5.0  # both in one 250 mm cell
    assert full.sum() == 5.0 * (250 / d.scenario.raster.step) ** 2


def test_selection_shortcuts_and_camera_height(qtbot, win):
    d = win.doc
    win.view.sigCameraClicked.emit(2)
    assert win.cameras.selected_rows() == [2] and win.view.markers[2].selected
    win.cameras.table.selectRow(4)
    assert win.view.markers[4].selected and not win.view.markers[2].selected
    keys = {a.shortcut().toString() for a in (win.act_optimise, win.act_cancel, win.act_fit)}
    assert keys == {"Ctrl+R", "Esc", "Ctrl+0"}
    assert not win.act_delete.shortcut().isEmpty()
    n = len(d.cameras)
    win.act_delete.trigger()
    assert len(d.cameras) == n - 1
    d.undo_stack.undo()
    win.cameras.camera_height.setValue(4500)
    win.cameras._height_edited()
    assert np.all(d.cameras[:, 2] == 4500) and d.scenario.model.camera_height == 4500
    assert win.model_panel.camera_height.value() == 4500
    d.undo_stack.undo()
    assert np.all(d.cameras[:, 2] == 4000) and win.cameras.camera_height.value() == 4000


def test_replay_results_cleared_venue_drawn_shares_shown(qtbot, tmp_path, win):
    log = SimGame().write(tmp_path / "game.log")
    win.jobs.set_replay_logs([str(log)])
    run_job(qtbot, win, win.jobs.start_replay)
    assert win.replay_panel.table.rowCount() == 2
    assert "%" in win.replay_panel.table.item(0, 5).text()  # sightings per camera
    assert win.view.overlays.items["venue"] and "venue camera (log)" in win.view.overlays.shown
    win.doc.move_camera(0, 10.0, 10.0)
    assert win.replay_panel.table.rowCount() == 0 and win.layers.loss_map is None
    assert not win.view.overlays.items["venue"]
    assert "replay again" in win.replay_panel.note.text()


def _ticks_given(monkeypatch, axis) -> list:
    """What the window hands ``axis.setTicks`` (pyqtgraph's public call), in order."""
    given: list = []
    real = axis.setTicks

    def spy(ticks=None):
        given.append(ticks)
        return real(ticks)

    monkeypatch.setattr(axis, "setTicks", spy)
    return given


def test_sweep_axis_shows_whole_counts(qtbot, win, monkeypatch):
    win.sweep.n_from.setValue(2)
    win.sweep.n_to.setValue(4)
    win.sweep.restarts.setValue(1)
    given = _ticks_given(monkeypatch, win.sweep.plot.getAxis("bottom"))
    run_job(qtbot, win, win.jobs.start_sweep)
    assert given and given[-1] == [[(2, "2"), (3, "3"), (4, "4")]]


def test_hover_never_recomputes_a_map(qtbot, win, monkeypatch):
    import camplan.gui.document as document
    import camplan.gui.window as window

    calls = []
    real = document.risk_map_views
    spy = lambda *a, **k: calls.append(1) or real(*a, **k)  # noqa: E731
    # every binding of it in the window's modules, not only the document's
    monkeypatch.setattr(document, "risk_map_views", spy)
    monkeypatch.setattr(window, "risk_map_views", spy)
    win.layer.setCurrentIndex(1)
    win.on_drag(1, 100.0, 200.0)
    n = len(calls)
    r = win.doc.scenario.raster
    for k in range(10):
        x, y = -1000.0 + 100 * k, 300.0
        win.on_hover(x, y)
        # during the drag the read-out is the dragged layout's map, the one the layer drew
        i, j = int(round((x - r.x[0]) / r.step)), int(round((y - r.y[0]) / r.step))
        assert f"min_i d_i {win.layers.preview_risk[i, j]:.1f} mm" in win.status_pos.text()
        assert "(before the drag)" not in win.status_pos.text()
    assert len(calls) == n and "min_i d_i" in win.status_pos.text()
    win.on_drop(1, 100.0, 200.0)
    win.layer.setCurrentIndex(0)
    win.on_hover(0.0, 0.0)
    n = len(calls)
    for k in range(10):
        win.on_hover(-1000.0 + 100 * k, 300.0)
    assert len(calls) == n


def _fine(qtbot, win, div_a_plan):
    """The Division A plan (lenses, trusses, a zone) on a 10 mm raster: 1.3 million raster
    points, scored in the background."""
    assert win.files.open_layout_file(str(div_a_plan))
    d = win.doc
    assert d.revise("Raster 10 mm", grid_step=10.0)
    assert d.background() and d.scoring
    assert "scoring" in win.value_label.text()
    win.on_hover(1234.0, -567.0)  # the map of the 200 mm raster is not read on the 10 mm one
    assert "scoring" in win.status_pos.text()
    qtbot.waitUntil(lambda: not d.scoring, timeout=30_000)
    from camplan.core.vision.views import risk_map_views

    want = risk_map_views(d.scenario, d.cameras, d.optics)
    r = d.scenario.raster
    i, j = int(round((1234.0 - r.x[0]) / r.step)), int(round((-567.0 - r.y[0]) / r.step))
    win.on_hover(1234.0, -567.0)
    assert f"min_i d_i {want[i, j]:.1f} mm" in win.status_pos.text()
    assert "scoring" not in win.status_pos.text()
    return d


@pytest.mark.slow
def test_fine_raster_rescoring_runs_in_the_background_coalesced(
    qtbot, win, div_a_plan, tmp_path, monkeypatch
):
    """A rescoring longer than a frame runs off the window's thread; edits that
    come while it runs replace each other (only the latest plan is scored); every state
    between (after the edits, after undo, at a save) ends with the plan's own score."""
    import threading

    from camplan.core import usecases
    from camplan.gui import document

    d = _fine(qtbot, win, div_a_plan)
    assert d.value == pytest.approx(usecases.score(d.plan).value, rel=1e-12)
    assert f"{d.value:.4f}" in win.value_label.text()
    threads = []
    real = document._score
    calls: list = []  # the cameras of every plan scored
    entered, release = threading.Event(), threading.Event()

    def spy(plan, info):
        threads.append(threading.current_thread() is threading.main_thread())
        calls.append(plan.cameras.copy())
        if len(calls) == 1:  # the first scoring waits until the other moves are made
            entered.set()
            release.wait(60)
        return real(plan, info)

    monkeypatch.setattr(document, "_score", spy)
    scorer = d.scorer()
    start = d.cameras.copy()
    for k in range(5):  # five moves in a row, each announced at once
        d.move_camera(0, start[0, 0] + 100.0 * (k + 1), start[0, 1])
        assert d.scoring and "scoring" in win.value_label.text()
        if k == 0:
            assert entered.wait(60)  # the first move's scoring is under way (and held)
    release.set()
    qtbot.waitUntil(lambda: not d.scoring and scorer.idle(), timeout=30_000)
    assert threads and not any(threads)  # never on the window's thread
    # The moves that came while the first was scored replaced each other: only the
    # first and the last were scored (held, so not a race: the same on a busy machine).
    assert [c[0, 0] for c in calls] == [start[0, 0] + 100.0, start[0, 0] + 500.0]
    want = usecases.score(d.plan)
    assert d.cameras[0, 0] == start[0, 0] + 500.0
    assert d.value == pytest.approx(want.value, rel=1e-12)
    assert d.report.share == want.report.share
    assert np.array_equal(d.report.counts, want.report.counts)
    assert f"{d.value:.4f}" in win.value_label.text()
    # undo while the score of the redo is on its way: the undone plan's score wins
    d.undo_stack.undo()
    d.undo_stack.undo()
    qtbot.waitUntil(lambda: not d.scoring, timeout=30_000)
    assert d.cameras[0, 0] == start[0, 0] + 300.0
    assert d.value == pytest.approx(usecases.score(d.plan).value, rel=1e-12)
    # a save while the score is on its way writes the plan's own score
    d.move_camera(1, 0.0, d.cameras[1, 1])
    assert d.scoring
    out = tmp_path / "fine.json"
    assert win.files.save_layout_to(str(out))
    saved = Layout.load(str(out), distribution=d.scenario.distribution)
    assert saved.value == pytest.approx(usecases.score(d.plan).value, rel=1e-9)
    assert not d.scoring and f"{d.value:.4f}" in win.value_label.text()


def test_fine_raster_drag_is_computed_in_the_background(qtbot, win, div_a_plan):
    from camplan.core import usecases
    from camplan.core.vision.views import view_report

    d = _fine(qtbot, win, div_a_plan)
    win.layer.setCurrentIndex(2)  # coverage: the report of the dragged position
    i = 0
    x, y = d.cameras[i, 0] - 300.0, d.cameras[i, 1]
    win.on_drag(i, x - 200.0, y)
    win.on_drag(i, x, y)  # the newer position replaces the older
    qtbot.waitUntil(lambda: win.last_preview is not None, timeout=30_000)
    qtbot.waitUntil(lambda: d.scorer().idle(), timeout=30_000)
    cams, value = win.last_preview
    assert cams[i, 0] == pytest.approx(d.allowed_position(i, x, y)[0])
    want = view_report(d.scenario, cams, d.optics, d.coverage_k)
    assert value == pytest.approx(want.value, rel=1e-12)
    assert f"{want.value:.4f}" in win.value_label.text() and "dragging" in win.value_label.text()
    win.on_drop(i, x, y)
    qtbot.waitUntil(lambda: not d.scoring, timeout=30_000)
    assert d.value == pytest.approx(usecases.score(d.plan).value, rel=1e-12)
    assert d.value == pytest.approx(want.value, rel=1e-12)


def test_many_holes_are_drawn_one_per_coarser_cell():
    from camplan.gui.field_view import _thin_holes

    xs = np.arange(-995.0, 1000.0, 10.0)  # a 2 m square of holes on a 10 mm raster
    holes = np.array([[x, y] for x in xs for y in xs[:100]])  # 200 x 100 = 20,000
    few = holes[:50]
    assert _thin_holes(few) is few  # few enough: drawn as they are
    marks = _thin_holes(holes, limit=1000)
    assert len(marks) <= 1000
    cell = 50.0  # the first grid tried: 40 x 20 cells of 50 mm hold the 20,000 holes
    assert len(marks) == 40 * 20
    # every mark is a cell centre with a hole in it, and every hole lies in a marked cell
    keys = {tuple(k) for k in np.floor(holes / cell).astype(int)}
    mk = {tuple(k) for k in np.floor(marks / cell).astype(int)}
    assert keys == mk
    assert np.allclose((marks / cell) % 1.0, 0.5)
    assert len(_thin_holes(holes, limit=300)) <= 300  # doubled to 100 mm cells: 200


def test_failures_panel_equals_the_core_and_shows_the_map(qtbot, win):
    """The window's failure table is the core's; a picked failure shows the
    field without that camera; an edit (and its undo) leaves no stale table."""
    from camplan.core import usecases
    from camplan.core.failures import failures, without

    assert win.files.new_from_template("ssl-div-a")
    d = win.doc
    plan = d.plan
    win.layer.setCurrentIndex(2)  # coverage
    run_job(qtbot, win, win.jobs.start_failures)
    got_plan, rows = win.last_failures
    assert got_plan is plan
    want = failures(plan)
    assert rows == want
    t = win.failures_panel.table
    assert t.rowCount() == len(want) + 1
    assert t.item(1, 2).text() == f"{want[0]['with_hole_penalty']:.3f}"
    # a failure's holes are said: its coverage in red, as the core counts them; the note
    # says how the holes are priced in this table
    for i, row in enumerate(want, start=1):
        red = t.item(i, 4).foreground().color().red() > 150
        assert red == (row["hole_count"] > 0)
        assert t.item(i, 3).text() == f"{row['robust_part']:.3f}"
    assert any(r["hole_count"] for r in want)
    assert "'robust part' prices its holes at 1/1000 of that" in win.failures_panel.note.text()
    win.failures_panel.select(0)
    index, rest, rep = win.failure_shown
    core = usecases.score(without(plan, 0))
    assert index == 0 and np.array_equal(rest.cameras, plan.cameras[1:])
    assert np.array_equal(rep.counts, core.report.counts)
    shown = win.view.image.image
    assert np.array_equal(shown, core.report.counts.astype(float))
    label = win.value_label.text()
    assert f"{core.value:.4f}" in label and "camera 1 failed" in label
    n = len(plan.cameras)  # the figures are of the cameras left: the header says so
    assert label.endswith(f"({n - 1} of {n} cameras: camera 1 failed)")
    win.failures_panel.select(-1)  # the intact plan again
    assert win.failure_shown is None
    assert np.array_equal(win.view.image.image, d.report.counts.astype(float))
    win.failures_panel.select(1)
    assert win.failure_shown[0] == 1
    d.move_camera(0, d.cameras[0, 0] + 200.0, d.cameras[0, 1])
    assert win.failure_shown is None and win.last_failures is None
    assert t.rowCount() == 0
    d.undo_stack.undo()
    assert win.last_failures is None and t.rowCount() == 0
    assert np.array_equal(win.view.image.image, d.report.counts.astype(float))


def test_aim_checkbox_and_the_window_optimise_equal_the_core(qtbot, win):
    """The mounting panel's check box sets the plan's pose option (undoable);
    the window's optimise turns the cameras exactly as the core does for that plan."""
    from camplan.core import usecases

    assert win.files.new_from_template("ssl-div-a")
    d = win.doc
    assert d.plan.options.pose is None and not win.mount.aim.isChecked()
    win.mount.aim_limit.setValue(20.0)
    win.mount.aim.setChecked(True)
    assert d.plan.options.pose is not None and d.plan.options.pose.pitch_range == (-20.0, 20.0)
    d.undo_stack.undo()
    assert d.plan.options.pose is None and not win.mount.aim.isChecked()
    d.undo_stack.redo()
    assert win.mount.aim.isChecked()
    plan = d.plan
    win.optimise.n.setValue(2)
    win.optimise.restarts.setValue(2)
    win.optimise.seed.setValue(1)
    run_job(qtbot, win, win.jobs.start_optimise)
    core = usecases.solve(plan, 2, seed=1, restarts=2).layout
    assert np.allclose(d.cameras, core.cameras)
    assert [o.orientation for o in d.optics] == [o.orientation for o in core.optics]
    assert any(o.orientation.pitch != 0.0 for o in d.optics)
    assert all(abs(o.orientation.pitch) <= 20.0 for o in d.optics)
    assert d.value == pytest.approx(core.value, rel=1e-12)


def test_the_search_stage_notes_name_their_figures():
    """The Replay tab's note for each kind of stage the core reports (values as given),
    from the one wording module both front ends use."""
    from dataclasses import replace

    from camplan.core.records import (
        CompassPass,
        DescentStage,
        GridSearched,
        Ranked,
        Searching,
        SearchStage,
    )
    from camplan.core.words import search_line, search_note

    grid = GridSearched(grid_mm=250.0, evaluations=21, lost_share_snapped=0.00391,
                        lost_share_after=0.00349)  # fmt: skip
    frac, text = search_note(grid)
    assert frac == 1.0 and grid.drawn_share == 0.00349
    assert text == ("On the 250 mm mounting grid: 0.39 % lost once snapped, 0.35 % after 21 "
                    "replays on it…")  # fmt: skip
    stage = DescentStage(width_mm=50.0, exact=0.0052, iterations=1, smoothed=0.005,
                         coverage_holes=2, step=3, steps=4)  # fmt: skip
    frac, text = search_note(stage)
    assert frac == 3 / 4  # the third of the four widths
    assert text == "Smoothed descent: 0.52 % lost at width 50 mm (1 iteration, 2 coverage holes)…"
    assert search_note(replace(stage, mirrored=True)) == (
        frac, "Smoothed descent: 0.52 % lost at width 50 mm (1 iteration, 2 coverage holes) "
        "(samples mirrored)…")  # fmt: skip
    assert stage.record() == {"width_mm": 50.0, "smoothed": 0.005, "exact": 0.0052,
                              "iterations": 1, "coverage_holes": 2}  # fmt: skip
    compass = CompassPass(step_mm=100.0, lost_share=0.012, evaluations=30, max_evaluations=300)
    assert search_note(compass) == (0.1, "Compass search: 1.20 % lost after 30 replays "
                                         "(step 100 mm)…")  # fmt: skip
    assert search_line(compass) == "replay compass: step 100 mm, lost share 1.20 % (30 replays)"
    ranked = Ranked(layouts=4, lost_share=0.02, words="3 restart layouts")
    assert search_note(ranked) == (0.0, "Ranked 3 restart layouts: the best loses 2.00 % of "
                                        "samples. Polishing it…")  # fmt: skip
    assert search_line(ranked) == "replay: 3 restart layouts ranked, the best loses 2.00 %"
    assert search_line(ranked, mirror=True).endswith("with the samples mirrored (the shares "
                                                     "of its steps are of those)")  # fmt: skip
    start = Searching(method="descent", samples=900, mirrored=True)
    assert search_note(start) == (0.0, "Ranking the restarts on 900 samples, then the smoothed "
                                       "descent on them mirrored…")  # fmt: skip
    assert start.drawn_share is None
    assert search_note(SearchStage()) == (None, "Searching on the replay…")


def test_cycles_are_collected_in_the_gui_thread_while_a_window_is_open(qtbot, settings):
    """While a window is open, a cycle made garbage is not collected in a job's thread,
    however much that thread allocates, but by the window's thread (a Qt object freed
    in a job's thread deadlocked the replay job); the automatic collector is back on
    when the last window closes."""
    import gc
    import threading

    from camplan.gui.app import make_window
    from camplan.gui.collector import MainThreadCollection

    assert gc.isenabled()
    w = make_window(None, settings)
    w.prompts = ScriptedPrompts()
    qtbot.addWidget(w)
    shared = MainThreadCollection.shared()
    assert not gc.isenabled() and shared.holders == 1
    freed_in: list = []

    class Witness:
        def __del__(self):
            freed_in.append(threading.current_thread().name)

    a = Witness()
    a.cycle = [a]  # only the collector can free it
    del a

    def allocate():
        junk = []
        for _ in range(50):
            junk = [[junk] for _ in range(2000)]  # containers: counted by the collector
        assert gc.get_count()[0] > gc.get_threshold()[0]  # automatic one would have run

    t = threading.Thread(target=allocate, name="job")
    t.start()
    t.join()
    assert freed_in == []
    before = list(shared.collections)
    qtbot.waitUntil(lambda: freed_in != [], timeout=5000)
    assert freed_in == [threading.main_thread().name]
    assert sum(shared.collections) > sum(before)
    w.close()
    assert gc.isenabled() and shared.holders == 0


@pytest.mark.slow
def test_the_header_shows_what_was_minimised_and_coverage_not_met(qtbot, win):
    """The header's first figure is the objective the solver lowers
    (E''' + the price of holes), E''' beside it, then coverage; in warning colour when
    coverage is not met; after an optimise the objective never appears to rise; the
    states between actions (an edit, undo, redo) show the plan's own figures."""
    from camplan.core import usecases
    from camplan.core.model.camera import Lens
    from camplan.core.words import mm

    d = win.doc
    assert "every camera sees the whole field" in win.value_label.text()  # no lens
    # a lens too narrow for nine cameras to see the whole F180 field from 4 m
    assert d.revise("Set lens", lens=Lens(22.0, 17.0, (640, 480)))
    want = usecases.score(d.plan)
    head = d.headline
    assert not head.met and head.holes == len(want.report.holes) > 0
    assert head.objective == pytest.approx(want.report.objective, rel=1e-12)
    assert head.objective > head.value == pytest.approx(want.value, rel=1e-12)
    text = win.value_label.text()
    assert text == head.text() + "   (9 cameras)"
    assert text.startswith(f"Objective {mm(head.objective)}   E''' {mm(want.value)}   Coverage")
    assert "NOT MET" in text and "215, 25, 28" in win.value_label.styleSheet()
    assert "raster points unseen: " in win.value_label.toolTip()
    # the long red header does not widen the window
    win.resize(900, 700)
    qtbot.wait(20)
    assert win.width() <= 900 and win.value_label.elided()
    before = head.objective
    win.optimise.n.setValue(9)
    win.optimise.restarts.setValue(2)
    run_job(qtbot, win, win.jobs.start_optimise)
    after = d.headline
    core = usecases.solve(d.plan.replace(cameras=want.cameras), 9, seed=d.plan.options.seed,
                          restarts=2)  # fmt: skip
    assert after.objective == pytest.approx(core.layout.report.objective, rel=1e-9)
    assert after.objective <= before
    assert win.value_label.text().startswith(after.text())
    d.undo_stack.undo()  # the narrow-lens plan again: its own figures
    assert win.value_label.text().startswith(head.text())
    d.undo_stack.undo()  # no lens
    assert "every camera sees the whole field" in win.value_label.text()
    assert win.value_label.styleSheet() == ""


def test_the_required_area_is_a_plan_setting_in_the_window(qtbot, win, div_a_plan):
    """Coverage is required over the playing area by default, or the
    whole raster area; the choice is undoable and scores as the core scores the plan."""
    from camplan.core import usecases

    d, m = win.doc, win.mount
    win.files.open_layout_file(div_a_plan)
    assert d.coverage_area is None and m.area.currentIndex() == 0
    m.area.setCurrentIndex(1)
    assert d.coverage_area == "raster" and d.is_dirty()
    want = usecases.score(d.plan)
    assert d.report.share == pytest.approx(want.report.share) and d.report.area == "raster"
    assert d.report.required.sum() == d.scenario.raster.nx * d.scenario.raster.ny
    assert "of the whole raster area" in m.info.text()
    d.undo_stack.undo()
    assert d.coverage_area is None and m.area.currentIndex() == 0
    assert d.report.required.sum() < d.scenario.raster.nx * d.scenario.raster.ny
    # the margin inside the views: a plan setting too, scored as the core scores it
    m.margin.setValue(1500)
    m.margin.editingFinished.emit()
    assert d.coverage_margin == 1500.0 and d.report.margin == 1500.0
    want = usecases.score(d.plan)
    assert d.report.share == pytest.approx(want.report.share) and not d.report.met
    assert "1500 mm inside its view" in m.info.text()
    d.undo_stack.undo()
    assert d.coverage_margin == 0.0 and m.margin.value() == 0 and d.report.met


@pytest.mark.slow
def test_the_placement_error_check_in_the_window_equals_the_core(qtbot, win):
    """The Failures tab's placement-error check gives what the core
    gives for the same plan, errors, draws, seed and loss; an edit clears it."""
    from camplan.core import usecases
    from camplan.core.io.crew import tolerance_words

    p, d = win.failures_panel, win.doc
    p.position.setValue(40)
    p.angle.setValue(0.5)
    p.draws.setValue(12)
    p.loss.setValue(8)
    run_job(qtbot, win, win.jobs.start_tolerance)
    got = p.tolerance
    want = usecases.tolerance(d.plan, 40, 0.5, draws=12, seed=d.plan.options.seed, loss=0.08)
    assert got.to_dict() == want.to_dict()
    assert win.last_tolerance[0] is d.plan
    assert p.tol_table.rowCount() == len(d.cameras)
    for i, row in enumerate(want.cameras):
        assert p.tol_table.item(i, 1).text() == tolerance_words(row)
        assert "the objective at most 8 % higher" in tolerance_words(row)
    assert f"{want.draws} draws" in p.tol_note.text()
    # draws short of the coverage required are a warning, as the core's share says
    assert "coverage may not be met" not in p.tol_note.text()  # no lens: every draw sees all
    assert p.tol_note.styleSheet() == ""
    d.move_camera(0, *(d.cameras[0, :2] + 100.0))
    assert p.tolerance is None and p.tol_table.rowCount() == 0 and win.last_tolerance is None
    d.undo_stack.undo()
    assert p.tolerance is None  # the result is not brought back: check again
    # Division A with its lenses: errors of 500 mm and 5 degrees leave holes in some draws,
    # and the note is a warning, as the core's share says
    assert win.files.new_from_template("ssl-div-a")
    d = win.doc
    p.position.setValue(500)
    p.angle.setValue(5.0)
    run_job(qtbot, win, win.jobs.start_tolerance)
    want = usecases.tolerance(d.plan, 500, 5.0, draws=12, seed=d.plan.options.seed, loss=0.08)
    assert p.tolerance.to_dict() == want.to_dict() and want.coverage["draws_met"] < 1.0
    assert "coverage may not be met" in p.tol_note.text()
    assert "color: rgb(200, 30, 30)" in p.tol_note.styleSheet()


@pytest.mark.slow
def test_a_layout_that_replays_worse_is_asked_about_before_it_is_applied(qtbot, tmp_path, win):
    """The plan's layout is not on the truss the plan now has, so it
    cannot be ranked and the search's layout replays worse: the window asks, shows both
    figures side by side, and keeps the plan's layout when told to (and applies it when
    told to), as the core's choice says."""
    from camplan.core import usecases
    from camplan.core.model.camera import Lens
    from camplan.core.model.constraints import Constraints, Truss
    from camplan.core.plan import Plan
    from camplan.core.solver import run
    from camplan.core.vision.views import Optic
    from tests.simgame import SimMatch

    log = SimMatch(duration_s=20.0, seed=6).write(tmp_path / "m.log")
    sc = Scenario.from_preset("ssl-div-b", camera_height=4000, grid_step=200)
    o = Optic(Lens(90.0, 70.0))
    cams = [[-2000.0, 0.0, 4000.0], [2000.0, 0.0, 4000.0]]
    plan = Plan(sc, cams, optics=(o, o),
                constraints=Constraints(trusses=[Truss(-4500, 2800, 4500, 2800)]))  # fmt: skip
    path = tmp_path / "p.json"
    usecases.score(plan).save(path)
    assert win.files.open_layout_file(str(path))
    d = win.doc
    win.replay_logs = [str(log)]
    win.optimise.n.setValue(2)
    win.optimise.restarts.setValue(2)
    win.optimise.seed.setValue(1)
    win.replay_panel.method.setCurrentIndex(0)  # compass
    for answer in (False, True):  # kept the first time: the same plan the second
        win.prompts = ScriptedPrompts(apply_worse=answer)
        before, plan_now = d.cameras.copy(), d.plan
        run_job(qtbot, win, win.jobs.start_replay_optimise, timeout=120_000)
        choice = win.last_replay_choice
        _, want, _ = run(usecases.replay_objective_steps(plan_now, [str(log)], 2, "compass",
                                                         seed=1, restarts=2))  # fmt: skip
        assert choice.worse_than_current and want.worse_than_current
        assert choice.lost_share == pytest.approx(want.lost_share)
        ((kind, text),) = win.prompts.asked
        assert kind == "apply_worse" and "before" in text and "optimised" in text
        assert f"{100 * choice.current['lost_share']:.2f}%" in text
        assert f"{100 * choice.lost_share:.2f}%" in text and "Why: " in text
        names = [r.name for r, _ in win.replay_panel.results]
        assert names == ["optimised on the replay", "the plan's layout before"]
        note = win.replay_panel.note.text()
        if answer:
            assert "applied as asked" in note
            np.testing.assert_allclose(d.cameras, choice.cameras)
        else:
            assert "the plan's layout is kept" in note
            np.testing.assert_allclose(d.cameras, before)


def test_a_distribution_is_resampled_not_dropped_and_another_one_is_named(qtbot, win, tmp_path):
    """A new raster step resamples the plan's distribution by area (said
    in the status bar), undo brings the old back; a distribution file with another grid
    than the plan's, chosen when the plan's is missing, is named, and the plan is marked
    unsaved; the question is asked in the window's words."""
    from camplan.core import Distribution
    from camplan.core.cli import main

    sc = Scenario.from_preset("f180-2006", grid_step=100)
    p = np.ones(sc.raster.shape)
    p[:12] = 9.0
    made = Distribution(sc.raster.x, sc.raster.y, p, source="made")
    made.save(tmp_path / "D.npz")
    plan = tmp_path / "p.json"
    argv = [
        "optimize",
        "--preset",
        "f180-2006",
        "--cameras",
        "3",
        "--distribution",
        str(tmp_path / "D.npz"),
    ]
    assert main([*argv, "--grid-step", "100", "--restarts", "2", "--quiet", "--out",
                 str(plan)]) == 0  # fmt: skip
    assert win.files.open_layout_file(str(plan))
    d = win.doc
    assert d.scenario.distribution.sha256 == made.sha256 and not d.is_dirty()
    opened = d.scenario.distribution
    win.model_panel.step.setValue(50)
    win.model_panel.step.editingFinished.emit()
    dist = d.scenario.distribution
    assert dist.source == opened.source
    assert dist.p.shape == (sc.raster.nx * 2 - 1, sc.raster.ny * 2 - 1)
    want = opened.resampled(d.scenario.raster)
    np.testing.assert_allclose(dist.p, want.p)
    assert "resampled by area" in win.statusBar().currentMessage()
    assert "resampled by area" in d.note and d.is_dirty()
    d.undo_stack.undo()
    assert d.scenario.distribution.sha256 == made.sha256
    # the plan's distribution is gone; another grid is chosen
    (tmp_path / "D.npz").unlink()
    other = Distribution(sc.raster.x, sc.raster.y, np.ones(sc.raster.shape) + p, source="other")
    other.save(tmp_path / "E.npz")
    win.prompts = ScriptedPrompts(distribution=("file", str(tmp_path / "E.npz")))
    assert win.files.open_layout_file(str(plan))
    ((kind, text),) = win.prompts.asked
    assert kind == "distribution"
    assert d.scenario.distribution.sha256 == other.sha256
    assert d.is_dirty()
    assert "E.npz" in win.last_error and "is not the one the plan was made with" in win.last_error
    # the question in the window's words
    from camplan.core.plan import DistributionMissing

    e = DistributionMissing(str(plan), str(tmp_path / "D.npz"), "no such file", made.sha256)
    assert "--distribution" not in e.window_text() and "uniform distribution" in e.window_text()


def test_error_boxes_do_not_pile_up(qtbot, win):
    """One message box at a time; newer messages go into it."""
    from PySide6.QtWidgets import QMessageBox

    for k in range(5):
        win.show_error(f"problem {k}\nline two of {k}")
    boxes = [b for b in win.findChildren(QMessageBox) if b.isVisible()]
    assert len(boxes) == 1
    box = boxes[0]
    assert box.text() == "problem 4" and "5 messages" in box.informativeText()
    assert all(f"problem {k}" in box.detailedText() for k in range(5))
    assert win.error_log[-1] == "problem 4\nline two of 4" and len(win.error_log) == 5
    box.done(0)
    qtbot.waitUntil(lambda: win._error_box is None)
    win.show_error("a new one")
    boxes = [b for b in win.findChildren(QMessageBox) if b.isVisible()]
    assert len(boxes) == 1 and boxes[0].text() == "a new one"
    boxes[0].done(0)


def test_a_drag_moves_the_footprints_without_rebuilding_the_legend(qtbot, win):
    """While a camera with a lens is dragged, its footprints move (the
    same curves, new data: the footprint of the dragged position) and the legend is not
    rebuilt; the header's preview is the core's score of the dragged layout."""
    from camplan.core import usecases
    from camplan.core.model.camera import Lens, footprint

    d = win.doc
    assert d.revise("Set lens", lens=Lens(60.0, 45.0, (1280, 1024)))
    ov = win.view.overlays
    curves = list(ov.items["footprints"])
    builds = ov.legend_builds
    assert len(curves) == 2 * len(d.cameras) and "seen on the floor" in ov.shown
    for k in range(5):
        win.on_drag(2, 300.0 + 50 * k, -400.0)
    assert ov.items["footprints"] == curves and ov.legend_builds == builds
    moved = d.cameras.copy()
    moved[2, :2] = (500.0, -400.0)
    want = footprint(moved[2], d.optics[2].lens, d.optics[2].orientation, d.scenario.model.r_B)
    x, y = curves[2].getData()
    np.testing.assert_allclose(np.column_stack([x, y])[:4], want, atol=1e-6)
    head = usecases.score(d.plan.replace(cameras=moved)).headline
    assert win.value_label.text() == head.text() + "   (9 cameras, dragging)"
    win.on_drop(2, 500.0, -400.0)
    assert ov.legend_builds == builds  # the same overlays: the same legend


@pytest.mark.slow
def test_the_sweep_marks_the_counts_that_do_not_meet_coverage(qtbot, win):
    """A count whose layout leaves holes is not shown as if it were fine: a red cross on
    the chart and a NOT MET line, as the core's sweep rows say."""
    from camplan.core import usecases
    from camplan.core.model.camera import Lens
    from camplan.core.solver import run

    d = win.doc
    assert d.revise("Set lens", lens=Lens(40.0, 30.0, (1280, 1024)))
    win.sweep.n_from.setValue(1)
    win.sweep.n_to.setValue(3)
    win.sweep.restarts.setValue(2)
    run_job(qtbot, win, win.jobs.start_sweep)
    core = run(usecases.sweep_steps(d.plan, [1, 2, 3], restarts=2, seed=win.optimise.seed.value()))
    short = [r.n for r in core.table.rows if not r.result.coverage["met"]]
    assert short and short[0] == 1  # one camera does not see the F180 field from 4 m
    xs, _ = win.sweep.not_met.getData()
    assert list(xs) == short
    assert f"COVERAGE NOT MET with N = {', '.join(map(str, short))}" in win.sweep.fit.text()
    # counts whose layouts break the mounting constraints: crossed and said too, as the core
    # sweeps the same plan (two or three cameras 3 m apart in a 1 m square cannot all fit)
    from camplan.core.model.constraints import Zone

    assert d.revise("Fence", regions=[Zone.rect(-500.0, -500.0, 500.0, 500.0)], min_spacing=3000.0)
    win.sweep.n_from.setValue(2)
    run_job(qtbot, win, win.jobs.start_sweep)
    core = run(usecases.sweep_steps(d.plan, [2, 3], restarts=2, seed=win.optimise.seed.value()))
    broken = [r for r in core.table.rows if r.result.violations]
    assert [r.n for r in broken] == [2, 3]
    shown = [r.result.violations for r in win.sweep.table.rows]
    assert shown == [r.result.violations for r in core.table.rows]
    xs, _ = win.sweep.not_met.getData()
    assert list(xs) == [2, 3]
    said = ", ".join(f"{r.n} ({len(r.result.violations)})" for r in broken)
    assert f"MOUNTING CONSTRAINTS NOT MET with N = {said}" in win.sweep.fit.text()
    # said in the status bar too: the tab's lines can be below a small dock's fold
    assert win.statusBar().currentMessage() == win.sweep.fit.text().replace("\n", "; ")


def test_fixed_cameras_outside_the_constraints_are_noted_in_the_header(qtbot, win, tmp_path):
    """A layout whose fixed cameras lie outside the allowed region opens feasible (they are
    not judged), and the header says what they break, all of it in its tooltip."""
    from camplan.core import usecases
    from camplan.core.model.constraints import Constraints, Zone
    from camplan.core.plan import Plan

    sc = Scenario.from_preset("ssl-div-a", grid_step=100)
    plan = Plan(sc, [[0.0, 0.0, 6000.0], [100.0, 0.0, 6000.0], [-4000.0, 0.0, 6000.0]],
                fixed=[True, True, False],
                constraints=Constraints(regions=[Zone.rect(-6600.0, -4800.0, -1000.0, 4800.0)],
                                        min_spacing=1000.0))  # fmt: skip
    lay = usecases.score(plan)
    assert lay.feasible and len(lay.fixed_notes) == 3
    path = tmp_path / "fixed.json"
    lay.save(path)
    assert win.files.open_layout_file(str(path))
    assert "note: fixed camera(s) outside the constraints (3)" in win.value_label.text()
    assert "NOT MET" not in win.value_label.text()
    tip = win.value_label.toolTip()
    assert all(n in tip for n in lay.fixed_notes)


def test_the_header_says_a_large_objective_in_whole_mm(qtbot, win):
    """While a solve runs the header shows its best objective so far, in the words of the
    finished header (whole mm above 1 m), not 1095651.6015 mm."""
    win.show_value(1095651.6015)
    assert win.value_label.text().startswith("Objective 1,095,652 mm")
    win.show_value(41.84091)
    assert win.value_label.text().startswith("Objective 41.8409 mm")


def test_an_optimise_that_ends_worse_than_the_plan_says_so(qtbot, win):
    """One restart from another seed can end above the plan's own layout: the window
    applies the result, as the core solves it, and says it is worse and how to go back;
    a result that is better says nothing of the kind."""
    from camplan.core import usecases
    from camplan.core.words import mm

    d = win.doc
    good = usecases.solve(d.plan, 2, seed=0, restarts=8).layout
    d.apply_layout(good, "Apply a good layout")
    before = d.headline.objective
    seed = next((s for s in range(1, 40)
                 if usecases.solve(d.plan, 2, seed=s, restarts=1).layout.headline.objective
                 > before * (1 + 1e-9)), None)  # fmt: skip
    assert seed is not None  # one restart from some seed ends above 8 restarts' best
    want = usecases.solve(d.plan, 2, seed=seed, restarts=1).layout
    win.optimise.n.setValue(2)
    win.optimise.restarts.setValue(1)
    win.optimise.seed.setValue(seed)
    run_job(qtbot, win, win.jobs.start_optimise)
    np.testing.assert_allclose(d.cameras, want.cameras)
    text = win.optimise.best.text()
    assert f"WORSE than the plan's layout before ({mm(before)}): Edit > Undo" in text
    d.undo_stack.undo()
    assert d.headline.objective == pytest.approx(before)
    win.optimise.restarts.setValue(8)
    win.optimise.seed.setValue(0)
    run_job(qtbot, win, win.jobs.start_optimise)  # the same best again: not worse
    assert "WORSE" not in win.optimise.best.text()


def test_every_plan_panel_fits_its_dock_whole(qtbot, win):
    """At a 1280 x 720 window no panel of the plan dock is cut off on the right (its
    coverage words were): each fits its scroll area's width, with room for the bar."""
    win.resize(1280, 720)
    tabs = win.side_tabs
    for i in range(tabs.count()):
        tabs.setCurrentIndex(i)
        qtbot.wait(10)
        area = tabs.widget(i)
        panel = area.widget()
        assert area.viewport().width() >= panel.minimumSizeHint().width(), tabs.tabText(i)
        assert not area.horizontalScrollBar().isVisible(), tabs.tabText(i)


def test_long_table_headers_take_two_lines_and_keep_their_text(qtbot):
    # Before: at 1280 x 720 the Failures tab's headers read "th hole penal" and "ster points
    # sh" (stretched columns narrower than their one-line headers).
    from camplan.gui.panels._widgets import result_table, two_lines

    assert two_lines("coverage") == "coverage"
    assert two_lines("with hole penalty") == "with hole\npenalty"
    assert two_lines("raster points short") == "raster\npoints short"
    cols = ["camera failed", "E''' (mm)", "with hole penalty", "coverage", "raster points short"]
    t = result_table(cols)
    qtbot.addWidget(t)
    t.resize(420, 200)
    t.show()
    qtbot.wait(10)
    head = t.horizontalHeader()
    fm = head.fontMetrics()
    for k, c in enumerate(cols):
        item = t.horizontalHeaderItem(k)
        assert item.toolTip() == c and item.text().replace("\n", " ") == c
        for line in item.text().split("\n"):  # each line fits its section
            assert fm.horizontalAdvance(line) <= head.sectionSize(k), (c, line)
    assert head.height() >= 2 * fm.lineSpacing()
