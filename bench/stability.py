"""Stability where methods fail (issue 12): maps of the candle along six axes -- the time
step, the sound speed, the viscosity, a wind speed, the speed of a plate cut through the flame
and the resampling interval -- for each Laplacian, with the negative-pressure clamp on and off.
Every axis but dt runs at a fixed dt (the default adaptive run's mean step), so each has a
bound from theory (bench/theory.py: von Neumann analysis of the engine's operators on the
h = 2 d lattice):
  dt:        acoustic dt <= C_ac h / (c + |v|max), viscous C_visc d^2 / nu (the paper's
             Laplacian), heat C_lap d^2 / k_h and fuel C_lap d^2 / (k_f T_max) (C_lap of the
             Laplacian used), force 0.25 sqrt(h / |a|max);
  c:         c <= C_ac h / dt - |v|max;         nu: nu <= C_visc d^2 / dt;
  wind, plate speed: the gas moves with them, so U <= C_ac h / dt - c;
  resampling interval N: a coverage bound, not a stability one: the flame gas must not move
             more than a spacing between resamplings, N <= d / (dt |v|max).
A run blows up on a non-finite value, a gas particle over SPEED_BOUND or a density over
DENSITY_BOUND rho_0; a run that holds is 'alive' when its flame keeps at least
ALIVE_FRACTION of the default run's flame particles (else it held because the flame died).

Full run: about 10-15 minutes on one core (candle at 3 mm, the dt axis also at 2 mm; 0.6 s per
point); --quick: two points per axis, two of the four method rows, 0.05 s per point.

Run: python bench/stability.py [--quick]   (or: flame-sim bench stability)
"""
from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import cli, pyplot, save_figure, write_csv  # noqa: E402
from provenance import stamp  # noqa: E402
import theory  # noqa: E402
from flame_sim.engine.config import load_scene, parse_scene, scene_path  # noqa: E402
from flame_sim.engine.simulation import Simulation  # noqa: E402

SPEED_BOUND = 50.0  # m/s, ten times the fastest flame gas of any scene
DENSITY_BOUND = 20.0
ALIVE_FRACTION = 0.25
ROWS = [("mueller", True), ("mueller", False), ("brookshaw", True), ("brookshaw", False)]
AXES = ("dt_s", "sound_speed_m_s", "kinematic_viscosity_m2_s", "wind_m_s", "plate_speed_m_s",
        "resample_interval_steps")


def blown(sim: Simulation) -> str:
    x, v, T, _, rho = sim.gas_particles()
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(v)) and np.all(np.isfinite(T))
            and np.all(np.isfinite(rho))):
        return "non-finite"
    if len(v) and np.linalg.norm(v, axis=1).max() > SPEED_BOUND:
        return "speed"
    if len(rho) and rho.max() > DENSITY_BOUND * sim.params.rest_density_kg_m3:
        return "density"
    return ""


def plate_scene(speed, start_s, overrides):
    """The passing-plate scene with its plate crossing the 10 cm path at `speed`."""
    data = yaml.safe_load(scene_path("passing_plate").read_text())
    plate = next(s for s in data["solids"] if s["name"] == "plate")
    x0, x1 = plate["path"][0][1], plate["path"][1][1]
    y, z = plate["path"][0][2], plate["path"][0][3]
    plate["path"] = [[start_s, x0, y, z], [start_s + abs(x1 - x0) / speed, x1, y, z]]
    data.setdefault("parameters", {}).update(overrides)
    return parse_scene(data, f"passing_plate at {speed} m/s")


