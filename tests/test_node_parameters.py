"""The node's -p values reach the scene as a user means them: a model chosen with -p gets its
own scene block first, so a value given beside it applies even where it equals the other
model's default (the candle's physical 1.45 mm, given with model:=paper, ran at 3 mm)."""
from types import SimpleNamespace

import pytest

from flame_sim.engine.config import load_scene
from flame_sim.ros import parameters


class FakeNode:
    """What load_scene_and_declare_model asks of a node: given values, else the defaults."""

    def __init__(self, scene="candle", **given):
        self.given = {"scene": scene, "config_file": "", **given}
        self.declared = {}

    def get_parameter(self, name):
        return SimpleNamespace(value=self.given[name])

    def declare_parameter(self, name, default, descriptor):
        self.declared[name] = default
        return SimpleNamespace(value=self.given.get(name, default))


def test_a_spacing_given_with_the_paper_model_applies_even_at_the_physical_default():
    physical = load_scene("candle").parameters
    assert physical.model == "physical"
    spacing = physical.particle_spacing_m  # the candle's physical block: 1.45 mm
    node = FakeNode(model="paper", particle_spacing_m=spacing)
    scene = parameters.load_scene_and_declare_model(node)
    assert scene.parameters.model == "paper"
    assert scene.parameters.particle_spacing_m == spacing
    # the declared defaults are the paper model's, so a user sees that model's values
    assert node.declared["particle_spacing_m"] == load_scene(
        "candle", {"model": "paper"}).parameters.particle_spacing_m != spacing


def test_no_values_given_keep_the_scene_and_a_bad_model_is_refused():
    assert parameters.load_scene_and_declare_model(FakeNode()).parameters == \
        load_scene("candle").parameters
    with pytest.raises(ValueError, match="model"):
        parameters.load_scene_and_declare_model(FakeNode(model="no_such_model"))
