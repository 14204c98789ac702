"""Shared set-ups for engine tests: run a model's compiled passes on a given particle cloud."""
import numpy as np

from flame_sim.engine import layout as lay
from flame_sim.engine.config import parse_scene
from flame_sim.engine.model import ModelParameters
from flame_sim.engine.models import paper, physical
from flame_sim.engine.neighbors import neighbors_by_scan, sort_by_cell, table_size_for
from flame_sim.engine.particles import (GAS, Sources, allocate_fields, allocate_grid,
                                        allocate_sorted)
from flame_sim.engine.simulation import coefficient_vector
from flame_sim.engine.step import sort_and_gather


def neighbor_lists(x, h, width=256):
    """Sort x by cell (returns the order) and collect each particle's neighbours by the same
    row scan the passes use, in the sorted order."""
    n = len(x)
    m = table_size_for(n)
    cell = np.zeros((n, 3), np.int64)
    bucket_start = np.zeros(m + 1, np.int64)
    order = np.zeros(n, np.int64)
    layout = sort_by_cell(x, n, 1.0 / h, cell, bucket_start, order, np.zeros(n, np.int64),
                          np.zeros((n, 3), np.int64), np.zeros(m, np.int64))
    xs = np.ascontiguousarray(x[order])
    nbr = np.zeros((n, width), np.int32)
    count = np.zeros(n, np.int32)
    out = np.zeros(width, np.int64)
    for i in range(n):
        count[i] = neighbors_by_scan(xs, n, h, cell, bucket_start, layout, i, out)
        nbr[i, :min(count[i], width)] = out[:min(count[i], width)]
    return order, xs, nbr, count


def run_passes(x, v, T, F, mass, h, rho0=1.18, stiffness=16.0, mu=0.0, k_h=0.0, k_f=0.0,
               laplacian=0, clamp=True, solid=None, model="paper", Y=None, dt=1e-3):
    """One density pass and one force-and-integrate pass of `model` on sorted copies, with
    buoyancy, reaction and drag off so that dT/dt, dF/dt (and dY/dt) are the exchange terms
    alone, read back from the integrated state. Returns a dict of sorted arrays (and 'order',
    so the caller can sort its own reference data)."""
    n = len(x)
    params = ModelParameters.for_model(model, particle_spacing_m=h / 2.0)
    c = coefficient_vector(params, mass)
    c[lay.K_RHO0] = rho0
    c[lay.K_STIFFNESS] = stiffness
    c[lay.K_MU] = mu
    c[lay.K_KH] = k_h
    c[lay.K_KF] = k_f
    c[lay.K_LAPLACIAN] = laplacian
    c[lay.K_CLAMP] = 1.0 if clamp else 0.0
    for slot in (lay.K_KRS, lay.K_BURN, lay.K_BUO, lay.K_GRAVITY, lay.K_TAU):
        c[slot] = 0.0
    f = allocate_fields(n, np.float64)
    f.x[:n] = x
    f.v[:n] = v
    f.T[:n] = T
    f.F[:n] = F
    f.Y[:n] = 1.0 if Y is None else Y
    f.solid[:n] = GAS if solid is None else solid
    s = allocate_sorted(n, np.float64)
    g = allocate_grid(n)
    layout = sort_and_gather(f, s, g, n, h)
    x0, v0, T0, F0, Y0 = (a[:n].copy() for a in (s.x, s.v, s.T, s.F, s.Y))
    if model == "paper":
        paper.density_pass(s, f, n, g.cell, g.bucket_start, layout, c)
        paper.force_integrate_pass(s, f, n, g.cell, g.bucket_start, layout, c, dt)
    else:
        of_slot = np.full(max(1, int(f.solid[:n].max()) + 1), -1, np.int32)
        sources = Sources(rate=np.zeros(1), total=np.zeros(1), of_slot=of_slot)
        physical.density_pass(s, f, n, g.cell, g.bucket_start, layout, c, of_slot)
        physical.force_integrate_pass(s, f, n, g.cell, g.bucket_start, layout, c, dt, sources)
    return dict(order=g.order[:n].copy(), x=x0, v=v0, T=T0, F=F0, Y=Y0, rho=f.rho[:n].copy(),
                p=f.p[:n].copy(), acc=f.acc[:n].copy(), normal=f.normal[:n].copy(),
                dT=(f.T[:n] - T0) / dt, dF=(f.F[:n] - F0) / dt, dY=(f.Y[:n] - Y0) / dt,
                flame_neighbors=f.flame_nbr[:n].copy(), count=f.nbr_count[:n].copy())


def scene(overrides=None, solids=(), gas_block=None, wind=(0.0, 0.0, 0.0), name="test",
          model="paper"):
    data = {"name": name, "parameters": {"model": model, **dict(overrides or {})},
            "solids": list(solids), "wind": list(wind)}
    if gas_block is not None:
        data["gas_block"] = gas_block
    return parse_scene(data, name)


QUIET = dict(buoyancy_k_buo=0.0, reaction_rate_k_rs=0.0, heat_diffusivity_k_h=0.0,
             fuel_diffusivity_k_f=0.0, resampling_enabled=False)
# The same for the physical model: no buoyancy, no burning, no diffusion, no ghost air.
QUIET_PHYSICAL = dict(gravity_m_s2=0.0, burning_rate_k_b=0.0, heat_diffusivity_k_h=0.0,
                      fuel_diffusivity_k_f=0.0, resampling_enabled=False,
                      ghost_air_enabled=False)
