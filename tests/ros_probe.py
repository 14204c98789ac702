"""Test helpers: start flame_sim's node as a child process and talk to it over real DDS."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.executors import SingleThreadedExecutor
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import PointCloud2

import msg_adapters as ma

REPO = Path(__file__).resolve().parents[1]
FIRST_MESSAGE_TIMEOUT_S = 180.0  # a fresh checkout compiles the numba kernels first


def domain_id(offset: int) -> int:
    """A ROS_DOMAIN_ID in 1..100 per test process (offset separates test modules)."""
    return 1 + (os.getpid() + offset) % 100


def child_env(domain: int) -> dict:
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               NUMBA_THREADING_LAYER=env.get("NUMBA_THREADING_LAYER", "workqueue"),
               PYTHONPATH=os.pathsep.join([str(REPO), env.get("PYTHONPATH", "")]),
               PYTHONUNBUFFERED="1")
    env.setdefault("AMENT_PREFIX_PATH", str(Path(sys.executable).resolve().parents[1]))
    return env


def start_node(domain: int, log_path: Path, params: dict | None = None,
               module: str = "flame_sim.ros.node", ros_args=()) -> subprocess.Popen:
    """The node as a child process (fork+exec), stdout and stderr to log_path."""
    args = [sys.executable, "-m", module, "--ros-args", *ros_args]
    for key, value in (params or {}).items():
        if isinstance(value, bool):
            value = "true" if value else "false"
        args += ["-p", f"{key}:={value}"]
    log = open(log_path, "w")
    return subprocess.Popen(args, cwd=REPO, env=child_env(domain), stdout=log,
                            stderr=subprocess.STDOUT)


def stop(proc: subprocess.Popen, sig=signal.SIGINT, timeout=20.0) -> int:
    if proc.poll() is None:
        proc.send_signal(sig)
    try:
        return proc.wait(timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        raise AssertionError(f"process {proc.pid} did not exit {timeout} s after {sig!r}")


class Cloud:
    """What a test needs of one received flame/points message."""

    def __init__(self, msg: PointCloud2, received: float):
        self.received = received
        self.stamp_ns = ma.nanoseconds_from_time(msg.header.stamp)
        self.frame_id = msg.header.frame_id
        self.fields = [(f.name, f.offset, f.datatype, f.count) for f in msg.fields]
        self.point_step = msg.point_step
        self.is_dense = msg.is_dense
        self.is_bigendian = msg.is_bigendian
        self.height = msg.height
        self.width = msg.width
        c = ma.flame_from_pointcloud(msg)
        self.positions = c.positions
        self.temperature = c.temperature
        self.fuel = c.fuel

    @property
    def t(self) -> float:
        return self.stamp_ns * 1e-9

    def finite(self) -> bool:
        return bool(np.all(np.isfinite(self.positions)) and np.all(np.isfinite(self.temperature))
                    and np.all(np.isfinite(self.fuel)))


class Probe:
    """An rclpy node in the test process, spun on a background thread."""

    def __init__(self, domain: int, name: str = "probe", namespace: str | None = None):
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain)
        self.node = rclpy.create_node(name, context=self.ctx, namespace=namespace)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.lock = threading.Lock()
        self.clouds: list[Cloud] = []
        self.clocks: list[int] = []
        self.diagnostics: list[dict] = []
        self.node.create_subscription(PointCloud2, "flame/points", self._on_cloud, 10)
        self.node.create_subscription(Clock, "/clock", self._on_clock, 10)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, 10)
        self._running = True
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self):
        while self._running and self.ctx.ok():
            self.executor.spin_once(timeout_sec=0.05)

    def _on_cloud(self, msg):
        cloud = Cloud(msg, time.monotonic())
        with self.lock:
            self.clouds.append(cloud)

    def _on_clock(self, msg):
        with self.lock:
            self.clocks.append(ma.nanoseconds_from_time(msg.clock))

    def _on_diag(self, msg):
        with self.lock:
            self.diagnostics.append(ma.diagnostics_to_dict(msg))

    def latest(self) -> Cloud | None:
        with self.lock:
            return self.clouds[-1] if self.clouds else None

    def clouds_since(self, t_wall: float) -> list:
        with self.lock:
            return [c for c in self.clouds if c.received >= t_wall]

    def wait_for(self, predicate, timeout: float, what: str, poll=0.05):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            value = predicate()
            if value:
                return value
            time.sleep(poll)
        raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")

    def wait_first_cloud(self, proc=None, timeout=FIRST_MESSAGE_TIMEOUT_S) -> Cloud:
        def ready():
            if proc is not None and proc.poll() is not None:
                raise AssertionError(f"node exited early with {proc.returncode}")
            return self.latest()
        return self.wait_for(ready, timeout, "the first flame/points message")

    def wait_sim_time(self, t: float, timeout: float = 60.0) -> Cloud:
        return self.wait_for(lambda: (c := self.latest()) is not None and c.t >= t and c,
                             timeout, f"a cloud stamped at or after {t:.3f} s")

    def call(self, client, request, timeout=15.0):
        if not client.wait_for_service(timeout_sec=timeout):
            raise AssertionError(f"service {client.srv_name} not available")
        future = client.call_async(request)
        self.wait_for(future.done, timeout, f"a response of {client.srv_name}", poll=0.001)
        return future.result()

    def close(self):
        self._running = False
        self._thread.join(timeout=5)
        self.executor.shutdown(timeout_sec=1)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.ctx)
