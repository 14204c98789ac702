"""Speed against accuracy per scene family (issue 5): one point per setting (resolution, dt
safety factor, CFL number, stiffness, float32, Laplacian), changed one at a time from the
defaults; cost is wall seconds per simulated second, error is the mean relative error of four
time-averaged flame observables (height, peak temperature, flame volume, mean rise speed of the
flame gas) against a converged reference run of the same scene (spacing x 0.6, dt safety 0.5,
float64). The Pareto front is marked and the default highlighted.

Run: python bench/pareto.py [--quick]   (or: flame-sim bench pareto)
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import save_figure, cli, pareto_mask, pyplot, write_csv  # noqa: E402
from flame_sim.engine.config import load_scene  # noqa: E402
from flame_sim.engine.simulation import Simulation  # noqa: E402

OBSERVABLES = ("flame_height_m", "peak_temperature_k", "flame_volume_m3", "rise_speed_m_s")


def observe(sim: Simulation) -> dict:
    x, T, _ = sim.flame_particles()
    n = sim.n
    flame = sim.flame_mask()
    vz = sim.fields.v[:n, 2][flame]
    return {"flame_height_m": sim.flame_height_m(),
            "peak_temperature_k": float(T.max()) if len(T) else 0.0,
            "flame_volume_m3": len(T) * sim.params.particle_spacing_m ** 3,
            "rise_speed_m_s": float(vz.mean()) if len(vz) else 0.0}


def measure(scene_name, overrides, settle_s, duration_s):
    sim = Simulation(load_scene(scene_name, overrides=overrides or None))
    sim.step()  # compiled code loaded; not counted
    sim.advance(settle_s - sim.time)
    samples = []
    counts = []
    w0 = sim.loop_wall_s
    while sim.time < duration_s - 1e-9:
        sim.advance(min(1.0 / 30.0, duration_s - sim.time))
        samples.append(observe(sim))
        counts.append(sim.n)
    wall = sim.loop_wall_s - w0
    mean = {k: float(np.mean([s[k] for s in samples])) for k in OBSERVABLES}
    return {**mean, "wall_per_sim_s": wall / (duration_s - settle_s),
            "mean_particles": float(np.mean(counts)), "steps": sim.steps,
            "finite": sim.statistics()["finite"]}


def settings(base):
    s = base.particle_spacing_m
    return [
        ("default", {}),
        ("spacing x1.33", {"particle_spacing_m": round(s * 1.33, 6)}),
        ("spacing x0.75", {"particle_spacing_m": round(s * 0.75, 6)}),
        ("dt_safety 0.5", {"dt_safety": 0.5}),
        ("dt_safety 1.5", {"dt_safety": 1.5}),
        ("cfl 0.2", {"cfl_number": 0.2}),
        ("cfl 0.7", {"cfl_number": 0.7}),
        ("sound speed x0.5", {"sound_speed_m_s": base.sound_speed_m_s * 0.5}),
        ("sound speed x2", {"sound_speed_m_s": base.sound_speed_m_s * 2.0}),
        ("float32", {"precision": "float32"}),
        ("brookshaw", {"laplacian": "brookshaw"}),
        ("float32 + spacing x1.33", {"precision": "float32",
                                     "particle_spacing_m": round(s * 1.33, 6)}),
    ]


FAMILIES = {"candle": (1.0, 2.5), "merge": (1.0, 2.5), "burner": (1.5, 4.0)}


def run(out: Path, quick: bool = False):
    out = Path(out)
    rows = []
    families = {"candle": (0.05, 0.1)} if quick else FAMILIES
    for family, (settle, duration) in families.items():
        base = load_scene(family).parameters
        ref_over = {"particle_spacing_m": round(base.particle_spacing_m * 0.6, 6),
                    "dt_safety": 0.5, "max_particles": 200000}
        if quick:
            ref_over["particle_spacing_m"] = round(base.particle_spacing_m * 0.8, 6)
        ref = measure(family, ref_over, settle, duration)
        rows.append({"family": family, "setting": "reference", **ref, "error": 0.0})
        print(rows[-1], flush=True)
        chosen = settings(base)[:3] if quick else settings(base)
        for label, over in chosen:
            m = measure(family, over, settle, duration)
            errs = [abs(m[k] - ref[k]) / max(abs(ref[k]), 1e-12) for k in OBSERVABLES]
            rows.append({"family": family, "setting": label, **m, "error": float(np.mean(errs)),
                         **{f"err_{k}": e for k, e in zip(OBSERVABLES, errs)}})
            print(rows[-1], flush=True)
    files = [write_csv(out / "pareto.csv", rows)]

    plt = pyplot()
    fams = list(families)
    fig, axes = plt.subplots(1, len(fams), figsize=(5.5 * len(fams), 4.5), squeeze=False)
    for ax, fam in zip(axes[0], fams):
        r = [x for x in rows if x["family"] == fam and x["setting"] != "reference"]
        cost = np.array([x["wall_per_sim_s"] for x in r])
        err = np.array([x["error"] for x in r])
        front = pareto_mask(cost, err)
        ax.scatter(cost, err, color="C0")
        order = np.argsort(cost[front])
        ax.plot(cost[front][order], err[front][order], "C1-", label="Pareto front")
        for x, c, e in zip(r, cost, err):
            ax.annotate(x["setting"], (c, e), fontsize=7, xytext=(3, 3),
                        textcoords="offset points")
            if x["setting"] == "default":
                ax.scatter([c], [e], s=200, facecolors="none", edgecolors="C3", lw=2,
                           label="default")
        ax.axvline(1.0, color="k", ls=":", lw=0.8, label="real time")
        ax.set_xscale("log")
        ax.set_xlabel("wall s per simulated s (2 cores)")
        ax.set_ylabel("mean relative error vs reference")
        ax.set_title(f"{fam}")
        ax.legend(fontsize=7)
    files.append(save_figure(fig, out / "pareto.png"))
    return files


if __name__ == "__main__":
    cli(run, __doc__)
