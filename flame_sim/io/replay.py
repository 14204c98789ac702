"""`flame-sim replay FILE.mcap`: republish a recording on ROS 2 with its original timing, or
convert it to a Rerun recording (--rerun FILE.rrd | --rerun-spawn | --rerun-connect URL).

Only a complete ROS 2 MCAP (cdr messages, ros2msg schemas, a summary section) is accepted; a
truncated or foreign file is refused with the reason and exit code 2. Messages are sent as the
recorded CDR bytes (no decode and re-encode), in log-time order, each at its recorded offset
from the first divided by --rate.
"""
from __future__ import annotations

import importlib
import json
import re
import sys
import threading
import time
from pathlib import Path

MCAP_MAGIC = b"\x89MCAP0\r\n"
DISCOVERY_WAIT_S = 3.0   # before the first message: lets subscribers match (volatile QoS)
# a publisher sees a subscriber before that subscriber has matched the publisher: samples sent
# in between are dropped, so wait a little longer once every topic has a subscriber
DISCOVERY_SETTLE_S = 1.0


class RecordingError(Exception):
    pass


class Recording:
    """A validated MCAP file: its channels, schemas and metadata (the summary section)."""

    def __init__(self, path):
        from mcap.exceptions import McapError
        from mcap.reader import make_reader

        self.path = _mcap_path(Path(path))
        with open(self.path, "rb") as fh:
            head = fh.read(len(MCAP_MAGIC))
            fh.seek(0, 2)
            size = fh.tell()
            fh.seek(max(0, size - len(MCAP_MAGIC)))
            tail = fh.read()
        if head != MCAP_MAGIC:
            raise RecordingError(f"{str(self.path)!r}: not an MCAP file (bad magic bytes)")
        if tail != MCAP_MAGIC:
            raise RecordingError(
                f"{str(self.path)!r}: truncated MCAP file (no footer; the recording was cut "
                f"off before it was closed). {self._readable_count()} messages in its complete "
                f"chunks can be saved: flame-sim recover {str(self.path)} FIXED.mcap")
        try:
            with open(self.path, "rb") as fh:
                reader = make_reader(fh)
                summary = reader.get_summary()
                self.header = reader.get_header()
                self.metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        except (McapError, ValueError, EOFError, KeyError) as exc:
            raise RecordingError(f"{str(self.path)!r}: unreadable MCAP file: {exc}") from None
        if summary is None:
            raise RecordingError(f"{str(self.path)!r}: MCAP file has no summary section "
                                 f"(not indexed); cannot replay it")
        self.channels = summary.channels
        self.schemas = summary.schemas
        self.statistics = summary.statistics
        foreign = [f"{c.topic} ({c.message_encoding or 'no encoding'})"
                   for c in self.channels.values() if c.message_encoding != "cdr"]
        foreign += [f"{c.topic} (schema {self.schemas[c.schema_id].encoding})"
                    for c in self.channels.values()
                    if c.schema_id in self.schemas
                    and self.schemas[c.schema_id].encoding != "ros2msg"]
        if foreign or not self.channels:
            what = ", ".join(foreign) if foreign else "no channels"
            raise RecordingError(f"{str(self.path)!r}: not a ROS 2 recording (expected cdr "
                                 f"messages with ros2msg schemas): {what}")

    def _readable_count(self) -> int:
        from mcap.stream_reader import StreamReader
        from mcap.records import Message
        n = 0
        try:
            with open(self.path, "rb") as fh:
                for record in StreamReader(fh, emit_chunks=False).records:
                    n += isinstance(record, Message)
        except Exception:  # the truncated tail; what came before is the count
            pass
        return n

    def type_name(self, channel) -> str:
        return self.schemas[channel.schema_id].name

    def messages(self):
        """(channel, message) in log-time order."""
        from mcap.reader import make_reader
        with open(self.path, "rb") as fh:
            # CRCs checked: a damaged chunk is an error, not garbage sent to subscribers
            reader = make_reader(fh, validate_crcs=True)
            for _, channel, message in reader.iter_messages(log_time_order=True):
                yield channel, message

    def scene(self) -> dict:
        return self.metadata.get("flame_sim.scene", {})


def _mcap_path(path: Path) -> Path:
    """A .mcap file, or the one a rosbag2 directory names (metadata.yaml) or holds."""
    if path.is_dir():
        from flame_sim.engine.safe_yaml import YamlRefused, load_yaml_file
        names = []
        if (path / "metadata.yaml").is_file():
            try:
                info = load_yaml_file(path / "metadata.yaml", "rosbag2 metadata")
                names = info["rosbag2_bagfile_information"]["relative_file_paths"]
            except (YamlRefused, KeyError, TypeError) as exc:
                raise RecordingError(f"{str(path)!r}: unusable rosbag2 metadata.yaml: "
                                     f"{exc}") from None
        else:
            names = [p.name for p in sorted(path.glob("*.mcap"))]
        if len(names) != 1 or not isinstance(names[0], str):
            raise RecordingError(f"{str(path)!r}: a rosbag2 directory of one MCAP file was "
                                 f"expected; it lists {len(names)} files")
        path = path / Path(names[0]).name
    if not path.is_file():
        raise RecordingError(f"{str(path)!r}: no such file")
    return path


