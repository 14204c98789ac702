"""msg_adapters round-trips, checked against a decoder written here with struct only."""
import math
import struct
import subprocess
import sys
import time

import numpy as np
import pytest
from geometry_msgs.msg import Vector3Stamped
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import PointCloud2, PointField

import msg_adapters as ma
from flame_sim.sensors.colors import blackbody_rgb8

FLOAT32 = 7


def independent_decode(msg):
    """Reads the cloud by the PointField offsets with struct: shares no code with msg_adapters."""
    assert msg.height == 1
    fmt_of = {FLOAT32: "f"}
    endian = ">" if msg.is_bigendian else "<"
    raw = bytes(msg.data)
    fields = {f.name: (f.offset, fmt_of[f.datatype]) for f in msg.fields}
    rows = []
    for i in range(msg.width):
        base = i * msg.point_step
        row = {}
        for name, (off, fmt) in fields.items():
            (row[name],) = struct.unpack_from(endian + fmt, raw, base + off)
        (row["rgb_bits"],) = struct.unpack_from(endian + "I", raw, base + fields["rgb"][0])
        rows.append(row)
    return rows


def sample(n, seed=1):
    rng = np.random.default_rng(seed)
    x = rng.normal(0.0, 0.02, (n, 3))
    t = rng.uniform(300.0, 2900.0, n)
    f = rng.uniform(0.0, 1.0, n)
    return x, t, f


def test_layout_matches_the_contract():
    x, t, f = sample(5)
    msg = ma.pointcloud_from_flame(x, t, f, frame_id="world", stamp=12.5)
    assert [(p.name, p.offset, p.datatype, p.count) for p in msg.fields] == [
        ("x", 0, FLOAT32, 1), ("y", 4, FLOAT32, 1), ("z", 8, FLOAT32, 1),
        ("temperature", 12, FLOAT32, 1), ("fuel", 16, FLOAT32, 1), ("rgb", 20, FLOAT32, 1)]
    assert msg.point_step == 24 and msg.row_step == 24 * 5 and len(msg.data) == 120
    assert msg.height == 1 and msg.width == 5
    assert msg.is_dense and not msg.is_bigendian
    assert msg.header.frame_id == "world"
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (12, 500_000_000)


def test_independent_decoder_agrees():
    x, t, f = sample(50)
    msg = ma.pointcloud_from_flame(x, t, f, "map", 1.0)
    rows = independent_decode(msg)
    rgb = blackbody_rgb8(t)
    for i, row in enumerate(rows):
        assert row["x"] == pytest.approx(x[i, 0], abs=1e-7)
        assert row["y"] == pytest.approx(x[i, 1], abs=1e-7)
        assert row["z"] == pytest.approx(x[i, 2], abs=1e-7)
        assert row["temperature"] == pytest.approx(t[i], rel=1e-6)
        assert row["fuel"] == pytest.approx(f[i], abs=1e-7)
        bits = row["rgb_bits"]
        assert bits >> 24 == 0
        assert ((bits >> 16) & 255, (bits >> 8) & 255, bits & 255) == tuple(rgb[i])


def test_round_trip_through_cdr():
    x, t, f = sample(1000)
    msg = ma.pointcloud_from_flame(x, t, f, "world", 3_000_000_123)
    back = deserialize_message(serialize_message(msg), PointCloud2)
    cloud = ma.flame_from_pointcloud(back)
    np.testing.assert_allclose(cloud.positions, x, atol=1e-7)
    np.testing.assert_allclose(cloud.temperature, t, rtol=1e-6)
    np.testing.assert_allclose(cloud.fuel, f, atol=1e-7)
    np.testing.assert_array_equal(cloud.rgb8, blackbody_rgb8(t))
    assert cloud.frame_id == "world" and cloud.stamp_ns == 3_000_000_123


