"""Paper 5.5 rendering: the black-body ramp, opacity, sprites, occlusion, motion blur, and a
real run rendered through `flame-sim run --render/--animation`."""
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from flame_sim.sensors.colors import RAMP_MAX_K, RAMP_MIN_K, blackbody_rgb, blackbody_rgb8, opacity
from flame_sim.io.render import Camera, FlameRenderer, sprite_kernel, to_rgb8

REPO = Path(__file__).resolve().parents[1]
SPACING = 0.003


def test_ramp_monotone_and_end_points():
    t = np.arange(RAMP_MIN_K, RAMP_MAX_K + 1.0)
    rgb = blackbody_rgb(t)
    # hotter is never less bright in any channel: red -> orange -> yellow -> white
    assert np.all(np.diff(rgb, axis=0) >= -1e-12)
    assert np.array_equal(blackbody_rgb8(3000.0), [255, 255, 255])  # 3000 K is white
    cool = blackbody_rgb(1000.0)
    assert cool[0] == pytest.approx(1.0) and cool[1] < 0.6 and cool[2] < 0.3  # redder as it cools
    assert blackbody_rgb(RAMP_MIN_K)[2] <= blackbody_rgb(1500.0)[2] <= 1.0
    # outside the ramp it clamps to its end points
    assert np.array_equal(blackbody_rgb(5000.0), blackbody_rgb(RAMP_MAX_K))
    assert np.array_equal(blackbody_rgb(100.0), blackbody_rgb(RAMP_MIN_K))


def test_opacity_proportional_to_temperature():
    t = np.linspace(300.0, 3000.0, 50)
    a = opacity(t, 300.0)
    assert a[0] == 0.0 and a[-1] == 1.0
    assert np.allclose(np.diff(a), np.diff(a)[0])  # linear in T
    assert opacity(200.0) == 0.0 and opacity(4000.0) == 1.0


def test_sprite_has_an_opaque_centre_and_soft_rim():
    k = sprite_kernel(10.0)
    c = k.shape[0] // 2
    assert k[c, c] == 1.0 and k[c, c + 3] == 1.0        # inside the 35 % core
    assert 0.0 < k[c, c + 7] < 1.0                       # falling off
    assert k[c, -1] == 0.0 and k[0, 0] == 0.0            # nothing at or past the rim
    assert np.all(np.diff(k[c, c:]) <= 1e-12)            # decreasing outwards


def _camera():
    return Camera(center_x=0.0, center_z=0.03, metres_per_px=1e-4, width=400, height=600)


def _bright_centroid(img):
    lum = img.astype(float).sum(axis=2)
    assert lum.sum() > 0, "nothing drawn"
    rows, cols = np.mgrid[:img.shape[0], :img.shape[1]]
    return (cols * lum).sum() / lum.sum(), (rows * lum).sum() / lum.sum()


def test_renderer_draws_the_flame_where_the_flame_is():
    rng = np.random.default_rng(0)
    centre = np.array([0.008, 0.0, 0.04])
    flame = centre + rng.normal(0.0, 0.001, size=(200, 3))
    cold = np.array([[-0.01, 0.0, 0.01]] * 50)           # ambient gas: must not be drawn
    xyz = np.concatenate([flame, cold])
    temps = np.concatenate([np.full(200, 1800.0), np.full(50, 300.0)])
    cam = _camera()
    img = to_rgb8(FlameRenderer(cam, SPACING, blur=0.0).render(xyz, temps))
    col, row = _bright_centroid(img)
    exp_col, exp_row, _ = cam.project(flame.mean(axis=0)[None, :])
    assert abs(col - exp_col[0]) < 5 and abs(row - exp_row[0]) < 5  # 0.5 mm
    # the cold gas's place stays black; a flame of 1800 K is orange: red over green over blue
    c_col, c_row, _ = cam.project(cold[:1])
    assert img[int(c_row[0]), int(c_col[0])].sum() == 0
    core = img[int(exp_row[0]), int(exp_col[0])].astype(int)
    assert core[0] >= core[1] >= core[2]


