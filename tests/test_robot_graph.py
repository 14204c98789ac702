"""A good citizen of a robot's graph (issue 10), each over real DDS from another process: the
launcher and a closed terminal, two namespaced nodes, wall-clock stamps, an outside /clock
(paced and lock-step), the solids' poses and markers for subscribers with their own QoS, and a
recording killed with SIGKILL, recovered, then read by rosbags' AnyReader."""
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy,
                       qos_profile_sensor_data)
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import PointCloud2
from visualization_msgs.msg import Marker, MarkerArray

import msg_adapters as ma
from ros_probe import REPO, Probe, child_env, domain_id, start_node, stop

FLAME_SIM = str(REPO / ".venv" / "bin" / "flame-sim")
PLATE_SCENE = REPO / "tests" / "data" / "plate_scene.yaml"
TRANSIENT_LOCAL = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)


# ---------------------------------------------------------------- helpers
def children_of(pid: int) -> list:
    kids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                kids.append(int(entry.name))
    return kids


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


class Statuses:
    """Every DiagnosticStatus received: (wall time, header stamp ns, name, hardware_id, level,
    message, values)."""

    def __init__(self, probe):
        self.items = []
        self.lock = threading.Lock()
        probe.node.create_subscription(DiagnosticArray, "/diagnostics", self._on, 10)

    def _on(self, msg):
        stamp = ma.nanoseconds_from_time(msg.header.stamp)
        with self.lock:
            for s in msg.status:
                self.items.append((time.monotonic(), stamp, s.name, s.hardware_id, s.level[0],
                                   s.message, {kv.key: kv.value for kv in s.values}))

    def named(self, name, since=0.0):
        with self.lock:
            return [i for i in self.items if i[2] == name and i[0] >= since]


def launch(domain, log_path, *arguments):
    log = open(log_path, "w")
    return subprocess.Popen([sys.executable, "-m", "launch_scripts.launcher", *arguments],
                            cwd=REPO, env=child_env(domain), stdout=log,
                            stderr=subprocess.STDOUT)


def set_params(probe, node_fqn, **values):
    client = probe.node.create_client(SetParameters, f"{node_fqn}/set_parameters")
    msgs = [Parameter(k, value=v).to_parameter_msg() for k, v in values.items()]
    return probe.call(client, SetParameters.Request(parameters=msgs)).results


# ---------------------------------------------------------------- processes
@pytest.mark.parametrize("how", ["sighup", "sigkill"])
def test_launcher_leaves_no_orphan(tmp_path, how):
    """SIGHUP (a closed terminal) to the launcher stops every child cleanly; SIGKILL to the
    launcher stops them too (their parent-death signal), and nothing publishes afterwards."""
    domain = domain_id(11 if how == "sighup" else 12)
    log_path = tmp_path / "launch.log"
    proc = launch(domain, log_path, "passing_plate", "publish_rate_hz:=10.0",
                  f"scene:={PLATE_SCENE}")
    probe = Probe(domain, f"probe_{how}")
    try:
        probe.wait_first_cloud(proc)
        kids = probe.wait_for(lambda: len(k := children_of(proc.pid)) == 2 and k, 30.0,
                              "the node and the driver as children")
        probe.wait_for(lambda: "plate_driver" in probe.node.get_node_names(), 30.0,
                       "the driver in the graph")
        if how == "sighup":
            proc.send_signal(signal.SIGHUP)
            assert proc.wait(40) == 0
        else:
            proc.kill()
            proc.wait(10)
        probe.wait_for(lambda: not any(alive(k) for k in kids), 30.0,
                       "every child of the launcher to exit")
        t0 = time.monotonic()
        time.sleep(2.0)
        assert not probe.clouds_since(t0), "clouds after the launcher was stopped"
        assert not {"flame_sim", "plate_driver"} & set(probe.node.get_node_names())
    finally:
        if proc.poll() is None:
            proc.kill()
        for k in children_of(proc.pid):
            os.kill(k, signal.SIGKILL)
        probe.close()
    text = log_path.read_text()
    assert text.count("shutting down") == 2, text[-3000:]   # both stopped cleanly
    assert "Traceback" not in text, text[-3000:]


