"""The logs a replay reads: the samples (``ReplayData``: the ball, the robots, the game
state per sample time), read from SSL logs in this process or in worker processes, and
thinned or mirrored for the smoothed objective.
"""

from __future__ import annotations

from collections.abc import Generator
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from camplan.core.errors import CamplanError, ParameterError
from camplan.core.logs.options import LoadProgress, LogSummary, OccupancyOptions
from camplan.core.logs.referee import BLUE, YELLOW
from camplan.core.logs.sampling import read_log_steps
from camplan.core.steps import until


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
    stopped, occ = yield from until(gen, lambda: cancel is not None and cancel.is_set())
    if stopped:
        return None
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
    from camplan.core.logs.workers import report_all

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
    order of ``paths``). ``field`` (the plan's Field, or a list of the fields of the
    plans replayed): a log whose own geometry packets give a field of another size (a
    Division A log replayed on a Division B plan) is warned of, for each such field."""
    from camplan.core.logs.venue import compare_fields
    from camplan.core.logs.workers import run_parallel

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
        fields = [] if field is None else list(field) if isinstance(field, list) else [field]
        whose = "the plan's" if len(fields) == 1 else "a replayed layout's"
        geometry = occ.summary.field_geometry or {}  # the field's size: what says another
        size = {k: geometry.get(k) for k in _SIZE}
        for fld in fields if geometry else []:
            diffs = compare_fields({k: v for k, v in size.items() if v is not None}, fld)
            if diffs:
                warnings.append(f"{p}: the log's field differs from {fld.name} ({whose}): "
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