def one_run(spacing, lap, clamp, duration, axis=None, value=None, fixed_dt=0.0):
    over = {"particle_spacing_m": spacing, "laplacian": lap, "clamp_negative_pressure": clamp,
            "fixed_dt_s": fixed_dt, "max_particles": 60000}
    wind = None
    if axis in ("sound_speed_m_s", "kinematic_viscosity_m2_s", "resample_interval_steps"):
        over[axis] = value
    elif axis == "dt_s":
        over["fixed_dt_s"] = value
    elif axis == "wind_m_s":
        wind = [value, 0.0, 0.0]
    if axis == "plate_speed_m_s":
        start = 0.5 * duration
        scene = plate_scene(value, start, over)
        duration = start + 0.1 / value + 0.1 * duration
    else:
        scene = load_scene("candle", overrides=over)
    sim = Simulation(scene)
    if wind is not None:
        sim.set_wind(wind)
    t0 = time.perf_counter()
    reason = ""
    vmax = tmax = 0.0
    chunk = duration / 20
    half = None  # (time, steps) half way: the mean dt of the second half, past the start-up
    while sim.time < duration - 1e-9:
        if half is None and sim.time >= 0.5 * duration - 1e-9:
            half = (sim.time, sim.steps)
        sim.advance(min(chunk, duration - sim.time), max_steps=400000)
        reason = blown(sim)
        if reason:
            break
        _, v, T, _, _ = sim.gas_particles()
        if len(v):
            vmax = max(vmax, float(np.linalg.norm(v, axis=1).max()))
            tmax = max(tmax, float(T.max()))
    p = sim.params
    amax_proxy = p.buoyancy_k_buo * max(0.0, tmax - p.ambient_temperature_k)
    st = sim.statistics()
    t_half, s_half = half if half is not None and sim.steps > half[1] else (0.0, 0)
    return {"blew_up": bool(reason), "reason": reason, "sim_s": sim.time, "steps": sim.steps,
            "mean_dt_s": (sim.time - t_half) / max(1, sim.steps - s_half),
            "flame_particles": st["flame_particles"],
            "vmax_m_s": vmax, "tmax_k": tmax, "buoyancy_accel_m_s2": amax_proxy,
            "wall_s": time.perf_counter() - t0, "params": p}


def axis_values(axis, base, dt0, quick):
    """The sweep of each axis, from inside to past its bound."""
    if axis == "dt_s":
        f = [0.5, 8.0] if quick else [0.5, 1, 2, 3, 5, 7, 10, 14]
        return [x * dt0 for x in f]
    if axis == "sound_speed_m_s":
        f = [1.0, 8.0] if quick else [0.5, 1, 2, 3, 4, 6, 8]
        return [x * base.sound_speed_m_s for x in f]
    if axis == "kinematic_viscosity_m2_s":
        f = [1.0, 30.0] if quick else [1, 3, 10, 20, 40, 100]
        return [x * base.kinematic_viscosity_m2_s for x in f]
    if axis == "wind_m_s":
        return [1.0, 16.0] if quick else [0.5, 1, 2, 4, 8, 16, 32]
    if axis == "plate_speed_m_s":
        return [1.0, 16.0] if quick else [0.1, 0.5, 1, 2, 4, 8, 16]
    return [5, 100] if quick else [1, 2, 5, 10, 20, 50, 100]


def axis_bound(axis, ref, dt0):
    """The theoretical bound of this axis at the reference run (what the map draws)."""
    p = ref["params"]
    h = p.support_radius_m
    d = p.particle_spacing_m
    c_ac = theory.acoustic_constant(p.smoothing_ratio)
    if axis == "sound_speed_m_s":
        return {"acoustic": c_ac * h / dt0 - ref["vmax_m_s"]}
    if axis == "kinematic_viscosity_m2_s":
        return {"viscous": theory.diffusion_constant("mueller", p.smoothing_ratio) * d * d / dt0}
    if axis in ("wind_m_s", "plate_speed_m_s"):
        return {"acoustic": c_ac * h / dt0 - p.sound_speed_m_s}
    if axis == "resample_interval_steps":
        return {"coverage": d / (dt0 * max(ref["vmax_m_s"], 1e-6))}
    raise ValueError(axis)


def run(out: Path, quick: bool = False):
    out = Path(out)
    base = load_scene("candle").parameters
    duration = 0.05 if quick else 0.6
    rows_used = ROWS[::3] if quick else ROWS
    spacings = [base.particle_spacing_m] if quick else [base.particle_spacing_m, 0.002]
    rows, bounds_rows = [], []
    for spacing in spacings:
        for lap, clamp in rows_used:
            ref = one_run(spacing, lap, clamp, duration)
            dt0 = ref["mean_dt_s"]
            floor = max(3, ALIVE_FRACTION * ref["flame_particles"])
            common_cols = {"spacing_m": spacing, "laplacian": lap, "clamp": clamp,
                           "reference_dt_s": dt0, "alive_floor": floor}
            rows.append({**common_cols, "axis": "adaptive", "value": dt0,
                         **_outcome(ref, floor)})
            tb = theory.bounds(ref["params"], ref["vmax_m_s"], ref["buoyancy_accel_m_s2"],
                               ref["tmax_k"])
            bounds_rows.append({**common_cols, "axis": "dt_s",
                                **{f"bound_{k}": v for k, v in tb.items()}})
            axes = AXES if spacing == base.particle_spacing_m else ("dt_s",)
            for axis in axes:
                if axis != "dt_s":
                    bounds_rows.append({**common_cols, "axis": axis, **{
                        f"bound_{k}": v for k, v in axis_bound(axis, ref, dt0).items()}})
                for value in axis_values(axis, base, dt0, quick):
                    r = one_run(spacing, lap, clamp, duration, axis, value,
                                fixed_dt=0.0 if axis == "dt_s" else dt0)
                    rows.append({**common_cols, "axis": axis, "value": value,
                                 **_outcome(r, floor)})
                    print(f"[stability] {spacing * 1e3:.3g} mm {lap} clamp {clamp} {axis} "
                          f"{value:.4g}: {rows[-1]['outcome']}", flush=True)
    files = [write_csv(out / "stability.csv", rows),
             write_csv(out / "stability_bounds.csv", bounds_rows)]
    files.append(plot(rows, bounds_rows, spacings, rows_used, out / "stability.png", quick))
    settings = {"duration_s": duration, "rows": rows_used, "spacings_m": spacings,
                "speed_bound_m_s": SPEED_BOUND, "density_bound": DENSITY_BOUND,
                "alive_fraction": ALIVE_FRACTION,
                "theory_constants": {
                    "acoustic_C_h_over_c": theory.acoustic_constant(base.smoothing_ratio),
                    "diffusion_C_d2_over_D": {k: theory.diffusion_constant(k,
                                                                           base.smoothing_ratio)
                                              for k in theory.KINDS}}}
    return stamp(out, "stability", files, quick, settings, scenes=["candle", "passing_plate"])


