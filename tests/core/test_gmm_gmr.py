"""EM and GMR: determinism, pinned means, analytic Jacobian against finite differences."""

from __future__ import annotations

import numpy as np
import pytest

from sdsrm.gmm import GaussianMixture
from sdsrm.gmr import GMR


def _data(n: int = 300, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    t = rng.uniform(-2, 2, size=n)
    return np.stack([t, np.sin(2 * t), 0.5 * t**2, np.cos(t) + 0.05 * rng.normal(size=n)], axis=1)


def test_em_is_seeded_and_pins_means() -> None:
    x = _data()
    pin = np.array([0.1, 0.2, 0.3, 0.4])
    a = GaussianMixture(6, seed=3).fit(x, pinned={5: pin})
    b = GaussianMixture(6, seed=3).fit(x, pinned={5: pin})
    assert np.array_equal(a.means_, b.means_)
    assert np.array_equal(a.means_[5], pin)
    assert np.isclose(a.weights_.sum(), 1.0)
    assert np.all(np.linalg.eigvalsh(a.covariances_) > 0)
    # EM increases the likelihood over a single Gaussian
    one = GaussianMixture(1).fit(x)
    assert a.score_samples(x).mean() > one.score_samples(x).mean() + 0.5


def test_em_rejects_bad_input() -> None:
    with pytest.raises(ValueError, match="cannot fit 10 components to 5 samples"):
        GaussianMixture(10).fit(np.zeros((5, 2)))
    with pytest.raises(ValueError, match="NaN"):
        GaussianMixture(1).fit(np.array([[0.0, np.nan], [1.0, 1.0]]))


@pytest.mark.parametrize("gate_dof", [None, 2.0, 30.0])
@pytest.mark.parametrize("gate_floor", [0.0, 0.05])
@pytest.mark.parametrize("d_in", [1, 2, 3])
def test_gmr_jacobian_matches_finite_differences(d_in: int, gate_floor: float, gate_dof: float | None) -> None:
    x = _data(400, seed=d_in)
    gmm = GaussianMixture(7, seed=1).fit(x)
    dims_in = list(range(d_in))
    dims_out = list(range(d_in, 4))
    reg = GMR(gmm, dims_in, dims_out, gate_floor=gate_floor, gate_dof=gate_dof)
    rng = np.random.default_rng(5)
    pts = rng.uniform(-2.5, 2.5, size=(20, d_in))
    y, jac = reg.predict_with_jacobian(pts)
    assert np.allclose(y, reg.predict(pts))
    eps = 1e-6
    fd = np.stack(
        [(reg.predict(pts + eps * e) - reg.predict(pts - eps * e)) / (2 * eps) for e in np.eye(d_in)], axis=-1
    )
    assert np.max(np.abs(jac - fd)) < 1e-6 * max(1.0, np.max(np.abs(fd)))


def test_gmr_predicts_the_conditional_mean_of_one_gaussian() -> None:
    rng = np.random.default_rng(0)
    cov = np.array([[2.0, 0.6], [0.6, 1.0]])
    x = rng.multivariate_normal([1.0, -1.0], cov, size=20000)
    reg = GMR(GaussianMixture(1).fit(x), [0], [1])
    # E[y | x] = mu_y + S_yx / S_xx (x - mu_x)
    assert np.allclose(reg.predict(np.array([[3.0]])), -1.0 + 0.3 * 2.0, atol=0.05)
    assert reg.predict(np.zeros((2, 5, 1))).shape == (2, 5, 1)


def test_t_gates_stay_soft_far_from_the_data_where_gaussian_gates_harden() -> None:
    gmm = GaussianMixture(2, seed=0).fit(_data(400, seed=1))
    ray = np.array([0.6, -0.8])[None, :]
    for dof, soft in ((None, False), (5.0, True)):
        reg = GMR(gmm, [0, 1], [2, 3], gate_dof=dof)
        h_far = reg._terms(1e2 * ray)[0][0]
        h_farther = reg._terms(1e4 * ray)[0][0]
        if soft:  # a finite, non-degenerate limit along the ray
            assert 0.01 < h_far.min() and np.allclose(h_far, h_farther, atol=0.02)
        else:  # one component takes all
            assert h_farther.max() > 1.0 - 1e-12


def test_gate_dof_must_be_positive() -> None:
    gmm = GaussianMixture(2, seed=0).fit(_data(100, seed=1))
    for bad in (0.0, -1.0, np.inf, np.nan, "3"):
        with pytest.raises(ValueError, match="gate_dof must be a positive number or None"):
            GMR(gmm, [0, 1], [2, 3], gate_dof=bad)
