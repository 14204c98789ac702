"""`flame_sim_node`: the ROS 2 node around the engine; the only engine-side module with rclpy.

Threads (design note 10):
- the executor (main thread) runs subscriptions, services, parameter callbacks and timers; they
  validate inputs and hand them over through `_Mailbox` (latest value wins, so a flood cannot
  build a queue), never step the simulation;
- the simulation thread paces `Simulation.advance` against the wall clock in short chunks of
  steps (the compiled loop holds the GIL while it runs, so short chunks keep callbacks
  responsive), applies the handed-over inputs between chunks and hands each finished frame on;
- the publisher thread turns the newest finished frame into a PointCloud2 (and /clock) and
  publishes it, so a step never waits on serialisation or the network.

Topics are relative (a namespace or remap applies) except /clock and /diagnostics.
"""
from __future__ import annotations

import math
import os
import re
import signal
import sys
import threading
import time
from dataclasses import dataclass

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, Vector3Stamped
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)
from rclpy.exceptions import ParameterException
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import PointCloud2
from std_srvs.srv import SetBool, Trigger

import msg_adapters as ma
from flame_sim.cli import _config_overrides
from flame_sim.engine.config import DEFAULT_SCENE, SceneError, load_scene
from flame_sim.engine.model import FIELDS, ParameterError
from flame_sim.ros.sensor_outputs import SensorOutputs

NODE_NAME = "flame_sim"
POINTS_TOPIC = "flame/points"
WIND_TOPIC = "wind"

# Reliable + volatile + keep-last: matched by reliable and best-effort subscribers alike
# (RViz, Foxglove bridge, rosbag2, plain rclpy); volatile so late joiners get no stale clouds.
POINTS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
CLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)
DIAGNOSTICS_QOS = CLOCK_QOS
# Best-effort subscriptions match both best-effort and reliable publishers (a robot's pose
# stream is often best effort); only the newest input matters anyway.
INPUT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                       reliability=ReliabilityPolicy.BEST_EFFORT,
                       durability=DurabilityPolicy.VOLATILE)

CHUNK_WALL_S = 0.004      # aim of one advance() call: bounds how long a callback can wait
MAX_CHUNK_STEPS = 64
STATS_PERIOD_S = 0.5      # Simulation.statistics() costs masks and a percentile: not per frame
RTF_WINDOW_S = 2.0
FLOOD_RATE_HZ = 500.0     # more input messages per second than this on one topic is a flood
WARN_PERIOD_S = 2.0
# the engine is held at most one chunk, except while its kernels compile at start-up (up to a
# minute in a fresh checkout): callbacks then answer "busy" instead of blocking the executor
LOCK_TIMEOUT_S = 1.0
BUSY = "the engine is starting (compiling its kernels); try again in a moment"


def _node_parameters():
    """(name, default, description, range, read_only) of the node's own parameters."""
    return [
        ("scene", DEFAULT_SCENE, "shipped scene name (candle, burner, merge, passing_plate, "
         "wind) or a scene YAML path; fixed for the run", None, True),
        ("config_file", "", "YAML of model parameter overrides ({name: value} or "
         "{parameters: {...}}); fixed for the run", None, True),
        ("publish_rate_hz", 30.0, "flame/points frames per second of wall time [Hz]",
         (0.1, 1000.0), False),
        ("real_time_factor", 1.0, "simulated seconds per wall second requested [1]",
         (0.01, 100.0), False),
        ("frame_id", "world", "frame of flame/points; poses and wind must use it or ''",
         None, False),
        ("publish_clock", False, "publish the simulation time on /clock", None, False),
        ("rerun", "", "'' (off) | 'spawn' | a gRPC URL (rerun+http://...) | a path.rrd; "
         "fixed for the run", None, True),
        ("mcap_path", "", "record the node's topics to this MCAP file ('' = off); fixed "
         "for the run", None, True),
        ("seed", 0, "random seed of the scene's initial state; fixed for the run", None, True),
    ]


