"""The physical model (`model: physical`, the default): the paper's step with the changes that
make the flame converge to physics (issue 8), each a small cited function:

- conservative transport: heat, fuel and oxidiser exchange with the symmetric pair weight
  2m/(rho_i + rho_j), so the exchange alone conserves them (combustion.symmetric_pair_volume);
- heat release as an input: a burning source emits particles of pure fuel vapour at the rate
  its scene sets (heat_release_w / heat of combustion), a Stefan outflow that pushes the air
  away (emission.py); solids exchange heat but no fuel with the gas;
- fuel meets air: an oxidiser fraction Y (1 in fresh air), a second-order reaction
  fuel + s air -> products wherever T > T_ignite (combustion.burning_fuel_burnt), whatever the
  fuel amount, bounded by the adiabatic flame temperature (combustion.cap_at_adiabatic);
- Archimedes buoyancy g (1 - T_amb / T) (combustion.archimedes_buoyancy);
- the optically thin radiative loss of the products (combustion.radiative_cooling), with the
  thermal camera's absorption coefficient;
- transport matched to a real flame's: the diffusivities are the products rho D of hot gas
  over the model's constant rho_0 (MODEL_DEFAULTS in model.py);
- an ambient that pushes back: ghost air at rho_0, zero (ambient) pressure and the wind's
  velocity around the gas (ghost_air.py, after Schechter and Bridson 2012), so the gas has full
  neighbourhoods, sits near rho_0, and the pressure acts without the clamp.
"""
import math

import numpy as np
from numba import njit, prange

from .. import resampling
from ..atomics import fetch_add_acq_rel, store_release, wait_until_set
from ..combustion import (archimedes_buoyancy, burning_fuel_burnt, cap_at_adiabatic,
                          is_flame, laplacian_weight, radiative_cooling, symmetric_pair_volume,
                          wind_relaxation_factor)
from ..emission import emit_fuel_vapour
from ..ghost_air import BLOCK_FRACTION, regenerate_ghosts
from ..kernels import grad_poly6_factor
from ..layout import (C_BUDGET_HITS, C_DT_LIMIT, C_GHOST_PENDING, C_GHOSTS, C_N, C_PENDING,
                      C_PROPOSALS, C_STEPS, K_ADD_ON_LATTICE, K_BURN, K_CLAMP, K_CLEARANCE, K_CP,
                      K_FMIN, K_GHOSTS, K_GRAD_POLY6, K_GRAD_SPIKY, K_GRAVITY, K_H,
                      K_HEAT_PER_FUEL, K_KF, K_KH, K_LAPL_VISC, K_LAPLACIAN, K_LIMIT, K_MASS, K_MU,
                      K_NMIN, K_POLY6, K_RADIATION, K_RESAMPLE, K_RHO0, K_SPACING, K_STIFFNESS,
                      K_STOICH, K_TAMB, K_TAU, K_TCAP, K_TIGNITE, K_WX, K_WY, K_WZ, L_FUEL_BURNT,
                      L_FUEL_INJECTED, L_FUEL_REFUSED, L_HEAT_FROM_SOLIDS, L_HEAT_RADIATED,
                      L_HEAT_RELEASED, M_AMAX, M_DIAG_FUEL, M_DIAG_HEAT, M_DIAG_VISC, M_RHO_MAX,
                      M_TMAX, M_VMAX, STATUS_DONE, STATUS_MAX_STEPS, STATUS_NEED_CAPACITY, T_DT,
                      T_NOW)
from ..neighbors import listed_neighbors, poly6_row_listed, row_first_bucket, row_ranges
from ..particles import GAS, GHOST
from ..sph import carry, color_normal_pair, momentum_pair, pressure_state_equation
from ..step import (apply_pending_resampling, choose_dt, count_resampling_cycle,
                    max_gas_temperature, resampling_due, sort_and_gather)
