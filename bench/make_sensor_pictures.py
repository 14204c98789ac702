"""The sensor pictures of the README: thermal and colour images of the candle, the passing
plate and the merge, all from one camera pose.

    .venv/bin/python bench/make_sensor_pictures.py [--out docs/images]

Writes sensor_thermal_<scene>.png (the 160x120 brightness temperature, LWIR 8-14 um, kappa
5 /m, shown 3x with a fixed colour scale and a scale bar) and sensor_colour_<scene>.png (the
640x480 colour camera). The pose is the merge scene's default view (the widest of the three:
it frames both wicks), used unchanged for all three scenes. The colour camera renders the last
FRAMES frames at its 15 Hz before the picture, so the motion blur has settled.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from flame_sim.engine.config import load_scene  # noqa: E402
from flame_sim.engine.simulation import Simulation  # noqa: E402
from flame_sim.sensors.camera import look_at  # noqa: E402
from flame_sim.sensors.suite import (COLOUR_DEFAULTS, THERMAL_DEFAULTS, SensorSuite,  # noqa
                                     Snapshot, default_view)

SCENES = {"candle": 3.0, "passing_plate": 2.0, "merge": 3.0}   # scene -> seconds
SCALE_K = (295.0, 600.0)     # the thermal pictures' colour scale
UPSCALE = 3
FRAMES = 8


def thermal_picture(kelvin: np.ndarray):
    """Inferno-coloured, upscaled, with a scale bar and its end values."""
    from matplotlib import colormaps
    from PIL import Image, ImageDraw
    lo, hi = SCALE_K
    norm = np.clip((kelvin - lo) / (hi - lo), 0.0, 1.0)
    rgb = (colormaps["inferno"](norm)[..., :3] * 255 + 0.5).astype(np.uint8)
    h, w = kelvin.shape
    img = Image.fromarray(rgb).resize((w * UPSCALE, h * UPSCALE), Image.NEAREST)
    bar_h = 28
    canvas = Image.new("RGB", (img.width, img.height + bar_h), (0, 0, 0))
    canvas.paste(img, (0, 0))
    ramp = (colormaps["inferno"](np.linspace(0, 1, img.width - 120))[:, :3] * 255).astype(
        np.uint8)
    canvas.paste(Image.fromarray(np.repeat(ramp[None], 10, axis=0)), (60, img.height + 4))
    draw = ImageDraw.Draw(canvas)
    draw.text((4, img.height + 2), f"{lo:.0f} K", fill=(220, 220, 220))
    draw.text((img.width - 56, img.height + 2), f"{hi:.0f} K+", fill=(220, 220, 220))
    draw.text((60, img.height + 15), f"brightness temperature, 8-14 um, max "
              f"{kelvin.max():.0f} K", fill=(180, 180, 180))
    return canvas


def main(argv=None) -> int:
    from PIL import Image
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(REPO / "docs" / "images"))
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    eye, target = default_view(load_scene("merge"))
    pose = dict(position=tuple(eye), orientation_xyzw=tuple(look_at(eye, target)))
    print(f"camera pose: eye {np.round(eye, 4).tolist()} looking at "
          f"{np.round(target, 4).tolist()}")
    for name, seconds in SCENES.items():
        scene = load_scene(name)
        sim = Simulation(scene)
        suite = SensorSuite(scene, THERMAL_DEFAULTS.replace(**pose),
                            COLOUR_DEFAULTS.replace(**pose))
        period = 1.0 / COLOUR_DEFAULTS.rate_hz
        sim.advance(seconds - FRAMES * period)
        for _ in range(FRAMES):
            sim.advance(period)
            colour = suite.colour_image(Snapshot.of(sim))
        snap = Snapshot.of(sim)
        kelvin = suite.thermal_image(snap)
        Image.fromarray(colour).save(out / f"sensor_colour_{name}.png")
        thermal_picture(kelvin).save(out / f"sensor_thermal_{name}.png")
        gas = kelvin[kelvin < 1400.0]    # leave the wick out of the gas's figure
        probes = ", ".join(f"{r.name} {r.temperature_k:.0f} K / "
                           f"{np.linalg.norm(r.heat_flux_w_m2):.0f} W/m^2"
                           for r in suite.probe_readings(snap))
        print(f"{name} at {seconds:g} s: {len(snap.flame_x)} flame particles; thermal max "
              f"{kelvin.max():.0f} K, gas pixels up to {gas.max():.0f} K; probes: {probes}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
