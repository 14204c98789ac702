"""Accuracy as grid convergence (issue 12): each scene family on a ladder of particle spacings
(candle and merge 3, 2, 1.5, 1.2 mm; burner 15, 12, 10, 8 mm), time-averaged over a window
after a spin-up, with moving-block-bootstrap standard errors.

Observables (bench/observe.py): heat release Q; visible height (95th percentile of the flame
particles' z above the top of the source) and width (5-95 % span, mean of x and y); the
centreline profiles T(z) and w(z) (ambient-filled SPH interpolation); the time-averaged
emission image (T^4 per particle volume, projected on x-z) and its visible mask (the pixels
holding 90 % of the light). From the three finest grids: observed order, Richardson
extrapolation and Roache's grid-convergence index (safety factor 1.25); every coarser grid's
error is stated against the extrapolated value. Profiles and masks are compared with the
finest grid (intersection over union of the masks).

Full run: about 5 minutes on one core (the merge at 1.2 mm alone about 100 s); --quick: the
candle at 3, 2.6, 2.2 mm over 0.2 s (seconds after compilation).

Run: python bench/convergence.py [--quick] [--family candle]  (or: flame-sim bench convergence)
"""
from __future__ import annotations

import csv
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import cli, pyplot, save_figure, write_csv  # noqa: E402
from observe import FAMILIES, QUICK_FAMILY, VISIBLE_FRACTION, Family, run_window  # noqa: E402
from provenance import engine_commit, stamp  # noqa: E402
import stats  # noqa: E402

OBSERVABLES = ("heat_release_w", "height_m", "width_m")
# Orders used to extrapolate: the observed one clipped to [0.5, 2]; SPH with these kernels is at
# best second order, and below 0.5 Richardson's correction grows without bound.
P_BOUNDS = (0.5, 2.0)
REFERENCE_FILE = "convergence_reference.csv"


def _extrapolation_se(h, means, ses, draws=300, seed=1):
    """Sampling error of the extrapolated value: the three-grid procedure repeated on grid
    values drawn from their bootstrap error bars (draws without an order are skipped), as the
    half-width of the central 68 % (robust to the rare draw that extrapolates wildly)."""
    rng = np.random.default_rng(seed)
    vals = []
    for _ in range(draws):
        f = np.asarray(means) + rng.normal(0.0, 1.0, len(means)) * np.nan_to_num(ses)
        g = stats.grid_convergence(h, f, p_bounds=P_BOUNDS)
        if np.isfinite(g["p"]):
            vals.append(g["f_ext"])
    if len(vals) <= 10:
        return float("nan")
    lo, hi = np.percentile(vals, [16, 84])
    return float(0.5 * (hi - lo))


