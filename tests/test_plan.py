"""The plan: one value for the whole problem, its file (version 2), and constraints that hold."""

import json

import numpy as np
import pytest

from camplan.core import Distribution, Scenario
from camplan.core.errors import FileFormatError
from camplan.core.io.layout import Layout
from camplan.core.model.camera import Orientation, lens_by_name
from camplan.core.model.constraints import Constraints, Truss, Zone
from camplan.core.plan import DistributionMissing, Plan, SolverOptions
from camplan.core.solver import optimize
from camplan.core.vision.views import Optic

LENS = "1/1.8in-1280x1024-f4"


def div_a_constraints():
    return Constraints(
        trusses=[Truss(-6000, -3000, 6000, -3000), Truss(-6000, 3000, 6000, 3000)],
        forbidden=[Zone.rect(-4000, -5000, -2000, 5000)],
    )


def test_truss_cut_by_a_zone_has_two_pieces():
    cons = div_a_constraints()
    for k in range(2):
        pieces = cons.truss_pieces(k)
        assert len(pieces) == 2
        (a0, a1), (b0, b1) = pieces
        assert a0 == 0.0 and a1 == pytest.approx(2000 / 12000)
        assert b0 == pytest.approx(4000 / 12000) and b1 == 1.0


def test_truss_pieces_inside_regions_and_infeasible_trusses():
    cons = Constraints(
        trusses=[Truss(0, 0, 1000, 0)],
        regions=[Zone.rect(100, -10, 300, 10), Zone.rect(250, -10, 600, 10)],
        forbidden=[Zone.rect(400, -50, 450, 50)],
    )
    got = cons.truss_pieces(0)
    assert got == [pytest.approx((0.1, 0.4)), pytest.approx((0.45, 0.6))]
    bad = Constraints(trusses=[Truss(0, 0, 1000, 0)], forbidden=[Zone.rect(-10, -10, 2000, 10)])
    with pytest.raises(Exception, match="no camera can hang anywhere"):
        bad.check_feasible()


def test_solver_keeps_truss_cameras_out_of_a_zone_that_cuts_the_truss():
    """Cameras on a truss that a forbidden zone cuts stay on the truss and out of the zone."""
    sc = Scenario.from_preset("ssl-div-a", grid_step=200, camera_height=6000)
    optic = Optic(lens_by_name(LENS), Orientation(0, 90, 0))
    cons = div_a_constraints()
    r = optimize(sc, 4, seed=0, restarts=6, optics=[optic] * 4, constraints=cons)
    assert r.violations == []
    zone = cons.forbidden[0]
    for c, a in zip(r.cameras, r.truss_of):
        assert abs(c[1] - (-3000 if a == 0 else 3000)) < 1e-6
        assert not zone.contains(c[:2], tol=-1.0)
    assert Layout(sc, r.cameras, optics=r.optics, constraints=cons).feasible


def test_violations_of_a_scored_layout():
    sc = Scenario.from_preset("ssl-div-a", grid_step=200, camera_height=6000)
    cons = div_a_constraints()
    lay = Layout(sc, [[-3000, -3000], [3000, 3000], [0, 0]], constraints=cons)
    assert not lay.feasible
    assert any("camera 1 lies in forbidden zone 1" in v for v in lay.violations)
    assert any("camera 3 is 3000 mm off the nearest truss" in v for v in lay.violations)
    # A fixed camera is where the venue has it: not judged.
    lay = Layout(sc, [[3000, 3000], [0, 0]], fixed=[False, True], constraints=cons)
    assert lay.feasible
    assert cons.nearest_allowed([-3100, -2000]) == pytest.approx([-4000, -3000])


