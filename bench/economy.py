"""Model no more than a scene needs (issue 5): resampling against a domain filled with
particles around the same candle (particles, time per step, flame observables); how the particle
count follows the flame's size (candle, merge, burner); and that features a scene does not use
(wind, moving solids, per-frame calls) cost nothing measurable.

Run: python bench/economy.py [--quick]   (or: flame-sim bench economy)
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from provenance import stamp  # noqa: E402
from common import save_figure, available_scenes, cli, pyplot, write_csv  # noqa: E402
from flame_sim.engine.config import parse_scene, scene_path  # noqa: E402
from flame_sim.engine.simulation import Simulation  # noqa: E402

OBS = ("flame_height_m", "max_temperature_k", "flame_particles", "heat_release_w")


def scene_data(name):
    return yaml.safe_load(scene_path(name).read_text())


def observe_run(scene, settle_s, duration_s):
    sim = Simulation(scene)
    sim.step()
    sim.advance(settle_s - sim.time)
    w0, s0 = sim.loop_wall_s, sim.steps
    samples, counts = [], []
    while sim.time < duration_s - 1e-9:
        sim.advance(min(1 / 30, duration_s - sim.time))
        st = sim.statistics()
        samples.append([st[k] for k in OBS])
        counts.append(sim.n)
    wall = sim.loop_wall_s - w0
    steps = sim.steps - s0
    mean = dict(zip(OBS, np.mean(samples, axis=0).tolist()))
    return sim, {**mean, "mean_particles": float(np.mean(counts)),
                 "wall_per_step_ms": 1e3 * wall / steps,
                 "wall_per_sim_s": wall / (duration_s - settle_s), "steps": steps,
                 "finite": sim.statistics()["finite"]}


def resampling_vs_filled(settle_s, duration_s, box):
    rows = []
    data = scene_data("candle")
    sim, m = observe_run(parse_scene(data, "candle"), settle_s, duration_s)
    rows.append({"variant": "resampling (default)", **m})
    print(rows[-1], flush=True)
    filled = dict(data)
    filled["parameters"] = {"resampling_enabled": False, "max_particles": 200000}
    filled["gas_block"] = {"center": [0.0, 0.0, box[2] / 2 - 0.006], "size": list(box)}
    sim, m = observe_run(parse_scene(filled, "candle filled"), settle_s, duration_s)
    rows.append({"variant": f"filled {box[0]:g}x{box[1]:g}x{box[2]:g} m, no resampling", **m})
    print(rows[-1], flush=True)
    ref = rows[0]
    for r in rows:
        r["particles_ratio"] = r["mean_particles"] / ref["mean_particles"]
        r["cost_ratio"] = r["wall_per_sim_s"] / ref["wall_per_sim_s"]
        for k in OBS:
            r[f"{k}_vs_resampling"] = r[k] / ref[k] if ref[k] else float("nan")
    return rows


def count_vs_size(duration_cap):
    rows = []
    for name in available_scenes():
        if name not in ("candle", "merge", "burner"):
            continue
        data = scene_data(name)
        dur = min(float(data.get("duration_s", 3.0)), duration_cap)
        sim, m = observe_run(parse_scene(data, name), dur / 3, dur)
        d = sim.params.particle_spacing_m
        rows.append({"scene": name, "spacing_m": d, **m,
                     "flame_volume_m3": m["flame_particles"] * d ** 3,
                     "particles_per_flame_particle": m["mean_particles"] / m["flame_particles"]})
        print(rows[-1], flush=True)
    return rows


def unused_features(repeats, sim_s):
    """Same candle, same work, wall time side by side (interleaved, best of `repeats`)."""
    base = scene_data("candle")

    def parked(x, path):
        d = dict(base)
        solid = {"name": "parked", "shape": "box", "size": [0.003, 0.003, 0.003],
                 "position": [x, 0.0, 0.0]}
        if path:
            solid.update(kinematic=True, path=[[0.0, x, 0.0, 0.0], [100.0, x, 0.0, 0.0]])
        d["solids"] = list(base["solids"]) + [solid]
        return d

    no_wind = dict(base)
    no_wind["parameters"] = {"wind_relaxation_time_s": 0.0}
    variants = {
        "candle as shipped (no wind, no moving solid)": (base, None),
        "wind model switched off (tau = 0)": (no_wind, None),
        "a static solid parked 5 cm away": (parked(0.05, False), None),
        "the same solid on a scripted (still) path": (parked(0.05, True), None),
        "advanced frame by frame (1/30 s calls)": (base, 1 / 30),
        "a static solid parked 5 m away": (parked(5.0, False), None),
    }
    best = {k: np.inf for k in variants}
    steps = {}
    for _ in range(repeats):
        for label, (data, frame) in variants.items():
            sim = Simulation(parse_scene(data, label))
            sim.step()
            t0 = time.perf_counter()
            if frame is None:
                sim.advance(sim_s)
            else:
                while sim.time < sim_s - 1e-9:
                    sim.advance(min(frame, sim_s - sim.time))
            wall = time.perf_counter() - t0
            best[label] = min(best[label], wall / sim.steps)
            steps[label] = sim.steps
    ref = best[next(iter(variants))]
    return [{"variant": k, "best_wall_per_step_ms": 1e3 * v, "steps": steps[k],
             "ratio_to_shipped": v / ref} for k, v in best.items()]


def run(out: Path, quick: bool = False):
    out = Path(out)
    if quick:
        rs = resampling_vs_filled(0.05, 0.1, (0.024, 0.024, 0.03))
        cs = count_vs_size(0.15)
        uf = unused_features(1, 0.05)
    else:
        rs = resampling_vs_filled(1.0, 2.5, (0.06, 0.06, 0.09))
        cs = count_vs_size(4.0)
        uf = unused_features(3, 1.0)
    for r in uf:
        print(r, flush=True)
    files = [write_csv(out / "economy_resampling.csv", rs),
             write_csv(out / "economy_count_vs_size.csv", cs),
             write_csv(out / "economy_unused_features.csv", uf)]
    plt = pyplot()
    fig, ax = plt.subplots(1, 3, figsize=(16, 4.3))
    labels = ["particles", "wall/sim s", "height", "peak T", "flame particles", "Q"]
    keys = ["particles_ratio", "cost_ratio"] + [f"{k}_vs_resampling" for k in OBS]
    xs = np.arange(len(keys))
    ax[0].bar(xs, [rs[1][k] for k in keys], color="C1")
    ax[0].axhline(1.0, color="k", ls=":")
    ax[0].set_xticks(xs)
    ax[0].set_xticklabels(labels, rotation=30, fontsize=8)
    ax[0].set_yscale("log")
    ax[0].set_title("filled domain / resampling (1 = same)")
    ax[1].scatter([r["flame_particles"] for r in cs], [r["mean_particles"] for r in cs])
    for r in cs:
        ax[1].annotate(r["scene"], (r["flame_particles"], r["mean_particles"]))
    lim = max([r["mean_particles"] for r in cs] + [1])
    ax[1].plot([0, lim], [0, lim], "k:", label="all particles are flame")
    ax[1].set_xlabel("flame particles (mean)")
    ax[1].set_ylabel("particles (mean)")
    ax[1].set_title("particle count follows the flame")
    ax[1].legend(fontsize=7)
    ax[2].barh([r["variant"] for r in uf], [r["ratio_to_shipped"] for r in uf])
    ax[2].axvline(1.0, color="k", ls=":")
    ax[2].set_xlabel("wall per step / shipped candle")
    ax[2].set_title("features not used")
    ax[2].tick_params(axis="y", labelsize=7)
    files.append(save_figure(fig, out / "economy.png"))
    return stamp(out, "economy", files, quick)


if __name__ == "__main__":
    cli(run, __doc__)
