"""The crew sheet: what goes up the ladder, as PDF (vector, text selectable) or PNG pages.

Page 1 holds the title, the summary (field, coverage, pixels, E''', distribution, version
and date), the plan drawing with its legend, and the first camera records; cameras that do
not fit continue on the next pages. The numbers and words come from
:mod:`camplan.core.io.crew`; this module only draws them.
"""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path

import numpy as np
from PySide6.QtCore import (
    QBuffer,
    QByteArray,
    QIODevice,
    QLineF,
    QMarginsF,
    QPointF,
    QRectF,
    QSizeF,
    Qt,
)
from PySide6.QtGui import (
    QBrush,
    QColor,
    QFont,
    QFontMetricsF,
    QImage,
    QPageLayout,
    QPageSize,
    QPainter,
    QPdfWriter,
    QPen,
    QPolygonF,
)

from camplan.core.errors import CamplanError, CamplanWarning
from camplan.core.io.crew import camera_sheets, summary_lines
from camplan.core.model.camera import footprint
from camplan.core.words import deg

# Colours (and each overlay also has its own line style, so that it reads in grey too).
INK = QColor(0, 0, 0)
WARN = QColor(215, 25, 28)  # what is not met
FIELD = QColor(30, 90, 40)
GRID = QColor(205, 215, 205)
CAMERA = QColor(235, 90, 40)
FIXED = QColor(120, 120, 130)
FOOT = QColor(40, 90, 200)
TRUSS = QColor(139, 90, 43)
REGION = QColor(20, 140, 60)
SEAM = QColor(120, 60, 170)  # ssl-vision's seams between tiles
FORBID = QColor(200, 20, 30)
PNG_SIZE = (1754, 1240)  # A4 landscape at 150 dpi


def _field_paths(field):
    """Outline segments of the markings in mm, as polylines."""
    hx, hy = field.length / 2, field.width / 2
    lines = [[(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy), (-hx, -hy)], [(0, -hy), (0, hy)]]
    r = field.center_circle_radius
    lines.append(
        [(r * math.cos(t), r * math.sin(t)) for t in [2 * math.pi * k / 64 for k in range(65)]]
    )
    for s in (-1, 1):
        gx, gw, gd = s * hx, field.goal_width / 2, field.goal_depth
        lines.append([(gx, -gw), (gx + s * gd, -gw), (gx + s * gd, gw), (gx, gw)])
        d, w = field.defense_depth, field.defense_width / 2
        if field.defense_rounded:
            h = w - d
            pts = [(gx, -w)]
            pts += [
                (gx - s * d * math.sin(t), -h - d * math.cos(t))
                for t in [math.pi / 2 * k / 16 for k in range(1, 17)]
            ]
            pts += [
                (gx - s * d * math.sin(t), h + d * math.cos(t))
                for t in [math.pi / 2 * k / 16 for k in range(16, -1, -1)]
            ]
            lines.append(pts)
        else:
            lines.append([(gx, -w), (gx - s * d, -w), (gx - s * d, w), (gx, w)])
    return lines


def _nice_step(span_mm: float, target: int = 8) -> float:
    """A tick step of 1, 2 or 5 times a power of ten giving about ``target`` ticks."""
    raw = span_mm / max(target, 1)
    p = 10 ** math.floor(math.log10(raw))
    return next(k * p for k in (1, 2, 5, 10) if k * p >= raw)


class _Sheet:
    """Drawing helpers in device units; ``u`` is a thousandth of the page width."""

    def __init__(self, painter: QPainter, page: QRectF):
        self.p = painter
        self.page = page
        self.u = page.width() / 1000.0
        self.m = 28 * self.u
        painter.setRenderHint(QPainter.RenderHint.Antialiasing)

    def font(self, size: float, bold: bool = False) -> QFont:
        f = QFont("DejaVu Sans")
        f.setPixelSize(max(1, int(size * self.u)))
        f.setBold(bold)
        self.p.setFont(f)
        return f

    def pen(self, colour, width=1.0, style=Qt.PenStyle.SolidLine) -> None:
        self.p.setPen(QPen(colour, max(1.0, width * self.u), style))

    def text(self, rect: QRectF, text: str, flags=None) -> float:
        """Draw wrapped text in ``rect``; returns the height it took."""
        flags = (
            flags
            if flags is not None
            else (Qt.AlignmentFlag.AlignLeft | Qt.AlignmentFlag.AlignTop | Qt.TextFlag.TextWordWrap)
        )
        used = QFontMetricsF(self.p.font()).boundingRect(rect, int(flags), text)
        self.p.drawText(rect, int(flags), text)
        return used.height()

    def height_of(self, width: float, text: str) -> float:
        flags = Qt.AlignmentFlag.AlignLeft | Qt.TextFlag.TextWordWrap
        return (
            QFontMetricsF(self.p.font())
            .boundingRect(QRectF(0, 0, width, 1e6), int(flags), text)
            .height()
        )


