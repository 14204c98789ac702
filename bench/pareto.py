"""Speed against accuracy, methods side by side (issue 12): per scene family, each method of
METHODS runs at each spacing of the family's ladder (its finest grid left to the convergence
study); cost is wall seconds per simulated second of the sampled window (compiled loop, one
core), error the mean over Q, visible height and visible width of |value - extrapolated| /
|extrapolated|, the extrapolated value being the convergence study's Richardson value of the
method's own flame model (bench/convergence.py; read from its results when they were made on
this engine, run here otherwise): the paper model's methods against the paper model's
converged flame, the physical model's against its own. One chart per family: a curve per method
across resolutions, real time (cost 1) marked, the default highlighted, the Pareto front of all
points drawn.

Full run: about 20-30 minutes on one core (15 methods x 3 spacings x 3 families, plus the
convergence ladders if their results are not current; --family splits it); --quick: the candle
at 3 and 2.6 mm, three methods, a short window (seconds after compilation).

Run: python bench/pareto.py [--quick] [--family burner]   (or: flame-sim bench pareto)
"""
from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import cli, pyplot, save_figure, write_csv  # noqa: E402
import convergence  # noqa: E402
from observe import FAMILIES, QUICK_FAMILY, run_window, unknown_parameters  # noqa: E402
from provenance import stamp  # noqa: E402
from flame_sim.engine.config import load_scene  # noqa: E402
import stats  # noqa: E402


class Scaled:
    """An override relative to the family's own value (the burner's c is not the candle's)."""

    def __init__(self, factor):
        self.factor = factor

    def __call__(self, value):
        return value * self.factor

    def __repr__(self):
        return f"x{self.factor:g} of the scene's value"


# A method is a name and the ModelParameters overrides that make it; adding one is one line.
# A method whose keys the current engine does not know is skipped with a note ('model' is the
# lead's coming paper/physical switch).
METHODS = {
    "default": {},
    "paper model": {"model": "paper"},
    "physical model": {"model": "physical"},
    "physical, sound speed x0.5": {"model": "physical", "sound_speed_m_s": Scaled(0.5)},
    # the step before b01f092 bound at about this (the acoustic limit on every step)
    "physical, dt <= 0.4 ms": {"model": "physical", "max_dt_s": 0.0004},
    # the cadence before the resampling period (so a shorter step resampled more often)
    "physical, resampling every 5 steps": {"model": "physical", "resample_period_s": 0.0},
    # additions that compress nothing, and the resampling cadence that long steps need
    "physical, additions on the air lattice": {"model": "physical",
                                               "additions_on_lattice": True,
                                               "resample_travel_h": 1.0},
    "brookshaw Laplacian": {"laplacian": "brookshaw"},
    "no pressure clamp": {"clamp_negative_pressure": False},
    "sound speed x0.5": {"sound_speed_m_s": Scaled(0.5)},
    "sound speed x2": {"sound_speed_m_s": Scaled(2.0)},
    "float32": {"precision": "float32"},
    "cfl 0.3": {"cfl_number": 0.3},
    "cfl 0.8": {"cfl_number": 0.8},
    "dt_safety 2": {"dt_safety": 2.0},
    "resample every 10 steps": {"resample_interval_steps": 10},
}
QUICK_METHODS = ("default", "cfl 0.8", "paper model")
OBSERVABLES = convergence.OBSERVABLES
MARKERS = "osD^v<>"


def family_ladder(family, quick, model="paper"):
    """Every grid of the model's ladder but the convergence study's finest (the costliest;
    the reference is its extrapolation)."""
    ladder = sorted(family.ladder_for(model), reverse=True)
    return ladder[:2] if quick else ladder[:-1]


def method_model(family, over):
    """The flame model a method runs: its own 'model' override, else the scene's."""
    return over.get("model", load_scene(family.scene).parameters.model)


def reference(out, name, family, quick, model="paper"):
    """({observable: reference value}, {observable: 'richardson' or 'finest grid'}, source)
    of `model`: each model's error is against its own converged value (the two models are
    different physics; the error is the numerical one)."""
    ref = convergence.load_reference(out, name, quick, method=model)
    if ref is not None:
        print(f"[pareto] {name} ({model}): reference from {out}/{convergence.REFERENCE_FILE}",
              flush=True)
        return ref[0], ref[1], "convergence results"
    print(f"[pareto] {name} ({model}): no current convergence results; running its ladder",
          flush=True)
    _, refs, _, _, _ = convergence.study_family(family, {"model": model}, label=model)
    return ({r["observable"]: r["f_ext"] for r in refs},
            {r["observable"]: r["reference"] for r in refs}, "convergence ladder run here")


def resolve(family, over):
    """Overrides with every Scaled value applied to the family's scene value."""
    base = load_scene(family.scene).parameters
    return {k: (v(getattr(base, k)) if isinstance(v, Scaled) else v) for k, v in over.items()}


def measure(family, method, over, d, ref):
    r = run_window(family, {**resolve(family, over), "particle_spacing_m": d})
    s = r["series"]
    row = {"family": family.scene, "method": method, "spacing_m": d,
           "cost_wall_per_sim_s": r["cost_wall_per_sim_s"], "mean_dt_s": r["mean_dt_s"],
           "finite": r["finite"], "budget_hits": r["budget_hits"],
           "mean_flame_particles": float(np.mean(s["flame_particles"]))}
    errs, ses = [], []
    for key in OBSERVABLES:
        mean, se, _ = stats.block_bootstrap(s[key])
        e = stats.relative_error(float(mean), ref[key])
        row[key] = float(mean)
        row[f"{key}_se"] = float(se)
        row[f"err_{key}"] = e
        errs.append(e)
        ses.append(float(se) / abs(ref[key]) if ref[key] else float("nan"))
    row["error"] = float(np.mean(errs))
    # sampling error of the mean error (the reference's own uncertainty is not included: it
    # is in convergence_reference.csv)
    row["error_se"] = float(np.sqrt(np.sum(np.square(ses)))) / len(ses)
    return row


