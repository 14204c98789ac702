"""bench/stats.py on synthetic data whose answers are known in closed form."""
import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "bench"))
import stats  # noqa: E402


def ar1(phi, n, seed, sigma=1.0):
    rng = np.random.default_rng(seed)
    e = rng.normal(0.0, sigma, n)
    y = np.empty(n)
    y[0] = e[0] / math.sqrt(1 - phi * phi)
    for i in range(1, n):
        y[i] = phi * y[i - 1] + e[i]
    return y


def test_block_bootstrap_matches_the_ar1_standard_error_of_the_mean():
    # var(mean) of AR(1) -> sigma_y^2 / n (1 + phi)/(1 - phi) for n >> correlation time
    phi, n = 0.8, 8000
    exact = math.sqrt((1 / (1 - phi * phi)) / n * (1 + phi) / (1 - phi))
    ratios = []
    for seed in range(4):
        _, se, block = stats.block_bootstrap(ar1(phi, n, seed), seed=seed)
        assert block > 10  # five correlation times (1/e at lag 4-5)
        ratios.append(se / exact)
    assert 0.8 < np.mean(ratios) < 1.2, ratios
    # treating the samples as independent would understate the error three-fold
    naive = ar1(phi, n, 0).std() / math.sqrt(n)
    assert naive < 0.4 * exact


def test_block_bootstrap_of_independent_samples_and_of_profiles():
    rng = np.random.default_rng(3)
    y = rng.normal(5.0, 2.0, size=(4000, 3))
    mean, se, block = stats.block_bootstrap(y)
    assert mean.shape == (3,) and se.shape == (3,)
    assert block <= 5
    assert np.all(np.abs(mean - 5.0) < 4 * 2.0 / math.sqrt(4000))
    assert np.all(np.abs(se / (2.0 / math.sqrt(4000)) - 1) < 0.2)


def test_observed_order_extrapolation_and_gci_on_an_exact_power_law():
    # f(h) = 2 + 3 h^1.7 on unequal ratios: p, f_ext recovered exactly; GCI bounds the error
    h = np.array([1.2, 1.5, 2.0, 3.0])
    f = 2.0 + 3.0 * h ** 1.7
    res = stats.grid_convergence(h, f)
    assert res["kind"] == "monotone"
    assert res["p"] == pytest.approx(1.7, rel=1e-6)
    assert res["f_ext"] == pytest.approx(2.0, rel=1e-6)
    true_rel_err = abs(f[0] - 2.0) / f[0]
    assert res["gci_fine"] == pytest.approx(1.25 * true_rel_err, rel=1e-6)
    assert res["asymptotic_ratio"] == pytest.approx(1.0, rel=1e-6)
    # the grids can come in any order
    assert stats.grid_convergence(h[::-1], f[::-1])["p"] == pytest.approx(1.7, rel=1e-6)


def test_grid_convergence_names_oscillation_and_divergence():
    h = [1.0, 1.5, 2.25]
    osc = stats.grid_convergence(h, [1.0, 1.2, 0.7])
    assert osc["kind"] == "oscillatory" and osc["f_ext"] == 1.0  # not extrapolated
    assert osc["gci_fine"] == pytest.approx(0.25)  # half the range of 0.7..1.2, relative
    div = stats.grid_convergence(h, [1.0, 1.1, 1.15])  # changes grow toward the fine grid
    assert div["kind"] == "divergent"
    assert math.isnan(div["p"]) and div["f_ext"] == 1.0  # falls back to the finest value
    flat = stats.grid_convergence(h, [4.0, 4.0, 4.0])
    assert flat["kind"] == "exact" and flat["gci_fine"] == 0.0


def test_richardson_of_second_order_data():
    assert stats.richardson(1.0 + 0.25, 1.0 + 1.0, 2.0, 2.0) == pytest.approx(1.0)
    assert stats.gci_fine(1.25, 2.0, 2.0, 2.0) == pytest.approx(1.25 * 0.6 / 3.0)


def test_iou_and_visible_mask():
    a = np.zeros((10, 10), bool)
    b = np.zeros((10, 10), bool)
    a[:, :5] = True
    b[:, 2:7] = True
    assert stats.iou(a, b) == pytest.approx(30 / 70)
    assert stats.iou(a, a) == 1.0
    img = np.zeros((4, 4))
    img[0, 0], img[1, 1], img[2, 2] = 8.0, 1.5, 0.5
    m = stats.visible_mask(img, 0.9)  # 8 + 1.5 = 95 % of 10: two pixels, not the third
    assert m.sum() == 2 and m[0, 0] and m[1, 1]


def test_pareto_front():
    cost = [1, 2, 3, 1.5, float("nan")]
    err = [0.5, 0.2, 0.1, 0.6, 0.0]
    assert list(stats.pareto_mask(cost, err)) == [True, True, True, False, False]


def test_puffing_prominence_finds_a_mode_and_rejects_noise():
    t = np.arange(0, 8, 1 / 60)
    rng = np.random.default_rng(0)
    signal = 0.5 * np.sin(2 * math.pi * 4.2 * t) + rng.normal(0, 1.0, len(t))
    peak = stats.dominant_peak(t, signal, 1.0, 20.0)
    assert peak["significant"] and abs(peak["f_hz"] - 4.2) < 0.3
    false_alarms = sum(stats.dominant_peak(t, np.random.default_rng(s).normal(size=len(t)),
                                           1.0, 20.0)["significant"] for s in range(20))
    assert false_alarms <= 2


def test_grid_convergence_refuses_to_extrapolate_noise_and_bounds_the_order():
    h = [1.0, 1.5, 2.25]
    noisy = stats.grid_convergence(h, [1.00, 1.02, 1.05], se=[0.05, 0.05, 0.05])
    assert noisy["kind"] == "within noise" and noisy["f_ext"] == 1.0
    settled = stats.grid_convergence(h, [1.00, 1.01, 1.5], se=[0.02, 0.02, 0.02])
    assert settled["kind"] == "converged within noise"
    assert settled["gci_fine"] == pytest.approx(2 * math.hypot(0.02, 0.02))
    early = stats.grid_convergence(h, [1.5, 1.01, 1.00], se=[0.02, 0.02, 0.02])
    assert early["kind"].startswith("pre-asymptotic") and early["reference"] == "finest grid"
    steep = stats.grid_convergence(h, [1.0 + 0.01, 1.0 + 0.2, 1.0 + 3.0], p_bounds=(0.5, 2.0))
    assert steep["p"] > 2.0 and steep["p_used"] == 2.0
    assert steep["f_ext"] == pytest.approx(stats.richardson(1.01, 1.2, 1.5, 2.0))
