"""FDM: each translation and the chain are diffeomorphisms, the Jacobian is right, the DS converges."""

from __future__ import annotations

import numpy as np
import pytest

from sdsrm.bench.fdm import SLOPE_FACTOR, Translations, fit_translations, lipschitz_bound
from sdsrm.bench.methods import FDM
from sdsrm.datasets import riemannian_lasa


@pytest.fixture(scope="module")
def fitted() -> tuple[FDM, object]:
    data = riemannian_lasa("Sshape", "uq")
    return FDM(data.manifold).fit(data.demos, data.dt), data


def test_invertibility_bound_is_the_largest_slope() -> None:
    # The slope of exp(-beta^2 s^2) along a line peaks at s = 1 / (sqrt2 beta) with value sqrt2 beta e^-1/2.
    beta = 3.7
    s = np.linspace(-2.0, 2.0, 200001)
    slope = np.abs(np.gradient(np.exp(-(beta**2) * s**2), s))
    assert np.max(slope) == pytest.approx(SLOPE_FACTOR * beta, rel=1e-6)
    # Past the bound a single translation folds space: its Jacobian determinant turns negative.
    c, v = np.zeros(2), np.array([1.0, 0.0])
    for lip, positive in ((0.9, True), (1.1, False)):
        rho = lip / (beta * SLOPE_FACTOR)
        one = Translations(c[None], v[None], np.array([rho]), np.array([beta]), np.zeros(2))
        _, jac = one.forward_with_jacobian(np.column_stack([s, np.zeros_like(s)]))
        assert bool(np.min(np.linalg.det(jac)) > 0.0) is positive


def test_every_translation_satisfies_the_bound(fitted: tuple[FDM, object]) -> None:
    fdm, _ = fitted
    chain = fdm.map_
    assert chain.n_kernels == 250
    assert np.all(chain.rho >= 0.0)
    assert np.all(lipschitz_bound(chain.rho, chain.beta) <= fdm.max_lipschitz + 1e-12)
    np.testing.assert_allclose(np.linalg.norm(chain.directions, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(chain.forward(np.zeros(3)), 0.0, atol=1e-15)  # the goal stays fixed


def test_map_is_a_diffeomorphism(fitted: tuple[FDM, object]) -> None:
    fdm, data = fitted
    chain = fdm.map_
    rng = np.random.default_rng(0)
    on_data = np.concatenate(data.tangent) / fdm.scale_
    random = rng.uniform(-1.5, 1.5, size=(400, 3))
    for z in (on_data, random):
        x, jac = chain.forward_with_jacobian(z)
        assert np.all(np.linalg.det(jac) > 0.0)
        np.testing.assert_allclose(chain.inverse(x), z, atol=1e-8)
        np.testing.assert_allclose(chain.forward(chain.inverse(z)), z, atol=1e-8)


def test_jacobian_matches_finite_differences(fitted: tuple[FDM, object]) -> None:
    chain = fitted[0].map_
    rng = np.random.default_rng(1)
    z = rng.uniform(-1.0, 1.0, size=(20, 3))
    _, jac = chain.forward_with_jacobian(z)
    h = 1e-6
    fd = np.stack([(chain.forward(z + h * e) - chain.forward(z - h * e)) / (2 * h) for e in np.eye(3)], axis=-1)
    np.testing.assert_allclose(jac, fd, atol=1e-5 * (1.0 + np.abs(jac).max()))


def test_fit_bends_the_line_onto_its_target() -> None:
    t = np.linspace(0.0, 1.0, 60)
    target = np.column_stack([1.0 - t, 0.3 * np.sin(np.pi * t)])  # an arc from (1, 0) to the origin
    source = np.column_stack([1.0 - t, np.zeros_like(t)])
    chain = fit_translations(source, target, 150)
    before = np.sqrt(np.mean(np.sum((source - target) ** 2, axis=1)))
    after = np.sqrt(np.mean(np.sum((chain.forward(source) - target) ** 2, axis=1)))
    assert after < 0.05 * before


def test_ds_converges_from_random_starts(fitted: tuple[FDM, object]) -> None:
    fdm, data = fitted
    m = data.manifold
    rng = np.random.default_rng(2)
    starts = m.exp_coords(data.goal, rng.normal(size=(30, 3)) * 0.5)
    y = fdm.reproduce_many(starts, 5 * data.n_samples, data.dt)
    np.testing.assert_allclose(y[:, 0], starts, atol=1e-12)
    c = m.log_coords(data.goal, y)
    assert np.all(np.linalg.norm(c[:, -1], axis=1) < 1e-3 * np.linalg.norm(c[:, 0], axis=1))
    # The vector field itself, integrated by small explicit steps, reaches the goal too.
    x = np.asarray(m.log_coords(data.goal, starts[:4]))
    d0 = np.linalg.norm(x, axis=1)
    for _ in range(75):  # 4.5 s, where the linear DS has shrunk to 0.1 %
        x = x + 2 * data.dt * fdm.velocity(x)
    assert np.all(np.linalg.norm(x, axis=1) < 0.01 * d0)


def test_fdm_on_spd_stays_on_the_manifold() -> None:
    data = riemannian_lasa("Angle", "spd")
    fdm = FDM(data.manifold, n_kernels=60).fit(data.demos, data.dt)
    y = fdm.reproduce_many(np.stack([d[0] for d in data.demos]), data.n_samples, data.dt)
    assert np.all(data.manifold.belongs(y))
    err = np.sqrt(np.mean(np.sum((data.manifold.log_coords(data.goal, y[0]) - data.tangent[0]) ** 2, axis=1)))
    assert err / data.error_scale < 0.2
