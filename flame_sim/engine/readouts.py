"""Read-outs of a simulation's state: counts and time, the flame's particles, height and heat
release, the heat and fuel books, and the statistics the front ends report. A mixin of
`Simulation` (simulation.py), which owns the arrays these read; none of them changes the state.
"""
from __future__ import annotations

import numpy as np

from . import layout as lay
from .particles import GAS, GHOST


class ReadOuts:
    """What `Simulation` reports (docs/ENGINE_API.md)."""

    @property
    def n(self) -> int:
        return int(self.counters[lay.C_N])

    @property
    def time(self) -> float:
        return float(self.monitor[lay.T_NOW])

    @property
    def steps(self) -> int:
        return int(self.counters[lay.C_STEPS])

    @property
    def last_dt(self) -> float:
        return float(self.monitor[lay.T_DT])

    @property
    def n_ghosts(self) -> int:
        return int(self.counters[lay.C_GHOSTS])

    def flame_mask(self) -> np.ndarray:
        """Flame gas particles among 0..n-1 (paper 4.3), solids excluded."""
        n = self.n
        f = self.fields
        p = self.params
        return ((f.T[:n] > p.ignition_temperature_k) & (f.F[:n] > p.min_flame_fuel)
                & (f.solid[:n] == GAS))

    def heat_release_w(self, flame=None) -> float:
        """Q [W]: the heat the reaction released over the last `advance` call, divided by its
        duration (REFERENCE_DATA.md 'Heat release': m c_p times the temperature the reaction
        added). Before any interval: the paper's instantaneous sum of m c_p k_pt S over flame
        particles (0 in the physical model). `flame`: a flame_mask() the caller already has."""
        t0, mark = self._ledger_mark
        if self.time > t0:
            return float((self.ledger[lay.L_HEAT_RELEASED] - mark[lay.L_HEAT_RELEASED])
                         / (self.time - t0))
        if self.params.model != "paper":
            return 0.0
        f = self.fields
        p = self.params
        m = self.flame_mask() if flame is None else flame
        s = p.reaction_rate_k_rs * f.T[:self.n][m].astype(float) * f.F[:self.n][m]
        return float(self.mass * p.gas_heat_capacity_j_kg_k * p.heat_production_k_pt * s.sum())

    def books(self) -> dict:
        """The heat and fuel books since reset [J, kg]: what came in (released by the reaction,
        conducted from solids; fuel injected by sources or diffused from solids), what went out
        with deleted particles, and what is stored in the gas now (enthalpy relative to T_amb,
        fuel), with the imbalance of each as a fraction of what came in."""
        n = self.n
        f = self.fields
        p = self.params
        gas = f.solid[:n] == GAS
        led = self.ledger
        cp = p.gas_heat_capacity_j_kg_k
        stored_heat = self.mass * cp * float((f.T[:n][gas] - p.ambient_temperature_k).sum())
        stored_fuel = self.mass * float(f.F[:n][gas].sum())
        heat_in = led[lay.L_HEAT_RELEASED] + led[lay.L_HEAT_FROM_SOLIDS] + self._initial_heat
        fuel_in = led[lay.L_FUEL_INJECTED] + led[lay.L_FUEL_FROM_SOLIDS] + self._initial_fuel
        heat_out = led[lay.L_HEAT_DELETED] + led[lay.L_HEAT_RADIATED] + stored_heat
        fuel_out = led[lay.L_FUEL_BURNT] + led[lay.L_FUEL_DELETED] + stored_fuel
        if p.model == "paper":
            burnt = led[lay.L_HEAT_RELEASED] / (cp * p.heat_production_k_pt
                                                / p.fuel_consumption_k_cf)
            fuel_out = burnt + led[lay.L_FUEL_DELETED] + stored_fuel
        return {
            "heat_released_j": float(led[lay.L_HEAT_RELEASED]),
            "heat_from_solids_j": float(led[lay.L_HEAT_FROM_SOLIDS]),
            "heat_deleted_j": float(led[lay.L_HEAT_DELETED]),
            "heat_radiated_j": float(led[lay.L_HEAT_RADIATED]),
            "heat_stored_j": stored_heat,
            "heat_imbalance": float((heat_in - heat_out) / max(abs(heat_in), 1e-300)),
            "fuel_injected_kg": float(led[lay.L_FUEL_INJECTED]),
            "fuel_from_solids_kg": float(led[lay.L_FUEL_FROM_SOLIDS]),
            "fuel_burnt_kg": float(led[lay.L_FUEL_BURNT]),
            "fuel_deleted_kg": float(led[lay.L_FUEL_DELETED]),
            "fuel_stored_kg": stored_fuel,
            "fuel_owed_kg": float(self.sources.owed.sum()),  # emitted when there is room
            "fuel_refused_kg": float(led[lay.L_FUEL_REFUSED]),  # the particle budget binding
            "fuel_imbalance": float((fuel_in - fuel_out) / max(abs(fuel_in), 1e-300)),
        }

    def flame_height_m(self, flame=None) -> float:
        """Height of the flame: 98th percentile of the flame gas's z above the lowest flame
        particle (burning sources included)."""
        n = self.n
        f = self.fields
        p = self.params
        gas = self.flame_mask() if flame is None else flame
        if gas.sum() < 3:
            return 0.0
        burning = (f.T[:n] > p.ignition_temperature_k) & (f.F[:n] > p.min_flame_fuel)
        base = float(f.x[:n, 2][burning].min())
        return max(0.0, float(np.percentile(f.x[:n, 2][gas], 98.0)) - base)

    def statistics(self) -> dict:
        n = self.n
        f = self.fields
        gas = f.solid[:n] == GAS
        flame = self.flame_mask()
        finite = bool(np.all(np.isfinite(f.x[:n])) and np.all(np.isfinite(f.v[:n]))
                      and np.all(np.isfinite(f.T[:n])))
        sim_t = self.time
        return {
            "sim_time_s": sim_t,
            "wall_s": self.loop_wall_s,
            "steps": self.steps,
            "real_time_factor": sim_t / self.loop_wall_s if self.loop_wall_s > 0 else 0.0,
            "particles": n - self.n_ghosts,
            "gas_particles": int(gas.sum()),
            "solid_particles": self.n_solid,
            "flame_particles": int(flame.sum()),
            "flame_height_m": self.flame_height_m(flame),
            "max_temperature_k": float(f.T[:n][gas].max()) if gas.any() else 0.0,
            "heat_release_w": self.heat_release_w(flame),
            "dt_s": self.last_dt,
            "dt_limit": lay.DT_LIMITS[int(self.counters[lay.C_DT_LIMIT])],
            "threads": self.thread_chooser.choose(n),  # the count the next steps get
            "budget_hits": int(self.counters[lay.C_BUDGET_HITS]),
            "particles_added": int(self.counters[lay.C_ADDED]),
            "particles_deleted": int(self.counters[lay.C_DELETED]),
            "ghost_particles": self.n_ghosts,
            "model": self.params.model,
            "finite": finite,
        }

    def flame_particles(self):
        """Copies of the flame gas particles: positions (k,3), T (k,), F (k,)."""
        m = self.flame_mask()
        n = self.n
        f = self.fields
        return (f.x[:n][m].astype(np.float64), f.T[:n][m].astype(np.float64),
                f.F[:n][m].astype(np.float64))

    def ghost_particles(self):
        """Copies of the ghost air: positions (k,3), velocities (k,3)."""
        n = self.n
        f = self.fields
        m = f.solid[:n] == GHOST
        return f.x[:n][m].astype(np.float64), f.v[:n][m].astype(np.float64)

    def gas_particles(self):
        """Copies of every simulated gas particle (flame or not; no solids, no ghost air):
        positions (k,3), velocities (k,3), T (k,), F (k,), density (k,). What sensors and
        read-outs interpolate from (each carries mass `self.mass`)."""
        n = self.n
        f = self.fields
        m = f.solid[:n] == -1
        # the mask already copies: a float64 state is not copied twice
        return tuple(a[:n][m].astype(np.float64, copy=False)
                     for a in (f.x, f.v, f.T, f.F, f.rho))

    def gas_volumes(self, rho: np.ndarray) -> np.ndarray:
        """m / rho of gas particles with densities `rho` (gas_particles()'s), for the SPH
        interpolations of sensors and read-outs. A particle added since the last density pass
        (the physical model's fresh fuel vapour at its source) has rho 0 until the next step:
        it gets the rest volume m / rho_0, not m / 0 (a 1,500 K blob of 4,000 m^3 read 100
        kW/m^2 at the candle's side probe and made an opaque disc in the thermal image)."""
        rho = np.asarray(rho, dtype=np.float64)
        return self.mass / np.where(rho > 0.0, rho, self.params.rest_density_kg_m3)
