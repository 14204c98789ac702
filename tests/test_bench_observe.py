"""bench/observe.py: the read-outs of the flame studies on cases whose answer is known."""
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "bench"))
import observe  # noqa: E402
from flame_sim.engine.config import load_scene  # noqa: E402
from flame_sim.engine.model import ModelParameters  # noqa: E402
from flame_sim.engine.coefficients import lattice_mass  # noqa: E402
from flame_sim.engine.simulation import Simulation  # noqa: E402


def test_ambient_filled_interpolation_inside_a_lattice_and_in_empty_air():
    d = 0.003
    p = ModelParameters(particle_spacing_m=d)
    ax = np.arange(-6, 7) * d
    x = np.stack(np.meshgrid(ax, ax, ax, indexing="ij"), -1).reshape(-1, 3)
    vol = np.full(len(x), lattice_mass(p) / p.rest_density_kg_m3)
    values = np.column_stack([np.full(len(x), 1000.0), np.full(len(x), 2.0)])
    pts = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 6 * d + p.support_radius_m / 2]])
    out = observe.ambient_filled_interpolation(pts, x, values, vol, p.support_radius_m,
                                               [300.0, 0.0])
    assert out[0] == pytest.approx([1000.0, 2.0], rel=1e-9)  # lattice density is rho_0 exactly
    assert out[1] == pytest.approx([300.0, 0.0])  # no gas: ambient air
    assert 300.0 < out[2, 0] < 1000.0 and 0.0 < out[2, 1] < 2.0  # the cloud's edge: between


def test_candle_read_outs_are_in_the_wick_frame_and_the_image_keeps_the_light():
    sim = Simulation(load_scene("candle"))
    ax, ay, z0 = observe.source_frame(sim)
    assert abs(ax) < 1e-9 and abs(ay) < 1e-9
    wick_top = sim.solid_positions("wick")[:, 2].max()
    assert z0 == pytest.approx(wick_top)
    # 0.1 s: the flame stands on the wick and the start-up thermal has not yet risen to the
    # profile's top (by 0.2 s it has; later, puffs of hot gas pass it now and then)
    sim.advance(0.1)
    obs = observe.Observer(sim, observe.FAMILIES["candle"])
    s = obs.sample()
    xf, T, _ = sim.flame_particles()
    assert s["flame_particles"] == len(T) > 3
    assert s["height_m"] == pytest.approx(np.percentile(xf[:, 2], 95) - z0)
    assert 0 < s["width_m"] < 0.04
    light = (T ** 4).sum() * sim.params.particle_spacing_m ** 3
    assert s["image"].sum() == pytest.approx(light, rel=0.02)  # blur moves light, keeps it
    assert s["T_profile"].shape == (observe.FAMILIES["candle"].profile_points,)
    assert s["T_profile"][-1] == pytest.approx(300.0, abs=1.0)  # 6 cm up: ambient air
    assert s["T_profile"][:5].max() > 600.0  # just above the wick: the flame


def test_methods_for_a_later_engine_are_recognised():
    assert observe.unknown_parameters({"model": "paper", "cfl_number": 0.5}) in ([], ["model"])
    assert observe.unknown_parameters({"no_such_parameter": 1}) == ["no_such_parameter"]


def test_reference_correlations_of_the_physics_study():
    import physics
    # REFERENCE_DATA.md's own example: 1,690 kW on D = 1.6 m gives 2.96 m
    assert float(physics.heskestad(1690.0, 1.6)) == pytest.approx(2.96, abs=0.01)
    dT, u = physics.mccaffrey([0.05, 0.1, 0.5], 100.0)
    assert dT[0] == 800.0 and dT[1] == pytest.approx(630.0)
    assert dT[2] == pytest.approx(21.6 * 0.5 ** (-5 / 3))
    q5 = 100.0 ** 0.2
    assert u[0] == pytest.approx(6.84 * 0.05 ** 0.5 * q5) and u[1] == pytest.approx(1.93 * q5)
    # the regions meet within a few percent (McCaffrey's fits are continuous by design)
    lo, hi = physics.mccaffrey([0.0799, 0.0801, 0.1999, 0.2001], 1.0)
    assert lo[0] == pytest.approx(lo[1], rel=0.05) and lo[2] == pytest.approx(lo[3], rel=0.05)
    assert hi[0] == pytest.approx(hi[1], rel=0.05) and hi[2] == pytest.approx(hi[3], rel=0.05)


def test_roper_length_from_a_fuel_flow():
    import physics
    # propane, 5 cm^3/s at 300 K and 1 atm: S = (3 + 8/4) / 0.21 moles of air per mole
    mol_s = 101325.0 * 5e-6 / (8.314462618 * 300.0)
    q_w = mol_s * 0.04410 * 46.35e6
    s_molar = 5.0 / 0.21
    afr = s_molar * physics.AIR_MOLAR_MASS / 0.04410
    expected = 1330.0 * 5e-6 / np.log(1.0 + 1.0 / s_molar)
    assert float(physics.roper_length(q_w, 46.35e6, afr, 0.04410)) == pytest.approx(expected)
    # linear in the fuel flow; a 60 W candle of paraffin: about 2.4 cm
    assert float(physics.roper_length(2 * q_w, 46.35e6, afr, 0.04410)) == \
        pytest.approx(2 * expected)
    assert 0.022 < float(physics.roper_length(60.0, 43e6, 15.0)) < 0.025
