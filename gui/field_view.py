"""The field at true scale: markings, the robot distribution or risk map, camera markers."""

from __future__ import annotations

import math

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import QPointF, QRectF, Qt, QTimer, Signal
from PySide6.QtGui import QBrush, QColor, QFont, QPainter, QPainterPath, QPen
from PySide6.QtWidgets import QGraphicsItem

from camplan.core.field import Field

FIELD_GREEN = QColor(38, 110, 52)
LINE = QColor(245, 245, 245)
CAMERA = QColor(235, 90, 40)
FIXED = QColor(120, 120, 130)


class FieldItem(pg.GraphicsObject):
    """Field markings drawn from a :class:`Field`, in mm."""

    def __init__(self, field: Field):
        super().__init__()
        self._field = field
        self._path = QPainterPath()
        self._outer = QRectF()
        self.setData(field)
        self.setZValue(-10)

    def setData(self, field: Field) -> None:
        self.prepareGeometryChange()
        self._field = f = field
        hx, hy = f.length / 2, f.width / 2
        xmin, xmax, ymin, ymax = f.area
        self._outer = QRectF(xmin, ymin, xmax - xmin, ymax - ymin)
        p = QPainterPath()
        p.addRect(QRectF(-hx, -hy, f.length, f.width))
        p.moveTo(0, -hy)
        p.lineTo(0, hy)
        r = f.center_circle_radius
        p.addEllipse(QPointF(0, 0), r, r)
        for s in (-1, 1):
            gx = s * hx
            gw = f.goal_width / 2
            # goal: a box behind the goal line
            p.moveTo(gx, -gw)
            p.lineTo(gx + s * f.goal_depth, -gw)
            p.lineTo(gx + s * f.goal_depth, gw)
            p.lineTo(gx, gw)
            # defense area
            d, w = f.defense_depth, f.defense_width / 2
            if f.defense_rounded:
                # 2006 shape: quarter circles of radius d around (gx, -h) and (gx, h),
                # joined by a straight stretch at x = gx - s d.
                h = w - d
                steps = np.linspace(0.0, math.pi / 2, 16)
                p.moveTo(gx, -w)
                for t in steps[1:]:
                    p.lineTo(gx - s * d * math.sin(t), -h - d * math.cos(t))
                p.lineTo(gx - s * d, h)
                for t in steps[::-1][1:]:
                    p.lineTo(gx - s * d * math.sin(t), h + d * math.cos(t))
            else:
                p.moveTo(gx, -w)
                p.lineTo(gx - s * d, -w)
                p.lineTo(gx - s * d, w)
                p.lineTo(gx, w)
        self._path = p
        self.update()

    def boundingRect(self) -> QRectF:
        return self._outer.adjusted(-50, -50, 50, 50)

    def paint(self, painter: QPainter, *args) -> None:
        painter.setRenderHint(QPainter.RenderHint.Antialiasing)
        pen = QPen(QColor(255, 255, 255, 90))
        pen.setCosmetic(True)
        pen.setStyle(Qt.PenStyle.DashLine)
        painter.setPen(pen)
        painter.setBrush(Qt.BrushStyle.NoBrush)
        painter.drawRect(self._outer)
        pen = QPen(LINE)
        pen.setCosmetic(True)
        pen.setWidthF(1.6)
        painter.setPen(pen)
        painter.drawPath(self._path)


