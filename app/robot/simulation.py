"""The simulated Panda under Cartesian impedance control: a plain class, no viser.

Thread safety: the app's GUI callbacks run in a thread pool while a loop calls :meth:`PandaSim.step`;
every public method takes the same re-entrant lock, so a target is never half-written while
the physics runs.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from typing import Any

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from sdsrm.manifolds import quat_continuous

from .controller import CartesianImpedanceController, _check_vec
from .defaults import RUNTIME
from .panda import (
    ARM_JOINT_NAMES,
    FINGER_JOINT_NAMES,
    FINGER_OPENING,
    HAND_BODY,
    HOME_Q,
    TCP_SITE,
    Scene,
    build_mujoco_model,
)

__all__ = ["COMPLIANT_K_O", "COMPLIANT_K_P", "DEFAULT_K_O", "DEFAULT_K_P", "PandaSim"]

Array = NDArray[np.float64]

DEFAULT_K_P, DEFAULT_K_O = RUNTIME.goal_stiffness
"""Translational (N/m) and rotational (Nm/rad) stiffness of the paper's stacking task."""
COMPLIANT_K_P, COMPLIANT_K_O = RUNTIME.hand_guiding_stiffness
"""Translational (N/m) and rotational (Nm/rad) stiffness of the hand-guiding mode."""


