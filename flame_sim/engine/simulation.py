"""One simulation step in the order of the paper's pseudo-code 1, the adaptive dt, and the
`Simulation` object the front ends drive. No I/O here.

The substep loop (`advance_steps`) is compiled: at a few hundred microseconds a step, Python
per-step overhead would dominate. It returns to Python only at the requested time, when the
arrays must grow, or after max_steps.
"""
from __future__ import annotations

import math
import time as _time

import numba
import numpy as np
from numba import njit, prange

from . import resampling
from .combustion import (LAPLACIAN_BROOKSHAW, LAPLACIAN_MUELLER, buoyancy_acceleration,
                         is_flame, reaction_rate, wind_relaxation_factor)
from .config import Scene
from .kernels import kernel_coefficients
from .model import FIELDS, ModelParameters, ParameterError
from .neighbors import fill_neighbor_lists_of, permute_rows, sort_by_cell
from .particles import (allocate_fields, allocate_grid, allocate_pending, grow_fields)
from .solids import angular_velocity, posed_points, rigid_velocities, shape_points
from .sph import density_pass, interaction_pass, pressure_pass
from .threads import PARALLEL, threads_for

# --- layout of the coefficient vector handed to compiled code (runtime-changeable) ---
(K_H, K_SPACING, K_MASS, K_RHO0, K_STIFFNESS, K_MU, K_CLAMP, K_TAMB, K_TIGNITE, K_FMIN,
 K_BUO, K_KH, K_KF, K_KRS, K_KCF, K_KPT, K_LAPLACIAN, K_NMIN, K_INTERVAL, K_RESAMPLE,
 K_TAU, K_CFL, K_SAFETY, K_DTMAX, K_DTFIXED, K_LIMIT, K_WX, K_WY, K_WZ, K_SOUND,
 K_POLY6, K_GRAD_POLY6, K_GRAD_SPIKY, K_LAPL_VISC, K_COUNT) = range(35)

# --- counters (int64) ---
(C_N, C_STEPS, C_PENDING, C_PROPOSALS, C_ADDED, C_DELETED, C_BUDGET_HITS, C_REFUSED,
 C_MAX_NBR, C_TRUNCATED, C_DT_LIMIT, C_COUNT) = range(12)
# --- clock (float64) ---
T_NOW, T_DT, T_COUNT = range(3)

STATUS_DONE, STATUS_NEED_CAPACITY, STATUS_NEED_WIDTH, STATUS_MAX_STEPS = range(4)
DT_LIMITS = ("acoustic", "force", "viscous", "heat", "fuel", "reaction", "max_dt", "fixed",
             "end_of_interval")
MAX_NEIGHBOR_WIDTH = 512


@njit(parallel=PARALLEL, cache=True)
def stability_maxima(v, acc, T, F, solid, n, t_amb, k_buo):
    """max |v| (solids included: a moving solid matters), max |a| with buoyancy, and the largest
    T and F of gas particles: the inputs of every dt limit. (Parallel kernels take plain arrays:
    numba 0.68 drops writes made through namedtuple attributes inside prange.)"""
    vmax = 0.0
    amax = 0.0
    tmax = 0.0
    fmax = 0.0
    for i in prange(n):
        v2 = v[i, 0] ** 2 + v[i, 1] ** 2 + v[i, 2] ** 2
        vmax = max(vmax, v2)
        if solid[i] < 0:
            az = acc[i, 2] + buoyancy_acceleration(T[i], t_amb, k_buo)
            a2 = acc[i, 0] ** 2 + acc[i, 1] ** 2 + az * az
            amax = max(amax, a2)
            tmax = max(tmax, abs(T[i]))
            fmax = max(fmax, F[i])
    return math.sqrt(vmax), math.sqrt(amax), tmax, fmax


