"""`flame-sim replay`: into a subscriber in another process (every message, in order, with the
recorded spacing; --rate; --loop and Ctrl-C), into Rerun, and refusing bad files cleanly."""
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import msg_adapters as ma
from flame_sim.io.recording import McapRecorder
from test_recording import assert_rrd_holds_the_contract, flame_sim_run, rrd_contents, run_env

REPO = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent

# a subscriber in its own process: prints 'ready' once subscribed, then one JSON line per
# message: topic, receive time (monotonic), and the value that identifies the message
SUBSCRIBER = r"""
import json, sys, time
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy
from geometry_msgs.msg import Vector3Stamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import PointCloud2
want, timeout = int(sys.argv[1]), float(sys.argv[2])
rclpy.init()
node = rclpy.create_node("replay_probe")
qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=200,
                 reliability=ReliabilityPolicy.RELIABLE)
got = []
def on(topic, key):
    return lambda m: got.append((topic, time.monotonic(), key(m)))
node.create_subscription(Vector3Stamped, "/wind", on("/wind", lambda m: m.vector.x), qos)
node.create_subscription(Clock, "/clock",
                         on("/clock", lambda m: m.clock.sec + 1e-9 * m.clock.nanosec), qos)
node.create_subscription(PointCloud2, "/flame/points", on("/flame/points", lambda m: m.width),
                         qos)
print("ready", flush=True)
end = time.monotonic() + timeout
while time.monotonic() < end and len(got) < want:
    rclpy.spin_once(node, timeout_sec=0.05)
for row in got:
    print(json.dumps(row), flush=True)
node.destroy_node()
rclpy.shutdown()
"""

# recorded spacing: 40 ms, with one 250 ms pause in the middle
OFFSETS_MS = [40 * i for i in range(12)] + [440 + 250 + 40 * i for i in range(12)]


