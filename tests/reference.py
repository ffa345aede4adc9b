"""Slow, obviously-correct NumPy references, written straight from the paper's equations."""

import numpy as np

from camplan.core.kernels import views as view_kernels


def d_reference(x, y, cameras, r_R=90.0, z_R=150.0, r_B=21.5):
    """d_i for every camera and raster point, shape (N, nx, ny), per Eqs. 3-8."""
    X, Y = np.meshgrid(np.asarray(x, float), np.asarray(y, float), indexing="ij")
    out = []
    for x_C, y_C, z_C in np.asarray(cameras, float):
        u_R = np.sqrt((X - x_C) ** 2 + (Y - y_C) ** 2)  # Eq. 3
        u_0 = z_C * (u_R + r_R) / (z_C - z_R)  # grazing ray hits the floor (Eq. 6)
        u_B = u_0 * (1 - 2 * r_B / z_C)  # farthest hidden ball centre (Eq. 7)
        d = u_B - u_R - r_R - r_B  # Eq. 8
        out.append(np.where(d > 0, d, 0.0))
    return np.array(out)


def risk_map_reference(x, y, cameras, **model):
    return d_reference(x, y, cameras, **model).min(axis=0)  # Eq. 10


def E_reference(x, y, P, cameras, **model):
    return float((risk_map_reference(x, y, cameras, **model) * P).sum())  # Eq. 11


def gradient_fd(x, y, P, cameras, h=1e-3, **model):
    """Central finite differences of the reference E''' with respect to every x, y, z."""
    c = np.asarray(cameras, float)
    g = np.zeros_like(c)
    for i in range(c.shape[0]):
        for k in range(3):
            cp = c.copy()
            cm = c.copy()
            cp[i, k] += h
            cm[i, k] -= h
            g[i, k] = (E_reference(x, y, P, cp, **model) - E_reference(x, y, P, cm, **model)) / (
                2 * h
            )
    return g


def axes_reference(pitch, yaw, roll):
    """Camera axes (u width, v height, a optical) from the documented rotations, by matrices:
    pitch about the image-height axis (tilting the view toward +u), then roll about the
    tilted image-width axis (toward +v), then yaw about the vertical."""
    p, r, y = np.radians([pitch, roll, yaw])

    def rot(axis, t):
        axis = np.asarray(axis, float) / np.linalg.norm(axis)
        K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
        return np.eye(3) + np.sin(t) * K + (1 - np.cos(t)) * K @ K  # Rodrigues

    u, v, a = np.array([1.0, 0, 0]), np.array([0, 1.0, 0]), np.array([0, 0, -1.0])
    R1 = rot(v, -p)  # about +v by -p moves a = -z toward +u
    u, a = R1 @ u, R1 @ a
    R2 = rot(u, r)  # about the tilted u by +r moves a toward +v
    v, a = R2 @ v, R2 @ a
    R3 = rot([0, 0, 1.0], y)
    return R3 @ u, R3 @ v, R3 @ a


def seen_reference(x, y, cam, lens_tan, axes, h):
    """(nx, ny) bool: does the camera see the raster points at height h (pinhole model)."""
    X, Y = np.meshgrid(x, y, indexing="ij")
    u, v, a = axes
    W = np.stack([X - cam[0], Y - cam[1], np.full_like(X, h - cam[2])], axis=-1)
    depth = W @ a
    with np.errstate(divide="ignore", invalid="ignore"):
        xu = (W @ u) / depth
        xv = (W @ v) / depth
    return (depth > 0) & (np.abs(xu) <= lens_tan[0]) & (np.abs(xv) <= lens_tan[1])


