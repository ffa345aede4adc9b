"""Aiming the cameras, single failures, mounting tolerances."""

import io
import json

import numpy as np
import pytest

from camplan.core import usecases
from camplan.core.app.failures import _keeps_angle, _keeps_position, failures, tolerance, without
from camplan.core.cli import main
from camplan.core.io.layout import Layout
from camplan.core.vision.views import FAILURE_WEIGHT
from tests.simgame import SimGame

AIM = ["--preset", "ssl-div-a", "--cameras", "2", "--height", "6000",
       "--camera", "2/3in-2448x2048-f6", "--orientation", "0,90,0"]  # fmt: skip


def run(*argv):
    out, err = io.StringIO(), io.StringIO()
    code = main(list(argv), stdout=out, stderr=err)
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def aimed(tmp_path_factory):
    path = tmp_path_factory.mktemp("aim") / "aimed.json"
    code, out, err = run("optimize", *AIM, "--optimize-orientation", "--quiet", "--out", str(path))
    assert code == 0, err
    return path


@pytest.mark.slow
def test_optimize_orientation_reaches_the_aimed_basin(aimed):
    """Done when: at most the 54.0 mm of the best shared orientation, at 99.9 % coverage
    or better (straight down the same case ends at 94.9 mm and 94.3 %)."""
    doc = json.loads(aimed.read_text())
    assert doc["objective"]["with_hole_penalty"] <= 54.0
    assert doc["coverage"]["share"] >= 0.999
    assert doc["options"]["optimize_orientation"] == {
        "roll": False,
        "pitch_range": [-35.0, 35.0],
        "yaw_range": None,
    }
    lay = Layout.load(aimed)
    pitches = [o.orientation.pitch for o in lay.optics]
    assert all(-35.0 <= p <= 35.0 for p in pitches) and max(abs(p) for p in pitches) > 5.0
    assert all(o.orientation.roll == 0.0 for o in lay.optics)
    # the file's figures are the plan's own score (positions are written to 0.001 mm)
    assert usecases.score(lay.plan).report.objective == pytest.approx(
        doc["objective"]["with_hole_penalty"], rel=1e-6
    )
    # straight down, the same solver: holes
    code, out, err = run("optimize", *AIM, "--quiet", "--json", "--allow-violations")
    down = json.loads(out)
    assert down["objective"]["with_hole_penalty"] > 80.0 and down["coverage"]["share"] < 0.99


def test_pose_options_are_checked_and_kept(tmp_path):
    code, _, err = run("optimize", "--preset", "f180-2006", "--cameras", "2",
                       "--optimize-orientation", "--grid-step", "200")  # fmt: skip
    assert code == 2 and "lens" in err
    code, _, err = run("optimize", *AIM, "--pitch-range", "-5,5", "--grid-step", "200")
    assert code == 2 and "--optimize-orientation" in err
    code, _, err = run("optimize", *AIM, "--optimize-orientation", "--pitch-range", "9,-9")
    assert code == 2 and "pitch-range" in err
    out = tmp_path / "p.json"
    code, _, err = run(
        "optimize", *AIM, "--optimize-orientation", "--optimize-roll", "--pitch-range", "-5,5",
        "--yaw-range", "80,100", "--grid-step", "200", "--restarts", "3", "--quiet",
        "--out", str(out), "--allow-violations",
    )  # fmt: skip
    assert code == 3 and "COVERAGE NOT MET" in err, err  # written; two cameras miss a strip
    lay = Layout.load(out)
    for o in lay.optics:
        r = o.orientation
        assert -5.0 <= r.pitch <= 5.0 and -5.0 <= r.roll <= 5.0 and 80.0 <= r.yaw <= 100.0
    assert lay.plan.options.pose.roll and lay.plan.options.pose.yaw_range == (80.0, 100.0)


