"""Side-by-side cost of the engine's step at two commits.

    .venv/bin/python bench/step_ab.py --base COMMIT [--rounds 3] [--out bench/results]
        [--cases merge ...] [--window-s 0.3]

--cases keeps the cases whose names contain one of the words (and writes step_ab_<words>.txt,
spaces as dashes);
--window-s is the simulated time each flame case is timed over.

The base commit is checked out in a temporary worktree. Each round runs every case in a child
process of the base, then of the working tree (A B A B, each side with its own numba cache, so
neither build's cache is the other's), and keeps what the child measured:
- the dam break of bench/peers.py (plain WCSPH, the working tree's scene for both sides) at
  about 2.7k and 10.6k fluid particles: particle-steps per second over a fixed number of
  steps after a warm-up, on one thread and on two (FLAME_SIM_THREADS, the thread rule fixed);
- the candle at the paper's resolution (1.45 mm), paper and physical model, one thread, and
  the merge at 1.5 mm, physical model, two threads (the thread rule fixed, as for the dams):
  microseconds per step and per particle-step over 0.3 s after a 0.5 s spin-up. The two
  builds round differently (the sums run in another order), so their flames drift apart and
  the particle counts differ a little: the cost per particle-step is the figure to compare.
Ratios are taken within a round (base cost / working-tree cost: above 1 the working tree is
faster); for the candles also the wall time per simulated second, which counts the steps a
simulated second takes as well as their cost. Writes <out>/step_ab.txt.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "bench"))
import side_by_side  # noqa: E402
from provenance import stamp  # noqa: E402

# name: (kind, size or spacing, threads, scene)
CASES = {
    "dam break 2.7k, 1 thread": ("dam", 2744, 1, None),
    "dam break 2.7k, 2 threads": ("dam", 2744, 2, None),
    "dam break 10.6k, 1 thread": ("dam", 10648, 1, None),
    "dam break 10.6k, 2 threads": ("dam", 10648, 2, None),
    "candle paper 1.45 mm": ("paper", 0.00145, 1, "candle"),
    "candle physical 1.45 mm": ("physical", 0.00145, 1, "candle"),
    "merge physical 1.5 mm, 2 threads": ("physical", 0.0015, 2, "merge"),
}
DAM_PARTICLE_STEPS = 3e6   # steps = this / particles, so each case runs a few seconds
SPIN_UP_S = 0.5
WINDOW_S = 0.3


def child(repo: str, name: str, window_s: str):
    """Runs in the checkout `repo` (its flame_sim first on the path): one case, JSON out."""
    window_s = float(window_s)
    sys.path.insert(0, repo)
    kind, size, _, scene = CASES[name]
    if kind == "dam":
        from common import simulation
        from peers import engine_scene
        sim = simulation(engine_scene(size))
        sim.advance(1e6, max_steps=5)
        steps = max(20, int(DAM_PARTICLE_STEPS / size))
        t0 = time.perf_counter()
        sim.advance(1e6, max_steps=steps)
        wall = time.perf_counter() - t0
        gas = int((sim.fields.solid[:sim.n] < 0).sum())
        out = {"particle_steps_per_s": gas * steps / wall, "particles": gas}
    else:
        from flame_sim.engine.config import load_scene
        from flame_sim.engine.simulation import Simulation
        sim = Simulation(load_scene(scene, {"model": kind, "particle_spacing_m": size}))
        sim.advance(SPIN_UP_S)
        steps0 = sim.steps
        t0 = time.perf_counter()
        sim.advance(window_s)
        wall = time.perf_counter() - t0
        steps = sim.steps - steps0
        out = {"us_per_step": 1e6 * wall / steps, "particles": sim.n,
               "ns_per_particle_step": 1e9 * wall / steps / sim.n,
               "wall_per_sim_s": wall / window_s}
    import flame_sim
    out["finite"] = bool(sim.statistics()["finite"])
    out["engine"] = flame_sim.__file__
    print(json.dumps(out))


def run_child(repo: Path, name: str, cache: Path, window_s: float = WINDOW_S) -> dict:
    return side_by_side.run_engine_child(
        __file__, repo, (name, window_s), cache, FLAME_SIM_THREADS=str(CASES[name][2]),
        FLAME_SIM_THREAD_RULE="fixed",
        NUMBA_THREADING_LAYER=os.environ.get("NUMBA_THREADING_LAYER", "workqueue"))


def cost(result: dict) -> float:
    """Seconds per particle-step: lower is faster."""
    if "particle_steps_per_s" in result:
        return 1.0 / result["particle_steps_per_s"]
    return 1e-9 * result["ns_per_particle_step"]


def per_sim_s_ratios(base: list, head: list) -> list:
    """Base / head wall time per simulated second, round by round (candles)."""
    return [x["wall_per_sim_s"] / y["wall_per_sim_s"] for x, y in zip(base, head)]


def main(argv=None) -> int:
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--cases", nargs="+")
    pre.add_argument("--window-s", type=float, default=WINDOW_S)
    picked, rest = pre.parse_known_args(argv)
    a = side_by_side.parse_args(__doc__, 3, rest)
    if a.child:
        child(*a.child)
        return 0
    cases = {k: v for k, v in CASES.items()
             if not picked.cases or any(w in k for w in picked.cases)}
    if not cases:
        raise SystemExit(f"--cases {picked.cases}: no case matches (cases: {list(CASES)})")
    name_out = "step_ab" + ("_" + "_".join(picked.cases) if picked.cases else "")
    name_out = name_out.replace(" ", "-")
    base, out = a.base, a.out
    lines = [side_by_side.header("engine step", base)
             + f"; threading layer {os.environ.get('NUMBA_THREADING_LAYER', 'workqueue')}, "
             f"flames timed over {picked.window_s:g} simulated s"]
    rounds = side_by_side.interleaved_rounds(
        base, a.rounds, cases,
        lambda repo, name, cache: run_child(repo, name, cache, picked.window_s))
    for name in cases:
        b = [r[name]["base"] for r in rounds]
        h = [r[name]["head"] for r in rounds]
        ratios = [cost(x) / cost(y) for x, y in zip(b, h)]
        if "particle_steps_per_s" in b[0]:
            what = (f"base {np.median([x['particle_steps_per_s'] for x in b]) / 1e6:.3f}, "
                    f"head {np.median([x['particle_steps_per_s'] for x in h]) / 1e6:.3f} M "
                    f"particle-steps/s")
        else:
            what = (f"base {np.median([x['us_per_step'] for x in b]):.0f} us/step "
                    f"({np.median([x['ns_per_particle_step'] for x in b]):.0f} ns per "
                    f"particle-step, {b[0]['particles']} particles), head "
                    f"{np.median([x['us_per_step'] for x in h]):.0f} us/step "
                    f"({np.median([x['ns_per_particle_step'] for x in h]):.0f} ns, "
                    f"{h[0]['particles']}); wall per simulated second base "
                    f"{np.median([x['wall_per_sim_s'] for x in b]):.2f}, head "
                    f"{np.median([x['wall_per_sim_s'] for x in h]):.2f} s, base/head per "
                    f"round {', '.join(f'{x:.2f}' for x in per_sim_s_ratios(b, h))}")
        finite = all(x["finite"] for x in b + h)
        lines.append(f"  {name}: {what} (medians of {a.rounds} rounds); base/head per "
                     f"particle-step per round "
                     f"{', '.join(f'{x:.2f}' for x in ratios)}; all finite: {finite}")
    lines.append(f"load average at the end {os.getloadavg()[0]:.2f}")
    text = "\n".join(lines) + "\n"
    print(text)
    (out / f"{name_out}.txt").write_text(text)
    stamp(out, name_out, [out / f"{name_out}.txt"], False,
          {"base": base, "rounds": a.rounds, "cases": list(cases),
           "window_s": picked.window_s}, scenes=sorted({v[3] for v in cases.values() if v[3]}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