# ---------------------------------------------------------------- names
def test_two_namespaced_nodes_keep_apart(tmp_path):
    """/a and /b: their own topics, diagnostics named after each node, and one /clock: the
    node whose name sorts later stops publishing it, says so, and time no longer jumps."""
    domain = domain_id(13)
    params = {"publish_clock": True, "publish_rate_hz": 10.0}
    a = start_node(domain, tmp_path / "a.log", params, ros_args=["-r", "__ns:=/a"])
    b = start_node(domain, tmp_path / "b.log", params, ros_args=["-r", "__ns:=/b"])
    probe = Probe(domain, "probe_ns")
    statuses = Statuses(probe)
    clocks, got = [], {"/a": 0, "/b": 0}
    probe.node.create_subscription(Clock, "/clock", lambda m: clocks.append(
        (time.monotonic(), ma.nanoseconds_from_time(m.clock))), 10)
    for ns in got:
        probe.node.create_subscription(PointCloud2, f"{ns}/flame/points",
                                       lambda m, ns=ns: got.__setitem__(ns, got[ns] + 1), 10)
    try:
        probe.wait_for(lambda: got["/a"] and got["/b"], 180.0, "clouds from both nodes")
        for ns in ("/a", "/b"):
            assert probe.node.count_publishers(f"{ns}/flame/points") == 1
            item = probe.wait_for(lambda: statuses.named(f"{ns}/flame_sim: simulation"), 10.0,
                                  f"diagnostics of {ns}/flame_sim")[-1]
            assert item[3] == f"{ns}/flame_sim"   # hardware_id
        probe.wait_for(lambda: probe.node.count_publishers("/clock") == 1, 20.0,
                       "a single /clock publisher")
        warned = probe.wait_for(lambda: [i for i in statuses.named("/b/flame_sim: simulation")
                                         if "/clock is also published by /a/flame_sim"
                                         in i[5]], 10.0, "/b's diagnostics naming /a")
        assert warned[-1][4] == ma.WARN
        t0 = time.monotonic()
        time.sleep(3.0)
        recent = [c for t, c in clocks if t >= t0]
        assert len(recent) > 10
        assert all(y >= x for x, y in zip(recent, recent[1:])), "/clock went backwards"
        assert a.poll() is None and b.poll() is None
    finally:
        rc = [stop(p) for p in (a, b)]
        probe.close()
    assert rc == [0, 0]
    log_b = (tmp_path / "b.log").read_text()
    assert "/b/flame_sim stopped publishing /clock" in log_b, log_b[-2000:]


