"""Poses and wind: geometry_msgs/PoseStamped and Vector3Stamped <-> numpy, with validation.

Every refusal is a ValueError whose message says what was wrong, so a node can log it as is.
"""
from __future__ import annotations

import math

import numpy as np
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion, Vector3, Vector3Stamped

from .stamps import make_header

MIN_QUATERNION_NORM = 1e-6


def check_frame(frame_id: str, accepted_frames, what: str):
    """Refuse a frame_id not in accepted_frames (None accepts any)."""
    if accepted_frames is not None and frame_id not in accepted_frames:
        shown = ", ".join(repr(f) for f in accepted_frames)
        raise ValueError(f"{what}: frame_id {frame_id!r} is not usable (accepted: {shown}; "
                         "no TF lookup is done)")


def pose_from_msg(msg, accepted_frames=None, what: str = "pose"):
    """PoseStamped (or Pose) -> (position (3,), quaternion xyzw (4,) normalised).

    Raises ValueError for NaN/inf, a zero quaternion, or (PoseStamped only) a frame_id not in
    accepted_frames."""
    if isinstance(msg, PoseStamped):
        check_frame(msg.header.frame_id, accepted_frames, what)
        pose = msg.pose
    else:
        pose = msg
    p = np.array([pose.position.x, pose.position.y, pose.position.z], dtype=float)
    o = pose.orientation
    q = np.array([o.x, o.y, o.z, o.w], dtype=float)
    if not np.all(np.isfinite(p)):
        raise ValueError(f"{what}: position has a non-finite value {p.tolist()}")
    if not np.all(np.isfinite(q)):
        raise ValueError(f"{what}: orientation has a non-finite value {q.tolist()}")
    norm = float(np.linalg.norm(q))
    if norm < MIN_QUATERNION_NORM:
        raise ValueError(f"{what}: orientation is a zero quaternion {q.tolist()}")
    return p, q / norm


def pose_stamped(position, quaternion_xyzw=(0.0, 0.0, 0.0, 1.0), frame_id: str = "",
                 stamp=0.0) -> PoseStamped:
    """(position, quaternion xyzw) -> PoseStamped; stamp as msg_adapters.to_time."""
    x, y, z = (float(v) for v in np.asarray(position, dtype=float).reshape(3))
    qx, qy, qz, qw = (float(v) for v in np.asarray(quaternion_xyzw, dtype=float).reshape(4))
    return PoseStamped(header=make_header(frame_id, stamp),
                       pose=Pose(position=Point(x=x, y=y, z=z),
                                 orientation=Quaternion(x=qx, y=qy, z=qz, w=qw)))


def wind_from_msg(msg, accepted_frames=None, max_speed: float | None = None,
                  what: str = "wind") -> np.ndarray:
    """Vector3Stamped (or Vector3) [m/s] -> (3,) array; ValueError on NaN/inf, a frame_id not
    in accepted_frames, or a speed above max_speed (None: no limit here)."""
    if isinstance(msg, Vector3Stamped):
        check_frame(msg.header.frame_id, accepted_frames, what)
        vec = msg.vector
    else:
        vec = msg
    v = np.array([vec.x, vec.y, vec.z], dtype=float)
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{what}: non-finite value {v.tolist()}")
    speed = float(np.linalg.norm(v))
    if max_speed is not None and speed > max_speed:
        raise ValueError(f"{what}: |v| = {speed:.3g} m/s exceeds {max_speed:g} m/s")
    return v


def vector3_stamped(vector, frame_id: str = "", stamp=0.0) -> Vector3Stamped:
    """(3,) vector (e.g. wind in m/s) -> Vector3Stamped."""
    x, y, z = (float(c) for c in np.asarray(vector, dtype=float).reshape(3))
    return Vector3Stamped(header=make_header(frame_id, stamp), vector=Vector3(x=x, y=y, z=z))


def yaw_quaternion(yaw_rad: float) -> np.ndarray:
    """Quaternion xyzw of a rotation about +z."""
    return np.array([0.0, 0.0, math.sin(yaw_rad / 2), math.cos(yaw_rad / 2)])
