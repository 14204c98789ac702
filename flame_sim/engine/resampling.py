"""Resampling (paper 5.2): particles only where the flame is.

`mark_deletions` and `propose_additions` run at the end of a resampling step and only record:
deletion marks (5.2.2) and proposed additions (5.2.1). `apply` runs at the start of the next
step, so no step changes its own particle set (the paper keeps pointers and applies them "at
the head of the next step"). Ghost air (physical model) is never resampled: it is regenerated.
"""
import math

import numpy as np
from numba import njit

from .combustion import is_flame
from .neighbors import cell_hash, cell_of, range_index, row_first_bucket, row_ranges, sort_by_cell
from .particles import GAS, GHOST

_FALLBACK_DIRS = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0],
                           [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])


@njit(cache=True)
def mark_deletions(f, n, keep_fuel_above, t_ignite):
    """5.2.2: a gas particle with no flame particle among its neighbours (counted in the density
    pass, self included) is deleted. Solids never are; ghost air is regenerated instead. The
    physical model spares gas that is still burning (hotter than T_ignite with more fuel than
    keep_fuel_above), so that its fuel does not leave unburnt (the paper model passes infinity:
    issue 8 measured 35 % of the wick's fuel deleted unburnt)."""
    marked = 0
    for i in range(n):
        burning = f.F[i] > keep_fuel_above and f.T[i] > t_ignite
        if f.solid[i] == GAS and f.flame_nbr[i] == 0 and not burning:
            f.delete[i] = 1
            marked += 1
        else:
            f.delete[i] = 0
    return marked


@njit(cache=True)
def _material_near(x, solid, cx, cy, cz, bucket_start, layout, c0, c1, c2, r2):
    """Is a gas or solid particle (positions x, in the grid's sorted order) closer than
    sqrt(r2) to (c0, c1, c2)? Scans the 27 cells of the grid around cell (cx, cy, cz)."""
    mask = layout[0]
    for row in range(9):
        first = row_first_bucket(cx, cy, cz, row, layout)
        lo1, hi1, lo2, hi2 = row_ranges(first, mask, bucket_start)
        len1 = hi1 - lo1
        for t in range(len1 + hi2 - lo2):
            j = range_index(t, lo1, len1, lo2)
            if solid[j] == GHOST:
                continue
            e0 = x[j, 0] - c0
            e1 = x[j, 1] - c1
            e2 = x[j, 2] - c2
            if e0 * e0 + e1 * e1 + e2 * e2 < r2:
                return True
    return False


@njit(inline="always", cache=True)
def _lacks_neighbours(f, i, min_neighbors, t_ignite, f_min):
    """5.2.1: a flame particle (solids included, ghost air never) with fewer than N_min gas or
    solid neighbours gets an addition."""
    if f.solid[i] == GHOST or f.nbr_count[i] >= min_neighbors:
        return False
    return is_flame(f.T[i], f.F[i], t_ignite, f_min)


@njit(inline="always", cache=True)
def _record(pending, count, c0, c1, c2, f, i):
    """A proposal at (c0, c1, c2) with the velocity of flame particle i."""
    pending.x[count, 0] = c0
    pending.x[count, 1] = c1
    pending.x[count, 2] = c2
    for k in range(3):
        pending.v[count, k] = f.v[i, k]


@njit(inline="always", cache=True)
def _point_outward(f, i, spacing, step):
    """5.2.1: x_i - d n_i / |n_i|; a particle with no normal (no neighbour) gets a fixed
    direction, cycling per step."""
    n0 = f.normal[i, 0]
    n1 = f.normal[i, 1]
    n2 = f.normal[i, 2]
    norm = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    if norm > 1e-12 and math.isfinite(norm):
        d0 = -n0 / norm
        d1 = -n1 / norm
        d2 = -n2 / norm
    else:
        k = (i + step) % 6
        d0 = _FALLBACK_DIRS[k, 0]
        d1 = _FALLBACK_DIRS[k, 1]
        d2 = _FALLBACK_DIRS[k, 2]
    return f.x[i, 0] + spacing * d0, f.x[i, 1] + spacing * d1, f.x[i, 2] + spacing * d2


@njit(cache=True)
def _outward_candidates(f, n, spacing, min_neighbors, t_ignite, f_min, step, cap):
    """5.2.1's candidates, at most `cap`: the flame particles with fewer than N_min gas or
    solid neighbours and the point one diameter out along each one's outward normal. Both
    addition rules start from them."""
    index = np.empty(min(n, cap), np.int64)
    point = np.empty((min(n, cap), 3))
    count = 0
    for i in range(n):
        if count >= cap:
            break
        if not _lacks_neighbours(f, i, min_neighbors, t_ignite, f_min):
            continue
        point[count, 0], point[count, 1], point[count, 2] = _point_outward(f, i, spacing, step)
        index[count] = i
        count += 1
    return index[:count], point[:count]


