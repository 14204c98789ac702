"""Sensor message adapters round-tripped through CDR and checked with a struct-only decoder."""
import struct

import numpy as np
import pytest
from geometry_msgs.msg import Vector3Stamped
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import CameraInfo, Image, Temperature

import msg_adapters as ma
from flame_sim.sensors.camera import PinholeCamera


def cdr_round_trip(msg):
    return deserialize_message(serialize_message(msg), type(msg))


def test_thermal_image_32fc1_round_trip_and_independent_decode():
    rng = np.random.default_rng(0)
    kelvin = rng.uniform(290.0, 1600.0, (120, 160)).astype(np.float32)
    msg = cdr_round_trip(ma.image_msg(kelvin, "32FC1", "thermal_optical", 1.25))
    assert (msg.encoding, msg.height, msg.width, msg.step, msg.is_bigendian) == \
        ("32FC1", 120, 160, 640, 0)
    assert msg.header.frame_id == "thermal_optical" and msg.header.stamp.nanosec == 250_000_000
    raw = bytes(msg.data)
    assert len(raw) == 120 * 640
    (pixel,) = struct.unpack_from("<f", raw, 37 * msg.step + 4 * 101)
    assert pixel == kelvin[37, 101]
    assert np.array_equal(ma.array_from_image(msg), kelvin)


def test_rgb8_round_trip_and_padded_rows():
    rgb = np.random.default_rng(1).integers(0, 256, (48, 64, 3), dtype=np.uint8)
    msg = cdr_round_trip(ma.image_msg(rgb, "rgb8", "camera_optical", 2))
    assert (msg.encoding, msg.step, len(msg.data)) == ("rgb8", 192, 48 * 192)
    assert bytes(msg.data)[3 * (5 * 64 + 7):3 * (5 * 64 + 7) + 3] == bytes(rgb[5, 7])
    assert np.array_equal(ma.array_from_image(msg), rgb)
    # a publisher that pads its rows (step > width * 3) is read correctly too
    padded = Image(height=2, width=2, encoding="rgb8", step=8,
                   data=bytes([1, 2, 3, 4, 5, 6, 0, 0, 7, 8, 9, 10, 11, 12, 0, 0]))
    assert ma.array_from_image(padded).tolist() == [[[1, 2, 3], [4, 5, 6]],
                                                    [[7, 8, 9], [10, 11, 12]]]


def test_image_refuses_wrong_shapes_encodings_and_short_data():
    with pytest.raises(ValueError, match="shape"):
        ma.image_msg(np.zeros((4, 4, 3)), "32FC1")
    with pytest.raises(ValueError, match="shape"):
        ma.image_msg(np.zeros((4, 4), np.uint8), "rgb8")
    with pytest.raises(ValueError, match="encoding"):
        ma.image_msg(np.zeros((4, 4)), "bgr16")
    with pytest.raises(ValueError, match="bytes"):
        ma.array_from_image(Image(height=4, width=4, encoding="32FC1", step=16, data=b"\0" * 8))


def test_camera_info_carries_the_pinhole_model():
    cam = PinholeCamera(160, 120, 57.0)
    msg = cdr_round_trip(ma.camera_info_from_camera(cam, "thermal_optical", 3.0))
    assert isinstance(msg, CameraInfo)
    assert (msg.width, msg.height, msg.distortion_model) == (160, 120, "plumb_bob")
    assert list(msg.d) == [0.0] * 5 and list(msg.r) == [1, 0, 0, 0, 1, 0, 0, 0, 1]
    w, h, k, p = ma.intrinsics_from_camera_info(msg)
    assert (w, h) == (160, 120)
    assert np.allclose(k, cam.K) and np.allclose(p, cam.P)
    assert k[0, 0] == pytest.approx(80.0 / np.tan(np.radians(28.5)))


def test_temperature_is_published_in_celsius():
    msg = cdr_round_trip(ma.temperature_msg(373.15, "probe", 1.0, variance=0.5))
    assert isinstance(msg, Temperature)
    assert msg.temperature == pytest.approx(100.0) and msg.variance == 0.5
    assert ma.kelvin_from_temperature(msg) == pytest.approx(373.15)
    for bad in (float("nan"), -1.0):
        with pytest.raises(ValueError):
            ma.temperature_msg(bad)


def test_heat_flux_vector():
    msg = cdr_round_trip(ma.heat_flux_msg([12.5, -3.0, 400.0], "world", 0.5))
    assert isinstance(msg, Vector3Stamped)
    assert (msg.vector.x, msg.vector.y, msg.vector.z) == (12.5, -3.0, 400.0)