def _descriptor(name, default, description, unit="", rng=None, read_only=False,
                choices=None) -> ParameterDescriptor:
    shown_unit = f" [{unit}]" if unit and unit != "1" else ""
    d = ParameterDescriptor(name=name, description=description + shown_unit,
                            read_only=read_only)
    if isinstance(default, bool):
        d.type = ParameterType.PARAMETER_BOOL
    elif isinstance(default, int):
        d.type = ParameterType.PARAMETER_INTEGER
        if rng is not None and rng[0] is not None and rng[1] is not None:
            d.integer_range = [IntegerRange(from_value=int(rng[0]), to_value=int(rng[1]),
                                            step=1)]
    elif isinstance(default, float):
        d.type = ParameterType.PARAMETER_DOUBLE
        if rng is not None and rng[0] is not None and rng[1] is not None:
            d.floating_point_range = [FloatingPointRange(from_value=float(rng[0]),
                                                         to_value=float(rng[1]), step=0.0)]
    else:
        d.type = ParameterType.PARAMETER_STRING
    if choices:
        d.additional_constraints = "one of: " + ", ".join(choices)
    if unit:
        d.additional_constraints = (d.additional_constraints + "; " if d.additional_constraints
                                    else "") + f"unit: {unit}"
    return d


class _Throttle:
    """At most one warning per key per period, with the count of those held back."""

    def __init__(self, logger, period_s=WARN_PERIOD_S):
        self._logger = logger
        self._period = period_s
        self._last = {}
        self._held = {}
        self._lock = threading.Lock()
        self.counts = {}

    def warn(self, key: str, text: str):
        """key names the kind of problem; numbers and lists in it do not make it new."""
        key = re.sub(r"\[[^\]]*\]|[-+]?\d[\d.e+-]*", "#", key)
        now = time.monotonic()
        with self._lock:
            self.counts[key] = self.counts.get(key, 0) + 1
            if now - self._last.get(key, -math.inf) < self._period:
                self._held[key] = self._held.get(key, 0) + 1
                return
            held = self._held.pop(key, 0)
            self._last[key] = now
        suffix = f" (+{held} similar in the last {self._period:g} s)" if held else ""
        self._logger.warning(text + suffix)


class _Mailbox:
    """Inputs handed from callbacks to the simulation thread; the newest value wins."""

    def __init__(self):
        self._lock = threading.Lock()
        self.poses = {}
        self.wind = None
        self.wake = threading.Event()

    def put_pose(self, name, position, quaternion):
        with self._lock:
            self.poses[name] = (position, quaternion)
        self.wake.set()

    def put_wind(self, v):
        with self._lock:
            self.wind = v
        self.wake.set()

    def take(self):
        with self._lock:
            poses, wind = self.poses, self.wind
            self.poses, self.wind = {}, None
        return poses, wind


class _RateMeter:
    """Messages per second on one topic, to name a flood."""

    def __init__(self):
        self.t0 = time.monotonic()
        self.count = 0
        self.rate = 0.0

    def tick(self) -> float:
        self.count += 1
        now = time.monotonic()
        if now - self.t0 >= 0.5:
            self.rate = self.count / (now - self.t0)
            self.t0, self.count = now, 0
        return self.rate


@dataclass
class Frame:
    """A finished frame: copies, safe to read while the simulation goes on."""
    stamp_ns: int
    positions: np.ndarray
    temperature: np.ndarray
    fuel: np.ndarray
    ready_ns: int  # time.monotonic_ns() when the frame was finished (latency studies)
    poses: tuple = ()   # (name, position, quaternion) of every solid, for recordings
    wind: np.ndarray | None = None


