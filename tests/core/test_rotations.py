"""Property tests of the rotation helpers of :mod:`sdsrm.manifolds.quaternion`."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from sdsrm.manifolds import (
    quat_angle,
    quat_exp,
    quat_from_axis_angle,
    quat_from_rotvec,
    quat_multiply,
    quat_rotation_vector,
    quat_slerp,
    quat_to_matrix,
)

finite = st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False)
vec4 = arrays(np.float64, 4, elements=finite).filter(lambda v: np.linalg.norm(v) > 0.1)
vec3 = arrays(np.float64, 3, elements=finite).filter(lambda v: np.linalg.norm(v) > 0.1)
fraction = st.floats(0.0, 1.0)


def unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def angle_from_matrices(a: np.ndarray, b: np.ndarray) -> float:
    """The rotation angle between two orientations, from their rotation matrices (reference)."""
    rel = quat_to_matrix(a).T @ quat_to_matrix(b)
    return float(np.arccos(np.clip((np.trace(rel) - 1.0) / 2.0, -1.0, 1.0)))


@settings(max_examples=200, deadline=None)
@given(vec4, vec4)
def test_angle_is_symmetric_sign_blind_and_in_range(a, b):
    a, b = unit(a), unit(b)
    ang = quat_angle(a, b)
    assert 0.0 <= ang <= np.pi
    assert ang == pytest.approx(quat_angle(b, a), abs=1e-12)
    for sa in (1.0, -1.0):
        for sb in (1.0, -1.0):
            assert quat_angle(sa * a, sb * b) == pytest.approx(ang, abs=1e-12)
    assert ang == pytest.approx(angle_from_matrices(a, b), abs=1e-6)
    assert quat_angle(3.0 * a, 0.5 * b) == pytest.approx(ang, abs=1e-12)  # norms do not matter


@settings(max_examples=100, deadline=None)
@given(vec4, vec3, st.floats(-30.0, -3.0))
def test_angle_is_accurate_for_tiny_angles(a, axis, log10_angle):
    a = unit(a)
    theta = 10.0**log10_angle
    b = quat_multiply(quat_from_axis_angle(axis, theta), a)
    assert quat_angle(a, b) == pytest.approx(theta, rel=1e-9)
    assert quat_angle(a, a) < 1e-15


def test_angle_is_batched_like_looped():
    rng = np.random.default_rng(0)
    a = rng.normal(size=(5, 4))
    b = rng.normal(size=(5, 4))
    np.testing.assert_allclose(quat_angle(a, b), [quat_angle(x, y) for x, y in zip(a, b)], atol=1e-14)
    np.testing.assert_allclose(quat_angle(a, b[0]), [quat_angle(x, b[0]) for x in a], atol=1e-14)


@settings(max_examples=200, deadline=None)
@given(vec4, vec4, fraction)
def test_slerp_endpoints_and_constant_speed(a, b, s):
    a, b = unit(a), unit(b)
    np.testing.assert_allclose(quat_slerp(a, b, 0.0), a, atol=1e-12)
    assert quat_angle(quat_slerp(a, b, 1.0), b) < 1e-7
    assert quat_angle(quat_slerp(a, -b, 1.0), b) < 1e-7  # -b is the same rotation: the short arc
    q = quat_slerp(a, b, s)
    assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-12)
    total = quat_angle(a, b)
    assert quat_angle(a, q) == pytest.approx(s * total, abs=1e-7)
    assert quat_angle(q, b) == pytest.approx((1.0 - s) * total, abs=1e-7)


def test_slerp_is_batched_over_fractions():
    a, b = unit(np.array([1.0, 0.2, -0.1, 0.3])), unit(np.array([0.1, 1.0, 0.4, -0.2]))
    s = np.linspace(0.0, 1.0, 7)
    np.testing.assert_allclose(quat_slerp(a, b, s), [quat_slerp(a, b, x) for x in s], atol=1e-14)


@settings(max_examples=200, deadline=None)
@given(vec4, vec4)
def test_rotation_vector_takes_b_to_a_the_short_way(a, b):
    a, b = unit(a), unit(b)
    assume(abs(a @ b) > 1e-9)  # at a half turn both ways are equally short
    r = quat_rotation_vector(a, b)
    assert np.linalg.norm(r) == pytest.approx(quat_angle(a, b), abs=1e-9)
    assert quat_angle(quat_multiply(quat_from_rotvec(r), b), a) < 1e-7
    np.testing.assert_allclose(quat_rotation_vector(-a, b), r, atol=1e-12)
    batched = quat_rotation_vector(np.stack([a, -a]), np.stack([b, b]))
    np.testing.assert_allclose(batched, [r, r], atol=1e-12)


@settings(max_examples=100, deadline=None)
@given(vec3, st.floats(-2 * np.pi, 2 * np.pi))
def test_axis_angle_and_rotation_vector_agree(axis, angle):
    q = quat_from_axis_angle(axis, angle)
    np.testing.assert_allclose(q, quat_from_rotvec(angle * unit(axis)), atol=1e-12)
    assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-12)
    wrapped = abs((angle + np.pi) % (2 * np.pi) - np.pi)
    assert quat_angle(q, np.array([1.0, 0.0, 0.0, 0.0])) == pytest.approx(wrapped, abs=1e-9)


def test_axis_angle_quarter_turn_and_bad_axis():
    q = quat_from_axis_angle(np.array([0.0, 0.0, 2.0]), np.pi / 2)
    np.testing.assert_allclose(quat_to_matrix(q) @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(quat_exp(np.array([0.0, 0.0, np.pi / 4])), q, atol=1e-15)
    with pytest.raises(ValueError, match="non-zero"):
        quat_from_axis_angle(np.zeros(3), 1.0)
    with pytest.raises(ValueError, match="shape"):
        quat_from_axis_angle(np.ones(4), 1.0)
