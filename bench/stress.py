"""Stress runs (issue 5, 'Stability'): a solid teleported into the flame, a wind step from 0 to
30 m/s, a temperature of 1e5 K injected, all gas particles at one point, and the particle
budget binding for a long time. Each case records whether the engine stayed finite and whether
the flame recovered; both models, each at its scenes' resolution. tests/test_stress.py runs the
same cases, shorter.

Run: python bench/stress.py [--quick]   (or: flame-sim bench stress)
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from provenance import stamp  # noqa: E402
from common import cli, write_csv  # noqa: E402
from flame_sim.engine.config import load_scene  # noqa: E402
from flame_sim.engine.simulation import Simulation  # noqa: E402

SPEED_BOUND = 200.0  # m/s: a gas particle faster than this counts as blown up


def health(sim: Simulation) -> dict:
    st = sim.statistics()
    n = sim.n
    gas = sim.fields.solid[:n] < 0
    v = np.linalg.norm(sim.fields.v[:n][gas], axis=1) if gas.any() else np.zeros(1)
    return {"finite": st["finite"] and bool(np.all(np.isfinite(sim.fields.rho[:n]))),
            "max_speed_m_s": float(v.max()), "flame_particles": st["flame_particles"],
            "max_temperature_k": st["max_temperature_k"], "particles": n,
            "flame_height_m": st["flame_height_m"], "budget_hits": st["budget_hits"]}


def _settled_candle(settle_s, scene="candle", model="paper", **over):
    sim = Simulation(load_scene(scene, overrides={"model": model, **over}))
    sim.advance(settle_s)
    return sim


def _result(case, sim, before, during, after, t0, extra=None):
    """One row; the model is the run's (sim.params.model)."""
    ok_finite = before["finite"] and during["finite"] and after["finite"]
    recovered = (after["finite"] and after["flame_particles"] >= 0.3 * before["flame_particles"]
                 and after["max_speed_m_s"] < SPEED_BOUND)
    row = {"case": case, "model": sim.params.model, "finite_throughout": ok_finite,
           "recovered": recovered,
           "flame_before": before["flame_particles"], "flame_during": during["flame_particles"],
           "flame_after": after["flame_particles"],
           "height_before_m": before["flame_height_m"], "height_after_m": after["flame_height_m"],
           "max_speed_during_m_s": during["max_speed_m_s"],
           "max_speed_after_m_s": after["max_speed_m_s"],
           "max_T_during_k": during["max_temperature_k"],
           "max_T_after_k": after["max_temperature_k"], "steps": sim.steps,
           "wall_s": time.perf_counter() - t0}
    row.update(extra or {})
    return row


def teleport_solid(settle_s=1.0, hold_s=0.3, recover_s=1.0, model="paper"):
    """The passing plate jumps from far away into the middle of the flame (no velocity: a
    teleport), stays a while, and jumps out again."""
    t0 = time.perf_counter()
    sim = _settled_candle(settle_s, "passing_plate", model)
    before = health(sim)
    q = [0.0, 0.0, 0.0, 1.0]
    sim.drive_solid("plate", [0.0, 0.0, 0.02], q)
    sim.advance(hold_s)
    during = health(sim)
    sim.drive_solid("plate", [-0.5, 0.0, 0.02], q)
    sim.advance(recover_s)
    return _result("solid teleported into the flame", sim, before, during, health(sim), t0)


def wind_step(settle_s=1.0, hold_s=0.5, recover_s=1.5, speed=30.0, model="paper"):
    t0 = time.perf_counter()
    sim = _settled_candle(settle_s, model=model)
    before = health(sim)
    sim.set_wind([speed, 0.0, 0.0])
    sim.advance(hold_s)
    during = health(sim)
    sim.set_wind([0.0, 0.0, 0.0])
    sim.advance(recover_s)
    return _result(f"wind step 0 -> {speed:g} m/s", sim, before, during, health(sim), t0)


def hot_spot(settle_s=1.0, recover_s=1.0, temperature=1e5, model="paper"):
    """Ten gas particles of the flame set to 1e5 K between two steps."""
    t0 = time.perf_counter()
    sim = _settled_candle(settle_s, model=model)
    before = health(sim)
    idx = np.flatnonzero(sim.flame_mask())[:10]
    sim.fields.T[idx] = temperature
    sim.advance(0.05)
    during = health(sim)
    sim.advance(recover_s)
    return _result(f"T = {temperature:g} K injected", sim, before, during, health(sim), t0)


def one_point(settle_s=1.0, recover_s=1.0, model="paper"):
    """Every gas particle moved onto one point just above the wick."""
    t0 = time.perf_counter()
    sim = _settled_candle(settle_s, model=model)
    before = health(sim)
    gas = np.flatnonzero(sim.fields.solid[:sim.n] < 0)
    sim.fields.x[gas] = [0.0, 0.0, 0.012]
    sim.fields.v[gas] = 0.0
    sim.advance(0.05)
    during = health(sim)
    sim.advance(recover_s)
    return _result("all gas particles at one point", sim, before, during, health(sim), t0)


def budget_hit(settle_s=0.5, long_s=30.0, spare=60, model="paper"):
    """A budget far below what the candle wants (solids + `spare` gas particles), from the
    start and for a long time; then the budget is lifted and the flame must grow back to what
    an unconstrained candle has."""
    t0 = time.perf_counter()
    free = _settled_candle(settle_s, model=model)
    before = health(free)
    budget = free.n_solid + spare
    sim = Simulation(load_scene("candle", overrides={"model": model, "max_particles": budget}))
    most = 0
    done = 0.0
    while done < long_s - 1e-9:
        sim.advance(min(0.5, long_s - done))
        done += 0.5
        most = max(most, sim.n - sim.n_ghosts)  # the budget counts gas and solids
    during = health(sim)
    sim.set_parameters(max_particles=20000)
    sim.advance(1.5)
    row = _result(f"budget of {budget} particles for {long_s:g} s", sim, before, during,
                  health(sim), t0, {"max_particles_seen": most, "budget": budget,
                                    "budget_hits_during": during["budget_hits"]})
    row["recovered"] = row["recovered"] and most <= budget and during["budget_hits"] > 0
    return row


CASES = (teleport_solid, wind_step, hot_spot, one_point, budget_hit)
MODELS = ("paper", "physical")  # each at its scenes' resolution (physical: 1.5 mm)


def run(out: Path, quick: bool = False):
    out = Path(out)
    rows = []
    for model, case in ((m, c) for m in MODELS for c in CASES):
        if quick:
            kw = {"settle_s": 0.1}
            kw.update({budget_hit: {"long_s": 0.5}, wind_step: {"hold_s": 0.1, "recover_s": 0.2},
                       teleport_solid: {"hold_s": 0.1, "recover_s": 0.2}}.get(case, {}))
            if case in (hot_spot, one_point):
                kw["recover_s"] = 0.2
            row = case(model=model, **kw)
        else:
            row = case(model=model) if case is not budget_hit else case(long_s=120.0,
                                                                        model=model)
        rows.append(row)
        print(row, flush=True)
    return stamp(out, "stress", [write_csv(out / "stress.csv", rows)], quick)


if __name__ == "__main__":
    cli(run, __doc__)