class CameraMarker(pg.GraphicsObject):
    """A numbered camera; draggable unless fixed. Drawn at a constant size on screen."""

    RADIUS = 12

    def __init__(self, index: int, label: str, fixed: bool, view):
        super().__init__()
        self.index = index
        self.label = label
        self.fixed = fixed
        self.view = view
        self.hover = False
        self.bad = False  # breaks a mounting constraint: drawn red
        self.setFlag(QGraphicsItem.GraphicsItemFlag.ItemIgnoresTransformations)
        self.setAcceptHoverEvents(True)
        self.setZValue(20)

    def setData(self, label: str, fixed: bool) -> None:
        self.label = label
        self.fixed = fixed
        self.update()

    def boundingRect(self) -> QRectF:
        r = self.RADIUS + 2
        return QRectF(-r, -r, 2 * r, 2 * r)

    def paint(self, painter: QPainter, *args) -> None:
        painter.setRenderHint(QPainter.RenderHint.Antialiasing)
        r = self.RADIUS
        colour = FIXED if self.fixed else CAMERA
        if self.bad:
            colour = QColor(215, 25, 28)
        edge = QColor(255, 255, 255) if self.hover else QColor(20, 20, 20)
        painter.setPen(QPen(QColor(255, 230, 0) if self.bad else edge, 4 if self.bad else 2))
        painter.setBrush(QBrush(colour))
        if self.fixed:
            painter.drawRect(QRectF(-r + 1, -r + 1, 2 * r - 2, 2 * r - 2))
        else:
            painter.drawEllipse(QPointF(0, 0), r, r)
        painter.setPen(QColor(255, 255, 255))
        font = QFont()
        font.setBold(True)
        font.setPixelSize(12)
        painter.setFont(font)
        # The view's y axis points up, and this item ignores the view's transform,
        # so text is drawn upright as is.
        painter.drawText(QRectF(-r, -r, 2 * r, 2 * r), Qt.AlignmentFlag.AlignCenter, self.label)

    def hoverEvent(self, ev):
        self.hover = not ev.isExit()
        if not ev.isExit() and not self.fixed:
            ev.acceptDrags(Qt.MouseButton.LeftButton)
        self.update()

    def mouseDragEvent(self, ev):
        if self.fixed or ev.button() != Qt.MouseButton.LeftButton:
            ev.ignore()
            return
        ev.accept()
        p = self.parentItem().mapFromScene(ev.scenePos())
        self.setPos(p)
        self.view.markerDragged(self.index, p.x(), p.y(), ev.isFinish())


