"""flame_sim's plain WCSPH step against the project's numba yardstick (../shared/peers) on the
yardstick's own dam-break scene, one thread and two, interleaved in one run (issue 9).

Both sides run in child processes with their own numba caches, so serial and parallel builds do
not fight: the yardstick as shipped (`sph_numba.py --dtype float64`), and flame_sim with the
paper model's terms off but pressure, viscosity and the neighbour search (what the yardstick
does): the same lattice block (peers_common.lattice_positions), rho_0 = 1000, h = 2 d = 0.1 m,
the fixed 1 ms step, gravity as buoyancy of cold gas, the tank as a box solid (its particles are
neighbours, never loop heads), a linear state equation as stiff as the yardstick's Tait one at
rest (c^2 = B gamma / rho_0). Counted: fluid particle-steps per second, the median of timed
segments after a warm-up; rounds A B A B so that load affects both sides alike.

Run: python bench/yardstick.py [--quick]   (called by bench/peers.py)
"""
from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PEERS = REPO.parent / "shared" / "peers"
CACHE = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache"))


def yardstick_cmd(n, threads, steps, repeats, warmup):
    return [sys.executable, str(PEERS / "sph_numba.py"), "--n", str(n), "--threads",
            str(threads), "--dtype", "float64", "--steps", str(steps), "--repeats",
            str(repeats), "--warmup", str(warmup)]


def engine_cmd(n, threads, steps, repeats, warmup):
    return [sys.executable, str(Path(__file__).resolve()), "--child", "--n", str(n),
            "--steps", str(steps), "--repeats", str(repeats), "--warmup", str(warmup)]


# Both sides run under each threading layer in turn: workqueue (what the project's scripts set,
# fork-safe) and OpenMP waiting passively (what the engine's parallel build asks for when no
# layer is set; engine/threads.py).
LAYERS = ("workqueue", "omp")


def child_env(side, threads, layer="workqueue", rule="fixed"):
    """The raw kernels run with rule `fixed` (every step on `threads`); the product's rule is
    `measure` (engine/threads.py, ThreadChooser)."""
    env = dict(os.environ)
    env["NUMBA_CACHE_DIR"] = str(CACHE / f"flame_sim_bench_{side}_t{threads}")
    env["NUMBA_NUM_THREADS"] = str(max(threads, 1))
    env["FLAME_SIM_THREADS"] = str(threads)
    env["FLAME_SIM_PARALLEL_MIN"] = "0"
    env["FLAME_SIM_THREAD_RULE"] = rule
    env["NUMBA_THREADING_LAYER"] = layer
    env["OMP_WAIT_POLICY"] = "passive"
    env["PEERS_DIR"] = str(CACHE / "yardstick")
    return env


def run_child(cmd, env):
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=1800)
    lines = [ln for ln in out.stdout.splitlines() if ln.startswith("{")]
    if out.returncode != 0 or not lines:
        raise RuntimeError(f"{cmd[1]} failed (rc {out.returncode}): {out.stderr[-800:]}")
    return json.loads(lines[-1])


def dam_break(n):
    """flame_sim on the yardstick's dam-break scene: (Simulation, fluid particle count)."""
    sys.path.insert(0, str(PEERS))
    import peers_common as pc
    import numpy as np
    from flame_sim.engine.config import parse_scene
    from flame_sim.engine.simulation import Simulation

    sc = pc.scene(n)
    d = sc["spacing"]
    lo, hi = np.array(sc["box_lo"]), np.array(sc["box_hi"])
    wall = d  # one layer outside the tank: the yardstick clamps at the box faces
    params = dict(model="paper", particle_spacing_m=d, rest_density_kg_m3=pc.RHO0,
                  sound_speed_m_s=float(np.sqrt(pc.STIFFNESS * pc.EXPONENT / pc.RHO0)),
                  kinematic_viscosity_m2_s=pc.VISCOSITY, clamp_negative_pressure=True,
                  ambient_temperature_k=300.0, buoyancy_k_buo=-pc.GRAVITY / 100.0,
                  reaction_rate_k_rs=0.0, heat_diffusivity_k_h=0.0, fuel_diffusivity_k_f=0.0,
                  resampling_enabled=False, fixed_dt_s=pc.DT, wind_relaxation_time_s=0.0,
                  max_particles=4 * sc["n"] + 200_000, ignition_temperature_k=1e4)
    size = (hi - lo + 2 * wall).tolist()
    scene = parse_scene({
        "name": "dam_break", "parameters": params,
        # z up in flame_sim: the yardstick's y (gravity) is our z
        "solids": [{"name": "tank", "shape": "box", "size": [size[0], size[2], size[1]],
                    "position": [float((lo[0] + hi[0]) / 2), float((lo[2] + hi[2]) / 2),
                                 float((lo[1] + hi[1]) / 2)],
                    "temperature_k": 300.0, "hollow": True}],
    }, "dam_break")
    sim = Simulation(scene)
    x = pc.lattice_positions(sc)[:, [0, 2, 1]]
    n_fluid = len(x)
    first = sim.n_solid
    f = sim.fields
    f.x[first:first + n_fluid] = x
    f.T[first:first + n_fluid] = 200.0  # 100 K below ambient: -9.81 m/s^2
    f.solid[first:first + n_fluid] = -1
    sim.counters[0] = first + n_fluid
    return sim, n_fluid


