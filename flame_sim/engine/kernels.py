"""Smoothing kernels of Müller, Charypar and Gross 2003 (MODEL.md section 1), as scalar njit
functions of the squared distance so that the pass loops inline them.

Each takes h and its precomputed powers' coefficient; `kernel_coefficients(h)` makes them once.
"""
import math

import numpy as np
from numba import njit


def kernel_coefficients(h: float) -> np.ndarray:
    """[poly6, grad poly6, grad spiky, lapl viscosity] normalisation constants for support h."""
    return np.array([
        315.0 / (64.0 * math.pi * h ** 9),
        -945.0 / (32.0 * math.pi * h ** 9),
        -45.0 / (math.pi * h ** 6),
        45.0 / (math.pi * h ** 6),
    ])


@njit(inline="always", cache=True)
def poly6(r2, h2, c_poly6):
    """W_poly6 = 315/(64 pi h^9) (h^2 - r^2)^3 [Müller 2003, eq. 20]; density and colour field."""
    q = h2 - r2
    return c_poly6 * q * q * q


@njit(inline="always", cache=True)
def grad_poly6_factor(r2, h2, c_grad_poly6):
    """grad W_poly6 = -945/(32 pi h^9) (h^2 - r^2)^2 r: the scalar multiplying r."""
    q = h2 - r2
    return c_grad_poly6 * q * q


@njit(inline="always", cache=True)
def grad_spiky_factor(r, h, c_grad_spiky):
    """grad W_spiky = -45/(pi h^6) (h - r)^2 r/|r| [Müller 2003, eq. 21]: the scalar multiplying
    the vector r (so it includes the 1/|r|); caller guarantees r > 0."""
    q = h - r
    return c_grad_spiky * q * q / r


@njit(inline="always", cache=True)
def lapl_viscosity(r, h, c_lapl_visc):
    """lapl W_viscosity = 45/(pi h^6) (h - r) [Müller 2003, eq. 22]; viscosity and diffusions."""
    return c_lapl_visc * (h - r)
