"""Shared helpers of the bench scripts: scenes built in code, timing, CSV and charts.

Every study writes <out>/<study>.csv (and PNGs) and returns the list of files it wrote.
"""
from __future__ import annotations

import csv
import os
import platform
import time
from pathlib import Path


from flame_sim.engine.config import SCENE_NAMES, load_scene, parse_scene
from flame_sim.engine.simulation import Simulation
from provenance import figure_footer, png_metadata
from stats import observed_order, pareto_mask  # noqa: F401 (the studies import them from here)

# Flame terms off: what is left is plain WCSPH (pressure, viscosity, the neighbour search).
PLAIN = dict(buoyancy_k_buo=0.0, reaction_rate_k_rs=0.0, heat_diffusivity_k_h=0.0,
             fuel_diffusivity_k_f=0.0, resampling_enabled=False)


def machine() -> str:
    return f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, " \
           f"{platform.python_version()}"


def block_scene(n_target: int, spacing: float = 0.003, temperature: float = 300.0,
                fuel: float = 0.0, solids=(), center=(0.0, 0.0, 0.0), size=None,
                **params) -> dict:
    """A cube of gas of about n_target particles (a scene dict for parse_scene)."""
    side = spacing * round(n_target ** (1.0 / 3.0))
    size = list(size) if size is not None else [side] * 3
    return {"name": "bench_block", "parameters": dict(particle_spacing_m=spacing,
                                                      max_particles=max(4 * n_target, 20000),
                                                      **params),
            "gas_block": {"center": list(center), "size": size,
                          "temperature_k": temperature, "fuel": fuel},
            "solids": list(solids)}


def simulation(scene_dict: dict, seed: int = 0) -> Simulation:
    return Simulation(parse_scene(scene_dict, "bench"), seed=seed)


def available_scenes():
    """The shipped scenes that exist in this checkout (the lead adds them one by one)."""
    names = []
    for name in SCENE_NAMES:
        try:
            load_scene(name)
            names.append(name)
        except Exception:  # a scene not written yet is skipped, and said so in the CSV
            pass
    return names


def timed_steps(sim: Simulation, steps: int) -> float:
    """Wall seconds of `steps` compiled steps (the adaptive dt; simulated time unbounded)."""
    t0 = time.perf_counter()
    sim.advance(1e6, max_steps=steps)
    return time.perf_counter() - t0


def write_csv(path: Path, rows: list[dict]) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    keys = []
    for r in rows:
        for k in r:
            if k not in keys:
                keys.append(k)
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: _fmt(r.get(k, "")) for k in keys})
    return path


def _fmt(v):
    if isinstance(v, float):
        return f"{v:.6g}"
    return v


def pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def save_figure(fig, path: Path, quick: bool | None = None) -> Path:
    """Lay out, stamp with the engine commit (footer and PNG text), write (110 dpi) and close a
    study's figure; returns its path."""
    fig.tight_layout()
    figure_footer(fig, quick)
    fig.savefig(path, dpi=110, metadata=png_metadata())
    pyplot().close(fig)
    return path


def cli(run, description: str, families=None):
    """The `python bench/<study>.py [--out DIR] [--quick] [--family F ...]` entry of each
    script (--family only where the study takes `families`)."""
    import argparse
    ap = argparse.ArgumentParser(description=description,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default=str(Path(__file__).parent / "results"))
    ap.add_argument("--quick", action="store_true", help="tiny sizes, for a smoke test")
    if families:
        ap.add_argument("--family", action="append", choices=families,
                        help="only these scene families (repeatable; default all)")
    a = ap.parse_args()
    kwargs = {"families": a.family} if families and a.family else {}
    for f in run(Path(a.out), a.quick, **kwargs):
        print(f)