def test_decoder_reads_foreign_layouts():
    """A big-endian cloud with reordered fields, padding and an extra field decodes too."""
    n = 4
    step = 32
    raw = bytearray(n * step)
    for i in range(n):
        struct.pack_into(">fffd", raw, i * step, 10.0 + i, 20.0 + i, 30.0 + i, 1000.0 + i)
    msg = PointCloud2(height=1, width=n, is_bigendian=True, point_step=step, row_step=n * step,
                      is_dense=True, data=bytes(raw))
    msg.fields = [PointField(name="z", offset=8, datatype=FLOAT32, count=1),
                  PointField(name="x", offset=0, datatype=FLOAT32, count=1),
                  PointField(name="y", offset=4, datatype=FLOAT32, count=1),
                  PointField(name="temperature", offset=12, datatype=8, count=1)]
    cloud = ma.flame_from_pointcloud(msg)
    np.testing.assert_array_equal(cloud.positions[:, 0], 10.0 + np.arange(n))
    np.testing.assert_array_equal(cloud.positions[:, 2], 30.0 + np.arange(n))
    np.testing.assert_array_equal(cloud.temperature, 1000.0 + np.arange(n))
    assert cloud.fuel is None and cloud.rgb8 is None


def test_decoder_refuses_short_data_and_missing_xyz():
    x, t, f = sample(3)
    msg = ma.pointcloud_from_flame(x, t, f)
    msg.data = bytes(msg.data)[:-1]
    with pytest.raises(ValueError, match="bytes"):
        ma.flame_from_pointcloud(msg)
    msg = ma.pointcloud_from_flame(x, t, f)
    msg.fields = [fl for fl in msg.fields if fl.name != "y"]
    with pytest.raises(ValueError, match="'y'"):
        ma.flame_from_pointcloud(msg)


def test_empty_cloud():
    msg = ma.pointcloud_from_flame(np.zeros((0, 3)), [], [], "world", 0.0)
    assert msg.width == 0 and len(msg.data) == 0
    assert ma.flame_from_pointcloud(msg).positions.shape == (0, 3)


def test_mismatched_lengths_refused():
    with pytest.raises(ValueError, match="2 temperatures"):
        ma.pointcloud_from_flame(np.zeros((3, 3)), [1.0, 2.0], [0, 0, 0])


def test_rgb_pack_unpack():
    rgb = np.array([[255, 0, 0], [0, 255, 0], [0, 0, 255], [1, 2, 3]], np.uint8)
    packed = ma.pack_rgb(rgb)
    assert packed.dtype == np.float32
    assert packed.view(np.uint32).tolist() == [0xFF0000, 0x00FF00, 0x0000FF, 0x010203]
    np.testing.assert_array_equal(ma.unpack_rgb(packed), rgb)


def test_100k_points_fast():
    x, t, f = sample(100_000)
    ma.pointcloud_from_flame(x[:10], t[:10], f[:10])  # first call imports, allocates
    t0 = time.perf_counter()
    msg = ma.pointcloud_from_flame(x, t, f, "world", 1.0)
    build = time.perf_counter() - t0
    t0 = time.perf_counter()
    cloud = ma.flame_from_pointcloud(msg)
    decode = time.perf_counter() - t0
    assert len(msg.data) == 2_400_000
    assert build < 0.1, f"building 100k points took {build:.3f} s"
    assert decode < 0.1, f"decoding 100k points took {decode:.3f} s"
    np.testing.assert_allclose(cloud.positions[-1], x[-1], atol=1e-7)


def test_pose_validation():
    msg = ma.pose_stamped([0.1, 0.2, 0.3], [0, 0, 0, 2.0], "world", 1.0)
    p, q = ma.pose_from_msg(msg, ("", "world"))
    np.testing.assert_allclose(p, [0.1, 0.2, 0.3])
    np.testing.assert_allclose(q, [0, 0, 0, 1])
    cases = [
        (ma.pose_stamped([math.nan, 0, 0]), "non-finite"),
        (ma.pose_stamped([0, math.inf, 0]), "non-finite"),
        (ma.pose_stamped([0, 0, 0], [0, 0, math.nan, 1]), "non-finite"),
        (ma.pose_stamped([0, 0, 0], [0, 0, 0, 0]), "zero quaternion"),
        (ma.pose_stamped([0, 0, 0], frame_id="map"), "frame_id 'map'"),
    ]
    for bad, reason in cases:
        with pytest.raises(ValueError, match=reason):
            ma.pose_from_msg(bad, ("", "world"), what="solids/plate/pose")
    # Pose without a header: no frame check
    p, _ = ma.pose_from_msg(ma.pose_stamped([1, 2, 3], frame_id="map").pose, ("",))
    assert p.tolist() == [1, 2, 3]


