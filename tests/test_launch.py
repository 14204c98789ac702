"""Launch: the plain launcher runs a node set from the shared description, and the ROS 2 launch
files build the same set (checked with small stand-ins for `launch` and `launch_ros`)."""
import ast
import importlib.util
import signal
import subprocess
import sys
import time
import types

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped

from launch_scripts import description as desc
from launch_scripts.plate_driver import plate_position
from launch_scripts.wind_gust import gust_speed
from ros_probe import REPO, Probe, child_env, domain_id, stop

LAUNCH_FILES = {"flame_sim": "flame_sim.launch.py", "passing_plate": "passing_plate.launch.py",
                "wind": "wind.launch.py"}


# ---------------------------------------------------------------- stand-ins for launch
class _Recorded:
    def __init__(self, *args, **kwargs):
        self.args = args
        self.kwargs = kwargs


class _LaunchConfiguration:
    def __init__(self, name):
        self.name = name


def fake_launch_modules():
    launch = types.ModuleType("launch")
    launch.LaunchDescription = type("LaunchDescription", (_Recorded,), {})
    actions = types.ModuleType("launch.actions")
    actions.DeclareLaunchArgument = type("DeclareLaunchArgument", (_Recorded,), {})
    subs = types.ModuleType("launch.substitutions")
    subs.LaunchConfiguration = _LaunchConfiguration
    launch.actions, launch.substitutions = actions, subs
    launch_ros = types.ModuleType("launch_ros")
    ros_actions = types.ModuleType("launch_ros.actions")
    ros_actions.Node = type("Node", (_Recorded,), {})
    launch_ros.actions = ros_actions
    return {"launch": launch, "launch.actions": actions, "launch.substitutions": subs,
            "launch_ros": launch_ros, "launch_ros.actions": ros_actions}


