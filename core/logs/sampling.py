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

Reading is two steps: :func:`sample_log_steps` reads a log into its samples
(:class:`~camplan.core.logs.samplecache.LogSamples`: the fresh robots of every
sample time with the game state; what the sample cache keeps), and
:func:`bin_samples` applies the team, mirroring, running-time and raster options.
Only the frames a sample needs are decoded (see :class:`_Pending`).
"""

from __future__ import annotations

import gc
import math
import threading
from array import array
from bisect import bisect_left
from collections import Counter, defaultdict
from collections.abc import Generator
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from typing import Any, ClassVar

import numpy as np
from google.protobuf.message import DecodeError

from camplan.core.errors import ParameterError
from camplan.core.logs.reader import (
    _REFEREE,
    REFEREE,
    TRACKER,
    TRACKER_HEAD,
    VISION_2010,
    VISION_2014,
    VISION_HEAD,
    VISION_TYPES,
    LogReader,
    Undecodable,
    vision_packet,
)
from camplan.core.logs.referee import (  # noqa: F401
    BLUE,
    COLOUR_NAMES,
    STAGE_NAMES,
    YELLOW,
    GameState,
    state_words,
    text,
)
from camplan.core.logs.samplecache import LogSamples, SampleCache
from camplan.core.logs.venue import geometry_of, merged_field
from camplan.core.model.parameters import Raster
from camplan.core.validate import number
from camplan.resources import ssl_tracker_pb2, ssl_vision_pb2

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

    kind: ClassVar[str] = "reading"

    path: str
    index: int
    files: int
    bytes_read: int
    total_bytes: int
    messages: int
    cached: bool = False  # the samples of an earlier read of the same bytes were taken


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
    """The latest report of every robot from one source, and the samples taken from it.

    With ``record``, every sample time's fresh robots are kept as groups (the sample time's
    game state, a colour, how many) and their positions: the :class:`LogSamples` that
    :func:`bin_samples` turns into counts.
    """

    def __init__(self, record: bool):
        self.latest: tuple[dict, dict] = ({}, {})  # per colour: robot id -> (t_ns, x, y)
        self.packets = 0
        self.stats: Counter = Counter()  # reasons found while reading (other tracker source)
        self.record = record
        self.points = _Points()
        # for replays only: robot heights (colour, id) -> mm, and the latest ball (t, x, y)
        self.heights: tuple[dict, dict] = ({}, {})
        # per colour: robot id -> orientation (rad), for the replay
        self.orient: tuple[dict, dict] = ({}, {})
        self.ball = None

    def sample(self, t_ns, stale_ns, state_id) -> None:
        if not self.record:
            return
        oldest = t_ns - stale_ns
        for colour, latest in zip((YELLOW, BLUE), self.latest, strict=True):
            if latest:
                # the fresh robots' x, y, x, y, ...
                xy = [v for (ts, x, y) in latest.values() if ts >= oldest for v in (x, y)]
                if xy:
                    self.points.add(state_id, colour, xy)


def _finite_points(sampler) -> int:
    """How many finite robot positions ``sampler``'s samples hold."""
    xy = sampler.points.array()
    return int(np.isfinite(xy).all(axis=1).sum()) if len(xy) else 0


class _Points:
    """The samples' groups and (x, y) float64 positions, packed as they come (8 bytes a
    number: a long log's samples take a few MB)."""

    def __init__(self):
        self.xy = array("d")  # x, y, x, y, ...
        self.groups = array("q")  # state id, colour, n: three numbers a group

    def add(self, state_id, colour, xy) -> None:
        """A group of robots: ``xy`` their x, y, x, y, ..."""
        self.groups.extend((state_id, colour, len(xy) >> 1))
        self.xy.fromlist(xy)

    def array(self) -> np.ndarray:
        return np.frombuffer(self.xy, dtype=np.float64).reshape(-1, 2)

    def group_array(self) -> np.ndarray:
        return np.frombuffer(self.groups, dtype=np.int64).reshape(-1, 3)


