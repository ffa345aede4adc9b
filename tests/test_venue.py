"""One venue, one problem: the command line's presets are the window's templates; the
solver chooses which way each sensor lies; a result that misses a requirement says so on
stderr and in the exit status (3)."""

import io
import json

import numpy as np
import pytest

from camplan.core import Scenario, usecases
from camplan.core.cli import main
from camplan.core.cli.args import plan_from_args
from camplan.core.cli.parser import build_parser
from camplan.core.io.layout import Layout
from camplan.core.model.camera import Orientation, lens_by_name
from camplan.core.model.field import DEFAULT_PRESET, VENUES
from camplan.core.solver.general import _lies, _quarter_turned, _turnable
from camplan.core.vision.views import Optic

F5 = "BFS-U3-51S5C-C-f5"


def run(*argv, stderr=None):
    out, err = io.StringIO(), stderr if stderr is not None else io.StringIO()
    code = main(list(map(str, argv)), stdout=out, stderr=err)
    return code, out.getvalue(), err.getvalue()


class _Terminal(io.StringIO):
    """A stream that says it is a terminal."""

    def isatty(self):
        return True


# -- presets and templates -----------------------------------------------------------------------
@pytest.mark.parametrize("name", sorted(VENUES))
def test_every_preset_is_its_templates_plan(name):
    """The venue's height and raster are the template's, and the command line without a
    plan starts on the template's plan: field, model, raster, lenses and orientations,
    coverage and solver options."""
    v = VENUES[name]
    plan = usecases.venue_plan(name)
    sc = Scenario.of_venue(name)
    assert plan.scenario.field == sc.field
    assert plan.scenario.model == sc.model
    assert plan.scenario.raster == sc.raster
    assert plan.scenario.model.camera_height == v.camera_height
    assert plan.scenario.raster.step == v.grid_step
    args = build_parser().parse_args(["optimize", "--preset", name])
    cli_plan, new_optic = plan_from_args(args, io.StringIO())
    assert new_optic is None
    assert cli_plan.to_dict() == plan.to_dict()


def test_the_default_preset_is_the_windows_first_plan():
    from camplan.gui.files import DEFAULT_TEMPLATE

    assert VENUES[DEFAULT_PRESET].template == DEFAULT_TEMPLATE
    args = build_parser().parse_args(["optimize", "--cameras", "2"])
    plan, _ = plan_from_args(args, io.StringIO())
    assert plan.to_dict() == usecases.from_template(DEFAULT_TEMPLATE).plan.to_dict()
    assert plan.scenario.field.name == "ssl-div-a" and plan.scenario.raster.step == 100.0
    # and the distribution command lies on that venue's raster by default
    assert build_parser().parse_args(["distribution", "x.log", "--out", "d.npz"]).preset == (
        DEFAULT_PRESET
    )


def test_the_paper_and_no_lens_stay_a_flag_away():
    args = build_parser().parse_args(["optimize", "--preset", "ssl-div-a", "--camera", "none"])
    plan, optic = plan_from_args(args, io.StringIO())
    assert not plan.has_lenses and optic.lens is None
    plan, _ = plan_from_args(build_parser().parse_args(["optimize", "--preset", "f180-2006"]),
                             io.StringIO())  # fmt: skip
    assert plan.scenario.raster.step == 50.0 and plan.n_cameras == 9 and not plan.has_lenses


def test_the_summary_and_the_header_say_the_raster():
    lay = usecases.score(usecases.venue_plan("ssl-div-a"))
    assert lay.headline.text().endswith("   Raster 100 mm")
    from camplan.core.cli.reports import layout_text

    first = layout_text(lay).splitlines()[0]
    assert "(2 cameras, ssl-div-a, raster 100 mm, distribution uniform)" in first


