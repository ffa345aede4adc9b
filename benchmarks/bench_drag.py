"""Live updates while a camera is dragged. Prints figures; asserts nothing.

    QT_QPA_PLATFORM=offscreen .venv/bin/python benchmarks/bench_drag.py [--busy N]
        [--skip-fine]

``--busy N`` starts N busy processes (each a loop on one core) for the measurement, as
a user's machine that is doing other things; they are stopped at the end.

The time of one drag update (E''' of the moved layout, the layer shown, the footprints,
and a synchronous repaint of the field view) as the window does it while dragging, for
every layer, on two plans: the paper's (nine cameras, no lens, 50 mm raster) and the
Division A template with its lenses on a 50 mm raster. The window throttles updates to
one per 33 ms, so an update below 33 ms means 30 updates per second are reached.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time

from busy import busy_processes  # benchmarks/busy.py (run as a script, its folder is on the path)

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")


def p95(values) -> float:
    v = sorted(values)
    return v[min(len(v) - 1, int(round(0.95 * (len(v) - 1))))]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--busy", type=int, default=0, help="busy background processes")
    ap.add_argument("--skip-fine", action="store_true", help="skip the 10 mm raster part")
    ap.add_argument("--latency-only", action="store_true",
                    help="only the latency from a move to the field painted")  # fmt: skip
    args = ap.parse_args()
    with busy_processes(args.busy):
        run(args)


def run(args):
    from PySide6.QtCore import QSettings
    from PySide6.QtWidgets import QApplication

    from camplan.gui.app import make_window
    from camplan.gui.window import ScriptedPrompts

    app = QApplication.instance() or QApplication([])
    tmp = tempfile.mkdtemp()
    win = make_window(None, QSettings(os.path.join(tmp, "s.ini"), QSettings.Format.IniFormat))
    win.messages.prompts = ScriptedPrompts()
    win.resize(1280, 720)
    win.show()
    app.processEvents()
    print(
        f"{os.cpu_count()} cores, {args.busy} busy background process(es); one drag update "
        "= the moved layout scored (no gradient), the layer, the footprints, a repaint"
    )
    if not args.latency_only:
        per_update(app, win)
    latency(app, win, args.busy)
    if not (args.skip_fine or args.latency_only):
        fine(app, win)
    win.close()


def per_update(app, win) -> None:
    """One drag update's time (on_drag and a synchronous repaint), for every layer."""
    from camplan.gui.layers import LAYERS

    plans = [
        ("paper f180-2006, 9 cameras, no lens, 50 mm", "paper-f180-2006", None),
        ("ssl-div-a template, 2 Blackfly S f5, 50 mm", "ssl-div-a", 50.0),
    ]
    for title, key, step in plans:
        win.files.new_from_template(key)
        if step is not None:
            win.doc.revise("raster", grid_step=step)
        sc = win.doc.scenario
        print(f"{title} ({sc.raster.nx} x {sc.raster.ny} raster):")
        cam = 1 if len(win.doc.cameras) > 1 else 0
        y0 = float(win.doc.cameras[cam, 1])
        for layer in range(4):
            win.layer.setCurrentIndex(layer)
            times = []
            builds = win.view.overlays.legend_builds
            for k in range(120):
                x = -2000 + 40 * k
                t = time.perf_counter()
                win.on_drag(cam, x, y0 - 400.0)
                win.view.repaint()
                times.append(time.perf_counter() - t)
            win.on_drop(cam, x, y0 - 400.0)
            med, q95 = statistics.median(times[10:]), p95(times[10:])
            rebuilt = win.view.overlays.legend_builds - builds
            print(
                f"  {LAYERS[layer]:38s} median {1000 * med:6.1f} ms, 95th percentile "
                f"{1000 * q95:6.1f} ms (max {1000 * max(times[10:]):6.1f}): "
                f"{'within' if q95 <= 0.033 else 'ABOVE'} the 33 ms frame at the 95th; "
                f"legend rebuilt {rebuilt} times"
            )


#: The mouse's moves during a drag come this often (a 125 Hz mouse).
MOVE_EVERY_S = 0.008