def run(out: Path, quick: bool = False, families=None):
    out = Path(out)
    chosen = {"candle": QUICK_FAMILY} if quick else {
        k: v for k, v in FAMILIES.items() if families is None or k in families}
    methods = {k: METHODS[k] for k in QUICK_METHODS} if quick else METHODS
    rows, skipped, ref_source = [], [], {}
    for name, fam in chosen.items():
        refs = {}
        for method, over in methods.items():
            unknown = unknown_parameters(over)
            base = load_scene(fam.scene).parameters
            if method != "default" and not unknown and all(
                    getattr(base, k) == v for k, v in resolve(fam, over).items()):
                print(f"[pareto] {name}: {method!r} is the scene's default; not run twice",
                      flush=True)
                continue
            if unknown:
                if name == next(iter(chosen)):
                    print(f"[pareto] skipped {method!r}: the engine has no parameter "
                          f"{', '.join(unknown)}", flush=True)
                    skipped.append({"method": method, "unknown": unknown})
                continue
            model = method_model(fam, over)
            if model not in refs:
                refs[model] = reference(out, name, fam, quick, model)
                ref_source[f"{name} ({model})"] = {"source": refs[model][2],
                                                   "kinds": refs[model][1]}
            ref = refs[model][0]
            for d in family_ladder(fam, quick, model):
                rows.append(measure(fam, method, over, d, ref))
                rows[-1]["model"] = model
                print(f"[pareto] {name} {method} {d * 1e3:.3g} mm: cost "
                      f"{rows[-1]['cost_wall_per_sim_s']:.3g}, error {rows[-1]['error']:.3g}",
                      flush=True)
        for model, (ref, kinds, _) in refs.items():
            for key in OBSERVABLES:
                rows.append({"family": name, "method": f"reference ({kinds[key]})",
                             "model": model, "spacing_m": 0.0, key: ref[key]})
    front_rows = [r for r in rows if "error" in r]
    mask = np.zeros(len(front_rows), bool)
    for name in chosen:
        idx = [i for i, r in enumerate(front_rows) if r["family"] == name]
        m = stats.pareto_mask([front_rows[i]["cost_wall_per_sim_s"] for i in idx],
                              [front_rows[i]["error"] for i in idx])
        mask[idx] = m
    for r, on in zip(front_rows, mask):
        r["pareto_front"] = bool(on)
    files = [write_csv(out / "pareto.csv", rows)]
    for name in chosen:
        files.append(plot_family(name, [r for r in front_rows if r["family"] == name],
                                 out / f"pareto_{name}.png", quick))
    settings = {"families": {k: dataclasses.asdict(v) for k, v in chosen.items()},
                "methods": methods, "skipped": skipped, "reference": ref_source,
                "error": "mean of |x - x_ext| / |x_ext| over " + ", ".join(OBSERVABLES)}
    return stamp(out, "pareto", files, quick, settings,
                 scenes=[f.scene for f in chosen.values()])


def plot_family(name, rows, path, quick):
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 5.5))
    methods = list(dict.fromkeys(r["method"] for r in rows))
    for k, method in enumerate(methods):
        r = sorted((x for x in rows if x["method"] == method), key=lambda x: -x["spacing_m"])
        c = [x["cost_wall_per_sim_s"] for x in r]
        e = [x["error"] for x in r]
        default = method == "default"
        # 13 methods: 20 colours and a marker per method, so no two share a look
        ax.errorbar(c, e, yerr=[x.get("error_se", 0.0) for x in r], fmt=f"{MARKERS[k % 7]}-",
                    capsize=2, color="k" if default else plt.cm.tab20(k % 20),
                    lw=2.5 if default else 1, ms=8 if default else 5, label=method,
                    zorder=3 if default else 2)
        for x in r:
            ax.annotate(f"{x['spacing_m'] * 1e3:.3g}", (x["cost_wall_per_sim_s"], x["error"]),
                        fontsize=6, xytext=(3, 3), textcoords="offset points")
    front = sorted((x for x in rows if x["pareto_front"]), key=lambda x: x["cost_wall_per_sim_s"])
    if front:
        ax.step([x["cost_wall_per_sim_s"] for x in front], [x["error"] for x in front],
                where="post", color="C3", lw=3, alpha=0.35, label="Pareto front", zorder=1)
    ax.axvline(1.0, color="k", ls=":", lw=1, label="real time (RTF 1)")
    ax.set_xscale("log")
    if all(x["error"] > 0 for x in rows):
        ax.set_yscale("log")
    ax.set_xlabel("wall s per simulated s (one core)")
    ax.set_ylabel("mean relative error vs extrapolated (Q, height, width; 1 s.e.)")
    ax.set_title(f"{name}: methods across resolutions (labels: spacing in mm)")
    ax.legend(fontsize=7)
    return save_figure(fig, path, quick=quick)


if __name__ == "__main__":
    cli(run, __doc__, families=tuple(FAMILIES))