from ..threads import PARALLEL
from .paper import (FASTMATH, MIN_DISTANCE_FRACTION, balanced_bounds, chunk_counter,
                    claim_chunk, dt_from_densities, max_speed, pass_chunks, pass_threads,
                    reduce_chunks)

# Resampling spares gas holding more fuel than this (it still burns where it meets air).
KEEP_FUEL_ABOVE = 1e-3


@njit(inline="always", cache=True)
def _count_neighbours(s, near, t_ign, f_min):
    """Resampling's counts over a listed neighbourhood (self included): flame particles
    (5.2.2) and gas or solid particles (5.2.1; ghost air is not flame material)."""
    flames = 0
    count = 0
    for t in range(near.shape[0]):
        j = near[t]
        if s.solid[j] == GHOST:
            continue
        count += 1
        if is_flame(s.T[j], s.F[j], t_ign, f_min):
            flames += 1
    return flames, count


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def density_range(s, first, last, cell, bucket_start, layout, c, counts, rho, vol, p,
                  flame_nbr, nbr_count, nbr, nbr_len):
    """rho_i = sum_j m W_poly6 over gas, solids and ghost air (j = i included), p_i by the
    state equation (clamped at 0 by default, as in the paper model: the shell is built a
    spacing away from the gas, so the interface is slightly rarefied). Solids are full-density
    walls (rho_0) and ghost air is ambient (rho_0, p = 0); burning solids count their
    neighbours for resampling (5.2.1). The sum is a branch-free loop
    (neighbors.poly6_row_listed) that lists each scanned particle's neighbours for the force
    pass; with `counts` (the steps whose resampling reads them) the flame neighbours (5.2.2)
    and gas/solid neighbours are counted over that list, not in the scan. Returns max gas
    density. The outputs are plain arrays: numba 0.68 drops writes through namedtuple
    attributes in prange."""
    h = c[K_H]
    h2 = h * h
    mass = c[K_MASS]
    rho0 = c[K_RHO0]
    c_poly6 = c[K_POLY6]
    t_ign = c[K_TIGNITE]
    f_min = c[K_FMIN]
    clamp = c[K_CLAMP] > 0.5
    mask = layout[0]
    rho_max = 0.0
    for i in range(first, last):
        kind = s.solid[i]
        if kind != GAS and not (counts and kind >= 0
                                and is_flame(s.T[i], s.F[i], t_ign, f_min)):
            rho[i] = rho0
            vol[i] = mass / rho0
            p[i] = 0.0
            flame_nbr[i] = 0
            nbr_count[i] = 0
            nbr_len[i] = 0
            continue
        acc = 0.0
        listed = 0
        xi0 = s.x[i, 0]
        xi1 = s.x[i, 1]
        xi2 = s.x[i, 2]
        for row in range(9):
            first = row_first_bucket(cell[i, 0], cell[i, 1], cell[i, 2], row, layout)
            lo1, hi1, lo2, hi2 = row_ranges(first, mask, bucket_start)
            for piece in range(2):  # the second piece is empty unless the table wraps
                lo = lo1 if piece == 0 else lo2
                hi = hi1 if piece == 0 else hi2
                row_sum, listed = poly6_row_listed(s.x, xi0, xi1, xi2, lo, hi, h2, c_poly6,
                                                   nbr, i, listed)
                acc += row_sum
        nbr_len[i] = listed
        if counts:
            near = listed_neighbors(s.x, h, cell, bucket_start, layout, i, nbr, nbr_len)
            flame_nbr[i], nbr_count[i] = _count_neighbours(s, near, t_ign, f_min)
        if kind == GAS:
            r = acc * mass
            rho[i] = r
            vol[i] = mass / r
            p[i] = pressure_state_equation(r, rho0, c[K_STIFFNESS], clamp)
            rho_max = max(rho_max, r)
        else:
            rho[i] = rho0
            vol[i] = mass / rho0
            p[i] = 0.0
    return rho_max


