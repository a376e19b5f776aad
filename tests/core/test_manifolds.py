"""Contract tests every manifold must pass (hypothesis property tests)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from sdsrm.manifolds import (
    SPD,
    Euclidean,
    Manifold,
    Product,
    Sphere,
    UnitQuaternion,
    mandel,
    mandel_inverse,
    quat_conjugate,
    quat_continuous,
    quat_exp,
    quat_from_matrix,
    quat_log,
    quat_multiply,
    quat_to_matrix,
)

MANIFOLDS = [
    Euclidean(3),
    Sphere(2),
    Sphere(3),
    UnitQuaternion(),
    SPD(2),
    SPD(3),
    Product(Euclidean(3), UnitQuaternion()),
    Product(UnitQuaternion(), SPD(2)),
]
IDS = [repr(m) for m in MANIFOLDS]
# Tangent vectors are kept below this norm so that log stays well inside its domain
# (the injectivity radius of spheres is pi).
MAX_NORM = 2.5

coords = arrays(np.float64, 7, elements=st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False))


def _point(m: Manifold, c: np.ndarray, base: np.ndarray | None = None) -> np.ndarray:
    base = m.identity() if base is None else base
    return m.exp_coords(base, _clip(c[: m.dim]))


def _clip(c: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(c)
    return c if n <= MAX_NORM / 2 else c * (MAX_NORM / 2 / n)


def _close(a: np.ndarray, b: np.ndarray, tol: float = 1e-9) -> bool:
    return bool(np.allclose(a, b, atol=tol, rtol=tol))


@pytest.mark.parametrize("m", MANIFOLDS, ids=IDS)
@settings(max_examples=60, deadline=None)
@given(c1=coords, c2=coords)
def test_exp_log_inverse(m: Manifold, c1: np.ndarray, c2: np.ndarray) -> None:
    x = _point(m, c1)
    y = _point(m, c2)
    v = m.log(x, y)
    assert _close(m.exp(x, v), y, 1e-8)
    # log of exp for a tangent vector inside the injectivity radius
    u = m.from_coords(x, _clip(c2[: m.dim]))
    assert _close(m.log(x, m.exp(x, u)), u, 1e-8)
    # coordinates round trip, and the coordinate maps agree with the ambient ones
    assert _close(m.to_coords(x, m.from_coords(x, c1[: m.dim])), c1[: m.dim])
    assert _close(m.log_coords(x, y), m.to_coords(x, v), 1e-9)
    assert _close(m.exp_coords(x, m.log_coords(x, y)), y, 1e-8)
    # distance is the norm of the log, symmetric, zero on the diagonal
    assert np.isclose(m.dist(x, y), m.norm(x, v), atol=1e-9)
    assert np.isclose(m.dist(x, y), m.dist(y, x), atol=1e-8)
    assert m.dist(x, x) < 1e-7


@pytest.mark.parametrize("m", MANIFOLDS, ids=IDS)
@settings(max_examples=60, deadline=None)
@given(c1=coords, c2=coords, c3=coords, c4=coords)
def test_transport_keeps_inner_products(m: Manifold, c1, c2, c3, c4) -> None:
    x = _point(m, c1)
    y = _point(m, c2)
    u = m.from_coords(x, c3[: m.dim])
    v = m.from_coords(x, c4[: m.dim])
    tu = m.transport(x, y, u)
    tv = m.transport(x, y, v)
    assert np.isclose(m.inner(y, tu, tv), m.inner(x, u, v), atol=1e-8, rtol=1e-8)
    # the transported vectors are tangent at y: coordinates round-trip
    assert _close(m.from_coords(y, m.to_coords(y, tu)), tu, 1e-8)
    # transport along the geodesic maps its velocity to its velocity: Log_x(y) -> -Log_y(x)
    assert _close(m.transport(x, y, m.log(x, y)), -m.log(y, x), 1e-7)
    # transport_matrix agrees with transport
    mat = m.transport_matrix(x, y)
    assert _close(mat @ c3[: m.dim], m.to_coords(y, tu), 1e-8)


@pytest.mark.parametrize("m", MANIFOLDS, ids=IDS)
@settings(max_examples=30, deadline=None)
@given(cs=arrays(np.float64, (5, 2, 7), elements=st.floats(-1.0, 1.0, allow_nan=False)))
def test_batched_equals_looped_and_on_manifold(m: Manifold, cs: np.ndarray) -> None:
    xs = np.stack([_point(m, c[0]) for c in cs])
    ys = np.stack([_point(m, c[1]) for c in cs])
    vs = m.log(xs, ys)
    for fn, args in [
        (m.log, (xs, ys)),
        (m.exp, (xs, vs)),
        (m.transport, (xs, ys, vs)),
        (m.dist, (xs, ys)),
        (m.log_coords, (xs, ys)),
        (m.to_coords, (xs, vs)),
    ]:
        batched = fn(*args)
        looped = np.stack([fn(*(a[i] for a in args)) for i in range(len(cs))])
        assert _close(batched, looped, 1e-10), fn.__name__
    out = m.exp(xs, vs)
    assert np.all(m.violation(out) < 1e-10)
    assert np.all(m.belongs(out))


@pytest.mark.parametrize("m", MANIFOLDS, ids=IDS)
def test_violation_flags_bad_points(m: Manifold) -> None:
    x = m.identity()
    assert m.violation(x) == 0.0
    bad = np.full(m.point_shape, np.nan)
    assert m.violation(bad) == np.inf
    if isinstance(m, Sphere):
        assert not m.belongs(2.0 * x)
    if isinstance(m, SPD):
        neg = -np.eye(m.n)
        assert not m.belongs(neg)
        asym = np.eye(m.n)
        asym[0, -1] = 0.5
        assert not m.belongs(asym)


def test_unit_quaternion_conventions() -> None:
    m = UnitQuaternion()
    g = quat_exp(np.array([0.1, -0.4, 0.3]))
    w = np.array([0.2, 0.1, -0.5])
    # Exp_g(w) = exp(w) * g and Log_g(q) = log(q * conj(g)), half angle
    assert np.allclose(m.exp_coords(g, w), quat_multiply(quat_exp(w), g))
    assert np.allclose(m.log_coords(g, m.exp_coords(g, w)), w)
    q = quat_exp(np.array([0.0, 0.0, 0.3]))
    rot = quat_to_matrix(q)
    angle = np.arccos((np.trace(rot) - 1) / 2)
    assert np.isclose(angle, 2 * 0.3)  # the rotation angle is twice |log q|
    assert np.allclose(quat_from_matrix(rot), q)
    assert np.allclose(quat_log(quat_multiply(q, quat_conjugate(q))), 0.0)
    # quaternions are (w, x, y, z): a rotation about z by 0.6 rad
    assert np.allclose(rot[:2, :2], [[np.cos(0.6), -np.sin(0.6)], [np.sin(0.6), np.cos(0.6)]])


def test_mandel_is_isometric() -> None:
    rng = np.random.default_rng(0)
    a = rng.normal(size=(4, 3, 3))
    a = a + np.swapaxes(a, 1, 2)
    v = mandel(a)
    assert v.shape == (4, 6)
    assert np.allclose(np.linalg.norm(v, axis=1), np.linalg.norm(a, axis=(1, 2)))
    assert np.allclose(mandel_inverse(v), a)
    assert np.allclose(mandel(np.array([[1.0, 2.0], [2.0, 3.0]])), [1.0, 3.0, 2.0 * np.sqrt(2.0)])
    with pytest.raises(ValueError, match="Mandel vector of length 4"):
        mandel_inverse(np.zeros(4))


def test_mean_of_symmetric_points_is_the_centre() -> None:
    m = Sphere(2)
    c = np.array([0.3, -0.2])
    x = m.exp_coords(m.identity(), np.stack([c, -c]))
    assert np.allclose(m.mean(x), m.identity(), atol=1e-10)
    spd = SPD(2)
    a, b = np.diag([2.0, 1.0]), np.diag([0.5, 4.0])
    assert np.allclose(spd.mean(np.stack([a, b])), np.diag([1.0, 2.0]), atol=1e-10)


# ------------------------------------------------- what each manifold knows about itself
@pytest.mark.parametrize("m", MANIFOLDS, ids=IDS)
def test_spec_round_trips_through_json(m: Manifold) -> None:
    spec = m.to_spec()
    rebuilt = Manifold.from_spec(json.loads(json.dumps(spec)))
    assert type(rebuilt) is type(m) and repr(rebuilt) == repr(m)
    assert rebuilt.to_spec() == spec


@settings(max_examples=30, deadline=None)
@given(n=st.integers(1, 12), kind=st.sampled_from([Euclidean, Sphere, SPD]))
def test_spec_of_every_size_round_trips(n: int, kind: type) -> None:
    m = kind(n)
    assert repr(Manifold.from_spec(m.to_spec())) == repr(m)


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ([1, 2], "must be a JSON object"),
        (
            {"type": "Torus"},
            r"unknown manifold type 'Torus'; expected one of "
            r"\['Euclidean', 'Product', 'SPD', 'Sphere', 'UnitQuaternion'\]",
        ),
        ({"type": "Sphere", "n": 0}, "the size n of Sphere must be a whole number >= 1, got 0"),
        ({"type": "SPD", "n": 2.5}, "the size n of SPD must be a whole number"),
        ({"type": "Euclidean", "n": True}, "the size n of Euclidean must be a whole number"),
        ({"type": "Euclidean", "n": 10**9}, r"Euclidean\(1000000000\) is larger than 1000"),
        ({"type": "Product", "factors": [{"type": "UnitQuaternion"}]}, "at least two factors"),
        (
            {"type": "Product", "factors": [{"type": "Product", "factors": []}, {"type": "UnitQuaternion"}]},
            "not nested",
        ),
    ],
)
def test_from_spec_names_what_is_wrong(spec: object, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        Manifold.from_spec(spec)


def test_a_subclass_without_its_own_spec_type_has_no_spec() -> None:
    class Plane(Manifold):  # only what to_spec needs
        exp = log = transport = inner = to_coords = from_coords = violation = identity = None  # type: ignore[assignment]

    with pytest.raises(ValueError, match="does not set spec_type"):
        Plane().to_spec()


@pytest.mark.parametrize("m", MANIFOLDS, ids=IDS)
@settings(max_examples=30, deadline=None)
@given(cs=arrays(np.float64, (3, 7), elements=st.floats(-1.0, 1.0, allow_nan=False)))
def test_parts_and_split_rebuild_the_point(m: Manifold, cs: np.ndarray) -> None:
    xs = np.stack([_point(m, c) for c in cs])
    parts = m.parts(xs)
    if isinstance(m, Product):
        assert [f for f, _ in parts] == list(m.factors)
        assert _close(m.join(m.split(xs)), xs, 0.0)
        assert all(_close(p, s, 0.0) for (_, p), s in zip(parts, m.split(xs)))
    else:
        assert len(parts) == 1 and parts[0][0] is m and _close(parts[0][1], xs, 0.0)
    for f, p in parts:
        assert p.shape == (3, *f.point_shape)


def _other_representative(m: Manifold, x: np.ndarray) -> np.ndarray:
    """Another array for the same point where there is one (``-q`` for quaternion parts)."""
    if isinstance(m, Product):
        return m.join([_other_representative(f, p) for f, p in m.parts(x)])
    return -x if isinstance(m, UnitQuaternion) else x


@pytest.mark.parametrize("m", MANIFOLDS, ids=IDS)
@settings(max_examples=40, deadline=None)
@given(c1=coords, c2=coords)
def test_canonical_is_the_nearest_representative(m: Manifold, c1: np.ndarray, c2: np.ndarray) -> None:
    base, x = _point(m, c1), _point(m, c2)
    other = _other_representative(m, x)
    for rep in (x, other):
        chosen = m.canonical(base, rep)
        assert _close(m.canonical(base, chosen), chosen, 0.0)  # idempotent
        assert m.dist(base, chosen) <= min(m.dist(base, x), m.dist(base, other)) + 1e-12
        assert _close(m.canonical(x, chosen), x, 0.0)  # the same point as x


@pytest.mark.parametrize("m", MANIFOLDS, ids=IDS)
@settings(max_examples=40, deadline=None)
@given(
    cs=arrays(np.float64, (8, 7), elements=st.floats(-0.3, 0.3, allow_nan=False)),
    flips=arrays(np.bool_, 8),
    cref=coords,
)
def test_make_continuous_picks_neighbouring_representatives(
    m: Manifold, cs: np.ndarray, flips: np.ndarray, cref: np.ndarray
) -> None:
    path = np.stack([_point(m, c) for c in np.cumsum(cs, axis=0)])
    scrambled = np.stack([_other_representative(m, x) if f else x for x, f in zip(path, flips)])
    out = m.make_continuous(scrambled)
    assert out.shape == path.shape and out is not scrambled
    for t in range(len(out)):
        assert _close(m.canonical(scrambled[t], out[t]), scrambled[t], 0.0)  # the same points
    for t in range(len(out) - 1):
        assert _close(m.canonical(out[t], out[t + 1]), out[t + 1], 0.0)  # each nearest the one before
    assert _close(m.make_continuous(out), out, 0.0)
    # the first sample is kept; with a reference the whole path turns so its end is nearest it
    assert _close(out[0], scrambled[0], 0.0)
    ref = _point(m, cref)
    turned = m.make_continuous(scrambled, ref)
    assert _close(m.canonical(ref, turned[-1]), turned[-1], 0.0)
    for t in range(len(out) - 1):
        assert _close(m.canonical(turned[t], turned[t + 1]), turned[t + 1], 0.0)


@settings(max_examples=40, deadline=None)
@given(cs=arrays(np.float64, (10, 3), elements=st.floats(-0.3, 0.3, allow_nan=False)), flips=arrays(np.bool_, 10))
def test_quat_continuous_undoes_sign_flips(cs: np.ndarray, flips: np.ndarray) -> None:
    q = quat_exp(np.cumsum(cs, axis=0))
    scrambled = np.where(flips[:, None], -q, q)
    signs = np.where(flips[0], -1.0, 1.0)
    assert _close(quat_continuous(scrambled), signs * q, 0.0)
    assert _close(quat_continuous(scrambled, previous=q[0] if flips[0] else -q[0]), -signs * q, 0.0)
    # one quaternion of a stream: the representative nearest the previous sample
    assert _close(quat_continuous(scrambled[3], previous=q[2]), q[3], 0.0)
    with pytest.raises(ValueError, match=r"shape \(L, 4\) or \(4,\)"):
        quat_continuous(np.zeros((5, 3)))


@pytest.mark.parametrize("m", MANIFOLDS, ids=IDS)
@settings(max_examples=40, deadline=None)
@given(c1=coords, c2=coords)
def test_near_cut_locus_only_at_antipodes_of_sphere_parts(m: Manifold, c1: np.ndarray, c2: np.ndarray) -> None:
    base, x = _point(m, c1), _point(m, c2)  # at most MAX_NORM < pi - margin apart
    assert not m.near_cut_locus(base, x, 1e-6)
    assert not m.near_cut_locus(base, base, 1e-6)
    batch = m.near_cut_locus(np.stack([base, base]), np.stack([x, base]), 1e-6)
    assert batch.shape == (2,) and not batch.any()
    antipode = (
        m.join([-b if isinstance(f, Sphere) else b for f, b in m.parts(base)]) if isinstance(m, Product) else -base
    )
    has_sphere_part = any(isinstance(f, Sphere) for f, _ in m.parts(base))
    if has_sphere_part:
        assert m.near_cut_locus(base, antipode, 1e-6)
        assert m.near_cut_locus(np.stack([base, base]), np.stack([x, antipode]), 1e-6).tolist() == [False, True]
    elif isinstance(m, Euclidean):
        assert not m.near_cut_locus(base, antipode, 1e-6)
    assert not m.near_cut_locus(base, np.full(m.point_shape, np.nan), 1e-6)


def _spoiled(m: Manifold, x: np.ndarray, amount: float, spd: bool = True) -> np.ndarray:
    """``x`` moved off the manifold: spheres scaled by ``1 + amount``, SPD made indefinite by
    ``amount`` (if ``spd``), Euclidean unchanged (every finite point is on it)."""
    if isinstance(m, Product):
        return m.join([_spoiled(f, p, amount, spd) for f, p in m.parts(x)])
    if isinstance(m, Sphere):
        return x * (1.0 + amount)
    if isinstance(m, SPD) and spd:
        return x - (np.linalg.eigvalsh(x)[0] + amount) * np.eye(m.n)
    return x


@pytest.mark.parametrize("m", MANIFOLDS, ids=IDS)
@settings(max_examples=30, deadline=None)
@given(cs=arrays(np.float64, (4, 7), elements=st.floats(-1.0, 1.0, allow_nan=False)))
def test_input_problem_names_the_first_sample_off_the_manifold(m: Manifold, cs: np.ndarray) -> None:
    xs = np.stack([_point(m, c) for c in cs])
    assert m.input_problem(xs) is None
    assert _close(m.projection(xs), xs, 1e-12)
    # sensor round-off passes and is cleaned up by the projection
    rounded = xs.copy()
    rounded[1] = _spoiled(m, xs[1], 1e-4, spd=False)
    assert m.input_problem(rounded) is None
    assert np.all(m.violation(m.projection(rounded)) < 1e-9)
    bad = xs.copy()
    bad[2], bad[3] = _spoiled(m, xs[2], 0.1), _spoiled(m, xs[3], 0.1)
    problem = m.input_problem(bad)
    if isinstance(m, Euclidean):
        assert problem is None
    else:
        assert problem is not None and problem[0] == 2
        assert ("has norm" in problem[1]) or ("not symmetric positive definite" in problem[1])
        if isinstance(m, Product):
            assert problem[1].startswith(f"({m.factors[0]!r} part) ") or problem[1].startswith(
                f"({m.factors[1]!r} part) "
            )
