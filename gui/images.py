"""Saving the window's pictures: a QImage or QPixmap as a PNG file, written atomically."""

from __future__ import annotations

from camplan.core.errors import CamplanError


def write_image(img, path) -> None:
    """Save a QImage or QPixmap as PNG through the core's atomic writer (see
    :func:`camplan.core.system.atomic_write_files`)."""
    from PySide6.QtCore import QBuffer, QByteArray, QIODevice

    from camplan.core.system import OutputError, atomic_write_files

    data = QByteArray()
    buf = QBuffer(data)
    buf.open(QIODevice.OpenModeFlag.WriteOnly)
    if not img.save(buf, "PNG"):
        raise CamplanError(f"{path}: could not encode the picture")
    buf.close()
    try:
        atomic_write_files([(path, bytes(data.data()))])
    except OutputError as e:
        raise CamplanError(str(e)) from None
