"""SDSRM: reproduction, convergence from random starts, goal switching, save/load, bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sdsrm import SDSRM, DemoError, NotFittedError
from sdsrm.manifolds import SPD, Euclidean, Manifold, Product, Sphere, UnitQuaternion

from .conftest import far_distance, goal_of, random_points, synthetic_demos

DT = 0.03


def _fit(m: Manifold, **kw) -> tuple[SDSRM, list[np.ndarray]]:
    demos = synthetic_demos(m)
    return SDSRM(m, n_components=8, **kw).fit(demos, DT), demos


def _assert_on_manifold(m: Manifold, path: np.ndarray) -> None:
    if isinstance(m, Product):
        for f, part in zip(m.factors, m.split(path)):
            _assert_on_manifold(f, part)
        return
    flat = path.reshape(-1, *m.point_shape)
    if isinstance(m, Sphere):
        assert np.max(np.abs(np.linalg.norm(flat, axis=-1) - 1.0)) <= 1e-12
    if isinstance(m, SPD):
        assert np.all(np.linalg.eigvalsh(flat)[:, 0] > 0.0)
        assert np.array_equal(flat, np.swapaxes(flat, 1, 2))
    assert np.all(np.isfinite(flat))


def test_reproduces_the_demonstrations(manifold: Manifold) -> None:
    model, demos = _fit(manifold)
    starts = np.stack([d[0] for d in demos])
    paths = model.rollout(starts, len(demos[0]))
    assert paths.shape == (len(demos), len(demos[0]), *manifold.point_shape)
    assert np.array_equal(paths[:, 0], starts)
    g = model.goal_
    for d, p in zip(demos, paths):
        err = np.linalg.norm(manifold.log_coords(g, p) - manifold.log_coords(g, d), axis=-1)
        scale = np.linalg.norm(manifold.log_coords(g, d[0]))
        # GMR blends local linear maps, and these demos start slowly where the base DS is fastest:
        # ~5-17 % of the motion is its accuracy here (LASA: ~8 %); a broken map gives ~100 %.
        assert np.sqrt(np.mean(err**2)) < 0.2 * scale
    assert np.allclose(manifold.log_coords(g, g), 0.0)


def test_psi_is_zero_at_the_origin_exactly(manifold: Manifold) -> None:
    model, _ = _fit(manifold)
    zero = np.zeros(manifold.dim)
    assert np.array_equal(model.psi(zero), zero)
    assert np.array_equal(model.psi_inverse_gmr(zero), zero)


def test_converges_from_200_random_starts(manifold: Manifold) -> None:
    model, _ = _fit(manifold)
    g = model.goal
    starts = random_points(manifold, g, 200, seed=7, max_dist=far_distance(manifold))
    d0 = manifold.dist(g[None], starts)
    paths = model.rollout(starts, 1500)  # 15 demo durations
    _assert_on_manifold(manifold, paths)
    d_end = manifold.dist(g[None], paths[:, -1])
    assert np.all(d_end < 1e-6 * np.maximum(d0, 1.0)), np.max(d_end)
    # and it gets there the whole way: the distance has shrunk to 1 % halfway
    assert np.all(manifold.dist(g[None], paths[:, 750]) < 0.01 * np.maximum(d0, 1.0))


def test_goal_switching_converges_to_the_new_goal_and_keeps_the_shape(manifold: Manifold) -> None:
    model, demos = _fit(manifold)
    old_goal = model.goal
    x0 = demos[0][0]
    old = model.rollout(x0, 101)
    new_goal = manifold.exp_coords(old_goal, np.linspace(0.3, -0.1, manifold.dim))
    model.goal = new_goal
    assert np.allclose(model.goal, new_goal)
    starts = random_points(manifold, new_goal, 200, seed=3, max_dist=far_distance(manifold))
    paths = model.rollout(starts, 1500)
    _assert_on_manifold(manifold, paths)
    assert np.all(manifold.dist(new_goal[None], paths[:, -1]) < 1e-6)
    # the start that corresponds to x0 under the switch reproduces the same chart trajectory
    moved_start = model.from_chart(model.to_chart(x0) * 0 + _chart(model, old_goal, x0))
    moved = model.rollout(moved_start, 101)
    assert np.allclose(model.to_chart(moved), _chart(model, old_goal, old), atol=1e-9)


def _chart(model: SDSRM, goal: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Chart coordinates of ``x`` for the model's original goal."""
    return model.manifold.log_coords(goal, x) if model.tangent_space == "goal" else x


