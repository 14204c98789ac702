"""Sensor benchmark: each sensor's cost per frame, how it grows with particles and pixels, and
whether the ROS node keeps the candle at a real-time factor of 1 with both cameras on.

    NUMBA_THREADING_LAYER=workqueue ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \
        .venv/bin/python bench/bench_sensors.py [--out bench/results] [--quick]

Writes sensors_cost.csv, sensors_node.csv and sensors_summary.txt under --out.

1. Particles: a candle-sized box of gas (2 x 2 x 4 cm, the flame's region, all of it in view)
   holding N particles at the candle's support radius, rendered by the default cameras
   (thermal 160x120, colour 640x480) and read by two probes; median of repeated frames.
2. Pixels: the candle after 2 s of simulation, at several image sizes.
3. The node: `flame_sim_node` on the candle at its defaults (30 Hz, real-time factor 1), with
   the sensors off and on (thermal 160x120 at 9 Hz, colour 640x480 at 15 Hz, probes at 10 Hz),
   interleaved off/on/off/on; a subscriber in this process counts the images and reads the
   node's /diagnostics (real-time factor over the last 2 s, falling_behind).
"""
from __future__ import annotations

import argparse
import csv
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from bench.common import machine  # noqa: E402
from flame_sim.engine.config import load_scene  # noqa: E402
from flame_sim.engine.simulation import Simulation  # noqa: E402
from flame_sim.sensors.suite import (COLOUR_DEFAULTS, THERMAL_DEFAULTS, SensorSuite,  # noqa
                                     Snapshot)


def timed(fn, reps):
    fn()  # compile / warm caches
    out = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(out))


def synthetic_snapshot(base: Snapshot, n: int, seed: int = 0) -> Snapshot:
    rng = np.random.default_rng(seed)
    lo, hi = np.array([-0.01, -0.01, 0.004]), np.array([0.01, 0.01, 0.044])
    x = rng.uniform(lo, hi, (n, 3))
    r = np.linalg.norm((x - [0, 0, 0.015]) / [0.006, 0.006, 0.015], axis=1)
    t = 300.0 + 1500.0 * np.exp(-r ** 2)
    vol = np.full(n, np.prod(hi - lo) / n)
    hot = t > 600.0
    return Snapshot(base.time_s, x, t, vol, x[hot], t[hot], base.bodies, base.spacing_m,
                    base.support_radius_m, base.ambient_k)


def cost_study(quick: bool):
    scene = load_scene("candle")
    sim = Simulation(scene)
    sim.advance(0.5 if quick else 2.0)
    base = Snapshot.of(sim)
    suite = SensorSuite(scene)
    reps = 3 if quick else 15
    rows = []
    sizes = (300, 3000) if quick else (300, 1000, 3000, 10000, 30000)
    for n in sizes:
        snap = synthetic_snapshot(base, n)
        rows.append({"study": "particles", "sensor": "thermal", "particles": n,
                     "flame_particles": len(snap.flame_x), "pixels": 160 * 120,
                     "ms_per_frame": timed(lambda: suite.thermal_image(snap), reps)})
        rows.append({"study": "particles", "sensor": "colour", "particles": n,
                     "flame_particles": len(snap.flame_x), "pixels": 640 * 480,
                     "ms_per_frame": timed(lambda: suite.colour_image(snap), reps)})
        rows.append({"study": "particles", "sensor": "probes (2)", "particles": n,
                     "flame_particles": len(snap.flame_x), "pixels": 0,
                     "ms_per_frame": timed(lambda: suite.probe_readings(snap), reps)})
    thermal_sizes = ((80, 60), (160, 120)) if quick else ((80, 60), (160, 120), (320, 240),
                                                          (640, 480))
    colour_sizes = ((320, 240), (640, 480)) if quick else ((160, 120), (320, 240), (640, 480),
                                                           (1280, 960))
    for sensor, sizes_px, defaults in (("thermal", thermal_sizes, THERMAL_DEFAULTS),
                                       ("colour", colour_sizes, COLOUR_DEFAULTS)):
        for w, h in sizes_px:
            kw = {sensor: defaults.replace(width=w, height=h)}
            s = SensorSuite(scene, **kw)
            fn = (lambda: s.thermal_image(base)) if sensor == "thermal" else \
                (lambda: s.colour_image(base))
            rows.append({"study": "pixels", "sensor": sensor, "particles": len(base.gas_x),
                         "flame_particles": len(base.flame_x), "pixels": w * h,
                         "ms_per_frame": timed(fn, reps)})
    return rows


# ------------------------------------------------------------------ the node
class Listener:
    """Counts images and keeps /diagnostics, in this process."""

    def __init__(self, domain):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor
        from sensor_msgs.msg import Image, PointCloud2

        import msg_adapters as ma
        self.rclpy = rclpy
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain)
        self.node = rclpy.create_node("bench_sensors", context=self.ctx)
        self.events = {"thermal": [], "colour": [], "points": []}
        self.diags = []
        self.node.create_subscription(Image, "thermal/image",
                                      lambda m: self.events["thermal"].append(time.monotonic()),
                                      10)
        self.node.create_subscription(Image, "camera/image",
                                      lambda m: self.events["colour"].append(time.monotonic()),
                                      10)
        self.node.create_subscription(PointCloud2, "flame/points",
                                      lambda m: self.events["points"].append(time.monotonic()),
                                      10)
        self.node.create_subscription(
            DiagnosticArray, "/diagnostics",
            lambda m: self.diags.append((time.monotonic(), ma.diagnostics_to_dict(m))), 10)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.running = True
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self):
        while self.running:
            self.executor.spin_once(timeout_sec=0.05)

    def close(self):
        self.running = False
        self.thread.join()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.ctx)


