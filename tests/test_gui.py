"""The window, offscreen, through pytest-qt."""

import json

import numpy as np
import pytest
from PySide6.QtCore import QSettings, Qt

from camplan.core import Scenario, evaluate
from camplan.core.layout import Layout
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
    run_job(qtbot, win, win.start_optimise)
    r = win.last_result
    assert not r.cancelled and r.restarts == 3
    d = win.doc
    assert len(d.cameras) == 4 and np.allclose(d.cameras, r.cameras)
    assert d.value == pytest.approx(evaluate(d.scenario, d.cameras))
    assert win.optimise.curve.getData()[0] is not None
    assert len(win.optimise.curve.getData()[1]) == r.iterations


def test_cancel_keeps_the_best_so_far(qtbot, win):
    import time

    win.optimise.n.setValue(9)
    win.optimise.restarts.setValue(5000)
    win.start_optimise()
    w = win.worker
    with qtbot.waitSignal(w.sigProgress, timeout=30_000):
        pass
    t0 = time.perf_counter()
    with qtbot.waitSignal(w.finished, timeout=5_000):
        win.cancel_job()
    assert time.perf_counter() - t0 < 0.5
    r = win.last_result
    assert r.cancelled and 0 < r.restarts < 5000
    assert win.doc.value == pytest.approx(r.value)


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
    assert win.save_layout_to(str(path))
    saved = json.loads(path.read_text())
    assert saved["cameras"][0]["x"] == 111.0
    before = win.doc.cameras.copy()
    win.doc.move_camera(0, -5.0, -5.0)
    assert win.open_layout_file(str(path))
    np.testing.assert_allclose(win.doc.cameras, before, atol=1e-3)
    assert win.doc.value == pytest.approx(Layout.load(path).value)
    assert str(path.resolve()) in win.recent_files()


def test_bad_file_gets_a_message_and_keeps_the_work(tmp_path, win):
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "camplan-layout", "version": 1}')
    before = win.doc.cameras.copy()
    assert not win.open_layout_file(str(bad))
    assert "field" in win.last_error and str(bad) in win.last_error
    assert np.array_equal(win.doc.cameras, before)


def test_logs_load_through_the_worker(qtbot, tmp_path, win):
    log = SimGame().write(tmp_path / "game.log")
    run_job(qtbot, win, lambda: win.scan_logs([str(log)]))
    teams = [win.distribution.team.itemText(i) for i in range(win.distribution.team.count())]
    assert "Alpha" in teams and "Beta" in teams
    assert "Alpha" in win.distribution.summary.toPlainText()
    win.distribution.team.setCurrentText("Beta")
    win.distribution.src.setCurrentText("vision")
    run_job(qtbot, win, win.build_distribution)
    dist = win.doc.scenario.distribution
    truth = SimGame().expected_counts(
        win.doc.scenario.raster, source="vision", team="Beta", mirror=True
    )
    np.testing.assert_array_equal(dist.counts, truth)
    assert win.doc.value == pytest.approx(evaluate(win.doc.scenario, win.doc.cameras))


def test_sweep_and_apply_n(qtbot, win):
    win.sweep.n_from.setValue(2)
    win.sweep.n_to.setValue(4)
    win.sweep.restarts.setValue(2)
    run_job(qtbot, win, win.start_sweep)
    t = win.sweep.table
    assert [r.n for r in t.rows] == [2, 3, 4]
    assert "exp(-" in win.sweep.fit.text()
    win.apply_sweep_n(3)
    assert len(win.doc.cameras) == 3
    assert win.doc.value == pytest.approx(t.rows[1].value)


def test_close_mid_run_stops_the_worker(qtbot, settings):
    from camplan.gui.app import make_window

    w = make_window(None, settings)
    qtbot.addWidget(w)
    w.show()
    w.optimise.restarts.setValue(5000)
    w.start_optimise()
    worker = w.worker
    with qtbot.waitSignal(worker.sigProgress, timeout=30_000):
        pass
    w.close()
    assert worker.isFinished()
    assert settings.value("params/restarts") is not None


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


def test_screenshot_and_exports_are_real_pictures(tmp_path, win):
    from PySide6.QtGui import QImage

    from camplan.gui.app import write_screenshot

    shot = tmp_path / "shot.png"
    sheet_png, sheet_pdf, view_png = (tmp_path / n for n in ("s.png", "s.pdf", "v.png"))
    win.export_sheet(str(sheet_png))
    win.export_sheet(str(sheet_pdf))
    win.export_view(str(view_png))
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
    from camplan.core.views import view_report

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
    win.on_field_clicked(-300.0, -2000.0)
    win.on_field_clicked(300.0, 2000.0)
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
    run_job(qtbot, win, win.start_optimise)
    assert np.allclose(d.cameras[:, 1], 1000.0)
    assert all(o.lens is not None for o in d.optics)
    for layer in (2, 3):
        win.layer.setCurrentIndex(layer)
    path = win.settings.fileName() + ".layout.json"
    assert win.save_layout_to(path)
    back = Layout.load(path)
    assert len(back.constraints.trusses) == 1 and back.optics[0].lens is not None


def test_replay_panel(qtbot, tmp_path, win):
    from camplan.core.replay import replay, replay_steps
    from camplan.core.solver import run

    log = SimGame().write(tmp_path / "game.log")
    win.set_replay_logs([str(log)])
    run_job(qtbot, win, win.start_replay)
    res = win.replay_panel.results
    assert [r.name for r, _ in res] == ["this layout", "venue cameras (log)"]
    want = replay(win.doc.scenario, win.doc.cameras, win.doc.optics, run(replay_steps([log])))
    assert res[0][0].lost_share == pytest.approx(want.lost_share)
    assert win.replay_panel.table.rowCount() == 2
    assert "%" in win.replay_panel.table.item(0, 1).text()
    assert win.layer.currentIndex() == 4 and win.loss_map is not None
