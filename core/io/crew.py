"""What the crew hangs: per camera the numbers and words a crew on a ladder needs.

For every camera of a layout: its position (z is the height of the lens' optical centre
above the floor), its lens, its pitch, yaw and roll in words ("tilted 12 deg toward +y"),
its aim point (where the optical axis meets the floor), the truss it hangs on with the
distance along it from the truss's first end, and its offsets from the field lines a crew
can measure from (halfway line, goal lines, touch lines). The CSV and the crew sheet
(:mod:`camplan.gui.crew_sheet`) are both made from these records.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from datetime import datetime, timezone
from typing import TYPE_CHECKING

import numpy as np

from camplan.core._version import __version__
from camplan.core.vision.views import Optic
from camplan.core.words import deg, mm

if TYPE_CHECKING:  # the layout calls into this module for its CSV
    from camplan.core.io.layout import Layout

CSV_COLUMNS = [
    "camera",
    "x_mm",
    "y_mm",
    "z_mm",
    "lens",
    "hfov_deg",
    "vfov_deg",
    "width_px",
    "height_px",
    "pitch_deg",
    "yaw_deg",
    "roll_deg",
    "aim_x_mm",
    "aim_y_mm",
    "ssl_vision_id",
    "ssl_vision_tz_mm",
    "calibration",
]


@dataclass(frozen=True)
class CameraSheet:
    """One camera as the crew hangs it."""

    id: int
    x: float
    y: float
    z: float  # height of the lens' optical centre above the floor (mm)
    fixed: bool
    optic: Optic
    aim: tuple[float, float] | None  # where the optical axis meets the floor; None: never
    truss: int | None  # 1-based index of the truss it hangs on
    along_mm: float | None  # distance along that truss from its first end (x1, y1)
    pose_words: str
    lines_words: str
    tolerance_words: str = ""  # how exactly to hang and aim it (empty: not worked out)
    #: the mounting constraints this camera breaks, and for a fixed camera what it would
    #: break were it judged ("note: ..."): said on its card, never hung as if fine
    not_met: tuple[str, ...] = ()
    #: ssl-vision's id of it (None: none), the tz to type in, its calibration's verdict
    ssl_vision_id: int | None = None
    tz_mm: float | None = None
    verdict: str = ""
    #: what ssl-vision makes of it, in words; those that warn (not "ok") in ``ssl_warn``
    ssl_words: tuple[str, ...] = ()
    ssl_warn: tuple[str, ...] = ()

    @property
    def lens_words(self) -> str:
        lens = self.optic.lens
        if lens is None:
            return "no lens given (sees the whole field)"
        name = lens.name or "custom lens"
        w, h = lens.resolution
        return f"{name}: {lens.hfov_deg:.1f} x {lens.vfov_deg:.1f} deg, {w} x {h} px"

    def csv_row(self) -> list:
        lens, o = self.optic.lens, self.optic.orientation
        row = [self.id, f"{self.x:.1f}", f"{self.y:.1f}", f"{self.z:.1f}"]
        if lens is None:
            row += [""] * 5
        else:
            row += [
                lens.name,
                f"{lens.hfov_deg:.3f}",
                f"{lens.vfov_deg:.3f}",
                lens.resolution[0],
                lens.resolution[1],
            ]
        row += [deg(o.pitch), deg(o.yaw), deg(o.roll)]
        row += ["", ""] if self.aim is None else [f"{self.aim[0]:.1f}", f"{self.aim[1]:.1f}"]
        row += ["" if self.ssl_vision_id is None else self.ssl_vision_id,
                "" if self.tz_mm is None else f"{self.tz_mm:.1f}", self.verdict]  # fmt: skip
        return row


def aim_point(position, optic: Optic) -> tuple[float, float] | None:
    """Where the optical axis of a camera at ``position`` (x, y, z) meets the floor z = 0."""
    c = np.asarray(position, dtype=float)
    _, _, a = optic.orientation.axes()
    if a[2] >= -1e-9:
        return None  # looks at or above the horizon
    t = -c[2] / a[2]
    return (float(c[0] + t * a[0]) + 0.0, float(c[1] + t * a[1]) + 0.0)  # no "-0"


def _direction(dx: float, dy: float) -> str:
    """A horizontal direction in the field's words: +x, -y, or a bearing."""
    ang = math.degrees(math.atan2(dy, dx)) % 360
    for name, at in (("+x", 0), ("+y", 90), ("-x", 180), ("-y", 270), ("+x", 360)):
        if abs(ang - at) < 0.5:
            return name
    return f"bearing {ang:.0f} deg (counter-clockwise from +x)"


