"""Every bad input the library may meet, one row each: what it is, the call, and the outcome.

An outcome is either :class:`Raises` (that exception type, a message matching the regex: the
message must name the problem) or :class:`Handled` (no exception, and a check that the result
is right). Anything else, another exception, a NaN or a wrong result, fails the row.
"""

from __future__ import annotations

import json
import zipfile
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from unittest import mock

import numpy as np
import pytest

from sdsrm import SDSRM, DemoError, ModelFileError, NotFittedError
from sdsrm.manifolds import SPD, Euclidean, Manifold, Sphere, UnitQuaternion
from sdsrm.skill import PoseSkill

from .conftest import goal_of, random_points, synthetic_demos
from .test_skill import pose_demos

DT = 0.03
UQ = UnitQuaternion()
NAN = float("nan")
INF = float("inf")


@dataclass(frozen=True)
class Raises:
    error: type[BaseException]
    match: str


@dataclass(frozen=True)
class Handled:
    check: Callable[[object], bool]


@dataclass(frozen=True)
class Row:
    what: str
    call: Callable[[Path], object]
    outcome: Raises | Handled


# ------------------------------------------------------------------ fitted things, once
@cache
def demos(m: Manifold) -> tuple[np.ndarray, ...]:
    return tuple(synthetic_demos(m, n_demos=3, n_samples=40))


@cache
def model(m: Manifold) -> SDSRM:
    return SDSRM(m, 5).fit(list(demos(m)), DT)


@cache
def skill() -> PoseSkill:
    ps, qs = pose_demos(n=3, length=40)
    return PoseSkill(n_components=4).fit(ps, qs, 0.02)


def fresh_model(m: Manifold = UQ) -> SDSRM:
    """A copy that a row may change (goal setter) without touching the cached one."""
    return SDSRM.from_arrays(model(m).to_arrays())


def quat_start() -> np.ndarray:
    return demos(UQ)[0][0]


def turned(path: np.ndarray) -> float:
    """Total rotation angle (rad, full angle) along a path of unit quaternions."""
    return float(2.0 * np.sum(UQ.dist(path[:-1], path[1:])))


def same_rotation(p: np.ndarray, q: np.ndarray, atol: float = 1e-9) -> bool:
    return bool(np.all(np.abs(np.abs(np.sum(p * q, axis=-1)) - 1.0) < atol))


def finite_on_manifold(m: Manifold, path: np.ndarray) -> bool:
    return bool(np.all(np.isfinite(path)) and np.all(m.belongs(path.reshape(-1, *m.point_shape), atol=1e-6)))


# ------------------------------------------------------------------------ file crafting
def saved(tmp: Path, obj: SDSRM | PoseSkill | None = None) -> Path:
    path = tmp / "model.npz"
    (obj or model(UQ)).save(path)
    return path


def edited(
    tmp: Path, *, drop: tuple[str, ...] = (), settings: dict | None = None, key: str = "config", **arrays: object
) -> Path:
    """The saved quaternion model with entries dropped, replaced, or its JSON config changed."""
    data = dict(model(UQ).to_arrays())
    if settings is not None:
        cfg = json.loads(str(data[key]))
        cfg.update(settings)
        data[key] = np.array(json.dumps(cfg))
    data.update({k: np.asarray(v) for k, v in arrays.items()})
    for k in drop:
        data.pop(k)
    path = tmp / "edited.npz"
    np.savez(path, **data)
    return path


def edited_skill(tmp: Path, **arrays: object) -> Path:
    with np.load(saved(tmp, skill()), allow_pickle=False) as z:
        data = {k: z[k] for k in z.files}
    data.update({k: np.asarray(v) for k, v in arrays.items()})
    path = tmp / "skill-edited.npz"
    np.savez(path, **data)
    return path


def huge_header(tmp: Path) -> Path:
    """A valid model file plus an array whose header claims 10^11 float64 (800 GB)."""
    path = saved(tmp)
    with zipfile.ZipFile(path, "a") as z, z.open("huge.npy", "w") as fh:
        np.lib.format.write_array_header_1_0(fh, {"descr": "<f8", "fortran_order": False, "shape": (10**11,)})
        fh.write(b"\0" * 64)
    return path


def truncated(tmp: Path) -> Path:
    path = saved(tmp)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    return path


def text_file(tmp: Path, text: str = "goal: 1, 0, 0, 0\n") -> Path:
    path = tmp / "model.npz"
    path.write_text(text)
    return path


def object_array_file(tmp: Path) -> Path:
    path = tmp / "model.npz"
    np.savez(path, config=np.array([{"format": "sdsrm-model"}], dtype=object))
    return path


def non_npy_member(tmp: Path) -> Path:
    path = saved(tmp)
    with zipfile.ZipFile(path, "a") as z:
        z.writestr("readme.txt", "hello")
    return path


def skill_with_part(tmp: Path, part: str, other: SDSRM) -> Path:
    with np.load(saved(tmp, skill()), allow_pickle=False) as z:
        data = {k: z[k] for k in z.files if not k.startswith(part + "/")}
    data.update(other.to_arrays(prefix=part + "/"))
    path = tmp / "skill-part.npz"
    np.savez(path, **data)
    return path


# --------------------------------------------------------------------------- behaviours
def nan_first_candidate() -> SDSRM:
    """The first regulariser's rollouts come out NaN: the second one must win."""
    real = SDSRM.rollout

    def rollout(self: SDSRM, *args: object, **kwargs: object) -> np.ndarray:
        out = real(self, *args, **kwargs)
        return np.full_like(out, np.nan) if self.reg_ == 1e-7 else out

    with mock.patch.object(SDSRM, "rollout", rollout):
        return SDSRM(UQ, 5, reg=(1e-7, 1e-4)).fit(list(demos(UQ)), DT)


def nan_every_candidate() -> SDSRM:
    real = SDSRM.rollout
    with mock.patch.object(SDSRM, "rollout", lambda self, *a, **k: np.full_like(real(self, *a, **k), np.nan)):
        return SDSRM(UQ, 5, reg=(1e-7, 1e-4)).fit(list(demos(UQ)), DT)


def failed_refit_keeps_model() -> bool:
    m = fresh_model()
    before = m.rollout(quat_start(), 20)
    with pytest.raises(DemoError):
        m.fit([demos(UQ)[0], demos(UQ)[0][:1]], DT)
    return bool(np.array_equal(m.rollout(quat_start(), 20), before))


