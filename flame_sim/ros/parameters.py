"""The node's parameters: its own (scene, rates, frame, clock, recorders) and every model
coefficient of ModelParameters (design note 8: one source of truth), declared with descriptors,
ranges and units; run-time changes are checked here and by the engine, all or nothing."""
from __future__ import annotations

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)

from flame_sim.engine.config import DEFAULT_SCENE, load_overrides, load_scene
from flame_sim.engine.model import FIELDS

DURABILITIES = ("volatile", "transient_local")
# fixed for the run although rclpy declares it settable: the stamps' source cannot change
FIXED_ROS_PARAMETERS = ("use_sim_time",)


def node_parameters():
    """(name, default, description, range, read_only) of the node's own parameters."""
    return [
        ("scene", DEFAULT_SCENE, "shipped scene name (candle, burner, merge, passing_plate, "
         "wind) or a scene YAML path; fixed for the run", None, True),
        ("config_file", "", "YAML of model parameter overrides ({name: value} or "
         "{parameters: {...}}); fixed for the run", None, True),
        ("publish_rate_hz", 30.0, "flame/points frames per second of the node's clock [Hz]",
         (0.1, 1000.0), False),
        ("real_time_factor", 1.0, "simulated seconds per second of the node's clock "
         "(ignored in lock_step) [1]", (0.01, 100.0), False),
        ("frame_id", "world", "frame of every published message (not empty; poses and wind "
         "must use it or '')", None, False),
        ("publish_clock", False, "the node's clock is the simulation time, published on "
         "/clock (for use_sim_time nodes); fixed for the run", None, True),
        ("lock_step", False, "with use_sim_time: advance the flame by exactly the outside "
         "/clock's increments (no pacing, no dropped time); fixed for the run", None, True),
        ("durability", "volatile", "flame/points and solids/<name>/state durability: "
         "volatile | transient_local (late joiners get the last message); fixed for the run",
         None, True),
        ("rerun", "", "'' (off) | 'spawn' | a gRPC URL (rerun+http://...) | a path.rrd; "
         "fixed for the run", None, True),
        ("mcap_path", "", "record the node's topics to this MCAP file ('' = off); fixed "
         "for the run", None, True),
        ("seed", 0, "random seed of the scene's initial state; fixed for the run", None, True),
    ]


def descriptor(name, default, description, unit="", rng=None, read_only=False,
               choices=None) -> ParameterDescriptor:
    shown_unit = f" [{unit}]" if unit and unit != "1" else ""
    d = ParameterDescriptor(name=name, description=description + shown_unit,
                            read_only=read_only)
    if isinstance(default, bool):
        d.type = ParameterType.PARAMETER_BOOL
    elif isinstance(default, int):
        d.type = ParameterType.PARAMETER_INTEGER
        if rng is not None and rng[0] is not None and rng[1] is not None:
            d.integer_range = [IntegerRange(from_value=int(rng[0]), to_value=int(rng[1]),
                                            step=1)]
    elif isinstance(default, float):
        d.type = ParameterType.PARAMETER_DOUBLE
        if rng is not None and rng[0] is not None and rng[1] is not None:
            d.floating_point_range = [FloatingPointRange(from_value=float(rng[0]),
                                                         to_value=float(rng[1]), step=0.0)]
    else:
        d.type = ParameterType.PARAMETER_STRING
    if choices:
        d.additional_constraints = "one of: " + ", ".join(choices)
    if unit:
        d.additional_constraints = (d.additional_constraints + "; " if d.additional_constraints
                                    else "") + f"unit: {unit}"
    return d


def frame_id_problem(value) -> str | None:
    """Why a frame_id is unusable for RViz and tf2 (None when it is fine)."""
    if not isinstance(value, str):
        return "frame_id: expected a string"
    if not value.strip():
        return "frame_id: must not be empty (RViz and tf2 refuse an empty frame)"
    if value.startswith("/") or any(c.isspace() for c in value):
        return f"frame_id: {value!r} must not start with '/' or hold spaces (tf2 names)"
    return None


def declare_node_parameters(node):
    for name, default, desc, rng, ro in node_parameters():
        node.declare_parameter(name, default, descriptor(name, default, desc, rng=rng,
                                                         read_only=ro))
    for name, value in (("frame_id", node.get_parameter("frame_id").value),
                        ("durability", node.get_parameter("durability").value)):
        problem = (frame_id_problem(value) if name == "frame_id" else
                   None if value in DURABILITIES else
                   f"durability: must be one of {list(DURABILITIES)}, got {value!r}")
        if problem:
            raise ValueError(problem)


def load_scene_and_declare_model(node):
    """The scene with config_file and every -p model value applied; the model coefficients
    declared with the scene's values as defaults (a bad value raises, naming it).

    `model` is declared first and, where it is set, the scene is read again for that model
    before the rest are declared: their defaults are then the chosen model's, so a value
    given with -p that equals the other model's default still applies (the candle's physical
    1.45 mm given with `model:=paper`, whose default is 3 mm, once ran at 3 mm)."""
    scene_name = node.get_parameter("scene").value
    base = load_overrides(node.get_parameter("config_file").value or None, "config_file")
    scene = load_scene(scene_name, base)
    overrides = dict(base)
    order = ["model"] + [name for name in FIELDS if name != "model"]
    for name in order:
        f = FIELDS[name]
        meta = f.metadata
        default = getattr(scene.parameters, name)
        desc = descriptor(name, default, meta["description"], meta["unit"],
                          (meta["min"], meta["max"]), read_only=False, choices=meta["choices"])
        if not meta["runtime"]:
            desc.description += "; fixed for a run (set at start-up)"
        value = node.declare_parameter(name, default, desc).value
        if value != default:
            overrides[name] = value
            if name == "model":
                scene = load_scene(scene_name, overrides)
    return load_scene(scene_name, overrides) if overrides != base else scene


def split_changes(params):
    """({model coefficient: value}, {node parameter: value}, refusal or None)."""
    model, own = {}, {}
    for p in params:
        if p.name in FIXED_ROS_PARAMETERS:
            return model, own, f"{p.name}: fixed for the run (restart the node to change it)"
        if p.name in FIELDS:
            value = p.value
            kind = type(FIELDS[p.name].default)
            if kind is float and isinstance(value, int) and not isinstance(value, bool):
                value = float(value)
            model[p.name] = value
        else:
            own[p.name] = p.value
    if "frame_id" in own:
        problem = frame_id_problem(own["frame_id"])
        if problem:
            return model, own, problem
    return model, own, None


def refused(reason: str) -> SetParametersResult:
    return SetParametersResult(successful=False, reason=reason)


def accepted() -> SetParametersResult:
    return SetParametersResult(successful=True)
