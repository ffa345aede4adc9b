"""The risk of a layout: E''' (Eq. 11), its gradient and the per-point risk map."""

from __future__ import annotations

import numpy as np

from camplan.core.kernels import risk as risk_kernels
from camplan.core.kernels.convention import columns, from_kernel
from camplan.core.model.parameters import MAX_CAMERAS
from camplan.core.model.scenario import Scenario


def _coefficients(sc: Scenario, c: np.ndarray):
    A, B, dA = sc.model.coefficients(c[:, 2])
    return A, B, dA, dA * sc.model.r_R


def evaluate(sc: Scenario, cameras) -> float:
    """E''' in mm of ``cameras`` ((N, 2) or (N, 3) array, mm) in scenario ``sc``."""
    if (
        type(cameras) is np.ndarray
        and cameras.dtype == np.float64
        and cameras.ndim == 2
        and cameras.shape[1] in (2, 3)
        and 1 <= cameras.shape[0] <= MAX_CAMERAS
        and cameras.flags.c_contiguous
    ):
        # the form the solver and scripts give: checked and priced in the kernel's call
        # (what a scenario fixes was prepared with it); a camera that fails the checks
        # is said by cameras_array below
        k = sc.kernel
        v = risk_kernels.risk_value_of(k.xr, k.yr, k.PT, cameras, sc.kernel_model)
        if v == v:
            return v
    c = sc.cameras_array(cameras)
    A, B, _, _ = _coefficients(sc, c)
    return float(
        risk_kernels.risk_value(
            sc.kernel.xr,
            sc.kernel.yr,
            sc.kernel.PT,
            *columns(c)[:2],
            A,
            B,
        )
    )


def value_and_gradient(sc: Scenario, cameras) -> tuple[float, np.ndarray]:
    """E''' and dE'''/d(x, y, z) of every camera, shape (N, 3)."""
    return checked_value_and_gradient(sc, sc.cameras_array(cameras))


def checked_value_and_gradient(sc: Scenario, c: np.ndarray) -> tuple[float, np.ndarray]:
    """As :func:`value_and_gradient` for cameras already checked, (N, 3) (solver loops)."""
    A, B, dA, dB = _coefficients(sc, c)
    v, gx, gy, gz = risk_kernels.risk_value_grad(
        sc.kernel.xr,
        sc.kernel.yr,
        sc.kernel.PT,
        *columns(c)[:2],
        A,
        B,
        dA,
        dB,
    )
    return float(v), np.column_stack([gx, gy, gz])


def risk_map(sc: Scenario, cameras) -> tuple[np.ndarray, np.ndarray]:
    """Per raster point max(0, min_i d_i) in mm and the index of the best camera.

    Both have shape (nx, ny), like the distribution's ``p``.
    """
    c = sc.cameras_array(cameras)
    A, B, _, _ = _coefficients(sc, c)
    d, best = risk_kernels.risk_map(sc.kernel.xr, sc.kernel.yr, *columns(c)[:2], A, B)
    return from_kernel(d, sc.kernel.nx), from_kernel(best, sc.kernel.nx)
