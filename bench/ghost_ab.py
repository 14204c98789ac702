"""Side-by-side cost of the ghost-air shell's rebuild at two commits.

    .venv/bin/python bench/ghost_ab.py --base COMMIT [--rounds 3] [--out bench/results]

The base commit is checked out in a temporary worktree. Each round runs, for the candle at its
1.45 mm and the merge at 1.5 mm (physical model, one thread), a child process of the base and
then of the working tree (A B A B, each with its own numba cache). A child steps its scene to
0.8 s, then times BLOCKS blocks of REBUILDS rebuilds of the shell around that one state
(`ghost_air.regenerate_ghosts`) and reports the microseconds a rebuild of each block and a
digest of the ghosts it made. The two sides must make the same ghosts from the same state
(the script stops otherwise), so this compares only the cost of building them; the step's
other phases are bench/step_profile.py's. Ratios are base / working tree within a round
(above 1 the working tree is faster). Writes <out>/ghost_ab.txt.
"""
from __future__ import annotations

import hashlib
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

SCENES = {"candle": 0.00145, "merge": 0.0015}
SPIN_UP_S = 0.8
BLOCKS = 3
REBUILDS = 200


def child(repo: str, scene: str):
    """Runs in the checkout `repo` (its flame_sim first on the path): one scene, JSON out."""
    sys.path.insert(0, repo)
    from flame_sim.engine import ghost_air
    from flame_sim.engine.config import load_scene
    from flame_sim.engine.simulation import Simulation
    sim = Simulation(load_scene(scene, {"model": "physical",
                                        "particle_spacing_m": SCENES[scene]}))
    sim.advance(SPIN_UP_S)
    f, counters, sites, c = sim.fields, sim.counters, sim.sites, sim.coeffs
    capacity = f.x.shape[0]
    ghost_air.regenerate_ghosts(f, counters, sites, c, capacity)  # warm
    n = int(counters[0])
    digest = hashlib.sha256(f.x[:n].tobytes() + f.v[:n].tobytes() + f.solid[:n].tobytes())
    blocks = []
    for _ in range(BLOCKS):
        t0 = time.perf_counter()
        for _ in range(REBUILDS):
            ghost_air.regenerate_ghosts(f, counters, sites, c, capacity)
        blocks.append(1e6 * (time.perf_counter() - t0) / REBUILDS)
    import flame_sim
    print(json.dumps({"us_per_rebuild": blocks, "particles": n,
                      "ghosts": int((f.solid[:n] == ghost_air.GHOST).sum()),
                      "digest": digest.hexdigest()[:16], "engine": flame_sim.__file__}))


def run_child(repo: Path, scene: str, cache: Path) -> dict:
    return side_by_side.run_engine_child(__file__, repo, (scene,), cache, FLAME_SIM_THREADS="1")


def main(argv=None) -> int:
    a = side_by_side.parse_args(__doc__, 2, argv)
    if a.child:
        child(*a.child)
        return 0
    base, out = a.base, a.out
    lines = [side_by_side.header("ghost-air rebuild", base)]
    rounds = side_by_side.interleaved_rounds(base, a.rounds, SCENES, run_child)
    for r in rounds:
        for scene, sides in r.items():
            if sides["base"]["digest"] != sides["head"]["digest"]:
                raise SystemExit(f"{scene}: the two sides built different ghosts")
    for scene in SCENES:
        b = [r[scene]["base"] for r in rounds]
        h = [r[scene]["head"] for r in rounds]
        ratios = [np.median(x["us_per_rebuild"]) / np.median(y["us_per_rebuild"])
                  for x, y in zip(b, h)]
        lines.append(
            f"  {scene} at {SCENES[scene] * 1e3:g} mm, {b[0]['particles']} particles "
            f"({b[0]['ghosts']} ghosts), the same ghosts on both sides: base "
            f"{np.median([np.median(x['us_per_rebuild']) for x in b]):.0f} us, head "
            f"{np.median([np.median(x['us_per_rebuild']) for x in h]):.0f} us a rebuild "
            f"(medians over {a.rounds} rounds of {BLOCKS} blocks of {REBUILDS}); base/head per "
            f"round {', '.join(f'{x:.2f}' for x in ratios)}; blocks base "
            f"{', '.join(f'{v:.0f}' for x in b for v in x['us_per_rebuild'])}, head "
            f"{', '.join(f'{v:.0f}' for x in h for v in x['us_per_rebuild'])}")
    lines.append(f"load average at the end {os.getloadavg()[0]:.2f}")
    text = "\n".join(lines) + "\n"
    print(text, end="")
    path = out / "ghost_ab.txt"
    path.write_text(text)
    stamp(out, "ghost_ab", [path], quick=False,
          settings={"base": base, "rounds": a.rounds, "scenes": SCENES, "spin_up_s": SPIN_UP_S,
                    "blocks": BLOCKS, "rebuilds": REBUILDS}, scenes=list(SCENES))
    return 0


if __name__ == "__main__":
    sys.exit(main())
