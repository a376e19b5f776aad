"""Wrote the files in this folder with sdsrm at commit 8bf5c6d (format version 1, before load
validation); the tests check that such files still load and roll out the same. Run from the
repository root: python tests/core/data/make_fixtures.py"""
import sys
import numpy as np
sys.path.insert(0, "tests")
from core.conftest import synthetic_demos
from core.test_skill import pose_demos
from sdsrm import SDSRM
from sdsrm.manifolds import UnitQuaternion
from sdsrm.skill import PoseSkill

m = UnitQuaternion()
demos = synthetic_demos(m, n_demos=2, n_samples=30)
model = SDSRM(m, n_components=3, gate_dof=30.0).fit(demos, 0.03)
model.save("tests/core/data/model-v1-quaternion.npz")
np.save("tests/core/data/model-v1-quaternion-rollout.npy", model.rollout(np.stack([d[0] for d in demos]), 20))
ps, qs = pose_demos(n=2, length=25)
skill = PoseSkill(n_components=3).fit(ps, qs, dt=0.02)
skill.save("tests/core/data/skill-v1.npz")
poses = skill.rollout(ps[0][0], qs[0][0], 15)
np.save("tests/core/data/skill-v1-rollout.npy", np.array([np.concatenate([d.p, d.q, d.K_p.ravel()]) for d in poses]))
