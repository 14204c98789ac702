"""The flame extension of SPH: flame test, diffusions, reaction, buoyancy (paper 4.3-4.7).

Pair terms are inlined into the fused neighbour pass of `sph.interaction_pass`; the per-particle
terms are applied by `simulation.integrate`. Each has a numpy O(N^2) twin in tests/oracles.py.
"""
import math

from numba import njit

LAPLACIAN_MUELLER = 0
LAPLACIAN_BROOKSHAW = 1


@njit(inline="always", cache=True)
def is_flame(T, F, t_ignite, f_min):
    """Flame particle (paper 4.3): hotter than T_ignite and holding more fuel than F_min."""
    return T > t_ignite and F > f_min


@njit(inline="always", cache=True)
def laplacian_weight(r, h, c_lapl_visc, c_grad_poly6, kind):
    """w_ij >= 0 such that lapl A_i ~ sum_j V_j (A_j - A_i) w_ij.

    kind 0: the paper's reading, w = lapl W_viscosity (Müller 2003, eq. 22).
    kind 1: Brookshaw 1985 / Cleary and Monaghan 1999,
            w = -2 (r . grad W) / (|r|^2 + 0.01 h^2), with the poly6 gradient: smooth and
            bounded near r = 0 (the spiky gradient's weight peaks there, which the accuracy
            study showed costs it convergence). Both integrate to the exact Laplacian of a
            quadratic (Brookshaw's within its 0.01 h^2 regulariser).
    """
    if kind == LAPLACIAN_BROOKSHAW:
        q = h * h - r * r
        return -2.0 * c_grad_poly6 * q * q * r * r / (r * r + 0.01 * h * h)
    return c_lapl_visc * (h - r)


@njit(inline="always", cache=True)
def heat_diffusion_pair(k_h, vol_j, T_i, T_j, w_ij):
    """dT_i/dt += k_h (m_j/rho_j) (T_j - T_i) lapl W_ij (paper 4.5)."""
    return k_h * vol_j * (T_j - T_i) * w_ij


@njit(inline="always", cache=True)
def fuel_diffusion_pair(k_f, vol_j, T_i, T_j, F_i, F_j, w_ij):
    """dF_i/dt += k_f ((T_i + T_j)/2) (F_j - F_i) (m_j/rho_j) lapl W_ij (paper 4.6; the paper's
    sum over i is read as a sum over j)."""
    return k_f * 0.5 * (T_i + T_j) * (F_j - F_i) * vol_j * w_ij


@njit(inline="always", cache=True)
def reaction_rate(T, F, k_rs):
    """S = k_rs T F (paper 4.7); the caller applies it to flame particles only."""
    return k_rs * T * F


@njit(inline="always", cache=True)
def buoyancy_acceleration(T, t_amb, k_buo):
    """f_buo = k_buo (T - T_amb) z (paper 4.4), read as an acceleration [m/s^2] added to a_z:
    gravity on the gas is cancelled by the ambient air, so this is the net vertical force."""
    return k_buo * (T - t_amb)


@njit(inline="always", cache=True)
def wind_relaxation_factor(dt, tau):
    """Exact decay of v - v_wind over dt for dv/dt = (v_wind - v)/tau: the unsimulated ambient air
    drags the gas toward its velocity. exp() keeps it stable for any dt; tau = 0 disables it."""
    if tau <= 0.0:
        return 1.0
    return math.exp(-dt / tau)