def test_stateful_steps_equal_the_vectorised_rollout(manifold: Manifold) -> None:
    model, demos = _fit(manifold)
    starts = np.stack([d[0] for d in demos])
    rep = model.start(starts)
    stepped = [starts] + [rep.step() for _ in range(30)]
    assert np.allclose(np.stack(stepped, axis=1), model.rollout(starts, 31), atol=1e-12)
    # open loop too
    rep = model.start(starts, mode="open_loop")
    stepped = [starts] + [rep.step() for _ in range(30)]
    assert np.allclose(np.stack(stepped, axis=1), model.rollout(starts, 31, mode="open_loop"), atol=1e-12)


def test_stateless_step_and_velocity_agree_with_the_flow(manifold: Manifold) -> None:
    model, demos = _fit(manifold)
    x = demos[1][10]
    v = model.velocity(x)
    assert v.shape == (manifold.dim,)
    h = 1e-5
    moved = model.to_chart(model.step(x, h)) - model.to_chart(x)
    assert np.allclose(moved / h, v, rtol=1e-3, atol=1e-6 * np.linalg.norm(v))
    batched = model.velocity(np.stack([x, demos[2][5]]))
    assert np.allclose(batched[0], v)


def test_closed_loop_recovers_from_a_push(manifold: Manifold) -> None:
    model, demos = _fit(manifold)
    rep = model.start(demos[0][0])
    for _ in range(20):
        rep.step()
    pushed = manifold.exp_coords(rep.point, np.full(manifold.dim, 0.1))
    x = rep.step(measured=pushed)
    # the next point continues from the pushed state, not from where the plan was
    assert manifold.dist(x, pushed) < manifold.dist(x, model.rollout(demos[0][0], 22)[-1])
    for _ in range(2000):
        x = rep.step()
    assert manifold.dist(x, model.goal) < 1e-6


def test_save_load_round_trip(tmp_path: Path, manifold: Manifold) -> None:
    model, demos = _fit(manifold, tangent_space="fixed" if isinstance(manifold, Sphere) else "goal")
    model.goal = manifold.exp_coords(model.goal, np.full(manifold.dim, 0.05))
    path = tmp_path / "model.npz"
    model.save(path)
    loaded = SDSRM.load(path)
    assert repr(loaded) == repr(model)
    x0 = np.stack([d[0] for d in demos])
    assert np.array_equal(loaded.rollout(x0, 50), model.rollout(x0, 50))
    assert np.array_equal(loaded.goal, model.goal)
    # no pickle inside
    with np.load(path, allow_pickle=False) as data:
        assert all(data[k].dtype != object for k in data.files)


def test_inverse_variants(manifold: Manifold) -> None:
    demos = synthetic_demos(manifold)
    exact = SDSRM(manifold, 8, inverse_prior=0.0).fit(demos, DT)
    # points that have an exact preimage by construction: psi of base states along the demos
    base = exact.to_chart(np.stack([d[0] for d in demos]))[:, None, :] * np.linspace(1.0, 0.02, 12)[None, :, None]
    b = exact.psi(base.reshape(-1, manifold.dim))
    a, r = exact.psi_inverse(b)
    assert np.allclose(exact.psi(a) + r, b, atol=1e-12)
    # Newton is local and a GMR need not be injective: almost all, not all, roots are found
    found = np.linalg.norm(r, axis=1) < 1e-8 * exact.scale_
    assert found.mean() >= 0.95
    assert np.allclose(exact.psi(a[found]), b[found], atol=1e-8 * exact.scale_)
    b = b[::4]
    swapped = SDSRM(manifold, 8, inverse="gmr").fit(demos, DT)
    a_gmr, r_gmr = swapped.psi_inverse(b)
    assert np.allclose(a_gmr, swapped.psi_inverse_gmr(b))
    assert np.allclose(swapped.psi(a_gmr) + r_gmr, b)


