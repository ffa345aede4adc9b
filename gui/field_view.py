"""The field at true scale: markings, the robot distribution or risk map, camera markers."""

from __future__ import annotations

import math

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import QPointF, QRectF, Qt, QTimer, Signal
from PySide6.QtGui import (
    QBrush,
    QColor,
    QFont,
    QImage,
    QPainter,
    QPainterPath,
    QPen,
    QTransform,
)
from PySide6.QtWidgets import QGraphicsItem

from camplan.core.errors import CamplanError
from camplan.core.model.field import Field

FIELD_GREEN = QColor(38, 110, 52)
LINE = QColor(245, 245, 245)
CAMERA = QColor(235, 90, 40)
FIXED = QColor(120, 120, 130)
#: Largest number of hole crosses drawn; more are thinned to a coarser grid.
MAX_HOLE_MARKS = 3000
#: Points a side on which the white isoline of the pixel layer is traced.
ISO_POINTS = 300
#: what the colour bar's title says of the points no camera sees (drawn in the top colour)
UNSEEN_KEY = " (unseen: top colour)"


def _colour_key(title: str) -> str:
    """The end of a colour bar's title that says what a colour means (from its last
    " (" or "; ", when the title ends in ")" and names a colour), or ""."""
    if not title.endswith(" colour)"):
        return ""
    at = max(title.rfind("; "), title.rfind(" ("))
    return title[at:] if at > 0 else ""


def _elided_titles(head: str, key: str) -> list:
    """Shorter forms of the title ``head + key``, longest first: ``head`` cut after a whole
    word with "…", then ``key``; a bracket the cut leaves open is closed by the key's
    own (a key that starts "; " opens one of its own where the head's is cut away)."""
    out = []
    opened = head.rfind(" (")
    ends = [i for i, ch in enumerate(head) if ch == " "] or [0]
    for cut in sorted(set(ends), reverse=True):
        start = head[:cut].rstrip(" (;,")
        if not start:
            continue
        if key.startswith("; ") and (opened < 0 or cut <= opened):
            out.append(start + "\u2026 (" + key[2:])  # the head's bracket is cut away
        else:
            out.append(start + "\u2026" + key)
    return out


#: how much of a layer's colour is drawn over the field (the rest is the field's green)
LAYER_OPACITY = 0.85


class LayerImage(pg.ImageItem):
    """The layer's picture: an ImageItem whose colours are made here, opaque, with the
    layer's opacity mixed in over the field's green (:data:`LAYER_OPACITY`).

    pyqtgraph's own draws an indexed image through the item's opacity, which Qt converts
    and blends at every paint: 3 ms of each frame of a drag on a 1280 x 720 window. An
    opaque 32-bit image is drawn as it is (0.6 ms). The item's data, levels and lookup
    table are pyqtgraph's (the colour bar sets them), and so is its colour for a value:
    the lookup table's entry (value - low) * entries / (high - low), clipped."""

    def render(self) -> None:
        self._unrenderable = True
        img = self.image
        if img is None or img.size == 0 or img.ndim != 2 or self.lut is None:
            super().render()  # (not a layer: pyqtgraph's own way)
            return
        lut = self.lut(img, 256) if callable(self.lut) else self.lut
        lut = np.asarray(lut, dtype=float)[:, :3]
        lo, hi = (float(v) for v in self.levels)
        n = lut.shape[0]
        scale = n / (hi - lo) if hi > lo else 0.0
        with np.errstate(invalid="ignore"):
            at = np.clip((img.T - lo) * scale, 0, n - 1)
        at = np.nan_to_num(at, nan=0.0).astype(np.intp)
        ground = np.array([FIELD_GREEN.red(), FIELD_GREEN.green(), FIELD_GREEN.blue()], float)
        mixed = np.rint(LAYER_OPACITY * lut + (1.0 - LAYER_OPACITY) * ground).astype(np.uint32)
        table = (0xFF000000 | (mixed[:, 0] << 16) | (mixed[:, 1] << 8) | mixed[:, 2]).astype(
            np.uint32
        )
        self._layer_pixels = np.ascontiguousarray(table[at])  # kept: the QImage's memory
        h, w = self._layer_pixels.shape
        self.qimage = QImage(self._layer_pixels.data, w, h, 4 * w, QImage.Format.Format_RGB32)
        self._renderRequired = False
        self._unrenderable = False


