"""What camplan prints: the layout, replay, sweep, cover and distribution reports and the
solver's progress (the window shows the same words where it shows the same figures)."""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING

from camplan.core.app.narration import solve_progress
from camplan.core.words import (  # noqa: F401  (say_unmet: the commands' verdicts)
    EXIT_UNMET,
    coverage_lines,
    fit_words,
    mm,
    not_met_lines,
    plural,
    say_unmet,
)

if TYPE_CHECKING:  # (not imported at start-up: see cli/__init__.py)
    from camplan.core.io.layout import Layout
    from camplan.core.solver import Progress


def _period(period_s: float) -> str:
    """'1/60 s apart (60 Hz)' for a sampling period."""
    hz = 1.0 / period_s if period_s > 0 else 0.0
    if hz and abs(hz - round(hz)) < 1e-6:
        return f"1/{round(hz)} s apart ({round(hz)} Hz)"
    return f"{period_s:g} s apart"


def calibration_text(layout: Layout, planned: list, settings: str | None) -> str:
    """``camplan calibration``'s report: per ssl-vision camera its thread, tile verdict,
    tz and control points (field mark and the pixel it appears at), then the seams."""
    from camplan.core.io.crew import ssl_vision_lines

    lines = [f"ssl-vision's calibration of {layout.plan.n_cameras} cameras on "
             f"{layout.scenario.field.name} ({layout.scenario.field.length:g} x "
             f"{layout.scenario.field.width:g} mm)"]  # fmt: skip
    lines.extend(ssl_vision_lines(layout))
    for c in planned:
        m = c.camera
        lens = layout.optics[layout.ids.index(c.plan_id)].lens
        source = getattr(lens, "distortion_source", "") or (
            "no calibration of this lens known to camplan: ssl-vision's full calibration "
            "fits it")  # fmt: skip
        lines.append(
            f"Thread {c.ssl_vision_id} (camera {c.plan_id}): focal length {m.focal_length:.3f} "
            f"px, principal point ({m.principal_point[0]:g}, {m.principal_point[1]:g}), "
            f"distortion {m.distortion:g} ({source}), image {m.image[0]} x {m.image[1]} px"
        )
        for j, ((fx, fy), (u, v)) in enumerate(c.control_points):
            where = ("not in its image" if j in c.outside
                     else f"at pixel ({u:.0f}, {v:.0f})")  # fmt: skip
            lines.append(f"  CP {j}: field ({fx:g}, {fy:g}) mm {where}")
    if settings:
        lines.append(f"wrote {settings}: ssl-vision's settings (robocup-ssl.xml), "
                     f"{len(planned)} threads with their Camera Parameters and control "
                     "points; measure each camera's height and check its tz before the "
                     "calibration")  # fmt: skip
    return "\n".join(lines) + "\n"


def layout_text(layout: Layout) -> str:
    """The layout report: the objective, the cameras, coverage and pixels, constraints."""
    lines = [
        f"objective {mm(layout.headline.objective)}, E''' = {layout.value:.4f} mm  "
        f"({plural(len(layout.ids), 'camera')}, {layout.scenario.field.name}, raster "
        f"{layout.scenario.raster.step:g} mm, distribution "
        f"{layout.scenario.distribution.source})",
    ]
    lensed = any(o.lens is not None for o in layout.optics)
    head = f"{'camera':>6} {'x_mm':>9} {'y_mm':>9} {'z_mm':>8}  fixed"
    lines.append(head + ("  pitch    yaw   roll  lens" if lensed else ""))
    for cid, c, f, o in zip(layout.ids, layout.cameras, layout.fixed, layout.optics):
        x, y, z = (round(float(v), 1) + 0.0 for v in c)  # + 0.0: no "-0.0"
        line = f"{cid:>6} {x:9.1f} {y:9.1f} {z:8.1f}  {'yes' if f else '   '}"
        if lensed:
            r = o.orientation
            line += (
                f"  {r.pitch + 0.0:5.1f} {r.yaw + 0.0:6.1f} {r.roll + 0.0:6.1f}  "
                f"{o.lens.name or 'fov ' + format(o.lens.hfov_deg, 'g') if o.lens else 'none'}"
            )
        lines.append(line.rstrip())
    headline = layout.headline
    lines.append(headline.lines()[0])
    if headline.lensed:
        lines.extend(coverage_lines(layout.report))
    elif not headline.met:  # fewer cameras than the coverage asked for
        lines.append(headline.lines()[1])
    if headline.lensed or layout.plan.require_calibration:
        from camplan.core.io.crew import ssl_vision_lines

        lines.extend(ssl_vision_lines(layout))
    for v in layout.calibration_unmet:
        lines.append(v)
    for a in (layout.solver or {}).get("active_constraints", []):
        lines.append(f"active: {a}")
    for v in layout.violations:
        lines.append(f"NOT MET: {v}")
    for v in layout.fixed_notes:
        where = "they hang where the venue has them" if len(v.cameras) > 1 else (
            "it hangs where the venue has it")  # fmt: skip
        lines.append(f"note: {v} (fixed, so not judged: {where})")
    sn = (layout.solver or {}).get("snapped")
    if sn:
        lines.append(
            f"snapped to a {sn['grid_mm']:g} mm grid: objective "
            f"{sn['objective_before']:.4f} -> {sn['objective_after']:.4f} mm"
        )
    for w in layout.extra.get("warnings", []):
        lines.append(f"warning: {w}")
    return "\n".join(lines) + "\n"


