"""Scene YAML validation, the engine's isolation from ROS/Rerun/MCAP, and `flame-sim run`."""
import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from flame_sim.engine.config import SCENE_NAMES, SceneError, load_scene

ROOT = Path(__file__).resolve().parents[1]
FLAME_SIM = str(ROOT / ".venv" / "bin" / "flame-sim")


@pytest.mark.parametrize("name", SCENE_NAMES)
def test_every_shipped_scene_loads(name):
    scene = load_scene(name)
    assert scene.name == name and scene.solids
    assert any(s.temperature_k > scene.parameters.ignition_temperature_k and
               s.fuel > scene.parameters.min_flame_fuel for s in scene.solids)


@pytest.mark.parametrize("mutate,key", [
    (lambda d: d["solids"][0].update(size=[0.01]), "solids[0].size"),
    (lambda d: d["solids"][0].update(shape="torus"), "solids[0].shape"),
    (lambda d: d["solids"][0].update(colour="red"), "solids[0].colour"),
    (lambda d: d.update(parameters={"sound_speed_m_s": -3}), "parameters.sound_speed_m_s"),
    (lambda d: d.update(parameters={"laplacian": "fancy"}), "parameters.laplacian"),
    (lambda d: d.update(parameters={"min_neighbors": 2.5}), "parameters.min_neighbors"),
    (lambda d: d.update(parameters={"nope": 1}), "parameters.nope"),
    (lambda d: d.update(wind=[[1.0, 0, 0, 0], [0.5, 1, 0, 0]]), "wind[1]"),
    (lambda d: d.update(duration_s="long"), "duration_s"),
    (lambda d: d["solids"][0].update(position=[0, float("nan"), 0]), "solids[0].position[1]"),
    (lambda d: d.update(extra=1), "extra"),
])
def test_bad_scene_is_refused_naming_the_key(tmp_path, mutate, key):
    data = yaml.safe_load((ROOT / "flame_sim" / "scenes" / "candle.yaml").read_text())
    mutate(data)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(SceneError) as info:
        load_scene(str(path))
    assert key in str(info.value)


def test_default_model_is_physical_and_a_wick_without_heat_release_is_refused(tmp_path):
    """Issue 8: the physical model is the default. Its sources burn at their heat_release_w,
    so a scene written for the paper model's fixed-F wick, which would make no flame under it,
    is refused with the fix; under the paper model the same scene loads."""
    assert load_scene("candle").parameters.model == "physical"
    assert load_scene("candle", {"model": "paper"}).parameters.particle_spacing_m == 0.003
    data = yaml.safe_load((ROOT / "flame_sim" / "scenes" / "candle.yaml").read_text())
    del data["solids"][0]["heat_release_w"]
    path = tmp_path / "paper_wick.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(SceneError, match=r"solids\[0\] \(wick\).*heat_release_w"):
        load_scene(str(path))
    assert load_scene(str(path), {"model": "paper"}).solids[0].heat_release_w == 0.0
    data["solids"][0]["temperature_k"] = 300.0    # a cold fuelled solid is no source: loads
    path.write_text(yaml.safe_dump(data))
    assert load_scene(str(path)).parameters.model == "physical"


def test_broken_yaml_and_unknown_scene(tmp_path):
    path = tmp_path / "broken.yaml"
    path.write_text("name: x\nsolids: [ {name: a,\n")
    with pytest.raises(SceneError, match="not valid YAML"):
        load_scene(str(path))
    with pytest.raises(SceneError, match="unknown scene"):
        load_scene("volcano")


def test_engine_imports_no_ros_rerun_or_mcap():
    code = ("import sys, flame_sim.engine.simulation, flame_sim.engine.config, flame_sim.cli, "
            "flame_sim.sensors.colors, flame_sim.sensors.suite;"
            "bad = [m for m in ('rclpy', 'rerun', 'mcap', 'mcap_ros2', 'sensor_msgs') "
            "if m in sys.modules];"
            "print(bad); sys.exit(1 if bad else 0)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr


def test_run_prints_final_statistics_as_json():
    out = subprocess.run([FLAME_SIM, "run", "--scene", "candle", "--duration", "0.4", "--json",
                          "--seed", "3"], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    stats = json.loads(out.stdout.strip().splitlines()[-1])
    for key in ("sim_time_s", "wall_s", "steps", "real_time_factor", "particles",
                "flame_particles", "flame_height_m", "max_temperature_k"):
        assert key in stats
    assert stats["sim_time_s"] == pytest.approx(0.4, abs=1e-12)
    assert stats["flame_particles"] > 0 and stats["steps"] > 100


def test_run_model_flag_selects_the_model_and_its_scene_block():
    out = subprocess.run([FLAME_SIM, "run", "--scene", "candle", "--duration", "0.1", "--json",
                          "--model", "physical", "--no-sensors"], capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stderr
    stats = json.loads(out.stdout.strip().splitlines()[-1])
    assert stats["model"] == "physical" and stats["ghost_particles"] > 0
    # the candle's physical_parameters: 1.45 mm, so more particles than the paper's 3 mm
    assert load_scene("candle", {"model": "physical"}).parameters.particle_spacing_m == 0.00145
    bad = subprocess.run([FLAME_SIM, "run", "--model", "magic"], capture_output=True, text=True,
                         timeout=600)
    assert bad.returncode == 2 and "invalid choice" in bad.stderr


def test_run_refuses_bad_input_with_a_clear_error(tmp_path):
    bad = tmp_path / "p.yaml"
    bad.write_text("cfl_number: 7\n")
    for args in (["--scene", "volcano"], ["--config", str(bad)], ["--duration", "-1"]):
        out = subprocess.run([FLAME_SIM, "run", *args], capture_output=True, text=True,
                             timeout=600)
        assert out.returncode == 2
        assert "flame-sim: error:" in out.stderr and "Traceback" not in out.stderr
