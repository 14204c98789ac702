"""Pieces of a step that both models share: the time-step limits, the sort-and-gather of the
neighbour search, and applying the resampling collected in the previous step (paper 5.2).

Both models' steps (engine/models/) call these in the order of the paper's pseudo-code 1.
"""
import math

import numpy as np
from numba import njit

from . import resampling
from .layout import (C_ADDED, C_BUDGET_HITS, C_DELETED, C_N, C_PENDING, C_PROPOSALS,
                     C_REFUSED, C_SINCE_RESAMPLE, K_CFL, K_CLAMP, K_DT_GROWTH, K_DTFIXED,
                     K_DTMAX, K_H, K_INTERVAL, K_KF, K_KH, K_LATTICE_HEAT, K_LATTICE_VISC,
                     K_LIMIT, K_MU, K_PERIOD, K_RHO0, K_SAFETY, K_SOUND, K_TAMB, K_TRAVEL,
                     L_FUEL_DELETED, L_HEAT_DELETED, M_AMAX, M_DIAG_FUEL, M_DIAG_HEAT,
                     M_DIAG_VISC, M_RHO_MAX, M_SINCE_RESAMPLE, M_TMAX, M_TRAVEL, M_VMAX, T_DT)
from .neighbors import sort_by_cell


@njit(cache=True)
def choose_dt(c, monitor, remaining):
    """The largest dt that every limit allows, times dt_safety; returns (dt, limit code of
    layout.DT_LIMITS). Each limit is derived in README 'Time step':
      acoustic   C h / (c + |v|max), only while pressure acts: on a step whose density pass
                 (run before dt is chosen) found some gas compressed (rho >= rho_0: the clamp
                 zeroes the pressure of the rest), or always without the clamp;
      advective  C h / |v|max otherwise: no particle crosses more than C h per step;
      force      0.25 sqrt(h / |a|max);
      viscous, heat, fuel  1 / max_i D_i, where D_i is the diagonal of the discrete operator
                 (sum_j k V_ij w_ij): explicit Euler stays stable and keeps the maximum
                 principle while dt <= 1 / max D (Gershgorin's discs), for any particle
                 arrangement and either Laplacian. D is measured in the last step, and never
                 taken below its value on the rest lattice (K_LATTICE_*, the operator's
                 Fourier symbol at its largest), so particles just added are covered too.
    The reaction has no limit (integrated in closed form). The step grows by at most
    dt_growth per step (the maxima it reads are the last step's); the last steps of an
    interval are shortened to reach it exactly."""
    h = c[K_H]
    limits = np.full(6, np.inf)
    vmax = monitor[M_VMAX]
    # with the clamp only compressed gas (rho > rho_0) feels pressure
    pressure_acts = c[K_CLAMP] < 0.5 or monitor[M_RHO_MAX] >= c[K_RHO0]
    if pressure_acts:
        limits[0] = c[K_CFL] * h / (c[K_SOUND] + vmax)
    elif vmax > 0.0:
        limits[5] = c[K_CFL] * h / vmax
    if monitor[M_AMAX] > 0.0:
        limits[1] = 0.25 * math.sqrt(h / monitor[M_AMAX])
    nu = c[K_MU] / c[K_RHO0]
    diag_visc = max(monitor[M_DIAG_VISC], nu * c[K_LATTICE_VISC])
    diag_heat = max(monitor[M_DIAG_HEAT], c[K_KH] * c[K_LATTICE_HEAT])
    diag_fuel = max(monitor[M_DIAG_FUEL], c[K_KF] * monitor[M_TMAX] * c[K_LATTICE_HEAT])
    if diag_visc > 0.0:
        limits[2] = 1.0 / diag_visc
    if diag_heat > 0.0:
        limits[3] = 1.0 / diag_heat
    if diag_fuel > 0.0:
        limits[4] = 1.0 / diag_fuel
    code = 0 if pressure_acts else 5
    dt = limits[code]
    for k in range(6):
        if limits[k] < dt:
            dt = limits[k]
            code = k
    dt *= c[K_SAFETY]
    if c[K_DTMAX] < dt:
        dt = c[K_DTMAX]
        code = 6
    previous = monitor[T_DT]
    if previous > 0.0 and dt > c[K_DT_GROWTH] * previous:
        dt = c[K_DT_GROWTH] * previous
        code = 9
    if c[K_DTFIXED] > 0.0:
        dt = c[K_DTFIXED]
        code = 7
    if remaining <= dt:
        dt = remaining
        code = 8
    elif remaining < 2.0 * dt and c[K_DTFIXED] <= 0.0:
        dt = 0.5 * remaining
        code = 8
    return dt, code


