"""Solids on their true surfaces (engine/surface_sampling.py, the physical model's sampling):
the same wick at every spacing, touching bodies sharing one surface, no fuel vapour emitted
into a hollow solid's cavity, and no gas trapped in or under the wick."""
import numpy as np
import pytest

from flame_sim.engine.config import load_scene
from flame_sim.engine.emission import emission_sites
from flame_sim.engine.particles import GAS
from flame_sim.engine.simulation import Simulation
from flame_sim.engine.solids import posed_points, shape_points
from flame_sim.engine.surface_sampling import (SHARED_SURFACE_SPACINGS, depth_below_surface,
                                               surface_body, surface_points)
from engine_helpers import scene

SPACINGS = (0.003, 0.002, 0.00145, 0.00125, 0.001)
SHAPES = [("box", [0.010, 0.006, 0.004]), ("plate", [0.036, 0.024, 0.003]),
          ("cylinder", [0.003, 0.006]), ("cylinder", [0.010, 0.006]), ("sphere", [0.005])]


def _nearest(points):
    d = np.sqrt(((points[:, None] - points[None]) ** 2).sum(-1))
    np.fill_diagonal(d, np.inf)
    return d.min(1)


@pytest.mark.parametrize("shape,size", SHAPES)
@pytest.mark.parametrize("d", SPACINGS)
def test_the_outer_layer_lies_on_the_true_surface_at_every_spacing(shape, size, d):
    pts = surface_points(shape, size, d, hollow=False)
    depth = depth_below_surface(shape, size, pts)
    assert depth.min() == pytest.approx(0.0, abs=1e-12)     # on the surface, never outside
    if shape in ("box", "plate"):
        for k in range(3):
            if size[k] >= 0.5 * d:
                assert np.abs(pts[:, k]).max() == pytest.approx(size[k] / 2, abs=1e-12)
    if shape == "cylinder":
        assert np.hypot(pts[:, 0], pts[:, 1]).max() == pytest.approx(size[0], abs=1e-12)
        assert pts[:, 2].min() == pytest.approx(-size[1] / 2, abs=1e-12)
        assert pts[:, 2].max() == pytest.approx(size[1] / 2, abs=1e-12)
    # about a spacing apart: no near-duplicates, no holes wider than the kernel sees
    gap = _nearest(pts)
    assert gap.min() > 0.45 * d and np.median(gap) < 1.35 * d


def test_the_lattice_wick_changes_with_the_spacing_and_the_surface_wick_does_not():
    """The reason for the sampling: the first version's wick is 4 mm of particles tall at
    2 mm and 5.8 mm at 1.45 mm (a 6 mm wick); on the surface it is 6 mm at both."""
    tall = {}
    for sampler in (shape_points, surface_points):
        for d in (0.002, 0.00145):
            z = sampler("cylinder", [0.003, 0.006], d, False)[:, 2]
            tall[sampler.__name__, d] = z.max() - z.min()
    assert tall["shape_points", 0.002] == pytest.approx(0.004)
    assert tall["shape_points", 0.00145] == pytest.approx(0.0058)
    assert tall["surface_points", 0.002] == pytest.approx(0.006)
    assert tall["surface_points", 0.00145] == pytest.approx(0.006)


def test_a_plate_thinner_than_half_a_spacing_keeps_one_layer():
    pts = surface_points("plate", [0.01, 0.01, 0.0005], 0.002)
    assert np.all(pts[:, 2] == 0.0) and len(pts) == 6 * 6


@pytest.mark.parametrize("shape,size", SHAPES)
def test_hollow_keeps_two_spacings_below_the_surface(shape, size):
    d = 0.001
    full = surface_points(shape, size, d, hollow=False)
    shell = surface_points(shape, size, d, hollow=True)
    assert depth_below_surface(shape, size, shell).max() <= 2 * d + 1e-12
    deep = depth_below_surface(shape, size, full) > 2 * d + 1e-12
    assert len(shell) == len(full) - deep.sum()


