import csv
import json

import numpy as np
import pytest

from camplan.core import Distribution, FileFormatError, Scenario, evaluate
from camplan.core.io.layout import Layout
from camplan.core.solver import optimize


@pytest.fixture(scope="module")
def layout():
    sc = Scenario.from_preset("f180-2006", grid_step=100)
    r = optimize(sc, 4, seed=0, restarts=2, fixed=[[0, 0, 4500]])
    return Layout(sc, r.cameras, r.fixed, value=r.value, solver=r.solver_dict())


def test_json_has_the_documented_keys(layout):
    d = json.loads(layout.to_json())
    assert d["format"] == "camplan-layout" and d["version"] == 2
    assert d["objective"]["name"] == "E'''" and d["objective"]["unit"] == "mm"
    assert d["objective"]["value"] == pytest.approx(layout.value)
    # four cameras: ssl-vision's ids 0..3, one each (issue 39)
    assert sorted(c.pop("ssl_vision_id") for c in d["cameras"]) == [0, 1, 2, 3]
    assert d["cameras"][0] == {
        "id": 1,
        "x": 0.0,
        "y": 0.0,
        "z": 4500.0,
        "fixed": True,
        "lens": None,
        "orientation": {"pitch": 0.0, "yaw": 0.0, "roll": 0.0},
    }
    assert d["coverage"]["share"] == 1.0 and d["coverage"]["k"] == 1
    assert d["pixels"]["worst_mm_per_px"] is None
    assert d["constraints"]["trusses"] == []
    assert {"name", "seed", "restarts", "iterations", "elapsed_s"} <= set(d["solver"])
    assert d["distribution"]["source"] == "uniform" and len(d["distribution"]["sha256"]) == 64
    assert d["field"]["length"] == 4900 and d["model"]["grid_step"] == 100
    assert "camplan_version" in d and "created" in d


def test_save_and_load_round_trip(tmp_path, layout):
    path = tmp_path / "l.json"
    layout.save(path)
    back = Layout.load(path)
    np.testing.assert_allclose(back.cameras, layout.cameras, atol=1e-3)
    assert back.fixed.tolist() == layout.fixed.tolist() and back.ids == layout.ids
    assert back.value == pytest.approx(layout.value, rel=1e-6)
    assert back.scenario.raster == layout.scenario.raster
    assert back.scenario.field == layout.scenario.field


def test_csv_for_the_crew(tmp_path, layout):
    path = tmp_path / "l.csv"
    layout.save_csv(path)
    with path.open() as fh:
        rows = list(csv.reader(fh))
    assert rows[0][:4] == ["camera", "x_mm", "y_mm", "z_mm"]  # the first four, as ever
    assert len(rows) == 5 and rows[1][:4] == ["1", "0.0", "0.0", "4500.0"]
    # no lens: the lens columns are empty; straight down: the aim point is below the camera
    assert rows[1][4:9] == [""] * 5 and rows[1][9:14] == ["0", "0", "0", "0.0", "0.0"]
    # ssl-vision's id (issue 39), and no tz or verdict without a lens
    assert rows[0][14:] == ["ssl_vision_id", "ssl_vision_tz_mm", "calibration"]
    ids = layout.ssl_vision.ids
    assert [r[14] for r in rows[1:]] == [str(i) for i in ids] and rows[1][15:] == ["", ""]


@pytest.mark.parametrize(
    "mutate, key",
    [
        (lambda d: d.pop("cameras"), "cameras"),
        (lambda d: d["cameras"][1].update(x="far"), "cameras[1].x"),
        (lambda d: d["cameras"][0].update(fixed="yes"), "cameras[0].fixed"),
        (lambda d: d["model"].pop("r_R"), "model.r_R"),
        (lambda d: d["model"]["area"].update(xmin=None), "model.area.xmin"),
        (lambda d: d.update(version=7), "version"),
        (lambda d: d.update(format="other"), "format"),
        (lambda d: d["field"].pop("width"), "field"),
    ],
)
def test_malformed_file_names_the_key(tmp_path, layout, mutate, key):
    d = json.loads(layout.to_json())
    mutate(d)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(d))
    with pytest.raises(FileFormatError) as e:
        Layout.load(path)
    assert f"'{key}'" in str(e.value) and str(path) in str(e.value)


