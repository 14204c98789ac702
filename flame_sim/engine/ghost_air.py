"""Ghost air: the unsimulated ambient as a shell of passive particles around the gas (after
Schechter and Bridson 2012, "Ghost SPH for animating water", ACM TOG 31(4), where ghost air
particles are sampled in a band around the liquid; here on a fixed lattice instead of Poisson
disks, since the band is rebuilt often).

With each resampling the shell is rebuilt: every lattice site (spacing d) within h of a gas
particle gets a ghost, unless a gas or solid particle lies within BLOCK_FRACTION d of it. A
ghost has the ambient state (rho_0, p = 0, T_amb, no fuel, fresh air) and the kernel-weighted
velocity of the gas around its site (GAS_VELOCITY_SHARE of it, the rest the wind's), so a
rising plume is not held under a lid of air at rest. Gas next to the shell has fuller
neighbourhoods and its pressure is measured against the ambient's; the gas still sits below
rho_0 (README, "Physical model"), since the clamp leaves rarefied gas alone.
"""
import numpy as np
from numba import njit

from .layout import C_GHOSTS, C_N, K_H, K_MASS, K_RHO0, K_SPACING, K_TAMB, K_WX, K_WY, K_WZ
from .particles import GAS, GHOST
from .resampling import _copy_particle

# A site closer than this to a gas or solid particle gets no ghost. One spacing: at 0.75 d a
# gas lattice offset by half a spacing from the sites interpenetrates the shell (density
# +40 %, a quiet block explodes); at d the interface is slightly rarefied and, with the clamp,
# pressure-free (tests/test_physical_model.py, the quiet block).
BLOCK_FRACTION = 1.0
# The ghosts move with the kernel-weighted gas velocity around them (Ghost SPH's extrapolated
# air velocity), so a rising plume is not held under a lid of air at rest.
GAS_VELOCITY_SHARE = 1.0
_BLOCKED = 1
_EMITTED = 2
_FAR_M = 1000.0


@njit(inline="always", cache=True)
def _slot(sites, ix, iy, iz, gen, box):
    """The table slot of site (ix, iy, iz): where it is stored, or the free slot where it
    would go (a slot is in use when its stamp is the current generation). In a dense box
    (from _dense_box) the slot is the site's index in the box, so that neighbouring sites
    share cache lines and nothing is probed; otherwise a hash with linear probing."""
    dense, x0, y0, z0, ny, nz = box
    if dense:
        return ((ix - x0) * ny + (iy - y0)) * nz + (iz - z0)
    mask = sites.stamp.shape[0] - 1
    b = ((ix * 73856093) ^ (iy * 19349663) ^ (iz * 83492791)) & mask
    while sites.stamp[b] == gen:
        if sites.keys[b, 0] == ix and sites.keys[b, 1] == iy and sites.keys[b, 2] == iz:
            return b
        b = (b + 1) & mask
    return b


@njit(cache=True)
def _dense_box(lo, hi, margin, inv_d, table_size):
    """(dense, first site x, y, z, extent y, z): the sites of the box [lo, hi] grown by
    `margin`, addressed densely when they fit the table (its volume is checked in floating
    point first, so an absurd box cannot overflow the integers). A tuple of scalars, not an
    array: an array handed to the inlined _slot in the hot loop made regeneration 4x slower
    (numba 0.68)."""
    volume = 1.0
    for k in range(3):
        volume *= (hi[k] - lo[k] + 2.0 * margin) * inv_d + 3.0
    if not volume <= table_size:
        return False, 0, 0, 0, 0, 0
    x0 = np.int64(np.floor((lo[0] - margin) * inv_d))
    y0 = np.int64(np.floor((lo[1] - margin) * inv_d))
    z0 = np.int64(np.floor((lo[2] - margin) * inv_d))
    nx = np.int64(np.ceil((hi[0] + margin) * inv_d)) - x0 + 1
    ny = np.int64(np.ceil((hi[1] + margin) * inv_d)) - y0 + 1
    nz = np.int64(np.ceil((hi[2] + margin) * inv_d)) - z0 + 1
    return nx * ny * nz <= table_size, x0, y0, z0, ny, nz


