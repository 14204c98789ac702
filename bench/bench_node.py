"""Node benchmark: cloud build cost, step-to-subscriber latency across processes, and the default
scene's real-time factor while the node publishes at 30 Hz.

    NUMBA_THREADING_LAYER=workqueue ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \
        .venv/bin/python bench/bench_node.py [--out bench/results] [--quick]

Writes node_build.csv, node_latency.csv, node_rtf.csv and node_summary.txt under --out.

Latency is measured from the moment a frame is finished (the simulation thread hands it to the
publisher thread: `Frame.ready_ns`) to the subscriber's callback in this process; both read
CLOCK_MONOTONIC, which is system-wide on Linux. The node writes its side with the
FLAME_SIM_LATENCY_LOG hook. At 10k and 100k points a source process pushes synthetic frames
through the node's own FramePublisher (the default scene has a few hundred flame particles).
"""
from __future__ import annotations

import argparse
import csv
import os
import platform
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

import msg_adapters as ma  # noqa: E402
sys.path.insert(0, str(REPO / "bench"))
from provenance import stamp as stamp_results  # noqa: E402


def percentile(values, q):
    return float(np.percentile(values, q)) if len(values) else float("nan")


# ------------------------------------------------------------------ cloud build cost
def bench_build(sizes, reps):
    rng = np.random.default_rng(0)
    from rclpy.serialization import serialize_message
    rows = []
    for n in sizes:
        x = rng.normal(0, 0.02, (n, 3))
        t = rng.uniform(600, 2500, n)
        f = rng.uniform(0, 1, n)
        ma.pointcloud_from_flame(x, t, f, "world", 0)
        build, ser, dec = [], [], []
        for _ in range(reps):
            t0 = time.perf_counter()
            msg = ma.pointcloud_from_flame(x, t, f, "world", 1.0)
            t1 = time.perf_counter()
            serialize_message(msg)
            t2 = time.perf_counter()
            ma.flame_from_pointcloud(msg)
            t3 = time.perf_counter()
            build.append(t1 - t0)
            ser.append(t2 - t1)
            dec.append(t3 - t2)
        rows.append({"points": n, "build_ms_median": 1e3 * np.median(build),
                     "build_ms_p95": 1e3 * percentile(build, 95),
                     "serialize_ms_median": 1e3 * np.median(ser),
                     "decode_ms_median": 1e3 * np.median(dec), "bytes": len(msg.data)})
    return rows


# ------------------------------------------------------------------ synthetic frame source
def run_source(points, rate, duration, log_path):
    """Child process: frames of `points` synthetic particles through the node's publisher."""
    import rclpy
    from flame_sim.ros.outputs import FlameCloud, Frame, FramePublisher
    rclpy.init()
    node = rclpy.create_node("bench_source")
    cloud = FlameCloud(node)
    pub = FramePublisher(node, [cloud], "world", latency_log=log_path)
    rng = np.random.default_rng(1)
    x = rng.normal(0, 0.02, (points, 3))
    t = rng.uniform(600, 2500, points)
    f = rng.uniform(0, 1, points)
    stop = threading.Event()
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    period = 1.0 / rate
    k = 0
    deadline = time.monotonic() + 60.0
    while cloud.pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        time.sleep(0.05)  # discovery first: frames nobody receives would not be latencies
    t_next = time.monotonic() + 0.5
    t_end = t_next + duration
    while not stop.is_set() and time.monotonic() < t_end:
        delay = t_next - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        k += 1
        pub.submit(Frame(k * 1_000_000, time.monotonic_ns(), {cloud.name: (x, t, f)}))
        t_next += period
    time.sleep(0.5)
    pub.close()
    node.destroy_node()
    rclpy.try_shutdown()


class Subscriber:
    def __init__(self, domain):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from sensor_msgs.msg import PointCloud2

        from flame_sim.ros.outputs import POINTS_QOS
        self.rclpy = rclpy
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain)
        self.node = rclpy.create_node("bench_sub", context=self.ctx)
        self.recv = {}
        self.node.create_subscription(PointCloud2, "flame/points", self._on, POINTS_QOS)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.running = True
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _on(self, msg):
        self.recv[ma.nanoseconds_from_time(msg.header.stamp)] = (time.monotonic_ns(), msg.width)

    def _spin(self):
        while self.running:
            self.executor.spin_once(timeout_sec=0.05)

    def close(self):
        self.running = False
        self.thread.join()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.ctx)


