"""Numpy O(N^2) twins of the engine's SPH and flame terms: test oracles only (DESIGN.md ex. 3).

Written from MODEL.md's equations directly, sharing no code with the engine."""
import math

import numpy as np


def pair_geometry(x, h):
    r = x[:, None, :] - x[None, :, :]          # r_ij = x_i - x_j
    d = np.sqrt((r ** 2).sum(-1))
    inside = d < h
    return r, d, inside


def density(x, m, h):
    r, d, inside = pair_geometry(x, h)
    w = 315 / (64 * math.pi * h ** 9) * np.where(inside, h * h - d * d, 0.0) ** 3
    return m * w.sum(1)


def accelerations(x, v, rho, p, m, h, mu, solid=None):
    """Gas accelerations; a solid neighbour j mirrors the pressure of i (p_j := p_i)."""
    r, d, inside = pair_geometry(x, h)
    np.fill_diagonal(inside, False)
    safe = np.where(d > 0, d, 1.0)
    grad = (-45 / (math.pi * h ** 6) * np.where(inside, (h - d) ** 2, 0.0) / safe)[..., None] * r
    p_j = np.broadcast_to(p[None, :], inside.shape)
    if solid is not None:
        p_j = np.where(solid[None, :], p[:, None], p_j)
    fp = -(m * (p[:, None] + p_j) / (2 * rho[None, :]))[..., None] * grad
    lap = np.where(inside, 45 / (math.pi * h ** 6) * (h - d), 0.0)
    fv = mu * (m / rho[None, :] * lap)[..., None] * (v[None, :, :] - v[:, None, :])
    return (fp.sum(1) + fv.sum(1)) / rho[:, None]


def color_normal(x, rho, m, h):
    r, d, inside = pair_geometry(x, h)
    np.fill_diagonal(inside, False)
    g = -945 / (32 * math.pi * h ** 9) * np.where(inside, (h * h - d * d) ** 2, 0.0)
    return ((m / rho[None, :] * g)[..., None] * r).sum(1)


def laplacian_weights(x, h, kind):
    r, d, inside = pair_geometry(x, h)
    np.fill_diagonal(inside, False)
    if kind == "brookshaw":
        grad_dot_r = -945 / (32 * math.pi * h ** 9) * (h * h - d * d) ** 2 * d * d
        w = -2 * grad_dot_r / (d * d + 0.01 * h * h)
    else:
        w = 45 / (math.pi * h ** 6) * (h - d)
    return np.where(inside, w, 0.0)


def heat_rate(x, rho, T, m, h, k_h, kind="mueller"):
    w = laplacian_weights(x, h, kind)
    return k_h * (m / rho[None, :] * (T[None, :] - T[:, None]) * w).sum(1)


def fuel_rate(x, rho, T, F, m, h, k_f, kind="mueller"):
    w = laplacian_weights(x, h, kind)
    t_pair = 0.5 * (T[:, None] + T[None, :])
    return k_f * (t_pair * (F[None, :] - F[:, None]) * m / rho[None, :] * w).sum(1)


def heat_rate_symmetric(x, rho, T, m, h, k_h, kind="mueller"):
    """Physical model: dT_i/dt = k_h sum_j 2 m / (rho_i + rho_j) (T_j - T_i) w_ij."""
    w = laplacian_weights(x, h, kind)
    vol = 2 * m / (rho[:, None] + rho[None, :])
    return k_h * (vol * (T[None, :] - T[:, None]) * w).sum(1)
