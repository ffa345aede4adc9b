"""Coverage is a requirement over the field (issue 25, item 1): holes are priced by the
area they leave unseen, never by the robot distribution, and the solver ends without
holes whenever it finds a layout without them."""

import json

import numpy as np
import pytest

from camplan.core import Distribution, Scenario
from camplan.core.model.camera import lens_by_name
from camplan.core.solver import PoseOptions, better_than, optimize
from camplan.core.vision.views import (
    FAILURE_WEIGHT,
    HOLE_MM,
    REQUIRED_WEIGHT,
    Optic,
    ViewObjective,
    hole_weights,
    required_mask,
    view_report,
)

F6 = "BFS-U3-51S5C-C-f6"


def _one_team(grid):
    """A distribution like one team's: robots only in its own half and a strip in front
    of it (zero on most of the field)."""
    sc = Scenario.from_preset("ssl-div-a", grid_step=grid)
    x, y = sc.raster.x, sc.raster.y
    p = np.zeros((x.size, y.size))
    p[(x < 1000)[:, None] & (np.abs(y) < 3000)[None, :]] = 1.0
    return Distribution(x, y, p, source="one team")


def test_holes_cost_the_same_where_no_robot_stood():
    """The same cameras with the same holes: the price of the holes does not depend on
    P_R, and is the area share of the holes times the hole price."""
    uniform = Scenario.from_preset("ssl-div-a", grid_step=200, camera_height=6000)
    zeros = Scenario.from_preset(
        "ssl-div-a", grid_step=200, camera_height=6000, distribution=_one_team(200)
    )
    cams = np.array([[-3000.0, 0.0, 6000.0], [3000.0, 0.0, 6000.0]])
    optics = [Optic(lens_by_name(F6))] * 2
    prices = []
    for sc in (uniform, zeros):
        rep = view_report(sc, cams, optics)
        assert len(rep.holes) > 100  # two cameras do not see Division A
        prices.append(rep.objective - rep.value)
        # at least the step of every hole point, by area
        share = len(rep.holes) / sc.raster.x.size / sc.raster.y.size
        assert rep.objective - rep.value >= HOLE_MM * REQUIRED_WEIGHT * share * (1 - 1e-9)
    assert prices[0] == pytest.approx(prices[1], rel=1e-12)
    # the holes of the one-team plan lie where it has no robots: P_R there is zero
    sc = zeros
    rep = view_report(sc, cams, optics)
    ii = np.searchsorted(sc.raster.x, rep.holes[:, 0])
    jj = np.searchsorted(sc.raster.y, rep.holes[:, 1])
    assert (sc.distribution.p[ii, jj] == 0).mean() > 0.5


def test_the_price_is_linear_in_the_weight():
    sc = Scenario.from_preset("ssl-div-b", grid_step=200)
    cams = np.array([[-2000.0, 0.0, 4000.0], [2500.0, 500.0, 4000.0]])
    optics = [Optic(lens_by_name("BFS-U3-51S5C-C-f4.5"))] * 2
    obj = ViewObjective(sc, optics)
    e, j, *_ = obj(cams, want_grad=False)
    e1, j1, *_ = obj.at(FAILURE_WEIGHT)(cams, want_grad=False)
    assert e1 == e and j > j1 > e
    assert (j1 - e) * REQUIRED_WEIGHT / FAILURE_WEIGHT == pytest.approx(j - e, rel=1e-12)
    rep = view_report(sc, cams, optics)
    assert rep.objective == pytest.approx(j, rel=1e-12)
    assert rep.objective_at(FAILURE_WEIGHT) == pytest.approx(j1, rel=1e-12)
    # the weights are by area on the required area only
    req = required_mask(sc)
    w = hole_weights(req)
    assert w.sum() == pytest.approx(req.sum() / req.size) and (w[~req] == 0).all()


def test_a_layout_without_holes_beats_any_with_holes():
    from camplan.core.solver.restarts import RestartBest

    def best(f, holes):
        return RestartBest(f, np.zeros(2), None, holes)

    assert better_than(False, 50.0, best(10.0, True))
    assert not better_than(True, 10.0, best(50.0, False))
    assert better_than(True, 10.0, best(50.0, True))
    assert better_than(False, 1.0, None)


