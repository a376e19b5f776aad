"""The C kernels (sdsrm/_native.c) agree with the numpy reference code they accelerate."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sdsrm import native
from sdsrm.gmr import GMR
from sdsrm.manifolds import Manifold
from sdsrm.model import SDSRM

from .conftest import CONVERGENCE_MANIFOLDS, goal_of, synthetic_demos


@pytest.fixture
def numpy_only() -> Iterator[None]:
    """Runs the body with the numpy code, restoring the switch afterwards."""
    before = native.enabled
    native.enabled = False
    try:
        yield
    finally:
        native.enabled = before


def both(fn):
    """``fn()`` with the numpy code and with the C kernels."""
    before = native.enabled
    try:
        native.enabled = False
        ref = fn()
        native.enabled = True
        fast = fn()
    finally:
        native.enabled = before
    return ref, fast


def test_the_extension_is_built() -> None:
    # Installs with a C compiler (CI's included) build it; without it the speed targets are lost.
    assert native.AVAILABLE, "sdsrm._native did not build or import; sdsrm runs on its numpy code only"


def _random_gmr(
    rng: np.random.Generator, k: int, d_in: int, d_out: int, gate_floor: float = 0.0, gate_dof: float | None = None
) -> GMR:
    d = d_in + d_out
    means = rng.normal(size=(k, d))
    root = rng.normal(size=(k, d, d)) * rng.uniform(0.05, 1.0, size=(k, 1, d))
    cov = root @ np.swapaxes(root, 1, 2) + 1e-3 * np.eye(d)
    weights = rng.dirichlet(np.ones(k))
    return GMR.from_parameters(
        weights, means, cov, range(d_in), range(d_in, d), gate_floor=gate_floor, gate_dof=gate_dof
    )


@pytest.mark.parametrize("dof", [None, 1.0, 30.0])
@pytest.mark.parametrize(
    "k, d_in, d_out, floor", [(1, 1, 1, 0.0), (3, 2, 2, 0.0), (11, 3, 3, 0.01), (6, 6, 6, 0.0), (4, 2, 5, 0.0)]
)
def test_gmr_prediction_and_jacobian_match_numpy(
    k: int, d_in: int, d_out: int, floor: float, dof: float | None
) -> None:
    rng = np.random.default_rng(k * 100 + d_in)
    gmr = _random_gmr(rng, k, d_in, d_out, floor, dof)
    # Near the data, far from it (gates underflow without the max shift) and batched over two axes.
    x = np.concatenate([rng.normal(size=(40, d_in)), 30.0 * rng.normal(size=(10, d_in))]).reshape(5, 10, d_in)
    (y_ref, j_ref), (y_fast, j_fast) = both(lambda: gmr.predict_with_jacobian(x))
    assert y_fast.shape == (5, 10, d_out) and j_fast.shape == (5, 10, d_out, d_in)
    scale = 1.0 + np.abs(y_ref)
    np.testing.assert_array_less(np.abs(y_fast - y_ref), 1e-11 * scale)
    np.testing.assert_allclose(j_fast, j_ref, rtol=1e-9, atol=1e-11)
    p_ref, p_fast = both(lambda: gmr.predict(x))
    np.testing.assert_allclose(p_fast, y_fast, rtol=0, atol=0)  # same kernel with and without J
    np.testing.assert_allclose(p_fast, p_ref, rtol=1e-11, atol=1e-11)


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    k=st.integers(1, 12),
    d_in=st.integers(1, 6),
    d_out=st.integers(1, 6),
    spread=st.floats(0.1, 50.0),
    dof=st.sampled_from([None, 0.5, 3.0, 100.0]),
)
def test_gmr_kernel_matches_numpy_on_random_mixtures(
    seed: int, k: int, d_in: int, d_out: int, spread: float, dof: float | None
) -> None:
    rng = np.random.default_rng(seed)
    gmr = _random_gmr(rng, k, d_in, d_out, gate_dof=dof)
    x = spread * rng.normal(size=(8, d_in))
    (y_ref, j_ref), (y_fast, j_fast) = both(lambda: gmr.predict_with_jacobian(x))
    np.testing.assert_allclose(y_fast, y_ref, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(j_fast, j_ref, rtol=1e-8, atol=1e-8 * (1.0 + np.abs(j_ref).max()))


def test_gmr_handles_empty_and_single_points_and_nan() -> None:
    gmr = _random_gmr(np.random.default_rng(3), 4, 3, 3)
    (y0, j0), _ = both(lambda: gmr.predict_with_jacobian(np.zeros((0, 3))))
    y1, j1 = gmr.predict_with_jacobian(np.zeros((0, 3)))
    assert y1.shape == (0, 3) and j1.shape == (0, 3, 3)
    y, j = gmr.predict_with_jacobian(np.array([0.1, np.nan, 0.2]))
    assert y.shape == (3,) and j.shape == (3, 3)
    assert np.isnan(y).all()  # NaN propagates, as in numpy; callers check their inputs


def test_kernel_rejects_buffers_of_the_wrong_size() -> None:
    if not native.AVAILABLE:
        pytest.skip("no C extension")
    gmr = _random_gmr(np.random.default_rng(4), 4, 3, 3)
    k = native._native
    with pytest.raises(ValueError, match="packed mixture"):
        k.gmr_predict(gmr.packed[:-1], 4, 3, 3, 0.0, np.zeros(3), np.empty(3), None)
    with pytest.raises(ValueError, match="y has"):
        k.gmr_predict(gmr.packed, 4, 3, 3, 0.0, np.zeros(3), np.empty(2), None)
    with pytest.raises(ValueError, match="jac has"):
        k.gmr_predict(gmr.packed, 4, 3, 3, 0.0, np.zeros(3), np.empty(3), np.empty(8))
    with pytest.raises(ValueError, match="nu must be 0"):
        k.gmr_predict(gmr.packed, 4, 3, 3, -1.0, np.zeros(3), np.empty(3), None)
    with pytest.raises(ValueError, match="res has"):
        z = np.zeros(3)
        k.newton(gmr.packed, 4, 3, 0.0, z, z.copy(), z, 10, 0.0, 1e-10, 1e-7, np.empty(2), np.empty(9))


@pytest.mark.parametrize("manifold", CONVERGENCE_MANIFOLDS, ids=[repr(m) for m in CONVERGENCE_MANIFOLDS])
@pytest.mark.parametrize("gate_dof", [None, 30.0])
def test_newton_inverse_and_velocity_match_numpy(manifold: Manifold, gate_dof: float | None) -> None:
    model = SDSRM(manifold, 6, seed=0, gate_dof=gate_dof).fit(synthetic_demos(manifold, n_samples=61), dt=0.02)
    rng = np.random.default_rng(7)
    demos = synthetic_demos(manifold, n_samples=61, seed=1)
    c = rng.normal(size=(60, manifold.dim))
    c *= rng.uniform(0.0, 2.0, size=(60, 1)) / np.linalg.norm(c, axis=1, keepdims=True)
    points = np.concatenate([np.concatenate(demos)[::3], manifold.exp_coords(goal_of(manifold), c)])
    chart = model.to_chart(points)
    for weight in (0.0, None):  # the exact inverse and the prior-weighted one
        (a_ref, r_ref), (a_fast, r_fast) = both(lambda: model.psi_inverse(chart, prior_weight=weight))
        np.testing.assert_allclose(a_fast, a_ref, atol=1e-7 * model.scale_)
        np.testing.assert_allclose(r_fast, r_ref, atol=1e-7 * model.scale_)
        # Whichever code ran, the residual is what it claims: b - psi(a).
        np.testing.assert_allclose(model.psi(a_fast) + r_fast, chart, atol=1e-12 * model.scale_)
    v_ref, v_fast = both(lambda: model.velocity(points))
    np.testing.assert_allclose(v_fast, v_ref, atol=1e-7 * model.gain_ * model.scale_)
    p_ref, p_fast = both(lambda: model.rollout(points[:20], 50))
    np.testing.assert_allclose(p_fast, p_ref, atol=1e-7)


def test_numpy_code_still_converges(numpy_only: None) -> None:
    # The fallback is a whole implementation: a model fitted and run on it alone converges.
    m = CONVERGENCE_MANIFOLDS[0]
    model = SDSRM(m, 6, seed=0).fit(synthetic_demos(m), dt=0.02)
    path = model.rollout(synthetic_demos(m, seed=2)[0][0], 400)
    assert m.dist(path[-1], model.goal) < 1e-3 * m.dist(path[0], model.goal)