class ProgressPrinter:
    """Progress on stderr: one refreshed line on a terminal, else one line each time a
    restart runs to its end (restarts may run side by side: the count is of those ended)."""

    def __init__(self, stream, quiet: bool, label: str = ""):
        self.stream = stream
        self.quiet = quiet
        self.tty = hasattr(stream, "isatty") and stream.isatty()
        self.last = 0.0
        self.label = label
        self.prefix: str | None = None
        self.completed = 0

    def __call__(self, p: Progress, prefix: str = "") -> None:
        if self.quiet:
            return
        try:
            self._show(p, prefix)
        except OSError:  # stderr closed or full (`2>&1 | head`): the solve goes on, unsaid
            self.quiet = True

    def _show(self, p: Progress, prefix: str) -> None:
        if prefix != self.prefix:  # a sweep's next count: its restarts are counted anew
            self.prefix, self.completed = prefix, 0
        if self.tty:
            now = time.monotonic()
            if now - self.last > 0.1:
                text = (
                    f"{prefix}restart {p.restart + 1}/{p.restarts}  iteration "
                    f"{p.iteration:4d}  objective {mm(p.value)}  best {mm(p.best_value)}"
                )
                self.stream.write("\r" + text + "\033[K")
                self.stream.flush()
                self.last = now
        elif p.completed > self.completed:
            self.completed = p.completed
            self.stream.write(f"{prefix}{solve_progress(p)}\n")

    def done(self, text: str) -> None:
        if self.quiet:
            return
        try:
            if self.tty:
                self.stream.write("\r\033[K")
            self.stream.write(text + "\n")
            self.stream.flush()
        except OSError:
            self.quiet = True


def replay_text(doc: dict, headlines: list | None = None) -> str:
    """The replay report: sample times, then per layout the lost share and sightings;
    ``headlines`` (per layout, its :class:`~camplan.core.words.Headline`): coverage that is
    not met is said under the layout's line, in the words of a solve's report, as are the
    mounting constraints it breaks."""
    lines = [
        f"{doc['samples']} sample times ({_period(doc['period_s'])}) from "
        f"{plural(len(doc['logs']), 'log')}; {doc['counted_samples']} counted "
        f"({'all time (--all-time)' if doc.get('all_time') else 'running time'}, the "
        "ball's position known, not inside a robot)"
    ]
    shas = {(d["objective"].get("distribution") or {}).get("sha256") for d in doc["layouts"]}
    differ = len(shas) > 1  # E''' of each on its own plan's distribution: said which
    if differ:
        lines.append(
            "  each layout's E''' is on its own plan's robot distribution, and they differ: "
            "compare the lost shares (on the logs), not the E''' values"
        )
    for i, d in enumerate(doc["layouts"]):
        h = headlines[i] if headlines and i < len(headlines) else None
        on = (d["objective"].get("distribution") or {}).get("source")
        e_on = f" (on {on})" if differ and on else ""
        said = not_met_lines(h, d.get("violations", [])) if h is not None else []
        unseen = [f"  {line}" for line in said]
        if d["lost_share"] is None:  # nothing counted: no share, and why
            lines.append(
                f"{d['name']}: no lost share: no sample counted ({d['not_counted_because']}); "
                f"E''' {d['objective']['value']:.4f} mm{e_on}"
            )
            lines.extend(unseen)
            continue
        lines.append(
            f"{d['name']}: ball lost {100 * d['lost_share']:.2f} % of the time, "
            f"{plural(d['lost_intervals'], 'interval')}, longest {d['longest_lost_s']:.2f} s; "
            f"E''' {d['objective']['value']:.4f} mm{e_on}"
        )
        lines.extend(unseen)
        if "dropouts" in d:
            lines.append(
                f"  dropouts (lost {d['dropout_s']:g} s or longer): {d['dropouts']}, "
                f"{d['dropouts_per_minute']:.2f} per minute of running time; ball inside a "
                f"robot (left out) {100 * d['ball_in_robot_share']:.2f} % of the samples"
            )
        lines.append(
            "  sightings per camera: "
            + ", ".join(f"{c['id']}: {100 * c['share']:.0f} %" for c in d["cameras"])
        )
    return "\n".join(lines) + "\n"


