"""The node's sensors: thermal camera, colour camera and probes (topics of DESIGN.md).

`SensorOutputs(node, sim, recorder)` owns the publishers, the parameters and the
camera-mount subscriptions, and a thread of its own. The simulation thread calls
`on_frame(sim)` with each finished frame (it holds the engine then): when a product is due (at
its rate, in wall time, on the grid of the node's frames, so at most publish_rate_hz) it
copies a Snapshot (a fraction of a millisecond) and hands it over, newest first; the sensor
render thread renders it and a publish thread publishes and records it. The simulation never
waits for a camera and never for a lock the render thread holds, and a slow camera only lowers
its own rate. The compiled renderers release the GIL (nogil). The render thread runs at the
priority `sensors_priority` sets (thread_priority.py; by default only on CPU time nothing else
wants), so on a busy machine the cameras, not the simulation, give way; it shares no lock with
the other threads (handoffs are single-slot deques, whose append and pop are atomic, and pose
and setting changes wait in a mailbox the render thread applies between frames), so a starved
render holds up nothing but itself. Publishing and the MCAP writes stay at normal priority.

Parameters (validated; a bad value is refused with a reason and nothing changes):
  sensors_enabled (bool, fixed for the run), sensors_priority ("idle" or "low", fixed for the
  run), {thermal,camera}_width, _height (px),
  _fov_deg (horizontal), _rate_hz, _position ([x, y, z] or [] for the default view of the
  flame), _orientation_xyzw ([x, y, z, w] or []), {thermal,camera}_frame_id (frame of the
  images), thermal_absorption_per_m (grey-gas kappa), probes (extra probes, fixed for the
  run: "name x y z" or "name x y z solid" in that solid's frame).
Topics: thermal/image (32FC1, K), thermal/camera_info, camera/image (rgb8),
camera/camera_info, probes/<name>/temperature (sensor_msgs/Temperature: Celsius),
probes/<name>/heat_flux (Vector3Stamped, W/m^2); subscriptions thermal/pose and camera/pose
(PoseStamped in the node's frame_id or '': the camera body, x forward, z up).
"""
from __future__ import annotations

import threading
import time
from collections import deque

import numpy as np
from geometry_msgs.msg import PoseStamped, Vector3Stamped
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)
from rclpy.exceptions import ParameterUninitializedException
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import CameraInfo, Image, Temperature

import msg_adapters as ma
from flame_sim.io.recording.sensor_feed import (CAMERA_FRAME_ID, THERMAL_FRAME_ID, SensorFeed,
                                                probe_topics, sensor_messages)
from flame_sim.sensors.camera import check_pose
from flame_sim.sensors.probes import Probe
from flame_sim.sensors.suite import (COLOUR_DEFAULTS, THERMAL_DEFAULTS, CameraSettings,
                                     Schedule, SensorSuite, Snapshot, make_camera)
from flame_sim.ros.thread_priority import check_priority, lower_this_thread
from flame_sim.sensors.thermal import DEFAULT_KAPPA_PER_M

SENSOR_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=2,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
POSE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                      reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE)
CAMERAS = {"thermal": THERMAL_DEFAULTS, "camera": COLOUR_DEFAULTS}
_SUFFIXES = ("width", "height", "fov_deg", "rate_hz", "position", "orientation_xyzw")


def _descriptor(name, kind, description, rng=None, read_only=False):
    d = ParameterDescriptor(name=name, type=kind, description=description,
                            read_only=read_only)
    if rng is not None and kind == ParameterType.PARAMETER_INTEGER:
        d.integer_range = [IntegerRange(from_value=rng[0], to_value=rng[1], step=1)]
    elif rng is not None:
        d.floating_point_range = [FloatingPointRange(from_value=rng[0], to_value=rng[1],
                                                     step=0.0)]
    return d


def parse_probe_entry(text: str) -> Probe:
    """'name x y z' or 'name x y z solid' -> Probe (ValueError naming the entry)."""
    parts = str(text).split()
    if len(parts) not in (4, 5) or not parts[0][:1].isalpha() \
            or not parts[0].replace("_", "").isalnum():
        raise ValueError(f"probes: {text!r} is not 'name x y z [solid]'")
    try:
        xyz = [float(v) for v in parts[1:4]]
    except ValueError:
        raise ValueError(f"probes: {text!r}: x y z must be numbers") from None
    if not np.all(np.isfinite(xyz)) or np.abs(xyz).max() > 1e4:
        raise ValueError(f"probes: {text!r}: position must be finite and within 10 km")
    return Probe(parts[0], xyz, parts[4] if len(parts) == 5 else None)


