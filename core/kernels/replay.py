"""numba kernels of the exact replay: whether a robot hides the ball from a camera, the
ball inside a robot, and which cameras see the ball at each sample. Call them through
:mod:`camplan.core.replay.exact`."""

from __future__ import annotations

import numpy as np
from numba import njit

from camplan.core.kernels.flags import FLAGS, PARALLEL_FLAGS
from camplan.core.kernels.views import camera_frame, distorted_band, sees_k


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
    the kernels' one (:func:`camera_frame`), compared multiplied out (|n_u| <= t_u depth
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
                sure, maybe = distorted_band(tu, tv, K[c])
                band = False
                for t in range(s1 - s0):
                    nu, nv, depth = camera_frame(bx[t], by[t], r_B, c, cx, cy, cz, U, V, AX)
                    au = abs(nu)
                    av = abs(nv)
                    vis[t] = (depth > 0.0) & (au <= sure * tu * depth) & (av <= sure * tv * depth)
                    band |= (depth > 0.0) & ~vis[t] & (au <= maybe * tu * depth) & (
                        av <= maybe * tv * depth)  # fmt: skip
                if band:
                    for t in range(s1 - s0):
                        if not vis[t]:
                            vis[t] = sees_k(bx[t], by[t], r_B, c, cx, cy, cz, U, V, AX, TU,
                                             TV, K, LIM)  # fmt: skip
            else:
                for t in range(s1 - s0):
                    nu, nv, depth = camera_frame(bx[t], by[t], r_B, c, cx, cy, cz, U, V, AX)
                    vis[t] = (depth > 0.0) & (abs(nu) <= tu * depth) & (abs(nv) <= tv * depth)
            out[c, s0:s1] = vis & ok[s0:s1]
        for s in range(s0, s1):
            if nrob[s] == 0:
                continue
            for c in range(n):
                if out[c, s] and _blocked(cx[c], cy[c], cz[c], BX[s], BY[s], top, robots,
                                          nrob, s, r_R, front, h_team):  # fmt: skip
                    out[c, s] = False