def test_not_json_names_line(tmp_path):
    path = tmp_path / "x.json"
    path.write_text('{\n  "format": \n')
    with pytest.raises(FileFormatError, match="line 3"):
        Layout.load(path)


def test_atomic_save_keeps_old_file_on_failure(tmp_path, layout, monkeypatch):
    path = tmp_path / "l.json"
    layout.save(path)
    before = path.read_text()
    import errno

    from camplan.core import system

    def fails(fd):
        raise OSError(errno.EIO, "Input/output error")

    monkeypatch.setattr(system.os, "fsync", fails)  # the write fails inside the atomic block
    with pytest.raises(OSError, match="l.json: cannot be written"):
        layout.save(path)
    assert path.read_text() == before
    assert [p.name for p in tmp_path.iterdir()] == ["l.json"]
    # a NaN that reaches the file is written as null: strict JSON
    monkeypatch.undo()
    monkeypatch.setattr(Layout, "to_dict", lambda self, path=None: {"x": float("nan")})
    layout.save(path)
    assert json.loads(path.read_text()) == {"x": None}


def test_layout_scored_on_a_given_distribution(tmp_path, layout):
    sc = layout.scenario
    p = np.zeros(sc.raster.shape)
    p[:10] = 1.0
    dist = Distribution(sc.raster.x, sc.raster.y, p, source="left end")
    path = tmp_path / "l.json"
    layout.save(path)
    back = Layout.load(path, distribution=dist)
    assert back.value == pytest.approx(evaluate(sc.with_distribution(dist), layout.cameras))
    assert back.value != pytest.approx(layout.value)


def test_saved_files_keep_the_mode_or_follow_the_umask(tmp_path, layout):
    import os
    import stat

    new = tmp_path / "new.json"
    old_mask = os.umask(0o022)
    try:
        layout.save(new)
    finally:
        os.umask(old_mask)
    assert stat.S_IMODE(new.stat().st_mode) == 0o644
    kept = tmp_path / "kept.json"
    kept.write_text("{}")
    kept.chmod(0o640)
    layout.save(kept)
    assert stat.S_IMODE(kept.stat().st_mode) == 0o640 and kept.read_text() != "{}"


def test_a_solved_layout_is_scored_once_and_as_its_plan_would_be(monkeypatch):
    """A solved layout takes the solver's report (computed on the cameras in the order
    written): it is what scoring the layout's plan afresh gives, figure for figure."""
    from camplan.core import usecases
    from camplan.core.model.camera import lens_by_name
    from camplan.core.model.constraints import Constraints, Truss
    from camplan.core.plan import Plan
    from camplan.core.vision import views
    from camplan.core.vision.views import Optic

    sc = Scenario.from_preset("ssl-div-a", grid_step=200, camera_height=6000)
    lens = Optic(lens_by_name("BFS-U3-51S5C-C-f4.5"))
    plan = Plan(
        sc,
        constraints=Constraints(
            trusses=[Truss(-6000, -2500, 6000, -2500), Truss(-6000, 2500, 6000, 2500)]
        ),  # fmt: skip
    )
    calls = []
    real = views.view_report

    def counted(*a, **k):
        calls.append(1)
        return real(*a, **k)

    monkeypatch.setattr(views, "view_report", counted)
    import camplan.core.io.layout as layout_mod
    import camplan.core.solver.general as solver_mod

    monkeypatch.setattr(solver_mod, "view_report", counted)
    monkeypatch.setattr(layout_mod, "view_report", counted)
    solved = usecases.solve(plan, 4, seed=0, restarts=2, new_optic=lens)
    assert len(calls) == 1  # the solver's, once; not again for the layout
    got, fresh = (
        solved.layout.report,
        real(solved.layout.scenario, solved.layout.cameras, list(solved.layout.optics), 1),
    )
    assert got is solved.result.report
    assert (got.value, got.objective, got.share, got.short_mass) == (
        fresh.value, fresh.objective, fresh.share, fresh.short_mass)  # fmt: skip
    np.testing.assert_array_equal(got.counts, fresh.counts)
    np.testing.assert_array_equal(got.holes, fresh.holes)
    np.testing.assert_array_equal(got.mm_per_px, fresh.mm_per_px)
    assert solved.layout.value == got.value == solved.result.value
    # a layout made without a report scores itself, as before
    again = Layout.of(solved.layout.plan)
    assert again.report is not got and again.report.objective == got.objective
    assert len(calls) == 2
