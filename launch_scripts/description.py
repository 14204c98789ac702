"""The one declarative description of flame_sim's node sets.

Both the ROS 2 launch files (`*.launch.py`, for `ros2 launch flame_sim ...`) and the plain
launcher (`flame-sim-launch`, no ROS install needed) build from `describe()`, so what the tests
start is what the launch files start. A parameter value may be an `Arg`: a launch argument
(LaunchConfiguration in a launch file, `name:=value` on the launcher's command line).
Values of launch arguments are strings parsed as YAML by both (write 30.0 for a double).
"""
from __future__ import annotations

from dataclasses import dataclass, field

PACKAGE = "flame_sim"

# executable (setup.py console_scripts) -> module run by the plain launcher (python -m ...)
MODULES = {
    "flame_sim_node": "flame_sim.ros.command",
    "plate_driver": "launch_scripts.plate_driver",
    "wind_gust": "launch_scripts.wind_gust",
}


@dataclass(frozen=True)
class Arg:
    """A launch argument used as a parameter value."""
    name: str


@dataclass(frozen=True)
class Argument:
    name: str
    default: str
    description: str


@dataclass(frozen=True)
class NodeSpec:
    executable: str
    name: str
    parameters: dict = field(default_factory=dict)
    remappings: tuple = ()
    package: str = PACKAGE

    @property
    def module(self) -> str:
        return MODULES[self.executable]


@dataclass(frozen=True)
class LaunchSpec:
    name: str
    description: str
    arguments: tuple
    nodes: tuple


def _sim_arguments(scene: str, publish_clock: str):
    return (
        Argument("scene", scene, "scene name or scene YAML path"),
        Argument("config_file", "''", "YAML of model parameter overrides"),
        Argument("publish_rate_hz", "30.0", "flame/points frames per wall second"),
        Argument("real_time_factor", "1.0", "simulated seconds per wall second"),
        Argument("frame_id", "world", "frame of flame/points"),
        Argument("publish_clock", publish_clock, "publish /clock (simulation time)"),
        Argument("use_sim_time", "false", "follow an outside /clock (not with publish_clock)"),
        Argument("lock_step", "false", "with use_sim_time: advance by exactly its increments"),
        Argument("durability", "volatile", "volatile | transient_local (clouds, solid states)"),
        Argument("rerun", "''", "'' | spawn | rerun+http://host:port/proxy | file.rrd"),
        Argument("mcap_path", "''", "record to this MCAP file ('' = off)"),
    )


def _sim_node():
    names = ("scene", "config_file", "publish_rate_hz", "real_time_factor", "frame_id",
             "publish_clock", "use_sim_time", "lock_step", "durability", "rerun", "mcap_path")
    return NodeSpec("flame_sim_node", "flame_sim", {n: Arg(n) for n in names})


LAUNCHES = {
    "flame_sim": LaunchSpec(
        "flame_sim", "the flame_sim node alone (default scene: candle)",
        _sim_arguments("candle", "false"), (_sim_node(),)),
    "passing_plate": LaunchSpec(
        "passing_plate", "paper fig. 7: a cold plate driven through the flame by plate_driver",
        _sim_arguments("passing_plate", "true") + (
            Argument("plate_speed_m_s", "0.1", "plate speed along its path"),
            Argument("plate_repeat", "true", "go back and forth"),
        ),
        (_sim_node(),
         NodeSpec("plate_driver", "plate_driver", {
             "use_sim_time": True, "solid": "plate", "start": [-0.05, 0.0, 0.015],
             "end": [0.05, 0.0, 0.015], "speed_m_s": Arg("plate_speed_m_s"),
             "start_delay_s": 1.5, "hold_s": 1.0, "repeat": Arg("plate_repeat"),
             "frame_id": Arg("frame_id")}))),
    "wind": LaunchSpec(
        "wind", "paper fig. 8: a side wind that rises, holds and falls, from wind_gust",
        _sim_arguments("wind", "true") + (
            Argument("gust_peak_m_s", "2.5", "wind speed while the gust holds (the wind scene's)"),
            Argument("gust_period_s", "0.0", "repeat the gust this often (0 = once)"),
        ),
        (_sim_node(),
         NodeSpec("wind_gust", "wind_gust", {
             "use_sim_time": True, "direction": [1.0, 0.0, 0.0],
             "peak_m_s": Arg("gust_peak_m_s"), "start_s": 1.5, "rise_s": 0.2, "hold_s": 1.3,
             "fall_s": 0.2, "period_s": Arg("gust_period_s"), "frame_id": Arg("frame_id")}))),
}


def describe(launch: str) -> LaunchSpec:
    if launch not in LAUNCHES:
        raise KeyError(f"unknown launch {launch!r} (known: {', '.join(LAUNCHES)})")
    return LAUNCHES[launch]


def resolve(spec: LaunchSpec, values: dict | None = None) -> list:
    """(NodeSpec, {parameter: value}) per node, with every Arg replaced by its string value
    (given, else its default); unknown argument names raise KeyError."""
    values = dict(values or {})
    known = {a.name: a.default for a in spec.arguments}
    for name in values:
        if name not in known:
            raise KeyError(f"launch {spec.name!r} has no argument {name!r} "
                           f"(it has: {', '.join(known)})")
    known.update(values)
    out = []
    for node in spec.nodes:
        params = {k: (known[v.name] if isinstance(v, Arg) else v)
                  for k, v in node.parameters.items()}
        out.append((node, params))
    return out


def ros_value(value) -> str:
    """A parameter value as text for `-p name:=value` (YAML, like launch_ros does)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(ros_value(v) for v in value) + "]"
    return str(value)


def command_line(node: NodeSpec, params: dict, python: str) -> list:
    """The plain launcher's command for one node."""
    cmd = [python, "-m", node.module, "--ros-args", "-r", f"__node:={node.name}"]
    for k, v in params.items():
        cmd += ["-p", f"{k}:={ros_value(v)}"]
    for src, dst in node.remappings:
        cmd += ["-r", f"{src}:={dst}"]
    return cmd