class FramePublisher:
    """Builds and publishes flame/points (and /clock) from Frames on its own thread; the newest
    frame wins if publishing is slower than the simulation. Also used by bench/bench_node.py."""

    def __init__(self, node: Node, frame_id: str, publish_clock: bool, recorder=None,
                 latency_log: str | None = None):
        self.node = node
        self.frame_id = frame_id
        self.publish_clock = publish_clock
        self.recorder = recorder
        self.points_pub = node.create_publisher(PointCloud2, POINTS_TOPIC, POINTS_QOS)
        self.clock_pub = node.create_publisher(Clock, "/clock", CLOCK_QOS)
        self._cond = threading.Condition()
        self._frame = None
        self._stop = False
        self.published = 0
        self.dropped = 0
        self.build_s = 0.0
        self._latency = open(latency_log, "a") if latency_log else None
        self._thread = threading.Thread(target=self._loop, name="flame_sim.publish",
                                        daemon=True)
        self._thread.start()

    def submit(self, frame: Frame):
        with self._cond:
            if self._frame is not None:
                self.dropped += 1
            self._frame = frame
            self._cond.notify()

    def _loop(self):
        while True:
            with self._cond:
                while self._frame is None and not self._stop:
                    self._cond.wait()
                if self._stop:
                    return
                frame, self._frame = self._frame, None
            try:
                self._publish(frame)
            except Exception as exc:  # a publishing error must not end the node's output
                self.node.get_logger().error(f"publishing a frame failed: {exc!r}")

    def _publish(self, frame: Frame):
        t0 = time.perf_counter()
        msg = ma.pointcloud_from_flame(frame.positions, frame.temperature, frame.fuel,
                                       self.frame_id, frame.stamp_ns)
        self.build_s = time.perf_counter() - t0
        self.points_pub.publish(msg)
        if self.publish_clock:
            self.clock_pub.publish(Clock(clock=ma.time_from_nanoseconds(frame.stamp_ns)))
        self.published += 1
        if self._latency is not None:
            self._latency.write(f"{frame.stamp_ns} {frame.ready_ns} {time.monotonic_ns()} "
                                f"{msg.width}\n")
            self._latency.flush()
        if self.recorder is not None:
            self._record(frame, msg)

    def _record(self, frame, msg):
        """What a live subscriber sees, stamped with simulation time (as flame-sim run
        --mcap records it): /clock, flame/points, every solid's pose, the wind."""
        stamp = frame.stamp_ns
        rec = self.recorder
        resolve = self.node.resolve_topic_name
        rec.write("/clock", Clock(clock=ma.time_from_nanoseconds(stamp)), stamp)
        rec.write(resolve(POINTS_TOPIC), msg, stamp)
        for name, position, quaternion in frame.poses:
            rec.write(resolve(f"solids/{name}/pose"),
                      ma.pose_stamped(position, quaternion, self.frame_id, stamp), stamp)
        if frame.wind is not None:
            rec.write(resolve(WIND_TOPIC), ma.vector3_stamped(frame.wind, self.frame_id, stamp),
                      stamp)

    def close(self):
        with self._cond:
            self._stop = True
            self._cond.notify()
        self._thread.join(timeout=5.0)
        if self._latency is not None:
            self._latency.close()


class _LockedRecorder:
    """Writes from the publisher thread and the diagnostics timer, one at a time; a failing
    recorder stops recording, never the node."""

    def __init__(self, recorder, logger):
        self._rec = recorder
        self._lock = threading.Lock()
        self._logger = logger
        self._failed = False

    def write(self, topic, msg, stamp_ns):
        with self._lock:
            if self._failed:
                return
            try:
                self._rec.write(topic, msg, int(stamp_ns))
            except Exception as exc:  # recording is optional; the live topics go on
                self._failed = True
                self._logger.error(f"mcap: writing {topic} failed, recording stops: {exc!r}")

    def close(self):
        with self._lock:
            self._rec.close()