def pose_words(optic: Optic) -> str:
    """Pitch, yaw and roll as a crew would say them."""
    o = optic.orientation
    _, _, a = o.axes()
    u, _, _ = o.axes()
    tilt = math.degrees(math.acos(max(-1.0, min(1.0, -a[2]))))
    if tilt < 0.05:
        words = "looking straight down"
    else:
        words = f"tilted {tilt:.1f} deg toward {_direction(a[0], a[1])}"
    width = _direction(u[0], u[1])
    words += f"; image width along {width}"
    if deg(o.yaw) != "0":
        words += f" (turned {deg(o.yaw)} deg counter-clockwise seen from above)"
    return words


def lines_words(x: float, y: float, field) -> str:
    """Offsets of (x, y) from the halfway line, the nearer goal line and touch line."""
    hx, hy = field.length / 2, field.width / 2
    side = "+x" if x >= 0 else "-x"
    parts = [f"{abs(x):.0f} mm from the halfway line x = 0 toward the goal at {side}"]
    gx = hx if x >= 0 else -hx
    d = abs(x) - hx
    where = "behind" if d > 0 else "in front of"
    parts.append(f"{abs(d):.0f} mm {where} the goal line x = {gx:+.0f}")
    ty = hy if y >= 0 else -hy
    d = abs(y) - hy
    where = "outside" if d > 0 else "inside"
    parts.append(f"{abs(d):.0f} mm {where} the touch line y = {ty:+.0f}")
    return "; ".join(parts)


#: Below these, a camera's limits are too tight to keep by tape and eye: the sheet says
#: what to do about it.
TIGHT_MM = 25.0
TIGHT_DEG = 0.5


def _mm(v) -> str:
    return f"{math.floor(v):.0f} mm"


def _mounted_words(limit: dict) -> tuple[str, bool]:
    """A camera's position limits as its mounting allows them (see the ``directions`` of
    :func:`camplan.core.app.failures.camera_limits`), in words, and whether they are too tight
    to keep. On a truss: along it each way, and up or down; else the radius of what
    coverage and the objective allow, with every direction the mounting stops sooner."""
    dirs = limit["directions"]

    def stop(d) -> str:
        by = d.get("by")
        return f" ({by['words']})" if by else ""

    def reach(d) -> float:
        return math.inf if d["mm"] is None else float(d["mm"])

    vertical = [d for d in dirs if d["toward"] in ("up", "down")]
    flat = [d for d in dirs if d not in vertical]
    parts = []
    tight = False
    if limit.get("mounting", "").startswith("truss"):
        ways = []
        for d in flat:
            to = d["toward"].split(" toward ", 1)[-1]
            if reach(d) < POSITION_STEP_MM_SHEET:
                ways.append(f"not at all toward {to}{stop(d)}")
            elif d["mm"] is None:
                ways.append(f"over 2 m toward {to}")
            else:
                ways.append(f"{_mm(d['mm'])} toward {to}{stop(d)}")
                tight = tight or (d["by"] or {}).get("by") != "mounting" and reach(d) < TIGHT_MM
        parts.append(f"along {limit['mounting']}: " + ", ".join(ways) + "; nothing across it "
                     "(the truss holds it)")  # fmt: skip
    else:
        free = [d for d in flat if (d.get("by") or {}).get("by") != "mounting"]
        mount = [d for d in flat if (d.get("by") or {}).get("by") == "mounting"]
        r = min((reach(d) for d in free), default=math.inf)
        if math.isinf(r):
            parts.append("any position within 2 m keeps it")
        else:
            d = min(free, key=reach)
            if (d.get("by") or {}).get("at_limit"):  # never "within ±0 mm"
                parts.append(f"position at its limit: {d['by']['words']}")
            else:
                parts.append(f"hang within ±{_mm(r)}{stop(d)}")
            tight = r < TIGHT_MM
        said: dict = {}  # the directions the mounting stops sooner, grouped by what and how far
        for d in mount:
            if reach(d) >= r:
                continue
            to = d["toward"].removeprefix("toward ")
            key = (math.floor(reach(d)) if reach(d) >= POSITION_STEP_MM_SHEET else 0,
                   d["by"]["words"])  # fmt: skip
            said.setdefault(key, []).append(to)
        for (mm_, words), tos in said.items():
            ways = ", ".join(tos[:-1]) + (" or " if len(tos) > 1 else "") + tos[-1]
            if mm_ == 0:
                here = words.replace(" 0 mm that way", " where it hangs")
                parts.append(f"never toward {ways} ({here}: move it away, not toward it)")
            else:
                parts.append(f"toward {ways} at most {mm_:.0f} mm ({words})")
    h = min(vertical, key=reach) if vertical else None
    if h is not None and h["mm"] is not None:
        if (h.get("by") or {}).get("at_limit"):
            parts.append(f"height at its limit: {h['by']['words']}")
        else:
            parts.append(f"height within ±{_mm(h['mm'])}{stop(h)}")
        tight = tight or ((h["by"] or {}).get("by") != "mounting" and reach(h) < TIGHT_MM)
    return "; ".join(parts), tight


