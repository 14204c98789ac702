"""The engine's plain WCSPH step against the project's numba yardstick (../shared/peers, run by
bench/yardstick.py on its own dam break, one thread and two, interleaved; issue 9), the candle
at the paper's resolution, and optionally SPlisHSPlasH's WCSPH (pysplishsplash 2.19 from PyPI,
FLAME_SIM_BENCH_SPLISHSPLASH=1) on the same dam-break block at about 2.5k, 10k and 50k fluid
particles: particle-steps per second and their ratio.

The engine has no gravity: the block is cold gas (T = 200 K below T_amb = 300 K) and the
buoyancy term k_buo (T - T_amb) with k_buo = 0.098 gives g = 9.8 m/s^2 downward; a box solid is
the tank. Heat diffusion, fuel and reaction are off, so what runs is plain WCSPH with the
neighbour search. SPlisHSPlasH runs WCSPH (simulationMethod 0; the settings must be nested under
"WCSPH" or they are ignored) with volume-map walls, in a child process: pysplishsplash 2.19
segfaults on import on Debian 12 unless libGLdispatch.so.0 (libglvnd0) is LD_PRELOADed. The
fluid starts well clear of the walls (half a spacing explodes on the first step). Counts are
fluid particles; each side is timed over steps after a warm-up, excluding set-up.

pysplishsplash is a bench-only dependency: installed here into the running interpreter's
environment when missing, never by the product.

Run: python bench/peers.py [--quick]   (or: flame-sim bench peers)
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from provenance import stamp  # noqa: E402
from common import save_figure, cli, pyplot, simulation, write_csv  # noqa: E402

PEER_PIN = "pysplishsplash==2.19.0"
GL_DISPATCH = ("/usr/lib/x86_64-linux-gnu/libGLdispatch.so.0", "/usr/lib64/libGLdispatch.so.0",
               "/usr/lib/libGLdispatch.so.0")


def peer_env():
    env = dict(os.environ)
    for path in GL_DISPATCH:
        if os.path.exists(path):
            env["LD_PRELOAD"] = path
            break
    return env


def ensure_peer() -> str:
    """'' when pysplishsplash imports (installing it if needed), else the reason."""
    probe = [sys.executable, "-c", "import pysplishsplash"]
    if subprocess.run(probe, env=peer_env(), capture_output=True).returncode == 0:
        return ""
    if os.environ.get("FLAME_SIM_BENCH_NO_INSTALL"):
        return "pysplishsplash not importable and installing is switched off"
    pip = subprocess.run([sys.executable, "-m", "pip", "install", "-q", PEER_PIN],
                         capture_output=True, text=True)
    if pip.returncode != 0:
        return f"pip install {PEER_PIN} failed: {pip.stderr.strip()[-300:]}"
    r = subprocess.run(probe, env=peer_env(), capture_output=True, text=True)
    return "" if r.returncode == 0 else f"import failed (rc {r.returncode}): {r.stderr[-300:]}"


def models_dir() -> str:
    return str(Path(sys.prefix) / "bin" / "data" / "models")


def peer_scene(n_target: int, radius: float, stop_at: float):
    """Dam-break block of about n_target particles (denseMode 0: a cubic lattice of 2 r)."""
    side = 2 * radius * round(n_target ** (1 / 3))
    margin = 4 * radius
    tank = [3 * side + 2 * margin, 2 * side + 2 * margin, side + 2 * margin]  # x, y up, z
    return {
        "Configuration": {
            "particleRadius": radius, "simulationMethod": 0, "gravitation": [0, -9.81, 0],
            "timeStepSize": 1e-4, "cflMethod": 0, "stopAt": stop_at,
            "boundaryHandlingMethod": 2, "enableVTKExport": False,
            "enablePartioExport": False, "enableStateExport": False,
            "WCSPH": {"stiffness": 50000, "exponent": 7}},
        "Materials": [{"id": "Fluid", "density0": 1000, "viscosityMethod": 1,
                       "Standard viscosity": {"viscosity": 0.01}}],
        "RigidBodies": [{"geometryFile": models_dir() + "/UnitBox.obj",
                         "translation": [0, tank[1] / 2, 0], "scale": tank,
                         "isDynamic": False, "isWall": True, "mapInvert": True,
                         "mapThickness": 0.0, "mapResolution": [20, 20, 20]}],
        "FluidBlocks": [{"denseMode": 0,
                         "start": [-tank[0] / 2 + margin, margin, -side / 2],
                         "end": [-tank[0] / 2 + margin + side, margin + side, side / 2]}]}


_CHILD = r"""
import json, sys, time
import pysplishsplash as sph
scene_file, out_dir, warm, steps = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
stamps = []
def on_step():
    stamps.append(time.perf_counter())
    if len(stamps) == warm + steps:  # report now: 2.19 may segfault when run() returns
        n = sph.Simulation.getCurrent().getFluidModel(0).numActiveParticles()
        wall = stamps[-1] - stamps[warm - 1]
        print("RESULT " + json.dumps({"particles": n, "steps": steps, "wall_s": wall}),
              flush=True)