# -- which way a sensor lies ---------------------------------------------------------------------
def test_a_quarter_turn_is_what_changes_the_view():
    lens = lens_by_name(F5)
    down = Optic(lens, Orientation(0.0, 0.0, 0.0))
    assert _turnable(down) and not _turnable(Optic(None))
    square = Optic(lens.__class__(70.0, 70.0, (1000, 1000)))
    assert not _turnable(square)
    assert _quarter_turned(down, None).orientation.yaw == 90.0
    # straight down a half turn sees the same: the yaw stays within (-90, 90]
    assert _quarter_turned(Optic(lens, Orientation(0.0, 90.0, 0.0)), None).orientation.yaw == 0
    # pitched, a half turn is another view
    tilted = _quarter_turned(Optic(lens, Orientation(10.0, 120.0, 0.0)), None)
    assert tilted.orientation.yaw == -150.0 and tilted.orientation.pitch == 10.0
    from camplan.core.solver import PoseOptions

    # a yaw range that holds neither quarter turn: not turned
    assert _quarter_turned(down, PoseOptions(yaw_range=(-10.0, 10.0))) is None
    assert _quarter_turned(down, PoseOptions(yaw_range=(-100.0, -80.0))).orientation.yaw == -90


def test_each_restart_lays_the_sensors_its_own_way():
    lens = lens_by_name(F5)  # 80.4 x 70.5 deg: the image's long side is its width
    optics = [Optic(lens)] * 3
    free = np.array([False, True, True])
    wide = (6600.0, 4800.0)  # tiles wider than tall: the long side along x (as given)
    yaws = {r: [o.orientation.yaw for o in _lies(optics, free, None, r, wide)] for r in range(16)}
    assert yaws[0] == yaws[4] == yaws[8] == yaws[12] == [0.0, 0.0, 0.0]  # as the plan has them
    assert yaws[6] == yaws[14] == [0.0, 90.0, 90.0]  # every free camera turned; fixed never
    assert all(yaws[r] == [0.0, 0.0, 0.0] for r in (1, 2, 3, 5, 7, 9, 10, 11, 13, 15))
    assert all(y[0] == 0.0 for y in yaws.values())
    # tiles taller than wide: the long side along y (a quarter turn)
    tall = _lies(optics, free, None, 1, (6600.0, 9600.0))
    assert [o.orientation.yaw for o in tall] == [0.0, 90.0, 90.0]
    # nothing to choose for square images or no lens: the very same objects
    plain = [Optic(None)] * 3
    assert all(a is b for a, b in zip(_lies(plain, free, None, 6, wide), plain))


@pytest.mark.slow
def test_the_leagues_setup_typed_in_meets_its_coverage(tmp_path):
    """Division A, two cameras at 6 m with the league's lens, typed in with every camera
    straight down and the image's width along x: the solver turns them (yaw 90) and
    sees the whole field; told to keep the orientation, it misses two corners, and says
    so with exit status 3."""
    out = tmp_path / "a.json"
    code, text, err = run("optimize", "--preset", "ssl-div-a", "--cameras", 2, "--height", 6000,
                          "--camera", F5, "--orientation", "0,0,0", "--out", out,
                          "--quiet")  # fmt: skip
    assert code == 0, err
    lay = Layout.load(out)
    assert lay.headline.met and [o.orientation.yaw for o in lay.optics] == [90.0, 90.0]
    assert lay.value == pytest.approx(38.3364, abs=1e-3)
    # the core, given the same plan, agrees to the last digit
    args = build_parser().parse_args(["optimize", "--preset", "ssl-div-a", "--camera", F5,
                                      "--orientation", "0,0,0"])  # fmt: skip
    plan, optic = plan_from_args(args, io.StringIO())
    solved = usecases.solve(plan, 2, new_optic=optic)
    assert solved.layout.value == pytest.approx(lay.value, rel=1e-9)
    kept = tmp_path / "k.json"
    code, text, err = run("optimize", "--preset", "ssl-div-a", "--cameras", 2, "--camera", F5,
                          "--orientation", "0,0,0", "--keep-orientation", "--out", kept,
                          "--quiet")  # fmt: skip
    assert code == 3 and "camplan: COVERAGE NOT MET" in err
    lay = Layout.load(kept)
    assert not lay.headline.met and [o.orientation.yaw for o in lay.optics] == [0.0, 0.0]
    assert json.loads(kept.read_text())["options"]["keep_orientation"] is True
    assert lay.plan.options.keep_orientation


