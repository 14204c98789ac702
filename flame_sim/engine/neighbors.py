"""Neighbour search over unbounded space (paper 5.1; Green 2008, "Particle-based fluid sim.").

Cells of size h are virtual: integer cell coordinates are hashed into a table of 2^k buckets, so
no domain is declared and a flame may drift anywhere. Particles are counting-sorted by bucket
(`sort_by_cell`) and the caller gathers every per-particle field into that order. The density
pass scans, for particle i, the nine rows of three cells around its cell (`row_first_bucket`,
`row_ranges`), which are nine runs of consecutive buckets, i.e. nine contiguous index ranges of
the sorted arrays (the approach of the project's numba yardstick and of most GPU SPH codes);
while it does, it lists each particle's neighbours (`list_candidate`), and the force pass of
the same step reads that list (`listed_neighbors`) instead of scanning again: a scan tests
about 216 candidates for the 27-40 that lie within h, and the force pass's pair loop is the
costlier one. The list lives one step (no skin, nothing to invalidate).

The bucket of a cell is its linear index over the cloud's bounding box of cells, modulo the table
size: key = (ix - ox) + sx (iy - oy) + sx sy (iz - oz), sx and sy powers of two at least 3 above
the box's extents. For clusters far apart the strides are large odd numbers instead. Either way
`sort_by_cell` checks that the 27 cells around any cell fall into 27 different buckets, so a
scan visits every particle at most once and the distance test alone decides: a particle of
another cell that shares a bucket is farther than h (cells are h wide). The `layout` array
carries [mask, ox, oy, oz, sx, sx*sy] from the sort to the scans.
"""
import numpy as np
from numba import njit

from .kernels import poly6

# Bounds of the cell coordinates so that a hash never overflows; 2^40 cells of h.
_CELL_LIMIT = 1 << 40
_MAX_STRIDE = 1 << 10  # beyond a box this wide (in cells), keys wrap: correct, less local
# Odd strides for clusters far apart; tried in turn until the 9 rows of a neighbourhood fall
# into distinct buckets (a fixed, deterministic list).
_ODD_STRIDES = ((19349663, 83492791), (73856093, 19349669), (2654435761, 805459861),
                (1000003, 998244353))
# Slots of a particle's neighbour list: 27 neighbours on the rest lattice (h = 2d), more only
# where the gas is compressed over 2.3x; a particle with 64 or more is scanned again by the force
# pass (listed_neighbors), so the list never limits what is found.
LIST_SLOTS = 64


def table_size_for(n: int) -> int:
    """Power-of-two bucket count, at least four times the particle count (the sort uses up
    to that many buckets to keep a compact cloud's keys collision-free)."""
    size = 64
    while size < 4 * n:
        size *= 2
    return size


@njit(inline="always", cache=True)
def cell_hash(ix, iy, iz, layout):
    """Bucket of cell (ix, iy, iz) under `layout` (see the module docstring)."""
    return ((ix - layout[1]) + (iy - layout[2]) * layout[4]
            + (iz - layout[3]) * layout[5]) & layout[0]


@njit(inline="always", cache=True)
def row_first_bucket(cx, cy, cz, row, layout):
    """Bucket of cell (cx - 1, cy + dy, cz + dz) for row = 3 (dz + 1) + (dy + 1), 0..8: the
    first of the three consecutive buckets that hold that row of the neighbourhood."""
    dz = row // 3 - 1
    dy = row % 3 - 1
    return cell_hash(cx - 1, cy + dy, cz + dz, layout)


@njit(inline="always", cache=True)
def row_ranges(first, mask, bucket_start):
    """Index ranges [lo1, hi1) and [lo2, hi2) of the three buckets first..first+2; the second
    is empty unless the three wrap around the end of the table."""
    if first + 2 <= mask:
        return bucket_start[first], bucket_start[first + 3], 0, 0
    return bucket_start[first], bucket_start[mask + 1], 0, bucket_start[first + 2 - mask]


@njit(inline="always", cache=True)
def range_index(t, lo1, len1, lo2):
    """The t-th index of the two ranges of `row_ranges` taken one after the other."""
    return lo1 + t if t < len1 else lo2 + t - len1


@njit(inline="always", cache=True)
def _stride(extent):
    s = 4
    while s < extent + 3 and s < _MAX_STRIDE:
        s *= 2
    return s