def cover_text(doc: dict) -> str:
    """The smallest fields of view of N straight-down cameras, best tiling first."""
    xmin, xmax, ymin, ymax = doc["area_mm"]
    first, *rest = doc["tilings"]
    lines = [
        f"{plural(doc['cameras'], 'straight-down camera')} at {doc['height_mm']:g} mm cover the "
        f"{xmax - xmin:g} x {ymax - ymin:g} mm raster area of {doc['preset']} "
        f"(at ball height) with at least\n  hfov {first['hfov_deg']:.2f} deg x vfov "
        f"{first['vfov_deg']:.2f} deg, tiled {first['cols']} x {first['rows']} "
        "(x by y); yaw 90 deg swaps the two angles"
    ]
    for t in rest:
        lines.append(
            f"  or tiled {t['cols']} x {t['rows']}: {t['hfov_deg']:.2f} x {t['vfov_deg']:.2f} deg"
        )
    return "\n".join(lines) + "\n"


def sweep_text(table) -> str:
    """E''' and time per camera count, and the fit a exp(-b N)."""
    lensed = any(r.result.coverage is not None for r in table.rows)
    head = f"{'N':>3} {'E_mm':>9} {'time_s':>7}"
    lines = [head + ("  coverage" if lensed else "")]
    for r in table.rows:
        line = f"{r.n:>3} {r.value:9.4f} {r.result.elapsed_s:7.2f}"
        cov = r.result.coverage
        if cov is not None:
            line += f"  {100 * cov['share']:5.1f} %" + ("" if cov["met"] else "  NOT MET")
        lines.append(line)
        lines.extend(f"    NOT MET: {v}" for v in r.result.violations)
    if math.isfinite(table.a):
        short = [
            r.n
            for r in table.rows
            if (r.result.coverage and not r.result.coverage["met"]) or r.result.violations
        ]
        lines.append(f"fit: {fit_words(table.a, table.b)}" + (
            f" (through N = {', '.join(map(str, short))} too, whose layouts are NOT MET above)"
            if short else ""))  # fmt: skip
    return "\n".join(lines) + "\n"


def distribution_text(doc: dict, inputs: int) -> str:
    """One line: what the distribution file holds."""
    nx, ny = doc["shape"]
    used = len(doc["sources"])  # a log given twice, or left out when cancelled, is not
    return (
        f"wrote {doc['out']}: {nx} x {ny} raster, {doc['samples']} robot samples "
        f"from {plural(used, 'input')}" + (f" (of {inputs} given)" if used != inputs else "") + "\n"
    )


