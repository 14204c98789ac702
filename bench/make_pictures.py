"""The pictures of docs/images: one per scene of the paper, rendered as in its section 5.5.

    .venv/bin/python bench/make_pictures.py [--out docs/images] [--only NAME ...]

Each picture is the last frame of a plain `flame-sim run --scene S --duration D --render P` (the
scene's default model; `--model paper` / `--model physical` for the paper_ / physical_ ones);
the durations pick the moment the paper's figure shows (the plate in the flame, the wind
blowing).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

# picture name -> (scene, simulated seconds, what it shows): each scene's default model
# (physical, at its scenes' 1.5 mm, the candle's 1.45 mm; the burner's is paper), then
# `--model paper` / `--model physical`
PICTURES = {
    "candle_forming": ("candle", 0.1, "paper fig. 6: the flame forming"),
    "candle": ("candle", 3.0, "paper fig. 6: the steady flame"),
    "passing_plate": ("passing_plate", 2.0, "paper fig. 7: a cold plate cuts through"),
    "wind": ("wind", 2.6, "paper fig. 8: the wind bends the flame"),
    "merge": ("merge", 2.0, "paper fig. 9: two wicks 6 mm apart, one flame"),
    "burner": ("burner", 2.0, "a small burner (its scene's model: paper)"),
    "physical_burner": ("burner", 3.0, "the physical model's 5 kW burner"),
    "candle_lattice": ("candle", 3.0, "the candle with its additions on the air lattice (the "
                       "speed option)"),
    "paper_candle_forming": ("candle", 0.1, "the paper model: the flame forming"),
    "paper_candle": ("candle", 3.0, "the paper model: the steady flame"),
    "paper_passing_plate": ("passing_plate", 2.0, "the paper model: the plate"),
    "paper_wind": ("wind", 2.8, "the paper model: the wind"),
    "paper_merge": ("merge", 3.0, "the paper model: the two wicks"),
}
# parameters beyond the scene's, for the pictures that need them (a YAML passed as --config)
PARAMETERS = {"candle_lattice": {"additions_on_lattice": "true", "resample_travel_h": "1.0"}}


def command(name: str, out: Path, config_dir: Path) -> list:
    scene, duration, _ = PICTURES[name]
    model = ["--model", name.split("_")[0]] if name.startswith(("paper_", "physical_")) else []
    if name in PARAMETERS:
        config = config_dir / f"{name}.yaml"
        config.write_text("".join(f"{k}: {v}\n" for k, v in PARAMETERS[name].items()))
        model += ["--config", str(config)]
    return [str(Path(sys.executable).parent / "flame-sim"), "run", "--scene", scene,
            "--duration", str(duration), "--render", str(out / f"{name}.png"), "--json",
            "--no-sensors"] + model


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(REPO / "docs" / "images"))
    ap.add_argument("--only", nargs="*", choices=sorted(PICTURES))
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, NUMBA_THREADING_LAYER="workqueue")
    for name in a.only or PICTURES:
        with tempfile.TemporaryDirectory() as tmp:
            cmd = command(name, out, Path(tmp))
            res = subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True)
        if res.returncode != 0:
            print(f"{name}: failed: {res.stderr.strip()[-500:]}", file=sys.stderr)
            return 1
        stats = json.loads(res.stdout.strip().splitlines()[-1])
        print(f"{name}: {' '.join(cmd[1:])}  -> {stats['flame_particles']} flame particles, "
              f"flame {1e3 * stats['flame_height_m']:.1f} mm, peak "
              f"{stats['max_temperature_k']:.0f} K", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
