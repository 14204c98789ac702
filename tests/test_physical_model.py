"""The physical model's terms (issue 8): conservative exchange, the closed-form fuel-air
reaction and its temperature ceiling, Archimedes buoyancy, the radiative loss, fuel vapour
emitted by the sources, ghost air."""
import math

import numpy as np
import pytest

import oracles
from engine_helpers import QUIET_PHYSICAL, run_passes, scene
from flame_sim.engine.combustion import (archimedes_buoyancy, burning_fuel_burnt,
                                         cap_at_adiabatic, radiative_cooling,
                                         radiative_loss_coefficient)
from flame_sim.engine.emission import outward_normals
from flame_sim.engine.config import load_scene
from flame_sim.engine.model import ModelParameters
from flame_sim.engine import layout as lay
from flame_sim.engine.particles import GAS, GHOST
from flame_sim.engine.coefficients import lattice_mass
from flame_sim.engine.simulation import Simulation

PHYSICAL_3MM = {"model": "physical", "particle_spacing_m": 0.003}  # fast, under-resolved
PHYSICAL = {"model": "physical"}  # the scenes' own resolution (the candle 1.45 mm)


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
    sim = Simulation(load_scene("candle", PHYSICAL))
    assert sim.params.particle_spacing_m == 0.00145  # the scene's physical_parameters
    sim.advance(1.0)
    sim.advance(0.5)
    books = sim.books()
    assert abs(books["heat_imbalance"]) < 1e-6 and abs(books["fuel_imbalance"]) < 1e-6
    assert books["heat_radiated_j"] > 0.05 * books["heat_released_j"]  # a sooty flame's loss
    q = sim.statistics()["heat_release_w"]
    # the scene's set point (72 W); 2-4 % of the fuel is still in the gas or leaves unburnt
    set_point = sim.bodies["wick"].spec.heat_release_w
    assert set_point == 72.0
    assert 0.9 * set_point < q < 1.05 * set_point


def test_a_source_emits_pure_fuel_vapour_at_its_set_rate_from_its_surface():
    sim = Simulation(load_scene("candle", PHYSICAL_3MM))
    wick = sim.bodies["wick"]
    rate = wick.spec.heat_release_w / sim.params.heat_of_combustion_j_kg
    d = sim.params.particle_spacing_m
    sites = sim.sources.site_x
    solids = sim.fields.x[:sim.n_solid]
    gap = np.sqrt(((sites[:, None] - solids[None]) ** 2).sum(-1))
    assert len(sites) >= 6
    assert gap.min() >= 0.9 * d - 1e-12                       # outside every solid ...
    wick_x = sim.solid_positions("wick")
    to_wick = np.sqrt(((sites[:, None] - wick_x[None]) ** 2).sum(-1)).min(1)
    assert to_wick.max() < 1.01 * d                            # ... one spacing off the wick
    sim.step()
    n0 = sim.n
    sim.advance(0.3)
    books = sim.books()
    owed = float(sim.sources.owed.sum())
    # the emitted mass is the set rate to within the one particle mass still owed
    assert books["fuel_injected_kg"] + owed == pytest.approx(rate * sim.time, rel=1e-9)
    assert 0 <= owed < sim.mass + 1e-15
    assert sim.n > n0


def test_outward_normals_point_out_of_a_solid():
    from flame_sim.engine.solids import shape_points
    pts = shape_points("box", [0.03, 0.03, 0.03], 0.003, hollow=False)
    normal, surface = outward_normals(pts, 0.003)
    centre_out = pts[surface] / np.linalg.norm(pts[surface], axis=1, keepdims=True)
    assert (np.einsum("ij,ij->i", normal[surface], centre_out) > 0.5).all()
    inner = np.all(np.abs(pts) < 0.015 - 2 * 0.003, axis=1)
    assert not surface[inner].any()


def test_radiative_cooling_is_stable_and_never_passes_the_ambient():
    a = radiative_loss_coefficient(5.0, 1.18, 1350.0)
    t_amb = 300.0
    for T0 in (400.0, 1500.0, 2250.0):
        for dt in (1e-5, 1e-2, 10.0, 1e6):
            T1 = T0 + radiative_cooling(T0, t_amb, a, dt)
            assert t_amb <= T1 < T0
    # against the ODE dT/dt = -a (T / T_amb) (T^4 - T_amb^4), integrated finely
    for t in (1e-4, 1e-3):  # first order: the drop's error is about dt g'(T) / 2
        T = 2000.0
        steps = 20000
        for _ in range(steps):
            T -= t / steps * a * T / t_amb * (T ** 4 - t_amb ** 4)
        drop = -radiative_cooling(2000.0, t_amb, a, t)
        slope = a / t_amb * 5.0 * 2000.0 ** 4
        assert drop == pytest.approx(2000.0 - T, rel=0.6 * t * slope)
    assert radiative_cooling(t_amb, t_amb, a, 1.0) == 0.0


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


