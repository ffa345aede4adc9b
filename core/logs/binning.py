"""Samples to counts: the raster grid, and a log's samples binned onto it for a team, with
mirroring and running time applied.
"""

from __future__ import annotations

import math
from collections import Counter

import numpy as np

from camplan.core.logs.options import LogOccupancy, LogSummary, OccupancyOptions
from camplan.core.logs.referee import (
    BLUE,
    COLOUR_NAMES,
    YELLOW,
)
from camplan.core.logs.samplecache import LogSamples
from camplan.core.model.parameters import Raster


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
        # stays bounded however long the log. A point that is not finite fails the
        # raster's bounds (NaN and inf compare false), as one outside it does.
        inside_g = np.zeros(gs.size, dtype=np.int64)
        cells = raster.nx * raster.ny
        total = np.zeros(cells, dtype=np.int64)
        # a point inside the raster is drawn when its group has a game state, or when
        # the log has no referee messages at all
        drawn = g_seen | (not bool(seen.any()))
        starts = np.concatenate([[0], np.cumsum(gn, dtype=np.int64)])
        x0, y0, inv = raster.x[0], raster.y[0], 1.0 / raster.step
        chunk = 1 << 14  # groups (about 200 000 points)
        for g0 in range(0, gs.size, chunk):
            g1 = min(gs.size, g0 + chunk)
            n = gn[g0:g1]
            xy = samples.xy[starts[g0] : starts[g1]]
            x, y = xy[:, 0], xy[:, 1]
            if flip[g0:g1].any():
                f = np.repeat(flip[g0:g1], n)
                x, y = np.where(f, -x, x), np.where(f, -y, y)
            # the cell of each point, in place: (x - x0) * inv + 0.5, floored
            i = np.subtract(x, x0)
            i *= inv
            i += 0.5
            np.floor(i, out=i)
            j = np.subtract(y, y0)
            j *= inv
            j += 0.5
            np.floor(j, out=j)
            ok = np.repeat(binned[g0:g1], n)
            ok &= i >= 0
            ok &= i < raster.nx
            ok &= j >= 0
            ok &= j < raster.ny
            inside_g[g0:g1] = np.add.reduceat(ok, starts[g0:g1] - starts[g0], dtype=np.int64)
            ok &= np.repeat(drawn[g0:g1], n)
            # the cell of each point kept; the others go to one cell past the raster's
            # (no point is picked out: that costs more than counting them all)
            i *= raster.ny
            i += j
            i[~ok] = cells
            total += np.bincount(i.astype(np.int64), minlength=cells + 1)[:cells]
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

    # whose robots are counted: per colour, the robots and the sample times they count at
    kept = binned & (g_seen | (not bool(seen.any())))
    robots = {}
    for c, name in enumerate(COLOUR_NAMES):
        m = kept & (gc == c)
        robots[name] = {"robots": int(inside_g[m].sum()), "times": int(m.sum())}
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
    outside = stats.get("outside the raster area", 0)
    binned_n = outside + stats.get("counted", 0)
    if raster is not None and outside and outside >= 0.01 * binned_n:
        warnings.append(
            f"{path}: {outside} of {binned_n} robot samples ({100 * outside / binned_n:.1f} %) "
            "lie outside the raster area (the field and its margins) and were not counted"
        )
    names = [t["name"] for t in summary.teams]
    if tl not in ("all", "yellow", "blue") and team not in names:
        listed = ", ".join(sorted(names)) or "none"
        warnings.append(
            f"{path}: team {team!r} does not appear in the referee messages (teams: {listed})"
        )
    summary.warnings = warnings
    calib = {k: tuple(v) for k, v in samples.calibrations.items()}
    return LogOccupancy(counts, summary, calib, summary.field_geometry, samples.period_s, robots)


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
