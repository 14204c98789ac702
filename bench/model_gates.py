"""The physical model's gates (issue 8), both models side by side on the same engine:

- books: over 2 s of every scene, heat released + heat from solids against heat deleted + the
  change stored (and the same for fuel), as `Simulation.books()` keeps them;
- heat release against the scene's set point (physical model: the sources' heat_release_w);
- the hottest gas particle of the run (the ceiling is 2,300 K);
- the candle on a ladder of spacings (paper model 3, 2, 1.5 mm; physical model 2, 1.5, 1.25,
  1 mm, since it resolves its mixing layer only from about 1.5 mm): Q, visible height and width
  (percentiles of the flame particles, after a 1 s spin-up, averaged over the next second), the
  99th percentile of the flame temperature, the gas density (share within 5 % of rho_0, share
  with p > 0), the cost per simulated second (wall time of the loop), and from the three finest
  grids the observed order, Richardson's value and the grid-convergence index (bench/stats.py);
- the merge (each model at its scene resolution): the time-averaged emission (T^4) of the flame
  particles across the wicks above the flames' mid-height, its peaks (local maxima above half
  the highest, on a 2 mm binning), and the merged flame's height against one candle's.

Run: python bench/model_gates.py [--quick]   (or: flame-sim bench model_gates)
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from provenance import stamp  # noqa: E402
import stats  # noqa: E402
from common import cli, pyplot, save_figure, write_csv  # noqa: E402
from physics import roper_length  # noqa: E402
from flame_sim.engine.config import SCENE_NAMES, load_scene  # noqa: E402
from flame_sim.engine.simulation import Simulation  # noqa: E402

MODELS = ("paper", "physical")
CEILING_K = 2300.0


def set_point_w(sim) -> float:
    return float(sum(b.spec.heat_release_w for b in sim.bodies.values()))


def flame_shape(sim):
    """Visible height (95th percentile of z above the lowest burning particle) and width
    (the 5-95 % span across x) of the flame particles; 0 without a flame."""
    x, _, _ = sim.flame_particles()
    if len(x) < 5:
        return 0.0, 0.0
    f = sim.fields
    n = sim.n
    p = sim.params
    burning = (f.T[:n] > p.ignition_temperature_k) & (f.F[:n] > p.min_flame_fuel)
    base = float(f.x[:n, 2][burning].min())
    height = float(np.percentile(x[:, 2], 95)) - base
    width = float(np.percentile(x[:, 0], 95) - np.percentile(x[:, 0], 5))
    return max(height, 0.0), width


def scene_books(name, model, duration):
    sim = Simulation(load_scene(name, {"model": model}))
    hottest = 0.0
    while sim.time < duration - 1e-9:
        sim.advance(min(0.1, duration - sim.time))
        hottest = max(hottest, sim.statistics()["max_temperature_k"])
    st = sim.statistics()
    b = sim.books()
    return {"scene": name, "model": model, "sim_s": sim.time, "wall_s": sim.loop_wall_s,
            "heat_imbalance": b["heat_imbalance"], "fuel_imbalance": b["fuel_imbalance"],
            "heat_released_j": b["heat_released_j"], "heat_deleted_j": b["heat_deleted_j"],
            "fuel_burnt_share": b["fuel_burnt_kg"] / b["fuel_injected_kg"]
            if b["fuel_injected_kg"] > 0 else float("nan"),
            "Q_last_w": st["heat_release_w"], "set_point_w": set_point_w(sim),
            "hottest_gas_k": hottest, "below_ceiling": hottest <= CEILING_K,
            "finite": st["finite"]}


LADDERS = {"paper": (0.003, 0.002, 0.0015), "physical": (0.002, 0.0015, 0.00125, 0.001)}


def candle_ladder(model, spacing, spin_up, window):
    sim = Simulation(load_scene("candle", {"model": model, "particle_spacing_m": spacing,
                                           "max_particles": 60000}))
    sim.advance(spin_up)
    wall0 = sim.loop_wall_s
    rows = []
    while sim.time < spin_up + window - 1e-9:
        sim.advance(1 / 30)
        _, _, T, _, rho = sim.gas_particles()
        h, w = flame_shape(sim)
        r0 = sim.params.rest_density_kg_m3
        rows.append((sim.statistics()["heat_release_w"], h, w,
                     float(np.mean(np.abs(rho / r0 - 1) < 0.05)) if len(rho) else 0.0,
                     float(np.mean(rho > r0)) if len(rho) else 0.0,
                     float(np.percentile(sim.flame_particles()[1], 99))
                     if sim.statistics()["flame_particles"] else 0.0))
    a = np.array(rows)
    wall = sim.loop_wall_s - wall0
    p = sim.params
    roper = float(roper_length(a[:, 0].mean(), p.heat_of_combustion_j_kg,
                               p.stoichiometric_air_fuel_ratio, t_amb_k=p.ambient_temperature_k))
    return {"model": model, "spacing_m": spacing, "Q_w": a[:, 0].mean(),
            "height_m": a[:, 1].mean(), "roper_height_m": roper,
            "height_over_roper": a[:, 1].mean() / roper if roper > 0 else 0.0,
            "width_m": a[:, 2].mean(),
            "height_over_width": a[:, 1].mean() / a[:, 2].mean() if a[:, 2].mean() else 0.0,
            "density_within_5pct": a[:, 3].mean(), "pressure_positive": a[:, 4].mean(),
            "flame_T_p99_k": a[:, 5].mean(), "set_point_w": set_point_w(sim),
            "particles": sim.n - sim.n_ghosts, "ghosts": sim.n_ghosts,
            "wall_per_sim_s": wall / window}


# x bins of the merge's light profile: 2 mm across the wicks
MERGE_EDGES = np.arange(-0.03, 0.03 + 1e-9, 0.002)


def light_across(sim, window, edges=MERGE_EDGES):
    """Over the next `window` s, frame by frame at 30 Hz: the light (T^4) of the flame
    particles above the flame's mid-height across x, summed and 3-bin smoothed, and the mean
    visible height (flame_shape)."""
    light = np.zeros(len(edges) - 1)
    heights = []
    t_end = sim.time + window
    while sim.time < t_end - 1e-9:
        sim.advance(1 / 30)
        x, T, _ = sim.flame_particles()
        if len(x) < 5:
            continue
        h, _ = flame_shape(sim)
        heights.append(h)
        base = x[:, 2].min()
        upper = x[:, 2] > base + 0.5 * h
        light += np.histogram(x[upper, 0], edges, weights=T[upper] ** 4)[0]
    return np.convolve(light, np.ones(3) / 3, mode="same"), float(np.mean(heights))


# A maximum counts as a peak of its own only if the light dips between it and its neighbour
# peak by this share of the highest (a prominence, as in topography): the merged flame's
# broad top has ripples of 1-2 % that are no second flame, while wicks 8 mm apart dip 16 %
# between their flames and 10 mm apart 51 % (bench/results/merge_spacing.csv)
PEAK_PROMINENCE = 0.1


def light_peaks(smooth, prominence=PEAK_PROMINENCE):
    """The profile's peaks: local maxima above half the highest, two neighbouring ones merged
    (the higher kept) unless the light between them dips below the lower by `prominence` of
    the highest."""
    top = smooth.max() if smooth.size else 0.0
    peaks = [i for i in range(1, len(smooth) - 1)
             if smooth[i] >= smooth[i - 1] and smooth[i] > smooth[i + 1] and smooth[i] > 0.5 * top]
    merged = True
    while merged and len(peaks) > 1:
        merged = False
        for k in range(len(peaks) - 1):
            a, b = peaks[k], peaks[k + 1]
            valley = smooth[a:b + 1].min()
            if min(smooth[a], smooth[b]) - valley < prominence * top:
                peaks.pop(k + 1 if smooth[a] >= smooth[b] else k)
                merged = True
                break
    return peaks


def merge_profile(model, spin_up, window, edges=MERGE_EDGES):
    """The merge at the model's scene resolution: emission across x above mid-height, its
    peaks, and the flame height (flame_shape), time-averaged; the single candle's height at
    the same resolution for the ratio."""
    sim = Simulation(load_scene("merge", {"model": model}))
    sim.advance(spin_up)
    smooth, merged_height = light_across(sim, window, edges)
    top = smooth.max() if smooth.size else 0.0
    peaks = light_peaks(smooth)
    at_merge_spacing = {"model": model, "particle_spacing_m": sim.params.particle_spacing_m}
    candle = Simulation(load_scene("candle", at_merge_spacing))
    candle.advance(spin_up)
    single = []
    while candle.time < spin_up + window - 1e-9:
        candle.advance(1 / 30)
        single.append(flame_shape(candle)[0])
    centre = 0.5 * (edges[1:] + edges[:-1])
    return {"model": model, "spacing_m": sim.params.particle_spacing_m,
            "peaks_above_mid_height": len(peaks),
            "peak_x_m": ";".join(f"{centre[i]:.3f}" for i in peaks),
            "single_peaked": len(peaks) == 1, "merged_height_m": merged_height,
            "candle_height_m": float(np.mean(single)),
            "height_ratio": float(merged_height / np.mean(single)),
            "profile": ";".join(f"{v / top:.3f}" for v in smooth) if top > 0 else ""}


def convergence_of(ladder, model):
    """Observed order, Richardson value and GCI of Q, height and width on the 3 finest grids."""
    rows = sorted((r for r in ladder if r["model"] == model), key=lambda r: -r["spacing_m"])
    h = [r["spacing_m"] for r in rows]
    out = []
    for key in ("Q_w", "height_m", "width_m", "flame_T_p99_k"):
        f = [r[key] for r in rows]
        g = stats.grid_convergence(h, f, p_bounds=(0.5, 2.0))
        change = {f"change_{a * 1e3:g}_to_{b * 1e3:g}_mm": (fb - fa) / fa
                  for a, b, fa, fb in zip(h, h[1:], f, f[1:])}
        out.append({"model": model, "observable": key, "observed_order": g["p"],
                    "f_ext": g["f_ext"], "gci_fine": g["gci_fine"],
                    "convergence": g["kind"], **change})
    return out


def run(out: Path, quick: bool = False):
    out = Path(out)
    duration = 0.3 if quick else 2.0
    scenes = ("candle",) if quick else SCENE_NAMES
    books = []
    for name in scenes:
        for model in MODELS:
            books.append(scene_books(name, model, duration))
            print(books[-1], flush=True)
    ladder = []
    spin, window = (0.1, 0.1) if quick else (1.0, 1.0)
    for model in MODELS:
        for spacing in ((0.003, 0.0026, 0.0022) if quick else LADDERS[model]):
            ladder.append(candle_ladder(model, spacing, spin, window))
            print(ladder[-1], flush=True)
    grid = [g for model in MODELS for g in convergence_of(ladder, model)]
    merge = [] if quick else [merge_profile(model, 1.0, 1.5) for model in MODELS]
    for row in grid + merge:
        print(row, flush=True)
    files = [write_csv(out / "model_gates_books.csv", books),
             write_csv(out / "model_gates_candle.csv", ladder),
             write_csv(out / "model_gates_convergence.csv", grid)]
    if merge:
        files.append(write_csv(out / "model_gates_merge.csv", merge))
    plt = pyplot()
    fig, ax = plt.subplots(1, 3, figsize=(12, 3.6))
    for model, mark in (("paper", "o-"), ("physical", "s-")):
        r = [x for x in ladder if x["model"] == model]
        d = [x["spacing_m"] * 1e3 for x in r]
        ax[0].plot(d, [x["Q_w"] for x in r], mark, label=model)
        ax[1].plot(d, [x["height_m"] * 100 for x in r], mark, label=f"{model} height")
        ax[1].plot(d, [x["width_m"] * 100 for x in r], mark, alpha=0.5,
                   label=f"{model} width")
        ax[1].plot(d, [x["roper_height_m"] * 100 for x in r], mark[0] + ":", alpha=0.6,
                   label=f"Roper length at {model}'s Q")
        ax[2].plot(d, [x["wall_per_sim_s"] for x in r], mark, label=model)
    set_points = {x["set_point_w"] for x in ladder if x["model"] == "physical"}
    for w in sorted(set_points):
        ax[0].axhline(w, color="k", ls=":", label=f"physical set point {w:g} W")
    ax[0].set_ylabel("Q [W]")
    ax[1].set_ylabel("cm")
    ax[2].set_ylabel("wall s per simulated s (1 thread)")
    for a in ax:
        a.set_xlabel("spacing [mm]")
        a.legend(fontsize=7)
    fig.suptitle("candle: paper model and physical model over resolution")
    files.append(save_figure(fig, out / "model_gates.png"))
    return stamp(out, "model_gates", files, quick)


if __name__ == "__main__":
    cli(run, __doc__)
