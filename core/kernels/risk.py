"""numba kernels of the risk model (Eqs. 3-11). Call them through camplan.core.vision.risk.

Layout of the inputs, chosen so that the innermost loop runs over contiguous
memory and vectorises:

- ``xr`` (nx,), ``yr`` (ny,): raster cell centres; ``nx`` may be padded to a
  multiple of :data:`PAD` with copies of the last x and zero weight;
- ``PT`` (ny, nx): the robot distribution, *transposed*, C-contiguous;
- ``cx``, ``cy`` (n,): camera positions; ``A``, ``B`` (n,): d = A u_R + B per
  camera (see :meth:`camplan.core.model.parameters.Model.coefficients`); ``dA``, ``dB``:
  their derivatives with respect to the camera height.

Squared horizontal distances separate into an x part and a y part, so each
camera costs one add and one compare per raster point. They and their square
roots are held in float32 (relative error below 1e-7: d is off by less than
1e-4 mm anywhere in a hall), which doubles the SIMD width of the hot loops;
d itself and every sum are float64. When every camera hangs at the same
height, d is the same increasing function of u_R for all of them, so the
nearest camera decides min_i d_i (Eq. 10) and one square root per point
suffices.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from camplan.core.kernels.convention import FAR, R_B, R_R, Z_C, Z_MAX, Z_R
from camplan.core.kernels.flags import EXACT_FLAGS, FLAGS


@njit(**FLAGS)
def _squares(xr, yr, cx, cy):
    n = cx.size
    dx2 = np.empty((n, xr.size), np.float32)
    dy2 = np.empty((n, yr.size), np.float32)
    for c in range(n):
        for i in range(xr.size):
            t = xr[i] - cx[c]
            dx2[c, i] = t * t
        for j in range(yr.size):
            t = yr[j] - cy[c]
            dy2[c, j] = t * t
    return dx2, dy2


@njit(**FLAGS)
def _same_height(A, B):
    for c in range(1, A.size):
        if A[c] != A[0] or B[c] != B[0]:
            return False
    return True


@njit(**FLAGS)
def _nearest_row(dx2, dy2, j, m0, m1):
    """The squared distance to the nearest camera of each raster point of row j, left in
    m0 or m1 (nx,): returns which (0 or 1).

    Two cameras a pass, each pass writing the minimum so far into the other of m0, m1
    than the one it reads. (Written back in place, ``m[i] = s if s < m[i] else m[i]``
    is compiled to a masked store, which AMD's Zen cores run several times slower than
    this plain minimum and store: 0.75 against 0.14 ns per camera-point pair. Returning
    the index rather than the array, and this loop's form, are measured choices too.)"""
    n, nx = dx2.shape
    d0 = dy2[0, j]
    if n >= 2:
        d1 = dy2[1, j]
        for i in range(nx):
            s0 = dx2[0, i] + d0
            s1 = dx2[1, i] + d1
            m0[i] = s1 if s1 < s0 else s0
        c = 2
    else:
        for i in range(nx):
            m0[i] = dx2[0, i] + d0
        c = 1
    cur = 0
    while c < n:
        src = m0 if cur == 0 else m1
        dst = m1 if cur == 0 else m0
        if c + 1 < n:
            da = dy2[c, j]
            db = dy2[c + 1, j]
            for i in range(nx):
                sa = dx2[c, i] + da
                sb = dx2[c + 1, i] + db
                t = sb if sb < sa else sa
                p = src[i]
                dst[i] = t if t < p else p
            c += 2
        else:
            da = dy2[c, j]
            for i in range(nx):
                sa = dx2[c, i] + da
                p = src[i]
                dst[i] = sa if sa < p else p
            c += 1
        cur = 1 - cur
    return cur


@njit(**FLAGS)
def _nearest_row_arg(dx2, dy2, j, m0, m1, a0, a1):
    """As :func:`_nearest_row` one camera a pass, with the nearest camera of each point
    (the first of equal ones) beside it: m0, a0 or m1, a1 hold the result; returns which
    (0 or 1). The cameras are int32, the width of the float32 distances, so that one
    comparison selects both (int64 made it 1.6x slower)."""
    n, nx = dx2.shape
    d0 = dy2[0, j]
    for i in range(nx):
        m0[i] = dx2[0, i] + d0
        a0[i] = 0
    c = 1
    cur = 0
    while c < n:
        dc = dy2[c, j]
        cc = np.int32(c)
        if cur == 0:
            for i in range(nx):
                s = dx2[c, i] + dc
                p = m0[i]
                closer = s < p
                m1[i] = s if closer else p
                a1[i] = cc if closer else a0[i]
        else:
            for i in range(nx):
                s = dx2[c, i] + dc
                p = m1[i]
                closer = s < p
                m0[i] = s if closer else p
                a0[i] = cc if closer else a1[i]
        cur = 1 - cur
        c += 1
    return cur


@njit(**FLAGS)
def _best_row(dx2, dy2, j, A, B, dmin, umin, am):
    """Cameras at different heights: dmin[i] = min_c d_c (unclamped), u of that camera, and c."""
    n, nx = dx2.shape
    for i in range(nx):
        u = np.sqrt(np.float64(dx2[0, i] + dy2[0, j]))
        dmin[i] = A[0] * u + B[0]
        umin[i] = u
        am[i] = 0
    for c in range(1, n):
        dc = dy2[c, j]
        a = A[c]
        b = B[c]
        for i in range(nx):
            u = np.sqrt(np.float64(dx2[c, i] + dc))
            d = a * u + b
            if d < dmin[i]:
                dmin[i] = d
                umin[i] = u
                am[i] = c


@njit(**FLAGS)
def _d_row(dx2, dy2, j, A, B, same, rows, d, u, am):
    """Per point of row j: d = min_i d_i (unclamped), u of the best camera, and that
    camera (into d, u, am); ``rows``: scratch (m0, m1, a0, a1) of
    :func:`_nearest_row_arg`."""
    if same:
        m0, m1, a0, a1 = rows
        k = _nearest_row_arg(dx2, dy2, j, m0, m1, a0, a1)
        m = m0 if k == 0 else m1
        best = a0 if k == 0 else a1
        a = A[0]
        b = B[0]
        for i in range(d.size):
            ui = np.float64(np.sqrt(m[i]))
            u[i] = ui
            d[i] = a * ui + b
            am[i] = best[i]
    else:
        _best_row(dx2, dy2, j, A, B, d, u, am)


@njit(**FLAGS)
def _arg_rows(nx):
    """The scratch rows of :func:`_nearest_row_arg` for rows of nx points."""
    return (np.empty(nx, np.float32), np.empty(nx, np.float32), np.empty(nx, np.int32),
            np.empty(nx, np.int32))  # fmt: skip


@njit(**FLAGS)
def risk_value(xr, yr, PT, cx, cy, A, B):
    """E''' = sum_p P(p) max(0, min_i d_i(p))  (Eq. 11)."""
    dx2, dy2 = _squares(xr, yr, cx, cy)
    if _same_height(A, B):
        return _risk_value_same(dx2, dy2, PT, A[0], B[0])
    return _risk_value_mixed(dx2, dy2, PT, A, B)


@njit(**FLAGS)
def _risk_value_same(dx2, dy2, PT, a, b):
    """:func:`risk_value` of cameras at one height (one a, b): the nearest camera of each
    point is the one whose d is smallest, so only squared distances are compared, and
    one square root is taken per point."""
    nx = dx2.shape[1]
    m0 = np.empty(nx, np.float32)
    m1 = np.empty(nx, np.float32)
    total = 0.0
    for j in range(dy2.shape[1]):
        m = m0 if _nearest_row(dx2, dy2, j, m0, m1) == 0 else m1
        pj = PT[j]
        row = 0.0
        for i in range(nx):
            d = a * np.float64(np.sqrt(m[i])) + b
            d = d if d > 0.0 else 0.0
            row += d * pj[i]
        total += row
    return total


@njit(**FLAGS)
def _risk_value_mixed(dx2, dy2, PT, A, B):
    """:func:`risk_value` of cameras at different heights: d of every camera compared."""
    nx = dx2.shape[1]
    d = np.empty(nx)
    u = np.empty(nx)
    am = np.empty(nx, np.int64)
    total = 0.0
    for j in range(dy2.shape[1]):
        _best_row(dx2, dy2, j, A, B, d, u, am)
        pj = PT[j]
        row = 0.0
        for i in range(nx):
            di = d[i] if d[i] > 0.0 else 0.0
            row += di * pj[i]
        total += row
    return total


@njit(**EXACT_FLAGS)
def _checked_columns(cams, model):
    """(ok, x, y, A, B) of cameras (N, 2) or (N, 3) mm as a public call gives them: the
    default height where none is given, and the shadow coefficients of each camera's
    height, as :meth:`~camplan.core.model.parameters.Model.coefficients` makes them
    (compiled without fastmath, so the same bits). ``ok`` False: a camera is not finite,
    not above the robots, higher than the model allows or absurdly far (the caller says
    which, in Python)."""
    n = cams.shape[0]
    cx = np.empty(n)
    cy = np.empty(n)
    A = np.empty(n)
    B = np.empty(n)
    z_R, far = model[Z_R], model[FAR]
    for c in range(n):
        x = cams[c, 0]
        y = cams[c, 1]
        z = cams[c, 2] if cams.shape[1] == 3 else model[Z_C]
        if not (abs(x) <= far and abs(y) <= far and z > z_R and z <= model[Z_MAX]
                and z <= far):  # fmt: skip
            return False, cx, cy, A, B
        cx[c] = x
        cy[c] = y
        a = (z_R - 2 * model[R_B]) / (z - z_R)
        A[c] = a
        B[c] = a * model[R_R] - model[R_B]
    return True, cx, cy, A, B


@njit(**FLAGS)
def risk_value_of(xr, yr, PT, cams, model):
    """:func:`risk_value` of cameras (N, 2) or (N, 3) as given, checked and priced here
    (:func:`_checked_columns`, ``model`` of :func:`.convention.model_inputs`); NaN when
    a camera fails the checks."""
    ok, cx, cy, A, B = _checked_columns(cams, model)
    if not ok:
        return np.nan
    return risk_value(xr, yr, PT, cx, cy, A, B)


@njit(**FLAGS)
def risk_value_grad(xr, yr, PT, cx, cy, A, B, dA, dB):
    """E''' and its gradient with respect to every camera's x, y and z.

    Only raster points whose best camera is i and whose d is positive
    contribute to camera i's gradient. Per row, each camera's sums are taken
    with a mask over the whole row (vectorises) rather than by scattering.
    """
    dx2, dy2 = _squares(xr, yr, cx, cy)
    n = cx.size
    nx = xr.size
    # Per camera c, over the points it is best for and where d > 0 (weight w = P):
    # S_k = sum w / u, S_kx = sum w x / u, S_ky = sum w y / u (the gradient of u is
    # (c - p) / u), S_wu = sum w u, S_w = sum w (for dd/dz = dA u + dB).
    S_k = np.zeros(n)
    S_kx = np.zeros(n)
    S_ky = np.zeros(n)
    S_wu = np.zeros(n)
    S_w = np.zeros(n)
    rows = _arg_rows(nx)
    d = np.empty(nx)
    u = np.empty(nx)
    am = np.empty(nx, np.int64)
    same = _same_height(A, B)
    total = 0.0
    for j in range(yr.size):
        _d_row(dx2, dy2, j, A, B, same, rows, d, u, am)
        pj = PT[j]
        y = yr[j]
        for i in range(nx):
            di = d[i]
            if di > 0.0:
                wi = pj[i]
                total += wi * di
                c = am[i]
                ui = u[i]
                if ui > 0.0:
                    ki = wi / ui
                    S_k[c] += ki
                    S_kx[c] += ki * xr[i]
                    S_ky[c] += ki * y
                S_wu[c] += wi * ui
                S_w[c] += wi
    gx = A * (cx * S_k - S_kx)
    gy = A * (cy * S_k - S_ky)
    gz = dA * S_wu + dB * S_w
    return total, gx, gy, gz


@njit(**FLAGS)
def risk_map(xr, yr, cx, cy, A, B):
    """Per raster point: max(0, min_i d_i) and the index of the best camera, shape (ny, nx)."""
    dx2, dy2 = _squares(xr, yr, cx, cy)
    nx = xr.size
    ny = yr.size
    out = np.empty((ny, nx))
    best = np.empty((ny, nx), np.int64)
    rows = _arg_rows(nx)
    d = np.empty(nx)
    u = np.empty(nx)
    am = np.empty(nx, np.int64)
    same = _same_height(A, B)
    for j in range(ny):
        _d_row(dx2, dy2, j, A, B, same, rows, d, u, am)
        for i in range(nx):
            out[j, i] = d[i] if d[i] > 0.0 else 0.0
            best[j, i] = am[i]
    return out, best
