"""Shared set-ups for engine tests: run the compiled passes on a given particle cloud."""
import numpy as np

from flame_sim.engine.config import parse_scene
from flame_sim.engine.kernels import kernel_coefficients
from flame_sim.engine.neighbors import fill_neighbor_lists, sort_by_cell, table_size_for
from flame_sim.engine.sph import density_pass, interaction_pass, pressure_pass


def neighbor_lists(x, h, width=256):
    """Sort x by cell (returns the order) and build neighbour lists in the sorted order."""
    n = len(x)
    m = table_size_for(n)
    cell = np.zeros((n, 3), np.int64)
    bucket_start = np.zeros(m + 1, np.int64)
    order = np.zeros(n, np.int64)
    mask = sort_by_cell(x, n, 1.0 / h, cell, bucket_start, order, np.zeros(n, np.int64),
                        np.zeros((n, 3), np.int64), np.zeros(m, np.int64))
    xs = np.ascontiguousarray(x[order])
    nbr = np.zeros((n, width), np.int32)
    count = np.zeros(n, np.int32)
    fill_neighbor_lists(xs, n, h, cell, bucket_start, mask, nbr, count)
    return order, xs, nbr, count


def run_passes(x, v, T, F, mass, h, rho0=1.18, stiffness=16.0, mu=0.0, k_h=0.0, k_f=0.0,
               laplacian=0, clamp=True, solid=None):
    """Density, pressure and the fused interaction pass, on sorted copies; returns a dict of
    sorted arrays (and 'order', so the caller can sort its own reference data)."""
    n = len(x)
    order, xs, nbr, count = neighbor_lists(x, h)
    vs, Ts, Fs = (np.ascontiguousarray(a[order]) for a in (v, T, F))
    solid = np.full(n, -1, np.int32) if solid is None else np.ascontiguousarray(solid[order])
    c = kernel_coefficients(h)
    rho = np.zeros(n)
    flames = np.zeros(n, np.int32)
    density_pass(xs, Ts, Fs, solid, n, nbr, count, mass, h, c[0], rho0, 600.0, 0.05, rho, flames)
    p = np.zeros(n)
    pressure_pass(rho, n, rho0, stiffness, clamp, p)
    acc = np.zeros((n, 3))
    normal = np.zeros((n, 3))
    dT = np.zeros(n)
    dF = np.zeros(n)
    interaction_pass(xs, vs, rho, p, Ts, Fs, solid, n, nbr, count, mass, h, c, mu, k_h, k_f,
                     laplacian, acc, normal, dT, dF)
    return dict(order=order, x=xs, v=vs, T=Ts, F=Fs, rho=rho, p=p, acc=acc, normal=normal,
                dT=dT, dF=dF, flame_neighbors=flames, count=count)


def scene(overrides=None, solids=(), gas_block=None, wind=(0.0, 0.0, 0.0), name="test"):
    data = {"name": name, "parameters": dict(overrides or {}), "solids": list(solids),
            "wind": list(wind)}
    if gas_block is not None:
        data["gas_block"] = gas_block
    return parse_scene(data, name)


QUIET = dict(buoyancy_k_buo=0.0, reaction_rate_k_rs=0.0, heat_diffusivity_k_h=0.0,
             fuel_diffusivity_k_f=0.0, resampling_enabled=False)