def ros_env():
    env = run_env()
    env.update(ROS_DOMAIN_ID=str(150 + os.getpid() % 50),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    return env


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    path = tmp_path_factory.mktemp("replay") / "synthetic.mcap"
    rec = McapRecorder(path)
    t0 = 5 * 10**9
    for i, ms in enumerate(OFFSETS_MS):
        stamp = t0 + ms * 10**6
        n = i + 1
        cloud = ma.pointcloud_from_flame(np.full((n, 3), 0.01 * i), np.full(n, 1500.0),
                                         np.full(n, 0.5), "world", stamp)
        rec.write("/clock", ma.clock_from_seconds(stamp / 1e9), stamp)
        rec.write("/flame/points", cloud, stamp)
        rec.write("/wind", ma.vector3_stamped([float(i), 0.0, 0.0], "world", stamp), stamp)
    rec.close()
    return path


def start_subscriber(want, timeout):
    proc = subprocess.Popen([sys.executable, "-c", SUBSCRIBER, str(want), str(timeout)],
                            env=ros_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    assert proc.stdout.readline().strip() == "ready", proc.stderr.read()
    return proc


def collect(proc, timeout=60):
    out, err = proc.communicate(timeout=timeout)
    return [json.loads(line) for line in out.splitlines() if line.startswith("[")]


# the subscriber must also have matched the replay's publishers (a volatile reader drops what
# came before); on a busy 2-core machine that can take a second or two after the publisher
# side has matched
DELAY = ["--delay", "2"]


def replay(*args, **kw):
    return subprocess.run([str(BIN / "flame-sim"), "replay", *map(str, args)], cwd=REPO,
                          env=ros_env(), capture_output=True, text=True, **kw)


def test_replay_delivers_every_message_in_order_with_the_recorded_spacing(synthetic):
    n = len(OFFSETS_MS)
    sub = start_subscriber(3 * n, 30)
    out = replay(synthetic, *DELAY, timeout=60)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout.strip().splitlines()[-1])["published"] == 3 * n
    got = collect(sub)
    by_topic = {t: [(recv, key) for topic, recv, key in got if topic == t]
                for t in ("/wind", "/clock", "/flame/points")}
    assert [k for _, k in by_topic["/wind"]] == list(range(n))            # all, in order
    assert [k for _, k in by_topic["/flame/points"]] == list(range(1, n + 1))
    assert [round(k, 3) for _, k in by_topic["/clock"]] == [
        round(5 + ms / 1e3, 3) for ms in OFFSETS_MS]
    recv = np.array([r for r, _ in by_topic["/wind"]])
    elapsed_ms = 1e3 * (recv - recv[0])
    error = elapsed_ms - np.array(OFFSETS_MS)
    print(f"replay timing error: median {np.median(np.abs(error)):.2f} ms, "
          f"max {np.abs(error).max():.2f} ms over {n} messages")
    # receive times include the subscriber's own scheduling on a busy 2-core machine
    assert np.median(np.abs(error)) < 10, error
    assert np.percentile(np.abs(error), 90) < 40 and np.abs(error).max() < 150, error


def test_rate_scales_the_timing(synthetic):
    n = len(OFFSETS_MS)
    sub = start_subscriber(3 * n, 30)
    out = replay(synthetic, "--rate", 4, *DELAY, timeout=60)
    assert out.returncode == 0, out.stderr
    recv = [r for topic, r, _ in collect(sub) if topic == "/wind"]
    assert len(recv) == n
    span_ms = 1e3 * (recv[-1] - recv[0])
    assert abs(span_ms - OFFSETS_MS[-1] / 4) < 60, span_ms


def test_loop_repeats_until_interrupted(synthetic):
    n = len(OFFSETS_MS)
    sub = start_subscriber(3 * (n + 5), 30)  # counts all three topics
    proc = subprocess.Popen([str(BIN / "flame-sim"), "replay", str(synthetic), "--loop",
                             "--rate", "4", *DELAY], cwd=REPO, env=ros_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    got = collect(sub)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130 and "Traceback" not in err, err
    winds = [k for topic, _, k in got if topic == "/wind"]
    assert winds[:n] == list(range(n)) and winds[n:2 * n] == list(range(n))[:len(winds) - n]
    assert len(winds) > n


def test_replay_into_rerun(tmp_path):
    mcap, rrd = tmp_path / "run.mcap", tmp_path / "replayed.rrd"
    out = flame_sim_run("--duration", "0.4", "--mcap", str(mcap), "--json", timeout=240)
    assert out.returncode == 0, out.stderr
    frames = json.loads(out.stdout.strip().splitlines()[-1])["mcap_topics"]["/flame/points"]
    out = replay(mcap, "--rerun", rrd, timeout=120)
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["rerun_frames"] == frames["messages"]
    assert_rrd_holds_the_contract(rrd)
    entities = rrd_contents(rrd)[0]
    assert "Cylinders3D:radii" in entities["/world/solids/wick"]  # shapes from the metadata


@pytest.mark.parametrize("case", ["truncated", "foreign", "not_mcap", "missing", "corrupt",
                                  "rate", "delay"])
def test_bad_input_is_a_clear_error_not_a_traceback(tmp_path, synthetic, case):
    data = synthetic.read_bytes()
    path = tmp_path / f"{case}.mcap"
    args = [path]
    if case == "truncated":
        path.write_bytes(data[: len(data) * 2 // 3])
        expect = "truncated"
    elif case == "foreign":
        from mcap.writer import Writer
        with open(path, "wb") as fh:
            w = Writer(fh)
            w.start(profile="", library="test")
            sid = w.register_schema("thing", "jsonschema", b"{}")
            cid = w.register_channel("/things", "json", sid)
            w.add_message(cid, log_time=0, data=b"{}", publish_time=0)
            w.finish()
        expect = "not a ROS 2 recording"
    elif case == "not_mcap":
        path.write_text("name: candle\n")
        expect = "not an MCAP file"
    elif case == "missing":
        expect = "no such file"
    elif case == "corrupt":
        from mcap.reader import make_reader
        with open(synthetic, "rb") as fh:
            chunk = make_reader(fh).get_summary().chunk_indexes[0]
        damaged = bytearray(data)
        mid = chunk.chunk_start_offset + chunk.chunk_length // 2  # inside compressed data
        damaged[mid:mid + 64] = bytes(b ^ 0x5A for b in damaged[mid:mid + 64])
        path.write_bytes(bytes(damaged))
        expect = "error"
    elif case == "rate":
        args = [synthetic, "--rate", "0"]
        expect = "--rate"
    else:
        args = [synthetic, "--delay", "-1"]
        expect = "--delay"
    out = replay(*args, timeout=60)
    assert out.returncode == 2
    assert expect in out.stderr and "Traceback" not in out.stderr, out.stderr


def test_truncated_recording_still_yields_its_flushed_chunks(synthetic, tmp_path):
    # what the error message promises: the complete chunks of a cut-off file are readable
    from mcap.stream_reader import StreamReader
    rec_path = tmp_path / "flushed.mcap"
    rec = McapRecorder(rec_path, flush_interval_s=0.0)
    for i in range(10):
        rec.write("/wind", ma.vector3_stamped([i, 0, 0], "world", i), i)
    rec._file.flush()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(rec_path.read_bytes())
    rec.close()
    n = 0
    with open(cut, "rb") as fh:
        try:
            for record in StreamReader(fh, emit_chunks=False).records:
                n += type(record).__name__ == "Message"
        except Exception:
            pass
    assert n == 10
    out = replay(cut, timeout=60)
    assert out.returncode == 2 and "10 messages" in out.stderr, out.stderr