def sees_points_reference(position, lens, orientation, points, height):
    """(M,) bool: does a camera at ``position`` with ``lens`` (None: sees everything) and
    ``orientation`` see each (x, y) of ``points`` at z = ``height`` (pinhole model)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    if lens is None:
        return np.ones(len(pts), bool)
    c = np.asarray(position, dtype=float)
    u, v, a = orientation.axes()
    w = np.column_stack([pts - c[:2], np.full(len(pts), height - c[2])])
    depth = w @ a
    tu, tv = lens.tan_half
    with np.errstate(divide="ignore", invalid="ignore"):
        xu = (w @ u) / depth
        xv = (w @ v) / depth
    return (depth > 0) & (np.abs(xu) <= tu) & (np.abs(xv) <= tv)


def E_views_reference(x, y, P, cameras, seen, required, r_R=90.0, z_R=150.0, r_B=21.5):
    """E''' with limited views: min d over the cameras that see a point; an unseen point
    outside the required area scored by the nearest camera; unseen required points: 0
    here (they carry the hole penalty instead). Returns (E, the unseen required points'
    share of the raster: holes are priced by area, whatever P says there)."""
    d = d_reference(x, y, cameras, r_R, z_R, r_B)  # (N, nx, ny)
    seen = np.asarray(seen)  # (N, nx, ny)
    d_seen = np.where(seen, d, np.inf).min(axis=0)
    any_seen = seen.any(axis=0)
    risk = np.where(any_seen, d_seen, np.where(required, 0.0, d.min(axis=0)))
    return float((risk * P).sum()), float((required & ~any_seen).sum() / P.size)


def replay_seen_reference(cams, in_view, ball, ok, robots, nrob, r_R, r_B, steps=4000, front=None):
    """(S, N) bool by sampling the camera-to-ball-top segment densely: a point of the
    segment inside a robot (horizontal distance <= r_R, height <= the robot's and, when
    ``front`` is given and the robot has an orientation (robots[s, k, 3]), behind its flat
    front: (p - c).u <= front) blocks it. ``in_view`` (S, N): whether the ball lies in
    each camera's view."""
    S, N = in_view.shape
    out = np.zeros((S, N), bool)
    t = np.linspace(0.0, 1.0, steps)
    for s in range(S):
        if not ok[s]:
            continue
        top = np.array([ball[s, 0], ball[s, 1], 2 * r_B])
        for c in range(N):
            if not in_view[s, c]:
                continue
            P = cams[c][None, :] + t[:, None] * (top - cams[c])[None, :]
            blocked = False
            for k in range(nrob[s]):
                rx, ry, h = robots[s, k, :3]
                d2 = (P[:, 0] - rx) ** 2 + (P[:, 1] - ry) ** 2
                inside = (d2 <= r_R**2) & (P[:, 2] <= h)
                if front is not None and robots.shape[2] > 3 and not np.isnan(robots[s, k, 3]):
                    th = robots[s, k, 3]
                    inside &= (P[:, 0] - rx) * np.cos(th) + (P[:, 1] - ry) * np.sin(th) <= front
                if np.any(inside):
                    blocked = True
                    break
            out[s, c] = not blocked
    return out


def clearance_reference(cam, ball_top, robot, r_R, front, iters=90):
    """The clearance of the segment camera -> ball top from one robot (x, y, height,
    orientation): min over t in [0, 1] of max(horizontal distance to the axis - r_R,
    offset along the heading - front (when it has one), height - the robot's), found by
    ternary search (the function is convex in t), and the same max at t = 1 (the ball)."""
    cam = np.asarray(cam, float)
    top = np.asarray(ball_top, float)
    rx, ry, h, th = (float(v) for v in robot[:4])

    def phi(t):
        p = cam + t * (top - cam)
        f = np.hypot(p[0] - rx, p[1] - ry) - r_R
        f = max(f, p[2] - h)
        if front < r_R and not np.isnan(th):
            f = max(f, (p[0] - rx) * np.cos(th) + (p[1] - ry) * np.sin(th) - front)
        return f

    lo, hi = 0.0, 1.0
    for _ in range(iters):
        a, b = lo + (hi - lo) / 3, hi - (hi - lo) / 3
        if phi(a) <= phi(b):
            hi = b
        else:
            lo = a
    return min(phi(0.5 * (lo + hi)), phi(0.0), phi(1.0)), phi(1.0)


def smoothstep_reference(z):
    """The quintic smooth step from 0 at z = -1 to 1 at z = 1."""
    u = np.clip(0.5 * (np.asarray(z, float) + 1.0), 0.0, 1.0)
    return u**3 * (6 * u**2 - 15 * u + 10)


def view_margin_reference(cams, U, V, AX, TU, TV, K, LIM, ball, ok, r_B):
    """(N, S) how far inside each camera's view the ball lies (mm at its height), sample
    by sample from the kernels' own point test: (1 - s) (z_c - r_B) min(TU, TV); +inf for
    a camera without a lens, -inf behind a camera or for an unknown ball."""
    n, S = len(cams), len(ball)
    out = np.full((n, S), -np.inf)
    cx, cy, cz = (np.ascontiguousarray(cams[:, q]) for q in range(3))
    for c in range(n):
        for k in range(S):
            if not ok[k]:
                continue
            if not LIM[c]:
                out[c, k] = np.inf
                continue
            _g, si, _u, _v, depth = view_kernels._view(ball[k, 0], ball[k, 1], r_B, c, cx, cy, cz,
                                                   U, V, AX, TU, TV, K, LIM)  # fmt: skip
            if depth > 0:
                out[c, k] = (1.0 - si) * (cz[c] - r_B) * min(TU[c], TV[c])
    return out


def smooth_lost_reference(cams, margins, ball, counted, robots, nrob, r_R, r_B, front, h_team,
                          widths):  # fmt: skip
    """The smoothed lost share for each of ``widths``, written out sample by sample, camera
    by camera, robot by robot: v = sigma(margin / w) prod sigma(clearance / w) /
    sigma(end / w) (``margins`` from :func:`view_margin_reference`), lost = prod (1 - v),
    the mean over the counted samples."""
    widths = np.asarray(widths, float)
    total, k = np.zeros(widths.size), 0
    for s in range(ball.shape[0]):
        if not counted[s]:
            continue
        k += 1
        top = (ball[s, 0], ball[s, 1], 2 * r_B)
        lost = np.ones(widths.size)
        for c in range(len(cams)):
            v = np.zeros(widths.size)
            m = margins[c, s]
            if m > -np.inf:
                v[:] = 1.0 if m == np.inf else smoothstep_reference(m / widths)
                for j in range(nrob[s]):
                    rob = robots[s, j].astype(float)
                    if np.isnan(rob[2]):
                        rob[2] = h_team[int(rob[4])]
                    if rob[2] <= top[2]:
                        continue
                    cl, end = clearance_reference(cams[c], top, rob, r_R, front)
                    v *= smoothstep_reference(cl / widths) / smoothstep_reference(end / widths)
            lost *= 1.0 - v
        total += lost
    return total / k if k else total


# -- ssl-vision's radial distortion -------------------------------------------------------------
def distorted_radius_reference(r_u, k):
    """r_d with r_u = r_d (1 + k r_d^2) (ssl-vision's legacy model, in focal lengths): the
    root of k r^3 + r - r_u nearest r_u among the real non-negative ones, from numpy's
    polynomial roots (the companion matrix, not the kernels' Newton); NaN where there is
    none on the branch through 0 (k < 0 beyond its fold at r_d = 1 / sqrt(-3k))."""
    if k == 0 or r_u == 0:
        return float(r_u)
    roots = np.roots([k, 0.0, 1.0, -r_u])
    real = roots[np.abs(roots.imag) < 1e-9 * max(1.0, r_u)].real
    real = real[real >= 0]
    if k < 0:
        real = real[real <= 1 / np.sqrt(-3 * k)]
    if real.size == 0:
        return np.nan
    return float(real[np.argmin(np.abs(real - r_u))])


def ds_dimage_reference(xu, xv, tu, tv, k):
    """(ds/dxu, ds/dxv) of s = max(|xd| / tu, |yd| / tv) for the distorted image point
    (xd, yd) = rho (xu, xv), rho = r_d / r_u: rho times the deciding coordinate's sign
    over its tangent, plus that coordinate's share times rho's change along the radius
    (from r_u = r_d (1 + k r_d^2): dr_d / dr_u = 1 / (1 + 3 k r_d^2)). Beyond the largest
    undistorted radius of the image's points rho is held at its value there."""
    r = float(np.hypot(xu, xv))
    if abs(xu) / tu >= abs(xv) / tv:
        own, share = ((1.0 if xu > 0 else -1.0) / tu, 0.0), abs(xu) / tu
    else:
        own, share = (0.0, (1.0 if xv > 0 else -1.0) / tv), abs(xv) / tv
    if k == 0 or r == 0:
        return own
    R = np.hypot(tu, tv)  # the image's corners, the furthest image points
    r_max = R * (1 + k * R * R) if 1 + 3 * k * R * R > 0 else 2 / (3 * np.sqrt(-3 * k))
    if r >= r_max:  # held at its value there (outside the image whatever it is)
        rd = distorted_radius_reference(r_max * (1 - 1e-15), k)
        return ((rd / r_max) * own[0], (rd / r_max) * own[1])
    rd = distorted_radius_reference(r, k)
    rho = rd / r
    drho = (1.0 / (1.0 + 3.0 * k * rd * rd) - rho) / r
    return (rho * own[0] + share * drho * xu / r, rho * own[1] + share * drho * xv / r)


# -- the limited-view objective, point by point ------------------------------------------------
# The point test itself is the kernels' (compiled): at a view's edge its last bit decides,
# and Python's arithmetic may round the other way.
_view = view_kernels._view
OUTSIDE = view_kernels.OUTSIDE


def fov_objective_reference(
    xr,
    yr,
    PT,
    RW,
    cx,
    cy,
    cz,
    A,
    B,
    dA,
    dB,
    U,
    V,
    AX,
    TU,
    TV,
    K,
    LIM,
    h,
    k_req,
    hole,
    lam,
    want_grad,
):
    """The limited-view objective point by point and camera by camera (plain Python; the
    transcription the numba kernel had before it was split by rows): E''' with limited
    views, the penalised objective and its gradient by x, y, z.

    A point of the required area (hole weight RW > 0: by area, never by P_R) seen by
    m < k_req cameras costs, on top of its risk, RW * ((k_req - m) * hole + lam * (the
    k_req - m smallest g of the cameras that do not see it)). Returns (E, objective, gx,
    gy, gz, short_mass): E is Eq. 11 over the points some camera sees; short_mass is the
    hole weight (RW) of required points seen by fewer than k_req cameras. The gradient is
    that of the objective.
    """
    n = cx.size
    gx = np.zeros(n)
    gy = np.zeros(n)
    gz = np.zeros(n)
    risk = 0.0
    penalty = 0.0
    short = 0.0
    kmax = 8
    gs = np.empty(kmax)
    gi = np.empty(kmax, np.int64)
    for j in range(yr.size):
        y = yr[j]
        for i in range(xr.size):
            w = PT[j, i]
            rw = RW[j, i]
            if w == 0.0 and rw == 0.0:
                continue
            x = xr[i]
            best = np.inf
            bc = -1
            bu = 0.0
            any_d = np.inf  # min d over all cameras, seeing or not
            ac = -1
            au = 0.0
            m = 0
            ng = 0  # how many of the smallest outside-distances are kept in gs
            need = k_req if rw > 0.0 else 0
            for c in range(n):
                g, s, xu, xv, depth = _view(x, y, h, c, cx, cy, cz, U, V, AX, TU, TV, K, LIM)
                dx = x - cx[c]
                dy = y - cy[c]
                u = np.sqrt(dx * dx + dy * dy)
                d = A[c] * u + B[c]
                d = d if d > 0.0 else 0.0
                if d < any_d:
                    any_d = d
                    ac = c
                    au = u
                if g == 0.0:
                    m += 1
                    if d < best:
                        best = d
                        bc = c
                        bu = u
                elif need > 0:
                    # keep the need smallest g (insertion into a short sorted list)
                    if ng < need:
                        ng += 1
                    elif g >= gs[ng - 1]:
                        continue
                    q = ng - 1
                    while q > 0 and gs[q - 1] > g:
                        gs[q] = gs[q - 1]
                        gi[q] = gi[q - 1]
                        q -= 1
                    gs[q] = g
                    gi[q] = c
            if bc < 0 and rw == 0.0:
                # Unseen but not required (a margin): scored as in the paper, by the best
                # camera as if it saw the point, so that not seeing it earns nothing.
                best, bc, bu = any_d, ac, au
                risk += w * best
            elif bc >= 0:
                risk += w * best
            if bc >= 0 and want_grad and best > 0.0:
                c = bc
                if bu > 0.0:
                    kk = w * A[c] / bu
                    gx[c] += kk * (cx[c] - x)
                    gy[c] += kk * (cy[c] - y)
                gz[c] += w * (dA[c] * bu + dB[c])
            if m >= need:
                continue
            short += rw
            missing = need - m
            penalty += rw * hole * missing
            for q in range(min(missing, ng)):
                g = gs[q]
                penalty += rw * lam * min(g, OUTSIDE)
                if not want_grad or g >= OUTSIDE:
                    continue
                c = gi[q]
                g, s, xu, xv, depth = _view(x, y, h, c, cx, cy, cz, U, V, AX, TU, TV, K, LIM)
                tmin = min(TU[c], TV[c])
                # ds/dC through the image point; dxu/dC = (-u + xu a) / depth
                eu = (-U[c] + xu * AX[c]) / depth
                ev = (-V[c] + xv * AX[c]) / depth
                su, sv = ds_dimage_reference(xu, xv, TU[c], TV[c], K[c])
                f = rw * lam * tmin
                hz = cz[c] - h
                e = su * eu + sv * ev
                gx[c] += f * hz * e[0]
                gy[c] += f * hz * e[1]
                gz[c] += f * (hz * e[2] + (s - 1.0))
    return risk, risk + penalty, gx, gy, gz, short


def view_maps_reference(xr, yr, cx, cy, cz, U, V, AX, TU, TV, K, LIM, h, PIX):
    """Per raster point (ny, nx): how many cameras see it, and the best mm per pixel.

    PIX[c] is 1 / focal length in pixels of camera c (the coarser of width and height).
    A pinhole camera sees a floor patch dA at range r under the solid angle
    dA cos(theta) / r^2, and an image patch at angle phi off its axis spans
    dA_img cos(phi)^3 / f^2, so one pixel covers sqrt(cos(phi)^3 / cos(theta)) r / f mm
    (the geometric mean of its two sides; constant, (z - h) / f, for a straight-down
    camera). NaN where no camera with a lens sees the point.
    """
    n = cx.size
    count = np.zeros((yr.size, xr.size), np.int64)
    mmpx = np.full((yr.size, xr.size), np.nan)
    for j in range(yr.size):
        y = yr[j]
        for i in range(xr.size):
            x = xr[i]
            k = 0
            best = np.inf
            for c in range(n):
                g, s, xu, xv, depth = _view(x, y, h, c, cx, cy, cz, U, V, AX, TU, TV, K, LIM)
                if g == 0.0:
                    k += 1
                    if LIM[c]:
                        wx = x - cx[c]
                        wy = y - cy[c]
                        wz = h - cz[c]
                        r = np.sqrt(wx * wx + wy * wy + wz * wz)
                        cos_phi = depth / r  # ray against the optical axis
                        cos_theta = abs(wz) / r  # ray against the floor's normal
                        size = r * PIX[c] * np.sqrt(cos_phi**3 / cos_theta)
                        if K[c] != 0.0:
                            # a distorted pixel: (1 + 3 k r_d^2) the pinhole's along the
                            # radius, (1 + k r_d^2) across it
                            rd = distorted_radius_reference(np.hypot(xu, xv), K[c])
                            size *= np.sqrt((1 + 3 * K[c] * rd**2) * (1 + K[c] * rd**2))
                        if size < best:
                            best = size
            count[j, i] = k
            if best < np.inf:
                mmpx[j, i] = best
    return count, mmpx


def risk_fov_map_reference(xr, yr, cx, cy, cz, A, B, U, V, AX, TU, TV, K, LIM, h):
    """Per raster point (ny, nx): min of max(0, d) over the cameras that see it; NaN if none."""
    n = cx.size
    out = np.full((yr.size, xr.size), np.nan)
    for j in range(yr.size):
        y = yr[j]
        for i in range(xr.size):
            x = xr[i]
            best = np.inf
            for c in range(n):
                g, s, xu, xv, depth = _view(x, y, h, c, cx, cy, cz, U, V, AX, TU, TV, K, LIM)
                if g == 0.0:
                    dx = x - cx[c]
                    dy = y - cy[c]
                    d = A[c] * np.sqrt(dx * dx + dy * dy) + B[c]
                    d = d if d > 0.0 else 0.0
                    if d < best:
                        best = d
            if best < np.inf:
                out[j, i] = best
    return out


def central_differences(f, cams, h=1e-3):
    """(N, 3) central differences of the scalar f(cameras) in every camera's x, y and z."""
    fd = np.zeros_like(cams)
    for i in range(len(cams)):
        for k in range(3):
            cp, cm = cams.copy(), cams.copy()
            cp[i, k] += h
            cm[i, k] -= h
            fd[i, k] = (f(cp) - f(cm)) / (2 * h)
    return fd


