"""Sampling logged games: time-weighted snapshots of the robots (and, for the replay, the
ball) on the log's own clock.

At a fixed rate on the log's own clock (receiver timestamps, default 10 Hz),
every robot (colour, id) seen within a staleness window (default 0.5 s) counts
once at its latest position. A robot reported by two cameras in an overlap
strip therefore counts once, and cameras with different frame rates do not
bias the result. Vision detections and tracker packets are sampled side by
side; ``source="auto"`` uses the tracker's when the log has tracker packets.

The referee messages give the game state (only running time counts by
default), the team names per colour (which may change inside a log) and the
side each team defends (``blue_team_on_positive_half``; absent means
unknown, never false).
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Generator
from dataclasses import asdict, dataclass, field

import numpy as np

from camplan.core.errors import ParameterError
from camplan.core.logs import (
    REFEREE,
    TRACKER,
    LogReader,
    decoded_messages,
)
from camplan.core.model import Raster
from camplan.core.referee import (  # noqa: F401
    BLUE,
    COLOUR_NAMES,
    STAGE_NAMES,
    YELLOW,
    GameState,
    text,
)
from camplan.core.validate import number
from camplan.core.venue import geometry_of

SOURCES = ("auto", "vision", "tracker")
#: A message whose timestamp lies this far after the previous one's (or this far before)
#: starts a new stretch of the clock: the gap is not counted and sampling restarts.
MAX_JUMP_NS = 600 * 10**9
MAX_BACK_NS = 5 * 10**9
MAX_JUMP_WARNINGS = 5
#: Robot ids camplan keeps (a team has at most 16 robots, ids 0-15; twice that allows for
#: odd setups): a damaged frame's ids beyond it are ignored and counted, so that one frame
#: cannot make every sample carry thousands of robots.
MAX_ROBOT_ID = 31
#: The slowest sampling rate (one sample a minute and a half): below it the ticks of
#: a match would not be a sample of it.
MIN_RATE_HZ = 0.01


@dataclass(frozen=True)
class OccupancyOptions:
    """How samples are taken from a log (see the module docstring)."""

    team: str = "all"  # "yellow", "blue", "all", or a team name from the referee messages
    mirror: bool = False  # rotate 180 deg whenever the robot's team defends positive x
    source: str = "auto"  # "auto", "vision" or "tracker"
    running_only: bool = True  # only running game time counts
    rate_hz: float = 10.0
    staleness_s: float = 0.5

    def __post_init__(self):
        if self.source not in SOURCES:
            raise ParameterError(
                "source", f"must be one of {', '.join(SOURCES)}, got {self.source!r}"
            )
        if not isinstance(self.team, str) or not self.team.strip():
            raise ParameterError("team", "must be yellow, blue, all or a team name")
        for name, lo, hi in (("rate_hz", MIN_RATE_HZ, 1000.0), ("staleness_s", 1e-3, 60.0)):
            number(name, getattr(self, name), positive=True, low=lo, high=hi)

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class LoadProgress:
    """Reading progress: file ``index`` of ``files``, bytes of the file on disk read."""

    path: str
    index: int
    files: int
    bytes_read: int
    total_bytes: int
    messages: int


class Grid:
    """Counts on a raster; cells are raster-step squares centred on the raster points."""

    def __init__(self, raster: Raster | None):
        self.raster = raster
        if raster is not None:
            self.counts = np.zeros(raster.shape)
            self.x0 = raster.x[0]
            self.y0 = raster.y[0]
            self.inv = 1.0 / raster.step
            self.nx, self.ny = raster.shape

    def add(self, x: float, y: float, weight: float = 1.0) -> bool:
        """Count (x, y); False when it lies outside the raster area."""
        if self.raster is None:
            return True
        i = math.floor((x - self.x0) * self.inv + 0.5)
        j = math.floor((y - self.y0) * self.inv + 0.5)
        if 0 <= i < self.nx and 0 <= j < self.ny:
            self.counts[i, j] += weight
            return True
        return False

    def add_many(self, points: list, flip: bool) -> int:
        """Count every (x, y) in ``points`` (rotated 180 deg with ``flip``); how many fit."""
        if self.raster is None:
            return len(points)
        p = np.array(points, dtype=float)
        p = p[np.isfinite(p).all(axis=1)]  # damaged packets can carry NaN or inf
        if flip:
            p = -p
        i = np.floor((p[:, 0] - self.x0) * self.inv + 0.5).astype(np.int64)
        j = np.floor((p[:, 1] - self.y0) * self.inv + 0.5).astype(np.int64)
        ok = (i >= 0) & (i < self.nx) & (j >= 0) & (j < self.ny)
        np.add.at(self.counts, (i[ok], j[ok]), 1.0)
        return int(ok.sum())


class _Sampler:
    """Latest position of every robot from one source, and the counts taken from it."""

    def __init__(self, raster):
        self.latest = ({}, {})  # per colour: robot id -> (t_ns, x, y)
        self.grid = Grid(raster)
        # Samples before the first referee message: kept aside until the end of the log
        # says whether it has referee messages at all (then they have no game state).
        self.pending = Grid(raster)
        self.pending_stats = Counter()
        self.stats = Counter()
        self.packets = 0
        # for replays only: robot heights (colour, id) -> mm, and the latest ball (t, x, y)
        self.heights = ({}, {})
        self.orient = ({}, {})  # per colour: robot id -> orientation (rad), for the replay
        self.ball = None

    def finish(self, referee_seen: bool) -> None:
        if referee_seen:
            n = sum(self.pending_stats.values())
            if n:
                self.stats["before the first referee message"] += n
        else:
            if self.grid.raster is not None:
                self.grid.counts += self.pending.counts
            self.stats.update(self.pending_stats)

    def sample(self, t_ns, stale_ns, state, opts, team_colour, use_state):
        grid, stats = (self.grid, self.stats) if use_state else (self.pending, self.pending_stats)
        for colour in (YELLOW, BLUE):
            latest = self.latest[colour]
            if not latest:
                continue
            fresh = [(x, y) for (ts, x, y) in latest.values() if t_ns - ts <= stale_ns]
            if not fresh:
                continue
            n = len(fresh)
            if use_state and opts.running_only and not state.running():
                stats["not running"] += n
                continue
            if team_colour is not None and colour != team_colour:
                stats["other team"] += n
                continue
            if team_colour is None and opts.team.lower() != "all":
                stats["team name not in the referee messages"] += n
                continue
            flip = False
            if opts.mirror:
                side = state.defends_positive(colour)
                if side is None:
                    stats["side unknown, not mirrored"] += n
                else:
                    flip = side
            inside = grid.add_many(fresh, flip)
            stats["counted"] += inside
            if inside < n:
                stats["outside the raster area"] += n - inside


@dataclass
class LogSummary:
    """What one log (or several) says besides robot positions."""

    path: str
    sha256: str = ""
    bytes: int = 0
    compressed: bool = False
    messages: dict = field(default_factory=dict)  # {"total": n, "by_type": {"3": n, ...}}
    undecodable: dict = field(default_factory=dict)
    duration_s: float = 0.0
    first_timestamp_ns: int | None = None
    last_timestamp_ns: int | None = None
    running_s: float = 0.0
    cameras: list = field(default_factory=list)  # [{"id", "frames", "position_mm"?}]
    teams: list = field(default_factory=list)  # [{"name", "yellow_s", "blue_s", ...}]
    referee: bool = False
    tracker_sources: list = field(default_factory=list)
    source_used: str = ""
    samples: dict = field(default_factory=dict)  # counted / dropped by reason
    field_geometry: dict | None = None
    warnings: list = field(default_factory=list)

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class LogOccupancy:
    """Counts from one log, the source they were taken from, and the summary."""

    counts: np.ndarray | None
    summary: LogSummary
    calibrations: dict  # camera id -> (x, y, z) mm from derived_camera_world_t*
    field_size: object | None  # last SSL_GeometryFieldSize
    sample_period_s: float


def read_log_steps(
    path,
    raster: Raster | None,
    opts: OccupancyOptions = OccupancyOptions(),
    index: int = 0,
    files: int = 1,
    every: int = 4096,
    collect=None,
) -> Generator[LoadProgress, None, LogOccupancy]:
    """Read one log; yields :class:`LoadProgress` every ``every`` messages.

    With ``raster=None`` nothing is counted (the summary only, as for ``logs info``).
    ``collect(t_ns, running, vision, tracker)``, if given, is called at every sample time
    with the two samplers (their latest robots, heights and ball), for replays.
    Raises :class:`camplan.core.logs.LogError` if the file cannot be a log.
    """
    reader = LogReader(path)
    try:
        result = yield from _read(reader, raster, opts, index, files, every, collect)
    finally:
        reader.close()
    return result


def _read(reader, raster, opts, index, files, every, collect=None):
    period_ns = int(round(1e9 / opts.rate_hz))
    stale_ns = int(round(opts.staleness_s * 1e9))
    vision = _Sampler(raster)
    tracker = _Sampler(raster)
    state = GameState()
    teams: dict = {}
    cams: Counter = Counter()
    calib: dict = {}
    field_size = None
    tracker_ids: list = []
    tracker_id = None
    next_t = None
    first_t = last_t = None
    running_ticks = 0
    pre_referee_ticks = 0
    ticks = 0
    n = 0
    path = str(reader.path)

    def team_colour_now():
        t = opts.team.lower()
        if t in ("yellow", "blue"):
            return COLOUR_NAMES.index(t)
        if t == "all":
            return None
        for colour in (YELLOW, BLUE):
            if state.names[colour] == opts.team:
                return colour
        return None

    def count_ticks(k):
        # Ticks before the first referee message have no game state: they count as
        # running only if the log turns out to have no referee messages at all.
        nonlocal running_ticks, ticks, pre_referee_ticks
        ticks += k
        if not state.seen:
            pre_referee_ticks += k
        elif state.running():
            running_ticks += k

    def tick(t):
        count_ticks(1)
        if collect is not None:
            collect(t, state.running() if state.seen else None, vision, tracker)
        colour = team_colour_now()
        vision.sample(t, stale_ns, state, opts, colour, state.seen)
        tracker.sample(t, stale_ns, state, opts, colour, state.seen)
        if state.seen:
            side = state.blue_positive
            for c in (YELLOW, BLUE):
                name = state.names[c]
                if not name:
                    continue
                rec = teams.setdefault(
                    name,
                    {
                        "name": name,
                        "yellow_s": 0.0,
                        "blue_s": 0.0,
                        "positive_half_s": 0.0,
                        "negative_half_s": 0.0,
                        "unknown_half_s": 0.0,
                    },
                )
                rec[f"{COLOUR_NAMES[c]}_s"] += 1
                pos = state.defends_positive(c)
                key = (
                    "unknown_half_s"
                    if side is None
                    else "positive_half_s"
                    if pos
                    else "negative_half_s"
                )
                rec[key] += 1

    bad_ids: Counter = Counter()  # robot ids beyond MAX_ROBOT_ID, ignored
    prev = None  # timestamp of the previous message
    seg_start = seg_end = None  # the current stretch of plausible timestamps
    counted_ns = 0  # duration of the stretches before it
    jumps = 0
    for ts, mtype, offset, pkt in decoded_messages(reader):
        n += 1
        if first_t is None:
            first_t = ts
            next_t = ts
            seg_start = seg_end = ts
        elif ts - prev > MAX_JUMP_NS or prev - ts > MAX_BACK_NS:
            # A clock that jumps (a bit flip, a restarted logger, a spliced file): the gap
            # is not counted, sampling restarts at the new time, and what was seen before
            # is forgotten (its timestamps belong to the other clock).
            jumps += 1
            if jumps <= MAX_JUMP_WARNINGS:
                way = "forward" if ts > prev else "back"
                reader._warn(
                    f"timestamp jumps {way} by {abs(ts - prev) / 1e9:.6g} s at byte offset "
                    f"{offset} (message {n}): the gap is not counted, sampling restarts there"
                )
            counted_ns += seg_end - seg_start
            seg_start = seg_end = ts
            next_t = ts
            for smp in (vision, tracker):
                smp.latest = ({}, {})
                smp.ball = None
        prev = ts
        seg_end = max(seg_end, ts)
        if last_t is None or ts > last_t:
            last_t = ts
        if ts >= next_t:
            # Samples after every robot went stale are empty: skip them, keeping the count;
            # so are those before anything was seen (no tick is placed where no data is).
            newest = (
                max(
                    (t for s in (vision, tracker) for d in s.latest for (t, _, _) in d.values()),
                    default=None,
                )
                if ts - next_t > stale_ns + period_ns
                else None
            )
            if newest is None and ts - next_t > stale_ns + period_ns:
                balls = [s.ball[0] for s in (vision, tracker) if s.ball is not None]
                newest = max(balls) if balls else next_t - stale_ns - 1
            while next_t <= ts:
                if newest is not None and next_t > newest + stale_ns:
                    skipped = (ts - next_t) // period_ns + 1
                    count_ticks(skipped)
                    next_t += skipped * period_ns
                    break
                tick(next_t)
                next_t += period_ns
        if mtype == REFEREE:
            state.update(pkt)
        elif mtype == TRACKER:
            frame = pkt.tracked_frame
            src = text(pkt.uuid) or text(pkt.source_name) or "?"
            if src not in tracker_ids:
                tracker_ids.append(src)
                if tracker_id is None:
                    tracker_id = src
            if src != tracker_id:
                tracker.stats["other tracker source ignored"] += 1
                continue
            tracker.packets += 1
            lat = tracker.latest
            for r in frame.robots:
                rid = r.robot_id
                c = rid.team_color
                if not 0 <= rid.id <= MAX_ROBOT_ID:
                    bad_ids[rid.id] += 1
                    continue
                if c == 1:
                    lat[YELLOW][rid.id] = (ts, r.pos.x * 1000.0, r.pos.y * 1000.0)
                elif c == 2:
                    lat[BLUE][rid.id] = (ts, r.pos.x * 1000.0, r.pos.y * 1000.0)
                if collect is not None and c in (1, 2) and r.HasField("orientation"):
                    tracker.orient[YELLOW if c == 1 else BLUE][rid.id] = r.orientation
            if collect is not None and len(frame.balls):
                b = frame.balls[0]
                tracker.ball = (ts, b.pos.x * 1000.0, b.pos.y * 1000.0)
        else:
            if pkt.HasField("detection"):
                det = pkt.detection
                vision.packets += 1
                cams[det.camera_id] += 1
                ly, lb = vision.latest
                for r in det.robots_yellow:
                    if r.robot_id <= MAX_ROBOT_ID:
                        ly[r.robot_id] = (ts, r.x, r.y)
                    else:
                        bad_ids[r.robot_id] += 1
                for r in det.robots_blue:
                    if r.robot_id <= MAX_ROBOT_ID:
                        lb[r.robot_id] = (ts, r.x, r.y)
                    else:
                        bad_ids[r.robot_id] += 1
                if collect is not None:
                    hy, hb = vision.heights
                    oy, ob = vision.orient
                    for r in det.robots_yellow:
                        if r.HasField("height") and r.height > 0:
                            hy[r.robot_id] = r.height
                        if r.HasField("orientation"):
                            oy[r.robot_id] = r.orientation
                    for r in det.robots_blue:
                        if r.HasField("height") and r.height > 0:
                            hb[r.robot_id] = r.height
                        if r.HasField("orientation"):
                            ob[r.robot_id] = r.orientation
                    if len(det.balls):
                        b = max(det.balls, key=lambda b: b.confidence)
                        vision.ball = (ts, b.x, b.y)
            if pkt.HasField("geometry"):
                field_size = geometry_of(pkt.geometry, calib, {}) or field_size
        if n % every == 0:
            yield LoadProgress(path, index, files, reader.bytes_read, reader.total_bytes, n)
    vision.finish(state.seen)
    tracker.finish(state.seen)
    yield LoadProgress(path, index, files, reader.bytes_read, reader.total_bytes, n)

    period_s = period_ns / 1e9
    if opts.source == "vision":
        used = vision
    elif opts.source == "tracker":
        used = tracker
    else:
        used = tracker if tracker.packets else vision
    used_name = "tracker" if used is tracker else "vision"
    summary = LogSummary(path=path, compressed=reader.compressed)
    summary.sha256 = reader.sha256()
    summary.bytes = reader.total_bytes
    summary.messages = {
        "total": sum(reader.by_type.values()),
        "by_type": {str(k): v for k, v in sorted(reader.by_type.items())},
    }
    summary.undecodable = {str(k): v for k, v in sorted(reader.undecodable.items())}
    summary.first_timestamp_ns = first_t
    summary.last_timestamp_ns = last_t
    # the stretches of plausible timestamps, without the gaps of clock jumps
    summary.duration_s = (counted_ns + seg_end - seg_start) / 1e9 if first_t is not None else 0.0
    if jumps > MAX_JUMP_WARNINGS:
        reader._warn(f"{jumps} timestamp jumps in all (the first {MAX_JUMP_WARNINGS} named)")
    if not state.seen:
        running_ticks += pre_referee_ticks
    summary.running_s = running_ticks * period_s
    summary.referee = state.seen
    summary.cameras = [
        {
            "id": int(cid),
            "frames": int(cams.get(cid, 0)),
            **({"position_mm": [round(float(v), 1) for v in calib[cid]]} if cid in calib else {}),
        }
        for cid in sorted(set(cams) | set(calib))
    ]
    summary.teams = [
        {k: (round(v * period_s, 3) if k != "name" else v) for k, v in t.items()}
        for t in teams.values()
    ]
    summary.tracker_sources = tracker_ids
    summary.source_used = used_name
    summary.samples = dict(used.stats)
    if field_size is not None:
        summary.field_geometry = {
            f.name: getattr(field_size, f.name)
            for f, _ in field_size.ListFields()
            if f.name not in ("field_lines", "field_arcs")
        }
    warnings = list(reader.warnings)
    if not state.seen:
        warnings.append(
            f"{path}: no referee messages: game state, team names and sides are "
            "unknown" + ("; all time counted as running" if opts.running_only else "")
        )
    if opts.source == "tracker" and not tracker.packets:
        warnings.append(f"{path}: --source tracker, but the log has no tracker packets")
    if bad_ids:
        warnings.append(
            f"{path}: {sum(bad_ids.values())} robot reports with ids above {MAX_ROBOT_ID} "
            f"({len(bad_ids)} distinct ids, e.g. {min(bad_ids)}) ignored: damaged frames"
        )
    if len(tracker_ids) > 1:
        warnings.append(f"{path}: {len(tracker_ids)} tracker sources; only {tracker_id!r} used")
    if opts.mirror and used.stats.get("side unknown, not mirrored"):
        warnings.append(
            f"{path}: {used.stats['side unknown, not mirrored']} samples had no "
            "known side (no blue_team_on_positive_half yet) and were not mirrored"
        )
    if opts.team.lower() not in ("all", "yellow", "blue") and opts.team not in teams:
        names = ", ".join(sorted(teams)) or "none"
        warnings.append(
            f"{path}: team {opts.team!r} does not appear in the referee messages (teams: {names})"
        )
    summary.warnings = warnings
    counts = used.grid.counts if raster is not None else None
    return LogOccupancy(counts, summary, calib, field_size, period_s)


def combine_summaries(summaries: list) -> dict:
    """One document for ``logs info``: totals at the top, each file under ``files``."""
    by_type: Counter = Counter()
    teams: dict = {}
    cameras: dict = {}
    warnings = []
    for s in summaries:
        by_type.update({k: v for k, v in s["messages"]["by_type"].items()})
        warnings.extend(s["warnings"])
        for t in s["teams"]:
            rec = teams.setdefault(t["name"], {k: 0.0 for k in t if k != "name"})
            for k, v in t.items():
                if k != "name":
                    rec[k] = round(rec.get(k, 0.0) + v, 3)
        for c in s["cameras"]:
            rec = cameras.setdefault(c["id"], {"id": c["id"], "frames": 0})
            rec["frames"] += c["frames"]
            if "position_mm" in c:
                rec["position_mm"] = c["position_mm"]
    return {
        "messages": {
            "total": sum(by_type.values()),
            "by_type": {k: by_type[k] for k in sorted(by_type, key=int)},
        },
        "warnings": warnings,
        "teams": [{"name": n, **v} for n, v in teams.items()],
        "duration_s": round(sum(s["duration_s"] for s in summaries), 6),
        "running_s": round(sum(s["running_s"] for s in summaries), 3),
        "cameras": [cameras[k] for k in sorted(cameras)],
        "files": summaries,
    }


# -- reading several logs at once, each in a process -------------------------------------------
_PROGRESS = None  # in a worker process: the queue its progress records go to


def report(progress) -> None:
    """From a worker process started by :func:`run_parallel`: send a progress record."""
    if _PROGRESS is not None:
        _PROGRESS.put(progress)


def _init_worker(queue) -> None:
    global _PROGRESS
    _PROGRESS = queue


def run_parallel(worker, tasks: list, jobs: int, cancel=None):
    """Run ``worker(task)`` (a module-level function) for every task in up to ``jobs``
    processes started fresh (spawn: never forked from a process with threads); a
    generator of the workers' progress records (see :func:`report`) returning their
    results in task order. ``cancel`` (a threading.Event) or Ctrl-C stops every worker at
    once; the tasks not finished then give None. A worker's error is raised here."""
    import multiprocessing as mp
    import queue as _queue

    ctx = mp.get_context("spawn")
    q = ctx.Queue()
    pool = ctx.Pool(max(1, min(jobs, len(tasks))), initializer=_init_worker, initargs=(q,))
    results: list = [None] * len(tasks)
    try:
        pending = {k: pool.apply_async(worker, (t,)) for k, t in enumerate(tasks)}
        while pending:
            if cancel is not None and cancel.is_set():
                pool.terminate()
                return results
            try:
                yield q.get(timeout=0.1)
            except _queue.Empty:
                pass
            for k in [k for k, task in pending.items() if task.ready()]:
                results[k] = pending.pop(k).get()
        while True:  # the last progress records
            try:
                yield q.get_nowait()
            except _queue.Empty:
                break
        pool.close()
        return results
    finally:
        pool.terminate()
        pool.join()