def _failures_with_log(tmp_path):
    """The Division A template saved, a simulated game, and `evaluate --failures 1 --log`
    of them as JSON: (plan, its file, the log, the output)."""
    plan = usecases.from_template("ssl-div-a").plan
    path = tmp_path / "plan.json"
    usecases.score(plan).save(path)
    log = SimGame(duration_s=20.0).write(tmp_path / "game.log")
    code, out, err = run("evaluate", str(path), "--failures", "1", "--log", str(log), "--json",
                         "--quiet")  # fmt: skip
    assert code == 0, err
    return plan, path, log, out


def test_every_failure_row_equals_scoring_without_that_camera(tmp_path):
    plan, path, log, out = _failures_with_log(tmp_path)
    rows = json.loads(out)["failures"]
    assert [r["camera"] for r in rows] == list(plan.ids)
    data = usecases.run(usecases.failures_steps(plan, [log]))[1]
    for i, row in enumerate(rows):
        rest = without(plan, i)
        want = Layout.of(rest)
        assert row["value"] == pytest.approx(want.value, rel=1e-12)
        # one name, one price: the objective evaluate gives the layout without the camera
        assert row["with_hole_penalty"] == pytest.approx(want.report.objective, rel=1e-12)
        assert row["robust_part"] == pytest.approx(
            want.report.objective_at(FAILURE_WEIGHT), rel=1e-12
        )
        assert row["coverage_share"] == want.report.share
        assert row["hole_count"] == len(want.report.holes)
        lost = usecases.replay(rest, data).lost_share
        assert row["lost_share"] == pytest.approx(lost, abs=0)
        # the camera removed is the row's own (the expectation above is built the same way)
        np.testing.assert_array_equal(rest.cameras, np.delete(plan.cameras, i, 0))
        assert row["camera"] == plan.ids[i] and plan.ids[i] not in rest.ids
    # the template's two cameras are not symmetric (x -3350 and 3300): the rows differ
    assert rows[0]["value"] != rows[1]["value"]
    # one camera of two gone: a hole the size of half the field
    assert all(r["coverage_share"] < 0.7 for r in rows)
    code, out, _ = run("evaluate", str(path), "--failures", "1", "--quiet")
    assert "single camera failures" in out and "worst single failure" in out
    # every row on one price for holes, the intact one included: the required price, and
    # the robust part's beside it
    none = next(ln for ln in out.splitlines() if ln.split()[:1] == ["none"])
    rep = usecases.score(plan).report
    assert float(none.split()[2]) == pytest.approx(rep.objective, abs=1e-3)
    assert float(none.split()[3]) == pytest.approx(rep.objective_at(FAILURE_WEIGHT), abs=1e-3)
    # and a row's figure is what evaluate gives that layout, under the same name
    rest = tmp_path / "rest.json"
    usecases.score(without(plan, 0)).save(rest)
    code, got, _ = run("evaluate", str(rest), "--json", "--quiet")
    row = rows[0]
    assert row["with_hole_penalty"] == pytest.approx(
        json.loads(got)["objective"]["with_hole_penalty"], rel=1e-9
    )
    code, _, err = run("evaluate", str(path), "--failures", "2")
    assert code == 2 and "only 1" in err
    code, _, err = run("evaluate", str(path), "--log", str(log))
    assert code == 2 and "--failures" in err


