"""The fast single-point and batched paths of the quaternion maps and of the model's chart.

The quaternion helpers are compared with the straightforward formulas they replaced, on
batches that reach every code path (1-D Python floats, small and large batches, broadcasting)
and on the edge cases: identity, antipode, tiny and denormal angles, non-finite input.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from sdsrm import SDSRM
from sdsrm.manifolds import (
    Euclidean,
    Manifold,
    Product,
    Sphere,
    UnitQuaternion,
    quat_conjugate,
    quat_exp,
    quat_log,
    quat_multiply,
)
from sdsrm.manifolds import quaternion as qmod
from sdsrm.model import ANTIPODE_MARGIN

from .conftest import goal_of


# ------------------------------------------------------------------ reference formulas
def ref_multiply(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
    pw, px, py, pz = np.moveaxis(p, -1, 0)
    qw, qx, qy, qz = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
        ],
        axis=-1,
    )


def ref_conjugate(q: np.ndarray) -> np.ndarray:
    q = np.array(q, dtype=float, copy=True)
    q[..., 1:] *= -1.0
    return q


def ref_exp(omega: np.ndarray) -> np.ndarray:
    omega = np.asarray(omega, dtype=float)
    t = np.linalg.norm(omega, axis=-1, keepdims=True)
    return np.concatenate([np.cos(t), omega * np.sinc(t / np.pi)], axis=-1)


def ref_log(q: np.ndarray) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    v = q[..., 1:]
    s = np.linalg.norm(v, axis=-1, keepdims=True)
    t = np.arctan2(s, q[..., :1])
    scale = np.where(s > 1e-300, t / np.where(s > 1e-300, s, 1.0), 1.0)
    return v * scale


def ref_log_coords(g: np.ndarray, x: np.ndarray) -> np.ndarray:
    return ref_log(ref_multiply(x, ref_conjugate(g)))


def ref_exp_coords(g: np.ndarray, c: np.ndarray) -> np.ndarray:
    q = ref_multiply(ref_exp(c), g)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


# ------------------------------------------------------------------------ test points
def _unit(a: np.ndarray) -> np.ndarray:
    return a / np.linalg.norm(a, axis=-1, keepdims=True)


def _special_quaternions() -> np.ndarray:
    """Identity, antipode and points a tiny / denormal / nearly pi angle away from them."""
    u = _unit(np.array([0.3, -0.5, 0.8]))
    rows = [[1.0, 0, 0, 0], [-1.0, 0, 0, 0], [0.0, 1, 0, 0], [0.0, 0, 0, -1]]
    for a in (1e-300, 1e-200, 1e-12, 1e-7, np.pi - 1e-7, np.pi - 1e-12, np.pi):
        rows.append([np.cos(a), *(np.sin(a) * u)])
    rows.append([1.0, 1e-310, 0.0, 0.0])
    rows.append([-1.0, 0.0, -1e-310, 0.0])
    return np.array(rows)


def _special_coords() -> np.ndarray:
    u = _unit(np.array([0.3, -0.5, 0.8]))
    return np.stack([a * u for a in (0.0, 1e-310, 1e-200, 1e-12, 1e-7, 1.0, np.pi - 1e-7, np.pi, 5.0)])


def _random_quaternions(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    return _unit(rng.normal(size=(*shape, 4)))


def _close(a: np.ndarray, b: np.ndarray, tol: float = 1e-13) -> bool:
    return bool(np.allclose(a, b, rtol=tol, atol=tol))


# ------------------------------------------------------------------- quaternion helpers
@pytest.mark.parametrize("n", [1, 3, 7, 5000])  # 5000: beyond _SMALL_BATCH, the component path
def test_helpers_equal_reference_on_batches(n: int) -> None:
    assert 8 * 5000 > qmod._SMALL_BATCH
    rng = np.random.default_rng(n)
    special = _special_quaternions()
    p = np.concatenate([_random_quaternions(rng, (n,)), special])
    q = np.concatenate([_random_quaternions(rng, (n,)), special[::-1]])
    w = np.concatenate([rng.normal(size=(n, 3)), _special_coords()])
    assert _close(quat_multiply(p, q), ref_multiply(p, q))
    assert _close(quat_multiply(3.0 * p, -2.0 * q), ref_multiply(3.0 * p, -2.0 * q), 1e-12)  # bilinear, not only unit
    assert np.array_equal(quat_conjugate(p), ref_conjugate(p))
    assert _close(quat_log(p), ref_log(p))
    assert _close(quat_exp(w), ref_exp(w))
    m = UnitQuaternion()
    assert _close(m.log_coords(q, p), ref_log_coords(q, p))
    k = min(len(q), len(w))
    assert _close(m.exp_coords(q[:k], w[:k]), ref_exp_coords(q[:k], w[:k]))
    # the fixed-goal case of the model: one base, a batch of points
    assert _close(m.log_coords(q[0], p), ref_log_coords(q[0], p))
    assert _close(m.exp_coords(q[0], w), ref_exp_coords(q[0], w))


def test_single_points_equal_batched_rows() -> None:
    rng = np.random.default_rng(1)
    p = np.concatenate([_random_quaternions(rng, (20,)), _special_quaternions()])
    q = np.concatenate([_special_quaternions(), _random_quaternions(rng, (20,))])
    w = np.concatenate([rng.normal(size=(len(p) - len(_special_coords()), 3)), _special_coords()])
    m = UnitQuaternion()
    cases = [
        (quat_multiply, (p, q)),
        (quat_log, (p,)),
        (quat_exp, (w,)),
        (quat_conjugate, (p,)),
        (m.log_coords, (q, p)),
        (m.exp_coords, (q, w)),
    ]
    for fn, args in cases:
        batched = fn(*args)
        for i in range(len(p)):
            single = fn(*(a[i] for a in args))
            assert single.shape == batched.shape[1:] and single.dtype == np.float64
            assert _close(single, batched[i]), (fn.__name__, i)


def test_identity_antipode_and_limits_are_exact() -> None:
    m = UnitQuaternion()
    e = m.identity()
    for x in (e, e.reshape(1, 4)):
        assert np.array_equal(quat_log(x), np.zeros(x.shape[:-1] + (3,)))
        assert np.array_equal(quat_multiply(x, x), x)
        assert np.array_equal(quat_log(-x), np.zeros(x.shape[:-1] + (3,)))  # log undefined: zero
        assert np.array_equal(quat_exp(np.zeros(x.shape[:-1] + (3,))), x)
    tiny = np.array([1.0, 1e-310, 0.0, 0.0])
    for x in (tiny, tiny[None]):
        assert np.array_equal(quat_log(x), x[..., 1:])  # the sinc limit
    g = _random_quaternions(np.random.default_rng(2), (4,))[0]
    assert _close(m.log_coords(g, g), np.zeros(3), 1e-15)
    assert _close(m.log_coords(g, -g), np.zeros(3), 1e-15)
    assert _close(m.exp_coords(g, np.zeros(3)), g, 1e-16)


def test_non_finite_and_other_dtypes() -> None:
    with np.errstate(invalid="ignore"):
        for w in ([np.inf, 0.0, 0.0], [np.nan, 0.0, 0.0]):
            single, batched = quat_exp(np.array(w)), quat_exp(np.array([w]))[0]
            assert np.all(np.isnan(single)) and np.all(np.isnan(batched))
        bad = np.array([np.nan, 0.0, 0.0, 0.0])
        assert np.all(np.isnan(quat_log(bad)) == np.isnan(ref_log(bad)))
        assert np.all(np.isnan(UnitQuaternion().log_coords(np.array([1.0, 0, 0, 0]), bad)))
        assert np.all(np.isnan(UnitQuaternion().exp_coords(np.array([1.0, 0, 0, 0]), np.array([np.inf, 0, 0]))))
    # lists, ints and float32 take the numpy path and agree
    assert np.allclose(quat_multiply([0, 1, 0, 0], [0, 0, 1, 0]), [0, 0, 0, 1])
    p32 = np.array([0.5, 0.5, 0.5, 0.5], dtype=np.float32)
    assert _close(quat_log(p32), quat_log(p32.astype(float)))
    assert np.allclose(quat_exp([0.0, 0.0, np.pi / 2]), [0.0, 0.0, 0.0, 1.0])


def test_multiply_broadcasts() -> None:
    rng = np.random.default_rng(3)
    for ps, qs in [
        ((4,), (6, 4)),
        ((3, 1, 4), (2, 4)),
        ((2, 1, 4), (1, 5, 4)),
        ((4,), (4000, 4)),
        ((4000, 4), (4,)),
        ((40, 1, 4), (1, 50, 4)),
    ]:
        p, q = rng.normal(size=ps), rng.normal(size=qs)
        out = quat_multiply(p, q)
        assert out.shape == np.broadcast_shapes(ps, qs)
        assert _close(out, ref_multiply(p, q), 1e-12)


@settings(max_examples=100, deadline=None)
@given(
    p=arrays(np.float64, (3, 4), elements=st.floats(-2.0, 2.0, allow_nan=False)),
    q=arrays(np.float64, (3, 4), elements=st.floats(-2.0, 2.0, allow_nan=False)),
)
def test_multiply_property(p: np.ndarray, q: np.ndarray) -> None:
    assert _close(quat_multiply(p, q), ref_multiply(p, q), 1e-12)
    for i in range(3):
        assert _close(quat_multiply(p[i], q[i]), ref_multiply(p[i], q[i]), 1e-12)
    pu = p[np.linalg.norm(p, axis=-1) > 1e-3]
    if len(pu):
        pu = _unit(pu)
        assert _close(quat_log(pu), ref_log(pu), 1e-12)
        assert all(_close(quat_log(r), ref_log(r), 1e-12) for r in pu)


# ------------------------------------------------------------------------- model chart
def _model(m: Manifold, tangent_space: str = "goal") -> SDSRM:
    model = SDSRM.base_only(m, goal_of(m), 0.03, 1.0)
    if tangent_space != "goal":  # the chart only: psi is the identity either way
        model.tangent_space = tangent_space
        model._update_chart()
    return model


def _at_angle(m: UnitQuaternion | Sphere, ref: np.ndarray, angle: float, seed: int = 0) -> np.ndarray:
    """A point of the sphere ``m`` at geodesic distance ``angle`` from ``ref``."""
    d = np.random.default_rng(seed).normal(size=m.dim)
    return m.exp_coords(ref, angle * d / np.linalg.norm(d))


def _ref_point(model: SDSRM) -> np.ndarray:
    return model._goal if model.tangent_space == "goal" else model._origin


@pytest.mark.parametrize("m", [UnitQuaternion(), Sphere(2), Sphere(3)], ids=repr)
@pytest.mark.parametrize("tangent_space", ["goal", "fixed"])
def test_antipode_check(m: Sphere, tangent_space: str) -> None:
    model = _model(m, tangent_space)
    ref = _ref_point(model)
    centre = "goal" if tangent_space == "goal" else "base point of the fixed tangent space"
    for bad in (-ref, _at_angle(m, ref, np.pi - 1e-7), (1 - 5e-7) * _at_angle(m, ref, np.pi - 1e-7, 1)):
        with pytest.raises(ValueError, match=f"^point 0 is antipodal to the {centre} \\(angle 3.14159"):
            model._to_chart_checked(bad, what="point")
        batch = np.stack([ref, _at_angle(m, ref, 1.0), bad, -ref])
        with pytest.raises(ValueError, match=f"^demo 3, sample 2 is antipodal to the {centre}"):
            model._to_chart_checked(batch, what="demo", index=3)
    for ok in (
        ref,
        _at_angle(m, ref, np.pi - 1e-5),
        (1 + 5e-7) * _at_angle(m, ref, np.pi - 1e-5, 2),
        _at_angle(m, ref, 1e-9),
    ):
        assert np.array_equal(model._to_chart_checked(ok, what="point"), model.to_chart(ok))
        both = np.stack([ok, ok])
        assert np.array_equal(model._to_chart_checked(both, what="point"), model.to_chart(both))


def test_antipode_check_on_a_product() -> None:
    m = Product(Euclidean(3), UnitQuaternion())
    model = _model(m)
    g = model._goal
    far = np.concatenate([g[:3] + 10.0, -g[3:]])
    with pytest.raises(ValueError, match="^point 0 is antipodal to the goal"):
        model._to_chart_checked(far, what="point")
    with pytest.raises(ValueError, match="^point 1 is antipodal to the goal"):
        model._to_chart_checked(np.stack([g, far]), what="point")
    near = np.concatenate([g[:3] + 10.0, _at_angle(UnitQuaternion(), g[3:], np.pi - 1e-5)])
    assert np.array_equal(model._to_chart_checked(near, what="point"), model.to_chart(near))


@settings(max_examples=60, deadline=None)
@given(
    angle=st.one_of(st.floats(0.0, np.pi), st.floats(np.pi - 1e-4, np.pi)),
    scale=st.floats(1 - 1e-6, 1 + 1e-6),
    seed=st.integers(0, 2**16),
)
def test_antipode_test_equals_the_distance_test(angle: float, scale: float, seed: int) -> None:
    """The one-dot-product test decides like ``dist > pi - margin`` away from the threshold."""
    m = UnitQuaternion()
    model = _model(m)
    g = model._goal
    x = scale * _at_angle(m, g, angle, seed)
    dist = float(m.dist(g, x))
    if abs(dist - (np.pi - ANTIPODE_MARGIN)) < 1e-9:
        return
    old_bad = dist > np.pi - ANTIPODE_MARGIN
    for pts in (x, x[None]):
        try:
            model._to_chart_checked(pts, what="point")
            new_bad = False
        except ValueError:
            new_bad = True
        assert new_bad == old_bad


@pytest.mark.parametrize("m", [UnitQuaternion(), Sphere(2), Product(Euclidean(3), UnitQuaternion())], ids=repr)
@pytest.mark.parametrize("tangent_space", ["goal", "fixed"])
def test_chart_single_equals_batched(m: Manifold, tangent_space: str) -> None:
    model = _model(m, tangent_space)
    rng = np.random.default_rng(4)
    c = rng.normal(size=(6, m.dim)) * 0.5
    x = model.from_chart(c)
    assert _close(model.to_chart(x), c, 1e-12)
    for i in range(len(c)):
        assert _close(model.from_chart(c[i]), x[i])
        assert _close(model.to_chart(x[i]), model.to_chart(x)[i])
        assert _close(model._to_chart_checked(x[i], what="point"), model.to_chart(x)[i])