class _Pending:
    """Detection frames (or tracker packets) not decoded yet, per camera (or source).

    A robot's report counts at a sample time when it is that robot's latest. Of the frames
    a camera sent since the last sample time, its newest is decoded. An older one is
    decoded only when the newest lacks a robot the camera reported within the staleness
    window (the robot left its view, or was missed in the newest frame): then the camera's
    frames are decoded from the newest back until every such robot's latest report is
    found (a later report by another camera settles it too). A camera's first frames, and
    all frames when ``eager`` (the replay, which reads balls and heights too), are all
    decoded. Reports are applied latest first wins, so a robot two cameras report takes
    the later report, as when every frame is decoded.

    What this leaves out: a robot that a camera had not reported for the staleness window,
    that appears in one of its frames between two sample times and is missing from its
    newest, and that no later frame of another camera reports (a one-frame ghost
    detection, say). Every frame decoded, it would count at the sample time with that
    report; here it counts from the next frame that is decoded. On the test games (and
    the benchmark's) the counts are the same cell by cell as with every frame decoded;
    on logs made to miss most reports they can differ.
    """

    def __init__(self, decode, eager: bool, stale_ns: int):
        self.decode = decode  # payload -> (list of (colour, id, x, y), packet) or None
        self.eager = eager
        self.stale_ns = stale_ns
        # key -> [(FrameBlock, index)]; the stream offset orders them as the file
        self.frames: defaultdict = defaultdict(list)
        self.reported: dict = {}  # key -> per colour {id: (ts, x, y) of its latest report}
        self.decoded = 0
        self.counts: Counter = Counter()  # key -> frames added (counted when consumed)

    def clear(self) -> None:
        self.count()
        self.frames.clear()
        self.reported.clear()

    def count(self) -> Counter:
        """Frames added per key (all of them: call when reading ends)."""
        for key, lst in self.frames.items():
            self.counts[key] += len(lst)
            self.frames[key] = []
        return self.counts

    def resolve(self, und, latest, keep: bool) -> list:
        """Decode what the sample now needs and bring ``latest`` (per colour: robot id ->
        (t_ns, x, y)) up to date; with ``keep`` the frames decoded, as (seq, ts, packet)
        in file order (for the replay's balls and heights)."""
        stale = self.stale_ns
        decode = self.decode
        kept: list = []
        newest = []  # (seq, yellow, blue) of every camera's newest frame
        work = []
        counts = self.counts
        for key, lst in self.frames.items():
            if not lst:
                continue
            counts[key] += len(lst)
            first = key not in self.reported
            rep: tuple[dict, dict] = self.reported.setdefault(key, ({}, {}))
            j = len(lst) - 1
            got = None
            while j >= 0 and got is None:
                block, k = lst[j]
                ts, mtype, seq, payload = block.frame(k)
                got = decode(payload, ts)
                self.decoded += 1
                j -= 1
                if got is None:
                    und.later(mtype, seq)
            if got is None:
                lst.clear()
                continue
            ys, bs, pkt = got
            newest.append((seq, ys, bs))
            if keep:
                kept.append((seq, ts, pkt))
            # the robots this camera reported lately that its newest frame lacks
            ry, rb = rep
            ry.update(ys)
            rb.update(bs)
            need: set | None
            if self.eager or first:
                need = None
            elif len(ry) == len(ys) and len(rb) == len(bs):
                need = set()  # it reported lately only the robots its newest frame has
            else:
                need = set()
                for c, r in ((YELLOW, ry), (BLUE, rb)):
                    for rid, v in list(r.items()):
                        if v[0] == ts:
                            continue
                        if ts - v[0] <= stale:
                            need.add((c, rid))
                        else:
                            del r[rid]  # stale: it no longer counts
            if need is None or need:
                work.append((lst, j, need, rep))
            else:
                lst.clear()
        # the newest frames in file order: a robot two cameras report takes the later
        if len(newest) > 1:
            newest.sort(key=lambda f: f[0])
        ly, lb = latest
        for _, ys, bs in newest:
            ly.update(ys)
            lb.update(bs)
        if not work:
            return kept
        # Back from the newest where a robot is missing, until its latest report is found;
        # a report decoded for a later frame (of another camera too) settles it.
        best: dict = {}  # robot -> the latest frame (seq) decoded that reports it

        def best_of(robot):
            """best[robot], filled from the newest frames when first asked for."""
            seq = best.get(robot)
            if seq is None:
                colour, rid = robot
                seq = -1
                for s, ys, bs in newest:  # in file order: the last that reports it
                    if rid in (bs if colour == BLUE else ys):
                        seq = s
                best[robot] = seq
            return seq

        for lst, j, need, rep in work:
            ry, rb = rep
            while j >= 0:
                block, k = lst[j]
                ts, mtype, seq = block.ts[k], block.type[k], block.offset[k]
                j -= 1
                if need is not None:
                    need = {r for r in need if best_of(r) < seq}
                    if not need:
                        break
                got = decode(block.frame(k)[3], ts)
                self.decoded += 1
                if got is None:
                    und.later(mtype, seq)
                    continue
                ys, bs, pkt = got
                if keep:
                    kept.append((seq, ts, pkt))
                for c, group, r, lat in ((YELLOW, ys, ry, ly), (BLUE, bs, rb, lb)):
                    # within a frame the last report of an id wins (as in file order)
                    for rid, v in group.items():
                        robot = (c, rid)
                        if best_of(robot) <= seq:
                            best[robot] = seq
                            lat[rid] = v
                        if r.get(rid, (-1,))[0] < ts:
                            r[rid] = v
                        if need is not None:
                            need.discard(robot)
            lst.clear()
        if len(kept) > 1:
            kept.sort(key=lambda f: f[0])
        return kept


def _vision_frame(bad_ids):
    vision = ssl_vision_pb2.SSL_WrapperPacket.FromString
    top = MAX_ROBOT_ID

    def decode(payload, ts):
        try:
            pkt = vision(payload)
        except DecodeError:
            return None
        det = pkt.detection
        # an id twice in a frame: its last report (as in file order)
        ys = {r.robot_id: (ts, r.x, r.y) for r in det.robots_yellow}
        bs = {r.robot_id: (ts, r.x, r.y) for r in det.robots_blue}
        for rows, group in ((ys, det.robots_yellow), (bs, det.robots_blue)):
            if rows and max(rows) > top:
                for r in group:
                    if r.robot_id > top:
                        bad_ids[r.robot_id] += 1
                for rid in [rid for rid in rows if rid > top]:
                    del rows[rid]
        return ys, bs, pkt

    return decode


def _tracker_frame(bad_ids):
    tracker = ssl_tracker_pb2.TrackerWrapperPacket.FromString

    def decode(payload, ts):
        try:
            pkt = tracker(payload)
        except DecodeError:
            return None
        ys: dict = {}
        bs: dict = {}
        for r in pkt.tracked_frame.robots:
            rid = r.robot_id
            if not 0 <= rid.id <= MAX_ROBOT_ID:
                bad_ids[rid.id] += 1
                continue
            c = rid.team_color
            if c == 1:
                ys[rid.id] = (ts, r.pos.x * 1000.0, r.pos.y * 1000.0)
            elif c == 2:
                bs[rid.id] = (ts, r.pos.x * 1000.0, r.pos.y * 1000.0)
        return ys, bs, pkt

    return decode


def _apply_vision(smp, frames) -> None:
    """The replay's extras (heights, orientations, the ball) from decoded frames."""
    for _, ts, pkt in frames:
        det = pkt.detection
        hy, hb = smp.heights
        oy, ob = smp.orient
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
            smp.ball = (ts, b.x, b.y)