def node_run(sensors: bool, seconds: float, domain: int) -> dict:
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               NUMBA_THREADING_LAYER=os.environ.get("NUMBA_THREADING_LAYER", "workqueue"),
               PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]))
    env.setdefault("AMENT_PREFIX_PATH", str(Path(sys.executable).resolve().parents[1]))
    listener = Listener(domain)
    proc = subprocess.Popen([sys.executable, "-m", "flame_sim.ros.node", "--ros-args", "-p",
                             f"sensors_enabled:={'true' if sensors else 'false'}"],
                            env=env, cwd=REPO, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 180
        while not listener.events["points"] and time.monotonic() < deadline:
            time.sleep(0.1)
        time.sleep(3.0)   # past start-up (the first frames compile and fill caches)
        t0 = time.monotonic()
        time.sleep(seconds)
        t1 = time.monotonic()
    finally:
        proc.send_signal(signal.SIGINT)
        proc.wait(30)
        listener.close()
    rate = {k: sum(t0 <= t < t1 for t in v) / (t1 - t0) for k, v in listener.events.items()}
    last = [d["/flame_sim: simulation"] for t, d in listener.diags if t >= t0 + 2.0 and t <= t1]
    rtf = [float(d["real_time_factor"]) for d in last]
    behind = [d["falling_behind"] == "true" for d in last]
    return {"sensors": "on" if sensors else "off", "seconds": round(t1 - t0, 2),
            "rtf_mean": float(np.mean(rtf)) if rtf else float("nan"),
            "rtf_min": float(min(rtf)) if rtf else float("nan"),
            "falling_behind_fraction": float(np.mean(behind)) if behind else float("nan"),
            "step_time_ms": float(last[-1]["step_time_ms"]) if last else float("nan"),
            "points_hz": rate["points"], "thermal_hz": rate["thermal"],
            "colour_hz": rate["colour"], "load_average_1min": os.getloadavg()[0]}


def write_csv(path, rows):
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def commit() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO,
                             capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain"], cwd=REPO, capture_output=True,
                               text=True).stdout.strip()
        return out + (" (uncommitted changes)" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=str(REPO / "bench" / "results"))
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--node-seconds", type=float, default=20.0)
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    load0 = os.getloadavg()[0]
    revision = commit()    # before this run writes its own results into the tree
    cost = cost_study(args.quick)
    write_csv(out / "sensors_cost.csv", cost)
    seconds = 5.0 if args.quick else args.node_seconds
    order = (False, True) if args.quick else (False, True, False, True)
    node = [node_run(s, seconds, 60 + i) for i, s in enumerate(order)]
    write_csv(out / "sensors_node.csv", node)
    on = [r for r in node if r["sensors"] == "on"]
    off = [r for r in node if r["sensors"] == "off"]
    lines = [f"machine: {machine()}; commit {revision}; load average at start {load0:.2f} "
             "(the machine is shared with other jobs)", "", "cost per frame (median):"]
    for r in cost:
        lines.append(f"  {r['study']:9s} {r['sensor']:10s} particles {r['particles']:6d} "
                     f"pixels {r['pixels']:7d}: {r['ms_per_frame']:7.2f} ms")
    lines += ["", "node, candle at 30 Hz and real-time factor 1 (interleaved off/on):"]
    for r in node:
        lines.append(f"  sensors {r['sensors']:3s}: RTF mean {r['rtf_mean']:.3f} min "
                     f"{r['rtf_min']:.3f}, falling behind {r['falling_behind_fraction']:.0%}, "
                     f"points {r['points_hz']:.1f} Hz, thermal {r['thermal_hz']:.1f} Hz, "
                     f"colour {r['colour_hz']:.1f} Hz, load {r['load_average_1min']:.2f}")
    keeps = all(r["rtf_min"] >= 0.95 and r["thermal_hz"] >= 8.5 and r["colour_hz"] >= 14.0
                for r in on)
    mean_on = np.mean([r["rtf_mean"] for r in on])
    mean_off = np.mean([r["rtf_mean"] for r in off])
    lines.append(f"  with sensors on, RTF >= 0.95 at every 2 s window and both cameras at rate: "
                 f"{'yes' if keeps else 'NO'} (mean RTF on {mean_on:.3f}, off {mean_off:.3f})")
    text = "\n".join(lines) + "\n"
    (out / "sensors_summary.txt").write_text(text)
    print(text)
    sys.path.insert(0, str(REPO / "bench"))
    from provenance import stamp
    stamp(out, "sensors", [out / "sensors_cost.csv", out / "sensors_node.csv",
                           out / "sensors_summary.txt"], args.quick)


if __name__ == "__main__":
    main()
