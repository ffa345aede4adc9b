"""Where camplan's caches live (``$XDG_CACHE_HOME/camplan/``, ``~/.cache/camplan/``
without it) and the sample cache's bound (``CAMPLAN_CACHE_MAX_MB``)."""

from __future__ import annotations

import math
import os
from pathlib import Path

from camplan.core.errors import ParameterError

#: The sample cache's bound without ``CAMPLAN_CACHE_MAX_MB``.
DEFAULT_MAX_BYTES = 1 << 30
#: A temporary file this old in a cache folder was left by a process that was killed
#: (a write takes well under a second): it is removed when the cache is next tidied.
STALE_TEMPORARY_NS = 3600 * 10**9


def cache_folder(name: str) -> Path:
    """``$XDG_CACHE_HOME/camplan/NAME`` (``~/.cache/camplan/NAME`` without it, or when it
    is not an absolute path: the XDG Base Directory specification says to ignore a
    relative one, which would put the cache wherever the command was started)."""
    base = os.environ.get("XDG_CACHE_HOME", "")
    if not os.path.isabs(base):
        base = str(Path.home() / ".cache")
    return Path(base) / "camplan" / name


def sample_cache_max_bytes() -> int:
    """The bound from ``CAMPLAN_CACHE_MAX_MB`` (MB; 0 or less: nothing is kept), else
    :data:`DEFAULT_MAX_BYTES`. ParameterError for a value that is not a number."""
    raw = os.environ.get("CAMPLAN_CACHE_MAX_MB", "").strip()
    if not raw:
        return DEFAULT_MAX_BYTES
    try:
        mb = float(raw)
    except ValueError:
        mb = math.nan
    if not math.isfinite(mb) or mb > MAX_CACHE_MB:
        raise ParameterError(
            "CAMPLAN_CACHE_MAX_MB",
            f"must be a number of MB up to {MAX_CACHE_MB:g} (a petabyte; 0 or less: "
            f"nothing is kept), the sample cache's bound; got {raw[:40]!r}",
        )
    return max(0, int(mb * (1 << 20)))


#: The largest ``CAMPLAN_CACHE_MAX_MB`` (MB): a petabyte.
MAX_CACHE_MB = 1e9


def remove_stale_temporaries(folder, pattern: str) -> None:
    """Remove the temporary files matching ``pattern`` in ``folder`` that a killed process
    left (older than :data:`STALE_TEMPORARY_NS`). Never an error."""
    import time

    now = time.time_ns()
    try:
        found = list(Path(folder).glob(pattern))
    except OSError:
        return
    for p in found:
        try:
            if (
                p.is_file()
                and not p.is_symlink()
                and now - p.stat().st_mtime_ns > STALE_TEMPORARY_NS
            ):
                p.unlink()
        except OSError:
            pass
