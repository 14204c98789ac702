"""The time-step error of the physical candle: its visible height, width and heat release at
one spacing with the adaptive step as shipped, and with the step capped (max_dt_s) ever lower,
so that the flame's change with dt alone is seen apart from its change with the spacing (the
default step shrinks with the spacing, since the acoustic limit is C h / c). Beside it, the
resampling's own cadence, which the first version of this study found to be most of the
"step's" error: the physical model resamples every resample_period_s of simulated time
(3.5 ms); by steps (every 5, the paper's rule, resample_period_s 0) a shorter step resampled
more often, and the additions, the gas's supply of air, came in more often.

Each run is bench/observe.py's candle window (spin-up 1 s, then --window s sampled at 30 Hz;
bench/convergence.py and bench/pareto.py use 2 s). Three series:
- the shipped model at each spacing, the step capped at 0.5 / 0.25 / 0.125 ms;
- at the first spacing, resampling by steps (the old rule), the same caps;
- at the first spacing and the shipped step, periods of 1, 2 and 7 ms beside the 3.5 ms.
The dt -> 0 (or period -> 0) value of each observable is the intercept of a least-squares
line through the runs against their mean step (period): a first-order error is linear in it;
the shipped run's error is its distance from that intercept, as a fraction of it.

    .venv/bin/python bench/time_step_error.py [--out bench/results] [--spacings 0.0015 0.002]
                                              [--window 4]
    .venv/bin/python bench/time_step_error.py --periods-only --spacings 0.00125 0.001

Output: time_step_error.csv, time_step_error.txt (and their meta). About 8 minutes here.
--periods-only: the period series alone (with the shipped 3.5 ms) at each spacing, into
time_step_error_periods.csv / .txt; about 8 minutes for 1.25 and 1 mm.
"""
from __future__ import annotations

import argparse
import csv
import os
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from observe import FAMILIES, run_window  # noqa: E402
from provenance import stamp  # noqa: E402

CAPS_S = (0.0005, 0.00025, 0.000125)
PERIODS_S = (0.001, 0.002, 0.007)
OBSERVABLES = ("height_m", "width_m", "heat_release_w")
UNITS = (("height_m", "cm", 100), ("width_m", "cm", 100), ("heat_release_w", "W", 1))


def run(spacing: float, window_s: float, cap_s: float | None = None,
        period_s: float | None = None) -> dict:
    over = {"model": "physical", "particle_spacing_m": spacing}
    if cap_s is not None:
        over["max_dt_s"] = cap_s
    if period_s is not None:
        over["resample_period_s"] = period_s
    r = run_window(replace(FAMILIES["candle"], window_s=window_s), over)
    s = r["series"]
    return {"spacing_m": spacing, "max_dt_s": cap_s or 0.0,
            "resample_period_s": r["params"].resample_period_s,
            "mean_dt_s": r["mean_dt_s"], "cost_wall_per_sim_s": r["cost_wall_per_sim_s"],
            "finite": r["finite"], **{k: float(np.mean(s[k])) for k in OBSERVABLES}}


def to_zero(rows: list, along: str, key: str) -> float:
    """Intercept at 0 of the least-squares line of `key` through the rows against `along`."""
    x = np.array([r[along] for r in rows])
    y = np.array([r[key] for r in rows])
    slope, intercept = np.polyfit(x, y, 1)
    return float(intercept)


def describe(r: dict) -> str:
    if r["resample_period_s"] == 0.0:
        cadence = "by 5 steps"
    else:
        cadence = f"period {r['resample_period_s'] * 1e3:g} ms"
    step = "adaptive" if not r["max_dt_s"] else f"dt <= {r['max_dt_s'] * 1e3:g} ms"
    return (f"    {cadence:15s} {step:16s} mean dt {r['mean_dt_s'] * 1e3:.3f} ms: height "
            f"{r['height_m'] * 100:.2f} cm, width {r['width_m'] * 100:.2f} cm, "
            f"Q {r['heat_release_w']:.1f} W; {r['cost_wall_per_sim_s']:.2f} s per "
            f"simulated s; finite {r['finite']}")


def errors(lines: list, shipped: dict, series: list, along: str, what: str):
    for key, unit, scale in UNITS:
        limit = to_zero(series, along, key)
        err = (shipped[key] - limit) / limit if limit else float("nan")
        lines.append(f"    {key}: {what} -> 0 {limit * scale:.2f} {unit}; the shipped run's "
                     f"error {100 * err:+.1f} %")


def period_series(lines: list, spacing: float, window: float, shipped: dict) -> list:
    periods = [run(spacing, window, period_s=p) for p in PERIODS_S]
    lines.append(f"  {spacing * 1e3:g} mm, the shipped step, other resampling periods:")
    lines += [describe(r) for r in periods]
    errors(lines, shipped, [shipped, *periods], "resample_period_s", "period")
    return periods


def write(out: Path, name: str, rows: list, lines: list, settings: dict):
    """<name>.csv (one row per run), <name>.txt (the report, also printed) and their stamp."""
    text = "\n".join(lines) + "\n"
    print(text)
    with open(out / f"{name}.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    (out / f"{name}.txt").write_text(text)
    stamp(out, name, [out / f"{name}.csv", out / f"{name}.txt"], False, settings,
          scenes=["candle"])


def periods_only(out: Path, spacings: list, window: float) -> int:
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    lines = [f"physical candle, resampling-period error ({window:g} s windows); load average "
             f"at start {os.getloadavg()[0]:.2f}"]
    for spacing in spacings:
        shipped = run(spacing, window)
        lines.append(f"  {spacing * 1e3:g} mm, shipped: " + describe(shipped).strip())
        rows += [shipped, *period_series(lines, spacing, window, shipped)]
    write(out, "time_step_error_periods", rows, lines,
          {"spacings_m": spacings, "periods_s": list(PERIODS_S), "window_s": window})
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(Path(__file__).parent / "results"))
    ap.add_argument("--spacings", type=float, nargs="+", default=[0.0015, 0.002])
    ap.add_argument("--window", type=float, default=4.0)
    ap.add_argument("--periods-only", action="store_true",
                    help="only the resampling periods at the shipped step, at each spacing")
    a = ap.parse_args(argv)
    if a.periods_only:
        return periods_only(Path(a.out), a.spacings, a.window)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    lines = [f"physical candle, time-step and resampling-period error ({a.window:g} s windows); "
             f"load average at start {os.getloadavg()[0]:.2f}"]
    for k, spacing in enumerate(a.spacings):
        shipped = run(spacing, a.window)
        series = [run(spacing, a.window, cap) for cap in CAPS_S]
        rows += [shipped, *series]
        lines.append(f"  {spacing * 1e3:g} mm, the shipped model, the step capped:")
        lines += [describe(r) for r in [shipped, *series]]
        errors(lines, shipped, series, "mean_dt_s", "dt")
        if k:
            continue
        old = [run(spacing, a.window, cap, period_s=0.0) for cap in (None, *CAPS_S)]
        rows += old
        lines.append(f"  {spacing * 1e3:g} mm, resampling by steps (before the period):")
        lines += [describe(r) for r in old]
        errors(lines, old[0], old[1:], "mean_dt_s", "dt")
        rows += period_series(lines, spacing, a.window, shipped)
    write(out, "time_step_error", rows, lines,
          {"spacings_m": a.spacings, "caps_s": list(CAPS_S), "periods_s": list(PERIODS_S),
           "window_s": a.window})
    return 0


if __name__ == "__main__":
    sys.exit(main())
