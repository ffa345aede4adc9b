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


@pytest.fixture(autouse=True)
def _collect_windows_in_the_gui_thread(request):
    """After a test with windows (closed by qtbot's teardown, which runs before this
    one's), free what is left of them in this thread: a Qt object left in a cycle and
    freed later by a collection in another thread's job can deadlock (gui/collector.py)."""
    yield
    if "qtbot" in request.fixturenames:
        gc.collect()
