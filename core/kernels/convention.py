"""The kernels' calling convention, in one place.

The numba kernels in the kernel modules of :mod:`camplan.core.kernels` take plain contiguous arrays:

- the raster as its x axis padded to a multiple of :data:`PAD` points (the padding
  repeats the last x, and the padded points carry no probability), and its y axis;
- grids (the distribution, the required-coverage mask) transposed to (ny, nx + pad), so
  that the inner loop runs along x;
- cameras as their three contiguous columns, a :class:`Columns` (x, y, z);
- optics as a :class:`Views`: arrays per camera of the image axes u and v and the
  optical axis (N, 3), the tangents of the half fields of view, a "has a lens" flag and
  the angle of one pixel;
- the shadow coefficients of :meth:`camplan.core.model.parameters.Model.coefficients` as
  a :class:`Shadows` (d = A u + B per camera, and their derivatives by its height);
- the coverage requirement as a :class:`Coverage` (the hole weight of every point, the
  overlap k and the hole penalty's two prices);
- the robots a replay checks as a :class:`Robots`; :meth:`Robots.absent` is "no robot in
  the way" (the view test alone), said so, not a count of zero passed in by hand.

These are named tuples, which numba passes to a kernel as they are: a kernel reads
``views.TU``, not the fifteenth positional argument.

Grids the kernels return come back in the same (ny, nx + pad) form; :func:`from_kernel`
turns them into the (nx, ny) form of ``Distribution.p``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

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


#: Where each of the occlusion model's numbers lies in :func:`model_inputs`' array.
Z_C, Z_R, R_R, R_B, Z_MAX, FAR = range(6)


def model_inputs(model, z_max: float, far: float) -> np.ndarray:
    """The occlusion model as the public kernels take it, made once per scenario: the
    default camera height z_C, the robot's height z_R and radius r_R, the ball's radius
    r_B (indices :data:`Z_C` ...), and the checks a camera must pass: at most ``z_max``
    high, no coordinate beyond ``far``. (An array, not a named tuple: numba reads an
    array's type at each call in a fraction of the time a tuple's takes, which is most
    of a public call to E''' of a few cameras.)"""
    return np.array([model.camera_height, model.z_R, model.r_R, model.r_B, z_max, far],
                    dtype=np.float64)  # fmt: skip


def to_kernel(grid: np.ndarray, pad: int) -> np.ndarray:
    """(nx, ny) -> (ny, nx + pad), contiguous, zero (or False) in the padding."""
    return np.ascontiguousarray(np.pad(np.asarray(grid).T, ((0, 0), (0, pad))))


def from_kernel(grid: np.ndarray, nx: int) -> np.ndarray:
    """(ny, nx + pad) -> (nx, ny), a copy without the padding."""
    return grid[:, :nx].T.copy()


class Columns(NamedTuple):
    """Cameras as the kernels take them: their x, y and z, each (N,) contiguous (mm)."""

    x: np.ndarray
    y: np.ndarray
    z: np.ndarray


class Views(NamedTuple):
    """Optics as the kernels take them, per camera: the image axes ``U``, ``V`` and the
    optical axis ``AX`` (N, 3), the tangents ``TU``, ``TV`` of the half fields of view
    (N,), ``LIM`` whether it has a lens (a limited view), ``PIX`` the angle of one
    pixel (1 / the focal length in pixels; NaN without a lens) and ``K`` the lens'
    radial distortion, ssl-vision's k (0: none; see :func:`.views._rho`)."""

    U: np.ndarray
    V: np.ndarray
    AX: np.ndarray
    TU: np.ndarray
    TV: np.ndarray
    LIM: np.ndarray
    PIX: np.ndarray
    K: np.ndarray


class Shadows(NamedTuple):
    """The occlusion length per camera, d = A u + B for a robot at horizontal distance u
    (Eqs. 3-8), and the derivatives ``dA``, ``dB`` of A and B by the camera's height."""

    A: np.ndarray
    B: np.ndarray
    dA: np.ndarray
    dB: np.ndarray


class Coverage(NamedTuple):
    """The coverage requirement as the kernels price it: ``RW`` (ny, nx + pad) the hole
    weight of every point (its share of the raster inside the required area, else 0),
    ``k`` the cameras each required point needs, ``hole`` the price of a missing camera
    at a point and ``lam`` the price per mm the point lies outside the nearest view."""

    RW: np.ndarray
    k: int
    hole: float
    lam: float


class Robots(NamedTuple):
    """The robots of a replay: ``xyz`` (S, R, 5) x, y, height (NaN: the team's,
    ``h_team[colour]``), orientation and colour, of which the first ``present[s]`` are
    there at sample s; ``r_R`` their radius and ``front`` the distance of their flat
    front from the centre (mm)."""

    xyz: np.ndarray
    present: np.ndarray
    r_R: float
    front: float
    h_team: np.ndarray

    @classmethod
    def absent(cls, samples: int) -> Robots:
        """No robot anywhere: a replay with these tests the cameras' views alone."""
        return cls(np.zeros((samples, 0, 5)), np.zeros(samples, np.int64), 0.0, 0.0,
                   np.zeros(2))  # fmt: skip


def columns(cameras: np.ndarray) -> Columns:
    """The x, y and z columns of (N, 3) cameras, each contiguous."""
    return Columns(*(np.ascontiguousarray(cameras[:, k], dtype=np.float64) for k in range(3)))


def optics_arrays(optics) -> Views:
    """The :class:`Views` of a list of Optic (see the module docstring)."""
    n = len(optics)
    U = np.zeros((n, 3))
    V = np.zeros((n, 3))
    AX = np.zeros((n, 3))
    TU = np.ones(n)
    TV = np.ones(n)
    LIM = np.zeros(n, np.bool_)
    PIX = np.full(n, np.nan)
    K = np.zeros(n)
    for c, o in enumerate(optics):
        U[c], V[c], AX[c] = o.orientation.axes()
        if o.lens is not None:
            TU[c], TV[c] = o.lens.tan_half
            LIM[c] = True
            w, h = o.lens.resolution
            PIX[c] = max(2 * TU[c] / w, 2 * TV[c] / h)
            K[c] = o.lens.distortion
    return Views(U, V, AX, TU, TV, LIM, PIX, K)