def test_depth_below_surface():
    pts = np.array([[0.0, 0.0, 0.0], [0.0025, 0.0, 0.0], [0.0, 0.0, 0.0029], [0.004, 0, 0]])
    depth = depth_below_surface("cylinder", [0.003, 0.006], pts)
    assert depth == pytest.approx([0.003, 0.0005, 0.0001, -0.001])
    assert depth_below_surface("box", [0.02, 0.01, 0.004], pts[:1]) == pytest.approx([0.002])
    assert depth_below_surface("sphere", [0.002], pts[3:]) == pytest.approx([-0.002])


def test_touching_bodies_share_one_surface():
    """The merge's two wicks touch at x = 0: the later one drops its particles there."""
    d = 0.0015
    specs = scene({"particle_spacing_m": d}, solids=[
        {"name": "left", "shape": "cylinder", "size": [0.003, 0.006], "position": [-0.003, 0, 0]},
        {"name": "right", "shape": "cylinder", "size": [0.003, 0.006], "position": [0.003, 0, 0]},
    ]).solids
    left = surface_body(specs[0], d, np.zeros((0, 3)))
    left_world = posed_points(left, specs[0].position, specs[0].orientation_xyzw)
    right = surface_body(specs[1], d, left_world)
    alone = surface_points("cylinder", [0.003, 0.006], d)
    assert len(left) == len(alone) and 0 < len(right) < len(alone)
    right_world = posed_points(right, specs[1].position, specs[1].orientation_xyzw)
    gap = np.sqrt(((right_world[:, None] - left_world[None]) ** 2).sum(-1)).min()
    assert gap >= SHARED_SURFACE_SPACINGS * d


def test_the_physical_model_samples_surfaces_and_the_paper_model_the_lattice():
    for model, sampler in (("physical", surface_points), ("paper", shape_points)):
        sim = Simulation(load_scene("candle", {"model": model, "particle_spacing_m": 0.002}))
        assert sim.params.solid_sampling == ("surface" if model == "physical" else "lattice")
        wick = sim.bodies["wick"]
        assert np.array_equal(wick.local, sampler("cylinder", [0.003, 0.006], 0.002))


@pytest.mark.parametrize("sampling", ["lattice", "surface"])
def test_no_fuel_vapour_is_emitted_inside_the_wick(sampling):
    """At 1 mm a hollow wick has a cavity; its inner surface's normals point into it, and the
    vapour emitted there was trapped (every step then at the acoustic limit)."""
    sim = Simulation(load_scene("candle", {"particle_spacing_m": 0.001,
                                           "solid_sampling": sampling}))
    wick = sim.bodies["wick"]
    local = wick.local
    cavity = depth_below_surface("cylinder", [0.003, 0.006], local).max() < 0.003 - 1e-9
    assert cavity  # the wick is hollow at 1 mm: its centre is not a particle
    world = sim.fields.x[:sim.n_solid]
    sites = emission_sites(local, 0.001, world, lambda p: posed_points(p, wick.position,
                                                                       wick.orientation),
                           "cylinder", [0.003, 0.006])
    assert len(sites) > 50
    assert (depth_below_surface("cylinder", [0.003, 0.006], sites) <= 0).all()


def test_no_gas_is_trapped_in_or_under_the_wick_at_1_25_mm():
    """What the shipped lattice did at 1.25 mm: gas held between the wick and the wax (and in
    the wick) was compressed on nine steps in ten, and the acoustic limit (0.6 h / c, under
    0.4 ms) set the step. On the surface sampling the step is the flow's."""
    sim = Simulation(load_scene("candle", {"particle_spacing_m": 0.00125}))
    sim.advance(0.6)
    steps0, t0 = sim.steps, sim.time
    wick = sim.bodies["wick"]
    for _ in range(6):
        sim.advance(0.05)
        f, n = sim.fields, sim.n
        gas = f.x[:n][f.solid[:n] == GAS]
        local = gas - wick.position  # the wick is not rotated in the scene
        assert (depth_below_surface("cylinder", wick.spec.size, local) <= 0.0).all()
        below = (np.hypot(local[:, 0], local[:, 1]) < 0.003) & (local[:, 2] < -0.003)
        assert not (below & (local[:, 2] > -0.0045)).any()  # the slot above the wax
    acoustic = 0.6 * sim.params.smoothing_ratio * 0.00125 / sim.params.sound_speed_m_s
    assert (sim.time - t0) / (sim.steps - steps0) > 2.0 * acoustic