@njit(cache=True)
def _rows_distinct(layout):
    """True when the 9 rows around any cell start at buckets at least 3 apart (mod M), so the
    27 cells of a neighbourhood occupy 27 different buckets."""
    m = layout[0] + 1
    for a in range(9):
        for b in range(a + 1, 9):
            d = ((a % 3 - b % 3) * layout[4] + (a // 3 - b // 3) * layout[5]) % m
            if d < 0:
                d += m
            if d < 3 or d > m - 3:
                return False
    return True


@njit(cache=True)
def cell_of(x, inv_cell, out):
    """Integer cell coordinates of position x (clamped so the conversion stays defined for
    absurd coordinates, NaN included: a blown-up state must not index out of the tables),
    written into out[0:3]."""
    for k in range(3):
        c = np.floor(x[k] * inv_cell)
        if not c > -_CELL_LIMIT:  # also NaN
            c = -_CELL_LIMIT
        elif c > _CELL_LIMIT:
            c = _CELL_LIMIT
        out[k] = np.int64(c)


@njit(cache=True)
def sort_by_cell(x, n, inv_cell, cell, bucket_start, order, bucket_of, tmp_cell, fill):
    """Counting sort of particles 0..n-1 by hashed cell (Green 2008).

    Writes per particle its integer cell (in the new order, into `cell`), the bucket offsets
    `bucket_start[0..M]`, and `order` with new_index -> old_index; returns the layout array the
    scans need. M is a power of two between 2n and the allocated table, as small as keeps a
    compact cloud's keys collision-free. tmp_cell (n,3) and fill (M) are scratch buffers.
    """
    allocated = fill.shape[0]
    lo = np.full(3, _CELL_LIMIT, dtype=np.int64)
    hi = np.full(3, -_CELL_LIMIT, dtype=np.int64)
    for i in range(n):
        cell_of(x[i], inv_cell, tmp_cell[i])
        for k in range(3):
            lo[k] = min(lo[k], tmp_cell[i, k])
            hi[k] = max(hi[k], tmp_cell[i, k])
    layout = np.empty(6, dtype=np.int64)
    for k in range(3):
        # one empty cell of margin below the box, so that ix - 1 never goes below the origin
        layout[1 + k] = lo[k] - 1 if n > 0 else 0
    sx = _stride(hi[0] - lo[0]) if n > 0 else 4
    sy = _stride(hi[1] - lo[1]) if n > 0 else 4
    span = sx * sy * ((hi[2] - lo[2] + 3) if n > 0 else 1)
    m = 64
    while m < 2 * n or (m < span and 2 * m <= allocated):
        m *= 2
    layout[0] = m - 1
    layout[4] = sx
    layout[5] = sx * sy
    if not _rows_distinct(layout):
        # a box this wide (clusters far apart) makes power-of-two strides alias whole layers
        # onto the same buckets: odd strides instead, a plain hash still consecutive along x
        for k in range(len(_ODD_STRIDES)):
            layout[4] = _ODD_STRIDES[k][0] % m
            layout[5] = _ODD_STRIDES[k][1] % m
            if _rows_distinct(layout):
                break
    for b in range(m + 1):
        bucket_start[b] = 0
    for i in range(n):
        b = cell_hash(tmp_cell[i, 0], tmp_cell[i, 1], tmp_cell[i, 2], layout)
        bucket_of[i] = b
        bucket_start[b + 1] += 1
    for b in range(m):
        bucket_start[b + 1] += bucket_start[b]
    for b in range(m):
        fill[b] = bucket_start[b]
    for i in range(n):
        b = bucket_of[i]
        k = fill[b]
        fill[b] = k + 1
        order[k] = i
    for k in range(n):
        i = order[k]
        cell[k, 0] = tmp_cell[i, 0]
        cell[k, 1] = tmp_cell[i, 1]
        cell[k, 2] = tmp_cell[i, 2]
    return layout


@njit(cache=True)
def neighbors_by_scan(x, n, h, cell, bucket_start, layout, i, out):
    """Indices j (i included) within h of sorted particle i, by the same row scan the passes
    use; returns their count (at most len(out) are stored). For tests and resampling."""
    h2 = h * h
    mask = layout[0]
    count = 0
    for row in range(9):
        first = row_first_bucket(cell[i, 0], cell[i, 1], cell[i, 2], row, layout)
        lo1, hi1, lo2, hi2 = row_ranges(first, mask, bucket_start)
        len1 = hi1 - lo1
        for t in range(len1 + hi2 - lo2):
            j = range_index(t, lo1, len1, lo2)
            r0 = x[i, 0] - x[j, 0]
            r1 = x[i, 1] - x[j, 1]
            r2 = x[i, 2] - x[j, 2]
            if r0 * r0 + r1 * r1 + r2 * r2 < h2:
                if count < out.shape[0]:
                    out[count] = j
                count += 1
    return count


@njit(inline="always", cache=True)
def list_candidate(nbr, i, count, j, within):
    """The density pass's scan met j: store it in i's next slot and count it when it lies
    within h. Branch-free (a candidate that is not a neighbour is overwritten by the next), so
    the density sum of poly6_row_listed keeps no data-dependent branch; past the last slot it
    only counts. Returns the count."""
    nbr[i, min(count, nbr.shape[1] - 1)] = j
    return count + (1 if within else 0)


@njit(inline="always", cache=True)
def poly6_row_listed(x, xi0, xi1, xi2, lo, hi, h2, c_poly6, nbr, i, listed):
    """One cell row's share of sum_j W_poly6(r_ij) for particle i (the density pass's steps
    without counts, both models), listing the neighbours as it goes: branch-free, since
    W_poly6 vanishes at r = h. Returns (the row's sum, the new list count)."""
    acc = 0.0
    for j in range(lo, hi):
        r0 = xi0 - x[j, 0]
        r1 = xi1 - x[j, 1]
        r2 = xi2 - x[j, 2]
        rr = r0 * r0 + r1 * r1 + r2 * r2
        acc += poly6(min(rr, h2), h2, c_poly6)
        listed = list_candidate(nbr, i, listed, j, rr < h2)
    return acc, listed


@njit(inline="always", cache=True)
def listed_neighbors(x, h, cell, bucket_start, layout, i, nbr, nbr_len):
    """The neighbours of i that the density pass listed (i included), in scan order; a
    particle with as many as the list's slots is scanned again (the same order): its last
    slot may hold a later candidate."""
    count = nbr_len[i]
    if count < nbr.shape[1]:
        return nbr[i, :count]
    out = np.empty(count, nbr.dtype)
    found = neighbors_by_scan(x, 0, h, cell, bucket_start, layout, i, out)
    # never the unwritten tail: a rescan that finds fewer (a blown-up, NaN state) would
    # hand out uninitialised indices
    return out[:min(found, count)]


def brute_force_neighbors(x: np.ndarray, h: float):
    """O(N^2) reference: list of sorted neighbour index arrays (self included). Test oracle."""
    d2 = ((x[:, None, :] - x[None, :, :]) ** 2).sum(-1)
    return [np.flatnonzero(row < h * h) for row in d2]
