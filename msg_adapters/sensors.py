"""Sensor messages: sensor_msgs/Image (32FC1, rgb8), CameraInfo, Temperature and the heat flux
as geometry_msgs/Vector3Stamped.

Images are row-major, little-endian, `step` = width x bytes per pixel, `data` assigned as
`bytes` (an ndarray would be copied element by element). sensor_msgs/Temperature carries degrees
Celsius (its .msg says so): temperature_msg takes kelvin and subtracts 273.15;
kelvin_from_temperature adds it back.
"""
from __future__ import annotations

import numpy as np
from sensor_msgs.msg import CameraInfo, Image, RegionOfInterest, Temperature

from .geometry import vector3_stamped
from .stamps import make_header

KELVIN_AT_0_CELSIUS = 273.15
_ENCODINGS = {"32FC1": (np.dtype("<f4"), 1), "rgb8": (np.dtype(np.uint8), 3),
              "mono8": (np.dtype(np.uint8), 1)}


def image_msg(array, encoding: str, frame_id: str = "", stamp=0.0) -> Image:
    """(height, width) float K -> 32FC1, (height, width, 3) uint8 -> rgb8, as an Image."""
    if encoding not in _ENCODINGS:
        raise ValueError(f"image: encoding must be one of {sorted(_ENCODINGS)}, got "
                         f"{encoding!r}")
    dtype, channels = _ENCODINGS[encoding]
    a = np.asarray(array)
    shape_ok = a.ndim == 2 if channels == 1 else (a.ndim == 3 and a.shape[2] == channels)
    if not shape_ok or a.shape[0] < 1 or a.shape[1] < 1:
        raise ValueError(f"image: {encoding} needs shape (height, width"
                         f"{', %d' % channels if channels > 1 else ''}), got {a.shape}")
    a = np.ascontiguousarray(a, dtype=dtype)
    height, width = a.shape[:2]
    return Image(header=make_header(frame_id, stamp), height=height, width=width,
                 encoding=encoding, is_bigendian=0, step=width * channels * dtype.itemsize,
                 data=a.tobytes())


def array_from_image(msg: Image) -> np.ndarray:
    """The pixels of a 32FC1, rgb8 or mono8 Image as (height, width[, 3]); honours step
    (row padding) and is_bigendian."""
    if msg.encoding not in _ENCODINGS:
        raise ValueError(f"image: unsupported encoding {msg.encoding!r}")
    dtype, channels = _ENCODINGS[msg.encoding]
    if msg.is_bigendian:
        dtype = dtype.newbyteorder(">")
    row = msg.width * channels * dtype.itemsize
    raw = bytes(msg.data)
    if msg.step < row or len(raw) < msg.step * msg.height:
        raise ValueError(f"image: {len(raw)} bytes do not hold {msg.height} rows of "
                         f"step {msg.step} (a row needs {row})")
    rows = np.frombuffer(raw, np.uint8)[:msg.step * msg.height].reshape(msg.height, msg.step)
    pixels = np.ascontiguousarray(rows[:, :row]).view(dtype)
    shape = (msg.height, msg.width) if channels == 1 else (msg.height, msg.width, channels)
    return pixels.reshape(shape).astype(dtype.newbyteorder("="))


def camera_info_msg(width: int, height: int, k, p=None, frame_id: str = "",
                    stamp=0.0) -> CameraInfo:
    """A distortion-free monocular CameraInfo: K (3x3), P (3x4, default [K | 0]), R = I,
    D = [0]*5 with 'plumb_bob'."""
    k = np.asarray(k, dtype=float).reshape(3, 3)
    p = np.hstack([k, np.zeros((3, 1))]) if p is None else np.asarray(p, float).reshape(3, 4)
    return CameraInfo(header=make_header(frame_id, stamp), height=int(height), width=int(width),
                      distortion_model="plumb_bob", d=[0.0] * 5,
                      k=[float(v) for v in k.ravel()],
                      r=[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
                      p=[float(v) for v in p.ravel()], binning_x=0, binning_y=0,
                      roi=RegionOfInterest())


def camera_info_from_camera(camera, frame_id: str = "", stamp=0.0) -> CameraInfo:
    """CameraInfo of a flame_sim.sensors.camera.PinholeCamera."""
    return camera_info_msg(camera.width, camera.height, camera.K, camera.P, frame_id, stamp)


def intrinsics_from_camera_info(msg: CameraInfo):
    """(width, height, K (3, 3), P (3, 4)) of a CameraInfo."""
    return (int(msg.width), int(msg.height), np.asarray(msg.k, float).reshape(3, 3),
            np.asarray(msg.p, float).reshape(3, 4))


def temperature_msg(kelvin: float, frame_id: str = "", stamp=0.0,
                    variance: float = 0.0) -> Temperature:
    """sensor_msgs/Temperature from kelvin (the message's unit is degrees Celsius)."""
    kelvin = float(kelvin)
    if not np.isfinite(kelvin) or kelvin < 0.0:
        raise ValueError(f"temperature: expected a finite, non-negative kelvin value, got "
                         f"{kelvin!r}")
    return Temperature(header=make_header(frame_id, stamp),
                       temperature=kelvin - KELVIN_AT_0_CELSIUS, variance=float(variance))


def kelvin_from_temperature(msg: Temperature) -> float:
    return float(msg.temperature) + KELVIN_AT_0_CELSIUS


def heat_flux_msg(flux_w_m2, frame_id: str = "", stamp=0.0):
    """The radiative heat-flux vector [W/m^2] as geometry_msgs/Vector3Stamped."""
    return vector3_stamped(flux_w_m2, frame_id, stamp)
