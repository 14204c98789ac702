"""The `Simulation` object the front ends drive: a scene's particles, the model's compiled step
(engine/models/: `paper` or `physical`, each a strategy over the same step), time and inputs;
its read-outs are in readouts.py, the coefficients the step reads in coefficients.py. No I/O
here.

The substep loop (a model's `advance_steps`) is compiled: at a few hundred microseconds a step,
Python per-step overhead would dominate. It returns to Python only at the requested time, when
the arrays must grow, or after max_steps.
"""
from __future__ import annotations

import math
import time as _time

import numba
import numpy as np

from . import layout as lay
from .coefficients import coefficient_vector, lattice_mass
from .config import Scene
from .emission import emission_sites
from .model import FIELDS, ModelParameters, ParameterError
from .models import paper, physical
from .particles import (GAS, Sources, allocate_fields, allocate_grid, allocate_pending,
                        allocate_sites, allocate_sorted, grow_fields)
from .readouts import ReadOuts
from .solids import angular_velocity, far_from, lattice_body, posed_points, rigid_velocities
from .surface_sampling import surface_body
from .threads import PARALLEL, ThreadChooser

MODELS = {"paper": paper.advance_steps, "physical": physical.advance_steps}
# how a scene's solids become particles (ModelParameters.solid_sampling)
SOLID_SAMPLERS = {"lattice": lattice_body, "surface": surface_body}
# Array capacity may exceed the particle budget by this factor: ghost air is not budgeted.
GHOST_HEADROOM = 4


class Body:
    """A solid of the scene at run time: its particles' local coordinates and its pose."""

    def __init__(self, index, spec, local, first_slot):
        self.index = index
        self.spec = spec
        self.local = local
        self.slots = np.arange(first_slot, first_slot + len(local))
        self.position = np.array(spec.position, dtype=float)
        self.orientation = np.array(spec.orientation_xyzw, dtype=float)
        self.linear = np.zeros(3)
        self.angular = np.zeros(3)
        self.last_drive_time = None
        self.external = False  # driven by poses from outside instead of its scripted path