def test_fixed_tangent_space_reproduces_too() -> None:
    m = Sphere(2)
    demos = synthetic_demos(m)
    model = SDSRM(m, 8, tangent_space="fixed").fit(demos, DT)
    paths = model.rollout(np.stack([d[0] for d in demos]), 101)
    assert np.all(m.dist(np.stack([d[-1] for d in demos]), paths[:, -1]) < 0.1)
    assert np.all(m.dist(model.goal[None], model.rollout(paths[:, 0], 1000)[:, -1]) < 1e-6)


def test_end_points_are_brought_to_a_common_goal() -> None:
    m = UnitQuaternion()
    demos = synthetic_demos(m)
    shifted = [m.exp_coords(d, np.full(3, 0.02 * i)) for i, d in enumerate(demos)]
    model = SDSRM(m, 8).fit(shifted, DT)
    ends = np.stack([d[-1] for d in shifted])
    assert np.allclose(model.goal_, m.mean(ends), atol=1e-9)
    paths = model.rollout(np.stack([d[0] for d in shifted]), 400)
    assert np.all(m.dist(model.goal_[None], paths[:, -1]) < 1e-3)


def test_quaternion_sign_flips_are_repaired() -> None:
    m = UnitQuaternion()
    demos = synthetic_demos(m)
    flipped = [d.copy() for d in demos]
    flipped[0][40:] *= -1.0  # a sign jump as from a rotation-matrix conversion
    flipped[1] *= -1.0  # a whole demo in the other hemisphere
    a = SDSRM(m, 8).fit(demos, DT)
    b = SDSRM(m, 8).fit(flipped, DT)
    assert np.allclose(a.goal_, b.goal_)
    assert np.allclose(a.rollout(demos[2][0], 60), b.rollout(demos[2][0], 60))


# ------------------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "make, match",
    [
        (lambda d: [d[0], d[1][:, :3]], r"demo 1 has shape \(101, 3\); UnitQuaternion\(\) expects \(L, 4\)"),
        (lambda d: [d[0], d[1][:1]], "demo 1 has 1 sample"),
        (lambda d: [d[0], np.where(np.arange(101)[:, None] == 17, np.nan, d[1])], "demo 1, sample 17 contains NaN"),
        (lambda d: [d[0], d[1] * np.where(np.arange(101)[:, None] == 5, 1.2, 1.0)], "demo 1, sample 5 has norm 1.2"),
        (lambda d: [], "no demonstrations"),
        (lambda d: [d[0], "abc"], "demo 1"),
    ],
)
def test_bad_demos_are_named(make, match: str) -> None:
    demos = synthetic_demos(UnitQuaternion())
    with pytest.raises(DemoError, match=match):
        SDSRM(UnitQuaternion()).fit(make(demos), DT)


def test_spd_input_must_be_spd() -> None:
    m = SPD(2)
    demos = synthetic_demos(m)
    bad = demos[2].copy()
    bad[8] = np.array([[1.0, 2.0], [2.0, 1.0]])  # indefinite
    with pytest.raises(DemoError, match="demo 2, sample 8 is not symmetric positive definite"):
        SDSRM(m).fit([demos[0], demos[1], bad], DT)
    asym = demos[0].copy()
    asym[3, 0, 1] += 0.1
    with pytest.raises(DemoError, match="demo 0, sample 3"):
        SDSRM(m).fit([asym], DT)