def test_a_failures_lost_share_is_what_replay_gives_that_layout(tmp_path, monkeypatch):
    """evaluate --failures --log samples the log as replay does, so each row's lost share
    is replay's for that layout; the intact row has its figure; where no sample counted
    the rows say so rather than 0.00 %."""
    from camplan.core.app import failures as failures_module

    plan, path, log, out = _failures_with_log(tmp_path)
    doc = json.loads(out)
    assert doc["failures_replay"]["rate_hz"] == 60.0
    for i, row in enumerate(doc["failures"]):
        rest = tmp_path / f"rest{i}.json"
        usecases.score(without(plan, i)).save(rest)
        code, got, err = run("replay", str(rest), "--log", str(log), "--json", "--quiet")
        # one camera of two left: half the field unseen, said, and the status says it
        assert code == 3 and "COVERAGE NOT MET" in err, err
        assert row["lost_share"] == json.loads(got)["layouts"][0]["lost_share"]
    code, got, err = run("replay", str(path), "--log", str(log), "--json", "--quiet")
    assert doc["failures_replay"]["lost_share"] == json.loads(got)["layouts"][0]["lost_share"]
    code, text, _ = run("evaluate", str(path), "--failures", "1", "--log", str(log), "--quiet")
    none = next(ln for ln in text.splitlines() if ln.split()[:1] == ["none"])
    assert none.split()[-1] == f"{100 * doc['failures_replay']['lost_share']:.2f}%"

    # no sample counted: no figure, and why (never a 0 % that is none)
    class Uncounted:
        counted_samples = 0
        lost_share = 0.0
        uncounted = "the game never ran"

    monkeypatch.setattr(failures_module, "replay", lambda *a, **k: Uncounted())
    code, out, err = run("evaluate", str(path), "--failures", "1", "--log", str(log), "--json",
                         "--quiet")  # fmt: skip
    doc = json.loads(out)
    assert all(r["lost_share"] is None for r in doc["failures"])
    assert doc["failures_replay"] == {"rate_hz": 60.0, "lost_share": None,
                                      "not_counted_because": "the game never ran"}  # fmt: skip
    code, text, _ = run("evaluate", str(path), "--failures", "1", "--log", str(log), "--quiet")
    assert "0.00%" not in text and "n/a" in text
    assert "lost: no figure, no sample of the logs counted (the game never ran)" in text


@pytest.mark.slow
def test_robust_optimisation_minimises_the_mean_or_the_worst():
    from camplan.core.cli.args import plan_from_args
    from camplan.core.cli.parser import build_parser

    base = ["optimize", "--preset", "ssl-div-b", "--cameras", "3", "--height", "4000",
            "--camera", "BFS-U3-51S5C-C-f4.5", "--grid-step", "200", "--restarts", "4"]  # fmt: skip
    got = {}
    for mode in (None, "n-1", "worst"):
        args = build_parser().parse_args(base + ([] if mode is None else ["--robust", mode]))
        plan, new_optic = plan_from_args(args, None)
        solved = usecases.solve(plan, 3, new_optic=new_optic)
        lay = solved.layout
        rows = failures(lay.plan)
        objs = [lay.report.objective] + [r["robust_part"] for r in rows]
        got[mode] = objs
        if mode is not None:
            rb = lay.solver["robust"]
            assert rb["mode"] == mode
            assert rb["intact"] == pytest.approx(objs[0], rel=1e-9)
            assert rb["failures"] == pytest.approx(objs[1:], rel=1e-9)
            want = np.mean(objs) if mode == "n-1" else max(objs)
            assert rb["value"] == pytest.approx(want, rel=1e-9)
    # each mode is best at what it minimises
    assert np.mean(got["n-1"]) <= np.mean(got[None]) * 1.0001
    assert max(got["worst"]) <= max(got[None]) * 1.0001
    assert got[None][0] <= got["n-1"][0] * 1.0001  # the intact layout pays for it


def test_robust_output_reports_the_failures():
    argv = ["optimize", "--preset", "ssl-div-b", "--cameras", "2", "--height", "4000",
            "--grid-step", "200", "--restarts", "2", "--robust", "worst", "--quiet"]  # fmt: skip
    code, out, err = run(*argv)
    assert code == 0, err
    assert "single camera failures" in out and "robust (worst)" in out
    code, _, err = run("optimize", "--cameras", "1", "--robust", "n-1", "--grid-step", "200")
    assert code == 2 and "2 cameras" in err


