"""Time-step bounds from a von Neumann analysis of the engine's discrete operators on the
cubic lattice at its spacing d with support h = smoothing_ratio d (bench/stability.py draws
them on its maps).

A Fourier mode exp(i k.x) of a field on the lattice is an eigenvector of every SPH sum, so the
largest eigenvalue of an operator is the maximum of its symbol over the Brillouin zone
[0, pi/d]^3 (by symmetry), sampled here on a grid. The kernels and pair weights are the
engine's own compiled functions, so a change of kernel shows up here.

- Diffusion (heat, fuel; viscosity always uses the paper's Laplacian): explicit Euler on
  dA/dt = D sum_j V (A_j - A_i) w_ij is stable while dt D lambda_max <= 2, lambda_max the
  largest symbol sum_j V w_j (1 - cos k.r_j); returned as dt <= C d^2 / D.
- Acoustics: linearising summation density and the symmetric pressure force about rest
  (Monaghan 2005, sec. 6 does this for the continuum) gives, per mode, x'' = -Omega x with
  Omega = c^2 m^2 / (2 rho_0^2) G_spiky G_poly6^T, G = sum_j grad-factor(r_j) r_j sin(k.r_j).
  Symplectic Euler is stable while dt sqrt(max eig Omega) <= 2; returned as dt <= C h / c.
  About zero background pressure (gas at rest, p = c^2 (rho - rho_0)) Muller's symmetric
  force tends to -grad p / (2 rho): the p_i half of it multiplies the gradient of a constant.
  Long waves therefore travel at c / sqrt(2), not c (tests/test_bench_theory.py).
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from flame_sim.engine.combustion import LAPLACIAN_BROOKSHAW, LAPLACIAN_MUELLER, laplacian_weight
from flame_sim.engine.kernels import (grad_poly6_factor, grad_spiky_factor, kernel_coefficients,
                                      poly6)
from flame_sim.engine.model import ModelParameters
from flame_sim.engine.coefficients import lattice_mass

KINDS = {"mueller": LAPLACIAN_MUELLER, "brookshaw": LAPLACIAN_BROOKSHAW}


def _lattice(d, h):
    reach = int(math.ceil(h / d))
    ax = np.arange(-reach, reach + 1) * d
    g = np.stack(np.meshgrid(ax, ax, ax, indexing="ij"), -1).reshape(-1, 3)
    r = np.linalg.norm(g, axis=1)
    keep = (r < h) & (r > 0)
    return g[keep], r[keep]


def _k_grid(d, points):
    ks = np.linspace(0.0, math.pi / d, points)
    return np.stack(np.meshgrid(ks, ks, ks, indexing="ij"), -1).reshape(-1, 3)


def _volume(d, h):
    """V = m / rho_0 with the engine's lattice mass (an interior particle's density is rho_0)."""
    p = ModelParameters(particle_spacing_m=d, smoothing_ratio=h / d)
    return lattice_mass(p) / p.rest_density_kg_m3, lattice_mass(p), p.rest_density_kg_m3


@lru_cache(maxsize=None)
def diffusion_constant(laplacian: str = "mueller", smoothing_ratio: float = 2.0,
                       points: int = 25) -> float:
    """C of the Fourier limit dt <= C d^2 / D of explicit diffusion with this Laplacian."""
    d = 1.0
    h = smoothing_ratio * d
    off, r = _lattice(d, h)
    c = kernel_coefficients(h)
    w = np.array([laplacian_weight(float(x), h, c[3], c[1], KINDS[laplacian]) for x in r])
    vol, _, _ = _volume(d, h)
    k = _k_grid(d, points)
    symbol = (vol * w[None, :] * (1.0 - np.cos(k @ off.T))).sum(1)
    return float(2.0 / (symbol.max() * d * d))


def acoustic_omega(k, smoothing_ratio: float = 2.0, d: float = 1.0):
    """Angular frequency per unit sound speed of the linearised WCSPH modes with wave vectors
    k (K, 3) on the lattice of spacing d (the continuum limit is |k|)."""
    h = smoothing_ratio * d
    off, r = _lattice(d, h)
    c = kernel_coefficients(h)
    g_poly6 = np.array([grad_poly6_factor(float(x * x), h * h, c[1]) for x in r])
    g_spiky = np.array([grad_spiky_factor(float(x), h, c[2]) for x in r])
    _, m, rho0 = _volume(d, h)
    s = np.sin(np.atleast_2d(k) @ off.T)  # (K, J)
    gp = (s * g_poly6[None, :]) @ off  # (K, 3)
    gs = (s * g_spiky[None, :]) @ off
    # Omega = a gs gp^T has rank one: its nonzero eigenvalue is a gs.gp
    omega2 = (m * m / (2.0 * rho0 * rho0)) * np.einsum("ij,ij->i", gs, gp)
    return np.sqrt(np.clip(omega2, 0.0, None))


@lru_cache(maxsize=None)
def acoustic_constant(smoothing_ratio: float = 2.0, points: int = 25) -> float:
    """C of the acoustic limit dt <= C h / c of the linearised WCSPH step (symplectic Euler)."""
    omega_max = float(acoustic_omega(_k_grid(1.0, points), smoothing_ratio).max())
    return float(2.0 / (omega_max * smoothing_ratio))


def density_check(smoothing_ratio: float = 2.0) -> float:
    """The lattice density over rho_0 (1 by the lattice mass): a check of the set-up."""
    d = 1.0
    h = smoothing_ratio * d
    off, r = _lattice(d, h)
    c = kernel_coefficients(h)
    _, m, rho0 = _volume(d, h)
    rho = m * (poly6(0.0, h * h, c[0]) + sum(poly6(float(x * x), h * h, c[0]) for x in r))
    return float(rho / rho0)


def bounds(params: ModelParameters, vmax: float, amax: float, tmax: float) -> dict:
    """Every time-step bound [s] of a run with these parameters, speeds and extremes."""
    d = params.particle_spacing_m
    h = params.support_radius_m
    ratio = params.smoothing_ratio
    out = {"acoustic": acoustic_constant(ratio) * h / (params.sound_speed_m_s + vmax)}
    nu = params.kinematic_viscosity_m2_s
    out["viscous"] = diffusion_constant("mueller", ratio) * d * d / nu if nu > 0 else math.inf
    c_lap = diffusion_constant(params.laplacian, ratio)
    k_h = params.heat_diffusivity_k_h
    out["heat"] = c_lap * d * d / k_h if k_h > 0 else math.inf
    k_f = params.fuel_diffusivity_k_f * tmax
    out["fuel"] = c_lap * d * d / k_f if k_f > 0 else math.inf
    # Monaghan 1992's force limit, as the engine uses it (an estimate, not a proven bound)
    out["force"] = 0.25 * math.sqrt(h / amax) if amax > 0 else math.inf
    return out