def components_reference(mask):
    """The 4-connected components of a boolean (nx, ny) mask, by a plain breadth-first
    search: a list of sets of (i, j)."""
    from collections import deque

    nx, ny = mask.shape
    seen = np.zeros(mask.shape, bool)
    out = []
    for i in range(nx):
        for j in range(ny):
            if not mask[i, j] or seen[i, j]:
                continue
            comp, todo = set(), deque([(i, j)])
            seen[i, j] = True
            while todo:
                a, b = todo.popleft()
                comp.add((a, b))
                for p, q in ((a + 1, b), (a - 1, b), (a, b + 1), (a, b - 1)):
                    if 0 <= p < nx and 0 <= q < ny and mask[p, q] and not seen[p, q]:
                        seen[p, q] = True
                        todo.append((p, q))
            out.append(comp)
    return out


# -- ssl-vision's legacy camera model (camera_calibration.cpp), transcribed --------------


def ssl_rotation_reference(q):
    """ssl-vision's Quaternion(q0, q1, q2, q3) = (x, y, z, w), normalised, as the matrix
    its rotateVectorByQuaternion applies."""
    x, y, z, w = np.asarray(q, float) / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])  # fmt: skip


def ssl_radial_distortion_reference(ru, k):
    """radialDistortion: r_d for r_u, the real root of k r^3 + r - r_u = 0 in closed form
    (Cardano), and no distortion at all for k <= 0 (as ssl-vision does)."""
    if k <= np.finfo(float).tiny:
        return ru
    b = np.cbrt(-9.0 * k * k * ru + k * np.sqrt(k * (12.0 + 81.0 * k * ru * ru)))
    return (2.0 / 3.0) ** (1.0 / 3.0) / b - b / (18.0 ** (1.0 / 3.0) * k)


