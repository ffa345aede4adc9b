"""Starting the window, and the offscreen screenshot mode."""

from __future__ import annotations

import os
import sys
from importlib import resources
from pathlib import Path

from camplan.core.errors import CamplanError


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
    """The main window, set up from the ``camplan gui`` arguments.

    Without a layout it opens the plan last saved or opened (when it can still be read),
    else the Division A template (a fresh machine).
    """
    from camplan.core import Distribution
    from camplan.core.app import usecases
    from camplan.core.io.layout import Layout
    from camplan.gui.files import DEFAULT_TEMPLATE
    from camplan.gui.layers import LAYER_KEYS
    from camplan.gui.window import MainWindow

    win = MainWindow(settings=settings)
    layout_path = getattr(args, "layout", None)
    dist_path = getattr(args, "distribution", None)
    preset = getattr(args, "preset", None)
    dist = Distribution.load(dist_path) if dist_path else None
    if dist is not None and preset is None and not layout_path:
        # the field the distribution was built for, when it is a preset (else the
        # default field, which its raster must then fit)
        from camplan.core.model.field import PRESETS

        preset = dist.built_for if dist.built_for in PRESETS else None
    if layout_path:
        layout = Layout.load(layout_path, distribution=dist)
        win.doc.open_layout(layout, layout_path)
        win.files.show_plan_options()
        win.files._add_recent(layout_path)
    elif preset or dist is not None:
        # the venue's template, as File > New from template opens it (and as the command
        # line's --preset starts), on the distribution given
        plan = usecases.venue_plan(preset)
        if dist is not None:  # refused when it does not lie on the field's raster area
            plan = usecases.with_distribution(plan, dist)
        win.doc.open_layout(Layout.of(plan))
        win.files.show_plan_options(count_only=True)
        if dist_path:
            win.doc.mark_distribution_saved(dist_path)
        win.doc.path = None
    else:
        last = win.files.last_plan()
        if not (last and win.files.open_layout_file(last, quiet=True)):
            win.doc.open_layout(usecases.from_template(DEFAULT_TEMPLATE))
            win.doc.path = None
            win.files.show_plan_options(count_only=True)
    if getattr(args, "layer", None) in LAYER_KEYS:
        win.layers.show(args.layer)
    win.doc.undo_stack.clear()
    win.doc.undo_stack.setClean()
    win._title()
    return win


def _one_line_warnings() -> None:
    """Python's warnings (a numpy RuntimeWarning, say) as camplan's one-line warnings on
    stderr, not Python's two lines with a source line."""
    import warnings

    def show(message, category, filename, lineno, file=None, line=None):
        text = str(message).strip().splitlines()
        sys.stderr.write(f"camplan: warning: {category.__name__}: {text[0] if text else ''}\n")

    warnings.showwarning = show


def run(args) -> int:
    """``camplan`` / ``camplan gui``: open the window (or write a screenshot and exit)."""
    _one_line_warnings()
    screenshot = getattr(args, "screenshot", None)
    headless_run = bool(getattr(args, "save", None))
    for flag in ("optimize", "sweep", "apply", "seed", "restarts"):
        if getattr(args, flag, None) is not None and not (screenshot or headless_run):
            raise CamplanError(f"--{flag} needs --save OUT.json or --screenshot PNG")
    headless = not (
        os.environ.get("QT_QPA_PLATFORM")
        or os.environ.get("DISPLAY")
        or os.environ.get("WAYLAND_DISPLAY")
    )
    if headless and (screenshot or headless_run):
        os.environ["QT_QPA_PLATFORM"] = "offscreen"
    elif headless and sys.platform.startswith("linux"):
        raise CamplanError(
            "no display to open the window on (neither DISPLAY nor "
            "WAYLAND_DISPLAY is set); use `camplan gui --screenshot PATH`, or "
            "the command-line tools (`camplan --help`)"
        )
    size = _parse_size(getattr(args, "size", "1500x950") or "1500x950")
    from camplan.gui.platform_check import check_platform, quiet_qt

    check_platform()  # before Qt, which aborts the process when its plugin cannot load
    from PySide6.QtCore import QSettings
    from PySide6.QtWidgets import QApplication

    quiet_qt()
    app = QApplication.instance() or QApplication(sys.argv[:1])
    app.setApplicationName("camplan")
    app.setOrganizationName("camplan")
    try:
        from PySide6.QtGui import QIcon

        ref = resources.files("camplan.resources") / "camplan.png"
        if ref.is_file():
            with resources.as_file(ref) as p:
                QApplication.setWindowIcon(QIcon(str(p)))
    except OSError:
        pass
    if screenshot or headless_run:
        # A headless run must not depend on, nor change, the user's saved window state.
        import shutil
        import tempfile

        from camplan.gui.window import ScriptedPrompts

        tmp = tempfile.mkdtemp(prefix="camplan-shot-")
        try:
            settings = QSettings(os.path.join(tmp, "settings.ini"), QSettings.Format.IniFormat)
            win = make_window(args, settings)
            win.messages.prompts = ScriptedPrompts(discard="discard", save_distribution=False)
            try:
                return run_headless(win, args, size)
            finally:
                # the background threads end before Python does, whatever ended the run
                # (a bad flag while the first plan was scored crashed at exit)
                if win.runner.worker is not None:
                    win.runner.worker.stop_and_wait()
                win.doc.close()
                _destroy(win)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
    win = make_window(args)
    win.show()
    report = os.environ.get("CAMPLAN_GEOMETRY_REPORT")
    if report:  # for tests of the real window: its geometry once shown, then quit
        from PySide6.QtCore import QTimer

        def write():
            import json

            Path(report).write_text(json.dumps(win.geometry_report()))
            win.doc.undo_stack.setClean()
            win.close()

        QTimer.singleShot(1500, write)
    return app.exec()