class Simulation(ReadOuts):
    """The flame engine: a scene's particles and the compiled step, driven in time.

    Inputs between calls to `advance` (wind, solid poses, parameters) are validated and take
    effect at the next step; a refused input raises ValueError and changes nothing.
    """

    CONTROL_INTERVAL_S = 1.0 / 120.0  # scripted paths and wind schedules are sampled this often

    def __init__(self, scene: Scene, seed: int = 0, max_particles: int | None = None):
        self.scene = scene
        self.seed = int(seed)
        params = scene.parameters
        if max_particles is not None:
            params = params.replace(max_particles=int(max_particles))
        self.params = params
        self.reset()

    # ----------------------------------------------------------------- set-up
    def reset(self):
        """Back to the scene's initial state (time 0, the solids and the initial gas)."""
        p = self.params
        self.dtype = np.float32 if p.precision == "float32" else np.float64
        self.mass = lattice_mass(p)
        self.bodies = {}
        locals_, slot = [], 0
        sampler = SOLID_SAMPLERS[p.solid_sampling]
        placed = np.zeros((0, 3))
        for k, spec in enumerate(self.scene.solids):
            local = sampler(spec, p.particle_spacing_m, placed)
            self.bodies[spec.name] = Body(k, spec, local, slot)
            locals_.append(local)
            slot += len(local)
            placed = np.concatenate([placed, posed_points(local, spec.position,
                                                          spec.orientation_xyzw)])
        self.n_solid = slot
        self.solid_local = np.concatenate(locals_) if locals_ else np.zeros((0, 3))
        self.solid_body = np.concatenate(
            [np.full(len(b.local), b.index, np.int32) for b in self.bodies.values()]
        ) if self.bodies else np.zeros(0, np.int32)
        gas = self._initial_gas(placed)
        n0 = self.n_solid + len(gas)
        if n0 > p.max_particles:
            raise ParameterError(f"max_particles: the scene needs {n0} particles at start "
                                 f"(solids and initial gas), more than {p.max_particles}")
        self._advance_steps = MODELS[p.model]
        capacity = max(4096, 4 * n0)
        self._allocate(capacity)
        f = self.fields
        for b in self.bodies.values():
            f.x[b.slots] = placed[b.slots]  # the set-up poses, posed once in the loop above
            f.T[b.slots] = b.spec.temperature_k
            f.F[b.slots] = b.spec.fuel
            f.solid[b.slots] = b.slots
        if len(gas):
            g = self.scene.gas_block
            sl = slice(self.n_solid, n0)
            f.x[sl] = gas
            f.T[sl] = g.temperature_k
            f.F[sl] = g.fuel
        f.rho[:n0] = p.rest_density_kg_m3
        self.counters = np.zeros(lay.C_COUNT, dtype=np.int64)
        self.counters[lay.C_N] = n0
        self.counters[lay.C_GHOST_PENDING] = 1
        self.monitor = np.zeros(lay.M_COUNT, dtype=np.float64)
        self.ledger = np.zeros(lay.L_COUNT, dtype=np.float64)
        self._ledger_mark = (0.0, self.ledger.copy())
        self.sources = self._sources()
        for b in self.bodies.values():
            self._place_sites(b)
        self.wind = np.zeros(3)
        self.wind_external = False
        self.coeffs = self._coefficients(p)
        self.loop_wall_s = 0.0
        self.thread_chooser = ThreadChooser()
        gas_now = f.solid[:n0] == GAS
        self._initial_heat = self.mass * p.gas_heat_capacity_j_kg_k * float(
            (f.T[:n0][gas_now] - p.ambient_temperature_k).sum())
        self._initial_fuel = self.mass * float(f.F[:n0][gas_now].sum())
        self._apply_controls(0.0, self.CONTROL_INTERVAL_S)

    def _allocate(self, capacity: int):
        self.fields = allocate_fields(capacity, self.dtype)
        self.sorted = allocate_sorted(capacity, self.dtype)
        self.grid = allocate_grid(capacity)
        self.pending = allocate_pending(capacity, self.dtype)
        self.sites = allocate_sites(5 * capacity)

    def _sources(self) -> Sources:
        """The physical model's burning sources (emission.py): per body its fuel rate
        (heat_release_w / heat of combustion, kg/s), temperature and emission sites."""
        p = self.params
        n_bodies = max(1, len(self.bodies))
        rate = np.zeros(n_bodies)
        temperature = np.zeros(n_bodies)
        self._site_local = {}
        solids_world = self.fields.x[:self.n_solid]
        for b in self.bodies.values():
            if b.spec.heat_release_w > 0.0 and p.model == "physical":
                rate[b.index] = b.spec.heat_release_w / p.heat_of_combustion_j_kg
                temperature[b.index] = b.spec.temperature_k
                self._site_local[b.index] = emission_sites(
                    b.local, p.particle_spacing_m, solids_world,
                    lambda pts, b=b: posed_points(pts, b.position, b.orientation),
                    b.spec.shape, b.spec.size)
        n_sites = sum(len(v) for v in self._site_local.values())
        site_source = np.concatenate(
            [np.full(len(v), k, np.int32) for k, v in self._site_local.items()]
        ) if n_sites else np.zeros(0, np.int32)
        sources = Sources(rate=rate, owed=np.zeros(n_bodies), temperature=temperature,
                          centre=np.zeros((n_bodies, 3)), radius=np.zeros(n_bodies),
                          sites=np.bincount(site_source, minlength=n_bodies).astype(np.int64),
                          site_x=np.zeros((n_sites, 3)), site_v=np.zeros((n_sites, 3)),
                          site_source=site_source)
        return sources

    def _place_sites(self, body):
        """World positions and velocities of a source's emission sites at its pose."""
        if body.index not in getattr(self, "_site_local", {}):
            return
        local = self._site_local[body.index]
        rows = np.flatnonzero(self.sources.site_source == body.index)
        self.sources.site_x[rows] = posed_points(local, body.position, body.orientation)
        self.sources.site_v[rows] = rigid_velocities(local, body.orientation, body.linear,
                                                     body.angular)
        if len(local):
            centre = self.sources.site_x[rows].mean(axis=0)
            self.sources.centre[body.index] = centre
            self.sources.radius[body.index] = float(
                np.linalg.norm(self.sources.site_x[rows] - centre, axis=1).max())

    def _initial_gas(self, solid_x: np.ndarray) -> np.ndarray:
        """The scene's gas block, less the points within 0.9 d of a solid particle (`solid_x`,
        the solids' world positions at the set-up poses)."""
        g = self.scene.gas_block
        if g is None:
            return np.zeros((0, 3))
        d = self.params.particle_spacing_m
        axes = [np.arange(-s / 2 + d / 2, s / 2 - d / 2 + 1e-12, d) for s in g.size]
        pts = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3) + np.asarray(g.center)
        rng = np.random.default_rng(self.seed)
        pts += rng.uniform(-0.01 * d, 0.01 * d, pts.shape)  # breaks the lattice's symmetry only
        if len(solid_x):  # no gas inside or on top of a solid
            pts = pts[far_from(pts, solid_x, 0.9 * d)]
        return pts

    def _coefficients(self, p: ModelParameters) -> np.ndarray:
        return coefficient_vector(p, self.mass, self.wind if hasattr(self, "wind") else None)

    # ----------------------------------------------------------------- inputs
    def set_parameters(self, **changes):
        """Change model coefficients at run time. All are checked first; a bad or fixed one
        raises ParameterError and nothing changes."""
        for key in changes:
            if key not in FIELDS:
                raise ParameterError(f"{key}: unknown parameter")
            if not FIELDS[key].metadata["runtime"] and changes[key] != getattr(self.params, key):
                raise ParameterError(f"{key}: fixed for a run; change it in the scene and reset")
        new = self.params.replace(**changes)
        alive = self.n - self.n_ghosts
        if new.max_particles < alive:
            raise ParameterError(f"max_particles: {new.max_particles} is below the "
                                 f"{alive} particles alive now")
        self.params = new
        self.coeffs = self._coefficients(new)

    MAX_WIND_M_S = 100.0

    def set_wind(self, velocity, external: bool = True):
        """Ambient wind velocity [m/s]; finite and at most MAX_WIND_M_S, else ValueError."""
        v = np.asarray(velocity, dtype=float).reshape(-1)
        if v.shape != (3,) or not np.all(np.isfinite(v)):
            raise ValueError(f"wind: expected 3 finite numbers, got {velocity!r}")
        if np.linalg.norm(v) > self.MAX_WIND_M_S:
            raise ValueError(f"wind: |v| = {np.linalg.norm(v):.3g} m/s exceeds "
                             f"{self.MAX_WIND_M_S} m/s")
        self.wind = v
        self.wind_external = self.wind_external or external
        self.coeffs[lay.K_WX:lay.K_WZ + 1] = v

    def teleport_distance_m(self) -> float:
        return 10.0 * self.params.support_radius_m

    def drive_solid(self, name: str, position, orientation_xyzw, stamp_s: float | None = None):
        """Move solid `name` to a pose (from a topic). Its velocity follows from the previous
        pose and the time between them, so the flame feels the motion; a jump longer than
        teleport_distance_m(), or no usable time step, is a teleport (velocity zero)."""
        body = self._body(name)
        position = np.asarray(position, dtype=float).reshape(-1)
        q = np.asarray(orientation_xyzw, dtype=float).reshape(-1)
        if position.shape != (3,) or not np.all(np.isfinite(position)):
            raise ValueError(f"solids/{name}/pose: position must be 3 finite numbers")
        if np.abs(position).max() > 1e4:
            raise ValueError(f"solids/{name}/pose: position beyond 10 km")
        if q.shape != (4,) or not np.all(np.isfinite(q)) or np.linalg.norm(q) < 1e-6:
            raise ValueError(f"solids/{name}/pose: orientation must be a finite, non-zero "
                             "quaternion")
        q = q / np.linalg.norm(q)
        t = self.time if stamp_s is None else float(stamp_s)
        linear = np.zeros(3)
        angular = np.zeros(3)
        if body.last_drive_time is not None:
            dt = t - body.last_drive_time
            jump = np.linalg.norm(position - body.position)
            if dt > 1e-6 and jump <= self.teleport_distance_m():
                linear = (position - body.position) / dt
                angular = angular_velocity(body.orientation, q, dt)
        body.last_drive_time = t
        body.external = True
        self._place_body(body, position, q, linear, angular)

    def _body(self, name):
        if name not in self.bodies:
            raise ValueError(f"solid {name!r}: the scene has no such solid "
                             f"(it has: {', '.join(self.bodies) or 'none'})")
        return self.bodies[name]

    def _place_body(self, body, position, orientation, linear, angular):
        body.position = np.array(position, dtype=float)
        body.orientation = np.array(orientation, dtype=float)
        body.linear = np.asarray(linear, dtype=float)
        body.angular = np.asarray(angular, dtype=float)
        n = self.n
        f = self.fields
        idx = np.flatnonzero(f.solid[:n] >= 0)
        slots = f.solid[idx]
        mine = self.solid_body[slots] == body.index
        idx, slots = idx[mine], slots[mine]
        local = self.solid_local[slots]
        f.x[idx] = posed_points(local, body.position, body.orientation)
        f.v[idx] = rigid_velocities(local, body.orientation, body.linear, body.angular)
        self._place_sites(body)

    def _apply_controls(self, t0: float, t1: float):
        """Sample the scene's scripted inputs over [t0, t1]: the wind schedule and the paths of
        kinematic solids that no one drives from outside."""
        if not self.wind_external:
            self.set_wind(self.scene.wind.at(t0), external=False)
        span = max(t1 - t0, 1e-9)
        for body in self.bodies.values():
            path = body.spec.path
            if path is None or body.external:
                continue
            a = path.at(t0)
            b = path.at(t1)
            self._place_body(body, a, body.orientation, (b - a) / span, np.zeros(3))

    # ----------------------------------------------------------------- time
    def advance(self, duration: float, max_steps: int | None = None) -> int:
        """Simulate `duration` seconds (exactly, unless max_steps stops it first). Returns the
        number of steps taken."""
        if not (duration >= 0 and math.isfinite(duration)):
            raise ValueError(f"duration: must be finite and >= 0, got {duration!r}")
        t_end = self.time + duration
        steps0 = self.steps
        if duration > 0:
            self._ledger_mark = (self.time, self.ledger.copy())
        budget = max_steps if max_steps is not None else 1 << 62
        scripted = self._has_scripted_inputs()
        start = _time.perf_counter()
        while budget > 0:
            t_chunk = t_end
            if scripted:
                t_chunk = min(t_end, self.time + self.CONTROL_INTERVAL_S)
                self._apply_controls(self.time, t_chunk)
            before = self.steps
            status = self._advance_sliced(t_chunk, budget)
            budget -= self.steps - before
            if status == lay.STATUS_NEED_CAPACITY:
                self._grow()
            elif status == lay.STATUS_DONE and t_chunk >= t_end:
                break
        self.loop_wall_s += _time.perf_counter() - start
        self._stop_stale_drives()
        return self.steps - steps0

    def _advance_sliced(self, t_chunk: float, budget: int) -> int:
        """The compiled loop towards t_chunk, in slices of steps while the thread chooser
        measures (engine/threads.py); one call otherwise. Returns the last STATUS_*."""
        while True:
            n = self.n
            threads = self.thread_chooser.choose(n)
            if PARALLEL:
                numba.set_num_threads(threads)
            slice_steps = self.thread_chooser.slice_steps(n)
            before = self.steps
            start = _time.perf_counter()
            status = self._advance_steps(self.fields, self.sorted, self.grid, self.pending,
                                         self.sites, self.sources, self.coeffs, self.counters,
                                         self.monitor, self.ledger, t_chunk,
                                         budget if slice_steps is None else min(budget,
                                                                                slice_steps))
            taken = self.steps - before
            self.thread_chooser.record(n, threads, taken, _time.perf_counter() - start)
            budget -= taken
            if status != lay.STATUS_MAX_STEPS or budget <= 0:
                return status

    def step(self) -> int:
        """Exactly one step of the adaptive (or fixed) dt."""
        return self.advance(1.0 + 10.0 * self.params.max_dt_s, max_steps=1)

    def _has_scripted_inputs(self) -> bool:
        if not self.wind_external and not self.scene.wind.is_constant:
            return True
        return any(b.spec.path is not None and not b.external for b in self.bodies.values())

    DRIVE_HOLD_S = 0.5

    def _stop_stale_drives(self):
        """A driven solid keeps the velocity of its last two poses until the next pose (dead
        reckoning); with no pose for DRIVE_HOLD_S it stops where its last motion took it."""
        for body in self.bodies.values():
            if not body.external or body.last_drive_time is None:
                continue
            held = self.time - body.last_drive_time
            if held > self.DRIVE_HOLD_S and (np.any(body.linear) or np.any(body.angular)):
                self._place_body(body, body.position + body.linear * held, body.orientation,
                                 np.zeros(3), np.zeros(3))
                body.last_drive_time = self.time

    def _grow(self):
        """Double the arrays (gas and solids stay within max_particles; the ghost air rides
        on GHOST_HEADROOM times that). Proposals waiting to be applied are kept."""
        old_cap = self.fields.x.shape[0]
        cap_limit = GHOST_HEADROOM * self.params.max_particles + self.n_solid
        if old_cap >= cap_limit:
            raise ParameterError(f"max_particles: the arrays reached {old_cap} particles "
                                 "(gas, solids and ghost air); raise max_particles")
        cap = min(cap_limit, 2 * old_cap)
        n = self.n
        fields, pending = self.fields, self.pending
        self._allocate(cap)
        self.fields = grow_fields(fields, n, cap)
        for name in ("x", "v", "accepted"):
            getattr(self.pending, name)[:len(getattr(pending, name))] = getattr(pending, name)

    def solid_positions(self, name: str) -> np.ndarray:
        body = self._body(name)
        return posed_points(body.local, body.position, body.orientation)
