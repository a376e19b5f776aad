"""Fast stand-ins for the simulation and the learner, following their interfaces.

:class:`FakeSim` follows the :class:`app.teaching.playback.SimLike` protocol with first-order tracking
of the commanded pose; :class:`FakeSkill` follows the ``sdsrm.skill.PoseSkill`` contract with
a linear dynamical system that converges to the goal. Both are only for tests of the app's logic.
"""

from __future__ import annotations

import json
import time

import numpy as np

from sdsrm.fileio import ModelFileError, atomic_write_bytes, npz_bytes, read_npz
from sdsrm.manifolds import quat_slerp
from sdsrm.skill import DesiredPose

GOAL_P = np.array([0.474, 0.185, 0.155])
GOAL_Q = np.array([-0.520, 0.542, 0.442, 0.491]) / np.linalg.norm([-0.520, 0.542, 0.442, 0.491])


class FakeSim:
    """A hand that moves towards the commanded pose with time constant ``tau``."""

    dt = 0.001

    def __init__(self, p0=(0.3, 0.0, 0.5), q0=(0.0, 1.0, 0.0, 0.0), tau: float = 0.03) -> None:
        self.p = np.array(p0, float)
        self.q = np.array(q0, float)
        self.v = np.zeros(3)
        self.target = (self.p.copy(), self.q.copy())
        self.tau = tau
        self.time = 0.0
        self.push_force = np.zeros(3)
        self.push_until = -1.0
        self.K_p = 1000.0 * np.eye(3)
        self.qpos = np.zeros(9)
        self.n_steps = 0

    def ee_pose(self):
        return self.p.copy(), self.q.copy()

    def ee_velocity(self):
        return self.v.copy(), np.zeros(3)

    def set_target(self, p, q, v=None, w=None, K_p=None, K_o=None):
        self.target = (np.array(p, float), np.array(q, float))
        if K_p is not None:
            self.K_p = np.array(K_p, float)

    def push(self, force, duration=0.2):
        self.push_force = np.array(force, float)
        self.push_until = self.time + duration

    def step(self, n: int = 1) -> None:
        for _ in range(n):
            a = self.dt / self.tau
            offset = np.zeros(3)
            if self.time < self.push_until:
                offset = np.linalg.solve(self.K_p, self.push_force)
            p_new = self.p + a * (self.target[0] + offset - self.p)
            self.v = (p_new - self.p) / self.dt
            self.p = p_new
            self.q = quat_slerp(self.q, self.target[1], a)
            self.time += self.dt
            self.n_steps += 1

    def link_poses(self):
        return {"hand": (self.p.copy(), self.q.copy())}  # a robot of one link: the hand

    def reset(self) -> None:
        self.time = 0.0


class FakeRep:
    def __init__(self, skill: "FakeSkill", p0, q0) -> None:
        self.skill = skill
        self.p = np.array(p0, float)
        self.q = np.array(q0, float)

    def step(self, dt, measured_p=None, measured_q=None):
        g, gq = self.skill.goal_position, self.skill.goal_orientation
        v = self.skill.gain * (g - self.p)
        self.p = self.p + dt * v
        self.q = quat_slerp(self.q, gq, min(1.0, self.skill.gain * dt))
        d = np.linalg.norm(g - self.p)
        k = self.skill.k_p_goal / (1.0 + 10 * d)
        return DesiredPose(self.p.copy(), self.q.copy(), v, np.zeros(3), k * np.eye(3), 150.0 * np.eye(3))


class FakeSkill:
    """A ``PoseSkill`` look-alike: straight-line convergence to the last demo point."""

    def __init__(self, n_components=10, k_p_goal=1000.0, k_o_goal=150.0, gain=None, seed=0, fail=False, delay=0.0):
        self.n_components = n_components
        self.k_p_goal = k_p_goal
        self.gain = gain or 2.0
        self.fail = fail
        self.delay = delay

    def fit(self, positions, orientations, dt):
        if self.fail:
            raise ValueError("demo 0: something is wrong")
        time.sleep(self.delay)
        self.goal_position = np.mean([p[-1] for p in positions], axis=0)
        self.goal_orientation = orientations[0][-1].copy()
        self.fit_report = {"train_time_s": 0.01, "rmse_position_m": 0.003, "rmse_orientation_rad": 0.01}
        self.n_fit_samples = [len(p) for p in positions]
        self.fit_dt = dt
        return self

    def start(self, p0, q0):
        return FakeRep(self, p0, q0)

    def save(self, path) -> None:
        """One ``.npz`` file, written as ``PoseSkill.save`` writes (atomically)."""
        meta = {
            "n_components": self.n_components,
            "k_p_goal": self.k_p_goal,
            "gain": self.gain,
            "fit_report": self.fit_report,
        }
        atomic_write_bytes(
            path,
            npz_bytes(
                {
                    "fake_skill": np.array(json.dumps(meta)),
                    "goal_position": np.asarray(self.goal_position, float),
                    "goal_orientation": np.asarray(self.goal_orientation, float),
                }
            ),
        )

    @classmethod
    def load(cls, path) -> "FakeSkill":
        """Read a file of :meth:`save`; ``ModelFileError`` for anything else, as ``PoseSkill.load``."""
        files = read_npz(path)
        try:
            meta = json.loads(str(files["fake_skill"]))
            skill = cls(n_components=meta["n_components"], k_p_goal=meta["k_p_goal"], gain=meta["gain"])
            skill.fit_report = meta["fit_report"]
            skill.goal_position = files["goal_position"].reshape(3)
            skill.goal_orientation = files["goal_orientation"].reshape(4)
        except (KeyError, ValueError, TypeError) as exc:
            raise ModelFileError(f"{path}: not a fake skill ({type(exc).__name__}: {exc})") from None
        return skill


__all__ = ["FakeSim", "FakeSkill", "GOAL_P", "GOAL_Q"]