def test_other_bad_input() -> None:
    m = UnitQuaternion()
    demos = synthetic_demos(m)
    for dt in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="dt must be a positive number"):
            SDSRM(m).fit(demos, dt)
    with pytest.raises(ValueError, match="n_components=500 is more than the 404 samples"):
        SDSRM(m, n_components=500).fit(demos, DT)
    model = SDSRM(m)
    for call in (lambda: model.rollout(demos[0][0], 10), lambda: model.velocity(demos[0][0]), lambda: model.goal):
        with pytest.raises(NotFittedError, match="not fitted"):
            call()
    model.fit(demos, DT)
    # -goal is the goal's rotation: the reproduction stays there
    assert np.allclose(model.rollout(-model.goal, 10), model.goal, atol=1e-12)
    sphere = SDSRM(Sphere(2), 8).fit(synthetic_demos(Sphere(2)), DT)
    with pytest.raises(ValueError, match="start 0 is antipodal to the goal"):
        sphere.rollout(-sphere.goal, 10)
    with pytest.raises(ValueError, match=r"x0\[1\] contains NaN"):
        model.rollout(np.stack([demos[0][0], np.full(4, np.nan)]), 10)
    with pytest.raises(ValueError, match="not on UnitQuaternion"):
        model.rollout(np.array([1.0, 1.0, 0.0, 0.0]), 10)
    with pytest.raises(ValueError, match=r"x0 has shape \(3,\); UnitQuaternion\(\) expects"):
        model.rollout(np.zeros(3), 10)
    with pytest.raises(ValueError, match="goal"):
        model.goal = np.array([2.0, 0, 0, 0])
    s2 = Sphere(2)
    with pytest.raises(ValueError, match="demo 0, sample 0 is antipodal"):
        SDSRM(s2).fit([np.stack([-goal_of(s2), goal_of(s2)]), synthetic_demos(s2)[1]], DT, goal=goal_of(s2))
    with pytest.raises(ValueError, match="not an sdsrm model file"):
        np.savez("/tmp/not_a_model.npz", x=np.zeros(2))
        SDSRM.load("/tmp/not_a_model.npz")


def test_euclidean_goal_switch_is_a_translation() -> None:
    m = Euclidean(3)
    model, demos = _fit(m)
    x0 = demos[0][0]
    before = model.rollout(x0, 60)
    shift = np.array([0.5, -0.2, 0.1])
    model.goal = model.goal + shift
    after = model.rollout(x0 + shift, 60)
    assert np.allclose(after, before + shift, atol=1e-12)


def test_psi_jacobian_and_inverse_match_finite_differences(manifold: Manifold) -> None:
    demos = synthetic_demos(manifold)
    model = SDSRM(manifold, 8, inverse_prior=0.0).fit(demos, DT)
    a = model.to_chart(np.stack([d[k] for d in demos for k in (5, 40, 80)]))
    _, jac = model.psi_with_jacobian(a)
    eps = 1e-6 * model.scale_
    eye = np.eye(manifold.dim)
    fd = np.stack([(model.psi(a + eps * e) - model.psi(a - eps * e)) / (2 * eps) for e in eye], axis=-1)
    assert np.max(np.abs(jac - fd)) < 1e-5 * max(1.0, np.max(np.abs(fd)))
    # d psi^-1 / db = J_psi(a)^-1 at b = psi(a), where psi^-1 is the exact Newton inverse
    b = model.psi(a)
    inv_fd = np.stack(
        [
            (model.psi_inverse(b + eps * e, prior=a)[0] - model.psi_inverse(b - eps * e, prior=a)[0]) / (2 * eps)
            for e in eye
        ],
        axis=-1,
    )
    ok = np.linalg.cond(jac) < 1e4  # where psi is well conditioned its inverse is smooth
    assert ok.mean() > 0.5
    exact_inv = np.linalg.inv(jac[ok])
    rel = np.linalg.norm(inv_fd[ok] - exact_inv, axis=(1, 2)) / np.linalg.norm(exact_inv, axis=(1, 2))
    assert np.all(rel < 1e-3), rel.max()


def test_product_input_is_checked_per_factor_and_made_continuous() -> None:
    m = Product(Euclidean(3), UnitQuaternion())
    demos = synthetic_demos(m)
    bad = demos[1].copy()
    bad[7, 3:] *= 1.5
    with pytest.raises(DemoError, match=r"demo 1, sample 7 \(UnitQuaternion\(\) part\) has norm 1.5"):
        SDSRM(m, 8).fit([demos[0], bad], DT)
    flipped = demos[2].copy()
    flipped[30:, 3:] *= -1.0  # a quaternion sign jump inside the pose demo
    a = SDSRM(m, 8).fit(demos, DT)
    b = SDSRM(m, 8).fit([demos[0], demos[1], flipped, demos[3]], DT)
    assert np.allclose(a.rollout(demos[0][0], 50), b.rollout(demos[0][0], 50))


