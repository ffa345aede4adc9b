"""Replaying logged games against layouts."""

import json
import re

import numpy as np
import pytest

from camplan.core import Scenario
from camplan.core.model.camera import Lens, Orientation
from camplan.core.replay import ReplayData, rank_and_polish, replay, replay_steps, seen_matrix
from camplan.core.replay.stages import CompassPass, GridSearched, Ranked, Searching, SearchStage
from camplan.core.solver import optimize, run
from camplan.core.vision.views import Optic
from tests.reference import central_differences, replay_seen_reference
from tests.simgame import SimGame
from tests.test_cli import run as cli


def _data(ball, robots, running=None):
    S = len(ball)
    R = max(1, max(len(r) for r in robots))
    arr = np.full((S, R, 5), np.nan)  # x, y, height, orientation (NaN: none), colour
    n = np.zeros(S, np.int64)
    for s, r in enumerate(robots):
        for k, rob in enumerate(r):
            arr[s, k, : len(rob)] = rob
            arr[s, k, 4] = 0.0 if len(rob) < 5 else rob[4]
        n[s] = len(r)
    return ReplayData(
        t_s=np.arange(S) * 0.1,
        log=np.zeros(S, int),
        running=np.ones(S, bool) if running is None else np.asarray(running),
        ball=np.asarray(ball, float),
        ball_ok=np.ones(S, bool),
        robots=arr,
        nrob=n,
        period_s=0.1,
    )


@pytest.mark.slow
def test_hand_cases():
    sc = Scenario.from_preset("f180-2006")
    cam = [[0.0, 0.0, 4000.0]]
    # robot between the camera's foot and the ball, ball touching it: hidden
    d = _data(
        [[2000.0, 0.0], [2000.0, 0.0], [2000.0, 0.0], [-2000.0, 0.0]],
        [
            [(1885.0, 0.0, 150.0)],
            [(1800.0, 0.0, 150.0)],
            [(2115.0, 0.0, 150.0)],
            [(-1885.0, 0.0, 150.0)],
        ],
    )
    seen = seen_matrix(sc, cam, None, d)[:, 0]
    # 1: gap 3.5 mm < d (about 35 mm at 1885 mm): hidden. 2: gap 88.5 mm: seen.
    # 3: robot behind the ball: seen. 4: mirrored case 1: hidden.
    assert seen.tolist() == [False, True, True, False]
    # a lens that does not reach the ball: not seen even without robots
    d2 = _data([[2500.0, 0.0]], [[]])
    assert not seen_matrix(sc, cam, Optic(Lens(40, 40)), d2)[0, 0]
    assert seen_matrix(sc, cam, None, d2)[0, 0]
    r = replay(sc, cam, None, d)
    assert r.lost_samples == 2 and r.counted_samples == 4 and r.lost_intervals == 2
    assert r.lost_share == 0.5 and r.longest_lost_s == pytest.approx(0.1)
    assert r.camera_shares == [0.5]
    assert r.loss_map.sum() == 2