def latency(app, win, busy: int) -> None:
    """From a move of the hand to the field painted with it: the hand moves every 8 ms (a
    125 Hz mouse); the moves reach the window through the marker's own path
    (``FieldView.markerDragged``), those that came while it was busy as one, the newest,
    as the window system folds them; the event loop turns as the window's does (an
    update, then the paints it posted). A move's latency is from when the hand made it to
    the end of the first paint of the field view that shows it or a later one."""
    from camplan.gui.layers import LAYERS

    view = win.view
    done: list = []  # (the last move a paint showed, when the paint ended)
    moves: list = []  # when each move came
    shown = [-1]  # the last move an update drew
    shown_move = [-1]  # the newest move given to the window
    real = win.on_drag
    real_paint = view.paintEvent

    def timed(index, x, y):
        shown[0] = shown_move[0]  # the newest move given, which this update draws
        real(index, x, y)

    def painted(ev):
        real_paint(ev)
        done.append((shown[0], time.perf_counter()))

    view.sigCameraDragged.disconnect(win.on_drag)
    view.sigCameraDragged.connect(timed)
    view.paintEvent = painted
    print(f"latency from a mouse move to the field redrawn with it (moves every "
          f"{1000 * MOVE_EVERY_S:g} ms, {busy} busy process(es)):")  # fmt: skip
    try:
        plans = (("ssl-div-a template, 100 mm (its own)", "ssl-div-a", None),
                 ("ssl-div-a template, 50 mm", "ssl-div-a", 50.0),
                 ("paper f180-2006, 9 cameras, 50 mm", "paper-f180-2006", None))  # fmt: skip
        for title, key, step in plans:
            win.files.new_from_template(key)
            if step is not None:
                win.doc.revise("raster", grid_step=step)
            cam = 1 if len(win.doc.cameras) > 1 else 0
            y0 = float(win.doc.cameras[cam, 1])
            for layer in range(4):
                win.layer.setCurrentIndex(layer)
                app.processEvents()
                moves.clear()
                done.clear()
                shown[0] = -1
                t0 = time.perf_counter()
                n = 150
                moves.extend(t0 + k * MOVE_EVERY_S for k in range(n))  # when the hand moved
                given = -1
                while given < n - 1:
                    # the moves that came while the window was busy reach it as one, the
                    # newest (the window system and Qt fold a mouse's moves so); the event
                    # loop turns between (an update, then the paints it posted)
                    due = min(n - 1, int((time.perf_counter() - t0) / MOVE_EVERY_S))
                    if due > given:
                        given = due
                        shown_move[0] = given
                        view.markerDragged(cam, -2000.0 + 20.0 * given, y0 - 400.0, False)
                    app.processEvents()
                end = time.perf_counter() + 0.5
                while time.perf_counter() < end and (not done or done[-1][0] < n - 1):
                    app.processEvents()
                view.markerDragged(cam, -2000.0 + 20.0 * n, y0 - 400.0, True)
                app.processEvents()
                lat = []
                for k, t_move in enumerate(moves[10:], start=10):
                    t_end = next((t for shown, t in done if shown >= k), None)
                    if t_end is not None:
                        lat.append(t_end - t_move)
                med, q95 = statistics.median(lat), p95(lat)
                goal = 0.016 if busy == 0 else 0.033
                print(f"  {title}, {LAYERS[layer]:34s} median {1000 * med:5.1f} ms, 95th "
                      f"{1000 * q95:5.1f} ms, {len(done)} paints for {n} moves of the hand: "
                      f"{'within' if q95 <= goal else 'ABOVE'} {1000 * goal:g} ms at the "
                      "95th")  # fmt: skip
    finally:
        view.sigCameraDragged.disconnect(timed)
        view.sigCameraDragged.connect(win.on_drag)
        del view.paintEvent


def fine(app, win) -> None:
    """The Division A template on a 10 mm raster: scoring takes longer than a frame and
    runs in the background. What the window's thread spends per drag event and per edit
    (a lens applied), against how long the background takes to deliver the pictures."""
    from camplan.core.model.camera import lens_by_name
    from camplan.core.vision.views import Optic

    win.files.new_from_template("ssl-div-a")
    d = win.doc
    d.revise("raster", grid_step=10.0)
    sc = d.scenario
    scorer = d.scorer()

    def settle():
        while d.scoring or not scorer.idle():
            app.processEvents()
            time.sleep(0.001)
        app.processEvents()

    settle()
    print(f"ssl-div-a template, 10 mm ({sc.raster.nx} x {sc.raster.ny} raster), in the background:")
    y0 = float(d.cameras[1, 1])
    for layer in range(4):
        win.layer.setCurrentIndex(layer)
        settle()
        main_s, deliver_s = [], []
        for k in range(12):
            x = -2000 + 40 * k
            win.last_preview = None
            t = time.perf_counter()
            win.on_drag(1, x, y0 - 400.0)
            win.view.repaint()
            main_s.append(time.perf_counter() - t)
            while win.last_preview is None:
                app.processEvents()
                time.sleep(0.0005)
            deliver_s.append(time.perf_counter() - t)
        win.on_drop(1, x, y0 - 400.0)
        settle()
        print(
            f"  {LAYERS_SHORT[layer]:14s} drag event on the window's thread median "
            f"{1000 * statistics.median(main_s):5.1f} ms (max {1000 * max(main_s):5.1f}); "
            f"pictures delivered after {1000 * statistics.median(deliver_s):6.0f} ms"
        )
    main_s, deliver_s = [], []
    for k in range(6):
        lens = lens_by_name("BFS-U3-51S5C-C-f4.5" if k % 2 else "BFS-U3-51S5C-C-f6")
        t = time.perf_counter()
        d.set_optics(Optic(lens, d.optics[0].orientation))
        win.view.repaint()
        main_s.append(time.perf_counter() - t)
        settle()
        deliver_s.append(time.perf_counter() - t)
    print(
        f"  apply a lens: window's thread median {1000 * statistics.median(main_s):5.1f} ms; "
        f"score delivered after {1000 * statistics.median(deliver_s):6.0f} ms"
    )


LAYERS_SHORT = ("distribution", "risk", "coverage", "pixels")


if __name__ == "__main__":
    main()