def study_family(family: Family, overrides: dict | None = None, label: str = "default"):
    """The ladder of one family. Returns (scalar rows, reference rows, profile rows, mask rows,
    per-grid runs) — the runs hold the time-averaged profiles and images for the figure."""
    runs = []
    model = (overrides or {}).get("model", "paper")
    for d in sorted(family.ladder_for(model), reverse=True):
        r = run_window(family, {**(overrides or {}), "particle_spacing_m": d})
        r["spacing_m"] = d
        s = r["series"]
        r["mean"], r["se"], r["block"] = {}, {}, {}
        for key in OBSERVABLES + ("T_profile", "w_profile", "image"):
            m, e, b = stats.block_bootstrap(s[key], n_boot=200 if key == "image" else 400)
            r["mean"][key], r["se"][key], r["block"][key] = m, e, b
        print(f"[convergence] {family.scene} {d * 1e3:.3g} mm: "
              + ", ".join(f"{k} {r['mean'][k]:.4g}+-{r['se'][k]:.2g}" for k in OBSERVABLES)
              + f", cost {r['cost_wall_per_sim_s']:.3g} s/s", flush=True)
        runs.append(r)
    h = [r["spacing_m"] for r in runs]
    refs, rows = [], []
    for key in OBSERVABLES:
        means = [float(r["mean"][key]) for r in runs]
        ses = [float(r["se"][key]) for r in runs]
        g = stats.grid_convergence(h, means, se=ses, p_bounds=P_BOUNDS)
        ext_se = _extrapolation_se(h, means, ses) if np.isfinite(g["p_used"]) else float("nan")
        # with a fourth grid, the coarser triplet's order says whether the trend holds
        coarse = stats.grid_convergence(h[:-1], means[:-1], se=ses[:-1]) if len(h) > 3 else {}
        refs.append({"family": family.scene, "method": label, "observable": key,
                     "f_ext": g["f_ext"], "f_ext_se": ext_se, "observed_order": g["p"],
                     "order_used": g["p_used"],
                     "convergence": g["kind"], "reference": g["reference"],
                     "gci_fine": g["gci_fine"],
                     "asymptotic_ratio": g["asymptotic_ratio"],
                     "finest_spacing_m": min(h),
                     "observed_order_coarser_triplet": coarse.get("p", float("nan")),
                     "convergence_coarser_triplet": coarse.get("kind", "")})
        for r, m, e in zip(runs, means, ses):
            rows.append({"family": family.scene, "method": label, "spacing_m": r["spacing_m"],
                         "observable": key, "mean": m, "se": e, "block": r["block"][key],
                         "samples": len(r["series"][key]), "f_ext": g["f_ext"],
                         "reference": g["reference"],
                         "rel_error_vs_ext": stats.relative_error(m, g["f_ext"]),
                         "rel_error_se": e / abs(g["f_ext"]) if g["f_ext"] else float("nan"),
                         "cost_wall_per_sim_s": r["cost_wall_per_sim_s"],
                         "mean_dt_s": r["mean_dt_s"], "finite": r["finite"],
                         "budget_hits": r["budget_hits"]})
    finest = runs[-1]
    profiles, masks = [], []
    fine_mask = stats.visible_mask(finest["mean"]["image"], VISIBLE_FRACTION)
    for i, r in enumerate(runs):
        for k, z in enumerate(r["z_m"]):
            profiles.append({"family": family.scene, "method": label,
                             "spacing_m": r["spacing_m"], "z_m": z,
                             "T_k": r["mean"]["T_profile"][k], "T_se": r["se"]["T_profile"][k],
                             "w_m_s": r["mean"]["w_profile"][k],
                             "w_se": r["se"]["w_profile"][k]})
        mask = stats.visible_mask(r["mean"]["image"], VISIBLE_FRACTION)
        finer = stats.visible_mask(runs[i + 1]["mean"]["image"], VISIBLE_FRACTION) \
            if i + 1 < len(runs) else mask
        t_amb = r["params"].ambient_temperature_k
        masks.append({"family": family.scene, "method": label, "spacing_m": r["spacing_m"],
                      "visible_iou_vs_finest": stats.iou(mask, fine_mask),
                      "visible_iou_vs_next_finer": stats.iou(mask, finer),
                      "visible_area_m2": float(mask.sum()) * _pixel_area(r),
                      "T_profile_rel_l2_vs_finest": _rel_l2(r["mean"]["T_profile"] - t_amb,
                                                            finest["mean"]["T_profile"] - t_amb),
                      "w_profile_rel_l2_vs_finest": _rel_l2(r["mean"]["w_profile"],
                                                            finest["mean"]["w_profile"])})
    return rows, refs, profiles, masks, runs


def _pixel_area(run):
    return float((run["x_edges"][1] - run["x_edges"][0]) * (run["z_edges"][1] - run["z_edges"][0]))


def _rel_l2(a, ref):
    n = float(np.linalg.norm(ref))
    return float(np.linalg.norm(np.asarray(a) - np.asarray(ref)) / n) if n > 0 else float("nan")


def load_reference(results_dir, family: str, quick: bool, method: str = "paper"):
    """({observable: reference value}, {observable: its kind}) of a convergence run on the
    current engine (same quick mode), or None when there is none: callers then run the ladder
    themselves."""
    path = Path(results_dir) / REFERENCE_FILE
    meta_path = Path(results_dir) / "convergence.meta.json"
    if not path.exists() or not meta_path.exists():
        return None
    meta = json.loads(meta_path.read_text())
    now = engine_commit()
    if meta.get("engine_commit") != now["commit"] or meta.get("engine_dirty") or now["dirty"] \
            or bool(meta.get("quick")) != bool(quick):
        return None
    with open(path) as fh:
        rows = [r for r in csv.DictReader(fh) if r["family"] == family
                and r["method"] == method]
    if not rows:
        return None
    return ({r["observable"]: float(r["f_ext"]) for r in rows},
            {r["observable"]: r.get("reference", "") for r in rows})


