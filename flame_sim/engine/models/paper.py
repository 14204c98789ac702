"""The paper's model, exactly as Mabuchi, Fujishiro and Ohno (2011) state it (MODEL.md 1-2):
Müller 2003 SPH with the clamp, the paper's diffusions with m_j/rho_j weights, buoyancy
k_buo (T - T_amb), the reaction S = k_rs T F on flame particles, burning solids that hold fixed
T and F, the ambient air as a drag toward the wind. Kept as it is (`model: paper`), so every
chart can compare it with the physical model.

One step = resample if due / sort / density pass / force-and-integrate pass (pseudo-code 1),
the two passes and the time step between them in one parallel region; the density pass scans
the sorted grid and lists the neighbours it finds, the force pass reads that list
(neighbors.py).
"""
import math

import numpy as np
from llvmlite import ir
from numba import njit, prange, types
from numba.extending import intrinsic

from .. import resampling
from ..atomics import fetch_add_acq_rel, store_release, wait_until_set
from ..combustion import (buoyancy_acceleration, fuel_diffusion_pair, heat_diffusion_pair,
                          is_flame, laplacian_weight, paper_reaction_burnt,
                          wind_relaxation_factor)
from ..kernels import grad_poly6_factor, poly6
from ..layout import (C_DT_LIMIT, C_N, C_PENDING, C_PROPOSALS, C_STEPS, K_BUO, K_CLAMP,
                      K_CLEARANCE, K_CP, K_FMIN, K_GRAD_POLY6, K_GRAD_SPIKY, K_H, K_INTERVAL,
                      K_KCF, K_KF, K_KH, K_KPT, K_KRS, K_LAPL_VISC, K_LAPLACIAN, K_MASS, K_MU,
                      K_NMIN, K_POLY6, K_RESAMPLE, K_RHO0, K_SPACING, K_STIFFNESS, K_TAMB, K_TAU,
                      K_TIGNITE, K_WX, K_WY, K_WZ, L_FUEL_FROM_SOLIDS, L_HEAT_FROM_SOLIDS,
                      L_HEAT_RELEASED, M_AMAX, M_DIAG_FUEL, M_DIAG_HEAT, M_DIAG_VISC, M_RHO_MAX,
                      M_TMAX, M_VMAX, STATUS_DONE, STATUS_MAX_STEPS, STATUS_NEED_CAPACITY, T_DT,
                      T_NOW)
from ..neighbors import (list_candidate, listed_neighbors, poly6_row_listed,
                         row_first_bucket, row_ranges)
from ..particles import GAS
from ..sph import carry, color_normal_pair, momentum_pair, pressure_state_equation
from ..step import (apply_pending_resampling, choose_dt, max_gas_temperature,
                    sort_and_gather)
from ..threads import PARALLEL

# Pairs closer than this fraction of h carry no direction: gradient terms skip them.
MIN_DISTANCE_FRACTION = 1e-6
# IEEE arithmetic in the passes, no fast-math: with LLVM's fast-math flags the sums were
# reassociated differently when a process compiled the loop than when it loaded it from the
# cache (the 2 mm candle's state parted by an ulp at the first resampling, then the flames
# drifted apart: a figure depended on whether its run found a warm cache). The price: the
# physical candle's passes cost the same (within 3 %), the dam break's step up to about 20 %
# more in some rounds of bench/step_ab.py, where the vectorised density sum mattered.
FASTMATH = False
# error_model="numpy" on the passes: a blown-up state (a density of 0, NaN positions) gives
# inf and NaN, which the read-outs report (`finite`), instead of raising from compiled code.

# A parallel pass is cut into index ranges of the sorted order (chunks) that the threads claim
# one at a time: a thread that the machine's other load holds up then costs the pass the chunk
# it is on, not its fixed half of the pass.
CHUNKS_PER_THREAD = 8
# A chunk has at least this many particles (below, claiming one costs more than it saves).
MIN_CHUNK = 256
# A gas particle's pass over its neighbours costs about this many carried particles.
HEAD_COST = 16


if PARALLEL:
    # numba.get_num_threads() reads a ctypes pointer, which makes every caller uncacheable; this
    # intrinsic (the one numba's own parfor lowering calls) links the same symbol by name.
    from numba.np.ufunc.parallel import _iget_num_threads

    @njit(cache=True)
    def pass_threads():
        """The threads a parallel region gets now (numba.set_num_threads)."""
        return _iget_num_threads()
else:
    @njit(cache=True)
    def pass_threads():
        """The serial build: one thread, no parallel region."""
        return 1


