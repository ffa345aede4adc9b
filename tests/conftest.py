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
