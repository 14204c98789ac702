"""Struct-of-arrays particle state with headroom, its sorted work copy, and the deferred
add/remove buffers (paper 5.2).

Arrays are allocated for a capacity and grown rarely (doubling, up to the budget), never per
step. Particles 0..n-1 are live. A step gathers the persistent fields of `Fields` into `Sorted`
in cell order, reads only `Sorted` in its passes and writes the new state back into `Fields`
(in the sorted order): the gather is the only permutation, and the derived fields (density,
normals, counts) are computed in that same order, so everything in `Fields` always agrees.
"""
from __future__ import annotations

from collections import namedtuple

import numpy as np

# Particle kinds, stored in `solid`: a solid's slot (>= 0), simulated gas, or ghost air.
GAS = -1
GHOST = -2

Fields = namedtuple("Fields", [
    # persistent state, gathered every step
    "x", "v",                    # (cap, 3) float
    "T", "F", "Y",               # (cap,) float: temperature, fuel, oxidiser (physical model)
    "solid",                     # (cap,) int32: solid slot, GAS or GHOST
    # derived in each step, in the same order
    "rho", "p", "vol",           # (cap,) float: density, pressure, volume m / rho
    "acc", "normal",             # (cap, 3) float
    "flame_nbr",                 # (cap,) int32: flame neighbours, self included (5.2.2)
    "nbr_count",                 # (cap,) int32: gas and solid neighbours, self included (5.2.1)
    "delete",                    # (cap,) int8: marked by resampling, removed next step
])
PERSISTENT = ("x", "v", "T", "F", "Y", "solid")
VECTOR_FIELDS = ("x", "v", "acc", "normal")
INT_FIELDS = {"solid": np.int32, "flame_nbr": np.int32, "nbr_count": np.int32,
              "delete": np.int8}

# The sorted copies the passes read (gathered from Fields every step).
Sorted = namedtuple("Sorted", ["x", "v", "T", "F", "Y", "solid"])

# Buffers of the neighbour search.
Grid = namedtuple("Grid", ["cell", "bucket_start", "order", "bucket_of", "tmp_cell", "fill",
                           "nbr", "nbr_len"])

# Proposed additions, applied at the start of the next step.
Pending = namedtuple("Pending", ["x", "v", "accepted", "scratch_cell", "bucket_start", "order",
                                 "bucket_of", "fill", "cell"])

# Open-addressing set of lattice sites, for ghost-air generation (ghost_air.py).
SiteTable = namedtuple("SiteTable", ["keys", "stamp", "state", "generation", "vsum", "wsum",
                                     "listed"])

# Burning sources of the physical model (emission.py): per body its fuel rate [kg/s], the fuel
# it owes (kg, waiting for room), its temperature, bounding sphere (centre, radius) and number
# of emission sites; per emission site its world position, velocity and body.
Sources = namedtuple("Sources", ["rate", "owed", "temperature", "centre", "radius", "sites",
                                 "site_x", "site_v", "site_source"])


def _array(name, capacity, dtype):
    if name in VECTOR_FIELDS:
        return np.zeros((capacity, 3), dtype=dtype)
    if name in INT_FIELDS:
        return np.zeros(capacity, dtype=INT_FIELDS[name])
    return np.zeros(capacity, dtype=dtype)


def allocate_fields(capacity: int, dtype) -> Fields:
    arrays = {name: _array(name, capacity, dtype) for name in Fields._fields}
    arrays["solid"][:] = GAS
    arrays["Y"][:] = 1.0
    return Fields(**arrays)


def allocate_sorted(capacity: int, dtype) -> Sorted:
    return Sorted(**{name: _array(name, capacity, dtype) for name in Sorted._fields})


def grow_fields(old: Fields, n: int, capacity: int) -> Fields:
    new = allocate_fields(capacity, old.x.dtype)
    for a, b in zip(old, new):
        b[:n] = a[:n]
    return new


def allocate_pending(capacity: int, dtype) -> Pending:
    from .neighbors import table_size_for
    m = table_size_for(capacity)
    return Pending(
        x=np.zeros((capacity, 3), dtype=dtype), v=np.zeros((capacity, 3), dtype=dtype),
        accepted=np.zeros(capacity, dtype=np.int8),
        scratch_cell=np.zeros((capacity, 3), dtype=np.int64),
        bucket_start=np.zeros(m + 1, dtype=np.int64), order=np.zeros(capacity, dtype=np.int64),
        bucket_of=np.zeros(capacity, dtype=np.int64), fill=np.zeros(m, dtype=np.int64),
        cell=np.zeros((capacity, 3), dtype=np.int64))


def allocate_grid(capacity: int) -> Grid:
    from .neighbors import LIST_SLOTS, table_size_for
    m = table_size_for(capacity)
    return Grid(
        cell=np.zeros((capacity, 3), dtype=np.int64), bucket_start=np.zeros(m + 1, dtype=np.int64),
        order=np.zeros(capacity, dtype=np.int64), bucket_of=np.zeros(capacity, dtype=np.int64),
        tmp_cell=np.zeros((capacity, 3), dtype=np.int64), fill=np.zeros(m, dtype=np.int64),
        nbr=np.zeros((capacity, LIST_SLOTS), dtype=np.int32),
        nbr_len=np.zeros(capacity, dtype=np.int32))


def allocate_sites(capacity: int) -> SiteTable:
    """A site table for up to about `capacity` sites at a load of at most 1/4."""
    size = 64
    while size < 4 * capacity:
        size *= 2
    return SiteTable(keys=np.zeros((size, 3), dtype=np.int64),
                     stamp=np.zeros(size, dtype=np.int32),
                     state=np.zeros(size, dtype=np.int8),
                     generation=np.zeros(1, dtype=np.int32),
                     vsum=np.zeros((size, 3)), wsum=np.zeros(size),
                     listed=np.zeros(size, dtype=np.int64))
