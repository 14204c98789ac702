"""MCAP and Rerun recordings: written by flame_sim, read back by independent readers (mcap's
own reader and mcap_ros2's schema-driven CDR decoder, the rosbags library, Rerun's RrdReader and
CLI); stopped by SIGINT/SIGTERM they stay valid; killed hard, their flushed chunks stay
readable."""
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

import msg_adapters as ma
from flame_sim.sensors.colors import blackbody_rgb8
from flame_sim.io.recording import McapRecorder

REPO = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
RERUN = shutil.which("rerun", path=str(BIN)) or shutil.which("rerun")
TOPICS = {"/flame/points": "sensor_msgs/msg/PointCloud2",
          "/solids/wick/pose": "geometry_msgs/msg/PoseStamped",
          "/solids/wax/pose": "geometry_msgs/msg/PoseStamped",
          "/wind": "geometry_msgs/msg/Vector3Stamped",
          "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
          "/clock": "rosgraph_msgs/msg/Clock"}
# the sensors, at their own rates (thermal 9 Hz, colour 15 Hz, probes 10 Hz of sim time)
SENSOR_TOPICS = {"/thermal/image": "sensor_msgs/msg/Image",
                 "/thermal/camera_info": "sensor_msgs/msg/CameraInfo",
                 "/camera/image": "sensor_msgs/msg/Image",
                 "/camera/camera_info": "sensor_msgs/msg/CameraInfo",
                 "/thermal/pose": "geometry_msgs/msg/PoseStamped",
                 "/camera/pose": "geometry_msgs/msg/PoseStamped",
                 "/probes/side/temperature": "sensor_msgs/msg/Temperature",
                 "/probes/side/heat_flux": "geometry_msgs/msg/Vector3Stamped",
                 "/probes/tip/temperature": "sensor_msgs/msg/Temperature",
                 "/probes/tip/heat_flux": "geometry_msgs/msg/Vector3Stamped"}
STATS = ["particles", "flame_particles", "flame_height_m", "max_temperature_k",
         "step_time_ms", "real_time_factor"]


def run_env():
    env = dict(os.environ, NUMBA_THREADING_LAYER="workqueue", RERUN_ANALYTICS="0")
    env.setdefault("AMENT_PREFIX_PATH", str(Path(sys.executable).resolve().parents[1]))
    return env


def flame_sim_run(*args, **kw):
    return subprocess.run([str(BIN / "flame-sim"), "run", *args], cwd=REPO, env=run_env(),
                          capture_output=True, text=True, **kw)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    d = tmp_path_factory.mktemp("rec")
    mcap, rrd = d / "run.mcap", d / "run.rrd"
    out = flame_sim_run("--duration", "0.5", "--mcap", str(mcap), "--rerun", str(rrd),
                        "--json", timeout=240)
    assert out.returncode == 0, out.stderr
    return mcap, rrd, json.loads(out.stdout.strip().splitlines()[-1])