def message_class(type_name: str):
    """The rclpy class of 'pkg/msg/Type' (or 'pkg/Type')."""
    parts = type_name.split("/")
    pkg, name = parts[0], parts[-1]
    try:
        return getattr(importlib.import_module(f"{pkg}.msg"), name)
    except (ImportError, AttributeError):
        raise RecordingError(f"message type {type_name} is not installed here "
                             f"(no Python package {pkg}.msg with {name})") from None


def _error(text: str) -> int:
    print(f"flame-sim replay: error: {text}", file=sys.stderr)
    return 2


def main(args) -> int:
    rate = getattr(args, "rate", None)
    rate = 1.0 if rate is None else float(rate)
    if not rate > 0 or rate != rate or rate == float("inf"):
        return _error(f"--rate must be a positive number, got {args.rate}")
    delay = float(getattr(args, "delay", 0.0) or 0.0)
    if not 0.0 <= delay < 3600.0:
        return _error(f"--delay must be between 0 and 3600 s, got {delay}")
    try:
        recording = Recording(args.file)
        target = (getattr(args, "rerun", None)
                  or ("spawn" if getattr(args, "rerun_spawn", False) else None)
                  or getattr(args, "rerun_connect", None))
        if target:
            result = to_rerun(recording, target)
        else:
            result = republish(recording, rate, bool(getattr(args, "loop", False)),
                               delay_s=delay)
    except RecordingError as exc:
        return _error(str(exc))
    except Exception as exc:  # noqa: B902 - the CLI's boundary: a reason, not a traceback
        # past the index: a chunk that fails its CRC or does not decompress (zstd, lz4 raise
        # their own types), a message that does not decode
        return _error(f"{args.file!r}: reading failed: {type(exc).__name__}: {exc}")
    except _Stopped as stop:
        return 128 + stop.signum
    except KeyboardInterrupt:
        return 130
    print(json.dumps(result))
    return 0


def republish(recording: Recording, rate: float = 1.0, loop: bool = False,
              discovery_wait_s: float = DISCOVERY_WAIT_S, delay_s: float = 0.0) -> dict:
    """Publish every message at its recorded spacing / rate; returns counts."""
    import signal

    import rclpy
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.signals import SignalHandlerOptions

    classes = {cid: message_class(recording.type_name(c))
               for cid, c in recording.channels.items()}
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                     reliability=ReliabilityPolicy.RELIABLE)
    # our own handlers: Ctrl-C or SIGTERM ends the replay between two messages, quietly
    rclpy.init(args=None, signal_handler_options=SignalHandlerOptions.NO)
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, _interrupt)
        signal.signal(signal.SIGTERM, _interrupt)
    node = rclpy.create_node("flame_sim_replay")
    published = 0
    loops = 0
    started = time.monotonic()
    try:
        pubs = {cid: node.create_publisher(classes[cid], c.topic, qos)
                for cid, c in recording.channels.items()}
        deadline = time.monotonic() + discovery_wait_s
        while (time.monotonic() < deadline
               and not all(p.get_subscription_count() > 0 for p in pubs.values())):
            time.sleep(0.02)
        if any(p.get_subscription_count() > 0 for p in pubs.values()):
            time.sleep(DISCOVERY_SETTLE_S)
        time.sleep(delay_s)
        started = time.monotonic()
        while True:
            loops += 1
            t0_wall = time.monotonic()
            t0_log = None
            for channel, message in recording.messages():
                if t0_log is None:
                    t0_log = message.log_time
                due = t0_wall + (message.log_time - t0_log) / 1e9 / rate
                wait = due - time.monotonic()
                if wait > 0:
                    time.sleep(wait)
                pubs[channel.id].publish(message.data)
                published += 1
            if not loop:
                break
        time.sleep(0.2)  # let the last reliable samples go out before the node is destroyed
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return {"published": published, "loops": loops, "topics": len(recording.channels),
            "wall_s": time.monotonic() - started}


class _Stopped(KeyboardInterrupt):
    def __init__(self, signum):
        super().__init__(signum)
        self.signum = signum


def _interrupt(signum, _frame):
    raise _Stopped(signum)


