"""The exact replay: at every sample time, which cameras see the ball (in view, and no
robot in the way), the lost share, lost intervals and dropouts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from camplan.core.errors import ParameterError
from camplan.core.kernels import replay as replay_kernels
from camplan.core.kernels.convention import Robots
from camplan.core.logs.referee import BLUE, YELLOW, no_running_time
from camplan.core.model.scenario import Scenario
from camplan.core.replay.data import ReplayData
from camplan.core.vision.views import camera_inputs

#: Distance (mm) from a robot's centre to its flat front (the dribbler), the default of
#: TIGERs Mannheim's Sumatra (``center2DribblerDistDefault = 75``, botRadius 90).
FRONT_MM = 75.0


#: Lost intervals at least this long are dropouts (RoboCup-SSL/ssl-rules pull request 8).
DROPOUT_S = 0.2


#: The replay's default sampling rate (Hz): vision's usual frame rate, fine enough that a
#: 0.2 s dropout spans 12 samples (the replay command and the window use it).
REPLAY_RATE_HZ = 60.0


#: The farthest a robot's flat front can be from its centre (mm): the rules' robots are
#: 180 mm across; a front beyond this cuts nothing.
MAX_FRONT_MM = 500.0


@dataclass(frozen=True)
class RobotShape:
    """How robots are modelled in a replay: the flat front at ``front_mm`` from the centre
    (turned by the robot's logged orientation), and the height of each team's robots
    when the log gives none (by colour: ``{"yellow": mm, "blue": mm}``; else z_R)."""

    front_mm: float = FRONT_MM
    heights: tuple = ()  # ((colour index, mm), ...)

    @classmethod
    def of(cls, front_mm: float | None = None, heights: dict | None = None) -> RobotShape:
        front = FRONT_MM if front_mm is None else float(front_mm)
        if not (np.isfinite(front) and 0 < front <= MAX_FRONT_MM):
            raise ParameterError(
                "front-mm",
                f"must be a distance from the robot's centre in mm, above 0 and at "
                f"most {MAX_FRONT_MM:g} (a robot is 180 mm across), got {front_mm}",
            )
        out = []
        for name, mm in (heights or {}).items():
            key = str(name).lower()
            if key not in ("yellow", "blue"):
                raise ParameterError("robot-height", f"{name!r}: give yellow=MM or blue=MM")
            mm = float(mm)
            if not (np.isfinite(mm) and 0 < mm <= 1000):
                raise ParameterError(
                    "robot-height", f"{name}={mm:g}: a height in mm above 0, at most 1000"
                )
            out.append((YELLOW if key == "yellow" else BLUE, mm))
        return cls(front, tuple(out))

    def to_dict(self) -> dict:
        names = {YELLOW: "yellow", BLUE: "blue"}
        return {"front_mm": self.front_mm, "heights_mm": {names[c]: h for c, h in self.heights}}


def robot_array(sc: Scenario, data: ReplayData, shape: RobotShape) -> np.ndarray:
    """(S, R, 4) x, y, height, orientation for the kernels: a robot's height is the log's,
    else its team's setting, else z_R; rows past nrob stay NaN in x and y (never read)."""
    r = data.robots
    out = np.empty(r.shape[:2] + (4,), dtype=np.float32)  # compact: 16 bytes per robot
    out[..., 0:2] = r[..., 0:2]
    h = r[..., 2].copy()
    missing = np.isnan(h)
    colour = r[..., 4]
    for c, mm in shape.heights:
        sel = missing & (colour == c)
        h[sel] = mm
    h[np.isnan(h)] = sc.model.z_R
    out[..., 2] = h
    out[..., 3] = r[..., 3]
    return np.ascontiguousarray(out)


def team_heights(sc: Scenario, shape: RobotShape) -> np.ndarray:
    """(2,) the height of a robot whose log gives none, per colour: the team's setting,
    else z_R."""
    h = np.full(2, float(sc.model.z_R))
    for c, mm in shape.heights:
        h[c] = mm
    return h


def in_robot(sc: Scenario, data: ReplayData, shape: RobotShape | None = None) -> np.ndarray:
    """(S,) bool: the ball's centre lies inside a robot's footprint (cut by its front): a
    sample no camera layout can do anything about (a simulation artefact, or a ball held
    in a dribbler that the shape does not model)."""
    shape = shape or RobotShape()
    out = np.zeros(data.samples, np.bool_)
    replay_kernels.ball_in_robot(
        np.ascontiguousarray(data.ball),
        data.ball_ok,
        np.ascontiguousarray(data.robots),
        data.nrob,
        sc.model.r_R,
        shape.front_mm,
        out,
    )
    return out


def seen_matrix(
    sc: Scenario, cameras, optics, data: ReplayData, shape: RobotShape | None = None
) -> np.ndarray:
    """(S, N) bool: which camera sees the ball at each sample."""
    shape = shape or RobotShape()
    cams, _, cols, views = camera_inputs(sc, cameras, optics)
    out = np.zeros((len(cams), data.samples), np.bool_)
    robots = np.ascontiguousarray(data.robots)  # as read: no copy per layout
    crowd = Robots(robots, data.nrob, sc.model.r_R, shape.front_mm, team_heights(sc, shape))
    replay_kernels.replay_seen(cols, views, np.ascontiguousarray(data.ball), data.ball_ok, crowd,
                               sc.model.r_B, out)  # fmt: skip
    return out.T


@dataclass
class ReplayResult:
    name: str
    lost_share: float  # of the counted samples: running, ball known, not inside a robot
    lost_samples: int
    counted_samples: int
    lost_intervals: int
    longest_lost_s: float
    camera_shares: list  # per camera: share of counted samples in which it saw the ball
    ids: list
    loss_map: np.ndarray  # (nx, ny) lost samples per raster cell of the ball's position
    ball_in_robot_share: float = 0.0  # of the running samples with a known ball
    dropouts: int = 0  # lost intervals of at least dropout_s
    dropouts_per_minute: float = 0.0  # per minute of running time
    dropout_s: float = DROPOUT_S
    running_s: float = 0.0
    # when no sample counted: why, in words ("" otherwise); lost_share is then no figure
    uncounted: str = ""

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            # 0 of 0 is not 0 %: no figure when nothing counted, and why
            "lost_share": self.lost_share if self.counted_samples else None,
            **({"not_counted_because": self.uncounted} if not self.counted_samples else {}),
            "lost_samples": self.lost_samples,
            "counted_samples": self.counted_samples,
            "ball_in_robot_share": self.ball_in_robot_share,
            "lost_intervals": self.lost_intervals,
            "longest_lost_s": self.longest_lost_s,
            "dropouts": self.dropouts,
            "dropouts_per_minute": self.dropouts_per_minute,
            "dropout_s": self.dropout_s,
            "running_s": self.running_s,
            "cameras": [
                {"id": i, "share": round(float(s), 6)} for i, s in zip(self.ids, self.camera_shares)
            ],
        }


