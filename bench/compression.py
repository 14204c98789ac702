"""Where the acoustic limit comes from (README, "Time step"): on the physical candle, the share
of steps that begin with some gas compressed (rho >= rho_0, the only gas the clamped pressure
pushes, and so the steps the acoustic limit sets), by the step's place in the resampling cycle
(the step that applies a resampling first); the limits that set the steps; and what the flame
does meanwhile (height, width and Q, sampled at 30 Hz as bench/model_gates.py measures them).
Variants: the additions as shipped (the paper's points one spacing out, dropped within
addition_clearance 0.8 d of where the step left the gas, every 3.5 ms of simulated time), the
same with other clearances (0.6 d is the paper's own value), on the air lattice with the travel
cadence (additions_on_lattice, resample_travel_h 1), and switched off (min_neighbors 1: no
flame particle has fewer).

    .venv/bin/python bench/compression.py [--out bench/results] [--window 1] [--spacing 0.00145]

Output: compression.txt (and its meta). A few minutes here.
"""
from __future__ import annotations

import argparse
import collections
import os
import time
import sys
from pathlib import Path


sys.path.insert(0, str(Path(__file__).resolve().parent))
from model_gates import flame_shape  # noqa: E402
from provenance import stamp  # noqa: E402
from flame_sim.engine import layout as lay  # noqa: E402
from flame_sim.engine.config import load_scene  # noqa: E402
from flame_sim.engine.particles import GAS  # noqa: E402
from flame_sim.engine.simulation import Simulation  # noqa: E402
import numpy as np  # noqa: E402

VARIANTS = {"additions as shipped (clearance 0.8 d, every 3.5 ms)": {},
            "clearance 0.6 d": {"addition_clearance": 0.6},
            "clearance 0.7 d": {"addition_clearance": 0.7},
            "clearance 0.9 d": {"addition_clearance": 0.9},
            "clearance 1.0 d": {"addition_clearance": 1.0},
            "additions on the air lattice, resampling by travel": {
                "additions_on_lattice": True, "resample_travel_h": 1.0},
            "additions off (min_neighbors 1)": {"min_neighbors": 1}}
WARM_S = 1.0


def measure(spacing, window, overrides):
    sim = Simulation(load_scene("candle", {"model": "physical", "particle_spacing_m": spacing,
                                           **overrides}))
    sim.advance(WARM_S)
    rho0 = sim.params.rest_density_kg_m3
    compressed = collections.Counter()
    seen = collections.Counter()
    limits = collections.Counter()
    flame = []
    # the step after one that ended with a resampling applies it: phase 1
    phase = 0 if sim.counters[lay.C_SINCE_RESAMPLE] == 0 else None
    while phase is None:  # step into the cycle
        sim.step()
        if sim.counters[lay.C_SINCE_RESAMPLE] == 0:
            phase = 0
    t0, steps, next_sample = sim.time, 0, sim.time
    released0 = sim.ledger[lay.L_HEAT_RELEASED]
    wall = time.perf_counter()
    while sim.time < t0 + window:
        sim.step()
        steps += 1
        due = sim.counters[lay.C_SINCE_RESAMPLE] == 0
        phase += 1
        # the step just taken read these densities (its density pass, before dt was chosen)
        n = sim.n
        gas = sim.fields.solid[:n] == GAS
        seen[phase] += 1
        if gas.any() and sim.fields.rho[:n][gas].max() >= rho0:
            compressed[phase] += 1
        limits[sim.statistics()["dt_limit"]] += 1
        if due:
            phase = 0
        if sim.time >= next_sample:
            flame.append(flame_shape(sim))
            next_sample += 1.0 / 30.0
    wall = time.perf_counter() - wall
    per_s = steps / (sim.time - t0)
    height, width = np.mean(flame, axis=0)
    q = (sim.ledger[lay.L_HEAT_RELEASED] - released0) / (sim.time - t0)
    return compressed, seen, limits, steps, per_s, (height, width, q, wall / (sim.time - t0))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(Path(__file__).parent / "results"))
    ap.add_argument("--window", type=float, default=1.0, help="simulated seconds measured")
    ap.add_argument("--spacing", type=float, default=0.00145)
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    lines = [f"physical candle at {a.spacing * 1e3:g} mm, {a.window:g} simulated s after "
             f"{WARM_S:g} s, one variant after another (the wall times are comparable only "
             f"roughly); load average at start {os.getloadavg()[0]:.2f}"]
    for name, over in VARIANTS.items():
        compressed, seen, limits, steps, per_s, flame = measure(a.spacing, a.window, over)
        by_phase = ", ".join(f"{100 * compressed[k] / seen[k]:.0f} % of {seen[k]}"
                             for k in sorted(seen) if seen[k])
        total = 100 * sum(compressed.values()) / steps
        lims = ", ".join(f"{k} {100 * v / steps:.0f} %" for k, v in limits.most_common())
        height, width, q, cost = flame
        lines.append(f"  {name}: steps with compressed gas {total:.0f} %; by place in the "
                     f"resampling cycle (the step applying a resampling first) {by_phase}; "
                     f"{per_s:.0f} steps per simulated second; limits: {lims}; flame height "
                     f"{100 * height:.2f} cm, width {100 * width:.2f} cm, Q {q:.1f} W; "
                     f"{cost:.2f} s of wall time per simulated second")
    text = "\n".join(lines) + "\n"
    print(text)
    (out / "compression.txt").write_text(text)
    stamp(out, "compression", [out / "compression.txt"], False,
          {"window_s": a.window, "spacing_m": a.spacing, "variants": VARIANTS}, scenes=["candle"])
    return 0


if __name__ == "__main__":
    sys.exit(main())