def _apply_tracker(smp, frames) -> None:
    """The replay's extras (orientations, the ball) from decoded tracker packets."""
    for _, ts, pkt in frames:
        frame = pkt.tracked_frame
        for r in frame.robots:
            c = r.robot_id.team_color
            if c in (1, 2) and r.HasField("orientation") and 0 <= r.robot_id.id <= MAX_ROBOT_ID:
                smp.orient[YELLOW if c == 1 else BLUE][r.robot_id.id] = r.orientation
        if len(frame.balls):
            b = frame.balls[0]
            smp.ball = (ts, b.pos.x * 1000.0, b.pos.y * 1000.0)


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
    # where the cameras' frames came from: {"used": {camera id (text): "vision-2014" or
    # "vision-2010"}, "duplicates": frames of the other stream skipped}
    vision_streams: dict = field(default_factory=dict)
    # logged time (s) per referee state, "STAGE, COMMAND" (see referee.state_words)
    referee_states: dict = field(default_factory=dict)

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
    cache: SampleCache | None = None,
) -> Generator[LoadProgress, None, LogOccupancy]:
    """Read one log; yields :class:`LoadProgress` every ``every`` messages.

    With ``raster=None`` nothing is counted (the summary only, as for ``logs info``).
    ``collect(t_ns, running, vision, tracker)``, if given, is called at every sample time
    with the two samplers (their latest robots, heights and ball), for replays; then every
    frame is decoded. ``cache`` (a :class:`SampleCache`) keeps the log's samples: a log
    read before with the same sampling options is not read again.
    Raises :class:`camplan.core.logs.reader.LogError` if the file cannot be a log.
    """
    if collect is None and cache is not None:
        samples = yield from sample_log_steps(path, opts, index, files, every, cache)
        return bin_samples(samples, raster, opts)
    reader = LogReader(path)
    try:
        samples = yield from _read(reader, opts, index, files, every, collect)
    finally:
        reader.close()
    if collect is not None:
        return LogOccupancy(None, LogSummary(**samples.summary), {}, None, samples.period_s)
    return bin_samples(samples, raster, opts)


def sample_log_steps(
    path,
    opts: OccupancyOptions = OccupancyOptions(),
    index: int = 0,
    files: int = 1,
    every: int = 4096,
    cache: SampleCache | None = None,
) -> Generator[LoadProgress, None, LogSamples]:
    """The samples of one log (:class:`LogSamples`), from ``cache`` when it has them
    (keyed by the file's sha256 and the sampling options), else read (and then kept)."""
    key_opts = sampling_key(opts)
    reader = LogReader(path)  # checks that the file can be a log before anything else
    try:
        notes: list = []
        ident = cache.identity(path) if cache is not None else None
        if cache is not None:
            # The file's sha256: kept from an earlier read while the file is as it was
            # then (see SampleCache.known_sha256), else computed now, once (not again as
            # the file is read).
            sha = cache.known_sha256(path) or cache.file_sha256(path)
            reader.known_sha256(sha)
            found = cache.get(sha, key_opts, notes, check=lambda s: _samples_problem(s, sha))
            if found is not None:
                size = reader.total_bytes
                total = (found.summary.get("messages") or {}).get("total", 0)
                yield LoadProgress(str(path), index, files, size, size,
                                   int(total) if isinstance(total, int) else 0, True)  # fmt: skip
                return _as_read_from(found, str(path))
        samples = yield from _read(reader, opts, index, files, every, None)
    finally:
        reader.close()
    if cache is not None and cache.identity(path) == ident:  # (not written to while read)
        cache.put(samples.summary["sha256"], key_opts, samples)
        cache.remember_sha256(path, samples.summary["sha256"], ident)
        samples.summary["warnings"] = samples.summary["warnings"] + [
            f"{path}: {note}" for note in notes
        ]
    return samples


def _as_read_from(samples: LogSamples, path: str) -> LogSamples:
    """Cached samples as if read from ``path`` (the same bytes under another name, say):
    the summary's path and the warnings that name the file."""
    old = samples.summary["path"]
    if old != path:
        samples.summary["path"] = path
        samples.summary["warnings"] = [
            f"{path}: {w[len(old) + 2 :]}" if w.startswith(f"{old}: ") else w
            for w in samples.summary["warnings"]
        ]
    return samples


_SUMMARY_TYPES: dict[str, Any] = {
    "path": str,
    "sha256": str,
    "bytes": int,
    "compressed": bool,
    "messages": dict,
    "undecodable": dict,
    "duration_s": (int, float),
    "first_timestamp_ns": (int, type(None)),
    "last_timestamp_ns": (int, type(None)),
    "running_s": (int, float),
    "cameras": list,
    "teams": list,
    "referee": bool,
    "tracker_sources": list,
    "source_used": str,
    "samples": dict,
    "field_geometry": (dict, type(None)),
    "warnings": list,
    "vision_streams": dict,
    "referee_states": dict,
}
_TEAM_KEYS = ("yellow_s", "blue_s", "positive_half_s", "negative_half_s", "unknown_half_s")


