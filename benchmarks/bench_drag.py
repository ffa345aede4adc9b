"""Live updates while a camera is dragged. Prints figures.

    QT_QPA_PLATFORM=offscreen .venv/bin/python benchmarks/bench_drag.py

The time of one drag update (E''' of the moved layout, the layer shown, the footprints,
and a synchronous repaint of the field view) as the window does it while dragging, for
every layer, on two plans: the paper's (nine cameras, no lens, 50 mm raster) and the
Division A template with its lenses on a 50 mm raster. The window throttles updates to
one per 33 ms, so an update below 33 ms means 30 updates per second are reached.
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
    from camplan.gui.layers import LAYERS
    from camplan.gui.window import ScriptedPrompts

    app = QApplication.instance() or QApplication([])
    tmp = tempfile.mkdtemp()
    win = make_window(None, QSettings(os.path.join(tmp, "s.ini"), QSettings.Format.IniFormat))
    win.prompts = ScriptedPrompts()
    win.resize(1280, 720)
    win.show()
    app.processEvents()
    plans = [
        ("paper f180-2006, 9 cameras, no lens, 50 mm", "paper-f180-2006", None),
        ("ssl-div-a template, 2 Blackfly S f5, 50 mm", "ssl-div-a", 50.0),
    ]
    for title, key, step in plans:
        win.new_from_template(key)
        if step is not None:
            win.doc.revise("raster", grid_step=step)
        sc = win.doc.scenario
        print(f"{title} ({sc.raster.nx} x {sc.raster.ny} raster):")
        cam = 1 if len(win.doc.cameras) > 1 else 0
        y0 = float(win.doc.cameras[cam, 1])
        for layer in range(4):
            win.layer.setCurrentIndex(layer)
            times = []
            for k in range(80):
                x = -2000 + 40 * k
                t = time.perf_counter()
                win.on_drag(cam, x, y0 - 400.0)
                win.view.repaint()
                times.append(time.perf_counter() - t)
            win.on_drop(cam, x, y0 - 400.0)
            med = statistics.median(times[10:])
            print(
                f"  {LAYERS[layer]:38s} median {1000 * med:6.1f} ms (max "
                f"{1000 * max(times[10:]):6.1f} ms): {'within' if med <= 0.033 else 'ABOVE'} "
                "the 33 ms frame"
            )
    win.close()


if __name__ == "__main__":
    main()
