"""numba kernel of the lensless solve's restart, compiled whole (called by
:mod:`camplan.core.solver.lensless`)."""

from __future__ import annotations

import numpy as np
from numba import njit

from camplan.core.kernels.flags import EXACT_FLAGS
from camplan.core.kernels.risk import risk_value_grad

# The Python descent (camplan.core.search.descent.fletcher_reeves: projected Fletcher-Reeves
# with its strong-Wolfe line search) step for step, over E''' of the free cameras' (x, y):
# the same tests, constants and order of operations, without a Python step per iteration
# or per evaluation. The Python descent stays the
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
