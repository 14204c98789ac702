"""When do two candle flames merge? The merge scene with its wicks moved apart, the default
(physical) model at the scene's 1.5 mm (issue 8's merge gate; why the scene's wicks stand 6 mm
apart).

For each centre-to-centre wick spacing: 1 s of spin-up, then 1 s time-averaged, as
bench/model_gates.py measures the merge: the light (T^4) of the flame particles above the
flame's mid-height across x in 2 mm bins, 3-bin smoothed; its peaks (local maxima above half the
highest); the least light between the two wicks over the peak (1: no dip, 0: nothing burns
between them); and the visible height (model_gates.flame_shape) over one candle's at the same
resolution and window (model_gates.light_across, light_peaks). Writes merge_spacing.csv.

    .venv/bin/python bench/merge_spacing.py [--quick] [--out bench/results]
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from provenance import stamp  # noqa: E402
from common import cli, write_csv  # noqa: E402
from model_gates import MERGE_EDGES, light_across, light_peaks  # noqa: E402
from flame_sim.engine.config import load_scene, parse_scene, scene_path  # noqa: E402
from flame_sim.engine.simulation import Simulation  # noqa: E402

SPACINGS_M = (0.020, 0.010, 0.008, 0.007, 0.006, 0.005)


def merge_scene(spacing_m: float):
    data = yaml.safe_load(scene_path("merge").read_text())
    for solid in data["solids"]:
        if solid["name"] == "wick_left":
            solid["position"][0] = -0.5 * spacing_m
        elif solid["name"] == "wick_right":
            solid["position"][0] = 0.5 * spacing_m
    return parse_scene(data, "merge")


def run(out: Path, quick: bool = False):
    spin_up, window = (0.3, 0.3) if quick else (1.0, 1.0)
    spacings = SPACINGS_M[:2] if quick else SPACINGS_M
    merge = load_scene("merge")
    # one candle at the merge's resolution (the candle scene's own default is finer)
    candle = Simulation(load_scene("candle", {"particle_spacing_m":
                                              merge.parameters.particle_spacing_m}))
    candle.advance(spin_up)
    _, single = light_across(candle, window)
    centre = 0.5 * (MERGE_EDGES[1:] + MERGE_EDGES[:-1])
    wick = next(s for s in merge.solids if s.name == "wick_left").size[0]
    rows = []
    for spacing in spacings:
        sim = Simulation(merge_scene(spacing))
        sim.advance(spin_up)
        smooth, height = light_across(sim, window)
        top = smooth.max()
        peaks = light_peaks(smooth)
        between = np.abs(centre) <= 0.5 * spacing
        rows.append({"wick_spacing_m": spacing, "gap_m": spacing - wick,
                     "peaks_above_mid_height": len(peaks),
                     "peak_x_m": ";".join(f"{centre[i]:.3f}" for i in peaks),
                     "least_light_between_wicks": float(smooth[between].min() / top),
                     "merged_height_m": height, "candle_height_m": single,
                     "height_ratio": height / single,
                     "spacing_of_the_simulation_m": sim.params.particle_spacing_m})
        print(f"wicks {spacing * 1e3:.0f} mm apart: {len(peaks)} peak(s), least light between "
              f"{rows[-1]['least_light_between_wicks']:.2f}, {height / single:.2f}x one "
              f"candle", flush=True)
    files = [write_csv(out / "merge_spacing.csv", rows)]
    return stamp(out, "merge_spacing", files, quick)


if __name__ == "__main__":
    cli(run, __doc__)
