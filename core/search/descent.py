"""Projected Fletcher-Reeves descent with a strong-Wolfe line search, on a box.

Nothing here knows what the variables are: ``fun(v)`` returns the value and gradient
at ``v``, ``lo`` and ``hi`` bound every variable, and an optional ``project`` maps a
point back onto a constraint set after each step. The solver descends over camera
positions with it (:mod:`camplan.core.solver`), the replay over the smoothed lost share
(:mod:`camplan.core.replay`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Step(NamedTuple):
    """One iteration of the descent: its number, the value there and the point (a frozen
    record; it unpacks as (iteration, value, point))."""

    iteration: int
    value: float
    point: np.ndarray


def max_step(v, p, lo, hi) -> float:
    """Largest alpha with lo <= v + alpha p <= hi."""
    with np.errstate(divide="ignore", invalid="ignore"):
        up = np.where(p > 0, (hi - v) / p, np.inf)
        down = np.where(p < 0, (lo - v) / p, np.inf)
    return float(max(0.0, min(up.min(initial=np.inf), down.min(initial=np.inf))))


def projected(g, v, lo, hi):
    """Gradient with the components that would push a variable through its bound zeroed."""
    pg = g.copy()
    pg[(v <= lo) & (g > 0)] = 0.0
    pg[(v >= hi) & (g < 0)] = 0.0
    return pg


def line_search(fun, v, p, f0, g0, alpha1, amax, c1=1e-4, c2=0.1, max_evals=25):
    """Strong-Wolfe line search (Nocedal & Wright, Algs. 3.5/3.6) on alpha in (0, amax].

    Returns (alpha, f, g); alpha = 0 when no point with sufficient decrease was found.
    c2 < 1/2 keeps Fletcher-Reeves directions descending.
    """
    dphi0 = float(g0 @ p)
    evals = 0

    def phi(a):
        f, g = fun(v + a * p)
        return f, g, float(g @ p)

    def zoom(lo, hi, f_lo, g_lo, dphi_lo, f_hi):
        nonlocal evals
        best = (lo, f_lo, g_lo)
        while evals < max_evals:
            span = hi - lo
            # Quadratic through f_lo, dphi_lo and f_hi, kept away from the ends.
            denom = 2.0 * (f_hi - f_lo - dphi_lo * span)
            a = lo - dphi_lo * span * span / denom if denom != 0 else lo + 0.5 * span
            a_min, a_max = sorted((lo + 0.1 * span, hi - 0.1 * span))
            if not (a_min <= a <= a_max):
                a = lo + 0.5 * span
            f, g, dphi = phi(a)
            evals += 1
            if f > f0 + c1 * a * dphi0 or f >= f_lo:
                hi, f_hi = a, f
            else:
                best = (a, f, g)
                if abs(dphi) <= -c2 * dphi0:
                    return best
                if dphi * (hi - lo) >= 0:
                    hi, f_hi = lo, f_lo
                lo, f_lo, g_lo, dphi_lo = a, f, g, dphi
            if abs(hi - lo) <= 1e-12 * max(1.0, abs(lo)):
                break
        return best

    a_prev, f_prev, g_prev, dphi_prev = 0.0, f0, g0, dphi0
    a = min(alpha1, amax)
    while evals < max_evals and a > 0:
        f, g, dphi = phi(a)
        evals += 1
        if f > f0 + c1 * a * dphi0 or (a_prev > 0 and f >= f_prev):
            return zoom(a_prev, a, f_prev, g_prev, dphi_prev, f)
        if abs(dphi) <= -c2 * dphi0:
            return a, f, g
        if dphi >= 0:
            return zoom(a, a_prev, f, g, dphi, f_prev)
        if a >= amax:
            return a, f, g  # sufficient decrease up to the bound of the search range
        a_prev, f_prev, g_prev, dphi_prev = a, f, g, dphi
        a = min(2.0 * a, amax)
    return (a_prev, f_prev, g_prev)


def fletcher_reeves(fun, v, lo, hi, rtol, max_iter, initial_move, project=None,
                     line_evals=25):  # fmt: skip
    """One descent from ``v``; at most ``line_evals`` evaluations per line search.

    Yields a :class:`Step` per iteration; returns (f, v, iterations).
    """
    f, g = fun(v)
    pg = projected(g, v, lo, hi)
    p = -pg
    small = 0
    alpha_prev = None
    slope_prev = None
    it = 0
    steepest = True
    while it < max_iter:
        slope = float(pg @ p)
        if not slope < 0:  # not a descent direction: restart along steepest descent
            p = -pg
            slope = -float(pg @ pg)
            steepest = True
            if slope == 0:
                break
        amax = max_step(v, p, lo, hi)
        if amax <= 0:
            if steepest:
                break
            p = -pg
            steepest = True
            continue
        if alpha_prev is None:
            alpha1 = initial_move / max(float(np.abs(p).max()), 1e-300)
        else:
            alpha1 = alpha_prev * slope_prev / slope  # N&W (3.60)
        alpha, f_new, g_new = line_search(fun, v, p, f, g, alpha1, amax, max_evals=line_evals)
        if alpha <= 0:
            if steepest:
                break
            p = -pg  # the CG direction failed; try steepest descent once
            steepest = True
            continue
        v = np.clip(v + alpha * p, lo, hi)
        if project is not None:
            v = project(v)
            f_new, g_new = fun(v)
        it += 1
        decrease = f - f_new
        f, g = f_new, g_new
        yield Step(it, f, v)
        small = small + 1 if decrease <= rtol * max(abs(f), 1e-12) else 0
        if small >= 3:
            break
        pg_new = projected(g, v, lo, hi)
        gg_old = float(pg @ pg)
        gg_new = float(pg_new @ pg_new)
        beta = gg_new / gg_old if gg_old > 0 else 0.0  # Fletcher-Reeves
        # Restart on a new active bound, and (Powell) when successive gradients are far
        # from orthogonal, where FR is known to jam.
        if alpha >= amax or abs(float(pg_new @ pg)) >= 0.2 * gg_new:
            beta = 0.0
        p = -pg_new + beta * p
        p[(v <= lo) & (p < 0)] = 0.0
        p[(v >= hi) & (p > 0)] = 0.0
        steepest = beta == 0.0
        pg = pg_new
        alpha_prev, slope_prev = alpha, slope
    return f, v, it