def _outcome(r, floor):
    alive = r["flame_particles"] >= floor
    outcome = f"blows up ({r['reason']})" if r["blew_up"] else (
        "holds, flame alive" if alive else "holds, flame dead")
    return {"outcome": outcome, "blew_up": r["blew_up"], "flame_alive": bool(alive),
            **{k: v for k, v in r.items() if k not in ("params", "blew_up")}}


BOUND_STYLE = {"acoustic": ("C0", "-"), "viscous": ("C1", "--"), "heat": ("C2", "-."),
               "fuel": ("C4", ":"), "force": ("C5", (0, (1, 1))), "coverage": ("C7", "--")}


def plot(rows, bounds_rows, spacings, rows_used, path, quick):
    plt = pyplot()
    panels = [("dt_s", s) for s in spacings] + [(a, spacings[0]) for a in AXES[1:]]
    cols = 4
    nrow = int(math.ceil(len(panels) / cols))
    fig, axes = plt.subplots(nrow, cols, figsize=(5 * cols, 3.4 * nrow), squeeze=False)
    labels = [f"{lap}, clamp {'on' if clamp else 'off'}" for lap, clamp in rows_used]
    for ax, (axis, spacing) in zip(axes.ravel(), panels):
        seen = set()
        for y, (lap, clamp) in enumerate(rows_used):
            pts = [r for r in rows if r["axis"] == axis and r["spacing_m"] == spacing
                   and r["laplacian"] == lap and r["clamp"] == clamp]
            for r in pts:
                if r["blew_up"]:
                    ax.scatter(r["value"], y, marker="x", s=70, color="C3")
                elif r["flame_alive"]:
                    ax.scatter(r["value"], y, marker="o", s=60, color="C2")
                else:
                    ax.scatter(r["value"], y, marker="o", s=60, facecolors="none",
                               edgecolors="0.4")
            b = next((x for x in bounds_rows if x["axis"] == axis and x["spacing_m"] == spacing
                      and x["laplacian"] == lap and x["clamp"] == clamp), None)
            for key, value in (b or {}).items():
                if not key.startswith("bound_") or not np.isfinite(value) or value <= 0:
                    continue
                name = key[6:]
                color, ls = BOUND_STYLE.get(name, ("k", "-"))
                ax.plot([value, value], [y - 0.4, y + 0.4], color=color, ls=ls, lw=2,
                        label=name if name not in seen else None)
                seen.add(name)
        ax.set_xscale("log")
        ax.set_yticks(range(len(rows_used)))
        ax.set_yticklabels(labels, fontsize=7)
        ax.set_ylim(-0.6, len(rows_used) - 0.4)
        ax.set_xlabel(axis.replace("_", " ") + ("" if axis == "dt_s" else " (fixed dt)"))
        ax.set_title(f"candle {spacing * 1e3:.3g} mm", fontsize=9)
        ax.legend(fontsize=6, loc="lower left")
    for ax in axes.ravel()[len(panels):]:
        ax.axis("off")
    fig.suptitle("o holds and the flame lives, hollow o holds but the flame died, "
                 "x blows up; bars: theoretical bounds", fontsize=9)
    return save_figure(fig, path, quick=quick)


if __name__ == "__main__":
    cli(run, __doc__)