def test_the_dense_and_the_hashed_site_table_build_the_same_air_shell():
    """Regeneration addresses the sites of the gas's box densely when they fit the table and
    hashes them otherwise: the two must give the same ghosts, in the same order."""
    from flame_sim.engine.ghost_air import regenerate_ghosts
    from flame_sim.engine.particles import allocate_sites
    sim = Simulation(load_scene("candle", PHYSICAL_3MM))
    sim.advance(0.2)
    f, n0 = sim.fields, sim.n
    saved = [a.copy() for a in f]
    gas = f.solid[:n0] == GAS
    d, h = sim.params.particle_spacing_m, sim.params.support_radius_m
    margin = 2.0 * h + 2.0 * d  # regenerate_ghosts' box margin
    extent = (f.x[:n0][gas].max(0) - f.x[:n0][gas].min(0) + 2 * margin) / d + 2
    box_sites = int(np.prod(np.floor(extent)))
    shells = []
    used = []
    for size in (8 * box_sites, box_sites // 3):
        table = allocate_sites(size // 4)
        for a, b in zip(f, saved):
            a[:] = b
        counters = sim.counters.copy()
        counters[lay.C_N] = n0
        assert regenerate_ghosts(f, counters, table, sim.coeffs, f.x.shape[0])
        n = counters[lay.C_N]
        ghost = f.solid[:n] == GHOST
        shells.append((f.x[:n][ghost].copy(), f.v[:n][ghost].copy()))
        used.append((table.stamp == table.generation[0]).sum())
        assert table.stamp.shape[0] >= 2 * used[-1]  # room to probe
    assert table.stamp.shape[0] < 0.8 * box_sites  # the second table hashed
    big, small = shells
    assert len(big[0]) > 100 and used[0] == used[1]
    np.testing.assert_array_equal(big[0], small[0])
    np.testing.assert_array_equal(big[1], small[1])


def _air_shell_oracle(x, v, solid, d, h):
    """The ghost-air shell by brute force (ghost_air's module docstring): every lattice site
    within h of a gas particle, unless a gas particle, or a solid within 2h of the gas's box,
    lies within BLOCK_FRACTION d of it; its velocity the poly6-weighted mean of the gas's
    within h. The same float arithmetic as the engine's (site index times d, minus x)."""
    from flame_sim.engine.ghost_air import BLOCK_FRACTION
    gas = solid == GAS
    lo, hi = x[gas].min(0), x[gas].max(0)
    near = ~gas & (solid >= 0) & np.all((x >= lo - 2 * h) & (x <= hi + 2 * h), axis=1)
    reach = int(h / d + 0.5)
    offsets = np.array([(a, b, c) for a in range(-reach - 1, reach + 2)
                        for b in range(-reach - 1, reach + 2)
                        for c in range(-reach - 1, reach + 2)])

    def sites_near(points, radius2):
        base = np.round(points / d).astype(np.int64)
        idx = (base[:, None, :] + offsets[None, :, :]).reshape(-1, 3)
        e = idx * d - np.repeat(points, len(offsets), axis=0)
        r2 = e[:, 0] * e[:, 0] + e[:, 1] * e[:, 1] + e[:, 2] * e[:, 2]
        return idx[r2 < radius2], np.repeat(np.arange(len(points)), len(offsets))[r2 < radius2], \
            r2[r2 < radius2]
    blocked = {tuple(k) for k in sites_near(np.vstack([x[gas], x[near]]),
                                            (BLOCK_FRACTION * d) ** 2)[0]}
    idx, owner, r2 = sites_near(x[gas], h * h)
    w = (h * h - r2) ** 3
    shell = {}
    for k, j, wk in zip(map(tuple, idx), owner, w):
        if k not in blocked:
            acc = shell.setdefault(k, [np.zeros(3), 0.0])
            acc[0] += wk * v[gas][j]
            acc[1] += wk
    keys = sorted(shell)
    return (np.array(keys) * d, np.array([shell[k][0] / shell[k][1] for k in keys]))


def test_the_air_shell_is_every_free_site_within_h_of_the_gas():
    """Against the brute-force shell: the same sites (none missed by the regeneration's
    pruned loops, none extra) with the gas's weighted velocity (no wind in this scene)."""
    from flame_sim.engine.ghost_air import regenerate_ghosts
    sim = Simulation(load_scene("candle", PHYSICAL_3MM))
    sim.advance(0.2)
    f = sim.fields
    d, h = sim.params.particle_spacing_m, sim.params.support_radius_m
    counters = sim.counters.copy()
    assert regenerate_ghosts(f, counters, sim.sites, sim.coeffs, f.x.shape[0])
    n = counters[lay.C_N]
    ghost = f.solid[:n] == GHOST
    keep = ~ghost
    want_x, want_v = _air_shell_oracle(f.x[:n][keep], f.v[:n][keep], f.solid[:n][keep], d, h)
    got_order = np.lexsort(np.round(f.x[:n][ghost] / d).astype(np.int64).T[::-1])
    got_x, got_v = f.x[:n][ghost][got_order], f.v[:n][ghost][got_order]
    assert len(want_x) > 100
    np.testing.assert_array_equal(got_x, want_x)
    np.testing.assert_allclose(got_v, want_v, rtol=1e-9, atol=1e-12)


def test_quiet_physical_gas_at_rest_stays_at_rest():
    s = scene(dict(QUIET_PHYSICAL, ghost_air_enabled=True),
              gas_block={"center": [0, 0, 0], "size": [0.03, 0.03, 0.03]}, model="physical")
    sim = Simulation(s)
    sim.advance(0.05)
    v = np.linalg.norm(sim.fields.v[:sim.n], axis=1)
    assert sim.steps > 20 and v.max() < 0.05
    assert math.isfinite(sim.statistics()["max_temperature_k"])


def test_the_sources_respect_the_particle_budget():
    free = Simulation(load_scene("candle", PHYSICAL_3MM))
    budget = free.n_solid + 40
    sim = Simulation(load_scene("candle", {**PHYSICAL_3MM, "max_particles": budget}))
    for _ in range(10):
        sim.advance(0.05)
        assert sim.n - sim.n_ghosts <= budget  # gas and solids: the budget
    books = sim.books()
    assert books["fuel_refused_kg"] > 0 and sim.statistics()["budget_hits"] > 0
    assert abs(books["fuel_imbalance"]) < 1e-6 and abs(books["heat_imbalance"]) < 1e-6
    # the debt a source may hold while it waits is one particle per emission site
    assert sim.sources.owed.max() <= sim.mass * sim.sources.sites.max() + 1e-15