class PandaSim:
    """MuJoCo Panda with a Cartesian impedance controller at 1 kHz.

    Parameters
    ----------
    scene : {"stack", "drill", "empty"}
        See :func:`app.robot.panda.scene_objects`.
    **controller_options
        Passed to :class:`app.robot.controller.CartesianImpedanceController`
        (``damping_ratio``, ``null_stiffness``, ...).

    Attributes
    ----------
    model : mujoco.MjModel
    data : mujoco.MjData
    controller : CartesianImpedanceController
    lock : threading.RLock
        Held by every public method; hold it yourself to read several values consistently.

    Examples
    --------
    >>> sim = PandaSim()
    >>> p, q = sim.ee_pose()
    >>> sim.set_target(p + [0.0, 0.1, 0.0], q)
    >>> sim.step(500)          # 0.5 s
    """

    def __init__(self, scene: Scene = "stack", **controller_options: Any) -> None:
        self.scene = scene
        self.model = build_mujoco_model(scene)
        self.data = mujoco.MjData(self.model)
        self.controller = CartesianImpedanceController(self.model, **controller_options)
        self.lock = threading.RLock()
        m = self.model
        self._site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, TCP_SITE)
        self._hand = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, HAND_BODY)
        self._qpos_ids = self.controller._qpos_slice
        self._finger_qpos = [int(m.jnt_qposadr[m.joint(n).id]) for n in FINGER_JOINT_NAMES]
        self._finger_act = m.actuator("panda_finger").id
        self._push_force = np.zeros(3)
        self._push_torque = np.zeros(3)
        self._push_until = -1.0
        self._jacp = np.zeros((3, m.nv))
        self._jacr = np.zeros((3, m.nv))
        self._stale = True  # positions changed since the last kinematics pass
        self._last_q = np.array([1.0, 0.0, 0.0, 0.0])
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(
        self,
        q: ArrayLike = HOME_Q,
        gripper: float = FINGER_OPENING,
        q_null: ArrayLike | None = None,
    ) -> None:
        """Put the arm at rest at ``q`` and hold the TCP pose there, stiffness back to default.

        Parameters
        ----------
        q : array, shape (7,)
            Arm joint positions (rad). For the stacking task use
            :data:`app.robot.panda.STACK_START_JOINTS`.
        gripper : float
            Finger joint position (m per finger, 0 .. 0.04).
        q_null : array, shape (7,), optional
            Posture of the controller's null-space term; default ``q``.
        """
        q = _check_vec(q, 7, "q")
        q_null = q if q_null is None else _check_vec(q_null, 7, "q_null")
        with self.lock:
            mujoco.mj_resetData(self.model, self.data)
            self.data.qpos[self._qpos_ids] = q
            self.data.qpos[self._finger_qpos] = gripper
            self.data.ctrl[self._finger_act] = float(np.clip(gripper, 0.0, 0.04))
            self._push_until = -1.0
            self._push_force[:] = 0.0
            self._push_torque[:] = 0.0
            mujoco.mj_forward(self.model, self.data)
            self._stale = False
            self._last_q[:] = (1.0, 0.0, 0.0, 0.0)
            p, quat = self.ee_pose()
            self.controller.set_target(p, quat, K_p=DEFAULT_K_P, K_o=DEFAULT_K_O)
            self.controller.set_null_posture(q_null)

    @property
    def dt(self) -> float:
        """Physics time step (s): 1 ms."""
        return float(self.model.opt.timestep)

    @property
    def time(self) -> float:
        """Simulated time (s)."""
        return float(self.data.time)

    @property
    def qpos(self) -> Array:
        """Arm joint positions (rad), shape (7,) (a copy)."""
        with self.lock:
            return self.data.qpos[self._qpos_ids].copy()

    @property
    def qvel(self) -> Array:
        """Arm joint velocities (rad/s), shape (7,) (a copy)."""
        with self.lock:
            return self.data.qvel[self.controller._dof_slice].copy()

    @property
    def tau(self) -> Array:
        """Last commanded arm torques (Nm), shape (7,) (a copy)."""
        with self.lock:
            return self.controller.tau.copy()

    def joint_cfg(self) -> dict[str, float]:
        """Joint positions keyed by URDF joint name, for ``ViserUrdf.update_cfg``.

        Returns
        -------
        dict
            The 8 actuated URDF joints: ``panda_joint1..7`` and ``panda_finger_joint1``
            (``panda_finger_joint2`` is a mimic joint; yourdfpy derives it).
        """
        with self.lock:
            qpos = self.data.qpos
            cfg = {name: float(v) for name, v in zip(ARM_JOINT_NAMES, qpos[self._qpos_ids])}
            cfg[FINGER_JOINT_NAMES[0]] = float(qpos[self._finger_qpos[0]])
            return cfg

    def joint_positions(self) -> Array:
        """The same values as :meth:`joint_cfg` as an array, shape (8,), in yourdfpy's actuated order."""
        with self.lock:
            return np.append(self.data.qpos[self._qpos_ids], self.data.qpos[self._finger_qpos[0]])

    def link_poses(self, names: Sequence[str]) -> tuple[Array, Array]:
        """Poses of the URDF links ``names`` in the base frame (MuJoCo's bodies carry the link frames).

        Returns
        -------
        p : array, shape (n, 3)
            Positions (m).
        q : array, shape (n, 4)
            Orientations ``(w, x, y, z)``.

        Raises
        ------
        KeyError
            Naming a link the model does not have.
        """
        with self.lock:
            self._sync()
            ids = [self._body_id(name) for name in names]
            return self.data.xpos[ids].copy(), self.data.xquat[ids].copy()

    @property
    def link_names(self) -> list[str]:
        """The URDF links the model has (MuJoCo's bodies but the world), in model order."""
        return [mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_BODY, i) for i in range(1, self.model.nbody)]

    def _body_id(self, name: str) -> int:
        body = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, name)
        if body < 0:
            raise KeyError(f"the simulated Panda has no link {name!r}")
        return int(body)

    def _sync(self) -> None:
        # After mj_step2 the stored kinematics belong to the previous state; refresh on demand.
        if self._stale:
            mujoco.mj_kinematics(self.model, self.data)
            mujoco.mj_comPos(self.model, self.data)
            self._stale = False

    def ee_pose(self) -> tuple[Array, Array]:
        """TCP pose in the robot base frame.

        Returns
        -------
        p : array, shape (3,)
            Position (m).
        q : array, shape (4,)
            Orientation ``(w, x, y, z)``; of ``q`` and ``-q`` the one closer to the previous call's
            result (so successive poses are sign-continuous; ``w >= 0`` preferred after
            :meth:`reset`).
        """
        with self.lock:
            self._sync()
            p = self.data.site_xpos[self._site].copy()
            q = np.zeros(4)
            mujoco.mju_mat2Quat(q, self.data.site_xmat[self._site])
            # Keep the sign continuous along the motion (recordings need it): at the home pose
            # w = 0, where a "w >= 0" rule would flip the quaternion at random.
            q = quat_continuous(q, previous=self._last_q)
            self._last_q[:] = q
            return p, q

    def ee_velocity(self) -> tuple[Array, Array]:
        """TCP twist in the robot base frame.

        Returns
        -------
        v : array, shape (3,)
            Linear velocity (m/s) of the TCP point.
        w : array, shape (3,)
            Angular velocity (rad/s).
        """
        with self.lock:
            self._sync()
            mujoco.mj_jacSite(self.model, self.data, self._jacp, self._jacr, self._site)
            return self._jacp @ self.data.qvel, self._jacr @ self.data.qvel

    # ------------------------------------------------------------------ commands
    def set_target(
        self,
        p_d: ArrayLike,
        q_d: ArrayLike,
        v_d: ArrayLike | None = None,
        w_d: ArrayLike | None = None,
        K_p: ArrayLike = DEFAULT_K_P,
        K_o: ArrayLike = DEFAULT_K_O,
    ) -> None:
        """Set the desired TCP pose, twist feed-forward and stiffness (may change every step).

        Parameters
        ----------
        p_d : array, shape (3,)
            Position (m).
        q_d : array, shape (4,)
            Unit quaternion ``(w, x, y, z)``.
        v_d, w_d : array, shape (3,), optional
            Desired linear (m/s) and angular (rad/s) velocity; default zero.
        K_p : float or array, shape (3, 3)
            Translational stiffness (N/m), SPD; a float means ``K_p I``.
        K_o : float or array, shape (3, 3)
            Rotational stiffness (Nm/rad), SPD; a float means ``K_o I``.

        Raises
        ------
        ValueError
            Wrong shapes, a non-unit quaternion, or a stiffness that is not SPD. The previous
            target stays active then.
        """
        with self.lock:
            self.controller.set_target(p_d, q_d, v_d, w_d, K_p, K_o)

    def set_compliant_target(
        self,
        p: ArrayLike,
        q: ArrayLike,
        K_p: float = COMPLIANT_K_P,
        K_o: float = COMPLIANT_K_O,
    ) -> None:
        """Hand-guiding mode: follow a dragged target softly, as in kinesthetic teaching.

        Low stiffness, no velocity feed-forward: the arm lags behind and yields to pushes like a
        gravity-compensated robot moved by a hand. Call it on every drag update of the gizmo.

        Parameters
        ----------
        p : array, shape (3,)
            Dragged position (m).
        q : array, shape (4,)
            Dragged orientation ``(w, x, y, z)``.
        K_p, K_o : float
            Stiffness (N/m, Nm/rad).
        """
        self.set_target(p, q, None, None, K_p, K_o)

    follow_handle = set_compliant_target

    def set_gripper(self, opening: float) -> None:
        """Finger position servo target (m per finger, clipped to 0 .. 0.04)."""
        with self.lock:
            self.data.ctrl[self._finger_act] = float(np.clip(opening, 0.0, 0.04))

    def apply_push(self, force: ArrayLike, duration_s: float, torque: ArrayLike | None = None) -> None:
        """Push the hand: a force (N, base frame) at the TCP for ``duration_s`` seconds.

        Applied through ``xfrc_applied`` of the hand body, with the moment that moves its point
        of application from the body's centre of mass to the TCP. A new push replaces the old.

        Parameters
        ----------
        force : array, shape (3,)
            Force (N, base frame) at the TCP.
        duration_s : float
            How long it acts (s).
        torque : array, shape (3,), optional
            A torque (Nm, base frame) on the hand as well; default none.
        """
        f = _check_vec(force, 3, "force")
        m = np.zeros(3) if torque is None else _check_vec(torque, 3, "torque")
        if not np.isfinite(duration_s) or duration_s < 0.0:
            raise ValueError(f"duration_s must be >= 0, got {duration_s}")
        with self.lock:
            self._push_force[:] = f
            self._push_torque[:] = m
            self._push_until = self.data.time + float(duration_s)

    @property
    def pushing(self) -> bool:
        """Whether a push is active."""
        return self.data.time < self._push_until - 1e-12

    # ------------------------------------------------------------------ physics
    def step(self, n: int = 1) -> None:
        """Advance ``n`` physics steps of 1 ms, running the controller before each.

        Parameters
        ----------
        n : int
            Number of steps (>= 0).
        """
        if n < 0:
            raise ValueError(f"n must be >= 0, got {n}")
        m, d, ctrl = self.model, self.data, self.controller
        xfrc = d.xfrc_applied[self._hand]
        with self.lock:
            for _ in range(n):
                mujoco.mj_step1(m, d)  # kinematics, M, bias forces at the current state
                if d.time < self._push_until - 1e-12:
                    r = d.site_xpos[self._site] - d.xipos[self._hand]
                    xfrc[:3] = self._push_force
                    xfrc[3:] = np.cross(r, self._push_force) + self._push_torque
                elif self._push_until >= 0.0:
                    xfrc[:] = 0.0
                    self._push_until = -1.0
                ctrl.compute(d)
                mujoco.mj_step2(m, d)
            self._stale = self._stale or n > 0