def engine_child(n, steps, repeats, warmup):
    """The flame_sim side: prints one JSON line like the yardstick's."""
    sys.path.insert(0, str(PEERS))
    import peers_common as pc
    from flame_sim.engine.threads import ENGINE_THREADS

    sim, n_fluid = dam_break(n)
    t0 = time.perf_counter()
    sim.step()
    startup = time.perf_counter() - pc.T_SCRIPT_START
    sim.advance(warmup * pc.DT)
    rates = []
    for _ in range(repeats):
        start = time.perf_counter()
        sim.advance(steps * pc.DT)
        rates.append(n_fluid * steps / (time.perf_counter() - start))
    stats = sim.statistics()
    pc.emit({"engine": "flame_sim", "n": n_fluid, "threads": ENGINE_THREADS,
             "pst_per_s": statistics.median(rates), "segments": rates,
             "first_step_s": time.perf_counter() - t0, "startup_s": startup,
             "finite": bool(stats["finite"]), "solid_particles": sim.n_solid})


def candle_child(model, spacing, warmup_s, measure_s):
    """The candle at the paper's resolution, frame by frame (30 Hz), headless: real-time factor
    and particle-steps per second of gas and solids (ghost air counted apart)."""
    sys.path.insert(0, str(PEERS))
    import numpy as np
    import peers_common as pc
    from flame_sim.engine.config import load_scene
    from flame_sim.engine.simulation import Simulation
    from flame_sim.engine.threads import ENGINE_THREADS

    sim = Simulation(load_scene("candle", {"model": model, "particle_spacing_m": spacing,
                                           "max_particles": 60000}))
    sim.advance(warmup_s)
    wall0, steps0 = sim.loop_wall_s, sim.steps
    counts, ghosts = [], []
    while sim.time < warmup_s + measure_s - 1e-9:
        sim.advance(min(1 / 30, warmup_s + measure_s - sim.time))
        counts.append(sim.n - sim.n_ghosts)
        ghosts.append(sim.n_ghosts)
    wall = sim.loop_wall_s - wall0
    steps = sim.steps - steps0
    st = sim.statistics()
    pc.emit({"engine": "flame_sim", "scene": "candle", "model": model, "spacing_m": spacing,
             "threads": ENGINE_THREADS, "real_time_factor": measure_s / wall,
             "particles": float(np.mean(counts)), "ghosts": float(np.mean(ghosts)),
             "steps": steps, "mean_dt_s": measure_s / steps,
             "pst_per_s": float(np.mean(counts) + np.mean(ghosts)) * steps / wall,
             "flame_height_m": st["flame_height_m"], "finite": bool(st["finite"]),
             "chooser": json.dumps(sim.thread_chooser.summary())})


def candle_cmd(model, spacing, warmup_s, measure_s):
    return [sys.executable, str(Path(__file__).resolve()), "--candle", model, str(spacing),
            str(warmup_s), str(measure_s)]


class BusyCore:
    """Another process spinning on one core for the duration (a robot's graph is never idle)."""

    def __enter__(self):
        self.proc = subprocess.Popen([sys.executable, "-c", "while True: pass"])
        time.sleep(0.5)
        return self

    def __exit__(self, *exc):
        self.proc.kill()
        self.proc.wait()


# (layer, threads, rule): one thread; two on every step; two where the chooser finds they pay;
# each two-thread case under both layers (on the physical candle workqueue's two threads lost
# to one while OpenMP's won: the layer decides as much as the count)
CANDLE_MODES = (("workqueue", 1, "fixed"), ("workqueue", 2, "fixed"), ("workqueue", 2, "measure"),
                ("omp", 2, "fixed"), ("omp", 2, "measure"))