# -- verdicts --------------------------------------------------------------------------------------
@pytest.fixture
def holes(tmp_path):
    """A saved plan of one Division A camera: most of the field unseen."""
    plan = usecases.venue_plan("ssl-div-a")
    plan = plan.replace(cameras=plan.cameras[:1], fixed=plan.fixed[:1], ids=plan.ids[:1],
                        optics=plan.optics[:1])  # fmt: skip
    path = tmp_path / "holes.json"
    usecases.score(plan).save(path)
    return path


def test_a_plan_with_holes_exits_3_and_says_so_even_quiet(holes, monkeypatch):
    monkeypatch.delenv("NO_COLOR", raising=False)
    for extra in ([], ["--quiet"], ["--json"], ["--quiet", "--json"]):
        code, out, err = run("evaluate", holes, *extra)
        assert code == 3, extra
        assert err.startswith("camplan: COVERAGE NOT MET: ") and err.count("\n") == 1, err
        assert "\033" not in err + out  # not a terminal: no colour
    code, out, _ = run("evaluate", holes)
    assert "COVERAGE NOT MET" in out  # the report says it too


def test_verdicts_are_red_on_a_terminal_unless_no_color(holes, monkeypatch):
    monkeypatch.delenv("NO_COLOR", raising=False)
    term = _Terminal()
    code, _, err = run("evaluate", holes, "--quiet", stderr=term)
    assert code == 3
    assert err.startswith("camplan: \033[1;31mCOVERAGE NOT MET: ") and err.endswith("\033[0m\n")
    monkeypatch.setenv("NO_COLOR", "1")
    code, _, err = run("evaluate", holes, "--quiet", stderr=_Terminal())
    assert code == 3 and "\033" not in err
    monkeypatch.setenv("NO_COLOR", "")  # empty: as if unset (no-color.org)
    code, _, err = run("evaluate", holes, "--quiet", stderr=_Terminal())
    assert "\033[1;31m" in err


def test_a_plan_that_meets_everything_exits_0_and_says_nothing(tmp_path):
    path = tmp_path / "ok.json"
    usecases.score(usecases.venue_plan("ssl-div-a")).save(path)
    code, out, err = run("evaluate", path, "--quiet")
    assert code == 0 and err == ""


def test_coverage_by_more_cameras_than_there_are_is_never_silent(tmp_path):
    """Without lenses every camera sees everything: k = 3 with two cameras is refused by
    the solver, and a plan file that asks it is NOT MET in every report."""
    code, _, err = run("optimize", "--preset", "f180-2006", "--cameras", 2, "--coverage", 3,
                       "--out", tmp_path / "x.json")  # fmt: skip
    assert code == 2 and "k = 3 needs every point seen by 3 cameras" in err
    assert not (tmp_path / "x.json").exists()
    plan = usecases.venue_plan("f180-2006")
    plan = plan.replace(cameras=plan.cameras[:2], fixed=plan.fixed[:2], ids=plan.ids[:2],
                        optics=plan.optics[:2], coverage_k=3)  # fmt: skip
    path = tmp_path / "k3.json"
    lay = usecases.score(plan)
    lay.save(path)
    want = ("COVERAGE NOT MET: every point of the playing area must be seen by 3 cameras, and "
            "the layout has 2 cameras")  # fmt: skip
    assert lay.headline.lines()[1] == want
    assert "NOT MET (k = 3, 2 cameras)" in lay.headline.text()
    code, out, err = run("evaluate", path, "--quiet")
    assert code == 3 and err == f"camplan: {want}\n" and want in out
    from camplan.core.io.crew import summary_lines

    assert want in summary_lines(Layout.load(path))


