"""What the node's capacity costs, one setting at a time: variants of the node on one scene,
interleaved in rounds (A B C D, A B C D, ...), each asked for more than real time, so the
achieved real-time factor is what the machine can do with that setting.

    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST .venv/bin/python bench/node_ab.py \
        [--scene merge] [--spacing 0.0015] [--rounds 3] [--duration 20] [--ask 2.0]
        [--out bench/results] [--quick]

bench/bench_node.py runs each configuration once, minutes apart; on this shared machine the
same configuration's capacity moved by 10 % within the hour (2026-12-22), more than most single
settings cost. Here every variant runs once a round, in turn, with the node publishing at 30 Hz
(bench_node.bench_node: the mean real-time factor of /diagnostics' 2 s windows, after 2 s of
start-up), and the ratios to the first variant are taken within a round. The variants, against
the node's default on two threads (OpenMP, the thread chooser measuring), MCAP recording and
the cameras on:
- two threads fixed (FLAME_SIM_THREAD_RULE=fixed: no windows on one thread to measure it);
- MCAP off;
- cameras and probes off;
- the renders at nice +5 (`sensors_priority low`) instead of SCHED_IDLE (the default `idle`).
The cameras' frame rates (thermal and colour, /diagnostics) are reported beside each variant.
--quick: one round of 4 s, the default and one more variant, on one thread (the smoke test).
Writes <out>/node_ab.csv and node_ab.txt.
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "bench"))
import bench_node  # noqa: E402
from provenance import machine, stamp  # noqa: E402

ONE_THREAD = {"FLAME_SIM_THREADS": "1"}

# (name, node parameters, environment) beside the node's default
VARIANTS = (
    ("default (two threads, chooser measuring)", {}, {}),
    ("two threads fixed", {}, {"FLAME_SIM_THREAD_RULE": "fixed"}),
    ("MCAP off", {"mcap_path": "''"}, {}),
    ("cameras and probes off", {"sensors_enabled": "false"}, {}),
    # the renders at nice +5 instead of SCHED_IDLE (flame_sim/ros/thread_priority.py)
    ("renders at nice +5 (sensors_priority low)", {"sensors_priority": "low"}, {}),
)


def run_variant(scene, spacing, ask, duration, domain, parameters, env):
    with tempfile.TemporaryDirectory() as tmp:
        values = {"scene": scene, "model": "physical", "particle_spacing_m": spacing,
                  "real_time_factor": ask, "mcap_path": str(Path(tmp) / "ab.mcap"),
                  **parameters}
        return bench_node.bench_node(duration, domain,
                                     extra=[f"{k}:={v}" for k, v in values.items()],
                                     env_extra=env)["rtf"]


def run(out: Path, rounds=3, duration=20.0, scene="merge", spacing=0.0015, ask=2.0,
        quick=False):
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    variants = VARIANTS
    base_env = bench_node.TWO_THREADS
    if quick:
        rounds, duration, variants, base_env = 1, 4.0, VARIANTS[:1] + VARIANTS[2:3], ONE_THREAD
    domain = 1 + os.getpid() % 100
    rows = []
    start = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    load0 = os.getloadavg()[0]
    for rnd in range(rounds):
        for name, parameters, env in variants:
            r = run_variant(scene, spacing, ask, duration, domain, parameters,
                            {**base_env, **env})
            rows.append({"round": rnd, "variant": name,
                         "achieved_rtf": r["achieved_rtf_diagnostics"],
                         "achieved_rtf_min": r["achieved_rtf_diagnostics_min"],
                         "achieved_rtf_max": r["achieved_rtf_diagnostics_max"],
                         "rtf_from_stamps": r["achieved_rtf_from_stamps"],
                         "two_thread_fraction": r["two_thread_fraction"],
                         "thermal_rate_hz": r["thermal_rate_hz"],
                         "colour_rate_hz": r["colour_rate_hz"],
                         "particles": r["particles"], "ghost_particles": r["ghost_particles"],
                         "load_avg_1min": os.getloadavg()[0]})
            print(rows[-1], flush=True)
    csv_path = out / "node_ab.csv"
    bench_node.write_csv(csv_path, rows)
    txt_path = out / "node_ab.txt"
    txt_path.write_text("\n".join(summary(rows, variants, scene, spacing, ask, duration, start,
                                          load0, quick)) + "\n")
    print(txt_path.read_text())
    return stamp(out, "node_ab", [csv_path, txt_path], quick,
                 {"rounds": rounds, "duration_s": duration, "scene": scene,
                  "particle_spacing_m": spacing, "requested_rtf": ask,
                  "variants": [v[0] for v in variants]}, scenes=[scene])


def summary(rows, variants, scene, spacing, ask, duration, start, load0, quick=False):
    threads = "one thread (--quick)" if quick else "two OpenMP threads"
    lines = [f"node capacity by setting: {scene} at {spacing * 1e3:g} mm, physical model, "
             f"{threads}, {ask:g}x real time asked, 30 Hz, {duration:g} s a run; {start}; "
             f"{machine()}; load average at start {load0:.2f}",
             "command: python bench/node_ab.py " + " ".join(sys.argv[1:]),
             "achieved real-time factor (mean of /diagnostics' 2 s windows) per round, and the "
             "ratio to the first variant in the same round:"]
    first = variants[0][0]
    by_round = {}
    for r in rows:
        by_round.setdefault(r["round"], {})[r["variant"]] = r
    for name, _, _ in variants:
        got = [by_round[k][name]["achieved_rtf"] for k in sorted(by_round)]
        ratios = [by_round[k][name]["achieved_rtf"] / by_round[k][first]["achieved_rtf"]
                  for k in sorted(by_round) if by_round[k][first]["achieved_rtf"] > 0]
        two = np.mean([by_round[k][name]["two_thread_fraction"] for k in sorted(by_round)])
        rates = [(by_round[k][name]["thermal_rate_hz"], by_round[k][name]["colour_rate_hz"])
                 for k in sorted(by_round)]
        cameras = ("; cameras " + " / ".join(f"{t:.1f}+{c:.1f}" for t, c in rates)
                   + " Hz (thermal+colour)") if any(t or c for t, c in rates) else ""
        lines.append(f"  {name:42s} " + " / ".join(f"{g:.3f}" for g in got)
                     + "  (ratio " + " / ".join(f"{q:.3f}" for q in ratios)
                     + f"; on two threads in {100 * two:.0f} % of the windows{cameras})")
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(REPO / "bench" / "results"))
    ap.add_argument("--scene", default="merge")
    ap.add_argument("--spacing", type=float, default=0.0015)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--ask", type=float, default=2.0)
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args(argv)
    run(Path(a.out), a.rounds, a.duration, a.scene, a.spacing, a.ask, a.quick)
    return 0


if __name__ == "__main__":
    sys.exit(main())
