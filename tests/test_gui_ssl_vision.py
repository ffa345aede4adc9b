"""ssl-vision in the window (issue 39): the camera table's ids, the calibration layer, the
requirements' switch and the import of a settings file compute what the core computes
for the same plan, through edits, undo and opening files."""

import io
import json

import numpy as np
import pytest

from camplan.core import usecases
from camplan.core.cli import main
from camplan.core.io.layout import Layout
from tests.test_ssl_vision import _field_config, _quadrants, _real_camera, _thread, varxml


def _open(qtbot, w, lay, tmp_path, name="p.json"):
    path = tmp_path / name
    lay.save(path)
    assert w.files.open_layout_file(str(path)), w.messages.last_error
    w.doc.settle()
    return path


def _core(w):
    """The core's ssl-vision view of the window's plan, made afresh."""
    return Layout.of(w.doc.plan).ssl_vision


def _table_ssl(w):
    t = w.cameras.table
    col = w.cameras.COLS.index("ssl-vision")
    return [t.item(r, col).text() for r in range(t.rowCount())]


def test_the_table_and_the_layer_are_the_cores(qtbot, window, tmp_path):
    w = window
    _open(qtbot, w, _quadrants(), tmp_path)
    sv = _core(w)
    assert _table_ssl(w) == [f"{i}: {f.verdict}" for i, f in zip(sv.ids, sv.feasibility)]
    w.layers.show("calibration")
    shown = w.view.overlays.calibration_shown
    assert shown is not None
    assert list(shown.ids) == list(sv.ids)
    assert [f.verdict for f in shown.feasibility] == [f.verdict for f in sv.feasibility]
    assert [f.segments for f in shown.feasibility] == [f.segments for f in sv.feasibility]
    assert [(s.a, s.b, round(s.min_overlap_mm, 6)) for s in shown.seams] == [
        (s.a, s.b, round(s.min_overlap_mm, 6)) for s in sv.seams]  # fmt: skip
    items = w.view.overlays.items["calibration"]
    n_cp = sum(len(f.control_points) for f in sv.feasibility)
    n_seg = sum(len(f.segments) for f in sv.feasibility)
    # per tile its outline and name, its lines, circle, control points; per seam a line
    # and its name
    circles = sum(f.circle_points is not None for f in sv.feasibility)
    assert len(items) == 2 * len(sv.feasibility) + n_seg + circles + n_cp + 2 * len(sv.seams)
    assert "ssl-vision tile (its id: verdict)" in w.view.overlays.shown
    # another layer: the calibration's items go
    w.layers.show("risk")
    assert not w.view.overlays.items["calibration"]


def test_after_a_move_and_undo_the_ids_follow_the_plan(qtbot, window, tmp_path):
    w = window
    _open(qtbot, w, _quadrants(), tmp_path)
    w.layers.show("calibration")
    before = list(_core(w).ids)
    # camera 1 moved over the tile of camera 2 and camera 2 over camera 1's: ids swap
    c = w.doc.cameras
    w.doc.move_camera(0, float(c[1, 0]), float(c[1, 1]))
    w.doc.settle()
    w.doc.move_camera(1, float(c[0, 0]), float(c[0, 1]))
    w.doc.settle()
    after = _core(w)
    assert _table_ssl(w) == [f"{i}: {f.verdict}" for i, f in zip(after.ids, after.feasibility)]
    assert list(w.view.overlays.calibration_shown.ids) == list(after.ids)
    w.doc.undo_stack.undo()
    w.doc.undo_stack.undo()
    w.doc.settle()
    assert list(_core(w).ids) == before
    assert [t.split(":")[0] for t in _table_ssl(w)] == [str(i) for i in before]
    assert list(w.view.overlays.calibration_shown.ids) == before


def test_the_requirement_switch_is_the_plans_and_says_not_met(qtbot, window, tmp_path):
    w = window
    lay = _quadrants()
    cams = lay.cameras.copy()
    cams[0] = [-6000, 4500, 1800]  # 1.8 m above a corner of its tile: not ok
    _open(qtbot, w, Layout.of(lay.plan.replace(cameras=cams)), tmp_path)
    assert not w.doc.plan.require_calibration
    assert "CALIBRATION NOT MET" not in w.value_label.text()
    w.mount.calib.setChecked(True)
    w.doc.settle()
    w.header.show()
    assert w.doc.plan.require_calibration
    core = Layout.of(w.doc.plan).calibration_unmet
    assert core and w.doc.calibration_unmet() == core
    assert "CALIBRATION NOT MET" in w.value_label.text()
    w.mount.seam_on.setChecked(True)
    w.doc.settle()
    assert w.doc.plan.min_seam_mm == w.mount.seam.value()
    w.doc.undo_stack.undo()
    w.doc.undo_stack.undo()
    w.doc.settle()
    w.header.show()
    assert not w.doc.plan.require_calibration and w.doc.plan.min_seam_mm is None
    assert not w.mount.calib.isChecked() and not w.mount.seam_on.isChecked()
    assert "CALIBRATION NOT MET" not in w.value_label.text()
    # saved, the requirement is the file's: the command line says it too (exit 3)
    w.mount.calib.setChecked(True)
    w.doc.settle()
    path = tmp_path / "req.json"
    assert w.files.save_layout_to(str(path))
    out, err = io.StringIO(), io.StringIO()
    assert main(["evaluate", str(path)], stdout=out, stderr=err) == 3
    assert "CALIBRATION NOT MET" in err.getvalue()