def test_tolerances_are_found_by_bisection_and_reproducible(tmp_path):
    plan = usecases.from_template("ssl-div-a").plan
    tol = tolerance(plan, 100.0, 1.0, draws=40, seed=3)
    again = tolerance(plan, 100.0, 1.0, draws=40, seed=3)
    assert tol.to_dict() == again.to_dict()
    share0 = usecases.score(plan).report.share
    assert tol.coverage["intact"] == share0 == tol.coverage["kept"]
    assert tol.coverage["met"] and 0.0 <= tol.coverage["draws_met"] <= 1.0
    assert tol.objective["intact"] == pytest.approx(usecases.score(plan).report.objective)
    assert tol.value["intact"] == pytest.approx(usecases.score(plan).value)
    assert tol.coverage["p05"] <= tol.coverage["median"] <= 1.0
    for i, row in enumerate(tol.cameras):
        r, a = row["position_mm"], row["angle_deg"]
        assert r is not None and a is not None and r > 0 and a > 0
        assert _keeps_position(plan, i, r)  # the limit holds...
        assert not _keeps_position(plan, i, r + 10.0)  # ...and a little more breaks it
        assert _keeps_angle(plan, i, a)
        assert not _keeps_angle(plan, i, a + 0.2)
        assert row["position_by"]["by"] in ("coverage", "objective", "height")
        assert r < row["position_by"]["at"] <= r + 5.0 and not row["position_by"]["at_limit"]
    path = tmp_path / "plan.json"
    usecases.score(plan).save(path)
    code, out, err = run("evaluate", str(path), "--tolerance", "100,1", "--draws", "40",
                         "--seed", "3", "--json")  # fmt: skip
    assert code == 0, err
    assert json.loads(out)["tolerance"] == json.loads(json.dumps(tol.to_dict()))
    code, out, _ = run("evaluate", str(path), "--tolerance", "100,1", "--draws", "40")
    assert "hang within ±" in out and "aim within ±" in out and "+-" not in out
    code, _, err = run("evaluate", str(path), "--tolerance", "100")
    assert code == 2 and "--tolerance" in err
    # --keep-coverage 0: the intact figure is the plan's own coverage, not the share asked
    # to be kept; the kept one is asked
    code, out, err = run("evaluate", str(path), "--tolerance", "100,1", "--draws", "20",
                         "--keep-coverage", "0", "--json")  # fmt: skip
    assert code == 0, err
    cov = json.loads(out)["tolerance"]["coverage"]
    assert cov["intact"] == usecases.score(plan).report.share and cov["kept"] == 0.0
    # the study's options without it are refused, as --tolerance-loss was (before: ignored)
    for flag in (["--draws", "5"], ["--seed", "2"], ["--keep-coverage", "0.9"]):
        code, _, err = run("evaluate", str(path), *flag)
        assert code == 2 and f"{flag[0]} needs --tolerance POS_MM,ANGLE_DEG" in err, err
    # errors beyond 2 m would sink drawn cameras below the robots: refused
    code, _, err = run("evaluate", str(path), "--tolerance", "7000,0")
    assert code == 2 and "tolerance position" in err and "2000" in err, err


def test_a_camera_without_slack_is_at_its_limit_and_says_why():
    """Four cameras whose views just tile the playing area: any move
    opens a hole, so every camera is "at its limit" with where, never "±0 mm"."""
    from camplan.core import Scenario
    from camplan.core.app.failures import camera_limits
    from camplan.core.io.crew import tolerance_words
    from camplan.core.model.camera import Lens
    from camplan.core.plan import Plan
    from camplan.core.vision.views import Optic, min_fov_tiling

    sc = Scenario.from_preset("ssl-div-b", grid_step=100)
    f = sc.field
    t = min_fov_tiling(f.length, f.width, 4, 6000.0, sc.model.r_B)[0]
    lens = Lens(t["hfov_deg"], t["vfov_deg"], (1920, 1200))
    cams = [[x, y, 6000.0] for x, y in t["cameras"]]
    plan = Plan(sc, cams, optics=[Optic(lens)] * 4)
    assert usecases.score(plan).report.met
    for row in camera_limits(plan):
        words = tolerance_words(row)
        assert row["position_by"]["at_limit"] and row["position_by"]["by"] == "coverage"
        assert words.startswith("position at its limit: a ")
        assert "opens coverage holes " in words and "±0 " not in words
        assert " at along " not in words and " at at " not in words