def _card_lines(s) -> list[tuple[str, bool]]:
    o = s.optic.orientation
    lines = [
        (
            f"Camera {s.id}{' (fixed)' if s.fixed else ''}: x {s.x:.0f}, y {s.y:.0f}, "
            f"z {s.z:.0f} mm",
            True,
        ),
        *((text, True) for text in s.not_met),
        (f"Lens: {s.lens_words}", False),
        (
            f"Pose: {s.pose_words} (pitch {deg(o.pitch)}, yaw {deg(o.yaw)}, "
            f"roll {deg(o.roll)} deg)",
            False,
        ),
        (
            "Aim point (optical axis on the floor): "
            + (
                "none, the axis misses the floor"
                if s.aim is None
                else f"x {s.aim[0]:.0f}, y {s.aim[1]:.0f} mm"
            ),
            False,
        ),  # fmt: skip
        (
            "Not on a truss"
            if s.truss is None
            else f"On truss {s.truss}, {s.along_mm:.0f} mm from its first end",
            False,
        ),
        (f"From the lines: {s.lines_words}", False),
    ]
    if s.tolerance_words:
        lines.append((f"Tolerance: {s.tolerance_words}", False))
    lines.extend((text, text in s.ssl_warn) for text in s.ssl_words)
    return lines