class FlameSimNode(Node):
    """Node `flame_sim`: see docs/NODE.md for the interface."""

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        self.throttle = _Throttle(self.get_logger())
        self._declare_node_parameters()
        self.scene = self._load_scene_and_declare_model()
        self.frame_id = self.get_parameter("frame_id").value
        self.publish_rate_hz = float(self.get_parameter("publish_rate_hz").value)
        self.real_time_factor = float(self.get_parameter("real_time_factor").value)

        from flame_sim.engine.simulation import Simulation
        self.sim = Simulation(self.scene, seed=int(self.get_parameter("seed").value))
        # recorders before the first step: a spawned viewer starts before numba's threads
        self.recorder = self._open_mcap(self.get_parameter("mcap_path").value)
        self.rerun = self._open_rerun(self.get_parameter("rerun").value)
        self.sim_lock = threading.Lock()
        self.mailbox = _Mailbox()
        self._stop = threading.Event()
        self.failed = False
        self._paused = False
        self._rebase = True
        self._emit_now = False
        self._stats = {}
        self._pace = {"real_time_factor": 0.0, "step_time_ms": 0.0, "falling_behind": False,
                      "backlog_drops": 0, "chunk_steps": 1, "ready": False}
        self._pace_lock = threading.Lock()

        self.publisher = FramePublisher(self, self.frame_id,
                                        bool(self.get_parameter("publish_clock").value),
                                        self.recorder, os.environ.get("FLAME_SIM_LATENCY_LOG"))
        self.sensors = SensorOutputs(self, self.sim, self.recorder)
        self.diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", DIAGNOSTICS_QOS)
        self.kinematic = [s.name for s in self.scene.solids if s.kinematic]
        self._meters = {}
        for name in self.kinematic:
            self.create_subscription(PoseStamped, f"solids/{name}/pose",
                                     lambda msg, n=name: self._on_pose(n, msg), INPUT_QOS)
        self.create_subscription(Vector3Stamped, WIND_TOPIC, self._on_wind, INPUT_QOS)
        self.create_service(Trigger, "~/reset", self._on_reset)
        self.create_service(SetBool, "~/pause", self._on_pause)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.create_timer(1.0, self._publish_diagnostics)
        self.create_timer(1.0, self._check_unknown_solid_topics)
        self._solid_topic = re.compile(
            "^" + re.escape(self.resolve_topic_name("solids").rstrip("/")) + r"/([^/]+)/pose$")

        self._thread = threading.Thread(target=self._run_guarded, name="flame_sim.sim",
                                        daemon=True)
        self._thread.start()
        self.get_logger().info(
            f"scene {self.scene.name!r}: {self.sim.n} particles, kinematic solids "
            f"{self.kinematic or 'none'}; publishing {self.resolve_topic_name(POINTS_TOPIC)} "
            f"at {self.publish_rate_hz:g} Hz in frame {self.frame_id!r}")

    # ------------------------------------------------------------- parameters
    def _declare_node_parameters(self):
        for name, default, desc, rng, ro in _node_parameters():
            self.declare_parameter(name, default, _descriptor(name, default, desc, rng=rng,
                                                              read_only=ro))

    def _load_scene_and_declare_model(self):
        scene_name = self.get_parameter("scene").value
        base = _config_overrides(self.get_parameter("config_file").value or None)
        scene = load_scene(scene_name, base)
        overrides = dict(base)
        for name, f in FIELDS.items():
            meta = f.metadata
            default = getattr(scene.parameters, name)
            desc = _descriptor(name, default, meta["description"], meta["unit"],
                               (meta["min"], meta["max"]),
                               read_only=False, choices=meta["choices"])
            if not meta["runtime"]:
                desc.description += "; fixed for a run (set at start-up)"
            value = self.declare_parameter(name, default, desc).value
            if value != default:
                overrides[name] = value
        return load_scene(scene_name, overrides) if overrides != base else scene

    def _on_set_parameters(self, params) -> SetParametersResult:
        model, node = {}, {}
        for p in params:
            if p.name in FIELDS:
                value = p.value
                kind = type(FIELDS[p.name].default)
                if kind is float and isinstance(value, int) and not isinstance(value, bool):
                    value = float(value)
                model[p.name] = value
            else:
                node[p.name] = p.value
        if "frame_id" in node and not isinstance(node["frame_id"], str):
            return SetParametersResult(successful=False, reason="frame_id: expected a string")
        if model:
            if not self.sim_lock.acquire(timeout=LOCK_TIMEOUT_S):
                return SetParametersResult(successful=False, reason=BUSY)
            try:
                self.sim.set_parameters(**model)  # all-or-nothing, checked by the engine
            except (ParameterError, ValueError) as exc:
                self.throttle.warn(f"parameter:{exc}", f"parameter change refused: {exc}")
                return SetParametersResult(successful=False, reason=str(exc))
            finally:
                self.sim_lock.release()
        if "frame_id" in node:
            self.frame_id = node["frame_id"]
            self.publisher.frame_id = self.frame_id
        if "publish_clock" in node:
            self.publisher.publish_clock = bool(node["publish_clock"])
        if "publish_rate_hz" in node:
            self.publish_rate_hz = float(node["publish_rate_hz"])
        if "real_time_factor" in node:
            self.real_time_factor = float(node["real_time_factor"])
            self._rebase = True
        self.mailbox.wake.set()
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------- recorders
    def _open_mcap(self, path):
        if not path:
            return None
        try:
            from flame_sim.io.recording import McapRecorder
            try:
                from flame_sim.io.recording import SCENE_METADATA, scene_metadata
                meta = {SCENE_METADATA: scene_metadata(self.sim, self.frame_id)}
            except ImportError:  # older recording module: no scene record for replay
                meta = None
            rec = McapRecorder(path, metadata=meta) if meta else McapRecorder(path)
            self.get_logger().info(f"recording to {path!r}")
            return _LockedRecorder(rec, self.get_logger())
        except Exception as exc:  # ImportError or a bad path: live topics still work
            self.get_logger().error(f"mcap_path {path!r}: recording disabled: {exc!r}")
            return None

    def _open_rerun(self, target):
        if not target:
            return None
        try:
            from flame_sim.io.recording import RerunSink
            return RerunSink.from_target(target)
        except Exception as exc:
            self.get_logger().error(f"rerun {target!r}: viewer disabled: {exc!r}")
            return None

    # ------------------------------------------------------------- inputs
    def _accepted_frames(self):
        return ("", self.frame_id)

    def _flood_check(self, topic):
        rate = self._meters.setdefault(topic, _RateMeter()).tick()
        if rate > FLOOD_RATE_HZ:
            self.throttle.warn(f"flood:{topic}", f"{topic}: message flood ({rate:.0f} msg/s); "
                               "only the newest message is used")

    def _on_pose(self, name, msg):
        topic = f"solids/{name}/pose"
        self._flood_check(topic)
        try:
            position, quaternion = ma.pose_from_msg(msg, self._accepted_frames(), what=topic)
        except ValueError as exc:
            self.throttle.warn(f"pose:{exc}", f"{exc}; pose refused")
            return
        self.mailbox.put_pose(name, position, quaternion)

    def _on_wind(self, msg):
        self._flood_check(WIND_TOPIC)
        try:
            v = ma.wind_from_msg(msg, self._accepted_frames(), self.sim.MAX_WIND_M_S)
        except ValueError as exc:
            self.throttle.warn(f"wind:{exc}", f"{exc}; wind refused")
            return
        self.mailbox.put_wind(v)

    def _sim_time_ns(self):
        return round(self.sim.time * 1e9)

    def _apply_inputs(self):
        """Simulation thread, between chunks: the engine re-checks each input."""
        poses, wind = self.mailbox.take()
        for name, (position, quaternion) in poses.items():
            try:
                self.sim.drive_solid(name, position, quaternion)
            except ValueError as exc:
                self.throttle.warn(f"pose:{exc}", f"solids/{name}/pose refused: {exc}")
        if wind is not None:
            try:
                self.sim.set_wind(wind)
            except ValueError as exc:
                self.throttle.warn(f"wind:{exc}", f"wind refused: {exc}")

    def _check_unknown_solid_topics(self):
        """A pose topic for a solid this scene cannot be driven by is named in a warning."""
        for topic, _types in self.get_topic_names_and_types():
            m = self._solid_topic.match(topic)
            if not m or m.group(1) in self.kinematic or not self.count_publishers(topic):
                continue
            name = m.group(1)
            why = ("is not kinematic" if name in self.sim.bodies else "does not exist")
            self.throttle.warn(f"unknown:{name}",
                               f"{topic}: solid {name!r} {why} in scene {self.scene.name!r} "
                               f"(drivable: {', '.join(self.kinematic) or 'none'}); "
                               "its poses are ignored")

    # ------------------------------------------------------------- services
    def _on_reset(self, request, response):
        if not self.sim_lock.acquire(timeout=LOCK_TIMEOUT_S):
            response.success, response.message = False, BUSY
            return response
        try:
            self.sim.reset()
            self.mailbox.take()  # inputs sent before the reset belong to the old run
        finally:
            self.sim_lock.release()
        self._rebase = True
        self._emit_now = True
        self.mailbox.wake.set()
        response.success = True
        response.message = f"scene {self.scene.name!r} restarted at t = 0"
        self.get_logger().info(response.message)
        return response

    def _on_pause(self, request, response):
        self._paused = bool(request.data)
        self._rebase = True
        self.mailbox.wake.set()
        response.success = True
        response.message = ("paused" if self._paused else "running") + f" at t = " \
            f"{self.sim.time:.4f} s"
        return response

    # ------------------------------------------------------------- diagnostics
    def _publish_diagnostics(self):
        with self._pace_lock:
            stats = dict(self._stats)
            pace = dict(self._pace)
        requested = self.real_time_factor
        extra = {
            "real_time_factor": pace["real_time_factor"],
            "requested_real_time_factor": requested,
            "step_time_ms": pace["step_time_ms"],
            "falling_behind": pace["falling_behind"],
            "backlog_drops": pace["backlog_drops"],
            "paused": self._paused,
            "frames_published": self.publisher.published,
            "frames_dropped": self.publisher.dropped,
            "cloud_build_ms": 1e3 * self.publisher.build_s,
            "inputs_refused": sum(self.throttle.counts.values()),
        }
        level, message = ma.OK, "running"
        if not pace["ready"]:
            level, message = ma.WARN, "starting (compiling the engine's kernels)"
        elif self._paused:
            message = "paused"
        elif not stats.get("finite", True):
            level, message = ma.ERROR, "simulation state is not finite"
        elif pace["falling_behind"]:
            level = ma.WARN
            message = (f"falling behind: real-time factor {pace['real_time_factor']:.2f} of "
                       f"{requested:g} requested; running as fast as it can")
        msg = ma.diagnostics_from_statistics(stats, self._sim_time_ns(), level=level,
                                             message=message, extra=extra)
        self.diag_pub.publish(msg)
        if self.recorder is not None and pace["ready"]:
            self.recorder.write("/diagnostics", msg, self._sim_time_ns())

    # ------------------------------------------------------------- simulation thread
    def _run_guarded(self):
        try:
            self._run()
        except Exception as exc:  # report, and stop the node rather than hang silently
            self.get_logger().fatal(f"simulation thread failed: {exc!r}")
            self.failed = True
            self._stop.set()

    def _snapshot_stats(self):
        stats = self.sim.statistics()
        with self._pace_lock:
            self._stats = stats

    def _emit_frame(self):
        x, t, f = self.sim.flame_particles()
        poses = ()
        if self.recorder is not None:
            poses = tuple((name, b.position.copy(), b.orientation.copy())
                          for name, b in self.sim.bodies.items())
        frame = Frame(self._sim_time_ns(), x, t, f, time.monotonic_ns(), poses,
                      self.sim.wind.copy())
        self.publisher.submit(frame)
        self.sensors.on_frame(self.sim)
        if self.rerun is not None:
            try:
                self.rerun.on_frame(self.sim)
            except Exception as exc:
                self.get_logger().error(f"rerun: logging failed, viewer stops: {exc!r}")
                self.rerun = None

    def _run(self):
        sim = self.sim
        with self.sim_lock:
            sim.advance(0.0)  # compiles (or loads the numba cache) without changing the state
            self._snapshot_stats()
        with self._pace_lock:
            self._pace["ready"] = True
        chunk_steps = 4
        step_wall = 1e-3
        window = []          # (wall, sim time) samples for the achieved real-time factor
        last_stats = 0.0
        behind_until = 0.0
        drops = 0
        origin_wall = origin_sim = 0.0
        next_frame_wall = time.monotonic()
        with self.sim_lock:
            self._emit_frame()
        while not self._stop.is_set():
            now = time.monotonic()
            if self._rebase:
                self._rebase = False
                origin_wall, origin_sim = now, sim.time
                next_frame_wall = now + 1.0 / self.publish_rate_hz
                window.clear()
            if self._paused:
                with self.sim_lock:
                    self._apply_inputs()
                    if self._emit_now:  # a reset while paused: show the new t = 0 state
                        self._emit_now = False
                        self._emit_frame()
                self.mailbox.wake.wait(0.05)
                self.mailbox.wake.clear()
                self._rebase = True
                continue
            rtf = self.real_time_factor
            period = 1.0 / self.publish_rate_hz
            target = origin_sim + (next_frame_wall - origin_wall) * rtf
            # advance toward this frame's target, or until its wall deadline passes
            while not self._stop.is_set() and not self._rebase and not self._paused:
                remaining = target - sim.time
                if remaining <= 1e-12 or time.monotonic() >= next_frame_wall:
                    break
                t0 = time.perf_counter()
                with self.sim_lock:
                    self._apply_inputs()
                    steps = sim.advance(remaining, max_steps=chunk_steps)
                wall = time.perf_counter() - t0
                if steps:
                    step_wall = 0.8 * step_wall + 0.2 * wall / steps
                    chunk_steps = int(min(MAX_CHUNK_STEPS, max(1, CHUNK_WALL_S / step_wall)))
            if self._rebase or self._paused:
                continue
            # ahead of the wall clock: wait for the frame time. Inputs stay in the mailbox
            # until the next chunk: two poses applied at one simulation time would make the
            # second a teleport (no time between them), and the solid would lose its velocity.
            while not self._stop.is_set() and not self._rebase and not self._paused:
                delay = next_frame_wall - time.monotonic()
                if delay <= 0:
                    break
                if self.mailbox.wake.wait(min(delay, 0.02)):
                    self.mailbox.wake.clear()
            if self._rebase:
                continue
            now = time.monotonic()
            with self.sim_lock:
                self._emit_frame()
                if now - last_stats >= STATS_PERIOD_S:
                    last_stats = now
                    self._snapshot_stats()
            window.append((now, sim.time))
            while window and now - window[0][0] > RTF_WINDOW_S:
                window.pop(0)
            achieved = ((window[-1][1] - window[0][1]) / (window[-1][0] - window[0][0])
                        if len(window) > 2 else rtf)
            backlog = origin_sim + (now - origin_wall) * rtf - sim.time
            if backlog > max(0.1 * rtf, 3 * period * rtf):
                # cannot keep up: forget the backlog, run at what the machine can
                origin_wall, origin_sim = now, sim.time
                drops += 1
                behind_until = now + RTF_WINDOW_S
            next_frame_wall = max(next_frame_wall + period, now)
            with self._pace_lock:
                self._pace.update(real_time_factor=achieved, step_time_ms=1e3 * step_wall,
                                  falling_behind=now < behind_until or achieved < 0.9 * rtf,
                                  backlog_drops=drops, chunk_steps=chunk_steps)

    # ------------------------------------------------------------- shutdown
    def shutdown(self):
        self._stop.set()
        self.mailbox.wake.set()
        self._thread.join(timeout=10.0)
        self.publisher.close()
        self.sensors.close()
        for name, sink in (("mcap", self.recorder), ("rerun", self.rerun)):
            if sink is None:
                continue
            try:
                sink.close()
            except Exception as exc:
                self.get_logger().error(f"{name}: closing failed: {exc!r}")
        return not self._thread.is_alive()


def main(argv=None) -> int:
    argv = sys.argv if argv is None else argv
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()

    def on_signal(signum, _frame):
        stop.set()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    try:
        node = FlameSimNode()
    except (SceneError, ParameterError, ValueError, ParameterException) as exc:
        print(f"flame_sim_node: error: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while not stop.is_set() and not node._stop.is_set():
            executor.spin_once(timeout_sec=0.1)
    finally:
        node.get_logger().info("shutting down")
        clean = node.shutdown()
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown()
    code = 1 if node.failed else 0
    if not clean:  # the simulation thread is stuck in compiled code: do not wait on it
        os._exit(code)
    return code


if __name__ == "__main__":
    sys.exit(main())