def _samples_problem(s: LogSamples, sha256: str) -> str | None:
    """What in cached samples is not what this version writes (checked before they are
    used: an entry that passes its checksum can still come from another version)."""
    d = s.summary
    if set(d) != set(_SUMMARY_TYPES):
        return "its summary has other fields"
    for k, t in _SUMMARY_TYPES.items():
        if not isinstance(d[k], t) or (t is int and isinstance(d[k], bool)):
            return f"its summary's {k} is not what camplan writes"
    if d["sha256"] != sha256 or d["source_used"] not in ("vision", "tracker"):
        return "its summary is not this log's"
    m = d["messages"]
    if not isinstance(m.get("total"), int) or not isinstance(m.get("by_type"), dict):
        return "its message counts are malformed"
    for counts in (m["by_type"], d["undecodable"], d["samples"]):
        if not all(isinstance(k, str) and type(v) is int for k, v in counts.items()):
            return "its counts are malformed"
    for c in d["cameras"]:
        if not (isinstance(c, dict) and type(c.get("id")) is int and type(c.get("frames")) is int):
            return "its cameras are malformed"
    for t in d["teams"]:
        if not (
            isinstance(t, dict)
            and isinstance(t.get("name"), str)
            and set(t) == {"name", *_TEAM_KEYS}
            and all(isinstance(t[k], (int, float)) for k in _TEAM_KEYS)
        ):
            return "its teams are malformed"
    if not all(isinstance(x, str) for x in (*d["warnings"], *d["tracker_sources"])):
        return "its warnings are malformed"
    if not 0 <= s.reader_warnings <= len(d["warnings"]):
        return "its warnings are malformed"
    for xyz in s.calibrations.values():
        if len(xyz) != 3:
            return "its camera positions are malformed"
    if s.field_size is not None:
        try:
            ssl_vision_pb2.SSL_GeometryFieldSize.FromString(s.field_size)
        except DecodeError:
            return "its field geometry does not decode"
    if not (isinstance(s.period_s, float) and 0 < s.period_s <= 1 / MIN_RATE_HZ):
        return "its sample period is malformed"
    return None


def sampling_key(opts: OccupancyOptions) -> dict:
    """The options the samples depend on (the rest applies when they are binned)."""
    return {"source": opts.source, "rate_hz": opts.rate_hz, "staleness_s": opts.staleness_s}


def _geometry(payload, calib, und, msg, raw=None):
    """The field size of a vision packet with geometry (either stream: a legacy packet's
    is converted; its calibrations go to ``calib`` and, whole, to ``raw``), or None; an
    undecodable one is counted."""
    try:
        geo = vision_packet(payload, msg[1]).geometry
    except DecodeError:
        und.later(msg[1], msg[2])
        return None
    return geometry_of(geo, calib, {}, raw)


#: While a log is read, the cyclic garbage collector runs every this many new objects, not
#: Python's default 700: reading makes hundreds of thousands of small objects (frame
#: handles, reports), none of them in a cycle (measured: a read 7 % faster).
READ_GC_THRESHOLD = 20000
#: Reentrant: the collector can run inside the lock's block (any allocation may start
#: it) and finalize a read abandoned in a reference cycle, whose ``finally`` takes the
#: lock again in the same thread; a plain Lock deadlocks there (a test shows it).
_GC_LOCK = threading.RLock()
_GC_STATE: dict = {"depth": 0, "saved": None}


@contextmanager
def _fewer_collections():
    """Raise the collector's first threshold while any read runs (threads included), and
    restore it when the last one ends; a collector that is off stays off."""
    with _GC_LOCK:
        if _GC_STATE["depth"] == 0:
            saved = gc.get_threshold()
            _GC_STATE["saved"] = saved
            if saved[0]:
                gc.set_threshold(max(saved[0], READ_GC_THRESHOLD), *saved[1:])
        _GC_STATE["depth"] += 1
    try:
        yield
    finally:
        with _GC_LOCK:
            _GC_STATE["depth"] -= 1
            if _GC_STATE["depth"] == 0:
                gc.set_threshold(*_GC_STATE["saved"])


def _read(reader, opts, index, files, every, collect=None, decode_all=False):
    """Read a log into its :class:`LogSamples` (the generator's value), yielding
    :class:`LoadProgress`."""
    with _fewer_collections():
        return (yield from _read_log(reader, opts, index, files, every, collect, decode_all))


