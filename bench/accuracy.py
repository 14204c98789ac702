"""Accuracy against closed forms (issue 5, 'Accuracy'):

1. heat diffusion of a Gaussian against its analytic solution, both Laplacians, over resolutions
   and particle disorder: the operator error at t = 0, the solution error at t_end, and the
   observed order of convergence (fixed particles, the engine's own density and interaction
   passes, Heun time stepping so that the time error is negligible);
2. the reaction of a 0-D cell (one particle, the engine's compiled step) against its closed form
   over dt: T + (k_pt/k_cf) F is conserved and F follows a logistic ODE;
3. the density error of the state equation for a cold block at rest in a box under a gravity
   made from the buoyancy term (T below T_amb gives k_buo (T - T_amb) < 0), against the
   stiffness (sound speed) and dt, compared with the hydrostatic estimate g H / c^2.
All three on the paper model (pinned: the closed forms are its equations, and its box of walls
holds the column without the physical model's ghost air).

Run: python bench/accuracy.py [--quick]   (or: flame-sim bench accuracy)
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from provenance import stamp  # noqa: E402
from common import save_figure, cli, observed_order, pyplot, simulation, write_csv  # noqa: E402
from flame_sim.engine.combustion import LAPLACIAN_BROOKSHAW, LAPLACIAN_MUELLER  # noqa: E402
from flame_sim.engine.fixed_cloud import evaluate_passes  # noqa: E402
from flame_sim.engine.model import ModelParameters  # noqa: E402
from flame_sim.engine.coefficients import lattice_mass  # noqa: E402

LAPLACIANS = {"mueller": LAPLACIAN_MUELLER, "brookshaw": LAPLACIAN_BROOKSHAW}


class FixedCloud:
    """Particles that do not move: dT/dt = k_h lapl T evaluated by the paper model's passes
    (engine/fixed_cloud.py)."""

    def __init__(self, x, spacing, ratio=2.0):
        self.h = spacing * ratio
        self.mass = lattice_mass(ModelParameters(particle_spacing_m=spacing,
                                                 smoothing_ratio=ratio))
        n = len(x)
        self.n = n
        zeros = np.zeros(n)
        first = evaluate_passes(x, np.zeros((n, 3)), zeros + 300.0, zeros, self.mass, self.h)
        self.order = first["order"]
        self.x = first["x"]
        self.rho = first["rho"]

    def rate(self, T, k_h, kind):
        """dT/dt at the sorted particles for T given in the sorted order."""
        n = len(self.x)
        out = evaluate_passes(self.x, np.zeros((n, 3)), T, np.zeros(n), self.mass, self.h,
                              k_h=k_h, laplacian=kind, dt=1e-6)
        back = np.empty(n)
        back[out["order"]] = out["dT"]  # evaluate_passes sorted the sorted cloud again
        return back


def gaussian(x, sigma2, amp=1.0):
    """Heat kernel: T - T0 for a Gaussian of variance sigma2 (per axis), amplitude scaled so
    that the heat content is conserved from the initial amp at sigma0."""
    return amp * np.exp(-(x ** 2).sum(1) / (2.0 * sigma2))


def diffusion_study(fractions, disorders, seed=0):
    sigma = 0.01
    k_h = 1e-4
    t_end = sigma ** 2 / (2.0 * k_h)  # variance doubles
    t0 = 300.0
    rows = []
    rng = np.random.default_rng(seed)
    for frac in fractions:
        d = sigma * frac
        half = 5.0 * sigma
        ax = np.arange(-half, half + 1e-12, d)
        x = np.stack(np.meshgrid(ax, ax, ax, indexing="ij"), -1).reshape(-1, 3)
        for disorder in disorders:
            xj = x + rng.uniform(-disorder * d, disorder * d, x.shape)
            cloud = FixedCloud(xj, d)
            inner = (np.abs(cloud.x) < 3.0 * sigma).all(1)
            T_init = t0 + 100.0 * gaussian(cloud.x, sigma ** 2)
            r2 = (cloud.x ** 2).sum(1)
            lap_exact = 100.0 * gaussian(cloud.x, sigma ** 2) * (r2 / sigma ** 4
                                                                 - 3.0 / sigma ** 2)
            for name, kind in LAPLACIANS.items():
                lap = cloud.rate(T_init, 1.0, kind)
                op_err = (np.sqrt(np.mean((lap[inner] - lap_exact[inner]) ** 2))
                          / np.sqrt(np.mean(lap_exact[inner] ** 2)))
                dt = 0.05 * cloud.h ** 2 / k_h
                steps = int(math.ceil(t_end / dt))
                dt = t_end / steps
                T = T_init.copy()
                for _ in range(steps):  # Heun (RK2): time error far below the space error
                    k1 = cloud.rate(T, k_h, kind)
                    k2 = cloud.rate(T + dt * k1, k_h, kind)
                    T = T + 0.5 * dt * (k1 + k2)
                s2 = sigma ** 2 + 2.0 * k_h * t_end
                exact = t0 + 100.0 * (sigma ** 2 / s2) ** 1.5 * gaussian(cloud.x, s2)
                err = (np.sqrt(np.mean((T[inner] - exact[inner]) ** 2))
                       / (exact[inner] - t0).max())
                peak_ratio = (T[inner].max() - t0) / (exact[inner].max() - t0)
                rows.append({"laplacian": name, "spacing_over_sigma": frac, "spacing_m": d,
                             "disorder": disorder, "particles": cloud.n, "steps": steps,
                             "operator_rel_err": op_err, "solution_rel_err": err,
                             "peak_ratio": peak_ratio})
                print(rows[-1], flush=True)
    return rows


def reaction_exact(t, T0, F0, k_rs, k_cf, k_pt):
    """dF/dt = -k_cf k_rs T F with T = I - a F (a = k_pt/k_cf): a logistic ODE, so
    1/F = a/I + (1/F0 - a/I) exp(k_cf k_rs I t)."""
    a = k_pt / k_cf
    inv = T0 + a * F0
    F = 1.0 / (a / inv + (1.0 / F0 - a / inv) * np.exp(k_cf * k_rs * inv * t))
    return inv - a * F, F


def reaction_study(dts):
    T0, F0 = 1000.0, 1.0
    # the paper model's reaction (4.7), whose closed form this is; the physical model's
    # burning needs air (Y) and is checked in tests/test_physical_model.py
    p = dict(model="paper", buoyancy_k_buo=0.0, resampling_enabled=False,
             heat_diffusivity_k_h=0.0, fuel_diffusivity_k_f=0.0)
    base = {"name": "cell", "parameters": p,
            "gas_block": {"center": [0, 0, 0], "size": [0.003] * 3, "temperature_k": T0,
                          "fuel": F0}}
    probe = simulation(base)
    k_rs = probe.params.reaction_rate_k_rs
    k_cf = probe.params.fuel_consumption_k_cf
    k_pt = probe.params.heat_production_k_pt
    a = k_pt / k_cf
    # compare while F is well above F_min (below it the reaction stops by the flame test)
    inv = T0 + a * F0
    f_stop = 0.2
    t_end = math.log((1.0 / f_stop - a / inv) / (1.0 / F0 - a / inv)) / (k_cf * k_rs * inv)
    rows, curves = [], {}
    for dt in list(dts) + [0.0]:
        sim = simulation({**base, "parameters": {**p, "fixed_dt_s": dt}})
        assert sim.n == 1
        ts, Ts, Fs = [0.0], [T0], [F0]
        while sim.time < t_end - 1e-15:
            sim.advance(t_end - sim.time, max_steps=1)
            ts.append(sim.time)
            Ts.append(float(sim.fields.T[0]))
            Fs.append(float(sim.fields.F[0]))
        ts, Ts, Fs = map(np.array, (ts, Ts, Fs))
        Te, Fe = reaction_exact(ts, T0, F0, k_rs, k_cf, k_pt)
        drift = np.abs(Ts + a * Fs - inv).max() / inv
        rows.append({"dt_s": dt if dt > 0 else sim.time / sim.steps,
                     "mode": "fixed" if dt > 0 else "adaptive (default)", "steps": sim.steps,
                     "max_rel_err_F": float(np.abs(Fs - Fe).max() / F0),
                     "max_rel_err_T": float(np.abs(Ts - Te).max() / Te.max()),
                     "invariant_drift": float(drift), "t_end_s": t_end})
        curves[rows[-1]["dt_s"]] = (ts, Fs)
        print(rows[-1], flush=True)
    return rows, curves, (k_rs, k_cf, k_pt, t_end)


def density_scene(sound_speed, fixed_dt, spacing):
    """A cold block at the bottom of a closed box; T = 200 K, T_amb = 300 K and
    k_buo = 0.098 give g = 9.8 m/s^2 downward. Heat diffusion off so that T stays."""
    L, Hbox, H = 0.1, 0.15, 0.06
    inner = L - 4 * spacing  # the box shell is two particles thick
    # the paper model: no ghost air, the box's walls alone hold the gas
    return {"name": "column", "parameters": {
        "model": "paper", "particle_spacing_m": spacing, "sound_speed_m_s": sound_speed,
        "fixed_dt_s": fixed_dt,
        "buoyancy_k_buo": 0.098, "heat_diffusivity_k_h": 0.0, "fuel_diffusivity_k_f": 0.0,
        "reaction_rate_k_rs": 0.0, "resampling_enabled": False, "max_particles": 200000},
        "solids": [{"name": "box", "shape": "box", "size": [L, L, Hbox],
                    "position": [0, 0, Hbox / 2]}],
        "gas_block": {"center": [0, 0, 2 * spacing + H / 2 - spacing / 2],
                      "size": [inner - spacing, inner - spacing, H], "temperature_k": 200.0}}, H


def density_study(speeds, dt_factors, spacing, settle_s):
    rows = []
    g = 9.8
    for c in speeds:
        for factor in [0.0] + (list(dt_factors) if c == 4.0 else []):
            h = 2.0 * spacing
            fixed = factor * 0.4 * h / c  # multiples of the acoustic CFL limit at rest
            scene, H = density_scene(c, fixed, spacing)
            sim = simulation(scene)
            sim.advance(settle_s)
            st = sim.statistics()
            gas = sim.fields.solid[:sim.n] < 0
            x = sim.fields.x[:sim.n][gas]
            # gas that went through the walls (weak stiffness) is counted, not measured
            inside = (x[:, 2] > 0.0) & (np.abs(x[:, :2]) < 0.05).all(1)
            leaked = float(1.0 - inside.mean())
            if not inside.any():  # everything fell out: measure what there is
                inside[:] = True
            rho = sim.fields.rho[:sim.n][gas][inside] / sim.params.rest_density_kg_m3
            z = x[inside, 2]
            bottom = z < z.min() + 0.25 * H
            vmax = float(np.linalg.norm(sim.fields.v[:sim.n][gas], axis=1).max())
            rows.append({"sound_speed_m_s": c, "stiffness_m2_s2": c * c,
                         "dt_mode": "adaptive" if factor == 0 else f"fixed {factor:g} x CFL",
                         "dt_s": sim.time / sim.steps, "steps": sim.steps,
                         "max_compression": float(rho.max() - 1.0),
                         "bottom_compression": float(np.median(rho[bottom]) - 1.0),
                         "hydrostatic_gH_c2": g * H / c ** 2,
                         "leaked_fraction": leaked,
                         "max_speed_m_s": vmax, "finite": st["finite"]})
            print(rows[-1], flush=True)
    return rows


def run(out: Path, quick: bool = False):
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    files = []
    fracs = [1 / 1.5, 1 / 2] if quick else [1 / 1.5, 1 / 2, 1 / 3, 1 / 4, 1 / 5]
    disorders = [0.0, 0.2] if quick else [0.0, 0.1, 0.25]
    diff = diffusion_study(fracs, disorders)
    orders = []
    for name in LAPLACIANS:
        for dis in disorders:
            r = [x for x in diff if x["laplacian"] == name and x["disorder"] == dis]
            orders.append({"laplacian": name, "disorder": dis,
                           "order_operator": observed_order([x["spacing_m"] for x in r],
                                                            [x["operator_rel_err"] for x in r]),
                           "order_solution": observed_order([x["spacing_m"] for x in r],
                                                            [x["solution_rel_err"] for x in r])})
    files.append(write_csv(out / "accuracy_diffusion.csv", diff))
    files.append(write_csv(out / "accuracy_diffusion_order.csv", orders))

    dts = [2e-3, 1e-3, 5e-4] if quick else [2e-3, 1e-3, 5e-4, 2.5e-4, 1.25e-4, 6.25e-5, 3.125e-5]
    react, curves, (k_rs, k_cf, k_pt, t_end) = reaction_study(dts)
    fixed = [r for r in react if r["mode"] == "fixed"]
    react_order = observed_order([r["dt_s"] for r in fixed], [r["max_rel_err_F"] for r in fixed])
    for r in react:
        r["observed_order"] = react_order
    files.append(write_csv(out / "accuracy_reaction.csv", react))

    speeds = [2.0, 4.0] if quick else [1.0, 2.0, 4.0, 8.0, 16.0]
    factors = [0.5, 1.0] if quick else [0.25, 0.5, 1.0, 1.5, 2.0]
    dens = density_study(speeds, factors, 0.01 if quick else 0.005, 0.1 if quick else 1.0)
    files.append(write_csv(out / "accuracy_density.csv", dens))

    plt = pyplot()
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.3))
    for name, mk in (("mueller", "o"), ("brookshaw", "s")):
        for dis, ls in zip(disorders, ("-", "--", ":")):
            r = [x for x in diff if x["laplacian"] == name and x["disorder"] == dis]
            o = [x for x in orders if x["laplacian"] == name and x["disorder"] == dis][0]
            ax[0].loglog([x["spacing_over_sigma"] for x in r],
                         [x["solution_rel_err"] for x in r], mk + ls,
                         label=f"{name}, disorder {dis:g} d (order {o['order_solution']:.2f})")
    ax[0].set_xlabel("spacing / sigma")
    ax[0].set_ylabel("relative L2 error at t_end")
    ax[0].set_title("heat diffusion of a Gaussian")
    ax[0].legend(fontsize=7)
    ts = np.linspace(0, t_end, 400)
    _, Fe = reaction_exact(ts, 1000.0, 1.0, k_rs, k_cf, k_pt)
    ax[1].plot(ts * 1e3, Fe, "k-", lw=2, label="closed form")
    for dt, (t, F) in list(curves.items())[:4]:
        ax[1].plot(t * 1e3, F, ".-", ms=3, label=f"dt {dt * 1e3:.3g} ms")
    ax[1].set_xlabel("t [ms]")
    ax[1].set_ylabel("F")
    ax[1].set_title(f"0-D reaction (observed order {react_order:.2f})")
    ax[1].legend(fontsize=7)
    adaptive = [r for r in dens if r["dt_mode"] == "adaptive"]
    ax[2].loglog([r["sound_speed_m_s"] for r in adaptive],
                 [max(r["bottom_compression"], 1e-6) for r in adaptive], "o-",
                 label="bottom quarter, median")
    ax[2].loglog([r["sound_speed_m_s"] for r in adaptive],
                 [max(r["max_compression"], 1e-6) for r in adaptive], "s-", label="max")
    ax[2].loglog([r["sound_speed_m_s"] for r in adaptive],
                 [r["hydrostatic_gH_c2"] for r in adaptive], "k:", label="g H / c^2")
    ax[2].set_xlabel("sound speed c [m/s] (stiffness c^2)")
    ax[2].set_ylabel("(rho - rho0) / rho0")
    ax[2].set_title("compression of a resting column")
    ax[2].legend(fontsize=7)
    files.append(save_figure(fig, out / "accuracy.png"))
    return stamp(out, "accuracy", files, quick)


if __name__ == "__main__":
    cli(run, __doc__)