def _draw_plan(sh: _Sheet, box: QRectF, layout, records) -> tuple[list, list]:
    """Draw the plan of the field in ``box``; returns the names drawn on it, each (text,
    its rectangle), and the cameras' markers' rectangles."""
    p, u = sh.p, sh.u
    sc = layout.scenario
    f = sc.field
    xmin, xmax, ymin, ymax = f.area
    inner = box.adjusted(44 * u, 6 * u, -6 * u, -30 * u)  # room for tick labels
    scale = min(inner.width() / (xmax - xmin), inner.height() / (ymax - ymin))
    ox = inner.left() + (inner.width() - (xmax - xmin) * scale) / 2
    oy = inner.top() + (inner.height() - (ymax - ymin) * scale) / 2

    def to_page(x, y):  # +y up on paper, as on the screen
        return QPointF(ox + (x - xmin) * scale, oy + (ymax - y) * scale)

    # floor, grid, labelled ticks
    sh.pen(QColor(120, 120, 120), 1.0, Qt.PenStyle.DashLine)
    p.setBrush(QColor(236, 244, 236))
    p.drawRect(QRectF(to_page(xmin, ymax), to_page(xmax, ymin)))
    step = _nice_step(max(xmax - xmin, ymax - ymin), 10)
    sh.font(8.5)
    for k in range(math.ceil(xmin / step), math.floor(xmax / step) + 1):
        x = k * step
        sh.pen(GRID, 0.8)
        p.drawLine(to_page(x, ymin), to_page(x, ymax))
        sh.pen(INK, 0.8)
        a = to_page(x, ymin)
        p.drawLine(a, a + QPointF(0, 5 * u))
        p.drawText(
            QRectF(a.x() - 40 * u, a.y() + 6 * u, 80 * u, 14 * u),
            int(Qt.AlignmentFlag.AlignHCenter),
            f"{x:.0f}",
        )
    for k in range(math.ceil(ymin / step), math.floor(ymax / step) + 1):
        y = k * step
        sh.pen(GRID, 0.8)
        p.drawLine(to_page(xmin, y), to_page(xmax, y))
        sh.pen(INK, 0.8)
        a = to_page(xmin, y)
        p.drawLine(a, a - QPointF(5 * u, 0))
        p.drawText(
            QRectF(a.x() - 46 * u, a.y() - 7 * u, 40 * u, 14 * u),
            int(Qt.AlignmentFlag.AlignRight | Qt.AlignmentFlag.AlignVCenter),
            f"{y:.0f}",
        )
    b = to_page(xmax, ymin)
    p.drawText(QRectF(b.x() - 120 * u, b.y() + 18 * u, 120 * u, 12 * u),
               int(Qt.AlignmentFlag.AlignRight), "x (mm)")  # fmt: skip
    t = to_page(xmin, ymax)
    p.drawText(QRectF(t.x() - 46 * u, t.y() - 14 * u, 60 * u, 12 * u),
               int(Qt.AlignmentFlag.AlignLeft), "y (mm)")  # fmt: skip
    # coverage holes: each raster point short, a red square one step wide (thinned to one
    # per coarser cell when there are many, as the window draws them)
    holes = layout.report.holes
    if len(holes):
        from camplan.gui.field_view import thin_holes

        marks = thin_holes(np.asarray(holes, float))
        step = (
            sc.raster.step
            if len(marks) == len(holes)
            else max(
                sc.raster.step,
                float(np.min(np.diff(np.unique(marks[:, 0])), initial=sc.raster.step)),
            )
        )
        half = 0.5 * step * scale
        p.setPen(Qt.PenStyle.NoPen)
        p.setBrush(QColor(215, 25, 28, 150))
        for x, y in marks:
            c = to_page(float(x), float(y))
            p.drawRect(QRectF(c.x() - half, c.y() - half, 2 * half, 2 * half))
        p.setBrush(Qt.BrushStyle.NoBrush)
    # field markings
    sh.pen(FIELD, 2.0)
    p.setBrush(Qt.BrushStyle.NoBrush)
    for line in _field_paths(f):
        p.drawPolyline(QPolygonF([to_page(*q) for q in line]))
    # constraints (their names are drawn last, clear of the cameras: see _place_labels)
    cons = layout.constraints
    labels: list = []  # (text, colour, font size, bold, baselines to try in turn)
    sh.font(8.5)
    for k, z in enumerate(cons.regions):
        sh.pen(REGION, 1.6, Qt.PenStyle.DashLine)
        p.setBrush(Qt.BrushStyle.NoBrush)
        poly = QPolygonF([to_page(*q) for q in z.poly])
        p.drawPolygon(poly)
        labels.append((f"allowed {k + 1}", REGION, 8.5, False, _inside_corners(poly, u)))
    for k, z in enumerate(cons.forbidden):
        sh.pen(FORBID, 1.6)
        p.setBrush(QBrush(FORBID, Qt.BrushStyle.BDiagPattern))
        poly = QPolygonF([to_page(*q) for q in z.poly])
        p.drawPolygon(poly)
        labels.append((f"forbidden {k + 1}", FORBID, 8.5, False, _inside_corners(poly, u)))
    for k, t in enumerate(cons.trusses):
        sh.pen(TRUSS, 4.0)
        a, e = to_page(t.x1, t.y1), to_page(t.x2, t.y2)
        p.drawLine(a, e)
        p.setBrush(TRUSS)
        p.drawEllipse(a, 4 * u, 4 * u)  # its first end
        # by its first end, above or below the truss, else further along it
        along = [a + (e - a) * f for f in (0.0, 0.25, 0.5, 0.75)]
        spots = [q + d for q in along for d in (QPointF(6 * u, -5 * u), QPointF(6 * u, 14 * u))]
        labels.append((f"truss {k + 1}", TRUSS, 8.5, False, spots))
    # ssl-vision's seams: each shared tile edge, red where too narrow or a ball is lost
    sv = layout.ssl_vision
    need = layout.plan.min_seam_mm
    for s in sv.seams:
        bad = not s.ball_margin_ok or (need is not None and s.min_overlap_mm < need)
        sh.pen(WARN if bad else SEAM, 2.2, Qt.PenStyle.DashLine)
        a, e = to_page(s.edge[0], s.edge[1]), to_page(s.edge[2], s.edge[3])
        p.drawLine(a, e)
        mid = (a + e) / 2
        labels.append((f"seam {s.a}|{s.b}: {s.min_overlap_mm:.0f} mm", WARN if bad else SEAM,
                       8.0, False, [mid + QPointF(4 * u, -4 * u), mid + QPointF(4 * u, 12 * u),
                                    a + (e - a) * 0.25 + QPointF(4 * u, -4 * u)]))  # fmt: skip
    # footprints on the floor, aim points (clipped to the drawn area)
    p.save()
    p.setClipRect(QRectF(to_page(xmin, ymax), to_page(xmax, ymin)))
    p.setBrush(Qt.BrushStyle.NoBrush)
    for s in records:
        if s.optic.lens is None:
            continue
        try:
            fp = footprint((s.x, s.y, s.z), s.optic.lens, s.optic.orientation, 0.0, 30_000)
        except CamplanError:
            continue
        sh.pen(FOOT, 1.3, Qt.PenStyle.DashDotLine)
        p.drawPolygon(QPolygonF([to_page(*q) for q in fp]))
    for s in records:
        if s.aim is None:
            continue
        c, a = to_page(s.x, s.y), to_page(*s.aim)
        sh.pen(FOOT, 1.0)
        if QLineF(c, a).length() > 2 * u:
            p.drawLine(c, a)
        r = 5 * u
        sh.pen(FOOT, 1.8)
        p.drawLine(a + QPointF(-r, -r), a + QPointF(r, r))
        p.drawLine(a + QPointF(-r, r), a + QPointF(r, -r))
    p.restore()
    # the goals by name: above the goal, else below it, else a little further out
    sh.font(9, bold=True)
    for s in (-1, 1):
        text = f"goal at {'+x' if s > 0 else '-x'}"
        # from the back of the goal inward (a name centred on it ran past the plan's edge)
        gx, gy = s * (f.length / 2 + f.goal_depth), f.goal_width / 2 + 150
        spots = [(to_page(gx, y) + QPointF(0, dy * u), s > 0)
                 for y, dy in ((gy, -3), (-gy, 11), (gy + 500, -3), (-gy - 500, 11))]  # fmt: skip
        labels.insert(0 if s < 0 else 1, (text, FIELD, 9, True, spots))  # placed first
    # origin and axis arrows
    o = to_page(0, 0)
    arrow = min(1000.0, (xmax - xmin) / 8)
    sh.pen(INK, 1.6)
    for dx, dy, label in ((arrow, 0, "+x"), (0, arrow, "+y")):
        tip = to_page(dx, dy)
        p.drawLine(o, tip)
        d = QLineF(tip, o).unitVector()
        back = QPointF(d.dx(), d.dy()) * 9 * u
        side = QPointF(-d.dy(), d.dx()) * 4 * u
        p.setBrush(INK)
        p.drawPolygon(QPolygonF([tip, tip + back + side, tip + back - side]))
        sh.font(9, bold=True)
        p.drawText(tip + QPointF(4 * u, -4 * u), label)
    p.setBrush(Qt.BrushStyle.NoBrush)
    p.drawEllipse(o, 5 * u, 5 * u)
    sh.font(8.5)
    p.drawText(o + QPointF(6 * u, 14 * u), "origin (0, 0)")
    # scale bar
    bar = _nice_step(xmax - xmin, 6)
    b0 = to_page(xmax, ymin) + QPointF(-bar * scale, 34 * u)
    sh.pen(INK, 2.0)
    p.drawLine(b0, b0 + QPointF(bar * scale, 0))
    for q in (b0, b0 + QPointF(bar * scale, 0)):
        p.drawLine(q + QPointF(0, -4 * u), q + QPointF(0, 4 * u))
    sh.font(8.5)
    p.drawText(
        QRectF(b0.x() - 130 * u, b0.y() - 7 * u, 125 * u, 14 * u),
        int(Qt.AlignmentFlag.AlignRight | Qt.AlignmentFlag.AlignVCenter),
        f"scale: {bar:.0f} mm",
    )
    # cameras
    r = 11 * u
    for s in records:
        c = to_page(s.x, s.y)
        sh.pen(INK, 1.5)
        p.setBrush(FIXED if s.fixed else CAMERA)
        if s.fixed:
            p.drawRect(QRectF(c.x() - r, c.y() - r, 2 * r, 2 * r))
        else:
            p.drawEllipse(c, r, r)
        sh.font(10, bold=True)
        p.setPen(QColor(255, 255, 255))
        p.drawText(QRectF(c.x() - r, c.y() - r, 2 * r, 2 * r),
                   int(Qt.AlignmentFlag.AlignCenter), str(s.id))  # fmt: skip
    markers = [QRectF(to_page(s.x, s.y) - QPointF(r, r), QSizeF(2 * r, 2 * r)) for s in records]
    return _place_labels(sh, labels, markers, box), markers