def loop_demo(m: Manifold) -> list[np.ndarray]:
    d = demos(m)[0]
    return [np.concatenate([d[::-1], d[1:]])]  # goal -> start -> goal


def turned_from(sign: float) -> float:
    return turned(model(UQ).rollout(sign * quat_start(), 400))


def skill_turned_from(sign: float, q0: np.ndarray | None = None) -> float:
    ps, qs = pose_demos(n=3, length=40)
    q = qs[0][0] if q0 is None else q0
    return turned(np.array([d.q for d in skill().rollout(ps[0][0], sign * q, 400)]))


def negated_demos_skill(how: str) -> bool:
    ps, qs = pose_demos(n=3, length=40)
    flipped = [q.copy() for q in qs]
    if how == "whole":
        flipped = [-q for q in flipped]
    else:
        flipped[0][10:] *= -1.0
        flipped[2][25:] *= -1.0
    other = PoseSkill(n_components=4).fit(ps, flipped, 0.02)
    a = np.array([d.q for d in skill().rollout(ps[1][0], qs[1][0], 80)])
    b = np.array([d.q for d in other.rollout(ps[1][0], qs[1][0], 80)])
    return same_rotation(a, b, atol=1e-9)


def negated_demos_model(how: str) -> bool:
    ds = [d.copy() for d in demos(UQ)]
    if how == "whole":
        ds = [-d for d in ds]
    else:
        ds[1][7:] *= -1.0
    other = SDSRM(UQ, 5).fit(ds, DT)
    return same_rotation(other.rollout(quat_start(), 60), model(UQ).rollout(quat_start(), 60))


def measured_negated() -> bool:
    m = model(UQ)
    pushed = UQ.exp_coords(quat_start(), np.array([0.1, 0.0, -0.05]))
    a, b = m.start(quat_start()), m.start(quat_start())
    pa, pb = a.step(measured=pushed), b.step(measured=-pushed)
    return bool(np.array_equal(pa, pb))


def skill_measured_negated() -> bool:
    ps, qs = pose_demos(n=3, length=40)
    pushed = UQ.exp_coords(qs[0][0], np.array([0.2, 0.0, 0.0]))
    a, b = skill().start(ps[0][0], qs[0][0]), skill().start(ps[0][0], qs[0][0])
    da = [a.step(measured_q=pushed).q for _ in range(3)]
    db = [b.step(measured_q=-pushed).q for _ in range(3)]
    return bool(np.array_equal(np.array(da), np.array(db)))


def spd_starts_stay_pd() -> bool:
    m = SPD(2)
    mdl = model(m)
    rng = np.random.default_rng(1)
    starts = []
    for log_cond in np.linspace(0.0, 11.5, 12):  # condition numbers up to 3e11
        u, _ = np.linalg.qr(rng.normal(size=(2, 2)))
        starts.append(u @ np.diag([1.0, 10.0**-log_cond]) @ u.T)
    path = mdl.rollout(m.projection(np.stack(starts)), 400)
    return bool(np.all(np.linalg.eigvalsh(path)[..., 0] > 0.0) and np.all(np.isfinite(path)))


def generator_fit_equals_list() -> bool:
    a = SDSRM(UQ, 5).fit((d for d in demos(UQ)), DT)
    return bool(np.array_equal(a.rollout(quat_start(), 30), model(UQ).rollout(quat_start(), 30)))


def old_files_load() -> bool:
    data = Path(__file__).parent / "data"
    m = SDSRM.load(data / "model-v1-quaternion.npz")
    ref = np.load(data / "model-v1-quaternion-rollout.npy")
    path = m.rollout(ref[:, 0], ref.shape[1])
    s = PoseSkill.load(data / "skill-v1.npz")
    ref_s = np.load(data / "skill-v1-rollout.npy")
    poses = s.rollout(ref_s[0, :3], ref_s[0, 3:7], len(ref_s))
    got = np.array([np.concatenate([d.p, d.q, d.K_p.ravel()]) for d in poses])
    return bool(np.allclose(path, ref, atol=1e-12) and np.allclose(got, ref_s, atol=1e-9))


def unfitted_save_leaves_file(tmp: Path, obj: SDSRM | PoseSkill) -> None:
    path = tmp / "model.npz"
    path.write_bytes(b"old content")
    try:
        obj.save(path)
    finally:
        assert path.read_bytes() == b"old content" and sorted(p.name for p in tmp.iterdir()) == ["model.npz"]


def is_model(x: object) -> bool:
    return isinstance(x, SDSRM) and np.all(np.isfinite(x.covariances_))


def q_goal_fit(sign: float) -> SDSRM:
    return SDSRM(UQ, 5).fit(list(demos(UQ)), DT, goal=sign * model(UQ).goal_)