@njit(inline="always", cache=True)
def _placeable(f, i):
    """A position the site arithmetic can take: finite and within a kilometre (a blown-up
    state's particles get no sites; `statistics()['finite']` reports the state)."""
    for k in range(3):
        if not abs(f.x[i, k]) < _FAR_M:
            return False
    return True


@njit(inline="always", cache=True)
def _claim(sites, b, ix, iy, iz, gen, state):
    sites.stamp[b] = gen
    sites.keys[b, 0] = ix
    sites.keys[b, 1] = iy
    sites.keys[b, 2] = iz
    sites.state[b] = state


@njit(cache=True)
def drop_ghosts(f, n):
    """Remove every ghost particle (stable order); returns the new count."""
    w = 0
    for i in range(n):
        if f.solid[i] != GHOST:
            if w != i:
                _copy_particle(f, i, w)
            w += 1
    return w


@njit(cache=True)
def regenerate_ghosts(f, counters, sites, c, capacity):
    """Rebuild the ghost-air shell around the gas (module docstring). Returns False, with no
    ghost left, when the arrays must grow first."""
    n = drop_ghosts(f, counters[C_N])
    counters[C_N] = n
    counters[C_GHOSTS] = 0
    d = c[K_SPACING]
    h = c[K_H]
    inv_d = 1.0 / d
    gen = sites.generation[0] + 1
    if gen >= 1 << 30:  # wrap the stamps before they overflow
        sites.stamp[:] = 0
        gen = 1
    sites.generation[0] = gen
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    any_gas = False
    for i in range(n):
        if f.solid[i] == GAS and _placeable(f, i):
            any_gas = True
            for k in range(3):
                lo[k] = min(lo[k], f.x[i, k])
                hi[k] = max(hi[k], f.x[i, k])
    if not any_gas:
        return True
    block2 = (BLOCK_FRACTION * d) ** 2
    # every site claimed below is within 1.5 d of a particle within 2h of the gas's box
    box = _dense_box(lo, hi, 2.0 * h + 2.0 * d, inv_d, sites.stamp.shape[0])
    # 1. sites taken by gas, or by solids near the gas. The squared offsets along each axis
    # are computed once per particle, not per site (a quarter of the rebuild's time); the
    # sums are the ones a site-by-site test makes, in the same order, so the shell is the same
    dense, x0, y0, z0, ny, nz = box
    bx2 = np.empty(3)
    by2 = np.empty(3)
    bz2 = np.empty(3)
    for i in range(n):
        if not _placeable(f, i):
            continue
        if f.solid[i] != GAS:
            near = True
            for k in range(3):
                if f.x[i, k] < lo[k] - 2.0 * h or f.x[i, k] > hi[k] + 2.0 * h:
                    near = False
            if not near:
                continue
        bx = np.int64(np.round(f.x[i, 0] * inv_d))
        by = np.int64(np.round(f.x[i, 1] * inv_d))
        bz = np.int64(np.round(f.x[i, 2] * inv_d))
        for o in range(3):
            e = (bx + o - 1) * d - f.x[i, 0]
            bx2[o] = e * e
            e = (by + o - 1) * d - f.x[i, 1]
            by2[o] = e * e
            e = (bz + o - 1) * d - f.x[i, 2]
            bz2[o] = e * e
        for ox in range(3):
            for oy in range(3):
                in_plane = bx2[ox] + by2[oy]
                if in_plane >= block2:
                    continue
                for oz in range(3):
                    if in_plane + bz2[oz] >= block2:
                        continue
                    sx = bx + ox - 1
                    sy = by + oy - 1
                    sz = bz + oz - 1
                    b = _slot(sites, sx, sy, sz, gen, box)
                    if sites.stamp[b] != gen:
                        _claim(sites, b, sx, sy, sz, gen, _BLOCKED)
    # 2. every free site within h of a gas particle, with the kernel-weighted mean velocity
    # of the gas around it (the ambient next to the gas moves with it: no lid on a plume);
    # squared offsets once per particle as in 1, and each site of a column tested in turn
    # (cheaper on these machines than bounding the column with a square root)
    reach = int(h * inv_d + 0.5)
    h2 = h * h
    listed = 0
    span = 2 * reach + 1
    ex = np.empty(span)
    ey = np.empty(span)
    ez = np.empty(span)
    for i in range(n):
        if f.solid[i] != GAS or not _placeable(f, i):
            continue
        bx = np.int64(np.round(f.x[i, 0] * inv_d))
        by = np.int64(np.round(f.x[i, 1] * inv_d))
        bz = np.int64(np.round(f.x[i, 2] * inv_d))
        for o in range(span):
            e = (bx + o - reach) * d - f.x[i, 0]
            ex[o] = e * e
            e = (by + o - reach) * d - f.x[i, 1]
            ey[o] = e * e
            e = (bz + o - reach) * d - f.x[i, 2]
            ez[o] = e * e
        for ox in range(span):
            if ex[ox] >= h2:
                continue
            for oy in range(span):
                in_plane = ex[ox] + ey[oy]
                if in_plane >= h2:
                    continue
                sx = bx + ox - reach
                sy = by + oy - reach
                # in a dense box the column's sites are consecutive slots
                column = ((sx - x0) * ny + (sy - y0)) * nz + (bz - reach - z0)
                for oz in range(span):
                    r2 = in_plane + ez[oz]
                    if r2 >= h2:
                        continue
                    sz = bz + oz - reach
                    b = column + oz if dense else _slot(sites, sx, sy, sz, gen, box)
                    if sites.stamp[b] != gen:
                        _claim(sites, b, sx, sy, sz, gen, _EMITTED)
                        sites.vsum[b, 0] = 0.0
                        sites.vsum[b, 1] = 0.0
                        sites.vsum[b, 2] = 0.0
                        sites.wsum[b] = 0.0
                        sites.listed[listed] = b
                        listed += 1
                    elif sites.state[b] != _EMITTED:
                        continue
                    q = h2 - r2
                    w = q * q * q
                    sites.vsum[b, 0] += w * f.v[i, 0]
                    sites.vsum[b, 1] += w * f.v[i, 1]
                    sites.vsum[b, 2] += w * f.v[i, 2]
                    sites.wsum[b] += w
    if n + listed > capacity:
        return False
    # 3. the ghosts
    w0 = c[K_WX]
    w1 = c[K_WY]
    w2 = c[K_WZ]
    rho0 = c[K_RHO0]
    t_amb = c[K_TAMB]
    total = n
    for k in range(listed):
        b = sites.listed[k]
        inv_w = 1.0 / sites.wsum[b]
        f.x[total, 0] = sites.keys[b, 0] * d
        f.x[total, 1] = sites.keys[b, 1] * d
        f.x[total, 2] = sites.keys[b, 2] * d
        f.v[total, 0] = w0 + GAS_VELOCITY_SHARE * (sites.vsum[b, 0] * inv_w - w0)
        f.v[total, 1] = w1 + GAS_VELOCITY_SHARE * (sites.vsum[b, 1] * inv_w - w1)
        f.v[total, 2] = w2 + GAS_VELOCITY_SHARE * (sites.vsum[b, 2] * inv_w - w2)
        for kk in range(3):
            f.acc[total, kk] = 0.0
            f.normal[total, kk] = 0.0
        f.T[total] = t_amb
        f.F[total] = 0.0
        f.Y[total] = 1.0
        f.solid[total] = GHOST
        f.rho[total] = rho0
        f.vol[total] = c[K_MASS] / rho0
        f.p[total] = 0.0
        f.flame_nbr[total] = 0
        f.nbr_count[total] = 0
        f.delete[total] = 0
        total += 1
    counters[C_N] = total
    counters[C_GHOSTS] = total - n
    return True