def _read_log(reader, opts, index, files, every, collect, decode_all):
    period_ns = int(round(1e9 / opts.rate_hz))
    stale_ns = int(round(opts.staleness_s * 1e9))
    record = collect is None
    vision = _Sampler(record)
    tracker = _Sampler(record)
    bad_ids: Counter = Counter()  # robot ids beyond MAX_ROBOT_ID, ignored
    eager = collect is not None or decode_all  # decode_all: every frame (for comparisons)
    vis_pending = _Pending(_vision_frame(bad_ids), eager, stale_ns)
    trk_pending = _Pending(_tracker_frame(bad_ids), eager, stale_ns)
    und = Undecodable(reader)
    state = GameState()
    states: dict = {}  # (seen, running, yellow name, blue name, blue_positive) -> id
    state_id = None
    teams: dict = {}
    calib: dict = {}
    field_size = None
    tracker_ids: list = []
    tracker_id = None
    next_t = None
    first_t = last_t = None
    counted: Counter = Counter()  # state id -> sample times in it (empty ones too)
    ticked: Counter = Counter()  # state id -> sample times taken in it
    referee_ticks: Counter = Counter()  # (stage, command) or None -> sample times
    n = 0
    path = str(reader.path)

    keep = collect is not None

    def resolve():
        if any(vis_frames.values()):
            frames = vis_pending.resolve(und, vision.latest, keep)
            if keep:
                _apply_vision(vision, frames)
        if any(trk_pending.frames.values()):
            frames = trk_pending.resolve(und, tracker.latest, keep)
            if keep:
                _apply_tracker(tracker, frames)

    def current_state():
        nonlocal state_id
        if state_id is None:
            key = (state.seen, state.running(), *state.names, state.blue_positive)
            state_id = states.setdefault(key, len(states))
        return state_id

    def count_ticks(k):
        counted[current_state()] += k

    def tick(t):
        sid = current_state()
        counted[sid] += 1
        ticked[sid] += 1
        referee_ticks[(state.stage, state.command) if state.seen else None] += 1
        if collect is not None:
            collect(t, state.running() if state.seen else None, vision, tracker)
        vision.sample(t, stale_ns, sid)
        tracker.sample(t, stale_ns, sid)

    prev = 1 << 63  # timestamp of the previous message (none yet: no fast path)
    seg_start = seg_end = None  # the current stretch of plausible timestamps
    counted_ns = 0  # duration of the stretches before it
    jumps = 0
    backs = 0  # messages stamped before the one before them (a clock going back)
    vision_head, tracker_head, referee = VISION_HEAD, TRACKER_HEAD, _REFEREE
    vis_frames = vis_pending.frames
    stop = False
    next_report = every
    # Logs of 2010-2016 hold every vision packet twice, as message type 2 (the legacy
    # wrapper) and type 4: a camera's frames are taken from one stream only, the 2014 one
    # where both are there (seen in a block, its cameras are known at once); the other's
    # copies are counted as duplicates.
    seen_2014: set = set()  # cameras with plain 2014 detection frames
    legacy_cams: set = set()  # cameras whose frames are taken from the 2010 stream
    duplicates = 0
    field_2014 = field_2010 = None
    raw_calib: dict = {}  # camera id -> CameraCalibration (whole)
    for block in reader.frame_blocks():
        times, cams, ends = block.ts, block.cam, block.run_end
        seen_2014.update(cams)
        k, m = 0, len(times)
        while k < m:
            ts = times[k]
            cam = cams[k]
            if cam >= 0 and prev <= ts < next_t and not und.run:
                # The common case: plain detection frames (their cameras read with the
                # framing) with timestamps that never go back, on time and no sample due
                # (next_t is at most a sample period after prev, so no jump either): kept
                # by camera, not decoded yet; the run up to the next sample time at once.
                j = bisect_left(times, next_t, k + 1, ends[k])
                n += j - k
                prev = times[j - 1]
                if prev > seg_end:
                    seg_end = prev
                    if prev > last_t:
                        last_t = prev
                if legacy_cams:
                    for i in range(k, j):
                        if cams[i] in legacy_cams:
                            duplicates += 1
                        else:
                            vis_frames[cams[i]].append((block, i))
                else:
                    for i in range(k, j):
                        vis_frames[cams[i]].append((block, i))
                k = j
                continue
            here = k
            k += 1
            msg = block.frame(here)
            _, mtype, offset, payload = msg
            # Each message's envelope only (its camera, its tracker source); the robots
            # are decoded when a sample needs them (see _Pending).
            try:
                if cam >= 0:
                    pkt = None  # its camera is known
                elif mtype == VISION_2014 or mtype in VISION_TYPES:
                    pkt = vision_head(payload)
                elif mtype == REFEREE:
                    pkt = referee(payload)
                elif mtype == TRACKER:
                    pkt = tracker_head(payload)
                else:
                    continue
            except DecodeError:
                if und.bad(mtype, offset):
                    stop = True
                    break
                continue
            if und.run:
                und.run = 0
            n += 1
            if first_t is not None and -MAX_BACK_NS <= ts - prev < 0:
                backs += 1  # a little back: kept (a late packet), counted
            if first_t is None:
                first_t = last_t = prev = ts
                next_t = ts
                seg_start = seg_end = ts
            elif not -MAX_BACK_NS <= ts - prev <= MAX_JUMP_NS:
                # A clock that jumps (a bit flip, a restarted logger, a spliced file): the
                # gap is not counted, sampling restarts at the new time, and what was seen
                # before is forgotten (its timestamps belong to the other clock).
                jumps += 1
                if jumps <= MAX_JUMP_WARNINGS:
                    way = "forward" if ts > prev else "back"
                    reader._warn(
                        f"timestamp jumps {way} by {abs(ts - prev) / 1e9:.6g} s at byte "
                        f"offset {offset} (message {n}): the gap is not counted, sampling "
                        "restarts there"
                    )
                counted_ns += seg_end - seg_start
                seg_start = seg_end = ts
                next_t = ts
                for smp in (vision, tracker):
                    smp.latest = ({}, {})
                    smp.ball = None
                vis_pending.clear()
                trk_pending.clear()
            prev = ts
            if ts > seg_end:
                seg_end = ts
                if ts > last_t:
                    last_t = ts
            if ts >= next_t:
                resolve()
                # Samples after every robot went stale are empty: skip them, keeping the
                # count; so are those before anything was seen (no tick where no data is).
                newest = None
                if ts - next_t > stale_ns + period_ns:
                    newest = max(
                        (
                            t
                            for s in (vision, tracker)
                            for d in s.latest
                            for (t, _, _) in d.values()
                        ),
                        default=None,
                    )
                    if newest is None:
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
                state_id = None
            elif mtype == TRACKER:
                src = text(pkt.uuid) or text(pkt.source_name) or "?"
                if src not in tracker_ids:
                    tracker_ids.append(src)
                    if tracker_id is None:
                        tracker_id = src
                if src != tracker_id:
                    tracker.stats["other tracker source ignored"] += 1
                    continue
                tracker.packets += 1
                trk_pending.frames[0].append((block, here))
            elif pkt is None:
                if cam in legacy_cams:
                    duplicates += 1
                else:
                    vis_frames[cam].append((block, here))
            else:
                if pkt.HasField("detection"):
                    c = pkt.detection.camera_id
                    if mtype == VISION_2010:
                        if c in seen_2014:
                            duplicates += 1  # its 2014 copy is taken
                        else:
                            legacy_cams.add(c)
                            vis_frames[c].append((block, here))
                    elif c in legacy_cams:
                        duplicates += 1
                    else:
                        seen_2014.add(c)
                        vis_frames[c].append((block, here))
                if pkt.HasField("geometry"):
                    got = _geometry(payload, calib, und, msg, raw_calib)
                    if got is not None and mtype == VISION_2010:
                        field_2010 = got
                    elif got is not None:
                        field_2014 = got
                    field_size = merged_field(field_2014, field_2010) or field_size
        if stop:
            break
        if n >= next_report:
            next_report = n + every
            yield LoadProgress(path, index, files, reader.bytes_read, reader.total_bytes, n)
    if eager:
        resolve()  # the frames after the last sample time (not needed by a sample)
    cams = vis_pending.count()  # camera id -> detection frames
    vision.packets = sum(cams.values())
    und.finish()
    yield LoadProgress(path, index, files, reader.bytes_read, reader.total_bytes, n)

    period_s = period_ns / 1e9
    if opts.source == "vision":
        used = vision
    elif opts.source == "tracker":
        used = tracker
    else:
        used = tracker if tracker.packets else vision
        if used is tracker and not _finite_points(tracker) and _finite_points(vision):
            # the tracker's packets gave no position camplan can use (none, or not numbers):
            # the cameras' own are taken instead, and it is said
            used = vision
            reader._warn("the tracker's packets give no robot positions (none, or not "
                         "numbers): the cameras' detections are used (--source auto)")  # fmt: skip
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
    if n > 10 and backs > n // 2:
        reader._warn(
            f"the timestamps run backwards: {backs} of {n} messages are stamped before the "
            "one before them (a clock running back, or the messages in reverse order); "
            "sampling goes forward in time, so little or nothing is sampled"
        )
    # Sample times before the first referee message have no game state: they count as
    # running only if the log turns out to have no referee messages at all.
    running_ticks = 0
    for (seen, running, *names, blue_pos), sid in states.items():
        if running if seen else not state.seen:
            running_ticks += counted[sid]
        k = ticked[sid]
        if not (seen and k):
            continue
        for c in (YELLOW, BLUE):
            name = names[c]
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
            rec[f"{COLOUR_NAMES[c]}_s"] += k
            if blue_pos is None:
                rec["unknown_half_s"] += k
            elif blue_pos if c == BLUE else not blue_pos:
                rec["positive_half_s"] += k
            else:
                rec["negative_half_s"] += k
    summary.running_s = running_ticks * period_s
    summary.referee = state.seen
    summary.cameras = [
        {
            "id": int(cid),
            "frames": int(cams.get(cid, 0)),
            **({"position_mm": [round(float(v), 1) for v in calib[cid]]} if cid in calib else {}),
            **(
                {"calibration": "ssl-vision's default (uncalibrated)"}
                if cid in raw_calib and raw_calib[cid].is_default
                else {}
            ),  # fmt: skip
        }
        for cid in sorted(set(cams) | set(calib))
    ]
    summary.teams = [
        {k: (round(v * period_s, 3) if k != "name" else v) for k, v in t.items()}
        for t in teams.values()
    ]
    summary.tracker_sources = tracker_ids
    summary.source_used = used_name
    summary.vision_streams = {
        "used": {
            str(c): ("vision-2010" if c in legacy_cams else "vision-2014") for c in sorted(cams)
        },  # fmt: skip
        "duplicates": int(duplicates),
    }
    summary.referee_states = {
        ("before the first referee message" if key is None else state_words(*key)):
            round(ticks * period_s, 3)
        for key, ticks in sorted(referee_ticks.items(), key=lambda kv: -kv[1])
    }  # fmt: skip
    summary.samples = dict(used.stats)
    if field_size is not None:
        summary.field_geometry = {
            f.name: getattr(field_size, f.name)
            for f, _ in field_size.ListFields()
            if f.name not in ("field_lines", "field_arcs")
        }
    warnings = list(reader.warnings)
    if opts.source == "tracker" and not tracker.packets:
        warnings.append(f"{path}: --source tracker, but the log has no tracker packets")
    if bad_ids:
        warnings.append(
            f"{path}: {sum(bad_ids.values())} robot reports with ids above {MAX_ROBOT_ID} "
            f"({len(bad_ids)} distinct ids, e.g. {min(bad_ids)}) ignored: damaged frames"
        )
    if len(tracker_ids) > 1:
        warnings.append(f"{path}: {len(tracker_ids)} tracker sources; only {tracker_id!r} used")
    summary.warnings = warnings
    table = sorted(states.items(), key=lambda kv: kv[1])
    groups = used.points.group_array()
    return LogSamples(
        options=sampling_key(opts),
        summary=summary.to_dict(),
        calibrations={int(k): [float(v) for v in xyz] for k, xyz in calib.items()},
        field_size=None if field_size is None else field_size.SerializeToString(),
        period_s=period_s,
        states=[list(k) for k, _ in table],
        group_state=groups[:, 0].astype(np.int32),
        group_colour=groups[:, 1].astype(np.int8),
        group_n=groups[:, 2].astype(np.int32),
        xy=used.points.array(),
        reader_warnings=len(reader.warnings),
        decoded=vis_pending.decoded + trk_pending.decoded,
    )