def test_the_objective_bounds_a_tolerance_and_the_loss_is_a_setting():
    """Without lenses every camera sees everything: the objective alone bounds where a
    camera may hang, and a larger --tolerance-loss allows more."""
    from camplan.core import Scenario, evaluate
    from camplan.core.app.failures import camera_limits
    from camplan.core.plan import Plan

    sc = Scenario.from_preset("f180-2006", grid_step=100)
    plan = usecases.solve(Plan(sc), 3, restarts=2).layout.plan
    base = evaluate(sc, plan.cameras)
    tight = camera_limits(plan, loss=0.01)
    loose = camera_limits(plan, loss=0.10)
    for t, lo in zip(tight, loose):
        assert t["position_by"]["by"] == "objective" and t["angle_deg"] is None
        assert 0 < t["position_mm"] <= lo["position_mm"]
        # the limit keeps the objective within 1 % in every direction it tries
        i = plan.ids.index(t["camera"])
        r = t["position_mm"]
        for k in range(8):
            cams = plan.cameras.copy()
            cams[i, 0] += r * np.cos(k * np.pi / 4)
            cams[i, 1] += r * np.sin(k * np.pi / 4)
            assert evaluate(sc, cams) <= base * 1.01 + 1e-9
    path_args = ["--tolerance", "50,1", "--draws", "5", "--tolerance-loss"]
    lay = usecases.score(plan)
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        p = f"{d}/p.json"
        lay.save(p)
        code, out, _ = run("evaluate", p, *path_args, "0.1", "--json")
        assert code == 0
        got = json.loads(out)["tolerance"]
        assert got["loss"] == 0.1
        assert [c["position_mm"] for c in got["cameras"]] == [c["position_mm"] for c in loose]
        code, _, err = run("evaluate", p, "--tolerance-loss", "0.1")
        assert code == 2 and "--tolerance" in err


def _broken_by_report(base, cams, optics):
    """What breaks, as the full :func:`view_report` of ``cams`` says (the reference for the
    tolerance's quicker look: coverage first, the plan's scoring made once)."""
    from camplan.core.app.failures import _shares
    from camplan.core.vision.views import view_report

    plan = base.plan
    rep = view_report(plan.scenario, cams, optics, plan.coverage_k, plan.coverage_area,
                      margin=plan.coverage_margin)  # fmt: skip
    if base.keep_share is not None:
        if rep.share < base.keep_share - 1e-12:
            now, kept = _shares(rep.share, base.keep_share)
            return ("coverage", f"coverage falls to {now} % (below the {kept} % kept)")
    elif base.met:
        if not rep.met:
            where = rep.regions()
            return ("coverage", "opens coverage holes" + (
                f" {where[0].at}" if where else ""))  # fmt: skip
    elif rep.share < base.share - 1e-12:
        now, was = _shares(rep.share, base.share)
        return ("coverage", f"coverage falls to {now} % (from {was} %)")
    if rep.objective > base.objective * (1.0 + base.loss) + 1e-9:
        return ("objective", f"raises the objective by more than {100 * base.loss:g} %")
    return None


@pytest.mark.parametrize("case", ["met", "short", "kept", "overlap 2, margin"])
def test_a_tolerance_probe_says_what_the_full_report_says(case):
    """Each move and turn the bisection tries is judged as the whole view report judges
    it, whichever part breaks first, after turns (new views) and back (the plan's)."""
    from camplan.core.app.failures import _Base, _turned

    plan = usecases.from_template("ssl-div-a").plan
    keep = None
    if case == "short":  # the cameras low down: coverage not met, its share kept
        low = plan.cameras.copy()
        low[:, 2] = 2500.0
        plan = plan.replace(cameras=low)
    elif case == "kept":
        keep = 0.98
    elif case.startswith("overlap"):
        plan = usecases.revise(plan, coverage=2, coverage_margin=150.0)
    base = _Base.of(plan, keep, 0.05)
    assert base.met == (case in ("met", "kept"))
    rng = np.random.default_rng(11)
    seen = set()
    for _ in range(60):
        cams, optics = plan.cameras.copy(), list(plan.optics)
        i = int(rng.integers(len(cams)))
        if rng.random() < 0.5:
            cams[i] += rng.normal(0.0, 600.0, 3) * [1, 1, 0.3]
        else:
            optics[i] = _turned(optics[i], *rng.normal(0.0, 8.0, 2))
        got = base.broken(cams, optics)
        assert got == _broken_by_report(base, cams, optics)
        seen.add(None if got is None else got[0])
    assert None in seen and "coverage" in seen  # both verdicts were met