# ----------------------------------------------------------------------------- the table
def _rows() -> list[Row]:
    d = list(demos(UQ))
    m = model(UQ)
    x = quat_start()
    e3 = Euclidean(3)
    s2 = Sphere(2)
    spd = SPD(2)
    ps, qs = pose_demos(n=3, length=40)
    rows = [
        # ---- constructor options
        Row(
            "n_components=0",
            lambda t: SDSRM(UQ, 0),
            Raises(ValueError, r"n_components must be a whole number >= 1, got 0"),
        ),
        Row("n_components=2.5", lambda t: SDSRM(UQ, 2.5), Raises(ValueError, r"n_components must be a whole number")),
        Row("n_components=NaN", lambda t: SDSRM(UQ, NAN), Raises(ValueError, r"n_components must be a whole number")),
        Row("n_components=True", lambda t: SDSRM(UQ, True), Raises(ValueError, r"n_components must be a whole number")),
        Row("n_components='10'", lambda t: SDSRM(UQ, "10"), Raises(ValueError, r"n_components must be a whole number")),
        Row("n_components=10.0 (whole)", lambda t: SDSRM(UQ, 10.0), Handled(lambda r: r.n_components == 10)),
        Row(
            "huge n_components",
            lambda t: SDSRM(UQ, 10**12).fit(d, DT),
            Raises(ValueError, r"n_components=1000000000000 is more than the 120 samples"),
        ),
        Row("gain=-1", lambda t: SDSRM(UQ, gain=-1.0), Raises(ValueError, r"gain must be a positive number")),
        Row("gain=True", lambda t: SDSRM(UQ, gain=True), Raises(ValueError, r"gain must be a positive number")),
        Row("gain=NaN", lambda t: SDSRM(UQ, gain=NAN), Raises(ValueError, r"gain must be a positive number")),
        Row("reg=()", lambda t: SDSRM(UQ, reg=()), Raises(ValueError, r"reg must be a non-negative number")),
        Row(
            "reg=(1e-7, -1)",
            lambda t: SDSRM(UQ, reg=(1e-7, -1.0)),
            Raises(ValueError, r"reg must be a non-negative number"),
        ),
        Row("reg='small'", lambda t: SDSRM(UQ, reg="small"), Raises(ValueError, r"reg must be a non-negative number")),
        Row(
            "background_weight=1.5",
            lambda t: SDSRM(UQ, background_weight=1.5),
            Raises(ValueError, r"background_weight must be a number >= 0 and <= 0.5"),
        ),
        Row("seed=-1", lambda t: SDSRM(UQ, seed=-1), Raises(ValueError, r"seed must be a whole number >= 0")),
        Row(
            "gate_dof=True",
            lambda t: SDSRM(UQ, gate_dof=True),
            Raises(ValueError, r"gate_dof must be a positive number"),
        ),
        Row(
            "manifold given as a string",
            lambda t: SDSRM("UnitQuaternion"),
            Raises(TypeError, r"manifold must be an sdsrm.manifolds.Manifold, got str"),
        ),
        # ---- fit: dt
        Row(
            "dt=True",
            lambda t: SDSRM(UQ, 5).fit(d, True),
            Raises(ValueError, r"dt must be a positive number .*got True"),
        ),
        Row("dt=0", lambda t: SDSRM(UQ, 5).fit(d, 0.0), Raises(ValueError, r"dt must be a positive number")),
        Row("dt=-0.03", lambda t: SDSRM(UQ, 5).fit(d, -0.03), Raises(ValueError, r"dt must be a positive number")),
        Row("dt=NaN", lambda t: SDSRM(UQ, 5).fit(d, NAN), Raises(ValueError, r"dt must be a positive number")),
        Row("dt=inf", lambda t: SDSRM(UQ, 5).fit(d, INF), Raises(ValueError, r"dt must be a positive number")),
        Row("dt='0.03'", lambda t: SDSRM(UQ, 5).fit(d, "0.03"), Raises(ValueError, r"dt must be a positive number")),
        Row("dt=None", lambda t: SDSRM(UQ, 5).fit(d, None), Raises(ValueError, r"dt must be a positive number")),
        Row(
            "dt complex", lambda t: SDSRM(UQ, 5).fit(d, 0.03 + 0j), Raises(ValueError, r"dt must be a positive number")
        ),
        Row(
            "dt an array of two",
            lambda t: SDSRM(UQ, 5).fit(d, np.array([0.03, 0.03])),
            Raises(ValueError, r"dt must be a positive number"),
        ),
        Row("dt a 0-d array", lambda t: SDSRM(UQ, 5).fit(d, np.array(DT)), Handled(is_model)),
        Row("dt a float32", lambda t: SDSRM(UQ, 5).fit(d, np.float32(DT)), Handled(is_model)),
        # ---- fit: the collection of demos
        Row(
            "demos=None",
            lambda t: SDSRM(UQ, 5).fit(None, DT),
            Raises(DemoError, r"demos must be a list of arrays of shape \(L, 4\), got NoneType"),
        ),
        Row("demos=[]", lambda t: SDSRM(UQ, 5).fit([], DT), Raises(DemoError, r"no demonstrations given")),
        Row(
            "demos a string",
            lambda t: SDSRM(UQ, 5).fit("demo.csv", DT),
            Raises(DemoError, r"demos must be a list of arrays .*got str"),
        ),
        Row(
            "demos a dict",
            lambda t: SDSRM(UQ, 5).fit({"a": d[0]}, DT),
            Raises(DemoError, r"demos must be a list of arrays .*got dict"),
        ),
        Row(
            "demos an int",
            lambda t: SDSRM(UQ, 5).fit(3, DT),
            Raises(DemoError, r"demos must be a list of arrays .*got int"),
        ),
        Row("demos a generator (consumed once)", lambda t: generator_fit_equals_list(), Handled(bool)),
        Row(
            "demos one 4-d array",
            lambda t: SDSRM(UQ, 5).fit(np.zeros((2, 3, 40, 4)), DT),
            Raises(DemoError, r"demos has shape \(2, 3, 40, 4\)"),
        ),
        # ---- fit: one demo
        Row(
            "complex demo",
            lambda t: SDSRM(UQ, 5).fit([d[0] + 0j, d[1]], DT),
            Raises(DemoError, r"demo 0 must hold real numbers, got complex numbers"),
        ),
        Row(
            "boolean demo",
            lambda t: SDSRM(e3, 5).fit([np.ones((40, 3), bool)], DT),
            Raises(DemoError, r"demo 0 must hold real numbers, got booleans"),
        ),
        Row(
            "text demo",
            lambda t: SDSRM(UQ, 5).fit([d[0].astype(str)], DT),
            Raises(DemoError, r"demo 0 must hold real numbers, got text"),
        ),
        Row(
            "object demo with a string",
            lambda t: SDSRM(UQ, 5).fit([np.array([[1.0, 0, 0, "x"]] * 5, dtype=object)], DT),
            Raises(DemoError, r"demo 0 is not a numeric array: it holds str"),
        ),
        Row("object demo of floats", lambda t: SDSRM(UQ, 5).fit([x.astype(object) for x in d], DT), Handled(is_model)),
        Row(
            "ragged demo",
            lambda t: SDSRM(UQ, 5).fit([[[1.0, 0, 0, 0], [1.0, 0]]], DT),
            Raises(DemoError, r"demo 0 is not a numeric array"),
        ),
        Row(
            "0-d demo",
            lambda t: SDSRM(UQ, 5).fit([np.array(1.0), d[0]], DT),
            Raises(DemoError, r"demo 0 has shape \(\); UnitQuaternion\(\) expects \(L, 4\)"),
        ),
        Row(
            "demos of different dimensions",
            lambda t: SDSRM(UQ, 5).fit([d[0], d[1][:, :3]], DT),
            Raises(DemoError, r"demo 1 has shape \(40, 3\)"),
        ),
        Row(
            "single-sample demo",
            lambda t: SDSRM(UQ, 5).fit([d[0], d[1][:1]], DT),
            Raises(DemoError, r"demo 1 has 1 sample"),
        ),
        Row(
            "NaN sample",
            lambda t: SDSRM(UQ, 5).fit([d[0], np.where(np.arange(40)[:, None] == 3, NAN, d[1])], DT),
            Raises(DemoError, r"demo 1, sample 3 contains NaN or inf"),
        ),
        Row(
            "inf sample",
            lambda t: SDSRM(e3, 5).fit([np.where(np.arange(40)[:, None] == 9, INF, demos(e3)[0])], DT),
            Raises(DemoError, r"demo 0, sample 9 contains NaN or inf"),
        ),
        Row(
            "quaternion of norm 2",
            lambda t: SDSRM(UQ, 5).fit([d[0] * 2.0], DT),
            Raises(DemoError, r"demo 0, sample 0 has norm 2"),
        ),
        Row(
            "SPD sample indefinite",
            lambda t: SDSRM(spd, 5).fit([np.concatenate([demos(spd)[0], [[[1.0, 2.0], [2.0, 1.0]]]])], DT),
            Raises(DemoError, r"demo 0, sample 40 is not symmetric positive definite"),
        ),
        Row(
            "SPD sample numerically singular",
            lambda t: SDSRM(spd, 5).fit([np.concatenate([[np.diag([1.0, 1e-300])], demos(spd)[0]])], DT),
            Raises(DemoError, r"demo 0, sample 0 is not symmetric positive definite .*condition number"),
        ),
        Row(
            "a loop (ends where it starts)",
            lambda t: SDSRM(UQ, 5).fit(loop_demo(UQ), DT),
            Raises(DemoError, r"demo 0 starts at its goal .*a loop"),
        ),
        Row(
            "a loop among good demos",
            lambda t: SDSRM(e3, 5).fit([demos(e3)[0], loop_demo(e3)[0]], DT),
            Raises(DemoError, r"demo 1 starts at its goal"),
        ),
        Row(
            "demos that never move",
            lambda t: SDSRM(UQ, 1).fit([np.tile(x, (10, 1))] * 2, DT),
            Raises(DemoError, r"the demonstrations do not move"),
        ),
        Row(
            "Euclidean demos near 1e300",
            lambda t: SDSRM(e3, 5).fit([c * 1e300 for c in demos(e3)], DT),
            Raises(DemoError, r"too far from the goal to be represented: chart coordinates up to \d.\d+e\+299"),
        ),
        Row(
            "Euclidean demos near 1e-200 (tiny but fine)",
            lambda t: SDSRM(e3, 5).fit([c * 1e-200 for c in demos(e3)], DT),
            Handled(lambda r: np.isfinite(r.scale_) and r.scale_ > 0),
        ),
        Row("a failed refit keeps the old model", lambda t: failed_refit_keeps_model(), Handled(bool)),
        # ---- fit: goal
        Row(
            "goal of the wrong shape",
            lambda t: SDSRM(UQ, 5).fit(d, DT, goal=np.zeros(3)),
            Raises(ValueError, r"^goal has shape \(3,\); UnitQuaternion\(\) expects \(4,\)"),
        ),
        Row(
            "goal NaN",
            lambda t: SDSRM(UQ, 5).fit(d, DT, goal=np.full(4, NAN)),
            Raises(ValueError, r"^goal contains NaN or inf"),
        ),
        Row(
            "goal off the manifold",
            lambda t: SDSRM(UQ, 5).fit(d, DT, goal=np.array([2.0, 0, 0, 0])),
            Raises(ValueError, r"^goal has norm 2"),
        ),
        Row(
            "goal complex",
            lambda t: SDSRM(UQ, 5).fit(d, DT, goal=np.array([1j, 0, 0, 0])),
            Raises(ValueError, r"^goal must hold real numbers"),
        ),
        Row(
            "goal a string",
            lambda t: SDSRM(UQ, 5).fit(d, DT, goal="origin"),
            Raises(ValueError, r"^goal must be an array of numbers"),
        ),
        Row(
            "goal -g trains the same rotations",
            lambda t: q_goal_fit(-1.0),
            Handled(lambda r: same_rotation(r.rollout(x, 60), q_goal_fit(1.0).rollout(x, 60))),
        ),
        Row(
            "goal antipodal to a demo end (sphere)",
            lambda t: SDSRM(s2, 5).fit(list(demos(s2)), DT, goal=-demos(s2)[0][-1]),
            Raises(ValueError, r"the end of demo 0 is antipodal to the goal"),
        ),
        # ---- fit: a regulariser candidate that is not finite
        Row(
            "NaN candidate never wins",
            lambda t: nan_first_candidate(),
            Handled(lambda r: r.reg_ == 1e-4 and np.isnan(r.reg_scores_[1e-7])),
        ),
        Row(
            "every candidate NaN",
            lambda t: nan_every_candidate(),
            Raises(ValueError, r"fitting failed: for every regulariser"),
        ),
        # ---- states: velocity, step, rollout starts
        Row("velocity at NaN", lambda t: m.velocity(np.full(4, NAN)), Raises(ValueError, r"^x contains NaN or inf")),
        Row(
            "velocity at inf",
            lambda t: m.velocity(np.array([INF, 0, 0, 0])),
            Raises(ValueError, r"^x contains NaN or inf"),
        ),
        Row(
            "velocity, batch with a NaN row",
            lambda t: m.velocity(np.stack([x, np.full(4, NAN)])),
            Raises(ValueError, r"^x\[1\] contains NaN or inf"),
        ),
        Row(
            "velocity of the wrong shape",
            lambda t: m.velocity(np.zeros(3)),
            Raises(ValueError, r"^x has shape \(3,\); UnitQuaternion\(\) expects \(\*batch, 4\)"),
        ),
        Row("velocity of a 0-d array", lambda t: m.velocity(np.array(1.0)), Raises(ValueError, r"^x has shape \(\)")),
        Row(
            "velocity of a complex point",
            lambda t: m.velocity(x + 0j),
            Raises(ValueError, r"^x must hold real numbers, got complex"),
        ),
        Row(
            "velocity of a string",
            lambda t: m.velocity("1 0 0 0"),
            Raises(ValueError, r"^x must be an array of numbers, got str"),
        ),
        Row(
            "velocity of None",
            lambda t: m.velocity(None),
            Raises(ValueError, r"^x must be an array of numbers, got NoneType"),
        ),
        Row(
            "velocity off the manifold",
            lambda t: m.velocity(np.array([1.0, 1.0, 0, 0])),
            Raises(ValueError, r"^x is not on UnitQuaternion\(\) \(norm 1.414"),
        ),
        Row(
            "velocity of a list (fine)",
            lambda t: m.velocity(x.tolist()),
            Handled(lambda r: np.array_equal(r, m.velocity(x))),
        ),
        Row(
            "velocity at -q equals at q", lambda t: m.velocity(-x), Handled(lambda r: np.array_equal(r, m.velocity(x)))
        ),
        Row("velocity unfitted", lambda t: SDSRM(UQ).velocity(x), Raises(NotFittedError, r"not fitted yet")),
        Row("step from NaN", lambda t: m.step(np.full(4, NAN)), Raises(ValueError, r"^x contains NaN or inf")),
        Row("step with dt=True", lambda t: m.step(x, True), Raises(ValueError, r"^dt must be a positive number")),
        Row("step with dt=0", lambda t: m.step(x, 0.0), Raises(ValueError, r"^dt must be a positive number")),
        Row("step from -q", lambda t: m.step(-x), Handled(lambda r: np.array_equal(r, m.step(x)))),
        Row(
            "rollout from NaN", lambda t: m.rollout(np.full(4, NAN), 5), Raises(ValueError, r"^x0 contains NaN or inf")
        ),
        Row(
            "rollout, batched start with inf",
            lambda t: m.rollout(np.stack([x, x, [INF, 0, 0, 0]]), 5),
            Raises(ValueError, r"^x0\[2\] contains NaN or inf"),
        ),
        Row("rollout n_steps=0", lambda t: m.rollout(x, 0), Raises(ValueError, r"n_steps must be a whole number >= 1")),
        Row("rollout n_steps=2.5", lambda t: m.rollout(x, 2.5), Raises(ValueError, r"n_steps must be a whole number")),
        Row(
            "rollout n_steps=True", lambda t: m.rollout(x, True), Raises(ValueError, r"n_steps must be a whole number")
        ),
        Row(
            "rollout n_steps='10'", lambda t: m.rollout(x, "10"), Raises(ValueError, r"n_steps must be a whole number")
        ),
        Row("rollout dt=NaN", lambda t: m.rollout(x, 5, dt=NAN), Raises(ValueError, r"dt must be a positive number")),
        Row(
            "rollout from -q0 turns as from q0",
            lambda t: turned_from(-1.0),
            Handled(lambda r: abs(r - turned_from(1.0)) < 1e-9 and r < np.pi),
        ),
        Row(
            "rollout from -goal stays at the goal",
            lambda t: m.rollout(-m.goal, 50),
            Handled(lambda r: turned(r) < 1e-9 and same_rotation(r[-1], m.goal)),
        ),
        Row(
            "SPD start numerically singular",
            lambda t: model(spd).rollout(np.diag([1.0, 1e-20]), 5),
            Raises(ValueError, r"^x0 is not on SPD\(2\) .*condition number"),
        ),
        Row(
            "SPD start with an underflowing eigenvalue",
            lambda t: model(spd).rollout(np.diag([1.0, 5e-324]), 5),
            Raises(ValueError, r"^x0 is not on SPD\(2\)"),
        ),
        Row(
            "Euclidean start 1e200 away",
            lambda t: model(e3).rollout(np.array([1e200, 0, 0]), 5),
            Raises(ValueError, r"^x0 is 1e\+200 from the goal in the chart, more than 1e\+12 times"),
        ),
        Row(
            "Euclidean velocity 1e20 away",
            lambda t: model(e3).velocity(np.array([1e20, 0, 0])),
            Raises(ValueError, r"^x is 1e\+20 from the goal"),
        ),
        Row(
            "Euclidean start 1e6 away (far but fine)",
            lambda t: model(e3).rollout(np.array([1e6, 0, 0]), 5),
            Handled(lambda r: bool(np.all(np.isfinite(r)))),
        ),
        Row("SPD starts up to condition 3e11 stay PD", lambda t: spd_starts_stay_pd(), Handled(bool)),
        Row(
            "sphere start at the antipode",
            lambda t: model(s2).rollout(-model(s2).goal, 5),
            Raises(ValueError, r"start 0 is antipodal to the goal"),
        ),
        # ---- Reproduction
        Row(
            "start max_speed=True",
            lambda t: m.start(x, max_speed=True),
            Raises(ValueError, r"max_speed must be a positive number"),
        ),
        Row(
            "start reanchor_tol=-1",
            lambda t: m.start(x, reanchor_tol=-1.0),
            Raises(ValueError, r"reanchor_tol must be a non-negative number"),
        ),
        Row(
            "measured NaN",
            lambda t: m.start(x).step(measured=np.full(4, NAN)),
            Raises(ValueError, r"^measured contains NaN or inf"),
        ),
        Row(
            "measured NaN in open loop",
            lambda t: m.start(x, mode="open_loop").step(measured=np.full(4, NAN)),
            Raises(ValueError, r"^measured contains NaN or inf"),
        ),
        Row(
            "measured of the wrong shape",
            lambda t: m.start(x).step(measured=np.zeros(3)),
            Raises(ValueError, r"^measured has shape \(3,\)"),
        ),
        Row(
            "measured batch for a single start",
            lambda t: m.start(x).step(measured=np.stack([x, x])),
            Raises(ValueError, r"^measured has shape \(2, 4\); the reproduction's points have shape \(4,\)"),
        ),
        Row("measured -q acts as q", lambda t: measured_negated(), Handled(bool)),
        Row(
            "Reproduction step dt=True",
            lambda t: m.start(x).step(True),
            Raises(ValueError, r"^dt must be a positive number"),
        ),
        # ---- goal setter
        Row(
            "set goal NaN",
            lambda t: setattr(fresh_model(), "goal", np.full(4, NAN)),
            Raises(ValueError, r"^goal contains NaN or inf"),
        ),
        Row(
            "set goal of the wrong shape",
            lambda t: setattr(fresh_model(), "goal", np.zeros(7)),
            Raises(ValueError, r"^goal has shape \(7,\)"),
        ),
        Row(
            "set goal off the manifold",
            lambda t: setattr(fresh_model(), "goal", [2.0, 0, 0, 0]),
            Raises(ValueError, r"^goal has norm 2"),
        ),
        Row(
            "set goal -g: the same rotation",
            lambda t: (mm := fresh_model(), setattr(mm, "goal", -mm.goal))[0],
            Handled(lambda r: np.array_equal(r.goal, m.goal)),
        ),
        Row(
            "set goal antipodal to the training goal (sphere)",
            lambda t: setattr(fresh_model(s2), "goal", -model(s2).goal_),
            Raises(ValueError, r"the new goal is antipodal to the training goal"),
        ),
        # ---- save: refused before writing
        Row(
            "save an unfitted model",
            lambda t: unfitted_save_leaves_file(t, SDSRM(UQ)),
            Raises(NotFittedError, r"not fitted yet"),
        ),
        Row(
            "save an unfitted skill",
            lambda t: unfitted_save_leaves_file(t, PoseSkill()),
            Raises(NotFittedError, r"not fitted yet"),
        ),
        Row(
            "save into a missing folder",
            lambda t: m.save(t / "no" / "model.npz"),
            Raises(FileNotFoundError, r"No such file"),
        ),
        # ---- load: files that are not model files
        Row("load a missing file", lambda t: SDSRM.load(t / "missing.npz"), Raises(FileNotFoundError, r"missing.npz")),
        Row(
            "load a text file",
            lambda t: SDSRM.load(text_file(t)),
            Raises(ModelFileError, r"model.npz: not an .npz archive"),
        ),
        Row(
            "load a text file as a skill",
            lambda t: PoseSkill.load(text_file(t)),
            Raises(ModelFileError, r"model.npz: not an .npz archive"),
        ),
        Row(
            "load an empty file", lambda t: SDSRM.load(text_file(t, "")), Raises(ModelFileError, r"not an .npz archive")
        ),
        Row(
            "load an .npy file",
            lambda t: (np.save(t / "a.npy", np.zeros(3)), SDSRM.load(t / "a.npy")),
            Raises(ModelFileError, r"a single .npy array"),
        ),
        Row(
            "load a truncated file",
            lambda t: SDSRM.load(truncated(t)),
            Raises(ModelFileError, r"model.npz: truncated or corrupt"),
        ),
        Row(
            "load a file with pickled objects",
            lambda t: SDSRM.load(object_array_file(t)),
            Raises(ModelFileError, r"has dtype object"),
        ),
        Row(
            "load a zip with a text member",
            lambda t: SDSRM.load(non_npy_member(t)),
            Raises(ModelFileError, r"member 'readme.txt' is not an .npy array"),
        ),
        Row(
            "load a header claiming 800 GB",
            lambda t: SDSRM.load(huge_header(t)),
            Raises(ModelFileError, r"array 'huge.npy' of shape \(100000000000,\) would need 800000000000 bytes"),
        ),
        Row(
            "load an unrelated npz",
            lambda t: (np.savez(t / "x.npz", x=np.zeros(2)), SDSRM.load(t / "x.npz")),
            Raises(ModelFileError, r"not an sdsrm model file \(no 'config' entry\)"),
        ),
        Row(
            "load a skill file as a model",
            lambda t: SDSRM.load(saved(t, skill())),
            Raises(ModelFileError, r"not an sdsrm model file"),
        ),
        Row(
            "load a model file as a skill",
            lambda t: PoseSkill.load(saved(t)),
            Raises(ModelFileError, r"not an sdsrm pose-skill file"),
        ),
        # ---- load: edited model files
        Row(
            "no weights",
            lambda t: SDSRM.load(edited(t, drop=("weights",))),
            Raises(ModelFileError, r"edited.npz: entry 'weights' is missing"),
        ),
        Row(
            "config not JSON",
            lambda t: SDSRM.load(edited(t, **{"config": np.array("{not json")})),
            Raises(ModelFileError, r"'config' is not valid JSON"),
        ),
        Row(
            "config a number",
            lambda t: SDSRM.load(edited(t, **{"config": np.array(3.0)})),
            Raises(ModelFileError, r"'config' must be one text entry"),
        ),
        Row(
            "config of another format",
            lambda t: SDSRM.load(edited(t, settings={"format": "other"})),
            Raises(ModelFileError, r"not an sdsrm model file"),
        ),
        Row(
            "a newer format version",
            lambda t: SDSRM.load(edited(t, settings={"version": 99})),
            Raises(ModelFileError, r"format version 99; this sdsrm reads version 1"),
        ),
        Row(
            "a config field missing",
            lambda t: SDSRM.load(_drop_config_field(t, "gain_")),
            Raises(ModelFileError, r"the config has no 'gain_' field"),
        ),
        Row(
            "negative gain",
            lambda t: SDSRM.load(edited(t, settings={"gain_": -0.5})),
            Raises(ModelFileError, r"gain_ must be a positive number"),
        ),
        Row(
            "dt_ zero",
            lambda t: SDSRM.load(edited(t, settings={"dt_": 0})),
            Raises(ModelFileError, r"dt_ must be a positive number"),
        ),
        Row(
            "n_components a string",
            lambda t: SDSRM.load(edited(t, settings={"n_components": "5"})),
            Raises(ModelFileError, r"n_components must be a whole number"),
        ),
        Row(
            "n_components not matching the arrays",
            lambda t: SDSRM.load(edited(t, settings={"n_components": 3})),
            Raises(ModelFileError, r"'weights' has shape \(6,\); expected \(4,\)"),
        ),
        Row(
            "tangent space unknown",
            lambda t: SDSRM.load(edited(t, settings={"tangent_space": "other"})),
            Raises(ModelFileError, r"tangent_space must be 'goal' or 'fixed'"),
        ),
        Row(
            "manifold type unknown",
            lambda t: SDSRM.load(edited(t, settings={"manifold": {"type": "Torus"}})),
            Raises(ModelFileError, r"unknown manifold type 'Torus'"),
        ),
        Row(
            "manifold spec a list",
            lambda t: SDSRM.load(edited(t, settings={"manifold": [1, 2]})),
            Raises(ModelFileError, r"a manifold spec must be a JSON object"),
        ),
        Row(
            "manifold size -1",
            lambda t: SDSRM.load(edited(t, settings={"manifold": {"type": "Sphere", "n": -1}})),
            Raises(ModelFileError, r"the size n of Sphere must be a whole number >= 1"),
        ),
        Row(
            "manifold size 10^9",
            lambda t: SDSRM.load(edited(t, settings={"manifold": {"type": "Euclidean", "n": 10**9}})),
            Raises(ModelFileError, r"Euclidean\(1000000000\) is larger than 1000"),
        ),
        Row(
            "product of one factor",
            lambda t: SDSRM.load(
                edited(t, settings={"manifold": {"type": "Product", "factors": [{"type": "UnitQuaternion"}]}})
            ),
            Raises(ModelFileError, r"a Product spec needs a list of at least two factors"),
        ),
        Row(
            "manifold not matching the arrays",
            lambda t: SDSRM.load(edited(t, settings={"manifold": {"type": "Euclidean", "n": 2}})),
            Raises(ModelFileError, r"'means' has shape \(6, 6\); expected \(6, 4\)"),
        ),
        Row(
            "NaN covariance",
            lambda t: SDSRM.load(
                edited(t, covariances=np.where(np.arange(6)[:, None, None] == 2, NAN, m.covariances_))
            ),
            Raises(ModelFileError, r"'covariances' contains NaN or inf"),
        ),
        Row(
            "indefinite covariance",
            lambda t: SDSRM.load(
                edited(t, covariances=m.covariances_ * np.where(np.arange(6) == 1, -1.0, 1.0)[:, None, None])
            ),
            Raises(ModelFileError, r"'covariances' \[1\] is not symmetric positive definite"),
        ),
        Row(
            "asymmetric covariance",
            lambda t: SDSRM.load(edited(t, covariances=m.covariances_ + np.triu(np.ones((6, 6)), 1) * 0.01)),
            Raises(ModelFileError, r"'covariances' \[0\] is not symmetric positive definite"),
        ),
        Row(
            "negative weight",
            lambda t: SDSRM.load(edited(t, weights=m.weights_ * np.array([-1, 1, 1, 1, 1, 1]))),
            Raises(ModelFileError, r"'weights' must be positive and sum to 1"),
        ),
        Row(
            "weights not summing to 1",
            lambda t: SDSRM.load(edited(t, weights=m.weights_ * 2)),
            Raises(ModelFileError, r"'weights' must be positive and sum to 1"),
        ),
        Row(
            "weights as text",
            lambda t: SDSRM.load(edited(t, weights=m.weights_.astype(str))),
            Raises(ModelFileError, r"'weights' has dtype <U\d+; expected real numbers"),
        ),
        Row(
            "means of the wrong shape",
            lambda t: SDSRM.load(edited(t, means=m.means_[:, :3])),
            Raises(ModelFileError, r"'means' has shape \(6, 3\)"),
        ),
        Row(
            "file: goal off the manifold",
            lambda t: SDSRM.load(edited(t, goal=m.goal * 3)),
            Raises(ModelFileError, r"'goal' is not on UnitQuaternion\(\)"),
        ),
        Row(
            "file: goal_train NaN",
            lambda t: SDSRM.load(edited(t, goal_train=np.full(4, NAN))),
            Raises(ModelFileError, r"'goal_train' contains NaN or inf"),
        ),
        Row("old files (format 1, before validation) load the same", lambda t: old_files_load(), Handled(bool)),
        # ---- load: edited skill files
        Row(
            "skill: position model on the wrong manifold",
            lambda t: PoseSkill.load(skill_with_part(t, "position_model", model(UQ))),
            Raises(
                ModelFileError,
                r"'position_model' is a model on UnitQuaternion\(\); a pose skill's is on Euclidean\(3\)",
            ),
        ),
        Row(
            "skill: stiffness profile not SPD",
            lambda t: PoseSkill.load(edited_skill(t, stiffness_profile_p=-skill().stiffness_profile_p_)),
            Raises(ModelFileError, r"'stiffness_profile_p' must be a list of symmetric positive definite"),
        ),
        Row(
            "skill: stiffness profile of the wrong shape",
            lambda t: PoseSkill.load(edited_skill(t, stiffness_profile_o=np.eye(3))),
            Raises(ModelFileError, r"'stiffness_profile_o' has shape \(3, 3\)"),
        ),
        Row(
            "skill: default start q off the manifold",
            lambda t: PoseSkill.load(edited_skill(t, default_start_q=np.zeros(4))),
            Raises(ModelFileError, r"'default_start_q' is not on UnitQuaternion\(\)"),
        ),
        Row(
            "skill: a model's covariances NaN",
            lambda t: PoseSkill.load(
                edited_skill(
                    t, **{"orientation_model/covariances": np.full_like(skill().orientation_model.covariances_, NAN)}
                )
            ),
            Raises(ModelFileError, r"'orientation_model/covariances' contains NaN"),
        ),
        Row(
            "skill: meta not JSON",
            lambda t: PoseSkill.load(edited_skill(t, skill=np.array("]["))),
            Raises(ModelFileError, r"'skill' is not valid JSON"),
        ),
        # ---- PoseSkill options and fit
        Row(
            "skill n_components=0",
            lambda t: PoseSkill(n_components=0),
            Raises(ValueError, r"n_components must be a whole number >= 1"),
        ),
        Row(
            "skill k_p_goal=-1",
            lambda t: PoseSkill(k_p_goal=-1.0),
            Raises(ValueError, r"k_p_goal must be a positive number"),
        ),
        Row(
            "skill k_p_min above k_p_goal",
            lambda t: PoseSkill(k_p_min=2000.0),
            Raises(ValueError, r"k_p_min must be a number > 0 and <= 1000"),
        ),
        Row(
            "skill unknown motion option",
            lambda t: PoseSkill(motion_options={"bogus": 1}),
            Raises(ValueError, r"motion_options must be a dict of SDSRM options .*\['bogus'\]"),
        ),
        Row(
            "skill bad motion option value",
            lambda t: PoseSkill(motion_options={"gate_dof": -1.0}),
            Raises(ValueError, r"gate_dof must be a positive number"),
        ),
        Row(
            "skill speed_limit_factor=True",
            lambda t: PoseSkill(speed_limit_factor=True),
            Raises(ValueError, r"speed_limit_factor must be a positive number"),
        ),
        Row(
            "skill fit dt=True",
            lambda t: PoseSkill(n_components=4).fit(ps, qs, True),
            Raises(ValueError, r"^dt must be a positive number"),
        ),
        Row(
            "skill fit positions=None",
            lambda t: PoseSkill(n_components=4).fit(None, qs, 0.02),
            Raises(DemoError, r"^positions: demos must be a list of arrays"),
        ),
        Row(
            "skill fit orientations complex",
            lambda t: PoseSkill(n_components=4).fit(ps, [q + 0j for q in qs], 0.02),
            Raises(DemoError, r"^orientations: demo 0 must hold real numbers, got complex"),
        ),
        Row(
            "skill fit position NaN",
            lambda t: PoseSkill(n_components=4).fit(
                [np.where(np.arange(40)[:, None] == 2, NAN, p) for p in ps], qs, 0.02
            ),
            Raises(DemoError, r"^positions: demo 0, sample 2 contains NaN"),
        ),
        Row(
            "skill fit generators",
            lambda t: PoseSkill(n_components=4).fit((p for p in ps), (q for q in qs), 0.02),
            Handled(
                lambda r: np.allclose(
                    r.rollout(ps[0][0], qs[0][0], 30)[-1].p, skill().rollout(ps[0][0], qs[0][0], 30)[-1].p, atol=1e-12
                )
            ),
        ),
        Row(
            "skill fit orientation loop",
            lambda t: PoseSkill(n_components=4).fit(ps, [np.concatenate([q[:20], q[:20][::-1]]) for q in qs], 0.02),
            Raises(DemoError, r"^orientations: demo \d starts at its goal"),
        ),
        Row("skill fit orientations negated", lambda t: negated_demos_skill("whole"), Handled(bool)),
        Row("skill fit orientations with sign flips", lambda t: negated_demos_skill("flips"), Handled(bool)),
        Row("model fit demos negated", lambda t: negated_demos_model("whole"), Handled(bool)),
        Row("model fit demos with a sign flip", lambda t: negated_demos_model("flips"), Handled(bool)),
        # ---- PoseSkill reproduction
        Row(
            "skill start p0 NaN",
            lambda t: skill().start(np.full(3, NAN), qs[0][0]),
            Raises(ValueError, r"^p0 contains NaN or inf"),
        ),
        Row(
            "skill start q0 wrong shape",
            lambda t: skill().start(ps[0][0], qs[0][0][:3]),
            Raises(ValueError, r"^q0 must have shape \(4,\), got \(3,\)"),
        ),
        Row(
            "skill start q0 norm 2",
            lambda t: skill().start(ps[0][0], 2 * qs[0][0]),
            Raises(ValueError, r"^q0 is not on UnitQuaternion\(\) \(norm 2"),
        ),
        Row(
            "skill start q0 a string",
            lambda t: skill().start(ps[0][0], "identity"),
            Raises(ValueError, r"^q0 must have shape \(4,\)"),
        ),
        Row(
            "skill start p0 complex",
            lambda t: skill().start(ps[0][0] + 0j, qs[0][0]),
            Raises(ValueError, r"^p0 must hold real numbers"),
        ),
        Row(
            "skill rollout from -q0 turns as from q0",
            lambda t: skill_turned_from(-1.0),
            Handled(lambda r: abs(r - skill_turned_from(1.0)) < 1e-9 and r < np.pi),
        ),
        Row(
            "skill start at -goal does not turn",
            lambda t: skill_turned_from(-1.0, skill().goal_orientation),
            Handled(lambda r: r < 1e-9),
        ),
        Row(
            "skill step measured_q NaN",
            lambda t: skill().start(ps[0][0], qs[0][0]).step(measured_q=np.full(4, NAN)),
            Raises(ValueError, r"^measured_q contains NaN or inf"),
        ),
        Row(
            "skill step measured_p inf",
            lambda t: skill().start(ps[0][0], qs[0][0]).step(measured_p=np.array([INF, 0, 0])),
            Raises(ValueError, r"^measured_p contains NaN or inf"),
        ),
        Row(
            "skill step measured_p wrong shape",
            lambda t: skill().start(ps[0][0], qs[0][0]).step(measured_p=np.zeros(4)),
            Raises(ValueError, r"^measured_p must have shape \(3,\)"),
        ),
        Row(
            "skill step dt=True",
            lambda t: skill().start(ps[0][0], qs[0][0]).step(True),
            Raises(ValueError, r"^dt must be a positive number"),
        ),
        Row("skill step measured_q -q acts as q", lambda t: skill_measured_negated(), Handled(bool)),
        Row(
            "skill rollout n_steps=2.5",
            lambda t: skill().rollout(ps[0][0], qs[0][0], 2.5),
            Raises(ValueError, r"n_steps must be a whole number"),
        ),
        Row(
            "skill goal orientation NaN",
            lambda t: setattr(PoseSkill.load(saved(t, skill())), "goal_orientation", np.full(4, NAN)),
            Raises(ValueError, r"goal orientation must be a unit quaternion"),
        ),
        Row(
            "skill goal position wrong shape",
            lambda t: setattr(PoseSkill.load(saved(t, skill())), "goal_position", np.zeros(2)),
            Raises(ValueError, r"^goal has shape \(2,\)"),
        ),
    ]
    return rows