class FieldView(pg.PlotWidget):
    """Field, heatmap layers and camera markers.

    Signals
    -------
    sigCameraDragged(int, float, float) : a marker moves (throttled, while dragging).
    sigCameraDropped(int, float, float) : a drag ended.
    sigHover(float, float) : the mouse is over field point (x, y) mm.
    """

    sigCameraDragged = Signal(int, float, float)
    sigCameraDropped = Signal(int, float, float)
    sigHover = Signal(float, float)
    sigClicked = Signal(float, float)  # a left click on the field (mm), for placing shapes

    def __init__(self, parent=None):
        super().__init__(parent, background=QColor(28, 31, 36))
        self.setAspectLocked(True)
        self.showGrid(x=False, y=False)
        self.setLabel("bottom", "x", units="mm")
        self.setLabel("left", "y", units="mm")
        self.getAxis("bottom").enableAutoSIPrefix(False)
        self.getAxis("left").enableAutoSIPrefix(False)
        self.plotItem.setMenuEnabled(False)
        self.background_rect = pg.QtWidgets.QGraphicsRectItem()
        self.background_rect.setBrush(QBrush(FIELD_GREEN))
        self.background_rect.setPen(QPen(Qt.PenStyle.NoPen))
        self.background_rect.setZValue(-30)
        self.addItem(self.background_rect)
        self.image = pg.ImageItem(axisOrder="col-major")
        self.image.setZValue(-20)
        self.image.setOpacity(0.85)
        self.addItem(self.image)
        self.colorbar = pg.ColorBarItem(
            colorMap=pg.colormap.get("viridis"), interactive=False, width=14
        )
        self.colorbar.setImageItem(self.image, insert_in=self.plotItem)
        self.colorbar.axis.enableAutoSIPrefix(False)
        self.field_item: FieldItem | None = None
        self.markers: list[CameraMarker] = []
        self._drag = None
        self._drag_timer = QTimer(self)
        self._drag_timer.setSingleShot(True)
        self._drag_timer.setInterval(33)  # about 30 updates per second while dragging
        self._drag_timer.timeout.connect(self._emit_drag)
        self.scene().sigMouseMoved.connect(self._mouse_moved)
        self.scene().sigMouseClicked.connect(self._mouse_clicked)
        self.overlays = Overlays(self)

    # -- layers ------------------------------------------------------------------------------
    def setField(self, field: Field) -> None:
        if self.field_item is None:
            self.field_item = FieldItem(field)
            self.addItem(self.field_item)
        else:
            self.field_item.setData(field)
        xmin, xmax, ymin, ymax = field.area
        self.background_rect.setRect(QRectF(xmin, ymin, xmax - xmin, ymax - ymin))
        pad = 0.04 * (xmax - xmin)
        self.setRange(xRange=(xmin - pad, xmax + pad), yRange=(ymin - pad, ymax + pad), padding=0)

    def setLayer(self, grid: np.ndarray, raster, label: str, vmax: float | None = None):
        """Show ``grid`` (nx, ny) on ``raster`` with a colour bar labelled ``label``."""
        g = np.asarray(grid, dtype=float)
        finite = np.isfinite(g)
        top = (float(g[finite].max()) if finite.any() else 1.0) if vmax is None else vmax
        if not top > 0:
            top = 1.0
        if not finite.all():
            # Points no camera sees have no value: shown in the worst colour.
            g = np.where(finite, g, top)
            label += " (unseen: top colour)"
        self.image.setImage(g, autoLevels=False, levels=(0.0, top))
        s = raster.step
        self.image.setRect(
            QRectF(raster.x[0] - s / 2, raster.y[0] - s / 2, g.shape[0] * s, g.shape[1] * s)
        )
        self.colorbar.setLevels((0.0, top))
        self.colorbar.axis.setLabel(label)

    # -- cameras -----------------------------------------------------------------------------
    def setCameras(self, cameras: np.ndarray, fixed: np.ndarray, ids: list) -> None:
        if self._drag is not None:
            return  # the dragged marker is the truth until it is dropped
        while len(self.markers) > len(cameras):
            self.removeItem(self.markers.pop())
        for i, (c, f, cid) in enumerate(zip(cameras, fixed, ids)):
            if i == len(self.markers):
                m = CameraMarker(i, str(cid), bool(f), self)
                self.addItem(m)
                self.markers.append(m)
            m = self.markers[i]
            m.setData(str(cid), bool(f))
            m.setPos(QPointF(float(c[0]), float(c[1])))
            m.setToolTip(
                f"camera {cid}: x {c[0]:.0f}, y {c[1]:.0f}, z {c[2]:.0f} mm"
                + (" (fixed)" if f else " (drag to move)")
            )

    def moveMarker(self, index: int, x: float, y: float) -> None:
        """Put marker ``index`` at (x, y) (a drag kept on the allowed mounting places)."""
        if 0 <= index < len(self.markers):
            self.markers[index].setPos(QPointF(float(x), float(y)))

    def setViolations(self, indices) -> None:
        """Draw the markers of cameras that break a mounting constraint in red."""
        bad = set(indices)
        for i, m in enumerate(self.markers):
            if m.bad != (i in bad):
                m.bad = i in bad
                m.update()

    def markerDragged(self, index: int, x: float, y: float, finished: bool) -> None:
        if finished:
            self._drag_timer.stop()
            self._drag = None
            self.sigCameraDropped.emit(index, x, y)
            return
        self._drag = (index, x, y)
        if not self._drag_timer.isActive():
            self._drag_timer.start()

    def _emit_drag(self) -> None:
        if self._drag is not None:
            self.sigCameraDragged.emit(*self._drag)

    def _mouse_clicked(self, ev) -> None:
        if ev.button() != Qt.MouseButton.LeftButton:
            return
        pos = ev.scenePos()
        if self.plotItem.sceneBoundingRect().contains(pos):
            p = self.plotItem.vb.mapSceneToView(pos)
            self.sigClicked.emit(p.x(), p.y())

    def _mouse_moved(self, pos) -> None:
        vb = self.plotItem.vb
        if self.plotItem.sceneBoundingRect().contains(pos):
            p = vb.mapSceneToView(pos)
            if math.isfinite(p.x()) and math.isfinite(p.y()):
                self.sigHover.emit(p.x(), p.y())


