"""The time-step limits (issue 9): which limit binds, and the diffusion limit against the
spectrum of the discrete operator it bounds."""
import numpy as np
import pytest

from engine_helpers import QUIET, scene
from flame_sim.engine import layout as lay
from flame_sim.engine.config import load_scene
from flame_sim.engine.model import ModelParameters
from flame_sim.engine.coefficients import coefficient_vector, lattice_diagonals, lattice_mass
from flame_sim.engine.simulation import Simulation
from flame_sim.engine.step import choose_dt


def _operator(x, h, vol, kind):
    """Dense matrix L of dT/dt = L T for the paper's weights on cloud x (per unit k)."""
    d = np.sqrt(((x[:, None] - x[None]) ** 2).sum(-1))
    c = [315 / (64 * np.pi * h ** 9), -945 / (32 * np.pi * h ** 9), 0.0, 45 / (np.pi * h ** 6)]
    inside = (d < h) & (d > 0)
    if kind == "brookshaw":
        q = h * h - d * d
        w = -2 * c[1] * q * q * d * d / (d * d + 0.01 * h * h)
    else:
        w = c[3] * (h - d)
    L = np.where(inside, vol * w, 0.0)
    L[np.diag_indices_from(L)] = -L.sum(1)
    return L


@pytest.mark.parametrize("kind", ["mueller", "brookshaw"])
def test_lattice_diffusion_limit_lies_inside_the_operators_stable_region(kind):
    p = ModelParameters(particle_spacing_m=0.003, laplacian=kind)
    m = lattice_mass(p)
    diag, _ = lattice_diagonals(p, m)
    d, h = p.particle_spacing_m, p.support_radius_m
    side = np.arange(9) * d
    x = np.stack(np.meshgrid(side, side, side, indexing="ij"), -1).reshape(-1, 3)
    L = _operator(x, h, m / p.rest_density_kg_m3, kind)
    lam = np.linalg.eigvalsh(0.5 * (L + L.T)).min()  # most negative eigenvalue
    dt = 1.0 / diag                                    # the limit, per unit diffusivity
    assert dt * -lam <= 2.0                            # explicit Euler is stable there
    assert dt * -lam > 0.8                             # and the bound is not far too tight
    # the maximum principle: every update a convex combination (interior rows sum to diag)
    interior = np.abs(x - x.mean(0)).max(1) < 2 * d
    assert np.all(1.0 + dt * np.diag(L)[interior] >= -1e-9)


def _coefficients(**over):
    p = ModelParameters(**over)
    return p, coefficient_vector(p, lattice_mass(p))


def test_acoustic_limit_only_while_pressure_acts():
    p, c = _coefficients()
    monitor = np.zeros(lay.M_COUNT)
    monitor[lay.M_VMAX] = 0.5
    monitor[lay.M_RHO_MAX] = p.rest_density_kg_m3          # compressed somewhere: acoustic
    dt, code = choose_dt(c, monitor, 1.0)
    h = p.support_radius_m
    assert lay.DT_LIMITS[code] == "acoustic"
    assert dt == pytest.approx(p.cfl_number * h / (p.sound_speed_m_s + 0.5))
    for rarefied in (0.7, 0.999):                           # clamped: no particle feels p
        monitor[lay.M_RHO_MAX] = rarefied * p.rest_density_kg_m3
        dt2, code2 = choose_dt(c, monitor, 1.0)
        assert lay.DT_LIMITS[code2] in ("advective", "viscous", "heat", "fuel", "max_dt")
        assert dt2 > dt


@pytest.mark.parametrize("model, growth", [("paper", 1.25), ("physical", 2.0)])
def test_no_reaction_limit_and_growth_is_bounded(model, growth):
    """dt_growth bounds the step's growth: the paper model's 1.25x as before, the physical
    model's 2x (its resampling goes by time, so a faster regrowth leaves the flame as it is)."""
    p = ModelParameters.for_model(model)
    c = coefficient_vector(p, lattice_mass(p))
    monitor = np.zeros(lay.M_COUNT)
    monitor[lay.M_TMAX] = 2000.0
    monitor[lay.M_RHO_MAX] = 0.5 * p.rest_density_kg_m3
    free, _ = choose_dt(c, monitor, 1.0)
    monitor[lay.T_DT] = 1e-5
    dt, code = choose_dt(c, monitor, 1.0)
    assert p.dt_growth == growth
    assert dt == pytest.approx(growth * 1e-5) and lay.DT_LIMITS[code] == "growth"
    assert free > 1e-4  # a hot, fuelled cloud: the reaction sets no limit


