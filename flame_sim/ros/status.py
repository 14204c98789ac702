"""/diagnostics: the node's health once a second of steady time, in every clock mode (an
outside /clock that has not started, or stopped, does not silence it). The status is named
after the node's fully qualified name, as is its hardware_id, so two namespaced nodes differ."""
from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray

import msg_adapters as ma
from flame_sim.ros.outputs import FlameCloud, product_qos

DIAGNOSTICS_QOS = product_qos(depth=10)


class Diagnostics:
    def __init__(self, node, loop, publisher, control, clock, throttle, conflicts, recorder,
                 sensors=None):
        self.node = node
        self.loop = loop
        self.publisher = publisher
        self.control = control
        self.clock = clock
        self.throttle = throttle
        self.conflicts = conflicts
        self.recorder = recorder
        self.sensors = sensors if sensors is not None and sensors.enabled else None
        self.slow_text = ""      # the cameras under half their rate in the last second
        self.slow_seconds = 0    # consecutive seconds with a camera under half its rate
        self.fqn = node.get_fully_qualified_name()
        self.name = f"{self.fqn}: simulation"
        self.pub = node.create_publisher(DiagnosticArray, "/diagnostics", DIAGNOSTICS_QOS)

    def level_and_message(self, stats, pace):
        requested = self.control.real_time_factor
        if not pace["ready"]:
            return ma.WARN, "starting (compiling the engine's kernels)"
        if pace["waiting_for_clock"]:
            return ma.WARN, "waiting for /clock (use_sim_time is true; no clock received yet)"
        if not stats.get("finite", True):
            return ma.ERROR, "simulation state is not finite"
        if self.conflicts.problem:
            return ma.WARN, self.conflicts.problem
        if self.control.paused:
            return ma.OK, "paused"
        if pace["falling_behind"]:
            if self.clock.mode == "lock_step":
                return ma.WARN, (f"falling behind the outside /clock by "
                                 f"{pace['clock_lag_s']:.3f} s; no time is dropped")
            return ma.WARN, (f"falling behind: real-time factor {pace['real_time_factor']:.2f} "
                             f"of {requested:g} requested; running as fast as it can")
        if self.slow_text and self.slow_seconds >= 2:   # not one slow second of a start or stall
            return ma.WARN, (f"cameras below half their rates ({self.slow_text}): no spare CPU "
                             f"time for their renders (sensors_priority "
                             f"{self.sensors.priority}); the simulation keeps its pace")
        return ma.OK, "running"

    def publish(self):
        stats, pace = self.loop.snapshot()
        extra = {
            "real_time_factor": pace["real_time_factor"],
            "requested_real_time_factor": self.control.real_time_factor,
            "step_time_ms": pace["step_time_ms"],
            "falling_behind": pace["falling_behind"],
            "backlog_drops": pace["backlog_drops"],
            "paused": self.control.paused,
            "clock_mode": self.clock.mode,
            "waiting_for_clock": pace["waiting_for_clock"],
            "frames_published": self.publisher.published,
            "frames_dropped": self.publisher.dropped,
            "inputs_refused": sum(self.throttle.counts.values()),
        }
        if self.sensors is not None:
            # measured while running, not over a pause (a paused flame renders once a pose)
            rates = self.sensors.achieved_rates()
            running = pace["ready"] and not self.control.paused
            self.slow_text = cameras_below_half(rates if running else {},
                                                self.sensors.feed.suite.rates())
            self.slow_seconds = self.slow_seconds + 1 if self.slow_text else 0
            for name in ("thermal", "colour"):
                extra[f"{name}_rate_hz"] = rates.get(name, 0.0)
            extra["sensor_snapshots_dropped"] = self.sensors.dropped
            extra["sensors_priority"] = (f"{self.sensors.priority} "
                                         f"({self.sensors.applied_priority})")
        cloud = self.publisher.output(FlameCloud)
        if cloud is not None:
            extra["cloud_build_ms"] = 1e3 * cloud.build_s
        if self.clock.mode == "lock_step":
            extra["clock_lag_s"] = pace["clock_lag_s"]
        level, message = self.level_and_message(stats, pace)
        stamp = self.clock.now_ns()
        msg = ma.diagnostics_from_statistics(stats, stamp, name=self.name,
                                             hardware_id=self.fqn, level=level,
                                             message=message, extra=extra)
        self.pub.publish(msg)
        if self.recorder is not None and pace["ready"] and stamp > 0:
            self.recorder.write("/diagnostics", msg, stamp)


def cameras_below_half(achieved: dict, wanted: dict) -> str:
    """'thermal 0.4 of 9 Hz, ...' for the cameras whose achieved rate is under half the set
    one, or '' (also when nothing was measured)."""
    if not achieved:
        return ""
    return ", ".join(f"{name} {achieved.get(name, 0.0):.1f} of {wanted[name]:g} Hz"
                     for name in ("thermal", "colour")
                     if achieved.get(name, 0.0) < 0.5 * wanted[name])
