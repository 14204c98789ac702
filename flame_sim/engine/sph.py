"""Base SPH of Müller, Charypar and Gross 2003 (MODEL.md section 1) and the fused neighbour pass.

Two passes over the neighbour lists per step:
  density_pass      rho_i = sum_j m W_poly6, and the flame-neighbour count of paper 5.2.2;
  interaction_pass  pressure and viscosity accelerations, colour-field normal, and the heat and
                    fuel diffusion rates of paper 4.5-4.6, all from one visit of each pair.
"""
import math

from numba import njit, prange

from .combustion import (fuel_diffusion_pair, heat_diffusion_pair, is_flame,
                         laplacian_weight)
from .kernels import grad_poly6_factor, grad_spiky_factor, poly6
from .threads import PARALLEL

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


@njit(parallel=PARALLEL, cache=True)
def density_pass(x, T, F, solid, n, nbr, nbr_count, mass, h, c_poly6, rho0,
                 t_ignite, f_min, rho, flame_nbr_count):
    """rho_i = sum_j m_j W_poly6(r_ij), j = i included. Solid particles stand for a full-density
    wall: their density is rho_0 (so their pressure is 0) and they need no sum. Also counts
    flame particles among the neighbours (self included) while the pairs are visited, as paper
    5.2.2 asks."""
    h2 = h * h
    width = nbr.shape[1]
    for i in prange(n):
        if solid[i] >= 0:
            rho[i] = rho0
            flame_nbr_count[i] = 0
            continue
        s = 0.0
        flames = 0
        cnt = min(nbr_count[i], width)
        for k in range(cnt):
            j = nbr[i, k]
            r0 = x[i, 0] - x[j, 0]
            r1 = x[i, 1] - x[j, 1]
            r2 = x[i, 2] - x[j, 2]
            s += poly6(r0 * r0 + r1 * r1 + r2 * r2, h2, c_poly6)
            if is_flame(T[j], F[j], t_ignite, f_min):
                flames += 1
        rho[i] = s * mass
        flame_nbr_count[i] = flames


@njit(parallel=PARALLEL, cache=True)
def pressure_pass(rho, n, rho0, stiffness, clamp_negative, p):
    for i in prange(n):
        p[i] = pressure_state_equation(rho[i], rho0, stiffness, clamp_negative)


@njit(parallel=PARALLEL, cache=True)
def interaction_pass(x, v, rho, p, T, F, solid, n, nbr, nbr_count, mass, h, coeff, mu,
                     k_h, k_f, laplacian_kind, acc, normal, dTdt, dFdt):
    """Per particle: a_i = (f^p + f^v) / rho_i, the colour normal n_i, and dT/dt, dF/dt of the
    diffusions. Solids get only their normal (they are not integrated, paper 5.3).

    coeff = kernel_coefficients(h): [poly6, grad poly6, grad spiky, lapl viscosity].
    """
    h2 = h * h
    c_grad_poly6 = coeff[1]
    c_grad_spiky = coeff[2]
    c_lapl = coeff[3]
    r_min = _MIN_DISTANCE_FRACTION * h
    width = nbr.shape[1]
    for i in prange(n):
        is_gas = solid[i] < 0
        f0 = 0.0
        f1 = 0.0
        f2 = 0.0
        n0 = 0.0
        n1 = 0.0
        n2 = 0.0
        dT = 0.0
        dF = 0.0
        p_i = p[i]
        T_i = T[i]
        F_i = F[i]
        cnt = min(nbr_count[i], width)
        for k in range(cnt):
            j = nbr[i, k]
            if j == i:
                continue
            r0 = x[i, 0] - x[j, 0]
            r1 = x[i, 1] - x[j, 1]
            r2 = x[i, 2] - x[j, 2]
            rr = r0 * r0 + r1 * r1 + r2 * r2
            r = math.sqrt(rr)
            vol_j = mass / rho[j]
            # A wall mirrors the gas's own pressure (Akinci et al. 2012): it pushes back as
            # hard as the gas presses, although its own density is rho_0 by definition.
            p_j = p_i if solid[j] >= 0 else p[j]
            g = color_normal_pair(vol_j, grad_poly6_factor(rr, h2, c_grad_poly6))
            n0 += g * r0
            n1 += g * r1
            n2 += g * r2
            if not is_gas:
                continue
            if r > r_min:
                fp = pressure_force_pair(vol_j, p_i, p_j, grad_spiky_factor(r, h, c_grad_spiky))
                f0 += fp * r0
                f1 += fp * r1
                f2 += fp * r2
            else:
                # Coincident particles have no direction to push apart along: give each pair a
                # fixed axis, with opposite signs for i and j (momentum still balances).
                axis, sign = coincident_pair_axis(i, j)
                fp = pressure_force_pair(vol_j, p_i, p_j,
                                         grad_spiky_factor(r_min, h, c_grad_spiky)) * r_min
                if axis == 0:
                    f0 += fp * sign
                elif axis == 1:
                    f1 += fp * sign
                else:
                    f2 += fp * sign
            lap = c_lapl * (h - r)
            fv = viscosity_force_pair(mu, vol_j, lap)
            f0 += fv * (v[j, 0] - v[i, 0])
            f1 += fv * (v[j, 1] - v[i, 1])
            f2 += fv * (v[j, 2] - v[i, 2])
            w = laplacian_weight(r, h, c_lapl, c_grad_poly6, laplacian_kind)
            dT += heat_diffusion_pair(k_h, vol_j, T_i, T[j], w)
            dF += fuel_diffusion_pair(k_f, vol_j, T_i, T[j], F_i, F[j], w)
        normal[i, 0] = n0
        normal[i, 1] = n1
        normal[i, 2] = n2
        inv_rho = 1.0 / rho[i]
        acc[i, 0] = f0 * inv_rho
        acc[i, 1] = f1 * inv_rho
        acc[i, 2] = f2 * inv_rho
        dTdt[i] = dT
        dFdt[i] = dF