# ---------------------------------------------------------------- time, solids, QoS
def test_wall_stamps_solids_and_subscribers_with_their_own_qos(tmp_path):
    """By default every message is stamped with wall time; solids/<name>/state comes at the
    cloud's rate to a best-effort subscriber; solids/markers reaches a late transient-local
    subscriber; durability:=transient_local serves a transient-local cloud subscriber; a
    quaternion of norm 5 is named and normalised; an empty frame_id is refused."""
    domain = domain_id(14)
    proc = start_node(domain, tmp_path / "node.log", {
        "scene": str(PLATE_SCENE), "publish_rate_hz": 10.0, "durability": "transient_local"})
    probe = Probe(domain, "probe_qos")
    statuses = Statuses(probe)
    states, latched = [], []
    probe.node.create_subscription(PoseStamped, "solids/plate/state",
                                   lambda m: states.append(m), qos_profile_sensor_data)
    probe.node.create_subscription(PointCloud2, "flame/points",
                                   lambda m: latched.append(m.header.stamp), TRANSIENT_LOCAL)
    pose_pub = probe.node.create_publisher(PoseStamped, "solids/plate/pose", 10)
    try:
        first = probe.wait_first_cloud(proc)
        assert abs(first.t - time.time()) < 10.0, "stamps are not wall time"
        probe.wait_for(lambda: len(latched) > 3, 10.0, "clouds on a transient-local QoS")
        diag = probe.wait_for(lambda: statuses.named("/flame_sim: simulation"), 10.0,
                              "/diagnostics")[-1]
        assert abs(diag[1] * 1e-9 - time.time()) < 10.0
        t0 = time.monotonic()
        for _ in range(30):
            pose_pub.publish(ma.pose_stamped([0.01, 0.0, 0.04], [0.0, 0.0, 0.0, 5.0], "world"))
            time.sleep(0.1)
        clouds = probe.clouds_since(t0)
        recent = [s for s in states[-10:]]
        cloud_stamps = {c.stamp_ns for c in clouds}
        assert sum(ma.nanoseconds_from_time(s.header.stamp) in cloud_stamps
                   for s in recent) >= 8, "state stamps are not the clouds' stamps"
        last = recent[-1]
        assert last.header.frame_id == "world"
        assert (last.pose.position.x, last.pose.position.z) == pytest.approx((0.01, 0.04))
        assert last.pose.orientation.w == pytest.approx(1.0)
        assert len(states) >= 0.7 * len(clouds)
        # a viewer that starts now still gets the scene's shapes
        markers = []
        probe.node.create_subscription(MarkerArray, "solids/markers",
                                       lambda m: markers.append(m), TRANSIENT_LOCAL)
        arr = probe.wait_for(lambda: markers and markers[-1], 10.0, "solids/markers")
        shapes = {m.text: (m.type, round(m.scale.x, 6), round(m.scale.y, 6),
                           round(m.scale.z, 6)) for m in arr.markers}
        assert shapes == {"wick": (Marker.CYLINDER, 0.006, 0.006, 0.006),
                          "wax": (Marker.CYLINDER, 0.02, 0.02, 0.006),
                          "plate": (Marker.CUBE, 0.036, 0.024, 0.003)}
        assert all(m.header.frame_id == "world" for m in arr.markers)
        plate = next(m for m in arr.markers if m.text == "plate")
        assert plate.pose.position.x == pytest.approx(0.01)
        results = set_params(probe, "/flame_sim", frame_id="")
        assert not results[0].successful and "empty" in results[0].reason
    finally:
        rc = stop(proc)
        probe.close()
    assert rc == 0
    log = (tmp_path / "node.log").read_text()
    assert "/solids/plate/pose: orientation quaternion has norm 5, not 1; used normalised" \
        in log, log[-2000:]
    bad = start_node(domain, tmp_path / "bad.log", {"frame_id": "''"})
    assert bad.wait(60) == 2
    assert "frame_id: must not be empty" in (tmp_path / "bad.log").read_text()


def publish_clock_ticks(node, start_ns, step_ns, count, pause_s):
    pub = node.create_publisher(Clock, "/clock", 10)
    deadline = time.monotonic() + 20.0
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        time.sleep(0.05)   # the node's clock subscription first: ticks before it are lost
    time.sleep(1.0)
    values = [start_ns + k * step_ns for k in range(count)]
    for v in values:
        pub.publish(Clock(clock=ma.time_from_nanoseconds(v)))
        time.sleep(pause_s)
    for _ in range(5):   # the last reading again (no increment), in case one was lost
        pub.publish(Clock(clock=ma.time_from_nanoseconds(values[-1])))
        time.sleep(0.05)
    return pub, values


def sim_time(item) -> float:
    """The status's simulation time; NaN while the node is still starting (no statistics)."""
    return float(item[6].get("sim_time_s", "nan"))


DIAG_NAME = "/flame_sim: simulation"