def test_hotter_is_brighter_and_a_solid_in_front_hides_the_flame():
    cam = _camera()
    xyz = np.array([[0.0, 0.0, 0.03]])
    dim = to_rgb8(FlameRenderer(cam, SPACING, blur=0.0).render(xyz, [900.0]))
    hot = to_rgb8(FlameRenderer(cam, SPACING, blur=0.0).render(xyz, [2500.0]))
    assert hot.astype(int).sum() > dim.astype(int).sum() > 0
    wall = np.array([[x, y, z] for x in np.arange(-0.006, 0.0061, 0.002)
                     for z in np.arange(0.024, 0.0361, 0.002) for y in (-0.01, 0.01)])
    front = wall[wall[:, 1] < 0]
    behind = wall[wall[:, 1] > 0]
    hidden = to_rgb8(FlameRenderer(cam, SPACING, blur=0.0).render(xyz, [2500.0], front))
    shown = to_rgb8(FlameRenderer(cam, SPACING, blur=0.0).render(xyz, [2500.0], behind))
    c, r, _ = cam.project(xyz)
    grey = hidden[int(r[0]), int(c[0])].astype(int)
    assert grey.max() - grey.min() < 8 and grey.sum() < 400  # only the grey solid
    assert shown[int(r[0]), int(c[0])].sum() > 500       # the flame, glowing over the solid


def test_motion_blur_blends_the_previous_frame_at_a_fixed_ratio():
    cam = _camera()
    renderer = FlameRenderer(cam, SPACING, blur=0.5)
    first = renderer.render([[0.0, 0.0, 0.03]], [2000.0])
    second = renderer.render(np.zeros((0, 3)), [])
    assert np.allclose(second, 0.5 * first)
    third = renderer.render(np.zeros((0, 3)), [])
    assert np.allclose(third, 0.25 * first)
    with pytest.raises(ValueError):
        FlameRenderer(cam, SPACING, blur=1.0)


def test_cli_render_and_animation_of_a_real_run(tmp_path):
    png, gif = tmp_path / "candle.png", tmp_path / "candle.gif"
    env = dict(os.environ, NUMBA_THREADING_LAYER="workqueue")
    out = subprocess.run([sys.executable, "-m", "flame_sim.cli", "run", "--duration", "0.6",
                          "--render", str(png), "--animation", str(gif), "--json"],
                         cwd=REPO, env=env, capture_output=True, text=True, timeout=240)
    assert out.returncode == 0, out.stderr
    stats = json.loads(out.stdout.strip().splitlines()[-1])
    assert stats["render_frames"] > 2 and stats["flame_particles"] > 0
    img = np.asarray(Image.open(png).convert("RGB"))
    # the flame glows above the wick (the camera looks from the side, z up): bright, warm
    # pixels exist, and their centroid lies above the image's lowest bright pixels
    lum = img.astype(float).sum(axis=2)
    warm = (img[..., 0] > 150) & (img[..., 0] >= img[..., 2])
    assert warm.sum() > 500
    rows = np.nonzero(warm)[0]
    assert rows.mean() < np.nonzero(lum > 30)[0].max()
    with Image.open(gif) as anim:
        assert anim.n_frames >= 3


def test_render_sink_keeps_only_what_the_outputs_need(tmp_path):
    from flame_sim.io.render import RenderSink

    class Small(RenderSink):
        GIF_MAX_FRAMES = 4

    sink = Small(str(tmp_path / "a.png"), str(tmp_path / "a.gif"), SPACING, frame_rate_hz=30)
    rng = np.random.default_rng(1)
    for _ in range(100):  # a long run
        sink.frames.append((rng.normal([0, 0, 0.02], 0.003, (40, 3)), np.full(40, 1600.0),
                            np.zeros((0, 3))))
        sink.seen += 1
    assert len(sink.frames) == 4 * 2 + RenderSink.HISTORY  # 15 fps GIF from 30 Hz frames
    sink.close()
    assert sink.summary()["render_frames"] == 1 + 4
    with Image.open(tmp_path / "a.gif") as anim:
        assert anim.n_frames == 4
    assert np.asarray(Image.open(tmp_path / "a.png")).max() > 100