def env_for(domain):
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               PYTHONPATH=os.pathsep.join([str(REPO), env.get("PYTHONPATH", "")]),
               NUMBA_THREADING_LAYER=env.get("NUMBA_THREADING_LAYER", "workqueue"))
    return env


def join_latency(log_path, recv):
    lat, pub_part = [], []
    for line in Path(log_path).read_text().split("\n"):
        if not line.strip():
            continue
        stamp, ready, published, _width = (int(v) for v in line.split())
        if stamp in recv:
            lat.append((recv[stamp][0] - ready) * 1e-6)
            pub_part.append((published - ready) * 1e-6)
    return lat, pub_part


def latency_row(source, points, lat, pub_part, sent):
    return {"source": source, "points": points, "frames_sent": sent, "frames_received": len(lat),
            "latency_ms_p50": percentile(lat, 50), "latency_ms_p95": percentile(lat, 95),
            "latency_ms_max": max(lat) if lat else float("nan"),
            "build_publish_ms_p50": percentile(pub_part, 50)}


def bench_latency_synthetic(points, rate, duration, domain):
    log = tempfile.mktemp(suffix=".lat")
    sub = Subscriber(domain)
    proc = subprocess.Popen([sys.executable, __file__, "--source", str(points), "--rate",
                             str(rate), "--duration", str(duration), "--latency-log", log],
                            env=env_for(domain))
    proc.wait(duration + 60)
    time.sleep(0.3)
    sub.close()
    lat, pub_part = join_latency(log, sub.recv)
    sent = len(Path(log).read_text().split("\n")) - 1
    os.unlink(log)
    return latency_row("synthetic frames, node FramePublisher", points, lat, pub_part, sent)


# ------------------------------------------------------------------ the real node
def service_rtt(sub, count):
    """Round trips of ~/pause(false) while the simulation runs: does a call wait on a step?"""
    from std_srvs.srv import SetBool
    cli = sub.node.create_client(SetBool, "/flame_sim/pause")
    cli.wait_for_service(timeout_sec=30)
    rtts = []
    for _ in range(count):
        t0 = time.perf_counter()
        fut = cli.call_async(SetBool.Request(data=False))
        while not fut.done():
            time.sleep(0.0002)
        rtts.append(1e3 * (time.perf_counter() - t0))
        time.sleep(0.05)
    return rtts


def _values_of(diags, key):
    return [float(d[key]) for d in diags if key in d]


def _median_of(diags, key):
    values = _values_of(diags, key)
    return float(np.median(values)) if values else float("nan")


def _mean_of(diags, key):
    """The mean of `key` over the diagnostics that carry it; 0 when none does (cameras off)."""
    values = _values_of(diags, key)
    return float(np.mean(values)) if values else 0.0