def node_waiting_for_clock(tmp_path, domain, params, probe_name):
    """A use_sim_time node, started and compiled, saying in /diagnostics that it waits."""
    proc = start_node(domain, tmp_path / "node.log", {"use_sim_time": True, **params})
    probe = Probe(domain, probe_name)
    statuses = Statuses(probe)
    try:
        probe.wait_for(lambda: any("waiting for /clock" in i[5]
                                   for i in statuses.named(DIAG_NAME)),
                       180.0, "diagnostics waiting for /clock")
    except BaseException:
        proc.kill()
        probe.close()
        raise
    return proc, probe, statuses


def test_outside_clock_paces_the_simulation(tmp_path):
    """use_sim_time: before any /clock, /diagnostics keeps reporting "waiting for /clock" and
    no cloud is sent; then clouds are stamped with the outside clock, the simulation runs at
    the requested factor of it, and stops when it stops, while /diagnostics goes on."""
    proc, probe, statuses = node_waiting_for_clock(
        # a quarter of the outside clock: a slow or busy machine still keeps up with that (at
        # 0.5 a fresh clone tested beside a study reached 0.27, on a machine whose node runs
        # the candle at 0.95 of real time when idle), and a node that ignored the factor or
        # the clock would still be far off
        tmp_path, domain_id(15), {"publish_rate_hz": 10.0, "real_time_factor": 0.25},
        "probe_clock")
    name = DIAG_NAME
    try:
        t0 = time.monotonic()
        time.sleep(2.5)
        assert len(statuses.named(name, t0)) >= 2 and not probe.clouds
        start = 5000 * 10**9
        _, values = publish_clock_ticks(probe.node, start, 10**7, 600, 0.01)
        clouds = list(probe.clouds)
        assert len(clouds) > 10
        stamps = [c.stamp_ns for c in clouds]
        assert all(start <= s <= values[-1] for s in stamps)
        assert all(b > a for a, b in zip(stamps, stamps[1:]))
        running = [i for i in statuses.named(name) if i[1] >= start and i[5] != "starting"]
        span = [i for i in running if i[1] >= running[0][1] + 10**9]
        ratio = (sim_time(span[-1]) - sim_time(span[0])) / ((span[-1][1] - span[0][1]) * 1e-9)
        # never ahead of the requested factor; at it, unless the node says it is falling
        # behind (a machine too busy to keep up must say so, not run slow in silence)
        behind = any(i[6].get("falling_behind") == "true" for i in span)
        assert ratio <= 0.25 + 0.08, ratio
        assert ratio >= 0.25 - 0.08 or (behind and ratio > 0.0), (ratio, behind)
        time.sleep(1.0)
        t_stop = time.monotonic()
        time.sleep(2.5)
        assert not probe.clouds_since(t_stop), "clouds while the outside clock stands still"
        assert len(statuses.named(name, t_stop)) >= 2, "diagnostics went silent"
        # the outside simulation restarts its clock: the flame follows from there
        t_back = time.monotonic()
        publish_clock_ticks(probe.node, start, 10**7, 200, 0.01)
        again = probe.clouds_since(t_back)
        assert len(again) > 5 and all(start <= c.stamp_ns <= start + 2 * 10**9 for c in again)
    finally:
        rc = stop(proc)
        probe.close()
    assert rc == 0


