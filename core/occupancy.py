"""From logged games to the robot distribution P_R: time-weighted occupancy sampling.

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

import csv
import math
from collections import Counter
from collections.abc import Generator
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from camplan.core.distribution import Distribution
from camplan.core.errors import CamplanError, FileFormatError, ParameterError
from camplan.core.field import Field
from camplan.core.logs import (
    REFEREE,
    TRACKER,
    TYPE_NAMES,
    LogReader,
    decoded_messages,
)
from camplan.core.model import Raster

YELLOW, BLUE = 0, 1
COLOUR_NAMES = ("yellow", "blue")

# Referee commands (ssl.md): running from NORMAL_START, FORCE_START or a free kick ...
_RUNNING_COMMANDS = {2, 3, 8, 9, 10, 11}
# ... and stages during which the game can run (halves and the shoot-out).
_PLAYING_STAGES = {1, 4, 7, 10, 12}
STAGE_NAMES = [
    "NORMAL_FIRST_HALF_PRE",
    "NORMAL_FIRST_HALF",
    "NORMAL_HALF_TIME",
    "NORMAL_SECOND_HALF_PRE",
    "NORMAL_SECOND_HALF",
    "EXTRA_TIME_BREAK",
    "EXTRA_FIRST_HALF_PRE",
    "EXTRA_FIRST_HALF",
    "EXTRA_HALF_TIME",
    "EXTRA_SECOND_HALF_PRE",
    "EXTRA_SECOND_HALF",
    "PENALTY_SHOOTOUT_BREAK",
    "PENALTY_SHOOTOUT",
    "POST_GAME",
]
SOURCES = ("auto", "vision", "tracker")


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
        for name, hi in (("rate_hz", 1000.0), ("staleness_s", 60.0)):
            v = getattr(self, name)
            if (
                isinstance(v, bool)
                or not isinstance(v, (int, float))
                or not (math.isfinite(v) and 0 < v <= hi)
            ):
                raise ParameterError(name, f"must be a positive number up to {hi:g}, got {v!r}")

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


class _GameState:
    def __init__(self):
        self.seen = False
        self.command = None
        self.stage = None
        self.names = [None, None]  # yellow, blue
        self.blue_positive = None  # None: unknown

    def update(self, ref) -> None:
        self.seen = True
        if ref.HasField("command"):
            self.command = ref.command
        if ref.HasField("stage"):
            self.stage = ref.stage
        if ref.HasField("yellow") and ref.yellow.HasField("name"):
            self.names[YELLOW] = ref.yellow.name
        if ref.HasField("blue") and ref.blue.HasField("name"):
            self.names[BLUE] = ref.blue.name
        if ref.HasField("blue_team_on_positive_half"):
            self.blue_positive = ref.blue_team_on_positive_half

    def running(self) -> bool:
        if self.command not in _RUNNING_COMMANDS:
            return False
        return self.stage is None or self.stage in _PLAYING_STAGES

    def defends_positive(self, colour: int):
        if self.blue_positive is None:
            return None
        return self.blue_positive if colour == BLUE else not self.blue_positive


class _Grid:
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
        self.grid = _Grid(raster)
        # Samples before the first referee message: kept aside until the end of the log
        # says whether it has referee messages at all (then they have no game state).
        self.pending = _Grid(raster)
        self.pending_stats = Counter()
        self.stats = Counter()
        self.packets = 0
        # for replays only: robot heights (colour, id) -> mm, and the latest ball (t, x, y)
        self.heights = ({}, {})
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
    state = _GameState()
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

    for ts, mtype, _, pkt in decoded_messages(reader):
        n += 1
        if first_t is None:
            first_t = ts
            next_t = ts
        if last_t is None or ts > last_t:
            last_t = ts
        if ts >= next_t:
            # Samples after every robot went stale are empty: skip them, keeping the count.
            newest = (
                max(
                    (t for s in (vision, tracker) for d in s.latest for (t, _, _) in d.values()),
                    default=None,
                )
                if ts - next_t > stale_ns + period_ns
                else None
            )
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
            src = pkt.uuid or pkt.source_name or "?"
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
                if c == 1:
                    lat[YELLOW][rid.id] = (ts, r.pos.x * 1000.0, r.pos.y * 1000.0)
                elif c == 2:
                    lat[BLUE][rid.id] = (ts, r.pos.x * 1000.0, r.pos.y * 1000.0)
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
                    ly[r.robot_id] = (ts, r.x, r.y)
                for r in det.robots_blue:
                    lb[r.robot_id] = (ts, r.x, r.y)
                if collect is not None:
                    hy, hb = vision.heights
                    for r in det.robots_yellow:
                        if r.HasField("height") and r.height > 0:
                            hy[r.robot_id] = r.height
                    for r in det.robots_blue:
                        if r.HasField("height") and r.height > 0:
                            hb[r.robot_id] = r.height
                    if len(det.balls):
                        b = max(det.balls, key=lambda b: b.confidence)
                        vision.ball = (ts, b.x, b.y)
            if pkt.HasField("geometry"):
                field_size = _geometry(pkt.geometry, calib, {}) or field_size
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
    summary.duration_s = (last_t - first_t) / 1e9 if first_t is not None else 0.0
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


# -- several logs into one distribution --------------------------------------------------------
@dataclass
class OccupancyResult:
    distribution: Distribution
    summaries: list
    calibrations: dict
    field_size: object | None
    warnings: list


def gaussian_smooth(counts: np.ndarray, sigma_mm: float, step: float) -> np.ndarray:
    """Separable Gaussian smoothing with sigma in mm; mass is kept on the raster."""
    if sigma_mm <= 0:
        return counts
    s = sigma_mm / step
    r = max(1, int(math.ceil(4 * s)))
    k = np.exp(-0.5 * (np.arange(-r, r + 1) / s) ** 2)
    k /= k.sum()
    out = counts.astype(np.float64)
    for axis in (0, 1):
        out = np.apply_along_axis(lambda v: np.convolve(v, k, mode="same"), axis, out)
    return out


def distribution_steps(
    paths,
    raster: Raster,
    opts: OccupancyOptions = OccupancyOptions(),
    sigma_mm: float = 0.0,
    cancel=None,
) -> Generator[LoadProgress, None, OccupancyResult]:
    """Read every log (or positions CSV, or saved grid) in ``paths`` into one distribution.

    Logs combine weighted by the time each contributes (their sample counts add up).
    ``cancel`` (a threading.Event) ends reading early; what was read is kept, with a warning.
    """
    paths = [Path(p) for p in paths]
    if not paths:
        raise ParameterError("logs", "no input files given")
    sigma_mm = float(sigma_mm)
    if not math.isfinite(sigma_mm) or sigma_mm < 0:
        raise ParameterError("sigma", f"must be a non-negative number of mm, got {sigma_mm!r}")
    total = np.zeros(raster.shape)
    summaries, warnings, sources = [], [], []
    calib: dict = {}
    field_size = None
    for i, p in enumerate(paths):
        if cancel is not None and cancel.is_set():
            warnings.append(f"cancelled before {p}: not read")
            break
        kind = _input_kind(p)
        if kind == "csv":
            counts, info = positions_csv(p, raster)
            total += counts
            sources.append(info)
            warnings.extend(info.get("warnings", []))
            yield LoadProgress(str(p), i, len(paths), info["bytes"], info["bytes"], 0)
            continue
        if kind == "npz":
            d = Distribution.load(p)
            if d.p.shape != raster.shape or not np.allclose(d.x_mm, raster.x):
                raise FileFormatError(
                    p,
                    f"grid is {d.p.shape[0]} x {d.p.shape[1]}, the raster "
                    f"is {raster.nx} x {raster.ny}: choose the same preset "
                    "and --grid-step",
                )
            c = d.counts if d.counts is not None and d.counts.sum() > 0 else d.p
            total += c
            sources.append({"path": str(p), "kind": "grid", "sha256": d.sha256})
            yield LoadProgress(str(p), i, len(paths), 1, 1, 0)
            continue
        gen = read_log_steps(p, raster, opts, i, len(paths))
        try:
            while True:
                prog = next(gen)
                yield prog
                if cancel is not None and cancel.is_set():
                    gen.close()
                    raise _Cancelled
        except StopIteration as stop:
            occ = stop.value
        except _Cancelled:
            warnings.append(f"{p}: cancelled while reading: this log was left out")
            break
        total += occ.counts
        summaries.append(occ.summary)
        warnings.extend(occ.summary.warnings)
        calib.update(occ.calibrations)
        field_size = occ.field_size or field_size
        sources.append(
            {
                "path": str(p),
                "kind": "log",
                "sha256": occ.summary.sha256,
                "bytes": occ.summary.bytes,
                "source": occ.summary.source_used,
                "duration_s": occ.summary.duration_s,
                "running_s": occ.summary.running_s,
                "samples": occ.summary.samples.get("counted", 0),
            }
        )
    if total.sum() <= 0:
        detail = "; ".join(warnings[-3:]) if warnings else ""
        raise CamplanError(
            "no robot positions were counted from "
            + ", ".join(str(p) for p in paths)
            + (f" ({detail})" if detail else "")
        )
    p = gaussian_smooth(total, sigma_mm, raster.step)
    meta = {
        "sources": sources,
        "team": opts.team,
        "options": {**opts.to_dict(), "sigma_mm": sigma_mm},
        "raster": raster.to_dict(),
        "summary": [s.to_dict() for s in summaries],
        "warnings": warnings,
    }
    label = paths[0].name if len(paths) == 1 else f"{len(paths)} inputs"
    dist = Distribution(raster.x, raster.y, p, counts=total, source=label, meta=meta)
    return OccupancyResult(dist, summaries, calib, field_size, warnings)


class _Cancelled(Exception):
    pass


def _input_kind(p: Path) -> str:
    try:
        with open(p, "rb") as fh:
            head = fh.read(12)
    except FileNotFoundError:
        raise FileFormatError(p, "no such file") from None
    except OSError as e:
        raise FileFormatError(p, f"cannot be opened ({e.strerror})") from None
    if head.startswith(b"PK"):
        return "npz"
    if p.suffix.lower() == ".csv":
        return "csv"
    return "log"


def positions_csv(path, raster: Raster):
    """Counts from a CSV of positions ``x_mm,y_mm[,weight]`` (a header line is allowed)."""
    path = Path(path)
    grid = _Grid(raster)
    outside = 0
    rows = 0
    try:
        fh = open(path, newline="", encoding="utf-8")  # noqa: SIM115
    except OSError as e:
        raise FileFormatError(path, f"cannot be opened ({e.strerror})") from None
    with fh:
        try:
            for lineno, row in enumerate(csv.reader(fh), start=1):
                if not row or all(not c.strip() for c in row) or row[0].lstrip().startswith("#"):
                    continue
                try:
                    vals = [float(c) for c in row]
                except ValueError:
                    if lineno == 1:
                        continue  # header
                    raise FileFormatError(
                        path,
                        f"line {lineno}: expected numbers x_mm,y_mm"
                        f"[,weight], got {','.join(row)!r}",
                    ) from None
                if len(vals) not in (2, 3) or not all(math.isfinite(v) for v in vals):
                    raise FileFormatError(path, f"line {lineno}: expected 2 or 3 finite numbers")
                w = vals[2] if len(vals) == 3 else 1.0
                if w < 0:
                    raise FileFormatError(path, f"line {lineno}: negative weight {w:g}")
                if not grid.add(vals[0], vals[1], w):
                    outside += 1
                rows += 1
        except UnicodeDecodeError as e:
            raise FileFormatError(path, f"not a text CSV ({e.reason} at byte {e.start})") from None
    counts = grid.counts
    info = {"path": str(path), "kind": "positions", "rows": rows, "bytes": path.stat().st_size}
    if outside:
        info["warnings"] = [
            f"{path}: {outside} of {rows} positions lie outside the raster area and were dropped"
        ]
    return counts, info


def field_from_geometry(geo, name: str = "from log") -> Field | None:
    """A Field from an SSL_GeometryFieldSize, or None when it lacks the length or width."""
    if geo is None or not geo.field_length or not geo.field_width:
        return None

    def get(attr, default):
        v = getattr(geo, attr)
        return float(v) if geo.HasField(attr) and v > 0 else default

    boundary = get("boundary_width", 300.0)
    return Field(
        name=name,
        length=float(geo.field_length),
        width=float(geo.field_width),
        margin_touch=boundary,
        margin_goal=get("boundary_width_goal_line", boundary),
        goal_width=get("goal_width", 1000.0),
        goal_depth=get("goal_depth", 180.0),
        goal_height=get("goal_height", 160.0),
        defense_depth=get("penalty_area_depth", 1000.0),
        defense_width=get("penalty_area_width", 2000.0),
        defense_rounded=False,
        center_circle_radius=get("center_circle_radius", 500.0),
        line_width=get("line_thickness", 10.0),
        robots_per_team=11 if geo.field_length > 10000 else 6,
    )


_GEOMETRY_TO_FIELD = {
    "field_length": "length",
    "field_width": "width",
    "boundary_width": "margin_touch",
    "boundary_width_goal_line": "margin_goal",
    "goal_width": "goal_width",
    "goal_depth": "goal_depth",
    "penalty_area_depth": "defense_depth",
    "penalty_area_width": "defense_width",
    "center_circle_radius": "center_circle_radius",
}


def compare_fields(geo, chosen: Field) -> list:
    """Where the field size a log reports (SSL_GeometryFieldSize) differs from ``chosen``.

    Only what the log actually states is compared.
    """
    if geo is None:
        return []
    out = []
    for attr, name in _GEOMETRY_TO_FIELD.items():
        if not geo.HasField(attr) or getattr(geo, attr) <= 0:
            continue
        a, b = float(getattr(geo, attr)), float(getattr(chosen, name))
        if abs(a - b) > 0.5:
            out.append(f"{attr} {a:g} mm in the log, {name} {b:g} mm in {chosen.name}")
    return out


def _geometry(geo, calib: dict, intr: dict):
    """Take the camera positions (and intrinsics) of a geometry packet; its field size."""
    for c in geo.calib:
        if c.HasField("derived_camera_world_tx"):
            calib[c.camera_id] = (
                c.derived_camera_world_tx,
                c.derived_camera_world_ty,
                c.derived_camera_world_tz,
            )
            intr[c.camera_id] = (c.focal_length, c.pixel_image_width, c.pixel_image_height)
    return geo.field if geo.HasField("field") else None


@dataclass
class GeometryScan:
    field_size: object | None
    calibrations: dict  # camera id -> (x, y, z) mm
    warnings: list
    intrinsics: dict = field(default_factory=dict)  # camera id -> (focal px, width, height)


def scan_geometry(path, max_messages: int = 200_000) -> GeometryScan:
    """Field size and camera calibrations from the first geometry packets of a log.

    Reads until it has a field size and has seen calibrations for a while (geometry is
    sent periodically), or ``max_messages`` messages.
    """
    field_size = None
    calib: dict = {}
    intr: dict = {}
    with LogReader(path) as reader:
        since = None
        for n, (_, mtype, _, pkt) in enumerate(decoded_messages(reader)):
            if n >= max_messages:
                break
            if mtype in (REFEREE, TRACKER) or not pkt.HasField("geometry"):
                if since is not None and n - since > 2000:
                    break
                continue
            field_size = _geometry(pkt.geometry, calib, intr) or field_size
            since = n if since is None else since
        warnings = list(reader.warnings)
    return GeometryScan(field_size, calib, warnings, intr)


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


def summary_text(doc: dict) -> str:
    lines = []
    for s in doc["files"]:
        kind = "gzip" if s["compressed"] else "uncompressed"
        lines.append(f"{s['path']} ({kind}, {s['bytes']} bytes, sha256 {s['sha256'][:12]}...)")
        lines.append(
            f"  duration {s['duration_s']:.1f} s, running game time "
            f"{s['running_s']:.1f} s" + ("" if s["referee"] else " (no referee messages)")
        )
        types = ", ".join(
            f"{TYPE_NAMES.get(int(k), 'type ' + k)} {v}"
            for k, v in s["messages"]["by_type"].items()
        )
        lines.append(f"  messages {s['messages']['total']}: {types or 'none'}")
        if s["undecodable"]:
            lines.append(
                "  undecodable: "
                + ", ".join(
                    f"{TYPE_NAMES.get(int(k), 'type ' + k)} {v}"
                    for k, v in s["undecodable"].items()
                )
            )
        for c in s["cameras"]:
            pos = c.get("position_mm")
            lines.append(
                f"  camera {c['id']}: {c['frames']} frames"
                + (f", at x {pos[0]:g}, y {pos[1]:g}, z {pos[2]:g} mm" if pos else "")
            )
        for t in s["teams"]:
            lines.append(
                f"  team {t['name']}: yellow {t['yellow_s']:.1f} s, blue "
                f"{t['blue_s']:.1f} s; defends -x {t['negative_half_s']:.1f} s, +x "
                f"{t['positive_half_s']:.1f} s, side unknown {t['unknown_half_s']:.1f} s"
            )
        if s["field_geometry"]:
            g = s["field_geometry"]
            lines.append(
                f"  field {g.get('field_length')} x {g.get('field_width')} mm, "
                f"boundary {g.get('boundary_width')} mm"
            )
    for w in doc["warnings"]:
        lines.append(f"warning: {w}")
    return "\n".join(lines) + "\n"
