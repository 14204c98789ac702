"""The physical model's terms (issue 8): conservative exchange, the closed-form fuel-air
reaction and its temperature ceiling, Archimedes buoyancy, fuel sources, ghost air."""
import math

import numpy as np
import pytest

import oracles
from engine_helpers import QUIET_PHYSICAL, run_passes, scene
from flame_sim.engine.combustion import (archimedes_buoyancy, burning_fuel_burnt,
                                         cap_at_adiabatic)
from flame_sim.engine.config import load_scene
from flame_sim.engine.model import ModelParameters
from flame_sim.engine.simulation import Simulation, lattice_mass

PHYSICAL_3MM = {"model": "physical", "particle_spacing_m": 0.003}


def _cloud(seed, n=343, spacing=0.003, jitter=0.3):
    rng = np.random.default_rng(seed)
    side = int(round(n ** (1 / 3)))
    g = np.stack(np.meshgrid(*[np.arange(side)] * 3, indexing="ij"), -1).reshape(-1, 3)
    x = g * spacing + rng.uniform(-jitter, jitter, g.shape) * spacing
    x[::5] *= 1.0 + 0.2 * rng.random((len(x[::5]), 1))  # uneven density: the paper's weights
    n = len(x)
    return x, rng.normal(0, 0.1, x.shape), rng.uniform(300, 1800, n), rng.uniform(0, 1, n)


@pytest.mark.parametrize("laplacian,kind", [(0, "mueller"), (1, "brookshaw")])
def test_exchange_matches_its_oracle_and_conserves_to_rounding(laplacian, kind):
    x, v, T, F = _cloud(1)
    m = lattice_mass(ModelParameters())
    Y = np.random.default_rng(2).uniform(0, 1, len(x))
    out = run_passes(x, v, T, F, m, 0.006, k_h=3e-4, k_f=8e-7, laplacian=laplacian,
                     clamp=False, model="physical", Y=Y, dt=1e-6)
    rho = oracles.density(out["x"], m, 0.006)
    np.testing.assert_allclose(out["rho"], rho, rtol=1e-10)
    expected = oracles.heat_rate_symmetric(out["x"], rho, out["T"], m, 0.006, 3e-4, kind)
    np.testing.assert_allclose(out["dT"], expected, rtol=1e-6, atol=1e-6 * np.abs(expected).max())
    for rate, values in ((out["dT"], out["T"]), (out["dF"], out["F"]), (out["dY"], out["Y"])):
        assert np.abs(rate).max() > 0
        assert abs(rate.sum()) < 1e-8 * np.abs(rate).sum()  # the operator alone conserves


def test_the_papers_weights_do_not_conserve_where_density_varies():
    # the measured flaw the physical model fixes (issue 8: 17 % of the heat lost)
    x, v, T, F = _cloud(1)
    m = lattice_mass(ModelParameters())
    out = run_passes(x, v, T, F, m, 0.006, k_h=3e-4, clamp=False, model="paper", dt=1e-6)
    assert abs(out["dT"].sum()) > 1e-4 * np.abs(out["dT"]).sum()


def test_burning_matches_the_closed_form_and_conserves_the_coupling():
    k, s, F0, Y0, t = 300.0, 15.0, 0.05, 0.9, 0.01
    burnt = burning_fuel_burnt(F0, Y0, k, s, t)
    # reference: the ODE dF/dt = -k F Y, dY/dt = -s k F Y integrated finely
    F, Y = F0, Y0
    steps = 200_000
    for _ in range(steps):
        r = k * F * Y * t / steps
        F, Y = F - r, Y - s * r
    assert burnt == pytest.approx(F0 - F, rel=1e-4)
    assert 0 < burnt <= min(F0, Y0 / s) + 1e-15
    # stoichiometric limit and the exact-zero branch agree
    assert burning_fuel_burnt(0.06, 0.9, k, s, t) == pytest.approx(
        burning_fuel_burnt(0.06 + 1e-13, 0.9, k, s, t), rel=1e-6)


def test_no_gas_exceeds_the_adiabatic_ceiling_whatever_the_fuel():
    assert cap_at_adiabatic(10.0, 2000.0, 30000.0, 2250.0) == pytest.approx(250.0 / 30000.0)
    assert cap_at_adiabatic(10.0, 2300.0, 30000.0, 2250.0) == 0.0
    for load in (1.0, 4.0, 20.0):  # a wick releasing 4x, 20x its heat: still bounded
        sim = Simulation(load_scene("candle", PHYSICAL_3MM))
        sim.sources.rate[:] *= load
        sim.advance(0.4)
        assert sim.statistics()["max_temperature_k"] <= 2250.0 + 1e-9
        assert sim.statistics()["flame_particles"] > 0


def test_archimedes_buoyancy_has_no_free_parameter():
    assert archimedes_buoyancy(300.0, 300.0, 9.81) == 0.0
    assert archimedes_buoyancy(1500.0, 300.0, 9.81) == pytest.approx(9.81 * 0.8)
    assert archimedes_buoyancy(200.0, 300.0, 9.81) < 0  # colder than the ambient sinks


def test_a_source_releases_its_set_heat_and_the_books_balance():
    sim = Simulation(load_scene("candle", PHYSICAL_3MM))
    sim.advance(1.0)
    sim.advance(0.5)
    books = sim.books()
    assert abs(books["heat_imbalance"]) < 1e-6 and abs(books["fuel_imbalance"]) < 1e-6
    q = sim.statistics()["heat_release_w"]
    # the scene sets 60 W; at 3 mm about a quarter leaves unburnt with deleted particles (the
    # books count it); at 2 mm and 1.5 mm about 8 % (bench/physics.py)
    assert 0.6 * 60.0 < q < 1.05 * 60.0


def test_ghost_air_surrounds_the_gas_at_ambient_state():
    sim = Simulation(load_scene("candle", PHYSICAL_3MM))
    sim.advance(0.2)
    assert sim.n_ghosts > 0
    xg, vg = sim.ghost_particles()
    xgas = sim.gas_particles()[0]
    h = sim.params.support_radius_m
    d = sim.params.particle_spacing_m
    dist = np.sqrt(((xg[:, None, :] - xgas[None, :, :]) ** 2).sum(-1)).min(1)
    assert dist.max() < h + 0.5 * d        # a shell within the gas's reach ...
    assert dist.min() > 0.25 * d            # ... not on top of it (it was built 0.75 d away)
    assert np.all(np.isfinite(vg))


def test_quiet_physical_gas_at_rest_stays_at_rest():
    s = scene(dict(QUIET_PHYSICAL, ghost_air_enabled=True),
              gas_block={"center": [0, 0, 0], "size": [0.03, 0.03, 0.03]}, model="physical")
    sim = Simulation(s)
    sim.advance(0.05)
    v = np.linalg.norm(sim.fields.v[:sim.n], axis=1)
    assert sim.steps > 20 and v.max() < 0.05
    assert math.isfinite(sim.statistics()["max_temperature_k"])