def to_rerun(recording: Recording, target: str) -> dict:
    """Turn a flame_sim recording (or any ROS 2 one with the same topics) into Rerun data."""
    import numpy as np
    from rclpy.serialization import deserialize_message

    import msg_adapters as ma
    from flame_sim.sensors.colors import blackbody_rgb8
    from flame_sim.io.recording.rerun_sink import RerunSink

    scene = recording.scene()
    spacing = float(scene.get("particle_spacing_m", 0.003))
    ignition = float(scene.get("ignition_temperature_k", 600.0))
    solids = []
    for s in json.loads(scene.get("solids", "[]")):
        hot = s.get("temperature_k", 300.0) > ignition
        color = (blackbody_rgb8(s["temperature_k"]) if hot
                 else np.array([150, 150, 160], np.uint8))
        solids.append((s["name"], s["shape"], s["size"], color))
    classes = {}
    for cid, c in recording.channels.items():
        if _drawn(c.topic):
            classes[cid] = message_class(recording.type_name(c))
    cameras = {}    # camera -> its latest recorded mount and intrinsics
    sink = RerunSink.from_target(target, cameras=any(_CAMERA.search(c.topic)
                                                     for c in recording.channels.values()))
    sink.log_scene(solids)
    step = 0
    frames = 0
    # the timeline starts at the first message (a node stamps with wall time: 56 years in)
    t0 = recording.statistics.message_start_time if recording.statistics else 0
    try:
        # diagnostics first within one stamp: they carry the step count of that frame
        batch, batch_time = [], None
        for channel, message in _with_sentinel(recording.messages()):
            if channel is None or message.log_time != batch_time:
                # images after the mount and intrinsics of the same stamp
                for ch, msg in sorted(batch, key=lambda cm: (cm[0].topic != "/diagnostics",
                                                             cm[0].topic.endswith("/image"))):
                    step, frames = _log_one(sink, ch, deserialize_message(msg.data,
                                                                          classes[ch.id]),
                                            msg.log_time - t0, step, frames, spacing, ma,
                                            cameras)
                if channel is None:
                    break
                batch, batch_time = [], message.log_time
            if channel.id in classes:  # topics Rerun does not draw are skipped
                batch.append((channel, message))
    finally:
        sink.close()
    return {"rerun_target": target, "rerun_frames": sink.frames, "rerun_points": sink.points}


_SOLID_POSE = re.compile(r"/solids/([^/]+)/pose$")   # under any namespace
_CAMERA = re.compile(r"/(thermal|camera)/(pose|camera_info|image)$")
_PROBE_TEMPERATURE = re.compile(r"/probes/([^/]+)/temperature$")


def _drawn(topic: str) -> bool:
    return (topic.endswith("flame/points") or topic == "/diagnostics" or topic.endswith("wind")
            or _SOLID_POSE.search(topic) is not None or _CAMERA.search(topic) is not None
            or _PROBE_TEMPERATURE.search(topic) is not None)


def _log_camera_message(sink, cameras, which, kind, msg, ma):
    """Mounts and CameraInfo are kept; an image is drawn with the latest of both (a frustum
    needs them), as RerunSink.log_camera draws a live one."""
    import math

    from flame_sim.sensors.camera import PinholeCamera
    state = cameras.setdefault(which, {})
    if kind == "pose":
        state["pose"] = ma.pose_from_msg(msg)
    elif kind == "camera_info":
        state["info"] = ma.intrinsics_from_camera_info(msg)
    elif "pose" in state and "info" in state:
        width, height, k, _ = state["info"]
        hfov = math.degrees(2.0 * math.atan(0.5 * width / k[0, 0]))
        camera = PinholeCamera(width, height, hfov, *state["pose"])
        sink.log_camera(f"world/{which}", camera, ma.array_from_image(msg))


def _with_sentinel(items):
    yield from items
    yield None, None


def _log_one(sink, channel, msg, log_time, step, frames, spacing, ma, cameras):
    topic = channel.topic
    sink.set_time(log_time / 1e9, step)
    if topic.endswith("flame/points"):
        cloud = ma.flame_from_pointcloud(msg)
        rgb = cloud.rgb8
        if rgb is None and cloud.temperature is not None:
            from flame_sim.sensors.colors import blackbody_rgb8
            rgb = blackbody_rgb8(cloud.temperature)
        sink.log_flame(cloud.positions, rgb, 0.5 * spacing)
        frames += 1
    elif _SOLID_POSE.search(topic):
        position, quaternion = ma.pose_from_msg(msg)
        sink.log_solid_pose(_SOLID_POSE.search(topic).group(1), position, quaternion)
    elif _CAMERA.search(topic):
        _log_camera_message(sink, cameras, *_CAMERA.search(topic).groups(), msg, ma)
    elif _PROBE_TEMPERATURE.search(topic):
        name = _PROBE_TEMPERATURE.search(topic).group(1)
        sink.log_stats({f"probes/{name}/temperature_k": ma.kelvin_from_temperature(msg)},
                       count_row=False)
    elif topic.endswith("wind") and hasattr(msg, "vector"):
        sink.log_wind([msg.vector.x, msg.vector.y, msg.vector.z])
    elif topic == "/diagnostics":
        values = {}
        for status in msg.status:
            values.update({kv.key: kv.value for kv in status.values})
        if "steps" in values:
            step = int(values["steps"])
            sink.set_time(log_time / 1e9, step)
        if "dt_s" in values:
            values["dt_ms"] = 1e3 * float(values["dt_s"])
        from flame_sim.io.recording.rerun_sink import STATS_KEYS
        sink.log_stats({k: values[k] for k in STATS_KEYS if k in values})
    return step, frames
