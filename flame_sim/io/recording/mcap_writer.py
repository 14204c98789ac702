"""MCAP recording in the ROS 2 profile (what `ros2 bag record -s mcap` writes).

Schemas are `ros2msg` with the full concatenated definitions, messages `cdr` serialised by
rclpy itself, chunked, indexed and zstd-compressed. Chunks are flushed to the file at least every
`flush_interval_s` of wall time, so a hard kill loses at most that much; close() writes the
summary and index. A path without the .mcap suffix is a rosbag2 directory (NAME/NAME_0.mcap and
metadata.yaml), as `ros2 bag play NAME` expects.
"""
from __future__ import annotations

import os
import threading
import time
from pathlib import Path

from mcap.writer import CompressionType, IndexType, Writer

from . import signals
from .msgdefs import full_definition, type_name_of

LIBRARY = "flame_sim"
_COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
                "none": CompressionType.NONE}


_INFINITE = {"sec": 9223372036, "nsec": 854775807}   # RMW_DURATION_INFINITE


def offered_qos(depth: int = 10) -> list:
    """The node's publisher QoS (reliable, volatile, keep-last) in rosbag2's version-9 form;
    `ros2 bag play` offers it again when it republishes."""
    return [{"history": "keep_last", "depth": int(depth), "reliability": "reliable",
             "durability": "volatile", "deadline": dict(_INFINITE),
             "lifespan": dict(_INFINITE), "liveliness": "automatic",
             "liveliness_lease_duration": dict(_INFINITE),
             "avoid_ros_namespace_conventions": False}]


def resolve_topic(topic: str) -> str:
    """Recorded names are absolute, as rosbag2 records them; a relative name is taken as
    relative to the root namespace."""
    if not topic or any(c.isspace() for c in topic):
        raise ValueError(f"mcap: not a topic name: {topic!r}")
    return topic if topic.startswith("/") else "/" + topic


