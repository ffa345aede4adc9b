"""Replay logged games against a layout: how much running game time was the ball lost?

E''' is the paper's surrogate (one robot at a time, the worst alignment, the best
camera). A replay answers directly: at every sample time of a logged game (sampled as
for distributions, on the log's clock), is the ball visible to some camera? A camera
sees the ball when the ball lies in its view and the straight segment from the
camera's optical centre to the top of the ball (z = 2 r_B) meets no robot (a vertical
cylinder of radius r_R and the robot's height when the log gives it, else z_R). The
ball is lost when no camera sees it.
"""

from __future__ import annotations

import time
from collections.abc import Generator
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from camplan.core import _pool
from camplan.core.errors import CamplanError, ParameterError
from camplan.core.kernels import occlusion as _kernels
from camplan.core.kernels.convention import Robots
from camplan.core.logs.referee import BLUE, YELLOW, no_running_time
from camplan.core.logs.sampling import LoadProgress, LogSummary, OccupancyOptions, read_log_steps
from camplan.core.model.constraints import Constraints, Parametrisation, step_scale
from camplan.core.model.scenario import Scenario
from camplan.core.records import CompassPass, DescentStage, GridSearched, Ranked, SearchStage
from camplan.core.search.compass import compass_search, halving
from camplan.core.vision.views import camera_inputs, optics_list, view_report


@dataclass
class ReplayData:
    """Sample times of one or more logs with the ball and every robot at each."""

    t_s: np.ndarray  # (S,) seconds since the log's first message (each log starts at 0)
    log: np.ndarray  # (S,) index of the log the sample comes from
    running: np.ndarray  # (S,) bool: running game time (all True without referee data)
    ball: np.ndarray  # (S, 2) mm
    ball_ok: np.ndarray  # (S,) bool: the ball was seen within the staleness window
    # (S, R, 5): x, y (mm), height (mm; NaN: the log gives none), orientation (rad; NaN:
    # none), colour (0 yellow, 1 blue); rows past nrob[s] are empty (NaN)
    robots: np.ndarray
    nrob: np.ndarray  # (S,) robots at each sample
    period_s: float
    sources: list = field(default_factory=list)  # per log: "vision" or "tracker"
    paths: list = field(default_factory=list)
    warnings: list = field(default_factory=list)
    all_time: bool = False  # every sample time counts, not only running game time
    # the logs' logged time per referee state (LogSummary.referee_states, added up)
    referee_states: dict = field(default_factory=dict)

    @property
    def samples(self) -> int:
        return int(self.t_s.size)


#: Samples gathered as Python rows before they are packed into compact arrays.
BLOCK = 4096


class _Block:
    """Samples of one source packed compactly: robots as float32 (S, R, 5)."""

    def __init__(self, rows: list):
        self.t = np.array([r[0] for r in rows], dtype=np.int64)
        # running: 1 yes, 0 no, -1 unknown (before the first referee message)
        self.running = np.array([-1 if r[1] is None else int(bool(r[1])) for r in rows], np.int8)
        self.ball = np.array([r[2] for r in rows], dtype=np.float64).reshape(-1, 2)
        self.ok = np.array([r[3] for r in rows], dtype=np.bool_)
        self.nrob = np.array([len(r[4]) for r in rows], dtype=np.int64)
        R = max(1, int(self.nrob.max()) if len(rows) else 1)
        self.robots = np.full((len(rows), R, 5), np.nan, dtype=np.float32)
        for s, r in enumerate(rows):
            if r[4]:
                self.robots[s, : len(r[4])] = r[4]


class _Rows:
    """One source's samples: full blocks packed, the current one as rows."""

    def __init__(self):
        self.blocks: list = []
        self.rows: list = []
        self.any_ball = False

    def add(self, row) -> None:
        self.rows.append(row)
        self.any_ball = self.any_ball or row[3]
        if len(self.rows) >= BLOCK:
            self.flush()

    def flush(self) -> None:
        if self.rows:
            self.blocks.append(_Block(self.rows))
            self.rows = []


@dataclass
class _Read:
    summary: LogSummary


class _Collector:
    """Gathers the samples of vision and tracker while a log is read, packed into compact
    blocks as it goes (memory: about 100 bytes per robot and sample, not Python rows)."""

    def __init__(self, stale_ns, z_R):
        self.stale = stale_ns
        self.z_R = z_R
        self.rows = {"vision": _Rows(), "tracker": _Rows()}

    def __call__(self, t, running, vision, tracker):
        nan = float("nan")
        for name, smp in (("vision", vision), ("tracker", tracker)):
            b = smp.ball
            ok = b is not None and t - b[0] <= self.stale
            robots = []
            for colour in (YELLOW, BLUE):
                hs = smp.heights[colour]
                orient = smp.orient[colour]
                for rid, (ts, x, y) in smp.latest[colour].items():
                    if t - ts <= self.stale:
                        robots.append((x, y, hs.get(rid, nan), orient.get(rid, nan), colour))
            self.rows[name].add((t, running, (b[1], b[2]) if ok else (nan, nan), ok, robots))


def _read_replay_log(p, opts, z_R, i, files, cancel=None, every=4096):
    """One log's samples: a generator of progress returning (source used, its packed
    blocks, the log's summary), or None when cancelled."""
    col = _Collector(int(round(opts.staleness_s * 1e9)), z_R)
    gen = read_log_steps(p, None, opts, i, files, every=every, collect=col)
    try:
        while True:
            yield next(gen)
            if cancel is not None and cancel.is_set():
                gen.close()
                return None
    except StopIteration as stop:
        occ = stop.value
    used = opts.source
    if used == "auto":
        used = "tracker" if col.rows["tracker"].any_ball else "vision"
    chosen = col.rows[used]
    chosen.flush()
    col.rows = {}  # the other source's samples are not kept
    return used, chosen.blocks, occ.summary


def _replay_here(task):
    """One log's samples (a generator of progress; see :func:`_read_replay_log`)."""
    p, opts, z_R, i, files = task
    return (yield from _read_replay_log(p, opts, z_R, i, files, every=20_000))


def _replay_one(task):
    """A worker process: one log's samples, sending progress to the parent."""
    from camplan.core.logs.sampling import report_all

    return report_all(_replay_here(task))