#: Moves shorter than the bisection's step: none at all.
POSITION_STEP_MM_SHEET = 5.0


def tolerance_words(limit: dict | None) -> str:
    """A camera's placement limits (see :func:`camplan.core.app.failures.camera_limits`) in
    the crew's words: how far it may be off and what a larger error breaks; a camera with
    no slack is "at its limit", with why, never "within ±0 mm"."""
    if not limit:
        return ""
    loss = 100 * limit.get("loss", 0.05)
    pos, ang = limit.get("position_mm"), limit.get("angle_deg")
    pos_by, ang_by = limit.get("position_by"), limit.get("angle_by")
    tight = False  # an error a crew cannot keep by tape and eye
    if limit.get("directions"):
        where, tight = _mounted_words(limit)
    elif pos is None:
        where = "any position within 2 m keeps it"
    elif pos_by and pos_by.get("at_limit"):
        where = f"position at its limit: {pos_by['words']}"
    else:
        where = f"hang within ±{math.floor(pos):.0f} mm" + (
            f" ({pos_by['words']})" if pos_by else "")  # fmt: skip
    if not limit.get("lens", True):
        aim = ""  # no lens: it sees everything, where it looks does not matter
    elif ang is None:
        aim = "any aim within 30° keeps it"
    elif ang_by and ang_by.get("at_limit"):
        aim = f"aim at its limit: {ang_by['words']}"
    else:
        aim = f"aim within ±{math.floor(ang * 10) / 10:.1f}°" + (
            f" ({ang_by['words']})" if ang_by else "")  # fmt: skip
    at_limit = (pos_by and pos_by.get("at_limit") and pos_by.get("by") != "mounting") or (
        ang_by and ang_by.get("at_limit"))  # fmt: skip
    tight = tight or bool(at_limit) or (ang is not None and ang < TIGHT_DEG)
    if tight:  # in effect +-0: say what to do about it
        aim += (
            "; too tight to hang by tape and eye: optimise again with a margin inside the "
            "views (--coverage-margin 100; in the window, Lenses & mounting > Margin inside "
            "the views) for slack, or check the view on the vision monitor while hanging it"
        )
    if limit.get("keep_share") is not None:
        kept = f"{100 * limit['keep_share']:.1f} % coverage kept"
    elif limit.get("coverage_met", True):
        kept = "coverage kept"
    else:
        kept = f"coverage not met: its {100 * limit.get('kept', 0.0):.1f} % kept"
    tail = f"{kept}, the objective at most {loss:g} % higher, the other cameras in place"
    head = "; ".join(p for p in (where, aim) if p)
    return f"{head}. {tail[0].upper()}{tail[1:]}."