# ------------------------------------------------------------------ readers
def read_mcap(path):
    """[(topic, log_time, decoded)] with mcap's reader and the schema-driven decoder."""
    out = []
    with open(path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            out.append((channel.topic, message.log_time, schema.name, decoded))
    return out


def read_rosbags(path):
    """[(topic, log_time, msgtype, decoded)] with rosbags, types taken from the file only."""
    out = []
    with AnyReader([Path(path)], default_typestore=get_typestore(Stores.EMPTY)) as reader:
        # the channels' offered_qos_profiles parse as rosbag2 version-9 QoS
        assert all(c.ext.offered_qos_profiles[0].durability.name == "VOLATILE"
                   for c in reader.connections)
        for conn, stamp, raw in reader.messages():
            out.append((conn.topic, stamp, conn.msgtype, reader.deserialize(raw, conn.msgtype)))
    return out


def cloud_array(msg):
    """x, y, z, temperature, fuel, rgb rows of a PointCloud2 decoded by any reader."""
    data = np.frombuffer(bytes(msg.data), dtype=ma.FLAME_DTYPE)
    return np.stack([data[n].astype(float) for n in ma.FIELD_NAMES[:5]], axis=1), data["rgb"]


def comparable(topic, msg):
    """A reader-independent view of a decoded message."""
    stamp = (msg.header.stamp.sec, msg.header.stamp.nanosec) if hasattr(msg, "header") else None
    if topic.endswith("points"):
        arr, rgb = cloud_array(msg)
        return stamp, msg.header.frame_id, [f.name for f in msg.fields], arr.tolist(), \
            rgb.view(np.uint32).tolist()
    if topic.endswith("pose"):
        p, q = msg.pose.position, msg.pose.orientation
        return stamp, msg.header.frame_id, (p.x, p.y, p.z, q.x, q.y, q.z, q.w)
    if topic == "/wind":
        return stamp, (msg.vector.x, msg.vector.y, msg.vector.z)
    if topic == "/clock":
        return (msg.clock.sec, msg.clock.nanosec)
    if topic == "/diagnostics":
        return stamp, [(s.name, s.message, [(kv.key, kv.value) for kv in s.values])
                       for s in msg.status]
    if topic.endswith("/image"):
        return stamp, msg.header.frame_id, msg.encoding, msg.width, msg.height, msg.step, \
            bytes(msg.data)
    if topic.endswith("/camera_info"):
        return stamp, msg.width, msg.height, list(msg.k), list(msg.p), msg.distortion_model
    if topic.endswith("/temperature"):
        return stamp, msg.temperature
    if topic.endswith("/heat_flux"):
        return stamp, (msg.vector.x, msg.vector.y, msg.vector.z)
    raise AssertionError(topic)


# ------------------------------------------------------------------ tests
def test_mcap_layout_ros2_profile_chunked_indexed_compressed(recorded):
    mcap, _, stats = recorded
    with open(mcap, "rb") as fh:
        reader = make_reader(fh)
        header, summary = reader.get_header(), reader.get_summary()
    assert header.profile == "ros2"
    assert {c.topic: summary.schemas[c.schema_id].name
            for c in summary.channels.values()} == {**TOPICS, **SENSOR_TOPICS}
    assert all(c.message_encoding == "cdr" for c in summary.channels.values())
    assert all(s.encoding == "ros2msg" for s in summary.schemas.values())
    # full definitions: the dependencies are in the schema text
    pc2 = next(s for s in summary.schemas.values() if s.name.endswith("PointCloud2"))
    text = pc2.data.decode()
    assert "MSG: std_msgs/Header" in text and "MSG: sensor_msgs/PointField" in text
    assert summary.chunk_indexes and all(ci.compression == "zstd"
                                         for ci in summary.chunk_indexes)
    assert all(ci.message_index_offsets for ci in summary.chunk_indexes)
    # the statistics say what was written, per topic, and match the file
    counts = summary.statistics.channel_message_counts
    per_topic = {summary.channels[cid].topic: n for cid, n in counts.items()}
    assert per_topic == {t: v["messages"] for t, v in stats["mcap_topics"].items()}
    assert stats["mcap_messages"] == summary.statistics.message_count
    assert stats["mcap_bytes"] == mcap.stat().st_size
    frames = per_topic["/flame/points"]
    assert frames >= 15 and all(per_topic[t] == frames for t in TOPICS)
    seconds = (frames - 1) / 30.0
    for topic, rate in (("/thermal/image", 9.0), ("/camera/image", 15.0),
                        ("/probes/side/temperature", 10.0)):
        assert abs(per_topic[topic] - rate * seconds) <= 1.5, (topic, per_topic[topic])
    assert per_topic["/thermal/camera_info"] == per_topic["/thermal/image"] == \
        per_topic["/thermal/pose"]


def test_mcap_decodes_the_same_in_mcap_and_rosbags(recorded):
    mcap, _, _ = recorded
    a = read_mcap(mcap)
    b = read_rosbags(mcap)
    assert len(a) == len(b) > 0
    a.sort(key=lambda m: (m[1], m[0]))
    b.sort(key=lambda m: (m[1], m[0]))
    for (ta, la, sa, ma_), (tb, lb, sb, mb) in zip(a, b):
        assert (ta, la, sa) == (tb, lb, sb)
        assert comparable(ta, ma_) == comparable(tb, mb)


def test_recorded_content_matches_the_live_layout(recorded):
    mcap, _, stats = recorded
    msgs = read_mcap(mcap)
    clouds = [(t, m) for topic, t, _, m in msgs if topic == "/flame/points"]
    stamps = [t for t, _ in clouds]
    assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps)
    # log time = header stamp = simulation time; frames 1/30 s apart
    for t, m in clouds:
        assert m.header.stamp.sec * 10**9 + m.header.stamp.nanosec == t
        assert m.header.frame_id == "world" and m.point_step == 24
    assert np.allclose(np.diff(stamps[1:-1]), 1e9 / 30, atol=1e3)  # the last one is clipped
    last = clouds[-1][1]
    arr, rgb = cloud_array(last)
    assert len(arr) == stats["flame_particles"] > 0
    rgb8 = ma.unpack_rgb(rgb)
    assert np.array_equal(rgb8, blackbody_rgb8(arr[:, 3]))  # the paper's ramp, as in Rerun
    diag = [m for topic, _, _, m in msgs if topic == "/diagnostics"][-1]
    values = {kv.key: kv.value for kv in diag.status[0].values}
    assert int(values["flame_particles"]) == stats["flame_particles"]
    assert int(values["steps"]) == stats["steps"]