@njit(cache=True)
def propose_additions(f, s, n, cell, bucket_start, layout, spacing, min_neighbors, t_ignite,
                      f_min, step, pending, positions, clearance):
    """5.2.1: around each flame particle (solids included) with fewer than N_min gas or solid
    neighbours, one new particle one diameter out along the outward normal: x_i - d n_i/|n_i|,
    with v_i. A proposal within `clearance` of a gas or solid particle at `positions` (in the
    grid's sorted order), or of an earlier proposal, is dropped. A flame particle with no
    neighbour has no normal: it gets a fixed direction, cycling per step.
    `f` is the state after the step (in the grid's sorted order), `s` (with the grid) the
    sorted state the step read. The paper model checks s.x, where the particles were before
    the step, a v dt (up to C h) behind the candidate, which is made from f; the physical model
    checks f.x, where they are."""
    dedupe2 = clearance * clearance
    index, point = _outward_candidates(f, n, spacing, min_neighbors, t_ignite, f_min, step,
                                       pending.x.shape[0])
    count = 0
    for k in range(index.shape[0]):
        i = index[k]
        c0, c1, c2 = point[k, 0], point[k, 1], point[k, 2]
        # around particle i's cell of the grid (the candidate is within h of it)
        if not _material_near(positions, s.solid, cell[i, 0], cell[i, 1], cell[i, 2],
                              bucket_start, layout, c0, c1, c2, dedupe2):
            _record(pending, count, c0, c1, c2, f, i)
            count += 1
    _drop_mutual_duplicates(pending, count, clearance)
    return count


@njit(cache=True)
def propose_additions_on_lattice(f, s, n, bucket_start, layout, spacing, h, block_fraction,
                                 min_neighbors, t_ignite, f_min, step, pending):
    """The paper's additions (5.2.1, as propose_additions: around each flame particle with
    fewer than N_min neighbours, one diameter out along the outward normal), each moved to the
    nearest free site of the ghost-air lattice (spacing d; ghost_air.py) around that point: a
    site with no gas or solid particle within block_fraction d, the rule by which the shell
    puts a ghost there. The new gas particle so takes the place of a ghost of ambient air and
    adds no mass to any neighbourhood beyond what the air already gave it: the paper's
    off-lattice additions, as close as 0.6 d to existing gas, left the gas compressed after
    most resamplings (bench/compression.py) and so held the step to the acoustic limit."""
    block2 = (block_fraction * spacing) ** 2
    inv_d = 1.0 / spacing
    inv_h = 1.0 / h
    point_cell = np.empty(3, np.int64)
    site = np.empty(3)
    dist2 = np.empty(8)
    index, point = _outward_candidates(f, n, spacing, min_neighbors, t_ignite, f_min, step,
                                       pending.x.shape[0])
    count = 0
    for k in range(index.shape[0]):
        i = index[k]
        p0, p1, p2 = point[k, 0], point[k, 1], point[k, 2]
        b0 = np.floor(p0 * inv_d)
        b1 = np.floor(p1 * inv_d)
        b2 = np.floor(p2 * inv_d)
        for corner in range(8):  # the lattice cell's corners around the point
            e0 = (b0 + (corner & 1)) * spacing - p0
            e1 = (b1 + ((corner >> 1) & 1)) * spacing - p1
            e2 = (b2 + (corner >> 2)) * spacing - p2
            dist2[corner] = e0 * e0 + e1 * e1 + e2 * e2
        for _ in range(8):  # nearest first
            best = 0
            for corner in range(1, 8):
                if dist2[corner] < dist2[best]:
                    best = corner
            if dist2[best] == np.inf:
                break
            dist2[best] = np.inf
            c0 = (b0 + (best & 1)) * spacing
            c1 = (b1 + ((best >> 1) & 1)) * spacing
            c2 = (b2 + (best >> 2)) * spacing
            site[0] = c0
            site[1] = c1
            site[2] = c2
            cell_of(site, inv_h, point_cell)
            # where the step left the particles (f is in the grid's sorted order): one that
            # moved into reach from beyond the 27 cells (a step moves at most C h) is missed,
            # rarely, at the cost of one slightly compressed addition
            if _material_near(f.x, f.solid, point_cell[0], point_cell[1], point_cell[2],
                              bucket_start, layout, c0, c1, c2, block2):
                continue
            _record(pending, count, c0, c1, c2, f, i)
            count += 1
            break
    # two flame particles may pick the same site; distinct sites are a spacing apart
    _drop_mutual_duplicates(pending, count, 0.5 * spacing)
    return count


