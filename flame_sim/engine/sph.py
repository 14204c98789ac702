"""Pair terms of base SPH (Müller, Charypar and Gross 2003; MODEL.md section 1), inlined into
the fused passes of engine/models/ (each model's density pass and force-and-integrate pass).
"""
from numba import njit

# Pairs closer than this fraction of h carry no direction: gradient terms skip them.
_MIN_DISTANCE_FRACTION = 1e-6


@njit(inline="always", cache=True)
def pressure_state_equation(rho, rho0, stiffness, clamp_negative):
    """p = k (rho - rho_0) [Müller 2003, eq. 12]. With clamp_negative, p >= 0: the cloud of gas
    particles has a free surface toward the unsimulated air, and negative pressure there would
    pull particles into clumps (tensile instability)."""
    p = stiffness * (rho - rho0)
    if clamp_negative and p < 0.0:
        return 0.0
    return p


@njit(inline="always", cache=True)
def pressure_force_pair(vol_j, p_i, p_j, spiky_factor):
    """f_i^p += -m_j (p_i + p_j) / (2 rho_j) grad W_spiky [Müller 2003, eq. 10]: scalar times r.
    vol_j = m_j / rho_j (one division per pair, shared by every term)."""
    return -0.5 * (p_i + p_j) * vol_j * spiky_factor


@njit(inline="always", cache=True)
def viscosity_force_pair(mu, vol_j, lapl):
    """f_i^v += mu m_j (v_j - v_i) / rho_j lapl W_visc [Müller 2003, eq. 14]: scalar times dv."""
    return mu * vol_j * lapl


@njit(inline="always", cache=True)
def color_normal_pair(vol_j, grad_poly6):
    """n_i += (m_j / rho_j) grad W_poly6 [Müller 2003, eq. 15]; points into the cloud."""
    return vol_j * grad_poly6


@njit(inline="always", cache=True)
def coincident_pair_axis(i, j):
    """An axis (0, 1, 2) shared by the pair and a sign that flips between (i, j) and (j, i)."""
    lo = min(i, j)
    hi = max(i, j)
    return (lo * 7 + hi * 13) % 3, (1.0 if i < j else -1.0)
