"""Pair terms of base SPH (Müller, Charypar and Gross 2003; MODEL.md section 1), inlined into
the fused passes of engine/models/ (each model's density pass and force-and-integrate pass).
"""
from numba import njit

from .kernels import grad_spiky_factor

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


@njit(inline="always", cache=True)
def momentum_pair(i, j, r0, r1, r2, r, r_min, vol_j, p_i, p_j, dv0, dv1, dv2, h, c_grad_spiky,
                  lap, mu):
    """The pressure and viscosity force of j on i (per unit mass of i times rho_i), the two
    pair terms above; dv = v_j - v_i, lap = lapl W_visc(r). Coincident particles have no
    direction to push apart along: a fixed axis per pair, with opposite signs for i and j
    (momentum still balances)."""
    f0 = 0.0
    f1 = 0.0
    f2 = 0.0
    if r > r_min:
        fp = pressure_force_pair(vol_j, p_i, p_j, grad_spiky_factor(r, h, c_grad_spiky))
        f0 = fp * r0
        f1 = fp * r1
        f2 = fp * r2
    else:
        axis, sign = coincident_pair_axis(i, j)
        fp = pressure_force_pair(vol_j, p_i, p_j,
                                 grad_spiky_factor(r_min, h, c_grad_spiky)) * r_min
        if axis == 0:
            f0 = fp * sign
        elif axis == 1:
            f1 = fp * sign
        else:
            f2 = fp * sign
    fv = viscosity_force_pair(mu, vol_j, lap)
    return f0 + fv * dv0, f1 + fv * dv1, f2 + fv * dv2


@njit(inline="always", cache=True)
def carry(s, f, i, dt, clear_normal):
    """A particle the pass does not integrate (a solid, ghost air): it keeps its state and moves
    with the velocity it was given (paper 5.3)."""
    for d in range(3):
        f.x[i, d] = s.x[i, d] + s.v[i, d] * dt
        f.v[i, d] = s.v[i, d]
        f.acc[i, d] = 0.0
        if clear_normal:
            f.normal[i, d] = 0.0
    f.T[i] = s.T[i]
    f.F[i] = s.F[i]
    f.Y[i] = s.Y[i]
    f.solid[i] = s.solid[i]