# The particles [first, last) of the sorted order: one chunk of density_dt_force_pass. A plain
# loop, compiled without `parallel` (numba 0.68's parfor analysis recurses without end on it).
@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def force_integrate_range(s, f, first, last, cell, bucket_start, layout, c, dt, normals, nbr,
                          nbr_len):
    """Per gas particle, one visit of each pair: pressure (ghost air at the ambient p = 0,
    walls mirroring p_i) and viscosity (ghost air at its velocity) accelerations, the colour
    normal of gas and solids, and the conservative exchange of heat (with gas and solids),
    fuel and oxidiser (gas only); then per particle: Archimedes buoyancy, symplectic Euler,
    the reaction in closed form and the products' radiative loss. Ghost air and solids move
    with their velocity. The colour normals (and burning solids' visits) only with `normals`:
    resampling reads them, every few steps. Returns (max |a|, the operators' largest
    diagonals (visc, heat, fuel), released heat / (m c_p), heat from solids / m, fuel burnt /
    m, radiated heat / (m c_p))."""
    h = c[K_H]
    h2 = h * h
    mass = c[K_MASS]
    c_grad_poly6 = c[K_GRAD_POLY6]
    c_grad_spiky = c[K_GRAD_SPIKY]
    c_lapl = c[K_LAPL_VISC]
    kind_lapl = int(c[K_LAPLACIAN])
    mu = c[K_MU]
    nu = mu / c[K_RHO0]
    k_h = c[K_KH]
    k_f = c[K_KF]
    t_ign = c[K_TIGNITE]
    f_min = c[K_FMIN]
    t_amb = c[K_TAMB]
    q = c[K_HEAT_PER_FUEL]
    stoich = c[K_STOICH]
    decay = wind_relaxation_factor(dt, c[K_TAU])
    r_min = MIN_DISTANCE_FRACTION * h
    a2max = 0.0
    dvisc = 0.0
    dheat = 0.0
    dfuel = 0.0
    released = 0.0
    heat_solids = 0.0
    burnt_total = 0.0
    radiated = 0.0
    for i in range(first, last):
        kind = s.solid[i]
        is_gas = kind == GAS
        burning = normals and kind >= 0 and is_flame(s.T[i], s.F[i], t_ign, f_min)
        if not is_gas and not burning:  # cold solids and ghost air: carried by their velocity
            carry(s, f, i, dt, True)
            continue
        xi0 = s.x[i, 0]
        xi1 = s.x[i, 1]
        xi2 = s.x[i, 2]
        p_i = f.p[i]
        rho_i = f.rho[i]
        T_i = s.T[i]
        F_i = s.F[i]
        Y_i = s.Y[i]
        a0 = 0.0
        a1 = 0.0
        a2 = 0.0
        n0 = 0.0
        n1 = 0.0
        n2 = 0.0
        dT = 0.0
        dF = 0.0
        dY = 0.0
        sum_visc = 0.0
        sum_heat = 0.0
        sum_fuel = 0.0
        from_solids = 0.0
        near = listed_neighbors(s.x, h, cell, bucket_start, layout, i, nbr, nbr_len)
        for t in range(near.shape[0]):
            j = near[t]
            if j == i:
                continue
            r0 = xi0 - s.x[j, 0]
            r1 = xi1 - s.x[j, 1]
            r2 = xi2 - s.x[j, 2]
            rr = r0 * r0 + r1 * r1 + r2 * r2
            kj = s.solid[j]
            r = math.sqrt(rr)
            vol_j = f.vol[j]
            if normals and kj != GHOST:  # it points into gas and solids, not air
                g = color_normal_pair(vol_j, grad_poly6_factor(rr, h2, c_grad_poly6))
                n0 += g * r0
                n1 += g * r1
                n2 += g * r2
            if not is_gas:
                continue
            if kj == GHOST:
                p_j = 0.0
            elif kj >= 0:
                p_j = p_i  # a wall mirrors the gas pressure (Akinci et al. 2012)
            else:
                p_j = f.p[j]
            lap = c_lapl * (h - r)
            m0, m1, m2 = momentum_pair(i, j, r0, r1, r2, r, r_min, vol_j, p_i, p_j,
                                       s.v[j, 0] - s.v[i, 0], s.v[j, 1] - s.v[i, 1],
                                       s.v[j, 2] - s.v[i, 2], h, c_grad_spiky, lap, mu)
            a0 += m0
            a1 += m1
            a2 += m2
            sum_visc += vol_j * lap
            if kj == GHOST:
                continue  # the air shell exchanges momentum only (zero scalar flux)
            vol_ij = symmetric_pair_volume(mass, rho_i, f.rho[j])
            w = vol_ij * laplacian_weight(r, h, c_lapl, c_grad_poly6, kind_lapl)
            heat = k_h * w * (s.T[j] - T_i)
            dT += heat
            sum_heat += w
            if kj >= 0:
                from_solids += heat
                continue  # solids exchange heat only: fuel comes from the source rate
            kf_ij = k_f * 0.5 * (T_i + s.T[j])
            dF += kf_ij * w * (s.F[j] - F_i)
            dY += k_h * w * (s.Y[j] - Y_i)
            sum_fuel += kf_ij * w
        if normals:
            f.normal[i, 0] = n0
            f.normal[i, 1] = n1
            f.normal[i, 2] = n2
        if not is_gas:  # a burning solid: only its normal
            carry(s, f, i, dt, False)
            continue
        inv_rho = 1.0 / rho_i
        a0 *= inv_rho
        a1 *= inv_rho
        a2 *= inv_rho
        f.acc[i, 0] = a0
        f.acc[i, 1] = a1
        f.acc[i, 2] = a2
        a2 += archimedes_buoyancy(T_i, t_amb, c[K_GRAVITY])
        a2max = max(a2max, a0 * a0 + a1 * a1 + a2 * a2)
        dvisc = max(dvisc, nu * sum_visc)
        dheat = max(dheat, k_h * sum_heat)
        dfuel = max(dfuel, sum_fuel)
        heat_solids += from_solids * dt
        v0 = c[K_WX] + (s.v[i, 0] + a0 * dt - c[K_WX]) * decay
        v1 = c[K_WY] + (s.v[i, 1] + a1 * dt - c[K_WY]) * decay
        v2 = c[K_WZ] + (s.v[i, 2] + a2 * dt - c[K_WZ]) * decay
        f.v[i, 0] = v0
        f.v[i, 1] = v1
        f.v[i, 2] = v2
        f.x[i, 0] = xi0 + v0 * dt
        f.x[i, 1] = xi1 + v1 * dt
        f.x[i, 2] = xi2 + v2 * dt
        temp = T_i + dT * dt
        fuel_now = max(F_i + dF * dt, 0.0)
        air = min(max(Y_i + dY * dt, 0.0), 1.0)
        if T_i > t_ign:
            burnt = burning_fuel_burnt(fuel_now, air, c[K_BURN], stoich, dt)
            burnt = cap_at_adiabatic(burnt, temp, q, c[K_TCAP])
            fuel_now -= burnt
            air = max(air - stoich * burnt, 0.0)
            temp += q * burnt
            released += q * burnt
            burnt_total += burnt
        # the emitters are the products (CO2, H2O and the soot of the flame zone): neither
        # fresh air nor fuel vapour radiates
        products = max(1.0 - fuel_now - air, 0.0)
        cooled = radiative_cooling(temp, t_amb, c[K_RADIATION] * products, dt)
        temp += cooled
        radiated -= cooled
        f.T[i] = max(temp, 1.0)
        f.F[i] = fuel_now
        f.Y[i] = air
        f.solid[i] = kind
    return math.sqrt(a2max), dvisc, dheat, dfuel, released, heat_solids, burnt_total, radiated


