"""`wind_gust`: publishes a wind that rises, holds and falls (paper fig. 8).

geometry_msgs/Vector3Stamped on `wind` [m/s]: zero until start_s, a linear rise over rise_s to
peak_m_s along `direction`, held for hold_s, a linear fall over fall_s, then zero; with
period_s > 0 the gust repeats every period_s. Time is the node's clock (use_sim_time follows
flame_sim's /clock).
"""
from __future__ import annotations

import numpy as np

import msg_adapters as ma
from geometry_msgs.msg import Vector3Stamped

from ._driver import DRIVER_QOS, DriverNode, run


def gust_speed(t: float, peak: float, start: float, rise: float, hold: float, fall: float,
               period: float = 0.0) -> float:
    """Wind speed of the gust at time t."""
    if period > 0 and t >= start:
        t = start + (t - start) % period
    s = t - start
    if s <= 0:
        return 0.0
    if s < rise:
        return peak * s / rise
    s -= rise
    if s <= hold:
        return peak
    s -= hold
    if s < fall:
        return peak * (1.0 - s / fall)
    return 0.0


class WindGust(DriverNode):
    def __init__(self):
        super().__init__("wind_gust")
        for name, default in (("direction", [1.0, 0.0, 0.0]), ("peak_m_s", 2.5),
                              ("start_s", 1.5), ("rise_s", 0.2), ("hold_s", 1.3),
                              ("fall_s", 0.2), ("period_s", 0.0)):
            self.declare_parameter(name, default)
        get = self.get_parameter
        d = np.asarray(get("direction").value, dtype=float)
        if d.shape != (3,) or not np.linalg.norm(d) > 0:
            raise ValueError("wind_gust: direction must be a non-zero [x, y, z]")
        self.direction = d / np.linalg.norm(d)
        names = ("peak_m_s", "start_s", "rise_s", "hold_s", "fall_s", "period_s")
        self.args = tuple(float(get(n).value) for n in names)
        if min(self.args[2], self.args[4]) <= 0:
            raise ValueError("wind_gust: rise_s and fall_s must be > 0")
        self.pub = self.create_publisher(Vector3Stamped, "wind", DRIVER_QOS)
        self.get_logger().info(f"gust of {self.args[0]} m/s along {self.direction.tolist()}")

    def tick(self, t, stamp_ns):
        v = self.direction * gust_speed(t, *self.args)
        self.pub.publish(ma.vector3_stamped(v, frame_id=self.frame_id, stamp=stamp_ns))


def main(argv=None) -> int:
    return run(WindGust, argv)


if __name__ == "__main__":
    raise SystemExit(main())
