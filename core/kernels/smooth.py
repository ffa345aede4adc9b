"""numba kernels of the smoothed lost share: the replay's loss made differentiable (each
camera's clearance of the ball past every robot, smoothed) and its gradient. Call them
through :mod:`camplan.core.replay.smooth`."""

from __future__ import annotations

import numpy as np
from numba import njit

from camplan.core.kernels.flags import FLAGS, PARALLEL_FLAGS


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
def smooth_lost(cams, vf, gl, ball, counted, crowd, r_B, width, want_grad):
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
    (share, gx, gy, gz). ``cams``: the cameras' columns (convention.Columns); ``crowd``:
    the robots (convention.Robots).
    """
    cx, cy, cz = cams
    robots, nrob, r_R, front, h_team = crowd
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
