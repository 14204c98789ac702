"""Where the acoustic limit comes from (README, "Time step"): on the physical candle, the share
of steps that begin with some gas compressed (rho >= rho_0, the only gas the clamped pressure
pushes, and so the steps the acoustic limit sets), by the step's place in the resampling cycle
(the step that applies a resampling first), with the resampling's additions as shipped (the
paper's points, every 3.5 ms of simulated time), on the air lattice with the travel cadence
(additions_on_lattice, resample_travel_h 1), and switched off (min_neighbors 1: no flame
particle has fewer); and the limits that set the steps.

    .venv/bin/python bench/compression.py [--out bench/results] [--steps 500] [--spacing 0.00145]

Output: compression.txt (and its meta). About a minute here.
"""
from __future__ import annotations

import argparse
import collections
import os
import sys
from pathlib import Path


sys.path.insert(0, str(Path(__file__).resolve().parent))
from provenance import stamp  # noqa: E402
from flame_sim.engine import layout as lay  # noqa: E402
from flame_sim.engine.config import load_scene  # noqa: E402
from flame_sim.engine.particles import GAS  # noqa: E402
from flame_sim.engine.simulation import Simulation  # noqa: E402

VARIANTS = {"additions as shipped (the paper's, every 3.5 ms)": {},
            "additions on the air lattice, resampling by travel": {
                "additions_on_lattice": True, "resample_travel_h": 1.0},
            "additions off (min_neighbors 1)": {"min_neighbors": 1}}
WARM_S = 1.0


def measure(spacing, steps, overrides):
    sim = Simulation(load_scene("candle", {"model": "physical", "particle_spacing_m": spacing,
                                           **overrides}))
    sim.advance(WARM_S)
    rho0 = sim.params.rest_density_kg_m3
    compressed = collections.Counter()
    seen = collections.Counter()
    limits = collections.Counter()
    t0 = sim.time
    # the step after one that ended with a resampling applies it: phase 1
    phase = 0 if sim.counters[lay.C_SINCE_RESAMPLE] == 0 else None
    taken = 0
    while taken < steps:
        sim.step()
        taken += 1
        due = sim.counters[lay.C_SINCE_RESAMPLE] == 0
        if phase is None:  # not yet in step with the cycle
            if due:
                phase, t0 = 0, sim.time
            taken -= 1
            continue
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
    per_s = steps / (sim.time - t0)
    return compressed, seen, limits, per_s


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(Path(__file__).parent / "results"))
    ap.add_argument("--steps", type=int, default=500)
    ap.add_argument("--spacing", type=float, default=0.00145)
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    lines = [f"physical candle at {a.spacing * 1e3:g} mm, {a.steps} steps after {WARM_S:g} s; "
             f"load average at start {os.getloadavg()[0]:.2f}"]
    for name, over in VARIANTS.items():
        compressed, seen, limits, per_s = measure(a.spacing, a.steps, over)
        by_phase = ", ".join(f"{100 * compressed[k] / seen[k]:.0f} % of {seen[k]}"
                             for k in sorted(seen) if seen[k])
        total = 100 * sum(compressed.values()) / a.steps
        lims = ", ".join(f"{k} {100 * v / a.steps:.0f} %" for k, v in limits.most_common())
        lines.append(f"  {name}: steps with compressed gas {total:.0f} %; by place in the "
                     f"resampling cycle (the step applying a resampling first) {by_phase}; "
                     f"{per_s:.0f} steps per simulated second; limits: {lims}")
    text = "\n".join(lines) + "\n"
    print(text)
    (out / "compression.txt").write_text(text)
    stamp(out, "compression", [out / "compression.txt"], False,
          {"steps": a.steps, "spacing_m": a.spacing, "variants": VARIANTS}, scenes=["candle"])
    return 0


if __name__ == "__main__":
    sys.exit(main())
