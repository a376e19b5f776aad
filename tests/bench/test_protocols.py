"""The second protocol (DTWD, perturbed starts), the Euclidean baselines' rollouts, parallel runs."""

from __future__ import annotations

import numpy as np
import pytest

from sdsrm.bench.methods import make_method
from sdsrm.bench.rlasa import dtw_distance, evaluate, perturbed_starts, run_rlasa, summarise
from sdsrm.datasets import riemannian_lasa
from sdsrm.manifolds import Euclidean, UnitQuaternion


def _naive_dtw(cost: np.ndarray) -> float:
    n, m = cost.shape
    acc = np.full((n + 1, m + 1), np.inf)
    acc[0, 0] = 0.0
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            acc[i, j] = cost[i - 1, j - 1] + min(acc[i - 1, j - 1], acc[i - 1, j], acc[i, j - 1])
    return float(acc[n, m] / n)


def test_dtw_matches_the_textbook_recursion() -> None:
    rng = np.random.default_rng(0)
    for n, m in ((1, 1), (2, 7), (9, 3), (25, 25)):
        x, y = rng.normal(size=(n, 3)), rng.normal(size=(m, 3))
        cost = np.linalg.norm(x[:, None] - y[None], axis=-1)
        assert dtw_distance(Euclidean(3), x, y) == pytest.approx(_naive_dtw(cost), rel=1e-12)


def test_dtw_ignores_timing_but_not_shape() -> None:
    m = UnitQuaternion()
    t = np.linspace(0.0, 1.0, 101)
    path = np.column_stack([0.5 * (1 - t), 0.2 * np.sin(3 * t), np.zeros_like(t)])
    slow = np.column_stack([0.5 * (1 - t**2), 0.2 * np.sin(3 * t**2), np.zeros_like(t)])  # same curve, other timing
    q, q_slow = m.exp_coords(m.identity(), path), m.exp_coords(m.identity(), slow)
    mean_geodesic = float(np.mean(m.dist(q, q_slow)))
    assert dtw_distance(m, q, q) < 1e-12
    assert dtw_distance(m, q, q_slow) < 0.1 * mean_geodesic
    other = m.exp_coords(m.identity(), path + np.array([0.0, 0.0, 0.05]))
    assert dtw_distance(m, q, other) == pytest.approx(0.05, rel=0.1)  # a parallel offset counts in full
    assert dtw_distance(m, q, np.full_like(q, np.nan)) == np.inf


def test_perturbed_starts_are_seeded_and_at_the_distance() -> None:
    for man in ("uq", "spd"):
        data = riemannian_lasa("Angle", man)
        starts, which = perturbed_starts(data, 10, 0.1, seed=0)
        again, _ = perturbed_starts(data, 10, 0.1, seed=0)
        np.testing.assert_array_equal(starts, again)
        assert not np.allclose(perturbed_starts(data, 10, 0.1, seed=1)[0], starts)
        assert list(which) == [i % 4 for i in range(10)]
        coords = data.manifold.log_coords(data.goal, starts)
        firsts = np.stack([data.tangent[k][0] for k in which])
        np.testing.assert_allclose(np.linalg.norm(coords - firsts, axis=1), 0.1 * data.error_scale, rtol=1e-9)


def test_perturbed_protocol_separates_replay_from_generalisation() -> None:
    data = riemannian_lasa("Angle", "uq")
    res = evaluate(make_method("SDS-RM", data.manifold), data, long_factor=2)
    assert len(res.perturbed_rmse) == 10 and len(res.dtwd) == 4
    # From a start 0.1 away the time-indexed error cannot be below the decaying offset it starts with.
    assert np.mean(res.perturbed_rmse) > np.mean(res.rmse)
    assert all(res.converged_perturbed(0.05))


@pytest.mark.parametrize(("name", "manifold"), [("DS+Normalize", "uq"), ("DS+Cholesky", "spd"), ("SDS-RM", "uq")])
def test_eq11_rollouts_stay_on_the_manifold(name: str, manifold: str) -> None:
    data = riemannian_lasa("Angle", manifold)
    starts = np.stack([d[0] for d in data.demos[:2]])
    for rollout in ("eq11-gmr", "eq11-newton", "open-loop"):
        y = (
            make_method(name, data.manifold, rollout=rollout)
            .fit(data.demos, data.dt)
            .reproduce_many(starts, 40, data.dt)
        )
        assert y.shape == (2, 40, *data.manifold.point_shape)
        assert np.all(data.manifold.belongs(y))
        np.testing.assert_allclose(y[:, 0], starts, atol=1e-12)
    with pytest.raises(ValueError, match="unknown rollout 'x'; valid: stateful"):
        make_method(name, data.manifold, rollout="x")


SLICE = dict(motions=["Angle"], methods=["SDS-RM", "FDM"], long_factor=2, n_perturbed=3, progress=False)


def _numbers(results: dict) -> dict:
    s = summarise(results)
    return {(man, name): (e["per_motion"], e["perturbed"]) for man, by in s.items() for name, e in by.items()}


@pytest.fixture(scope="module")
def serial_numbers() -> dict:
    results, _ = run_rlasa(["spd"], **SLICE)
    return _numbers(results)


def _strip_tt(numbers: dict) -> dict:
    return {k: ({mo: (pm["rmse"], pm["dtwd"]) for mo, pm in per.items()}, pert) for k, (per, pert) in numbers.items()}


def test_joblib_processes_give_the_serial_numbers(serial_numbers: dict) -> None:
    pytest.importorskip("joblib")
    results, _ = run_rlasa(["spd"], **SLICE, n_jobs=2, backend="loky")
    assert _strip_tt(_numbers(results)) == _strip_tt(serial_numbers)


def test_dask_cluster_gives_the_serial_numbers(serial_numbers: dict) -> None:
    distributed = pytest.importorskip("distributed")
    pytest.importorskip("joblib")
    with distributed.LocalCluster(
        n_workers=1, processes=False, threads_per_worker=1, dashboard_address=None
    ) as cluster:
        results, _ = run_rlasa(["spd"], **SLICE, n_jobs=-1, backend="dask", scheduler=cluster.scheduler_address)
    got = _numbers(results)
    assert _strip_tt(got) == _strip_tt(serial_numbers)
    assert all(pm["tt"] > 0.0 for per, _ in got.values() for pm in per.values())  # timed on the worker


def test_backend_errors() -> None:
    with pytest.raises(ValueError, match="needs the address of a running scheduler"):
        run_rlasa(["uq"], **SLICE, backend="dask")
    with pytest.raises(ValueError, match="unknown backend 'mpi'"):
        run_rlasa(["uq"], **SLICE, backend="mpi")
