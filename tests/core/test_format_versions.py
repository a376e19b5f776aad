"""Format versions of the files the library writes: older versions are migrated, newer refused.

Version 0 is a file without a ``version`` (the fields of version 1). The files of the previous
version are written here from literal configs, the arrays taken from a model fitted in the test.
"""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from sdsrm import SDSRM
from sdsrm.fileio import ModelFileError, migrated, set_version
from sdsrm.manifolds import UnitQuaternion
from sdsrm.model import FORMAT_VERSION, MODEL_MIGRATIONS
from sdsrm.skill import SKILL_FORMAT_VERSION, SKILL_MIGRATIONS, PoseSkill

from .conftest import synthetic_demos
from .test_skill import pose_demos

DT = 0.05


@cache
def quaternion_model() -> SDSRM:
    return SDSRM(UnitQuaternion(), 4).fit(synthetic_demos(UnitQuaternion(), n_demos=2, n_samples=40), DT)


@cache
def pose_skill() -> PoseSkill:
    ps, qs = pose_demos(n=3, length=40)
    return PoseSkill(n_components=4).fit(ps, qs, 0.02)


def _with_entry(tmp: Path, arrays: dict[str, np.ndarray], key: str, entry: dict) -> Path:
    data = dict(arrays)
    data[key] = np.array(json.dumps(entry))
    path = tmp / "old.npz"
    np.savez(path, **data)
    return path


# ------------------------------------------------------------------------ the mechanism
def test_migrated_runs_every_step_from_the_files_version() -> None:
    steps = {0: set_version(1), 1: lambda d: {**d, "version": 2, "renamed": d["old"]}}
    assert migrated({"old": 3}, steps, 2, source="f.json") == {"old": 3, "version": 2, "renamed": 3}
    assert migrated({"version": 1, "old": 4}, steps, 2, source="f.json")["renamed"] == 4
    current = {"version": 2, "renamed": 5}
    assert migrated(current, steps, 2, source="f.json") is current


@pytest.mark.parametrize("version", [-1, 1.0, "1", True, None])
def test_migrated_refuses_a_version_that_is_not_a_whole_number(version: object) -> None:
    with pytest.raises(ValueError, match=r"^f\.json: format version .* is not a whole number >= 0$"):
        migrated({"version": version}, {0: set_version(1)}, 1, source="f.json")


class FileKindError(ValueError):
    """The error a file kind raises for its files."""


def test_migrated_refuses_a_newer_version_naming_the_file_and_both_versions() -> None:
    with pytest.raises(FileKindError, match=r"^f\.json has format version 3; this sdsrm reads version 2 and older"):
        migrated({"version": 3}, {}, 2, source="f.json", error=FileKindError)


def test_every_table_covers_every_older_version() -> None:
    for table, current in ((MODEL_MIGRATIONS, FORMAT_VERSION), (SKILL_MIGRATIONS, SKILL_FORMAT_VERSION)):
        assert sorted(table) == list(range(current))


# ----------------------------------------------------------------------------- models
def _v0_model_config(model: SDSRM) -> dict:
    """The config of a model file written before configs carried a version."""
    return {
        "format": "sdsrm-model", "manifold": {"type": "UnitQuaternion"}, "n_components": model.n_components,
        "gain": None, "tangent_space": "goal", "inverse": "newton", "reg": list(model.reg), "max_iter": model.max_iter,
        "tol": model.tol, "seed": model.seed, "max_em_samples": model.max_em_samples,
        "inverse_prior": model.inverse_prior, "identity_reg": model.identity_reg,
        "background_weight": model.background_weight, "gate_floor": model.gate_floor,
        "gain_": model.gain_, "dt_": model.dt_, "scale_": model.scale_, "reg_": model.reg_,
    }  # fmt: skip


def test_a_model_file_of_version_0_loads_as_version_1(tmp_path: Path) -> None:
    model = quaternion_model()
    path = _with_entry(tmp_path, model.to_arrays(), "config", _v0_model_config(model))
    old = SDSRM.load(path)
    x0 = synthetic_demos(UnitQuaternion(), n_demos=2, n_samples=40)[0][0]
    assert np.array_equal(old.rollout(x0, 30), model.rollout(x0, 30))
    old.save(tmp_path / "again.npz")
    assert json.loads(str(np.load(tmp_path / "again.npz")["config"]))["version"] == FORMAT_VERSION


def test_a_model_file_of_a_newer_version_is_refused(tmp_path: Path) -> None:
    model = quaternion_model()
    config = {**_v0_model_config(model), "version": FORMAT_VERSION + 1}
    path = _with_entry(tmp_path, model.to_arrays(), "config", config)
    message = (
        rf"^{path}: 'config' has format version {FORMAT_VERSION + 1}; "
        rf"this sdsrm reads version {FORMAT_VERSION} and older"
    )
    with pytest.raises(ModelFileError, match=message):
        SDSRM.load(path)


# ------------------------------------------------------------------------ pose skills
def _v0_skill_entry(skill: PoseSkill) -> dict:
    """The ``skill`` entry of a pose-skill file written before it carried a version."""
    return {
        "format": "sdsrm-pose-skill", "n_components": skill.n_components, "k_p_goal": skill.k_p_goal,
        "k_o_goal": skill.k_o_goal, "k_p_min": skill.k_p_min, "k_o_min": skill.k_o_min, "gain": None,
        "seed": skill.seed, "motion_options": skill.motion_options, "speed_limit_factor": skill.speed_limit_factor,
        "dt_": skill.dt_, "fit_report": {"train_time_s": 0.1},
    }  # fmt: skip


def _skill_arrays(skill: PoseSkill, tmp: Path) -> dict[str, np.ndarray]:
    skill.save(tmp / "current.npz")
    with np.load(tmp / "current.npz", allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def test_a_pose_skill_file_of_version_0_loads_as_version_1(tmp_path: Path) -> None:
    skill = pose_skill()
    path = _with_entry(tmp_path, _skill_arrays(skill, tmp_path), "skill", _v0_skill_entry(skill))
    old = PoseSkill.load(path)
    p0, q0 = skill.default_start_
    assert all(
        np.array_equal(a.p, b.p) and np.array_equal(a.q, b.q)
        for a, b in zip(old.rollout(p0, q0, 20), skill.rollout(p0, q0, 20))
    )


def test_a_pose_skill_file_of_a_newer_version_is_refused(tmp_path: Path) -> None:
    skill = pose_skill()
    entry = {**_v0_skill_entry(skill), "version": SKILL_FORMAT_VERSION + 1}
    path = _with_entry(tmp_path, _skill_arrays(skill, tmp_path), "skill", entry)
    message = (
        rf"^{path}: 'skill' has format version {SKILL_FORMAT_VERSION + 1}; "
        rf"this sdsrm reads version {SKILL_FORMAT_VERSION} and older"
    )
    with pytest.raises(ModelFileError, match=message):
        PoseSkill.load(path)
