"""Posed pinhole camera shared by the thermal and the colour camera (numpy + numba, no ROS).

Conventions (REP 103 / REP 105, as ROS camera drivers use them):
- the pose (position, orientation xyzw) is that of the camera's *body* frame in the world:
  x forward (the viewing direction), y left, z up;
- images live in the *optical* frame: z forward, x right, y down; pixel (u, v) = (column,
  row) with the centre of pixel (0, 0) at (0, 0), so the principal point of a centred camera is
  ((width - 1)/2, (height - 1)/2);
- square pixels, no distortion: K = [[f, 0, cx], [0, f, cy], [0, 0, 1]] with
  f = (width / 2) / tan(hfov / 2), P = [K | 0], D = 0 ('plumb_bob'), R = I, as a
  sensor_msgs/CameraInfo of a monocular camera carries them.

Solids are ray-cast analytically (their YAML shapes, posed): `solid_hits` gives every pixel the
distance to the first solid surface along its ray and that solid's temperature.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..engine.solids import quaternion_to_matrix

MAX_PIXELS_PER_SIDE = 4096
MIN_FOV_DEG, MAX_FOV_DEG = 1.0, 170.0
MAX_DISTANCE_M = 1e4
# optical axes (x right, y down, z forward) in the body frame (x forward, y left, z up)
BODY_FROM_OPTICAL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
SHAPE_CODES = {"box": 0, "plate": 0, "sphere": 1, "cylinder": 2}


def matrix_to_quaternion(r) -> np.ndarray:
    """Unit quaternion (x, y, z, w) of a rotation matrix (Shepperd's method)."""
    r = np.asarray(r, dtype=float)
    tr = np.trace(r)
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = [(r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s, s / 4]
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        q = [s / 4, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s, (r[2, 1] - r[1, 2]) / s]
    elif r[1, 1] > r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2])
        q = [(r[0, 1] + r[1, 0]) / s, s / 4, (r[1, 2] + r[2, 1]) / s, (r[0, 2] - r[2, 0]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1])
        q = [(r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, s / 4, (r[1, 0] - r[0, 1]) / s]
    q = np.array(q)
    return q / np.linalg.norm(q)


def look_at(eye, target, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """Orientation xyzw of a camera body at `eye` whose x axis points at `target`."""
    eye = np.asarray(eye, dtype=float)
    forward = np.asarray(target, dtype=float) - eye
    if np.linalg.norm(forward) < 1e-9:
        raise ValueError("look_at: eye and target coincide")
    forward /= np.linalg.norm(forward)
    left = np.cross(np.asarray(up, dtype=float), forward)
    if np.linalg.norm(left) < 1e-9:  # looking straight up or down: any left will do
        left = np.cross([0.0, 1.0, 0.0] if abs(forward[1]) < 0.9 else [1.0, 0.0, 0.0], forward)
    left /= np.linalg.norm(left)
    return matrix_to_quaternion(np.stack([forward, left, np.cross(forward, left)], axis=1))


def check_pose(position, orientation_xyzw, what: str = "camera pose"):
    """(position (3,), unit quaternion (4,)) or ValueError naming what is wrong."""
    p = np.asarray(position, dtype=float).reshape(-1)
    q = np.asarray(orientation_xyzw, dtype=float).reshape(-1)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise ValueError(f"{what}: position must be 3 finite numbers, got {p.tolist()}")
    if np.abs(p).max() > MAX_DISTANCE_M:
        raise ValueError(f"{what}: position beyond {MAX_DISTANCE_M:g} m")
    if q.shape != (4,) or not np.all(np.isfinite(q)) or np.linalg.norm(q) < 1e-6:
        raise ValueError(f"{what}: orientation must be a finite, non-zero quaternion xyzw, "
                         f"got {q.tolist()}")
    return p, q / np.linalg.norm(q)


def check_intrinsics(width, height, hfov_deg, what: str = "camera"):
    for name, value in (("width", width), ("height", height)):
        if isinstance(value, bool) or int(value) != value or not 1 <= value <= MAX_PIXELS_PER_SIDE:
            raise ValueError(f"{what}: {name} must be an integer in [1, {MAX_PIXELS_PER_SIDE}],"
                             f" got {value!r}")
    if not (isinstance(hfov_deg, (int, float)) and MIN_FOV_DEG <= hfov_deg <= MAX_FOV_DEG):
        raise ValueError(f"{what}: horizontal field of view must be in [{MIN_FOV_DEG:g}, "
                         f"{MAX_FOV_DEG:g}] degrees, got {hfov_deg!r}")


@dataclass(frozen=True)
class PinholeCamera:
    """An ideal pinhole camera; immutable (a new pose makes a new camera)."""
    width: int
    height: int
    hfov_deg: float
    position: tuple = (0.0, -0.1, 0.02)
    orientation_xyzw: tuple = (0.0, 0.0, 0.7071067811865476, 0.7071067811865476)

    def __post_init__(self):
        check_intrinsics(self.width, self.height, self.hfov_deg)
        p, q = check_pose(self.position, self.orientation_xyzw)
        object.__setattr__(self, "width", int(self.width))
        object.__setattr__(self, "height", int(self.height))
        object.__setattr__(self, "position", tuple(map(float, p)))
        object.__setattr__(self, "orientation_xyzw", tuple(map(float, q)))

    @classmethod
    def looking_at(cls, width, height, hfov_deg, eye, target) -> "PinholeCamera":
        return cls(width, height, hfov_deg, tuple(eye), tuple(look_at(eye, target)))

    def with_pose(self, position, orientation_xyzw) -> "PinholeCamera":
        return PinholeCamera(self.width, self.height, self.hfov_deg, position, orientation_xyzw)

    # ---------------------------------------------------------------- intrinsics
    @property
    def focal_px(self) -> float:
        return 0.5 * self.width / math.tan(math.radians(self.hfov_deg) / 2.0)

    @property
    def principal_point(self):
        return 0.5 * (self.width - 1), 0.5 * (self.height - 1)

    @property
    def K(self) -> np.ndarray:
        cx, cy = self.principal_point
        f = self.focal_px
        return np.array([[f, 0.0, cx], [0.0, f, cy], [0.0, 0.0, 1.0]])

    @property
    def P(self) -> np.ndarray:
        return np.hstack([self.K, np.zeros((3, 1))])

    @property
    def vfov_deg(self) -> float:
        return math.degrees(2.0 * math.atan(0.5 * self.height / self.focal_px))

    # ---------------------------------------------------------------- extrinsics
    @property
    def world_from_optical(self) -> np.ndarray:
        """Rotation taking optical-frame vectors to the world."""
        return quaternion_to_matrix(self.orientation_xyzw) @ BODY_FROM_OPTICAL

    @property
    def optical_orientation_xyzw(self) -> np.ndarray:
        """Orientation of the optical frame in the world (what rr.Pinhole's RDF expects)."""
        return matrix_to_quaternion(self.world_from_optical)

    def to_optical(self, points) -> np.ndarray:
        """World points (n, 3) in the optical frame (z = depth along the axis)."""
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        return (pts - np.asarray(self.position)) @ self.world_from_optical

    def project(self, points):
        """(u, v, z) of world points: pixel coordinates and optical depth (z <= 0: behind)."""
        p = self.to_optical(points)
        cx, cy = self.principal_point
        f = self.focal_px
        with np.errstate(divide="ignore", invalid="ignore"):
            return f * p[:, 0] / p[:, 2] + cx, f * p[:, 1] / p[:, 2] + cy, p[:, 2]

    def optical_rays(self) -> np.ndarray:
        """Unit ray directions of every pixel centre in the optical frame, (height*width, 3),
        row-major (row v, column u)."""
        cx, cy = self.principal_point
        f = self.focal_px
        v, u = np.mgrid[0:self.height, 0:self.width]
        d = np.stack([(u - cx) / f, (v - cy) / f, np.ones_like(u, dtype=float)], -1)
        d = d.reshape(-1, 3)
        return d / np.linalg.norm(d, axis=1, keepdims=True)

    def world_rays(self) -> np.ndarray:
        return self.optical_rays() @ self.world_from_optical.T


# -------------------------------------------------------------------- solids
def solid_table(bodies):
    """Packed arrays of posed solids for the ray caster: codes (k,), sizes (k, 3) as half
    extents / radius / (radius, half height), centres (k, 3), world-from-local rotations
    (k, 3, 3), temperatures (k,). `bodies`: Simulation.bodies (name -> Body) or a list of
    (shape, size, temperature_k, position, orientation_xyzw)."""
    rows = []
    items = bodies.values() if isinstance(bodies, dict) else bodies
    for b in items:
        if hasattr(b, "spec"):
            rows.append((b.spec.shape, b.spec.size, b.spec.temperature_k, b.position,
                         b.orientation))
        else:
            rows.append(tuple(b))
    k = len(rows)
    codes = np.zeros(k, np.int64)
    sizes = np.zeros((k, 3))
    centres = np.zeros((k, 3))
    rots = np.zeros((k, 3, 3))
    temps = np.zeros(k)
    for i, (shape, size, temp, pos, quat) in enumerate(rows):
        codes[i] = SHAPE_CODES[shape]
        size = np.asarray(size, dtype=float)
        if shape in ("box", "plate"):
            sizes[i] = size[:3] / 2.0
        elif shape == "sphere":
            sizes[i, 0] = size[0]
        else:
            sizes[i, :2] = size[0], size[1] / 2.0
        centres[i] = pos
        rots[i] = quaternion_to_matrix(quat)
        temps[i] = temp
    return codes, sizes, centres, rots, temps


@njit(inline="always", cache=True)
def _clip_slab(o, d, half, t0, t1):
    """Clip the ray's interval [t0, t1] to the slab |o + t d| <= half along one axis; an empty
    interval (t1 < t0, here -inf, inf swapped) when a ray parallel to it lies outside."""
    if abs(d) < 1e-15:
        if abs(o) > half:
            return np.inf, -np.inf
        return t0, t1
    ta = (-half - o) / d
    tb = (half - o) / d
    if ta > tb:
        ta, tb = tb, ta
    return max(t0, ta), min(t1, tb)


@njit(inline="always", cache=True)
def _entry(t0, t1):
    """Entry distance of a ray whose inside interval is [t0, t1], inf if it misses (ahead)."""
    if t1 < max(t0, 0.0):
        return np.inf
    return max(t0, 0.0)


@njit(cache=True, nogil=True)
def _ray_box(o, d, half):
    """Entry distance of a ray into an axis-aligned box centred at 0 (slab test), inf if none."""
    t0, t1 = -np.inf, np.inf
    for a in range(3):
        t0, t1 = _clip_slab(o[a], d[a], half[a], t0, t1)
    return _entry(t0, t1)


@njit(cache=True, nogil=True)
def _ray_sphere(o, d, radius):
    b = o[0] * d[0] + o[1] * d[1] + o[2] * d[2]
    c = o[0] * o[0] + o[1] * o[1] + o[2] * o[2] - radius * radius
    disc = b * b - c
    if disc < 0.0:
        return np.inf
    s = np.sqrt(disc)
    if -b + s < 0.0:
        return np.inf
    return max(-b - s, 0.0)


@njit(cache=True, nogil=True)
def _ray_cylinder(o, d, radius, half_height):
    """Entry distance into a closed cylinder along local z: side (quadratic) and caps (slab)."""
    t0, t1 = -np.inf, np.inf
    a = d[0] * d[0] + d[1] * d[1]
    if a < 1e-30:
        if o[0] * o[0] + o[1] * o[1] > radius * radius:
            return np.inf
    else:
        b = o[0] * d[0] + o[1] * d[1]
        c = o[0] * o[0] + o[1] * o[1] - radius * radius
        disc = b * b - a * c
        if disc < 0.0:
            return np.inf
        s = np.sqrt(disc)
        t0, t1 = (-b - s) / a, (-b + s) / a
    t0, t1 = _clip_slab(o[2], d[2], half_height, t0, t1)
    return _entry(t0, t1)


@njit(cache=True, nogil=True)
def _cast(origin, rays, codes, sizes, centres, rots, temps, hit_t, hit_temp):
    o = np.empty(3)
    d = np.empty(3)
    for i in range(rays.shape[0]):
        best = np.inf
        best_temp = 0.0
        for k in range(codes.shape[0]):
            # ray in the solid's own frame: R^T (origin - centre), R^T d
            for a in range(3):
                o[a] = 0.0
                d[a] = 0.0
                for b in range(3):
                    o[a] += rots[k, b, a] * (origin[b] - centres[k, b])
                    d[a] += rots[k, b, a] * rays[i, b]
            if codes[k] == 0:
                t = _ray_box(o, d, sizes[k])
            elif codes[k] == 1:
                t = _ray_sphere(o, d, sizes[k, 0])
            else:
                t = _ray_cylinder(o, d, sizes[k, 0], sizes[k, 1])
            if t < best:
                best = t
                best_temp = temps[k]
        hit_t[i] = best
        hit_temp[i] = best_temp


def solid_hits(camera: PinholeCamera, bodies, rays=None):
    """Per pixel (row-major, height*width): distance along the unit ray to the first solid
    surface (inf where the ray meets none) and that solid's temperature [K]."""
    rays = camera.world_rays() if rays is None else rays
    n = rays.shape[0]
    hit_t = np.empty(n)
    hit_temp = np.empty(n)
    table = solid_table(bodies)
    _cast(np.asarray(camera.position, dtype=float), np.ascontiguousarray(rays), *table,
          hit_t, hit_temp)
    return hit_t, hit_temp


class SolidLayer:
    """solid_hits, cached while neither the camera nor any solid moves."""

    def __init__(self):
        self._key = None
        self._value = None
        self._rays = None

    def __call__(self, camera: PinholeCamera, bodies):
        rows = solid_table(bodies)
        key = (camera, tuple(np.concatenate([a.ravel() for a in rows]).round(12)))
        if key != self._key:
            if self._rays is None or self._rays[0] != camera:
                self._rays = (camera, camera.world_rays())
            self._value = solid_hits(camera, bodies, self._rays[1])
            self._key = key
        return self._value
