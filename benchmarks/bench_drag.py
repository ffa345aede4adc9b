"""Live updates while a camera is dragged (issue: window). Prints figures.

    QT_QPA_PLATFORM=offscreen .venv/bin/python benchmarks/bench_drag.py

On the paper raster with nine cameras, the time of one drag update (E''' of the moved
layout, the risk map, redrawing the layer, and a synchronous repaint of the field view)
as the window does it while dragging; the window throttles updates to one per 33 ms,
so an update below 33 ms means 30 updates per second are reached.
"""

from __future__ import annotations

import os
import statistics
import tempfile
import time

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")


def main():
    from PySide6.QtCore import QSettings
    from PySide6.QtWidgets import QApplication

    from camplan.gui.app import make_window

    app = QApplication.instance() or QApplication([])
    tmp = tempfile.mkdtemp()
    win = make_window(None, QSettings(os.path.join(tmp, "s.ini"), QSettings.Format.IniFormat))
    win.resize(1500, 950)
    win.show()
    app.processEvents()
    for layer, name in ((1, "risk map shown"), (0, "distribution shown")):
        win.layer.setCurrentIndex(layer)
        times = []
        for k in range(120):
            x = -2000 + 30 * k
            t = time.perf_counter()
            win.on_drag(2, x, -400.0)
            win.view.repaint()
            times.append(time.perf_counter() - t)
        med = statistics.median(times[10:])
        print(
            f"drag update with the {name}: median {1000 * med:.1f} ms "
            f"(max {1000 * max(times[10:]):.1f} ms) -> up to {min(30.0, 1 / med):.0f} "
            f"updates per second at the window's 33 ms throttle ({1 / med:.0f}/s unthrottled)"
        )
    win.close()


if __name__ == "__main__":
    main()