@njit(cache=True)
def pass_chunks(n, threads):
    """How many chunks a pass over n particles is cut into: one (the whole range, run in the
    calling thread) on one thread or for a small n, else CHUNKS_PER_THREAD per thread."""
    if threads <= 1:
        return 1
    return max(1, min(n // MIN_CHUNK, threads * CHUNKS_PER_THREAD))


@intrinsic
def claim_chunk(typingctx, counter):
    """counter[0] += 1 as one atomic operation (LLVM atomicrmw add); returns the value before:
    the chunk the calling thread takes next. Each value goes to exactly one thread."""
    if not (isinstance(counter, types.Array) and counter.dtype == types.int64):
        return None

    def codegen(context, builder, signature, args):
        ary = context.make_array(signature.args[0])(context, builder, args[0])
        return builder.atomic_rmw("add", ary.data, ir.Constant(ir.IntType(64), 1), "monotonic")
    return types.int64(counter), codegen


@njit(cache=True)
def chunk_counter():
    """The shared counter of claimed chunks, made by a call and never read after the parallel
    loop: numba's parfor pass does not see claim_chunk's writes (a read of the counter after
    the loop gave 0)."""
    return np.zeros(1, np.int64)


@njit(cache=True)
def balanced_bounds(solid, n, n_chunks):
    """Chunk k is [bounds[k], bounds[k + 1]) of the sorted order, cut so that each chunk has
    about the same cost: a gas particle visits its neighbours (HEAD_COST), the rest (solids,
    ghost air) are mostly carried (1). Equal index ranges would not do: the cell sort is
    z-major, so a dam break's fluid or a flame's gas sits in a few chunks."""
    total = 0
    for i in range(n):
        total += HEAD_COST if solid[i] == GAS else 1
    bounds = np.full(n_chunks + 1, n, np.int64)
    bounds[0] = 0
    k = 1
    acc = 0
    for i in range(n):
        acc += HEAD_COST if solid[i] == GAS else 1
        while k < n_chunks and acc * n_chunks >= total * k:
            bounds[k] = i + 1
            k += 1
    return bounds


@njit(cache=True)
def reduce_chunks(part, n_max):
    """Per-chunk results (one row each) reduced over the chunks: columns below n_max are
    maxima, the others sums (the ledgers), added in chunk order."""
    out = part[0].copy()
    for k in range(1, part.shape[0]):
        for m in range(part.shape[1]):
            out[m] = max(out[m], part[k, m]) if m < n_max else out[m] + part[k, m]
    return out


@njit(cache=True)
def dt_from_densities(dens, c, monitor, remaining):
    """A one-region pass's time step, by the thread that finished its last density chunk:
    the chunks' maxima reduced (column 0 the largest density), then choose_dt. Returns
    (dt, limit code); the region's body stores them (numba keeps a write to an array the
    parallel function allocated only when the body makes it)."""
    monitor[M_RHO_MAX] = reduce_chunks(dens, dens.shape[1])[0]
    return choose_dt(c, monitor, remaining)


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def density_range(s, first, last, cell, bucket_start, layout, c, counts, rho, vol, p,
                  flame_nbr, nbr_count, nbr, nbr_len):
    """rho_i = sum_j m_j W_poly6(r_ij), j = i included, and p_i by the state equation (clamped
    at 0 by default). Solid particles stand for a full-density wall: rho_0 (so p = 0), no sum,
    except that burning ones count their neighbours for resampling (5.2.1). Counts flame
    neighbours (5.2.2) while the pairs are visited -- only with `counts`: resampling needs them
    every few steps, and without them the sum is a branch-free loop. Lists each scanned
    particle's neighbours for the force pass (neighbors.list_candidate). Returns (max gas
    density, max |v|). The outputs are plain arrays: numba 0.68 drops writes made through
    namedtuple attributes inside prange."""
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
    v2max = 0.0
    for i in range(first, last):
        kind = s.solid[i]
        v2 = s.v[i, 0] ** 2 + s.v[i, 1] ** 2 + s.v[i, 2] ** 2
        v2max = max(v2max, v2)
        if kind != GAS and not is_flame(s.T[i], s.F[i], t_ign, f_min):
            rho[i] = rho0
            vol[i] = mass / rho0
            p[i] = 0.0
            flame_nbr[i] = 0
            nbr_count[i] = 0
            nbr_len[i] = 0
            continue
        acc = 0.0
        flames = 0
        count = 0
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
                if not counts:  # most steps: the branch-free sum
                    row_sum, listed = poly6_row_listed(s.x, xi0, xi1, xi2, lo, hi, h2, c_poly6,
                                                       nbr, i, listed)
                    acc += row_sum
                    continue
                for j in range(lo, hi):
                    r0 = xi0 - s.x[j, 0]
                    r1 = xi1 - s.x[j, 1]
                    r2 = xi2 - s.x[j, 2]
                    rr = r0 * r0 + r1 * r1 + r2 * r2
                    if rr >= h2:
                        continue
                    listed = list_candidate(nbr, i, listed, j, True)
                    acc += poly6(rr, h2, c_poly6)
                    count += 1
                    if is_flame(s.T[j], s.F[j], t_ign, f_min):
                        flames += 1
        nbr_len[i] = listed
        flame_nbr[i] = flames
        nbr_count[i] = count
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
    return rho_max, math.sqrt(v2max)


# The particles [first, last) of the sorted order: one force chunk of density_dt_force_pass.
# A plain loop, compiled without `parallel` (numba 0.68's parfor analysis recurses without end
# on it).
@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def force_integrate_range(s, f, first, last, cell, bucket_start, layout, c, dt, normals, nbr,
                          nbr_len):
    """Per gas particle, one visit of each pair: pressure and viscosity accelerations (Müller
    2003), colour normal, the paper's heat and fuel diffusions (4.5, 4.6) -- then, per particle
    (pseudo-code 1's second loop): buoyancy (4.4), the reaction (4.7) in closed form on flame
    particles, the drag toward the wind, and symplectic Euler. Reads the sorted state `s`,
    writes the new state into `f` (same order). Solids are not integrated (5.3): they move
    with the velocity they were given; burning ones get their normal for resampling. The
    colour normals are computed only with `normals` (resampling needs them every few steps),
    the diffusions only when a diffusivity is set (both tests are loop-invariant).
    Returns (max |a|, the diffusion operators' largest diagonals (visc, heat, fuel), heat
    released / (m c_p), heat and fuel gained from solids / m)."""
    h = c[K_H]
    h2 = h * h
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
    decay = wind_relaxation_factor(dt, c[K_TAU])
    r_min = MIN_DISTANCE_FRACTION * h
    diffuse = k_h != 0.0 or k_f != 0.0
    a2max = 0.0
    dvisc = 0.0
    dheat = 0.0
    dfuel = 0.0
    released = 0.0
    heat_solids = 0.0
    fuel_solids = 0.0
    for i in range(first, last):
        kind = s.solid[i]
        is_gas = kind == GAS
        burning = normals and not is_gas and is_flame(s.T[i], s.F[i], t_ign, f_min)
        if not is_gas and not burning:  # cold solids and ghost air: carried by their velocity
            carry(s, f, i, dt, True)
            continue
        xi0 = s.x[i, 0]
        xi1 = s.x[i, 1]
        xi2 = s.x[i, 2]
        p_i = f.p[i]
        T_i = s.T[i]
        F_i = s.F[i]
        a0 = 0.0
        a1 = 0.0
        a2 = 0.0
        n0 = 0.0
        n1 = 0.0
        n2 = 0.0
        dT = 0.0
        dF = 0.0
        sum_visc = 0.0
        sum_heat = 0.0
        sum_fuel = 0.0
        from_solids_T = 0.0
        from_solids_F = 0.0
        near = listed_neighbors(s.x, h, cell, bucket_start, layout, i, nbr, nbr_len)
        for t in range(near.shape[0]):
            j = near[t]
            if j == i:
                continue
            r0 = xi0 - s.x[j, 0]
            r1 = xi1 - s.x[j, 1]
            r2 = xi2 - s.x[j, 2]
            rr = r0 * r0 + r1 * r1 + r2 * r2
            r = math.sqrt(rr)
            vol_j = f.vol[j]
            if normals:
                g = color_normal_pair(vol_j, grad_poly6_factor(rr, h2, c_grad_poly6))
                n0 += g * r0
                n1 += g * r1
                n2 += g * r2
            if not is_gas:
                continue
            solid_j = s.solid[j] != GAS
            # A wall mirrors the gas's own pressure (Akinci et al. 2012): it pushes back as
            # hard as the gas presses, although its own density is rho_0 by definition.
            p_j = p_i if solid_j else f.p[j]
            lap = c_lapl * (h - r)
            m0, m1, m2 = momentum_pair(i, j, r0, r1, r2, r, r_min, vol_j, p_i, p_j,
                                       s.v[j, 0] - s.v[i, 0], s.v[j, 1] - s.v[i, 1],
                                       s.v[j, 2] - s.v[i, 2], h, c_grad_spiky, lap, mu)
            a0 += m0
            a1 += m1
            a2 += m2
            sum_visc += vol_j * lap
            if not diffuse:
                continue
            w = laplacian_weight(r, h, c_lapl, c_grad_poly6, kind_lapl)
            heat = heat_diffusion_pair(k_h, vol_j, T_i, s.T[j], w)
            fuel = fuel_diffusion_pair(k_f, vol_j, T_i, s.T[j], F_i, s.F[j], w)
            dT += heat
            dF += fuel
            sum_heat += vol_j * w
            sum_fuel += 0.5 * (T_i + s.T[j]) * vol_j * w
            if solid_j:
                from_solids_T += heat
                from_solids_F += fuel
        f.normal[i, 0] = n0
        f.normal[i, 1] = n1
        f.normal[i, 2] = n2
        if not is_gas:  # a burning solid: only its normal
            carry(s, f, i, dt, False)
            continue
        inv_rho = 1.0 / f.rho[i]
        a0 *= inv_rho
        a1 *= inv_rho
        a2 *= inv_rho
        f.acc[i, 0] = a0
        f.acc[i, 1] = a1
        f.acc[i, 2] = a2
        a2 += buoyancy_acceleration(T_i, t_amb, c[K_BUO])
        a2max = max(a2max, a0 * a0 + a1 * a1 + a2 * a2)
        dvisc = max(dvisc, nu * sum_visc)
        dheat = max(dheat, k_h * sum_heat)
        dfuel = max(dfuel, k_f * sum_fuel)
        heat_solids += from_solids_T * dt
        fuel_solids += from_solids_F * dt
        v0 = c[K_WX] + (s.v[i, 0] + a0 * dt - c[K_WX]) * decay
        v1 = c[K_WY] + (s.v[i, 1] + a1 * dt - c[K_WY]) * decay
        v2 = c[K_WZ] + (s.v[i, 2] + a2 * dt - c[K_WZ]) * decay
        f.v[i, 0] = v0
        f.v[i, 1] = v1
        f.v[i, 2] = v2
        f.x[i, 0] = xi0 + v0 * dt
        f.x[i, 1] = xi1 + v1 * dt
        f.x[i, 2] = xi2 + v2 * dt
        temp = max(T_i + dT * dt, 1.0)
        fuel_now = max(F_i + dF * dt, 0.0)
        if is_flame(T_i, F_i, t_ign, f_min):
            burnt = paper_reaction_burnt(temp, fuel_now, c[K_KRS], c[K_KCF], c[K_KPT], dt)
            fuel_now -= burnt
            rise = burnt * c[K_KPT] / c[K_KCF]
            temp += rise
            released += rise
        f.T[i] = temp
        f.F[i] = fuel_now
        f.Y[i] = s.Y[i]
        f.solid[i] = kind
    return (math.sqrt(a2max), dvisc, dheat, dfuel, released, heat_solids, fuel_solids)


@njit(parallel=PARALLEL, cache=True, fastmath=FASTMATH, error_model="numpy")
def density_dt_force_pass(s, f, n, cell, bucket_start, layout, c, counts, rho, vol, p,
                          flame_nbr, nbr_count, nbr, nbr_len, monitor, remaining, normals):
    """density_range over all n particles, choose_dt, then force_integrate_range over all, in
    one parallel region (issue 9: each region costs its threads' wake-up,
    bench/region_wake.py), as models/physical.density_dt_force_pass does for its model: the
    threads claim balanced chunks; the thread that finishes the last density chunk reduces
    them, chooses dt (monitor[M_RHO_MAX] set) and signals it through an atomic flag; then all
    claim the force chunks. The per-chunk maxima and ledgers are reduced in chunk order, so
    the result does not depend on which thread ran which chunk. Returns (dt, limit code, the
    density pass's max |v|, then force_integrate_range's returns)."""
    threads = pass_threads()
    n_chunks = pass_chunks(n, threads)
    if n_chunks == 1:
        rho_max, vmax = density_range(s, 0, n, cell, bucket_start, layout, c, counts, rho, vol,
                                      p, flame_nbr, nbr_count, nbr, nbr_len)
        monitor[M_RHO_MAX] = rho_max
        dt, code = choose_dt(c, monitor, remaining)
        r = force_integrate_range(s, f, 0, n, cell, bucket_start, layout, c, dt, normals, nbr,
                                  nbr_len)
        return dt, code, vmax, r[0], r[1], r[2], r[3], r[4], r[5], r[6]
    bounds = balanced_bounds(s.solid, n, n_chunks)
    dens = np.empty((n_chunks, 2))
    part = np.empty((n_chunks, 7))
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
            dens[k, 0], dens[k, 1] = density_range(s, bounds[k], bounds[k + 1], cell,
                                                   bucket_start, layout, c, counts, rho, vol,
                                                   p, flame_nbr, nbr_count, nbr, nbr_len)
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
                                      layout, c, dt_here, normals, nbr, nbr_len)
            for m in range(7):
                part[k, m] = r[m]
    vmax = reduce_chunks(dens, 2)[1]
    t = reduce_chunks(part, 4)
    return chosen[0], int(chosen[1]), vmax, t[0], t[1], t[2], t[3], t[4], t[5], t[6]


@njit(cache=True, nogil=True, error_model="numpy")
def advance_steps(f, s, g, pending, sites, sources, c, counters, monitor, ledger, t_end,
                  max_steps):
    """Steps until the clock reaches t_end exactly, each in the order of pseudo-code 1:
    resample if due (5.2) / sort (5.1) / density / forces, diffusions (4.5, 4.6), buoyancy,
    T and F (4.4, 4.7) and integration in one pass; the resampling of a due step is collected
    at its end and applied at the start of the next. Returns a STATUS_* code. Releases the
    GIL: a node's callbacks run meanwhile. (`sites` and `sources` are the physical model's;
    the paper's step has the same signature and ignores them.)"""
    capacity = f.x.shape[0]
    mass = c[K_MASS]
    for _ in range(max_steps):
        remaining = t_end - monitor[T_NOW]
        if remaining <= 1e-12 * max(1.0, abs(t_end)):
            monitor[T_NOW] = t_end
            return STATUS_DONE
        if counters[C_PENDING] != 0:
            if not apply_pending_resampling(f, pending, c, counters, ledger, capacity, mass,
                                            c[K_CP], False):
                return STATUS_NEED_CAPACITY
        n = counters[C_N]
        resample = c[K_RESAMPLE] > 0.5 and (counters[C_STEPS] + 1) % int(c[K_INTERVAL]) == 0
        layout = sort_and_gather(f, s, g, n, c[K_H])
        # dt after the density pass: the acoustic limit sees this step's compression
        (dt, code, vmax, amax, dvisc, dheat, dfuel, released, heat_solids,
         fuel_solids) = density_dt_force_pass(s, f, n, g.cell, g.bucket_start, layout, c,
                                              resample, f.rho, f.vol, f.p, f.flame_nbr,
                                              f.nbr_count, g.nbr, g.nbr_len, monitor,
                                              remaining, resample)
        ledger[L_HEAT_RELEASED] += mass * c[K_CP] * released
        ledger[L_HEAT_FROM_SOLIDS] += mass * c[K_CP] * heat_solids
        ledger[L_FUEL_FROM_SOLIDS] += mass * fuel_solids
        monitor[M_TMAX] = max_gas_temperature(f, n)
        monitor[M_AMAX] = amax
        monitor[M_DIAG_VISC] = dvisc
        monitor[M_DIAG_HEAT] = dheat
        monitor[M_DIAG_FUEL] = dfuel
        monitor[M_VMAX] = max(vmax, max_speed(f, n))
        monitor[T_NOW] += dt
        monitor[T_DT] = dt
        if code != 8:  # report the physical limit, not the shortened last step
            counters[C_DT_LIMIT] = code
        counters[C_STEPS] += 1
        if resample:
            resampling.mark_deletions(f, n, math.inf, c[K_TIGNITE])
            counters[C_PROPOSALS] = resampling.propose_additions(
                f, s, n, g.cell, g.bucket_start, layout, c[K_SPACING], int(c[K_NMIN]),
                c[K_TIGNITE], c[K_FMIN], counters[C_STEPS], pending, s.x,
                c[K_CLEARANCE] * c[K_SPACING])
            counters[C_PENDING] = 1
    return STATUS_MAX_STEPS


@njit(cache=True)
def max_speed(f, n):
    """max |v| of the new state (the next step's acoustic and advective limits need it)."""
    v2 = 0.0
    for i in range(n):
        v2 = max(v2, f.v[i, 0] ** 2 + f.v[i, 1] ** 2 + f.v[i, 2] ** 2)
    return math.sqrt(v2)
