"""Shared set-ups for engine tests: run a model's compiled passes on a given particle cloud."""
import numpy as np

from flame_sim.engine.config import parse_scene
from flame_sim.engine.fixed_cloud import evaluate_passes
from flame_sim.engine.neighbors import neighbors_by_scan, sort_by_cell, table_size_for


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


run_passes = evaluate_passes  # the engine's fixed-cloud evaluation (engine/fixed_cloud.py)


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