def run_candles(quick: bool = False):
    """The candle at 1.45 mm (about 2,800 particles in the paper model), both models, one
    thread, two threads, and the chooser's rule, on an otherwise idle machine and with another
    process busy on one core; interleaved."""
    import contextlib
    rows = []
    warm, measure, rounds = (0.2, 0.2, 1) if quick else (0.5, 1.0, 2)
    for r in range(rounds):
        for load in ("idle", "one core busy"):
            with BusyCore() if load != "idle" else contextlib.nullcontext():
                for model in ("paper", "physical"):
                    for layer, threads, rule in CANDLE_MODES:
                        rec = run_child(candle_cmd(model, 0.00145, warm, measure),
                                        child_env("flame_sim", threads, layer, rule))
                        rec.update({"round": r, "layer": layer, "rule": rule, "load": load,
                                    "loadavg": os.getloadavg()[0]})
                        rows.append(rec)
                        print(f"candle {model} {load} {layer} threads {threads} {rule}: RTF "
                              f"{rec['real_time_factor']:.3f}, {rec['particles']:.0f} "
                              f"particles + {rec['ghosts']:.0f} ghosts, dt "
                              f"{rec['mean_dt_s'] * 1e3:.3f} ms, chooser "
                              f"{rec['chooser']}", flush=True)
    return rows


def run(out: Path, quick: bool = False):
    sizes = [2744, 10648] if quick else [2744, 10648, 50653]
    steps, repeats, warmup, rounds = (10, 3, 5, 1) if quick else (40, 5, 20, 2)
    rows = []
    for n in sizes:
        for r in range(rounds):
            for layer in LAYERS:
                for threads in (1, 2):
                    for side, cmd in (("yardstick", yardstick_cmd), ("flame_sim", engine_cmd)):
                        rec = run_child(cmd(n, threads, steps if n < 50000 else steps // 2,
                                            repeats, warmup), child_env(side, threads, layer))
                        rows.append({"n": n, "round": r, "layer": layer, "threads": threads,
                                     "side": side, "pst_per_s": rec["pst_per_s"],
                                     "loadavg": rec.get("loadavg", os.getloadavg()[0]),
                                     "foreign_cpu_frac": rec.get("foreign_cpu_frac", "")})
                        print(f"n={n} round {r} {layer} threads {threads} {side}: "
                              f"{rec['pst_per_s'] / 1e6:.2f} M pst/s", flush=True)
    return rows


def ratios(rows):
    """Per size, layer and thread count: median over rounds of engine / yardstick in that
    round, and of flame_sim's two threads / its one thread (same layer, same round)."""
    out = []
    keys = sorted({(r["n"], r.get("layer", "workqueue"), r["threads"]) for r in rows})
    for n, layer, t in keys:
        per_round, one = {}, {}
        for r in rows:
            if r["n"] == n and r.get("layer", "workqueue") == layer:
                if r["threads"] == t:
                    per_round.setdefault(r["round"], {})[r["side"]] = r["pst_per_s"]
                if r["threads"] == 1 and r["side"] == "flame_sim":
                    one[r["round"]] = r["pst_per_s"]
        rs = [v["flame_sim"] / v["yardstick"] for v in per_round.values() if len(v) == 2]
        eng = statistics.median(v["flame_sim"] for v in per_round.values())
        yard = statistics.median(v["yardstick"] for v in per_round.values())
        vs_one = [v["flame_sim"] / one[k] for k, v in per_round.items() if k in one]
        out.append({"n": n, "layer": layer, "threads": t, "flame_sim_M": eng / 1e6,
                    "yardstick_M": yard / 1e6, "ratio": statistics.median(rs),
                    "flame_sim_vs_one_thread": statistics.median(vs_one) if vs_one else "",
                    "loadavg": statistics.median(r["loadavg"] for r in rows
                                                 if r["n"] == n and r["threads"] == t)})
    return out


if __name__ == "__main__":
    if "--candle" in sys.argv:
        k = sys.argv.index("--candle")
        candle_child(sys.argv[k + 1], float(sys.argv[k + 2]), float(sys.argv[k + 3]),
                     float(sys.argv[k + 4]))
    elif "--child" in sys.argv:
        import argparse
        p = argparse.ArgumentParser()
        p.add_argument("--child", action="store_true")
        p.add_argument("--n", type=int)
        p.add_argument("--steps", type=int)
        p.add_argument("--repeats", type=int)
        p.add_argument("--warmup", type=int)
        a = p.parse_args()
        engine_child(a.n, a.steps, a.repeats, a.warmup)
    else:
        rows = run(Path("bench/results"), quick="--quick" in sys.argv)
        for r in ratios(rows):
            print(r)
