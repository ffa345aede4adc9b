"""The plan panels and the plan files: edits and undo, mounting, saving and opening."""

import json

import numpy as np
import pytest
from PySide6.QtCore import Qt

from camplan.core import Scenario
from camplan.core.io.layout import Layout
from tests.guikit import run_job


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
    assert "not a number" in win.messages.last_error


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
    assert "field" in win.messages.last_error and str(bad) in win.messages.last_error
    assert np.array_equal(win.doc.cameras, before)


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
    win.optimize.n.setValue(2)
    win.optimize.restarts.setValue(2)
    run_job(qtbot, win, win.optimize_job.start)
    assert np.allclose(d.cameras[:, 1], 1000.0)
    assert all(o.lens is not None for o in d.optics)
    for layer in (2, 3):
        win.layer.setCurrentIndex(layer)
    path = win.settings.fileName() + ".layout.json"
    assert win.files.save_layout_to(path)
    back = Layout.load(path)
    assert len(back.constraints.trusses) == 1 and back.optics[0].lens is not None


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
    win.messages.prompts.answers["discard"] = "cancel"
    win.files.new_plan()
    assert d.cameras[0, 0] == 100.0 and ("discard", None) in win.messages.prompts.asked
    assert win.files.save_layout_to(str(tmp_path / "p.json"))
    assert not win.windowTitle().endswith("*") and "p.json" in win.windowTitle()
    # Opening a plan empties the undo stack: undo never mixes two plans.
    assert win.files.open_layout_file(str(tmp_path / "p.json"))
    assert not d.undo_stack.canUndo()
    d.undo_stack.undo()
    assert d.cameras[0, 0] == 100.0
    np.testing.assert_allclose(d.cameras[1:], cams[1:], atol=1e-3)


def test_the_window_never_writes_over_the_plans_own_files(qtbot, win, tmp_path):
    # File > Save as (or an export) onto the plan's distribution is refused: the plan can
    # always be scored again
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
    errors = len(win.messages.log)
    log = tmp_path / "game.log"
    log.write_bytes(b"a log")
    win.distribution_job.paths = [str(log)]
    refused = [
        lambda: win.files.save_layout_to(str(dist)),
        lambda: win.files.save_layout_to(str(log)),
        lambda: win.files.save_distribution_to(str(plan)),
        lambda: win.files._export(lambda: win.doc.layout().save_csv(str(plan)), str(plan)),
        lambda: win.files._export(lambda: win.files.export_sheet(str(dist)), str(dist)),
    ]
    for k, write in enumerate(refused):
        assert not write()
        assert len(win.messages.log) == errors + k + 1
        assert "camplan never writes over an input" in win.messages.last_error
    assert "the plan's robot distribution" in win.messages.log[errors]
    assert "a log the distribution is built from" in win.messages.log[errors + 1]
    assert "the open plan" in win.messages.log[errors + 2]
    assert {f: f.read_bytes() for f in kept} == kept and log.read_bytes() == b"a log"
    # what is the user's to replace: the plan itself (Save), the distribution's own file
    assert win.files.save_layout_to(str(plan)) and win.files.save_distribution_to(str(dist))
    assert win.files.open_layout_file(str(plan))
    assert win.doc.plan.distribution_file == str(dist)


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


def test_selection_shortcuts_and_camera_height(qtbot, win):
    d = win.doc
    win.view.sigCameraClicked.emit(2)
    assert win.cameras.selected_rows() == [2] and win.view.markers[2].selected
    win.cameras.table.selectRow(4)
    assert win.view.markers[4].selected and not win.view.markers[2].selected
    keys = {a.shortcut().toString() for a in (win.act_optimize, win.act_cancel, win.act_fit)}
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
