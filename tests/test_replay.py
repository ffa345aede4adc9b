"""Replaying logged games against layouts."""

import json

import numpy as np
import pytest

from camplan.core import Scenario
from camplan.core.camera import Lens
from camplan.core.replay import ReplayData, rank_and_polish, replay, replay_steps, seen_matrix
from camplan.core.solver import optimize, run
from camplan.core.views import Optic
from tests.reference import replay_seen_reference
from tests.simgame import SimGame
from tests.test_cli import run as cli


def _data(ball, robots, running=None):
    S = len(ball)
    R = max(1, max(len(r) for r in robots))
    arr = np.full((S, R, 3), np.nan)
    n = np.zeros(S, np.int64)
    for s, r in enumerate(robots):
        if r:
            arr[s, : len(r)] = r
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
    from camplan.core.camera import DOWN, sees

    in_view = np.column_stack([sees(c, lens, DOWN, ball, sc.model.r_B) for c in cams])
    want = replay_seen_reference(
        cams, in_view, d.ball, d.ball_ok, d.robots, d.nrob, sc.model.r_R, sc.model.r_B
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
    code, out, err = cli("optimize", "--cameras", "1", "--fix", "0,0", "--out", str(lay), "--quiet")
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


def test_second_objective_ranks_and_polishes(sim):
    sc = Scenario.from_preset("f180-2006", grid_step=100)
    data = run(replay_steps([sim]))
    res = optimize(sc, 1, restarts=6, seed=2)
    choice = rank_and_polish(sc, res, data, max_evals=60)
    assert len(choice.ranked) == 6
    shares = [c["lost_share"] for c in choice.ranked]
    assert shares == sorted(shares)
    assert choice.lost_share <= shares[0] <= choice.before["lost_share"] + 1e-12
    assert choice.polish["evaluations"] <= 60
    r = replay(sc, choice.cameras, None, data)
    assert r.lost_share == pytest.approx(choice.lost_share)
    code, out, err = cli(
        "optimize",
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


def test_replay_takes_several_logs_after_one_flag(tmp_path, sim):
    lay = tmp_path / "l.json"
    assert cli("optimize", "--cameras", "1", "--fix", "0,0", "--out", str(lay), "--quiet")[0] == 0
    one = json.loads(cli("replay", str(lay), "--log", str(sim), "--json", "--quiet")[1])
    code, out, err = cli("replay", str(lay), "--log", str(sim), str(sim), "--json", "--quiet")
    assert code == 0, err
    two = json.loads(out)
    assert len(two["logs"]) == 2 and two["counted_samples"] == 2 * one["counted_samples"]
    assert two["layouts"][0]["lost_share"] == pytest.approx(one["layouts"][0]["lost_share"])
    assert two["layouts"][0]["lost_intervals"] == 2 * one["layouts"][0]["lost_intervals"]
