"""The app's view of the simulation: a thin adapter around :class:`app.robot.PandaSim`.

The app's logic (:mod:`app.teaching.session`, :mod:`app.teaching.playback`) talks to any object with this
interface, so tests can use a fast stand-in; :class:`SimLink` provides it for the MuJoCo Panda.
"""

from __future__ import annotations

from typing import Any

import numpy as np

#: Arm configuration (rad) the app starts in and pulls the redundancy towards: the hand above the
#: table holding the bottle in the stacking orientation. The Panda reaches the paper's stacking
#: pose only on this branch (wrist turned); from the default home pose, the null-space posture
#: term would drag it to a joint limit 15 mm short of the goal. Found by numerical inverse
#: kinematics (joint 2 to 7 at least 0.4 rad inside their limits).
TASK_READY_Q = np.array([-0.4319, -0.1509, -0.1124, -2.3458, 1.2878, 1.1899, -1.326])


class SimLink:
    """Adapter from :class:`app.robot.PandaSim` to the interface the session uses.

    Parameters
    ----------
    sim : PandaSim, optional
        Built with the stacking scene when omitted.
    ready_q : array, shape (7,), optional
        Start configuration and null-space posture; default :data:`TASK_READY_Q`.
    """

    def __init__(self, sim: Any = None, ready_q: np.ndarray | None = None) -> None:
        if sim is None:
            from app.robot import PandaSim

            sim = PandaSim(scene="stack")
        self.sim = sim
        from app.robot import TIMESTEP

        self.dt = float(TIMESTEP)
        self.ready_q = np.array(TASK_READY_Q if ready_q is None else ready_q, dtype=float)
        self._links = sim.link_names
        self.reset()

    @property
    def time(self) -> float:
        """Simulated time (s)."""
        return self.sim.time

    def step(self, n: int = 1) -> None:
        """Advance ``n`` physics steps."""
        self.sim.step(n)

    def ee_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Hand (TCP) position (3,) and orientation (4,) ``(w, x, y, z)``."""
        return self.sim.ee_pose()

    def ee_velocity(self) -> tuple[np.ndarray, np.ndarray]:
        """Hand linear (3,) and angular (3,) velocity."""
        return self.sim.ee_velocity()

    def set_target(self, p, q, v=None, w=None, K_p=None, K_o=None) -> None:
        """Desired pose, velocity feed-forward and stiffness for the impedance controller."""
        from app.robot import DEFAULT_K_O, DEFAULT_K_P

        self.sim.set_target(
            p,
            q,
            v,
            w,
            DEFAULT_K_P if K_p is None else K_p,
            DEFAULT_K_O if K_o is None else K_o,
        )

    def push(self, force: np.ndarray, duration: float) -> None:
        """External force (N) at the hand for ``duration`` seconds."""
        self.sim.apply_push(force, duration)

    def link_poses(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Every URDF link's pose: name -> (position (3,), orientation (4,) ``(w, x, y, z)``)."""
        p, q = self.sim.link_poses(self._links)
        return {name: (pi, qi) for name, pi, qi in zip(self._links, p, q)}

    def reset(self) -> None:
        """Back to the ready configuration, holding the hand there."""
        self.sim.controller.set_null_posture(self.ready_q)
        self.sim.reset(q=self.ready_q)
