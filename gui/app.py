"""Starting the window, and the offscreen screenshot mode."""

from __future__ import annotations

import os
import sys
from importlib import resources

from camplan.core.errors import CamplanError


def default_layout():
    """The plan a newcomer sees first: nine cameras optimised over the paper's field.

    Read from ``resources/default_layout.json``, written by
    ``camplan optimize --preset f180-2006 --cameras 9 --seed 0 --out ...``.
    """
    from camplan.core.layout import Layout

    ref = resources.files("camplan.resources") / "default_layout.json"
    with resources.as_file(ref) as path:
        return Layout.load(path)


def _parse_size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
        if not (200 <= w <= 8000 and 200 <= h <= 8000):
            raise ValueError
    except ValueError:
        raise CamplanError(
            f"--size {text!r}: expected WIDTHxHEIGHT in pixels, e.g. 1500x950"
        ) from None
    return w, h


def make_window(args=None, settings=None):
    """The main window, set up from the ``camplan gui`` arguments."""
    from camplan.core import Distribution, Scenario
    from camplan.core.layout import Layout
    from camplan.gui.window import MainWindow

    win = MainWindow(settings=settings)
    layout_path = getattr(args, "layout", None)
    dist_path = getattr(args, "distribution", None)
    preset = getattr(args, "preset", None)
    dist = Distribution.load(dist_path) if dist_path else None
    if layout_path:
        layout = Layout.load(layout_path, distribution=dist)
        win.doc.open_layout(layout, layout_path)
        win.optimise.n.setValue(len(layout.cameras))
    else:
        layout = default_layout()
        if preset or dist is not None:
            sc = Scenario.from_preset(preset or "f180-2006", distribution=dist)
            layout = layout.rescored(sc) if preset in (None, "f180-2006") else None
            win.doc.set_scenario(sc, preset or "f180-2006")
        if layout is not None:
            win.doc.open_layout(layout)
            win.doc.path = None
    if getattr(args, "layer", None) == "risk":
        win.layer.setCurrentIndex(1)
    win.doc.undo_stack.clear()
    win._title()
    return win


def run(args) -> int:
    """``camplan`` / ``camplan gui``: open the window (or write a screenshot and exit)."""
    screenshot = getattr(args, "screenshot", None)
    headless = not (
        os.environ.get("QT_QPA_PLATFORM")
        or os.environ.get("DISPLAY")
        or os.environ.get("WAYLAND_DISPLAY")
    )
    if headless and screenshot:
        os.environ["QT_QPA_PLATFORM"] = "offscreen"
    elif headless and sys.platform.startswith("linux"):
        raise CamplanError(
            "no display to open the window on (neither DISPLAY nor "
            "WAYLAND_DISPLAY is set); use `camplan gui --screenshot PATH`, or "
            "the command-line tools (`camplan --help`)"
        )
    size = _parse_size(getattr(args, "size", "1500x950") or "1500x950")
    from PySide6.QtCore import QSettings
    from PySide6.QtWidgets import QApplication

    app = QApplication.instance() or QApplication(sys.argv[:1])
    app.setApplicationName("camplan")
    app.setOrganizationName("camplan")
    try:
        from PySide6.QtGui import QIcon

        ref = resources.files("camplan.resources") / "camplan.png"
        if ref.is_file():
            with resources.as_file(ref) as p:
                app.setWindowIcon(QIcon(str(p)))
    except OSError:
        pass
    if screenshot:
        # A screenshot must not depend on, nor change, the user's saved window state.
        import tempfile

        tmp = tempfile.mkdtemp(prefix="camplan-shot-")
        settings = QSettings(os.path.join(tmp, "settings.ini"), QSettings.Format.IniFormat)
        win = make_window(args, settings)
        return write_screenshot(win, screenshot, size, getattr(args, "optimize", None))
    win = make_window(args)
    win.show()
    return app.exec()


def write_screenshot(win, path: str, size=(1500, 950), optimize_n=None) -> int:
    """Render ``win`` as it would appear and save it as PNG; optionally optimise first."""
    from PySide6.QtCore import QEventLoop, QTimer
    from PySide6.QtWidgets import QApplication

    win.resize(*size)
    win.show()
    QApplication.processEvents()
    if optimize_n:
        win.optimise.n.setValue(optimize_n)
        loop = QEventLoop()
        win.start_optimise()
        if win.worker is not None:
            win.worker.finished.connect(loop.quit)
            QTimer.singleShot(120_000, loop.quit)
            loop.exec()
    for _ in range(3):
        QApplication.processEvents()
    img = win.grab()
    ok = img.save(path, "PNG")
    win.close()
    if not ok:
        raise CamplanError(f"{path}: could not write the screenshot")
    return 0
