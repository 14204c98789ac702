"""Side-by-side cost of the sensor renders of two commits, on the same snapshots.

    .venv/bin/python bench/render_ab.py --base COMMIT [--rounds 3] [--out bench/results]

The candle at 3 mm (the default) and at 1.45 mm (the paper's resolution), paper model, is run
once with the working tree's engine, and 30 snapshots 1/15 s apart are kept from each (the
sensors' inputs). The base commit is checked out in a temporary worktree; each round renders
every snapshot with the colour and thermal cameras in a child process of the base, then of the
working tree (A B A B, each child with its own numba cache), and the median time per frame of
each is kept. Ratios are of medians taken in the same round. The images are compared too: the
largest difference of the last colour frame (0-255) and of the last thermal frame (K).
Writes <out>/render_ab.txt.
"""
from __future__ import annotations

import json
import os
import pickle
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "bench"))
import side_by_side  # noqa: E402
from provenance import stamp  # noqa: E402

CASES = {"3 mm": 0.003, "1.45 mm": 0.00145}
SNAPSHOTS = 30


def save_snapshots(folder: Path):
    sys.path.insert(0, str(REPO))
    from flame_sim.engine.config import load_scene
    from flame_sim.engine.simulation import Simulation
    from flame_sim.sensors.suite import Snapshot
    for name, spacing in CASES.items():
        sim = Simulation(load_scene("candle", {"particle_spacing_m": spacing}))
        sim.advance(0.5)
        snaps = []
        for _ in range(SNAPSHOTS):
            sim.advance(1.0 / 15.0)
            snaps.append(Snapshot.of(sim))
        with open(folder / f"{name}.pkl", "wb") as fh:
            pickle.dump(snaps, fh)
        print(f"{name}: {len(snaps[-1].flame_x)} flame particles, {len(snaps[-1].gas_x)} gas",
              flush=True)


def child(repo: str, folder: str, tag: str):
    """Runs in the checkout `repo`: times its cameras on the snapshots, prints JSON."""
    sys.path.insert(0, repo)
    from flame_sim.engine.config import load_scene
    from flame_sim.sensors.suite import SensorSuite
    out = {}
    for name, spacing in CASES.items():
        with open(Path(folder) / f"{name}.pkl", "rb") as fh:
            snaps = pickle.load(fh)
        scene = load_scene("candle", {"particle_spacing_m": spacing})
        warm = SensorSuite(scene)
        warm.colour_image(snaps[0])
        warm.thermal_image(snaps[0])
        suite = SensorSuite(scene)
        colour, thermal = [], []
        for snap in snaps:
            t0 = time.perf_counter()
            img = suite.colour_image(snap)
            colour.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            th = suite.thermal_image(snap)
            thermal.append(time.perf_counter() - t0)
        np.save(Path(folder) / f"{tag} {name} colour.npy", img)
        np.save(Path(folder) / f"{tag} {name} thermal.npy", th)
        out[name] = {"colour_ms": 1e3 * float(np.median(colour)),
                     "thermal_ms": 1e3 * float(np.median(thermal))}
    print(json.dumps(out))


def run_child(repo: Path, folder: Path, tag: str, cache: Path) -> dict:
    return side_by_side.run_child(__file__, repo, (folder, tag), cache)


def main(argv=None) -> int:
    a = side_by_side.parse_args(__doc__, 3, argv)
    if a.child:
        child(*a.child)
        return 0
    base, out = a.base, a.out
    lines = [side_by_side.header("sensor renders", base)]
    with side_by_side.base_checkout(base) as (tmp, worktree):
        save_snapshots(tmp)
        rounds = []
        for k in range(a.rounds):
            r = {"base": run_child(worktree, tmp, "base", tmp / "cache_base"),
                 "head": run_child(REPO, tmp, "head", tmp / "cache_head")}
            rounds.append(r)
            print(f"round {k}: {json.dumps(r)}", flush=True)
        for name in CASES:
            for cam in ("colour", "thermal"):
                key = f"{cam}_ms"
                b = [r["base"][name][key] for r in rounds]
                h = [r["head"][name][key] for r in rounds]
                ratios = [x / y for x, y in zip(b, h)]
                img_b = np.load(tmp / f"base {name} {cam}.npy").astype(float)
                img_h = np.load(tmp / f"head {name} {cam}.npy").astype(float)
                diff = np.abs(img_b - img_h)
                unit = "of 255" if cam == "colour" else "K"
                lines.append(
                    f"  {name} {cam}: base {np.median(b):.2f} ms, head {np.median(h):.2f} "
                    f"ms per frame (medians of {a.rounds} rounds); base/head per round "
                    f"{', '.join(f'{x:.2f}' for x in ratios)}; last frame differs by at "
                    f"most {diff.max():.3g} {unit} in {int((diff > 0).sum())} values")
    lines.append(f"load average at the end {os.getloadavg()[0]:.2f}")
    text = "\n".join(lines) + "\n"
    print(text)
    (out / "render_ab.txt").write_text(text)
    stamp(out, "render_ab", [out / "render_ab.txt"], False,
          {"base": base, "rounds": a.rounds, "snapshots": SNAPSHOTS}, scenes=["candle"])
    return 0


if __name__ == "__main__":
    sys.exit(main())