def camera_sheets(
    layout: Layout, tol_mm: float = 1.0, limits: list | None = None
) -> list[CameraSheet]:
    """The crew's record of every camera of ``layout``; ``limits``: per camera the
    placement limits of :func:`camplan.core.app.failures.camera_limits` (None: not printed)."""
    field = layout.scenario.field
    trusses = layout.constraints.trusses
    sv = layout.ssl_vision
    required = layout.plan.require_calibration
    out = []
    for k, (cid, c, f, o) in enumerate(
        zip(layout.ids, layout.cameras, layout.fixed, layout.optics)
    ):
        sid, feas, tz = sv.ids[k], sv.feasibility[k], sv.tz[k]
        ssl_words, ssl_warn = _ssl_card(sid, feas, tz, float(c[2]), required)
        truss = along = None
        best = math.inf
        for m, t in enumerate(trusses):
            q = t.at(t.param(c[:2]))
            d = float(np.hypot(*(q - c[:2])))
            if d <= tol_mm and d < best:
                best, truss, along = d, m + 1, t.param(c[:2]) * t.length
        out.append(
            CameraSheet(
                id=int(cid),
                x=float(c[0]) + 0.0,  # + 0.0: no "-0" on the sheet
                y=float(c[1]) + 0.0,
                z=float(c[2]) + 0.0,
                fixed=bool(f),
                optic=o,
                aim=aim_point(c, o),
                truss=truss,
                along_mm=None if along is None else float(along),
                pose_words=pose_words(o),
                lines_words=lines_words(float(c[0]), float(c[1]), field),
                tolerance_words=tolerance_words(limits[k]) if limits else "",
                not_met=tuple(f"NOT MET: {v}" for v in layout.violations if k in v.cameras)
                + tuple(
                    f"note: {v} (fixed, not judged)" for v in layout.fixed_notes if k in v.cameras
                ),  # fmt: skip
                ssl_vision_id=sid,
                tz_mm=tz,
                verdict="" if feas is None else feas.verdict,
                ssl_words=ssl_words,
                ssl_warn=ssl_warn,
            )
        )
    return out


def _ssl_card(sid, feas, tz, height: float, required: bool) -> tuple[tuple, tuple]:
    """The card's ssl-vision lines of one camera (one when it calibrates "ok"), and
    those of them that warn."""
    if sid is None:
        return (), ()
    if feas is None:
        return (f"ssl-vision: camera id {sid} (no lens: nothing to calibrate)",), ()
    x1, y1, x2, y2 = feas.tile
    if abs(tz - height) > 0.5:
        tz_words = (f"type in tz = {tz:.0f} mm (not its height {height:.0f} mm: it is tilted, "
                    "and ssl-vision's tz is along its optical axis)")  # fmt: skip
    else:
        tz_words = f"type in tz = {tz:.0f} mm (its height above the floor: measure it)"
    head = (f"ssl-vision Thread {sid} (camera id {sid}), calibrated on its tile x "
            f"{x1:g}..{x2:g}, y {y1:g}..{y2:g} mm, its corners the control points: "
            f"calibration {feas.verdict}; {tz_words}")  # fmt: skip
    if feas.verdict == "ok":
        return (head,), ()
    line = ("NOT MET: " if required else "") + f"Calibration {feas.verdict}: {feas.why}"
    return (head, line), (line,)


#: The jump of a ball at a seam the sheet's height advice keeps under (mm).
SEAM_JUMP_MM = 10.0


def seam_lines(layout) -> list[str]:
    """The sheet's words on each seam: the overlap, the ball's margin, and how carefully
    to measure the heights (so that a ball crossing it jumps less than SEAM_JUMP_MM)."""
    out = []
    need = layout.plan.min_seam_mm
    for s in layout.ssl_vision.seams:
        words = f"Seam {s.a}|{s.b}: overlap {s.min_overlap_mm:.0f} mm at robot-top height"
        if need is not None and s.min_overlap_mm < need:
            words = "NOT MET: " + words + f" (at least {need:g} mm asked)"
        words += (f", a ball on it {s.ball_margin_mm:.0f} mm inside both images"
                  + ("" if s.ball_margin_ok else
                     " (the Vision Processor drops balls within 170 mm of the edge)"))  # fmt: skip
        if s.jump_mm > 0:
            tol = SEAM_JUMP_MM * 50.0 / s.jump_mm
            words += (f"; a height 50 mm off moves a ball there {s.jump_mm:.0f} mm: measure "
                      f"to +-{tol:.0f} mm for under {SEAM_JUMP_MM:g} mm")  # fmt: skip
        out.append(words)
    return out


