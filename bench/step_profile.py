"""Where a step of the physical model's compiled loop spends its time: the loop of
`engine/models/physical.advance_steps`, rebuilt at run time with a cycle counter read between
its parts (LLVM's readcyclecounter; the parts' code is the engine's, unchanged), on the candle.

Timing a part by calling its compiled function from Python misleads: numba's dispatch of the
engine's tuples of arrays costs about as much as some parts themselves. Here every part runs
inside the one compiled loop, as in the engine, and only the counter reads are added (about
20 ns each, 8 a step).

    .venv/bin/python bench/step_profile.py [--out bench/results] [--spacing 0.00145]
        [--seconds 1.0] [--scene candle]

FLAME_SIM_THREADS=2 profiles the parallel build (the passes on two threads, every step; the
node's chooser is not in this loop). Output: step_profile.txt, or step_profile_<scene>_<N>t.txt
for another scene or thread count (and its meta). Fails with a message naming the line when the
engine's loop no longer has a line this profile times after (the anchors below).
"""
from __future__ import annotations

import argparse
import inspect
import os
import sys
import tempfile
import textwrap
import time
import importlib.util
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
# this checkout's engine first: run from a worktree, the venv's editable install would
# otherwise import the main checkout's
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from provenance import stamp  # noqa: E402
from flame_sim.engine.config import load_scene  # noqa: E402
from flame_sim.engine.models import physical  # noqa: E402
from flame_sim.engine.simulation import Simulation  # noqa: E402
from flame_sim.engine.threads import ENGINE_THREADS  # noqa: E402

# (part, the loop line its timer stops at): each part runs from the previous anchor to this
# one; the last part (from its start to the iteration's end) is read at the next iteration's top
PARTS = (
    ("apply the pending resampling",
     "        if counters[C_GHOST_PENDING] != 0 and c[K_GHOSTS] > 0.5:"),
    ("regenerate the ghost air", "        n = counters[C_N]"),
    ("resampling due, sort and gather", "        # dt after the density pass"),
    ("density, dt, force and integration", "        room = int(c[K_LIMIT])"),
    ("fuel vapour emission", "        ledger[L_FUEL_REFUSED] += refused"),
    ("books and maxima", "        if n_now >= capacity:"),
    ("mark deletions, propose additions", None),
)

_HEADER = '''
from flame_sim.engine.models.physical import *  # noqa
from flame_sim.engine.models.physical import (density_dt_force_pass, KEEP_FUEL_ABOVE,
                                              BLOCK_FRACTION)
from flame_sim.engine.layout import *  # noqa
from flame_sim.engine.step import *  # noqa
from flame_sim.engine import resampling
from flame_sim.engine.ghost_air import regenerate_ghosts
from flame_sim.engine.emission import emit_fuel_vapour
from flame_sim.engine.models.paper import max_speed
from numba import njit, types
from numba.extending import intrinsic
from numba.core import cgutils
from llvmlite import ir


@intrinsic
def cycles(typingctx):
    sig = types.int64()

    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(ir.IntType(64), [])
        fn = cgutils.get_or_insert_function(builder.module, fnty, "llvm.readcyclecounter")
        return builder.call(fn, [])
    return sig, codegen
'''


def timed_loop_source() -> str:
    """physical.advance_steps with a counter read before each anchor, the cycles since the
    last read added to TT[part]."""
    src = textwrap.dedent(inspect.getsource(physical.advance_steps.py_func))
    lines = src.split("\n")
    head = next(i for i, ln in enumerate(lines) if ln.startswith("def advance_steps("))
    lines[head] = lines[head].replace("def advance_steps(", "def advance_timed(TT, ")
    last = len(PARTS) - 1
    out, part = [], 0
    for ln in lines:
        if part < last and ln.startswith(PARTS[part][1]):
            out.append(f"        _t1 = cycles(); TT[{part}] += _t1 - _t0; _t0 = _t1")
            part += 1
        if ln.startswith("    for _ in range(max_steps):"):
            out += ["    _t0 = cycles()", "    _first = True", ln,
                    "        _t1 = cycles()",
                    f"        if not _first: TT[{last}] += _t1 - _t0",
                    "        _first = False", "        _t0 = _t1"]
            continue
        out.append(ln)
    if part < last:
        raise SystemExit(f"step_profile: the engine's loop has no line starting "
                         f"{PARTS[part][1].strip()!r} (part {PARTS[part][0]!r}): update PARTS")
    body = "\n".join(ln for ln in out if not ln.startswith("@njit"))
    return _HEADER + "\n\n@njit(nogil=True, error_model='numpy')\n" + body


def load_timed():
    path = Path(tempfile.mkdtemp()) / "timed_physical_loop.py"
    path.write_text(timed_loop_source())
    spec = importlib.util.spec_from_file_location("timed_physical_loop", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.advance_timed


def profile(scene: str, spacing: float, seconds: float, warm: float = 0.8):
    advance_timed = load_timed()
    sim = Simulation(load_scene(scene, {"model": "physical", "particle_spacing_m": spacing}))
    sim.advance(warm)
    args = (sim.fields, sim.sorted, sim.grid, sim.pending, sim.sites, sim.sources, sim.coeffs,
            sim.counters, sim.monitor, sim.ledger)
    tt = np.zeros(len(PARTS), np.int64)
    advance_timed(tt, *args, sim.time + 0.01, 1 << 40)  # compile
    tt[:] = 0
    steps0 = sim.steps
    start = time.perf_counter()
    advance_timed(tt, *args, sim.time + seconds, 1 << 40)
    wall = time.perf_counter() - start
    steps = sim.steps - steps0
    total = int(tt.sum())
    return {"steps": steps, "wall_s": wall, "n": sim.n, "ghosts": sim.n_ghosts,
            "parts": [(name, wall * tt[k] / total / steps * 1e6, 100.0 * tt[k] / total)
                      for k, (name, _) in enumerate(PARTS)]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(Path(__file__).parent / "results"))
    ap.add_argument("--spacing", type=float, default=0.00145)
    ap.add_argument("--seconds", type=float, default=1.0)
    ap.add_argument("--scene", default="candle")
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    r = profile(a.scene, a.spacing, a.seconds)
    threads = "one thread" if ENGINE_THREADS == 1 else f"{ENGINE_THREADS} threads every step"
    name = ("step_profile" if a.scene == "candle" and ENGINE_THREADS == 1
            else f"step_profile_{a.scene}_{ENGINE_THREADS}t")
    lines = [f"physical {a.scene} at {a.spacing * 1e3:g} mm, {a.seconds:g} simulated s after "
             f"0.8 s, {threads}; {r['n']} particles ({r['ghosts']} ghost air) at the end; load "
             f"average {os.getloadavg()[0]:.2f}",
             f"{r['steps']} steps in {r['wall_s']:.3f} s of wall time: "
             f"{1e6 * r['wall_s'] / r['steps']:.0f} us a step"]
    lines += [f"  {name:34s} {us:7.1f} us a step  {share:5.1f} %"
              for name, us, share in r["parts"]]
    text = "\n".join(lines) + "\n"
    print(text)
    (out / f"{name}.txt").write_text(text)
    stamp(out, name, [out / f"{name}.txt"], False,
          {"spacing_m": a.spacing, "seconds": a.seconds, "threads": ENGINE_THREADS},
          scenes=[a.scene])
    return 0


if __name__ == "__main__":
    sys.exit(main())