# -- whose robots a distribution holds ------------------------------------------------------------
@pytest.fixture(scope="module")
def one_team(tmp_path_factory):
    """A simulated game on the F180 field, and its distributions of the blue team alone
    and of both teams: (folder, log, the build's stderr of blue)."""
    from tests.simgame import SimGame

    d = tmp_path_factory.mktemp("teams")
    log = SimGame(duration_s=20.0).write(d / "sim.log")
    code, _, err = run("distribution", log, "--team", "blue", "--preset", "f180-2006", "--out",
                       d / "blue.npz", "--no-cache")  # fmt: skip
    assert code == 0, err
    code, _, err_all = run("distribution", log, "--preset", "f180-2006", "--out", d / "all.npz",
                           "--no-cache")  # fmt: skip
    assert code == 0 and "holds" not in err_all, err_all
    return d, log, err


def test_a_distribution_records_whose_robots_it_holds(one_team):
    from camplan.core import Distribution
    from tests.simgame import SimGame

    d, log, err = one_team
    blue, both = Distribution.load(d / "blue.npz"), Distribution.load(d / "all.npz")
    rec = both.robots_record
    # the robots recorded are the robots counted: the grids' own totals
    assert rec["yellow"]["robots"] + rec["blue"]["robots"] == both.counts.sum()
    assert rec["blue"]["robots"] == blue.counts.sum()
    raster = Scenario.from_preset("f180-2006").raster
    truth = SimGame(duration_s=20.0).expected_counts(raster, team="yellow").sum()
    assert rec["yellow"]["robots"] == truth
    assert blue.robots_record["blue"] == rec["blue"] and blue.robots_record["yellow"] == {
        "robots": 0, "times": 0}  # fmt: skip
    held = blue.robots_per_team
    assert held["yellow"] == 0.0 and held["blue"] == pytest.approx(
        rec["blue"]["robots"] / rec["blue"]["times"], abs=0.005)  # fmt: skip
    assert 0 < held["blue"] <= 3  # the simulation puts three robots a side on the field
    words = blue.fewer_robots_words(5)
    assert words.startswith(f"holds only the blue team's robots ({held['blue']:.1f} on the field")
    assert "yellow: none), where a match puts 10 on it (5 a side)" in words
    assert both.fewer_robots_words(5) == ""
    # said where it is built
    assert f"camplan: warning: sim.log: the distribution {words}" in err
    # a CSV of positions: whose they are is not known, and nothing is claimed
    csv = d / "pos.csv"
    csv.write_text("x_mm,y_mm\n0,0\n100,100\n")
    code, _, e = run("distribution", csv, "--preset", "f180-2006", "--out", d / "c.npz")
    assert code == 0 and Distribution.load(d / "c.npz").robots_per_team is None


def test_a_plan_on_one_teams_robots_says_so_wherever_it_is_used(one_team, tmp_path):
    from camplan.core.io.crew import summary_lines

    d, log, _ = one_team
    plan = tmp_path / "blue.json"
    code, out, err = run("optimize", "--preset", "f180-2006", "--distribution", d / "blue.npz",
                         "--restarts", 2, "--out", plan, "--quiet")  # fmt: skip
    assert code == 0, err
    said = f"camplan: warning: the robot distribution '{d / 'blue.npz'}' holds only the blue team's"
    assert said in err
    doc = json.loads(plan.read_text())["distribution"]
    assert doc["team"] == "blue" and doc["robots_per_team"]["yellow"] == 0.0
    code, _, err = run("evaluate", plan, "--quiet")
    assert code == 0 and said in err
    lay = Layout.load(plan)
    assert any(ln.startswith(f"Note: the robot distribution '{d / 'blue.npz'}' holds only")
               for ln in summary_lines(lay))  # fmt: skip
    # two plans side by side, each scored on its own distribution: the rows say which
    both = tmp_path / "both.json"
    code, _, err = run("optimize", "--preset", "f180-2006", "--distribution", d / "all.npz",
                       "--restarts", 2, "--out", both, "--quiet")  # fmt: skip
    assert code == 0 and "holds" not in err
    code, text, err = run("replay", plan, both, "--log", log, "--quiet")
    assert code == 0 and f"camplan: warning: {plan}: the robot distribution" in err
    assert "each layout's E''' is on its own plan's robot distribution, and they differ" in text
    assert f"(on {d / 'blue.npz'})" in text and f"(on {d / 'all.npz'})" in text
    code, out, _ = run("replay", plan, both, "--log", log, "--quiet", "--json")
    rows = json.loads(out)["layouts"]
    assert [r["objective"]["distribution"]["sha256"] for r in rows] == [
        Layout.load(p).scenario.distribution.sha256 for p in (plan, both)
    ]
    # one layout, or layouts on one distribution: nothing to say
    code, text, _ = run("replay", both, both, "--log", log, "--quiet")
    assert "they differ" not in text and "(on " not in text