def _inside_corners(poly, u: float) -> list:
    """Where a zone's name can go: inside its bounding box's corners, top left first, as
    (point, whether the text ends there rather than starts there)."""
    b = poly.boundingRect()
    return [(b.topLeft() + QPointF(3 * u, 11 * u), False),
            (b.topRight() + QPointF(-3 * u, 11 * u), True),
            (b.bottomLeft() + QPointF(3 * u, -4 * u), False),
            (b.bottomRight() + QPointF(-3 * u, -4 * u), True),
            (b.topLeft() + QPointF(0, -3 * u), False),  # then just outside it
            (b.bottomLeft() + QPointF(0, 11 * u), False),
            (b.topRight() + QPointF(0, -3 * u), True),
            (b.bottomRight() + QPointF(0, 11 * u), True)]  # fmt: skip


def _place_labels(sh: _Sheet, labels: list, markers: list, box: QRectF) -> list:
    """Draw each name (of a goal, a truss, a zone) at the first of its places where it
    covers no camera and no name drawn before, on a pale backing (a view's edge along
    it does not cross it out); where every place covers something, at the one that
    covers least (a camera's marker counting double). A
    place is a baseline's start, or (point, True) the baseline's end. Returns (text,
    rectangle) of each name drawn, in order."""
    p, u = sh.p, sh.u
    taken: list = []
    for text, colour, size, bold, places in labels:
        sh.font(size, bold=bold)
        fm = p.fontMetrics()
        w = fm.horizontalAdvance(text)
        pairs = [q if isinstance(q, tuple) else (q, False) for q in places]
        spots = [q - QPointF(w, 0) if ends else q for q, ends in pairs]
        rects = [QRectF(q.x() - 2 * u, q.y() - fm.ascent() - u, w + 4 * u, fm.height() + 2 * u)
                 for q in spots]  # fmt: skip

        def hidden(rc):  # how much it would cover: a camera's marker counts double
            cover = [rc.intersected(m) for m in markers] + [rc.intersected(t) for t in taken]
            area = [c.width() * c.height() for c in cover]
            return 2 * sum(area[: len(markers)]) + sum(area[len(markers) :])

        costs = [hidden(rc) + (0 if box.contains(rc) else 1e9) for rc in rects]
        k = costs.index(min(costs))  # the first that covers nothing, else the least
        p.fillRect(rects[k], QColor(255, 255, 255, 210))
        sh.pen(colour)
        p.drawText(spots[k], text)
        taken.append(rects[k])
    return [(text, rc) for (text, *_), rc in zip(labels, taken)]