def _destroy(win) -> None:
    """Destroy the window while the application lives: left to Python's shutdown (an
    error's traceback holding it), its widgets and the application went in any order,
    and the process crashed after saying the error."""
    import shiboken6
    from PySide6.QtWidgets import QApplication

    win.doc.undo_stack.setClean()  # nothing to ask about: a headless run saves or writes
    win.close()
    QApplication.processEvents()
    if shiboken6.isValid(win):
        shiboken6.delete(win)


def _wait_for_job(win) -> None:
    from PySide6.QtCore import QEventLoop, QTimer

    if win.runner.worker is None:
        return
    loop = QEventLoop()
    win.runner.worker.finished.connect(loop.quit)
    QTimer.singleShot(600_000, loop.quit)
    loop.exec()
    # The worker's done signal is queued: let the window take the result.
    from PySide6.QtWidgets import QApplication

    for _ in range(5):
        QApplication.processEvents()


def run_headless(win, args, size=(1500, 950)) -> int:
    """``camplan gui --layout IN [--optimize N] [--seed S] [--restarts R]
    [--sweep A-B --apply N] --save OUT [--screenshot PNG]``: the same handlers the
    buttons use (the worker included), then what File > Save writes.

    Ctrl-C or SIGTERM cancels the job as the Cancel button does: the best so far is
    saved, and the run ends with one line and status 130 (143), as the command line's
    optimize does; a second one stops at once."""
    import signal

    from PySide6.QtCore import QTimer

    hit: list = []

    def stop(signum, frame):
        if hit:  # the second: at once
            raise SystemExit(128 + signum)
        hit.append(signum)
        if win.runner.worker is not None:
            win.runner.cancel()

    old = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
    tick = QTimer()  # Python's signal handlers run only when Python runs: every 100 ms
    tick.timeout.connect(lambda: None)
    tick.start(100)
    try:
        code = _headless_steps(win, args, size, hit)
    finally:
        tick.stop()
        for s, h in old.items():
            signal.signal(s, h)
    if hit:
        where = f", written to {args.save}" if getattr(args, "save", None) else ""
        said = "terminated (SIGTERM)" if hit[0] == signal.SIGTERM else "interrupted"
        sys.stderr.write(f"camplan: {said}: the best layout so far{where}\n")
        return 128 + int(hit[0])
    return code


def _headless_steps(win, args, size, hit: list) -> int:
    """The steps of :func:`run_headless`; ``hit``: the signals received (a job then ends
    with its best so far and the next steps are not started, but the save)."""
    from PySide6.QtWidgets import QApplication

    from camplan.core.model.parameters import parse_counts

    win.resize(*size)
    win.show()
    QApplication.processEvents()
    from camplan.core.model.parameters import MAX_CAMERAS
    from camplan.core.validate import MAX_RESTARTS, whole

    # The window's spin boxes would clamp (or overflow on) what they cannot hold: the
    # values are checked first, as the command line checks them.
    spin_max = 2**31 - 1
    if getattr(args, "seed", None) is not None:
        win.optimize.seed.setValue(whole("seed", args.seed, 0, spin_max))
    if getattr(args, "restarts", None) is not None:
        r = whole("restarts", args.restarts, 1, MAX_RESTARTS)  # the command line's cap
        win.optimize.restarts.setValue(r)
        win.sweep.restarts.setValue(r)
    if getattr(args, "optimize", None) is not None:
        win.optimize.n.setValue(whole("optimize", args.optimize, 1, MAX_CAMERAS))
        win.optimize_job.start()
        _wait_for_job(win)
        if win.messages.last_error and win.runner.worker is None and win.results.solved is None:
            raise CamplanError(win.messages.last_error)
    sweep = getattr(args, "sweep", None)
    if sweep and not hit:
        ns = parse_counts(sweep, "--sweep")
        win.sweep.n_from.setValue(min(ns))
        win.sweep.n_to.setValue(max(ns))
        win.sweep_job.start()
        _wait_for_job(win)
        if win.results.swept is None:
            raise CamplanError(win.messages.last_error or "the sweep did not finish")
        if getattr(args, "apply", None) is not None:
            win.sweep_job.apply_n(args.apply)
    elif getattr(args, "apply", None) is not None and not sweep:
        raise CamplanError("--apply N needs --sweep A-B")
    code = 0
    if getattr(args, "save", None):
        win.messages.last_error = None
        if not win.files.save_layout_to(args.save):
            raise CamplanError(win.messages.last_error or f"{args.save}: could not save")
    if getattr(args, "screenshot", None):
        code = write_screenshot(win, args.screenshot, size, None)
    else:
        win.close()
    return code


def write_screenshot(win, path: str, size=(1500, 950), optimize_n=None) -> int:
    """Render ``win`` as it would appear and save it as PNG; optionally optimise first."""
    from PySide6.QtWidgets import QApplication

    win.resize(*size)
    win.show()
    QApplication.processEvents()
    if optimize_n:
        win.optimize.n.setValue(optimize_n)
        win.optimize_job.start()
        _wait_for_job(win)
    for _ in range(3):
        QApplication.processEvents()
    img = win.grab()
    win.close()
    from camplan.gui.images import write_image

    write_image(img, path)
    return 0


#: Qt messages that say nothing to a user (the offscreen platform has no window manager).