def test_importing_settings_is_the_command_lines_evaluate(qtbot, window, tmp_path):
    w = window
    q0, t0 = _real_camera((-2250.0, 1500.0, 4000.0))
    q1, t1 = _real_camera((2250.0, -1500.0, 4000.0), 90.0)
    tree = [_field_config(total=4),
            _thread("Thread 0", 1100.5, (960.0, 540.0), 0.05, q0, t0, index=1),
            _thread("Thread 1", 1100.5, (960.0, 540.0), 0.0, q1, t1, index=2),
            _thread("Thread 2", 500.0, (390.0, 290.0), 0.0, (0.7, -0.7, 0.0, 0.0),
                    (0.0, 1250.0, 3500.0), index=0)]  # fmt: skip
    path = tmp_path / "robocup-ssl.xml"
    path.write_text(varxml(tree, comma=True))
    assert w.files.import_settings(str(path)), w.messages.last_error
    w.doc.settle()
    out, err = io.StringIO(), io.StringIO()
    code = main(["evaluate", "--cameras-from-ssl-vision", str(path), "--json"], stdout=out,
                stderr=err)  # fmt: skip
    assert code in (0, 3), err.getvalue()
    doc = json.loads(out.getvalue())
    d = w.doc
    assert d.ids == [c["id"] for c in doc["cameras"]] == [1, 2]
    assert np.allclose(d.cameras, [[c["x"], c["y"], c["z"]] for c in doc["cameras"]], atol=1e-6)
    assert d.value == pytest.approx(doc["objective"]["value"], rel=1e-12)
    assert list(_core(w).ids) == [c["ssl_vision_id"] for c in doc["cameras"]] == [1, 2]
    assert d.path is None  # a new plan, not saved yet
    # the camera left out is said, as the command line says it
    assert any("camera 0: ssl-vision's default calibration" in n for n in w.files.import_notes)
    assert "camera 0: ssl-vision's default calibration" in err.getvalue()
    # and with the uncalibrated one
    assert w.files.import_settings(str(path), uncalibrated=True)
    w.doc.settle()
    assert w.doc.ids == [0, 1, 2]


def test_a_damaged_settings_file_leaves_the_plan(qtbot, window, tmp_path):
    w = window
    _open(qtbot, w, _quadrants(), tmp_path)
    before = w.doc.plan
    bad = tmp_path / "bad.xml"
    bad.write_text("<VarXML><Var name='Thread 0' type='list'>")
    assert not w.files.import_settings(str(bad))
    assert w.doc.plan is before
    assert (
        str(bad) in w.messages.last_error
        and "not well-formed XML at line 1" in w.messages.last_error
    )


def test_the_solve_with_the_requirement_is_the_cores(qtbot, window, tmp_path):
    """Optimise in the window with every camera required ok: what the core's use case
    gives the same plan (and every camera ok, or said)."""
    w = window
    lay = _quadrants()
    plan = lay.plan.replace(require_calibration=True)
    plan = usecases.revise(plan, restarts=2, seed=3)
    _open(qtbot, w, Layout.of(plan), tmp_path)
    shown = w.doc.plan  # the plan the window solves (the solve may turn its sensors)
    w.optimize_job.start()
    assert w.runner.worker is not None, w.messages.last_error
    qtbot.waitUntil(lambda: w.runner.worker is None, timeout=300_000)
    w.doc.settle()
    solved = usecases.solve(shown)
    assert [o.orientation for o in w.doc.plan.optics] == [
        o.orientation for o in solved.layout.optics
    ]
    got = Layout.of(w.doc.plan)
    assert np.allclose(w.doc.cameras, solved.layout.cameras, atol=1e-3)
    assert got.calibration_unmet == solved.layout.calibration_unmet


def test_a_count_ssl_vision_cannot_tile_is_said_on_the_layer(qtbot, window, tmp_path):
    from camplan.core import Scenario
    from camplan.core.model.camera import Orientation, lens_by_name
    from camplan.core.vision.views import Optic

    w = window
    lens = lens_by_name("BFS-U3-51S5C-C-f5")
    lay = Layout(Scenario.of_venue("ssl-div-a"), np.array([[-4000, 0, 6000], [0, 0, 6000],
                                                          [4000, 0, 6000]], float),
                 optics=[Optic(lens, Orientation())] * 3)  # fmt: skip
    _open(qtbot, w, lay, tmp_path)
    w.layers.show("calibration")
    assert _table_ssl(w) == ["-", "-", "-"]
    assert "ssl-vision splits a field among 1, 2, 4, 6, 8 cameras only" in (
        w.statusBar().currentMessage())  # fmt: skip
    assert not w.view.overlays.items["calibration"]
