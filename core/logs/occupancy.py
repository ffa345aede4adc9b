"""From logged games to the robot distribution P_R: several logs (or CSV positions, or
saved grids) combined by time into one distribution, with optional smoothing.

The sampling itself is :mod:`camplan.core.logs.sampling`; the referee state
:mod:`camplan.core.logs.referee`; the venue's geometry and cameras :mod:`camplan.core.logs.venue`.
Their names stay importable from here.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Generator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from camplan.core.errors import CamplanError, FileFormatError, ParameterError
from camplan.core.logs.binning import Grid
from camplan.core.logs.options import LoadProgress, OccupancyOptions
from camplan.core.logs.referee import BLUE, COLOUR_NAMES, STAGE_NAMES, YELLOW  # noqa: F401
from camplan.core.logs.samplecache import SampleCache
from camplan.core.logs.sampling import read_log_steps
from camplan.core.logs.venue import (  # noqa: F401
    GeometryScan,
    compare_fields,
    field_from_geometry,
    scan_geometry,
)
from camplan.core.logs.workers import report_all, run_parallel
from camplan.core.model.distribution import Distribution
from camplan.core.model.parameters import Raster
from camplan.core.steps import until
from camplan.core.system import input_kind_problem


# -- several logs into one distribution --------------------------------------------------------
@dataclass
class OccupancyResult:
    distribution: Distribution
    summaries: list
    calibrations: dict
    field_size: object | None
    warnings: list


def field_warnings(summaries: list, chosen, what: str | None = None) -> list:
    """A warning for each log whose stated field size differs from ``chosen`` (a
    :class:`~camplan.core.model.field.Field`; ``what`` names it, default its name), each
    naming its log: with several logs, every one is compared, not only the last."""
    out = []
    for s in summaries:
        diffs = compare_fields(s.field_geometry, chosen)
        if diffs:
            out.append(f"{s.path}: the log's field differs from {what or chosen.name}: "
                       + "; ".join(diffs))  # fmt: skip
    return out


#: The widest smoothing (10 m: wider than any field, so wider is meaningless).
MAX_SIGMA_MM = 10_000.0
#: The narrowest smoothing (mm): a kernel narrower smooths nothing on any raster camplan
#: takes (2 mm at the finest), and one far narrower cannot be held by a float.
MIN_SIGMA_MM = 1.0


def gaussian_smooth(counts: np.ndarray, sigma_mm: float, step: float) -> np.ndarray:
    """Separable Gaussian smoothing with sigma in mm; mass is kept on the raster."""
    if sigma_mm <= 0:
        return counts
    s = sigma_mm / step
    out = counts.astype(np.float64)
    for axis in (0, 1):
        # the kernel is cut at 4 sigma and at the raster's own length (no longer than
        # the row it smooths, whatever sigma)
        r = min(int(math.ceil(4 * s)), (out.shape[axis] - 1) // 2)
        if r < 1:
            continue
        k = np.exp(-0.5 * (np.arange(-r, r + 1) / s) ** 2)
        k /= k.sum()
        out = np.apply_along_axis(lambda v, k=k: np.convolve(v, k, mode="same"), axis, out)
    return out


def distribution_steps(
    paths,
    raster: Raster,
    opts: OccupancyOptions = OccupancyOptions(),
    sigma_mm: float = 0.0,
    cancel=None,
    jobs: int = 1,
    cache=None,
) -> Generator[LoadProgress, None, OccupancyResult]:
    """Read every log (or positions CSV, or saved grid) in ``paths`` into one distribution.

    Logs combine weighted by the time each contributes (their sample counts add up).
    ``cancel`` (a threading.Event) ends reading early; what was read is kept, with a warning.
    ``jobs`` > 1 reads the logs in that many processes at once (:func:`read_logs_parallel`);
    the result is the same, combined in the order of ``paths``. ``cache`` (a
    :class:`~camplan.core.logs.samplecache.SampleCache`) keeps each log's samples, so that
    building again with another team, mirroring or raster does not read the log again.
    """
    paths = [Path(p) for p in paths]
    if not paths:
        raise ParameterError("logs", "no input files given")
    sigma_mm = float(sigma_mm)
    if (
        not math.isfinite(sigma_mm)
        or sigma_mm < 0
        or sigma_mm > MAX_SIGMA_MM
        or (0 < sigma_mm < MIN_SIGMA_MM)
    ):
        raise ParameterError(
            "sigma",
            f"must be 0 (no smoothing) or a number of mm from {MIN_SIGMA_MM:g} to "
            f"{MAX_SIGMA_MM:g}, got {sigma_mm!r}",
        )
    total = np.zeros(raster.shape)
    summaries: list = []
    warnings: list = []
    sources: list = []
    calib: dict = {}
    field_size = None
    # whose robots the counts hold (see LogOccupancy.robots); None once an input says not
    robots: dict | None = {c: {"robots": 0, "times": 0} for c in COLOUR_NAMES}
    done: dict = {}  # index -> LogOccupancy read by the worker processes
    log_indices = [i for i, p in enumerate(paths) if input_kind(p) == "log"]
    if jobs > 1 and len(log_indices) > 1:
        done = yield from read_logs_parallel(
            [paths[i] for i in log_indices],
            raster,
            opts,
            jobs,
            cancel,
            log_indices,
            len(paths),
            cache,
        )
    for i, p in enumerate(paths):
        if cancel is not None and cancel.is_set():
            warnings.append(f"cancelled before {p}: not read")
            break
        kind = input_kind(p)
        if kind == "csv":
            counts, info = positions_csv(p, raster)
            info["sha256"] = SampleCache.file_sha256(p)
            if _counted_before(p, "positions", info["sha256"], sources, warnings):
                continue
            total += counts
            robots = None  # a position's team is not known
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
            if _counted_before(p, "grid", d.sha256, sources, warnings):
                continue
            warnings.extend(_grid_notes(p, d, opts, sources))
            c = d.counts if d.counts is not None and d.counts.sum() > 0 else d.p
            total += c
            robots = _add_robots(robots, d.robots_record)
            sources.append({"path": str(p), "kind": "grid", "sha256": d.sha256,
                            "built_from": _logs_of(d)})  # fmt: skip
            yield LoadProgress(str(p), i, len(paths), 1, 1, 0)
            continue
        if log_indices and done.get(i, False) is None:
            warnings.append(f"{p}: cancelled while reading: this log was left out")
            continue
        if i in done:
            occ = done[i]
        else:
            gen = read_log_steps(p, raster, opts, i, len(paths), cache=cache)
            stopped, occ = yield from until(gen, lambda: cancel is not None and cancel.is_set())
            if stopped:
                warnings.append(f"{p}: cancelled while reading: this log was left out")
                break
        first = next((src["path"] for src in sources if src.get("sha256") == occ.summary.sha256
                      and src["kind"] == "log"), None)  # fmt: skip
        if first is not None:
            # the same bytes again (the same file twice, or a copy): counted once, or its
            # games would weigh twice as much as the other logs'
            warnings.append(f"{p}: the same log as {first} (sha256 {occ.summary.sha256[:12]}...): "
                            "counted once")  # fmt: skip
            continue
        in_grid = next((src["path"] for src in sources if src["kind"] == "grid"
                        and occ.summary.sha256 in src.get("built_from", ())), None)  # fmt: skip
        if in_grid is not None:
            warnings.append(f"{p}: {in_grid} was built from this log, which is given too: "
                            "its robots are counted twice")  # fmt: skip
        total += occ.counts
        robots = _add_robots(robots, occ.robots)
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
        why = _why_nothing(summaries, opts)
        # the warnings last said, but not the one the reason already gives
        told = [w for w in warnings if not (why.startswith("team ") and "does not appear" in w)]
        detail = "; ".join(told[-3:])
        raise CamplanError(
            "no robot positions were counted from "
            + ", ".join(str(p) for p in paths)
            + (f": {why}" if why else "")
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
        "robots": robots,
    }
    label = paths[0].name if len(paths) == 1 else f"{len(paths)} inputs"
    dist = Distribution(raster.x, raster.y, p, counts=total, source=label, meta=meta)
    return OccupancyResult(dist, summaries, calib, field_size, warnings)


def robots_warnings(dist: Distribution, fld) -> list:
    """What a distribution built for field ``fld`` holds, said when it holds fewer robots
    than a match puts on the field (one team's): [] otherwise."""
    words = dist.fewer_robots_words(fld.robots_per_team)
    return [f"{dist.source}: the distribution {words}"] if words else []


def _add_robots(total: dict | None, more: dict | None) -> dict | None:
    """The robots per colour of two sets of counts together (None: not known)."""
    if total is None or not more:
        return None
    return {c: {k: total[c][k] + int(more[c][k]) for k in ("robots", "times")} for c in total}


def _counted_before(p, kind: str, sha: str, sources: list, warnings: list) -> bool:
    """Whether an input of ``kind`` with these bytes (grids: this grid) was counted
    already (the same file twice, or a copy): then it is counted once, with a warning,
    as a log is; else its robots would weigh twice."""
    first = next((s["path"] for s in sources if s["kind"] == kind and s.get("sha256") == sha),
                 None)  # fmt: skip
    if first is None:
        return False
    what = "positions file" if kind == "positions" else kind
    warnings.append(f"{p}: the same {what} as {first} (sha256 {sha[:12]}...): counted once")
    return True


def _logs_of(d: Distribution) -> list:
    """The sha256 of the logs a saved grid was built from (its notes)."""
    srcs = d.meta.get("sources") if isinstance(d.meta, dict) else None
    if not isinstance(srcs, list):
        return []
    return [s["sha256"] for s in srcs if isinstance(s, dict) and s.get("kind") == "log"
            and isinstance(s.get("sha256"), str)]  # fmt: skip


def _grid_notes(p, d: Distribution, opts: OccupancyOptions, sources: list) -> list:
    """What to say of a saved grid added to this build: a log given too that it was built
    from (counted twice), and sampling options of its own that differ from this build's
    (its counts are added as they are)."""
    notes = []
    logs = set(_logs_of(d))
    for s in sources:
        if s["kind"] == "log" and s.get("sha256") in logs:
            notes.append(f"{p} was built from {s['path']}, which is given too: its robots "
                         "are counted twice")  # fmt: skip
    theirs = d.meta.get("options") if isinstance(d.meta, dict) else None
    if isinstance(theirs, dict):
        ours = opts.to_dict()
        keys = ("team", "mirror", "source", "running_only", "rate_hz")
        differ = [f"{k} {theirs[k]!r} (here {ours[k]!r})"
                  for k in keys if k in theirs and theirs[k] != ours[k]]  # fmt: skip
        if differ:
            notes.append(f"{p}: built with other options: {', '.join(differ)}; its counts are "
                         "added as they are")  # fmt: skip
    return notes


def input_kind(p: Path) -> str:
    """What an input of ``distribution`` is: "log", "csv" (positions) or "npz" (a saved
    grid), by its first bytes and name; a file that cannot be read raises
    FileFormatError."""
    problem = input_kind_problem(p)
    if problem:
        raise FileFormatError(p, problem)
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
    grid = Grid(raster)
    outside = 0
    rows = 0
    problem = input_kind_problem(path)
    if problem:
        raise FileFormatError(path, problem)
    try:
        fh = open(path, newline="", encoding="utf-8")  # noqa: SIM115
    except OSError as e:
        raise FileFormatError(path, f"cannot be opened ({e.strerror})") from None
    lineno = 0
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
        except csv.Error as e:  # a field over the csv module's limit, a NUL byte
            raise FileFormatError(
                path, f"line {lineno + 1}: not a CSV row camplan reads ({e})"
            ) from None
    counts = grid.counts
    if not rows:
        raise FileFormatError(path, "holds no positions (an empty file, or a header alone): "
                              "give rows of x_mm,y_mm[,weight]")  # fmt: skip
    if not np.isfinite(counts).all():  # (before: "a non-finite value at index (28, 20)")
        i, j = (int(v) for v in np.argwhere(~np.isfinite(counts))[0])
        raise FileFormatError(
            path,
            f"the weights of the positions in the raster cell at x {raster.x[i]:g}, y "
            f"{raster.y[j]:g} mm add up to more than a number holds: scale them down",
        )
    if not counts.sum() > 0 and not outside:
        raise FileFormatError(path, f"every one of its {rows} positions has weight 0: none "
                              "counts (give a positive weight, or none for 1)")  # fmt: skip
    info = {"path": str(path), "kind": "positions", "rows": rows, "bytes": path.stat().st_size}
    if outside:
        info["warnings"] = [
            f"{path}: {outside} of {rows} positions lie outside the raster area and were dropped"
        ]
    return counts, info


# -- several logs at once ------------------------------------------------------------------------
def _read_here(task, every: int = 4096):
    """One task's log read (a generator of progress): its LogOccupancy."""
    path, raster, opts, index, files, cache = task
    return (yield from read_log_steps(path, raster, opts, index, files, every=every, cache=cache))


def _read_one(task):
    """A worker process: read one log, sending progress to the parent."""
    return report_all(_read_here(task, every=20_000))


def read_logs_parallel(paths, raster, opts, jobs, cancel, indices, files, cache=None):
    """Read ``paths`` (logs) in ``jobs`` processes (:func:`run_parallel`); a generator of
    every worker's progress returning {index: LogOccupancy} (None for a log left out when
    cancelled). Each log is read by the same code as one at a time, so the counts are the
    same cell by cell."""
    tasks = [(str(p), raster, opts, i, files, cache) for p, i in zip(paths, indices)]
    results = yield from run_parallel(_read_one, tasks, jobs, cancel, inline=_read_here)
    return dict(zip(indices, results))


def _why_nothing(summaries: list, opts) -> str:
    """Why logs gave no robot position, in words: what a user can do about it."""
    if not summaries:
        return ""
    duration = sum(sm.duration_s for sm in summaries)
    running = sum(sm.running_s for sm in summaries)
    if duration <= 0:
        return ("they hold no stretch of time to sample (one timestamp, or timestamps that "
                "never go forward)")  # fmt: skip
    if opts.running_only and running <= 0:
        from camplan.core.logs.referee import no_running_time

        states: dict = {}
        for sm in summaries:
            for k, v in (getattr(sm, "referee_states", None) or {}).items():
                states[k] = states.get(k, 0.0) + v
        return f"they hold {duration:.1f} s of logged time, but " + no_running_time(states)
    team = getattr(opts, "team", None)
    names = sorted({t.get("name", "?") for sm in summaries for t in sm.teams})
    if team not in (None, "all", "yellow", "blue") and team not in names:
        return (f"team {team!r} does not appear in the referee messages"
                + (f" (the teams: {', '.join(names)}; names are matched exactly)"
                   if names else " (they name no team)"))  # fmt: skip
    used = {sm.source_used for sm in summaries}
    if "tracker" in used:
        return ("the tracker's packets gave no robot on the raster (no robots, or positions "
                "that are not numbers): --source vision reads the cameras' own")  # fmt: skip
    if team not in (None, "all"):
        return (f"no robot of team {opts.team!r} was seen"
                + (f" (the teams: {', '.join(names)})" if names else ""))  # fmt: skip
    return "no robot was seen on the raster at the sample times"
