"""The kernels' calling convention, in one place.

The numba kernels in :mod:`camplan.core.kernels.occlusion` take plain contiguous arrays:

- the raster as its x axis padded to a multiple of :data:`PAD` points (the padding
  repeats the last x, and the padded points carry no probability), and its y axis;
- grids (the distribution, the required-coverage mask) transposed to (ny, nx + pad), so
  that the inner loop runs along x;
- cameras as three contiguous columns x, y, z;
- optics as arrays per camera: the image axes u and v and the optical axis (N, 3), the
  tangents of the half fields of view, a "has a lens" flag and the angle of one pixel.

Grids the kernels return come back in the same (ny, nx + pad) form; :func:`from_kernel`
turns them into the (nx, ny) form of ``Distribution.p``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class RasterInputs:
    """A raster and a probability grid as the kernels take them."""

    xr: np.ndarray  # (nx + pad,) x of the points, padded
    yr: np.ndarray  # (ny,)
    PT: np.ndarray  # (ny, nx + pad) probabilities, zero in the padding
    nx: int  # points along x before padding

    @property
    def pad(self) -> int:
        return self.xr.size - self.nx


#: Raster rows are padded to a multiple of this many points (one unrolled SIMD block).
PAD = 16


def raster_inputs(x: np.ndarray, y: np.ndarray, p: np.ndarray) -> RasterInputs:
    """The kernel form of the raster axes ``x``, ``y`` and the grid ``p`` (nx, ny)."""
    pad = -x.size % PAD
    xr = np.concatenate([x, np.full(pad, x[-1])])
    return RasterInputs(xr, np.ascontiguousarray(y, dtype=np.float64), to_kernel(p, pad), x.size)


def to_kernel(grid: np.ndarray, pad: int) -> np.ndarray:
    """(nx, ny) -> (ny, nx + pad), contiguous, zero (or False) in the padding."""
    return np.ascontiguousarray(np.pad(np.asarray(grid).T, ((0, 0), (0, pad))))


def from_kernel(grid: np.ndarray, nx: int) -> np.ndarray:
    """(ny, nx + pad) -> (nx, ny), a copy without the padding."""
    return grid[:, :nx].T.copy()


def columns(cameras: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The x, y and z columns of (N, 3) cameras, each contiguous."""
    return tuple(np.ascontiguousarray(cameras[:, k], dtype=np.float64) for k in range(3))  # type: ignore[return-value]


def optics_arrays(optics) -> tuple:
    """(U, V, AX, TU, TV, LIM, PIX) for a list of Optic (see the module docstring)."""
    n = len(optics)
    U = np.zeros((n, 3))
    V = np.zeros((n, 3))
    AX = np.zeros((n, 3))
    TU = np.ones(n)
    TV = np.ones(n)
    LIM = np.zeros(n, np.bool_)
    PIX = np.full(n, np.nan)
    for c, o in enumerate(optics):
        U[c], V[c], AX[c] = o.orientation.axes()
        if o.lens is not None:
            TU[c], TV[c] = o.lens.tan_half
            LIM[c] = True
            w, h = o.lens.resolution
            PIX[c] = max(2 * TU[c] / w, 2 * TV[c] / h)
    return U, V, AX, TU, TV, LIM, PIX
