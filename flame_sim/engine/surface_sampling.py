"""Solid particles on a shape's true surface (the physical model's sampling; issue 8).

The first version's sampling (`solids.shape_points`) takes the points of a cubic lattice
centred on the shape that fall inside it. Its outer layer then lies up to a spacing inside
the true surface, by an amount that changes with the spacing: the candle's 6 mm wick is
4 mm of particles tall at 2 mm, 5.8 mm at 1.45 mm, 5 mm at 1.25 mm. The flame's source, and
the slot between the wick and the wax, changed with the resolution, and at 1.25 mm gas
trapped in that slot held every step to the acoustic limit (a fifth of the step the flow
needs). Here the outer layer lies on the surface at every spacing:
- a box (or plate) has its layers from face to face, the spacing along each axis
  length / round(length / d) (within a third of d);
- a cylinder has its z layers so, and in each layer concentric rings out to the radius
  (radius / round(radius / d) apart, each with round(2 pi r / d) points), and the axis;
- a sphere has concentric shells out to the radius, each with round(4 pi r^2 / d^2) points
  on a Fibonacci spiral, and the centre.
A side shorter than half a spacing gets one layer, at the centre (a plate thinner than the
spacing still exists). Hollow keeps the points within two spacings of the surface, as the
lattice does. The paper model keeps the lattice, so its numbers are unchanged.
"""
from __future__ import annotations

import math

import numpy as np

from .solids import far_from, posed_points

# hollow solids keep this many spacings below the surface: the support radius h = 2 d, so gas
# outside never reaches a removed point (as solids.shape_points)
SHELL_SPACINGS = 2.0
# two bodies' particles closer than this many spacings are one surface (bodies that touch, as
# the merge's two wicks): the later body's particle is dropped
SHARED_SURFACE_SPACINGS = 0.5


def _layers(length: float, spacing: float) -> np.ndarray:
    """Coordinates from -length/2 to +length/2 about a spacing apart, both ends included;
    one coordinate (0) when the length is under half a spacing."""
    intervals = int(round(length / spacing))
    if intervals == 0:
        return np.zeros(1)
    return np.linspace(-length / 2.0, length / 2.0, intervals + 1)


def _disc(radius: float, spacing: float) -> np.ndarray:
    """(x, y) of the axis point and the rings out to `radius` (module docstring)."""
    rings = int(round(radius / spacing))
    points = [np.zeros((1, 2))]
    for k in range(1, rings + 1):
        r = radius * k / rings
        count = max(1, int(round(2.0 * math.pi * r / spacing)))
        angle = 2.0 * math.pi * np.arange(count) / count
        points.append(np.column_stack([r * np.cos(angle), r * np.sin(angle)]))
    return np.concatenate(points)


def _ball(radius: float, spacing: float) -> np.ndarray:
    """The centre and Fibonacci-spiral shells out to `radius` (module docstring)."""
    shells = int(round(radius / spacing))
    points = [np.zeros((1, 3))]
    golden = math.pi * (3.0 - math.sqrt(5.0))
    for k in range(1, shells + 1):
        r = radius * k / shells
        count = max(1, int(round(4.0 * math.pi * r * r / (spacing * spacing))))
        j = np.arange(count) + 0.5
        z = 1.0 - 2.0 * j / count
        ring = np.sqrt(np.maximum(1.0 - z * z, 0.0))
        phi = golden * j
        points.append(r * np.column_stack([ring * np.cos(phi), ring * np.sin(phi), z]))
    return np.concatenate(points)


def depth_below_surface(shape: str, size, points: np.ndarray) -> np.ndarray:
    """How far inside the shape (its own frame, centred, axis z) each point lies; negative
    outside. For a box, the distance to the nearest face plane; for a cylinder, to the side
    or the nearer end."""
    size = np.asarray(size, dtype=float)
    p = np.asarray(points, dtype=float)
    if shape in ("box", "plate"):
        return np.min(size[:3] / 2.0 - np.abs(p), axis=1)
    if shape == "sphere":
        return size[0] - np.linalg.norm(p, axis=1)
    if shape == "cylinder":
        side = size[0] - np.hypot(p[:, 0], p[:, 1])
        ends = size[1] / 2.0 - np.abs(p[:, 2])
        return np.minimum(side, ends)
    raise ValueError(f"shape: unknown shape {shape!r}")


def surface_points(shape: str, size, spacing: float, hollow: bool = True) -> np.ndarray:
    """Particle positions of a shape in its own frame (centred, axis z), with the outer layer
    on the true surface (module docstring). Sizes as solids.shape_points."""
    size = np.asarray(size, dtype=float)
    if shape in ("box", "plate"):
        axes = [_layers(length, spacing) for length in size[:3]]
        grid = np.meshgrid(*axes, indexing="ij")
        pts = np.stack([a.ravel() for a in grid], axis=1)
    elif shape == "cylinder":
        disc = _disc(size[0], spacing)
        pts = np.concatenate([np.column_stack([disc, np.full(len(disc), z)])
                              for z in _layers(size[1], spacing)])
    elif shape == "sphere":
        pts = _ball(size[0], spacing)
    else:
        raise ValueError(f"shape: unknown shape {shape!r}")
    if hollow:
        pts = pts[depth_below_surface(shape, size, pts) <= SHELL_SPACINGS * spacing + 1e-12]
    return np.ascontiguousarray(pts)


def surface_body(spec, spacing: float, earlier_world: np.ndarray) -> np.ndarray:
    """A scene solid's particles (its own frame) by surface_points, less those that share a
    surface with an earlier body (within SHARED_SURFACE_SPACINGS of one of its particles,
    `earlier_world`): two touching wicks then have one layer where they touch, not two
    coincident ones. A body that would lose every particle keeps them all."""
    local = surface_points(spec.shape, spec.size, spacing, spec.hollow)
    if len(earlier_world) and len(local):
        world = posed_points(local, spec.position, spec.orientation_xyzw)
        keep = far_from(world, earlier_world, SHARED_SURFACE_SPACINGS * spacing)
        if keep.any():
            local = np.ascontiguousarray(local[keep])
    return local