@njit(cache=True)
def resampling_due(c, counters, monitor):
    """Does the step about to run end with a resampling (physical model)? Yes if its end comes
    nearer resample_period_s after the last one than the next step's would (or, with no
    period, every N steps: paper 5.2), and sooner once the fastest gas may have moved
    resample_travel_h support radii since the last one (predicted from the last step's |v|max
    dt): the ghost-air shell is rebuilt with each resampling and is h thick, so gas that moved
    farther would have left its air behind, and the additions (one spacing out per
    resampling) would lag a flame that grows faster.
    Why a period: the additions are the gas's supply of air, so the flame depends on how often
    they come in time; by steps, a shorter step resampled more often and the 1.5 mm candle was
    some 20 % shorter at a quarter of the step (bench/time_step_error.py)."""
    period = c[K_PERIOD]
    if period > 0.0:
        # the step whose end comes nearest the period (dt predicted by the last step's), so
        # the periods average right even when a step is a good part of one
        if monitor[M_SINCE_RESAMPLE] + 1.5 * monitor[T_DT] >= period:
            return True
    elif counters[C_SINCE_RESAMPLE] + 1 >= int(c[K_INTERVAL]):
        return True
    reach = c[K_TRAVEL] * c[K_H]
    return reach > 0.0 and monitor[M_TRAVEL] + monitor[M_VMAX] * monitor[T_DT] >= reach


@njit(cache=True)
def count_resampling_cycle(counters, monitor, due, dt):
    """Books the step just taken for resampling_due: a resampling (or, with resampling off,
    the air shell's renewal) ends the cycle."""
    if due:
        counters[C_SINCE_RESAMPLE] = 0
        monitor[M_TRAVEL] = 0.0
        monitor[M_SINCE_RESAMPLE] = 0.0
    else:
        counters[C_SINCE_RESAMPLE] += 1
        monitor[M_TRAVEL] += monitor[M_VMAX] * dt
        monitor[M_SINCE_RESAMPLE] += dt


@njit(cache=True)
def max_gas_temperature(f, n):
    """Largest |T| of the new state's gas (the fuel diffusivity k_f T needs it)."""
    t = 0.0
    for i in range(n):
        if f.solid[i] < 0:
            t = max(t, abs(f.T[i]))
    return t


@njit(cache=True)
def sort_and_gather(f, s, g, n, h):
    """Neighbour search, part 1 (paper 5.1): sort by virtual cell and gather the persistent
    fields into the sorted work copy `s`. Returns the layout the scans need."""
    layout = sort_by_cell(f.x, n, 1.0 / h, g.cell, g.bucket_start, g.order, g.bucket_of,
                          g.tmp_cell, g.fill)
    o = g.order
    for k in range(n):
        i = o[k]
        for d in range(3):
            s.x[k, d] = f.x[i, d]
            s.v[k, d] = f.v[i, d]
        s.T[k] = f.T[i]
        s.F[k] = f.F[i]
        s.Y[k] = f.Y[i]
        s.solid[k] = f.solid[i]
    return layout


@njit(cache=True)
def apply_pending_resampling(f, pending, c, counters, ledger, capacity, mass, cp, drop_ghosts):
    """Paper 5.2: apply the additions and deletions collected in the previous step; the
    deleted particles' enthalpy (relative to T_amb) and fuel leave the books. With drop_ghosts
    the ghost air goes too (it is regenerated next). Returns False when the arrays must grow
    first (nothing is changed then)."""
    n = counters[C_N]
    proposals = counters[C_PROPOSALS]
    survivors, added = resampling.count_after_apply(f, n, pending, proposals, drop_ghosts)
    limit = int(c[K_LIMIT])
    if min(survivors + added, max(limit, survivors)) > capacity:
        return False
    heat, fuel, marked = resampling.deleted_content(f, n, c[K_TAMB])
    ledger[L_HEAT_DELETED] += mass * cp * heat
    ledger[L_FUEL_DELETED] += mass * fuel
    n_new, added, refused = resampling.apply(f, n, pending, proposals, limit, c[K_TAMB],
                                             c[K_RHO0], drop_ghosts)
    counters[C_DELETED] += marked
    counters[C_ADDED] += added
    counters[C_REFUSED] += refused
    if refused > 0:
        counters[C_BUDGET_HITS] += 1
    counters[C_N] = n_new
    counters[C_PENDING] = 0
    return True