class McapRecorder:
    """Records ROS 2 messages to one MCAP file. Thread-safe."""

    def __init__(self, path, compression: str = "zstd", chunk_size: int = 1 << 20,
                 flush_interval_s: float = 1.0, metadata: dict | None = None):
        if compression not in _COMPRESSION:
            raise ValueError(f"mcap: compression must be one of {sorted(_COMPRESSION)}")
        path = Path(path)
        self.bag_dir = None
        if path.suffix != ".mcap":
            self.bag_dir = path
            if not path.parent.is_dir():
                raise ValueError(f"mcap: directory {str(path.parent)!r} does not exist")
            path.mkdir(exist_ok=True)
            path = path / f"{path.name}_0.mcap"
        elif not path.parent.is_dir():
            raise ValueError(f"mcap: directory {str(path.parent)!r} does not exist")
        self.path = path
        self.compression = compression
        self._file = open(path, "wb")
        self._writer = Writer(self._file, chunk_size=chunk_size,
                              compression=_COMPRESSION[compression],
                              index_types=IndexType.ALL)
        self._writer.start(profile="ros2", library=LIBRARY)
        self._lock = threading.RLock()
        self._schemas = {}      # type name -> schema id
        self._channels = {}     # topic -> (channel id, type name)
        self._counts = {}       # topic -> [messages, bytes]
        self._first_ns = None
        self._last_ns = None
        self._flush_interval = flush_interval_s
        self._last_flush = time.monotonic()
        self.closed = False
        self.bytes_on_disk = 0
        if metadata:
            for name, data in metadata.items():
                self.add_metadata(name, data)

    def _channel(self, topic: str, type_name: str) -> int:
        known = self._channels.get(topic)
        if known is not None:
            if known[1] != type_name:
                raise ValueError(f"mcap: topic {topic} already records {known[1]}, "
                                 f"not {type_name}")
            return known[0]
        schema_id = self._schemas.get(type_name)
        if schema_id is None:
            schema_id = self._writer.register_schema(
                name=type_name, encoding="ros2msg",
                data=full_definition(type_name).encode())
            self._schemas[type_name] = schema_id
        import yaml
        qos = yaml.safe_dump(offered_qos(), sort_keys=False)
        channel_id = self._writer.register_channel(
            topic=topic, message_encoding="cdr", schema_id=schema_id,
            metadata={"offered_qos_profiles": qos})
        self._channels[topic] = (channel_id, type_name)
        self._counts[topic] = [0, 0]
        return channel_id

    def write(self, topic: str, msg, stamp_ns: int):
        """Record `msg` (an rclpy message instance) on `topic` at log time `stamp_ns`."""
        from rclpy.serialization import serialize_message
        self.write_serialized(topic, type_name_of(msg), serialize_message(msg), stamp_ns)

    def write_serialized(self, topic: str, type_name: str, data: bytes, stamp_ns: int):
        """Record an already CDR-serialised message of type `type_name` (pkg/msg/Type)."""
        topic = resolve_topic(topic)
        stamp_ns = int(stamp_ns)
        if stamp_ns < 0:
            raise ValueError(f"mcap: stamp must be >= 0 ns, got {stamp_ns}")
        with self._lock, signals.critical():
            if self.closed:
                raise ValueError("mcap: the recorder is closed")
            channel_id = self._channel(topic, type_name)
            counts = self._counts[topic]
            self._writer.add_message(channel_id=channel_id, log_time=stamp_ns,
                                     publish_time=stamp_ns, data=data, sequence=counts[0])
            counts[0] += 1
            counts[1] += len(data)
            if self._first_ns is None:
                self._first_ns = self._last_ns = stamp_ns
            self._first_ns = min(self._first_ns, stamp_ns)
            self._last_ns = max(self._last_ns, stamp_ns)
            now = time.monotonic()
            if now - self._last_flush >= self._flush_interval:
                self._writer.flush()  # ends the chunk: readable after a hard kill
                self._last_flush = now

    def add_metadata(self, name: str, data: dict):
        with self._lock:
            self._writer.add_metadata(name, {str(k): str(v) for k, v in data.items()})

    def close(self):
        with self._lock:
            if self.closed:
                return
            signals.begin_closing()
            self.closed = True
            try:
                self._writer.finish()
            finally:
                self._file.close()
            self.bytes_on_disk = os.path.getsize(self.path)
            if self.bag_dir is not None:
                self._write_bag_metadata()

    def summary(self) -> dict:
        with self._lock:
            total = sum(c[0] for c in self._counts.values())
            size = self.bytes_on_disk if self.closed else self._file.tell()
            return {
                "mcap_path": str(self.bag_dir or self.path),
                "mcap_messages": total,
                "mcap_bytes": int(size),
                "mcap_topics": {t: {"messages": c[0], "bytes": c[1]}
                                for t, c in sorted(self._counts.items())},
            }

    def _write_bag_metadata(self):
        """rosbag2 metadata.yaml (version 9, Jazzy) beside the MCAP file."""
        import yaml
        first = self._first_ns or 0
        duration = (self._last_ns or 0) - first
        total = sum(c[0] for c in self._counts.values())
        topics = [{"topic_metadata": {"name": t, "type": self._channels[t][1],
                                      "serialization_format": "cdr",
                                      "offered_qos_profiles": offered_qos(),
                                      "type_description_hash": ""},
                   "message_count": c[0]} for t, c in sorted(self._counts.items())]
        info = {"rosbag2_bagfile_information": {
            "version": 9, "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": first},
            "message_count": total, "topics_with_message_count": topics,
            "compression_format": "", "compression_mode": "",
            "relative_file_paths": [self.path.name],
            "files": [{"path": self.path.name,
                       "starting_time": {"nanoseconds_since_epoch": first},
                       "duration": {"nanoseconds": duration}, "message_count": total}],
            "custom_data": {}, "ros_distro": "jazzy"}}
        with open(self.bag_dir / "metadata.yaml", "w") as fh:
            yaml.safe_dump(info, fh, sort_keys=False)
