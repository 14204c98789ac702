"""Stress cases of issue 5: the engine stays finite under abuse and the flame recovers.

The cases live in bench/stress.py (the bench runs them longer); here they run short.
"""
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
import stress  # noqa: E402

SHORT = {"settle_s": 0.4}


def check(row):
    assert row["finite_throughout"], row
    assert row["recovered"], row
    assert row["max_speed_after_m_s"] < stress.SPEED_BOUND, row


def test_solid_teleported_into_the_flame():
    row = stress.teleport_solid(hold_s=0.2, recover_s=0.6, **SHORT)
    check(row)
    assert row["flame_after"] > 0


def test_wind_step_to_30_m_s_bends_and_recovers():
    row = stress.wind_step(hold_s=0.3, recover_s=0.8, **SHORT)
    check(row)
    assert row["flame_during"] < row["flame_before"]  # the gale strips the flame


def test_temperature_of_1e5_k_injected():
    row = stress.hot_spot(recover_s=0.6, **SHORT)
    check(row)
    assert row["max_T_after_k"] < 1e4  # the hot spot diffused and burned out


def test_all_particles_at_one_point():
    row = stress.one_point(recover_s=0.6, **SHORT)
    check(row)


def test_budget_binding_for_a_long_time():
    row = stress.budget_hit(settle_s=0.3, long_s=3.0)
    check(row)
    assert row["max_particles_seen"] <= row["budget"]
    assert row["budget_hits_during"] > 0


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_inputs_are_refused_and_change_nothing(bad):
    sim = stress._settled_candle(0.05)
    before = sim.wind.copy()
    with pytest.raises(ValueError):
        sim.set_wind([bad, 0.0, 0.0])
    with pytest.raises(ValueError):
        sim.drive_solid("wick", [bad, 0.0, 0.0], [0, 0, 0, 1])
    assert np.array_equal(sim.wind, before)
    sim.advance(0.05)
    assert sim.statistics()["finite"]


@pytest.mark.parametrize("model", ["paper", "physical"])
def test_a_blown_up_state_is_reported_not_a_crash(model):
    """A step past every stable bound blows the gas up to NaN; the compiled loop must go on
    (and the read-outs say `finite: False`), never read or write outside its arrays. On
    94fe6a6 the paper candle at 5x its step crashed the process (a rescanned neighbour list
    handed out unwritten indices)."""
    from flame_sim.engine.config import load_scene
    from flame_sim.engine.simulation import Simulation
    sim = Simulation(load_scene("candle", {"model": model, "particle_spacing_m": 0.003}))
    sim.advance(0.05)
    gas = np.flatnonzero(sim.fields.solid[:sim.n] == -1)
    sim.fields.x[gas[::3]] = np.nan  # a third of the gas nowhere
    sim.fields.x[gas[1::3]] = 1e30  # and a third absurdly far
    sim.advance(0.02, max_steps=20)
    assert not sim.statistics()["finite"]