@njit(cache=True)
def choose_dt(c, vmax, amax, tmax, fmax, remaining):
    """The largest dt every applicable limit allows, times dt_safety (returns dt, limit code):
    acoustic CFL C h/(c + |v|max); force 0.25 sqrt(h/|a|max); viscous 0.125 h^2/nu; heat
    0.1 h^2/k_h; fuel 0.1 h^2/(k_f T_max); reaction: 10 % relative change of F or T per step.
    The last steps of an interval are shortened so that its end is reached exactly."""
    h = c[K_H]
    safety = c[K_SAFETY]
    limits = np.full(7, np.inf)
    limits[0] = c[K_CFL] * h / (c[K_SOUND] + vmax)
    if amax > 0.0:
        limits[1] = 0.25 * math.sqrt(h / amax)
    nu = c[K_MU] / c[K_RHO0]
    if nu > 0.0:
        limits[2] = 0.125 * h * h / nu
    if c[K_KH] > 0.0:
        limits[3] = 0.1 * h * h / c[K_KH]
    if c[K_KF] * tmax > 0.0:
        limits[4] = 0.1 * h * h / (c[K_KF] * tmax)
    rate = max(c[K_KCF] * c[K_KRS] * tmax, c[K_KPT] * c[K_KRS] * fmax)
    if rate > 0.0:
        limits[5] = 0.1 / rate
    code = 0
    dt = limits[0]
    for k in range(1, 7):
        if limits[k] < dt:
            dt = limits[k]
            code = k
    dt *= safety
    if c[K_DTMAX] < dt:
        dt = c[K_DTMAX]
        code = 6
    if c[K_DTFIXED] > 0.0:
        dt = c[K_DTFIXED]
        code = 7
    if remaining <= dt:
        dt = remaining
        code = 8
    elif remaining < 2.0 * dt and c[K_DTFIXED] <= 0.0:
        dt = 0.5 * remaining
        code = 8
    return dt, code


@njit(parallel=PARALLEL, cache=True)
def integrate(x, v, acc, T, F, dTdt, dFdt, solid, n, c, dt):
    """Per particle, after the diffusions (pseudo-code 1, second loop): add buoyancy (4.4),
    update T and F by the reaction on flame particles (4.7), relax toward the wind, then
    symplectic Euler. Solids are not integrated (5.3): a kinematic solid only moves with the
    velocity it was given."""
    t_amb = c[K_TAMB]
    t_ign = c[K_TIGNITE]
    f_min = c[K_FMIN]
    k_rs = c[K_KRS]
    k_cf = c[K_KCF]
    k_pt = c[K_KPT]
    k_buo = c[K_BUO]
    decay = wind_relaxation_factor(dt, c[K_TAU])
    wind = (c[K_WX], c[K_WY], c[K_WZ])
    for i in prange(n):
        if solid[i] >= 0:
            for k in range(3):
                x[i, k] += v[i, k] * dt
            continue
        temp = T[i]
        fuel = F[i]
        temp_rate = dTdt[i]
        fuel_rate = dFdt[i]
        if is_flame(temp, fuel, t_ign, f_min):
            s = reaction_rate(temp, fuel, k_rs)
            fuel_rate -= k_cf * s
            temp_rate += k_pt * s
        buoy = buoyancy_acceleration(temp, t_amb, k_buo)
        for k in range(3):
            a = acc[i, k] + (buoy if k == 2 else 0.0)
            vk = wind[k] + (v[i, k] + a * dt - wind[k]) * decay
            v[i, k] = vk
            x[i, k] += vk * dt
        T[i] = max(temp + temp_rate * dt, 1.0)
        F[i] = max(fuel + fuel_rate * dt, 0.0)


@njit(cache=True)
def sort_particles(f, g, n, h):
    """Neighbour search, part 1 (paper 5.1): sort by virtual cell and permute every field."""
    layout = sort_by_cell(f.x, n, 1.0 / h, g.cell, g.bucket_start, g.order, g.bucket_of,
                          g.tmp_cell, g.fill)
    o = g.order
    permute_rows(f.x, o, n, g.scratch3)
    permute_rows(f.v, o, n, g.scratch3)
    permute_rows(f.acc, o, n, g.scratch3)
    permute_rows(f.normal, o, n, g.scratch3)
    permute_rows(f.rho, o, n, g.scratch1)
    permute_rows(f.p, o, n, g.scratch1)
    permute_rows(f.T, o, n, g.scratch1)
    permute_rows(f.F, o, n, g.scratch1)
    permute_rows(f.dTdt, o, n, g.scratch1)
    permute_rows(f.dFdt, o, n, g.scratch1)
    permute_rows(f.solid, o, n, g.scratch_i32)
    permute_rows(f.flame_nbr, o, n, g.scratch_i32)
    permute_rows(f.delete, o, n, g.scratch_i8)
    return layout


