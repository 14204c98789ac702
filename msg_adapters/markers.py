"""Solids -> visualization_msgs/MarkerArray, so RViz and Foxglove draw the scene's shapes."""
from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Point, Pose, Quaternion, Vector3
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from .stamps import make_header

MARKER_NAMESPACE = "solids"


def shape_marker_type_and_scale(shape: str, size):
    """The Marker type and scale (full extents, m) of an engine shape (engine/solids.py:
    box and plate [lx, ly, lz]; sphere [radius]; cylinder [radius, height] along local z,
    as RViz draws a cylinder)."""
    s = [float(v) for v in size]
    if shape in ("box", "plate"):
        return Marker.CUBE, Vector3(x=s[0], y=s[1], z=s[2])
    if shape == "sphere":
        return Marker.SPHERE, Vector3(x=2 * s[0], y=2 * s[0], z=2 * s[0])
    if shape == "cylinder":
        return Marker.CYLINDER, Vector3(x=2 * s[0], y=2 * s[0], z=s[1])
    raise ValueError(f"markers: unknown shape {shape!r}")


def solid_markers(solids, frame_id: str = "", stamp=0.0,
                  namespace: str = MARKER_NAMESPACE) -> MarkerArray:
    """One ADD marker per solid, id = its index. `solids`: (name, shape, size, position (3,),
    quaternion xyzw (4,), rgba (4,) floats in 0..1); `text` carries the solid's name."""
    markers = []
    header = make_header(frame_id, stamp)
    for i, (name, shape, size, position, quaternion, rgba) in enumerate(solids):
        kind, scale = shape_marker_type_and_scale(shape, size)
        p = np.asarray(position, dtype=float).reshape(3)
        q = np.asarray(quaternion, dtype=float).reshape(4)
        r, g, b, a = (float(c) for c in rgba)
        markers.append(Marker(
            header=header, ns=namespace, id=i, type=kind, action=Marker.ADD, text=str(name),
            pose=Pose(position=Point(x=float(p[0]), y=float(p[1]), z=float(p[2])),
                      orientation=Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]),
                                             w=float(q[3]))),
            scale=scale, color=ColorRGBA(r=r, g=g, b=b, a=a), frame_locked=False))
    return MarkerArray(markers=markers)