_TEAM_REASONS = (
    "not running",
    "other team",
    "team name not in the referee messages",
)


def bin_samples(samples: LogSamples, raster: Raster | None, opts: OccupancyOptions):
    """Counts on ``raster`` (None: none, for the summary) from a log's samples, with the
    team, mirroring and running-time options of ``opts``: a :class:`LogOccupancy`.

    At every sample time, the fresh robots of a colour count unless the game is not running
    (``running_only``), they are the other team, or the team is a name the referee has not
    given (yet); with ``mirror`` they are rotated 180 deg when their team defends positive
    x. Samples before the first referee message have no game state: they count only if
    the log has no referee messages at all.
    """
    st = samples.states
    team = opts.team
    tl = team.lower()
    n_states = len(st)
    seen = np.array([bool(s[0]) for s in st], dtype=bool)
    running = np.array([bool(s[1]) for s in st], dtype=bool)
    # the team's colour in each state: 0 yellow, 1 blue, -1 none
    if tl in ("yellow", "blue"):
        tc = np.full(n_states, COLOUR_NAMES.index(tl))
    elif tl == "all":
        tc = np.full(n_states, -1)
    else:
        tc = np.array(
            [YELLOW if s[2] == team else BLUE if s[3] == team else -1 for s in st], dtype=int
        ).reshape(-1)
    # whether the colour defends positive x: -1 unknown, 0 no, 1 yes
    side = np.array(
        [
            [-1 if s[4] is None else int(not s[4]), -1 if s[4] is None else int(bool(s[4]))]
            for s in st
        ],
        dtype=int,
    ).reshape(-1, 2)
    gs, gc, gn = samples.group_state, samples.group_colour.astype(int), samples.group_n
    g_seen = seen[gs]
    notrun = g_seen & opts.running_only & ~running[gs]
    g_tc = tc[gs]
    other = ~notrun & (g_tc >= 0) & (gc != g_tc)
    noname = ~notrun & ~other & (g_tc < 0) & (tl != "all")
    binned = ~(notrun | other | noname)
    g_side = side[gs, gc] if gs.size else np.zeros(0, dtype=int)
    unknown = binned & opts.mirror & (g_side < 0)
    flip = binned & opts.mirror & (g_side > 0)

    if raster is None:
        inside_g = np.where(binned, gn, 0)
        counts: np.ndarray | None = None
    else:
        # every point takes its group's decision; in chunks of groups, so that memory
        # stays bounded however long the log
        inside_g = np.zeros(gs.size, dtype=np.int64)
        total = np.zeros(raster.nx * raster.ny, dtype=np.int64)
        referee = bool(seen.any())
        starts = np.concatenate([[0], np.cumsum(gn, dtype=np.int64)])
        chunk = 1 << 14  # groups (about 200 000 points)
        for g0 in range(0, gs.size, chunk):
            g1 = min(gs.size, g0 + chunk)
            pg = np.repeat(np.arange(g0, g1), gn[g0:g1])
            xy = samples.xy[starts[g0] : starts[g1]]
            take = binned[pg]
            xy, gi = xy[take], pg[take]
            fin = np.isfinite(xy).all(axis=1)
            xy, gi = xy[fin], gi[fin]
            xy = np.where(flip[gi][:, None], -xy, xy)
            i = np.floor((xy[:, 0] - raster.x[0]) * (1.0 / raster.step) + 0.5)
            j = np.floor((xy[:, 1] - raster.y[0]) * (1.0 / raster.step) + 0.5)
            ok = (i >= 0) & (i < raster.nx) & (j >= 0) & (j < raster.ny)
            inside_g += np.bincount(gi[ok], minlength=gs.size)
            keep = ok & (g_seen[gi] | (not referee))
            flat = i[keep].astype(np.int64) * raster.ny + j[keep].astype(np.int64)
            total += np.bincount(flat, minlength=raster.nx * raster.ny)
        counts = total.astype(np.float64).reshape(raster.shape)

    def stats_of(mask):
        out: Counter = Counter()
        for reason, m in zip(_TEAM_REASONS, (notrun, other, noname)):
            if (m & mask).any():
                out[reason] += int(gn[m & mask].sum())
        if (unknown & mask).any():
            out["side unknown, not mirrored"] += int(gn[unknown & mask].sum())
        b = binned & mask
        if b.any():
            inside = int(inside_g[b].sum())
            out["counted"] += inside
            if inside < int(gn[b].sum()):
                out["outside the raster area"] += int(gn[b].sum()) - inside
        return out

    stats = Counter(samples.summary.get("samples", {}))
    main, pending = stats_of(g_seen), stats_of(~g_seen)
    stats.update(main)
    referee = bool(samples.summary.get("referee"))
    if referee:
        k = sum(pending.values())
        if k:
            stats["before the first referee message"] += k
    else:
        stats.update(pending)

    summary = LogSummary(**{**samples.summary, "samples": dict(stats)})
    path = summary.path
    warnings = list(summary.warnings)
    if not referee:
        warnings.insert(
            samples.reader_warnings,
            f"{path}: no referee messages: game state, team names and sides are "
            "unknown" + ("; all time counted as running" if opts.running_only else ""),
        )
    if opts.mirror and stats.get("side unknown, not mirrored"):
        warnings.append(
            f"{path}: {stats['side unknown, not mirrored']} samples had no "
            "known side (no blue_team_on_positive_half yet) and were not mirrored"
        )
    names = [t["name"] for t in summary.teams]
    if tl not in ("all", "yellow", "blue") and team not in names:
        listed = ", ".join(sorted(names)) or "none"
        warnings.append(
            f"{path}: team {team!r} does not appear in the referee messages (teams: {listed})"
        )
    summary.warnings = warnings
    fs = None
    if samples.field_size is not None:
        fs = ssl_vision_pb2.SSL_GeometryFieldSize.FromString(samples.field_size)
    calib = {k: tuple(v) for k, v in samples.calibrations.items()}
    return LogOccupancy(counts, summary, calib, fs, samples.period_s)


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
        _PROGRESS.put(("progress", None, progress))


