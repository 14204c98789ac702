"""Statistics of the studies: error bars of time averages, grid convergence, masks, spectra.

numpy only; each function has a unit test on synthetic data with a known answer
(tests/test_bench_stats.py).
"""
from __future__ import annotations

import math

import numpy as np


# ----------------------------------------------------------------- time averages
def block_length(series) -> int:
    """A block for the moving-block bootstrap: five correlation times of the series (the lag
    where its autocorrelation first falls below 1/e), at least 1, at most a fifth of it.
    Blocks much longer than the correlation time keep the bootstrap's variance unbiased
    (Kunsch 1989; Politis and White 2004 choose it adaptively, this is the simple rule)."""
    y = np.asarray(series, float)
    if y.ndim > 1:  # a vector per sample: the correlation time of its mean over components
        y = y.reshape(len(y), -1).mean(axis=1)
    n = len(y)
    if n < 4:
        return 1
    y = y - y.mean()
    var = float(np.dot(y, y))
    if var <= 0.0:
        return 1
    tau = n
    for lag in range(1, n // 2):
        if float(np.dot(y[:-lag], y[lag:])) / var < math.exp(-1.0):
            tau = lag
            break
    return int(max(1, min(5 * tau, n // 5)))


def block_bootstrap(series, block: int | None = None, n_boot: int = 400, seed: int = 0):
    """Mean of a time series (axis 0; later axes are kept: a profile or an image per sample)
    and its standard error by the moving-block bootstrap (Kunsch 1989): the series is rebuilt
    from randomly placed blocks of `block` consecutive samples, so correlation within a block
    is kept. Returns (mean, standard error, block)."""
    y = np.asarray(series, float)
    n = len(y)
    if n == 0:
        raise ValueError("block_bootstrap: empty series")
    mean = y.mean(axis=0)
    if n < 2:
        return mean, np.full_like(mean, np.nan), 1
    b = block_length(y) if block is None else int(max(1, min(block, n)))
    k = int(math.ceil(n / b))
    rng = np.random.default_rng(seed)
    # prefix sums give every block's sum at once: a replicate's mean is a sum of k block sums
    csum = np.concatenate([np.zeros((1,) + y.shape[1:]), np.cumsum(y, axis=0)])
    block_sum = csum[b:] - csum[:-b]  # n - b + 1 blocks
    starts = rng.integers(0, n - b + 1, size=(n_boot, k))
    means = block_sum[starts].sum(axis=1) / (k * b)
    return mean, means.std(axis=0, ddof=1), b


# ----------------------------------------------------------------- grid convergence
def observed_order(h, err):
    """Least-squares slope of log(err) against log(h) (errors against a known answer)."""
    h = np.asarray(h, float)
    err = np.asarray(err, float)
    ok = (err > 0) & np.isfinite(err)
    if ok.sum() < 2:
        return float("nan")
    return float(np.polyfit(np.log(h[ok]), np.log(err[ok]), 1)[0])


def observed_order_three(f1, f2, f3, r21, r32, max_iter=200):
    """Observed order p from three grids, h1 < h2 < h3 with r21 = h2/h1, r32 = h3/h2 (Celik et
    al. 2008, 'Procedure for estimation and reporting of uncertainty due to discretization in
    CFD applications', J. Fluids Eng. 130, eq. 3-4: fixed-point iteration for unequal ratios).
    Returns (p, kind): kind 'monotone', 'oscillatory', 'divergent' or 'exact' (no change);
    p is nan when it cannot be determined."""
    e21 = f2 - f1
    e32 = f3 - f2
    if e21 == 0.0 and e32 == 0.0:
        return float("nan"), "exact"
    if e21 == 0.0 or e32 == 0.0:
        return float("nan"), "divergent"
    ratio = e21 / e32
    kind = "oscillatory" if ratio < 0 else ("monotone" if ratio < 1 else "divergent")
    s = 1.0 if e32 / e21 > 0 else -1.0
    a = math.log(abs(e32 / e21))
    p = a / math.log(r21)
    for _ in range(max_iter):
        num = r21 ** p - s
        den = r32 ** p - s
        if num <= 0 or den <= 0:
            return float("nan"), kind
        p_new = abs(a + math.log(num / den)) / math.log(r21)
        if abs(p_new - p) < 1e-10:
            p = p_new
            break
        p = p_new
    return float(p), kind


def richardson(f1, f2, r21, p):
    """Richardson extrapolation of the finest value f1 with the next coarser f2."""
    rp = r21 ** p
    return (rp * f1 - f2) / (rp - 1.0)


def gci_fine(f1, f2, r21, p, safety=1.25):
    """Roache's grid-convergence index of the fine grid: safety |(f1 - f2)/f1| / (r21^p - 1),
    a relative error band (safety factor 1.25 for three-grid studies, Roache 1998)."""
    if f1 == 0:
        return float("nan")
    return safety * abs((f1 - f2) / f1) / (r21 ** p - 1.0)


def grid_convergence(h, f, safety=1.25, se=None, p_bounds=None) -> dict:
    """Observed order, extrapolated value and GCI from the three finest of the grids h (any
    order, any ratios) with values f. Returns p (observed), p_used, f_ext, gci_fine (a
    relative error band of the finest grid), asymptotic_ratio, kind and reference ('richardson'
    or 'finest grid'):

    - monotone: Richardson with p_used = p clipped to p_bounds (Roache 1998 advises no
      extrapolation beyond the formal order), GCI with the safety factor;
    - oscillatory: no extrapolation; the band is half the range of the three values
      (Stern et al. 2001, J. Fluids Eng. 123, for oscillatory convergence);
    - divergent, too few grids or no order: the finest value, no band.
    se: standard errors of f. A grid difference under two combined standard errors is not
    resolved: 'converged within noise' when it is the fine pair (f_ext = f1, band = 2 se),
    'pre-asymptotic (coarse pair within noise)' when only the coarse pair is, 'within noise'
    when both are; none of them is extrapolated."""
    h = np.asarray(h, float)
    f = np.asarray(f, float)
    order = np.argsort(h)
    h, f = h[order], f[order]
    out = {"p": float("nan"), "p_used": float("nan"), "kind": "too few grids",
           "f_ext": float(f[0]) if len(f) else float("nan"), "gci_fine": float("nan"),
           "asymptotic_ratio": float("nan"), "reference": "finest grid"}
    if len(h) < 3 or not np.all(np.isfinite(f[:3])):
        return out
    f1, f2, f3 = f[:3]
    r21, r32 = h[1] / h[0], h[2] / h[1]
    p, kind = observed_order_three(f1, f2, f3, r21, r32)
    out.update(kind=kind, p=p)
    if se is not None:
        e = np.nan_to_num(np.asarray(se, float)[order][:3])
        fine_noise = abs(f2 - f1) < 2 * math.hypot(e[0], e[1])
        coarse_noise = abs(f3 - f2) < 2 * math.hypot(e[1], e[2])
        if fine_noise or coarse_noise:
            if fine_noise and coarse_noise:
                out["kind"] = "within noise"
            elif fine_noise:
                out["kind"] = "converged within noise"
            else:
                out["kind"] = "pre-asymptotic (coarse pair within noise)"
            if fine_noise and f1 != 0:
                out["gci_fine"] = 2 * math.hypot(e[0], e[1]) / abs(f1)
            return out
    if kind == "exact":
        out.update(p=float("nan"), gci_fine=0.0)
        return out
    if kind == "oscillatory":
        if f1 != 0:
            out["gci_fine"] = 0.5 * (max(f1, f2, f3) - min(f1, f2, f3)) / abs(f1)
        return out
    if not np.isfinite(p) or p <= 0 or kind != "monotone":
        return out
    if p_bounds is not None:
        p = float(np.clip(p, *p_bounds))
    out["p_used"] = p
    out["reference"] = "richardson"
    out["f_ext"] = float(richardson(f1, f2, r21, p))
    out["gci_fine"] = gci_fine(f1, f2, r21, p, safety)
    # near 1 when the three grids are in the asymptotic range (Roache 1998; absolute error
    # bands, so the check does not depend on how far f itself moves)
    band_32 = abs(f3 - f2) / (r32 ** p - 1.0)
    band_21 = abs(f2 - f1) / (r21 ** p - 1.0)
    if band_21 > 0:
        out["asymptotic_ratio"] = band_32 / (r21 ** p * band_21)
    return out


def relative_error(value, reference):
    if reference == 0 or not np.isfinite(reference):
        return float("nan")
    return abs(value - reference) / abs(reference)


# ----------------------------------------------------------------- masks and fronts
def visible_mask(image, fraction=0.9):
    """The smallest set of pixels that holds `fraction` of an image's total emission: a mask
    set by a share of the light, not by the brightest pixel."""
    img = np.asarray(image, float)
    total = img.sum()
    if total <= 0:
        return np.zeros(img.shape, bool)
    flat = np.sort(img.ravel())[::-1]
    cum = np.cumsum(flat)
    k = int(np.searchsorted(cum, fraction * total))
    threshold = flat[min(k, len(flat) - 1)]
    return img >= threshold


def iou(a, b) -> float:
    """Intersection over union of two boolean masks (1 for two empty masks)."""
    a = np.asarray(a, bool)
    b = np.asarray(b, bool)
    union = np.logical_or(a, b).sum()
    if union == 0:
        return 1.0
    return float(np.logical_and(a, b).sum() / union)


def pareto_mask(cost, error):
    """True where no other point is at least as cheap and at least as accurate (and better in
    one of them); nan points are never on the front."""
    cost = np.asarray(cost, float)
    error = np.asarray(error, float)
    ok = np.isfinite(cost) & np.isfinite(error)
    keep = ok.copy()
    for i in np.flatnonzero(ok):
        better = ok & (cost <= cost[i]) & (error <= error[i]) & (
            (cost < cost[i]) | (error < error[i]))
        keep[i] = not better.any()
    return keep


# ----------------------------------------------------------------- spectra
def welch_spectrum(t, y, segments=4):
    """Power spectrum of a uniformly sampled series: Welch's method, Hann windows, half
    overlap, mean removed per segment. Returns (frequencies, power)."""
    y = np.asarray(y, float)
    t = np.asarray(t, float)
    n = len(y)
    dt = float(t[1] - t[0])
    seg = max(8, int(2 * n / (segments + 1)))
    seg = min(seg, n)
    step = max(1, seg // 2)
    win = np.hanning(seg)
    spectra = []
    for start in range(0, n - seg + 1, step):
        piece = y[start:start + seg]
        piece = (piece - piece.mean()) * win
        spectra.append(np.abs(np.fft.rfft(piece)) ** 2)
    return np.fft.rfftfreq(seg, dt), np.mean(spectra, axis=0)


PROMINENCE_THRESHOLD = 5.0


def dominant_peak(t, y, f_lo, f_hi, segments=4, threshold=PROMINENCE_THRESHOLD) -> dict:
    """The strongest spectral peak in [f_lo, f_hi] and a prominence test: its power over the
    median power of the band from f/2 to 2f (the peak's own bin and its neighbours left out).
    For noise without a periodic mode that ratio is about ln(bins)/ln(2) at worst for one
    segment and closer to 1 when segments are averaged; a stated threshold (5 by default)
    separates a puffing mode from noise. Returns {'f_hz', 'prominence', 'significant'}."""
    f, power = welch_spectrum(t, y, segments)
    band = (f >= f_lo) & (f <= f_hi)
    res = {"f_hz": float("nan"), "prominence": float("nan"), "significant": False}
    if len(y) < 16 or not band.any():
        return res
    idx = np.flatnonzero(band)
    k = int(idx[np.argmax(power[idx])])
    fk = f[k]
    around = (f >= fk / 2) & (f <= 2 * fk)
    around[max(0, k - 1):k + 2] = False
    if not around.any():
        return res
    med = float(np.median(power[around]))
    prom = float(power[k] / med) if med > 0 else float("inf")
    return {"f_hz": float(fk), "prominence": prom, "significant": bool(prom > threshold)}
