"""numba's cache folder keyed on the kernels' fingerprint (core/kernels/flags.py): a change
to any kernel module gives another folder, so a kernel that calls one of another module
is never loaded stale; the folder honours NUMBA_CACHE_DIR, is not nested again in a
worker process, and folders of other fingerprints go once they are a week old."""

import os
import shutil
import time
from pathlib import Path

from camplan.core.kernels import flags
from camplan.core.kernels import replay as replay_kernels
from camplan.core.kernels import risk as risk_kernels


def _copy_of_the_kernels(tmp_path) -> Path:
    here = Path(flags.__file__).parent
    copy = tmp_path / "kernels"
    copy.mkdir()
    for f in here.glob("*.py"):
        shutil.copy(f, copy / f.name)
    return copy


def test_the_fingerprint_follows_every_kernel_module(tmp_path):
    copy = _copy_of_the_kernels(tmp_path)
    same = flags.fingerprint(copy)
    assert same == flags.fingerprint() and len(same) == 16
    seen = {same}
    for name in ("views", "risk", "framing", "convention"):  # a callee, a caller's module
        f = copy / f"{name}.py"
        text = f.read_text()
        f.write_text(text + "\n# changed\n")
        seen.add(flags.fingerprint(copy))
        f.write_text(text)
    assert len(seen) == 5 and flags.fingerprint(copy) == same


def test_the_kernels_are_cached_in_the_fingerprints_folder():
    folder = flags.cache_folder()
    assert flags.CACHED and folder is not None and folder.name == flags.fingerprint()
    assert os.environ["NUMBA_CACHE_DIR"] == str(folder)
    for kernel in (risk_kernels.risk_value, replay_kernels.replay_seen):
        assert Path(kernel._cache._cache_path).is_relative_to(folder)


def test_numba_cache_dir_is_honoured_and_week_old_fingerprints_pruned(tmp_path, monkeypatch):
    fp = flags.fingerprint()
    base = tmp_path / "given"
    old, recent, other = base / "0123456789abcdef", base / "fedcba9876543210", base / "mine"
    for d in (old, recent, other):
        d.mkdir(parents=True)
    week = time.time() - flags.STALE_S - 60
    os.utime(old, (week, week))
    os.utime(other, (week, week))
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(base))
    assert flags.cache_folder() == base / fp
    assert not old.exists() and recent.exists() and other.exists()
    # a worker process inherits the folder itself: it is not nested again
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(base / fp))
    assert flags.cache_folder() == base / fp


def test_without_a_writable_folder_the_kernels_are_not_cached(tmp_path, monkeypatch):
    """A folder that cannot be made (a file lies in its way, for root too): no cache,
    and numba compiles at every start."""
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(blocker / "numba"))
    assert flags.cache_folder() is None
