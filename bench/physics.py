"""Physical plausibility (issue 5): the burner's flame height against Heskestad's correlation
L = 0.235 Q^(2/5) - 1.02 D (m, kW) over a range of heat release Q, its puffing frequency against
f = 1.5 / sqrt(D) Hz, and the candle's height, peak temperature and Q against a real candle
(REFERENCE_DATA.md). Q is the model's own: sum over flame particles of m c_p k_pt S.

Q is varied through the fuel load of the burner's surface (F of the burning solid) and the
burner size; D is the diameter of the circle of the burner's area.

Run: python bench/physics.py [--quick]   (or: flame-sim bench physics)
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import save_figure, cli, pyplot, write_csv  # noqa: E402
from flame_sim.engine.config import parse_scene, scene_path  # noqa: E402
from flame_sim.engine.simulation import Simulation  # noqa: E402


def heskestad(q_kw, d):
    return 0.235 * q_kw ** 0.4 - 1.02 * d


def series(sim: Simulation, settle_s, duration_s, rate_hz):
    sim.advance(settle_s)
    t, height, q, peak = [], [], [], []
    while sim.time < duration_s - 1e-9:
        sim.advance(min(1.0 / rate_hz, duration_s - sim.time))
        st = sim.statistics()
        t.append(sim.time)
        height.append(st["flame_height_m"])
        q.append(st["heat_release_w"])
        _, T, _ = sim.flame_particles()
        peak.append(float(T.max()) if len(T) else 0.0)
    return np.array(t), np.array(height), np.array(q), np.array(peak)


def dominant_frequency(t, y, f_lo=0.5):
    """Peak of the power spectrum of y above f_lo (Hann window, mean removed)."""
    if len(y) < 8:
        return float("nan")
    dt = t[1] - t[0]
    y = (y - y.mean()) * np.hanning(len(y))
    spec = np.abs(np.fft.rfft(y)) ** 2
    f = np.fft.rfftfreq(len(y), dt)
    ok = f >= f_lo
    return float(f[ok][np.argmax(spec[ok])]) if ok.any() else float("nan")


def burner_scene(fuel, side):
    data = yaml.safe_load(scene_path("burner").read_text())
    for s in data["solids"]:
        if s["name"] == "burner":
            s["fuel"] = fuel
            s["size"] = [side, side, s["size"][2]]
    data["parameters"]["max_particles"] = 60000
    return parse_scene(data, "burner variant")


def run(out: Path, quick: bool = False):
    out = Path(out)
    rows = []
    settle, duration, rate = (0.05, 0.3, 30.0) if quick else (2.0, 6.0, 60.0)
    variants = [(1.0, 0.10)] if quick else [(0.25, 0.10), (0.5, 0.10), (1.0, 0.10),
                                            (2.0, 0.10), (4.0, 0.10), (1.0, 0.20)]
    traces = {}
    for fuel, side in variants:
        sim = Simulation(burner_scene(fuel, side))
        t, h, q, peak = series(sim, settle, duration, rate)
        d = 2.0 * math.sqrt(side * side / math.pi)
        q_kw = float(q.mean()) / 1e3
        f_puff = dominant_frequency(t, h)
        rows.append({"case": "burner", "burner_fuel": fuel, "side_m": side, "D_m": d,
                     "Q_kw": q_kw, "height_m": float(h.mean()), "height_std_m": float(h.std()),
                     "heskestad_m": heskestad(q_kw, d) if q_kw > 0 else float("nan"),
                     "puff_hz": f_puff, "cetegen_ahmed_hz": 1.5 / math.sqrt(d),
                     "peak_T_k": float(peak.mean()), "particles": sim.n,
                     "finite": sim.statistics()["finite"]})
        traces[(fuel, side)] = (t, h)
        print(rows[-1], flush=True)
    csettle, cdur = (0.05, 0.3) if quick else (1.0, 4.0)
    sim = Simulation(parse_scene(yaml.safe_load(scene_path("candle").read_text()), "candle"))
    t, h, q, peak = series(sim, csettle, cdur, rate)
    rows.append({"case": "candle", "D_m": 0.006, "Q_kw": float(q.mean()) / 1e3,
                 "height_m": float(h.mean()), "height_std_m": float(h.std()),
                 "peak_T_k": float(peak.mean()), "peak_T_max_k": float(peak.max()),
                 "reference": "real candle: flame a few cm (36-89 mm smoke-point lengths), "
                              "peak about 1670 K, Q 50-80 W",
                 "puff_hz": dominant_frequency(t, h), "particles": sim.n,
                 "finite": sim.statistics()["finite"]})
    print(rows[-1], flush=True)
    files = [write_csv(out / "physics.csv", rows)]

    plt = pyplot()
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.3))
    b = [r for r in rows if r["case"] == "burner"]
    for side, mk in ((0.10, "o"), (0.20, "s")):
        r = [x for x in b if x["side_m"] == side]
        if not r:
            continue
        d = r[0]["D_m"]
        ax[0].errorbar([x["Q_kw"] for x in r], [x["height_m"] for x in r],
                       yerr=[x["height_std_m"] for x in r], fmt=mk, label=f"model, D {d:.3f} m")
        qs = np.logspace(np.log10(max(min(x["Q_kw"] for x in b) * 0.5, 1e-3)),
                         np.log10(max(x["Q_kw"] for x in b) * 2.0), 50)
        ax[0].plot(qs, heskestad(qs, d), "--", label=f"Heskestad, D {d:.3f} m")
    ax[0].set_xscale("log")
    ax[0].set_xlabel("Q [kW] (model)")
    ax[0].set_ylabel("flame height [m]")
    ax[0].set_title("burner: height vs Heskestad")
    ax[0].legend(fontsize=7)
    ax[1].plot([x["D_m"] for x in b], [x["puff_hz"] for x in b], "o", label="model")
    ds = np.linspace(0.08, 0.3, 30)
    ax[1].plot(ds, 1.5 / np.sqrt(ds), "k--", label="1.5 / sqrt(D)")
    ax[1].set_xlabel("D [m]")
    ax[1].set_ylabel("puffing frequency [Hz]")
    ax[1].set_title("flicker of the flame height")
    ax[1].legend(fontsize=7)
    for (fuel, side), (t, h) in traces.items():
        ax[2].plot(t, h, lw=0.8, label=f"fuel {fuel:g}, side {side:g} m")
    ax[2].set_xlabel("t [s]")
    ax[2].set_ylabel("flame height [m]")
    ax[2].set_title("burner flame height traces")
    ax[2].legend(fontsize=7)
    files.append(save_figure(fig, out / "physics.png"))
    return files


if __name__ == "__main__":
    cli(run, __doc__)
