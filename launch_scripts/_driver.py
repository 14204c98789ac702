"""What the demo driver nodes share: a steady-clock timer, time from the node's clock (the
simulation's /clock when use_sim_time is true), and a clean stop on SIGINT, SIGTERM and SIGHUP."""
from __future__ import annotations

import signal
import sys
import threading

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

# what the flame_sim node subscribes with accepts this (best effort or reliable)
DRIVER_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)


class DriverNode(Node):
    """Calls `tick(t)` at rate_hz (wall clock) with t the node clock's time in seconds since
    its first tick, only when that time has advanced (a paused simulation is not re-sent)."""

    def __init__(self, name: str, rate_hz: float = 30.0):
        super().__init__(name)
        self.declare_parameter("rate_hz", rate_hz)
        self.declare_parameter("frame_id", "")
        self._t0 = None
        self._last = None
        period = 1.0 / float(self.get_parameter("rate_hz").value)
        self.create_timer(period, self._on_timer, clock=Clock(clock_type=ClockType.STEADY_TIME))

    @property
    def frame_id(self) -> str:
        return self.get_parameter("frame_id").value

    def _on_timer(self):
        now = self.get_clock().now().nanoseconds
        if now == 0:  # use_sim_time before the first /clock message
            return
        if self._last is not None and now <= self._last:
            if now < self._last:  # the simulation was reset: start the motion again
                self._t0 = now
            self._last = now
            return
        if self._t0 is None:
            self._t0 = now
        self._last = now
        self.tick((now - self._t0) * 1e-9, now)

    def tick(self, t: float, stamp_ns: int):
        raise NotImplementedError


def run(node_factory, argv=None) -> int:
    argv = sys.argv if argv is None else argv
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):  # SIGHUP: a closed terminal
        signal.signal(sig, lambda *_: stop.set())
    try:
        node = node_factory()
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.1)
    finally:
        node.get_logger().info("shutting down")
        executor.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
