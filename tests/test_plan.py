"""The plan: one value for the whole problem, its file (version 2), and constraints that hold."""

import json

import numpy as np
import pytest

from camplan.core import Distribution, Scenario
from camplan.core.camera import Orientation, lens_by_name
from camplan.core.constraints import Constraints, Truss, Zone
from camplan.core.errors import FileFormatError
from camplan.core.layout import Layout
from camplan.core.plan import DistributionMissing, Plan, SolverOptions
from camplan.core.solver import optimize
from camplan.core.views import Optic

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
    """Issue 10: cameras 1 and 2 ended inside the forbidden strip."""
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