def report_all(gen):
    """In a worker process: drive a reading generator, sending its progress to the parent
    (:func:`report`); returns its result."""
    try:
        while True:
            report(next(gen))
    except StopIteration as stop:
        return stop.value


def _take(counter, n: int):
    """The next task's index (shared by the processes), or None when none is left."""
    with counter.get_lock():
        k = counter.value
        if k >= n:
            return None
        counter.value = k + 1
        return k


def _die_with_parent(parent: int | None) -> None:
    """A worker ends when the process that started it does (killed, SIGTERMed, gone): on
    Linux the kernel sends it SIGKILL then (PR_SET_PDEATHSIG); and a parent that ended
    before that was asked is seen here, and the worker ends at once."""
    import os
    import signal
    import sys

    # a forked worker has its parent's SIGTERM handler (SIGTERM as Ctrl-C, for the command):
    # here SIGTERM, which its parent stops it with, just ends it
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # 1: PR_SET_PDEATHSIG
        except (OSError, AttributeError):  # pragma: no cover - no prctl: the parent stops us
            pass
    if parent is not None and os.getppid() != parent:
        os._exit(1)


def _worker_loop(worker, tasks, counter, out, parent=None) -> None:
    """A worker process: run ``worker`` on the next task left until none is."""
    global _PROGRESS
    _die_with_parent(parent)
    _PROGRESS = out
    while True:
        k = _take(counter, len(tasks))
        if k is None:
            return
        try:
            result = worker(tasks[k])
        except BaseException as e:  # sent to the parent, which raises it
            try:
                out.put(("error", k, e))
            except Exception:  # an exception that does not pickle: its text
                out.put(("error", k, RuntimeError(f"{type(e).__name__}: {e}")))
            if not isinstance(e, Exception):
                return
            continue
        out.put(("done", k, result))


