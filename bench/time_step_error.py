"""The time-step error of the physical candle: its visible height, width and heat release at
one spacing with the adaptive step as shipped, and with the step capped (max_dt_s) ever lower,
so that the flame's change with dt alone is seen apart from its change with the spacing (the
default step shrinks with the spacing, since the acoustic limit is C h / c).

Each run is bench/observe.py's candle window (spin-up 1 s, then 2 s sampled at 30 Hz, as in
bench/convergence.py and bench/pareto.py). The dt -> 0 value of each observable is the
intercept of a least-squares line through the capped runs against their mean step (a
first-order integrator's error is linear in dt); the default's time-step error is its
distance from that intercept, as a fraction of it.

    .venv/bin/python bench/time_step_error.py [--out bench/results] [--spacings 0.002 0.0015]

Output: time_step_error.csv, time_step_error.txt (and their meta). About 4 minutes here.
"""
from __future__ import annotations

import argparse
import csv
import os
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from observe import FAMILIES, run_window  # noqa: E402
from provenance import stamp  # noqa: E402

CAPS_S = (0.0005, 0.00025, 0.000125)
OBSERVABLES = ("height_m", "width_m", "heat_release_w")


def run(spacing: float, cap_s: float | None) -> dict:
    over = {"model": "physical", "particle_spacing_m": spacing}
    if cap_s is not None:
        over["max_dt_s"] = cap_s
    r = run_window(FAMILIES["candle"], over)
    s = r["series"]
    return {"spacing_m": spacing, "max_dt_s": cap_s or 0.0, "mean_dt_s": r["mean_dt_s"],
            "cost_wall_per_sim_s": r["cost_wall_per_sim_s"], "finite": r["finite"],
            **{k: float(np.mean(s[k])) for k in OBSERVABLES}}


def dt_to_zero(rows: list, key: str) -> float:
    """Intercept at dt = 0 of the least-squares line through the capped runs."""
    dt = np.array([r["mean_dt_s"] for r in rows])
    y = np.array([r[key] for r in rows])
    slope, intercept = np.polyfit(dt, y, 1)
    return float(intercept)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(Path(__file__).parent / "results"))
    ap.add_argument("--spacings", type=float, nargs="+", default=[0.002, 0.0015])
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    lines = [f"physical candle, time-step error; load average at start {os.getloadavg()[0]:.2f}"]
    for spacing in a.spacings:
        default = run(spacing, None)
        capped = [run(spacing, cap) for cap in CAPS_S]
        rows += [default, *capped]
        lines.append(f"  {spacing * 1e3:g} mm:")
        for r in [default, *capped]:
            name = "adaptive (shipped)" if not r["max_dt_s"] else \
                f"dt <= {r['max_dt_s'] * 1e3:g} ms"
            lines.append(f"    {name:20s} mean dt {r['mean_dt_s'] * 1e3:.3f} ms: height "
                         f"{r['height_m'] * 100:.2f} cm, width {r['width_m'] * 100:.2f} cm, "
                         f"Q {r['heat_release_w']:.1f} W; {r['cost_wall_per_sim_s']:.2f} s per "
                         f"simulated s; finite {r['finite']}")
        for key, unit, scale in (("height_m", "cm", 100), ("width_m", "cm", 100),
                                 ("heat_release_w", "W", 1)):
            limit = dt_to_zero(capped, key)
            err = (default[key] - limit) / limit if limit else float("nan")
            lines.append(f"    {key}: dt -> 0 {limit * scale:.2f} {unit}; the adaptive step's "
                         f"error {100 * err:+.1f} %")
    text = "\n".join(lines) + "\n"
    print(text)
    with open(out / "time_step_error.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    (out / "time_step_error.txt").write_text(text)
    stamp(out, "time_step_error", [out / "time_step_error.csv", out / "time_step_error.txt"],
          False, {"spacings_m": a.spacings, "caps_s": list(CAPS_S)}, scenes=["candle"])
    return 0


if __name__ == "__main__":
    sys.exit(main())