def test_speed_limit_holds_and_the_motion_still_converges(manifold: Manifold) -> None:
    model, demos = _fit(manifold)
    assert model.max_demo_speed_ == pytest.approx(
        max(np.max(np.linalg.norm(np.diff(model.to_chart(d), axis=0), axis=1)) for d in demos) / DT, rel=1e-6
    )
    starts = np.concatenate(
        [
            np.stack([d[0] for d in demos]),
            random_points(manifold, model.goal, 6, seed=3, max_dist=far_distance(manifold)),
        ]
    )
    limit = 0.3 * model.max_demo_speed_  # tight: acts on every path
    rep = model.start(starts, max_speed=limit)
    chart = [model.to_chart(rep.point)]  # the starts, unit quaternions on the goal's side
    for _ in range(1500):
        rep.step()
        chart.append(model.to_chart(rep.point))
        assert np.all(np.linalg.norm(rep.velocity, axis=-1) <= limit * (1 + 1e-12))
    chart = np.stack(chart)
    steps = np.linalg.norm(np.diff(chart, axis=0), axis=-1)
    assert steps.max() <= limit * DT * (1 + 1e-6)
    assert steps.max() >= 0.99 * limit * DT  # the limit did act
    assert np.all(np.linalg.norm(chart[-1], axis=-1) < 1e-4 * np.linalg.norm(chart[0], axis=-1))
    path = model.start(starts, max_speed=limit).run(40, DT)
    _assert_on_manifold(manifold, path)
    assert np.allclose(model.to_chart(path[:, -1]), chart[39], atol=1e-12)  # run() is the steps
    # A limit that never acts changes nothing: the same steps to the bit, the rollout to round-off.
    loose = model.start(starts, max_speed=1e6 * model.max_demo_speed_).run(60, DT)
    free = model.start(starts)
    stepped = np.stack([free.point] + [free.step() for _ in range(59)], axis=1)
    assert np.array_equal(loose, stepped)
    assert np.allclose(loose, model.rollout(starts, 60), atol=1e-12)


def test_speed_limit_bad_values() -> None:
    model, demos = _fit(Euclidean(3))
    for bad in (0.0, -1.0, np.nan, np.inf):
        with pytest.raises(ValueError, match="max_speed must be a positive number"):
            model.start(demos[0][0], max_speed=bad)
    with pytest.raises(ValueError, match="max_speed needs mode='closed_loop'"):
        model.start(demos[0][0], mode="open_loop", max_speed=1.0)


def test_max_demo_speed_is_saved_and_older_files_load(tmp_path: Path) -> None:
    model, _ = _fit(Euclidean(3))
    arrays = model.to_arrays()
    assert SDSRM.from_arrays(arrays).max_demo_speed_ == model.max_demo_speed_
    import json

    config = json.loads(str(arrays["config"]))
    del config["max_demo_speed_"]  # as written before the field existed
    arrays["config"] = np.array(json.dumps(config))
    assert SDSRM.from_arrays(arrays).max_demo_speed_ is None


def test_t_gates_are_saved_and_older_files_load_with_gaussian_gates(manifold: Manifold) -> None:
    import json

    model, demos = _fit(manifold, gate_dof=30.0)
    x0 = np.stack([d[0] for d in demos])
    arrays = model.to_arrays()
    loaded = SDSRM.from_arrays(arrays)
    assert loaded.gate_dof == 30.0 and np.array_equal(loaded.rollout(x0, 40), model.rollout(x0, 40))
    # the t gates change the map: without them the same mixture rolls out differently
    config = json.loads(str(arrays["config"]))
    del config["gate_dof"]  # as written before the option existed
    arrays["config"] = np.array(json.dumps(config))
    old = SDSRM.from_arrays(arrays)
    assert old.gate_dof is None and not np.allclose(old.rollout(x0, 40), model.rollout(x0, 40), atol=1e-9)
    # and with them the motion converges from random starts, on the manifold
    starts = random_points(manifold, model.goal, 50, seed=4, max_dist=far_distance(manifold))
    path = model.rollout(starts, 800)
    _assert_on_manifold(manifold, path)
    assert np.all(manifold.dist(path[:, -1], model.goal) < 1e-3 * manifold.dist(starts, model.goal))
    with pytest.raises(ValueError, match="gate_dof"):
        SDSRM(manifold, gate_dof=-1.0)
