"""Hostile YAML files (alias bombs, deep nesting, huge files) are refused within a fraction of a
second with a message naming the file, by every reader: scene files, --config, the node's
config_file; and a --config error names the config file, not the scene."""
import subprocess
import sys
import time

import pytest

from flame_sim.engine.config import SceneError, load_overrides, load_scene
from flame_sim.engine.safe_yaml import MAX_FILE_BYTES
from ros_probe import REPO, child_env, domain_id

FLAME_SIM = str(REPO / ".venv" / "bin" / "flame-sim")
# "well under a second" (issue 10), with room for a loaded 2-core machine: an unbounded
# alias bomb takes about 50 s before MemoryError.
LIMIT_S = 2.0


def bomb(levels=9, width=9) -> str:
    """The classic 'billion laughs': level k is `width` aliases of level k-1 (9^9 strings)."""
    lines = ['a0: &a0 "lol"']
    for k in range(1, levels + 1):
        refs = ", ".join([f"*a{k - 1}"] * width)
        lines.append(f"a{k}: &a{k} [{refs}]")
    return "\n".join(lines) + "\n"


SCENE_HEAD = "name: bomb\nsolids:\n  - {name: wick, shape: sphere, size: [0.003]}\n"


def with_bomb_in(where: str) -> str:
    """A scene whose `where` holds the bomb's top level; the anchors sit in an unused key."""
    text = bomb().replace("\n", "\n  ")
    anchors = "x_anchors:\n  " + text.rstrip() + "\n"
    if where == "description":
        return anchors + SCENE_HEAD + "description: *a9\n"
    if where == "size":
        return anchors + "name: bomb\nsolids:\n  - {name: wick, shape: sphere, size: *a9}\n"
    if where == "parameter":
        return anchors + SCENE_HEAD + "parameters: {sound_speed_m_s: *a9}\n"
    return anchors + SCENE_HEAD + "duration_s: *a9\n"


def refused_quickly(call, path):
    t0 = time.perf_counter()
    with pytest.raises(SceneError) as info:
        call()
    elapsed = time.perf_counter() - t0
    assert elapsed < LIMIT_S, f"{elapsed:.2f} s to refuse"
    assert str(path) in str(info.value)
    return str(info.value)


@pytest.mark.parametrize("where", ["description", "size", "parameter", "duration_s"])
def test_alias_bomb_in_a_scene_is_refused_at_once(tmp_path, where):
    path = tmp_path / f"bomb_{where}.yaml"
    path.write_text(with_bomb_in(where))
    message = refused_quickly(lambda: load_scene(str(path)), path)
    assert "aliases" in message


@pytest.mark.parametrize("text,reason", [
    ("name: x\nv: " + "[" * 200 + "]" * 200 + "\n", "nested deeper"),
    ("a: &a [*a]\n", "recursive"),
    ("name: x\ndescription: '" + "x" * (MAX_FILE_BYTES + 10) + "'\n", "larger than"),
    ("name: \xff\xfe", "not UTF-8"),
    (bomb(levels=6, width=10), "expands to more than"),   # 60 aliases, a million strings
])
def test_other_hostile_files_are_refused(tmp_path, text, reason):
    path = tmp_path / "hostile.yaml"
    path.write_bytes(text.encode("latin-1") if "\xff" in text else text.encode())
    message = refused_quickly(lambda: load_scene(str(path)), path)
    assert reason in message


def test_a_few_aliases_are_still_fine(tmp_path):
    path = tmp_path / "anchors.yaml"
    path.write_text("name: anchored\nsolids:\n"
                    "  - {name: a, shape: sphere, size: &s [0.003], position: &p [0, 0, 0]}\n"
                    "  - {name: b, shape: sphere, size: *s, position: [0.05, 0, 0]}\n")
    scene = load_scene(str(path))
    assert [s.size for s in scene.solids] == [(0.003,), (0.003,)]


def test_a_non_unit_quaternion_in_a_scene_is_refused(tmp_path):
    path = tmp_path / "q.yaml"
    path.write_text("name: q\nsolids:\n  - {name: a, shape: sphere, size: [0.003], "
                    "orientation_xyzw: [0, 0, 0, 0.5]}\n")
    with pytest.raises(SceneError, match=r"orientation_xyzw: .* has norm 0.5"):
        load_scene(str(path))


def test_config_errors_name_the_config_file(tmp_path):
    config = tmp_path / "my_params.yaml"
    config.write_text("cfl_number: 7\n")
    with pytest.raises(SceneError) as info:
        load_scene("candle", load_overrides(str(config)))
    assert "--config" in str(info.value) and str(config) in str(info.value)
    assert "candle.yaml" not in str(info.value)
    assert "cfl_number" in str(info.value)
    config.write_text(bomb())
    refused_quickly(lambda: load_overrides(str(config)), config)


def test_cli_and_node_refuse_a_bomb_without_a_traceback(tmp_path):
    scene = tmp_path / "bomb_scene.yaml"
    scene.write_text(with_bomb_in("description"))
    config = tmp_path / "bomb_config.yaml"
    config.write_text(bomb())
    for args, path in ((["--scene", str(scene)], scene), (["--config", str(config)], config)):
        out = subprocess.run([FLAME_SIM, "run", *args], capture_output=True, text=True,
                             timeout=60)
        assert out.returncode == 2, out.stderr
        assert "Traceback" not in out.stderr and str(path) in out.stderr, out.stderr
    node = subprocess.run([sys.executable, "-m", "flame_sim.ros.node", "--ros-args", "-p",
                           f"config_file:={config}"], capture_output=True, text=True,
                          timeout=60, cwd=REPO, env=child_env(domain_id(83)))
    assert node.returncode == 2, node.stderr
    assert "Traceback" not in node.stderr
    assert f"config_file {str(config)!r}" in node.stderr and "aliases" in node.stderr


def test_a_file_at_the_size_limit_is_read_quickly(tmp_path):
    """The largest file accepted, of many small mappings, is parsed and judged in time."""
    lines, size = [], 0
    while size < MAX_FILE_BYTES - 40:
        lines.append(f"k{len(lines)}: {{a: 1, b: [1, 2]}}")
        size += len(lines[-1]) + 1
    path = tmp_path / "big.yaml"
    path.write_text("\n".join(lines) + "\n")
    assert path.stat().st_size <= MAX_FILE_BYTES
    message = refused_quickly(lambda: load_scene(str(path)), path)
    assert "unknown key" in message or "missing" in message