def test_a_distribution_with_zeros_cannot_buy_holes():
    """The hole penalty is weighted by the required area, never by P_R: on this one-team
    distribution (zeros where the other team stood) the solve still sees the playing
    area, and its penalised objective is E''' alone only because no hole is left."""
    sc = Scenario.from_preset(
        "ssl-div-a", grid_step=200, camera_height=6000, distribution=_one_team(200)
    )
    r = optimize(sc, 4, seed=0, restarts=6, optics=[Optic(lens_by_name(F6))] * 4)
    rep = view_report(sc, r.cameras, r.optics)
    assert len(rep.holes) == 0 and rep.share == 1.0
    assert r.objective == pytest.approx(r.value, rel=1e-12)
    assert len(r.restart_holes) == 6


@pytest.mark.slow
def test_coverage_is_not_traded_for_risk_with_aiming():
    """Two f6 cameras turned by the solver on a 150 mm raster meet the coverage requirement."""
    sc = Scenario.from_preset("ssl-div-a", grid_step=150, camera_height=6000)
    r = optimize(sc, 2, seed=0, restarts=8, optics=[Optic(lens_by_name(F6))] * 2,
                 pose=PoseOptions())  # fmt: skip
    rep = view_report(sc, r.cameras, r.optics)
    assert len(rep.holes) == 0
    assert r.objective == pytest.approx(rep.objective, rel=1e-9)
    assert r.polish.after <= r.polish.before


def test_hole_regions_say_where_the_holes_are():
    """Connected patches of holes, largest first, each named by where it lies."""
    from camplan.core.vision.views import hole_regions

    sc = Scenario.from_preset("ssl-div-a", grid_step=100)
    x, y = sc.raster.x, sc.raster.y
    hl, hw = sc.field.length / 2, sc.field.width / 2
    X, Y = np.meshgrid(x, y, indexing="ij")
    inside = (np.abs(X) <= hl) & (np.abs(Y) <= hw)
    mouth = inside & (X >= hl - 300) & (np.abs(Y) <= 1200)  # the +x goal mouth and beside it
    corner = inside & (X <= -hl + 400) & (Y <= -hw + 300)  # the (-x, -y) corner
    middle = (np.abs(X - 1000) <= 100) & (np.abs(Y - 500) <= 100)  # a patch mid-field
    strip = inside & (Y >= hw - 100) & (np.abs(X) <= 4000)  # along the +y touch line
    regions = hole_regions(sc, mouth | corner | middle | strip, int(inside.sum()))
    assert [r.points for r in regions] == sorted((r.points for r in regions), reverse=True)
    by_place = {r.place: r for r in regions}
    assert set(by_place) == {
        "the +x goal mouth",
        "the (-x, -y) corner",
        "inside the field around (1000, 500) mm",
        "along the +y touch line",
    }, set(by_place)
    m = by_place["the +x goal mouth"]
    assert m.goal_mouth and m.points == int(mouth.sum())
    assert m.extent == (hl - 300, hl, -1200, 1200)
    assert m.share == pytest.approx(mouth.sum() / inside.sum())
    assert not by_place["the (-x, -y) corner"].goal_mouth
    assert "x 5700..6000, y -1200..1200 mm" in m.words()
    # a whole goal line unseen, goal mouth included, is said so
    line = inside & (X >= hl - 200)
    (r,) = hole_regions(sc, line, int(inside.sum()))
    assert r.place == "the +x goal mouth, the whole +x goal line" and r.goal_mouth
    # a strip over the halfway line, touch line to touch line (before: "at the +y touch
    # line"), and one across the field elsewhere
    halfway = inside & (X >= -250) & (X <= 300)
    (r,) = hole_regions(sc, halfway, int(inside.sum()))
    assert r.place == "along the halfway line, from touch line to touch line"
    assert r.words().endswith("(546 points, x -200..300, y -4500..4500 mm)")
    across = inside & (np.abs(X - 3000) <= 200)
    (r,) = hole_regions(sc, across, int(inside.sum()))
    assert r.place == "across the field, from touch line to touch line"
    # the outline of the field (before: "all round the field"), and most of it
    ring = inside & ((np.abs(X) >= hl - 200) | (np.abs(Y) >= hw - 200))
    (r,) = hole_regions(sc, ring, int(inside.sum()))
    assert r.place == "round the edge of the field, along all four of its lines, both goal mouths"
    most = inside & ~((np.abs(X) <= 2000) & (np.abs(Y) <= 1500))
    (r,) = hole_regions(sc, most, int(inside.sum()))
    assert r.place == "most of the field, both goal mouths"