@njit(cache=True)
def _drop_mutual_duplicates(pending, count, dedupe):
    """Greedy in proposal order: keep a proposal unless an earlier kept one is within dedupe.
    Uses the same hashed grid as the neighbour search, with cells of size dedupe."""
    if count == 0:
        return
    inv = 1.0 / dedupe
    layout = sort_by_cell(pending.x, count, inv, pending.cell, pending.bucket_start,
                          pending.order, pending.bucket_of, pending.scratch_cell, pending.fill)
    dedupe2 = dedupe * dedupe
    for c in range(count):
        pending.accepted[c] = 1
    here = np.empty(3, np.int64)
    for c in range(count):
        cell_of(pending.x[c], inv, here)  # the sort's cells (clamped like them)
        cx, cy, cz = here[0], here[1], here[2]
        keep = True
        for dz in range(-1, 2):
            for dy in range(-1, 2):
                for dx in range(-1, 2):
                    b = cell_hash(cx + dx, cy + dy, cz + dz, layout)
                    for kk in range(pending.bucket_start[b], pending.bucket_start[b + 1]):
                        k = pending.order[kk]
                        if k >= c or pending.accepted[k] == 0:
                            continue
                        e0 = pending.x[k, 0] - pending.x[c, 0]
                        e1 = pending.x[k, 1] - pending.x[c, 1]
                        e2 = pending.x[k, 2] - pending.x[c, 2]
                        if e0 * e0 + e1 * e1 + e2 * e2 < dedupe2:
                            keep = False
        if not keep:
            pending.accepted[c] = 0


@njit(cache=True)
def _copy_particle(f, src, dst):
    for k in range(3):
        f.x[dst, k] = f.x[src, k]
        f.v[dst, k] = f.v[src, k]
        f.acc[dst, k] = f.acc[src, k]
        f.normal[dst, k] = f.normal[src, k]
    f.T[dst] = f.T[src]
    f.F[dst] = f.F[src]
    f.Y[dst] = f.Y[src]
    f.solid[dst] = f.solid[src]
    f.rho[dst] = f.rho[src]
    f.p[dst] = f.p[src]
    f.vol[dst] = f.vol[src]
    f.flame_nbr[dst] = f.flame_nbr[src]
    f.nbr_count[dst] = f.nbr_count[src]
    f.delete[dst] = 0


@njit(inline="always", cache=True)
def _survives(delete, solid, i, drop_ghosts):
    # arrays, not the Fields tuple: a helper handed the tuple in a loop made each call cost
    # about 100 ns (numba 0.68): applying a resampling took 0.47 ms on the 1.45 mm candle,
    # 0.04 ms with the arrays (10 % of its step)
    return delete[i] == 0 and not (drop_ghosts and solid[i] == GHOST)


@njit(cache=True)
def count_after_apply(f, n, pending, proposals, drop_ghosts):
    survivors = 0
    delete = f.delete
    solid = f.solid
    for i in range(n):
        if _survives(delete, solid, i, drop_ghosts):
            survivors += 1
    added = 0
    for c in range(proposals):
        added += pending.accepted[c]
    return survivors, added


@njit(cache=True)
def deleted_content(f, n, t_amb):
    """What the marked particles take with them: sum (T - T_amb), sum F, and their count."""
    heat = 0.0
    fuel = 0.0
    marked = 0
    for i in range(n):
        if f.delete[i] != 0:
            heat += f.T[i] - t_amb
            fuel += f.F[i]
            marked += 1
    return heat, fuel, marked


@njit(cache=True)
def apply(f, n, pending, proposals, limit, t_amb, rho0, drop_ghosts):
    """Remove the marked particles (stable order; with drop_ghosts also the ghost air) and
    append the accepted proposals while the count stays within `limit` (the particle budget).
    New particles: F = 0, T = T_amb (paper 5.2.1), fresh air (Y = 1). Returns (new n,
    particles added, proposals refused by the budget)."""
    w = 0
    delete = f.delete
    solid = f.solid
    for i in range(n):
        if _survives(delete, solid, i, drop_ghosts):
            if w != i:
                _copy_particle(f, i, w)
            w += 1
    added = 0
    refused = 0
    for c in range(proposals):
        if pending.accepted[c] == 0:
            continue
        if w >= limit:
            refused += 1
            continue
        for k in range(3):
            f.x[w, k] = pending.x[c, k]
            f.v[w, k] = pending.v[c, k]
            f.acc[w, k] = 0.0
            f.normal[w, k] = 0.0
        f.rho[w] = rho0
        f.vol[w] = 0.0  # set by the next density pass before any pair reads it
        f.p[w] = 0.0
        f.T[w] = t_amb
        f.F[w] = 0.0
        f.Y[w] = 1.0
        f.solid[w] = GAS
        f.flame_nbr[w] = 0
        f.nbr_count[w] = 0
        f.delete[w] = 0
        w += 1
        added += 1
    return w, added, refused
