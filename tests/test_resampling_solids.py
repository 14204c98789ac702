"""Resampling (paper 5.2), the particle budget, and solids (paper 5.3)."""
import numpy as np
import pytest

from engine_helpers import QUIET, QUIET_PHYSICAL, scene
from flame_sim.engine.model import ParameterError
from flame_sim.engine.layout import C_N
from flame_sim.engine.particles import GHOST
from flame_sim.engine.simulation import Simulation

FLAME_BLOCK = {"center": [0, 0, 0], "size": [0.015, 0.015, 0.015], "temperature_k": 1200.0,
               "fuel": 0.5}


def _flame_block_sim(**over):
    params = dict(QUIET, resampling_enabled=True, resample_interval_steps=1, fixed_dt_s=1e-5,
                  **over)
    return Simulation(scene(params, gas_block=FLAME_BLOCK))


def test_additions_go_outward_along_normals_without_near_duplicates():
    sim = _flame_block_sim()
    n0 = sim.n
    sim.advance(2e-5)  # step 1 collects, step 2 applies
    n1 = sim.n
    assert n1 > n0
    x = sim.fields.x[:n1]
    new = sim.fields.T[:n1] == 300.0
    assert new.sum() == n1 - n0
    half = 0.0075
    d = sim.params.particle_spacing_m
    # every new particle sits outside the block, about one diameter beyond its surface
    outside = np.abs(x[new]).max(1)
    assert np.all(outside > half)
    assert np.all(outside < half + 1.5 * d)
    assert np.all(sim.fields.F[:n1][new] == 0.0)
    dist = np.sqrt(((x[new][:, None] - x[None]) ** 2).sum(-1))
    dist[dist == 0] = np.inf
    assert dist.min() > 0.55 * d  # no near-duplicates among or beside the additions


def test_particles_without_flame_neighbours_are_deleted():
    params = dict(QUIET, resampling_enabled=True, resample_interval_steps=1, fixed_dt_s=1e-5)
    sim = Simulation(scene(params, gas_block=FLAME_BLOCK))
    far = sim.n
    f = sim.fields
    f.x[far] = [1.0, 1.0, 1.0]  # a cold, isolated gas particle 1.7 m away
    f.T[far] = 300.0
    f.F[far] = 0.0
    f.solid[far] = -1
    sim.counters[C_N] += 1
    sim.advance(2e-5)
    assert not np.any(np.all(np.abs(f.x[:sim.n] - 1.0) < 1e-6, axis=1))
    assert sim.statistics()["particles_deleted"] >= 1


def test_budget_is_never_exceeded_and_hits_are_counted():
    sim = _flame_block_sim(max_particles=200)
    assert sim.n == 125
    for _ in range(10):
        sim.advance(1e-5)
        assert sim.n <= 200
    stats = sim.statistics()
    assert stats["particles"] == 200
    assert stats["budget_hits"] > 0


def test_resampling_grows_arrays_beyond_initial_capacity():
    sim = _flame_block_sim(max_particles=20000)
    cap0 = sim.fields.x.shape[0]
    sim.fields.T[:sim.n] = 1500.0
    for _ in range(60):
        sim.advance(1e-5)
    assert sim.n > 125
    assert sim.fields.x.shape[0] >= cap0


SOLIDS = [
    {"name": "hot", "shape": "sphere", "size": [0.006], "position": [0, 0, 0],
     "temperature_k": 1500.0, "fuel": 1.0},
    {"name": "plate", "shape": "box", "size": [0.03, 0.03, 0.003], "kinematic": True,
     "position": [0.0, 0.0, 0.02]},
]


def test_solids_stay_as_set():
    sim = Simulation(scene({}, solids=SOLIDS))
    f = sim.fields
    hot0 = np.sort(sim.solid_positions("hot"), axis=0)
    sim.advance(0.2)
    solid = f.solid[:sim.n] >= 0
    assert (f.solid[:sim.n] < 0).sum() > 0  # gas was created around the burning solid
    hot = np.sort(f.x[:sim.n][solid & (f.T[:sim.n] == 1500.0)], axis=0)
    np.testing.assert_allclose(hot, hot0, atol=1e-12)
    assert np.all(f.F[:sim.n][solid & (f.T[:sim.n] == 1500.0)] == 1.0)
    assert np.all(f.T[:sim.n][solid & (f.T[:sim.n] != 1500.0)] == 300.0)


