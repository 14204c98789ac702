"""Where the node's time comes from, and who else publishes /clock.

Four modes, chosen at start-up from use_sim_time, publish_clock and lock_step:

| mode      | stamps (the node's ROS clock)    | the simulation is paced to             |
|-----------|----------------------------------|----------------------------------------|
| wall      | wall time (system clock)         | wall time x real_time_factor            |
| own       | simulation time, sent on /clock  | wall time x real_time_factor            |
| outside   | the outside /clock (use_sim_time)| the outside clock x real_time_factor    |
| lock_step | the outside /clock               | exactly the outside clock's increments  |

Pacing reads `reference_ns()`: the steady clock in wall and own modes (a system-clock jump
must not make the flame leap), the node's ROS clock (the outside /clock) otherwise, None while
no /clock has arrived yet.
"""
from __future__ import annotations

import time

from rclpy.time import Time

WALL, OWN, OUTSIDE, LOCK_STEP = "wall", "own", "outside", "lock_step"


def clock_mode(use_sim_time: bool, publish_clock: bool, lock_step: bool) -> str:
    """The mode of these parameters; ValueError for combinations with two clock sources."""
    if publish_clock and use_sim_time:
        raise ValueError("publish_clock and use_sim_time are both true: the node would "
                         "follow the /clock it publishes; set one of them")
    if lock_step and not use_sim_time:
        raise ValueError("lock_step needs use_sim_time:=true (it follows an outside /clock)")
    if lock_step:
        return LOCK_STEP
    if use_sim_time:
        return OUTSIDE
    return OWN if publish_clock else WALL


class NodeClock:
    """The node's time in the chosen mode."""

    def __init__(self, node, mode: str):
        self.node = node
        self.mode = mode
        self.ros_clock = node.get_clock()
        if mode == OWN:
            # the node's ROS clock becomes the simulation time (as rclpy's TimeSource does
            # for /clock), so everything it stamps, diagnostics included, agrees with /clock
            self.ros_clock._set_ros_time_is_active(True)
            self.set_simulation_time(0.0)

    @property
    def follows_outside_clock(self) -> bool:
        return self.mode in (OUTSIDE, LOCK_STEP)

    def reference_ns(self) -> int | None:
        if not self.follows_outside_clock:
            return time.monotonic_ns()
        now = self.ros_clock.now().nanoseconds
        return now if now > 0 else None

    def set_simulation_time(self, sim_time_s: float):
        if self.mode == OWN:
            self.ros_clock.set_ros_time_override(Time(nanoseconds=round(sim_time_s * 1e9)))

    def frame_stamp_ns(self, sim_time_s: float, reference_ns: int | None) -> int:
        """The stamp of a frame at this simulation time (own) or clock reading (the others;
        in lock-step the reading the simulation has reached exactly)."""
        if self.mode == OWN:
            self.set_simulation_time(sim_time_s)
            return round(sim_time_s * 1e9)
        if self.mode == LOCK_STEP and reference_ns is not None:
            return reference_ns
        return self.ros_clock.now().nanoseconds

    def now_ns(self) -> int:
        return self.ros_clock.now().nanoseconds


def fully_qualified(name: str, namespace: str) -> str:
    return namespace.rstrip("/") + "/" + name


class ClockConflicts:
    """Two /clock publishers make time jump back and forth for every use_sim_time node. When
    this node publishes /clock and another node does too, the one whose fully qualified name
    sorts later stops publishing it (both decide alike, so exactly one clock remains); in
    every mode another publisher is named in a warning and in /diagnostics."""

    def __init__(self, node, clock_output, throttle):
        self.node = node
        self.clock_output = clock_output      # outputs.SimulationClock or None
        self.throttle = throttle
        self.me = node.get_fully_qualified_name()
        self.problem = ""

    def others(self) -> list:
        infos = self.node.get_publishers_info_by_topic("/clock")
        names = {fully_qualified(i.node_name, i.node_namespace) for i in infos}
        names.discard(self.me)
        return sorted(names)

    def check(self, mode: str):
        others = self.others()
        publishing = self.clock_output is not None and self.clock_output.pub is not None
        if publishing and others and min(others) < self.me:
            self.clock_output.stop()
            self.problem = (f"/clock is also published by {', '.join(others)}: {self.me} "
                            "stopped publishing /clock (one clock per graph; set "
                            "publish_clock:=false on all but one node)")
            self.node.get_logger().error(self.problem)
            return
        if publishing and others:
            self.problem = (f"/clock is also published by {', '.join(others)}; {self.me} "
                            "keeps publishing it: time jumps for every use_sim_time node")
        elif mode in (OUTSIDE, LOCK_STEP) and len(others) > 1:
            self.problem = (f"/clock has {len(others)} publishers ({', '.join(others)}): "
                            "time jumps back and forth")
        elif not (self.clock_output is not None and self.clock_output.pub is None):
            self.problem = ""
        if self.problem:
            self.throttle.warn("clock conflict", self.problem)
