"""Slow, obviously-correct NumPy references, written straight from the paper's equations."""

import numpy as np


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