def plot_family(runs, rows, refs, family: Family, path: Path, quick: bool,
                model: str = "paper"):
    plt = pyplot()
    fig, ax = plt.subplots(1, 4, figsize=(19, 4.4))
    for k, key in enumerate(OBSERVABLES):
        r = [x for x in rows if x["observable"] == key]
        ref = next(x for x in refs if x["observable"] == key)
        h = np.array([x["spacing_m"] for x in r]) * 1e3
        f = np.array([x["mean"] for x in r]) / ref["f_ext"]
        e = np.array([x["se"] for x in r]) / abs(ref["f_ext"])
        label = f"{key}: {ref['convergence']}"
        if np.isfinite(ref["order_used"]):
            label += f", p {ref['observed_order']:.2g} (used {ref['order_used']:.2g})"
        if np.isfinite(ref["gci_fine"]):
            label += f", band {100 * ref['gci_fine']:.2g} %"
        ax[0].errorbar(h, f, yerr=2 * e, fmt="o-", capsize=3, label=label)
        band = ref["f_ext_se"] / abs(ref["f_ext"]) if ref["f_ext"] else float("nan")
        if np.isfinite(band):
            ax[0].axhspan(1 - band, 1 + band, color=f"C{k}", alpha=0.1)
    ax[0].axhline(1.0, color="k", ls=":", lw=0.8,
                  label="reference: Richardson (monotone) or finest grid")
    ax[0].set_xlabel("particle spacing [mm]")
    ax[0].set_ylabel("time average / reference value (2 s.e. bars)")
    ax[0].set_title(f"{family.scene} ({model} model): convergence of the 3 finest grids")
    ax[0].legend(fontsize=6)
    for run in runs:
        lab = f"{run['spacing_m'] * 1e3:.3g} mm"
        z = run["z_m"] * 1e2
        ax[1].plot(run["mean"]["T_profile"], z, label=lab)
        ax[1].fill_betweenx(z, run["mean"]["T_profile"] - 2 * run["se"]["T_profile"],
                            run["mean"]["T_profile"] + 2 * run["se"]["T_profile"], alpha=0.2)
        ax[2].plot(run["mean"]["w_profile"], z, label=lab)
    ax[1].set_xlabel("centreline T [K]")
    ax[2].set_xlabel("centreline w [m/s]")
    for a in ax[1:3]:
        a.set_ylabel("z above the source [cm]")
        a.legend(fontsize=7)
    fine = runs[-1]
    ext = [fine["x_edges"][0] * 1e2, fine["x_edges"][-1] * 1e2,
           fine["z_edges"][0] * 1e2, fine["z_edges"][-1] * 1e2]
    ax[3].imshow(fine["mean"]["image"], origin="lower", extent=ext, cmap="inferno",
                 aspect="equal")
    for i, run in enumerate(runs):
        mask = stats.visible_mask(run["mean"]["image"], VISIBLE_FRACTION)
        ax[3].contour(mask.astype(float), levels=[0.5], extent=ext, colors=[f"C{i}"],
                      linewidths=1)
    ax[3].set_title("emission (finest) and visible masks (90 % of light)")
    ax[3].set_xlabel("x [cm]")
    ax[3].set_ylabel("z [cm]")
    return save_figure(fig, path, quick=quick)


MODELS = ("paper", "physical")


def run(out: Path, quick: bool = False, families=None):
    out = Path(out)
    chosen = {"candle": QUICK_FAMILY} if quick else {
        k: v for k, v in FAMILIES.items() if families is None or k in families}
    rows, refs, profiles, masks, files = [], [], [], [], []
    for name, fam in chosen.items():
        for model in MODELS:  # the two models side by side, each on its own ladder
            r, ref, prof, m, runs = study_family(fam, {"model": model}, label=model)
            rows += r
            refs += ref
            profiles += prof
            masks += m
            files.append(plot_family(runs, r, ref, fam, out / f"convergence_{name}_{model}.png",
                                     quick, model))
    files = [write_csv(out / "convergence.csv", rows),
             write_csv(out / REFERENCE_FILE, refs),
             write_csv(out / "convergence_profiles.csv", profiles),
             write_csv(out / "convergence_masks.csv", masks)] + files
    settings = {"families": {k: dataclasses.asdict(v) for k, v in chosen.items()},
                "models": MODELS,
                "observables": OBSERVABLES, "visible_fraction": VISIBLE_FRACTION,
                "gci_safety_factor": 1.25}
    scenes = [f.scene for f in chosen.values()]
    return stamp(out, "convergence", files, quick, settings, scenes=scenes)


if __name__ == "__main__":
    cli(run, __doc__, families=tuple(FAMILIES))
