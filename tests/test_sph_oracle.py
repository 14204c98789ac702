"""Each compiled SPH and flame term against its numpy O(N^2) oracle; symmetric forces conserve
momentum; gas at rest stays at rest."""
import numpy as np
import pytest

import oracles
from engine_helpers import QUIET, QUIET_PHYSICAL, run_passes, scene
from flame_sim.engine.neighbors import LIST_SLOTS, brute_force_neighbors
from flame_sim.engine.coefficients import lattice_mass
from flame_sim.engine.simulation import Simulation
from flame_sim.engine.model import ModelParameters
from flame_sim.engine.particles import GAS, GHOST


def _cloud(seed, n=300, spacing=0.003):
    rng = np.random.default_rng(seed)
    side = int(round(n ** (1 / 3)))
    g = np.stack(np.meshgrid(*[np.arange(side)] * 3, indexing="ij"), -1).reshape(-1, 3)
    x = g * spacing + rng.uniform(-0.3, 0.3, g.shape) * spacing
    v = rng.normal(0, 0.1, x.shape)
    T = rng.uniform(300, 1800, len(x))
    F = rng.uniform(0, 1, len(x))
    return x, v, T, F


@pytest.mark.parametrize("laplacian,kind", [(0, "mueller"), (1, "brookshaw")])
def test_passes_match_oracle(laplacian, kind):
    x, v, T, F = _cloud(3)
    h = 0.006
    m = lattice_mass(ModelParameters())
    out = run_passes(x, v, T, F, m, h, stiffness=16.0, mu=5e-4 * 1.18, k_h=3e-4, k_f=8e-7,
                     laplacian=laplacian, clamp=False)
    xs, vs, Ts, Fs = out["x"], out["v"], out["T"], out["F"]
    rho = oracles.density(xs, m, h)
    np.testing.assert_allclose(out["rho"], rho, rtol=1e-10)
    p = 16.0 * (rho - 1.18)
    expected_acc = oracles.accelerations(xs, vs, rho, p, m, h, 5e-4 * 1.18)
    np.testing.assert_allclose(out["acc"], expected_acc, rtol=1e-8, atol=1e-9)
    np.testing.assert_allclose(out["normal"], oracles.color_normal(xs, rho, m, h),
                               rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(out["dT"], oracles.heat_rate(xs, rho, Ts, m, h, 3e-4, kind),
                               rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(out["dF"], oracles.fuel_rate(xs, rho, Ts, Fs, m, h, 8e-7, kind),
                               rtol=1e-8, atol=1e-10)


def test_walls_mirror_the_gas_pressure():
    x, v, T, F = _cloud(7)
    m = lattice_mass(ModelParameters())
    solid = np.where(np.arange(len(x)) % 4 == 0, 1, -1).astype(np.int32)
    out = run_passes(x, v, T, F, m, 0.006, stiffness=16.0, mu=0.01, clamp=False, solid=solid)
    is_solid = solid[out["order"]] >= 0
    gas = ~is_solid
    rho = oracles.density(out["x"], m, 0.006)
    rho[is_solid] = 1.18
    assert np.allclose(out["rho"][is_solid], 1.18)
    np.testing.assert_allclose(out["rho"][gas], rho[gas], rtol=1e-10)
    p = 16.0 * (rho - 1.18)
    expected = oracles.accelerations(out["x"], out["v"], rho, p, m, 0.006, 0.01, is_solid)
    np.testing.assert_allclose(out["acc"][gas], expected[gas], rtol=1e-8, atol=1e-9)


def test_clamped_pressure_is_never_negative():
    x, v, T, F = _cloud(4)
    out = run_passes(x * 1.3, v, T, F, lattice_mass(ModelParameters()), 0.006, clamp=True)
    assert out["p"].min() >= 0.0 and (out["p"] == 0).any()


def test_symmetric_forces_conserve_momentum():
    x, v, T, F = _cloud(5)
    m = lattice_mass(ModelParameters())
    out = run_passes(x, v, T, F, m, 0.006, stiffness=16.0, mu=0.01, clamp=False)
    force = m * out["acc"]
    total = np.abs(force.sum(0))
    scale = np.abs(force).sum(0)
    assert np.all(total < 1e-10 * scale)


def test_colour_normal_points_into_the_cloud():
    x, v, T, F = _cloud(6, spacing=0.003)
    out = run_passes(x, v, T, F, lattice_mass(ModelParameters()), 0.006)
    centre = out["x"].mean(0)
    outer = np.linalg.norm(out["x"] - centre, axis=1) > np.percentile(
        np.linalg.norm(out["x"] - centre, axis=1), 80)
    inward = ((centre - out["x"][outer]) * out["normal"][outer]).sum(1)
    assert (inward > 0).mean() > 0.95


def test_gas_at_rest_stays_at_rest():
    s = scene(dict(QUIET), gas_block={"center": [0, 0, 0], "size": [0.03, 0.03, 0.03]})
    sim = Simulation(s)
    x0 = sim.fields.x[:sim.n].copy()
    sim.advance(0.05)
    assert sim.steps > 20
    v = np.linalg.norm(sim.fields.v[:sim.n], axis=1)
    # only the seed's 1 % jitter relaxes: mm/s, against the ~1 m/s of a flame's gas
    assert v.max() < 5e-3
    assert np.abs(np.sort(sim.fields.x[:sim.n], axis=0) - np.sort(x0, axis=0)).max() < 3e-4


def test_coincident_particles_are_pushed_apart_and_momentum_balances():
    x = np.zeros((20, 3))
    v = np.zeros((20, 3))
    T = np.full(20, 300.0)
    F = np.zeros(20)
    m = lattice_mass(ModelParameters())
    out = run_passes(x, v, T, F, m, 0.006, stiffness=16.0)
    assert np.all(np.isfinite(out["acc"]))
    assert np.abs(out["acc"]).max() > 0  # something pushes them apart
    np.testing.assert_allclose((m * out["acc"]).sum(0), 0.0, atol=1e-12 * np.abs(out["acc"]).max())


def test_particles_released_at_one_point_spread_and_stay_finite():
    s = scene(dict(QUIET), gas_block={"center": [0, 0, 0], "size": [0.012] * 3})
    sim = Simulation(s)
    n = sim.n
    sim.fields.x[:n] = 0.0
    sim.advance(0.05)
    x = sim.fields.x[:sim.n]
    assert np.all(np.isfinite(x)) and np.all(np.isfinite(sim.fields.v[:sim.n]))
    spread = np.sqrt(((x - x.mean(0)) ** 2).sum(1)).mean()
    assert spread > 0.3 * sim.params.particle_spacing_m


@pytest.mark.parametrize("model", ["paper", "physical"])
def test_force_pass_reads_the_neighbours_the_density_pass_found(model):
    """The density pass lists each gas particle's neighbours for the force pass: the list is
    exactly the particles within h (brute force), the particle itself included."""
    x, v, T, F = _cloud(11)
    m = lattice_mass(ModelParameters())
    out = run_passes(x, v, T, F, m, 0.006, model=model)
    expected = brute_force_neighbors(out["x"], 0.006)
    counts = out["listed_count"]
    assert counts.min() > 1 and counts.max() < LIST_SLOTS
    for i in range(len(x)):
        np.testing.assert_array_equal(np.sort(out["listed"][i, :counts[i]]), expected[i])


def test_passes_match_oracle_where_neighbourhoods_overflow_the_list():
    """A cloud compressed 2.5x per axis: nearly every particle has more neighbours than the
    list has slots, so the force pass scans again, and the forces and exchanges still match
    the oracle."""
    x, v, T, F = _cloud(5, n=512, spacing=0.0012)
    h = 0.006
    m = lattice_mass(ModelParameters())
    out = run_passes(x, v, T, F, m, h, stiffness=16.0, mu=5e-4 * 1.18, k_h=3e-4, k_f=8e-7,
                     clamp=False)
    assert np.mean(out["listed_count"] >= LIST_SLOTS) > 0.5
    xs, vs, Ts, Fs = out["x"], out["v"], out["T"], out["F"]
    rho = oracles.density(xs, m, h)
    p = 16.0 * (rho - 1.18)
    np.testing.assert_allclose(out["acc"], oracles.accelerations(xs, vs, rho, p, m, h,
                                                                 5e-4 * 1.18),
                               rtol=1e-8, atol=1e-9)
    np.testing.assert_allclose(out["dT"], oracles.heat_rate(xs, rho, Ts, m, h, 3e-4, "mueller"),
                               rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(out["dF"], oracles.fuel_rate(xs, rho, Ts, Fs, m, h, 8e-7,
                                                            "mueller"), rtol=1e-8, atol=1e-10)


@pytest.mark.parametrize("model", ["paper", "physical"])
def test_the_steps_density_and_list_match_brute_force(model):
    """The step's own density pass on the steps without counts (resampling off: every step),
    which sums and lists without branches: the density of every gas particle is the oracle's
    over the cloud the pass saw (ghost air included in the physical model), and its list is
    the brute-force neighbour set."""
    quiet = QUIET if model == "paper" else dict(QUIET_PHYSICAL, ghost_air_enabled=True)
    sim = Simulation(scene(dict(quiet), gas_block={"center": [0, 0, 0], "size": [0.024] * 3},
                           model=model))
    n = sim.n
    rng = np.random.default_rng(3)
    sim.fields.x[:n] += rng.normal(0.0, 0.25 * sim.params.particle_spacing_m, (n, 3))
    sim.step()
    n = sim.n
    xs = sim.sorted.x[:n]
    gas = np.flatnonzero(sim.sorted.solid[:n] == GAS)
    assert len(gas) > 100 and (model == "paper" or np.any(sim.sorted.solid[:n] == GHOST))
    h = sim.params.support_radius_m
    np.testing.assert_allclose(sim.fields.rho[gas], oracles.density(xs, sim.mass, h)[gas],
                               rtol=1e-12)
    expected = brute_force_neighbors(xs, h)
    for i in gas:
        listed = sim.grid.nbr[i, :sim.grid.nbr_len[i]]
        np.testing.assert_array_equal(np.sort(listed), expected[i])
