"""Synthetic demonstrations on every manifold, shared by the core tests."""

from __future__ import annotations

import numpy as np
import pytest

from sdsrm.manifolds import SPD, Euclidean, Manifold, Product, Sphere, UnitQuaternion


def goal_of(m: Manifold) -> np.ndarray:
    """A goal away from the canonical point, so that charts are not trivial."""
    c = np.linspace(0.2, -0.3, m.dim)
    return m.exp_coords(m.identity(), c)


def synthetic_demos(
    m: Manifold, n_demos: int = 4, n_samples: int = 101, seed: int = 0, scale: float = 0.8
) -> list[np.ndarray]:
    """Curved demonstrations converging to :func:`goal_of`, with zero start and end velocity."""
    rng = np.random.default_rng(seed)
    g = goal_of(m)
    s = np.linspace(0.0, 1.0, n_samples)[:, None]
    shape = 1.0 - (3 * s**2 - 2 * s**3)  # smooth 1 -> 0
    bend_dir = rng.normal(size=m.dim)
    bend_dir /= np.linalg.norm(bend_dir)
    demos = []
    start_dir = rng.normal(size=m.dim)
    for _ in range(n_demos):
        c0 = scale * (start_dir / np.linalg.norm(start_dir) + 0.15 * rng.normal(size=m.dim))
        c = c0 * shape + 0.3 * scale * np.sin(np.pi * s) ** 2 * bend_dir
        demos.append(m.exp_coords(g, c))
    return demos


CONVERGENCE_MANIFOLDS = [
    UnitQuaternion(),
    SPD(2),
    SPD(3),
    Euclidean(3),
    Sphere(2),
    Product(Euclidean(3), UnitQuaternion()),
]


@pytest.fixture(params=CONVERGENCE_MANIFOLDS, ids=[repr(m) for m in CONVERGENCE_MANIFOLDS])
def manifold(request: pytest.FixtureRequest) -> Manifold:
    return request.param


def random_points(m: Manifold, centre: np.ndarray, n: int, seed: int, max_dist: float) -> np.ndarray:
    """``n`` points at geodesic distance up to ``max_dist`` from ``centre``, uniform directions."""
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(n, m.dim))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    r = rng.uniform(0.05, 1.0, size=(n, 1)) * max_dist
    base = np.broadcast_to(centre, (n, *m.point_shape))
    v = m.from_coords(base, d)
    v = v / m.norm(base, v).reshape(-1, *([1] * len(m.point_shape))) * r.reshape(-1, *([1] * len(m.point_shape)))
    return m.exp(base, v)


def far_distance(m: Manifold) -> float:
    """How far from the goal random starts go: near the antipode on spheres (170 deg of the 180 deg
    available), several data scales elsewhere."""
    if isinstance(m, Product):
        return 0.9 * np.pi if any(isinstance(f, Sphere) for f in m.factors) else 4.0
    return 0.94 * np.pi if isinstance(m, Sphere) else 4.0
