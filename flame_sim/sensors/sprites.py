"""Pieces of the paper's rendering (5.5) shared by the live colour camera and the offline
renderer (flame_sim/io/render.py): sprite shape, blur, exposure and sRGB transfer."""
from __future__ import annotations

import numpy as np

DEFAULT_BLUR = 0.5        # share of the previous frame kept (paper 5.5: "a fixed ratio")
DEFAULT_EXPOSURE = 1.2
CORE_FRACTION = 0.35      # opaque centre of a sprite, as a fraction of its radius
SPRITE_SCALE = 1.3        # sprite radius over the particle spacing: neighbours overlap
SOLID_RGB = np.array([0.10, 0.10, 0.11])  # linear grey of solids


def sprite_profile(d, core_fraction: float = CORE_FRACTION):
    """Sprite weight at d = distance / radius: 1 inside the core, a smooth (1 - s^2)^2
    fall-off to 0 at the rim (s the position between core and rim)."""
    d = np.asarray(d, dtype=float)
    s = np.clip((d - core_fraction) / (1.0 - core_fraction), 0.0, 1.0)
    return np.where(d <= 1.0, (1.0 - s * s) ** 2, 0.0)


def srgb_to_linear(c):
    c = np.asarray(c, dtype=float)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def linear_to_srgb(c):
    c = np.clip(np.asarray(c, dtype=float), 0.0, 1.0)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1 / 2.4) - 0.055)