# -- tolerances that respect the mounting -----------------------------------------------------
def _edge_plan(trusses=()):
    from camplan.core.model.constraints import Truss, Zone

    plan = usecases.venue_plan("ssl-div-a")
    plan = usecases.revise(plan, forbidden=[Zone.rect(-1000, -4800, 1000, 4800)],
                           trusses=[Truss(*t) for t in trusses])  # fmt: skip
    cams = plan.cameras.copy()
    cams[0, :2] = (-1000.0, 0.0)  # at the forbidden strip's edge
    cams[1, :2] = (3350.0, 0.0)
    return plan.replace(cameras=cams)


def test_a_camera_at_a_zone_edge_may_not_move_toward_the_zone():
    from camplan.core.io.crew import tolerance_words

    plan = _edge_plan()
    assert usecases.score(plan).violations == []
    lim = usecases.camera_limits(plan)
    edge, far = lim
    assert edge["mounting"] == far["mounting"] == "free"
    by = {d["toward"]: d for d in edge["directions"]}
    for name in ("toward +x", "toward +x +y", "toward +x -y"):
        assert by[name]["mm"] == 0.0 and by[name]["by"]["by"] == "mounting"
        assert by[name]["by"]["words"] == "forbidden zone 1 begins 0 mm that way"
    assert by["toward -x"]["by"] is None or by["toward -x"]["by"]["by"] != "mounting"
    assert edge["position_mm"] == 0.0  # in the worst direction it may not move at all
    words = tolerance_words(edge)
    assert "never toward +x, +x +y or +x -y (forbidden zone 1 begins where it hangs: move it " \
           "away, not toward it)" in words  # fmt: skip
    assert words.startswith("hang within ±")  # what coverage allows the other ways
    # the camera far from the strip: no direction stopped by the mounting
    assert all((d["by"] or {}).get("by") != "mounting" for d in far["directions"])
    assert "never" not in tolerance_words(far)


def test_a_camera_on_a_truss_is_off_only_along_it_up_to_its_allowed_piece():
    from camplan.core.io.crew import tolerance_words

    plan = _edge_plan(trusses=[(-6000.0, 0.0, 6000.0, 0.0)])
    lim = usecases.camera_limits(plan)
    edge, far = lim
    assert edge["mounting"] == far["mounting"] == "truss 1"
    names = [d["toward"] for d in edge["directions"]]
    assert names == ["along truss 1 toward +x", "along truss 1 toward -x", "up", "down"]
    plus, minus = edge["directions"][:2]
    assert plus["mm"] == 0.0 and plus["by"]["by"] == "mounting"
    assert "the truss's allowed piece ends 0 mm that way, at a forbidden zone" in (
        plus["by"]["words"])  # fmt: skip
    assert minus["mm"] is None or minus["mm"] > 0  # away from the strip: what coverage allows
    # the far camera: toward the strip, at most the 2350 mm to its edge
    fplus, fminus = far["directions"][:2]
    assert fminus["mm"] <= 2350.0 + 1e-6
    if fminus["by"]["by"] == "mounting":
        assert fminus["mm"] == pytest.approx(2350.0, abs=1e-6)
    words = tolerance_words(edge)
    assert words.startswith("along truss 1: not at all toward +x (the truss's allowed piece")
    assert "nothing across it (the truss holds it)" in words