def bench_node(duration, domain, rate_hz=30.0, extra=(), env_extra=None):
    """The node on the candle, publishing at rate_hz (extra: more `-p name:=value`; env_extra:
    more environment, e.g. the engine's threads)."""
    from diagnostic_msgs.msg import DiagnosticArray
    log = tempfile.mktemp(suffix=".lat")
    env = {**env_for(domain), **(env_extra or {})}
    env["FLAME_SIM_LATENCY_LOG"] = log
    sub = Subscriber(domain)
    diags = []
    sub.node.create_subscription(
        DiagnosticArray, "/diagnostics",
        lambda m: diags.append((time.monotonic(), ma.diagnostics_to_dict(m))), 10)
    # publish_clock: stamps are simulation time, so the stamps measure the achieved factor
    proc = subprocess.Popen([sys.executable, "-m", "flame_sim.ros.node", "--ros-args", "-p",
                             f"publish_rate_hz:={rate_hz}", "-p", "publish_clock:=true",
                             *[a for kv in extra for a in ("-p", kv)]],
                            env=env, cwd=REPO,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 180
    while not sub.recv and time.monotonic() < deadline:
        time.sleep(0.1)
    time.sleep(2.0)  # past start-up
    t0 = time.monotonic()
    n0 = len(sub.recv)
    rtts = service_rtt(sub, 40)
    time.sleep(max(0.0, duration - (time.monotonic() - t0)))
    wall = time.monotonic() - t0
    frames = len(sub.recv) - n0
    t0_ns = int(t0 * 1e9)
    window = sorted((r, s) for s, (r, _w) in sub.recv.items() if r >= t0_ns)
    proc.send_signal(signal.SIGINT)
    proc.wait(30)
    sub.close()
    lat, pub_part = join_latency(log, sub.recv)
    os.unlink(log)
    # every /diagnostics of the measurement window (each is the last 2 s of wall time)
    last = [d["/flame_sim: simulation"] for t, d in diags if t >= t0 + 2.0]
    rtf_diag = [float(d["real_time_factor"]) for d in last]
    behind = [d["falling_behind"] == "true" for d in last]
    points = int(np.median([w for _, w in sub.recv.values()]))
    return {
        "latency": latency_row("flame_sim node, candle", points, lat, pub_part, len(lat)),
        "rtf": {"scene": "candle", "publish_rate_hz": rate_hz, "requested_rtf": 1.0,
                "achieved_rtf_diagnostics": float(np.mean(rtf_diag)) if rtf_diag else 0.0,
                "achieved_rtf_diagnostics_min": min(rtf_diag) if rtf_diag else 0.0,
                "achieved_rtf_diagnostics_max": max(rtf_diag) if rtf_diag else 0.0,
                # simulated time per wall time, from the stamps and arrival times of the clouds
                "achieved_rtf_from_stamps": (window[-1][1] - window[0][1])
                / (window[-1][0] - window[0][0]) if len(window) > 1 else 0.0,
                "clouds_per_s": frames / wall,
                "step_time_ms": float(last[-1]["step_time_ms"]) if last else float("nan"),
                # gas and solids (the particle budget's count) and ghost air, and how often the
                # thread chooser had the steps on two threads
                "particles": _median_of(last, "particles"),
                "ghost_particles": _median_of(last, "ghost_particles"),
                "two_thread_fraction": float(np.mean([int(d.get("threads", 1)) > 1
                                                      for d in last])) if last else 0.0,
                # the cameras' frame rates (0 with the sensors off), their /diagnostics means
                "thermal_rate_hz": _mean_of(last, "thermal_rate_hz"),
                "colour_rate_hz": _mean_of(last, "colour_rate_hz"),
                "falling_behind_fraction": float(np.mean(behind)) if behind else float("nan"),
                "service_rtt_ms_p50": percentile(rtts, 50),
                "service_rtt_ms_p99": percentile(rtts, 99),
                "service_rtt_ms_max": max(rtts)},
    }


# Two engine threads under OpenMP (engine/threads.py; the chooser's rule, `measure`), in a
# numba cache of their own (the serial and parallel builds would drop each other's).
TWO_THREADS = {"FLAME_SIM_THREADS": "2", "NUMBA_THREADING_LAYER": "omp",
               "NUMBA_CACHE_DIR": str(Path(tempfile.gettempdir()) / "flame_sim_bench_node_t2")}

# (scene, model, variant, parameter overrides as the node and the YAML spell them, engine
# environment, requested real-time factor, spacing): the node can give at most what is
# requested, so the margin over real time is measured by asking for 2
PAPER_RESOLUTION_VARIANTS = (
    ("candle", "paper", "one thread", {}, {}, 1.0, 0.00145),
    ("candle", "physical", "one thread", {}, {}, 1.0, 0.00145),
    ("candle", "physical", "two threads (OpenMP), the flame_sim_node default", {}, TWO_THREADS,
     1.0, 0.00145),
    ("candle", "paper", "two threads (OpenMP)", {}, TWO_THREADS, 1.0, 0.00145),
    ("candle", "physical", "two threads (OpenMP), 2x real time requested", {}, TWO_THREADS,
     2.0, 0.00145),
    ("candle", "physical", "two threads (OpenMP), sensors_priority low (nice +5)",
     {"sensors_priority": "low"}, TWO_THREADS, 1.0, 0.00145),
    ("candle", "physical", "one thread, 2x real time requested", {}, {}, 2.0, 0.00145),
    ("merge", "physical", "two threads (OpenMP)", {}, TWO_THREADS, 1.0, 0.0015),
    ("merge", "physical", "two threads (OpenMP)", {}, TWO_THREADS, 1.0, 0.002),
    ("candle", "physical", "additions on the air lattice",
     {"additions_on_lattice": "true", "resample_travel_h": "1.0"}, {}, 1.0, 0.00145),
)


# the node's own parameters among a variant's overrides (the engine alone has no sensors)
NODE_ONLY_PARAMETERS = ("sensors_priority",)


def bench_paper_resolution(duration, domain):
    """Issue 9's cases: the candle at the paper's resolution (1.45 mm, about 2,800 particles)
    and the merge (about 5,000), each model, the node publishing at 30 Hz and recording MCAP,
    with its cameras and probes (the default) and without them; the achieved real-time factor
    (at most the requested one), beside the engine alone (`flame-sim run`, no node, same
    threads) just before."""
    rows = []
    for scene, model, variant, over, env, requested, spacing in PAPER_RESOLUTION_VARIANTS:
        engine_over = {k: v for k, v in over.items() if k not in NODE_ONLY_PARAMETERS}
        headless = headless_rtf(duration / 2, model, spacing, engine_over, scene, env)
        for sensors in (True, False):
            with tempfile.TemporaryDirectory() as tmp:
                mcap = Path(tmp) / f"{scene}.mcap"
                r = bench_node(duration, domain, extra=(
                    f"scene:={scene}", f"model:={model}", f"particle_spacing_m:={spacing}",
                    f"mcap_path:={mcap}", f"real_time_factor:={requested}",
                    f"sensors_enabled:={'true' if sensors else 'false'}",
                    *[f"{k}:={v}" for k, v in over.items()]), env_extra=env)["rtf"]
                r.update({"scene": scene, "model": model, "variant": variant,
                          "particle_spacing_m": spacing, "requested_rtf": requested,
                          "sensors": sensors, "headless_rtf": headless,
                          "mcap_bytes": mcap.stat().st_size if mcap.exists() else 0})
                rows.append(r)
                print("paper resolution", r, flush=True)
    return rows


def headless_rtf(duration, model=None, spacing=None, over=None, scene="candle", env=None):
    """The engine alone (`flame-sim run`, no node, no recording) on the candle (or `scene`)."""
    import json
    with tempfile.TemporaryDirectory() as tmp:
        args = [sys.executable, "-m", "flame_sim.cli", "run", "--scene", scene,
                "--duration", str(duration), "--json"]
        if model is not None:
            args += ["--model", model]
        values = {**({} if spacing is None else {"particle_spacing_m": spacing}),
                  **(over or {})}
        if values:
            config = Path(tmp) / "parameters.yaml"
            config.write_text("".join(f"{k}: {v}\n" for k, v in values.items()))
            args += ["--config", str(config)]
        out = subprocess.run(args, env={**env_for(1), **(env or {})}, cwd=REPO,
                             capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().split("\n")[-1])["real_time_factor"]


def write_csv(path, rows):
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.4g}" if isinstance(v, float) else v) for k, v in r.items()})


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=str(REPO / "bench" / "results"))
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--source", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--rate", type=float, default=30.0, help=argparse.SUPPRESS)
    ap.add_argument("--duration", type=float, default=5.0, help=argparse.SUPPRESS)
    ap.add_argument("--latency-log", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.source:
        run_source(args.source, args.rate, args.duration, args.latency_log)
        return 0
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    domain = 1 + os.getpid() % 100
    reps = 5 if args.quick else 30
    dur = 4.0 if args.quick else 10.0
    build = bench_build([1_000, 10_000, 100_000], reps)
    write_csv(out / "node_build.csv", build)
    print("build", build, flush=True)
    lat_rows = [bench_latency_synthetic(n, 30.0, dur, domain) for n in (10_000, 100_000)]
    print("latency", lat_rows, flush=True)
    headless_before = headless_rtf(3.0)
    node = bench_node(3 * dur, domain)
    lat_rows.append(node["latency"])
    write_csv(out / "node_latency.csv", lat_rows)
    rtf = node["rtf"]
    rtf["headless_rtf_before"] = headless_before
    rtf["headless_rtf_after"] = headless_rtf(3.0)
    write_csv(out / "node_rtf.csv", [rtf])
    print("rtf", rtf, flush=True)
    fine = bench_paper_resolution(2 * dur, domain)
    write_csv(out / "node_rtf_paper_resolution.csv", fine)
    lines = [
        f"flame_sim node benchmark, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}",
        f"machine: {platform.machine()}, {os.cpu_count()} CPUs, {platform.platform()}, "
        f"python {platform.python_version()}, NUMBA_THREADING_LAYER="
        f"{os.environ.get('NUMBA_THREADING_LAYER', 'workqueue (the children)')}, "
        "RMW Fast DDS (default), localhost",
        "command: " + " ".join(["python", "bench/bench_node.py"] + (argv or sys.argv[1:])),
        "",
        "cloud build (msg_adapters.pointcloud_from_flame), serialize, decode [ms, median]:",
    ]
    for r in build:
        lines.append(f"  {r['points']:>7} points: build {r['build_ms_median']:.2f} "
                     f"(p95 {r['build_ms_p95']:.2f}), serialize {r['serialize_ms_median']:.2f}, "
                     f"decode {r['decode_ms_median']:.2f}  ({r['bytes']} bytes)")
    lines.append("frame finished -> subscriber callback in another process [ms]:")
    for r in lat_rows:
        lines.append(f"  {r['source']}, {r['points']} points: p50 {r['latency_ms_p50']:.2f}, "
                     f"p95 {r['latency_ms_p95']:.2f}, max {r['latency_ms_max']:.2f} "
                     f"({r['frames_received']}/{r['frames_sent']} frames; build+publish p50 "
                     f"{r['build_publish_ms_p50']:.2f})")
    lines += [
        f"default scene (candle) at {rtf['publish_rate_hz']:g} Hz, real_time_factor 1 requested:",
        f"  achieved real-time factor (diagnostics, mean of the window) "
        f"{rtf['achieved_rtf_diagnostics']:.2f} (2 s windows from "
        f"{rtf['achieved_rtf_diagnostics_min']:.2f} to "
        f"{rtf['achieved_rtf_diagnostics_max']:.2f}), "
        f"from stamps {rtf['achieved_rtf_from_stamps']:.2f}; headless flame-sim run just before "
        f"{rtf['headless_rtf_before']:.2f} and after {rtf['headless_rtf_after']:.2f}",
        f"  clouds received {rtf['clouds_per_s']:.1f}/s; step {rtf['step_time_ms']:.2f} ms; "
        f"falling_behind in {100 * rtf['falling_behind_fraction']:.0f} % of diagnostics",
        f"  ~/pause service round trip while simulating: p50 {rtf['service_rtt_ms_p50']:.2f} ms, "
        f"p99 {rtf['service_rtt_ms_p99']:.2f} ms, max {rtf['service_rtt_ms_max']:.2f} ms",
        "the paper's resolution (candle 1.45 mm), 30 Hz, MCAP recording, real_time_factor 1 "
        "requested unless said:",
    ]
    for r in fine:
        lines.append(f"  {r['scene']} at {1e3 * r['particle_spacing_m']:g} mm, "
                     f"{r['model']} model ({r['variant']}), "
                     f"{'with' if r['sensors'] else 'without'} cameras "
                     f"and probes: achieved real-time factor "
                     f"{r['achieved_rtf_diagnostics']:.3f} (diagnostics), "
                     f"{r['achieved_rtf_from_stamps']:.3f} (stamps); step "
                     f"{r['step_time_ms']:.2f} ms; {r['particles']:.0f} gas and solid "
                     f"particles + {r['ghost_particles']:.0f} ghost air; the steps on two "
                     f"threads in {100 * r['two_thread_fraction']:.0f} % of diagnostics; MCAP "
                     f"{r['mcap_bytes']} bytes; the engine alone {r['headless_rtf']:.3f}"
                     + (f"; {r['requested_rtf']:g}x requested" if r['requested_rtf'] != 1 else ""))
    (out / "node_summary.txt").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    stamp_results(out, "bench_node", [out / n for n in ("node_build.csv", "node_latency.csv",
                                                        "node_rtf.csv",
                                                        "node_rtf_paper_resolution.csv",
                                                        "node_summary.txt")],
                  args.quick, {"repeats": reps, "duration_s": dur}, scenes=["candle"])
    return 0


if __name__ == "__main__":
    sys.exit(main())
