"""Pre-processing: sign continuity, rotation matrices, resampling, common goal."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from sdsrm.manifolds import SPD, Euclidean, UnitQuaternion, quat_to_matrix
from sdsrm.preprocess import (
    align_to_goal,
    make_quaternions_continuous,
    quaternions_from_matrices,
    resample,
    subsample,
)

from .conftest import synthetic_demos


def test_sign_continuity_repairs_every_flip() -> None:
    q = synthetic_demos(UnitQuaternion())[0]
    flipped = q.copy()
    flipped[10:20] *= -1
    flipped[50:] *= -1
    fixed = make_quaternions_continuous(flipped)
    assert np.allclose(fixed, q)
    assert np.all(np.sum(fixed[1:] * fixed[:-1], axis=1) > 0)
    with pytest.raises(ValueError, match=r"shape \(L, 4\)"):
        make_quaternions_continuous(np.zeros((5, 3)))


def test_rotation_matrices_to_continuous_quaternions() -> None:
    # a full turn about z: the quaternion's w changes sign half way, the matrices do not jump
    angles = np.linspace(0, 2 * np.pi, 60)
    rot = Rotation.from_euler("z", angles[:, None]).as_matrix()
    q = quaternions_from_matrices(rot)
    assert np.all(np.sum(q[1:] * q[:-1], axis=1) > 0)
    assert np.allclose(quat_to_matrix(q), rot, atol=1e-12)
    # scalar first: scipy's (x, y, z, w) converted at the boundary
    assert np.allclose(q[0], [1, 0, 0, 0])


def test_resample_and_subsample() -> None:
    m = UnitQuaternion()
    q = synthetic_demos(m, n_samples=101)[0]
    r = resample(m, q, 201)
    assert r.shape == (201, 4)
    assert np.allclose(r[::2], q, atol=1e-12)  # the old samples are kept
    assert np.allclose(np.linalg.norm(r, axis=1), 1.0, atol=1e-14)
    mid = m.exp(q[:-1], 0.5 * m.log(q[:-1], q[1:]))
    assert np.allclose(r[1::2], mid, atol=1e-12)  # geodesic midpoints
    s = subsample(np.arange(1000), 10)
    assert len(s) == 101 and s[-1] == 999 and s[1] == 10
    spd = SPD(2)
    d = synthetic_demos(spd)[0]
    assert np.all(np.linalg.eigvalsh(resample(spd, d, 37)) > 0)
    with pytest.raises(ValueError, match="n_samples must be >= 2"):
        resample(Euclidean(2), np.zeros((3, 2)), 1)


def test_align_to_goal_keeps_starts_and_meets_at_the_mean() -> None:
    m = Euclidean(2)
    demos = [np.linspace([1.0, 0.0], [0.1, 0.0], 11), np.linspace([0.0, 1.0], [-0.1, 0.0], 11)]
    out, g = align_to_goal(m, demos)
    assert np.allclose(g, [0.0, 0.0])
    for d, o in zip(demos, out):
        assert np.allclose(o[0], d[0]) and np.allclose(o[-1], g)
    given, g2 = align_to_goal(m, demos, goal=np.array([0.5, 0.5]))
    assert np.allclose(g2, [0.5, 0.5]) and np.allclose(given[0][-1], [0.5, 0.5])


def test_interpolate_hits_samples_and_stays_on_the_manifold():
    from sdsrm.manifolds import quat_exp
    from sdsrm.preprocess import interpolate, make_quaternions_continuous

    m = UnitQuaternion()
    rng = np.random.default_rng(3)
    q = make_quaternions_continuous(quat_exp(0.4 * rng.normal(size=(6, 3))))
    t = np.cumsum(rng.uniform(0.01, 0.1, size=6))
    out = interpolate(m, t, q, t)
    np.testing.assert_array_equal(out, q)  # exact at the samples, the goal included
    mid = interpolate(m, t, q, 0.5 * (t[:-1] + t[1:]))
    np.testing.assert_allclose(np.linalg.norm(mid, axis=1), 1.0, atol=1e-12)
    # the midpoint lies halfway along the geodesic between its neighbours
    np.testing.assert_allclose(m.dist(q[:-1], mid), m.dist(mid, q[1:]), atol=1e-9)
    np.testing.assert_allclose(m.dist(q[:-1], mid) * 2, m.dist(q[:-1], q[1:]), atol=1e-9)
    with pytest.raises(ValueError, match="matching"):
        interpolate(m, t[:3], q, t)