def test_limits_too_tight_to_hang_say_what_to_do():
    from camplan.core.io.crew import tolerance_words

    plan = _edge_plan()
    edge = usecases.camera_limits(plan)[0]
    # the one camera of the -x half sees its goal line to the last millimetres
    words = tolerance_words(edge)
    tight = [d for d in edge["directions"] if d["mm"] is not None and d["mm"] < 25
             and d["by"]["by"] != "mounting"]  # fmt: skip
    if tight or (edge["angle_deg"] is not None and edge["angle_deg"] < 0.5):
        assert "too tight to hang by tape and eye: optimise again with a margin" in words
    loose = {**edge, "directions": [{**d, "mm": 500.0, "by": None} for d in edge["directions"]],
             "angle_deg": 5.0, "angle_by": None}  # fmt: skip
    assert "too tight" not in tolerance_words(loose)


def test_a_plan_file_cut_short_says_it_ends_early(tmp_path):
    from camplan.core.errors import FileFormatError

    path = tmp_path / "full.json"
    usecases.score(usecases.venue_plan()).save(path)
    text = path.read_text()
    cut = tmp_path / "cut.json"
    cut.write_text(text[: len(text) // 2])
    with pytest.raises(FileFormatError, match="the file ends early, at line .* before its JSON"):
        Layout.load(cut)
    code, _, err = run("evaluate", cut)
    assert code == 2 and "cut short while it was written or copied?" in err
    broken = tmp_path / "broken.json"
    broken.write_text(text[:200] + "}}" + text[200:])
    with pytest.raises(FileFormatError, match="not JSON: Expecting property name"):
        Layout.load(broken)


def test_replay_draws_a_picture_of_every_layout_with_its_trusses_and_zones(
    one_team, tmp_path, monkeypatch
):
    from camplan.core.cli import commands

    d, log, _ = one_team
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    code, _, err = run("optimize", "--preset", "f180-2006", "--cameras", 3, "--restarts", 1,
                       "--truss=-2000,0,2000,0", "--forbid=-300,-2000,300,2000", "--out", a,
                       "--quiet")  # fmt: skip
    assert code == 0, err
    code, _, err = run("optimize", "--preset", "f180-2006", "--cameras", 3, "--restarts", 1,
                       "--out", b, "--quiet")  # fmt: skip
    assert code == 0, err
    drawn = []
    real = commands._picture_png

    def keep(args, err, pic):
        drawn.append(pic)
        return real(args, err, pic)

    monkeypatch.setattr(commands, "_picture_png", keep)
    png = tmp_path / "loss.png"
    code, _, err = run("replay", a, b, "--log", log, "--png", png, "--quiet")
    assert code == 0, err
    second = tmp_path / "loss-2.png"
    assert png.read_bytes()[:4] == second.read_bytes()[:4] == b"\x89PNG"
    assert f"camplan: a picture of each layout replayed: {png} ({a}), {second} ({b})" in err
    assert [p.title.split(":")[0] for p in drawn] == [f"Replay of {a}", f"Replay of {b}"]
    assert len(drawn[0].constraints.trusses) == 1 and len(drawn[0].constraints.forbidden) == 1
    assert drawn[1].constraints.empty
    # one layout: one picture, nothing more said
    drawn.clear()
    second.unlink()
    code, _, err = run("replay", a, "--log", log, "--png", png, "--quiet")
    assert code == 0 and len(drawn) == 1 and not second.exists()
    assert "a picture of each layout" not in err
    # the name the second picture would take is an input's: refused, nothing written
    png.unlink()
    clash = tmp_path / "loss-2.png"  # a layout file, whatever its name
    clash.write_bytes(b.read_bytes())
    code, _, err = run("replay", a, clash, "--log", log, "--png", png)
    assert code == 2 and "one of the inputs: camplan never writes over an input" in err
    assert not png.exists() and clash.read_bytes() == b.read_bytes()