class SensorOutputs:
    """Sensors of a FlameSimNode (see the module docstring)."""

    def __init__(self, node, sim, recorder=None):
        self.node = node
        self.sim = sim
        self.recorder = recorder
        self._declare()
        self.enabled = bool(node.get_parameter("sensors_enabled").value)
        self.priority = check_priority(node.get_parameter("sensors_priority").value)
        self.applied_priority = "unchanged"
        # the schedule, shared by the simulation thread and the executor (never the renders)
        self._schedule_lock = threading.Lock()
        self._stop = threading.Event()
        self._wake = threading.Event()
        self._handed = deque(maxlen=1)   # (Snapshot, [due products]) for the render thread
        self._changes = deque()          # camera changes from callbacks, applied by the renders
        self._rendered = deque(maxlen=1)  # (SensorFrame, [due]) for the publish thread
        self._rendered_wake = threading.Event()
        self.published = {"thermal": 0, "colour": 0, "probes": 0}
        self.dropped = 0             # snapshots replaced before the render thread took them
        self._rates_at = (None, None)    # (time, published counts) of achieved_rates' last call
        self._threads = []
        if not self.enabled:
            return
        extra = [parse_probe_entry(p) for p in node.get_parameter("probes").value if p]
        self.feed = SensorFeed(SensorSuite(
            sim.scene, self._settings("thermal"), self._settings("camera"),
            float(node.get_parameter("thermal_absorption_per_m").value),
            extra_probes=extra))
        self.schedule = Schedule(self.feed.suite.rates())
        self._last_time = {}
        pub = node.create_publisher
        self.pubs = {"thermal/image": pub(Image, "thermal/image", SENSOR_QOS),
                     "thermal/camera_info": pub(CameraInfo, "thermal/camera_info", SENSOR_QOS),
                     "camera/image": pub(Image, "camera/image", SENSOR_QOS),
                     "camera/camera_info": pub(CameraInfo, "camera/camera_info", SENSOR_QOS)}
        for probe in self.feed.suite.probes:
            t_topic, q_topic = probe_topics(probe.name)
            self.pubs[t_topic] = pub(Temperature, t_topic, SENSOR_QOS)
            self.pubs[q_topic] = pub(Vector3Stamped, q_topic, SENSOR_QOS)
        for cam in CAMERAS:
            node.create_subscription(PoseStamped, f"{cam}/pose",
                                     lambda msg, c=cam: self._on_pose(c, msg), POSE_QOS)
        node.add_on_set_parameters_callback(self._check_parameters)
        node.add_post_set_parameters_callback(self._apply_parameters)
        for target, name in ((self._render_loop, "flame_sim.sensors"),
                             (self._publish_loop, "flame_sim.sensor_publish")):
            self._threads.append(threading.Thread(target=target, name=name, daemon=True))
            self._threads[-1].start()

    # ------------------------------------------------------------- parameters
    def _declare(self):
        node = self.node
        d = ParameterType
        node.declare_parameter("sensors_enabled", True, _descriptor(
            "sensors_enabled", d.PARAMETER_BOOL, "thermal camera, colour camera and probes; "
            "fixed for the run", read_only=True))
        for cam, dflt in CAMERAS.items():
            what = "thermal camera" if cam == "thermal" else "colour camera"
            for suffix, default, kind, desc, rng in (
                    ("width", dflt.width, d.PARAMETER_INTEGER, "image width [px]", (1, 4096)),
                    ("height", dflt.height, d.PARAMETER_INTEGER, "image height [px]",
                     (1, 4096)),
                    ("fov_deg", dflt.hfov_deg, d.PARAMETER_DOUBLE,
                     "horizontal field of view [deg]", (1.0, 170.0)),
                    ("rate_hz", dflt.rate_hz, d.PARAMETER_DOUBLE, "frames per second of "
                     "wall time [Hz]", (0.1, 200.0)),
                    ("position", Parameter.Type.DOUBLE_ARRAY, d.PARAMETER_DOUBLE_ARRAY,
                     "[x, y, z] of the camera body in frame_id [m]; unset = the default view "
                     "of the flame", None),
                    ("orientation_xyzw", Parameter.Type.DOUBLE_ARRAY,
                     d.PARAMETER_DOUBLE_ARRAY,
                     "[x, y, z, w] of the camera body (x forward, z up); set with position",
                     None)):
                name = f"{cam}_{suffix}"
                node.declare_parameter(name, default, _descriptor(
                    name, kind, f"{what}: {desc}", rng))
            frame = THERMAL_FRAME_ID if cam == "thermal" else CAMERA_FRAME_ID
            node.declare_parameter(f"{cam}_frame_id", frame, _descriptor(
                f"{cam}_frame_id", d.PARAMETER_STRING, f"{what}: frame_id of its images "
                "(an optical frame: z forward, x right, y down)"))
        node.declare_parameter("thermal_absorption_per_m", DEFAULT_KAPPA_PER_M, _descriptor(
            "thermal_absorption_per_m", d.PARAMETER_DOUBLE, "grey-gas absorption coefficient "
            "kappa of the thermal camera and the heat flux [1/m] (docs/SENSORS.md)",
            (0.0, 1e6)))
        node.declare_parameter("probes", [""], _descriptor(
            "probes", d.PARAMETER_STRING_ARRAY, "extra probes besides the scene's: 'name x y z' "
            "or 'name x y z solid' (in that solid's frame); fixed for the run",
            read_only=True))
        node.declare_parameter("sensors_priority", "idle", _descriptor(
            "sensors_priority", d.PARAMETER_STRING, "'idle': the renders use only spare CPU "
            "time (on a saturated machine the cameras drop frames, not the simulation); "
            "'low': nice +5, they share the cores and slow the simulation; fixed for the run",
            read_only=True))

    def _value(self, name):
        """A parameter's value; None for an array declared without a default."""
        try:
            return self.node.get_parameter(name).value
        except ParameterUninitializedException:
            return None

    def _settings(self, cam, changes=None) -> CameraSettings:
        """CameraSettings from the parameters (and pending changes); ValueError if bad."""
        values = {s: self._value(f"{cam}_{s}") for s in _SUFFIXES}
        values.update(changes or {})
        position = list(values["position"] or [])
        orientation = list(values["orientation_xyzw"] or [])
        if not position and not orientation:
            position = orientation = None
        elif len(position) != 3 or len(orientation) != 4:
            raise ValueError(f"{cam}_position / {cam}_orientation_xyzw: give 3 and 4 numbers "
                             "(or both empty for the default view)")
        return CameraSettings(int(values["width"]), int(values["height"]),
                              float(values["fov_deg"]), float(values["rate_hz"]),
                              None if position is None else tuple(position),
                              None if orientation is None else tuple(orientation))

    def _pending(self, params):
        """{camera: {suffix: value}} and other sensor changes among params."""
        cams, other = {}, {}
        for p in params:
            for cam in CAMERAS:
                prefix = cam + "_"
                if p.name.startswith(prefix) and p.name[len(prefix):] in _SUFFIXES:
                    value = p.value
                    if p.name[len(prefix):] in ("fov_deg", "rate_hz") and isinstance(value, int):
                        value = float(value)
                    cams.setdefault(cam, {})[p.name[len(prefix):]] = value
            if p.name == "thermal_absorption_per_m":
                other[p.name] = p.value
        return cams, other

    def _check_parameters(self, params) -> SetParametersResult:
        cams, other = self._pending(params)
        try:
            for cam, changes in cams.items():
                self._settings(cam, changes)
            for name, value in other.items():
                if isinstance(value, bool) or not isinstance(value, (int, float)) \
                        or not 0.0 <= value <= 1e6:
                    raise ValueError(f"{name}: must be a number in [0, 1e6], got {value!r}")
        except (ValueError, TypeError) as exc:
            self.node.throttle.warn(f"sensor parameter:{exc}",
                                    f"sensor parameter change refused: {exc}")
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _apply_parameters(self, params):
        cams, other = self._pending(params)
        for cam, changes in cams.items():
            settings = self._settings(cam, changes)
            camera = make_camera(settings, self.sim.scene)
            self._changes.append(lambda suite, c=cam, s=settings, k=camera:
                                 _set_camera(suite, c, s, k))
            with self._schedule_lock:
                self.schedule.set_rate("thermal" if cam == "thermal" else "colour",
                                       settings.rate_hz)
        if "thermal_absorption_per_m" in other:
            kappa = float(other["thermal_absorption_per_m"])
            self._changes.append(lambda suite: setattr(suite.thermal, "kappa", kappa))
        self._wake.set()

    # ------------------------------------------------------------- camera mounts
    def _on_pose(self, cam, msg):
        topic = f"{cam}/pose"
        try:
            position, quaternion = ma.pose_from_msg(msg, ("", self.node.frame_id), what=topic)
            position, quaternion = check_pose(position, quaternion, topic)
        except ValueError as exc:
            self.node.throttle.warn(f"pose:{exc}", f"{exc}; pose refused")
            return

        def mount(suite):
            target = suite.thermal if cam == "thermal" else suite.colour
            target.camera = target.camera.with_pose(position, quaternion)
        self._changes.append(mount)
        self._wake.set()

    # ------------------------------------------------------------- the sensor threads
    def on_frame(self, sim):
        """Simulation thread, with each finished frame: hand over a snapshot if a product is
        due."""
        if not self.enabled:
            return
        with self._schedule_lock:
            due = self.schedule.due(time.monotonic())
        if not due:
            return
        snap = Snapshot.of(sim)
        try:
            _, waiting = self._handed.pop()   # not taken yet: keep what it was due for as well
            self.dropped += 1
            due = list(dict.fromkeys(waiting + due))
        except IndexError:
            pass
        self._handed.append((snap, due))
        self._wake.set()

    def _render_loop(self):
        self.applied_priority = lower_this_thread(self.priority)
        while not self._stop.is_set():
            self._wake.wait(0.5)
            self._wake.clear()
            try:
                while self._changes:   # poses and settings, between frames, in their order
                    self._changes.popleft()(self.feed.suite)
                try:
                    snap, due = self._handed.pop()
                except IndexError:
                    continue
                frame, due = self._render(snap, due)
            except Exception as exc:   # a sensor failure must not end the node
                self.node.throttle.warn(f"sensors:{type(exc).__name__}",
                                        f"sensors: a frame failed: {exc!r}")
                continue
            self._rendered.append((frame, due))
            self._rendered_wake.set()

    def _render(self, snap, due):
        cams = (self.feed.suite.thermal.camera, self.feed.suite.colour.camera)
        # a frame of a paused simulation repeats its stamp: render it once per camera pose
        due = [d for d in due if self._last_time.get(d) != (snap.time_s, cams)]
        frame = self.feed.compute(snap, due, round(snap.time_s * 1e9))
        for d in due:
            self._last_time[d] = (snap.time_s, cams)
        return frame, due

    def _publish_loop(self):
        while not self._stop.is_set():
            self._rendered_wake.wait(0.5)
            self._rendered_wake.clear()
            try:
                frame, due = self._rendered.pop()
            except IndexError:
                continue
            try:
                self._publish(frame, due)
            except Exception as exc:   # a sensor failure must not end the node
                self.node.throttle.warn(f"sensors:{type(exc).__name__}",
                                        f"sensors: publishing a frame failed: {exc!r}")

    def _publish(self, frame, due):
        messages = sensor_messages(frame, self.node.frame_id,
                                   self.node.get_parameter("thermal_frame_id").value,
                                   self.node.get_parameter("camera_frame_id").value)
        for topic, msg in messages:
            if topic in self.pubs:      # the mounts are recorded, not published (inputs)
                self.pubs[topic].publish(msg)
            if self.recorder is not None:
                self.recorder.write(self.node.resolve_topic_name(topic), msg, frame.stamp_ns)
        for d in due:
            self.published[d] += 1

    def achieved_rates(self) -> dict:
        """Frames per second of each product published since the last call (the executor's
        /diagnostics, once a second), and the set rates."""
        now = time.monotonic()
        counts = dict(self.published)
        last_t, last = self._rates_at
        self._rates_at = (now, counts)
        if last_t is None or now <= last_t:
            return {}
        return {name: (counts[name] - last[name]) / (now - last_t) for name in counts}

    def close(self):
        self._stop.set()
        self._wake.set()
        self._rendered_wake.set()
        for thread in self._threads:
            thread.join(timeout=5.0)


def _set_camera(suite, cam, settings, camera):
    """Render thread: a camera's new settings (from a parameter change)."""
    if cam == "thermal":
        suite.thermal.camera, suite.thermal_settings = camera, settings
    else:
        suite.colour.camera, suite.colour_settings = camera, settings