def test_shares_that_round_alike_get_the_decimals_that_tell_them_apart():
    from camplan.core.app.failures import _shares

    assert _shares(0.2636, 0.2644) == ("26.36", "26.44")
    assert _shares(0.975, 0.5) == ("97.5", "50.0")
    assert _shares(0.97504, 0.97501) == ("97.504", "97.501")
    assert _shares(0.5, 0.5) == ("50.0000", "50.0000")  # equal: as many as it tries


def test_a_hole_across_the_field_is_not_named_after_one_goal_mouth():
    """A patch that reaches both goal mouths (a camera short of a whole field) is across
    the field, both mouths named; one reaching one mouth keeps its name."""
    from camplan.core import Scenario
    from camplan.core.vision.views import hole_regions

    sc = Scenario.from_preset("ssl-div-a", grid_step=100)
    x, y = sc.raster.x, sc.raster.y
    band = np.zeros(sc.raster.shape, bool)
    band[:, np.abs(y) <= 300] = True  # a strip along the x axis, from goal line to goal line
    (r,) = hole_regions(sc, band, band.size)
    assert r.place == "along the field, from goal to goal, both goal mouths" and r.goal_mouth
    assert r.at == "along the field, from goal to goal, both goal mouths"
    half = band & (x[:, None] > 2000)
    (r,) = hole_regions(sc, half, band.size)
    assert r.place.startswith("the +x goal mouth") and r.at.startswith("at the +x goal mouth")
    every = np.ones(sc.raster.shape, bool)
    (r,) = hole_regions(sc, every, every.size)
    assert r.place == "the whole field, both goal mouths"
    # a patch much wider than the mouth along the goal line is where it lies, reaching
    # into the mouth (before: a quarter of the field, x -6000..-2350, y 550..4500, was
    # "the -x goal mouth")
    quarter = (x[:, None] <= -2350) & (y[None, :] >= 550)
    (r,) = hole_regions(sc, quarter, band.size)
    assert r.place == "the (-x, +y) corner, reaching into the -x goal mouth" and r.goal_mouth


def test_a_robust_plan_moved_by_hand_says_its_objective_is_not_the_robust_one(tmp_path):
    """A robust plan's header names what it shows: the robust objective (the mean over
    failures) when the plan opens, and plain E''' under its own name after a drag, never
    the two under one name (which read as a threefold gain)."""
    from camplan.core import usecases
    from camplan.core.cli import main
    from camplan.core.io.layout import Layout

    path = tmp_path / "r.json"
    argv = ["optimize", "--preset", "ssl-div-a", "--cameras", "3", "--camera",
            "BFS-U3-51S5C-C-f6", "--height", "6000", "--orientation", "0,0,0", "--robust", "n-1",
            "--restarts", "1",
            "--grid-step", "200", "--quiet", "--out", str(path)]  # fmt: skip
    code = main(argv)
    solved = Layout.load(path)
    assert code == (0 if solved.headline.met else 3)
    head = solved.headline
    rb = solved.solver["robust"]
    assert head.objective == pytest.approx(rb["value"]) and head.robust_stale is None
    assert "Objective" in head.text() and "not recomputed" not in head.text()
    cams = solved.plan.cameras.copy()
    cams[0, 0] += 50.0
    moved = usecases.score(solved.plan.replace(cameras=cams))
    h = moved.headline
    assert h.robust_stale == "n-1" and h.objective == pytest.approx(moved.report.objective)
    assert "(without failures: the robust n-1 figure is not recomputed after an edit)" in (
        h.text())  # fmt: skip
    assert "not the objective this plan is solved for" in h.objective_name
