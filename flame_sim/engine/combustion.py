"""The flame extension of SPH: flame test, diffusions, reaction, buoyancy (paper 4.3-4.7), and
the physical model's replacements for some of them (conservative exchange, Archimedes buoyancy,
a fuel-oxidiser reaction bounded by the adiabatic flame temperature).

Pair terms are inlined into the fused neighbour passes of engine/models/; the per-particle terms
are applied where those passes integrate. Each has a numpy twin in tests/oracles.py.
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


@njit(inline="always", cache=True)
def paper_reaction_burnt(T, F, k_rs, k_cf, k_pt, dt):
    """Fuel burnt over dt by the paper's reaction (4.7), integrated exactly: S = k_rs T F,
    dF/dt = -k_cf S, dT/dt = k_pt S keep C = T + (k_pt/k_cf) F fixed, so
    dF/dt = -k_cf k_rs F (C - a F) (a = k_pt/k_cf) is logistic, with the solution
    F(t) = C F0 / (a F0 + T0 e^(C k t)). Stable for any dt: no reaction limit on the step."""
    if F <= 0.0 or T <= 0.0 or k_rs <= 0.0:
        return 0.0
    a = k_pt / k_cf
    c = T + a * F
    arg = min(c * k_cf * k_rs * dt, 700.0)
    grow = math.expm1(arg)
    return F * T * grow / (a * F + T * (1.0 + grow))


@njit(inline="always", cache=True)
def burning_fuel_burnt(F, Y, k_burn, stoich, dt):
    """Fuel burnt over dt where fuel meets air (physical model): dF/dt = -k_b F Y and
    dY/dt = -s k_b F Y, a one-step irreversible reaction fuel + s air -> products, second order
    (Williams, "Combustion Theory", ch. 1; the mixing-limited "burn what meets" of Burke and
    Schumann 1928 when k_b is large). D = Y - s F is conserved, so it integrates exactly:
    F(t) = D F0 / (Y0 e^(D k t) - s F0). Stable for any dt."""
    if F <= 0.0 or Y <= 0.0 or k_burn <= 0.0:
        return 0.0
    d = Y - stoich * F
    arg = d * k_burn * dt
    if abs(arg) < 1e-12:  # stoichiometric: F(t) = F0 / (1 + s k F0 t)
        kt = k_burn * dt
        return F * Y * kt / (1.0 + Y * kt)
    grow = math.expm1(min(arg, 700.0))
    return F * Y * grow / (d + Y * grow)


@njit(inline="always", cache=True)
def cap_at_adiabatic(burnt, T, heat_per_fuel, t_cap):
    """Limit the fuel burnt so that T + q dF stays at or below the adiabatic flame temperature
    (about 2,250 K for paraffin in air; Turns, "An Introduction to Combustion", ch. 2):
    near it, dissociation of the products absorbs the heat. The oxidiser coupling keeps
    mixtures below it anyway (T + (q/s) Y is conserved by the reaction and mixed like T); the
    cap is the guarantee for gas preheated by a hot solid."""
    room = (t_cap - T) / heat_per_fuel
    if room <= 0.0:
        return 0.0
    return min(burnt, room)


@njit(inline="always", cache=True)
def archimedes_buoyancy(T, t_amb, g):
    """Net upward acceleration of a parcel at T in ambient air at T_amb at equal pressure, per
    unit of the model's constant density rho_0 = rho_amb: g (rho_amb - rho) / rho_amb =
    g (1 - T_amb / T) (ideal gas; REFERENCE_DATA.md 'Buoyancy').
    No free parameter; it replaces k_buo (T - T_amb) in the physical model."""
    if T <= 0.0:
        return 0.0
    return g * (1.0 - t_amb / T)


@njit(inline="always", cache=True)
def symmetric_pair_volume(mass, rho_i, rho_j):
    """The pair weight 2 m / (rho_i + rho_j) of a conservative SPH diffusion (the symmetric
    form of Cleary and Monaghan 1999, J. Comput. Phys. 148, with the mean of the two
    densities): the same for (i, j) and (j, i), so with equal masses what i gains j loses and
    the exchange alone conserves heat and fuel to rounding. The paper's m_j / rho_j is not
    symmetric where density varies (issue 8 measured 17 % of the heat lost to it)."""
    return 2.0 * mass / (rho_i + rho_j)


STEFAN_BOLTZMANN = 5.670374419e-8  # W/(m^2 K^4)


def radiative_loss_coefficient(kappa_per_m, rho, cp):
    """a of the optically thin loss per unit volume 4 sigma kappa_P (T^4 - T_amb^4) (the TNF
    workshop's radiation model, Barlow et al. 2001, Combust. Flame 127: 2102) over rho_0 c_p:
    the rate at ambient density. kappa_P is the thermal camera's (sensors/thermal.py: the
    products and soot of a candle), so what the camera sees is what the flame loses."""
    return 4.0 * STEFAN_BOLTZMANN * kappa_per_m / (rho * cp)


@njit(inline="always", cache=True)
def radiative_cooling(T, t_amb, a, dt):
    """The temperature change over dt of a particle's optically thin radiative loss. Its mass
    m fills, as an ideal gas at ambient pressure, the volume (m / rho_0) (T / T_amb), so
    m c_p dT/dt = -4 sigma kappa (T^4 - T_amb^4) V gives dT/dt = -g(T),
    g = a (T / T_amb) (T^4 - T_amb^4). Backward Euler with g linearised about T (g is convex,
    so the step never passes T_amb): stable at any dt, no time-step limit."""
    if a <= 0.0 or T <= t_amb:
        return 0.0
    t4 = T * T * T * T
    a4 = t_amb ** 4
    g = a * T / t_amb * (t4 - a4)
    slope = a / t_amb * (5.0 * t4 - a4)
    return -dt * g / (1.0 + dt * slope)