def ssl_field2image_reference(p, f, cx, cy, k, q, t):
    """field2image, one point: p_c = R p + t; (x, y) / z; distorted; f (.) + (cx, cy)."""
    pc = ssl_rotation_reference(q) @ np.asarray(p, float) + np.asarray(t, float)
    xu, yu = pc[0] / pc[2], pc[1] / pc[2]
    ru = np.hypot(xu, yu)
    rd = ssl_radial_distortion_reference(ru, k)
    s = rd / ru if ru > 0 else 1.0
    return np.array([f * xu * s + cx, f * yu * s + cy])


def ssl_image2field_reference(px, z, f, cx, cy, k, q, t):
    """image2field, one pixel: undistort r_u = r_d (1 + k r_d^2) (for any k), the ray
    (x_u, y_u, 1) turned back by R^-1, from the camera at -R^T t, cut with the plane z."""
    xd, yd = (px[0] - cx) / f, (px[1] - cy) / f
    rd = np.hypot(xd, yd)
    ru = rd * (1 + k * rd * rd)
    s = ru / rd if rd > 0 else 1.0
    R = ssl_rotation_reference(q)
    ray = R.T @ np.array([xd * s, yd * s, 1.0])
    c = -R.T @ np.asarray(t, float)
    lam = (z - c[2]) / ray[2]
    return c + lam * ray
