"""Offline flame renderer after paper 5.5 (numpy only; Pillow writes the files).

Only flame particles are drawn, as point sprites with an opaque centre: colour from the
black-body ramp (flame_sim.sensors.colors, 3000 K white), opacity proportional to temperature.
Sprites
are emissive and composited additively in linear light over a black background, then tone
mapped (1 - exp(-E)) so dense, hot cores saturate towards white. Solid particles are drawn as
opaque grey discs that hide the flame behind them. Motion blur blends the previous output
frame into the current one at a fixed ratio.

The camera is orthographic and looks from -y towards +y (a side view, z up, x to the right),
fitted once to the flame of all frames so an animation does not jump.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from ..sensors.colors import blackbody_rgb, opacity
# the sprite, blur, exposure and sRGB pieces are shared with the live colour camera
from ..sensors.sprites import (CORE_FRACTION, DEFAULT_BLUR, DEFAULT_EXPOSURE,  # noqa: F401
                               SOLID_RGB, SPRITE_SCALE, linear_to_srgb, sprite_profile,
                               srgb_to_linear)


def sprite_kernel(radius_px: float, core_fraction: float = CORE_FRACTION) -> np.ndarray:
    """A square sprite of sprite_profile: 1 inside the core, 0 beyond the radius."""
    r = max(1, int(np.ceil(radius_px)))
    yy, xx = np.mgrid[-r:r + 1, -r:r + 1]
    return sprite_profile(np.hypot(xx, yy) / max(radius_px, 1e-9), core_fraction)


@dataclass
class Camera:
    """Orthographic side view: image column = x, row = -z, depth = y (nearer is smaller)."""
    center_x: float
    center_z: float
    metres_per_px: float
    width: int
    height: int

    @classmethod
    def fit(cls, points: np.ndarray, width: int = 540, height: int = 720,
            margin_m: float = 0.01, min_extent_m: float = 0.03) -> "Camera":
        """Frame the points (x, z) with a margin, keeping the image's aspect ratio."""
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        if len(pts) == 0:
            pts = np.zeros((1, 3))
        lo = np.percentile(pts, 0.5, axis=0)
        hi = np.percentile(pts, 99.5, axis=0)
        ex = max(hi[0] - lo[0] + 2 * margin_m, min_extent_m * width / height)
        ez = max(hi[2] - lo[2] + 2 * margin_m, min_extent_m)
        scale = max(ex / width, ez / height)
        return cls(float((lo[0] + hi[0]) / 2), float((lo[2] + hi[2]) / 2), float(scale),
                   int(width), int(height))

    def project(self, xyz: np.ndarray):
        """Pixel coordinates (col, row) as floats, and depth (y) of world points."""
        xyz = np.asarray(xyz, dtype=float).reshape(-1, 3)
        col = (xyz[:, 0] - self.center_x) / self.metres_per_px + self.width / 2.0
        row = (self.center_z - xyz[:, 2]) / self.metres_per_px + self.height / 2.0
        return col, row, xyz[:, 1]


def _splat(col, row, weights, width, height, pad):
    """Bilinear splat of weighted points into (channels, height + 2 pad, width + 2 pad)."""
    hp, wp = height + 2 * pad, width + 2 * pad
    out = np.zeros((weights.shape[1], hp * wp))
    c0 = np.floor(col).astype(np.int64)
    r0 = np.floor(row).astype(np.int64)
    fc = col - c0
    fr = row - r0
    c0 += pad
    r0 += pad
    for dr, dc, w in ((0, 0, (1 - fr) * (1 - fc)), (0, 1, (1 - fr) * fc),
                      (1, 0, fr * (1 - fc)), (1, 1, fr * fc)):
        rr, cc = r0 + dr, c0 + dc
        ok = (rr >= 0) & (rr < hp) & (cc >= 0) & (cc < wp)
        idx = rr[ok] * wp + cc[ok]
        for ch in range(weights.shape[1]):
            out[ch] += np.bincount(idx, weights=weights[ok, ch] * w[ok], minlength=hp * wp)
    return out.reshape(weights.shape[1], hp, wp)


