"""Neighbour search over unbounded space (paper 5.1; Green 2008, "Particle-based fluid sim.").

Cells of size h are virtual: integer cell coordinates are hashed into a table of 2^k buckets, so
no domain is declared and a flame may drift anywhere. Particles are counting-sorted by bucket
(`sort_by_cell`), every per-particle field is then permuted together by the caller, and a
fixed-width neighbour list is filled (`fill_neighbor_lists`). Different cells that share a
bucket are told apart by the stored cell coordinates, so no pair is visited twice.

The bucket of a cell is its linear index over the cloud's current bounding box of cells,
modulo the table size: key = (ix - ox) + sx (iy - oy) + sx sy (iz - oz), with strides sx, sy
powers of two just above the box's extents. For a compact cloud this is collision-free and
lexicographic, so the particles of neighbouring rows sit close in memory; for clusters far apart
the keys wrap around and merely collide (told apart by the cell check). Either way the three
cells of a row that a neighbourhood touches are three consecutive buckets, scanned as one range
(9 ranges per particle instead of 27 scattered lookups). The `layout` array carries
[mask, ox, oy, oz, sx, sx*sy] from the sort to the searches.
"""
import numpy as np
from numba import njit, prange

from .threads import PARALLEL

# Bounds of the cell coordinates so that a hash never overflows; 2^40 cells of h.
_CELL_LIMIT = 1 << 40


def table_size_for(n: int) -> int:
    """Power-of-two bucket count, at least twice the particle count."""
    size = 64
    while size < 2 * n:
        size *= 2
    return size


_MAX_STRIDE = 1 << 10  # beyond a box this wide (in cells), keys wrap: correct, less local


@njit(inline="always", cache=True)
def cell_hash(ix, iy, iz, layout):
    """Bucket of cell (ix, iy, iz) under `layout` (see the module docstring)."""
    return ((ix - layout[1]) + (iy - layout[2]) * layout[4]
            + (iz - layout[3]) * layout[5]) & layout[0]


@njit(inline="always", cache=True)
def _stride(extent):
    s = 1
    while s < extent + 3 and s < _MAX_STRIDE:
        s *= 2
    return s


@njit(cache=True)
def sort_by_cell(x, n, inv_cell, cell, bucket_start, order, bucket_of, tmp_cell, fill):
    """Counting sort of particles 0..n-1 by hashed cell (Green 2008).

    Writes per particle its integer cell (in the new order, into `cell`), the bucket offsets
    `bucket_start[0..M]`, and `order` with new_index -> old_index; returns the layout array
    the searches need (M, a power of two of at least 2n, follows the particle count, not the
    capacity). tmp_cell (n,3) and fill (M) are scratch buffers, so a step allocates nothing
    but the 6-element layout.
    """
    m = 64
    while m < 2 * n:
        m *= 2
    for b in range(m + 1):
        bucket_start[b] = 0
    lo = np.full(3, _CELL_LIMIT, dtype=np.int64)
    hi = np.full(3, -_CELL_LIMIT, dtype=np.int64)
    for i in range(n):
        for k in range(3):
            c = np.floor(x[i, k] * inv_cell)
            # clamp keeps the integer conversion defined for absurd coordinates
            if c > _CELL_LIMIT:
                c = _CELL_LIMIT
            elif c < -_CELL_LIMIT:
                c = -_CELL_LIMIT
            tmp_cell[i, k] = np.int64(c)
            lo[k] = min(lo[k], tmp_cell[i, k])
            hi[k] = max(hi[k], tmp_cell[i, k])
    layout = np.empty(6, dtype=np.int64)
    layout[0] = m - 1
    for k in range(3):
        # one empty cell of margin below the box, so that ix - 1 never goes below the origin
        layout[1 + k] = lo[k] - 1 if n > 0 else 0
    sx = _stride(hi[0] - lo[0]) if n > 0 else 1
    sy = _stride(hi[1] - lo[1]) if n > 0 else 1
    layout[4] = sx
    layout[5] = sx * sy
    if sx * sy >= m:
        # a box this wide (clusters far apart) makes the z stride, a power of two, a multiple
        # of the table size: every z layer (and with sx >= m every row) would alias onto the
        # same buckets. Odd multipliers instead: a plain hash, still consecutive along x.
        layout[4] = 19349663
        layout[5] = 83492791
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
def permute_rows(a, order, n, scratch):
    """a[k] = a[order[k]] for k < n, for a 1-D or 2-D per-particle array (scratch: same shape)."""
    for k in range(n):
        scratch[k] = a[order[k]]
    a[:n] = scratch[:n]


@njit(cache=True)
def fill_neighbor_lists(x, n, h, cell, bucket_start, layout, nbr, nbr_count):
    """For each particle the indices j (j = i included) with |x_i - x_j| < h.

    nbr is (capacity, K); a particle with more than K neighbours keeps the first K and
    nbr_count holds its true count, so the caller can widen K and run again.
    """
    fill_neighbor_lists_of(x, n, h, cell, bucket_start, layout, np.ones(0, np.int8), nbr,
                           nbr_count)


@njit(parallel=PARALLEL, cache=True)
def fill_neighbor_lists_of(x, n, h, cell, bucket_start, layout, wanted, nbr, nbr_count):
    """As fill_neighbor_lists, for the particles with wanted[i] != 0 only (all if `wanted` is
    empty); the others get a count of 0. They are still found as neighbours of the rest."""
    h2 = h * h
    width = nbr.shape[1]
    mask = layout[0]
    everyone = wanted.shape[0] == 0
    for i in prange(n):
        if not everyone and wanted[i] == 0:
            nbr_count[i] = 0
            continue
        cx = cell[i, 0]
        cy = cell[i, 1]
        cz = cell[i, 2]
        xi0 = x[i, 0]
        xi1 = x[i, 1]
        xi2 = x[i, 2]
        count = 0
        for dz in range(-1, 2):
            for dy in range(-1, 2):
                oy = cy + dy
                oz = cz + dz
                first = cell_hash(cx - 1, oy, oz, layout)
                # one range of three buckets, or three ranges where the table wraps around
                pieces = 1 if first + 2 <= mask else 3
                for piece in range(pieces):
                    if pieces == 1:
                        lo = bucket_start[first]
                        hi = bucket_start[first + 3]
                    else:
                        b = (first + piece) & mask
                        lo = bucket_start[b]
                        hi = bucket_start[b + 1]
                    for j in range(lo, hi):
                        r0 = xi0 - x[j, 0]
                        r1 = xi1 - x[j, 1]
                        r2 = xi2 - x[j, 2]
                        if r0 * r0 + r1 * r1 + r2 * r2 >= h2:
                            continue
                        # a bucket may also hold another row's cells: count j only from
                        # the row it belongs to (the distance test first: it is cheaper)
                        if cell[j, 1] != oy or cell[j, 2] != oz or abs(cell[j, 0] - cx) > 1:
                            continue
                        if count < width:
                            nbr[i, count] = j
                        count += 1
        nbr_count[i] = count


def brute_force_neighbors(x: np.ndarray, h: float):
    """O(N^2) reference: list of sorted neighbour index arrays (self included). Test oracle."""
    d2 = ((x[:, None, :] - x[None, :, :]) ** 2).sum(-1)
    return [np.flatnonzero(row < h * h) for row in d2]