def _drop_config_field(tmp: Path, key: str) -> Path:
    data = dict(model(UQ).to_arrays())
    cfg = json.loads(str(data["config"]))
    del cfg[key]
    data["config"] = np.array(json.dumps(cfg))
    path = tmp / "edited.npz"
    np.savez(path, **data)
    return path


ROWS = _rows()


def test_the_table_has_no_duplicate_descriptions() -> None:
    assert len({r.what for r in ROWS}) == len(ROWS)


@pytest.mark.parametrize("row", ROWS, ids=[r.what for r in ROWS])
def test_bad_input(row: Row, tmp_path: Path) -> None:
    if isinstance(row.outcome, Raises):
        with pytest.raises(row.outcome.error, match=row.outcome.match) as info:
            row.call(tmp_path)
        # exactly the documented class (or a subclass), never a numpy internal error
        assert type(info.value).__module__.startswith(("sdsrm", "builtins")), type(info.value)
    else:
        result = row.call(tmp_path)
        assert row.outcome.check(result), f"{row.what}: wrong result {result!r}"


def test_outcome_counts() -> None:
    """The numbers the report quotes: how many rows, how many end in a clear error."""
    errors = sum(isinstance(r.outcome, Raises) for r in ROWS)
    handled = sum(isinstance(r.outcome, Handled) for r in ROWS)
    assert errors + handled == len(ROWS)
    print(f"\n{len(ROWS)} bad inputs: {errors} clear errors, {handled} handled")


def test_random_starts_on_every_manifold_are_checked_not_crashed() -> None:
    """Random garbage (NaN, inf, huge, wrong norm) in random positions of a batch of starts."""
    rng = np.random.default_rng(7)
    for m in (UQ, Euclidean(3), SPD(2), Sphere(2)):
        mdl = model(m)
        good = random_points(m, goal_of(m), 6, seed=2, max_dist=0.5)
        for trial in range(20):
            bad = good.copy().reshape(6, -1)
            i, j = rng.integers(6), rng.integers(bad.shape[1])
            bad[i, j] = rng.choice([NAN, INF, -INF, 1e300, -3.0])
            try:
                out = mdl.rollout(bad.reshape(good.shape), 5)
            except ValueError as exc:
                assert f"x0[{i}]" in str(exc) or f"start {i}" in str(exc), exc
            else:
                assert finite_on_manifold(m, out)
