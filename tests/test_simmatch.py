"""The plausible simulated match (tests/simgame.py, SimMatch) behaves as its
docstring says, and its log reads as a match."""

import math

import numpy as np
import pytest

from camplan.core import Scenario
from camplan.core.replay import RobotShape, in_robot, replay, replay_steps
from camplan.core.solver import run
from tests.simgame import BLUE, YELLOW, SimMatch


@pytest.fixture(scope="module")
def match(tmp_path_factory):
    m = SimMatch(duration_s=40.0, seed=3)
    path = m.write(tmp_path_factory.mktemp("match") / "match.log")
    return m, path


@pytest.mark.slow
def test_the_ball_never_overlaps_a_robot(match):
    m, _ = match
    gaps = [
        min(m._gap(np.array([bx, by]), robots[c, k, :2], robots[c, k, 2])[0]
            for c in (YELLOW, BLUE) for k in range(m.p.robots_per_team))
        for (_, robots), (_, bx, by, _, _) in zip(m.robot_log, m.truth)
    ]  # fmt: skip
    assert min(gaps) >= m.p.r_ball - 1e-6


def test_robots_dribble_for_seconds_facing_where_they_go(match):
    m, _ = match
    runs, cur, holder = [], 0, None
    for _, _, _, state, h in m.truth:
        if state == "dribbled" and h == holder:
            cur += 1
        else:
            if cur:
                runs.append(cur * m.p.dt)
            cur, holder = (1, h) if state == "dribbled" else (0, None)
    assert len(runs) >= 5
    assert np.median(runs) >= 0.8 and max(runs) <= m.p.dribble_s[1] + 0.1
    share = np.mean([s == "dribbled" for *_, s, _ in m.truth])
    assert 0.2 < share < 0.8
    # the dribbler faces the way it goes (when it moves)
    aligned = []
    for (_, r0), (_, r1), (_, _, _, s, h) in zip(m.robot_log, m.robot_log[1:], m.truth):
        if s == "dribbled":
            c, k = h
            v = r1[c, k, :2] - r0[c, k, :2]
            if np.hypot(*v) / m.p.dt > 300:
                o = r1[c, k, 2]
                aligned.append(math.cos(math.atan2(v[1], v[0]) - o) > 0.9)
    assert np.mean(aligned) > 0.9


def test_passes_and_shots_travel_at_plausible_speeds_and_keepers_guard(match):
    m, _ = match
    speeds = []
    for a, b in zip(m.truth, m.truth[1:]):
        v = math.hypot(b[1] - a[1], b[2] - a[2]) / m.p.dt
        if a[3] == b[3] == "free" and v < 20_000:  # not a reset to the centre after a goal
            speeds.append(v)
    speeds = np.array(speeds)
    assert speeds.max() <= 6500.0 + 1.0  # the rules' kick limit
    assert np.percentile(speeds, 90) > 1500.0  # passes and shots do happen
    hl = m.p.field_length / 2
    for _, robots in m.robot_log[::30]:
        assert abs(robots[YELLOW, 0, 0] + hl) < 600 and abs(robots[BLUE, 0, 0] - hl) < 600
        assert abs(robots[YELLOW, 0, 1]) <= m.p.goal_width / 2 + 300


def test_the_match_log_replays_with_almost_no_ball_inside_a_robot(match):
    """The ball at a dribbler's front is outside the robot's cut disc: the in-robot share
    the replay counts apart stays small (vision noise and the robots' and ball's reports
    coming from different frames), unlike a ball that wanders through robots."""
    _, path = match
    sc = Scenario.from_preset("ssl-div-b")
    data = run(replay_steps([path]))
    inside = in_robot(sc, data, RobotShape())
    known = data.running & data.ball_ok
    assert known.mean() > 0.9
    assert inside[known].mean() < 0.02
    r = replay(sc, [[-2250.0, 0.0, 4000.0], [2250.0, 0.0, 4000.0]], None, data)
    assert 0.0 < r.lost_share < 0.2
    assert data.robots[..., 3][~np.isnan(data.robots[..., 0])].size > 0
    assert not np.all(np.isnan(data.robots[..., 3]))  # orientations come through