def test_wind_round_trip_and_validation():
    msg = ma.vector3_stamped([2.0, -1.0, 0.5], "world", 2.5)
    back = deserialize_message(serialize_message(msg), Vector3Stamped)
    np.testing.assert_array_equal(ma.wind_from_msg(back, ("", "world")), [2.0, -1.0, 0.5])
    with pytest.raises(ValueError, match="non-finite"):
        ma.wind_from_msg(ma.vector3_stamped([math.nan, 0, 0]))
    with pytest.raises(ValueError, match="exceeds"):
        ma.wind_from_msg(ma.vector3_stamped([1e9, 0, 0]), max_speed=100.0)
    with pytest.raises(ValueError, match="frame_id 'odom'"):
        ma.wind_from_msg(ma.vector3_stamped([1, 0, 0], "odom"), ("", "world"))


def test_time_helpers():
    t = ma.time_from_seconds(1.25)
    assert (t.sec, t.nanosec) == (1, 250_000_000)
    assert ma.nanoseconds_from_time(ma.to_time(5_000_000_001)) == 5_000_000_001
    assert ma.seconds_from_time(ma.time_from_seconds(7.5)) == 7.5
    assert ma.clock_from_seconds(2.0).clock.sec == 2
    with pytest.raises(ValueError):
        ma.time_from_seconds(-1.0)
    with pytest.raises(ValueError):
        ma.time_from_seconds(math.nan)


def test_diagnostics_builder():
    stats = {"particles": 500, "flame_particles": 120, "dt_s": 5e-4, "finite": True,
             "budget_hits": 0, "real_time_factor": 0.5}
    msg = ma.diagnostics_from_statistics(stats, 3.0, extra={"real_time_factor": 0.9,
                                                            "falling_behind": False})
    d = ma.diagnostics_to_dict(msg)["flame_sim: simulation"]
    assert d["particles"] == "500" and d["flame_particles"] == "120"
    assert d["dt_s"] == "0.0005" and d["falling_behind"] == "false"
    assert d["_level"] == ma.OK
    assert msg.header.stamp.sec == 3
    bad = ma.diagnostics_to_dict(ma.diagnostics_from_statistics({"finite": False}))
    assert bad["flame_sim: simulation"]["_level"] == ma.ERROR
    warn = ma.diagnostics_from_statistics(stats, level=ma.WARN, message="falling behind")
    assert ma.diagnostics_to_dict(warn)["flame_sim: simulation"]["_message"] == "falling behind"


def test_solid_markers_shapes_poses_and_serialisation():
    from rclpy.serialization import deserialize_message, serialize_message
    from visualization_msgs.msg import Marker, MarkerArray

    q = ma.yaw_quaternion(0.5)
    solids = [("plate", "plate", [0.1, 0.05, 0.003], [0.0, 0.0, 0.02], q, (0.5, 0.5, 0.5, 1.0)),
              ("ball", "sphere", [0.01], [1.0, 2.0, 3.0], [0, 0, 0, 1], (1.0, 0.5, 0.0, 1.0)),
              ("wick", "cylinder", [0.003, 0.006], [0, 0, 0.003], [0, 0, 0, 1], (1, 1, 1, 1))]
    msg = deserialize_message(serialize_message(ma.solid_markers(solids, "world", 7.5)),
                              MarkerArray)
    got = [(m.text, m.id, m.type, m.scale.x, m.scale.y, m.scale.z) for m in msg.markers]
    assert got == [("plate", 0, Marker.CUBE, 0.1, 0.05, 0.003),
                   ("ball", 1, Marker.SPHERE, 0.02, 0.02, 0.02),
                   ("wick", 2, Marker.CYLINDER, 0.006, 0.006, 0.006)]
    plate = msg.markers[0]
    assert plate.header.frame_id == "world" and plate.header.stamp.sec == 7
    assert (plate.pose.orientation.z, plate.pose.orientation.w) == pytest.approx(
        (math.sin(0.25), math.cos(0.25)))
    assert msg.markers[1].pose.position.y == 2.0 and msg.markers[1].color.g == 0.5
    assert all(m.action == Marker.ADD and m.ns == "solids" for m in msg.markers)
    with pytest.raises(ValueError, match="unknown shape"):
        ma.solid_markers([("x", "torus", [1], [0, 0, 0], [0, 0, 0, 1], (1, 1, 1, 1))])


def test_adapters_do_not_import_rclpy_node_machinery():
    code = ("import sys, msg_adapters; "
            "print('rclpy' in sys.modules, 'rerun' in sys.modules, 'mcap' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ["False", "False", "False"]
