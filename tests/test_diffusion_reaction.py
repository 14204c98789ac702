"""Heat diffusion against the analytic Gaussian; the reaction against its closed form."""
import math

import numpy as np
import pytest

from engine_helpers import QUIET, scene
from flame_sim.engine.simulation import Simulation


@pytest.mark.parametrize("laplacian", ["mueller", "brookshaw"])
def test_heat_diffusion_matches_gaussian_solution(laplacian):
    k_h = 3e-4
    d = 0.003
    params = dict(QUIET, heat_diffusivity_k_h=k_h, laplacian=laplacian, fixed_dt_s=5e-4,
                  ignition_temperature_k=1e5)
    sim = Simulation(scene(params, gas_block={"center": [0, 0, 0], "size": [0.072] * 3}))
    n = sim.n
    x = sim.fields.x[:n]
    sigma0 = 3 * d
    amp = 400.0
    r2 = (x ** 2).sum(1)
    sim.fields.T[:n] = 300.0 + amp * np.exp(-r2 / (2 * sigma0 ** 2))
    t = 0.1
    sim.advance(t)
    x = sim.fields.x[:n]  # particles are re-sorted every step: read positions again
    r2 = (x ** 2).sum(1)
    s2 = sigma0 ** 2 + 2 * k_h * t
    expected = 300.0 + amp * (sigma0 ** 2 / s2) ** 1.5 * np.exp(-r2 / (2 * s2))
    interior = r2 < (0.02) ** 2
    err = np.abs(sim.fields.T[:n][interior] - expected[interior]).max() / amp
    peak_drop = amp - (expected.max() - 300.0)
    assert peak_drop > 0.3 * amp          # the pulse really diffused
    assert err < 0.03                     # within 3 % of the pulse amplitude


def _zero_d_cell(k_rs=0.02, k_cf=1.0, k_pt=3000.0, T0=900.0, F0=0.5, dt=1e-5, t=0.02):
    params = dict(QUIET, reaction_rate_k_rs=k_rs, fuel_consumption_k_cf=k_cf,
                  heat_production_k_pt=k_pt, fixed_dt_s=dt, min_flame_fuel=0.0)
    sim = Simulation(scene(params, gas_block={"center": [0, 0, 0], "size": [0.003] * 3,
                                              "temperature_k": T0, "fuel": F0}))
    assert sim.n == 1  # one particle: no neighbours, a 0-D cell
    sim.advance(t)
    return sim.fields.T[0], sim.fields.F[0]


def _closed_form(k_rs, k_cf, k_pt, T0, F0, t):
    # E = T + (k_pt/k_cf) F is conserved; dF/dt = -a F + b F^2 with a = k_cf k_rs E,
    # b = k_rs k_pt: a Bernoulli equation, F(t) = a / (b + (a/F0 - b) e^{a t}).
    E = T0 + k_pt / k_cf * F0
    a = k_cf * k_rs * E
    b = k_rs * k_pt
    F = a / (b + (a / F0 - b) * math.exp(a * t))
    return E - k_pt / k_cf * F, F


def test_reaction_conserves_T_plus_ratio_F_and_matches_closed_form():
    T, F = _zero_d_cell(t=0.04)
    T_exact, F_exact = _closed_form(0.02, 1.0, 3000.0, 900.0, 0.5, 0.04)
    assert T + 3000.0 * F == pytest.approx(900.0 + 3000.0 * 0.5, rel=1e-9)
    assert F < 0.5 * 0.5                     # a large part really burned
    assert F == pytest.approx(F_exact, rel=2e-3)
    assert T == pytest.approx(T_exact, rel=1e-3)


def test_reaction_is_exact_at_any_dt():
    # integrated in closed form (issue 9): no reaction limit on the step, no dt error
    exact = _closed_form(0.02, 1.0, 3000.0, 900.0, 0.5, 0.02)[1]
    for dt in (4e-3, 1e-3, 1e-4):
        assert _zero_d_cell(dt=dt)[1] == pytest.approx(exact, rel=1e-9)