def _convolve(img: np.ndarray, kernel: np.ndarray) -> np.ndarray:
    """Same-size 2D convolution of each channel with the sprite (FFT; the pad absorbs wrap)."""
    _, h, w = img.shape
    kh, kw = kernel.shape
    k = np.zeros((h, w))
    k[:kh, :kw] = kernel
    k = np.roll(k, (-(kh // 2), -(kw // 2)), axis=(0, 1))
    fk = np.fft.rfft2(k)
    return np.fft.irfft2(np.fft.rfft2(img, axes=(1, 2)) * fk, s=(h, w), axes=(1, 2))


class FlameRenderer:
    """Renders frames one after the other (motion blur carries state between them)."""

    def __init__(self, camera: Camera, particle_spacing_m: float, t_ambient_k: float = 300.0,
                 blur: float = DEFAULT_BLUR, exposure: float = DEFAULT_EXPOSURE):
        if not 0.0 <= blur < 1.0:
            raise ValueError(f"blur: must be in [0, 1), got {blur}")
        self.camera = camera
        self.t_ambient_k = t_ambient_k
        self.blur = blur
        self.exposure = exposure
        self.radius_px = SPRITE_SCALE * particle_spacing_m / camera.metres_per_px
        self.kernel = sprite_kernel(self.radius_px)
        self.solid_radius_px = 0.8 * particle_spacing_m / camera.metres_per_px
        self.pad = self.kernel.shape[0] // 2 + 2
        self.previous = None
        self._solid_cache = (None, None)

    def _solid_layer(self, solids_xyz):
        """Per-pixel nearest solid depth (inf where none) and its grey shade, cached while the
        solids do not move."""
        cam = self.camera
        key, cached = self._solid_cache
        if key is not None and len(key) == len(solids_xyz) and np.array_equal(key, solids_xyz):
            return cached
        depth = np.full(cam.height * cam.width, np.inf)
        if len(solids_xyz):
            col, row, y = cam.project(solids_xyz)
            r = max(1, int(np.ceil(self.solid_radius_px)))
            dy, dx = np.mgrid[-r:r + 1, -r:r + 1]
            disc = np.hypot(dx, dy) <= max(self.solid_radius_px, 0.75)
            dx, dy = dx[disc], dy[disc]
            cc = np.rint(col).astype(np.int64)[:, None] + dx[None, :]
            rr = np.rint(row).astype(np.int64)[:, None] + dy[None, :]
            ok = (cc >= 0) & (cc < cam.width) & (rr >= 0) & (rr < cam.height)
            dd = np.broadcast_to(y[:, None], cc.shape)
            np.minimum.at(depth, (rr * cam.width + cc)[ok], dd[ok])
        depth = depth.reshape(cam.height, cam.width)
        # a flat silhouette: shading each particle's disc would show the lattice as balls
        shade = np.where(np.isfinite(depth), 1.0, 0.0)
        self._solid_cache = (np.array(solids_xyz, copy=True), (depth, shade))
        return depth, shade

    def render(self, flame_xyz, flame_t, solids_xyz=None) -> np.ndarray:
        """One frame: linear RGB in [0, 1], shape (height, width, 3), motion-blurred."""
        cam = self.camera
        flame_xyz = np.asarray(flame_xyz, dtype=float).reshape(-1, 3)
        flame_t = np.asarray(flame_t, dtype=float).reshape(-1)
        solids_xyz = np.zeros((0, 3)) if solids_xyz is None else np.asarray(solids_xyz, float)
        depth, shade = self._solid_layer(solids_xyz.reshape(-1, 3))
        col, row, y = cam.project(flame_xyz)
        # a flame particle hidden behind a solid at its centre pixel is not drawn
        ci = np.clip(np.rint(col).astype(np.int64), 0, cam.width - 1)
        ri = np.clip(np.rint(row).astype(np.int64), 0, cam.height - 1)
        visible = y < depth[ri, ci]
        weights = srgb_to_linear(blackbody_rgb(flame_t)) * opacity(flame_t, self.t_ambient_k)[
            :, None]
        weights = weights[visible]
        grid = _splat(col[visible], row[visible], weights, cam.width, cam.height, self.pad)
        light = _convolve(grid, self.kernel)[:, self.pad:-self.pad, self.pad:-self.pad]
        emitted = 1.0 - np.exp(-self.exposure * np.clip(light, 0.0, None)).transpose(1, 2, 0)
        hit = np.isfinite(depth)
        base = np.zeros_like(emitted)
        base[hit] = SOLID_RGB * shade[hit, None]
        frame = np.clip(base + emitted, 0.0, 1.0)
        if self.previous is not None and self.blur > 0.0:
            frame = (1.0 - self.blur) * frame + self.blur * self.previous
        self.previous = frame
        return frame


def to_rgb8(frame_linear: np.ndarray) -> np.ndarray:
    return (linear_to_srgb(frame_linear) * 255.0 + 0.5).astype(np.uint8)


def save_png(rgb8: np.ndarray, path: str):
    from PIL import Image
    Image.fromarray(rgb8, "RGB").save(path)


def save_gif(frames_rgb8, path: str, fps: float):
    from PIL import Image
    images = [Image.fromarray(f, "RGB") for f in frames_rgb8]
    if not images:
        raise ValueError("animation: no frames to write")
    images[0].save(path, save_all=True, append_images=images[1:],
                   duration=max(20, int(round(1000.0 / fps))), loop=0, optimize=False)


def _framing_points(frames) -> np.ndarray:
    """What the camera frames: the flame of every frame, and the solid particles just below
    and beside it (the wick and the candle body, not all of a large burner plate)."""
    flame = [f[0] for f in frames if len(f[0])]
    if not flame:
        solids = [f[2] for f in frames if len(f[2])]
        return solids[-1] if solids else np.zeros((1, 3))
    pts = np.concatenate(flame)
    lo = np.percentile(pts, 0.5, axis=0)
    hi = np.percentile(pts, 99.5, axis=0)
    solids = np.asarray(frames[-1][2]).reshape(-1, 3)
    near = ((solids[:, 0] > lo[0] - 0.005) & (solids[:, 0] < hi[0] + 0.005)
            & (solids[:, 2] > lo[2] - 0.015) & (solids[:, 2] < hi[2]))
    return np.concatenate([pts, solids[near]])


def render_frames(frames, particle_spacing_m: float, t_ambient_k: float = 300.0,
                  width: int = 540, height: int = 720, blur: float = DEFAULT_BLUR,
                  camera: Camera | None = None):
    """Render a sequence of (flame_xyz, flame_T, solids_xyz) with one fitted camera; yields
    uint8 sRGB images."""
    frames = list(frames)
    if camera is None:
        # the margin holds a whole sprite beyond the outermost particle
        camera = Camera.fit(_framing_points(frames), width, height,
                            margin_m=max(0.01, 1.5 * SPRITE_SCALE * particle_spacing_m))
    renderer = FlameRenderer(camera, particle_spacing_m, t_ambient_k, blur)
    for xyz, temps, solids in frames:
        yield to_rgb8(renderer.render(xyz, temps, solids))


class RenderSink:
    """`flame-sim run --render FILE.png [--animation FILE.gif]`: keeps the frames it needs and
    renders them on close (the camera is fitted to the whole run)."""

    HISTORY = 12          # frames before the last that still show through the motion blur
    GIF_FPS = 15.0
    GIF_MAX_FRAMES = 150

    def __init__(self, png_path: str | None, gif_path: str | None, particle_spacing_m: float,
                 t_ambient_k: float = 300.0, frame_rate_hz: float = 30.0):
        import os
        for path, suffixes in ((png_path, (".png",)), (gif_path, (".gif",))):
            # refuse now, not after the whole run
            if path is None:
                continue
            if not str(path).lower().endswith(suffixes):
                raise ValueError(f"render: {path!r} must end in {suffixes[0]}")
            parent = os.path.dirname(os.path.abspath(path))
            if not os.path.isdir(parent):
                raise ValueError(f"render: directory {parent!r} does not exist")
        self.png_path = png_path
        self.gif_path = gif_path
        self.spacing = particle_spacing_m
        self.t_ambient_k = t_ambient_k
        self.frame_rate_hz = frame_rate_hz
        self.gif_step = max(1, int(round(frame_rate_hz / self.GIF_FPS)))
        # only what the output needs: the frames of the GIF's last GIF_MAX_FRAMES (the end of
        # a long run) and, before them, enough for the motion blur to have settled
        keep = self.GIF_MAX_FRAMES * self.gif_step if gif_path else 1
        self.frames = deque(maxlen=keep + self.HISTORY)
        self.render_wall_s = 0.0
        self.frames_written = 0
        self.seen = 0
        self.closed = False

    @classmethod
    def for_sim(cls, sim, png_path, gif_path=None):
        p = sim.params
        return cls(png_path, gif_path, p.particle_spacing_m, p.ambient_temperature_k,
                   sim.scene.frame_rate_hz)

    def on_frame(self, sim):
        xyz, temps, _ = sim.flame_particles()
        n = sim.n
        solid_rows = sim.fields.solid[:n] >= 0
        solids = sim.fields.x[:n][solid_rows].astype(float)
        self.frames.append((xyz, temps, solids))
        self.seen += 1

    def close(self):
        if self.closed:
            return
        self.closed = True
        import time
        t0 = time.perf_counter()
        frames = list(self.frames)
        if not frames:
            return
        step = self.gif_step
        keep = set(range(len(frames) - 1, -1, -step))
        if len(keep) > self.GIF_MAX_FRAMES:
            keep = set(sorted(keep)[-self.GIF_MAX_FRAMES:])
        if self.seen > len(frames):
            # the run's start was dropped: the first HISTORY frames only warm the blur up
            keep = {i for i in keep if i >= min(self.HISTORY, len(frames) - 1)}
        gif = []
        last = None
        images = render_frames(frames, self.spacing, self.t_ambient_k)
        for i, img in enumerate(images):
            if self.gif_path and i in keep:
                gif.append(img)
            last = img
        if self.png_path:
            save_png(last, self.png_path)
            self.frames_written += 1
        if self.gif_path:
            save_gif(gif, self.gif_path, self.frame_rate_hz / step)
            self.frames_written += len(gif)
        self.render_wall_s = time.perf_counter() - t0

    def summary(self) -> dict:
        return {"render_frames": self.frames_written, "render_wall_s": self.render_wall_s}
