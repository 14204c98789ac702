"""Full ROS 2 message definitions for MCAP schemas (encoding `ros2msg`).

An MCAP reader that has no ROS install (Foxglove, rosbags, `rerun mcap`) decodes CDR from the
schema alone, so each schema carries its message's .msg text followed by the text of every type
it depends on, in the rosbag2 layout: a line of 80 '=' then 'MSG: pkg/Type' before each.
"""
from __future__ import annotations

import os
import re
import sys
from functools import lru_cache
from pathlib import Path

PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
              "int32", "uint32", "int64", "uint64", "string", "wstring"}
SEPARATOR = "=" * 80


class DefinitionError(LookupError):
    pass


def type_name_of(msg) -> str:
    """'sensor_msgs/msg/PointCloud2' for a generated rclpy message instance or class."""
    cls = msg if isinstance(msg, type) else type(msg)
    pkg = cls.__module__.split(".")[0]
    return f"{pkg}/msg/{cls.__name__}"


def _share_dirs():
    dirs = [Path(p) / "share" for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)
            if p]
    dirs.append(Path(sys.prefix) / "share")
    return dirs


def _split(type_name: str):
    parts = type_name.split("/")
    if len(parts) == 3 and parts[1] == "msg":
        return parts[0], parts[2]
    if len(parts) == 2:
        return parts[0], parts[1]
    raise DefinitionError(f"not a message type name: {type_name!r}")


@lru_cache(maxsize=None)
def msg_text(type_name: str) -> str:
    """The .msg file of a type, from the ament share directories."""
    pkg, name = _split(type_name)
    for share in _share_dirs():
        path = share / pkg / "msg" / f"{name}.msg"
        if path.is_file():
            return path.read_text()
    raise DefinitionError(f"no definition of {pkg}/msg/{name} under "
                          f"{[str(d) for d in _share_dirs()]} (is AMENT_PREFIX_PATH set?)")


def _dependencies(pkg: str, text: str):
    """Non-primitive field types named in a .msg text, as 'pkg/Type', in order of use."""
    out = []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        ftype = line.split()[0]
        if "=" in line.split(None, 1)[-1] and ftype in PRIMITIVES:
            continue  # a constant
        base = re.sub(r"\[.*\]$", "", ftype)
        base = base.split("<=")[0]
        if base in PRIMITIVES:
            continue
        if "/" in base:
            dep_pkg, dep_name = _split(base)
        else:
            dep_pkg, dep_name = pkg, base
        out.append(f"{dep_pkg}/{dep_name}")
    return out


@lru_cache(maxsize=None)
def full_definition(type_name: str) -> str:
    """The message's text, then each dependency's (depth first, each once)."""
    pkg, name = _split(type_name)
    root = msg_text(type_name)
    seen = set()
    parts = []

    def visit(dep_pkg, text):
        for dep in _dependencies(dep_pkg, text):
            if dep in seen:
                continue
            seen.add(dep)
            dep_text = msg_text(dep)
            parts.append(f"{SEPARATOR}\nMSG: {dep}\n{dep_text.rstrip()}\n")
            visit(dep.split("/")[0], dep_text)

    visit(pkg, root)
    return root.rstrip() + "\n" + "".join(parts)
