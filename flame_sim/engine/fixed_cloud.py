"""A model's two passes evaluated once on a given, fixed particle cloud (no time stepping), with
buoyancy, reaction and drag off: the exchange and force terms alone. For tests against the
numpy oracles and for the accuracy study; the step itself never calls it."""
import numpy as np

from . import layout as lay
from .model import ModelParameters
from .models import paper, physical
from .particles import GAS, allocate_fields, allocate_grid, allocate_sorted
from .coefficients import coefficient_vector
from .step import sort_and_gather


def evaluate_passes(x, v, T, F, mass, h, rho0=1.18, stiffness=16.0, mu=0.0, k_h=0.0, k_f=0.0,
                    laplacian=0, clamp=True, solid=None, model="paper", Y=None, dt=1e-3):
    """One density pass and one force-and-integrate pass of `model` on sorted copies; dT/dt,
    dF/dt and dY/dt are read back from the integrated state over dt. Returns a dict of sorted
    arrays (and 'order', so the caller can sort its own reference data); 'listed' holds the
    density pass's neighbour slots, of which the first 'listed_count' are used (below the
    slot count)."""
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
    for slot in (lay.K_KRS, lay.K_BURN, lay.K_BUO, lay.K_GRAVITY, lay.K_TAU,
                 lay.K_RADIATION):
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
    # the model's one pass, at the given dt
    c[lay.K_DTFIXED] = dt
    args = (s, f, n, g.cell, g.bucket_start, layout, c, True, f.rho, f.vol, f.p, f.flame_nbr,
            f.nbr_count, g.nbr, g.nbr_len, np.zeros(lay.M_COUNT), 10.0 * dt)
    if model == "paper":
        paper.density_dt_force_pass(*args, True)
    else:
        physical.density_dt_force_pass(*args)
    return dict(order=g.order[:n].copy(), x=x0, v=v0, T=T0, F=F0, Y=Y0, rho=f.rho[:n].copy(),
                p=f.p[:n].copy(), acc=f.acc[:n].copy(), normal=f.normal[:n].copy(),
                dT=(f.T[:n] - T0) / dt, dF=(f.F[:n] - F0) / dt, dY=(f.Y[:n] - Y0) / dt,
                flame_neighbors=f.flame_nbr[:n].copy(), count=f.nbr_count[:n].copy(),
                listed=g.nbr[:n].copy(), listed_count=g.nbr_len[:n].copy())