def test_recorder_round_trip_of_known_messages(tmp_path):
    path = tmp_path / "known.mcap"
    rec = McapRecorder(path)
    rng = np.random.default_rng(3)
    xyz = rng.normal(size=(37, 3))
    temps = rng.uniform(600, 2500, 37)
    fuel = rng.uniform(0, 1, 37)
    sent = []
    for i in range(40):
        stamp = 10**9 + i * 25_000_000
        cloud = ma.pointcloud_from_flame(xyz + i, temps, fuel, "map", stamp)
        pose = ma.pose_stamped([i * 0.01, 0.0, 0.02], ma.yaw_quaternion(0.1 * i), "map", stamp)
        wind = ma.vector3_stamped([0.1 * i, 0.0, 0.0], "map", stamp)
        for topic, msg in (("flame/points", cloud), ("/solids/plate/pose", pose),
                           ("/wind", wind), ("/clock", ma.clock_from_seconds(stamp / 1e9))):
            rec.write(topic, msg, stamp)
            sent.append((("/" + topic).replace("//", "/"), stamp, msg))
    with pytest.raises(ValueError):
        rec.write("/wind", pose, 0)  # one type per topic
    summary = rec.summary()
    rec.close()
    rec.close()  # idempotent
    assert summary["mcap_topics"]["/flame/points"]["messages"] == 40
    assert summary["mcap_messages"] == 160
    for decoded in (read_mcap(path), read_rosbags(path)):
        assert len(decoded) == len(sent)
        by_key = {(t, s): m for t, s, _, m in decoded}
        for topic, stamp, msg in sent:
            assert comparable(topic, by_key[(topic, stamp)]) == comparable(topic, msg)
    with pytest.raises(ValueError):
        rec.write("/wind", wind, 0)  # closed


def test_rosbag2_directory_with_metadata(tmp_path):
    bag = tmp_path / "flame_bag"
    rec = McapRecorder(bag)
    for i in range(5):
        rec.write("/wind", ma.vector3_stamped([i, 0, 0], "world", i * 10**8), i * 10**8)
    rec.close()
    assert (bag / "metadata.yaml").is_file() and (bag / "flame_bag_0.mcap").is_file()
    with AnyReader([bag], default_typestore=get_typestore(Stores.EMPTY)) as reader:
        assert [c.topic for c in reader.connections] == ["/wind"]
        qos = reader.connections[0].ext.offered_qos_profiles
        assert len(qos) == 1 and qos[0].reliability.name == "RELIABLE" and qos[0].depth == 10
        assert reader.message_count == 5 and reader.duration == 4 * 10**8 + 1
        xs = [reader.deserialize(raw, c.msgtype).vector.x for c, _, raw in reader.messages()]
    assert xs == [0, 1, 2, 3, 4]


@pytest.mark.parametrize("args, expect", [
    (["--rerun", "out.txt"], "rerun: target must be"),
    (["--rerun", "/no/such/dir/out.rrd"], "does not exist"),
    (["--mcap", "/no/such/dir/out.mcap"], "does not exist"),
    (["--render", "/no/such/dir/out.png"], "does not exist"),
    (["--render", "out.jpg"], "must end in .png"),
], ids=["rerun-target", "rerun-dir", "mcap-dir", "render-dir", "render-suffix"])
def test_bad_recording_targets_are_refused_before_the_run(args, expect):
    out = flame_sim_run("--duration", "0.1", *args, timeout=120)
    assert out.returncode == 2 and expect in out.stderr, out.stderr
    assert "Traceback" not in out.stderr


def test_rerun_cli_checks_both_files(recorded):
    assert RERUN, "the rerun CLI comes with rerun-sdk (./scripts/setup.sh installs it)"
    mcap, rrd, _ = recorded
    out = subprocess.run([RERUN, "mcap", "check", str(mcap)], capture_output=True, text=True,
                         env=run_env(), timeout=60)
    assert out.returncode == 0, out.stdout + out.stderr
    out = subprocess.run([RERUN, "rrd", "verify", str(rrd)], capture_output=True, text=True,
                         env=run_env(), timeout=60)
    assert out.returncode == 0, out.stdout + out.stderr