def test_the_required_area_is_a_plan_setting(tmp_path):
    """coverage.area: the playing area (default), the whole raster area or a rectangle;
    kept by the plan file, given on the command line, refused by name when malformed."""
    from camplan.core import usecases
    from camplan.core.errors import FileFormatError, ParameterError
    from camplan.core.io.layout import Layout
    from camplan.core.plan import Plan
    from camplan.core.vision.views import area_rect, coverage_area
    from tests.test_cli import run

    sc = Scenario.from_preset("ssl-div-a", grid_step=200, camera_height=6000)
    assert coverage_area("playing") is None and coverage_area("raster") == "raster"
    assert area_rect(sc, None) == sc.field.playing_area
    assert area_rect(sc, "raster") == (sc.raster.xmin, sc.raster.xmax, sc.raster.ymin,
                                       sc.raster.ymax)  # fmt: skip
    for bad in ("middle", (1, 2, 3), (5, 1, 0, 1), (0, 1, 0, float("nan"))):
        with pytest.raises(ParameterError, match="coverage.area"):
            coverage_area(bad)
    cams = np.array([[-3000.0, 0.0, 6000.0], [3000.0, 0.0, 6000.0]])
    plan = Plan(sc, cams, optics=[Optic(lens_by_name(F6))] * 2)
    play = Layout.of(plan).report
    whole = Layout.of(plan.replace(coverage_area="raster")).report
    box = Layout.of(plan.replace(coverage_area=(-2000.0, 2000.0, -1000.0, 1000.0))).report
    assert whole.required.sum() == sc.raster.nx * sc.raster.ny > play.required.sum()
    assert len(whole.holes) > len(play.holes) > 0 and whole.share < play.share
    assert box.met and box.share == 1.0 and len(box.holes) == 0
    # the file keeps it
    lay = Layout.of(plan.replace(coverage_area=(-2000.0, 2000.0, -1000.0, 1000.0)))
    lay.save(tmp_path / "p.json")
    doc = json.loads((tmp_path / "p.json").read_text())
    assert doc["coverage"]["area"] == [-2000.0, 2000.0, -1000.0, 1000.0]
    assert doc["coverage"]["met"] is True
    assert Layout.load(tmp_path / "p.json").plan.coverage_area == (-2000.0, 2000.0, -1000.0,
                                                                    1000.0)  # fmt: skip
    doc["coverage"]["area"] = "everywhere"
    (tmp_path / "bad.json").write_text(json.dumps(doc))
    with pytest.raises(FileFormatError, match="coverage.area"):
        Layout.load(tmp_path / "bad.json")
    # the solver is given it: with the margins required, it must see them too
    solved = usecases.solve(plan.replace(coverage_area="raster"), 4, restarts=4)
    assert solved.layout.report.area == "raster"
    assert solved.result.coverage["share"] == pytest.approx(solved.layout.report.share)
    # the command line
    code, out, err = run("optimize", "--preset", "ssl-div-a", "--grid-step", "200",
                         "--cameras", "2", "--height", "6000", "--camera", F6,
                         "--coverage-area", "raster", "--restarts", "2", "--quiet",
                         "--out", str(tmp_path / "r.json"))  # fmt: skip
    assert code == 3  # written, and not met
    doc = json.loads((tmp_path / "r.json").read_text())
    assert doc["coverage"]["area"] == "raster" and doc["coverage"]["met"] is False
    assert "of the whole raster area (the playing area and its margins)" in out
    code, _, err = run("optimize", "--preset", "ssl-div-a", "--cameras", "2",
                       "--coverage-area", "1,2,3", "--quiet")  # fmt: skip
    assert code == 2 and "--coverage-area" in err
    for bad in ("foo", "3000,-3000,1,2", "-30000,30000,-2000,2000"):
        code, _, err = run("optimize", "--preset", "ssl-div-a", "--cameras", "2",
                           f"--coverage-area={bad}", "--quiet")  # fmt: skip
        assert code == 2 and "coverage" in err and "Traceback" not in err, err
    # the margin inside the views, from the command line to the file
    code, out, err = run("optimize", "--preset", "ssl-div-a", "--grid-step", "200",
                         "--cameras", "4", "--height", "6000", "--camera", F6,
                         "--coverage-margin", "150", "--restarts", "2", "--quiet",
                         "--out", str(tmp_path / "m.json"))  # fmt: skip
    assert code == 0, err
    doc = json.loads((tmp_path / "m.json").read_text())
    assert doc["coverage"]["margin_mm"] == 150.0
    assert "150 mm inside its view" in out
    code, _, err = run("optimize", "--preset", "ssl-div-a", "--cameras", "2",
                       "--coverage-margin", "-5", "--quiet")  # fmt: skip
    assert code == 2 and "--coverage-margin" in err


