"""What the compiled step reads of the model: the particle mass, the rest lattice's operator
diagonals (for the diffusion limits of engine/step.py) and the coefficient vector (slots in
layout.py), all from ModelParameters."""
from __future__ import annotations

import math

import numpy as np

from . import layout as lay
from .combustion import LAPLACIAN_BROOKSHAW, LAPLACIAN_MUELLER, radiative_loss_coefficient
from .kernels import kernel_coefficients
from .model import ModelParameters


def lattice_mass(params: ModelParameters) -> float:
    """Particle mass so that an interior particle of a cubic lattice at the spacing has
    density rho_0 exactly (gas at rest then has zero pressure and stays at rest)."""
    d = params.particle_spacing_m
    h = params.support_radius_m
    reach = int(math.ceil(h / d))
    ax = np.arange(-reach, reach + 1) * d
    g = np.stack(np.meshgrid(ax, ax, ax, indexing="ij"), -1).reshape(-1, 3)
    r2 = (g ** 2).sum(1)
    w = 315.0 / (64.0 * math.pi * h ** 9) * np.clip(h * h - r2, 0.0, None) ** 3
    return params.rest_density_kg_m3 / w.sum()


def lattice_diagonals(params: ModelParameters, mass: float):
    """sum_j (m / rho_0) w(r_ij) over the rest lattice, for the diffusion Laplacian in use and
    for the viscosity Laplacian: the diagonal of each operator (per unit diffusivity) there."""
    d = params.particle_spacing_m
    h = params.support_radius_m
    reach = int(math.ceil(h / d))
    ax = np.arange(-reach, reach + 1) * d
    g = np.stack(np.meshgrid(ax, ax, ax, indexing="ij"), -1).reshape(-1, 3)
    r = np.sqrt((g ** 2).sum(1))
    r = r[(r > 0) & (r < h)]
    c = kernel_coefficients(h)
    visc = c[3] * (h - r)
    if params.laplacian == "brookshaw":
        q = h * h - r * r
        heat = -2.0 * c[1] * q * q * r * r / (r * r + 0.01 * h * h)
    else:
        heat = visc
    vol = mass / params.rest_density_kg_m3
    return float(vol * heat.sum()), float(vol * visc.sum())


# Coefficient slots that are a ModelParameters field as it is (bools become 0/1).
_COEFFICIENT_FIELDS = {
    lay.K_SPACING: "particle_spacing_m",
    lay.K_RHO0: "rest_density_kg_m3",
    lay.K_SOUND: "sound_speed_m_s",
    lay.K_CLAMP: "clamp_negative_pressure",
    lay.K_TAMB: "ambient_temperature_k",
    lay.K_TIGNITE: "ignition_temperature_k",
    lay.K_FMIN: "min_flame_fuel",
    lay.K_BUO: "buoyancy_k_buo",
    lay.K_KH: "heat_diffusivity_k_h",
    lay.K_KF: "fuel_diffusivity_k_f",
    lay.K_KRS: "reaction_rate_k_rs",
    lay.K_KCF: "fuel_consumption_k_cf",
    lay.K_KPT: "heat_production_k_pt",
    lay.K_NMIN: "min_neighbors",
    lay.K_INTERVAL: "resample_interval_steps",
    lay.K_TRAVEL: "resample_travel_h",
    lay.K_PERIOD: "resample_period_s",
    lay.K_ADD_ON_LATTICE: "additions_on_lattice",
    lay.K_CLEARANCE: "addition_clearance",
    lay.K_RESAMPLE: "resampling_enabled",
    lay.K_TAU: "wind_relaxation_time_s",
    lay.K_CFL: "cfl_number",
    lay.K_SAFETY: "dt_safety",
    lay.K_DT_GROWTH: "dt_growth",
    lay.K_DTMAX: "max_dt_s",
    lay.K_DTFIXED: "fixed_dt_s",
    lay.K_LIMIT: "max_particles",
    lay.K_CP: "gas_heat_capacity_j_kg_k",
    lay.K_GRAVITY: "gravity_m_s2",
    lay.K_BURN: "burning_rate_k_b",
    lay.K_STOICH: "stoichiometric_air_fuel_ratio",
    lay.K_TCAP: "adiabatic_flame_temperature_k",
    lay.K_GHOSTS: "ghost_air_enabled",
}


def coefficient_vector(p: ModelParameters, mass: float, wind=None) -> np.ndarray:
    """The coefficient vector the compiled step reads (slots in layout.py)."""
    c = np.zeros(lay.K_COUNT)
    h = p.support_radius_m
    for index, name in _COEFFICIENT_FIELDS.items():
        c[index] = float(getattr(p, name))
    c[lay.K_H] = h
    c[lay.K_MASS] = mass
    c[lay.K_STIFFNESS] = p.sound_speed_m_s ** 2
    c[lay.K_MU] = p.kinematic_viscosity_m2_s * p.rest_density_kg_m3
    c[lay.K_LAPLACIAN] = LAPLACIAN_BROOKSHAW if p.laplacian == "brookshaw" else LAPLACIAN_MUELLER
    c[lay.K_WX:lay.K_WZ + 1] = 0.0 if wind is None else wind
    c[lay.K_POLY6:lay.K_LAPL_VISC + 1] = kernel_coefficients(h)
    c[lay.K_HEAT_PER_FUEL] = p.heat_of_combustion_j_kg / p.gas_heat_capacity_j_kg_k
    c[lay.K_LATTICE_HEAT], c[lay.K_LATTICE_VISC] = lattice_diagonals(p, mass)
    c[lay.K_RADIATION] = radiative_loss_coefficient(
        p.radiation_absorption_per_m, p.rest_density_kg_m3, p.gas_heat_capacity_j_kg_k)
    return c