class Overlays:
    """Footprints, coverage holes and mounting constraints drawn on a :class:`FieldView`."""

    def __init__(self, view: FieldView):
        self.view = view
        self.items: dict[str, list] = {
            "footprints": [],
            "holes": [],
            "constraints": [],
            "pending": [],
        }

    def _clear(self, key):
        for it in self.items[key]:
            self.view.removeItem(it)
        self.items[key] = []

    def _add(self, key, item, z):
        item.setZValue(z)
        self.view.addItem(item)
        self.items[key].append(item)

    def setFootprints(self, polygons_floor: list, polygons_top: list) -> None:
        """Camera footprints on the floor (solid) and at robot-top height (dashed)."""
        self._clear("footprints")
        for polys, style in (
            (polygons_floor, Qt.PenStyle.SolidLine),
            (polygons_top, Qt.PenStyle.DashLine),
        ):
            for poly in polys:
                if poly is None:
                    continue
                p = np.vstack([poly, poly[:1]])
                pen = pg.mkPen(QColor(255, 200, 60, 220), width=1.5, style=style)
                self._add("footprints", pg.PlotCurveItem(p[:, 0], p[:, 1], pen=pen), 5)

    def setHoles(self, holes: np.ndarray) -> None:
        self._clear("holes")
        if holes is not None and len(holes):
            sp = pg.ScatterPlotItem(
                holes[:, 0],
                holes[:, 1],
                symbol="x",
                size=6,
                pen=pg.mkPen(QColor(255, 60, 60), width=1.5),
                brush=None,
            )
            sp.setToolTip(f"{len(holes)} raster points seen by too few cameras")
            self._add("holes", sp, 6)

    def setConstraints(self, cons) -> None:
        self._clear("constraints")
        for k, t in enumerate(cons.trusses):
            c = pg.PlotCurveItem(
                [t.x1, t.x2], [t.y1, t.y2], pen=pg.mkPen(QColor(250, 220, 90), width=5)
            )
            c.setToolTip(f"truss {k + 1}" + (f" at {t.z:g} mm" if t.z is not None else ""))
            self._add("constraints", c, 4)
        for kind, zones, colour in (
            ("allowed region", cons.regions, QColor(90, 230, 120)),
            ("forbidden zone", cons.forbidden, QColor(240, 70, 70)),
        ):
            for k, z in enumerate(zones):
                poly = np.vstack([z.poly, z.poly[:1]])
                pen = pg.mkPen(colour, width=2, style=Qt.PenStyle.DashLine)
                fill = QColor(colour)
                fill.setAlpha(50 if kind == "forbidden zone" else 0)
                c = pg.PlotCurveItem(poly[:, 0], poly[:, 1], pen=pen, fillLevel=None)
                c.setToolTip(f"{kind} {k + 1}")
                self._add("constraints", c, 4)
                if fill.alpha():
                    from PySide6.QtGui import QPolygonF
                    from PySide6.QtWidgets import QGraphicsPolygonItem

                    item = QGraphicsPolygonItem(QPolygonF([QPointF(*p) for p in z.poly]))
                    item.setBrush(QBrush(fill))
                    item.setPen(QPen(Qt.PenStyle.NoPen))
                    self._add("constraints", item, 3)

    def setPending(self, point) -> None:
        """The first click of a line or rectangle being placed with the mouse."""
        self._clear("pending")
        if point is not None:
            sp = pg.ScatterPlotItem(
                [point[0]],
                [point[1]],
                symbol="+",
                size=14,
                pen=pg.mkPen(QColor(255, 255, 255), width=2),
            )
            self._add("pending", sp, 7)
