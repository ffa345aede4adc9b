"""How a layout's cameras are numbered: fixed cameras first as given, then the free ones by
x and y; and the findings renumbered with them.
"""

from __future__ import annotations

import numpy as np

from camplan.core.model.constraints import Finding


def camera_order(cameras, n_fixed):
    """How a layout's cameras are numbered: indices, fixed cameras first as given, then
    the free ones by x, then y."""
    cameras = np.asarray(cameras)
    free = np.arange(n_fixed, len(cameras))
    o = np.lexsort((cameras[free, 1], cameras[free, 0]))
    return np.concatenate([np.arange(n_fixed), free[o]]).astype(int)


def renumber(finding: Finding, remap) -> Finding:
    """A finding of the solve about its cameras, after they were put in the layout's order
    (``remap``: old index -> new, 0-based)."""
    return finding.renumbered(remap)


def canonical_order(cameras: np.ndarray, n_fixed: int) -> np.ndarray:
    """Fixed cameras first as given, then the free ones by x, then y (as SSL-Vision numbers)."""
    free = cameras[n_fixed:]
    order = np.lexsort((free[:, 1], free[:, 0]))
    return np.vstack([cameras[:n_fixed], free[order]])