@njit(cache=True)
def apply_pending_resampling(f, pending, c, counters, capacity):
    """Paper 5.2: apply the additions and deletions collected in the previous step. Returns
    False when the arrays must grow first (nothing is changed then)."""
    n = counters[C_N]
    proposals = counters[C_PROPOSALS]
    survivors, added = resampling.count_after_apply(f, n, pending, proposals)
    limit = int(c[K_LIMIT])
    if survivors + added > capacity and capacity < limit:
        return False
    n_new, added, refused = resampling.apply(f, n, pending, proposals, min(capacity, limit),
                                             c[K_TAMB], c[K_RHO0])
    counters[C_DELETED] += n - survivors
    counters[C_ADDED] += added
    counters[C_REFUSED] += refused
    if refused > 0:
        counters[C_BUDGET_HITS] += 1
    counters[C_N] = n_new
    counters[C_PENDING] = 0
    return True


@njit(cache=True)
def flame_step_sph(f, g, c, counters, n, layout):
    """The usual SPH part: neighbour lists, density, pressure, forces and diffusions.
    Returns False when a neighbour list overflowed and must be widened."""
    h = c[K_H]
    # Cold solids need no neighbour list (their density is rho_0 by definition and they are
    # not integrated); burning ones need theirs for the normals of resampling (5.2.1).
    for i in range(n):
        g.wanted[i] = f.solid[i] < 0 or is_flame(f.T[i], f.F[i], c[K_TIGNITE], c[K_FMIN])
    fill_neighbor_lists_of(f.x, n, h, g.cell, g.bucket_start, layout, g.wanted, g.nbr,
                           g.nbr_count)
    width = g.nbr.shape[1]
    most = 0
    for i in range(n):
        most = max(most, g.nbr_count[i])
    counters[C_MAX_NBR] = most
    if most > width:
        if width < MAX_NEIGHBOR_WIDTH:
            return False
        counters[C_TRUNCATED] += 1
    density_pass(f.x, f.T, f.F, f.solid, n, g.nbr, g.nbr_count, c[K_MASS], h, c[K_POLY6],
                 c[K_RHO0], c[K_TIGNITE], c[K_FMIN], f.rho, f.flame_nbr)
    pressure_pass(f.rho, n, c[K_RHO0], c[K_STIFFNESS], c[K_CLAMP] > 0.5, f.p)
    coeff = c[K_POLY6:K_LAPL_VISC + 1]
    interaction_pass(f.x, f.v, f.rho, f.p, f.T, f.F, f.solid, n, g.nbr, g.nbr_count, c[K_MASS],
                     h, coeff, c[K_MU], c[K_KH], c[K_KF], int(c[K_LAPLACIAN]), f.acc, f.normal,
                     f.dTdt, f.dFdt)
    return True


