"""What the node publishes with every frame: one class per published product.

An output has two halves, one per thread (design note 10):
- `capture(sim)` runs on the simulation thread with the engine held: it copies what it needs
  (arrays, poses) and must stay cheap, because the simulation waits for it;
- `publish(data, stamp_ns, frame_id)` runs on the publisher thread: it builds the messages,
  publishes them and returns [(topic, message)], which the publisher records (MCAP).

To add a product (a thermal camera, a probe), write one such class and list it in
`default_outputs()`; FramePublisher and the node need no change. See docs/NODE.md.
"""
from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field

import numpy as np
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import PointCloud2
from visualization_msgs.msg import MarkerArray

import msg_adapters as ma
from flame_sim.ros.inputs import WIND_TOPIC, pose_topic

POINTS_TOPIC = "flame/points"
MARKERS_TOPIC = "solids/markers"
CLOCK_TOPIC = "/clock"


def state_topic(name: str) -> str:
    return f"solids/{name}/state"


def product_qos(durability: str = "volatile", depth: int = 5) -> QoSProfile:
    """Reliable + keep-last: matched by reliable and best-effort subscribers alike (RViz,
    Foxglove bridge, rosbag2, plain rclpy). Volatile by default so late joiners get no stale
    cloud; transient_local also matches subscribers that ask for it (an RViz option)."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=(DurabilityPolicy.TRANSIENT_LOCAL
                                  if durability == "transient_local"
                                  else DurabilityPolicy.VOLATILE))


POINTS_QOS = product_qos()
CLOCK_QOS = product_qos(depth=10)
# markers are a description of the scene: a late RViz gets the last one
MARKERS_QOS = product_qos("transient_local", depth=1)


def hint_on_incompatible_qos(node, topic: str) -> PublisherEventCallbacks:
    """A subscriber whose QoS this publisher cannot serve is named in a warning with the fix
    (rclpy otherwise only says 'incompatible QoS' on the subscriber's side)."""
    def on_incompatible(event):
        policy = getattr(event.last_policy_kind, "name", str(event.last_policy_kind))
        fix = (" (start the node with durability:=transient_local)"
               if "DURABILITY" in policy else "")
        node.get_logger().warning(f"{node.resolve_topic_name(topic)}: a subscriber asks for "
                                  f"a QoS this node does not offer ({policy}){fix}")
    return PublisherEventCallbacks(incompatible_qos=on_incompatible)


@dataclass
class Frame:
    """A finished frame: what each output captured, safe to read while the simulation goes
    on. ready_ns: time.monotonic_ns() when it was finished (latency studies)."""
    stamp_ns: int
    ready_ns: int
    products: dict = field(default_factory=dict)   # output name -> captured data


class FlameCloud:
    """flame/points: the flame particles as PointCloud2 (msg_adapters.pointcloud)."""
    name = POINTS_TOPIC

    def __init__(self, node, durability="volatile"):
        self.pub = node.create_publisher(PointCloud2, POINTS_TOPIC, product_qos(durability),
                                         event_callbacks=hint_on_incompatible_qos(
                                             node, POINTS_TOPIC))
        self.topic = node.resolve_topic_name(POINTS_TOPIC)
        self.build_s = 0.0
        self.points = 0

    def capture(self, sim):
        return sim.flame_particles()   # (x, T, F) copies

    def publish(self, data, stamp_ns, frame_id):
        x, t, f = data
        t0 = time.perf_counter()
        msg = ma.pointcloud_from_flame(x, t, f, frame_id, stamp_ns)
        self.build_s = time.perf_counter() - t0
        self.points = msg.width
        self.pub.publish(msg)
        return [(self.topic, msg)]


class SimulationClock:
    """/clock: the simulation time, when the node is the graph's clock (publish_clock).
    `stop()` withdraws the publisher (another node is the clock)."""
    name = CLOCK_TOPIC

    def __init__(self, node):
        self.node = node
        self.pub = node.create_publisher(Clock, CLOCK_TOPIC, CLOCK_QOS)
        self._lock = threading.Lock()   # stop() (executor) against publish (publisher)

    def capture(self, sim):
        return None   # the frame's stamp is the simulation time in this mode

    def publish(self, _data, stamp_ns, _frame_id):
        with self._lock:
            if self.pub is None:
                return []
            msg = Clock(clock=ma.time_from_nanoseconds(stamp_ns))
            self.pub.publish(msg)
        return [(CLOCK_TOPIC, msg)]

    def stop(self):
        with self._lock:
            pub, self.pub = self.pub, None
        if pub is not None:
            self.node.destroy_publisher(pub)


class SolidStates:
    """solids/<name>/state: every solid's current pose (PoseStamped), at the cloud's rate."""
    name = "solids/state"

    def __init__(self, node, names, durability="volatile"):
        self.pubs = {}
        for n in names:
            topic = state_topic(n)
            self.pubs[n] = (node.resolve_topic_name(topic),
                            node.create_publisher(PoseStamped, topic, product_qos(durability),
                                                  event_callbacks=hint_on_incompatible_qos(
                                                      node, topic)))

    def capture(self, sim):
        return [(n, b.position.copy(), b.orientation.copy()) for n, b in sim.bodies.items()]

    def publish(self, data, stamp_ns, frame_id):
        out = []
        for n, position, quaternion in data:
            topic, pub = self.pubs[n]
            msg = ma.pose_stamped(position, quaternion, frame_id, stamp_ns)
            pub.publish(msg)
            out.append((topic, msg))
        return out


def solid_rgba(spec, ignition_k: float):
    """Black-body colour for a solid hotter than ignition (a wick), grey otherwise."""
    if spec.temperature_k > ignition_k:
        from flame_sim.sensors.colors import blackbody_rgb8
        rgb = np.asarray(blackbody_rgb8(spec.temperature_k), dtype=float).reshape(-1)[:3] / 255
        return (*rgb, 1.0)
    return (0.6, 0.6, 0.65, 1.0)


class SolidMarkers:
    """solids/markers: every solid's shape (visualization_msgs/MarkerArray) for RViz and
    Foxglove; transient-local, so a viewer that starts later still gets the scene."""
    name = MARKERS_TOPIC

    def __init__(self, node, sim):
        self.pub = node.create_publisher(MarkerArray, MARKERS_TOPIC, MARKERS_QOS)
        self.topic = node.resolve_topic_name(MARKERS_TOPIC)
        ignition = sim.params.ignition_temperature_k
        self.shapes = {s.name: (s.shape, tuple(s.size), solid_rgba(s, ignition))
                       for s in sim.scene.solids}

    def capture(self, sim):
        return [(n, b.position.copy(), b.orientation.copy()) for n, b in sim.bodies.items()]

    def publish(self, data, stamp_ns, frame_id):
        solids = [(n, *self.shapes[n][:2], p, q, self.shapes[n][2]) for n, p, q in data]
        msg = ma.solid_markers(solids, frame_id, stamp_ns)
        self.pub.publish(msg)
        return [(self.topic, msg)]


class RecordedInputs:
    """Recorded, not published: the poses and wind the engine applied, under the input topics
    (as `flame-sim run --mcap` records them), so replay drives a node like the original."""
    name = "recorded inputs"

    def __init__(self, node):
        self.node = node

    def capture(self, sim):
        return ([(n, b.position.copy(), b.orientation.copy()) for n, b in sim.bodies.items()],
                sim.wind.copy())

    def publish(self, data, stamp_ns, frame_id):
        poses, wind = data
        resolve = self.node.resolve_topic_name
        out = [(resolve(pose_topic(n)), ma.pose_stamped(p, q, frame_id, stamp_ns))
               for n, p, q in poses]
        out.append((resolve(WIND_TOPIC), ma.vector3_stamped(wind, frame_id, stamp_ns)))
        return out


def default_outputs(node, sim, durability="volatile", publish_clock=False, recording=False):
    """The node's products, in publishing order."""
    outputs = [FlameCloud(node, durability), SolidStates(node, list(sim.bodies), durability),
               SolidMarkers(node, sim)]
    if publish_clock:
        outputs.append(SimulationClock(node))
    if recording:
        outputs.append(RecordedInputs(node))
    return outputs


class FramePublisher:
    """Publishes Frames through the outputs on its own thread; the newest frame wins if
    publishing is slower than the simulation. Also used by bench/bench_node.py."""

    def __init__(self, node, outputs, frame_id: str, recorder=None,
                 latency_log: str | None = None):
        self.node = node
        self.outputs = list(outputs)
        self.frame_id = frame_id
        self.recorder = recorder
        self._cond = threading.Condition()
        self._frame = None
        self._stop = False
        self.published = 0
        self.dropped = 0
        self._latency = open(latency_log, "a") if latency_log else None
        self._thread = threading.Thread(target=self._loop, name="flame_sim.publish",
                                        daemon=True)
        self._thread.start()

    def capture(self, sim, stamp_ns: int) -> Frame:
        """Simulation thread, engine held: a Frame of every output's data."""
        return Frame(stamp_ns, time.monotonic_ns(),
                     {out.name: out.capture(sim) for out in self.outputs})

    def output(self, kind):
        return next((o for o in self.outputs if isinstance(o, kind)), None)

    def submit(self, frame: Frame):
        with self._cond:
            if self._frame is not None:
                self.dropped += 1
            self._frame = frame
            self._cond.notify()

    def _loop(self):
        while True:
            with self._cond:
                while self._frame is None and not self._stop:
                    self._cond.wait()
                if self._stop:
                    return
                frame, self._frame = self._frame, None
            try:
                self._publish(frame)
            except Exception as exc:  # a publishing error must not end the node's output
                self.node.get_logger().error(f"publishing a frame failed: {exc!r}")

    def _publish(self, frame: Frame):
        sent = []
        for out in self.outputs:
            if out.name in frame.products:
                sent += out.publish(frame.products[out.name], frame.stamp_ns, self.frame_id)
        self.published += 1
        if self._latency is not None:
            cloud = self.output(FlameCloud)
            self._latency.write(f"{frame.stamp_ns} {frame.ready_ns} {time.monotonic_ns()} "
                                f"{cloud.points if cloud else 0}\n")
            self._latency.flush()
        if self.recorder is not None:
            for topic, msg in sent:
                self.recorder.write(topic, msg, frame.stamp_ns)

    def close(self):
        with self._cond:
            self._stop = True
            self._cond.notify()
        self._thread.join(timeout=5.0)
        if self._latency is not None:
            self._latency.close()