def test_the_json_and_the_summary_say_what_was_minimised_and_whether_coverage_is_met(
    tmp_path,
):
    from tests.test_cli import run

    code, out, err = run("optimize", "--preset", "ssl-div-b", "--cameras", "1", "--height",
                         "6000", "--grid-step", "200", "--camera", F6, "--restarts", "2",
                         "--json")  # fmt: skip
    assert code == 3  # written, and not met
    doc = json.loads(out)
    cov, obj = doc["coverage"], doc["objective"]
    assert cov["met"] is False and cov["hole_count"] > 0
    assert sum(r["points"] for r in cov["regions"]) == cov["hole_count"]
    assert cov["region_count"] == len(cov["regions"])
    assert obj["minimised"]["value"] == obj["with_hole_penalty"] > obj["value"]
    assert "price of the coverage holes" in obj["minimised"]["name"]
    assert "COVERAGE NOT MET" in err
    # one that meets it: the objective minimised is E''' itself
    code, out, _ = run("optimize", "--preset", "ssl-div-b", "--cameras", "4", "--height",
                       "6000", "--grid-step", "200", "--camera", F6, "--restarts", "2",
                       "--json")  # fmt: skip
    doc = json.loads(out)
    assert doc["coverage"]["met"] is True and doc["coverage"]["regions"] == []
    assert doc["objective"]["minimised"]["value"] == doc["objective"]["value"]


def test_the_hole_labelling_kernel_against_a_plain_search():
    from camplan.core.kernels import labels as label_kernels
    from camplan.core.vision.views import _components
    from tests.reference import components_reference

    rng = np.random.default_rng(25)
    for density in (0.1, 0.4, 0.6, 0.9):
        mask = rng.random((37, 23)) < density
        want = components_reference(mask)
        labels, count = label_kernels.label_components(mask)
        assert count == len(want)
        got = [set(map(tuple, c)) for c in _components(mask)]
        assert got == want  # the same patches, in the order of their first point
        assert ((labels >= 0) == mask).all()
    labels, count = label_kernels.label_components(np.zeros((4, 5), bool))
    assert count == 0 and (labels == -1).all()


def test_a_layout_meets_its_coverage_once_written_and_read_back(tmp_path):
    """The solver keeps SOLVER_SLACK_MM inside the views: its optimum no longer sits on a
    view's edge, so rounding the positions to the file's 0.001 mm keeps the coverage
    (before: 12 raster points unseen once this layout was read back)."""
    from camplan.core.io.layout import Layout
    from camplan.core.plan import Plan

    sc = Scenario.from_preset(
        "ssl-div-a", grid_step=200, camera_height=6000, distribution=_one_team(200)
    )
    from camplan.core import usecases

    plan = Plan(sc, [[0.0, 0.0, 6000.0]], optics=[Optic(lens_by_name(F6))])
    solved = usecases.solve(plan, 4, restarts=6)
    assert solved.layout.report.met
    solved.layout.save(tmp_path / "p.json")
    back = Layout.load(tmp_path / "p.json", distribution=sc.distribution)
    assert back.report.met and back.report.share == 1.0
    assert back.value == pytest.approx(solved.layout.value, rel=1e-6)


