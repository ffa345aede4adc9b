"""The command line's pictures drawn as the window draws the field: a
:class:`camplan.core.io.pictures.Picture` on the window's own field view (field lines, axes
in mm, the colour bar with its unit and scale, cameras and footprints), offscreen, with
its title, written as PNG through the core's atomic writer."""

from __future__ import annotations

import os

import numpy as np


def render(picture, size=(1400, 1000)) -> bytes:
    """Draw ``picture``: the PNG's bytes."""
    os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")  # a picture needs no display
    from camplan.gui.platform_check import check_platform

    check_platform()
    from camplan.gui.platform_check import quiet_qt

    quiet_qt()
    from PySide6.QtCore import QBuffer, QByteArray, QIODevice
    from PySide6.QtGui import QFont
    from PySide6.QtWidgets import QApplication, QLabel, QVBoxLayout, QWidget

    from camplan.core.errors import CamplanError
    from camplan.core.model.camera import footprint
    from camplan.gui.field_view import FieldView

    app = QApplication.instance() or QApplication(["camplan"])
    page = QWidget()
    page.setStyleSheet("background: rgb(28, 31, 36); color: rgb(235, 235, 235);")
    lay = QVBoxLayout(page)
    title = QLabel(picture.title)
    f = QFont(title.font())
    f.setPointSizeF(f.pointSizeF() * 1.35)
    f.setBold(True)
    title.setFont(f)
    sub = QLabel(picture.subtitle)
    sub.setWordWrap(True)
    lay.addWidget(title)
    lay.addWidget(sub)
    if picture.warning:  # never shown as if it were fine
        warn = QLabel(picture.warning)
        warn.setWordWrap(True)
        warn.setStyleSheet("color: rgb(255, 90, 80); font-weight: bold;")
        lay.addWidget(warn)
    view = FieldView()
    lay.addWidget(view, 1)
    view.setField(picture.field)
    layer = picture.layer
    view.setLayer(layer.grid, picture.raster, layer.label, vmax=layer.vmax, vmin=layer.vmin,
                  ticks=list(layer.ticks) or None)  # fmt: skip
    if picture.cameras is not None and len(picture.cameras):
        cams = np.asarray(picture.cameras, float)
        ids = list(picture.ids) or list(range(1, len(cams) + 1))
        view.setCameras(cams, np.zeros(len(cams), bool), ids)
        floor, top = [], []
        for c, o in zip(cams, picture.optics or ()):
            if o is None or o.lens is None:
                continue
            try:
                floor.append(footprint(c, o.lens, o.orientation, picture.heights[0],
                                       max_range=30_000))  # fmt: skip
                top.append(footprint(c, o.lens, o.orientation, picture.heights[1],
                                     max_range=30_000))  # fmt: skip
            except CamplanError:
                continue
        view.overlays.setFootprints(floor, top)
    if picture.constraints is not None:  # the plan's trusses and zones, as the window draws
        view.overlays.setConstraints(picture.constraints)
    page.resize(*size)
    page.show()
    for _ in range(3):
        app.processEvents()
    image = page.grab().toImage()
    data = QByteArray()
    buf = QBuffer(data)
    buf.open(QIODevice.OpenModeFlag.WriteOnly)
    # (PySide6 takes the format as a str here; its type stub says bytes, which it refuses)
    if not image.save(buf, "PNG"):  # type: ignore[call-overload]
        raise CamplanError("the picture could not be encoded")
    buf.close()
    page.close()
    page.deleteLater()
    return bytes(data.data())