def check_logs(paths) -> None:
    """Refuse, before a long solve, logs that cannot give a replay anything: an empty path,
    a missing or unreadable file, a folder, a file that is not an SSL log (its header),
    or one with no readable message after its header. Raises LogError (or
    ParameterError for an empty path) naming the log and where."""
    from camplan.core.logs.reader import LogError, LogReader

    for p in paths:
        if str(p).strip() == "":
            raise ParameterError("logs", "an empty path was given for a log")
        with LogReader(p) as reader:
            first = next(reader.frames(), None)
            if first is None:
                why = "; ".join(reader.warnings) or "the log ends after its file header"
                raise LogError(p, f"no readable message to replay ({why})")


#: What of a log's field geometry the replay compares with the plan's field: its size (a
#: goal or a margin of another width changes no sample).
_SIZE = ("field_length", "field_width")


def replay_steps(
    paths,
    opts: OccupancyOptions = OccupancyOptions(),
    z_R: float = 150.0,
    cancel=None,
    jobs: int = 1,
    field=None,
) -> Generator[LoadProgress, None, ReplayData]:
    """Read the logs into sample times with the ball and the robots; a generator.
    ``jobs`` > 1 reads them in that many processes at once (the same samples, in the
    order of ``paths``). ``field`` (the plan's Field): a log whose own geometry packets
    give a field of another size (a Division A log replayed on a Division B plan) is
    warned of."""
    from camplan.core.logs.sampling import run_parallel
    from camplan.core.logs.venue import compare_fields

    if any(str(p).strip() == "" for p in paths):  # Path("") would read as "." (a folder)
        raise ParameterError("logs", "an empty path was given for a log")
    paths = [Path(p) for p in paths]
    if not paths:
        raise ParameterError("logs", "no logs given")
    all_blocks: list = []
    logs: list = []
    sources: list = []
    warnings: list = []
    states: dict = {}
    once: set = set()
    for p in paths:
        if p.resolve() in once:
            warnings.append(f"{p}: given more than once: its samples count each time")
        once.add(p.resolve())
    period_s = 1.0 / opts.rate_hz
    done = None
    if jobs > 1 and len(paths) > 1:
        tasks = [(str(p), opts, z_R, i, len(paths)) for i, p in enumerate(paths)]
        done = yield from run_parallel(_replay_one, tasks, jobs, cancel, inline=_replay_here)
    for i, p in enumerate(paths):
        if done is not None:
            got = done[i]
        else:
            got = yield from _read_replay_log(p, opts, z_R, i, len(paths), cancel)
        if got is None:
            warnings.append(f"{p}: cancelled while reading: left out")
            if done is None:
                break
            continue
        used, blocks, summary = got
        occ = _Read(summary)
        warnings.extend(occ.summary.warnings)
        for k, v in (occ.summary.referee_states or {}).items():
            states[k] = states.get(k, 0.0) + v
        diffs = []
        if field is not None and occ.summary.field_geometry:  # the field's size: what says
            size = {k: occ.summary.field_geometry.get(k) for k in _SIZE}  # another field
            diffs = compare_fields({k: v for k, v in size.items() if v is not None}, field)
        if diffs:
            warnings.append(f"{p}: the log's field differs from {field.name} (the plan's): "
                            + "; ".join(diffs))  # fmt: skip
        if not occ.summary.referee:
            warnings.append(f"{p}: no referee messages: every sample counts as running time")
        if blocks:
            t0 = blocks[0].t[0]
            # Before the first referee message there is no game state: not running time
            # in a log that has referee messages, running time in one that has none.
            pre = not occ.summary.referee
            for blk in blocks:
                all_blocks.append((i, t0, pre, blk))
        logs.append(str(p))
        sources.append(used)
    if not all_blocks:
        raise CamplanError("no sample times were read from " + ", ".join(map(str, paths)))
    S = sum(len(b.t) for _, _, _, b in all_blocks)
    R = max(b.robots.shape[1] for _, _, _, b in all_blocks)
    robots = np.full((S, R, 5), np.nan, dtype=np.float32)
    t_s = np.empty(S)
    log = np.empty(S, np.int64)
    running = np.empty(S, np.bool_)
    ball = np.empty((S, 2))
    ok = np.empty(S, np.bool_)
    nrob = np.empty(S, np.int64)
    at = 0
    for i, t0, pre, blk in all_blocks:
        n = len(blk.t)
        sl = slice(at, at + n)
        t_s[sl] = (blk.t - t0) / 1e9
        log[sl] = i
        # --all-time (opts.running_only off): every sample time counts, whatever the referee
        running[sl] = True if not opts.running_only else np.where(blk.running < 0, pre,
                                                                   blk.running > 0)  # fmt: skip
        ball[sl] = blk.ball
        ok[sl] = blk.ok
        nrob[sl] = blk.nrob
        robots[sl, : blk.robots.shape[1]] = blk.robots
        at += n
        blk.robots = None  # each block's memory goes as soon as it is copied
    return ReplayData(
        t_s=t_s,
        log=log,
        running=running,
        ball=ball,
        ball_ok=ok,
        robots=robots,
        nrob=nrob,
        period_s=period_s,
        sources=sources,
        paths=logs,
        warnings=warnings,
        all_time=not opts.running_only,
        referee_states=states,
    )


