"""Where camplan's caches live (``$XDG_CACHE_HOME/camplan/``, ``~/.cache/camplan/``
without it) and the sample cache's bound (``CAMPLAN_CACHE_MAX_MB``). No numpy: a build
served from :mod:`camplan.core.logs.buildcache` checks the bound as a build does."""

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
    """``$XDG_CACHE_HOME/camplan/NAME`` (``~/.cache/camplan/NAME`` without it)."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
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
    if not math.isfinite(mb):
        raise ParameterError(
            "CAMPLAN_CACHE_MAX_MB",
            f"must be a number of MB (the sample cache's bound), got {raw!r}",
        )
    return max(0, min(int(mb * (1 << 20)), 1 << 62))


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
