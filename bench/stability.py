"""Stability map (issue 5, 'Stability'): for each scene and resolution, fixed time steps from
half the adaptive step's limit up to 10x it; a run is marked blown up when a value goes
non-finite, a gas particle passes SPEED_BOUND, or a density passes DENSITY_BOUND x rho_0. The
adaptive step runs on the same map.

The reference limit dt_ref is the mean step the adaptive run took at that resolution (the
acoustic CFL limit dominates every scene).

Run: python bench/stability.py [--quick]   (or: flame-sim bench stability)
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import save_figure, cli, pyplot, write_csv  # noqa: E402
from flame_sim.engine.config import load_scene  # noqa: E402
from flame_sim.engine.simulation import Simulation  # noqa: E402

SPEED_BOUND = 50.0  # m/s, ten times the fastest flame gas of any scene
DENSITY_BOUND = 20.0


def blown(sim: Simulation) -> str:
    n = sim.n
    f = sim.fields
    gas = f.solid[:n] < 0
    if not (np.all(np.isfinite(f.x[:n])) and np.all(np.isfinite(f.v[:n]))
            and np.all(np.isfinite(f.T[:n])) and np.all(np.isfinite(f.rho[:n]))):
        return "non-finite"
    if gas.any() and np.linalg.norm(f.v[:n][gas], axis=1).max() > SPEED_BOUND:
        return "speed"
    if gas.any() and f.rho[:n][gas].max() > DENSITY_BOUND * sim.params.rest_density_kg_m3:
        return "density"
    return ""


def one_run(scene_name, spacing, fixed_dt, duration, scale):
    over = {"particle_spacing_m": spacing, "fixed_dt_s": fixed_dt, "max_particles": 30000}
    sim = Simulation(load_scene(scene_name, overrides=over))
    t0 = time.perf_counter()
    reason = ""
    chunk = duration / 20
    while sim.time < duration - 1e-9:
        sim.advance(min(chunk, duration - sim.time), max_steps=200000)
        reason = blown(sim)
        if reason:
            break
    return sim, reason, time.perf_counter() - t0


def run(out: Path, quick: bool = False):
    out = Path(out)
    scenes = ["candle"] if quick else ["candle", "burner", "merge"]
    factors = [0.5, 2.0] if quick else [0.5, 1.0, 1.5, 2.0, 3.0, 5.0, 7.0, 10.0]
    rows = []
    for name in scenes:
        base = load_scene(name).parameters.particle_spacing_m
        # three resolutions for the candle, the default one for the others (time on 2 cores)
        scales = [1.0] if quick or name != "candle" else [1.33, 1.0, 0.75]
        duration = 0.05 if quick else (1.5 if name == "burner" else 0.8)
        for scale in scales:
            spacing = round(base * scale, 6)
            sim, reason, wall = one_run(name, spacing, 0.0, duration, scale)
            dt_ref = sim.time / max(sim.steps, 1)
            rows.append({"scene": name, "spacing_m": spacing, "mode": "adaptive",
                         "dt_factor": 1.0, "dt_s": dt_ref, "blew_up": bool(reason),
                         "reason": reason, "sim_s": sim.time, "particles": sim.n,
                         "wall_s": wall})
            print(rows[-1], flush=True)
            for factor in factors:
                sim, reason, wall = one_run(name, spacing, factor * dt_ref, duration, scale)
                rows.append({"scene": name, "spacing_m": spacing, "mode": "fixed",
                             "dt_factor": factor, "dt_s": factor * dt_ref,
                             "blew_up": bool(reason), "reason": reason, "sim_s": sim.time,
                             "particles": sim.n, "wall_s": wall})
                print(rows[-1], flush=True)
    files = [write_csv(out / "stability.csv", rows)]

    plt = pyplot()
    fig, axes = plt.subplots(1, len(scenes), figsize=(5 * len(scenes), 4), squeeze=False)
    for ax, name in zip(axes[0], scenes):
        r = [x for x in rows if x["scene"] == name]
        sp = sorted({x["spacing_m"] for x in r})
        for x in r:
            y = sp.index(x["spacing_m"])
            xpos = x["dt_factor"] if x["mode"] == "fixed" else 0.3
            ax.scatter(xpos, y, marker="x" if x["blew_up"] else "o", s=80,
                       color="C3" if x["blew_up"] else ("C2" if x["mode"] == "fixed" else "C0"))
        ax.set_xscale("log")
        ax.set_yticks(range(len(sp)))
        ax.set_yticklabels([f"{s * 1e3:.3g} mm" for s in sp])
        ax.set_xlabel("fixed dt / adaptive mean dt   (0.3: the adaptive run)")
        ax.set_title(f"{name}: o holds, x blows up")
    files.append(save_figure(fig, out / "stability.png"))
    return files


if __name__ == "__main__":
    cli(run, __doc__)