base = sph.Exec.SimulatorBase()
base.init(useGui=False, sceneFile=scene_file, outputDir=out_dir)
# initSimulation + timeStepNoGUI segfaults in 2.19; run() with a step callback works, and
# the scene's stopAt (fixed dt) ends it after warm + steps steps
base.setTimeStepCB(on_step)
base.run()
"""


def run_peer(n_target, steps, warm=5):
    with tempfile.TemporaryDirectory() as tmp:
        scene = Path(tmp) / "dam.json"
        scene.write_text(json.dumps(peer_scene(n_target, 0.025, (warm + steps + 0.5) * 1e-4)))
        child = Path(tmp) / "child.py"
        child.write_text(_CHILD)
        r = subprocess.run([sys.executable, str(child), str(scene), tmp, str(warm), str(steps)],
                           env=peer_env(), capture_output=True, text=True, timeout=1800)
        for line in r.stdout.splitlines():
            if line.startswith("RESULT "):
                return json.loads(line[7:]), ""
        return None, f"rc {r.returncode}: {(r.stderr or r.stdout)[-300:]}"


def engine_scene(n_target, spacing=0.01):
    side = spacing * round(n_target ** (1 / 3))
    margin = 3 * spacing
    tank = [3 * side + 2 * margin, side + 2 * margin, 2 * side + 2 * margin]  # z up
    # the paper model: plain WCSPH in a tank of walls, like the yardstick's (the physical
    # model would wrap the water in ghost air)
    return {"name": "dam", "parameters": {
        "model": "paper", "particle_spacing_m": spacing, "sound_speed_m_s": 10.0,
        "buoyancy_k_buo": 0.098,
        "heat_diffusivity_k_h": 0.0, "fuel_diffusivity_k_f": 0.0, "reaction_rate_k_rs": 0.0,
        "resampling_enabled": False, "max_particles": 10 * n_target + 100000},
        "solids": [{"name": "tank", "shape": "box", "size": tank,
                    "position": [0, 0, tank[2] / 2 - spacing]}],
        "gas_block": {"center": [-tank[0] / 2 + margin + side / 2, 0, margin + side / 2],
                      "size": [side, side, side], "temperature_k": 200.0}}


def run_engine(n_target, steps, warm=5):
    sim = simulation(engine_scene(n_target))
    sim.advance(1e6, max_steps=warm)
    t0 = time.perf_counter()
    sim.advance(1e6, max_steps=steps)
    wall = time.perf_counter() - t0
    gas = int((sim.fields.solid[:sim.n] < 0).sum())
    return {"particles": gas, "all_particles": sim.n, "steps": steps, "wall_s": wall,
            "finite": sim.statistics()["finite"]}


def run_splishsplash(sizes):
    """SPlisHSPlasH WCSPH on its own dam break (opt-in: FLAME_SIM_BENCH_SPLISHSPLASH=1)."""
    reason = ensure_peer()
    rows = []
    for n, steps in sizes:
        eng = run_engine(n, steps)
        rows.append({"solver": "flame_sim plain WCSPH (SPlisHSPlasH scene)", "target": n,
                     **eng, "particle_steps_per_s": eng["particles"] * steps / eng["wall_s"]})
        peer, err = (None, reason) if reason else run_peer(n, steps)
        rows.append({"solver": "SPlisHSPlasH WCSPH", "target": n, **(peer or {"error": err})})
        if peer:
            rows[-1]["particle_steps_per_s"] = peer["particles"] * peer["steps"] / peer["wall_s"]
    return rows


def run(out: Path, quick: bool = False):
    """The numba yardstick of ../shared/peers against flame_sim on its dam break, 1 and 2
    threads, interleaved (bench/yardstick.py); the candle at the paper's resolution, both
    models, 1 and 2 threads; SPlisHSPlasH only on request."""
    import yardstick
    out = Path(out)
    if quick:
        rows = []
        for side, cmd in (("yardstick", yardstick.yardstick_cmd),
                          ("flame_sim", yardstick.engine_cmd)):
            rec = yardstick.run_child(cmd(2744, 1, 3, 2, 1), yardstick.child_env(side, 1))
            rows.append({"n": 2744, "round": 0, "layer": "workqueue", "threads": 1,
                         "side": side,
                         "pst_per_s": rec["pst_per_s"], "loadavg": rec.get("loadavg", "")})
        candles = []
    else:
        rows = yardstick.run(out)
        candles = yardstick.run_candles()
    files = [write_csv(out / "peers.csv", rows),
             write_csv(out / "peers_ratios.csv", yardstick.ratios(rows))]
    if candles:
        files.append(write_csv(out / "peers_candle.csv", candles))
    if os.environ.get("FLAME_SIM_BENCH_SPLISHSPLASH") and not quick:
        files.append(write_csv(out / "peers_splishsplash.csv",
                               run_splishsplash([(2500, 200), (10000, 60), (50000, 15)])))
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    ratios = yardstick.ratios(rows)
    for layer, threads, mk in (("workqueue", 1, "o-"), ("workqueue", 2, "s-"),
                               ("omp", 2, "^--")):
        r = [x for x in ratios if x["threads"] == threads and x["layer"] == layer]
        if not r:
            continue
        ax.plot([x["n"] for x in r], [x["flame_sim_M"] for x in r], mk, color="C1",
                label=f"flame_sim, {threads} thread(s), {layer}")
        ax.plot([x["n"] for x in r], [x["yardstick_M"] for x in r], mk, color="C0",
                label=f"numba yardstick, {threads} thread(s), {layer}")
    ax.set_xscale("log")
    ax.set_xlabel("fluid particles (dam break of ../shared/peers)")
    ax.set_ylabel("M particle-steps / s")
    ax.set_title("plain WCSPH, side by side (float64)")
    ax.legend(fontsize=7)
    files.append(save_figure(fig, out / "peers.png"))
    return stamp(out, "peers", files, quick)


if __name__ == "__main__":
    cli(run, __doc__)
