"""Times and headers: builtin_interfaces/Time, std_msgs/Header, rosgraph_msgs/Clock."""
from __future__ import annotations

import math

from builtin_interfaces.msg import Time
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Header

_NS = 1_000_000_000


def time_from_nanoseconds(ns: int) -> Time:
    """Non-negative integer nanoseconds -> Time (sec is int32: years beyond 2038 refuse)."""
    ns = int(ns)
    if ns < 0:
        raise ValueError(f"stamp: negative time {ns} ns")
    sec, nanosec = divmod(ns, _NS)
    if sec >= 2 ** 31:
        raise ValueError(f"stamp: {sec} s does not fit builtin_interfaces/Time")
    return Time(sec=sec, nanosec=nanosec)


def time_from_seconds(seconds: float) -> Time:
    """Seconds (finite, >= 0) -> Time, rounded to the nearest nanosecond."""
    if not math.isfinite(seconds):
        raise ValueError(f"stamp: time must be finite, got {seconds!r}")
    return time_from_nanoseconds(round(seconds * _NS))


def to_time(stamp) -> Time:
    """A Time as it is, an int as nanoseconds, a float as seconds."""
    if isinstance(stamp, Time):
        return stamp
    if isinstance(stamp, int) and not isinstance(stamp, bool):
        return time_from_nanoseconds(stamp)
    return time_from_seconds(float(stamp))


def nanoseconds_from_time(t: Time) -> int:
    return int(t.sec) * _NS + int(t.nanosec)


def seconds_from_time(t: Time) -> float:
    return t.sec + t.nanosec * 1e-9


def make_header(frame_id: str = "", stamp=0.0) -> Header:
    """A Header with frame_id and stamp (seconds, nanoseconds or Time, as to_time)."""
    return Header(frame_id=str(frame_id), stamp=to_time(stamp))


def clock_from_seconds(seconds: float) -> Clock:
    """rosgraph_msgs/Clock at the given simulation time."""
    return Clock(clock=time_from_seconds(seconds))