@njit(cache=True, nogil=True)
def advance_steps(f, g, pending, c, counters, clock, t_end, max_steps):
    """Steps until clock reaches t_end exactly. Each step follows pseudo-code 1:
    resample if due (5.2) / SPH part / diffusions (4.5, 4.6) / buoyancy, T and F (4.4, 4.7) /
    integrate; the resampling of a due step is collected at its end and applied at the start
    of the next. Returns a STATUS_* code. Releases the GIL: a node's callbacks run meanwhile."""
    capacity = f.x.shape[0]
    for _ in range(max_steps):
        remaining = t_end - clock[T_NOW]
        if remaining <= 1e-12 * max(1.0, abs(t_end)):
            clock[T_NOW] = t_end
            return STATUS_DONE
        if counters[C_PENDING] != 0:
            if not apply_pending_resampling(f, pending, c, counters, capacity):
                return STATUS_NEED_CAPACITY
        n = counters[C_N]
        layout = sort_particles(f, g, n, c[K_H])
        if not flame_step_sph(f, g, c, counters, n, layout):
            return STATUS_NEED_WIDTH
        vmax, amax, tmax, fmax = stability_maxima(f.v, f.acc, f.T, f.F, f.solid, n, c[K_TAMB],
                                                  c[K_BUO])
        dt, code = choose_dt(c, vmax, amax, tmax, fmax, remaining)
        integrate(f.x, f.v, f.acc, f.T, f.F, f.dTdt, f.dFdt, f.solid, n, c, dt)
        clock[T_NOW] += dt
        clock[T_DT] = dt
        if code != 8:  # report the physical limit, not the shortened last step
            counters[C_DT_LIMIT] = code
        counters[C_STEPS] += 1
        if c[K_RESAMPLE] > 0.5 and counters[C_STEPS] % int(c[K_INTERVAL]) == 0:
            resampling.mark_deletions(f, n)
            counters[C_PROPOSALS] = resampling.propose_additions(
                f, n, g.nbr, g.nbr_count, c[K_SPACING], int(c[K_NMIN]), c[K_TIGNITE],
                c[K_FMIN], counters[C_STEPS], pending)
            counters[C_PENDING] = 1
    return STATUS_MAX_STEPS


def lattice_mass(params: ModelParameters) -> float:
    """Particle mass so that an interior particle of a cubic lattice at the spacing has
    density rho_0 exactly (gas at rest then has zero pressure and stays at rest)."""
    d = params.particle_spacing_m
    h = params.support_radius_m
    reach = int(math.ceil(h / d))
    ax = np.arange(-reach, reach + 1) * d
    g = np.stack(np.meshgrid(ax, ax, ax, indexing="ij"), -1).reshape(-1, 3)
    r2 = (g ** 2).sum(1)
    w = 315.0 / (64.0 * math.pi * h ** 9) * np.clip(h * h - r2, 0.0, None) ** 3
    return params.rest_density_kg_m3 / w.sum()


# Coefficient slots that are a ModelParameters field as it is (bools become 0/1).
_COEFFICIENT_FIELDS = {
    K_SPACING: "particle_spacing_m", K_RHO0: "rest_density_kg_m3", K_SOUND: "sound_speed_m_s",
    K_CLAMP: "clamp_negative_pressure", K_TAMB: "ambient_temperature_k",
    K_TIGNITE: "ignition_temperature_k", K_FMIN: "min_flame_fuel", K_BUO: "buoyancy_k_buo",
    K_KH: "heat_diffusivity_k_h", K_KF: "fuel_diffusivity_k_f", K_KRS: "reaction_rate_k_rs",
    K_KCF: "fuel_consumption_k_cf", K_KPT: "heat_production_k_pt",
    K_NMIN: "min_neighbors", K_INTERVAL: "resample_interval_steps",
    K_RESAMPLE: "resampling_enabled", K_TAU: "wind_relaxation_time_s", K_CFL: "cfl_number",
    K_SAFETY: "dt_safety", K_DTMAX: "max_dt_s", K_DTFIXED: "fixed_dt_s",
    K_LIMIT: "max_particles",
}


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