class FieldItem(pg.GraphicsObject):
    """Field markings drawn from a :class:`Field`, in mm."""

    def __init__(self, field: Field):
        super().__init__()
        self._field = field
        self._path = QPainterPath()
        self._outer = QRectF()
        self.setData(field)
        self.setZValue(-10)
        # the lines are drawn once per zoom and blitted after (a drag repaints the view
        # many times a second; the lines never move)
        self.setCacheMode(pg.QtWidgets.QGraphicsItem.CacheMode.DeviceCoordinateCache)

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
        self.selected = False  # selected (here or in the table): a white ring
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
        if self.selected:
            ring = QPen(QColor(255, 255, 255), 2, Qt.PenStyle.DashLine)
            painter.save()
            painter.setPen(ring)
            painter.setBrush(Qt.BrushStyle.NoBrush)
            painter.drawEllipse(QPointF(0, 0), r + 5, r + 5)
            painter.restore()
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

    def mouseClickEvent(self, ev):
        if ev.button() == Qt.MouseButton.LeftButton:
            ev.accept()
            self.view.sigCameraClicked.emit(self.index)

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
    sigCameraClicked = Signal(int)  # a marker was clicked: select that camera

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
        self.image = LayerImage(axisOrder="col-major")
        self.image.setZValue(-20)
        self.addItem(self.image)
        self.colorbar = pg.ColorBarItem(
            colorMap=pg.colormap.get("viridis"), interactive=False, width=14
        )
        self.colorbar.setImageItem(self.image, insert_in=self.plotItem)
        # room above the bar's top end for half its top tick label (cut off without it)
        left, top, right, bottom = self.plotItem.layout.getContentsMargins()
        self.plotItem.layout.setContentsMargins(left, top + 7, right, bottom)
        self.colorbar.axis.enableAutoSIPrefix(False)
        # the bar's axis as wide as its widest tick label and its title (pyqtgraph fixes it
        # at 45 px: from "1000x" on, the labels ran into the title)
        self.colorbar.axis.setWidth(None)
        #: the colour bar's whole title (shown elided when the bar is shorter than it; the
        #: whole of it is the bar's tooltip)
        self.bar_label = ""
        self._bar_state: tuple | None = None  # what the colour bar shows (see setLayer)
        self.colorbar.axis.geometryChanged.connect(self._fit_bar_label)
        self.isocurve = None
        self.field_item: FieldItem | None = None
        self.markers: list[CameraMarker] = []
        self._drag = None
        self._drag_timer = QTimer(self)
        self._drag_timer.setSingleShot(True)
        # While dragging, the next turn of the event loop shows the newest position: moves
        # that come while an update runs are folded into the next one, so the field
        # follows the hand at the rate the updates take (a 33 ms throttle put 33 ms and
        # more between a move and its picture).
        self._drag_timer.setInterval(0)
        self._drag_timer.timeout.connect(self._emit_drag)
        self.scene().sigMouseMoved.connect(self._mouse_moved)
        self.scene().sigMouseClicked.connect(self._mouse_clicked)
        self._fitted = False  # the range is the fitted one (refitted when the view resizes)
        self.plotItem.vb.sigRangeChangedManually.connect(self._user_moved)
        self.plotItem.vb.sigResized.connect(self._resized)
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
        self._fitted = True
        self.fit_range()

    #: room (px) between the legend's band and the field
    BAND_GAP_PX = 12

    def fit_range(self) -> None:
        """Show the whole raster area, with room beside it for the legend where the view
        has it (a band at the left for one column, or below for two, whichever lets the
        field be drawn larger), so that the legend covers nothing of the field at the
        view's own zoom; after the user zooms or pans, :meth:`Overlays.place_legend`
        finds it the place that hides least."""
        if self.field_item is None:
            return
        xmin, xmax, ymin, ymax = self.field_item._field.area
        pad = 0.04 * (xmax - xmin)
        x0, x1, y0, y1 = xmin - pad, xmax + pad, ymin - pad, ymax + pad
        vb = self.plotItem.vb
        w, h = float(vb.width()), float(vb.height())
        band = self.overlays.legend_band() if hasattr(self, "overlays") else None
        W, H = x1 - x0, y1 - y0
        if band is None or w < 50 or h < 50:
            self.setRange(xRange=(x0, x1), yRange=(y0, y1), padding=0)
            return
        (lw, _), (_, lh2) = band
        gap = self.BAND_GAP_PX
        plain = min(w / W, h / H)
        left = min((w - lw - gap) / W, h / H)  # the legend in a column at the left
        below = min(w / W, (h - lh2 - gap) / H)  # in two columns below the field
        s = max(left, below)
        if s < 0.6 * plain:  # too small a window for a band: the field at its largest
            self.setRange(xRange=(x0, x1), yRange=(y0, y1), padding=0)
            return
        if left >= below:
            a = x0 - (lw + gap) / s
            yc = 0.5 * (y0 + y1)
            self.setRange(xRange=(a, a + w / s), yRange=(yc - h / (2 * s), yc + h / (2 * s)),
                          padding=0)  # fmt: skip
        else:
            b = y0 - (lh2 + gap) / s
            xc = 0.5 * (x0 + x1)
            self.setRange(xRange=(xc - w / (2 * s), xc + w / (2 * s)), yRange=(b, b + h / s),
                          padding=0)  # fmt: skip

    def setLayer(
        self,
        grid: np.ndarray,
        raster,
        label: str,
        vmax: float | None = None,
        vmin: float = 0.0,
        discrete: int | None = None,
        ticks: list | None = None,
        isoline: float | None = None,
    ) -> tuple[float, float]:
        """Show ``grid`` (nx, ny) on ``raster`` with a colour bar labelled ``label``.

        ``discrete`` = N: the whole numbers 0..N each in their own colour, with integer
        ticks. ``ticks``: (value, text) pairs for the colour bar. ``isoline``: a white
        line where the grid crosses this value. Returns the levels used (vmin, vmax).
        """
        g = np.asarray(grid, dtype=float)
        finite = np.isfinite(g)
        if discrete is not None:
            vmin, top = -0.5, discrete + 0.5
        else:
            top = (float(g[finite].max()) if finite.any() else 1.0) if vmax is None else vmax
            if not top > vmin:
                top = vmin + 1.0
        if not finite.all():
            # Points no camera sees have no value: shown in the worst colour.
            g = np.where(finite, g, top)
            label += UNSEEN_KEY
        if discrete is not None:
            ticks = [(k, str(k)) for k in range(discrete + 1)]
        # the colour bar is made again only when it changes (a drag keeps its levels: its
        # axis was laid out and drawn anew every frame, 6 ms of each)
        state = (discrete, float(vmin), float(top), label,
                 None if ticks is None else tuple(ticks))  # fmt: skip
        bar_changed = state != self._bar_state
        if bar_changed:
            cmap = pg.colormap.get("viridis")
            if discrete is not None:
                cols = cmap.getLookupTable(0.0, 1.0, discrete + 1, alpha=False)
                pos = np.repeat(np.arange(discrete + 2) / (discrete + 1), 2)[1:-1]
                cmap = pg.ColorMap(pos, np.repeat(cols, 2, axis=0))
            self.colorbar.setColorMap(cmap)
        self.image.setImage(g, autoLevels=False, levels=(vmin, top))
        s = raster.step
        rect = QRectF(raster.x[0] - s / 2, raster.y[0] - s / 2, g.shape[0] * s, g.shape[1] * s)
        if rect != self.image.mapRectToParent(self.image.boundingRect()):
            self.image.setRect(rect)
        if bar_changed:
            self.colorbar.setLevels((vmin, top))
            self.bar_label = label
            self._fit_bar_label()
            self.colorbar.axis.setTicks(None if ticks is None else [ticks])
            self._bar_state = state
        if self.isocurve is not None:
            scene = self.isocurve.scene()
            if scene is not None:
                scene.removeItem(self.isocurve)
            self.isocurve = None
        if isoline is not None and finite.any():
            # The isoline is traced on at most ISO_POINTS points a side (a fine raster is
            # thinned: pyqtgraph traces it in Python), scaled back onto the image.
            k = max(1, -(-max(g.shape) // ISO_POINTS))
            iso = pg.IsocurveItem(data=np.where(finite, g, top)[::k, ::k], level=isoline,
                                  pen=pg.mkPen(QColor(255, 255, 255), width=2))  # fmt: skip
            iso.setTransform(QTransform.fromScale(k, k))
            iso.setParentItem(self.image)
            iso.setZValue(-19)
            self.isocurve = iso
        return vmin, top

    def _fit_bar_label(self) -> None:
        """The colour bar's title along the bar, elided where the bar is shorter than it
        (a title longer than the bar ran over the tick labels at both ends)."""
        axis = self.colorbar.axis
        full = self.bar_label
        room = axis.size().height() - 8.0

        def fits(text: str) -> bool:
            if text != axis.labelText:
                axis.setLabel(text)
            return axis.label.boundingRect().width() <= room  # as drawn (its HTML style)

        if full and room > 0 and not fits(full):
            # the key to the colours at the end ("(unseen: top colour)", "; below 0.01x:
            # bottom colour)") is kept whole: the title before it is what is shortened,
            # by whole words (before: "(lo…; below 0.01x: bottom colour)")
            key = _colour_key(full)
            key = key if key and fits(key.strip()) else ""
            head = full[: len(full) - len(key)]
            shorter = _elided_titles(head, key)  # longest first, every one balanced
            fits(next((t for t in shorter if fits(t)), key.strip() or shorter[-1]))
        elif full != axis.labelText:
            axis.setLabel(full)
        axis.resizeEvent(None)  # pyqtgraph centres the title along the bar only there
        axis.setToolTip(full)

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
        self.overlays.place_legend()  # never over a camera where a corner is free

    def moveMarker(self, index: int, x: float, y: float) -> None:
        """Put marker ``index`` at (x, y) (a drag kept on the allowed mounting places)."""
        if 0 <= index < len(self.markers):
            self.markers[index].setPos(QPointF(float(x), float(y)))

    def setSelected(self, indices) -> None:
        """Ring the markers of the selected cameras."""
        sel = set(indices)
        for i, m in enumerate(self.markers):
            if m.selected != (i in sel):
                m.selected = i in sel
                m.update()

    def fitField(self) -> None:
        """Show the whole raster area again (after zooming or panning)."""
        if self.field_item is not None:
            self.setField(self.field_item._field)

    def _user_moved(self, *_args) -> None:
        """The user zoomed or panned: the range is theirs until the field is fitted again."""
        self._fitted = False

    def _resized(self, *_args) -> None:
        if getattr(self, "_fitted", False):
            self.fit_range()

    def setViolations(self, indices) -> None:
        """Draw the markers of cameras that break a mounting constraint in red."""
        bad = set(indices)
        for i, m in enumerate(self.markers):
            if m.bad != (i in bad):
                m.bad = i in bad
                m.update()
        self.overlays._update_legend()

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


class _Legend(pg.LegendItem):
    """The field's legend: once the user drags it, it stays where it was put. Where it
    lies over a camera (no place was free of them), it is drawn see-through, so that the
    camera shows through it, and whole again while the pointer is over it."""

    moved = False
    see_through = False
    #: its opacity while it lies over a camera
    SEE_THROUGH = 0.4

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.setAcceptHoverEvents(True)
        self._hovered = False

    def mouseDragEvent(self, ev) -> None:
        super().mouseDragEvent(ev)
        if ev.isAccepted():
            self.moved = True

    def set_see_through(self, on: bool) -> None:
        self.see_through = bool(on)
        self.setToolTip(
            ("it lies over a camera, which shows through it; " if on else "")
            + "drag to move the legend (it then stays where it is put)"
        )
        self._show()

    def hoverEvent(self, ev) -> None:
        self._hovered = not ev.isExit()
        self._show()

    def _show(self) -> None:
        self.setOpacity(self.SEE_THROUGH if self.see_through and not self._hovered else 1.0)


FOOT_COLOUR = QColor(90, 210, 255)
TRUSS_COLOUR = QColor(235, 150, 50)
#: The size on screen (px) of the dot at a truss's first end: the truss is 5 px wide.
TRUSS_END_PX = 14
HOLE_COLOUR = QColor(255, 60, 60)
REGION_COLOUR = QColor(90, 230, 120)
FORBID_COLOUR = QColor(240, 70, 70)
VENUE_COLOUR = QColor(200, 200, 210)
#: ssl-vision's cameras on the calibration layer: each tile and the lines its camera can
#: be calibrated on in a colour of its own (by ssl-vision id), seams dashed
CALIB_COLOURS = (QColor(255, 200, 60), QColor(120, 220, 255), QColor(255, 120, 200),
                 QColor(150, 240, 120), QColor(200, 160, 255), QColor(255, 160, 90),
                 QColor(90, 240, 220), QColor(240, 240, 140))  # fmt: skip
SEAM_COLOUR = QColor(230, 130, 255)
NOT_OK_COLOUR = QColor(255, 70, 70)


class Overlays:
    """Footprints, coverage holes, mounting constraints and venue cameras drawn on a
    :class:`FieldView`, with a legend of what is shown. Each kind has its own colour and
    its own line style or symbol, so that none is told apart by colour alone."""

    def __init__(self, view: FieldView):
        self.view = view
        self._hole_marks: tuple[np.ndarray, np.ndarray] | None = None  # holes, their crosses
        self._kinds: dict[int, str] = {}  # what each constraint item draws (for the legend)
        self.items: dict[str, list] = {
            "footprints": [],
            "holes": [],
            "constraints": [],
            "pending": [],
            "venue": [],
            "calibration": [],
        }
        # Bottom left first: cameras seldom hang over the corner of the margins. When
        # something the plan places lies under it there, another corner (see place_legend).
        self.legend = _Legend(
            offset=(8, -8), labelTextColor=QColor(235, 235, 235), labelTextSize="8pt"
        )
        self.legend.setToolTip("drag to move the legend (it then stays where it is put)")
        self.legend.setParentItem(view.plotItem.vb)
        self.legend.setBrush(pg.mkBrush(QColor(20, 22, 26, 200)))
        self.legend.setVisible(False)  # until something is shown that it names
        self.shown: list = []  # the legend's entries, in order
        self.legend_built = False
        self.legend_builds = 0  # how often the legend was rebuilt (it costs a frame's time)
        #: where the legend is: (its columns, its place in LEGEND_PLACES)
        self.legend_place = (1, "bottom left")
        self._legend_sizes: dict = {}  # columns -> the legend's size in px (its entries')
        self._anchored = False
        self._trusses: list = []  # (x1, y1, x2, y2) of each truss (its ends stay in view)
        self._zone_corners: list = []  # the corners of the regions and zones
        self._zones: list = []  # their polygons ((M, 2) mm)
        self.calibration_shown = None  # the VenueCalibration drawn (None: not shown)
        view.plotItem.vb.sigResized.connect(self.place_legend)
        view.plotItem.vb.sigRangeChanged.connect(self.place_legend)

    #: the places the legend can sit in: (itemPos, parentPos, offset) of pyqtgraph's anchor;
    #: the corners, then along each edge at a quarter, half and three quarters of it
    LEGEND_PLACES = {
        "bottom left": ((0, 1), (0, 1), (8, -8)),
        "top left": ((0, 0), (0, 0), (8, 8)),
        "bottom right": ((1, 1), (1, 1), (-8, -8)),
        "top right": ((1, 0), (1, 0), (-8, 8)),
        **{f"{side} edge, {round(100 * t)} %": ((fx, t), (fx, t), (8 - 16 * fx, 0))
           for t in (0.5, 0.25, 0.75) for side, fx in (("left", 0), ("right", 1))},
        **{f"{side} edge, {round(100 * t)} %": ((t, fy), (t, fy), (0, 8 - 16 * fy))
           for t in (0.5, 0.25, 0.75) for side, fy in (("bottom", 1), ("top", 0))},
    }  # fmt: skip
    #: (columns, place) in the order they are preferred: one column in a corner, else two
    #: (wide and short: along the field's edge, clear of most of what is inside it), else
    #: along the edges (one column on the sides, two at the top and bottom)
    LEGEND_CHOICES = (
        [(1, p) for p in list(LEGEND_PLACES)[:4]]
        + [(2, p) for p in list(LEGEND_PLACES)[:4]]
        + [(1, p) for p in LEGEND_PLACES if p.startswith(("left edge", "right edge"))]
        + [(2, p) for p in LEGEND_PLACES if p.startswith(("bottom edge", "top edge"))]
    )

    def legend_rect(self, columns: int, place: str) -> QRectF:
        """Where the legend would lie with ``columns`` in ``place``, in field mm, widened
        by a camera marker's radius (a marker whose centre is outside it can still be half
        under it)."""
        vb = self.view.plotItem.vb
        size = self._legend_sizes.get(columns) or self.legend.boundingRect().size()
        item, parent, off = self.LEGEND_PLACES[place]
        w, h = size.width(), size.height()
        x = parent[0] * vb.width() + off[0] - item[0] * w
        y = parent[1] * vb.height() + off[1] - item[1] * h
        r = CameraMarker.RADIUS + 2
        a = vb.mapToView(QPointF(x - r, y - r))
        b = vb.mapToView(QPointF(x + w + r, y + h + r))
        return QRectF(a, b).normalized()

    def legend_band(self):
        """The legend's sizes in px, ((width, height) in one column, in two), when it is
        shown (None: no legend, no band to keep for it)."""
        if not self.legend.isVisible() or not self._legend_sizes:
            return None
        one = self._legend_sizes.get(1) or self.legend.boundingRect().size()
        two = self._legend_sizes.get(2) or one
        return (one.width(), one.height()), (two.width(), two.height())

    def legend_covers(self, columns: int, place: str) -> int:
        """How much of the plan the legend would hide with ``columns`` in ``place``: each
        camera counts 3, each truss end 2 (its first end's dot says the truss's direction),
        coverage holes 2 (any of them), a goal's centre and posts 1 each, a zone's corner 1,
        a truss that crosses it 1, a zone it lies over 1 and each line of the field it
        lies over (touch, goal and halfway lines) 1."""
        rect = self.legend_rect(columns, place)
        n = 0
        f = self.view.field_item._field if self.view.field_item is not None else None
        if f is not None:
            for sx in (-1, 1):
                for y in (-f.goal_width / 2, 0.0, f.goal_width / 2):
                    n += rect.contains(QPointF(sx * f.length / 2, y))
            hl, hw = f.length / 2, f.width / 2
            x0, x1, y0, y1 = rect.left(), rect.right(), rect.top(), rect.bottom()
            # the lines are along the axes: each crosses the rectangle or not
            for y in (-hw, hw):  # the touch lines
                n += bool(y0 <= y <= y1 and x0 <= hl and x1 >= -hl)
            for x in (-hl, 0.0, hl):  # the goal lines and the halfway line
                n += bool(x0 <= x <= x1 and y0 <= hw and y1 >= -hw)
        for poly in self._zones:
            lo, hi = poly.min(axis=0), poly.max(axis=0)
            n += bool(lo[0] <= rect.right() and hi[0] >= rect.left()
                      and lo[1] <= rect.bottom() and hi[1] >= rect.top())  # fmt: skip
        for m in self.view.markers:
            n += 3 * rect.contains(m.pos())
        for x1, y1, x2, y2 in self._trusses:
            ends = rect.contains(QPointF(x1, y1)) + rect.contains(QPointF(x2, y2))
            n += 2 * ends
            if not ends:  # a truss through the legend, its ends outside
                n += any(rect.contains(QPointF(x1 + t * (x2 - x1), y1 + t * (y2 - y1)))
                         for t in (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9))  # fmt: skip
        for x, y in self._zone_corners:
            n += rect.contains(QPointF(x, y))
        if self.items["holes"] and self._hole_marks is not None:  # holes in sight: 2
            hx, hy = self._hole_marks[1][:, 0], self._hole_marks[1][:, 1]
            inside = (hx >= rect.left()) & (hx <= rect.right())
            inside &= (hy >= rect.top()) & (hy <= rect.bottom())
            n += 2 * bool(inside.any())
        return n

    def place_legend(self, *_args) -> None:
        """Put the legend where it hides least of the plan (cameras, truss ends, goals,
        zones): the first of :data:`LEGEND_CHOICES` that does, or where it is when that
        ties, so that it does not jump. Not while a camera is dragged (it moves when the
        camera is dropped), nor once the user has dragged it."""
        if not self.legend.isVisible() or self.view._drag is not None:
            return
        if not self.legend.moved:
            cost = {c: self.legend_covers(*c) for c in self.LEGEND_CHOICES}
            best = min(cost.values())
            choice = (self.legend_place if cost.get(self.legend_place) == best
                      else next(c for c in self.LEGEND_CHOICES if cost[c] == best))  # fmt: skip
            if choice != self.legend_place or not self._anchored:
                columns, place = choice
                if columns != self.legend.columnCount:
                    self.legend.setColumnCount(columns)
                item, parent, off = self.LEGEND_PLACES[place]
                self.legend.anchor(itemPos=item, parentPos=parent, offset=off)
                self.legend_place = choice
                self._anchored = True
        self.legend.set_see_through(self.legend_hides_camera())

    def legend_hides_camera(self) -> bool:
        """Whether the legend, where it is now, lies over a camera marker."""
        at = self.legend.sceneBoundingRect()
        return any(
            m.isVisible() and at.intersects(m.sceneBoundingRect()) for m in self.view.markers
        )

    def _update_legend(self) -> None:
        def curve(pen, brush=None):
            return pg.PlotDataItem(
                [0, 1], [0, 0], pen=pen, fillLevel=0 if brush else None, fillBrush=brush
            )

        def points(symbol, pen, brush=None, size=9):
            return pg.ScatterPlotItem(
                [0], [0], symbol=symbol, pen=pen, brush=brush or pg.mkBrush(None), size=size
            )

        # (name, how to draw its sample): the samples are made only when the set of
        # entries changes (a drag moves footprints many times a second, never this set)
        entries = []
        it = self.items
        if it["footprints"]:
            entries.append(("seen on the floor", lambda: curve(pg.mkPen(FOOT_COLOUR, width=2))))
            entries.append(
                (
                    "seen at robot-top height",
                    lambda: curve(pg.mkPen(FOOT_COLOUR, width=2, style=Qt.PenStyle.DashLine)),
                )
            )
        if it["holes"]:
            entries.append(("coverage hole", lambda: points("x", pg.mkPen(HOLE_COLOUR, width=2))))
        kinds = {self._kinds.get(id(c)) for c in it["constraints"]}
        if "truss" in kinds:
            entries.append(
                ("truss (dot: first end)", lambda: curve(pg.mkPen(TRUSS_COLOUR, width=5)))
            )
        if "allowed region" in kinds:
            entries.append(
                (
                    "allowed region",
                    lambda: curve(pg.mkPen(REGION_COLOUR, width=2, style=Qt.PenStyle.DashLine)),
                )
            )
        if "forbidden zone" in kinds:
            entries.append(
                (
                    "forbidden zone (hatched)",
                    lambda: curve(
                        pg.mkPen(FORBID_COLOUR, width=2),
                        QBrush(FORBID_COLOUR, Qt.BrushStyle.BDiagPattern),
                    ),
                )
            )
        if it["venue"]:
            entries.append(("venue camera (log)", lambda: points(
                "t", pg.mkPen(QColor(20, 20, 20)), pg.mkBrush(VENUE_COLOUR), 12)))  # fmt: skip
            if getattr(self, "venue_footprints", None):
                entries.append(("venue camera's view, as calibrated", lambda: curve(
                    pg.mkPen(VENUE_COLOUR, width=2, style=Qt.PenStyle.DotLine))))  # fmt: skip
        if it["calibration"]:
            entries.append(("ssl-vision tile (its id: verdict)", lambda: curve(pg.mkPen(
                CALIB_COLOURS[0], width=2, style=Qt.PenStyle.DashDotLine))))  # fmt: skip
            entries.append(("field line a camera can use", lambda: curve(
                pg.mkPen(CALIB_COLOURS[1], width=4))))  # fmt: skip
            entries.append(
                (
                    "control point (hollow: not in its image)",
                    lambda: points(
                        "s", pg.mkPen(CALIB_COLOURS[0], width=2), pg.mkBrush(CALIB_COLOURS[0]), 10
                    ),
                )
            )
            if self.calibration_shown is not None and self.calibration_shown.seams:
                entries.append(("seam: overlap at robot-top height", lambda: curve(pg.mkPen(
                    SEAM_COLOUR, width=2.5, style=Qt.PenStyle.DashLine))))  # fmt: skip
        if any(getattr(m, "bad", False) for m in self.view.markers):
            entries.append(
                (
                    "camera breaking a constraint",
                    lambda: points(
                        "o", pg.mkPen(QColor(255, 230, 0), width=3), pg.mkBrush(215, 25, 28)
                    ),  # fmt: skip
                )
            )
        names = [name for name, _ in entries]
        if names == self.shown and self.legend_built:
            return
        self.legend.clear()
        for name, sample in entries:
            self.legend.addItem(sample(), name)
        self.legend.setVisible(bool(entries))
        self.shown = names
        self.legend_built = True
        self.legend_builds += 1
        # its size in one column and in two, for place_legend (set as it was after)
        cols = self.legend.columnCount
        for c in (2, 1):
            self.legend.setColumnCount(c)
            self._legend_sizes[c] = self.legend.boundingRect().size()
        self.legend.setColumnCount(cols)
        self._anchored = False  # another size: anchored again
        if self.view._fitted:  # the band beside the field is kept for this legend
            self.view.fit_range()
        self.place_legend()

    def setVenueCameras(self, cameras, optics=None) -> None:
        """The venue's own cameras (replayed with the layout), as grey triangles, and
        what each sees of the floor as calibrated (``optics``: their views), dotted."""
        from camplan.core.model.camera import footprint

        self._clear("venue")
        self.venue_footprints = []  # (camera index, (4, 2) corners on the floor)
        if cameras is not None and len(cameras):
            c = np.asarray(cameras, dtype=float)
            for k, o in enumerate(optics or []):
                if o is None or o.lens is None:
                    continue
                try:
                    pts = footprint(c[k], o.lens, o.orientation, 0.0, max_range=5e4)
                except CamplanError:
                    continue
                self.venue_footprints.append((k, pts))
                ring = np.vstack([pts, pts[:1]])
                curve = pg.PlotDataItem(ring[:, 0], ring[:, 1], pen=pg.mkPen(
                    VENUE_COLOUR, width=2, style=Qt.PenStyle.DotLine))  # fmt: skip
                self._add("venue", curve, 7)
            sp = pg.ScatterPlotItem(c[:, 0], c[:, 1], symbol="t", size=16,
                                    pen=pg.mkPen(QColor(20, 20, 20)),
                                    brush=pg.mkBrush(VENUE_COLOUR))  # fmt: skip
            sp.setToolTip("the venue's own cameras, from the log's calibration")
            self._add("venue", sp, 8)
        self._update_legend()

    def setCalibration(self, sv, min_seam: float | None = None) -> None:
        """ssl-vision's view of the plan (a :class:`VenueCalibration`; None: not shown):
        each camera's tile outlined and named with its id and verdict, the stretches of
        the field lines it can be calibrated on, its four control points (filled: in its
        image; hollow red: not), and the seams, red where too narrow or a ball is lost."""
        self._clear("calibration")
        self.calibration_shown = sv
        if sv is None:
            self._update_legend()
            return
        for f in sv.feasibility:
            if f is None:
                continue
            col = CALIB_COLOURS[f.ssl_vision_id % len(CALIB_COLOURS)]
            x1, y1, x2, y2 = f.tile
            ring = np.array([[x1, y1], [x2, y1], [x2, y2], [x1, y2], [x1, y1]], float)
            inset = np.array([[1, 1], [-1, 1], [-1, -1], [1, -1], [1, 1]]) * 40.0
            ring = ring + inset  # inside its own tile: neighbours' outlines stay apart
            bad = f.verdict != "ok"
            self._add("calibration", pg.PlotCurveItem(ring[:, 0], ring[:, 1], pen=pg.mkPen(
                col, width=1.5, style=Qt.PenStyle.DashDotLine)), 6)  # fmt: skip
            # named in its corner farthest from the field's centre (the seams run through
            # the others)
            right, top = abs(x2) > abs(x1), abs(y2) > abs(y1)
            label = pg.TextItem(
                f"ssl-vision {f.ssl_vision_id}: {f.verdict}",
                color=NOT_OK_COLOUR if bad else col,
                anchor=(1.0 if right else 0.0, 0.0 if top else 1.0),
            )
            label.setPos(
                (x2 - 150.0) if right else (x1 + 150.0), (y2 - 150.0) if top else (y1 + 150.0)
            )
            label.setToolTip(f.why)
            self._add("calibration", label, 9)
            for sx1, sy1, sx2, sy2 in f.segments:
                self._add(
                    "calibration",
                    pg.PlotCurveItem([sx1, sx2], [sy1, sy2], pen=pg.mkPen(col, width=4)),
                    6,
                )
            if f.circle_points is not None and len(f.circle_points):
                c = f.circle_points
                self._add(
                    "calibration",
                    pg.ScatterPlotItem(c[:, 0], c[:, 1], size=4, pen=None, brush=pg.mkBrush(col)),
                    6,
                )
            cx, cy = (x1 + x2) / 2, (y1 + y2) / 2
            for x, y, ok in f.control_points:  # drawn 250 mm into its own tile
                dx, dy = np.sign(cx - x) * 250.0, np.sign(cy - y) * 250.0
                sp = pg.ScatterPlotItem([x + dx], [y + dy], symbol="s", size=11,
                                        pen=pg.mkPen(col if ok else NOT_OK_COLOUR, width=2),
                                        brush=pg.mkBrush(col) if ok else None)  # fmt: skip
                sp.setToolTip(f"ssl-vision {f.ssl_vision_id}'s control point at x {x:g}, y {y:g}"
                              + ("" if ok else ": not in its image"))  # fmt: skip
                self._add("calibration", sp, 7)
        for s in sv.seams:
            bad = not s.ball_margin_ok or (min_seam is not None and s.min_overlap_mm < min_seam)
            ex1, ey1, ex2, ey2 = s.edge
            self._add("calibration", pg.PlotCurveItem([ex1, ex2], [ey1, ey2], pen=pg.mkPen(
                NOT_OK_COLOUR if bad else SEAM_COLOUR, width=2.5,
                style=Qt.PenStyle.DashLine)), 7)  # fmt: skip
            t = pg.TextItem(
                f"seam {s.a}|{s.b}: {s.min_overlap_mm:.0f} mm",
                color=NOT_OK_COLOUR if bad else SEAM_COLOUR,
                anchor=(0.5, 1.0),
            )
            # a third of the way along the edge, off the tiles' names and the centre
            t.setPos(
                ex1 + (ex2 - ex1) / 3 + (200.0 if ex1 == ex2 else 0.0),
                ey1 + (ey2 - ey1) / 3 + (0.0 if ex1 == ex2 else 150.0),
            )
            self._add("calibration", t, 9)
        self._update_legend()

    def _clear(self, key):
        for it in self.items[key]:
            self.view.removeItem(it)
        self.items[key] = []

    def _add(self, key, item, z):
        item.setZValue(z)
        self.view.addItem(item)
        self.items[key].append(item)

    def setFootprints(self, polygons_floor: list, polygons_top: list) -> None:
        """Camera footprints on the floor (solid) and at robot-top height (dashed). The
        curves drawn are moved when there are as many (a drag), else made anew."""
        want = [
            (np.vstack([poly, poly[:1]]), style)
            for polys, style in (
                (polygons_floor, Qt.PenStyle.SolidLine),
                (polygons_top, Qt.PenStyle.DashLine),
            )
            for poly in polys
            if poly is not None
        ]
        have = self.items["footprints"]
        if len(have) == len(want) and all(
            getattr(c, "foot_style", None) == s for c, (_, s) in zip(have, want)
        ):
            for c, (p, _) in zip(have, want):
                old = getattr(c, "foot_points", None)
                if old is None or old.shape != p.shape or not np.array_equal(old, p):
                    c.setData(p[:, 0], p[:, 1])  # (a curve set again is drawn again)
                    c.foot_points = p
            return
        self._clear("footprints")
        for p, style in want:
            curve = pg.PlotCurveItem(p[:, 0], p[:, 1],
                                     pen=pg.mkPen(FOOT_COLOUR, width=1.5, style=style))  # fmt: skip
            curve.foot_style = style
            curve.foot_points = p
            self._add("footprints", curve, 5)
        self._update_legend()

    def setHoles(self, holes: np.ndarray) -> None:
        """Crosses at the raster points seen by too few cameras; more than
        :data:`MAX_HOLE_MARKS` of them (a fine raster) are drawn one per cell of a coarser
        grid, each cell with a hole in it marked at its centre. The same holes again (a
        drag shows the plan's all along) are left as drawn."""
        if self.items["holes"] and self._hole_marks is not None and (self._hole_marks[0] is holes):
            return
        self._clear("holes")
        if holes is not None and len(holes):
            if self._hole_marks is None or self._hole_marks[0] is not holes:
                self._hole_marks = (holes, thin_holes(np.asarray(holes, float)))
            marks = self._hole_marks[1]
            sp = pg.ScatterPlotItem(
                marks[:, 0],
                marks[:, 1],
                symbol="x",
                size=6,
                pen=pg.mkPen(HOLE_COLOUR, width=1.5),
                brush=None,
            )
            sp.setToolTip(f"{len(holes)} raster points seen by too few cameras")
            self._add("holes", sp, 6)
        self._update_legend()
        self.place_legend()  # holes elsewhere: another place may hide less

    def setConstraints(self, cons) -> None:
        from PySide6.QtGui import QPolygonF
        from PySide6.QtWidgets import QGraphicsPolygonItem

        self._clear("constraints")
        self._kinds = {}
        self._trusses = [(t.x1, t.y1, t.x2, t.y2) for t in cons.trusses]
        self._zone_corners = [tuple(q) for z in (*cons.regions, *cons.forbidden) for q in z.poly]
        self._zones = [np.asarray(z.poly, float) for z in (*cons.regions, *cons.forbidden)]
        for k, t in enumerate(cons.trusses):
            c = pg.PlotCurveItem([t.x1, t.x2], [t.y1, t.y2], pen=pg.mkPen(TRUSS_COLOUR, width=5))
            self._kinds[id(c)] = "truss"
            c.setToolTip(f"truss {k + 1}" + (f" at {t.z:g} mm" if t.z is not None else ""))
            self._add("constraints", c, 4)
            # the first end: a dot of a size on screen (not on the field), well wider than
            # the truss at any zoom, ringed white so that it stands out of the truss
            dot = pg.ScatterPlotItem([t.x1], [t.y1], size=TRUSS_END_PX, pxMode=True,
                                     brush=pg.mkBrush(TRUSS_COLOUR),
                                     pen=pg.mkPen("w", width=1.5))  # fmt: skip
            self._kinds[id(dot)] = "truss"
            self._add("constraints", dot, 4)
        for kind, zones, colour in (
            ("allowed region", cons.regions, REGION_COLOUR),
            ("forbidden zone", cons.forbidden, FORBID_COLOUR),
        ):
            forbidden = kind == "forbidden zone"
            for k, z in enumerate(zones):
                poly = np.vstack([z.poly, z.poly[:1]])
                style = Qt.PenStyle.SolidLine if forbidden else Qt.PenStyle.DashLine
                pen = pg.mkPen(colour, width=2, style=style)
                c = pg.PlotCurveItem(poly[:, 0], poly[:, 1], pen=pen)
                self._kinds[id(c)] = kind
                c.setToolTip(f"{kind} {k + 1}")
                self._add("constraints", c, 4)
                if forbidden:
                    item = QGraphicsPolygonItem(QPolygonF([QPointF(*p) for p in z.poly]))
                    item.setBrush(QBrush(colour, Qt.BrushStyle.BDiagPattern))
                    item.setPen(QPen(Qt.PenStyle.NoPen))
                    self._kinds[id(item)] = kind
                    self._add("constraints", item, 3)
        self._update_legend()
        self.place_legend()  # the same entries (no rebuild), other places to keep clear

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


def thin_holes(holes: np.ndarray, limit: int | None = None) -> np.ndarray:
    """At most ``limit`` (default :data:`MAX_HOLE_MARKS`) marks for ``holes`` (M, 2): the
    points themselves when few enough, else the centres of the cells of a square grid
    (doubling from 50 mm) that hold at least one."""
    limit = MAX_HOLE_MARKS if limit is None else limit
    if len(holes) <= limit:
        return holes
    cell = 50.0
    while True:
        ij = np.floor(holes / cell).astype(np.int64)
        ij -= ij.min(axis=0)
        span = int(ij[:, 1].max()) + 1
        keys = np.unique(ij[:, 0] * span + ij[:, 1])  # one integer per cell: a fast sort
        if len(keys) <= limit:
            lo = np.floor(holes.min(axis=0) / cell)
            return (np.column_stack([keys // span, keys % span]) + lo + 0.5) * cell
        cell *= 2.0