@njit(parallel=PARALLEL, cache=True, fastmath=FASTMATH, error_model="numpy")
def density_dt_force_pass(s, f, n, cell, bucket_start, layout, c, counts, rho, vol, p,
                          flame_nbr, nbr_count, nbr, nbr_len, monitor, remaining):
    """density_range over all n particles, choose_dt, then force_integrate_range over all:
    in one parallel region on several threads (issue 9: each region costs its threads'
    wake-up, and on these machines a sleeping thread joins a region 0.06-0.3 ms late,
    bench/region_wake.py). The particles are cut into pass_chunks balanced chunks that the
    threads claim in turn; the thread that finishes the last density chunk reduces them,
    chooses dt (monitor[M_RHO_MAX] set) and signals it; then all claim the force chunks. The
    per-chunk maxima and ledgers are reduced in chunk order, so the result does not depend on
    which thread ran which chunk. The density chunks' outputs are plain arrays: numba 0.68
    drops writes through namedtuple attributes in prange. Returns (dt, limit code, max |a|,
    the operators' largest diagonals (visc, heat, fuel), released heat / (m c_p), heat from
    solids / m, fuel burnt / m, radiated heat / (m c_p))."""
    threads = pass_threads()
    n_chunks = pass_chunks(n, threads)
    if n_chunks == 1:
        rho_max = density_range(s, 0, n, cell, bucket_start, layout, c, counts, rho, vol, p,
                                flame_nbr, nbr_count, nbr, nbr_len)
        monitor[M_RHO_MAX] = rho_max
        dt, code = choose_dt(c, monitor, remaining)
        r = force_integrate_range(s, f, 0, n, cell, bucket_start, layout, c, dt, counts,
                                  nbr, nbr_len)
        return dt, code, r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7]
    bounds = balanced_bounds(s.solid, n, n_chunks)
    dens = np.empty((n_chunks, 1))
    part = np.empty((n_chunks, 8))
    density_claimed = chunk_counter()
    density_done = chunk_counter()
    force_claimed = chunk_counter()
    dt_ready = chunk_counter()
    chosen = np.zeros(2)  # dt and its limit code: one thread writes them, all read dt
    for _ in prange(threads):
        while True:
            k = claim_chunk(density_claimed)
            if k >= n_chunks:
                break
            dens[k, 0] = density_range(s, bounds[k], bounds[k + 1], cell, bucket_start,
                                       layout, c, counts, rho, vol, p, flame_nbr, nbr_count,
                                       nbr, nbr_len)
            if fetch_add_acq_rel(density_done) == n_chunks - 1:  # every density is in
                chosen[0], chosen[1] = dt_from_densities(dens, c, monitor, remaining)
                store_release(dt_ready, 1)
        # at most the chunks still in flight: their densities are the forces' input
        wait_until_set(dt_ready)
        dt_here = chosen[0]
        while True:
            k = claim_chunk(force_claimed)
            if k >= n_chunks:
                break
            r = force_integrate_range(s, f, bounds[k], bounds[k + 1], cell, bucket_start,
                                      layout, c, dt_here, counts, nbr, nbr_len)
            for m in range(8):
                part[k, m] = r[m]
    t = reduce_chunks(part, 4)
    return chosen[0], int(chosen[1]), t[0], t[1], t[2], t[3], t[4], t[5], t[6], t[7]