def _draw_legend(sh: _Sheet, box: QRectF, holes: bool = False, seams: bool = False) -> None:
    p, u = sh.p, sh.u
    entries = [
        *([("coverage hole (red: not seen)", "hole")] if holes else []),
        ("camera (number: the table)", "camera"),
        ("fixed camera", "fixed"),
        ("aim point: the optical axis on the floor", "aim"),
        ("what a camera sees on the floor", "foot"),
        ("truss (dot: its first end)", "truss"),
        ("allowed region", "region"),
        ("forbidden zone", "forbid"),
        ("field lines", "field"),
        *([("ssl-vision seam: tiles' edge, overlap (red: too narrow)", "seam")] if seams else []),
    ]
    sh.font(8.5)
    cols = 3
    w = box.width() / cols
    for i, (label, kind) in enumerate(entries):
        x = box.left() + (i % cols) * w
        y = box.top() + (i // cols) * 18 * u
        g = QRectF(x, y + 2 * u, 22 * u, 11 * u)
        mid = QPointF(g.center())
        p.setBrush(Qt.BrushStyle.NoBrush)
        if kind in ("camera", "fixed"):
            sh.pen(INK, 1.2)
            p.setBrush(CAMERA if kind == "camera" else FIXED)
            if kind == "camera":
                p.drawEllipse(mid, 5.5 * u, 5.5 * u)
            else:
                p.drawRect(QRectF(mid.x() - 5.5 * u, mid.y() - 5.5 * u, 11 * u, 11 * u))
        elif kind == "aim":
            sh.pen(FOOT, 1.8)
            r = 5 * u
            p.drawLine(mid + QPointF(-r, -r), mid + QPointF(r, r))
            p.drawLine(mid + QPointF(-r, r), mid + QPointF(r, -r))
        elif kind == "foot":
            sh.pen(FOOT, 1.3, Qt.PenStyle.DashDotLine)
            p.drawRect(g)
        elif kind == "hole":
            p.setPen(Qt.PenStyle.NoPen)
            p.setBrush(QColor(215, 25, 28, 150))
            p.drawRect(g)
        elif kind == "truss":
            sh.pen(TRUSS, 4.0)
            p.drawLine(g.topLeft() + QPointF(0, 5 * u), g.topRight() + QPointF(0, 5 * u))
            p.setBrush(TRUSS)
            p.drawEllipse(g.topLeft() + QPointF(0, 5 * u), 3.5 * u, 3.5 * u)
        elif kind == "region":
            sh.pen(REGION, 1.6, Qt.PenStyle.DashLine)
            p.drawRect(g)
        elif kind == "forbid":
            sh.pen(FORBID, 1.6)
            p.setBrush(QBrush(FORBID, Qt.BrushStyle.BDiagPattern))
            p.drawRect(g)
        elif kind == "seam":
            sh.pen(SEAM, 2.2, Qt.PenStyle.DashLine)
            p.drawLine(g.topLeft() + QPointF(0, 5 * u), g.topRight() + QPointF(0, 5 * u))
        else:
            sh.pen(FIELD, 2.0)
            p.drawLine(g.topLeft() + QPointF(0, 5 * u), g.topRight() + QPointF(0, 5 * u))
        sh.pen(INK)
        p.drawText(QPointF(x + 28 * u, y + 11 * u), label)


def _page_header(sh: _Sheet, title: str, page_no: int, pages: int) -> float:
    sh.font(20, bold=True)
    sh.pen(INK)
    r = QRectF(sh.page.left() + sh.m, sh.page.top() + sh.m, sh.page.width() - 2 * sh.m, 30 * sh.u)
    sh.p.drawText(r, int(Qt.AlignmentFlag.AlignLeft), title)
    sh.font(9)
    sh.p.drawText(r, int(Qt.AlignmentFlag.AlignRight), f"page {page_no} of {pages}")
    return r.bottom() + 4 * sh.u


def _cards_height(sh: _Sheet, width: float, s) -> float:
    h = 0.0
    for text, bold in _card_lines(s):
        sh.font(9.5, bold)
        h += sh.height_of(width, text) + 1.5 * sh.u
    return h + 8 * sh.u


_NOTE = (
    "x, y: SSL-Vision coordinates, origin at the field centre (marked on the plan), x "
    "along the length toward the goal at +x, y along the width; z: height of the lens' "
    "optical centre above the floor. Millimetres and degrees."
)


def _columns(sh: _Sheet, first: bool) -> list[tuple[float, float]]:
    page = sh.page
    if first:
        return [(page.width() * 0.62, page.right() - sh.m)]
    half = (page.width() - 2 * sh.m - 20 * sh.u) / 2
    return [
        (page.left() + sh.m, page.left() + sh.m + half),
        (page.left() + sh.m + half + 20 * sh.u, page.right() - sh.m),
    ]


def _place_cards(sh: _Sheet, records) -> list[list]:
    """Where each camera record goes: per page a list of (record, x0, x1, y)."""
    top = sh.page.top() + sh.m + 40 * sh.u
    bottom = sh.page.bottom() - sh.m
    sh.font(8.5)
    cols = _columns(sh, True)
    y0 = top + sh.height_of(cols[0][1] - cols[0][0], _NOTE) + 6 * sh.u
    pages: list[list] = [[]]
    col, y = 0, y0
    for s in records:
        x0, x1 = cols[col]
        h = _cards_height(sh, x1 - x0, s)
        if pages[-1] and y + h > bottom:
            if col + 1 < len(cols):
                col += 1
            else:  # a new page with two columns
                pages.append([])
                cols, col, y0 = _columns(sh, False), 0, top
            y = y0
            x0, x1 = cols[col]
        pages[-1].append((s, x0, x1, y))
        y += h
    return pages


def paint_pages(painter: QPainter, page: QRectF, layout, title: str, new_page, limits=None) -> int:
    """Draw every page; ``new_page()`` starts the next one. Returns the number of pages.
    ``limits``: per camera the placement limits the cards print (None: none)."""
    sh = _Sheet(painter, page)
    records = camera_sheets(layout, limits=limits)
    pages = _place_cards(sh, records)
    for n, cards in enumerate(pages, start=1):
        if n > 1:
            new_page()
        painter.fillRect(page, QColor(255, 255, 255))
        y = _page_header(sh, title, n, len(pages))
        if n == 1:
            sh.font(9.5)
            sh.pen(INK)
            left_w = page.width() * 0.60 - sh.m
            for line in summary_lines(layout):  # what is not met, in warning colour
                warn = line.startswith(("COVERAGE NOT MET", "NOT MET")) or (
                    line.startswith("Seam") and "drops balls" in line)  # fmt: skip
                sh.pen(WARN if warn else INK)
                y += sh.text(QRectF(page.left() + sh.m, y, left_w, 200 * sh.u), line) + sh.u
            sh.pen(INK)
            y += 7 * sh.u
            n_legend = 8 + bool(len(layout.report.holes)) + bool(layout.ssl_vision.seams)
            legend_h = (18 * math.ceil(n_legend / 3) + 4) * sh.u
            plan = QRectF(page.left() + sh.m, y, left_w, page.bottom() - sh.m - legend_h - y)
            _draw_plan(sh, plan, layout, records)
            _draw_legend(sh, QRectF(plan.left(), plan.bottom() + 6 * sh.u, left_w, legend_h),
                         holes=bool(len(layout.report.holes)),
                         seams=bool(layout.ssl_vision.seams))  # fmt: skip
            sh.font(8.5)
            sh.pen(INK)
            ((x0, x1),) = _columns(sh, True)
            sh.text(QRectF(x0, page.top() + sh.m + 40 * sh.u, x1 - x0, 80 * sh.u), _NOTE)
        for s, x0, x1, yc in cards:
            sh.pen(QColor(200, 200, 200), 0.8)
            painter.drawLine(QPointF(x0, yc), QPointF(x1, yc))
            yc += 4 * sh.u
            for text, bold in _card_lines(s):
                sh.font(9.5, bold)
                sh.pen(WARN if text in s.not_met or text in s.ssl_warn else INK)
                yc += sh.text(QRectF(x0, yc, x1 - x0, 200 * sh.u), text) + 1.5 * sh.u
    return len(pages)


def sheet_limits(layout, loss: float | None = None):
    """The placement limits the sheet prints: per camera the errors that keep the
    coverage requirement and the objective within ``loss`` (default 5 %)."""
    from camplan.core.app import usecases

    kw = {} if loss is None else {"loss": loss}
    return usecases.camera_limits(layout.plan, **kw)


def export_crew_sheet(layout, path, title: str = "Camera layout", limits="auto", avoid=()) -> list:
    """Write the crew sheet, A4 landscape: a PDF (by the .pdf suffix) with one page per
    page, or PNG files (``name.png``, then ``name-2.png``, ...). Returns the files written.
    ``limits``: the per-camera placement limits to print ("auto": :func:`sheet_limits`).

    Every file is written to a temporary file and renamed.
    """
    from camplan.core.system import OutputError, atomic_write_files, output_target

    if isinstance(limits, str):
        limits = sheet_limits(layout)
    avoid_real = {os.path.realpath(a) for a in avoid if a}
    try:
        path = output_target(Path(path))  # a symlink's target; never a device or FIFO
    except OutputError as e:
        raise CamplanError(str(e)) from None
    if os.path.realpath(path) in avoid_real:
        raise CamplanError(f"{path}: the sheet would write over an input; choose another name")
    try:
        if path.suffix.lower() == ".pdf":
            data = QByteArray()
            buf = QBuffer(data)
            buf.open(QIODevice.OpenModeFlag.WriteOnly)
            writer = QPdfWriter(buf)
            writer.setResolution(150)
            writer.setTitle(title)
            writer.setCreator("camplan")
            writer.setPageLayout(
                QPageLayout(
                    QPageSize(QPageSize.PageSizeId.A4),
                    QPageLayout.Orientation.Landscape,
                    QMarginsF(0, 0, 0, 0),
                )
            )
            painter = QPainter(writer)
            try:
                rect = QRectF(0, 0, writer.width(), writer.height())
                paint_pages(painter, rect, layout, title, writer.newPage, limits)
            finally:
                painter.end()
            del writer  # the PDF is complete in the buffer once its writer is gone
            buf.close()
            if not data.size():
                raise CamplanError(f"{path}: the sheet could not be drawn")
            files = [(path, bytes(data.data()))]
        else:
            images = []

            def new_image():
                img = QImage(*PNG_SIZE, QImage.Format.Format_RGB32)
                images.append(img)
                return img

            img = new_image()
            painter = QPainter(img)
            try:

                def next_page():
                    painter.end()
                    painter.begin(new_image())

                paint_pages(painter, QRectF(0, 0, *PNG_SIZE), layout, title, next_page, limits)
            finally:
                painter.end()
            files = []
            for k, im in enumerate(images, start=1):
                im.setText("Software", SHEET_MARK)  # (a later, shorter sheet knows its pages)
                t = path if k == 1 else path.with_name(f"{path.stem}-{k}{path.suffix}")
                if os.path.realpath(t) in avoid_real:
                    raise CamplanError(
                        f"{t}: page {k} of the sheet would write over an input; choose another name"
                    )
                data = QByteArray()
                buf = QBuffer(data)
                buf.open(QIODevice.OpenModeFlag.WriteOnly)
                if not im.save(buf, "PNG"):
                    raise CamplanError(f"{t}: the picture could not be encoded")
                buf.close()
                files.append((t, bytes(data.data())))
        # every page through the core's atomic writer: unpredictable temporary names
        # (O_EXCL) beside each target, fsync, the mode kept, all or nothing
        written = atomic_write_files(files)
    except OutputError as e:
        raise CamplanError(str(e)) from None
    if path.suffix.lower() != ".pdf":
        _remove_stale_pages(path, len(files))
    return written


#: The mark of a crew sheet's PNG page (its "Software" text)
SHEET_MARK = "camplan crew sheet"


def _remove_stale_pages(path: Path, pages: int) -> None:
    """Pages ``name-K.png`` beyond this sheet's ``pages`` left by a longer sheet written
    there before: removed when they are camplan's sheet pages (their mark), so that the
    crew does not hang cameras from a page of another plan; any other file of such a name
    is left, with a warning."""
    import warnings

    from PySide6.QtGui import QImageReader

    k = pages + 1
    while True:
        t = path.with_name(f"{path.stem}-{k}{path.suffix}")
        if not t.is_file():
            return
        if QImageReader(str(t)).text("Software") == SHEET_MARK:
            t.unlink()
        else:
            warnings.warn(CamplanWarning(
                f"{t} is not a page of this sheet ({pages} page(s)) but has the name of one: "
                "left as it is"), stacklevel=3)  # fmt: skip
        k += 1


def run_sheet(args) -> int:
    """``camplan sheet PLAN.json --out FILE.pdf|FILE.png``: draw the plan's crew sheet."""
    os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")  # a sheet needs no display
    from camplan.gui.platform_check import check_platform

    check_platform()
    from PySide6.QtWidgets import QApplication

    from camplan.core import Distribution
    from camplan.core.io.layout import Layout
    from camplan.core.words import not_met_lines, say_unmet

    if args.uniform and args.distribution:
        raise CamplanError("give either --distribution FILE or --uniform, not both")
    out = str(args.out)
    if Path(out).suffix.lower() not in (".pdf", ".png"):
        raise CamplanError(f"--out {out}: the sheet is written as .pdf or .png")
    dist = Distribution.load(args.distribution) if args.distribution else None
    layout = Layout.load(args.plan, distribution=dist, uniform=args.uniform)
    _app = QApplication.instance() or QApplication(["camplan"])
    title = args.title or (
        f"camplan: {len(layout.cameras)} cameras over {layout.scenario.field.name}"
    )
    limits = sheet_limits(layout, getattr(args, "tolerance_loss", None))
    files = export_crew_sheet(layout, out, title, limits=limits,
                              avoid=[args.plan, args.distribution])  # fmt: skip
    for w in layout.extra.get("warnings", []):
        sys.stderr.write(f"camplan: warning: {w}\n")
    if layout.plan.distribution_note:
        sys.stderr.write(f"camplan: warning: {layout.plan.distribution_note}\n")
    for f in files:
        print(f"wrote {f}")
    # what the plan misses is on the sheet, and said here too (exit status 3, as evaluate)
    return say_unmet(sys.stderr, not_met_lines(layout.headline, layout.violations))