def test_adaptive_step_keeps_diffusion_bounded_on_a_disordered_cloud():
    over = dict(QUIET, heat_diffusivity_k_h=3e-3)  # 10x the default: the heat limit binds
    sim = Simulation(scene(over, gas_block={"center": [0, 0, 0], "size": [0.03] * 3}))
    n = sim.n
    rng = np.random.default_rng(1)
    sim.fields.x[:n] += rng.uniform(-0.3, 0.3, (n, 3)) * sim.params.particle_spacing_m
    sim.fields.T[:n] = rng.uniform(300.0, 1500.0, n)
    sim.advance(0.02)
    T = sim.fields.T[:sim.n]
    assert sim.statistics()["dt_limit"] in ("heat", "growth", "end_of_interval")
    assert T.min() >= 300.0 - 1e-6 and T.max() <= 1500.0 + 1e-6  # maximum principle held


def test_resampling_comes_sooner_when_the_gas_travels_far():
    """step.resampling_due: every N steps (or on the step ending nearest resample_period_s
    after the last resampling), and once the fastest gas may have moved resample_travel_h
    support radii (the ghost shell's thickness) since the last resampling."""
    from flame_sim.engine.step import count_resampling_cycle, resampling_due

    def cycle(travel_h, speed_times_dt, period_s=0.0, dt=1e-3):
        p = ModelParameters.for_model("physical", particle_spacing_m=0.003,
                                      resample_interval_steps=5, resample_period_s=period_s,
                                      resample_travel_h=travel_h)
        c = coefficient_vector(p, lattice_mass(p))
        counters = np.zeros(lay.C_COUNT, np.int64)
        monitor = np.zeros(lay.M_COUNT)
        monitor[lay.M_VMAX] = speed_times_dt * p.support_radius_m / dt
        monitor[lay.T_DT] = dt
        due = []
        for _ in range(10):
            due.append(resampling_due(c, counters, monitor))
            count_resampling_cycle(counters, monitor, due[-1], dt)
        return [k + 1 for k, d in enumerate(due) if d]

    assert cycle(0.0, 0.6) == [5, 10]          # the paper's rule: every 5th step
    assert cycle(1.0, 0.1) == [5, 10]          # slow gas: the step count rules
    assert cycle(1.0, 0.6) == [2, 4, 6, 8, 10]  # 0.6 h a step: due once 1.2 h >= h
    # every 4 ms whatever the step (the step count is ignored), the travel rule still sooner
    assert cycle(0.0, 0.6, period_s=4e-3) == [4, 8]
    assert cycle(0.0, 0.6, period_s=4e-3, dt=2e-3) == [2, 4, 6, 8, 10]
    assert cycle(0.0, 0.6, period_s=4.6e-3, dt=3e-3) == [2, 4, 6, 8, 10]  # 6 ms nearer than 3
    assert cycle(1.0, 0.6, period_s=4e-3) == [2, 4, 6, 8, 10]
    assert cycle(1.0, 1.5) == list(range(1, 11))


def _resampling_times(sim, duration):
    """The simulated times of the steps that ended with a resampling, stepping one by one."""
    times = []
    while sim.time < duration:
        sim.step()
        if sim.counters[lay.C_SINCE_RESAMPLE] == 0:
            times.append(sim.time)
    return np.array(times)


def test_the_physical_model_resamples_by_simulated_time_whatever_the_step():
    """resample_period_s (the physical model's 3.5 ms): the candle resamples as often in
    simulated time with its adaptive step as with the step capped at a fifth of it, so the
    air its additions bring in does not depend on the step; by steps (period 0) the short
    step resamples several times as often (what made the flame change with dt)."""
    def per_second(**over):
        sim = Simulation(load_scene("candle", dict(model="physical", particle_spacing_m=0.003,
                                                   **over)))
        sim.advance(0.05)
        t0 = sim.time
        times = _resampling_times(sim, t0 + 0.1)
        return len(times) / (sim.time - t0)

    period = ModelParameters.for_model("physical").resample_period_s
    shipped = per_second()
    capped = per_second(max_dt_s=period / 20)
    assert abs(shipped - capped) <= 0.1 * capped
    assert abs(capped - 1.0 / period) <= 0.1 / period
    by_steps = per_second(resample_period_s=0.0)
    by_steps_capped = per_second(resample_period_s=0.0, max_dt_s=period / 20)
    assert by_steps_capped > 2.0 * by_steps
