"""numba kernels of the cameras with limited views: the view of a camera (its frame, its lens'
distortion, the point test), the rows each view covers, E''' and its gradient with views
and the coverage requirement, and the maps of views, coverage and pixel size. Call them
through :mod:`camplan.core.vision.views`."""

from __future__ import annotations

import numpy as np
from numba import njit

from camplan.core.kernels.flags import EXACT_FLAGS, FLAGS, PARALLEL_FLAGS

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
def camera_frame(x, y, h, c, cx, cy, cz, U, V, AX):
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
    nu, nv, depth = camera_frame(x, y, h, c, cx, cy, cz, U, V, AX)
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
    sure, maybe = distorted_band(tu, tv, k)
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
    nu, nv, depth = camera_frame(x, y, h, c, cx, cy, cz, U, V, AX)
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
def sees_k(x, y, h, c, cx, cy, cz, U, V, AX, TU, TV, K, LIM):
    """:func:`_sees` for a lens of any distortion (:func:`_sees_distorted`)."""
    if not LIM[c]:
        return True
    nu, nv, depth = camera_frame(x, y, h, c, cx, cy, cz, U, V, AX)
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
def distorted_band(tu, tv, k):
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
    while lo > 0 and sees_k(xr[lo - 1], y, h, c, cx, cy, cz, U, V, AX, TU, TV, K, LIM):
        lo -= 1
    while lo <= hi and not sees_k(xr[lo], y, h, c, cx, cy, cz, U, V, AX, TU, TV, K, LIM):
        lo += 1
    while hi < nx - 1 and sees_k(xr[hi + 1], y, h, c, cx, cy, cz, U, V, AX, TU, TV, K, LIM):
        hi += 1
    while hi >= lo and not sees_k(xr[hi], y, h, c, cx, cy, cz, U, V, AX, TU, TV, K, LIM):
        hi -= 1
    return lo, hi


@njit(**FLAGS)
def _row_seen(xr, lo, hi, y, h, c, cx, cy, cz, U, V, AX, TU, TV, K, LIM, out):
    """out[i] = camera c sees the point i of the row at ``y``, for lo <= i <= hi (for a
    camera without distortion every point of its span). With distortion the pinhole's s
    of every point first, in a loop that vectorises; it settles the points outside the
    band between the pinhole rectangles that hold the view and that it holds
    (:func:`_distorted_bounds`, as in :func:`sees_k`), and the band's points get the
    exact test."""
    if K[c] == 0.0:
        for i in range(lo, hi + 1):
            out[i] = True
        return
    # s <= sure: seen; s > maybe: not seen; between: the exact test
    sure, maybe = distorted_band(TU[c], TV[c], K[c])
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
            out[i] = sees_k(xr[i], y, h, c, cx, cy, cz, U, V, AX, TU, TV, K, LIM)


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