def test_a_margin_inside_the_views():
    """coverage.margin_mm: a camera counts only that far inside its view; straight down,
    the footprint's shorter half-width loses exactly the margin."""
    import math

    from camplan.core.model.camera import Lens
    from camplan.core.plan import Plan
    from camplan.core.vision.views import margin_tangents

    TU, TV = np.array([math.tan(math.radians(30))]), np.array([math.tan(math.radians(20))])
    tu, tv = margin_tangents(TU, TV, np.array([True]), np.array([4021.5]), 21.5, 100.0)
    assert 4000 * tv[0] == pytest.approx(4000 * TV[0] - 100.0)  # the shorter side: 100 mm
    assert tu[0] / tv[0] == pytest.approx(TU[0] / TV[0])
    same = margin_tangents(TU, TV, np.array([False]), np.array([4021.5]), 21.5, 100.0)
    assert same[0][0] == TU[0]  # no lens: it sees everything
    sc = Scenario.from_preset("f180-2006", grid_step=50)
    # one camera whose view just covers the playing area's width
    half = sc.field.width / 2 + 1.0
    tv_deg = math.degrees(math.atan(half / (4000 - sc.model.r_B)))
    wide = Lens(89.0, 2 * tv_deg, (1280, 1024))
    plan = Plan(sc, [[0.0, 0.0, 4000.0]], optics=[Optic(wide)])
    assert Layout_of(plan).report.met
    with_margin = Layout_of(plan.replace(coverage_margin=50.0)).report
    assert not with_margin.met and with_margin.margin == 50.0
    ys = np.unique(with_margin.holes[:, 1])
    assert set(np.abs(ys)) <= {1700.0, 1650.0}  # the rows along the touch lines
    # the file keeps it; a bad one is named
    from camplan.core.errors import ParameterError

    assert Plan.from_dict(plan.replace(coverage_margin=50.0).to_dict()).coverage_margin == 50.0
    with pytest.raises(ParameterError, match="coverage.margin_mm"):
        plan.replace(coverage_margin=-1.0)
    with pytest.raises(ParameterError, match="coverage.margin_mm"):
        plan.replace(coverage_margin=float("inf"))


def Layout_of(plan):
    from camplan.core.io.layout import Layout

    return Layout.of(plan)


def _saved(tmp_path, name, preset, step=100.0, p=None):
    sc = Scenario.from_preset(preset, grid_step=step)
    grid = np.ones(sc.raster.shape) if p is None else p
    path = tmp_path / name
    Distribution(sc.raster.x, sc.raster.y, grid, source=name).save(path)
    return path


def test_a_distribution_of_another_field_is_refused_where_a_plan_is_made(tmp_path):
    """A distribution on another raster is resampled onto the field's, said, and coverage
    is checked on the field's own raster: a 9 x 6 m field's grid on Division A does not
    hide the hole in the (+x, -y) corner behind a 100 % "met"."""
    from camplan.core import usecases
    from camplan.core.errors import ParameterError
    from camplan.core.plan import Plan
    from tests.test_cli import run

    div_b = _saved(tmp_path, "b.npz", "ssl-div-b")
    div_a_200 = _saved(tmp_path, "a200.npz", "ssl-div-a", step=200.0)
    code, _, err = run("optimize", "--preset", "ssl-div-a", "--cameras", "2", "--camera", F6,
                       "--distribution", str(div_b), "--quiet")  # fmt: skip
    assert code == 2 and err.count("\n") == 1, err
    assert "lies on a raster over x -4800..4800, y -3300..3300 mm" in err
    assert "field 'ssl-div-a' needs x -6600..6600, y -4800..4800 mm" in err
    # no --preset: the default field, which it does not fit either (said, not solved)
    code, _, err = run("optimize", "--cameras", "2", "--distribution", str(div_b), "--quiet")
    assert code == 2 and "field 'ssl-div-a' needs" in err
    # the same field at another step is the distribution's to give
    code, out, err = run("optimize", "--preset", "ssl-div-a", "--cameras", "2", "--restarts",
                         "1", "--distribution", str(div_a_200), "--json", "--quiet")  # fmt: skip
    assert code == 0, err
    assert json.loads(out)["model"]["grid_step"] == 200.0
    # a plan of Division A scored on another field's grid: refused too
    plan = tmp_path / "a.json"
    code, _, err = run("optimize", "--preset", "ssl-div-a", "--cameras", "2", "--restarts",
                       "1", "--uniform", "--out", str(plan), "--quiet")  # fmt: skip
    assert code == 0, err
    for argv in (["evaluate", str(plan), "--distribution", str(div_b)],
                 ["optimize", "--plan", str(plan), "--distribution", str(div_b)]):  # fmt: skip
        code, _, err = run(*argv)
        assert code == 2 and "lies on a raster over x -4800..4800" in err, (argv, err)
    # the core: the one place a plan gets a distribution
    base = Plan(Scenario.from_preset("ssl-div-a", grid_step=100))
    with pytest.raises(ParameterError, match="field 'ssl-div-a' needs"):
        usecases.with_distribution(base, Distribution.load(div_b))
    with pytest.raises(ParameterError, match="field 'ssl-div-a' needs"):
        usecases.revise(base, distribution=Distribution.load(div_b))
    ok = usecases.with_distribution(base, Distribution.load(div_a_200))
    assert ok.scenario.raster.step == 200.0


