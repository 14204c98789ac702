"""bench/theory.py: the Fourier bounds against the eigenvalues of an explicit lattice patch."""
import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "bench"))
import theory  # noqa: E402
from flame_sim.engine.combustion import laplacian_weight  # noqa: E402
from flame_sim.engine.kernels import kernel_coefficients  # noqa: E402


def periodic_laplacian(kind, n=6, d=1.0, ratio=2.0):
    """The diffusion operator L_ij = V w_ij (i != j), L_ii = -sum_j V w_ij on an n^3 periodic
    lattice, built pair by pair (no Fourier transform)."""
    h = ratio * d
    c = kernel_coefficients(h)
    vol, _, _ = theory._volume(d, h)
    idx = np.stack(np.meshgrid(*[np.arange(n)] * 3, indexing="ij"), -1).reshape(-1, 3)
    L = np.zeros((len(idx), len(idx)))
    for a, pa in enumerate(idx):
        delta = (idx - pa + n // 2) % n - n // 2  # minimum image
        r = np.linalg.norm(delta, axis=1) * d
        for b in np.flatnonzero((r > 0) & (r < h)):
            L[a, b] += vol * laplacian_weight(float(r[b]), h, c[3], c[1], theory.KINDS[kind])
        L[a, a] = -L[a].sum()
    return L


@pytest.mark.parametrize("kind", ["mueller", "brookshaw"])
def test_diffusion_bound_is_the_largest_eigenvalue_of_a_lattice_patch(kind):
    lam = -np.linalg.eigvalsh(periodic_laplacian(kind)).min()
    assert theory.diffusion_constant(kind) == pytest.approx(2.0 / lam, rel=0.02)


def test_mueller_constant_and_lattice_density():
    # the issue's own Fourier analysis: dt < 0.51 d^2 / D for the paper's Laplacian at h = 2d
    assert theory.diffusion_constant("mueller") == pytest.approx(0.51, abs=0.005)
    assert theory.density_check() == pytest.approx(1.0, rel=1e-12)


def test_acoustic_bound_scales_like_a_cfl_number():
    c = theory.acoustic_constant()
    assert 0.5 < c < 3.0  # dt <= C h / c with C of order one
    # long waves: Muller's force -sum m (p_i + p_j)/(2 rho_j) grad W tends to -grad p / (2 rho)
    # about zero background pressure (the p_i half is p_i times the gradient of 1), so sound
    # travels at c / sqrt(2); a wrong scale in the linearisation would show here
    k = np.array([[0.05 * math.pi, 0.0, 0.0], [0.03 * math.pi, 0.03 * math.pi, 0.0]])
    speed = theory.acoustic_omega(k) / np.linalg.norm(k, axis=1)
    assert np.all(np.abs(speed * math.sqrt(2.0) - 1.0) < 0.03), speed
    b = theory.bounds(theory.ModelParameters(), vmax=1.0, amax=10.0, tmax=1500.0)
    assert b["acoustic"] == pytest.approx(c * 0.006 / 5.0)
    assert b["force"] == pytest.approx(0.25 * math.sqrt(0.006 / 10.0))
