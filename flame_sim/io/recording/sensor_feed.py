"""The sensors' products for recordings and the node: what is due, computed once per frame,
and the ROS messages they make (topic names of DESIGN.md).

    feed = SensorFeed(SensorSuite(scene))
    frame = feed.frame(sim)              # shared by the MCAP and Rerun sinks of one run
    for topic, msg in sensor_messages(frame, "world"): ...

Images carry their camera's optical frame (`thermal_optical_frame`, `camera_optical_frame`:
z forward, x right, y down); probe temperatures and heat fluxes the world frame. With each
image goes the camera's mount, as the PoseStamped a robot would send on `thermal/pose` or
`camera/pose` (the camera body in the world frame), so a replay knows where each image was
taken.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

from flame_sim.sensors.suite import Schedule, SensorSuite, Snapshot

THERMAL_IMAGE = "thermal/image"
THERMAL_INFO = "thermal/camera_info"
CAMERA_IMAGE = "camera/image"
CAMERA_INFO = "camera/camera_info"
THERMAL_POSE = "thermal/pose"
CAMERA_POSE = "camera/pose"
THERMAL_FRAME_ID = "thermal_optical_frame"
CAMERA_FRAME_ID = "camera_optical_frame"


def probe_topics(name: str):
    return f"probes/{name}/temperature", f"probes/{name}/heat_flux"


@dataclass
class SensorFrame:
    """The products due at one time; a product not due is None."""
    stamp_ns: int
    thermal: object = None          # float32 (h, w) kelvin
    colour: object = None           # uint8 (h, w, 3)
    probes: list | None = None      # [ProbeReading]
    thermal_camera: object = None   # the PinholeCamera each image was taken with
    colour_camera: object = None
    cost_s: dict = field(default_factory=dict)


class SensorFeed:
    """A SensorSuite on a Schedule of simulation time; costs per product are kept."""

    def __init__(self, suite: SensorSuite):
        self.suite = suite
        self.schedule = Schedule(suite.rates())
        self.frames = {"thermal": 0, "colour": 0, "probes": 0}
        self.wall_s = {"thermal": 0.0, "colour": 0.0, "probes": 0.0}
        self._cache = (None, None)

    @classmethod
    def for_sim(cls, sim) -> "SensorFeed":
        return cls(SensorSuite(sim.scene))

    def frame(self, sim) -> SensorFrame:
        """The products due at the simulation's current time (computed once per time)."""
        key = (id(sim), sim.steps, sim.time)
        if self._cache[0] != key:
            due = self.schedule.due(sim.time)
            snap = Snapshot.of(sim) if due else None
            self._cache = (key, self.compute(snap, due, round(sim.time * 1e9)))
        return self._cache[1]

    def compute(self, snap, due, stamp_ns: int) -> SensorFrame:
        out = SensorFrame(int(stamp_ns))
        suite = self.suite
        for name in due:
            t0 = time.perf_counter()
            if name == "thermal":
                out.thermal = suite.thermal_image(snap)
                out.thermal_camera = suite.thermal.camera
            elif name == "colour":
                out.colour = suite.colour_image(snap)
                out.colour_camera = suite.colour.camera
            elif name == "probes":
                out.probes = suite.probe_readings(snap)
            cost = time.perf_counter() - t0
            out.cost_s[name] = cost
            self.wall_s[name] += cost
            self.frames[name] += 1
        return out

    def summary(self) -> dict:
        out = {}
        for name, n in self.frames.items():
            out[f"sensor_{name}_frames"] = n
            out[f"sensor_{name}_ms_per_frame"] = 1e3 * self.wall_s[name] / n if n else 0.0
        return out


def sensor_messages(frame: SensorFrame, world_frame_id: str = "world",
                    thermal_frame_id: str = THERMAL_FRAME_ID,
                    camera_frame_id: str = CAMERA_FRAME_ID) -> list:
    """[(relative topic, message)] of a SensorFrame, stamped with its time."""
    import msg_adapters as ma
    stamp = frame.stamp_ns
    out = []
    if frame.thermal is not None:
        cam = frame.thermal_camera
        out.append((THERMAL_POSE, ma.pose_stamped(cam.position, cam.orientation_xyzw,
                                                  world_frame_id, stamp)))
        out.append((THERMAL_IMAGE, ma.image_msg(frame.thermal, "32FC1", thermal_frame_id, stamp)))
        out.append((THERMAL_INFO, ma.camera_info_from_camera(frame.thermal_camera,
                                                             thermal_frame_id, stamp)))
    if frame.colour is not None:
        cam = frame.colour_camera
        out.append((CAMERA_POSE, ma.pose_stamped(cam.position, cam.orientation_xyzw,
                                                 world_frame_id, stamp)))
        out.append((CAMERA_IMAGE, ma.image_msg(frame.colour, "rgb8", camera_frame_id, stamp)))
        out.append((CAMERA_INFO, ma.camera_info_from_camera(frame.colour_camera,
                                                            camera_frame_id, stamp)))
    for reading in frame.probes or ():
        t_topic, q_topic = probe_topics(reading.name)
        out.append((t_topic, ma.temperature_msg(reading.temperature_k, world_frame_id, stamp)))
        out.append((q_topic, ma.heat_flux_msg(reading.heat_flux_w_m2, world_frame_id, stamp)))
    return out