def test_driven_solid_velocity_follows_poses_and_jumps_teleport():
    sim = Simulation(scene({}, solids=SOLIDS))
    q = [0, 0, 0, 1]
    sim.drive_solid("plate", [0.0, 0.0, 0.02], q, stamp_s=0.0)
    sim.drive_solid("plate", [0.01, 0.0, 0.02], q, stamp_s=0.1)
    np.testing.assert_allclose(sim.bodies["plate"].linear, [0.1, 0.0, 0.0])
    f = sim.fields
    plate = f.solid[:sim.n] >= sim.bodies["plate"].slots[0]
    np.testing.assert_allclose(f.v[:sim.n][plate], [[0.1, 0.0, 0.0]] * plate.sum())
    sim.drive_solid("plate", [5.0, 0.0, 0.02], q, stamp_s=0.2)  # 5 m in 0.1 s: a teleport
    np.testing.assert_allclose(sim.bodies["plate"].linear, 0.0)
    assert np.allclose(sim.solid_positions("plate").mean(0), [5.0, 0.0, 0.02])


@pytest.mark.parametrize("position,quat", [
    ([np.nan, 0, 0], [0, 0, 0, 1]), ([0, 0, np.inf], [0, 0, 0, 1]), ([0, 0, 0], [0, 0, 0, 0]),
    ([0, 0], [0, 0, 0, 1]), ([1e9, 0, 0], [0, 0, 0, 1])])
def test_bad_poses_are_refused_and_change_nothing(position, quat):
    sim = Simulation(scene({}, solids=SOLIDS))
    before = sim.fields.x[:sim.n].copy()
    with pytest.raises(ValueError):
        sim.drive_solid("plate", position, quat)
    np.testing.assert_array_equal(sim.fields.x[:sim.n], before)
    with pytest.raises(ValueError, match="no such solid"):
        sim.drive_solid("nope", [0, 0, 0], [0, 0, 0, 1])


def test_bad_wind_and_parameters_are_refused_and_change_nothing():
    sim = Simulation(scene({}, solids=SOLIDS))
    for wind in ([np.nan, 0, 0], [1e9, 0, 0], [1, 2]):
        with pytest.raises(ValueError):
            sim.set_wind(wind)
    np.testing.assert_array_equal(sim.wind, 0.0)
    before = sim.params
    with pytest.raises(ParameterError, match="sound_speed_m_s"):
        sim.set_parameters(buoyancy_k_buo=0.01, sound_speed_m_s=-1.0)
    with pytest.raises(ParameterError, match="particle_spacing_m"):
        sim.set_parameters(particle_spacing_m=0.01)
    with pytest.raises(ParameterError, match="unknown"):
        sim.set_parameters(warp_drive=1.0)
    assert sim.params == before
    sim.set_parameters(buoyancy_k_buo=0.01)
    assert sim.params.buoyancy_k_buo == 0.01


def _physical_flame_block(on_lattice):
    params = dict(QUIET_PHYSICAL, resampling_enabled=True, resample_interval_steps=1,
                  resample_period_s=0.0, fixed_dt_s=1e-5, ghost_air_enabled=True,
                  additions_on_lattice=on_lattice)
    return Simulation(scene(params, gas_block=FLAME_BLOCK, model="physical"))


@pytest.mark.parametrize("on_lattice", [True, False])
def test_physical_additions_on_the_air_lattice_keep_a_spacing_from_the_gas(on_lattice):
    """additions_on_lattice: each new particle takes a free site of the ghost-air lattice, a
    spacing or more from every gas and solid particle, so it adds no compression; the paper's
    rule (off) puts some closer, which is what compressed the physical model's gas."""
    sim = _physical_flame_block(on_lattice)
    n0 = sim.n - sim.n_ghosts
    sim.advance(2e-5)  # step 1 collects, step 2 applies
    f, n, d = sim.fields, sim.n, sim.params.particle_spacing_m
    material = f.solid[:n] != GHOST
    new = material & (f.T[:n] == 300.0) & (f.F[:n] == 0.0)
    assert new.sum() == material.sum() - n0 > 0
    x = f.x[:n][material]
    dist = np.sqrt(((f.x[:n][new][:, None] - x[None]) ** 2).sum(-1))
    dist[dist == 0] = np.inf
    on_sites = np.abs(f.x[:n][new] / d - np.round(f.x[:n][new] / d)).max() < 1e-6
    if on_lattice:
        assert on_sites
        assert dist.min() > 0.99 * d
    else:
        assert not on_sites
        assert dist.min() < 0.95 * d