def test_coverage_outside_the_raster_is_not_met(tmp_path):
    """A plan whose raster leaves part of the playing area out (made before camplan
    refused another field's distribution): coverage there is unknown, so it is NOT MET,
    with the share left out, however well the raster's own points are seen."""
    from tests.test_cli import run

    plan = tmp_path / "p.json"
    code, _, err = run("optimize", "--preset", "f180-2006", "--cameras", "4", "--height", "6000",
                       "--camera", F6, "--uniform", "--restarts", "2", "--out", str(plan),
                       "--quiet")  # fmt: skip
    assert code == 0, err
    doc = json.loads(plan.read_text())
    assert doc["coverage"]["met"] is True  # f180-2006 from 6 m: four f6 cameras cover it
    doc["model"]["area"] = {"xmin": -1000.0, "xmax": 1000.0, "ymin": -2000.0, "ymax": 2000.0}
    doc["model"]["search_range"] = {"xmin": -2750.0, "xmax": 2750.0,
                                    "ymin": -2000.0, "ymax": 2000.0}  # fmt: skip
    small = tmp_path / "small.json"
    small.write_text(json.dumps(doc))
    code, out, err = run("evaluate", str(small), "--json")
    assert code == 3, err  # not met: the raster leaves part of the field out
    cov = json.loads(out)["coverage"]
    # the playing area is 4900 x 3400 mm; the raster's cells reach x -1025..1025
    assert cov["unchecked_share"] == pytest.approx(1 - 2050 / 4900, abs=1e-6)
    assert cov["met"] is False and cov["hole_count"] == 0 and cov["share"] == 1.0
    code, out, err = run("evaluate", str(small))
    assert "COVERAGE NOT MET: 100.0 % of the raster points in the playing area" in out
    assert "58.2 % of the playing area lies outside the raster" in out
    # where it was checked: at the raster's points (a gap narrower than the step between
    # them is not seen; the line says how far apart they are)
    assert "seen by at least 1 camera (checked at raster points 50 mm apart)" in out
    assert "coverage met" not in out and "no hole on the raster" in out
    # the crew sheet's summary says the same
    from camplan.core.io.crew import summary_lines
    from camplan.core.io.layout import Layout

    said = summary_lines(Layout.load(small))
    assert any(line.startswith("COVERAGE NOT MET") and "58.2 % of the playing area lies "
               "outside the raster" in line for line in said), said  # fmt: skip
    # the core's report, and the share by hand on a raster that covers all but a strip
    sc = Scenario.from_preset("f180-2006", grid_step=50, area=(-2750, 2000, -2000, 2000))
    from camplan.core.vision.views import unchecked_share

    assert unchecked_share(sc) == pytest.approx((2450 - 2025) / 4900, abs=1e-9)
    assert unchecked_share(Scenario.from_preset("f180-2006", grid_step=50)) == 0.0
    rep = view_report(sc, [[-1225, 0, 6000], [1225, 0, 6000]], Optic(lens_by_name(F6)))
    assert not rep.met and rep.unchecked == unchecked_share(sc)
