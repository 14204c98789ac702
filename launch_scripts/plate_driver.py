"""`plate_driver`: moves a solid through the flame by publishing its pose (paper fig. 7).

Publishes geometry_msgs/PoseStamped on `solids/<solid>/pose`: the solid waits start_delay_s at
`start`, moves in a straight line to `end` at speed_m_s, holds hold_s, and (repeat) comes back
the same way, over and over. Time is the node's clock: with use_sim_time and flame_sim's
publish_clock, the motion follows simulation time, so the plate keeps its speed in the
simulation even when it runs slower than real time. Any node publishing the same topic (a
robot's own) can replace this one.
"""
from __future__ import annotations

import numpy as np

import msg_adapters as ma
from geometry_msgs.msg import PoseStamped

from ._driver import DRIVER_QOS, DriverNode, run


def plate_position(t: float, start, end, speed: float, start_delay: float, hold: float,
                   repeat: bool) -> np.ndarray:
    """Where the solid is at time t (seconds since the driver started)."""
    a = np.asarray(start, dtype=float)
    b = np.asarray(end, dtype=float)
    length = float(np.linalg.norm(b - a))
    travel = length / speed if length > 0 else 0.0
    s = t - start_delay
    if s <= 0 or travel == 0:
        return a.copy()
    cycle = 2 * (travel + hold)
    if repeat:
        s = s % cycle
    elif s >= travel:
        return b.copy()
    if s < travel:
        return a + (b - a) * (s / travel)
    if s < travel + hold:
        return b.copy()
    s -= travel + hold
    if s < travel:
        return b + (a - b) * (s / travel)
    return a.copy()


class PlateDriver(DriverNode):
    def __init__(self):
        super().__init__("plate_driver")
        self.declare_parameter("solid", "plate")
        self.declare_parameter("start", [-0.05, 0.0, 0.015])
        self.declare_parameter("end", [0.05, 0.0, 0.015])
        self.declare_parameter("speed_m_s", 0.1)
        self.declare_parameter("start_delay_s", 1.5)
        self.declare_parameter("hold_s", 1.0)
        self.declare_parameter("repeat", True)
        get = self.get_parameter
        self.start = [float(v) for v in get("start").value]
        self.end = [float(v) for v in get("end").value]
        self.speed = float(get("speed_m_s").value)
        if len(self.start) != 3 or len(self.end) != 3:
            raise ValueError("plate_driver: start and end must be [x, y, z]")
        if not self.speed > 0:
            raise ValueError(f"plate_driver: speed_m_s must be > 0, got {self.speed}")
        self.delay = float(get("start_delay_s").value)
        self.hold = float(get("hold_s").value)
        self.repeat = bool(get("repeat").value)
        topic = f"solids/{get('solid').value}/pose"
        self.pub = self.create_publisher(PoseStamped, topic, DRIVER_QOS)
        self.get_logger().info(f"driving {topic}: {self.start} -> {self.end} at "
                               f"{self.speed} m/s")

    def tick(self, t, stamp_ns):
        p = plate_position(t, self.start, self.end, self.speed, self.delay, self.hold,
                           self.repeat)
        self.pub.publish(ma.pose_stamped(p, frame_id=self.frame_id, stamp=stamp_ns))


def main(argv=None) -> int:
    return run(PlateDriver, argv)


if __name__ == "__main__":
    raise SystemExit(main())