def load_launch_file(path):
    spec = importlib.util.spec_from_file_location(path.stem.replace(".", "_"), path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("launch", sorted(LAUNCH_FILES))
def test_launch_file_builds_the_described_nodes(launch, monkeypatch):
    path = REPO / "launch_scripts" / LAUNCH_FILES[launch]
    ast.parse(path.read_text())
    for name, module in fake_launch_modules().items():
        monkeypatch.setitem(sys.modules, name, module)
    ld = load_launch_file(path).generate_launch_description()
    actions = ld.args[0]
    declared = [a for a in actions if type(a).__name__ == "DeclareLaunchArgument"]
    nodes = [a for a in actions if type(a).__name__ == "Node"]
    spec = desc.describe(launch)
    assert [(a.args[0], a.kwargs["default_value"]) for a in declared] == \
        [(a.name, a.default) for a in spec.arguments]
    assert len(nodes) == len(spec.nodes)
    for node, want in zip(nodes, spec.nodes):
        kw = node.kwargs
        assert (kw["package"], kw["executable"], kw["name"]) == \
            ("flame_sim", want.executable, want.name)
        (params,) = kw["parameters"]
        assert set(params) == set(want.parameters)
        for key, value in want.parameters.items():
            got = params[key]
            if isinstance(value, desc.Arg):
                assert isinstance(got, _LaunchConfiguration) and got.name == value.name
            else:
                assert got == value
        assert kw["remappings"] == list(want.remappings)
    # every executable is a console script of setup.py, and every Arg is declared
    setup = (REPO / "setup.py").read_text()
    for node in spec.nodes:
        assert f"{node.executable} = " in setup
        for value in node.parameters.values():
            if isinstance(value, desc.Arg):
                assert value.name in {a.name for a in spec.arguments}


def test_launch_files_do_not_need_launch_at_import():
    """Importing a launch file (as setup.py's data_files glob and tools do) needs no ROS."""
    code = ("import importlib.util, sys; "
            f"spec = importlib.util.spec_from_file_location('f', {str(REPO)!r} + "
            "'/launch_scripts/passing_plate.launch.py'); "
            "m = importlib.util.module_from_spec(spec); spec.loader.exec_module(m); "
            "print('launch' in sys.modules, callable(m.generate_launch_description))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    assert out == ["False", "True"]


def test_resolve_and_command_line():
    spec = desc.describe("passing_plate")
    (sim, sim_params), (driver, drv_params) = desc.resolve(spec, {"plate_speed_m_s": "0.2"})
    assert sim.executable == "flame_sim_node" and sim_params["scene"] == "passing_plate"
    assert sim_params["publish_clock"] == "true"
    assert drv_params["speed_m_s"] == "0.2" and drv_params["use_sim_time"] is True
    cmd = desc.command_line(driver, drv_params, "py")
    assert cmd[:5] == ["py", "-m", "launch_scripts.plate_driver", "--ros-args", "-r"]
    assert "start:=[-0.05, 0.0, 0.015]" in cmd and "use_sim_time:=true" in cmd
    with pytest.raises(KeyError, match="no argument 'nope'"):
        desc.resolve(spec, {"nope": "1"})


def test_driver_profiles():
    # plate: waits, crosses at the given speed, holds, comes back
    args = dict(start=[-0.05, 0, 0.015], end=[0.05, 0, 0.015], speed=0.1, start_delay=1.5,
                hold=1.0, repeat=True)
    assert plate_position(0.0, **args)[0] == -0.05
    assert plate_position(2.0, **args)[0] == pytest.approx(0.0)
    assert plate_position(3.0, **args)[0] == pytest.approx(0.05)
    assert plate_position(3.5, **args)[0] == pytest.approx(0.05)
    assert plate_position(4.0, **args)[0] == pytest.approx(0.0)
    assert plate_position(4.5, **args)[0] == pytest.approx(-0.05)  # holds at the start
    assert plate_position(6.0, **args)[0] == pytest.approx(0.0)    # and crosses again
    assert plate_position(100.0, **{**args, "repeat": False})[0] == 0.05
    # gust: rises, holds, falls
    g = dict(peak=1.5, start=1.5, rise=0.2, hold=1.3, fall=0.2)
    assert gust_speed(1.0, **g) == 0.0
    assert gust_speed(1.6, **g) == pytest.approx(0.75)
    assert gust_speed(2.5, **g) == 1.5
    assert gust_speed(3.1, **g) == pytest.approx(0.75)
    assert gust_speed(4.0, **g) == 0.0
    assert gust_speed(11.6, **g, period=10.0) == pytest.approx(0.75)
    speeds = [gust_speed(t, **g) for t in np.linspace(0, 4, 401)]
    assert max(speeds) == 1.5 and speeds[-1] == 0.0


def test_launcher_runs_node_and_driver(tmp_path):
    """flame-sim-launch passing_plate: both nodes come up, the driver's poses move the plate,
    the flame clouds arrive, and SIGINT to the launcher stops everything cleanly."""
    domain = domain_id(50)
    log = open(tmp_path / "launch.log", "w")
    scene = REPO / "tests" / "data" / "plate_scene.yaml"
    proc = subprocess.Popen([sys.executable, "-m", "launch_scripts.launcher", "passing_plate",
                             "publish_rate_hz:=20.0", f"scene:={scene}"],
                            cwd=REPO, env=child_env(domain), stdout=log,
                            stderr=subprocess.STDOUT)
    probe = Probe(domain, "probe_launch")
    poses = []
    probe.node.create_subscription(PoseStamped, "solids/plate/pose",
                                   lambda m: poses.append(m.pose.position.x), 10)
    try:
        probe.wait_first_cloud(proc)
        probe.wait_for(lambda: {"flame_sim", "plate_driver"} <= set(probe.node.get_node_names()),
                       30.0, "both nodes in the graph")
        # the driver follows simulation time (/clock): the plate starts moving at t = 1.5 s
        # (whether this probe sees its first poses depends on discovery: check the motion)
        probe.wait_for(lambda: len(poses) > 5 and max(poses) - min(poses) > 0.01, 90.0,
                       "the plate to move")
        xs = list(poses)
        assert all(-0.05 - 1e-9 <= x <= 0.05 + 1e-9 for x in xs), xs
        assert probe.latest().finite()
    finally:
        rc = stop(proc, signal.SIGINT, timeout=30.0)
        probe.close()
        log.close()
    text = (tmp_path / "launch.log").read_text()
    assert rc == 0, text[-3000:]
    assert "Traceback" not in text, text[-3000:]
    assert text.count("shutting down") == 2, text[-3000:]


def test_launcher_refuses_unknown_argument():
    out = subprocess.run([sys.executable, "-m", "launch_scripts.launcher", "wind", "bogus:=1"],
                         cwd=REPO, capture_output=True, text=True, env=child_env(1))
    assert out.returncode == 2 and "no argument 'bogus'" in out.stderr


def test_launcher_stops_all_when_one_exits(tmp_path):
    t0 = time.monotonic()
    out = subprocess.run([sys.executable, "-m", "launch_scripts.launcher", "flame_sim",
                          "scene:=no_such_scene"], cwd=REPO, capture_output=True, text=True,
                         env=child_env(domain_id(60)), timeout=120)
    assert out.returncode == 2, out.stdout + out.stderr
    assert "flame_sim exited with 2" in out.stdout
    assert time.monotonic() - t0 < 120


def test_node_doc_lists_every_parameter():
    """docs/NODE.md names every parameter the node declares (model and node ones)."""
    from flame_sim.engine.model import FIELDS
    from flame_sim.ros.parameters import node_parameters
    text = (REPO / "docs" / "NODE.md").read_text()
    names = list(FIELDS) + [p[0] for p in node_parameters()]
    missing = [n for n in names if f"`{n}`" not in text]
    assert not missing, missing
