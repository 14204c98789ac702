"""Where the density pass's scan spends its time: variants of its sum on one warmed state.

The physical candle at the paper's resolution (1.45 mm) runs 0.8 s; its state is sorted once,
then each variant runs over the same sorted state in one process, interleaved, 7 rounds of 50
calls (best and median reported, per gas particle the scan heads):
- the engine's density pass (physical model), without and with the resampling counts;
- the nine rows' bucket ranges only (no candidate visited);
- the poly6 sum over the whole rows, without the neighbour list, and with it (the engine's
  branch-free `poly6_row_listed`);
- the sum over the rows without their end cells that lie out of reach (e_x^2 + e_y^2 + e_z^2
  >= h^2 with 1e-6 h of slack), chosen by branches and branch-free: fewer candidates, the
  same order, so the sums are bit-identical to the whole rows' (checked);
- the sum over the nine rows' ranges walked as one loop (one loop exit a particle instead of
  nine): the same candidates in the same order, but one running total instead of the
  engine's per-row partial sums, so it rounds differently (reported, not required).
Candidates a gas particle are counted for the whole and the trimmed rows. The variants are
measuring instruments, not engine code: the engine's scan is `engine/neighbors.py`'s.

    .venv/bin/python bench/scan_variants.py [--out bench/results]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from numba import njit

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from provenance import stamp  # noqa: E402
from common import machine  # noqa: E402
from flame_sim.engine.config import load_scene  # noqa: E402
from flame_sim.engine.kernels import poly6  # noqa: E402
from flame_sim.engine.layout import K_H, K_POLY6  # noqa: E402
from flame_sim.engine.models import physical  # noqa: E402
from flame_sim.engine.neighbors import (  # noqa: E402
    cell_hash, poly6_row_listed, row_first_bucket, row_ranges)
from flame_sim.engine.particles import GAS  # noqa: E402
from flame_sim.engine.simulation import Simulation  # noqa: E402
from flame_sim.engine.step import sort_and_gather  # noqa: E402

SLACK = 1e-6


@njit(inline="always")
def _sum_range(x, xi0, xi1, xi2, lo, hi, h2, c6):
    acc = 0.0
    for j in range(lo, hi):
        r0 = xi0 - x[j, 0]
        r1 = xi1 - x[j, 1]
        r2 = xi2 - x[j, 2]
        acc += poly6(min(r0 * r0 + r1 * r1 + r2 * r2, h2), h2, c6)
    return acc


@njit(inline="always")
def _gap(coordinate, own, offset, h):
    """Distance to the cell own + offset (0 for offset 0), less the slack."""
    g = (coordinate - own * h) if offset < 0 else ((own + 1) * h - coordinate)
    g = max(g - SLACK * h, 0.0)
    return g if offset != 0 else 0.0


@njit(inline="always")
def _trimmed(xi0, xi1, xi2, cx, cy, cz, row, h, mask, bucket_start, layout, branch_free):
    """Bucket ranges of a row without its out-of-reach end cells (whole row if it wraps)."""
    dz = row // 3 - 1
    dy = row % 3 - 1
    first = cell_hash(cx - 1, cy + dy, cz + dz, layout)
    if first + 2 > mask:
        return row_ranges(first, mask, bucket_start)
    ey = _gap(xi1, cy, dy, h)
    ez = _gap(xi2, cz, dz, h)
    left = h * h - ey * ey - ez * ez
    below = _gap(xi0, cx, -1, h)
    above = _gap(xi0, cx, 1, h)
    if branch_free:
        lo = first + np.int64(below * below >= left)
        hi = first + 3 - np.int64(above * above >= left) - np.int64(not left > 0.0)
        return bucket_start[lo], bucket_start[hi], 0, 0
    if not left > 0.0:
        return 0, 0, 0, 0
    lo = first if below * below < left else first + 1
    hi = first + 3 if above * above < left else first + 2
    return bucket_start[lo], bucket_start[hi], 0, 0


@njit
def rows_only(s, n, cell, bucket_start, layout):
    mask = layout[0]
    total = 0
    for i in range(n):
        if s.solid[i] != GAS:
            continue
        for row in range(9):
            first = row_first_bucket(cell[i, 0], cell[i, 1], cell[i, 2], row, layout)
            lo1, hi1, lo2, hi2 = row_ranges(first, mask, bucket_start)
            total += hi1 - lo1 + hi2 - lo2
    return total


@njit
def row_sums(s, n, cell, bucket_start, layout, h, c6, rho, trim, branch_free, nbr, nbr_len,
             listing):
    """Sum over whole rows (trim False) or rows without their out-of-reach end cells, with the
    engine's branch-free listing (`listing`) or without; returns the candidates visited."""
    h2 = h * h
    mask = layout[0]
    visited = 0
    for i in range(n):
        if s.solid[i] != GAS:
            continue
        xi0 = s.x[i, 0]
        xi1 = s.x[i, 1]
        xi2 = s.x[i, 2]
        acc = 0.0
        listed = 0
        for row in range(9):
            if trim:
                lo1, hi1, lo2, hi2 = _trimmed(xi0, xi1, xi2, cell[i, 0], cell[i, 1],
                                              cell[i, 2], row, h, mask, bucket_start, layout,
                                              branch_free)
            else:
                first = row_first_bucket(cell[i, 0], cell[i, 1], cell[i, 2], row, layout)
                lo1, hi1, lo2, hi2 = row_ranges(first, mask, bucket_start)
            for lo, hi in ((lo1, hi1), (lo2, hi2)):
                if listing:
                    part, listed = poly6_row_listed(s.x, xi0, xi1, xi2, lo, hi, h2, c6, nbr, i,
                                                    listed)
                else:
                    part = _sum_range(s.x, xi0, xi1, xi2, lo, hi, h2, c6)
                acc += part
            visited += hi1 - lo1 + hi2 - lo2
        rho[i] = acc
        nbr_len[i] = listed
    return visited