#: Distance (mm) from a robot's centre to its flat front (the dribbler), the default of
#: TIGERs Mannheim's Sumatra (``center2DribblerDistDefault = 75``, botRadius 90).
FRONT_MM = 75.0
#: Lost intervals at least this long are dropouts (RoboCup-SSL/ssl-rules pull request 8).
DROPOUT_S = 0.2
#: The replay's default sampling rate (Hz): vision's usual frame rate, fine enough that a
#: 0.2 s dropout spans 12 samples (the replay command and the window use it).
REPLAY_RATE_HZ = 60.0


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
        if not (np.isfinite(front) and front > 0):
            raise ParameterError("front-mm", f"must be a positive distance in mm, got {front_mm}")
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
    _kernels.ball_in_robot(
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
    _kernels.replay_seen(cols, views, np.ascontiguousarray(data.ball), data.ball_ok, crowd,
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


# -- the replayed lost share as a second objective --------------------------------------------
@dataclass
class ReplayChoice:
    """What :func:`rank_and_polish` chose and how (the ``solver.replay`` record)."""

    cameras: np.ndarray  # in the solver's order (fixed first, then by x and y)
    value: float  # E''' of the chosen layout
    lost_share: float  # the exact replayed lost share of ``cameras``
    before: dict  # the gradient solver's best by E''': {"value", "lost_share", "coverage_holes"}
    ranked: list  # per restart candidate, best first: RANKED_KEYS
    # {"method", "lost_share_before", "lost_share_after", "elapsed_s", "cancelled",
    # "mirrored"}, and "evaluations" (compass) or "stages" (descent); "snapped_mm" when
    # snapped; "searched" ({"lost_share_before", "lost_share_after"} of the mirrored
    # samples searched) when mirrored
    polish: dict
    active: list = field(default_factory=list)  # constraints that bind at ``cameras``
    # per camera of ``cameras``: the lens and orientation it was scored with (the chosen
    # restart's own, in a run that turns the cameras)
    optics: list | None = None
    # with a mounting grid: {"grid_mm", "objective_before", "objective_after"} (the E'''
    # objective off and on the grid), as the solver records its own snapping
    snapped: dict | None = None
    # the plan's layout before the search, as given (``current``): {"value",
    # "coverage_holes", "lost_share", "ranked" (whether it took part in the ranking),
    # "why_not_ranked", "worse" (the chosen layout replays worse than it: more coverage
    # holes, or as many and a higher lost share), "why" (in words, when worse)}
    current: dict | None = None

    @property
    def worse_than_current(self) -> bool:
        """The chosen layout replays worse than the plan's current one (coverage first)."""
        return bool(self.current and self.current.get("worse"))


#: Replays the search on the mounting grid may spend after snapping (see
#: :func:`_grid_search`).
GRID_MAX_EVALS = 60


def _grid_search(param, cams, cur, score, grid_mm, max_evals, stopped):
    """A compass search on the mounting grid, from snapped ``cams`` scored ``cur``: each
    free coordinate one grid step either way (along the truss for a truss camera), then
    snapped again; a move is kept when it lowers ``score`` ((coverage holes, lost share,
    objective)), until a pass over the coordinates moves nothing or ``max_evals``
    replays are spent. Snapping after a search that ran off the grid can undo part of
    what it gained; this takes back what a grid step can. Returns (cameras, score,
    replays)."""
    scale = step_scale(param)

    def trial(at, q, sign, step):
        v = param.variables(at)
        v[q] += sign * step * scale[q]
        moved = param.snap(param.cameras(param.project(v)))
        if np.array_equal(moved, at):
            return None  # the step rounds back to where it is: no replay
        return moved, score(moved)

    from camplan.core.solver import run

    search = compass_search(cams, cur, len(param.variables(cams)), trial,
                            lambda s, c: s < c, (grid_mm,), max_evals, stopped)  # fmt: skip
    cur, cams, evals = run(search)
    return cams, cur, evals


#: How :func:`rank_and_polish` polishes the best ranked restart: the compass search on
#: the exact lost share, or the smoothed share's gradient descent.
REPLAY_METHODS = ("compass", "descent")

#: What the replay record keeps of every ranked layout: its restart (None: the solver's
#: own result, ranked too when its polish or its grid moved it off every restart's
#: layout; "plan": the plan's current layout), its E''' (mm), its coverage holes and its
#: lost share.
RANKED_KEYS = ("restart", "value", "coverage_holes", "lost_share")


def _truss_of(cons, cams) -> list | None:
    """The truss each camera hangs on (the nearest), or None without trusses."""
    if not cons.trusses:
        return None
    out = []
    for c in np.asarray(cams, float):
        d = [float(np.hypot(*(t.at(t.param(c[:2])) - c[:2]))) for t in cons.trusses]
        out.append(int(np.argmin(d)))
    return out


def _why_worse(cur: dict, chosen: tuple, record: dict) -> str:
    """Why the layout chosen replays worse than the plan's current one, coverage first."""
    holes, _ = chosen
    if holes < cur["coverage_holes"]:
        return (f"the current layout leaves {cur['coverage_holes']} coverage holes and the "
                f"chosen {holes}: coverage comes first")  # fmt: skip
    if not cur["ranked"]:
        return f"the current layout was not ranked: {cur['why_not_ranked']}"
    why = []
    if record.get("snapped_mm"):
        why.append(f"snapping to the {record['snapped_mm']:g} mm mounting grid moved it")
    if record.get("mirrored"):
        got = (record.get("searched") or {}).get("lost_share_after")
        there = f" ({100 * got:.2f} % lost there)" if got is not None else ""
        why.append("the search lowered the share of the samples mirrored" + there
                   + ", not of the logs as they are")  # fmt: skip
    return "; ".join(why) or "the search ended there (the descent fits on samples thinned to 15 Hz)"


def _same_layout(a, b) -> bool:
    """The same cameras, in any order."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.shape != b.shape:
        return False
    return bool(np.array_equal(a[np.lexsort(a.T[::-1])], b[np.lexsort(b.T[::-1])]))


def descent_words(polish: dict, period_s: float) -> str:
    """'4 stages, 0.1 s, fitted at 15 Hz': the descent's record in words (the rate only
    when it fitted on thinned samples; the shares are of them all)."""
    out = f"{len(polish.get('stages', []))} stages, {polish.get('elapsed_s', 0.0):.1f} s"
    every = polish.get("fitted_every", 1)
    if every > 1 and period_s > 0:
        out += f", fitted at {1.0 / (every * period_s):g} Hz"
    return out


def mirror_words(polish: dict) -> str:
    """', searched with the samples mirrored (0.85 % lost there)' for the summary of a
    polish that searched on :func:`mirrored` samples, else ''."""
    if not polish.get("mirrored"):
        return ""
    got = (polish.get("searched") or {}).get("lost_share_after")
    there = f" ({100 * got:.2f} % lost there)" if got is not None else ""
    return f", searched with the samples mirrored{there}"


def ranked_words(ranked: list) -> str:
    """'6 restart layouts' (and '(and the solver's own)', '(and the plan's current
    layout)' when those were ranked too)."""
    restarts = sum(isinstance(r["restart"], int) for r in ranked)
    extra = [w for key, w in ((None, "the solver's own"), (CURRENT, "the plan's current layout"))
             if any(r["restart"] == key for r in ranked)]  # fmt: skip
    return f"{restarts} restart layouts" + (f" (and {' and '.join(extra)})" if extra else "")


#: ``ranked[].restart`` of the plan's current layout.
CURRENT = "plan"


def current_words(choice) -> str:
    """When the chosen layout replays worse than the plan's current one: both figures and
    why, coverage first ("" otherwise)."""
    cur = choice.current
    if not cur or not cur.get("worse"):
        return ""
    holes_c = cur["coverage_holes"]
    holes_n = choice.current.get("chosen_coverage_holes", 0)
    return (
        f"the layout chosen loses {100 * choice.lost_share:.2f} % of the logs' samples "
        f"({_holes_words(holes_n)}), the plan's current layout {100 * cur['lost_share']:.2f} % "
        f"({_holes_words(holes_c)}): {cur['why']}"
    )


def _holes_words(n: int) -> str:
    return "no coverage hole" if not n else f"{n} coverage hole{'s' if n != 1 else ''}"


def grid_words(polish: dict) -> str:
    """', then 31 replays on the 250 mm grid' when the search went on on the grid."""
    g = polish.get("grid_search")
    if not g:
        return ""
    return f", then {g['evaluations']} replays on the {polish['snapped_mm']:g} mm grid"


def rank_and_polish(*args, on_stage=None, **kwargs) -> ReplayChoice:
    """:func:`rank_and_polish_steps` run to its end, each stage it yields handed to
    ``on_stage`` (the same arguments otherwise)."""
    from camplan.core.solver import run

    return run(rank_and_polish_steps(*args, **kwargs), on_stage)


def rank_and_polish_steps(
    sc: Scenario,
    result,
    data: ReplayData,
    optics=None,
    constraints=None,
    max_evals: int = 300,
    step_mm: float = 200.0,
    min_step_mm: float = 10.0,
    polish: str = "compass",
    cancel=None,
    coverage_k: int = 1,
    mirror: bool = True,
    coverage_area=None,
    current=None,
    coverage_margin: float = 0.0,
) -> Generator[SearchStage, None, ReplayChoice]:
    """Rank the solver's restart candidates by replayed lost share (then E'''), and polish
    the best with a derivative-free compass search on the lost share.

    ``current``: the plan's layout as the user has it, (cameras (N, 3), optics), ranked
    too (``restart`` "plan") when it has the solve's camera count, the same fixed
    cameras and meets the mounting constraints; either way the choice records it
    (``ReplayChoice.current``) and whether the chosen layout replays worse than it, and
    why.

    The lost share is piecewise constant in the camera positions, so a gradient does not
    exist; the compass search tries +-step on every free coordinate (in the solver's own
    variables, so trusses, regions and spacing still hold), keeps any move that lowers
    (coverage holes, lost share, E'''), and halves the step when none does: a layout
    never opens a hole in the plan's coverage (at overlap ``coverage_k``) to lose fewer
    samples, and the ranking puts fewer holes first. ``polish="descent"``
    polishes the best instead by :func:`optimize_loss` (the smoothed share's gradient
    descent, within its trust region of the ranked layout). ``cancel`` (a
    threading.Event), once set, stops the ranking and the polish at the next replay or
    iteration: the best layout so far is returned, ``polish["cancelled"]`` True.
    A generator: it yields a record of :mod:`camplan.core.records` as the search goes
    (its ``cameras`` and ``optics``: the layout it is at, in the ranked restart's order)
    and returns the :class:`ReplayChoice`: a :class:`~camplan.core.records.Ranked` once
    the restarts are ranked, a
    :class:`~camplan.core.records.CompassPass` after every pass of the compass search over
    the coordinates, a :class:`~camplan.core.records.DescentStage` as each stage of the
    descent ends, and with a mounting grid a
    :class:`~camplan.core.records.GridSearched` once the search on it ends.

    ``mirror`` (default): the restarts are ranked on ``data``, and the polish (compass,
    descent, the grid's search) searches on its :func:`mirrored` samples, so that what a
    few logs happened to hold counts less than what the game makes likely; the stages'
    shares are of those samples. The result's ``lost_share`` and the polish record's
    ``lost_share_before``/``_after`` are of ``data`` as it is; the record says
    ``"mirrored"``, and gives the searched samples' shares under ``"searched"``.
    """
    if polish not in REPLAY_METHODS:
        raise ParameterError("replay-method", f"{polish!r}: choose compass or descent")

    cons = constraints if constraints is not None else Constraints()
    n = len(result.cameras)
    opt = optics_list(result.optics if result.optics is not None else optics, n)

    searched = mirrored(data) if mirror else data

    def score(cams, o, on=searched):
        """(coverage holes, lost share, E''' objective) of ``cams`` with optics ``o`` (the
        lost share of the samples searched, or of ``on``): lower is better, in that order."""
        rep = view_report(sc, cams, o, coverage_k, coverage_area, margin=coverage_margin)
        return len(rep.holes), replay(sc, cams, o, on).lost_share, rep.objective

    def stopped():
        return cancel is not None and cancel.is_set()

    # each restart's cameras with its own optics (in its cameras' order: the result's are
    # in the written layout's order, and in a run that turns the cameras, the best's)
    own = list(getattr(result, "candidate_optics", None) or [])
    layouts: list[tuple[int | str | None, Any, Any, list]] = [
        (k, cams, truss_of, optics_list(own[k], n) if k < len(own) and own[k] else opt)
        for k, (_f, cams, truss_of) in enumerate(result.candidates or [])
    ]
    # the solver's own result, when its polish (or its grid) moved it off every restart's
    # layout: what plain optimize writes is ranked too (restart None)
    if not any(_same_layout(cams, result.cameras) for _, cams, _, _ in layouts):
        layouts.append((None, result.cameras, result.truss_of, opt))
    mine: dict[str, Any] | None = None
    if current is not None:
        cur_cams = sc.cameras_array(current[0])
        cur_opt = optics_list(list(current[1]), len(cur_cams))
        rep = view_report(sc, cur_cams, cur_opt, coverage_k, coverage_area, margin=coverage_margin)
        mine = {"value": float(rep.value), "coverage_holes": len(rep.holes),
               "lost_share": replay(sc, cur_cams, cur_opt, data).lost_share, "ranked": False,
               "why_not_ranked": None}  # fmt: skip
        fixed_now = np.asarray(result.fixed, bool)
        if len(cur_cams) != n:
            mine["why_not_ranked"] = f"it has {len(cur_cams)} cameras, the solve {n}"
        elif not np.allclose(cur_cams[fixed_now], result.cameras[fixed_now]):
            mine["why_not_ranked"] = "its fixed cameras are not the solve's"
        else:
            bad = cons.violations(cur_cams, free=~fixed_now)
            if bad:
                mine["why_not_ranked"] = f"it breaks a mounting constraint ({bad[0]})"
            elif not any(_same_layout(c, cur_cams) for _, c, _, _ in layouts):
                mine["ranked"] = True
                layouts.append((CURRENT, cur_cams, _truss_of(cons, cur_cams), cur_opt))

    def ranked_one(layout) -> dict:
        k, cams, truss_of, o = layout
        rep = view_report(sc, cams, o, coverage_k, coverage_area, margin=coverage_margin)
        return {
            "restart": k,
            "value": float(rep.value),
            "coverage_holes": len(rep.holes),
            "lost_share": replay(sc, cams, o, data).lost_share,
            "objective": float(rep.objective),
            "cameras": cams,
            "truss_of": truss_of,
            "optics": o,
        }

    asked = [0]

    def no_more() -> bool:  # a cancel starts no further layout; the first is always ranked
        asked[0] += 1
        return asked[0] > 1 and stopped()

    # The layouts are replayed side by side on threads, in their order.
    ranked: list[dict] = list(_pool.ordered(ranked_one, layouts, stop=no_more))
    ranked.sort(key=lambda c: (c["coverage_holes"], c["lost_share"], c["objective"]))
    best = ranked[0]
    yield Ranked(layouts=len(ranked), lost_share=float(best["lost_share"]),
                 words=ranked_words(ranked), cameras=best["cameras"].copy(),
                 optics=tuple(best["optics"]))  # fmt: skip
    base = best["cameras"].copy()
    opt_best = best["optics"]
    free = ~np.asarray(result.fixed, bool) if len(result.fixed) == n else np.ones(n, bool)
    assignment = None
    if best["truss_of"] is not None and cons.trusses:
        assignment = [best["truss_of"][i] for i in np.flatnonzero(free)]

    def finish(cams, lost, record):
        """The chosen cameras as the solver hands out its own: snapped to the mounting
        grid (then searched on it, :func:`_grid_search`), fixed cameras first then by x
        and y, with the constraints that bind there. The lost share and E''' are those of
        these cameras. A generator (the grid search's stage), returning the choice."""
        from camplan.core.solver import _order, _renumber

        param = Parametrisation(cams, free, cons, sc.search_range, assignment)
        grid = None
        if cons.snap > 0:
            snapped = param.snap(cams)
            off_grid = float(
                view_report(
                    sc, cams, opt_best, coverage_k, coverage_area, margin=coverage_margin
                ).objective
            )
            grid = {"grid_mm": float(cons.snap), "objective_before": off_grid}
            if not np.array_equal(snapped, cams):
                cur = score(snapped, opt_best)
                cams, after, evals = _grid_search(param, snapped, cur, lambda c: score(c, opt_best),
                                                  cons.snap, GRID_MAX_EVALS, stopped)  # fmt: skip
                lost = after[1]
                record["snapped_mm"] = float(cons.snap)
                record["lost_share_after"] = float(lost)
                record["grid_search"] = {"evaluations": evals, "lost_share_snapped": float(cur[1]),
                                         "lost_share_after": float(lost)}  # fmt: skip
                yield GridSearched(grid_mm=float(cons.snap), **record["grid_search"],
                                   cameras=cams.copy(), optics=tuple(opt_best))  # fmt: skip
        active = param.active(param.variables(cams))
        order = _order(cams, int((~free).sum()))
        remap = {int(old): new for new, old in enumerate(order)}
        cams = cams[order]
        written = [opt_best[i] for i in order]
        rep = view_report(sc, cams, written, coverage_k, coverage_area, margin=coverage_margin)
        if grid is not None:
            grid["objective_after"] = float(rep.objective)
        record["mirrored"] = bool(mirror)
        if mirror:  # the searched samples' shares apart; the logs' own ones in the record
            record["searched"] = {k: record[k] for k in ("lost_share_before", "lost_share_after")}
            lost = replay(sc, cams, written, data).lost_share
            record["lost_share_before"] = float(best["lost_share"])
            record["lost_share_after"] = float(lost)
        if mine is not None:
            chosen = (len(rep.holes), float(lost))
            mine["chosen_coverage_holes"] = len(rep.holes)
            mine["worse"] = chosen > (mine["coverage_holes"], mine["lost_share"])
            mine["why"] = _why_worse(mine, chosen, record) if mine["worse"] else None
        return ReplayChoice(
            cameras=cams,
            value=float(rep.value),
            lost_share=float(lost),
            before=dict(
                zip(("coverage_holes", "lost_share"), score(result.cameras, opt, data)[:2]),
                value=float(result.value),
            ),
            ranked=[{k: c[k] for k in RANKED_KEYS} for c in ranked],
            polish=record,
            active=[_renumber(a, remap) for a in active],
            optics=written,
            snapped=grid,
            current=mine,
        )

    if polish == "descent":
        got = yield from optimize_loss_steps(
            sc, base, data, opt_best, cons, fixed=~free, truss_of=best["truss_of"],
            cancel=cancel, coverage_k=coverage_k, mirror=mirror, coverage_area=coverage_area,
            coverage_margin=coverage_margin)  # fmt: skip
        return (yield from finish(got.cameras, got.lost_share, {
            "method": "descent",
            "lost_share_before": float(got.before),
            "lost_share_after": float(got.lost_share),
            "stages": got.stages,
            "fitted_every": got.every,
            "elapsed_s": got.elapsed_s,
            "cancelled": stopped(),
        }))  # fmt: skip
    t0 = time.perf_counter()
    param = Parametrisation(base, free, cons, sc.search_range, assignment)
    v = param.variables(base)
    cur = score(param.cameras(v), opt_best)
    start = cur
    scale = step_scale(param)

    def trial(at, q, sign, step):
        t = at.copy()
        t[q] += sign * step * scale[q]
        t = param.project(t)
        return t, score(param.cameras(t), opt_best)

    search = compass_search(v, cur, len(v), trial, lambda s, c: s < c,
                            halving(step_mm, min_step_mm), max_evals, stopped)  # fmt: skip
    while True:  # every pass over the coordinates is said as the search goes
        try:
            event = next(search)
        except StopIteration as stop:
            cur, v, evals = stop.value
            break
        if event[0] == "pass":
            _, step, n_evals, at_score, at = event
            yield CompassPass(step_mm=float(step), lost_share=float(at_score[1]),
                              evaluations=int(n_evals), max_evaluations=int(max_evals),
                              cameras=param.cameras(at), optics=tuple(opt_best))  # fmt: skip
    return (yield from finish(param.cameras(v), cur[1], {
        "method": "compass",
        "cancelled": stopped(),
        "evaluations": evals,
        "lost_share_before": float(start[1]),
        "lost_share_after": float(cur[1]),
        "elapsed_s": time.perf_counter() - t0,
    }))  # fmt: skip


# -- the smoothed lost share: the replay's loss with a gradient --------------------------------
#: The widths (mm) the smoothing is annealed through, widest first. Down to 25 mm: on the
#: tuning matches (seeds 100-129, four cameras, four splits of 6 fitted and 24 held out,
#: the samples mirrored) stopping there gave a lower held-out share than going on to 12,
#: 6 and 3 mm (0.934 % against 0.950 %, never higher in a split) in a median 1.5 s
#: against 2.4 s; the narrow stages lowered the fitted share (on three 2-minute matches
#: 4.29 % at 12 mm, 4.26 % at 6, 4.21 % at 3), which the held-out matches did not follow.
#: Narrower widths are the ``widths`` of :func:`optimize_loss`.
SMOOTH_WIDTHS_MM = (200.0, 100.0, 50.0, 25.0)
#: How far (mm, in every variable) the descent may take a camera from its start. Without
#: it, the descent on three simulated 2-minute matches ran to cameras on the field's side
#: lines: a lower lost share on those matches (4.03 % against 4.41 %) and a far higher
#: one on others (5.80 % against 4.64 %; measured with the first, logistic smoothing).
#: Chosen on simulated matches (seeds 100-111) kept apart from the benchmark's: 400 mm
#: gave a lower held-out share than 600 mm with two cameras and with four, and than 300
#: mm with four.
TRUST_MM = 400.0
#: A stage ends when three iterations in a row lower the smoothed share by less than this
#: share of itself. 1e-9 ran every stage to its 60 iterations for the same layouts (the
#: exact share moves in steps of one sample in tens of thousands), 8-11x slower.
SMOOTH_RTOL = 1e-3
#: Evaluations per line search of the descent (the E''' solver allows 25). Past the widest
#: stages the smoothed share is nearly flat between samples, and a line search that asks
#: for the strong Wolfe curvature spent its 25 evaluations without moving: on simulated
#: matches (seeds 100-129, four cameras, four splits) 8 gave nearly the same layouts (held-out
#: share 0.979 % against 0.980 %) in a median 8.3 s against 12.5 s.
SMOOTH_LINE_EVALS = 8
#: The descent fits the smoothed share on the samples thinned to at most this rate (every
#: k-th, k the nearest whole number to the replay's rate over this); the exact share that
#: picks its stages and is reported is always that of every sample. Samples 1/60 s apart
#: are nearly the same game (the ball moves at most ~0.1 m between them): on simulated
#: matches (seeds 100-129, four cameras, four splits) fitting on every 4th sample of the
#: 60 Hz replay gave the same held-out share (0.980 % against 0.979 % fitting on all) in
#: a median 1.6 s against 4.9 s.
SMOOTH_RATE_HZ = 15.0


def in_view(sc: Scenario, cameras, optics, data: ReplayData) -> np.ndarray:
    """(N, S) bool: the ball (known) lies in each camera's view, robots aside."""
    cams, _, cols, views = camera_inputs(sc, cameras, optics)
    out = np.zeros((len(cams), data.samples), np.bool_)
    _kernels.replay_seen(cols, views, np.ascontiguousarray(data.ball), data.ball_ok,
                         Robots.absent(data.samples), sc.model.r_B, out)  # fmt: skip
    return out


def view_factor(sc: Scenario, cameras, optics, data: ReplayData, width_mm: float):
    """How much each camera's view holds the ball, smoothed across the view's edge:
    ((N, S) factors in 0..1, (N, S, 3) the gradient of their log by the camera's x, y, z).

    For a camera with a lens the ball's margin m is how far inside the nearer edge of the
    view it lies, in mm at its own height (the solver's outside-distance with its sign
    turned: m = (1 - s) (z_c - r_B) min(tan of the half angles), s the larger image
    coordinate over its half field of view; the replay's view test is s <= 1, m >= 0).
    The factor is sigma(m / width), sigma the smoothed share's step (0 at -width, 1 at
    +width), so it tends to the replay's hard test as the width goes to 0. A camera
    without a lens sees every known ball (factor 1); a ball behind a camera, or not
    known, has factor 0.
    """
    cams, _, _cols, (U, V, AX, TU, TV, LIM, _) = camera_inputs(sc, cameras, optics)
    n, S = len(cams), data.samples
    ok = data.ball_ok.astype(float)
    vf = np.tile(ok, (n, 1))
    gl = np.zeros((n, S, 3))
    rb = sc.model.r_B
    for c in np.flatnonzero(LIM):
        w = np.column_stack([data.ball[:, 0] - cams[c, 0], data.ball[:, 1] - cams[c, 1],
                             np.full(S, rb - cams[c, 2])])  # fmt: skip
        depth = w @ AX[c]
        front = depth > 0
        dd = np.where(front, depth, 1.0)
        nu, nv = w @ U[c], w @ V[c]
        su, sv = np.abs(nu) / (TU[c] * dd), np.abs(nv) / (TV[c] * dd)
        on_u = su >= sv
        s = np.where(on_u, su, sv)
        t = min(TU[c], TV[c])
        lever = (cams[c, 2] - rb) * t
        m = (1.0 - s) * lever
        sig, dsig = _smoothstep_array(m / width_mm)
        # ds/dw of the chosen image coordinate; the camera moves w by -1
        sign = np.where(on_u, np.sign(nu) / TU[c], np.sign(nv) / TV[c])
        axis = np.where(on_u[:, None], U[c], V[c])
        nn = np.where(on_u, nu, nv)
        ds_dw = sign[:, None] * (axis * dd[:, None] - nn[:, None] * AX[c]) / (dd**2)[:, None]
        dm = lever * ds_dw  # dm/dc = -lever ds/dc = lever ds/dw ...
        dm[:, 2] += (1.0 - s) * t  # ... plus the lever's own change with z_c
        keep = front & (sig > 0) & data.ball_ok
        vf[c] = np.where(keep, sig, 0.0)
        f = np.where(keep, dsig / np.where(keep, sig, 1.0) / width_mm, 0.0)
        gl[c] = f[:, None] * dm
    return vf, gl


def _smoothstep_array(z):
    """The kernels' smooth step (0 at z <= -1, 1 at z >= 1, a C2 quintic) and its
    derivative, over an array of any shape (:func:`_kernels.smoothstep_many`)."""
    z = np.asarray(z, float)
    out, der = _kernels.smoothstep_many(np.ascontiguousarray(z.ravel()))
    return out.reshape(z.shape), der.reshape(z.shape)


def smoothed_lost(
    sc: Scenario, cameras, optics, data: ReplayData, width_mm: float, shape=None,
    counted=None, want_grad: bool = True,
):  # fmt: skip
    """The replay's lost share made smooth, and its gradient (N, 3) by x, y, z.

    Camera c sees the ball of a sample with v_c = prod over robots of sigma(clearance /
    width), the clearance being how far the camera-ball segment passes from the robot's
    shape (negative through it), sigma a smooth step from 0 at -1 to 1 at +1 (so a robot
    farther than the width from the segment has no effect); the ball is lost with
    prod over cameras of (1 - v_c); the share is the mean over the counted samples
    (default: running, ball known, not inside a robot). Whether the ball lies in a view is
    smoothed across the view's edge at the same width (:func:`view_factor`), which
    multiplies v_c. As the width goes to zero this is the exact replayed lost share.
    """
    shape = shape or RobotShape()
    cams = sc.cameras_array(cameras)
    opt = optics_list(optics, len(cams))
    if counted is None:
        counted = data.running & data.ball_ok & ~in_robot(sc, data, shape)
    vf, gl = view_factor(sc, cams, opt, data, width_mm)
    value, gx, gy, gz = _kernels.smooth_lost(
        *(np.ascontiguousarray(cams[:, q]) for q in range(3)), vf, gl,
        np.ascontiguousarray(data.ball), counted, np.ascontiguousarray(data.robots),
        data.nrob, sc.model.r_R, sc.model.r_B, shape.front_mm, team_heights(sc, shape),
        float(width_mm), want_grad,
    )  # fmt: skip
    return float(value), np.column_stack([gx, gy, gz])


@dataclass
class LossChoice:
    """The layout the smoothed-loss descent ends at, and how it got there."""

    cameras: np.ndarray
    # exact replayed lost share of ``cameras`` on the data it was fitted on (its mirror
    # images when ``mirrored``; so are ``before`` and the stages' ``exact``)
    lost_share: float
    before: float  # exact lost share of the start
    stages: list  # per width: {"width_mm", "smoothed", "exact", "iterations"}
    elapsed_s: float
    every: int = 1  # the smoothed share was fitted on every ``every``-th sample
    mirrored: bool = False  # fitted and judged on the samples :func:`mirrored`


def thinned(data: ReplayData, rate_hz: float | None) -> tuple[ReplayData, int]:
    """``data`` with every k-th sample, k the nearest whole number to its rate over
    ``rate_hz`` (at least 1: a replay at or below that rate, or ``rate_hz`` None, is kept
    whole); (the samples, k)."""
    if rate_hz is None or data.period_s <= 0 or data.samples == 0:
        return data, 1
    k = max(1, int(round(1.0 / (data.period_s * rate_hz))))
    if k == 1:
        return data, 1
    pick = slice(None, None, k)
    return replace(
        data,
        t_s=data.t_s[pick].copy(),
        log=data.log[pick].copy(),
        running=data.running[pick].copy(),
        ball=np.ascontiguousarray(data.ball[pick]),
        ball_ok=data.ball_ok[pick].copy(),
        robots=np.ascontiguousarray(data.robots[pick]),
        nrob=data.nrob[pick].copy(),
        period_s=data.period_s * k,
    ), k


#: The field's four symmetries (x, y signs): itself, the halves swapped, the sides
#: swapped, both. The rules make a game's robots as likely in either mirror image (the
#: teams change ends at half time, and nothing tells the two touch lines apart).
MIRRORS = ((1.0, 1.0), (-1.0, 1.0), (1.0, -1.0), (-1.0, -1.0))


def mirrored(data: ReplayData, block: int = 1) -> ReplayData:
    """``data`` with its samples dealt in turn, ``block`` at a time, to the field's four
    symmetries (:data:`MIRRORS`): ball and robots mirrored, robots' orientations turned to
    match. As many samples as ``data``, a quarter of them as they are. What a search fits
    on when the lost share of a few logs should stand for games to come (the search's
    layout lost less on held-out simulated matches, see docs/replay-studies.md); never what a replay
    reports. With ``block`` k the samples that :func:`thinned` by k keeps are dealt in turn
    too."""
    S = data.samples
    which = (np.arange(S) // max(1, int(block))) % len(MIRRORS)
    sx = np.array([m[0] for m in MIRRORS])[which]
    sy = np.array([m[1] for m in MIRRORS])[which]
    ball = data.ball * np.column_stack([sx, sy])
    robots = data.robots.copy()
    robots[..., 0] *= sx[:, None].astype(robots.dtype)
    robots[..., 1] *= sy[:, None].astype(robots.dtype)
    turn = robots[..., 3]
    robots[..., 3] = np.arctan2(np.sin(turn) * sy[:, None], np.cos(turn) * sx[:, None])
    return replace(data, ball=np.ascontiguousarray(ball), robots=np.ascontiguousarray(robots),
                   warnings=list(data.warnings))  # fmt: skip


def optimize_loss(*args, on_stage=None, **kwargs) -> LossChoice:
    """:func:`optimize_loss_steps` run to its end, each stage handed to ``on_stage``."""
    from camplan.core.solver import run

    return run(optimize_loss_steps(*args, **kwargs), on_stage)


def optimize_loss_steps(
    sc: Scenario,
    cameras,
    data: ReplayData,
    optics=None,
    constraints=None,
    fixed=None,
    widths=SMOOTH_WIDTHS_MM,
    shape=None,
    max_iter: int = 60,
    starts=None,
    trust_mm: float | None = None,
    rtol: float = SMOOTH_RTOL,
    truss_of=None,
    cancel=None,
    line_evals: int = SMOOTH_LINE_EVALS,
    coverage_k: int = 1,
    fit_rate_hz: float | None = SMOOTH_RATE_HZ,
    mirror: bool = True,
    coverage_area=None,
    coverage_margin: float = 0.0,
) -> Generator[DescentStage, None, LossChoice]:
    """Minimise the smoothed lost share by Fletcher-Reeves from ``cameras`` (the E'''
    optimum, say) and from each of ``starts`` (more layouts, e.g. the solver's next best
    restarts), annealing the width through ``widths``, inside the mounting constraints
    (the solver's own parametrisation) and within ``trust_mm`` of each start in every
    variable (default :data:`TRUST_MM`; None: anywhere); keeps the layout with the
    lowest exact lost share seen at the end of a stage. ``truss_of``: the truss of every
    camera (the solver's ``Result.truss_of``), else they are dealt out in turn.
    ``cancel`` (a threading.Event), once set, ends the descent at its next iteration
    with the best layout so far. A generator: it yields each stage as it ends (a
    :class:`~camplan.core.records.DescentStage`, with the cameras where it ended) and
    returns the :class:`LossChoice`. A
    start that loses no sample is returned as it is (nothing to descend). Each line
    search evaluates the smoothed share at most ``line_evals`` times. A stage's layout
    that leaves more of the plan's coverage (at overlap ``coverage_k``) unseen than the
    start does is never kept, whatever it loses. The smoothed share is fitted on the
    samples :func:`thinned` to ``fit_rate_hz`` (default :data:`SMOOTH_RATE_HZ`; None:
    all); the exact shares (the stages', the result's) are of every sample. ``mirror``
    (default): the samples fitted on and the exact shares are :func:`mirrored` (dealt to
    the field's four symmetries), so the result's ``lost_share`` is of those, not of the
    logs as they are."""
    if trust_mm is None:
        trust_mm = TRUST_MM

    t0 = time.perf_counter()
    shape = shape or RobotShape()
    cons = constraints if constraints is not None else Constraints()
    cams = sc.cameras_array(cameras)
    n = len(cams)
    opt = optics_list(optics, n)
    free = np.ones(n, bool) if fixed is None else ~np.asarray(fixed, bool)
    assignment = None
    if truss_of is not None and cons.trusses:
        assignment = [truss_of[i] for i in np.flatnonzero(free)]
    param = Parametrisation(cams, free, cons, sc.search_range, assignment)
    fit, every = thinned(data, fit_rate_hz)
    judged = data
    if mirror:  # the thinned samples are dealt to the mirrors in turn, and so are all
        fit, judged = mirrored(fit), mirrored(data, every)
    counted = fit.running & fit.ball_ok & ~in_robot(sc, fit, shape)

    def exact(c):
        """(coverage holes, exact lost share)."""
        holes = len(view_report(sc, c, opt, coverage_k, coverage_area,
                                margin=coverage_margin).holes)  # fmt: skip
        return holes, replay(sc, c, opt, judged, shape=shape).lost_share

    best_c, (holes0, best_l) = cams.copy(), exact(cams)
    before = best_l

    stages: list = []
    for first in [cams] + [sc.cameras_array(c) for c in (starts or [])]:
        if (cancel is not None and cancel.is_set()) or best_l == 0.0:
            break
        v = param.variables(first)

        def smooth(c, w):
            return smoothed_lost(sc, c, opt, fit, w, shape, counted)

        scale = step_scale(param)
        lo = np.maximum(param.lo, v - trust_mm * scale)
        hi = np.minimum(param.hi, v + trust_mm * scale)
        c, lost = yield from _anneal(param, v, lo, hi, widths, max_iter, rtol, cons, exact,
                                     stages, smooth, cancel, tuple(opt), line_evals,
                                     holes0)  # fmt: skip
        if c is not None and lost < best_l:
            best_c, best_l = c, lost
    return LossChoice(best_c, best_l, before, stages, time.perf_counter() - t0, every, mirror)


def _anneal(param, v, lo, hi, widths, max_iter, rtol, cons, exact, stages, smooth, cancel,
            optics, line_evals, max_holes):  # fmt: skip
    """One annealed descent from variables v, yielding each stage as it ends (with its
    cameras and ``optics``); returns (best cameras, their exact lost share), of the
    stages' layouts with at most ``max_holes`` coverage holes."""
    from camplan.core.search import descent

    best_c, best_l = None, np.inf
    for step, w in enumerate(widths, 1):
        if cancel is not None and cancel.is_set():
            break

        def fun(x, w=w):
            f, g = smooth(param.cameras(x), w)
            return f, param.gradient(g)

        gen = descent.fletcher_reeves(fun, v, lo, hi, rtol, max_iter, 0.5 * w,
                               project=param.project if cons.projects else None,
                               line_evals=line_evals)  # fmt: skip
        its, f = 0, float("nan")
        try:
            while True:
                its, f, v = next(gen)
                if cancel is not None and cancel.is_set():
                    break  # v: the last iterate, as good as any before it
        except StopIteration as stop:
            f, v, its = stop.value
        c = param.cameras(v)
        holes, lost = exact(c)
        stage = DescentStage(width_mm=w, smoothed=float(f), exact=lost, iterations=its,
                             coverage_holes=holes, step=step, steps=len(widths),
                             cameras=c.copy(), optics=optics)  # fmt: skip
        stages.append(stage.record())
        yield stage  # with its cameras, to show them
        if holes <= max_holes and lost < best_l:
            best_c, best_l = c.copy(), lost
    return best_c, best_l
