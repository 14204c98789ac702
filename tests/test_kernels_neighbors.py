"""Kernel normalisation and symmetry; the hashed neighbour search against brute force."""
import math

import numpy as np
import pytest

from flame_sim.engine.kernels import kernel_coefficients
from flame_sim.engine.neighbors import brute_force_neighbors
from engine_helpers import neighbor_lists


def _radial_integral(f, h, samples=200_000):
    r = (np.arange(samples) + 0.5) * h / samples
    return float((f(r) * 4 * math.pi * r * r).sum() * h / samples)


def test_poly6_integrates_to_one():
    h = 0.007
    c = kernel_coefficients(h)
    assert _radial_integral(lambda r: c[0] * (h * h - r * r) ** 3, h) == pytest.approx(1, 1e-6)


@pytest.mark.parametrize("which", ["viscosity", "brookshaw"])
def test_laplacian_weights_are_exact_for_quadratics(which):
    # sum_j V_j (A_j - A_i) w_ij -> lapl A needs  integral r^2 w dV = 6 (MODEL.md, section 2)
    h = 0.01
    c = kernel_coefficients(h)
    if which == "viscosity":
        w = lambda r: c[3] * (h - r)  # noqa: E731
    else:
        w = lambda r: -2 * c[1] * (h * h - r * r) ** 2 * r * r / (r * r + 0.01 * h * h)  # noqa: E731,E501
    value = _radial_integral(lambda r: r * r * w(r), h)
    # Brookshaw's 0.01 h^2 regulariser costs it about 4 %
    assert value == pytest.approx(6.0, rel=0.05 if which == "brookshaw" else 1e-6)


def test_spiky_gradient_is_antisymmetric():
    h = 0.01
    c = kernel_coefficients(h)
    r = np.array([0.003, -0.002, 0.004])
    d = np.linalg.norm(r)
    g_ij = c[2] * (h - d) ** 2 / d * r
    g_ji = c[2] * (h - d) ** 2 / d * (-r)
    np.testing.assert_allclose(g_ij, -g_ji)
    assert np.dot(g_ij, r) < 0  # points from i toward j: repulsion comes with the minus sign


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_neighbor_search_equals_brute_force(seed):
    rng = np.random.default_rng(seed)
    h = 0.01
    # three clusters, one of them 10 km away and one at negative coordinates: no domain
    a = rng.uniform(-0.03, 0.03, (400, 3))
    b = rng.uniform(-0.02, 0.02, (300, 3)) + np.array([1e4, -3e3, 250.0])
    c = rng.uniform(0.0, 0.002, (50, 3)) - 7.5  # dense: many neighbours each
    x = np.concatenate([a, b, c])
    order, xs, nbr, count = neighbor_lists(x, h, width=512)
    expected = brute_force_neighbors(xs, h)
    assert count.max() <= 512
    for i in range(len(xs)):
        got = np.sort(nbr[i, :count[i]])
        np.testing.assert_array_equal(got, expected[i])
    assert sorted(order.tolist()) == list(range(len(x)))  # a permutation


def test_neighbor_count_reports_overflow_beyond_width():
    x = np.zeros((40, 3))
    _, _, nbr, count = neighbor_lists(x, 0.01, width=8)
    assert np.all(count == 40)  # true count, so the caller knows to widen
