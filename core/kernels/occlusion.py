"""numba kernels of the risk model (Eqs. 3-11). Private: call them through camplan.core.vision.risk.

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

from typing import Any

import numpy as np
from numba import njit

from camplan.core.kernels.convention import (
    FAR,
    PAD,  # noqa: F401  (the kernels' row padding)
    R_B,
    R_R,
    Z_C,
    Z_MAX,
    Z_R,
)

#: The one place where the kernels' compiler flags are set. nogil: the GUI calls
#: these from a worker thread; cache: the second start does not compile again.
FLAGS: dict[str, Any] = {
    "cache": True,
    "nogil": True,
    # fastmath without "nnan" and "ninf": the kernels use inf sentinels and NaN fills, which
    # those two would let the compiler assume away.
    "fastmath": {"nsz", "arcp", "contract", "afn", "reassoc"},
    "error_model": "numpy",
    "boundscheck": False,
}
#: The point test of a view (and what is computed alongside it) is compiled without
#: fastmath: it must give the same bit wherever it is used (a point exactly on a view's
#: edge), and fastmath lets each caller fuse and reorder it differently.
EXACT_FLAGS: dict[str, Any] = {**FLAGS, "fastmath": False}
#: The kernels that loop over rows or chunks of samples (once numba ``prange`` regions) are
#: serial too: each call runs on the thread that makes it. camplan's parallel work is
#: coarse (whole restarts of a solve, layouts of a ranking, draws of a tolerance study and
#: cameras' limits: see core/pool.py), because a parallel region per kernel call
#: waits for every one of its threads to be scheduled, and on a busy machine that cost
#: more than the work (2-2.7x one thread with two busy processes on two cores).
#: Serial kernels are nogil and keep no state, so any number of threads may call them at
#: once (numba's workqueue threading layer, which must not be entered twice at once, is
#: never used).
PARALLEL_FLAGS: dict[str, Any] = dict(FLAGS)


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


# -- cameras with limited views ------------------------------------------------------------
# Per camera c: its position (cx, cy, cz), world axes U[c] (image width), V[c] (image
# height), AX[c] (optical axis), tangents of the half angles TU[c], TV[c], and whether it
# has a lens at all (LIM[c]; a camera without one sees everything, as in the paper).
# A raster point p is seen by camera c when the point (x, y, h) lies inside its view, and
# a camera counts in min_i d_i (Eq. 10) only at points it sees. A point no camera sees is
# a coverage hole; in the solver's objective a required point (RW > 0, RW its share of the
# required area's weight, never P_R: a point where no robot stood must be seen too) seen by
# fewer than k cameras costs RW * hole per missing camera plus RW * lam * g_c(p) of the
# nearest cameras that do not see it, where g_c is how far outside camera c's view p lies
# (for a straight-down camera, the distance in mm on the plane z = h beyond the
# footprint's nearer edge line), so that the gradient pulls the nearest camera over the
# hole.
# OUTSIDE is g for a point behind a camera (it can never see it; no gradient).
OUTSIDE = 1.0e6


@njit(**EXACT_FLAGS)
def _camera_frame(x, y, h, c, cx, cy, cz, U, V, AX):
    """(nu, nv, depth): the point (x, y, h) in camera c's frame, along its image's width
    and height and along its optical axis (mm). The one view test of the kernels is made
    of it: the camera sees the point when depth > 0 and |nu| <= TU depth and
    |nv| <= TV depth (:func:`_image` divides by the depth; the replay's kernel multiplies
    the tangents instead, which vectorises)."""
    wx = x - cx[c]
    wy = y - cy[c]
    wz = h - cz[c]
    depth = wx * AX[c, 0] + wy * AX[c, 1] + wz * AX[c, 2]
    nu = wx * U[c, 0] + wy * U[c, 1] + wz * U[c, 2]
    nv = wx * V[c, 0] + wy * V[c, 1] + wz * V[c, 2]
    return nu, nv, depth


@njit(**EXACT_FLAGS)
def _image(x, y, h, c, cx, cy, cz, U, V, AX):
    """(xu, xv, depth): where (x, y, h) lies in camera c's image (the tangents of its
    angles off the optical axis, along the image's width and height) and how far in
    front of the camera; xu, xv are 0 for a point behind it (depth <= 0). Every point
    test of the raster kernels (:func:`_image_s`, :func:`_view`, :func:`_sees`,
    :func:`_outside`) is made of it."""
    nu, nv, depth = _camera_frame(x, y, h, c, cx, cy, cz, U, V, AX)
    if depth <= 0.0:
        return 0.0, 0.0, depth
    return nu / depth, nv / depth, depth


@njit(**EXACT_FLAGS)
def _rho_of(r, k):
    """(rho, drho): rho = r_d / r_u for a point r = r_u off the optical axis (in focal
    lengths: the tangent of its angle) through ssl-vision's radial distortion k, where
    r_u = r_d (1 + k r_d^2), and its derivative by r. k 0 (no distortion) or r 0: (1, 0).
    r_d is the root of k r_d^3 + r_d - r = 0 (for k > 0 the one real root, which
    ssl-vision's radialDistortion gives in closed form; for k < 0 the branch through 0),
    by Newton. For k < 0 the model folds back at r_d = 1 / sqrt(-3 k): a point beyond
    r = 2 / (3 sqrt(-3 k)) has no image point, and rho is inf there."""
    if k == 0.0 or r == 0.0:
        return 1.0, 0.0
    if k < 0.0 and r >= 2.0 / (3.0 * np.sqrt(-3.0 * k)):
        return np.inf, 0.0
    p = k * r * r
    # r_d / r = x with x = 1 - p x^3: its series 1 - p + 3 p^2 - 12 p^3 to start where p
    # is small (within 55 p^4), else r / (1 + p) for k > 0 (below the root: Newton
    # overshoots once, then falls to it) and r for k < 0 (below it: monotone); then
    # Newton to the last bit (two steps for a small p)
    if abs(p) < 0.1:
        rd = r * (1.0 - p * (1.0 - p * (3.0 - 12.0 * p)))
    else:
        rd = r / (1.0 + p) if k > 0.0 else r
    for _ in range(80):
        d = 3.0 * k * rd * rd + 1.0
        step = (k * rd * rd * rd + rd - r) / d
        rd -= step
        if abs(step) <= 1e-15 * max(1.0, rd):
            break
    # drho/dr = (dr_d/dr - rho) / r with dr_d/dr = 1 / (1 + 3 k r_d^2) and rho = 1 / (1 +
    # k r_d^2), written without the difference of two numbers near 1
    q = k * rd * rd
    return rd / r, -2.0 * q / (r * (1.0 + 3.0 * q) * (1.0 + q))


@njit(**EXACT_FLAGS)
def _rho_cap(tu, tv, k):
    """(r_max, rho_max): the largest undistorted radius of any point of an image of
    half-angle tangents ``tu``, ``tv`` through distortion k (its corners', r_d^2 = tu^2 +
    tv^2, or the fold's for a k < 0 that folds before them), and rho there."""
    q = k * (tu * tu + tv * tv)
    if k < 0.0 and 1.0 + 3.0 * q <= 0.0:
        return 2.0 / (3.0 * np.sqrt(-3.0 * k)), 1.5
    return np.sqrt(tu * tu + tv * tv) * (1.0 + q), 1.0 / (1.0 + q)


@njit(**EXACT_FLAGS)
def _rho_in(r, tu, tv, k):
    """(rho, drho) of :func:`_rho_of` for a camera whose image has half-angle tangents
    ``tu``, ``tv``: beyond the largest undistorted radius of any of its image points
    (:func:`_rho_cap`) rho is held at its value there (such a point is outside the image
    whatever rho is, and stays so: its s is above 1), which keeps the outside-distance of
    far points finite and cheap."""
    if k == 0.0:
        return 1.0, 0.0
    r_max, rho_max = _rho_cap(tu, tv, k)
    if r >= r_max:
        return rho_max, 0.0
    return _rho_of(r, k)


@njit(**EXACT_FLAGS)
def rho_many(r, tu, tv, k):
    """(rho, drho) of :func:`_rho_in` for each of the radii ``r`` (1-D)."""
    rho = np.empty(r.size)
    drho = np.empty(r.size)
    for i in range(r.size):
        rho[i], drho[i] = _rho_in(r[i], tu, tv, k)
    return rho, drho


@njit(**EXACT_FLAGS)
def _rho(xu, xv, tu, tv, k):
    """rho of :func:`_rho_in` at the undistorted image point (xu, xv): the distorted image
    point is rho (xu, xv)."""
    if k == 0.0:
        return 1.0
    return _rho_in(np.sqrt(xu * xu + xv * xv), tu, tv, k)[0]


@njit(**EXACT_FLAGS)
def _view(x, y, h, c, cx, cy, cz, U, V, AX, TU, TV, K, LIM):
    """(g, s, xu, xv, depth): outside-distance and image coordinates of (x, y, h) in camera c."""
    if not LIM[c]:
        return 0.0, 0.0, 0.0, 0.0, 1.0
    xu, xv, depth = _image(x, y, h, c, cx, cy, cz, U, V, AX)
    if depth <= 0.0:
        return OUTSIDE, 2.0, 0.0, 0.0, depth
    s = max(abs(xu) / TU[c], abs(xv) / TV[c]) * _rho(xu, xv, TU[c], TV[c], K[c])
    if s == np.inf:
        return OUTSIDE, s, xu, xv, depth
    if s <= 1.0:
        return 0.0, s, xu, xv, depth
    return (s - 1.0) * (cz[c] - h) * min(TU[c], TV[c]), s, xu, xv, depth


@njit(**EXACT_FLAGS)
def _image_s(x, y, h, c, cx, cy, cz, U, V, AX, TU, TV):
    """s of :func:`_view` (the larger image coordinate over its half field of view; the
    camera sees the point when s <= 1) for a camera with a lens without distortion; inf
    behind it. (The distorted test is :func:`_image_s_k`: the two are apart so that
    the pinhole's, in every loop of the kernels, stays as small as it was.)"""
    xu, xv, depth = _image(x, y, h, c, cx, cy, cz, U, V, AX)
    if depth <= 0.0:
        return np.inf
    return max(abs(xu) / TU[c], abs(xv) / TV[c])


@njit(**EXACT_FLAGS)
def _distorted_s(nu, nv, depth, tu, tv, k):
    """s of the point (nu, nv, depth) of a camera's frame (depth > 0) in the image of a
    lens of half-angle tangents tu, tv and distortion k: the undistorted s times
    :func:`_rho`. (Scalars only: a call the kernels' loops can afford.)"""
    xu = nu / depth
    xv = nv / depth
    return max(abs(xu) / tu, abs(xv) / tv) * _rho(xu, xv, tu, tv, k)


@njit(**EXACT_FLAGS)
def _sees_distorted(nu, nv, depth, tu, tv, k):
    """Whether a lens of distortion k sees the point (nu, nv, depth) of its frame (depth
    > 0): :func:`_distorted_s` <= 1. The pinhole rectangles that hold the view and that
    it holds (:func:`_distorted_bounds`) settle most points without the distortion's
    root or a division: rho < 1 for k > 0 and rho > 1 for k < 0 off the axis, so the
    pinhole's image coordinates decide outside the band between them (a millionth wider
    on each side, where the exact s decides)."""
    sure, maybe = _band(tu, tv, k)
    au = abs(nu)
    av = abs(nv)
    du = tu * depth
    dv = tv * depth
    if au <= sure * du and av <= sure * dv:
        return True
    if au > maybe * du or av > maybe * dv:
        return False
    return _distorted_s(nu, nv, depth, tu, tv, k) <= 1.0


@njit(**EXACT_FLAGS)
def _image_s_k(x, y, h, c, cx, cy, cz, U, V, AX, TU, TV, K):
    """s of :func:`_view` for a camera with a lens of any distortion K[c]: in the
    distorted image, the undistorted s times :func:`_rho`; inf behind the camera."""
    nu, nv, depth = _camera_frame(x, y, h, c, cx, cy, cz, U, V, AX)
    if depth <= 0.0:
        return np.inf
    return _distorted_s(nu, nv, depth, TU[c], TV[c], K[c])


@njit(**EXACT_FLAGS)
def _outside(x, y, h, c, cx, cy, cz, U, V, AX, TU, TV):
    """g of :func:`_view` for a camera with a lens without distortion that does not see
    (x, y, h)."""
    s = _image_s(x, y, h, c, cx, cy, cz, U, V, AX, TU, TV)
    if s == np.inf:
        return OUTSIDE
    return (s - 1.0) * (cz[c] - h) * min(TU[c], TV[c])


@njit(**EXACT_FLAGS)
def _outside_k(x, y, h, c, cx, cy, cz, U, V, AX, TU, TV, K):
    """:func:`_outside` for a lens of any distortion."""
    s = _image_s_k(x, y, h, c, cx, cy, cz, U, V, AX, TU, TV, K)
    if s == np.inf:
        return OUTSIDE
    return (s - 1.0) * (cz[c] - h) * min(TU[c], TV[c])


@njit(**EXACT_FLAGS)
def _sees(x, y, h, c, cx, cy, cz, U, V, AX, TU, TV, LIM):
    """Whether camera c, without distortion, sees (x, y, h): the exact test of
    :func:`_view`, value only."""
    if not LIM[c]:
        return True
    return _image_s(x, y, h, c, cx, cy, cz, U, V, AX, TU, TV) <= 1.0


@njit(**EXACT_FLAGS)
def _sees_k(x, y, h, c, cx, cy, cz, U, V, AX, TU, TV, K, LIM):
    """:func:`_sees` for a lens of any distortion (:func:`_sees_distorted`)."""
    if not LIM[c]:
        return True
    nu, nv, depth = _camera_frame(x, y, h, c, cx, cy, cz, U, V, AX)
    if depth <= 0.0:
        return False
    return _sees_distorted(nu, nv, depth, TU[c], TV[c], K[c])


@njit(**FLAGS)
def _half_planes(xr, nx, y, h, c, cx, cy, cz, U, V, AX, tu, tv):
    """The index interval (lo, hi) of the raster row at ``y`` within camera c's pinhole
    view of half-angle tangents ``tu``, ``tv`` on the plane z = h: the intersection of
    five half-planes (in front of it, and within the four edges of its image), with one
    raster step of slack on each side; (1, 0) when the row misses it clearly."""
    lo_x = -np.inf
    hi_x = np.inf
    by = y - cy[c]
    bz = h - cz[c]
    a0 = AX[c, 0]
    ka = -cx[c] * a0 + by * AX[c, 1] + bz * AX[c, 2]
    # alpha x + beta <= 0 for each half-plane; depth > 0 is -a0 x - ka < 0
    for q in range(5):
        if q == 0:
            alpha, beta = -a0, -ka
        else:
            e = U if q <= 2 else V
            t = tu if q <= 2 else tv
            sgn = 1.0 if q % 2 == 1 else -1.0
            e0 = e[c, 0]
            ke = -cx[c] * e0 + by * e[c, 1] + bz * e[c, 2]
            alpha = sgn * e0 - t * a0
            beta = sgn * ke - t * ka
        # A half-plane parallel to the row (alpha 0) holds or fails for the whole row;
        # "fails" only when it clearly does: the point test settles the close cases.
        scale = abs(beta) + abs(alpha) * (abs(xr[0]) + abs(xr[nx - 1])) + 1.0
        if alpha > 0.0:
            hi_x = min(hi_x, -beta / alpha)
        elif alpha < 0.0:
            lo_x = max(lo_x, -beta / alpha)
        elif beta > 1e-9 * scale:
            return 1, 0
    x0 = xr[0]
    step = xr[1] - xr[0] if nx > 1 else 1.0
    f_lo = (lo_x - x0) / step - 1.0
    f_hi = (hi_x - x0) / step + 1.0
    if not f_lo <= f_hi:
        return 1, 0
    lo = 0 if f_lo < 0.0 else (nx if f_lo > nx else int(np.ceil(f_lo)))
    hi = nx - 1 if f_hi > nx - 1 else (-1 if f_hi < 0.0 else int(np.floor(f_hi)))
    return lo, hi


@njit(**EXACT_FLAGS)
def _distorted_bounds(tu, tv, k):
    """(outer, inner): factors of the tangents of the pinhole rectangles that hold a
    lens' distorted view and that it holds, for distortion k. The distorted image point
    at r_d is the undistorted one at r_d (1 + k r_d^2), the image's corners furthest out
    (r_d^2 = tu^2 + tv^2): with k > 0 the view holds the pinhole's rectangle and lies
    within it stretched by 1 + k r_d^2; with k < 0 the reverse (0 inner: none, when the
    corners are past the model's fold)."""
    q = k * (tu * tu + tv * tv)
    if k > 0.0:
        return 1.0 + q, 1.0
    if 1.0 + 3.0 * q <= 0.0:
        return 1.0, 0.0
    return 1.0, 1.0 + q


@njit(**EXACT_FLAGS)
def _band(tu, tv, k):
    """(sure, maybe): a lens of distortion k sees a point whose pinhole s (the larger
    image coordinate over its half field of view, undistorted) is at most ``sure``, and
    not one whose s is above ``maybe`` (:func:`_distorted_bounds`: rho < 1 for k > 0 and
    rho > 1 for k < 0 off the axis); between them the distortion's root decides. Both a
    millionth further in, and out, so that rounding never settles a point wrongly."""
    grow, shrink = _distorted_bounds(tu, tv, k)
    sure = 1.0 if k > 0.0 else shrink
    maybe = grow if k > 0.0 else 1.0
    return sure * (1.0 - 1e-6), maybe * (1.0 + 1e-6)


@njit(**FLAGS)
def _row_frame(y, h, c, cy, cz, U, V, AX, TU, TV):
    """The constants of camera c's frame along the raster row at ``y`` (z = h): a point at
    x has depth x' a0 + kd, image coordinates x' u0 + ku and x' v0 + kv (x' = x - cx),
    and itu, itv are 1 over the half-angle tangents."""
    wy = y - cy[c]
    wz = h - cz[c]
    return (AX[c, 0], wy * AX[c, 1] + wz * AX[c, 2], U[c, 0], wy * U[c, 1] + wz * U[c, 2],
            V[c, 0], wy * V[c, 1] + wz * V[c, 2], 1.0 / TU[c], 1.0 / TV[c])  # fmt: skip


@njit(**FLAGS)
def _row_span(xr, nx, y, h, c, cx, cy, cz, U, V, AX, TU, TV, LIM):
    """First and last index i < nx of the raster row at ``y`` that camera c sees.

    On the plane z = h a camera's view is convex (the intersection of five half-planes:
    in front of it, and within the four edges of its image), so on one row it is an
    interval of x. The interval is found from the half-planes (:func:`_half_planes`),
    then its two ends are settled with the exact per-point test, so that the result is
    the point test's to the last bit. Returns (lo, hi) with hi < lo when the camera sees
    none of the row.

    A lens with distortion (K != 0) takes :func:`_row_span_k` instead (the callers
    choose: this one stays as small as the pinhole's test, which keeps it inlined).
    """
    if not LIM[c]:
        return 0, nx - 1
    lo, hi = _half_planes(xr, nx, y, h, c, cx, cy, cz, U, V, AX, TU[c], TV[c])
    if hi < lo:
        return 1, 0
    # settle the ends with the exact test (rounding can move an end by a point)
    while lo > 0 and _sees(xr[lo - 1], y, h, c, cx, cy, cz, U, V, AX, TU, TV, LIM):
        lo -= 1
    while lo <= hi and not _sees(xr[lo], y, h, c, cx, cy, cz, U, V, AX, TU, TV, LIM):
        lo += 1
    while hi < nx - 1 and _sees(xr[hi + 1], y, h, c, cx, cy, cz, U, V, AX, TU, TV, LIM):
        hi += 1
    while hi >= lo and not _sees(xr[hi], y, h, c, cx, cy, cz, U, V, AX, TU, TV, LIM):
        hi -= 1
    return lo, hi


@njit(**FLAGS)
def _row_span_k(xr, nx, y, h, c, cx, cy, cz, U, V, AX, TU, TV, K, LIM):
    """:func:`_row_span` of a camera with distortion, whose view need not be convex (with
    k > 0 its edges bow inward between the corners): the half-planes of the smallest
    pinhole rectangle that holds it (:func:`_distorted_bounds`), the ends settled with its
    exact test; the points between them the callers test with :func:`_row_seen`."""
    if not LIM[c]:
        return 0, nx - 1
    grow = _distorted_bounds(TU[c], TV[c], K[c])[0]
    lo, hi = _half_planes(xr, nx, y, h, c, cx, cy, cz, U, V, AX, TU[c] * grow, TV[c] * grow)
    if hi < lo:
        return 1, 0
    while lo > 0 and _sees_k(xr[lo - 1], y, h, c, cx, cy, cz, U, V, AX, TU, TV, K, LIM):
        lo -= 1
    while lo <= hi and not _sees_k(xr[lo], y, h, c, cx, cy, cz, U, V, AX, TU, TV, K, LIM):
        lo += 1
    while hi < nx - 1 and _sees_k(xr[hi + 1], y, h, c, cx, cy, cz, U, V, AX, TU, TV, K, LIM):
        hi += 1
    while hi >= lo and not _sees_k(xr[hi], y, h, c, cx, cy, cz, U, V, AX, TU, TV, K, LIM):
        hi -= 1
    return lo, hi


@njit(**FLAGS)
def _row_seen(xr, lo, hi, y, h, c, cx, cy, cz, U, V, AX, TU, TV, K, LIM, out):
    """out[i] = camera c sees the point i of the row at ``y``, for lo <= i <= hi (for a
    camera without distortion every point of its span). With distortion the pinhole's s
    of every point first, in a loop that vectorises; it settles the points outside the
    band between the pinhole rectangles that hold the view and that it holds
    (:func:`_distorted_bounds`, as in :func:`_sees_k`), and the band's points get the
    exact test."""
    if K[c] == 0.0:
        for i in range(lo, hi + 1):
            out[i] = True
        return
    # s <= sure: seen; s > maybe: not seen; between: the exact test
    sure, maybe = _band(TU[c], TV[c], K[c])
    a0, kd, u0, ku, v0, kv, itu, itv = _row_frame(y, h, c, cy, cz, U, V, AX, TU, TV)
    band = False
    for i in range(lo, hi + 1):
        wx = xr[i] - cx[c]
        depth = wx * a0 + kd
        # s times the depth (no division)
        su = max(abs(wx * u0 + ku) * itu, abs(wx * v0 + kv) * itv)
        seen = (depth > 0.0) & (su <= sure * depth)
        out[i] = seen
        band = band | ((depth > 0.0) & ~seen & (su <= maybe * depth))
    if not band:
        return
    for i in range(lo, hi + 1):
        if out[i]:
            continue
        wx = xr[i] - cx[c]
        depth = wx * a0 + kd
        su = max(abs(wx * u0 + ku) * itu, abs(wx * v0 + kv) * itv)
        if depth > 0.0 and su <= maybe * depth:
            out[i] = _sees_k(xr[i], y, h, c, cx, cy, cz, U, V, AX, TU, TV, K, LIM)


@njit(**FLAGS)
def _nearest_outside(xr, y, h, k_req, slo, shi, vis, cx, cy, cz, U, V, AX, TU, TV, K, LIM,
                     g1, g2, i1, i2):  # fmt: skip
    """The smallest (and, for k_req 2, second smallest) outside-distance g of the cameras
    that do not see each point of the row at ``y``, and which cameras they are (-1: none).

    g as in :func:`_outside`, in the same order of operations except the division by
    depth, which comes after the larger image coordinate is chosen (within rounding of
    it, never negative); ties go to the lower camera index, as in the point-by-point path.
    A camera with distortion is tested point by point (:func:`_outside`; ``vis[c]`` says
    which points of its span it sees).
    """
    nx = xr.size
    g1[:] = np.inf
    g2[:] = np.inf
    i1[:] = -1
    i2[:] = -1
    for c in range(cx.size):
        if not LIM[c]:
            continue  # sees every point
        a0, kd, u0, ku, v0, kv, itu, itv = _row_frame(y, h, c, cy, cz, U, V, AX, TU, TV)
        scale = (cz[c] - h) * min(TU[c], TV[c])
        lo = slo[c]
        hi = shi[c]
        if hi < lo:
            lo = nx
            hi = nx - 1
        if K[c] != 0.0:
            # beyond the largest undistorted radius of the image rho is a constant
            # (:func:`_rho_in`): the far points' g without the distortion's root
            r_max, rho_max = _rho_cap(TU[c], TV[c], K[c])
            r_max2 = r_max * r_max
            for i in range(nx):
                if lo <= i <= hi and vis[c, i]:
                    continue
                wx = xr[i] - cx[c]
                depth = wx * a0 + kd
                if depth <= 0.0:
                    g = OUTSIDE
                else:
                    nu = wx * u0 + ku
                    nv = wx * v0 + kv
                    if (nu * nu + nv * nv) >= r_max2 * depth * depth:
                        s = max(abs(nu) * itu, abs(nv) * itv) / depth * rho_max
                        g = max((s - 1.0) * scale, 0.0)
                    else:  # from the row's frame, as the pinhole's below (a call with
                        # the camera arrays here cost most of a drag's score)
                        s = _distorted_s(nu, nv, depth, TU[c], TV[c], K[c])
                        g = max((s - 1.0) * scale, 0.0)
                first = g < g1[i]
                second = k_req > 1 and g < g2[i]
                if k_req > 1:
                    g2[i] = g1[i] if first else (g if second else g2[i])
                    i2[i] = i1[i] if first else (c if second else i2[i])
                g1[i] = g if first else g1[i]
                i1[i] = c if first else i1[i]
            continue
        for part in range(2):
            a, b = (0, lo) if part == 0 else (hi + 1, nx)
            if k_req == 1:
                for i in range(a, b):
                    wx = xr[i] - cx[c]
                    depth = wx * a0 + kd
                    s = max(abs(wx * u0 + ku) * itu, abs(wx * v0 + kv) * itv) / depth
                    g = max((s - 1.0) * scale, 0.0) if depth > 0.0 else OUTSIDE
                    better = g < g1[i]
                    g1[i] = g if better else g1[i]
                    i1[i] = c if better else i1[i]
            else:
                for i in range(a, b):
                    wx = xr[i] - cx[c]
                    depth = wx * a0 + kd
                    s = max(abs(wx * u0 + ku) * itu, abs(wx * v0 + kv) * itv) / depth
                    g = max((s - 1.0) * scale, 0.0) if depth > 0.0 else OUTSIDE
                    first = g < g1[i]
                    second = g < g2[i]
                    g2[i] = g1[i] if first else (g if second else g2[i])
                    i2[i] = i1[i] if first else (c if second else i2[i])
                    g1[i] = g if first else g1[i]
                    i1[i] = c if first else i1[i]


@njit(**FLAGS)
def _fov_row(j, xr, yr, PT, RW, cx, cy, cz, A, B, dA, dB, U, V, AX, TU, TV, K, LIM, h, k_req,
             hole, lam, want_grad, gx, gy, gz, ga):  # fmt: skip
    """Row j of :func:`risk_fov_value_grad`: returns (risk, penalty, short) of the row and
    adds the row's gradient to gx, gy, gz and, by the camera axes u, v, a, to ga (n, 9)."""
    n = cx.size
    nx = xr.size
    risk = 0.0
    penalty = 0.0
    short = 0.0
    kmax = 8
    gs = np.empty(kmax)
    gi = np.empty(kmax, np.int64)
    best = np.empty(nx)
    bu = np.empty(nx)
    bc = np.empty(nx, np.int64)
    m = np.empty(nx, np.int64)
    slo = np.empty(n, np.int64)
    shi = np.empty(n, np.int64)
    g1 = np.empty(nx)
    g2 = np.empty(nx)
    i1 = np.empty(nx, np.int64)
    i2 = np.empty(nx, np.int64)
    hu1 = np.zeros(n)
    hu2 = np.zeros(n)
    hv1 = np.zeros(n)
    hv2 = np.zeros(n)
    hs = np.zeros(n)
    hw = np.zeros((n, 8))  # per camera: the point-dependent sums of the gradient by the axes
    # which points of its span a camera with distortion sees (its view need not be convex)
    distorted = False
    for c in range(n):
        distorted = distorted or (LIM[c] and K[c] != 0.0)
    vis = np.zeros((n, nx if distorted else 0), np.bool_)
    y = yr[j]
    best[:] = np.inf
    bc[:] = -1
    m[:] = 0
    for c in range(n):
        if LIM[c] and K[c] != 0.0:
            lo, hi = _row_span_k(xr, nx, y, h, c, cx, cy, cz, U, V, AX, TU, TV, K, LIM)
        else:
            lo, hi = _row_span(xr, nx, y, h, c, cx, cy, cz, U, V, AX, TU, TV, LIM)
        slo[c] = lo
        shi[c] = hi
        dy = y - cy[c]
        dy2 = dy * dy
        a = A[c]
        b = B[c]
        xc = cx[c]
        if LIM[c] and K[c] != 0.0:
            # a view that need not be convex: the points of the span it sees, as a mask
            # (no branch in the loop, which vectorises as the one below)
            _row_seen(xr, lo, hi, y, h, c, cx, cy, cz, U, V, AX, TU, TV, K, LIM, vis[c])
            for i in range(lo, hi + 1):
                dx = xr[i] - xc
                u = np.sqrt(dx * dx + dy2)
                d = a * u + b
                d = d if d > 0.0 else 0.0
                sv = vis[c, i]
                m[i] += 1 if sv else 0
                better = sv & (d < best[i])
                best[i] = d if better else best[i]
                bc[i] = c if better else bc[i]
                bu[i] = u if better else bu[i]
            continue
        for i in range(lo, hi + 1):
            dx = xr[i] - xc
            u = np.sqrt(dx * dx + dy2)
            d = a * u + b
            d = d if d > 0.0 else 0.0
            m[i] += 1
            if d < best[i]:
                best[i] = d
                bc[i] = c
                bu[i] = u
    # Many points short of coverage (cameras far from covering, as at a start): the nearest
    # outside-distances of the whole row, camera by camera in loops that vectorise, instead
    # of camera by camera at each short point.
    rowwise = False
    if 1 <= k_req <= 2:
        nshort = 0
        for i in range(nx):
            if RW[j, i] > 0.0 and m[i] < k_req:
                nshort += 1
        rowwise = 8 * nshort > nx
    if rowwise:
        _nearest_outside(xr, y, h, k_req, slo, shi, vis, cx, cy, cz, U, V, AX, TU, TV, K,
                         LIM, g1, g2, i1, i2)  # fmt: skip
    for i in range(nx):
        w = PT[j, i]
        rw = RW[j, i]
        if w == 0.0 and rw == 0.0:
            continue
        x = xr[i]
        need = k_req if rw > 0.0 else 0
        c = bc[i]
        if c >= 0:
            d = best[i]
            u = bu[i]
        elif need == 0:
            # Unseen but not required (a margin): scored as in the paper, by the best
            # camera as if it saw the point, so that not seeing it earns nothing.
            d = np.inf
            for q in range(n):
                dx = x - cx[q]
                dy = y - cy[q]
                uq = np.sqrt(dx * dx + dy * dy)
                dq = A[q] * uq + B[q]
                dq = dq if dq > 0.0 else 0.0
                if dq < d:
                    d = dq
                    c = q
                    u = uq
        if c >= 0:
            risk += w * d
            if want_grad and d > 0.0:
                if u > 0.0:
                    kk = w * A[c] / u
                    gx[c] += kk * (cx[c] - x)
                    gy[c] += kk * (cy[c] - y)
                gz[c] += w * (dA[c] * u + dB[c])
        if m[i] >= need:
            continue
        # Short of coverage: the need smallest outside-distances of the cameras that
        # do not see the point (a short sorted list).
        ng = 0
        if rowwise:
            if i1[i] >= 0:
                gs[0] = g1[i]
                gi[0] = i1[i]
                ng = 1
                if need > 1 and i2[i] >= 0:
                    gs[1] = g2[i]
                    gi[1] = i2[i]
                    ng = 2
        for q in range(0 if not rowwise else n, n):
            if slo[q] <= i <= shi[q] and (not LIM[q] or K[q] == 0.0 or vis[q, i]):
                continue  # camera q sees the point
            if K[q] != 0.0:
                g = _outside_k(x, y, h, q, cx, cy, cz, U, V, AX, TU, TV, K)
            else:
                g = _outside(x, y, h, q, cx, cy, cz, U, V, AX, TU, TV)
            if ng < need:
                ng += 1
            elif g >= gs[ng - 1]:
                continue
            p = ng - 1
            while p > 0 and gs[p - 1] > g:
                gs[p] = gs[p - 1]
                gi[p] = gi[p - 1]
                p -= 1
            gs[p] = g
            gi[p] = q
        short += rw
        missing = need - m[i]
        penalty += rw * hole * missing
        for q in range(min(missing, ng)):
            g = gs[q]
            penalty += rw * lam * min(g, OUTSIDE)
            if not want_grad or g >= OUTSIDE:
                continue
            # ds/dC through the image coordinate deciding s: with n_u = (p - C).u and the
            # depth D = (p - C).a, d(n_u / D)/dC = (-u + (n_u / D) a) / D; the terms that
            # depend on the point are summed per camera and combined after the row.
            c = gi[q]
            wx = x - cx[c]
            wy = y - cy[c]
            wz = h - cz[c]
            t = 1.0 / (wx * AX[c, 0] + wy * AX[c, 1] + wz * AX[c, 2])
            nu = wx * U[c, 0] + wy * U[c, 1] + wz * U[c, 2]
            nv = wx * V[c, 0] + wy * V[c, 1] + wz * V[c, 2]
            au = abs(nu) / TU[c]
            av = abs(nv) / TV[c]
            f = rw * lam * min(TU[c], TV[c])
            if K[c] != 0.0:
                # s = rho(r) max(|x_u| / t_u, |x_v| / t_v) with x = n / D, r = |x|: by the
                # image point, ds/dx = rho sign / t (the deciding coordinate's) + max
                # rho'(r) x / r; summed as the straight case is, both coordinates at once
                xu = nu * t
                xv = nv * t
                r = np.sqrt(xu * xu + xv * xv)
                rho, drho = _rho_in(r, TU[c], TV[c], K[c])
                if au >= av:
                    mx = au * t
                    cu = rho * (1.0 if nu > 0 else -1.0) / TU[c]
                    cv = 0.0
                else:
                    mx = av * t
                    cu = 0.0
                    cv = rho * (1.0 if nv > 0 else -1.0) / TV[c]
                if r > 0.0:
                    cu += mx * drho * xu / r
                    cv += mx * drho * xv / r
                fu = f * cu * t
                fv = f * cv * t
                hu1[c] += fu
                hu2[c] += fu * xu
                hv1[c] += fv
                hv2[c] += fv * xv
                hs[c] += f * (mx * rho - 1.0)
                hw[c, 0] += fu * wx
                hw[c, 1] += fu * wy
                hw[c, 2] += fu * xu * wx
                hw[c, 3] += fu * xu * wy
                hw[c, 4] += fv * wx
                hw[c, 5] += fv * wy
                hw[c, 6] += fv * xv * wx
                hw[c, 7] += fv * xv * wy
            elif au >= av:
                fs = f * (1.0 if nu > 0 else -1.0) / TU[c] * t
                hu1[c] += fs
                hu2[c] += fs * nu * t
                hs[c] += f * (au * t - 1.0)
                hw[c, 0] += fs * wx
                hw[c, 1] += fs * wy
                hw[c, 2] += fs * nu * t * wx
                hw[c, 3] += fs * nu * t * wy
            else:
                fs = f * (1.0 if nv > 0 else -1.0) / TV[c] * t
                hv1[c] += fs
                hv2[c] += fs * nv * t
                hs[c] += f * (av * t - 1.0)
                hw[c, 4] += fs * wx
                hw[c, 5] += fs * wy
                hw[c, 6] += fs * nv * t * wx
                hw[c, 7] += fs * nv * t * wy
    if want_grad:
        for c in range(n):
            hz = cz[c] - h
            a1 = hu2[c] + hv2[c]
            gx[c] += hz * (a1 * AX[c, 0] - hu1[c] * U[c, 0] - hv1[c] * V[c, 0])
            gy[c] += hz * (a1 * AX[c, 1] - hu1[c] * U[c, 1] - hv1[c] * V[c, 1])
            gz[c] += hz * (a1 * AX[c, 2] - hu1[c] * U[c, 2] - hv1[c] * V[c, 2]) + hs[c]
            # by the axes: with w = p - C, ds/du = sign(n_u) w / (t_u D) and
            # ds/da = -sign(n_u) n_u w / (t_u D^2) (likewise for v)
            wz = h - cz[c]
            ga[c, 0] += hz * hw[c, 0]
            ga[c, 1] += hz * hw[c, 1]
            ga[c, 2] += hz * wz * hu1[c]
            ga[c, 3] += hz * hw[c, 4]
            ga[c, 4] += hz * hw[c, 5]
            ga[c, 5] += hz * wz * hv1[c]
            ga[c, 6] -= hz * (hw[c, 2] + hw[c, 6])
            ga[c, 7] -= hz * (hw[c, 3] + hw[c, 7])
            ga[c, 8] -= hz * wz * a1
    return risk, penalty, short


@njit(**PARALLEL_FLAGS)
def risk_fov_value_grad(xr, yr, PT, cams, shadow, views, h, cover, want_grad):
    """E''' with limited views, the penalised objective and its gradient by x, y, z.

    ``cams``, ``shadow``, ``views``, ``cover``: the cameras, their shadow coefficients,
    their optics and the coverage requirement (:mod:`camplan.core.kernels.convention`);
    ``h`` the height the views are judged at.

    A point of the required area (hole weight RW > 0: by area, never by P_R) seen by
    m < k_req cameras costs, on top of its risk, RW * ((k_req - m) * hole + lam * (the
    k_req - m smallest g of the cameras that do not see it)). Returns (E, objective, gx,
    gy, gz, short_mass, ga): E is Eq. 11 over the points some camera sees; short_mass is
    the hole weight (RW) of required points seen by fewer than k_req cameras. The gradient
    is that of the objective; ga (n, 9) is its gradient by each camera's axes u, v, a
    (three components each) through the hole penalty (the risk does not depend on where
    a camera looks, only on whether it sees).

    Each row is done camera by camera over the x interval the camera sees
    (:func:`_row_span`), a loop without branches that vectorises; the per-point work
    that remains (gradient, the unseen margins, the hole penalty) is per point, not per
    camera-point pair, except at the points short of coverage.
    """
    cx, cy, cz = cams.x, cams.y, cams.z
    A, B, dA, dB = shadow.A, shadow.B, shadow.dA, shadow.dB
    U, V, AX, TU, TV, LIM = views.U, views.V, views.AX, views.TU, views.TV, views.LIM
    K = views.K
    RW, k_req, hole, lam = cover.RW, cover.k, cover.hole, cover.lam
    n = cx.size
    ny = yr.size
    R = np.zeros(ny)
    P = np.zeros(ny)
    S = np.zeros(ny)
    GX = np.zeros((ny, n))
    GY = np.zeros((ny, n))
    GZ = np.zeros((ny, n))
    GA = np.zeros((ny, n, 9))
    for j in range(ny):  # row by row; each writes only its own row of R, P, S, G
        R[j], P[j], S[j] = _fov_row(j, xr, yr, PT, RW, cx, cy, cz, A, B, dA, dB, U, V, AX,
                                    TU, TV, K, LIM, h, k_req, hole, lam, want_grad, GX[j],
                                    GY[j], GZ[j], GA[j])  # fmt: skip
    # Sums in a fixed order: the same result whatever the number of threads.
    risk = 0.0
    penalty = 0.0
    short = 0.0
    gx = np.zeros(n)
    gy = np.zeros(n)
    gz = np.zeros(n)
    ga = np.zeros((n, 9))
    for j in range(ny):
        risk += R[j]
        penalty += P[j]
        short += S[j]
        for c in range(n):
            gx[c] += GX[j, c]
            gy[c] += GY[j, c]
            gz[c] += GZ[j, c]
            for q in range(9):
                ga[c, q] += GA[j, c, q]
    return risk, risk + penalty, gx, gy, gz, short, ga


@njit(**PARALLEL_FLAGS)
def view_maps(xr, yr, cams, views, h):
    """Per raster point (ny, nx): how many cameras see it, and the best mm per pixel, for
    ``cams`` with ``views`` judged at height ``h``.

    views.PIX[c] is 1 / focal length in pixels of camera c (the coarser of width and height).
    A pinhole camera sees a floor patch dA at range r under the solid angle
    dA cos(theta) / r^2, and an image patch at angle phi off its axis spans
    dA_img cos(phi)^3 / f^2, so one pixel covers sqrt(cos(phi)^3 / cos(theta)) r / f mm
    (the geometric mean of its two sides; constant, (z - h) / f, for a straight-down
    camera). NaN where no camera with a lens sees the point. Row by row over the x
    interval each camera sees (:func:`_row_span`).

    A lens with distortion k maps the undistorted image point at r_d (1 + k r_d^2) from
    the centre to the distorted one at r_d, so a pixel there spans (1 + 3 k r_d^2) times
    the pinhole's angle along the radius and (1 + k r_d^2) across it: its size is the
    pinhole's times the geometric mean of the two.
    """
    cx, cy, cz = cams.x, cams.y, cams.z
    U, V, AX, TU, TV, LIM, PIX = (
        views.U,
        views.V,
        views.AX,
        views.TU,
        views.TV,
        views.LIM,
        views.PIX,
    )
    K = views.K
    n = cx.size
    nx = xr.size
    count = np.zeros((yr.size, nx), np.int64)
    mmpx = np.full((yr.size, nx), np.nan)
    vis = np.zeros(nx, np.bool_)
    for j in range(yr.size):  # row by row, each writing only its own row
        y = yr[j]
        best = np.full(nx, np.inf)
        for c in range(n):
            check = LIM[c] and K[c] != 0.0
            if check:
                lo, hi = _row_span_k(xr, nx, y, h, c, cx, cy, cz, U, V, AX, TU, TV, K, LIM)
                _row_seen(xr, lo, hi, y, h, c, cx, cy, cz, U, V, AX, TU, TV, K, LIM, vis)
            else:
                lo, hi = _row_span(xr, nx, y, h, c, cx, cy, cz, U, V, AX, TU, TV, LIM)
            if check:
                for i in range(lo, hi + 1):
                    count[j, i] += 1 if vis[i] else 0
            else:
                for i in range(lo, hi + 1):
                    count[j, i] += 1
            if not LIM[c]:
                continue
            wy = y - cy[c]
            wz = h - cz[c]
            a0, a1, a2 = AX[c, 0], AX[c, 1], AX[c, 2]
            pix = PIX[c] / np.sqrt(abs(wz))
            k = K[c]
            if not check:
                for i in range(lo, hi + 1):
                    wx = xr[i] - cx[c]
                    depth = wx * a0 + wy * a1 + wz * a2
                    # r sqrt(cos_phi^3 / cos_theta), cos_phi = depth / r, cos_theta =
                    # |wz| / r, is sqrt(depth^3 / |wz|)
                    size = pix * depth * np.sqrt(depth)
                    if size < best[i]:
                        best[i] = size
                continue
            # the distortion's stretch at r_d: (1 + 3 q) along the radius and (1 + q)
            # across it, q = k r_d^2, which solves q (1 + q)^2 = p = k r_u^2. A lens whose
            # |p| stays within 0.01 over its whole image (r_u up to :func:`_rho_cap`'s)
            # takes q's series to p^8 (within 1.3e-11 q: the size within 1e-13), in a
            # loop without branches; others the exact root.
            r_max = _rho_cap(TU[c], TV[c], k)[0]
            u0, u1, u2 = U[c, 0], U[c, 1], U[c, 2]
            v0, v1, v2 = V[c, 0], V[c, 1], V[c, 2]
            if abs(k) * r_max * r_max <= 0.01:
                for i in range(lo, hi + 1):
                    wx = xr[i] - cx[c]
                    depth = wx * a0 + wy * a1 + wz * a2
                    nu = wx * u0 + wy * u1 + wz * u2
                    nv = wx * v0 + wy * v1 + wz * v2
                    p = k * (nu * nu + nv * nv) / (depth * depth)
                    q = p * (1.0 + p * (-2.0 + p * (7.0 + p * (-30.0 + p * (143.0 + p * (
                        -728.0 + p * (3876.0 - 21318.0 * p)))))))  # fmt: skip
                    size = pix * depth * np.sqrt(depth) * np.sqrt((1.0 + 3.0 * q) * (1.0 + q))
                    better = vis[i] & (size < best[i])
                    best[i] = size if better else best[i]
                continue
            if (k > 0.0 and k * r_max * r_max <= 0.25) or (k < 0.0 and -k * r_max * r_max <= 0.1):
                # r_d: for k > 0 from r_d / r_u's series to p^3 (within 55 p^4), for k < 0
                # from r_u (below the root: monotone), then four Newton steps, within
                # 3e-16 of the root for p up to 0.25 (k > 0) or down to -0.1 (k < 0;
                # the fold is at -0.148), in a loop without branches
                for i in range(lo, hi + 1):
                    wx = xr[i] - cx[c]
                    depth = wx * a0 + wy * a1 + wz * a2
                    nu = wx * u0 + wy * u1 + wz * u2
                    nv = wx * v0 + wy * v1 + wz * v2
                    ru = np.sqrt(nu * nu + nv * nv) / depth
                    p = k * ru * ru
                    rd = ru * (1.0 - p * (1.0 - p * (3.0 - 12.0 * p))) if k > 0.0 else ru
                    for _ in range(4):
                        rd -= (k * rd * rd * rd + rd - ru) / (3.0 * k * rd * rd + 1.0)
                    q = k * rd * rd
                    size = pix * depth * np.sqrt(depth) * np.sqrt((1.0 + 3.0 * q) * (1.0 + q))
                    better = vis[i] & (size < best[i])
                    best[i] = size if better else best[i]
                continue
            for i in range(lo, hi + 1):
                if not vis[i]:
                    continue
                wx = xr[i] - cx[c]
                depth = wx * a0 + wy * a1 + wz * a2
                size = pix * depth * np.sqrt(depth)
                xu = (wx * u0 + wy * u1 + wz * u2) / depth
                xv = (wx * v0 + wy * v1 + wz * v2) / depth
                rd = _rho(xu, xv, TU[c], TV[c], k) * np.sqrt(xu * xu + xv * xv)
                q = k * rd * rd
                size *= np.sqrt((1.0 + 3.0 * q) * (1.0 + q))
                if size < best[i]:
                    best[i] = size
        for i in range(nx):
            if best[i] < np.inf:
                mmpx[j, i] = best[i]
    return count, mmpx


@njit(**PARALLEL_FLAGS)
def risk_fov_map(xr, yr, cams, A, B, views, h):
    """Per raster point (ny, nx): min of max(0, d = A u + B) over the cameras that see it
    (``views`` judged at height ``h``); NaN if none. Row by row over the x interval each
    camera sees (:func:`_row_span`)."""
    cx, cy, cz = cams.x, cams.y, cams.z
    U, V, AX, TU, TV, LIM = views.U, views.V, views.AX, views.TU, views.TV, views.LIM
    K = views.K
    n = cx.size
    nx = xr.size
    out = np.full((yr.size, nx), np.nan)
    vis = np.zeros(nx, np.bool_)
    for j in range(yr.size):  # row by row, each writing only its own row
        y = yr[j]
        best = np.full(nx, np.inf)
        for c in range(n):
            dy = y - cy[c]
            dy2 = dy * dy
            a = A[c]
            b = B[c]
            xc = cx[c]
            check = LIM[c] and K[c] != 0.0
            if check:
                lo, hi = _row_span_k(xr, nx, y, h, c, cx, cy, cz, U, V, AX, TU, TV, K, LIM)
                _row_seen(xr, lo, hi, y, h, c, cx, cy, cz, U, V, AX, TU, TV, K, LIM, vis)
            else:
                lo, hi = _row_span(xr, nx, y, h, c, cx, cy, cz, U, V, AX, TU, TV, LIM)
            for i in range(lo, hi + 1):
                dx = xr[i] - xc
                d = a * np.sqrt(dx * dx + dy2) + b
                d = d if d > 0.0 else 0.0
                better = (not check or vis[i]) and d < best[i]
                best[i] = d if better else best[i]
        for i in range(nx):
            if best[i] < np.inf:
                out[j, i] = best[i]
    return out


# -- replay ----------------------------------------------------------------------------------


@njit(**FLAGS)
def _blocked(cx, cy, cz, bx, by, top, robots, nrob, s, r_R, front, h_team):
    """Does the segment camera -> ball top (bx, by, top) meet a robot of sample s?

    A robot is a vertical prism from the floor to its height over its footprint: the disc
    of radius r_R around (x, y), cut by its flat front, the chord at ``front`` from the
    centre along the robot's orientation (a robot without an orientation, or ``front``
    >= r_R, is the whole disc). Sample s has nrob[s] robots in robots[s, :nrob[s]] as
    (x, y, height, orientation, colour); a NaN height is the team's, h_team[colour] (NaN
    tests are explicit: fastmath here assumes no NaN in arithmetic, not in tests).
    """
    ex = bx - cx
    ey = by - cy
    ee = ex * ex + ey * ey
    for k in range(nrob[s]):
        rx = robots[s, k, 0]
        ry = robots[s, k, 1]
        h = robots[s, k, 2]
        if np.isnan(h):
            h = h_team[int(robots[s, k, 4])]
        if h <= top:
            continue  # a robot lower than the ball's top cannot hide it
        # the segment is at or below the robot's top for t >= t_h
        t_h = (cz - h) / (cz - top)
        if t_h > 1.0:
            continue
        lo = t_h if t_h > 0.0 else 0.0
        hi = 1.0
        dx = cx - rx
        dy = cy - ry
        th = robots[s, k, 3]
        if front < r_R and not np.isnan(th):
            # keep the part of [lo, hi] behind the front: (q(t) - c).u <= front
            ux = np.cos(th)
            uy = np.sin(th)
            a = dx * ux + dy * uy  # at t = 0
            b = ex * ux + ey * uy  # per unit t
            if b > 0.0:
                hi = min(hi, (front - a) / b)
            elif b < 0.0:
                lo = max(lo, (front - a) / b)
            elif a > front:
                continue
            if lo > hi:
                continue
        # nearest approach of the horizontal projection on [lo, hi]
        t = -(dx * ex + dy * ey) / ee if ee > 0.0 else hi
        if t < lo:
            t = lo
        elif t > hi:
            t = hi
        qx = dx + t * ex
        qy = dy + t * ey
        if qx * qx + qy * qy <= r_R * r_R:
            return True
    return False


@njit(**FLAGS)
def ball_in_robot(ball, ok, robots, nrob, r_R, front, out):
    """out[s] = the ball's centre (known, ``ok``) lies inside a robot's footprint at
    sample s (the disc of radius r_R cut by the flat front; see :func:`_blocked`)."""
    for s in range(ball.shape[0]):
        out[s] = False
        if not ok[s]:
            continue
        bx = ball[s, 0]
        by = ball[s, 1]
        for k in range(nrob[s]):
            dx = bx - robots[s, k, 0]
            dy = by - robots[s, k, 1]
            if dx * dx + dy * dy > r_R * r_R:
                continue
            th = robots[s, k, 3]
            if front < r_R and not np.isnan(th) and dx * np.cos(th) + dy * np.sin(th) > front:
                continue  # in front of the flat face: outside the robot
            out[s] = True
            break


#: Samples per chunk of the replay kernel (one chunk per thread at a time).
REPLAY_CHUNK = 1024


@njit(**{**PARALLEL_FLAGS, "fastmath": False})
def replay_seen(cams, views, ball, ok, crowd, r_B, out):
    """out[c, s] = camera c sees the ball at sample s: in its view, and no robot in the way.

    ``cams`` and ``views`` the cameras and their optics, ``ball`` (S, 2), ``ok`` (S,)
    whether the ball's position is known, ``crowd`` the robots (a
    :class:`~camplan.core.kernels.convention.Robots`: at sample s the first
    ``crowd.present[s]`` of ``crowd.xyz[s]``), ``r_B`` the ball's radius; ``out`` (N, S). Chunk
    by chunk of samples; in a chunk, the view test camera by camera over the
    samples, then the robots only where a camera has the ball in view. The view test is
    the kernels' one (:func:`_camera_frame`), compared multiplied out (|n_u| <= t_u depth
    instead of |n_u| / depth <= t_u: no division, a loop that vectorises): it can differ
    from :func:`_sees` only for a ball within rounding of a view's edge. A lens with
    distortion takes :func:`_sees` itself.
    """
    cx, cy, cz = cams.x, cams.y, cams.z
    U, V, AX, TU, TV, LIM = views.U, views.V, views.AX, views.TU, views.TV, views.LIM
    K = views.K
    robots, nrob, r_R, front, h_team = (
        crowd.xyz,
        crowd.present,
        crowd.r_R,
        crowd.front,
        crowd.h_team,
    )
    S = ball.shape[0]
    n = cx.size
    top = 2.0 * r_B
    BX = np.ascontiguousarray(ball[:, 0])
    BY = np.ascontiguousarray(ball[:, 1])
    nchunk = (S + REPLAY_CHUNK - 1) // REPLAY_CHUNK
    for q in range(nchunk):
        s0 = q * REPLAY_CHUNK
        s1 = min(S, s0 + REPLAY_CHUNK)
        bx = BX[s0:s1]
        by = BY[s0:s1]
        vis = np.empty(s1 - s0, np.bool_)
        for c in range(n):
            if not LIM[c]:
                out[c, s0:s1] = ok[s0:s1]
                continue
            tu = TU[c]
            tv = TV[c]
            if K[c] != 0.0:
                # the pinhole rectangles that hold the view and that it holds settle most
                # samples in a loop that vectorises (as _sees_distorted does); the band
                # between them gets the exact test
                sure, maybe = _band(tu, tv, K[c])
                band = False
                for t in range(s1 - s0):
                    nu, nv, depth = _camera_frame(bx[t], by[t], r_B, c, cx, cy, cz, U, V, AX)
                    au = abs(nu)
                    av = abs(nv)
                    vis[t] = (depth > 0.0) & (au <= sure * tu * depth) & (av <= sure * tv * depth)
                    band |= (depth > 0.0) & ~vis[t] & (au <= maybe * tu * depth) & (
                        av <= maybe * tv * depth)  # fmt: skip
                if band:
                    for t in range(s1 - s0):
                        if not vis[t]:
                            vis[t] = _sees_k(bx[t], by[t], r_B, c, cx, cy, cz, U, V, AX, TU,
                                             TV, K, LIM)  # fmt: skip
            else:
                for t in range(s1 - s0):
                    nu, nv, depth = _camera_frame(bx[t], by[t], r_B, c, cx, cy, cz, U, V, AX)
                    vis[t] = (depth > 0.0) & (abs(nu) <= tu * depth) & (abs(nv) <= tv * depth)
            out[c, s0:s1] = vis & ok[s0:s1]
        for s in range(s0, s1):
            if nrob[s] == 0:
                continue
            for c in range(n):
                if out[c, s] and _blocked(cx[c], cy[c], cz[c], BX[s], BY[s], top, robots,
                                          nrob, s, r_R, front, h_team):  # fmt: skip
                    out[c, s] = False


# -- the smoothed lost share (the replay's loss as a differentiable objective) -------------------
@njit(**FLAGS)
def _quad_roots(A, B, C):
    """The real roots of A t^2 + 2 B t + C = 0 (A may be 0), NaN where there is none."""
    nan = np.nan
    if abs(A) < 1e-12 * (abs(B) + abs(C) + 1e-300):
        return (-C / (2.0 * B) if B != 0.0 else nan), nan
    disc = B * B - A * C
    if disc < 0.0:
        return nan, nan
    r = np.sqrt(disc)
    return (-B - r) / A, (-B + r) / A


@njit(**FLAGS)
def _phi(t, dx, dy, ex, ey, r_R, has_front, a, b, front, z0, z1):
    """max(f1, f2, f3) of :func:`_clearance` at t, and which is the largest (1, 2, 3)."""
    qx = dx + t * ex
    qy = dy + t * ey
    phi = np.sqrt(qx * qx + qy * qy) - r_R
    kind = 1
    f3 = z0 - z1 * t
    if f3 > phi:
        phi = f3
        kind = 3
    if has_front:
        f2 = a + b * t - front
        if f2 > phi:
            phi = f2
            kind = 2
    return phi, kind


@njit(**FLAGS)
def _piece(kind, t, dx, dy, ex, ey, ux, uy, b, z1):
    """A piece's slope in t and its gradient by the camera at fixed t."""
    w = 1.0 - t
    if kind == 3:  # the height: f3 = z0 - z1 t, d/dcz = 1 - t
        return -z1, 0.0, 0.0, w
    if kind == 2:  # the flat front: f2 = a + b t - front, d/dC = (1 - t) u
        return b, w * ux, w * uy, 0.0
    qx = dx + t * ex
    qy = dy + t * ey
    dist = np.sqrt(qx * qx + qy * qy)
    if dist <= 0.0:
        return 0.0, 0.0, 0.0, 0.0
    # d|q|/dC at fixed t: q = D + t E, D = C - robot, E = ball - C
    return (qx * ex + qy * ey) / dist, w * qx / dist, w * qy / dist, 0.0


@njit(**FLAGS)
def _clearance(cx, cy, cz, bx, by, top, rx, ry, h, th, r_R, front, skip):
    """Signed clearance of the segment camera -> ball top from one robot's shape, and its
    gradient by the camera's x, y, z.

    A point of the segment at t (0: the camera, 1: the ball's top) is inside the robot
    when f1 = (horizontal distance to its axis) - r_R, f2 = (offset along its heading) -
    front and f3 = (height) - h are all <= 0. The clearance is min over t in [0, 1] of
    max(f1, f2, f3), in mm: negative exactly when the robot blocks the segment
    (:func:`_blocked`'s test), and continuous in the camera's position (a minimum over a
    fixed interval), so that the smoothed share has no jumps. max(f1, f2, f3) is convex
    in t, so its minimum is at an end, at f1's own minimum or where two of them cross;
    its gradient is the active one's at that t (the envelope theorem; where two cross,
    a mix of both). Returns (clearance, gx, gy, gz, end), ``end`` being max(f1, f2, f3)
    at the ball's end of the segment (t = 1), which no camera changes; (end, 0, 0, 0,
    end) where the nearest approach is the ball's end itself; inf when the robot cannot
    block, or when the clearance is surely more than ``skip`` (every point of the segment
    is more than ``skip`` above the robot's top or beside its disc)."""
    inf = np.inf
    if h <= top:
        return inf, 0.0, 0.0, 0.0, inf  # lower than the ball's top: never (and not by camera)
    ex = bx - cx
    ey = by - cy
    ee = ex * ex + ey * ey
    dx = cx - rx
    dy = cy - ry
    de = dx * ex + dy * ey
    dd = dx * dx + dy * dy
    t1 = -de / ee if ee > 0.0 else 1.0
    if t1 < 0.0:
        t1 = 0.0
    elif t1 > 1.0:
        t1 = 1.0
    q1x = dx + t1 * ex
    q1y = dy + t1 * ey
    f1min = np.sqrt(q1x * q1x + q1y * q1y) - r_R  # f1 is at least this on the segment
    if f1min > skip:
        return inf, 0.0, 0.0, 0.0, inf
    z1 = cz - top  # the height f3 falls by per unit t
    if skip < inf and z1 > 0.0:
        # f3 <= skip only for t >= ts (near the ball): there f1 must be <= skip too
        ts = (cz - h - skip) / z1
        if ts > t1:
            if ts >= 1.0:
                ts = 1.0
            qx = dx + ts * ex
            qy = dy + ts * ey
            if qx * qx + qy * qy > (skip + r_R) * (skip + r_R):
                return inf, 0.0, 0.0, 0.0, inf
    has_front = front < r_R and not np.isnan(th)
    ux = 0.0
    uy = 0.0
    a = 0.0
    b = 0.0
    if has_front:
        ux = np.cos(th)
        uy = np.sin(th)
        a = dx * ux + dy * uy  # offset along the heading at t = 0
        b = ex * ux + ey * uy  # per unit t
    z0 = cz - h  # f3 at t = 0
    # at the ball's end: how near the ball is to the robot, the same from every camera
    end, _ = _phi(1.0, dx, dy, ex, ey, r_R, has_front, a, b, front, z0, z1)
    if f1min >= end:
        return end, 0.0, 0.0, 0.0, end  # max(f1, f2, f3) >= f1 >= end everywhere
    best, bk = _phi(0.0, dx, dy, ex, ey, r_R, has_front, a, b, front, z0, z1)
    bt = 0.0
    if end < best:
        best, bk, bt = end, _phi(1.0, dx, dy, ex, ey, r_R, has_front, a, b, front, z0, z1)[1], 1.0
    # the other candidates: f1's minimum, and where two pieces cross
    al3 = r_R + z0  # f1 = f3: |D + tE| = al3 - z1 t
    r1, r2 = _quad_roots(ee - z1 * z1, de + al3 * z1, dd - al3 * al3)
    r3 = r4 = r5 = np.nan
    if has_front:
        al2 = r_R - front + a  # f1 = f2: |D + tE| = al2 + b t
        r3, r4 = _quad_roots(ee - b * b, de - al2 * b, dd - al2 * al2)
        if b + z1 != 0.0:  # f2 = f3
            r5 = (z0 - a + front) / (b + z1)
    for t in (t1, r1, r2, r3, r4, r5):
        if 0.0 < t < 1.0:
            phi, kind = _phi(t, dx, dy, ex, ey, r_R, has_front, a, b, front, z0, z1)
            if phi < best:
                best, bk, bt = phi, kind, t
    si, gxi, gyi, gzi = _piece(bk, bt, dx, dy, ex, ey, ux, uy, b, z1)
    if 0.0 < bt < 1.0:
        # At a crossing of two pieces the minimum moves along it with the camera: its
        # gradient mixes theirs, weighted by their slopes (implicit differentiation).
        tol = 1e-9 * (abs(best) + r_R)
        for kind in (1, 2, 3):
            if kind == bk or (kind == 2 and not has_front):
                continue
            if kind == 1:
                qx = dx + bt * ex
                qy = dy + bt * ey
                val = np.sqrt(qx * qx + qy * qy) - r_R
            elif kind == 2:
                val = a + b * bt - front
            else:
                val = z0 - z1 * bt
            if abs(val - best) > tol:
                continue
            sj, gxj, gyj, gzj = _piece(kind, bt, dx, dy, ex, ey, ux, uy, b, z1)
            if si != sj:
                li = -sj / (si - sj)
                if 0.0 <= li <= 1.0:
                    lj = 1.0 - li
                    return (best, li * gxi + lj * gxj, li * gyi + lj * gyj,
                            li * gzi + lj * gzj, end)  # fmt: skip
    return best, gxi, gyi, gzi, end


@njit(**FLAGS)
def _smoothstep(z):
    """A smooth step from 0 (z <= -1) to 1 (z >= 1), C2 (quintic), and its derivative."""
    if z <= -1.0:
        return 0.0, 0.0
    if z >= 1.0:
        return 1.0, 0.0
    u = 0.5 * (z + 1.0)
    return u * u * u * (u * (6.0 * u - 15.0) + 10.0), 15.0 * u * u * (1.0 - u) * (1.0 - u)


@njit(**FLAGS)
def smoothstep_many(z):
    """:func:`_smoothstep` of every element of the 1-D array ``z``: (values, derivatives).
    The one smooth step of camplan (the replay's smoothed view edge uses it too)."""
    out = np.empty(z.size)
    der = np.empty(z.size)
    for i in range(z.size):
        out[i], der[i] = _smoothstep(z[i])
    return out, der


#: Samples per chunk of the smoothed kernel (one chunk per thread at a time).
SMOOTH_CHUNK = 512


@njit(**PARALLEL_FLAGS)
def smooth_lost(cx, cy, cz, vf, gl, ball, counted, robots, nrob, r_R, r_B, front, h_team,
                width, want_grad):  # fmt: skip
    """The smoothed lost share and its gradient by the cameras' x, y, z.

    Camera c sees the ball of sample s with v = prod over robots of sigma(clearance /
    width) / sigma(end / width) (sigma a smooth step from 0 at -width to 1 at +width,
    :func:`_smoothstep`; the clearance and ``end`` of :func:`_clearance`: a robot whose
    nearest approach to the segment is at the ball itself costs no camera anything; 0
    times vf[c, s], how much camera c's view holds the ball (0..1, smoothed across the
    view's edge; gl[c, s] the gradient of its log by the camera's x, y, z), the
    ball is lost with prod over cameras of (1 - v), and the share is the mean over the
    counted samples (the ball not inside a robot, so ``end`` > 0 and sigma(end) >= 1/2).
    A robot farther than ``width`` from the segment has no effect at all, and is skipped
    early. It is continuous in the cameras' positions, and as width goes to 0 it is the
    replay's lost share. Chunk by chunk of samples (summed in a fixed order). Returns
    (share, gx, gy, gz).
    """
    n = cx.size
    S = ball.shape[0]
    top = 2.0 * r_B
    nchunk = (S + SMOOTH_CHUNK - 1) // SMOOTH_CHUNK
    part = np.zeros((nchunk, 1 + 3 * n))  # per chunk: lost, then d/dx, d/dy, d/dz per camera
    kc = np.zeros(nchunk, np.int64)
    for q in range(nchunk):
        v = np.empty(n)
        dv = np.empty((n, 3))
        acc = part[q]
        for s in range(q * SMOOTH_CHUNK, min(S, (q + 1) * SMOOTH_CHUNK)):
            if not counted[s]:
                continue
            kc[q] += 1
            bx = ball[s, 0]
            by = ball[s, 1]
            for c in range(n):
                v[c] = 0.0
                dv[c, 0] = 0.0
                dv[c, 1] = 0.0
                dv[c, 2] = 0.0
                if vf[c, s] <= 0.0:
                    continue
                vc = vf[c, s]
                sx = gl[c, s, 0]
                sy = gl[c, s, 1]
                sz = gl[c, s, 2]
                for k in range(nrob[s]):
                    h = robots[s, k, 2]
                    if np.isnan(h):
                        h = h_team[int(robots[s, k, 4])]
                    rx = robots[s, k, 0]
                    ry = robots[s, k, 1]
                    th = robots[s, k, 3]
                    cl, ax, ay, az, end = _clearance(cx[c], cy[c], cz[c], bx, by, top, rx, ry,
                                                     h, th, r_R, front, width)  # fmt: skip
                    if cl >= width:
                        continue  # sigma = 1 (and sigma(end) = 1, end >= clearance)
                    sig, dsig = _smoothstep(cl / width)
                    if sig <= 0.0:
                        vc = 0.0
                        break
                    if end < width:  # relative to the ball's end: a robot beside the ball
                        vc /= _smoothstep(end / width)[0]  # hides it from no camera
                    vc *= sig
                    f = dsig / (sig * width)  # d log sigma / d clearance
                    sx += f * ax
                    sy += f * ay
                    sz += f * az
                if vc <= 0.0:
                    continue
                v[c] = vc
                dv[c, 0] = vc * sx
                dv[c, 1] = vc * sy
                dv[c, 2] = vc * sz
            lost = 1.0
            for c in range(n):
                lost *= 1.0 - v[c]
            acc[0] += lost
            if want_grad:
                for c in range(n):
                    others = 1.0
                    for j in range(n):
                        if j != c:
                            others *= 1.0 - v[j]
                    acc[1 + c] -= others * dv[c, 0]
                    acc[1 + n + c] -= others * dv[c, 1]
                    acc[1 + 2 * n + c] -= others * dv[c, 2]
    k_count = kc.sum()
    tot = np.zeros(1 + 3 * n)
    for q in range(nchunk):
        tot += part[q]
    if k_count == 0:
        return 0.0, np.zeros(n), np.zeros(n), np.zeros(n)
    tot /= k_count
    return tot[0], tot[1 : 1 + n].copy(), tot[1 + n : 1 + 2 * n].copy(), tot[1 + 2 * n :].copy()


# -- coverage holes ------------------------------------------------------------------------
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


# -- the lensless solve's restart, compiled whole ------------------------------------------
# The Python descent (camplan.core.search.descent.fletcher_reeves: projected Fletcher-Reeves
# with its strong-Wolfe line search) step for step, over E''' of the free cameras' (x, y):
# the same tests, constants and order of operations, without a Python step per iteration
# or per evaluation. It lives here, beside risk_value_grad, because numba's on-disk cache
# does not see a change to a kernel defined in another file. The Python descent stays the
# reference (the tests hold this to it) and serves every other objective. Vector products
# are sums in index order, where NumPy's dot may sum in another order: the iterates agree
# to rounding, not always to the last bit.
#: The line search's constants (as :func:`camplan.core.search.descent.line_search`).
FR_C1 = 1e-4
FR_C2 = 0.1


@njit(**EXACT_FLAGS)
def _fr_dot(a, b):
    s = 0.0
    for i in range(a.size):
        s += a[i] * b[i]
    return s


@njit(**EXACT_FLAGS)
def _fr_value(prob, v, g):
    """E''' of the cameras with the free ones at v (x0, y0, x1, y1, ...); their gradient
    by x and y into g, in the same order."""
    xr, yr, PT, cx0, cy0, free, A, B, dA, dB = prob
    cx = cx0.copy()
    cy = cy0.copy()
    for k in range(free.size):
        cx[free[k]] = v[2 * k]
        cy[free[k]] = v[2 * k + 1]
    f, gx, gy, _ = risk_value_grad(xr, yr, PT, cx, cy, A, B, dA, dB)
    for k in range(free.size):
        g[2 * k] = gx[free[k]]
        g[2 * k + 1] = gy[free[k]]
    return f


@njit(**EXACT_FLAGS)
def _fr_max_step(v, p, lo, hi):
    """Largest alpha with lo <= v + alpha p <= hi."""
    up = np.inf
    down = np.inf
    for i in range(v.size):
        if p[i] > 0:
            up = min(up, (hi[i] - v[i]) / p[i])
        elif p[i] < 0:
            down = min(down, (lo[i] - v[i]) / p[i])
    return max(0.0, min(up, down))


@njit(**EXACT_FLAGS)
def _fr_projected(g, v, lo, hi):
    pg = g.copy()
    for i in range(g.size):
        if (v[i] <= lo[i] and g[i] > 0) or (v[i] >= hi[i] and g[i] < 0):
            pg[i] = 0.0
    return pg


@njit(**EXACT_FLAGS)
def _fr_phi(prob, v, p, a, count):
    """(f, g, dphi) at v + a p; counts the evaluation in count[0]."""
    x = v + a * p
    g = np.empty(v.size)
    f = _fr_value(prob, x, g)
    count[0] += 1
    return f, g, _fr_dot(g, p)


@njit(**EXACT_FLAGS)
def _fr_zoom(prob, v, p, f0, dphi0, lo, hi, f_lo, g_lo, dphi_lo, f_hi, evals, max_evals, count):
    best_a, best_f, best_g = lo, f_lo, g_lo
    while evals < max_evals:
        span = hi - lo
        # Quadratic through f_lo, dphi_lo and f_hi, kept away from the ends.
        denom = 2.0 * (f_hi - f_lo - dphi_lo * span)
        a = lo - dphi_lo * span * span / denom if denom != 0 else lo + 0.5 * span
        e1 = lo + 0.1 * span
        e2 = hi - 0.1 * span
        a_min = min(e1, e2)
        a_max = max(e1, e2)
        if not (a_min <= a <= a_max):
            a = lo + 0.5 * span
        f, g, dphi = _fr_phi(prob, v, p, a, count)
        evals += 1
        if f > f0 + FR_C1 * a * dphi0 or f >= f_lo:
            hi, f_hi = a, f
        else:
            best_a, best_f, best_g = a, f, g
            if abs(dphi) <= -FR_C2 * dphi0:
                return best_a, best_f, best_g
            if dphi * (hi - lo) >= 0:
                hi, f_hi = lo, f_lo
            lo, f_lo, g_lo, dphi_lo = a, f, g, dphi
        if abs(hi - lo) <= 1e-12 * max(1.0, abs(lo)):
            break
    return best_a, best_f, best_g


@njit(**EXACT_FLAGS)
def _fr_line_search(prob, v, p, f0, g0, alpha1, amax, max_evals, count):
    """Strong-Wolfe line search on alpha in (0, amax]: (alpha, f, g), alpha 0 when no
    point of sufficient decrease was found."""
    dphi0 = _fr_dot(g0, p)
    evals = 0
    a_prev, f_prev, g_prev, dphi_prev = 0.0, f0, g0, dphi0
    a = min(alpha1, amax)
    while evals < max_evals and a > 0:
        f, g, dphi = _fr_phi(prob, v, p, a, count)
        evals += 1
        if f > f0 + FR_C1 * a * dphi0 or (a_prev > 0 and f >= f_prev):
            return _fr_zoom(prob, v, p, f0, dphi0, a_prev, a, f_prev, g_prev, dphi_prev, f, evals,
                         max_evals, count)  # fmt: skip
        if abs(dphi) <= -FR_C2 * dphi0:
            return a, f, g
        if dphi >= 0:
            return _fr_zoom(prob, v, p, f0, dphi0, a, a_prev, f, g, dphi, f_prev, evals,
                         max_evals, count)  # fmt: skip
        if a >= amax:
            return a, f, g  # sufficient decrease up to the bound of the search range
        a_prev, f_prev, g_prev, dphi_prev = a, f, g, dphi
        a = min(2.0 * a, amax)
    return a_prev, f_prev, g_prev


@njit(**EXACT_FLAGS)
def fletcher_reeves_restart(prob, v, lo, hi, rtol, max_iter, initial_move, line_evals):
    """One descent from v (see the section's head): returns (f, v, iterations, evaluations, the
    value after each iteration (iterations,), the point after each (iterations, dim))."""
    count = np.zeros(1, np.int64)
    g = np.empty(v.size)
    f = _fr_value(prob, v, g)
    count[0] += 1
    v = v.copy()
    pg = _fr_projected(g, v, lo, hi)
    p = -pg
    fs = np.empty(min(max_iter, 64))
    vs = np.empty((fs.size, v.size))
    small = 0
    alpha_prev = -1.0  # none yet
    slope_prev = 0.0
    it = 0
    steepest = True
    while it < max_iter:
        slope = _fr_dot(pg, p)
        if not slope < 0:  # not a descent direction: restart along steepest descent
            p = -pg
            slope = -_fr_dot(pg, pg)
            steepest = True
            if slope == 0:
                break
        amax = _fr_max_step(v, p, lo, hi)
        if amax <= 0:
            if steepest:
                break
            p = -pg
            steepest = True
            continue
        if alpha_prev < 0:
            alpha1 = initial_move / max(np.max(np.abs(p)), 1e-300)
        else:
            alpha1 = alpha_prev * slope_prev / slope
        alpha, f_new, g_new = _fr_line_search(prob, v, p, f, g, alpha1, amax, line_evals, count)
        if alpha <= 0:
            if steepest:
                break
            p = -pg  # the CG direction failed; try steepest descent once
            steepest = True
            continue
        v = np.minimum(np.maximum(v + alpha * p, lo), hi)
        it += 1
        decrease = f - f_new
        f, g = f_new, g_new
        if it > fs.size:  # room for more iterates
            fs2 = np.empty(2 * fs.size)
            fs2[: fs.size] = fs
            vs2 = np.empty((fs2.size, v.size))
            vs2[: fs.size] = vs
            fs, vs = fs2, vs2
        fs[it - 1] = f
        vs[it - 1] = v
        small = small + 1 if decrease <= rtol * max(abs(f), 1e-12) else 0
        if small >= 3:
            break
        pg_new = _fr_projected(g, v, lo, hi)
        gg_old = _fr_dot(pg, pg)
        gg_new = _fr_dot(pg_new, pg_new)
        beta = gg_new / gg_old if gg_old > 0 else 0.0  # Fletcher-Reeves
        # Restart on a new active bound, and (Powell) when successive gradients are far
        # from orthogonal, where FR is known to jam.
        if alpha >= amax or abs(_fr_dot(pg_new, pg)) >= 0.2 * gg_new:
            beta = 0.0
        p = -pg_new + beta * p
        for i in range(v.size):
            if (v[i] <= lo[i] and p[i] < 0) or (v[i] >= hi[i] and p[i] > 0):
                p[i] = 0.0
        steepest = beta == 0.0
        pg = pg_new
        alpha_prev, slope_prev = alpha, slope
    return f, v, it, count[0], fs[:it].copy(), vs[:it].copy()