@njit
def flat_sums(s, n, cell, bucket_start, layout, h, c6, rho):
    """The whole rows' sum, their ranges walked as one loop."""
    h2 = h * h
    mask = layout[0]
    starts = np.empty(19, np.int64)
    ends = np.empty(19, np.int64)
    for i in range(n):
        if s.solid[i] != GAS:
            continue
        k = 0
        total = 0
        for row in range(9):
            first = row_first_bucket(cell[i, 0], cell[i, 1], cell[i, 2], row, layout)
            lo1, hi1, lo2, hi2 = row_ranges(first, mask, bucket_start)
            for lo, hi in ((lo1, hi1), (lo2, hi2)):
                if hi > lo:
                    starts[k] = lo
                    ends[k] = hi
                    k += 1
                    total += hi - lo
        starts[k] = 0
        ends[k] = 0
        xi0 = s.x[i, 0]
        xi1 = s.x[i, 1]
        xi2 = s.x[i, 2]
        acc = 0.0
        r = 0
        j = starts[0]
        for _ in range(total):
            r0 = xi0 - s.x[j, 0]
            r1 = xi1 - s.x[j, 1]
            r2 = xi2 - s.x[j, 2]
            acc += poly6(min(r0 * r0 + r1 * r1 + r2 * r2, h2), h2, c6)
            j += 1
            step_on = j >= ends[r]
            r += np.int64(step_on)
            j = starts[r] if step_on else j
        rho[i] = acc


def run(out: Path):
    sim = Simulation(load_scene("candle", {"particle_spacing_m": 0.00145}))
    sim.advance(0.8)
    f, s, g, c, n = sim.fields, sim.sorted, sim.grid, sim.coeffs, sim.n
    h, c6 = c[K_H], c[K_POLY6]
    layout = sort_and_gather(f, s, g, n, h)
    gas = int((s.solid[:n] == GAS).sum())
    rho = {k: np.zeros(n) for k in ("whole", "trim", "trim_bf", "flat", "listed")}
    grid = (s, n, g.cell, g.bucket_start, layout)
    lists = (g.nbr, np.zeros(n, g.nbr_len.dtype))  # the scratch count: the engine's stays
    cases = {
        "engine density pass, no counts": lambda: physical.density_range(
            s, 0, *grid[1:], c, False, f.rho, f.vol, f.p, f.flame_nbr, f.nbr_count, g.nbr,
            g.nbr_len),
        "engine density pass, with counts": lambda: physical.density_range(
            s, 0, *grid[1:], c, True, f.rho, f.vol, f.p, f.flame_nbr, f.nbr_count, g.nbr,
            g.nbr_len),
        "the nine rows' ranges only": lambda: rows_only(*grid),
        "sum over whole rows": lambda: row_sums(*grid, h, c6, rho["whole"], False, False,
                                                *lists, False),
        "sum over whole rows, listing (engine)": lambda: row_sums(
            *grid, h, c6, rho["listed"], False, False, *lists, True),
        "sum without out-of-reach end cells": lambda: row_sums(
            *grid, h, c6, rho["trim"], True, False, *lists, False),
        "the same, chosen branch-free": lambda: row_sums(
            *grid, h, c6, rho["trim_bf"], True, True, *lists, False),
        "sum over whole rows as one loop": lambda: flat_sums(*grid, h, c6, rho["flat"]),
    }
    for fn in cases.values():
        fn()
    whole = row_sums(*grid, h, c6, rho["whole"], False, False, *lists, False)
    trimmed = row_sums(*grid, h, c6, rho["trim"], True, False, *lists, False)
    identical = {k: bool(np.array_equal(rho["whole"][:n], rho[k][:n]))
                 for k in ("trim", "trim_bf", "flat", "listed")}
    times = {k: [] for k in cases}
    for _ in range(7):
        for k, fn in cases.items():
            t = time.perf_counter()
            for _ in range(50):
                fn()
            times[k].append((time.perf_counter() - t) / 50 * 1e6)
    lines = [f"density scan variants, physical candle 1.45 mm after 0.8 s: {n} particles, {gas} "
             f"gas (the scan's heads); {machine()}",
             f"candidates a gas particle: whole rows {whole / gas:.1f}, without the "
             f"out-of-reach end cells {trimmed / gas:.1f}",
             "sums bit-identical to the whole rows' sum: " + ", ".join(
                 f"{k} {v}" for k, v in identical.items()),
             "us a call (best, median of 7 rounds of 50), ns a gas particle (best):"]
    for k, v in times.items():
        lines.append(f"  {k:40s} {min(v):7.1f} {sorted(v)[3]:7.1f}   {min(v) / gas * 1e3:6.1f}")
    text = "\n".join(lines) + "\n"
    print(text, end="")
    out.mkdir(parents=True, exist_ok=True)
    path = out / "scan_variants.txt"
    path.write_text(text)
    return stamp(out, "scan_variants", [path], False)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "results")
    run(ap.parse_args().out)