def test_lock_step_advances_by_exactly_the_clock_increments(tmp_path):
    """lock_step: an outside clock five times faster than this machine can simulate; no time
    is dropped: the simulation ends exactly at the clock's advance, every cloud is stamped with
    a clock reading, and /diagnostics keeps reporting once the clock stops."""
    proc, probe, statuses = node_waiting_for_clock(
        tmp_path, domain_id(16), {"lock_step": True, "publish_rate_hz": 20.0}, "probe_lock")
    name = DIAG_NAME
    try:
        start = 7000 * 10**9
        # one reading first: the node's t = 0 frame is stamped with it
        publish_clock_ticks(probe.node, start, 10**7, 1, 0.0)
        first = probe.wait_first_cloud(proc, timeout=20.0)
        assert first.stamp_ns == start
        _, values = publish_clock_ticks(probe.node, start + 10**7, 10**7, 300, 0.002)
        advance = (values[-1] - start) * 1e-9
        done = probe.wait_for(lambda: [i for i in statuses.named(name)
                                       if abs(sim_time(i) - advance) < 1e-5], 60.0,
                              f"the simulation to reach {advance:.3f} s")
        assert done[-1][6]["clock_mode"] == "lock_step"
        published = {start, *values}
        assert all(c.stamp_ns in published for c in probe.clouds)
        t_stop = time.monotonic()
        time.sleep(2.5)
        later = statuses.named(name, t_stop)
        assert len(later) >= 2 and all(abs(sim_time(i) - advance) < 1e-5 for i in later)
    finally:
        rc = stop(proc)
        probe.close()
    assert rc == 0


# ---------------------------------------------------------------- recordings
def test_kill_9_then_recover_then_anyreader(tmp_path):
    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    domain = domain_id(17)
    bag = tmp_path / "killed.mcap"
    proc = start_node(domain, tmp_path / "node.log", {"publish_rate_hz": 10.0,
                                                      "mcap_path": str(bag)})
    probe = Probe(domain, "probe_kill")
    try:
        probe.wait_first_cloud(proc)
        time.sleep(3.5)   # chunks are flushed every second
        proc.kill()
        proc.wait(10)
    finally:
        probe.close()
    with pytest.raises(Exception):
        with AnyReader([bag], default_typestore=get_typestore(Stores.EMPTY)) as reader:
            list(reader.messages())
    replay = subprocess.run([FLAME_SIM, "replay", str(bag), "--rerun",
                             str(tmp_path / "x.rrd")], capture_output=True, text=True,
                            timeout=120)
    assert replay.returncode == 2 and "flame-sim recover" in replay.stderr, replay.stderr
    fixed = tmp_path / "fixed.mcap"
    out = subprocess.run([FLAME_SIM, "recover", str(bag), str(fixed)], capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["topics"]["/flame/points"] >= 10
    counts, widths = {}, []
    with AnyReader([fixed], default_typestore=get_typestore(Stores.EMPTY)) as reader:
        for conn, _stamp, raw in reader.messages():
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            if conn.topic == "/flame/points":
                widths.append(reader.deserialize(raw, conn.msgtype).width)
    assert counts == result["topics"]
    assert sum(counts.values()) == result["recovered_messages"]
    assert len(widths) == counts["/flame/points"] and max(widths) > 0
    with open(fixed, "rb") as fh:
        summary = make_reader(fh).get_summary()
    assert summary is not None and summary.statistics.message_count == sum(counts.values())
    assert not list(tmp_path.glob(".fixed.mcap.*"))   # no temporary file left behind


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGHUP])
def test_replay_reads_a_rosbag2_directory_and_an_interrupted_run_reports(tmp_path, sig):
    """`flame-sim run --mcap DIR` writes a rosbag2 directory; Ctrl-C (or a closed terminal)
    mid-run still prints the statistics so far and where the recording is; `flame-sim replay
    DIR` reads it."""
    bag = tmp_path / "run_bag"
    proc = subprocess.Popen([FLAME_SIM, "run", "--duration", "60", "--mcap", str(bag),
                             "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=child_env(1))
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (bag / "run_bag_0.mcap").is_file():
        time.sleep(0.2)
    time.sleep(3.0)
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 128 + sig, stderr
    stats = json.loads(stdout.strip().splitlines()[-1])
    assert stats["interrupted"] == sig.name and 0 < stats["sim_time_s"] < 60
    assert f"recordings closed: {bag}" in stderr and "Traceback" not in stderr
    out = subprocess.run([FLAME_SIM, "replay", str(bag), "--rerun", str(tmp_path / "b.rrd")],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout.strip().splitlines()[-1])["rerun_frames"] > 3
    assert np.isfinite(stats["max_temperature_k"])