def summary_lines(layout: Layout, when: datetime | None = None) -> list[str]:
    """The sheet's summary: field, coverage, pixels, E''', distribution, version, date."""
    f = layout.scenario.field
    px = layout.report.pixels_dict()
    when = when or datetime.now(timezone.utc)
    head = layout.headline
    lines = [
        f"Field {f.name}: playing area {f.length:g} x {f.width:g} mm (x by y), "
        f"{f.area[1] - f.area[0]:g} x {f.area[3] - f.area[2]:g} mm with the margins",
    ]
    first, *rest = head.lines()
    lines.append(
        f"Objective {mm(head.objective)} (E''' = {head.value:.4f} mm): {head.objective_name}"
    )
    for line in rest:
        lines.append(line[0].upper() + line[1:])
    if px["worst_mm_per_px"] is not None:
        flag = " - below the 6 px the vision needs" if px["below_threshold"] else ""
        lines.append(
            f"Pixels: worst {px['worst_mm_per_px']:.2f} mm per pixel on the floor; the ball is "
            f"at least {px['min_ball_px']:.1f} px across{flag}"
        )
    else:
        lines.append("Pixels: no lens given, so no pixel size")
    lines.append(f"Scored on the robot distribution: {layout.scenario.distribution.source}")
    note = layout.plan.distribution_note
    if note:
        lines.append("Note: " + note)
    sv = layout.ssl_vision
    if sv.note:
        lines.append("ssl-vision: " + sv.note)
    lines.extend(seam_lines(layout))
    if layout.violations:
        lines.append("NOT MET: " + "; ".join(layout.violations))
    if layout.fixed_notes:
        lines.append("Fixed cameras (not judged, where the venue has them): "
                     + "; ".join(layout.fixed_notes))  # fmt: skip
    lines.append(f"camplan {__version__}, {when.strftime('%Y-%m-%d %H:%M')} UTC")
    return lines


def crew_csv(layout: Layout) -> str:
    """The crew's CSV: ``camera,x_mm,y_mm,z_mm`` then lens, pose and aim point columns."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for s in camera_sheets(layout):
        w.writerow(s.csv_row())
    return buf.getvalue()


def ssl_vision_lines(layout) -> list[str]:
    """What ssl-vision will make of the plan's cameras, a line each: the camera's
    ssl-vision id and tile, whether it can be calibrated (and why not), the tz to type
    in; then each seam; or, for a count ssl-vision cannot tile, that once."""
    sv = layout.ssl_vision
    out = []
    if not sv.supported:
        return [f"ssl-vision: {sv.note}"] if sv.note else []
    for cid, sid, f, tz in zip(layout.ids, sv.ids, sv.feasibility, sv.tz):
        if f is None:
            out.append(f"ssl-vision: camera {cid} is id {sid} (no lens: nothing to calibrate)")
            continue
        x1, y1, x2, y2 = f.tile
        out.append(
            f"ssl-vision: camera {cid} is id {sid}, tile x {x1:g}..{x2:g}, y {y1:g}..{y2:g} mm; "
            f"calibration {f.verdict}: {f.why}; tz {tz:.0f} mm (type it in)"
        )
    for s in sv.seams:
        ball = (
            ""
            if s.ball_margin_ok
            else " (the Vision Processor drops balls nearer the edge than 170 mm)"
        )
        out.append(
            f"ssl-vision seam {s.a}-{s.b}: the views overlap {s.min_overlap_mm:.0f} mm across "
            f"the tiles' edge at robot-top height; a ball on it lies {s.ball_margin_mm:.0f} mm "
            f"inside both images{ball}; a height 50 mm off moves a ball there by up to "
            f"{s.jump_mm:.0f} mm"
        )
    if sv.note:
        out.append(f"ssl-vision: {sv.note}")
    return out
