import atexit
import os
import shutil
import tempfile

# GUI tests run without a display.
os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

# The sample cache of the tests (and of the processes they start) is their own, never
# the user's ~/.cache; removed when the tests end.
_CACHE = tempfile.mkdtemp(prefix="camplan-test-cache-")
os.environ["XDG_CACHE_HOME"] = _CACHE
atexit.register(shutil.rmtree, _CACHE, True)


import gc  # noqa: E402

import pytest  # noqa: E402

import camplan.core.system as _camplan_io  # noqa: E402

# The tests write their logs a moment before they read them: in this process a file's
# identity is trusted at once (camplan keeps nothing by it for SETTLE_NS after a write,
# 3 s; tests/test_samplecache.py tests that with the real value).
_camplan_io.SETTLE_NS = 0


@pytest.fixture(autouse=True)
def _collect_windows_in_the_gui_thread(request):
    """After a test with windows (closed by qtbot's teardown, which runs before this
    one's), free what is left of them in this thread: a Qt object left in a cycle and
    freed later by a collection in another thread's job can deadlock (gui/collector.py)."""
    yield
    if "qtbot" in request.fixturenames:
        gc.collect()


def pytest_addoption(parser):
    parser.addoption(
        "--slow",
        action="store_true",
        help="run the slow tests too (marked slow: whole commands, windows, fuzzing); "
        "the README's test command and CI do",
    )


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "slow: a test of whole commands, windows or campaigns (run with --slow)"
    )
    # A fatal error (a crash in native code) writes every thread's stack to this file
    # instead of the terminal: CAMPLAN_FAULT_LOG=path pytest ... (issue 27's hunt).
    path = os.environ.get("CAMPLAN_FAULT_LOG")
    if path:
        import faulthandler

        config._camplan_fault_log = open(path, "a")  # noqa: SIM115  (open for the run)
        faulthandler.enable(config._camplan_fault_log, all_threads=True)


def pytest_collection_modifyitems(config, items):
    if config.getoption("--slow") or config.getoption("-m"):
        return
    slow = [i for i in items if i.get_closest_marker("slow")]
    if slow:
        config.hook.pytest_deselected(items=slow)
        items[:] = [i for i in items if not i.get_closest_marker("slow")]


def pytest_report_header(config):
    if not (config.getoption("--slow") or config.getoption("-m")):
        return "slow tests left out (give --slow to run them too, as CI does)"
    return None


# -- the window, as the window tests open it --------------------------------------------------
@pytest.fixture
def window_settings(tmp_path):
    from PySide6.QtCore import QSettings

    return QSettings(str(tmp_path / "settings.ini"), QSettings.Format.IniFormat)


@pytest.fixture
def window(qtbot, window_settings):
    """camplan's window at 1280 x 720, shown, on settings of its own, answering its
    questions by script; its worker stopped at the end."""
    from camplan.gui.app import make_window
    from camplan.gui.window import ScriptedPrompts

    w = make_window(None, window_settings)
    w.messages.prompts = ScriptedPrompts()
    qtbot.addWidget(w)
    w.resize(1280, 720)
    w.show()
    yield w
    if w.runner.worker is not None:
        w.runner.worker.stop_and_wait()


@pytest.fixture
def settings(window_settings):
    """The window tests' settings file (the same as ``window_settings``)."""
    return window_settings


@pytest.fixture
def win(qtbot, settings):
    """camplan's window on the paper's case (fast: no lenses, a 50 mm raster), shown at
    1300 x 850 on settings of its own, answering its questions by script."""
    from camplan.gui.app import make_window
    from camplan.gui.window import ScriptedPrompts

    w = make_window(None, settings)
    w.messages.prompts = ScriptedPrompts()
    assert w.files.new_from_template("paper-f180-2006")
    qtbot.addWidget(w)
    w.resize(1300, 850)
    w.show()
    yield w
    if w.runner.worker is not None:
        w.runner.worker.stop_and_wait()


@pytest.fixture
def div_a_plan(tmp_path):
    """A 4-camera Division A plan of the command line: a catalogue lens, two trusses and
    a forbidden zone (``tests.guikit.DIV_A_ARGS``)."""
    from camplan.core.cli import main
    from tests.guikit import DIV_A_ARGS

    path = tmp_path / "plan.json"
    assert main(["optimize", "--cameras", "4", *DIV_A_ARGS, "--out", str(path)]) == 0
    return path
