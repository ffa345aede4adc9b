"""ssl-vision's cameras on a field: which camera it calls 0, 1, ... and the tile of the
field each one is calibrated on.

ssl-vision splits the field (the playing area, line to line) into equal rectangles, one
per camera, for 1, 2, 4, 6 and 8 cameras: 1 x 1, 2 x 1, 2 x 2, 3 x 2 and 4 x 2 (the
first number along the field's length, x). Camera id ``i`` lies in column ``i // ny``
and row ``i % ny``, counted from -x and from -y; its initial calibration's four control
points are its tile's corners. So with two cameras 0 is the -x half and 1 the +x half;
with four, 0 is (-x, -y), 1 (-x, +y), 2 (+x, -y) and 3 (+x, +y).

A plan's cameras get the ids that let each see as much of its own tile as it can
(:func:`assign`): every assignment is tried (at most 8! = 40320), the one whose least
seen tile is seen most wins, then the one that sees most in all.
"""

from __future__ import annotations

import functools
import itertools
from dataclasses import dataclass

import numpy as np

#: Cameras per field ssl-vision splits the field for: (columns along x, rows along y).
GRIDS: dict[int, tuple[int, int]] = {1: (1, 1), 2: (2, 1), 4: (2, 2), 6: (3, 2), 8: (4, 2)}


def supported(n: int) -> bool:
    """Whether ssl-vision can split a field among ``n`` cameras."""
    return int(n) in GRIDS


def unsupported_words(n: int) -> str:
    """Why a plan of ``n`` cameras has no ssl-vision ids, in words ("" when it has)."""
    if supported(n):
        return ""
    counts = ", ".join(str(k) for k in GRIDS)
    return (f"ssl-vision splits a field among {counts} cameras only: a plan of {n} has no "
            "ssl-vision ids or tiles (its cameras are calibrated on no tile of their "
            "own)")  # fmt: skip


@dataclass(frozen=True)
class Tile:
    """The part of the field ssl-vision calibrates camera ``camera_id`` on (mm)."""

    camera_id: int
    x1: float
    y1: float
    x2: float
    y2: float

    @property
    def rect(self) -> list[float]:
        return [self.x1, self.y1, self.x2, self.y2]

    @property
    def corners(self) -> list[tuple[float, float]]:
        """The four control points of the initial calibration: the tile's corners, in
        the order (x1, y1), (x1, y2), (x2, y2), (x2, y1)."""
        return [(self.x1, self.y1), (self.x1, self.y2), (self.x2, self.y2), (self.x2, self.y1)]

    def contains(self, x, y) -> np.ndarray:
        x, y = np.asarray(x), np.asarray(y)
        return (x >= self.x1) & (x <= self.x2) & (y >= self.y1) & (y <= self.y2)


def tiles(n: int, length: float, width: float) -> list[Tile]:
    """The tiles of ``n`` cameras on a playing area ``length`` x ``width`` (mm), by
    camera id; [] when ssl-vision cannot split the field for ``n``."""
    if not supported(n):
        return []
    nx, ny = GRIDS[int(n)]
    out = []
    for i in range(int(n)):
        xi, yi = i // ny, i % ny
        x1 = -length / 2 + xi * length / nx
        y1 = -width / 2 + yi * width / ny
        out.append(Tile(i, x1, y1, x1 + length / nx, y1 + width / ny))
    return out


def tile_samples(tile: Tile, step: float = 100.0) -> np.ndarray:
    """Points (M, 2) over ``tile``, ``step`` mm apart or closer (its edges included)."""
    nxp = max(2, int(np.ceil((tile.x2 - tile.x1) / step)) + 1)
    nyp = max(2, int(np.ceil((tile.y2 - tile.y1) / step)) + 1)
    X, Y = np.meshgrid(np.linspace(tile.x1, tile.x2, nxp), np.linspace(tile.y1, tile.y2, nyp))
    return np.column_stack([X.ravel(), Y.ravel()])


@functools.lru_cache(maxsize=16)
def _permutations(m: int, n: int) -> np.ndarray:
    """Every ordered choice of n of m tiles (P, n)."""
    return np.array(list(itertools.permutations(range(m), n)), dtype=np.int64).reshape(-1, n)


def assign(seen: np.ndarray, far: np.ndarray | None = None) -> list:
    """The tile of each camera: ``seen[c, t]`` is the share of tile t camera c sees (at
    most as many cameras as tiles are given tiles; the rest None). The assignment whose
    least seen own tile is seen most, then the most seen in all, then (``far[c, t]``: how
    far camera c looks from tile t's centre) the one that looks nearest its tiles'
    centres in all, then the first in the order of the cameras (so the same plan gives
    the same ids)."""
    seen = np.asarray(seen, float)
    n, m = seen.shape
    if n == 0:
        return []
    if n > m:  # more cameras than tiles: the first m get tiles
        got = assign(seen[:m], None if far is None else np.asarray(far)[:m])
        return got + [None] * (n - m)
    perms = _permutations(m, n)
    rows = np.arange(n)
    own = seen[rows, perms]  # (P, n)
    keys = [np.round(own.min(axis=1), 9), np.round(own.sum(axis=1), 9)]
    if far is not None:
        keys.append(-np.round(np.asarray(far, float)[rows, perms].sum(axis=1), 3))
    # the best by the keys in turn; among equals, the first permutation
    order = np.lexsort([np.arange(len(perms))] + [-k for k in reversed(keys)])
    return [int(v) for v in perms[order[0]]]
