"""Struct-of-arrays particle state with headroom, and the deferred add/remove buffers (paper 5.2).

Arrays are allocated for a capacity and grown rarely (doubling, up to the budget), never per
step. Particles 0..n-1 are live. `Fields` is the namedtuple the compiled step receives.
"""
from __future__ import annotations

from collections import namedtuple

import numpy as np

# Per-particle arrays, in the order the compiled code expects. All are permuted together
# whenever particles are re-sorted for locality (the CompactNSearch warning).
Fields = namedtuple("Fields", [
    "x", "v", "acc", "normal",            # (cap, 3) float
    "rho", "p", "T", "F", "dTdt", "dFdt",  # (cap,) float
    "solid",                              # (cap,) int32: solid particle slot, -1 for gas
    "flame_nbr",                          # (cap,) int32: flame neighbours, self included
    "delete",                             # (cap,) int8: marked by resampling, removed next step
])
VECTOR_FIELDS = ("x", "v", "acc", "normal")
INT_FIELDS = {"solid": np.int32, "flame_nbr": np.int32, "delete": np.int8}

# Buffers of the neighbour search and of the permutation (scratch of each field type).
Grid = namedtuple("Grid", ["cell", "bucket_start", "order", "bucket_of", "tmp_cell", "fill",
                           "nbr", "nbr_count", "wanted", "scratch3", "scratch1",
                           "scratch_i32", "scratch_i8"])

# Proposed additions, applied at the start of the next step.
Pending = namedtuple("Pending", ["x", "v", "accepted", "scratch_cell", "bucket_start", "order",
                                 "bucket_of", "fill", "cell"])


def allocate_fields(capacity: int, dtype) -> Fields:
    arrays = {}
    for name in Fields._fields:
        if name in VECTOR_FIELDS:
            arrays[name] = np.zeros((capacity, 3), dtype=dtype)
        elif name in INT_FIELDS:
            arrays[name] = np.zeros(capacity, dtype=INT_FIELDS[name])
        else:
            arrays[name] = np.zeros(capacity, dtype=dtype)
    arrays["solid"][:] = -1
    return Fields(**arrays)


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


def allocate_grid(capacity: int, width: int, dtype) -> Grid:
    from .neighbors import table_size_for
    m = table_size_for(capacity)
    return Grid(
        cell=np.zeros((capacity, 3), dtype=np.int64), bucket_start=np.zeros(m + 1, dtype=np.int64),
        order=np.zeros(capacity, dtype=np.int64), bucket_of=np.zeros(capacity, dtype=np.int64),
        tmp_cell=np.zeros((capacity, 3), dtype=np.int64), fill=np.zeros(m, dtype=np.int64),
        nbr=np.zeros((capacity, width), dtype=np.int32),
        nbr_count=np.zeros(capacity, dtype=np.int32), wanted=np.zeros(capacity, dtype=np.int8),
        scratch3=np.zeros((capacity, 3), dtype=dtype), scratch1=np.zeros(capacity, dtype=dtype),
        scratch_i32=np.zeros(capacity, dtype=np.int32),
        scratch_i8=np.zeros(capacity, dtype=np.int8))
