"""Black-body colour of the flame (paper 5.5, after Nguyen, Fedkiw and Jensen 2002).

Planck's spectrum at T is integrated against the CIE 1931 colour-matching functions (the
multi-lobe Gaussian fit of Wyman, Sloan and Shirley 2013), taken to linear sRGB, and
white-balanced so that 3000 K is white, as in the paper's fig. 4: cooler gas is redder. The hue
is normalised to a maximum channel of 1; brightness and opacity are separate (proportional to
T). A 1 K table makes the per-frame lookup a gather.
"""
from __future__ import annotations

import numpy as np

WHITE_TEMPERATURE_K = 3000.0
RAMP_MIN_K = 300.0
RAMP_MAX_K = 3000.0

_XYZ_TO_LINEAR_SRGB = np.array([[3.2406, -1.5372, -0.4986],
                                [-0.9689, 1.8758, 0.0415],
                                [0.0557, -0.2040, 1.0570]])


def _lobe(lam, mu, s1, s2):
    s = np.where(lam < mu, s1, s2)
    return np.exp(-0.5 * ((lam - mu) / s) ** 2)


def _cie_xyz_bar(lam_nm):
    """CIE 1931 2-degree colour-matching functions (Wyman et al. 2013, multi-lobe fit)."""
    x = (1.056 * _lobe(lam_nm, 599.8, 37.9, 31.0) + 0.362 * _lobe(lam_nm, 442.0, 16.0, 26.7)
         - 0.065 * _lobe(lam_nm, 501.1, 20.4, 26.2))
    y = 0.821 * _lobe(lam_nm, 568.8, 46.9, 40.5) + 0.286 * _lobe(lam_nm, 530.9, 16.3, 31.1)
    z = 1.217 * _lobe(lam_nm, 437.0, 11.8, 36.0) + 0.681 * _lobe(lam_nm, 459.0, 26.0, 13.8)
    return np.stack([x, y, z])


def _planck_linear_rgb(temps_k: np.ndarray) -> np.ndarray:
    lam_nm = np.linspace(380.0, 780.0, 201)
    lam = lam_nm * 1e-9
    c2 = 1.4388e-2  # second radiation constant h c / k_B [m K]
    radiance = 1.0 / (lam[None, :] ** 5 * np.expm1(c2 / (lam[None, :] * temps_k[:, None])))
    xyz = radiance @ _cie_xyz_bar(lam_nm).T
    return xyz @ _XYZ_TO_LINEAR_SRGB.T


def _build_table():
    temps = np.arange(RAMP_MIN_K, RAMP_MAX_K + 1.0)
    rgb = _planck_linear_rgb(temps)
    rgb /= _planck_linear_rgb(np.array([WHITE_TEMPERATURE_K]))[0]  # von Kries: 3000 K = white
    rgb = np.clip(rgb, 0.0, None)
    rgb /= rgb.max(axis=1, keepdims=True)
    srgb = np.clip(np.where(rgb <= 0.0031308, 12.92 * rgb, 1.055 * rgb ** (1 / 2.4) - 0.055),
                   0.0, 1.0)
    # Far below 1000 K the fit's red tail is unreliable: keep every channel non-decreasing in T
    # (a running minimum from the hot end), so cooler gas is never less red.
    return np.minimum.accumulate(srgb[::-1], axis=0)[::-1]


_TABLE = _build_table()


def blackbody_rgb(temperature_k) -> np.ndarray:
    """sRGB colour in [0, 1], shape (..., 3), of black-body gas at T (clamped to 300-3000 K)."""
    t = np.asarray(temperature_k, dtype=float)
    idx = np.clip(np.rint(t - RAMP_MIN_K), 0, len(_TABLE) - 1).astype(np.int64)
    return _TABLE[idx]


def blackbody_rgb8(temperature_k) -> np.ndarray:
    """As blackbody_rgb, in uint8."""
    return (blackbody_rgb(temperature_k) * 255.0 + 0.5).astype(np.uint8)


def opacity(temperature_k, t_ambient_k: float = 300.0) -> np.ndarray:
    """Opacity proportional to temperature (paper 5.5), 0 at T_amb and 1 at 3000 K."""
    t = np.asarray(temperature_k, dtype=float)
    return np.clip((t - t_ambient_k) / (RAMP_MAX_K - t_ambient_k), 0.0, 1.0)