def lost_runs(lost: np.ndarray, log: np.ndarray) -> list[int]:
    """Lengths (in samples) of the runs of consecutive lost samples within one log."""
    runs = []
    cur = 0
    for s in range(lost.size):
        if lost[s] and cur and log[s] == log[s - 1]:
            cur += 1
        elif lost[s]:
            if cur:
                runs.append(cur)
            cur = 1
        else:
            if cur:
                runs.append(cur)
            cur = 0
    if cur:
        runs.append(cur)
    return runs


def replay(
    sc: Scenario,
    cameras,
    optics,
    data: ReplayData,
    name: str = "layout",
    ids=None,
    shape: RobotShape | None = None,
    dropout_s: float = DROPOUT_S,
) -> ReplayResult:
    """Replay ``data`` against ``cameras``: lost share, intervals, dropouts, map, camera
    shares.

    A sample counts when the game is running and the ball's position is known; one whose
    ball centre lies inside a robot (:func:`in_robot`) is counted apart
    (``ball_in_robot_share``) and left out of the lost share: no layout can see into a
    robot. A lost interval is a run of consecutive lost samples of one log (a sample
    left out ends it); a dropout one of at least ``dropout_s`` (samples x period).
    """
    shape = shape or RobotShape()
    dropout_s = float(dropout_s)
    if not (np.isfinite(dropout_s) and dropout_s >= 0):
        raise ParameterError("dropout-s", f"must be a duration in seconds, got {dropout_s}")
    seen = seen_matrix(sc, cameras, optics, data, shape)
    n = seen.shape[1]
    known = data.running & data.ball_ok
    inside = known & in_robot(sc, data, shape)
    counted = known & ~inside
    lost = counted & ~seen.any(axis=1)
    k = int(counted.sum())
    runs = lost_runs(lost, data.log)
    longest = max(runs, default=0)
    need = dropout_s / data.period_s - 1e-9
    dropouts = sum(1 for r in runs if r >= need)
    running_s = float(data.running.sum()) * data.period_s
    r = sc.raster
    loss = np.zeros(r.shape)
    if lost.any():
        b = data.ball[lost]
        i = np.floor((b[:, 0] - r.x[0]) / r.step + 0.5).astype(int)
        j = np.floor((b[:, 1] - r.y[0]) / r.step + 0.5).astype(int)
        okm = (i >= 0) & (i < r.nx) & (j >= 0) & (j < r.ny)
        np.add.at(loss, (i[okm], j[okm]), 1.0)
    shares = seen[counted].mean(axis=0) if k else np.zeros(n)
    n_known = int(known.sum())
    why = ""
    if not k:
        if not len(data.running):
            why = "the logs gave no sample time"
        elif not data.running.any():
            why = no_running_time(data.referee_states)
        elif not n_known:
            why = "no camera of the logs saw the ball at a running sample time"
        else:
            why = "the ball lay inside a robot at every sample where it was seen"
    return ReplayResult(
        name,
        float(lost.sum() / k) if k else 0.0,
        int(lost.sum()),
        k,
        len(runs),
        longest * data.period_s,
        list(shares),
        list(ids) if ids is not None else list(range(1, n + 1)),
        loss,
        ball_in_robot_share=float(inside.sum() / n_known) if n_known else 0.0,
        dropouts=int(dropouts),
        dropouts_per_minute=float(dropouts / (running_s / 60.0)) if running_s > 0 else 0.0,
        dropout_s=dropout_s,
        running_s=running_s,
        uncounted=why,
    )


def in_view(sc: Scenario, cameras, optics, data: ReplayData) -> np.ndarray:
    """(N, S) bool: the ball (known) lies in each camera's view, robots aside."""
    cams, _, cols, views = camera_inputs(sc, cameras, optics)
    out = np.zeros((len(cams), data.samples), np.bool_)
    replay_kernels.replay_seen(cols, views, np.ascontiguousarray(data.ball), data.ball_ok,
                         Robots.absent(data.samples), sc.model.r_B, out)  # fmt: skip
    return out
