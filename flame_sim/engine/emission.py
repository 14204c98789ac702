"""The physical model's burning source: fuel vapour leaves a burning solid as gas of its own
(a Stefan outflow), at the mass rate its scene sets (heat_release_w / heat of combustion).

A wick does not mix its vapour into the air that passes it: the vapour it evaporates fills
the space next to it and pushes the air away, and the air meets it only by diffusion, at the
flame sheet (Burke and Schumann 1928; Spalding's Stefan flow, Turns, "An Introduction to
Combustion", ch. 3 and 10). Mixing the source's fuel into the gas particles next to it makes a
lean premixture that burns at the wick instead (measured: a 1 cm ball). So each source emits
particles of pure fuel vapour (F = 1, Y = 0, at the source's temperature), one particle mass
at a time, at the site on its surface with the most room; the emitted mass is the set rate
exactly, with any wait for room carried over (`Sources.owed`).

Sites are one spacing outside each surface particle of the source, along the outward normal
of the solid's own particles (the direction away from its neighbours), never nearer than 0.9
spacings to any solid particle, and never inside the source's own shape (`emission_sites`):
a hollow solid's inner surface has normals into its cavity, and vapour emitted there was
trapped, compressed, and held every step to the acoustic limit (the 1 mm candle).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .particles import GAS
from .surface_sampling import depth_below_surface

# A site takes a new particle only if the nearest gas particle is at least this many spacings
# away (resampling's near-duplicate distance is 0.6): less would spike the density.
MIN_CLEARANCE = 0.75


def outward_normals(local: np.ndarray, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Per particle of a rigid set (its own frame): the unit direction away from its neighbours
    within 2 spacings, and whether it is on the surface (the neighbours' pull is lopsided;
    inside a solid it cancels by symmetry)."""
    diff = local[:, None, :] - local[None, :, :]
    dist = np.linalg.norm(diff, axis=2)
    near = (dist > 0) & (dist < 2.0 * spacing + 1e-12)
    push = (diff * near[:, :, None]).sum(axis=1)
    size = np.linalg.norm(push, axis=1)
    surface = size > 0.5 * spacing
    normal = np.zeros_like(push)
    normal[surface] = push[surface] / size[surface, None]
    return normal, surface


def emission_sites(local: np.ndarray, spacing: float, all_solids_world: np.ndarray,
                   to_world, shape: str, size) -> np.ndarray:
    """The source's emission sites in its own frame: one spacing out along each surface
    particle's outward normal, kept where no solid particle (of any solid, at the set-up
    poses; `to_world` maps the source's frame to the world) is nearer than 0.9 spacings and
    the point is outside the source's own shape (`shape`, `size`: a hollow solid's cavity
    is inside)."""
    normal, surface = outward_normals(local, spacing)
    sites = local[surface] + spacing * normal[surface]
    sites = sites[depth_below_surface(shape, size, sites) <= 0.0]
    if len(sites) == 0:
        return sites
    world = to_world(sites)
    d2 = ((world[:, None, :] - all_solids_world[None, :, :]) ** 2).sum(axis=2)
    return np.ascontiguousarray(sites[d2.min(axis=1) >= (0.9 * spacing) ** 2])


@njit(cache=True)
def emit_fuel_vapour(f, n, capacity, room, sources, mass, spacing, t_amb, dt):
    """Adds the particles of pure fuel vapour the sources owe after dt (physical model).
    Per source: owed += rate dt; while a particle mass is owed, a new gas particle (F = 1,
    Y = 0, the source's temperature and site velocity) at the site whose nearest gas particle
    is farthest, if that is at least MIN_CLEARANCE spacings; otherwise the debt waits for the
    next step. At most `room` particles (what the particle budget has left): while the budget
    binds the debt waits too, up to one particle per site (a source cannot hold more vapour
    than it can release at once; the rest is refused and counted). Returns (new n, fuel
    emitted [kg], enthalpy emitted / (m c_p) [K] above T_amb, fuel refused [kg]); stops at
    capacity (the caller grows the arrays; the debt is kept)."""
    emitted = 0.0
    enthalpy = 0.0
    refused = 0.0
    need2 = (MIN_CLEARANCE * spacing) ** 2
    n_sites = sources.site_x.shape[0]
    for k in range(sources.rate.shape[0]):
        if sources.rate[k] <= 0.0:
            continue
        sources.owed[k] += sources.rate[k] * dt
        most = mass * max(1, sources.sites[k])
        if sources.owed[k] > most:  # the budget held it back: refuse what no site can take
            refused += sources.owed[k] - most
            sources.owed[k] = most
        if sources.owed[k] < mass or n >= capacity or room <= 0:
            continue
        # the gas that can crowd this source's sites (within a spacing of its bounding sphere)
        reach2 = (sources.radius[k] + spacing) ** 2
        near = np.empty(n + 64, dtype=np.int64)
        count = 0
        for j in range(n):
            if f.solid[j] != GAS:
                continue
            dx = f.x[j, 0] - sources.centre[k, 0]
            dy = f.x[j, 1] - sources.centre[k, 1]
            dz = f.x[j, 2] - sources.centre[k, 2]
            if dx * dx + dy * dy + dz * dz <= reach2:
                near[count] = j
                count += 1
        while sources.owed[k] >= mass and n < capacity and room > 0:
            best = -1
            best_d2 = -1.0
            for s in range(n_sites):
                if sources.site_source[s] != k:
                    continue
                nearest = 1e300
                for q in range(count):
                    j = near[q]
                    ex = f.x[j, 0] - sources.site_x[s, 0]
                    ey = f.x[j, 1] - sources.site_x[s, 1]
                    ez = f.x[j, 2] - sources.site_x[s, 2]
                    nearest = min(nearest, ex * ex + ey * ey + ez * ez)
                if nearest > best_d2:
                    best_d2 = nearest
                    best = s
            if best < 0 or best_d2 < need2:
                break  # no room yet: the vapour waits (the debt stays owed)
            for a in range(3):
                f.x[n, a] = sources.site_x[best, a]
                f.v[n, a] = sources.site_v[best, a]
            f.T[n] = sources.temperature[k]
            f.F[n] = 1.0
            f.Y[n] = 0.0
            f.solid[n] = GAS
            f.delete[n] = 0
            f.rho[n] = 0.0
            if count < near.shape[0]:
                near[count] = n  # the new particle crowds the next one's sites too
                count += 1
            n += 1
            room -= 1
            sources.owed[k] -= mass
            emitted += mass
            enthalpy += sources.temperature[k] - t_amb
    return n, emitted, enthalpy, refused
