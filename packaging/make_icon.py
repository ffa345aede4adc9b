"""Draws resources/camplan.png, the application icon (run once; the PNG is committed)."""

import os
import sys

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

from PySide6.QtCore import QPointF, QRectF, Qt  # noqa: E402
from PySide6.QtGui import QColor, QGuiApplication, QImage, QPainter, QPen  # noqa: E402


def main(path):
    QGuiApplication.instance() or QGuiApplication([])
    size = 256
    img = QImage(size, size, QImage.Format.Format_ARGB32)
    img.fill(Qt.GlobalColor.transparent)
    p = QPainter(img)
    p.setRenderHint(QPainter.RenderHint.Antialiasing)
    p.setBrush(QColor(38, 110, 52))
    p.setPen(Qt.PenStyle.NoPen)
    p.drawRoundedRect(QRectF(8, 40, 240, 176), 18, 18)
    pen = QPen(QColor(245, 245, 245), 5)
    p.setPen(pen)
    p.setBrush(Qt.BrushStyle.NoBrush)
    p.drawRect(QRectF(28, 60, 200, 136))
    p.drawLine(QPointF(128, 60), QPointF(128, 196))
    p.drawEllipse(QPointF(128, 128), 26, 26)
    # view cones of two cameras above the field
    p.setPen(QPen(QColor(255, 200, 60, 230), 4, Qt.PenStyle.DashLine))
    for cx in (78, 178):
        p.drawLine(QPointF(cx, 30), QPointF(cx - 46, 190))
        p.drawLine(QPointF(cx, 30), QPointF(cx + 46, 190))
    p.setPen(QPen(QColor(20, 20, 20), 4))
    p.setBrush(QColor(235, 90, 40))
    for cx in (78, 178):
        p.drawEllipse(QPointF(cx, 30), 20, 20)
    p.end()
    if not img.save(path, "PNG"):
        sys.exit(f"could not write {path}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "resources/camplan.png")
