"""Temperature and radiative heat-flux probes (numba, no ROS).

Gas temperature at a point x (SPH interpolation, Monaghan 1992 eq. 2.2, normalised as
Shepard 1968):

    S(x) = sum_j (m / rho_j) W(x - x_j),   T_gas(x) = sum_j (m / rho_j) T_j W(x - x_j) / S(x).

Where the gas thins out (S < 1: the free surface of the simulated cloud, beyond which there is
only unsimulated ambient air) the rest of the unit volume is ambient air:

    T(x) = sum_j (m / rho_j) T_j W + (1 - S) T_amb            if S < 1,
    T(x) = T_gas(x)                                          if S >= 1,

so a probe inside the gas reads the (Shepard-normalised) interpolant and a probe far from any
gas reads T_amb exactly. W is the poly6 kernel of the simulation (support h).

Radiative heat flux at x from the hot gas, optically thin (no self-absorption: valid while
kappa times the flame's width is small, about 0.1 for a candle at the thermal camera's
kappa = 5 /m). Particle j is a grey volume V_j = m / rho_j that emits, net of what it absorbs
from the ambient surroundings, P_j = 4 kappa sigma (T_j^4 - T_amb^4) V_j isotropically
(the emission term of the radiative transfer equation, optically thin limit; Modest 2013,
ch. 10). The flux vector is

    q(x) = sum_j P_j / (4 pi) (x - x_j) / max(|x - x_j|, a_j)^3,   a_j = (3 V_j / (4 pi))^(1/3),

which falls as 1/r^2 far away; within a_j the particle is a uniform emitting sphere (the flux
then grows linearly from 0 at its centre), so a probe inside the gas sees a bounded flux. The
vector points from the flame towards the probe (where the energy goes): a flat sensor with
unit normal n facing the flame reads -q . n W/m^2.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..engine.solids import quaternion_to_matrix
from .thermal import DEFAULT_KAPPA_PER_M, SIGMA


@njit(cache=True, nogil=True)
def interpolate_temperature(points, x, t, volume, h, t_ambient, out_t, out_shepard):
    """out_t[i]: probe temperature at points[i] (module docstring); out_shepard[i]: S."""
    h2 = h * h
    c = 315.0 / (64.0 * math.pi * h ** 9)
    for i in range(points.shape[0]):
        s = 0.0
        st = 0.0
        for j in range(x.shape[0]):
            dx = points[i, 0] - x[j, 0]
            dy = points[i, 1] - x[j, 1]
            dz = points[i, 2] - x[j, 2]
            r2 = dx * dx + dy * dy + dz * dz
            if r2 < h2:
                q = h2 - r2
                w = volume[j] * c * q * q * q
                s += w
                st += w * t[j]
        out_shepard[i] = s
        if s >= 1.0:
            out_t[i] = st / s
        else:
            out_t[i] = st + (1.0 - s) * t_ambient


@njit(cache=True, nogil=True)
def radiative_flux(points, x, t, volume, kappa, t_ambient, out):
    """out[i] (3,): optically thin flux vector [W/m^2] at points[i] (module docstring)."""
    t4 = t_ambient ** 4
    for i in range(points.shape[0]):
        qx = 0.0
        qy = 0.0
        qz = 0.0
        for j in range(x.shape[0]):
            power = 4.0 * kappa * SIGMA * (t[j] ** 4 - t4) * volume[j]
            if power == 0.0:
                continue
            dx = points[i, 0] - x[j, 0]
            dy = points[i, 1] - x[j, 1]
            dz = points[i, 2] - x[j, 2]
            r = math.sqrt(dx * dx + dy * dy + dz * dz)
            a = (3.0 * volume[j] / (4.0 * math.pi)) ** (1.0 / 3.0)
            rr = max(r, a)
            k = power / (4.0 * math.pi * rr * rr * rr)
            qx += k * dx
            qy += k * dy
            qz += k * dz
        out[i, 0] = qx
        out[i, 1] = qy
        out[i, 2] = qz


class Probe:
    """A named point; with `attach_to` its position is in that solid's frame and it moves with
    the solid."""

    def __init__(self, name: str, position, attach_to: str | None = None):
        p = np.asarray(position, dtype=float).reshape(-1)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ValueError(f"probe {name!r}: position must be 3 finite numbers")
        self.name = name
        self.position = p
        self.attach_to = attach_to

    def world_position(self, bodies) -> np.ndarray:
        """Where the probe is now: attached probes follow their solid's pose."""
        if self.attach_to is None:
            return self.position.copy()
        if self.attach_to not in bodies:
            raise ValueError(f"probe {self.name!r}: no solid {self.attach_to!r} to attach to")
        body = bodies[self.attach_to]
        return quaternion_to_matrix(body.orientation) @ self.position + body.position


def read_probes(points, gas_x, gas_t, gas_volume, support_radius_m, t_ambient_k,
                kappa_per_m: float = DEFAULT_KAPPA_PER_M):
    """(temperature [K] (k,), Shepard sum (k,), heat flux [W/m^2] (k, 3)) at points (k, 3)."""
    pts = np.ascontiguousarray(np.asarray(points, dtype=float).reshape(-1, 3))
    x = np.ascontiguousarray(np.asarray(gas_x, dtype=float).reshape(-1, 3))
    t = np.ascontiguousarray(np.asarray(gas_t, dtype=float).reshape(-1))
    vol = np.ascontiguousarray(np.asarray(gas_volume, dtype=float).reshape(-1))
    temp = np.empty(len(pts))
    shepard = np.empty(len(pts))
    flux = np.empty((len(pts), 3))
    interpolate_temperature(pts, x, t, vol, float(support_radius_m), float(t_ambient_k), temp,
                            shepard)
    radiative_flux(pts, x, t, vol, float(kappa_per_m), float(t_ambient_k), flux)
    return temp, shepard, flux
