"""Solid particles (paper 5.3): rigid, named sets of particles built from a shape.

Solids take part in every interaction but are never integrated: their x, v, T and F stay as
set. A hot, fuelled solid is a burning source; a cold solid driven by a pose (or a scripted
path) pushes the flame (one-way coupling).
"""
from __future__ import annotations

import math

import numpy as np

SHAPES = ("box", "plate", "sphere", "cylinder")


def quaternion_to_matrix(q_xyzw) -> np.ndarray:
    """Rotation matrix of a unit quaternion (x, y, z, w), normalised here."""
    x, y, z, w = (float(c) for c in q_xyzw)
    s = math.sqrt(x * x + y * y + z * z + w * w)
    if not math.isfinite(s) or s < 1e-9:
        raise ValueError("orientation: quaternion must be finite and non-zero")
    x, y, z, w = x / s, y / s, z / s, w / s
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def _lattice(half_extent: np.ndarray, spacing: float) -> np.ndarray:
    """Cubic lattice points within [-half, half] per axis, one of them at the origin, so that a
    shape thinner than the spacing still gets its centre line."""
    axes = []
    for half in half_extent:
        k = int(math.floor(half / spacing + 1e-9))
        axes.append(np.arange(-k, k + 1) * spacing)
    g = np.meshgrid(*axes, indexing="ij")
    return np.stack([a.ravel() for a in g], axis=1)


def shape_points(shape: str, size, spacing: float, hollow: bool = True) -> np.ndarray:
    """Particle positions of a shape in its own frame (centred at the origin, axis z).

    box: size [lx, ly, lz]; plate: [lx, ly, thickness]; sphere: [radius];
    cylinder: [radius, height]. A hollow solid keeps a shell two particles thick: the gas only
    feels the surface, and the inside would only cost neighbour searches.
    """
    size = np.asarray(size, dtype=float)
    shell = 2.0 * spacing
    if shape in ("box", "plate"):
        half = size[:3] / 2.0
        pts = _lattice(half, spacing)
        inner = np.all(np.abs(pts) < (half - shell + 1e-12), axis=1)
    elif shape == "sphere":
        radius = size[0]
        pts = _lattice(np.full(3, radius), spacing)
        dist = np.linalg.norm(pts, axis=1)
        pts = pts[dist <= radius + 1e-12]
        inner = np.linalg.norm(pts, axis=1) < radius - shell
    elif shape == "cylinder":
        radius, height = size[0], size[1]
        pts = _lattice(np.array([radius, radius, height / 2.0]), spacing)
        rad = np.hypot(pts[:, 0], pts[:, 1])
        pts = pts[rad <= radius + 1e-12]
        rad = np.hypot(pts[:, 0], pts[:, 1])
        inner = (rad < radius - shell) & (np.abs(pts[:, 2]) < height / 2.0 - shell)
    else:
        raise ValueError(f"shape: must be one of {SHAPES}, got {shape!r}")
    if hollow:
        pts = pts[~inner]
    return np.ascontiguousarray(pts)


def lattice_body(spec, spacing: float, earlier_world: np.ndarray) -> np.ndarray:
    """A scene solid's particles (its own frame) by shape_points: the paper model's sampling,
    which leaves touching bodies as they are (`earlier_world` is not read)."""
    return shape_points(spec.shape, spec.size, spacing, spec.hollow)


def posed_points(local: np.ndarray, position, orientation_xyzw) -> np.ndarray:
    """World positions of a rigid set: R(q) local + position."""
    rot = quaternion_to_matrix(orientation_xyzw)
    return local @ rot.T + np.asarray(position, dtype=float)


def rigid_velocities(local: np.ndarray, orientation_xyzw, linear, angular) -> np.ndarray:
    """v = v_lin + omega x (R local): the velocity each solid particle has for one-way coupling."""
    arm = local @ quaternion_to_matrix(orientation_xyzw).T
    return np.asarray(linear, dtype=float) + np.cross(np.asarray(angular, dtype=float), arm)


def angular_velocity(q_from, q_to, dt: float) -> np.ndarray:
    """The constant angular velocity (world frame) that turns q_from into q_to in dt."""
    r = quaternion_to_matrix(q_to) @ quaternion_to_matrix(q_from).T
    cos_angle = max(-1.0, min(1.0, (np.trace(r) - 1.0) / 2.0))
    angle = math.acos(cos_angle)
    if angle < 1e-9 or dt <= 0:
        return np.zeros(3)
    axis = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    norm = np.linalg.norm(axis)
    if norm < 1e-12:
        return np.zeros(3)
    return axis / norm * angle / dt


def _cell_keys(cells: np.ndarray) -> np.ndarray:
    """A hash of integer cells; collisions only cost extra distance checks."""
    c = cells.astype(np.int64)
    return (c[:, 0] * 73856093) ^ (c[:, 1] * 19349663) ^ (c[:, 2] * 83492791)


def far_from(points: np.ndarray, obstacles: np.ndarray, distance: float) -> np.ndarray:
    """Mask of the points farther than `distance` from every obstacle point, in O(N log N):
    obstacles are sorted by the hash of their cell (cells of that size), so each point checks
    only the obstacles of its 27 cells (issue 9: was an O(N_gas x N_solid) distance matrix)."""
    keep = np.ones(len(points), dtype=bool)
    if len(points) == 0 or len(obstacles) == 0:
        return keep
    with np.errstate(over="ignore"):
        okeys = _cell_keys(np.floor(obstacles / distance))
    order = np.argsort(okeys, kind="stable")
    sorted_keys = okeys[order]
    sorted_obs = obstacles[order]
    pcells = np.floor(points / distance).astype(np.int64)
    d2 = distance * distance
    for dz in (-1, 0, 1):
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                idx = np.flatnonzero(keep)
                if len(idx) == 0:
                    return keep
                with np.errstate(over="ignore"):
                    k = _cell_keys(pcells[idx] + np.array([dx, dy, dz]))
                first = np.searchsorted(sorted_keys, k, "left")
                last = np.searchsorted(sorted_keys, k, "right")
                for t in range(int((last - first).max(initial=0))):
                    has = first + t < last
                    sel = idx[has]
                    other = sorted_obs[(first + t)[has]]
                    near = ((points[sel] - other) ** 2).sum(1) <= d2
                    keep[sel[near]] = False
    return keep