def rrd_contents(path):
    """{entity: set of columns}, timelines seen, flame colours, blueprint count."""
    from rerun.chunk import RrdReader
    reader = RrdReader(path)
    entities, timelines, colours = {}, set(), []
    for chunk in reader.stream().to_chunks():
        batch = chunk.to_record_batch()
        timelines.update(chunk.timeline_names)
        entities.setdefault(chunk.entity_path, set()).update(batch.schema.names)
        if chunk.entity_path == "/world/flame" and "Points3D:colors" in batch.schema.names:
            for row in batch.column("Points3D:colors").to_pylist():
                colours.extend(row or [])
    return entities, timelines, colours, len(reader.blueprints())


def assert_rrd_holds_the_contract(rrd, solids=("wick", "wax")):
    entities, timelines, colours, blueprints = rrd_contents(rrd)
    assert {"sim_time", "step"} <= timelines
    assert "Points3D:positions" in entities["/world/flame"]
    assert "Points3D:radii" in entities["/world/flame"]
    for name in solids:
        cols = entities[f"/world/solids/{name}"]
        assert "Transform3D:translation" in cols and any("3D:" in c and "Transform" not in c
                                                         for c in cols)
    assert "Arrows3D:vectors" in entities["/world/wind"]
    for key in STATS:
        assert "Scalars:scalars" in entities[f"/stats/{key}"], key
    assert blueprints == 1
    # colours are packed 0xRRGGBBAA and all come from the black-body ramp
    ramp = {tuple(c) for c in blackbody_rgb8(np.arange(300.0, 3001.0))}
    rgb = {((c >> 24) & 255, (c >> 16) & 255, (c >> 8) & 255) for c in colours}
    assert colours and rgb <= ramp


def test_rrd_holds_entities_colours_timelines(recorded):
    _, rrd, stats = recorded
    assert_rrd_holds_the_contract(rrd)
    assert stats["rerun_frames"] >= 15


def test_recorded_sensor_images_decode_with_their_encodings_and_sizes(recorded):
    mcap, rrd, stats = recorded
    msgs = {}
    for topic, t, _, m in read_rosbags(mcap):
        msgs.setdefault(topic, []).append((t, m))
    _, thermal = msgs["/thermal/image"][-1]
    assert (thermal.encoding, thermal.width, thermal.height, thermal.step) == \
        ("32FC1", 160, 120, 640)
    kelvin = np.frombuffer(bytes(thermal.data), "<f4").reshape(120, 160)
    assert kelvin.min() > 295.0 and kelvin.max() > 600.0   # ambient around, the hot wick seen
    _, colour = msgs["/camera/image"][-1]
    assert (colour.encoding, colour.width, colour.height, colour.step) == \
        ("rgb8", 640, 480, 1920)
    t_info, info = msgs["/thermal/camera_info"][-1]
    assert (info.width, info.height) == (160, 120) and info.k[2] == 79.5
    for t, m in msgs["/probes/tip/temperature"]:
        assert m.header.stamp.sec * 10**9 + m.header.stamp.nanosec == t
        assert m.header.frame_id == "world" and -10.0 < m.temperature < 2000.0   # Celsius
    assert stats["sensor_thermal_frames"] == len(msgs["/thermal/image"])
    # Rerun: the camera frusta in the world and their images, the probes
    entities = rrd_contents(rrd)[0]
    for cam in ("thermal", "camera"):
        assert "Transform3D:translation" in entities[f"/world/{cam}"]
        cols = entities[f"/world/{cam}/image"]
        assert "Pinhole:image_from_camera" in cols and "Image:buffer" in cols, cols
    assert "Points3D:positions" in entities["/world/probes"]
    assert "Scalars:scalars" in entities["/probes/side/temperature_k"]


def test_replay_into_rerun_draws_the_recorded_cameras(recorded, tmp_path):
    from flame_sim.io.replay import Recording, to_rerun
    mcap, _, stats = recorded
    rrd = tmp_path / "replayed.rrd"
    to_rerun(Recording(str(mcap)), str(rrd))
    entities = rrd_contents(rrd)[0]
    for cam in ("thermal", "camera"):
        assert "Transform3D:translation" in entities[f"/world/{cam}"]
        assert {"Pinhole:image_from_camera", "Image:buffer"} <= entities[f"/world/{cam}/image"]
    assert "Scalars:scalars" in entities["/probes/tip/temperature_k"]