@njit(cache=True, nogil=True, error_model="numpy")
def advance_steps(f, s, g, pending, sites, sources, c, counters, monitor, ledger, t_end,
                  max_steps):
    """Steps until the clock reaches t_end exactly, in the order of pseudo-code 1 (as the
    paper model's step), plus: the ghost air is regenerated with each resampling, and the
    sources emit their fuel vapour after the force pass (emission.py). Returns a STATUS_*
    code; releases the GIL."""
    capacity = f.x.shape[0]
    mass = c[K_MASS]
    for _ in range(max_steps):
        remaining = t_end - monitor[T_NOW]
        if remaining <= 1e-12 * max(1.0, abs(t_end)):
            monitor[T_NOW] = t_end
            return STATUS_DONE
        if counters[C_PENDING] != 0:
            if not apply_pending_resampling(f, pending, c, counters, ledger, capacity, mass,
                                            c[K_CP], True):
                return STATUS_NEED_CAPACITY
            counters[C_GHOST_PENDING] = 1
        if counters[C_GHOST_PENDING] != 0 and c[K_GHOSTS] > 0.5:
            if not regenerate_ghosts(f, counters, sites, c, capacity):
                return STATUS_NEED_CAPACITY
        counters[C_GHOST_PENDING] = 0
        n = counters[C_N]
        due = resampling_due(c, counters, monitor)
        resample = c[K_RESAMPLE] > 0.5 and due
        layout = sort_and_gather(f, s, g, n, c[K_H])
        # dt after the density pass: the acoustic limit sees this step's compression
        (dt, code, amax, dvisc, dheat, dfuel, released, heat_solids, burnt,
         radiated) = density_dt_force_pass(s, f, n, g.cell, g.bucket_start, layout, c,
                                           resample, f.rho, f.vol, f.p, f.flame_nbr,
                                           f.nbr_count, g.nbr, g.nbr_len, monitor, remaining)
        room = int(c[K_LIMIT]) - (n - counters[C_GHOSTS])  # the budget counts gas and solids
        n_now, emitted, emitted_heat, refused = emit_fuel_vapour(
            f, n, capacity, room, sources, mass, c[K_SPACING], c[K_TAMB], dt)
        if refused > 0.0:
            counters[C_BUDGET_HITS] += 1
        counters[C_N] = n_now
        ledger[L_FUEL_REFUSED] += refused
        cp = c[K_CP]
        ledger[L_HEAT_RELEASED] += mass * cp * released
        # the vapour's enthalpy is heat the source brings in, like the heat it conducts
        ledger[L_HEAT_FROM_SOLIDS] += mass * cp * (heat_solids + emitted_heat)
        ledger[L_FUEL_INJECTED] += emitted
        ledger[L_FUEL_BURNT] += mass * burnt
        ledger[L_HEAT_RADIATED] += mass * cp * radiated
        monitor[M_TMAX] = max_gas_temperature(f, n)
        monitor[M_AMAX] = amax
        monitor[M_DIAG_VISC] = dvisc
        monitor[M_DIAG_HEAT] = dheat
        monitor[M_DIAG_FUEL] = dfuel
        monitor[M_VMAX] = max_speed(f, n)
        monitor[T_NOW] += dt
        monitor[T_DT] = dt
        count_resampling_cycle(counters, monitor, due, dt)
        if code != 8:
            counters[C_DT_LIMIT] = code
        counters[C_STEPS] += 1
        if n_now >= capacity:
            return STATUS_NEED_CAPACITY  # the step is whole: grow, then go on
        if resample:
            resampling.mark_deletions(f, n, KEEP_FUEL_ABOVE, c[K_TIGNITE])
            if c[K_ADD_ON_LATTICE] > 0.5:
                counters[C_PROPOSALS] = resampling.propose_additions_on_lattice(
                    f, s, n, g.bucket_start, layout, c[K_SPACING], c[K_H], BLOCK_FRACTION,
                    int(c[K_NMIN]), c[K_TIGNITE], c[K_FMIN], counters[C_STEPS], pending)
            else:
                counters[C_PROPOSALS] = resampling.propose_additions(
                    f, s, n, g.cell, g.bucket_start, layout, c[K_SPACING], int(c[K_NMIN]),
                    c[K_TIGNITE], c[K_FMIN], counters[C_STEPS], pending, f.x,
                    c[K_CLEARANCE] * c[K_SPACING])
            counters[C_PENDING] = 1
        elif due:
            counters[C_GHOST_PENDING] = 1  # no resampling: the air shell is still renewed
    return STATUS_MAX_STEPS