def logs_text(doc: dict) -> str:
    """What `camplan logs info` prints: per log its size, duration, messages, teams, damage."""
    from camplan.core.logs.reader import TYPE_NAMES  # the reader: only for commands on logs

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
        streams = s.get("vision_streams") or {}
        used = streams.get("used") or {}
        for c in s["cameras"]:
            pos = c.get("position_mm")
            lines.append(
                f"  camera {c['id']}: {c['frames']} frames"
                + (f" ({used[str(c['id'])]})" if str(c["id"]) in used else "")
                + (f", at x {pos[0]:g}, y {pos[1]:g}, z {pos[2]:g} mm" if pos else "")
                + (f"; calibration: {c['calibration']}" if c.get("calibration") else "")
            )
        if streams.get("duplicates"):
            lines.append(
                f"  vision: every frame came twice (the 2010 and the 2014 stream); "
                f"{streams['duplicates']} copies skipped, each frame counted once"
            )
        states = s.get("referee_states") or {}
        if states and not s["running_s"] and s["duration_s"] > 0:
            named = "; ".join(f"{k} {v:.1f} s" for k, v in list(states.items())[:4])
            lines.append(
                f"  no running game time: the referee says {named}; --all-time counts all "
                "of it (distribution, replay)"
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


def failures_text(intact: Layout, rows: list, replayed: dict | None = None) -> str:
    """The single-failure table: the intact plan, then each camera removed (``replayed``:
    the intact plan's replay, with the logs)."""
    from camplan.core.vision.views import FAILURE_WEIGHT, REQUIRED_WEIGHT

    lost = any("lost_share" in r for r in rows)
    head = (f"{'failed':>8} {'E_mm':>9} {'with holes':>12} {'robust part':>12} "
            f"{'coverage':>9} {'holes':>6}")  # fmt: skip
    head += f" {'lost':>7}" if lost else ""
    lines = [
        "single camera failures (the plan scored with each camera removed; 'with holes': the "
        "objective with the hole penalty, as evaluate gives that layout; 'robust part': the "
        f"same with the holes priced at 1/{REQUIRED_WEIGHT / FAILURE_WEIGHT:g}, as --robust "
        "counts a failure):",
        head,
    ]
    rep = intact.report
    lines.append(
        f"{'none':>8} {intact.value:9.3f} {rep.objective:12.3f} "
        f"{rep.objective_at(FAILURE_WEIGHT):12.3f} {100 * rep.share:8.1f}% "
        f"{len(rep.holes):6d}" + (f" {_share(replayed):>7}" if lost else "")
    )
    for r in rows:
        line = (
            f"{'camera ' + str(r['camera']):>8} {r['value']:9.3f} {r['with_hole_penalty']:12.3f} "
            f"{r['robust_part']:12.3f} {100 * r['coverage_share']:8.1f}% {r['hole_count']:6d}"
        )
        if lost:
            line += f" {_share(r):>7}"
        lines.append(line)
    why = next((r.get("not_counted_because") for r in [replayed or {}, *rows]
                if r.get("not_counted_because")), None)  # fmt: skip
    if lost and why:
        lines.append(f"lost: no figure, no sample of the logs counted ({why})")
    worst = max(rows, key=lambda r: r["with_hole_penalty"])
    lines.append(
        f"worst single failure: camera {worst['camera']} (objective with the hole penalty "
        f"{worst['with_hole_penalty']:.3f} mm, coverage {100 * worst['coverage_share']:.1f} %)"
    )
    return "\n".join(lines) + "\n"


def _share(row: dict | None) -> str:
    """A replay's lost share as the table prints it: "n/a" where no sample counted."""
    v = (row or {}).get("lost_share")
    return "n/a" if v is None else f"{100 * v:.2f}%"


def tolerance_text(tol) -> str:
    """The placement-error report of ``camplan evaluate --tolerance``."""
    from camplan.core.io.crew import tolerance_words

    v, c, o = tol.value, tol.coverage, tol.objective
    lines = [
        f"placement errors: position and height within ±{tol.position_mm:g} mm, pitch and "
        f"yaw within ±{tol.angle_deg:g}° ({tol.draws} draws, seed {tol.seed}):",
        f"  objective intact {o['intact']:.3f} mm, median {o['median']:.3f} mm, "
        f"95th percentile {o['p95']:.3f} mm",
        f"  E''' intact {v['intact']:.3f} mm, median {v['median']:.3f} mm, "
        f"95th percentile {v['p95']:.3f} mm",
        f"  coverage intact {100 * c['intact']:.2f} %, median {100 * c['median']:.2f} %, "
        f"5th percentile {100 * c['p05']:.2f} %, 95th percentile {100 * c['p95']:.2f} %; "
        f"{100 * c['draws_met']:.0f} % of the draws meet the coverage requirement",
        f"  per camera, the largest errors that keep the coverage and the objective within "
        f"{100 * tol.loss:g} % (the others in place):",
    ]
    for row in tol.cameras:
        lines.append(f"    camera {row['camera']}: {tolerance_words(row)}")
    return "\n".join(lines) + "\n"