def test_no_sensors_leaves_the_sensor_topics_out(tmp_path):
    mcap = tmp_path / "plain.mcap"
    out = flame_sim_run("--duration", "0.1", "--mcap", str(mcap), "--no-sensors", "--json",
                        timeout=240)
    assert out.returncode == 0, out.stderr
    with open(mcap, "rb") as fh:
        summary = make_reader(fh).get_summary()
    assert {c.topic for c in summary.channels.values()} == set(TOPICS)


def _start_child(tmp_path, name):
    mcap, rrd = tmp_path / f"{name}.mcap", tmp_path / f"{name}.rrd"
    log = open(tmp_path / f"{name}.log", "w")
    proc = subprocess.Popen([str(BIN / "flame-sim"), "run", "--duration", "60", "--mcap",
                             str(mcap), "--rerun", str(rrd)], cwd=REPO, env=run_env(),
                            stdout=log, stderr=subprocess.STDOUT)
    # wait for the first flushed chunk: the loop is running
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline and proc.poll() is None:
        if mcap.exists() and mcap.stat().st_size > 20_000:
            break
        time.sleep(0.1)
    assert proc.poll() is None, (tmp_path / f"{name}.log").read_text()
    time.sleep(0.5)
    return proc, mcap, rrd


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_signal_leaves_valid_indexed_files(tmp_path, sig):
    proc, mcap, rrd = _start_child(tmp_path, sig.name)
    proc.send_signal(sig)
    rc = proc.wait(60)
    log = (tmp_path / f"{sig.name}.log").read_text()
    assert rc == 128 + sig, log
    assert "Traceback" not in log
    with open(mcap, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        assert summary is not None and summary.chunk_indexes
        n = sum(1 for _ in reader.iter_messages())
    assert n == summary.statistics.message_count > 0
    assert len(read_rosbags(mcap)) == n
    if RERUN:
        out = subprocess.run([RERUN, "rrd", "verify", str(rrd)], capture_output=True,
                             text=True, env=run_env(), timeout=60)
        assert out.returncode == 0, out.stdout + out.stderr
    assert_rrd_holds_the_contract(rrd)


def test_hard_kill_leaves_readable_chunks(tmp_path):
    proc, mcap, _ = _start_child(tmp_path, "killed")
    proc.kill()
    proc.wait(30)
    messages = 0
    with open(mcap, "rb") as fh:
        try:
            for record in StreamReader(fh, emit_chunks=False).records:
                messages += type(record).__name__ == "Message"
        except Exception:
            pass  # the torn tail
    assert messages >= 6  # at least one frame of every topic came out of the flushed chunks


def test_rerun_connect_streams_to_a_running_viewer_server(tmp_path):
    assert RERUN, "the rerun CLI comes with rerun-sdk (./scripts/setup.sh installs it)"
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    saved = tmp_path / "received.rrd"
    # a headless Rerun server that writes what it receives (stands in for a viewer)
    # (its own session: the `rerun` script runs the viewer binary as a child, stopped with it)
    server = subprocess.Popen([RERUN, "--port", str(port), "--save", str(saved)],
                              env=run_env(), stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        time.sleep(2.0)
        out = flame_sim_run("--duration", "0.3", "--rerun-connect",
                            f"rerun+http://127.0.0.1:{port}/proxy", "--json", timeout=240)
        assert out.returncode == 0, out.stderr
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            try:
                entities = rrd_contents(saved)[0]
            except Exception:  # not written yet, or a torn last message
                entities = {}
            if "/stats/particles" in entities:
                break
            time.sleep(0.5)
    finally:
        # (the server's own file then lacks a footer: it is read as a stream)
        os.killpg(server.pid, signal.SIGTERM)
        server.wait(20)
    assert {"/world/flame", "/world/solids/wick", "/world/wind", "/stats/particles"} <= set(
        entities)


def test_sigterm_while_the_sinks_open_still_closes_the_mcap(tmp_path):
    mcap = tmp_path / "early.mcap"
    proc = subprocess.Popen([str(BIN / "flame-sim"), "run", "--duration", "60", "--mcap",
                             str(mcap), "--rerun", str(tmp_path / "early.rrd")], cwd=REPO,
                            env=run_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    deadline = time.monotonic() + 120
    while not mcap.exists() and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.01)
    proc.send_signal(signal.SIGTERM)  # Rerun is still being imported, or the kernels load
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143 and "Traceback" not in err, err
    with open(mcap, "rb") as fh:
        summary = make_reader(fh).get_summary()
    assert summary is not None  # complete, indexed (perhaps with no message yet)
