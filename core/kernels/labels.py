"""numba kernel of the coverage holes: the connected components of a raster mask."""

from __future__ import annotations

import numpy as np
from numba import njit

from camplan.core.kernels.flags import FLAGS


@njit(**FLAGS)
def label_components(mask):
    """The 4-connected components of a boolean (nx, ny) ``mask``: (labels (nx, ny) int64,
    -1 off the mask and 0.. in the order of each component's first point in C order,
    count). A depth-first flood fill with an explicit stack: O(nx ny)."""
    nx, ny = mask.shape
    labels = np.full((nx, ny), -1, np.int64)
    stack = np.empty(nx * ny, np.int64)
    count = 0
    for i0 in range(nx):
        for j0 in range(ny):
            if not mask[i0, j0] or labels[i0, j0] >= 0:
                continue
            labels[i0, j0] = count
            top = 0
            stack[0] = i0 * ny + j0
            top = 1
            while top > 0:
                top -= 1
                k = stack[top]
                i = k // ny
                j = k - i * ny
                for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
                    a = i + di
                    b = j + dj
                    if 0 <= a < nx and 0 <= b < ny and mask[a, b] and labels[a, b] < 0:
                        labels[a, b] = count
                        stack[top] = a * ny + b
                        top += 1
            count += 1
    return labels, count