def _plan_with_distribution(tmp_path):
    sc = Scenario.from_preset("f180-2006", grid_step=100)
    p = np.ones(sc.raster.shape)
    p[: sc.raster.nx // 3] = 5.0
    dist = Distribution(sc.raster.x, sc.raster.y, p, source="test grid")
    dpath = tmp_path / "data" / "D.npz"
    dpath.parent.mkdir()
    dist.save(dpath)
    dist = Distribution.load(dpath)
    plan = Plan(
        sc.with_distribution(dist),
        [[-1000, 0, 4000], [1000, 0, 4000]],
        optics=[Optic(lens_by_name(LENS), Orientation(0, 90, 0))] * 2,
        constraints=Constraints(min_spacing=500),
        coverage_k=1,
        options=SolverOptions(seed=3, restarts=5),
        distribution_file=str(dpath),
    )
    return plan, dpath


def test_plan_file_carries_its_distribution(tmp_path):
    plan, dpath = _plan_with_distribution(tmp_path)
    lay = Layout.of(plan)
    path = tmp_path / "plan.json"
    lay.save(path)
    d = json.loads(path.read_text())
    assert d["version"] == 2
    assert d["distribution"]["path"] == "data/D.npz"  # relative: it lies below the plan
    assert d["options"] == {"seed": 3, "restarts": 5}
    assert d["feasible"] is True and d["violations"] == []
    back = Layout.load(path)
    assert back.value == pytest.approx(lay.value, rel=1e-9)
    assert back.plan.distribution_file == str(dpath)
    assert back.plan.options == SolverOptions(3, 5)
    assert back.optics == lay.optics and back.constraints.min_spacing == 500
    # Moved together, the plan still finds it.
    moved = tmp_path / "moved"
    moved.mkdir()
    (moved / "data").mkdir()
    (moved / "data" / "D.npz").write_bytes(dpath.read_bytes())
    (moved / "plan.json").write_text(path.read_text())
    assert Layout.load(moved / "plan.json").value == pytest.approx(lay.value, rel=1e-9)


def test_missing_or_changed_distribution_is_an_error_naming_it(tmp_path):
    plan, dpath = _plan_with_distribution(tmp_path)
    path = tmp_path / "plan.json"
    Layout.of(plan).save(path)
    other = Distribution(
        plan.scenario.raster.x,
        plan.scenario.raster.y,
        np.ones(plan.scenario.raster.shape),
        source="flat",
    )
    other.save(dpath)
    with pytest.raises(DistributionMissing, match="sha256 differs") as e:
        Layout.load(path)
    assert "D.npz" in str(e.value)
    dpath.unlink()
    with pytest.raises(DistributionMissing, match="no such file") as e:
        Layout.load(path)
    assert str(dpath) in str(e.value) and isinstance(e.value, FileFormatError)
    flat = Layout.load(path, uniform=True)
    assert flat.scenario.distribution.source == "uniform"
    given = Layout.load(path, distribution=other)
    assert given.value == pytest.approx(flat.value, rel=1e-9)


def test_version_1_files_still_read(tmp_path):
    plan, dpath = _plan_with_distribution(tmp_path)
    d = Layout.of(plan).to_dict(tmp_path / "v1.json")
    d["version"] = 1
    for key in ("options", "feasible", "violations"):
        d.pop(key)
    d["distribution"].pop("path")
    d["distribution"]["source"] = str(dpath)
    d["solver"] = {"name": "fletcher-reeves", "seed": 4, "restarts": 7}
    (tmp_path / "v1.json").write_text(json.dumps(d))
    back = Layout.load(tmp_path / "v1.json")
    assert back.plan.distribution_file == str(dpath)  # still there, same sha256: used
    assert back.plan.options == SolverOptions(4, 7)
    dpath.unlink()
    back = Layout.load(tmp_path / "v1.json")
    assert back.scenario.distribution.source == "uniform"
    assert "uniform distribution instead" in back.extra["warnings"][0]


def test_plan_optics_for_added_cameras():
    sc = Scenario.from_preset("f180-2006", grid_step=100)
    a = Optic(lens_by_name(LENS), Orientation(0, 90, 0))
    b = Optic(lens_by_name(LENS))
    plan = Plan(sc, [[0, 0, 4000], [1, 0, 4000], [2, 0, 4000]], optics=[a, b, a])
    assert plan.shared_optic() == a
    assert plan.optics_for(5) == (a, b, a, a, a)
    assert Plan(sc).optics_for(2) == (Optic(), Optic())


# -- the command line on plans ------------------------------------------------------------------
def run(*argv):
    import io

    from camplan.core.cli import main

    out, err = io.StringIO(), io.StringIO()
    code = main([str(a) for a in argv], stdout=out, stderr=err)
    return code, out.getvalue(), err.getvalue()


DIV_A = [
    "--preset", "ssl-div-a", "--height", "6000", "--camera", LENS, "--orientation", "0,90,0",
    "--keep-orientation", "--truss=-6000,-3000,6000,-3000", "--truss=-6000,3000,6000,3000",
    "--forbid=-4000,-5000,-2000,5000", "--grid-step", "200", "--restarts", "4", "--quiet",
]  # fmt: skip


def _on_truss_outside_zone(doc):
    for c in doc["cameras"]:
        assert abs(abs(c["y"]) - 3000) < 1e-3
        assert not (-4000 + 1 < c["x"] < -2000 - 1)
        assert c["lens"]["name"] == LENS and c["orientation"]["yaw"] == 90.0


@pytest.mark.slow
def test_optimize_plan_solves_the_files_problem_again(tmp_path):
    a = tmp_path / "a.json"
    code, _, err = run("optimize", "--cameras", 4, *DIV_A, "--out", a)
    assert code == 0, err
    da = json.loads(a.read_text())
    assert da["feasible"] and da["violations"] == [] and da["options"]["restarts"] == 4
    _on_truss_outside_zone(da)
    code, out, err = run("optimize", "--plan", a, "--quiet", "--json")
    assert code == 0, err
    db = json.loads(out)
    assert db["objective"]["value"] == pytest.approx(da["objective"]["value"], rel=1e-9)
    assert db["constraints"] == da["constraints"]
    _on_truss_outside_zone(db)
    # Overrides: fewer cameras, another seed; the lens and trusses stay.
    code, out, err = run("optimize", "--plan", a, "--cameras", 3, "--seed", 5, "--quiet", "--json")
    dc = json.loads(out)
    assert code == (0 if dc["coverage"]["met"] else 3), err
    assert len(dc["cameras"]) == 3 and dc["options"]["seed"] == 5
    _on_truss_outside_zone(dc)
    # The sweep takes the plan too: every row on the trusses.
    code, out, err = run("sweep", "--plan", a, "--cameras", "2-3", "--quiet", "--json")
    rows = json.loads(out)["rows"]
    assert code == (0 if all(r["coverage"]["met"] for r in rows) else 3), err
    for row in rows:
        for x, y, _z in row["cameras"]:
            assert abs(abs(y) - 3000) < 1e-3 and not (-3999 < x < -2001)


def test_plan_with_a_distribution_round_trip_and_missing_file(tmp_path):
    sc = Scenario.from_preset("f180-2006", grid_step=100)
    p = np.ones(sc.raster.shape)
    p[:15] = 8.0
    Distribution(sc.raster.x, sc.raster.y, p, source="made").save(tmp_path / "D.npz")
    plan = tmp_path / "p.json"
    code, _, err = run(
        "optimize", "--preset", "f180-2006", "--cameras", 3, "--distribution",
        tmp_path / "D.npz", "--restarts", 2, "--quiet", "--out", plan,
    )  # fmt: skip
    assert code == 0, err
    value = json.loads(plan.read_text())["objective"]["value"]
    assert json.loads(plan.read_text())["distribution"]["path"] == "D.npz"
    code, out, err = run("evaluate", plan, "--json")
    assert code == 0 and err == ""
    assert json.loads(out)["objective"]["value"] == pytest.approx(value, rel=1e-6)
    (tmp_path / "D.npz").unlink()
    for argv in (("evaluate", plan), ("optimize", "--plan", plan), ("replay", plan, "--log", plan)):
        code, out, err = run(*argv)
        assert code == 2 and "D.npz" in err and "no such file" in err and "Traceback" not in err
    code, out, err = run("evaluate", plan, "--uniform", "--json")
    assert code == 0 and json.loads(out)["distribution"]["source"] == "uniform"


def test_a_result_that_breaks_a_constraint_is_not_written(tmp_path):
    out_path = tmp_path / "x.json"
    # Two cameras on a 400 mm truss cannot be 2000 mm apart.
    argv = [
        "optimize", "--preset", "f180-2006", "--cameras", 2, "--grid-step", 200, "--restarts",
        1, "--quiet", "--truss=-200,0,200,0", "--min-spacing", 2000, "--out", out_path,
    ]  # fmt: skip
    code, out, err = run(*argv)
    assert code == 2 and "breaks" in err and "NOT MET" in out
    assert not out_path.exists()
    code, out, err = run(*argv, "--allow-violations")
    assert code == 3 and "camplan: NOT MET: cameras 1 and 2 are" in err, err  # written, said
    d = json.loads(out_path.read_text())
    assert d["feasible"] is False and d["violations"]


def test_one_set_of_validators_names_the_parameter():
    from camplan.core.errors import ParameterError
    from camplan.core.model.camera import Lens
    from camplan.core.model.field import PRESETS
    from camplan.core.validate import coverage_k, number, numbers, whole

    cases = [
        (lambda: Lens("60", 40), "hfov_deg"),  # a string is not an angle
        (lambda: Lens(60, 40, (1920.5, 1200)), "resolution width"),
        (lambda: Orientation(True, 0, 0), "pitch"),
        (lambda: SolverOptions(seed=-1), "seed"),
        (lambda: SolverOptions(restarts=0), "restarts"),
        (lambda: Constraints(min_spacing=float("nan")), "min-spacing"),
        (lambda: PRESETS["ssl-div-b"].replace(width="9000"), "width"),
        (lambda: coverage_k(9), "coverage"),
        (lambda: whole("n", 2.0, 1, 3), "n"),
        (lambda: number("x", 1e400), "x"),
        (lambda: numbers("truss", [1, 2, "z"], 4), "truss"),
    ]
    for make, name in cases:
        with pytest.raises(ParameterError) as e:
            make()
        assert e.value.name == name, (name, str(e.value))
    assert number("x", np.float32(2.5)) == 2.5 and whole("n", np.int64(3), 1, 3) == 3


def test_the_documented_plan_api(tmp_path):
    """README: the plan and the use cases, as documented."""
    from camplan.core import usecases

    sc = Scenario.from_preset("f180-2006", grid_step=200)
    Layout(sc, [[-1000, 0], [1000, 0]]).save(tmp_path / "plan.json")
    plan = Layout.load(tmp_path / "plan.json").plan
    solved = usecases.solve(plan, 4, seed=0)
    assert len(solved.layout.cameras) == 4 and solved.layout.violations == []
    assert solved.result.value == pytest.approx(solved.layout.value)
    plan2 = usecases.revise(plan, preset="ssl-div-b", coverage=2)
    assert plan2.scenario.field.name == "ssl-div-b" and plan2.coverage_k == 2
    from camplan.core.solver import run

    swept = run(usecases.sweep_steps(plan, [2, 3], restarts=2))
    assert len(swept.layout(3).cameras) == 3
    assert usecases.score(plan).value == pytest.approx(Layout.of(plan).value)


def test_a_distribution_is_resampled_by_area_onto_another_raster():
    """Each old cell gives each new cell the share their squares
    overlap (checked by hand), counts too; revise(resample=True) does it on a raster
    change that would otherwise be refused."""
    from camplan.core import Distribution, usecases
    from camplan.core.errors import ParameterError
    from camplan.core.model.parameters import Raster

    r0 = Raster(-1000, 1000, -500, 500, 50)
    x, y = r0.x, r0.y
    p = np.zeros(r0.shape)
    i0, j0 = int(np.argmin(abs(x - 0))), int(np.argmin(abs(y - 0)))
    i50 = int(np.argmin(abs(x - 50)))
    p[i0, j0] = 1.0  # the cell [-25, 25]^2
    p[i50, j0] = 1.0  # the cell [25, 75] x [-25, 25]
    c = p * 10
    d = Distribution(x, y, p, c, source="two cells")
    r1 = Raster(-1000, 1000, -500, 500, 100)
    e = d.resampled(r1)
    k0 = int(np.argmin(abs(r1.x - 0)))
    k100 = int(np.argmin(abs(r1.x - 100)))
    m0 = int(np.argmin(abs(r1.y - 0)))
    assert e.p[k0, m0] == pytest.approx(0.75)  # all of the first, half of the second
    assert e.p[k100, m0] == pytest.approx(0.25)
    assert e.p.sum() == pytest.approx(1.0) and np.count_nonzero(e.p) == 2
    assert e.counts[k0, m0] == pytest.approx(15.0) and e.counts.sum() == pytest.approx(20.0)
    assert e.meta["resampled_from"]["step"] == 50 and e.meta["resampled_from"]["kept"] == 1.0
    # coarse to fine: a uniform grid stays uniform inside
    f = Distribution.uniform(r1).resampled(r0)
    inner = f.p[2:-2, 2:-2]
    np.testing.assert_allclose(inner, inner.mean(), rtol=1e-12)
    # the plan: refused without resample, resampled with it
    sc = Scenario.from_preset("f180-2006", grid_step=100)
    q = np.ones(sc.raster.shape)
    q[:10] = 5.0
    plan = Plan(Scenario(sc.field, sc.model, sc.raster,
                         Distribution(sc.raster.x, sc.raster.y, q, source="made")))  # fmt: skip
    with pytest.raises(ParameterError, match="distribution"):
        usecases.revise(plan, grid_step=50)
    got = usecases.revise(plan, grid_step=50, resample=True)
    assert got.scenario.raster.step == 50 and got.distribution.source == "made"
    assert got.distribution_file is None
    np.testing.assert_allclose(got.distribution.p,
                               plan.distribution.resampled(got.scenario.raster).p)  # fmt: skip