#: How worker processes start: "spawn" (a fresh interpreter, safe in a process with threads
#: such as the window's) or "fork" (a copy of this process, with its imports and compiled
#: kernels: a worker starts in milliseconds rather than the ~0.6 s of importing camplan and
#: numba and loading the framing kernel again). The command line asks for fork
#: (:func:`set_worker_start`); it is used only on Linux and only while this process runs no
#: other Python thread, else spawn. (numpy's OpenBLAS threads stop themselves around a fork.)
_START = {"method": "spawn"}


def set_worker_start(method: str) -> None:
    """How --jobs workers start: "spawn" (the default) or "fork" (see :data:`_START`)."""
    if method not in ("spawn", "fork"):
        raise ValueError(f"worker start method {method!r}: expected 'spawn' or 'fork'")
    _START["method"] = method


def _worker_context():
    """The multiprocessing context the workers start in (see :data:`_START`)."""
    import multiprocessing as mp
    import sys
    import threading

    if (
        _START["method"] == "fork"
        and sys.platform.startswith("linux")
        and threading.active_count() == 1
        and "fork" in mp.get_all_start_methods()
    ):
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()  # a forked worker must not write this process's buffer again
            except (AttributeError, OSError, ValueError):
                pass
        return mp.get_context("fork")
    return mp.get_context("spawn")


def _start_ignoring_interrupts(procs: list, started: list) -> None:
    """Start the worker processes with Ctrl-C (SIGINT) ignored in them: this process
    stops them when it is interrupted, and one interrupted while it starts Python would
    print a fatal error. (An ignored signal stays ignored in the new program.)"""
    import signal
    import threading

    main = threading.current_thread() is threading.main_thread()
    old = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        for p in procs:
            p.start()
            started.append(p)
    finally:
        if main:
            signal.signal(signal.SIGINT, old)


def run_parallel(worker, tasks: list, jobs: int, cancel=None, inline=None):
    """Run ``worker(task)`` (a module-level function) for every task in up to ``jobs``
    processes (spawned fresh, or forked from a command-line process without threads: see
    :data:`_START`); a generator of the workers' progress records (see :func:`report`)
    returning their results in task order. With ``inline`` (task -> a generator of
    progress returning the same result as ``worker``) this process reads tasks too,
    beside ``jobs`` - 1 workers: it is not left waiting, and one process fewer is started.

    ``cancel`` (a threading.Event) or Ctrl-C stops every worker at once; the tasks not
    finished then give None. A worker's error is raised here; a worker that dies
    (killed, out of memory) is an error naming what was left to read."""
    import queue as _queue

    ctx = _worker_context()
    out = ctx.Queue()
    counter = ctx.Value("q", 0)
    n = max(1, min(jobs, len(tasks)))
    if inline is not None:
        n -= 1
    import os

    procs = [
        ctx.Process(
            target=_worker_loop, args=(worker, tasks, counter, out, os.getpid()), daemon=True
        )  # fmt: skip
        for _ in range(n)
    ]
    results: list = [None] * len(tasks)
    left = set(range(len(tasks)))
    finished = False
    mine = None  # (index, generator) of the task this process reads
    pulling = inline is not None
    started: list = []
    try:
        _start_ignoring_interrupts(procs, started)
        while left:
            if cancel is not None and cancel.is_set():
                return results
            if mine is None and pulling:
                k = _take(counter, len(tasks))
                if k is None:
                    pulling = False
                else:
                    mine = (k, inline(tasks[k]))
            if mine is not None:
                try:
                    yield next(mine[1])
                except StopIteration as stop:
                    results[mine[0]] = stop.value
                    left.discard(mine[0])
                    mine = None
            try:
                if mine is not None or pulling:
                    kind, k, value = out.get_nowait()
                else:
                    kind, k, value = out.get(timeout=0.1)
            except _queue.Empty:
                dead = [p for p in procs if p.exitcode not in (None, 0)]
                if dead:
                    raise RuntimeError(
                        f"a worker process ended with exit code {dead[0].exitcode} while "
                        f"reading {', '.join(str(tasks[i][0]) for i in sorted(left))}"
                    ) from None
                continue
            if kind == "progress":
                yield value
            elif kind == "done":
                results[k] = value
                left.discard(k)
            else:
                raise value
        finished = True
        return results
    finally:
        if mine is not None:
            mine[1].close()
        for p in started:
            if not finished and p.is_alive():
                p.terminate()
        for p in started:
            p.join(timeout=5)
            if p.is_alive():  # pragma: no cover - a worker that ignores SIGTERM
                p.kill()
                p.join()
        out.cancel_join_thread()
        out.close()