class Simulation:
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
        for k, spec in enumerate(self.scene.solids):
            local = shape_points(spec.shape, spec.size, p.particle_spacing_m, spec.hollow)
            self.bodies[spec.name] = Body(k, spec, local, slot)
            locals_.append(local)
            slot += len(local)
        self.n_solid = slot
        self.solid_local = np.concatenate(locals_) if locals_ else np.zeros((0, 3))
        self.solid_body = np.concatenate(
            [np.full(len(b.local), b.index, np.int32) for b in self.bodies.values()]
        ) if self.bodies else np.zeros(0, np.int32)
        gas = self._initial_gas()
        n0 = self.n_solid + len(gas)
        if n0 > p.max_particles:
            raise ParameterError(f"max_particles: the scene needs {n0} particles at start "
                                 f"(solids and initial gas), more than {p.max_particles}")
        capacity = min(p.max_particles, max(4096, 4 * n0))
        self.fields = allocate_fields(capacity, self.dtype)
        self.grid = allocate_grid(capacity, 64, self.dtype)
        self.pending = allocate_pending(capacity, self.dtype)
        f = self.fields
        for b in self.bodies.values():
            f.x[b.slots] = posed_points(b.local, b.position, b.orientation)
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
        self.counters = np.zeros(C_COUNT, dtype=np.int64)
        self.counters[C_N] = n0
        self.clock = np.zeros(T_COUNT, dtype=np.float64)
        self.wind = np.zeros(3)
        self.wind_external = False
        self.coeffs = self._coefficients(p)
        self.loop_wall_s = 0.0
        self._apply_controls(0.0, self.CONTROL_INTERVAL_S)

    def _initial_gas(self) -> np.ndarray:
        g = self.scene.gas_block
        if g is None:
            return np.zeros((0, 3))
        d = self.params.particle_spacing_m
        axes = [np.arange(-s / 2 + d / 2, s / 2 - d / 2 + 1e-12, d) for s in g.size]
        pts = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3) + np.asarray(g.center)
        rng = np.random.default_rng(self.seed)
        pts += rng.uniform(-0.01 * d, 0.01 * d, pts.shape)  # breaks the lattice's symmetry only
        if self.n_solid:  # no gas inside or on top of a solid
            solid_x = np.concatenate([posed_points(b.local, b.position, b.orientation)
                                      for b in self.bodies.values()])
            keep = np.ones(len(pts), dtype=bool)
            for start in range(0, len(pts), 2048):  # chunks bound the distance matrix
                chunk = pts[start:start + 2048]
                d2 = ((chunk[:, None, :] - solid_x[None, :, :]) ** 2).sum(-1).min(1)
                keep[start:start + 2048] = d2 > (0.9 * d) ** 2
            pts = pts[keep]
        return pts

    def _coefficients(self, p: ModelParameters) -> np.ndarray:
        c = np.zeros(K_COUNT)
        h = p.support_radius_m
        for index, name in _COEFFICIENT_FIELDS.items():
            c[index] = float(getattr(p, name))
        c[K_H] = h
        c[K_MASS] = self.mass
        c[K_STIFFNESS] = p.sound_speed_m_s ** 2
        c[K_MU] = p.kinematic_viscosity_m2_s * p.rest_density_kg_m3
        c[K_LAPLACIAN] = LAPLACIAN_BROOKSHAW if p.laplacian == "brookshaw" else LAPLACIAN_MUELLER
        c[K_WX:K_WZ + 1] = self.wind if hasattr(self, "wind") else 0.0
        c[K_POLY6:K_LAPL_VISC + 1] = kernel_coefficients(h)
        return c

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
        if new.max_particles < self.n:
            raise ParameterError(f"max_particles: {new.max_particles} is below the "
                                 f"{self.n} particles alive now")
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
        self.coeffs[K_WX:K_WZ + 1] = v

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
        budget = max_steps if max_steps is not None else 1 << 62
        scripted = self._has_scripted_inputs()
        start = _time.perf_counter()
        while budget > 0:
            t_chunk = t_end
            if scripted:
                t_chunk = min(t_end, self.time + self.CONTROL_INTERVAL_S)
                self._apply_controls(self.time, t_chunk)
            before = self.steps
            if PARALLEL:
                numba.set_num_threads(threads_for(self.n))
            status = advance_steps(self.fields, self.grid, self.pending, self.coeffs,
                                   self.counters, self.clock, t_chunk, budget)
            budget -= self.steps - before
            if status == STATUS_NEED_CAPACITY:
                self._grow()
            elif status == STATUS_NEED_WIDTH:
                self._widen()
            elif status == STATUS_DONE and t_chunk >= t_end:
                break
        self.loop_wall_s += _time.perf_counter() - start
        self._stop_stale_drives()
        return self.steps - steps0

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
        n = self.n
        cap = min(self.params.max_particles, 2 * self.fields.x.shape[0])
        self.fields = grow_fields(self.fields, n, cap)
        self.grid = allocate_grid(cap, self.grid.nbr.shape[1], self.dtype)
        old = self.pending
        self.pending = allocate_pending(cap, self.dtype)
        for name in ("x", "v", "accepted"):  # proposals waiting to be applied
            getattr(self.pending, name)[:len(getattr(old, name))] = getattr(old, name)

    def _widen(self):
        most = int(self.counters[C_MAX_NBR])
        width = 64
        while width < most * 1.25:
            width *= 2
        width = min(width, MAX_NEIGHBOR_WIDTH)
        self.grid = self.grid._replace(
            nbr=np.zeros((self.grid.nbr.shape[0], width), dtype=np.int32))

    # ----------------------------------------------------------------- read-out
    @property
    def n(self) -> int:
        return int(self.counters[C_N])

    @property
    def time(self) -> float:
        return float(self.clock[T_NOW])

    @property
    def steps(self) -> int:
        return int(self.counters[C_STEPS])

    @property
    def last_dt(self) -> float:
        return float(self.clock[T_DT])

    def flame_mask(self) -> np.ndarray:
        """Flame gas particles among 0..n-1 (paper 4.3), solids excluded."""
        n = self.n
        f = self.fields
        p = self.params
        return ((f.T[:n] > p.ignition_temperature_k) & (f.F[:n] > p.min_flame_fuel)
                & (f.solid[:n] < 0))

    def heat_release_w(self, flame=None) -> float:
        """Q = sum over flame particles of m c_p k_pt S (REFERENCE_DATA.md, 'Heat release').
        `flame`: a flame_mask() the caller already has."""
        f = self.fields
        p = self.params
        m = self.flame_mask() if flame is None else flame
        s = p.reaction_rate_k_rs * f.T[:self.n][m].astype(float) * f.F[:self.n][m]
        return float(self.mass * p.gas_heat_capacity_j_kg_k * p.heat_production_k_pt * s.sum())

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
        gas = f.solid[:n] < 0
        flame = self.flame_mask()
        finite = bool(np.all(np.isfinite(f.x[:n])) and np.all(np.isfinite(f.v[:n]))
                      and np.all(np.isfinite(f.T[:n])))
        sim_t = self.time
        return {
            "sim_time_s": sim_t,
            "wall_s": self.loop_wall_s,
            "steps": self.steps,
            "real_time_factor": sim_t / self.loop_wall_s if self.loop_wall_s > 0 else 0.0,
            "particles": n,
            "gas_particles": int(gas.sum()),
            "solid_particles": self.n_solid,
            "flame_particles": int(flame.sum()),
            "flame_height_m": self.flame_height_m(flame),
            "max_temperature_k": float(f.T[:n][gas].max()) if gas.any() else 0.0,
            "heat_release_w": self.heat_release_w(flame),
            "dt_s": self.last_dt,
            "dt_limit": DT_LIMITS[int(self.counters[C_DT_LIMIT])],
            "budget_hits": int(self.counters[C_BUDGET_HITS]),
            "particles_added": int(self.counters[C_ADDED]),
            "particles_deleted": int(self.counters[C_DELETED]),
            "finite": finite,
        }

    def flame_particles(self):
        """Copies of the flame gas particles: positions (k,3), T (k,), F (k,)."""
        m = self.flame_mask()
        n = self.n
        f = self.fields
        return (f.x[:n][m].astype(np.float64), f.T[:n][m].astype(np.float64),
                f.F[:n][m].astype(np.float64))

    def gas_particles(self):
        """Copies of every simulated gas particle (flame or not; no solids, no ghost air):
        positions (k,3), velocities (k,3), T (k,), F (k,), density (k,). What sensors and
        read-outs interpolate from (each carries mass `self.mass`)."""
        n = self.n
        f = self.fields
        m = f.solid[:n] == -1
        return (f.x[:n][m].astype(np.float64), f.v[:n][m].astype(np.float64),
                f.T[:n][m].astype(np.float64), f.F[:n][m].astype(np.float64),
                f.rho[:n][m].astype(np.float64))

    def solid_positions(self, name: str) -> np.ndarray:
        body = self._body(name)
        return posed_points(body.local, body.position, body.orientation)
