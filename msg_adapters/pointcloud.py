"""Flame particles <-> sensor_msgs/PointCloud2.

Layout (little-endian, dense, one row): x, y, z [m], temperature [K], fuel [1], rgb, all float32,
point_step 24. `rgb` is the PCL/RViz convention: the uint32 0x00RRGGBB reinterpreted as a
float32. The cloud is built as one numpy structured array and handed to the message as bytes:
assigning a numpy array to `msg.data` makes rclpy iterate it per element (~0.4 s per 100k).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from sensor_msgs.msg import PointCloud2, PointField
from std_msgs.msg import Header

from flame_sim.sensors.colors import blackbody_rgb8

from .stamps import make_header

FIELD_NAMES = ("x", "y", "z", "temperature", "fuel", "rgb")
POINT_STEP = 24
FLAME_DTYPE = np.dtype({"names": list(FIELD_NAMES), "formats": ["<f4"] * 6,
                        "offsets": [0, 4, 8, 12, 16, 20], "itemsize": POINT_STEP})

# PointField datatype codes -> numpy type characters (sensor_msgs/PointField constants)
_POINTFIELD_TYPES = {PointField.INT8: "i1", PointField.UINT8: "u1", PointField.INT16: "i2",
                     PointField.UINT16: "u2", PointField.INT32: "i4", PointField.UINT32: "u4",
                     PointField.FLOAT32: "f4", PointField.FLOAT64: "f8"}


class FlameCloud(NamedTuple):
    """A decoded flame cloud. rgb8 is (n, 3) uint8, or None when the cloud has no rgb field;
    temperature and fuel are None when absent."""
    positions: np.ndarray
    temperature: np.ndarray | None
    fuel: np.ndarray | None
    rgb8: np.ndarray | None
    frame_id: str
    stamp_ns: int


def flame_point_fields() -> list:
    """The PointField list of the flame layout (fresh objects: messages own their fields)."""
    return [PointField(name=name, offset=4 * k, datatype=PointField.FLOAT32, count=1)
            for k, name in enumerate(FIELD_NAMES)]


def pack_rgb(rgb8) -> np.ndarray:
    """(n, 3) uint8 -> (n,) float32 whose bits are 0x00RRGGBB (PCL's packed rgb)."""
    c = np.asarray(rgb8, dtype=np.uint32).reshape(-1, 3)
    return ((c[:, 0] << 16) | (c[:, 1] << 8) | c[:, 2]).astype("<u4").view("<f4")


def unpack_rgb(packed) -> np.ndarray:
    """(n,) float32 packed rgb -> (n, 3) uint8."""
    bits = np.ascontiguousarray(packed, dtype="<f4").view("<u4")
    return np.stack([(bits >> 16) & 0xFF, (bits >> 8) & 0xFF, bits & 0xFF], -1).astype(np.uint8)


def flame_points_array(positions, temperature_k, fuel, rgb8=None) -> np.ndarray:
    """The structured (n,) array of the flame layout; rgb8 defaults to the black-body ramp."""
    pos = np.asarray(positions, dtype=float).reshape(-1, 3)
    n = len(pos)
    t = np.asarray(temperature_k, dtype=float).reshape(-1)
    f = np.asarray(fuel, dtype=float).reshape(-1)
    if len(t) != n or len(f) != n:
        raise ValueError(f"flame cloud: {n} positions but {len(t)} temperatures and "
                         f"{len(f)} fuel values")
    out = np.empty(n, dtype=FLAME_DTYPE)
    out["x"] = pos[:, 0]
    out["y"] = pos[:, 1]
    out["z"] = pos[:, 2]
    out["temperature"] = t
    out["fuel"] = f
    out["rgb"] = pack_rgb(blackbody_rgb8(t) if rgb8 is None else rgb8)
    return out


def pointcloud_from_flame(positions, temperature_k, fuel, frame_id: str = "",
                          stamp=0.0, header: Header | None = None, rgb8=None) -> PointCloud2:
    """Flame particles -> PointCloud2 (height 1, dense, little-endian, point_step 24).

    positions (n, 3) m, temperature_k (n,) K, fuel (n,); stamp in seconds (float), nanoseconds
    (int) or a builtin_interfaces/Time; a given header wins over frame_id/stamp."""
    points = flame_points_array(positions, temperature_k, fuel, rgb8)
    msg = PointCloud2()
    msg.header = header if header is not None else make_header(frame_id, stamp)
    msg.height = 1
    msg.width = len(points)
    msg.fields = flame_point_fields()
    msg.is_bigendian = False
    msg.point_step = POINT_STEP
    msg.row_step = POINT_STEP * len(points)
    msg.data = points.tobytes()  # bytes: the fast path of the generated setter
    msg.is_dense = True
    return msg


def pointcloud_from_sim(sim, frame_id: str = "", stamp=None) -> PointCloud2:
    """The flame gas particles of a flame_sim.engine.simulation.Simulation; stamp defaults to its
    simulation time."""
    x, t, f = sim.flame_particles()
    return pointcloud_from_flame(x, t, f, frame_id, sim.time if stamp is None else stamp)


def _dtype_of(msg: PointCloud2) -> np.dtype:
    order = ">" if msg.is_bigendian else "<"
    names, formats, offsets = [], [], []
    for fld in msg.fields:
        if fld.datatype not in _POINTFIELD_TYPES:
            raise ValueError(f"PointCloud2: field {fld.name!r} has unknown datatype "
                             f"{fld.datatype}")
        fmt = order + _POINTFIELD_TYPES[fld.datatype]
        if fld.count != 1:
            fmt = (fmt, (fld.count,))
        names.append(fld.name)
        formats.append(fmt)
        offsets.append(fld.offset)
    return np.dtype({"names": names, "formats": formats, "offsets": offsets,
                     "itemsize": msg.point_step})


def structured_from_pointcloud(msg: PointCloud2) -> np.ndarray:
    """Any PointCloud2 -> a structured numpy array (height*width,) with its own fields."""
    n = msg.width * msg.height
    dtype = _dtype_of(msg)
    if msg.row_step < msg.width * msg.point_step:
        raise ValueError(f"PointCloud2: row_step {msg.row_step} < width * point_step")
    raw = bytes(msg.data) if not isinstance(msg.data, (bytes, bytearray)) else msg.data
    if len(raw) < msg.row_step * msg.height:
        raise ValueError(f"PointCloud2: data has {len(raw)} bytes, needs "
                         f"{msg.row_step * msg.height}")
    if msg.row_step == msg.width * msg.point_step:
        return np.frombuffer(raw, dtype=dtype, count=n)
    rows = [np.frombuffer(raw, dtype=dtype, count=msg.width, offset=r * msg.row_step)
            for r in range(msg.height)]
    return np.concatenate(rows) if rows else np.zeros(0, dtype)


def flame_from_pointcloud(msg: PointCloud2) -> FlameCloud:
    """PointCloud2 (any field order or padding) -> FlameCloud; needs x, y, z."""
    pts = structured_from_pointcloud(msg)
    names = pts.dtype.names or ()
    for k in ("x", "y", "z"):
        if k not in names:
            raise ValueError(f"PointCloud2: no {k!r} field (has {list(names)})")
    positions = np.stack([pts["x"], pts["y"], pts["z"]], -1).astype(np.float64)

    def column(name):
        return pts[name].astype(np.float64) if name in names else None

    rgb8 = unpack_rgb(pts["rgb"]) if "rgb" in names else None
    stamp_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
    return FlameCloud(positions, column("temperature"), column("fuel"), rgb8,
                      msg.header.frame_id, stamp_ns)