def test_kernel_against_dense_segment_sampling():
    rng = np.random.default_rng(3)
    sc = Scenario.from_preset("f180-2006")
    S, R = 60, 10
    ball = rng.uniform([-2500, -1800], [2500, 1800], (S, 2))
    robots = []
    for s in range(S):
        k = rng.integers(0, R)
        # some robots right next to the ball, the rest anywhere
        near = ball[s] + rng.normal(0, 150, (k // 2, 2))
        far = rng.uniform([-2500, -1800], [2500, 1800], (k - k // 2, 2))
        pts = np.vstack([near, far])
        robots.append([(x, y, rng.uniform(100, 200)) for x, y in pts])
    d = _data(ball, robots)
    cams = np.column_stack(
        [rng.uniform(-2500, 2500, 5), rng.uniform(-1800, 1800, 5), rng.uniform(2500, 5000, 5)]
    )
    lens = Lens(70, 55)
    got = seen_matrix(sc, cams, Optic(lens), d)
    from camplan.core.model.camera import DOWN
    from tests.reference import sees_points_reference

    in_view = np.column_stack(
        [sees_points_reference(c, lens, DOWN, ball, sc.model.r_B) for c in cams]
    )
    want = replay_seen_reference(
        cams, in_view, d.ball, d.ball_ok, d.robots[..., :3], d.nrob, sc.model.r_R, sc.model.r_B
    )
    assert 0 < (~got).sum() < got.size  # some hidden, some seen
    np.testing.assert_array_equal(got, want)


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    return SimGame().write(tmp_path_factory.mktemp("replay") / "sim.log")


def test_replay_from_a_log_matches_the_truth(sim):
    data = run(replay_steps([sim]))
    assert data.sources == ["tracker"]
    assert data.running.sum() == 34 and data.samples == 55  # as for distributions
    g = SimGame()
    g.messages()
    # the ball of every running sample is where the simulator put it (tracker: exact)
    for s in np.flatnonzero(data.running & data.ball_ok):
        t = data.t_s[s]
        last = max(tt for tt in np.arange(0.004, 5.5, 0.02) if tt < t - 1e-9)
        np.testing.assert_allclose(data.ball[s], g.ball(last), atol=0.01)
    sc = Scenario.from_preset("f180-2006")
    centre = replay(sc, [[0, 0, 4000]], None, data)
    far = replay(sc, [[-2500, 0, 4000]], None, data)
    both = replay(sc, [[0, 0, 4000], [-2500, 0, 4000]], None, data)
    assert 0 < centre.lost_share < far.lost_share
    assert both.lost_share <= min(centre.lost_share, far.lost_share)


def test_replay_cli_json(tmp_path, sim):
    lay = tmp_path / "l.json"
    code, out, err = cli(
        "optimize",
        "--preset",
        "f180-2006",
        "--cameras",
        "1",
        "--fix",
        "0,0",
        "--out",
        str(lay),
        "--quiet",
    )
    assert code == 0, err
    code, out, err = cli(
        "replay",
        str(lay),
        "--log",
        str(sim),
        "--venue",
        "--json",
        "--quiet",
        "--png",
        str(tmp_path / "loss.png"),
    )
    assert code == 0, err
    doc = json.loads(out)
    assert len(doc["layouts"]) == 2
    a = doc["layouts"][0]
    assert set(a) >= {"lost_share", "lost_intervals", "longest_lost_s", "cameras"}
    assert 0 < a["lost_share"] < 1 and a["lost_intervals"] >= 1
    assert a["cameras"][0]["share"] == pytest.approx(1 - a["lost_share"])
    venue = doc["layouts"][1]
    assert [c["id"] for c in venue["cameras"]] == [0, 1]
    assert (tmp_path / "loss.png").read_bytes()[:4] == b"\x89PNG"
    code, out, err = cli("replay", str(lay), "--log", str(tmp_path / "missing.log"))
    assert code == 2 and "no such file" in err


def test_a_replayed_layout_that_leaves_the_field_unseen_says_so(tmp_path, sim):
    """A layout's replay row carries its coverage and the objective a solve minimises,
    as `camplan evaluate` scores the same layout; coverage not met is said under the row,
    met coverage and lensless layouts add nothing."""
    short, full = tmp_path / "short.json", tmp_path / "full.json"
    lens = ["--height", "3000", "--camera", "1/3in-780x580-f3.5"]
    code, _, err = cli("optimize", "--preset", "f180-2006", "--cameras", "1", "--fix", "0,0",
                       *lens, "--out", str(short), "--quiet")  # fmt: skip
    assert code == 3, err  # written, not met (said)
    code, _, err = cli("optimize", "--preset", "f180-2006", "--cameras", "1", "--fix", "0,0",
                       "--out", str(full), "--quiet")  # fmt: skip
    assert code == 0, err
    code, out, err = cli("replay", str(short), str(full), "--log", str(sim), "--json", "--quiet")
    assert code == 3 and err.startswith(f"camplan: {short}: COVERAGE NOT MET: "), err
    assert err.count("\n") == 1  # the lensless layout meets what it must
    rows = json.loads(out)["layouts"]
    code, ev, err = cli("evaluate", str(short), "--json", "--quiet")
    assert code == 3, err
    scored = json.loads(ev)
    cov = rows[0]["coverage"]
    assert cov["met"] is False and 0 < cov["share"] < 1 and cov["hole_count"] > 0
    assert cov["holes"] == [] and cov["holes_listed"] == 0  # the holes' list stays in files
    for key in ("k", "share", "hole_count", "region_count", "required_area"):
        assert cov[key] == scored["coverage"][key], key
    assert cov["regions"] == scored["coverage"]["regions"]
    obj = rows[0]["objective"]
    assert obj["value"] == pytest.approx(scored["objective"]["value"])
    assert obj["with_hole_penalty"] == pytest.approx(scored["objective"]["with_hole_penalty"])
    assert obj["minimised"] == scored["objective"]["minimised"]
    assert obj["minimised"]["value"] > 100 * obj["value"]  # the holes are priced
    assert rows[1]["coverage"]["met"] is True
    code, text, err = cli("replay", str(short), str(full), "--log", str(sim), "--quiet")
    assert code == 3, err
    lines = text.splitlines()
    at = [i for i, ln in enumerate(lines) if ln.startswith(f"{short}: ball lost")]
    assert at and lines[at[0] + 1].startswith("  COVERAGE NOT MET: ")
    assert f"{100 * cov['share']:.1f} % of the playing area" in lines[at[0] + 1]
    assert text.count("NOT MET") == 1  # the lensless layout's row adds nothing


def test_a_replayed_layout_that_breaks_a_mounting_constraint_says_so(tmp_path, sim):
    """Three cameras 3 m apart cannot all hang in a 1 m square: the replay's row says
    which constraints break, as `camplan evaluate` does for the same layout."""
    bad = tmp_path / "bad.json"
    code, _, err = cli("optimize", "--preset", "f180-2006", "--cameras", "3", "--restarts", "2",
                       "--grid-step", "100", "--region", "-500,-500,500,500", "--min-spacing",
                       "3000", "--allow-violations", "--out", str(bad), "--quiet")  # fmt: skip
    assert code == 3 and "camplan: NOT MET: camera 1 lies outside every allowed region" in err
    scored = json.loads(cli("evaluate", str(bad), "--json")[1])
    assert scored["feasible"] is False and scored["violations"]
    code, out, err = cli("replay", str(bad), "--log", str(sim), "--json", "--quiet")
    assert code == 3 and f"camplan: {bad}: NOT MET: camera 1 lies outside" in err, err
    row = json.loads(out)["layouts"][0]
    assert row["feasible"] is False and row["violations"] == scored["violations"]
    code, text, err = cli("replay", str(bad), "--log", str(sim), "--quiet")
    assert code == 3, err
    said = [ln.strip() for ln in text.splitlines() if ln.startswith("  NOT MET: ")]
    assert said == [f"NOT MET: {v}" for v in scored["violations"]]


def test_second_objective_ranks_and_polishes(sim):
    sc = Scenario.from_preset("f180-2006", grid_step=100)
    data = run(replay_steps([sim]))
    res = optimize(sc, 1, restarts=6, seed=2)
    choice = rank_and_polish(sc, res, data, max_evals=60)
    assert len(choice.ranked) == 6
    shares = [c["lost_share"] for c in choice.ranked]
    assert shares == sorted(shares)
    assert choice.lost_share <= shares[0] <= choice.before["lost_share"] + 1e-12
    assert choice.polish.evaluations <= 60
    r = replay(sc, choice.cameras, None, data)
    assert r.lost_share == pytest.approx(choice.lost_share)
    code, out, err = cli(
        "optimize",
        "--preset",
        "f180-2006",
        "--cameras",
        "1",
        "--grid-step",
        "100",
        "--restarts",
        "3",
        "--replay-log",
        str(sim),
        "--json",
        "--quiet",
    )
    assert code == 0, err
    info = json.loads(out)["solver"]["replay"]
    assert info["lost_share"] <= info["before"]["lost_share"]
    code, out, err = cli("optimize", "--preset", "f180-2006", "--cameras", "1",
                         "--grid-step", "100", "--restarts", "3",
                         "--replay-log", str(sim))  # fmt: skip
    assert code == 0, err
    passes = [ln for ln in err.splitlines() if ln.startswith("replay compass: step ")]
    assert passes and passes[0].startswith("replay compass: step 200 mm, lost share ")
    assert "3 restart layouts ranked" in err


@pytest.mark.slow
def test_the_replay_objective_by_descent_from_the_command_line(tmp_path):
    """optimize --replay-log LOG --replay-method descent: the restarts ranked by replay,
    the best polished by the smoothed share's descent, on the truss; the JSON's lost share
    is the core's replay of the
    written cameras (the same samples: 60 Hz, as camplan replay's), never above the E'''
    optimum's."""
    from camplan.core.logs.options import OccupancyOptions
    from tests.simgame import SimMatch

    log = SimMatch(duration_s=20.0, seed=3).write(tmp_path / "m.log")
    out_path = tmp_path / "lay.json"
    code, out, err = cli("optimize", "--preset", "ssl-div-b", "--camera", "none", "--cameras",
                         "2", "--restarts", "3", "--truss", "-4500,500,4500,500,4000",
                         "--replay-log", str(log), "--replay-method", "descent", "--out",
                         str(out_path), "--json")  # fmt: skip
    assert code == 0, err
    assert "and the smoothed share's descent" in err
    assert "% (no coverage hole) after ranking 3 restart layouts" in err
    doc = json.loads(out)
    info = doc["solver"]["replay"]
    assert info["method"] == "descent" and len(info["polish"]["stages"]) == 4
    assert info["polish"]["fitted_every"] == 4  # 60 Hz read, fitted at 15
    assert re.search(r"descent \(4 stages, [0-9.]+ s, fitted at 15 Hz\)", err), err
    best = 100 * info["ranked"][0]["lost_share"]
    assert f"replay: 3 restart layouts ranked, the best loses {best:.2f} %" in err
    lines = [ln for ln in err.splitlines() if ln.startswith("replay descent: width ")]
    assert [ln.split()[3] for ln in lines] == ["200", "100", "50", "25"]
    last = info["polish"]["stages"][-1]
    assert f"the layout chosen has E''' = {doc['objective']['value']:.4f} mm" in err
    assert f"exact {100 * last['exact']:.2f} % ({last['iterations']} iterations)" in lines[-1]
    assert info["lost_share"] <= info["ranked"][0]["lost_share"] <= info["before"]["lost_share"]
    assert info["polish"]["lost_share_after"] == info["lost_share"]
    cams = np.array([[c["x"], c["y"], c["z"]] for c in doc["cameras"]])
    assert np.allclose(cams[:, 1], 500.0) and np.allclose(cams[:, 2], 4000.0)
    assert doc["feasible"] is True
    sc = Scenario.from_preset("ssl-div-b")
    data = run(replay_steps([log], OccupancyOptions(rate_hz=60.0)))
    assert replay(sc, cams, None, data).lost_share == pytest.approx(info["lost_share"])
    code, out, err = cli("replay", str(out_path), "--log", str(log), "--json", "--quiet")
    assert json.loads(out)["layouts"][0]["lost_share"] == pytest.approx(info["lost_share"])
    assert json.loads(out_path.read_text())["solver"]["replay"]["method"] == "descent"
    code, out, err = cli(
        "optimize",
        "--preset",
        "f180-2006",
        "--cameras",
        "1",
        "--replay-method",
        "gradient",
        "--quiet",
    )
    assert code == 2 and "--replay-method" in err


def test_replay_takes_several_logs_after_one_flag(tmp_path, sim):
    lay = tmp_path / "l.json"
    assert (
        cli(
            "optimize",
            "--preset",
            "f180-2006",
            "--cameras",
            "1",
            "--fix",
            "0,0",
            "--out",
            str(lay),
            "--quiet",
        )[0]
        == 0
    )
    one = json.loads(cli("replay", str(lay), "--log", str(sim), "--json", "--quiet")[1])
    code, out, err = cli("replay", str(lay), "--log", str(sim), str(sim), "--json", "--quiet")
    assert code == 0, err
    two = json.loads(out)
    assert len(two["logs"]) == 2 and two["counted_samples"] == 2 * one["counted_samples"]
    assert two["layouts"][0]["lost_share"] == pytest.approx(one["layouts"][0]["lost_share"])
    assert two["layouts"][0]["lost_intervals"] == 2 * one["layouts"][0]["lost_intervals"]


def test_the_flat_front_hides_from_behind_and_shows_from_the_front():
    """A robot is its disc cut by the flat front at front_mm, turned by its
    orientation. A ball at 90 mm in front of a robot facing +x touches the full disc:
    the round model hid it from every low camera in front; with the cut it is visible
    from the front, still hidden from behind, and not inside the robot."""
    from camplan.core.replay import RobotShape, in_robot

    sc = Scenario.from_preset("f180-2006")
    front_cam, back_cam = [[3000.0, 0.0, 1000.0]], [[-3000.0, 0.0, 1000.0]]
    d = _data([[90.0, 0.0]], [[(0.0, 0.0, 150.0, 0.0)]])  # facing +x
    flat = RobotShape.of(75.0)
    round_ = RobotShape.of(500.0)  # a front beyond r_R: the whole disc
    assert seen_matrix(sc, front_cam, None, d, flat)[0, 0]
    assert not seen_matrix(sc, front_cam, None, d, round_)[0, 0]
    assert not seen_matrix(sc, back_cam, None, d, flat)[0, 0]
    assert not in_robot(sc, d, flat)[0] and in_robot(sc, d, round_)[0]
    # turned to face -x: now the back camera is in front of it
    d2 = _data([[-90.0, 0.0]], [[(0.0, 0.0, 150.0, np.pi)]])
    assert seen_matrix(sc, back_cam, None, d2, flat)[0, 0]
    # no orientation logged: the whole disc
    d3 = _data([[90.0, 0.0]], [[(0.0, 0.0, 150.0, np.nan)]])
    assert not seen_matrix(sc, front_cam, None, d3, flat)[0, 0]


def test_the_cut_robot_kernel_against_dense_segment_sampling():
    from camplan.core.replay import RobotShape, robot_array

    rng = np.random.default_rng(13)
    sc = Scenario.from_preset("f180-2006")
    S = 80
    ball = rng.uniform([-2500, -1800], [2500, 1800], (S, 2))
    robots = []
    for s in range(S):
        k = int(rng.integers(1, 6))
        near = ball[s] + rng.normal(0, 120, (k, 2))
        robots.append([(x, y, rng.uniform(100, 200), rng.uniform(-np.pi, np.pi)) for x, y in near])
    d = _data(ball, robots)
    cams = np.column_stack(
        [rng.uniform(-2500, 2500, 5), rng.uniform(-1800, 1800, 5), rng.uniform(600, 4000, 5)]
    )
    shape = RobotShape.of(60.0)
    got = seen_matrix(sc, cams, None, d, shape)
    want = replay_seen_reference(
        cams, np.ones((S, 5), bool), d.ball, d.ball_ok, robot_array(sc, d, shape), d.nrob,
        sc.model.r_R, sc.model.r_B, front=60.0,
    )  # fmt: skip
    assert 0 < (~got).sum() < got.size
    np.testing.assert_array_equal(got, want)


def test_heights_come_from_the_log_then_the_team_setting_then_z_r():
    from camplan.core.errors import ParameterError
    from camplan.core.replay import RobotShape, robot_array

    sc = Scenario.from_preset("f180-2006")
    d = _data([[0.0, 0.0]] * 1, [[(0, 0, 120.0, 0, 0), (5, 5, np.nan, 0, 0), (9, 9, np.nan, 0, 1)]])
    h = robot_array(sc, d, RobotShape.of(heights={"yellow": 110.0}))[0, :3, 2]
    assert h.tolist() == [120.0, 110.0, sc.model.z_R]
    with pytest.raises(ParameterError):
        RobotShape.of(heights={"green": 100})


def test_dropouts_and_the_in_robot_share_on_a_constructed_sequence():
    """Lost runs of 1, 2 and 3 samples at 0.1 s: two dropouts of at least 0.2 s, the
    longest 0.3 s; the samples with the ball inside a robot are left out of the share."""
    from camplan.core.replay import RobotShape

    sc = Scenario.from_preset("f180-2006")
    cam = [[0.0, 0.0, 4000.0]]
    lens = Lens(30, 30)  # sees about +-1030 mm around its foot
    far, near = [2500.0, 0.0], [0.0, 0.0]
    seq = [near, far, near, far, far, near, far, far, far, near, near, near]
    robots = [[] for _ in seq]
    robots[0] = [(0.0, 0.0, 150.0)]  # the ball inside a robot: left out
    robots[11] = [(10.0, 0.0, 150.0)]
    d = _data(seq, robots)
    r = replay(sc, cam, Optic(lens), d, shape=RobotShape.of(75.0), dropout_s=0.2)
    assert r.counted_samples == 10 and r.lost_samples == 6
    assert r.lost_share == pytest.approx(0.6)
    assert r.ball_in_robot_share == pytest.approx(2 / 12)
    assert r.lost_intervals == 3 and r.dropouts == 2
    assert r.longest_lost_s == pytest.approx(0.3)
    assert r.running_s == pytest.approx(1.2)
    assert r.dropouts_per_minute == pytest.approx(2 / (1.2 / 60))
    assert replay(sc, cam, Optic(lens), d, dropout_s=0.3).dropouts == 1
    doc = r.to_dict()
    for key in ("ball_in_robot_share", "dropouts", "dropouts_per_minute", "longest_lost_s"):
        assert key in doc


class _ThroughRobots(SimGame):
    """The test game with a ball that goes through a robot every other second (its
    centre 20 mm from the robot's, inside the footprint) and touches one from outside in
    between: a simulated match whose ball wanders through robots."""

    def ball(self, t: float):
        import math

        from camplan.core.logs.referee import YELLOW

        k = max(0, math.floor(t - 0.05))
        if k % 2 == 0:
            x, y = self.position(YELLOW, 1, t)
            return x + 20.0, y
        return super().ball(t)


def test_a_simulated_match_with_the_ball_through_robots_reports_it_apart(tmp_path):
    """Done when: on a simulated match whose ball wanders through the robots, the replay
    counts the samples with the ball inside a robot apart (as the simulator's own
    positions say) and its lost share leaves them out."""
    import json
    import math

    from camplan.core.logs.referee import BLUE, YELLOW
    from camplan.core.replay import RobotShape, in_robot

    game = _ThroughRobots(duration_s=6.0)
    path = game.write(tmp_path / "through.log")
    sc = Scenario.from_preset("f180-2006")
    data = run(replay_steps([path]))
    shape = RobotShape()
    inside = in_robot(sc, data, shape)
    known = data.running & data.ball_ok
    assert 0.2 < inside[known].mean() < 0.8
    # the truth: the simulator's ball and robots at each counted sample time (robots
    # face +x, orientation 0)
    truth = []
    for t in data.t_s[known]:
        bx, by = game.ball(float(t))
        hit = False
        for colour in (YELLOW, BLUE):
            for rid in range(3):
                if game.present(colour, rid, float(t)):
                    x, y = game.position(colour, rid, float(t))
                    if math.hypot(bx - x, by - y) <= sc.model.r_R and bx - x <= shape.front_mm:
                        hit = True
        truth.append(hit)
    assert np.mean(np.array(truth) == inside[known]) > 0.95
    r = replay(sc, [[0.0, 0.0, 4000.0]], None, data, shape=shape)
    assert r.ball_in_robot_share == pytest.approx(inside[known].mean())
    assert r.counted_samples == int((known & ~inside).sum())
    assert r.lost_samples <= r.counted_samples
    code, out, err = cli("replay", "--log", str(path), "--venue", "--json", "--quiet")
    assert code == 0, err
    lay = json.loads(out)["layouts"][0]
    assert lay["ball_in_robot_share"] > 0.2 and "dropouts" in lay


@pytest.fixture(scope="module")
def match_data(tmp_path_factory):
    from camplan.core.logs.options import OccupancyOptions
    from tests.simgame import SimMatch

    path = SimMatch(duration_s=20.0, seed=5).write(tmp_path_factory.mktemp("sm") / "m.log")
    return run(replay_steps([path], OccupancyOptions(rate_hz=60.0)))


@pytest.mark.slow
def test_the_smoothed_lost_share_gradient_against_finite_differences(match_data):
    """The smoothed lost share's analytic gradient in each camera's x,
    y and z (through the clearance of the segment from each robot's cut disc, including
    the bounds that move with the camera: the robot's top and its flat front)."""
    from camplan.core.replay import smoothed_lost

    sc = Scenario.from_preset("ssl-div-b")
    cams = np.array([[-2000.0, 500.0, 3000.0], [1800.0, -700.0, 2500.0]])
    for width in (100.0, 20.0):
        f, g = smoothed_lost(sc, cams, None, match_data, width)
        assert 0 < f < 1
        fd = central_differences(lambda c, w=width: smoothed_lost(sc, c, None, match_data, w)[0],
                                  cams)  # fmt: skip
        np.testing.assert_allclose(g, fd, rtol=1e-4, atol=1e-12)


def test_the_smoothed_lost_share_tends_to_the_exact_replay(match_data):
    from camplan.core.replay import smoothed_lost

    sc = Scenario.from_preset("ssl-div-b")
    cams = np.array([[-2000.0, 500.0, 3000.0], [1800.0, -700.0, 2500.0]])
    exact = replay(sc, cams, None, match_data).lost_share
    errs = [abs(smoothed_lost(sc, cams, None, match_data, w)[0] - exact) for w in (50, 5, 0.5)]
    assert errs[0] > errs[1] > errs[2] and errs[2] < 0.002 * max(exact, 1e-3) + 5e-4
    # with lenses: a ball out of a camera's view counts as lost for that camera
    lens = Optic(Lens(40, 30))
    ex2 = replay(sc, cams, lens, match_data).lost_share
    assert abs(smoothed_lost(sc, cams, lens, match_data, 0.5)[0] - ex2) < 0.002 + 0.01 * ex2


def test_the_loss_descent_keeps_constraints_and_never_returns_worse(match_data):
    from camplan.core.model.constraints import Constraints, Truss
    from camplan.core.replay import optimize_loss

    sc = Scenario.from_preset("ssl-div-b")
    cons = Constraints(trusses=[Truss(-4500, 0, 4500, 0, 4000)])
    start = np.array([[-2000.0, 0.0, 4000.0], [2000.0, 0.0, 4000.0]])
    r = optimize_loss(sc, start, match_data, constraints=cons, widths=(100.0, 25.0))
    assert r.lost_share <= r.before
    assert np.allclose(r.cameras[:, 1], 0.0) and np.allclose(r.cameras[:, 2], 4000.0)
    assert r.lost_share == pytest.approx(replay(sc, r.cameras, None, match_data).lost_share)
    assert [s["width_mm"] for s in r.stages] == [100.0, 25.0]


@pytest.mark.slow
def test_replay_reads_several_logs_in_parallel_to_the_same_samples(tmp_path):
    """`replay --jobs` reads the logs in processes: the same samples, in order."""
    from camplan.core.logs.options import OccupancyOptions

    a = SimGame(duration_s=4.0).write(tmp_path / "a.log")
    b = SimGame(duration_s=5.0, seed=1).write(tmp_path / "b.log")
    opts = OccupancyOptions(rate_hz=30.0)
    one = run(replay_steps([a, b], opts))
    two = run(replay_steps([a, b], opts, jobs=2))
    for name in ("t_s", "log", "running", "ball_ok", "nrob"):
        assert np.array_equal(getattr(one, name), getattr(two, name)), name
    np.testing.assert_array_equal(one.ball, two.ball)
    np.testing.assert_array_equal(one.robots, two.robots)
    assert one.sources == two.sources and one.warnings == two.warnings
    code, out, err = cli("replay", "--venue", "--log", str(a), str(b), "--jobs", "2", "--json",
                         "--quiet")  # fmt: skip
    assert code == 0, err


def test_the_smoothed_lost_share_has_no_jumps(match_data):
    """The clearance is a minimum over the whole segment, so the smoothed share is
    continuous in the cameras: a robot whose part of the segment behind its flat front
    (or under its top) vanishes changes it smoothly, with no step of 100-200 times the
    change between neighbouring positions for the descent to stall on."""
    from camplan.core.replay import smoothed_lost

    sc = Scenario.from_preset("ssl-div-b")
    cams = np.array([[-1866.0, -190.0, 4000.0], [1920.0, -185.0, 4000.0]])
    for width in (200.0, 25.0):
        vals = []
        for s in np.linspace(0.0, 20.0, 41):
            c = cams.copy()
            c[0, 0] += s
            c[1, 1] -= 0.5 * s
            vals.append(smoothed_lost(sc, c, None, match_data, width, want_grad=False)[0])
        steps = np.abs(np.diff(vals))
        assert steps.max() < 4 * np.median(steps) + 1e-12, (width, steps.max(), np.median(steps))


@pytest.mark.slow
def test_the_clearance_is_negative_exactly_where_the_robot_blocks():
    """The clearance's sign is the exact replay's test, robot by robot
    (random geometry: cut discs, heights, headings, cameras low and high)."""
    from camplan.core.kernels import replay as replay_kernels
    from camplan.core.kernels import smooth as smooth_kernels

    rng = np.random.default_rng(7)
    r_R, r_B, front = 90.0, 21.5, 55.0
    top = 2 * r_B
    agree = blocked = 0
    for _ in range(4000):
        cam = np.array([*rng.uniform(-3000, 3000, 2), rng.uniform(200, 5000)])
        ball = rng.uniform(-600, 600, 2)
        robot = np.array([[*(ball + rng.uniform(-400, 400, 2)), rng.uniform(30, 160),
                           rng.uniform(-np.pi, np.pi), 0.0]])  # fmt: skip
        robots = robot[None, :, :]
        b = replay_kernels._blocked(*cam, *ball, top, robots, np.array([1]), 0, r_R, front,
                              np.array([140.0, 140.0]))  # fmt: skip
        cl, *_ = smooth_kernels._clearance(*cam, *ball, top, robot[0, 0], robot[0, 1], robot[0, 2],
                                     robot[0, 3], r_R, front, np.inf)  # fmt: skip
        agree += (cl <= 0) == b
        blocked += b
    assert agree == 4000 and 200 < blocked < 3800


@pytest.mark.slow
def test_the_clearance_kernel_against_the_numpy_reference():
    """The clearance (an exact minimum over the segment from its candidates) equals the
    reference's ternary search, on random cameras, balls and robots with cut discs; and
    where the kernel skips a robot as farther than ``skip``, it really is."""

    from camplan.core.kernels import smooth as smooth_kernels
    from tests.reference import clearance_reference

    rng = np.random.default_rng(11)
    r_R, r_B, front = 90.0, 21.5, 55.0
    top = 2 * r_B
    for _ in range(1500):
        cam = np.array([*rng.uniform(-3000, 3000, 2), rng.uniform(200, 5000)])
        ball = rng.uniform(-600, 600, 2)
        robot = np.array([*(ball + rng.uniform(-500, 500, 2)), rng.uniform(50, 160),
                          rng.choice([np.nan, rng.uniform(-np.pi, np.pi)])])  # fmt: skip
        want, want_end = clearance_reference(cam, (*ball, top), robot, r_R, front)
        cl, _, _, _, end = smooth_kernels._clearance(*cam, *ball, top, *robot, r_R, front, np.inf)
        assert cl == pytest.approx(want, abs=1e-6) and end == pytest.approx(want_end, abs=1e-9)
        skip = rng.uniform(5, 300)
        cs, *_ = smooth_kernels._clearance(*cam, *ball, top, *robot, r_R, front, skip)
        assert cs == cl or (cs == np.inf and want > skip)


@pytest.mark.slow
def test_the_smoothed_kernel_against_the_numpy_reference(match_data):
    """The parallel smoothed-share kernel against the reference written out sample by
    sample (a slice of the simulated match; two cameras, one with a lens)."""
    from camplan.core.replay import RobotShape, in_robot, smoothed_lost, team_heights
    from camplan.core.vision.views import camera_inputs
    from tests.reference import smooth_lost_reference, view_margin_reference

    sc = Scenario.from_preset("ssl-div-b")
    d = match_data
    sl = slice(0, 400)
    part = ReplayData(d.t_s[sl], d.log[sl], d.running[sl], d.ball[sl], d.ball_ok[sl],
                      d.robots[sl], d.nrob[sl], d.period_s)  # fmt: skip
    cams = np.array([[-2000.0, 500.0, 3000.0], [1800.0, -700.0, 2500.0]])
    optics = [None, Optic(Lens(60, 45))]
    shape = RobotShape()
    counted = part.running & part.ball_ok & ~in_robot(sc, part, shape)
    _c, _o, _cols, (U, V, AX, TU, TV, LIM, _p, K) = camera_inputs(sc, cams, optics)
    margins = view_margin_reference(cams, U, V, AX, TU, TV, K, LIM, part.ball, part.ball_ok,
                                    sc.model.r_B)  # fmt: skip
    widths = (200.0, 25.0, 3.0)
    want = smooth_lost_reference(cams, margins, part.ball, counted, part.robots, part.nrob,
                                 sc.model.r_R, sc.model.r_B, shape.front_mm,
                                 team_heights(sc, shape), widths)  # fmt: skip
    for width, w in zip(widths, want):
        got = smoothed_lost(sc, cams, optics, part, width, shape, counted)[0]
        assert got == pytest.approx(w, rel=1e-7, abs=1e-12), width  # fastmath: afn, reassoc
    assert 0 < want[0] < want[-1] < 1


@pytest.mark.parametrize("k", [0.0, 0.25, -0.06])
def test_the_view_factor_against_the_reference_and_its_gradient(match_data, k):
    """The view's edge smoothed: the factor is the step of the margin the kernels' own
    point test gives (sample by sample), it tends to the replay's view test as the width
    goes to 0, and the smoothed share's gradient with lenses (through the view's edge as
    well as the robots) matches finite differences in x, y and z; with lenses that carry
    ssl-vision's distortion k too."""
    from camplan.core.replay import in_view, smoothed_lost, view_factor
    from camplan.core.vision.views import camera_inputs
    from tests.reference import smoothstep_reference, view_margin_reference

    sc = Scenario.from_preset("ssl-div-b")
    d = match_data
    cams = np.array([[2500.0, 800.0, 3000.0], [3500.0, -900.0, 2500.0], [0.0, 0.0, 4000.0]])
    optics = [Optic(Lens(60, 45, distortion=k)), Optic(Lens(70, 50, distortion=k)), None]
    _c, _o, _cols, (U, V, AX, TU, TV, LIM, _p, K) = camera_inputs(sc, cams, optics)
    assert list(K) == [k, k, 0.0]
    margins = view_margin_reference(cams, U, V, AX, TU, TV, K, LIM, d.ball, d.ball_ok,
                                    sc.model.r_B)  # fmt: skip
    for width in (150.0, 10.0):
        vf, gl = view_factor(sc, cams, optics, d, width)
        np.testing.assert_allclose(vf, smoothstep_reference(margins / width), atol=1e-9)
        edge = (vf > 0) & (vf < 1)
        assert edge[:2].sum(axis=1).min() > 0 and not edge[2].any()  # no lens: no edge
    vf, _ = view_factor(sc, cams, optics, d, 1e-6)
    vis = in_view(sc, cams, optics, d)
    assert np.mean((vf > 0.5) == vis) > 0.999
    for width in (100.0, 20.0):
        f, g = smoothed_lost(sc, cams, optics, d, width)
        assert 0 < f < 1 and np.abs(g[:2]).max() > 0
        fd = central_differences(lambda c, w=width: smoothed_lost(sc, c, optics, d, w)[0], cams)
        np.testing.assert_allclose(g, fd, rtol=1e-4, atol=1e-10)


def test_ranking_then_the_descent_polishes_the_best_restart(match_data):
    """rank_and_polish(polish="descent"): the same ranking as the compass search's, then
    the smoothed share's descent from the best ranked layout (within the trust region of
    it), never worse than it; an unknown polish is refused by name."""
    from camplan.core.errors import ParameterError
    from camplan.core.replay import TRUST_MM

    sc = Scenario.from_preset("ssl-div-b", camera_height=4000)
    res = optimize(sc, 2, restarts=4, seed=1)
    got = rank_and_polish(sc, res, match_data, polish="descent")
    comp = rank_and_polish(sc, res, match_data, max_evals=5)
    assert got.ranked == comp.ranked and got.polish.method == "descent"
    assert got.lost_share <= got.ranked[0]["lost_share"] == got.polish.lost_share_before
    assert got.lost_share == pytest.approx(replay(sc, got.cameras, None, match_data).lost_share)
    first = res.candidates[got.ranked[0]["restart"]][1]
    assert np.all(np.abs(got.cameras - first) <= TRUST_MM + 1e-6)
    assert comp.polish.method == "compass"
    assert comp.polish.evaluations == 5  # the budget is a hard cap (it ran one over)
    with pytest.raises(ParameterError, match="compass or descent"):
        rank_and_polish(sc, res, match_data, polish="gradient")


def test_a_cancelled_replay_objective_keeps_the_best_so_far(match_data, monkeypatch):
    """Cancelled (the command line's Ctrl-C sets the event), ranking stops after the
    first restart and neither polish moves it: the layout returned is that restart's,
    with its exact share, marked cancelled; a descent cancelled part way returns a
    layout no worse than its start."""
    import threading

    from camplan.core.replay import optimize_loss

    sc = Scenario.from_preset("ssl-div-b", camera_height=4000)
    res = optimize(sc, 2, restarts=4, seed=1)
    cancel = threading.Event()
    cancel.set()
    for polish in ("compass", "descent"):
        got = rank_and_polish(sc, res, match_data, polish=polish, cancel=cancel)
        assert len(got.ranked) == 1 and got.polish.cancelled is True
        assert np.allclose(got.cameras, res.candidates[0][1])
        assert got.lost_share == pytest.approx(replay(sc, got.cameras, None, match_data).lost_share)
    assert rank_and_polish(sc, res, match_data, max_evals=3).polish.cancelled is False
    # cancelled after the first evaluation of the smoothed share
    import camplan.core.replay as replay_module

    cancel = threading.Event()
    calls = []
    real = replay_module.smoothed_lost

    def counting(*a, **k):
        calls.append(1)
        cancel.set()
        return real(*a, **k)

    monkeypatch.setattr(replay_module.smooth, "smoothed_lost", counting)
    got = optimize_loss(sc, res.cameras, match_data, cancel=cancel)
    assert len(got.stages) == 1 and len(calls) < 10
    assert got.lost_share <= got.before


@pytest.mark.slow
def test_a_layout_that_loses_nothing_is_not_descended_and_stages_are_reported():
    """A start whose exact share is 0 has nothing to gain: returned at once, no stages
    (a long log of such samples took minutes of descent on shares of 1e-37 before).
    Otherwise every stage is handed to ``on_stage`` as it ends."""
    from camplan.core.replay import optimize_loss

    sc = Scenario.from_preset("ssl-div-b")
    cams = np.array([[-2000.0, 0.0, 4000.0], [2000.0, 0.0, 4000.0]])
    free = _data([[0.0, 0.0], [500.0, 500.0]], [[], []])
    seen = []
    got = optimize_loss(sc, cams, free, on_stage=seen.append)
    assert got.lost_share == 0.0 and got.stages == [] and seen == []
    assert np.array_equal(got.cameras, cams)
    # a ball behind a robot from both cameras (robot between it and each camera)
    hidden = _data([[0.0, 0.0]], [[(-110.0, 0.0, 150.0), (110.0, 0.0, 150.0)]])
    got = optimize_loss(sc, cams, hidden, widths=(50.0, 12.0), on_stage=seen.append)
    assert got.before == 1.0 and len(seen) == 2
    assert [p.record() for p in seen] == got.stages  # the cameras: shown, not recorded
    assert [(p.step, p.steps) for p in seen] == [(1, 2), (2, 2)]


def test_ctrl_c_during_the_replay_objective_sets_its_cancel_event():
    """The command line's handler: the first Ctrl-C sets the event (the search then
    ends with its best so far), a second raises at once; the old handler is restored."""
    import os
    import signal
    import threading

    from camplan.core.cli.commands import _ctrl_c_cancels

    before = signal.getsignal(signal.SIGINT)
    cancel = threading.Event()
    with _ctrl_c_cancels(cancel) as hit:
        os.kill(os.getpid(), signal.SIGINT)
        assert cancel.is_set() and hit
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGINT)
    assert signal.getsignal(signal.SIGINT) is before


def test_an_empty_log_path_is_refused_by_name(tmp_path):
    """'--replay-log=' (a shell variable left empty): refused before solving, not read as
    the current folder; camplan replay and the core's reader say the same."""
    from camplan.core.errors import ParameterError

    code, out, err = cli(
        "optimize", "--preset", "f180-2006", "--cameras", "1", "--replay-log=", "--quiet"
    )
    assert code == 2 and "--replay-log: an empty path was given for a log" in err
    code, out, err = cli("replay", "--venue", "--log", "", "--quiet")
    assert code != 0 and "an empty path was given for a log" in err and "directory" not in err
    with pytest.raises(ParameterError, match="empty path"):
        run(replay_steps(["", str(tmp_path / "x.log")]))


def test_a_log_given_twice_is_warned_of(tmp_path):
    """The same log twice (a typo in a list of logs) counts its samples twice: said, and
    kept with the replay's warnings."""
    from tests.simgame import SimMatch

    log = SimMatch(duration_s=4.0, seed=1).write(tmp_path / "m.log")
    once = run(replay_steps([log]))
    twice = run(replay_steps([log, tmp_path / "." / "m.log"]))
    assert twice.samples == 2 * once.samples
    assert [w for w in twice.warnings if "more than once" in w] == [
        f"{tmp_path / 'm.log'}: given more than once: its samples count each time"
    ]
    assert not any("more than once" in w for w in once.warnings)


def test_replay_method_needs_a_replay_log():
    code, out, err = cli(
        "optimize",
        "--preset",
        "f180-2006",
        "--cameras",
        "1",
        "--replay-method",
        "descent",
        "--quiet",
    )
    assert code == 2 and "--replay-method needs --replay-log" in err and out == ""


def test_the_descent_fits_on_thinned_samples_and_judges_on_all(match_data, monkeypatch):
    """At the replay's 60 Hz the descent fits the smoothed share on every 4th sample (15
    Hz, SMOOTH_RATE_HZ); the stages' and the result's exact shares are of every sample.
    A replay at or below 15 Hz, or fit_rate_hz=None, is fitted whole. (Not mirrored here:
    see the test of the mirrored samples.)"""
    import camplan.core.replay as rp

    sc = Scenario.from_preset("ssl-div-b")
    start = np.array([[-1866.0, -190.0, 4000.0], [1920.0, -185.0, 4000.0]])
    fitted = []
    real = rp.smoothed_lost

    def spy(sc_, cams, optics, data, width, shape=None, counted=None, want_grad=True):
        fitted.append((data.samples, data.period_s, int(counted.sum())))
        return real(sc_, cams, optics, data, width, shape, counted, want_grad)

    monkeypatch.setattr(rp.smooth, "smoothed_lost", spy)
    r = rp.optimize_loss(sc, start, match_data, widths=(100.0, 25.0), mirror=False)
    S = match_data.samples
    assert r.every == 4 and match_data.period_s == pytest.approx(1 / 60)
    four = rp.thinned(match_data, 15.0)[0]
    assert four.samples == (S + 3) // 4 and four.period_s == pytest.approx(4 / 60)
    np.testing.assert_array_equal(four.ball, match_data.ball[::4])
    np.testing.assert_array_equal(four.robots, match_data.robots[::4])
    np.testing.assert_array_equal(four.t_s, match_data.t_s[::4])
    counted = four.running & four.ball_ok & ~rp.in_robot(sc, four)
    assert set(fitted) == {(four.samples, four.period_s, int(counted.sum()))}
    assert r.lost_share == replay(sc, r.cameras, None, match_data).lost_share  # all samples
    assert r.before == replay(sc, start, None, match_data).lost_share
    for st in r.stages:
        assert 0.0 <= st["exact"] <= 1.0
    fitted.clear()
    whole = rp.optimize_loss(sc, start, match_data, widths=(100.0,), fit_rate_hz=None,
                             mirror=False)  # fmt: skip
    assert whole.every == 1 and {f[0] for f in fitted} == {S}
    assert rp.thinned(match_data, 60.0)[0] is match_data
    assert rp.thinned(rp.thinned(match_data, 15.0)[0], 15.0)[1] == 1


def test_the_loss_descent_stays_within_its_trust_region(match_data):
    from camplan.core.replay import optimize_loss

    sc = Scenario.from_preset("ssl-div-b")
    start = np.array([[-1866.0, -190.0, 4000.0], [1920.0, -185.0, 4000.0]])
    r = optimize_loss(sc, start, match_data, widths=(100.0, 25.0), trust_mm=150.0)
    for s in r.stages:
        assert s["exact"] >= 0
    assert np.all(np.abs(r.cameras - start) <= 150.0 + 1e-6)
    assert r.lost_share <= r.before


def test_the_descent_line_searches_keep_to_their_budget(monkeypatch):
    """The descent hands its line-search budget (SMOOTH_LINE_EVALS unless told) to the
    Fletcher-Reeves solver, and no line search evaluates more often than that."""
    from camplan.core.replay import SMOOTH_LINE_EVALS, optimize_loss
    from camplan.core.search import descent

    sc = Scenario.from_preset("ssl-div-b")
    cams = np.array([[-2000.0, 0.0, 4000.0], [2000.0, 0.0, 4000.0]])
    hidden = _data([[0.0, 0.0]], [[(-110.0, 0.0, 150.0), (110.0, 0.0, 150.0)]])
    budgets = []
    real = descent.fletcher_reeves
    searches: list = []  # per line search: (its budget, the evaluations it made)
    real_search = descent.line_search

    def spy(*a, **k):
        budgets.append(k["line_evals"])
        return real(*a, **k)

    def counting_search(fun, *a, max_evals=25, **k):
        calls = [0]

        def counted(v):
            calls[0] += 1
            return fun(v)

        try:
            return real_search(counted, *a, max_evals=max_evals, **k)
        finally:
            searches.append((max_evals, calls[0]))

    monkeypatch.setattr(descent, "fletcher_reeves", spy)
    monkeypatch.setattr(descent, "line_search", counting_search)
    optimize_loss(sc, cams, hidden, widths=(50.0, 12.0))
    n_default = len(searches)
    optimize_loss(sc, cams, hidden, widths=(50.0,), line_evals=3)
    assert budgets == [SMOOTH_LINE_EVALS, SMOOTH_LINE_EVALS, 3]
    # the line searches ran with those budgets, and none evaluated more often
    assert n_default > 0 and len(searches) > n_default
    assert {b for b, _ in searches[:n_default]} == {SMOOTH_LINE_EVALS}
    assert {b for b, _ in searches[n_default:]} == {3}
    assert all(0 < used <= budget for budget, used in searches)


def test_the_replay_searches_report_their_progress(match_data):
    """on_stage: the ranking once (the best ranked share), every compass pass (its step,
    the share after it, the replays so far; steps halve only after a pass that moved
    nothing), and each descent stage as optimize_loss records it; each with the cameras
    it is at, whose replay is the share it reports (on the logs as they are: mirror off)."""
    sc = Scenario.from_preset("ssl-div-b", camera_height=4000)
    res = optimize(sc, 2, restarts=4, seed=1)
    seen: list = []
    comp = rank_and_polish(sc, res, match_data, max_evals=40, on_stage=seen.append,
                           mirror=False)  # fmt: skip
    assert all(len(p.optics) == 2 for p in seen)
    assert seen[0] == Ranked(layouts=4, lost_share=comp.ranked[0]["lost_share"],
                             words="4 restart layouts")  # fmt: skip
    np.testing.assert_array_equal(seen[0].cameras, res.candidates[comp.ranked[0]["restart"]][1])
    for p in seen:
        assert replay(sc, p.cameras, None, match_data).lost_share == p.lost_share == p.drawn_share
    passes = seen[1:]
    assert passes and all(isinstance(p, CompassPass) for p in passes)
    assert passes[-1].lost_share == comp.lost_share
    assert passes[-1].evaluations == comp.polish.evaluations
    shares = [p.lost_share for p in passes]
    assert shares == sorted(shares, reverse=True)
    before = [seen[0].lost_share] + shares[:-1]  # the share each pass started from
    for i, (a, b) in enumerate(zip(passes, passes[1:])):
        assert b.step_mm in (a.step_mm, a.step_mm / 2)
        if b.step_mm < a.step_mm:  # halved: the pass before moved nothing
            assert a.lost_share == before[i]
    seen.clear()
    got = rank_and_polish(sc, res, match_data, polish="descent", on_stage=seen.append,
                          mirror=False)  # fmt: skip
    assert all(len(p.optics) == 2 for p in seen)
    assert isinstance(seen[0], Ranked)
    assert [p.record() for p in seen[1:]] == got.polish.stages
    for p in seen[1:]:
        assert replay(sc, p.cameras, None, match_data).lost_share == p.exact


@pytest.mark.slow
def test_the_replay_objective_never_opens_a_coverage_hole(tmp_path):
    """Division A with a catalogue lens, two trusses and a zone, on a simulated Division
    A match: one of the restart layouts loses far fewer samples (the ball seldom goes
    where it leaves the floor unseen) but has coverage holes. It is ranked last, and
    neither polish ends with a hole: coverage comes before the lost share."""
    from camplan.core import usecases
    from camplan.core.cli import main
    from camplan.core.io.layout import Layout
    from tests.simgame import MatchParams, SimMatch

    path = tmp_path / "plan.json"
    assert main(["optimize", "--cameras", "4", "--preset", "ssl-div-a", "--height", "6000",
                 "--camera", "1/1.8in-1280x1024-f4", "--orientation", "0,90,0",
                 "--keep-orientation", "--truss=-6000,-3000,6000,-3000",
                 "--truss=-6000,3000,6000,3000", "--forbid=-4000,-5000,-2000,5000",
                 "--grid-step", "200", "--restarts", "3", "--quiet", "--out",
                 str(path)]) == 0  # fmt: skip
    div_a = MatchParams(field_length=12000.0, field_width=9000.0, robots_per_team=11)
    log = SimMatch(duration_s=60.0, seed=7, params=div_a).write(tmp_path / "a.log")
    plan = Layout.load(path).plan
    for method in ("compass", "descent"):
        layout, choice, _ = run(usecases.replay_objective_steps(plan, [log], 4, method,
                                                             restarts=6))  # fmt: skip
        holed = [r for r in choice.ranked if r["coverage_holes"] > 0]
        assert holed and holed == choice.ranked[-len(holed) :]
        assert min(r["lost_share"] for r in holed) < choice.lost_share
        assert choice.ranked[0]["coverage_holes"] == 0 and len(layout.report.holes) == 0
        assert choice.before["coverage_holes"] == 0  # the best E''' layout covers the field
        assert choice.lost_share < choice.before["lost_share"] and layout.feasible
        active = layout.solver.get("active_constraints", [])
        free = layout.cameras
        order = np.lexsort((free[:, 1], free[:, 0]))
        assert list(order) == list(range(len(free)))  # numbered as the solver numbers
        for a in active:  # each names a camera that is where it says
            m = re.match(r"camera (\d+) at the end of an allowed piece of truss (\d+)", a)
            if m:
                x = free[int(m.group(1)) - 1, 0]
                assert min(abs(x - e) for e in (-6000.0, -4000.0, -2000.0, 6000.0)) < 1.0, a
        assert layout.solver["replay"]["warnings"] == []
        if method == "descent":  # the best stage among those without holes, or the start
            kept = [s["exact"] for s in choice.polish.stages if s["coverage_holes"] == 0]
            searched = choice.polish.searched  # the stages' shares: the mirrored samples'
            assert searched.lost_share_after == min(kept + [searched.lost_share_before])


@pytest.mark.slow
def test_the_replay_objective_steps_report_the_search_as_it_goes(tmp_path):
    """replay_objective_steps yields the search's stages (ranking, compass passes) as they
    end, on the reader's thread (one protocol, generators: no thread joins a callback to
    a generator), and returns what replay_objective gives for the same plan; an error in
    the search is raised to the reader, and a reader that stops early stops the search."""
    import threading

    from camplan.core import usecases
    from camplan.core.plan import Plan
    from camplan.core.solver import Progress
    from tests.simgame import SimMatch

    log = SimMatch(duration_s=20.0, seed=3).write(tmp_path / "m.log")
    plan = Plan(Scenario.from_preset("ssl-div-b", camera_height=4000))
    items = []
    gen = usecases.replay_objective_steps(plan, [log], 2, "compass", seed=0, restarts=3)
    while True:
        try:
            items.append(next(gen))
        except StopIteration as stop:
            layout, choice, data = stop.value
            break
    kinds = [type(p) for p in items if isinstance(p, SearchStage)]
    assert kinds[:2] == [Searching, Ranked] and set(kinds[2:]) == {CompassPass}
    assert isinstance(items[0], Progress)
    passes = [p for p in items if isinstance(p, CompassPass)]
    assert passes[-1].evaluations == choice.polish.evaluations
    # the passes' shares are of the samples searched (mirrored, as each stage says)
    assert all(p.mirrored is True for p in passes)
    assert passes[-1].lost_share == choice.polish.searched.lost_share_after
    solved = usecases.solve(plan, 2, seed=0, restarts=3)
    want, wchoice = usecases.replay_objective(plan, solved, data, [log], "compass")
    np.testing.assert_array_equal(layout.cameras, want.cameras)
    assert wchoice.lost_share == choice.lost_share

    threads = {t.name for t in threading.enumerate()}
    assert not any(n.startswith("camplan-replay") for n in threads)  # no search thread
    # the search itself, as a generator: an error in it reaches the reader as itself
    search = usecases.replay_objective_search(plan, solved, data, [log], "compass")
    assert isinstance(next(search), Ranked)
    with pytest.raises(ValueError, match="inside the search"):
        search.throw(ValueError("inside the search"))
    # a reader that goes away ends the search where it is: closed, it runs no further
    search = usecases.replay_objective_search(plan, solved, data, [log], "compass")
    first = next(search)
    search.close()
    assert isinstance(first, Ranked)
    with pytest.raises(StopIteration):
        next(search)
    # the whole use case closes its search when closed (the window's worker does that)
    gen = usecases.replay_objective_steps(plan, [log], 2, "compass", seed=0, restarts=3)
    while not isinstance(next(gen), Ranked):
        pass
    gen.close()
    with pytest.raises(StopIteration):
        next(gen)


@pytest.mark.slow
def test_a_damaged_replay_log_is_recorded_with_the_layout(tmp_path):
    """optimize --replay-log on a log cut short: what could be read is used, the warning
    is printed and kept in solver.replay.warnings, so the layout file says its lost
    share comes from part of a log."""
    from tests.simgame import SimMatch

    good = SimMatch(duration_s=20.0, seed=4).write(tmp_path / "m.log")
    raw = good.read_bytes()
    cut = tmp_path / "cut.log"
    cut.write_bytes(raw[: int(0.6 * len(raw))])
    code, out, err = cli("optimize", "--preset", "ssl-div-b", "--cameras", "2", "--restarts",
                         "2", "--replay-log", str(cut), "--json")  # fmt: skip
    assert code == 0, err
    warnings = json.loads(out)["solver"]["replay"]["warnings"]
    assert len(warnings) == 1 and "cut.log" in warnings[0] and "byte offset" in warnings[0]
    assert f"warning: {warnings[0]}" in err


@pytest.mark.slow
@pytest.mark.parametrize("method", ["compass", "descent"])
def test_the_replay_objective_keeps_each_camera_with_its_own_lens(tmp_path, method):
    """A plan of two lenses (one wide, one narrow): every restart is ranked with its own
    cameras' lenses (the result's optics are in the written layout's order, which a
    restart's cameras need not be in), and the layout written has each camera with the
    lens it was scored with, so its replay is the figure the search reports."""
    from camplan.core import usecases
    from camplan.core.plan import Plan
    from tests.simgame import SimMatch

    log = SimMatch(duration_s=20.0, seed=6).write(tmp_path / "m.log")
    wide, narrow = Optic(Lens(100.0, 80.0)), Optic(Lens(70.0, 55.0))
    sc = Scenario.from_preset("ssl-div-b", camera_height=4000)
    plan = Plan(sc, [[-2000.0, 0.0, 4000.0], [2000.0, 0.0, 4000.0]], optics=(wide, narrow))
    layout, choice, data = run(usecases.replay_objective_steps(plan, [log], 2, method, seed=3,
                                                             restarts=4))  # fmt: skip
    solved = usecases.solve(plan, 2, seed=3, restarts=4)
    res = solved.result
    assert len(res.candidate_optics) == len(res.candidates) == 4
    for k, (_, cams, _) in enumerate(res.candidates):
        lenses = sorted(o.lens.hfov_deg for o in res.candidate_optics[k])
        assert lenses == [70.0, 100.0]
        ranked = next(r for r in choice.ranked if r["restart"] == k)
        assert ranked["lost_share"] == replay(sc, cams, res.candidate_optics[k], data).lost_share
    assert sorted(o.lens.hfov_deg for o in layout.optics) == [70.0, 100.0]
    assert [o.lens.hfov_deg for o in layout.optics] == [o.lens.hfov_deg for o in choice.optics]
    assert usecases.replay(layout.plan, data).lost_share == choice.lost_share
    assert layout.value == pytest.approx(choice.value, rel=1e-9)


@pytest.mark.slow
def test_the_solvers_own_layout_is_ranked_too(tmp_path):
    """A narrow lens, so that the solver's compass polish moves its best off every
    restart's layout: that layout (what plain optimize writes) is ranked too, as restart
    None with its own E''', coverage holes and lost share, so the search never ends with
    more holes than the E''' result; every ranked value is E''' (mm), comparable with
    ``before``. With --snap the three keys of the solver's record are written as
    plain optimize writes them (active_constraints, violations, snapped)."""
    from camplan.core import usecases
    from camplan.core.plan import Plan
    from camplan.core.replay.search import _same_layout
    from tests.simgame import SimMatch

    log = SimMatch(duration_s=20.0, seed=6).write(tmp_path / "m.log")
    from camplan.core.plan import SolverOptions

    sc = Scenario.from_preset("ssl-div-b", camera_height=4000)
    narrow = Optic(Lens(70.0, 55.0))
    # (the sensors kept as given: a case where the polish moves the best off its restart)
    plan = Plan(sc, [[0.0, 0.0, 4000.0]] * 2, optics=(narrow, narrow),
                options=SolverOptions(keep_orientation=True))  # fmt: skip
    for method in ("compass", "descent"):
        layout, choice, data = run(usecases.replay_objective_steps(plan, [log], 2, method,
                                                                 seed=0, restarts=3))  # fmt: skip
        res = usecases.solve(plan, 2, seed=0, restarts=3).result
        assert res.polish.after < res.polish.before  # the polish moved it
        assert not any(_same_layout(c, res.cameras) for _, c, _ in res.candidates)
        own = [r for r in choice.ranked if r["restart"] is None]
        mine = [r for r in choice.ranked if r["restart"] == "plan"]  # the plan's own layout
        assert len(own) == 1 and len(mine) == 1 and len(choice.ranked) == 5
        assert own[0]["value"] == pytest.approx(res.value, rel=1e-12)
        assert own[0]["value"] == pytest.approx(choice.before["value"], rel=1e-12)
        assert own[0]["coverage_holes"] == choice.before["coverage_holes"]
        assert own[0]["lost_share"] == choice.before["lost_share"]
        assert choice.ranked[0]["coverage_holes"] <= choice.before["coverage_holes"]
        assert len(layout.report.holes) <= choice.before["coverage_holes"]
        for r in choice.ranked:
            if isinstance(r["restart"], int):
                cams = res.candidates[r["restart"]][1]
                want = usecases.score(plan.replace(cameras=cams)).value
                assert r["value"] == pytest.approx(want, rel=1e-9)
    assert "active_constraints" not in layout.solver  # nothing binds, no grid: as optimize
    code, out, err = cli("optimize", "--preset", "ssl-div-b", "--cameras", "2", "--restarts",
                         "2", "--snap", "300", "--replay-log", str(log), "--json")  # fmt: skip
    assert code == 0, err
    solver = json.loads(out)["solver"]
    assert solver["active_constraints"] == [] and solver["violations"] == []
    assert solver["snapped"]["grid_mm"] == 300.0
    assert {"objective_before", "objective_after"} <= set(solver["snapped"])
    assert "after ranking 2 restart layouts" in err


def test_a_log_that_cannot_be_replayed_is_refused_before_the_solve(tmp_path):
    """optimize --replay-log with a missing file, a folder, an empty file, a text file or
    a log with nothing after its header: one line naming the log, exit 2, before any
    restart is solved; the window's use case refuses it before solving too."""
    from camplan.core import usecases
    from camplan.core.logs.reader import LogError
    from camplan.core.plan import Plan
    from tests.simgame import SimMatch

    good = SimMatch(duration_s=3.0, seed=1).write(tmp_path / "good.log")
    (tmp_path / "empty.log").write_bytes(b"")
    (tmp_path / "text.log").write_text("not a log, just text" * 3)
    (tmp_path / "header.log").write_bytes(good.read_bytes()[:16])
    (tmp_path / "folder.log").mkdir()
    cases = {
        "missing.log": "no such file",
        "folder.log": "folder",
        "empty.log": "empty file",
        "text.log": "not an SSL log",
        "header.log": "no readable message to replay",
    }
    for name, why in cases.items():
        bad = str(tmp_path / name)
        code, out, err = cli("optimize", "--preset", "f180-2006", "--cameras", "2",
                             "--restarts", "2", "--replay-log",
                             str(good), "--replay-log", bad)  # fmt: skip
        assert code == 2 and out == "", (name, err)
        assert name in err and why in err, (name, err)
        assert "restart" not in err and "Traceback" not in err, (name, err)
        gen = usecases.replay_objective_steps(Plan(Scenario.from_preset("ssl-div-b")),
                                              [good, bad], 2)  # fmt: skip
        with pytest.raises(LogError, match=why):
            next(gen)  # nothing solved first


@pytest.mark.slow
def test_a_log_of_another_field_size_is_warned_of(tmp_path):
    """A simulated Division A match replayed on a Division B plan (its geometry packets
    say 12000 x 9000 mm): a warning names the log and both sizes, for camplan replay,
    optimize --replay-log (kept in solver.replay.warnings) and the core's reader; a
    Division B match on the same plan has none."""
    from camplan.core.model.field import preset
    from tests.simgame import MatchParams, SimMatch

    div_a = MatchParams(field_length=12000.0, field_width=9000.0, robots_per_team=11)
    a = SimMatch(duration_s=5.0, seed=1, params=div_a).write(tmp_path / "a.log")
    b = SimMatch(duration_s=5.0, seed=1).write(tmp_path / "b.log")
    want = (f"{a}: the log's field differs from ssl-div-b (the plan's): field_length 12000 mm "
            "in the log, length 9000 mm in ssl-div-b; field_width 9000 mm in the log, width "
            "6000 mm in ssl-div-b")  # fmt: skip
    data = run(replay_steps([a, b], field=preset("ssl-div-b")))
    assert [w for w in data.warnings if "field" in w] == [want]
    assert not any("field" in w for w in run(replay_steps([a], field=preset("ssl-div-a"))).warnings)
    assert not any("field" in w for w in run(replay_steps([a])).warnings)  # no field: no check
    code, out, err = cli("optimize", "--preset", "ssl-div-b", "--cameras", "2", "--restarts",
                         "2", "--replay-log", str(a), "--json", "--quiet")  # fmt: skip
    assert code == 0, err
    assert want in json.loads(out)["solver"]["replay"]["warnings"]
    assert f"camplan: warning: {want}" in err
    plan = tmp_path / "plan.json"
    assert cli("optimize", "--preset", "ssl-div-b", "--cameras", "2", "--restarts", "1",
               "--quiet", "--out", str(plan))[0] == 0  # fmt: skip
    code, out, err = cli("replay", str(plan), "--log", str(a), "--log", str(b), "--quiet")
    assert code == 0, err
    assert f"camplan: warning: {want}" in err and f"{b}: the log's field" not in err


def test_an_interrupted_solve_says_the_replay_was_skipped(tmp_path, monkeypatch):
    """Ctrl-C during the E''' restarts: the best E''' layout is written (exit 130) and the
    command says the logs were not replayed; no solver.replay is claimed."""
    import camplan.core.cli.commands as commands
    from tests.simgame import SimMatch

    log = SimMatch(duration_s=5.0, seed=4).write(tmp_path / "m.log")
    real = commands._drive

    def interrupted(gen, on_progress, cancel):
        import signal

        return real(gen, on_progress, cancel)[0], signal.SIGINT  # the signal that stopped it

    monkeypatch.setattr(commands, "_drive", interrupted)
    out_path = tmp_path / "l.json"
    code, out, err = cli("optimize", "--preset", "f180-2006", "--cameras", "1", "--restarts", "1",
                         "--replay-log",
                         str(log), "--out", str(out_path))  # fmt: skip
    assert code == 130
    assert "replay: skipped (interrupted during the E''' restarts; logs not read)" in err
    assert "replay" not in json.loads(out_path.read_text())["solver"]


def test_the_search_on_the_grid_ends_where_no_grid_step_helps(match_data):
    """--snap after the search: the snapped layout is searched on the grid (one grid step
    per coordinate, either way), so that no single step lowers the lost share any more
    (when it ended before its budget), and the share is never above the snapped one: the
    shares of the samples searched (mirrored); the result's share is of the log itself."""
    from camplan.core.model.constraints import Constraints
    from camplan.core.replay import GRID_MAX_EVALS, mirrored

    srch = mirrored(match_data)

    sc = Scenario.from_preset("ssl-div-b", camera_height=4000)
    res = optimize(sc, 2, restarts=3, seed=2)
    cons = Constraints(snap=250.0)
    searched = []
    checked = 0
    for method in ("compass", "descent"):
        seen: list = []
        got = rank_and_polish(sc, res, match_data, constraints=cons, polish=method,
                              max_evals=40, on_stage=seen.append)  # fmt: skip
        assert np.allclose(got.cameras[:, :2] / 250.0, np.round(got.cameras[:, :2] / 250.0))
        assert got.lost_share == replay(sc, got.cameras, None, match_data).lost_share
        grid = got.polish.grid_search
        grid = None if grid is None else grid.to_dict()
        if grid is None:  # the search ended on the grid: nothing to take back
            continue
        after = got.polish.searched.lost_share_after
        assert grid["lost_share_after"] == after <= grid["lost_share_snapped"]
        told = seen[-1]  # the last stage reported: the search on the grid
        assert isinstance(told, GridSearched) and told.grid_mm == 250.0
        assert {k: getattr(told, k) for k in grid} == grid
        assert replay(sc, told.cameras, None, srch).lost_share == after
        assert replay(sc, told.cameras, None, match_data).lost_share == got.lost_share
        searched.append(grid["lost_share_after"] < grid["lost_share_snapped"])
        if grid["evaluations"] < GRID_MAX_EVALS:
            checked += 1  # the search ended because no step helps: check every step
            for i in range(len(got.cameras)):
                for axis in (0, 1):
                    for step in (-250.0, 250.0):
                        moved = got.cameras.copy()
                        moved[i, axis] += step
                        near = replay(sc, moved, None, srch).lost_share
                        assert near >= after, (method, i, axis, step)
    assert any(searched)  # here the descent's snapped layout gains from the grid search
    assert checked >= 1  # and the neighbours of at least one end were checked


@pytest.mark.slow
@pytest.mark.parametrize("method", ["compass", "descent"])
def test_the_replay_objective_keeps_to_the_mounting_grid(tmp_path, method):
    """--snap: the replay-optimised cameras are on the grid too (the searches move them
    off it), in the solver's order, and the lost share written is the replay of the
    snapped cameras."""
    from camplan.core.logs.options import OccupancyOptions
    from tests.simgame import SimMatch

    log = SimMatch(duration_s=20.0, seed=6).write(tmp_path / "m.log")
    code, out, err = cli("optimize", "--preset", "ssl-div-b", "--cameras", "2", "--restarts",
                         "3", "--snap", "250", "--replay-log", str(log), "--replay-method",
                         method, "--json")  # fmt: skip
    assert code == 0, err
    doc = json.loads(out)
    cams = np.array([[c["x"], c["y"], c["z"]] for c in doc["cameras"]])
    assert np.allclose(cams[:, :2] / 250.0, np.round(cams[:, :2] / 250.0))
    assert list(np.lexsort((cams[:, 1], cams[:, 0]))) == [0, 1]
    data = run(replay_steps([log], OccupancyOptions(rate_hz=60.0)))
    sc = Scenario.from_preset("ssl-div-b")
    info = doc["solver"]["replay"]
    # the preset's catalogue lens, with its distortion (a k < 0 shrinks its view a little)
    optics = [Optic(Lens.from_dict(c["lens"]), Orientation(**c["orientation"]))
              for c in doc["cameras"]]  # fmt: skip
    assert optics[0].lens.distortion == pytest.approx(-0.0045)
    assert replay(sc, cams, optics, data).lost_share == pytest.approx(info["lost_share"])
    assert doc["feasible"] is True and doc["solver"]["snapped"]["grid_mm"] == 250.0
    assert doc["solver"]["violations"] == [] and "active_constraints" in doc["solver"]
    assert info["polish"]["snapped_mm"] == 250.0  # the search had left the grid
    assert info["polish"]["lost_share_after"] == info["lost_share"]
    assert info["mirrored"] is True and info["polish"]["mirrored"] is True  # the default
    grid = info["polish"]["grid_search"]  # then searched on the grid, never worse
    assert 0 < grid["evaluations"] <= 60
    searched = info["polish"]["searched"]["lost_share_after"]  # of the mirrored samples
    assert grid["lost_share_after"] == searched <= grid["lost_share_snapped"]
    n = grid["evaluations"]
    assert (
        f"replay grid: {100 * grid['lost_share_snapped']:.2f} % lost once snapped to the "
        f"250 mm grid, {100 * grid['lost_share_after']:.2f} % after {n} replays on it"
    ) in err
    assert f", then {n} replays on the 250 mm grid" in err


def _samples(data, idx):
    """The samples ``idx`` of ``data`` (a ReplayData of them)."""
    import dataclasses

    return dataclasses.replace(
        data, t_s=data.t_s[idx], log=data.log[idx], running=data.running[idx],
        ball=np.ascontiguousarray(data.ball[idx]), ball_ok=data.ball_ok[idx],
        robots=np.ascontiguousarray(data.robots[idx]), nrob=data.nrob[idx],
    )  # fmt: skip


def test_mirrored_samples_are_the_fields_four_symmetries(match_data):
    """mirrored deals the samples in turn (``block`` at a time) to the field's four mirror
    images: the ball's and robots' positions mirrored, the robots' orientations turned
    to match (their flat fronts mirrored), the rest as it is. A layout that the four
    mirrors leave as it is loses the same samples on them as on the log; one camera loses
    on them what the mirrored cameras lose, each on the samples dealt to its mirror."""
    from camplan.core.replay import MIRRORS, mirrored

    sc = Scenario.from_preset("ssl-div-b", camera_height=4000)
    d = match_data
    for block in (1, 4):
        m = mirrored(d, block)
        which = (np.arange(d.samples) // block) % 4
        assert m.samples == d.samples and np.bincount(which).min() >= d.samples // 4 - block
        for k, (sx, sy) in enumerate(MIRRORS):
            s = which == k
            np.testing.assert_array_equal(m.ball[s], d.ball[s] * [sx, sy])
            np.testing.assert_array_equal(m.robots[s][..., 0], d.robots[s][..., 0] * sx)
            np.testing.assert_array_equal(m.robots[s][..., 1], d.robots[s][..., 1] * sy)
            th, mt = d.robots[s][..., 3], m.robots[s][..., 3]
            ok = ~np.isnan(th)
            assert ok.any() and np.isnan(mt[~ok]).all()
            np.testing.assert_allclose(np.cos(mt[ok]), sx * np.cos(th[ok]), atol=1e-6)
            np.testing.assert_allclose(np.sin(mt[ok]), sy * np.sin(th[ok]), atol=1e-6)
        for key in ("t_s", "log", "running", "ball_ok", "nrob"):
            np.testing.assert_array_equal(getattr(m, key), getattr(d, key))
        np.testing.assert_array_equal(m.robots[..., 2], d.robots[..., 2])  # heights
        np.testing.assert_array_equal(m.robots[..., 4], d.robots[..., 4])  # colours
    # four cameras the mirrors leave as they are: the same samples lost, the same in robots
    four = np.array([[sx * 2000.0, sy * 1500.0, 4000.0] for sx, sy in MIRRORS])
    a, b = replay(sc, four, None, d), replay(sc, four, None, mirrored(d))
    assert a.lost_samples == b.lost_samples > 0 and a.counted_samples == b.counted_samples
    assert a.ball_in_robot_share == b.ball_in_robot_share
    # one camera off the centre: on each mirror's samples it is the mirrored camera
    cam = np.array([[1800.0, 1200.0, 3000.0]])
    which = np.arange(d.samples) % 4
    m = mirrored(d)
    for k, (sx, sy) in enumerate(MIRRORS):
        idx = np.flatnonzero(which == k)
        seen_m = replay(sc, cam, None, _samples(m, idx))
        seen_d = replay(sc, cam * [sx, sy, 1.0], None, _samples(d, idx))
        assert seen_m.lost_samples == seen_d.lost_samples
        assert seen_m.counted_samples == seen_d.counted_samples


def test_the_searches_search_on_mirrored_samples_and_report_the_logs_own(match_data, monkeypatch):
    """By default the polish (compass or descent) searches on the mirrored samples: the
    ranking and the result's shares are the log's own, the stages' and the record's
    "searched" shares are the mirrored samples' (the descent fits on the thinned samples
    mirrored in turn); mirror=False searches on the log as it is."""
    import camplan.core.replay as rp

    sc = Scenario.from_preset("ssl-div-b", camera_height=4000)
    res = optimize(sc, 2, restarts=4, seed=1)
    srch = rp.mirrored(match_data)
    seen: list = []
    got = rank_and_polish(sc, res, match_data, max_evals=40, on_stage=seen.append)
    rec = got.polish
    assert rec.mirrored is True
    ranked_best = res.candidates[got.ranked[0]["restart"]][1]
    assert got.ranked[0]["lost_share"] == replay(sc, ranked_best, None, match_data).lost_share
    assert rec.lost_share_before == got.ranked[0]["lost_share"]
    assert rec.searched.lost_share_before == replay(sc, ranked_best, None, srch).lost_share
    assert rec.lost_share_after == got.lost_share
    assert got.lost_share == replay(sc, got.cameras, None, match_data).lost_share
    passes = [p for p in seen if isinstance(p, CompassPass)]
    for p in passes:
        assert p.lost_share == replay(sc, p.cameras, None, srch).lost_share
    assert passes[-1].lost_share == rec.searched.lost_share_after
    assert rec.searched.lost_share_after <= rec.searched.lost_share_before
    plain = rank_and_polish(sc, res, match_data, max_evals=40, mirror=False)
    assert plain.polish.mirrored is False and plain.polish.searched is None
    assert plain.polish.lost_share_after == plain.lost_share
    # the descent: fitted on the 15 Hz samples mirrored in turn, judged on all mirrored
    fitted = []
    real = rp.smoothed_lost

    def spy(sc_, cams, optics, data, width, shape=None, counted=None, want_grad=True):
        fitted.append(data.ball.copy())
        return real(sc_, cams, optics, data, width, shape, counted, want_grad)

    monkeypatch.setattr(rp.smooth, "smoothed_lost", spy)
    stages: list = []
    start = res.cameras
    r = rp.optimize_loss(sc, start, match_data, widths=(100.0, 25.0), on_stage=stages.append)
    assert r.mirrored is True and r.every == 4
    want = rp.mirrored(rp.thinned(match_data, 15.0)[0]).ball
    assert fitted and all(np.array_equal(b, want, equal_nan=True) for b in fitted)
    judged = rp.mirrored(match_data, 4)
    for st in stages:
        assert st.exact == replay(sc, st.cameras, None, judged).lost_share
    assert r.before == replay(sc, start, None, judged).lost_share
    assert r.lost_share == replay(sc, r.cameras, None, judged).lost_share


@pytest.mark.slow
def test_the_command_line_turns_the_mirrored_search_off(tmp_path):
    """--replay-mirror off: the search on the log as it is (recorded); on (the default)
    the summary says the samples were mirrored and what was lost there; without
    --replay-log it is a usage error."""
    from tests.simgame import SimMatch

    log = SimMatch(duration_s=10.0, seed=4).write(tmp_path / "m.log")
    docs = {}
    for how in ("on", "off", None):
        args = ["optimize", "--preset", "ssl-div-b", "--cameras", "2", "--restarts", "2",
                "--replay-log", str(log), "--json"]  # fmt: skip
        args += ["--replay-mirror", how] if how else []
        code, out, err = cli(*args)
        assert code == 0, err
        docs[how] = (json.loads(out)["solver"]["replay"], err)
    on, off = docs["on"][0], docs["off"][0]
    assert docs[None][0]["polish"]["searched"] == on["polish"]["searched"]  # on by default
    assert on["mirrored"] is True and on["polish"]["mirrored"] is True
    assert off["mirrored"] is False and off["polish"]["mirrored"] is False
    assert "searched" not in off["polish"]
    there = 100 * on["polish"]["searched"]["lost_share_after"]
    assert f"searched with the samples mirrored ({there:.2f} % lost there)" in docs["on"][1]
    assert "the search goes on with the samples mirrored" in docs["on"][1]
    assert "mirrored" not in docs["off"][1]
    code, out, err = cli(
        "optimize", "--preset", "f180-2006", "--cameras", "1", "--replay-mirror", "off", "--quiet"
    )
    assert code == 2 and "--replay-mirror needs --replay-log" in err and out == ""


@pytest.mark.slow
def test_the_plans_layout_is_ranked_and_a_layout_that_replays_worse_is_said(tmp_path):
    """The ranking holds the plan's layout as the user has it; searched
    without mirroring, the choice never replays worse than it; when it does (the plan's
    layout breaks a mounting constraint, so it cannot be ranked), the choice says both
    figures and why, the command line says it even with --quiet, and the JSON records it."""
    from camplan.core import usecases
    from camplan.core.app.narration import current_words
    from camplan.core.model.constraints import Constraints, Truss
    from camplan.core.plan import Plan
    from tests.simgame import SimMatch

    log = SimMatch(duration_s=20.0, seed=6).write(tmp_path / "m.log")
    sc = Scenario.from_preset("ssl-div-b", camera_height=4000, grid_step=200)
    o = Optic(Lens(90.0, 70.0))
    plan = Plan(sc, [[0.0, 0.0, 4000.0]] * 2, optics=(o, o))
    lay, first, _ = run(usecases.replay_objective_steps(plan, [log], 2, "compass", seed=0,
                                                        restarts=3, mirror=False))  # fmt: skip
    assert first.current["ranked"] and not first.worse_than_current
    good = lay.plan
    again_lay, again, data = run(usecases.replay_objective_steps(
        good, [log], 2, "compass", seed=1, restarts=2, mirror=False))  # fmt: skip
    mine = [r for r in again.ranked if r["restart"] == "plan"]
    assert len(mine) == 1 and mine[0]["lost_share"] == pytest.approx(first.lost_share)
    assert again.current["lost_share"] == pytest.approx(replay(sc, good.cameras, list(good.optics),
                                                               data).lost_share)  # fmt: skip
    assert (len(again_lay.report.holes), again.lost_share) <= (
        again.current["coverage_holes"], again.current["lost_share"])  # fmt: skip
    assert not again.worse_than_current and current_words(again) == ""
    # a truss the plan's layout is not on: it is not ranked, and the choice replays worse
    on_truss = good.replace(constraints=Constraints(trusses=[Truss(-4500, 2800, 4500, 2800)]))
    _, worse, _ = run(usecases.replay_objective_steps(on_truss, [log], 2, "compass", seed=1,
                                                      restarts=2))  # fmt: skip
    cur = worse.current
    assert not cur["ranked"] and "breaks a mounting constraint" in cur["why_not_ranked"]
    assert worse.worse_than_current and cur["lost_share"] < worse.lost_share
    words = current_words(worse)
    assert (
        f"{100 * worse.lost_share:.2f} %" in words and f"{100 * cur['lost_share']:.2f} %" in words
    )
    assert "the current layout was not ranked: it breaks a mounting constraint" in words
    path = tmp_path / "truss.json"
    usecases.score(on_truss).save(path)
    code, out, err = cli("optimize", "--plan", str(path), "--restarts", "2", "--seed", "1",
                         "--replay-log", str(log), "--quiet", "--json")  # fmt: skip
    assert code == 3 and "camplan: COVERAGE NOT MET" in err, err  # the layout chosen has holes
    assert "camplan: REPLAYS WORSE THAN THE PLAN'S LAYOUT: the layout chosen loses" in err
    rec = json.loads(out)["solver"]["replay"]["current"]
    assert rec["worse"] is True and rec["ranked"] is False


def test_the_one_smooth_step_against_the_numpy_quintic():
    """One smooth step (the kernels'), used by the replay's smoothed view edge
    too; checked against the quintic written out in NumPy."""

    from camplan.core.kernels import smooth as smooth_kernels
    from camplan.core.replay.smooth import _smoothstep_array

    z = np.concatenate([np.linspace(-1.5, 1.5, 301), [-1.0, 1.0, 0.0, -1e-12, 1e-12]])
    u = np.clip(0.5 * (z + 1.0), 0.0, 1.0)
    want = 6 * u**5 - 15 * u**4 + 10 * u**3
    dwant = 30 * (u**4 - 2 * u**3 + u**2) / 2  # d/dz = d/du * 1/2
    got, dgot = smooth_kernels.smoothstep_many(z)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-14)
    np.testing.assert_allclose(dgot, dwant, rtol=0, atol=1e-13)
    assert got[z <= -1].max() == 0.0 and got[z >= 1].min() == 1.0
    grid = z[:300].reshape(3, 100)  # any shape, as the replay calls it
    s, ds = _smoothstep_array(grid)
    assert s.shape == grid.shape and np.array_equal(s.ravel(), got[:300])
    assert np.array_equal(ds.ravel(), dgot[:300])


def test_every_replayed_layouts_field_is_compared_with_the_logs(tmp_path, sim):
    """The simulated log is on the F180 field: a Division A layout replayed beside an F180
    one is warned of, whichever comes first, once."""
    small, big = tmp_path / "f180.json", tmp_path / "diva.json"
    for path, preset in ((small, "f180-2006"), (big, "ssl-div-a")):
        code, _, err = cli("optimize", "--preset", preset, "--camera", "none", "--cameras", "1",
                           "--fix", "0,0", "--out", str(path), "--quiet")  # fmt: skip
        assert code == 0, err
    for order in ((small, big), (big, small)):
        code, out, err = cli("replay", *map(str, order), "--log", str(sim), "--json", "--quiet")
        assert code == 0, err
        said = [w for w in json.loads(out)["warnings"] if "the log's field differs" in w]
        assert len(said) == 1 and "differs from ssl-div-a (a replayed layout's)" in said[0]
    code, out, err = cli("replay", str(small), "--log", str(sim), "--json", "--quiet")
    assert not [w for w in json.loads(out)["warnings"] if "the log's field differs" in w]


def test_the_replay_picture_says_what_the_layout_does_not_meet(tmp_path, sim, monkeypatch):
    """`replay --png` of a layout that leaves part of the field unseen and breaks a
    mounting constraint: the picture says both, in the words of the text report."""
    from camplan.core.cli import commands
    from camplan.core.io.layout import Layout

    bad = tmp_path / "bad.json"
    code, _, err = cli("optimize", "--preset", "f180-2006", "--cameras", "2", "--restarts", "2",
                       "--grid-step", "100", "--height", "2500", "--camera", "1/3in-780x580-f3.5",
                       "--region", "-500,-500,500,500", "--min-spacing", "2000",
                       "--allow-violations", "--out", str(bad), "--quiet")  # fmt: skip
    assert code == 3, err
    lay = Layout.load(bad)
    assert not lay.headline.met and lay.violations
    drawn = []
    real = commands._picture_png

    def keep(args, err, pic):
        drawn.append(pic)
        return real(args, err, pic)

    monkeypatch.setattr(commands, "_picture_png", keep)
    png = tmp_path / "loss.png"
    code, _, err = cli("replay", str(bad), "--log", str(sim), "--png", str(png), "--quiet")
    assert code == 3, err
    assert png.read_bytes()[:4] == b"\x89PNG"
    want = [lay.headline.lines()[1]] + [f"NOT MET: {v}" for v in lay.violations]
    assert drawn[0].warning.splitlines() == want
