"""The crew sheet: the plan with numbered cameras and the coordinate table, PNG or PDF."""

from __future__ import annotations

import math
from datetime import datetime
from pathlib import Path

from PySide6.QtCore import QMarginsF, QPointF, QRectF, Qt
from PySide6.QtGui import QColor, QFont, QImage, QPageLayout, QPageSize, QPainter, QPdfWriter, QPen

from camplan.core.errors import CamplanError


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


def paint_sheet(painter: QPainter, page: QRectF, layout, title: str) -> None:
    """Draw the sheet into ``page`` (device units)."""
    sc = layout.scenario
    f = sc.field
    u = page.width() / 1000.0  # one thousandth of the page width
    painter.setRenderHint(QPainter.RenderHint.Antialiasing)
    painter.fillRect(page, QColor(255, 255, 255))
    font = QFont("DejaVu Sans")
    font.setPixelSize(max(1, int(22 * u)))
    font.setBold(True)
    painter.setFont(font)
    painter.setPen(QColor(0, 0, 0))
    m = 30 * u
    painter.drawText(
        QRectF(page.left() + m, page.top() + m, page.width() - 2 * m, 40 * u),
        Qt.AlignmentFlag.AlignLeft,
        title,
    )
    font.setBold(False)
    font.setPixelSize(max(1, int(12 * u)))
    painter.setFont(font)
    sub = (
        f"Field {f.name}: {f.length:g} x {f.width:g} mm playing area, "
        f"{f.area[1] - f.area[0]:g} x {f.area[3] - f.area[2]:g} mm with margins.   "
        f"E''' = {layout.value:.4f} mm (robot distribution: {sc.distribution.source}).\n"
        f"Printed {datetime.now().strftime('%Y-%m-%d %H:%M')} by camplan. Grid lines every "
        "1000 mm."
    )
    painter.drawText(
        QRectF(page.left() + m, page.top() + m + 32 * u, page.width() - 2 * m, 44 * u),
        Qt.AlignmentFlag.AlignLeft | Qt.TextFlag.TextWordWrap,
        sub,
    )
    # plan on the left two thirds, table on the right
    top = page.top() + m + 84 * u
    plan = QRectF(page.left() + m, top, page.width() * 0.64 - m, page.bottom() - top - m)
    xmin, xmax, ymin, ymax = f.area
    scale = min(plan.width() / (xmax - xmin), plan.height() / (ymax - ymin))
    ox = plan.left() + (plan.width() - (xmax - xmin) * scale) / 2
    oy = plan.top() + (plan.height() - (ymax - ymin) * scale) / 2

    def to_page(x, y):  # +y up on paper, as on the screen
        return QPointF(ox + (x - xmin) * scale, oy + (ymax - y) * scale)

    painter.setPen(QPen(QColor(120, 120, 120), max(1.0, 1.0 * u), Qt.PenStyle.DashLine))
    painter.setBrush(QColor(232, 242, 232))
    painter.drawRect(QRectF(to_page(xmin, ymax), to_page(xmax, ymin)))
    painter.setPen(QPen(QColor(200, 215, 200), max(1.0, 0.8 * u)))
    for gx in range(math.ceil(xmin / 1000), math.floor(xmax / 1000) + 1):
        painter.drawLine(to_page(gx * 1000, ymin), to_page(gx * 1000, ymax))
    for gy in range(math.ceil(ymin / 1000), math.floor(ymax / 1000) + 1):
        painter.drawLine(to_page(xmin, gy * 1000), to_page(xmax, gy * 1000))
    painter.setPen(QPen(QColor(30, 90, 40), max(1.0, 2.0 * u)))
    for line in _field_paths(f):
        for a, b in zip(line, line[1:]):
            painter.drawLine(to_page(*a), to_page(*b))
    # axes hint
    painter.setPen(QColor(60, 60, 60))
    painter.drawText(to_page(xmax, ymin) + QPointF(-120 * u, 18 * u), "+x →")
    painter.drawText(to_page(xmin, ymax) + QPointF(4 * u, -6 * u), "↑ +y   origin: field centre")
    r = 14 * u
    bold = QFont(font)
    bold.setBold(True)
    for cid, c, fixed in zip(layout.ids, layout.cameras, layout.fixed):
        p = to_page(c[0], c[1])
        painter.setPen(QPen(QColor(0, 0, 0), max(1.0, 1.5 * u)))
        painter.setBrush(QColor(120, 120, 130) if fixed else QColor(235, 90, 40))
        if fixed:
            painter.drawRect(QRectF(p.x() - r, p.y() - r, 2 * r, 2 * r))
        else:
            painter.drawEllipse(p, r, r)
        painter.setFont(bold)
        painter.setPen(QColor(255, 255, 255))
        painter.drawText(
            QRectF(p.x() - r, p.y() - r, 2 * r, 2 * r), Qt.AlignmentFlag.AlignCenter, str(cid)
        )
    # table
    painter.setFont(font)
    tx = page.width() * 0.66
    cols = [("camera", 0.0), ("x mm", 0.22), ("y mm", 0.44), ("z mm", 0.66), ("", 0.86)]
    tw = page.right() - m - tx
    row_h = 22 * u
    y = top
    painter.setPen(QColor(0, 0, 0))
    painter.setFont(bold)
    for name, at in cols:
        painter.drawText(
            QRectF(tx + at * tw, y, 0.22 * tw, row_h), Qt.AlignmentFlag.AlignLeft, name
        )
    painter.setFont(font)
    y += row_h
    painter.drawLine(QPointF(tx, y - 4 * u), QPointF(tx + tw, y - 4 * u))
    for k, (cid, c, fixed) in enumerate(zip(layout.ids, layout.cameras, layout.fixed)):
        if y + row_h > page.bottom() - m:
            painter.drawText(
                QRectF(tx, y, tw, row_h),
                Qt.AlignmentFlag.AlignLeft,
                f"... {len(layout.ids) - k} more in the CSV",
            )
            break
        if k % 2:
            painter.fillRect(QRectF(tx, y - 2 * u, tw, row_h), QColor(242, 242, 242))
        vals = [str(cid), f"{c[0]:.0f}", f"{c[1]:.0f}", f"{c[2]:.0f}", "fixed" if fixed else ""]
        for (_, at), v in zip(cols, vals):
            painter.drawText(
                QRectF(tx + at * tw, y, 0.2 * tw, row_h), Qt.AlignmentFlag.AlignLeft, v
            )
        y += row_h
    y += row_h
    painter.setPen(QColor(80, 80, 80))
    note = (
        "Coordinates: SSL-Vision convention, origin at the field centre, x along the "
        "length, y along the width, z above the floor; millimetres."
    )
    painter.drawText(QRectF(tx, y, tw, 4 * row_h), Qt.TextFlag.TextWordWrap, note)


def export_crew_sheet(layout, path, title: str = "Camera layout") -> None:
    """Write the crew sheet as PDF (by the .pdf suffix) or PNG, A4 landscape."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    if path.suffix.lower() == ".pdf":
        writer = QPdfWriter(str(tmp))
        writer.setResolution(150)
        writer.setPageLayout(
            QPageLayout(
                QPageSize(QPageSize.PageSizeId.A4),
                QPageLayout.Orientation.Landscape,
                QMarginsF(0, 0, 0, 0),
            )
        )
        painter = QPainter(writer)
        try:
            paint_sheet(painter, QRectF(0, 0, writer.width(), writer.height()), layout, title)
        finally:
            painter.end()
    else:
        img = QImage(1754, 1240, QImage.Format.Format_RGB32)  # A4 landscape at 150 dpi
        painter = QPainter(img)
        try:
            paint_sheet(painter, QRectF(0, 0, img.width(), img.height()), layout, title)
        finally:
            painter.end()
        if not img.save(str(tmp), "PNG"):
            raise CamplanError(f"{path}: the picture could not be written")
    tmp.replace(path)
