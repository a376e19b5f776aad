"""A full-pose skill: position, orientation and variable stiffness learned together (Section 7).

From one set of pose demonstrations (positions ``(L, 3)`` in m and unit quaternions ``(L, 4)``,
w first) four SDS-RM models are trained:

* position on ``Euclidean(3)``, orientation on ``UnitQuaternion()``;
* position stiffness and orientation stiffness on ``SPD(3)``: the profiles of eqs. 22-24 from the
  variability of the time-aligned demonstrations (:mod:`sdsrm.stiffness`), each learned as a
  stable DS that converges to ``k_goal I`` as the motion converges to its goal.

:meth:`PoseSkill.start` returns an online generator that, step by step, gives the desired pose,
velocity and stiffness for a Cartesian impedance controller; goal switching moves the position
and orientation goals (the stiffness keeps its learned profile).

Orientations: ``q`` and ``-q`` are one rotation, and the skill treats them so. Demonstrations
may come with either sign, or with sign flips in the middle; a start ``q0``, a measured
orientation or a new goal may have either sign: each is taken as its representative nearest the
goal (:meth:`sdsrm.manifolds.UnitQuaternion.canonical`), so the robot always turns the short way
(at most 180 degrees), and a start at ``-goal`` is at the goal. The desired orientations are
given on the goal's side.
"""

from __future__ import annotations

import inspect
import json
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar, cast

import numpy as np
from numpy.typing import ArrayLike

from .fileio import Migration, atomic_write_bytes, npz_bytes, read_npz, set_version
from .manifolds import SPD, Euclidean, UnitQuaternion, quat_conjugate, quat_log, quat_multiply
from .manifolds.base import Array
from .model import (
    SDSRM,
    NotFittedError,
    Reproduction,
    _array_entry,
    _config_entry,
    _field,
    _point_entry,
    model_file_errors,
    unchanged_on_failure,
)
from .preprocess import (
    DemoError,
    consistent_quaternions,
    positive_number,
    real_number,
    resample,
    validate_demos,
    whole_number,
)
from .stiffness import stiffness_from_demos

T = TypeVar("T")

#: A measured pose further than this from the desired one re-anchors the skill (a push).
REANCHOR_DISTANCE_M = 0.02
REANCHOR_ANGLE_RAD = 0.05
#: Demonstrations that never leave their end by more than this hold that system still.
STILL_DISTANCE_M = 1e-4
STILL_ANGLE_RAD = 1e-3
#: SDSRM options of the position and orientation systems. A robot's goal is moved and its start
#: can be anywhere, so starts beside the demonstrations matter more than on a benchmark: floored
#: gates with Student-t tails and no background component keep the path smooth there. Measured
#: by ``sdsrm-sim far-starts`` on the simulated stacking demos, at the same demo error (11 mm),
#: from 60 starts 30 cm and 0.5 rad beside the demos: the fastest desired speed falls from
#: 4.2 m/s (SDSRM's defaults) to 2.9 m/s (floored gates, no background) and 0.42 m/s (and t
#: gates), against 0.21 m/s demonstrated; the angular one from 6.5 rad/s (floor) to 0.87 rad/s
#: (0.51 demonstrated); the largest step with the moved rack from 58 to 5.5 and 4.7 mm. On LASA
#: the floor costs accuracy (0.023 -> 0.028), so these are not SDSRM's defaults.
MOTION_OPTIONS: dict[str, Any] = {"gate_floor": 0.003, "background_weight": 0.0, "gate_dof": 30.0}
#: The desired pose never moves faster than this many times the fastest demonstration (per
#: system, chart speed): a safety net for wherever the map is still steep. With
#: :data:`MOTION_OPTIONS` the 60 starts of ``sdsrm-sim far-starts`` stay under it (0.42 m/s and
#: 0.87 rad/s against limits of 0.43 m/s and 1.02 rad/s); with Gaussian gates they would not
#: (2.9 m/s, 6.5 rad/s). Starts further away move faster legitimately and are slowed down.
SPEED_LIMIT_FACTOR = 2.0
#: The version of the ``skill`` entry (format ``sdsrm-pose-skill``) that :meth:`PoseSkill.save`
#: writes; its four models are model files of :data:`sdsrm.model.FORMAT_VERSION`.
SKILL_FORMAT_VERSION = 1
#: Version ``v`` of a skill entry -> the migration to ``v + 1``. Version 0 has no ``version``
#: (the fields of version 1; ``speed_limit_factor`` is optional within version 1).
SKILL_MIGRATIONS: dict[int, Migration] = {0: set_version(1)}
#: The :class:`sdsrm.SDSRM` options ``motion_options`` may set (the skill sets the others).
MOTION_OPTION_NAMES = frozenset(
    name
    for name, p in inspect.signature(SDSRM.__init__).parameters.items()
    if p.kind is inspect.Parameter.KEYWORD_ONLY and name not in ("gain", "seed")
)


@dataclass(frozen=True)
class DesiredPose:
    """What the skill asks of the controller at one instant.

    Attributes
    ----------
    p : array, shape (3,)
        Desired position (m).
    q : array, shape (4,)
        Desired orientation, unit quaternion ``(w, x, y, z)``.
    v : array, shape (3,)
        Desired linear velocity (m/s).
    w : array, shape (3,)
        Desired angular velocity (rad/s, full angle, base frame).
    K_p : array, shape (3, 3)
        Position stiffness (N/m), SPD.
    K_o : array, shape (3, 3)
        Orientation stiffness (Nm/rad), SPD.
    """

    p: Array
    q: Array
    v: Array
    w: Array
    K_p: Array
    K_o: Array


class PoseSkill:
    """Position, orientation and stiffness skills learned from pose demonstrations.

    Parameters
    ----------
    n_components : int
        Gaussians per system (the paper: 10).
    k_p_goal, k_o_goal : float
        Stiffness where the demonstrations agree: 1000 N/m and 150 Nm/rad in the paper.
    k_p_min, k_o_min : float
        Lower bounds of the stiffness eigenvalues.
    gain : float, optional
        Base gain of all four systems (default: SDSRM's, from the demonstrations' duration).
    seed : int
        Seed of the GMM initialisations.
    motion_options : dict, optional
        Extra :class:`sdsrm.SDSRM` options of the position and orientation systems; default
        :data:`MOTION_OPTIONS`.
    speed_limit_factor : float or None
        The reproduction's position and orientation never move faster than this many times
        their fastest demonstration (:data:`SPEED_LIMIT_FACTOR`); ``None``: no limit.
    """

    def __init__(
        self,
        n_components: int = 10,
        *,
        k_p_goal: float = 1000.0,
        k_o_goal: float = 150.0,
        k_p_min: float = 100.0,
        k_o_min: float = 10.0,
        gain: float | None = None,
        seed: int = 0,
        motion_options: dict[str, Any] | None = None,
        speed_limit_factor: float | None = SPEED_LIMIT_FACTOR,
    ) -> None:
        self.n_components = whole_number(n_components, "n_components")
        self.k_p_goal = positive_number(k_p_goal, "k_p_goal")
        self.k_o_goal = positive_number(k_o_goal, "k_o_goal")
        self.k_p_min = real_number(k_p_min, "k_p_min", lower=0.0, strict=True, upper=self.k_p_goal)
        self.k_o_min = real_number(k_o_min, "k_o_min", lower=0.0, strict=True, upper=self.k_o_goal)
        self.gain = None if gain is None else positive_number(gain, "gain")
        self.seed = whole_number(seed, "seed", lower=0)
        options = MOTION_OPTIONS if motion_options is None else motion_options
        if not isinstance(options, dict) or not set(options) <= MOTION_OPTION_NAMES:
            unknown = sorted(set(options) - MOTION_OPTION_NAMES) if isinstance(options, dict) else options
            raise ValueError(
                f"motion_options must be a dict of SDSRM options {sorted(MOTION_OPTION_NAMES)}; got {unknown!r}"
            )
        # Checked now, by the estimator that will use them, rather than at the first fit.
        SDSRM(Euclidean(3), self.n_components, gain=self.gain, seed=self.seed, **options)
        self.motion_options = dict(options)
        self.speed_limit_factor = (
            None if speed_limit_factor is None else positive_number(speed_limit_factor, "speed_limit_factor")
        )

    # ----------------------------------------------------------------------------- fit
    def fit(self, positions: Iterable[ArrayLike], orientations: Iterable[ArrayLike], dt: float) -> PoseSkill:
        """Learn the skill from pose demonstrations.

        Parameters
        ----------
        positions : list of array, shape (L_d, 3)
            Any iterable (a generator is consumed once).
        orientations : list of array, shape (L_d, 4)
            Unit quaternions ``(w, x, y, z)``, the same number of samples as the positions of
            the same demonstration; either sign, and sign flips within a demonstration, give the
            same skill (see the module docstring).
        dt : float
            Sampling time (s), a finite number > 0.

        Returns
        -------
        PoseSkill
            ``self``; ``fit_report`` holds training times and reproduction errors.

        Raises
        ------
        DemoError
            Bad demonstrations, naming the demo, the sample and whether positions or
            orientations (see :meth:`sdsrm.SDSRM.fit`).
        ValueError
            A bad ``dt``.
        """
        with unchanged_on_failure(self):
            return self._fit(positions, orientations, dt)

    def _fit(self, positions: Iterable[ArrayLike], orientations: Iterable[ArrayLike], dt: float) -> PoseSkill:
        t0 = time.perf_counter()
        dt = positive_number(dt, "dt")
        pos = _named("positions", validate_demos, Euclidean(3), positions)
        ori = _named("orientations", validate_demos, UnitQuaternion(), orientations)
        if len(pos) != len(ori):
            raise DemoError(f"{len(pos)} position demos but {len(ori)} orientation demos")
        for i, (p, q) in enumerate(zip(pos, ori)):
            if len(p) != len(q):
                raise DemoError(f"demo {i} has {len(p)} positions but {len(q)} orientations")
        ori = consistent_quaternions(UnitQuaternion(), ori)
        kw: dict[str, Any] = dict(gain=self.gain, seed=self.seed, **self.motion_options)
        # A system the teacher never moved (say, the orientation) only holds its goal.
        moves_p = max(float(np.max(np.linalg.norm(p - p[-1], axis=1))) for p in pos) > STILL_DISTANCE_M
        moves_q = max(float(np.max(UnitQuaternion().dist(q, q[-1][None]))) for q in ori) > STILL_ANGLE_RAD / 2
        if not (moves_p or moves_q):
            raise DemoError("the demonstrations do not move: neither the position nor the orientation changes")
        times = {}
        t = time.perf_counter()
        if moves_p:
            self.position_model = _named("positions", SDSRM(Euclidean(3), self.n_components, **kw).fit, pos, dt)
        times["position_s"] = time.perf_counter() - t
        t = time.perf_counter()
        if moves_q:
            self.orientation_model = _named(
                "orientations", SDSRM(UnitQuaternion(), self.n_components, **kw).fit, ori, dt
            )
        times["orientation_s"] = time.perf_counter() - t
        gain = (self.position_model if moves_p else self.orientation_model).gain_
        if not moves_p:
            self.position_model = SDSRM.base_only(Euclidean(3), np.mean([p[-1] for p in pos], axis=0), dt, gain)
        if not moves_q:
            self.orientation_model = SDSRM.base_only(
                UnitQuaternion(), UnitQuaternion().mean(np.stack([q[-1] for q in ori])), dt, gain
            )

        # Stiffness profiles from the time-aligned demonstrations (eqs. 22-24).
        t = time.perf_counter()
        n_aligned = int(round(np.mean([len(p) for p in pos])))
        dt_aligned = dt * (float(np.mean([len(p) for p in pos])) - 1) / (n_aligned - 1)
        p_al = np.stack([resample(Euclidean(3), p, n_aligned) for p in pos])
        q_al = np.stack([resample(UnitQuaternion(), q, n_aligned) for q in ori])
        g_q = self.orientation_model.goal_
        # Full-angle rotation vectors, so that K_o is in Nm per radian of rotation.
        o_al = 2.0 * UnitQuaternion().log_coords(g_q, q_al)
        self.stiffness_profile_p_ = stiffness_from_demos(p_al, self.k_p_goal, self.k_p_min)
        self.stiffness_profile_o_ = stiffness_from_demos(o_al, self.k_o_goal, self.k_o_min)
        goal_p = self.k_p_goal * np.eye(3)
        goal_o = self.k_o_goal * np.eye(3)
        self.stiffness_p_model = self._fit_stiffness(self.stiffness_profile_p_, goal_p, dt_aligned)
        self.stiffness_o_model = self._fit_stiffness(self.stiffness_profile_o_, goal_o, dt_aligned)
        times["stiffness_s"] = time.perf_counter() - t
        times["train_time_s"] = time.perf_counter() - t0

        # Reproduction errors from each demonstration's start (time-indexed RMSE).
        starts_p = np.stack([p[0] for p in pos])
        starts_q = np.stack([q[0] for q in ori])
        rmse_p, rmse_o = [], []
        for i, (p, q) in enumerate(zip(pos, ori)):
            rp = self.position_model.rollout(starts_p[i], len(p))
            rq = self.orientation_model.rollout(starts_q[i], len(q))
            rmse_p.append(float(np.sqrt(np.mean(np.sum((rp - p) ** 2, axis=1)))))
            rmse_o.append(float(np.sqrt(np.mean(UnitQuaternion().dist(rq, q) ** 2)) * 2.0))
        self.fit_report = {
            **times,
            "n_demos": len(pos),
            "n_samples": [len(p) for p in pos],
            "rmse_position_m": float(np.mean(rmse_p)),
            "rmse_orientation_rad": float(np.mean(rmse_o)),
            "rmse_position_per_demo_m": rmse_p,
            "rmse_orientation_per_demo_rad": rmse_o,
        }
        self.dt_ = float(dt)
        self.default_start_ = (pos[0][0].copy(), ori[0][0].copy())
        return self

    def _speed_limit(self, model: SDSRM) -> float | None:
        """The chart speed limit of a motion system, or ``None`` (no factor, or a still system)."""
        if self.speed_limit_factor is None or not model.max_demo_speed_:
            return None
        return self.speed_limit_factor * model.max_demo_speed_

    def _fit_stiffness(self, profile: Array, goal: Array, dt: float) -> SDSRM:
        spd = SPD(3)
        if float(spd.dist(profile[0], goal)) < 1e-9:
            # Demonstrations that never vary: constant stiffness, nothing to learn but the goal.
            profile = np.stack([goal, goal])
        n = min(self.n_components, len(profile))
        return SDSRM(spd, n, gain=self.gain, seed=self.seed).fit([profile], dt, goal=goal)

    def _check_fitted(self) -> None:
        if not hasattr(self, "position_model"):
            raise NotFittedError("this PoseSkill is not fitted yet; call fit(positions, orientations, dt) first")

    # ----------------------------------------------------------------------------- goals
    @property
    def goal_position(self) -> Array:
        """The position goal (m), settable."""
        self._check_fitted()
        return self.position_model.goal

    @goal_position.setter
    def goal_position(self, p: ArrayLike) -> None:
        self._check_fitted()
        self.position_model.goal = np.asarray(p, dtype=float)

    @property
    def goal_orientation(self) -> Array:
        """The orientation goal, unit quaternion ``(w, x, y, z)``, settable."""
        self._check_fitted()
        return self.orientation_model.goal

    @goal_orientation.setter
    def goal_orientation(self, q: ArrayLike) -> None:
        self._check_fitted()
        try:
            self.orientation_model.goal = q
        except ValueError as exc:
            raise ValueError(f"goal orientation must be a unit quaternion (w, x, y, z): {exc}") from None

    # ------------------------------------------------------------------------ reproduce
    def start(self, p0: ArrayLike, q0: ArrayLike) -> PoseReproduction:
        """An online generator of desired poses from the pose ``(p0, q0)``.

        ``p0`` shape (3,), ``q0`` shape (4,), finite, ``q0`` of unit norm (either sign: the
        motion turns the short way round); ``ValueError`` naming the argument otherwise.
        """
        self._check_fitted()
        return PoseReproduction(self, p0, q0)

    def rollout(self, p0: ArrayLike, q0: ArrayLike, n_steps: int, dt: float | None = None) -> list[DesiredPose]:
        """``n_steps`` desired poses from ``(p0, q0)``, the first at the start."""
        n_steps = whole_number(n_steps, "n_steps")
        rep = self.start(p0, q0)
        out = [rep.current]
        for _ in range(n_steps - 1):
            out.append(rep.step(dt))
        return out

    # ---------------------------------------------------------------------- save / load
    _PARTS = ("position_model", "orientation_model", "stiffness_p_model", "stiffness_o_model")

    def save(self, path: str | Path) -> None:
        """Save all four systems to one ``.npz`` file (no pickle) at exactly ``path``.

        Written whole to a temporary file beside it, then moved into place
        (:func:`sdsrm.fileio.atomic_write_bytes`): a failed save leaves a file that was at
        ``path`` unchanged; an unfitted skill raises :class:`NotFittedError` before writing.
        """
        self._check_fitted()
        arrays: dict[str, Array] = {}
        for part in self._PARTS:
            arrays.update(getattr(self, part).to_arrays(prefix=part + "/"))
        meta = {
            "format": "sdsrm-pose-skill",
            "version": SKILL_FORMAT_VERSION,
            "n_components": self.n_components,
            "k_p_goal": self.k_p_goal,
            "k_o_goal": self.k_o_goal,
            "k_p_min": self.k_p_min,
            "k_o_min": self.k_o_min,
            "gain": self.gain,
            "seed": self.seed,
            "motion_options": self.motion_options,
            "speed_limit_factor": self.speed_limit_factor,
            "dt_": self.dt_,
            "fit_report": self.fit_report,
        }
        arrays["skill"] = np.array(json.dumps(meta))  # text, so no pickle
        arrays["default_start_p"], arrays["default_start_q"] = self.default_start_
        arrays["stiffness_profile_p"] = self.stiffness_profile_p_
        arrays["stiffness_profile_o"] = self.stiffness_profile_o_
        atomic_write_bytes(path, npz_bytes(arrays))

    @classmethod
    def load(cls, path: str | Path) -> PoseSkill:
        """Load a skill written by :meth:`save`.

        Raises
        ------
        ModelFileError
            Not a valid pose-skill file, naming the file and the problem (as
            :meth:`sdsrm.SDSRM.load`, for each of the four systems, plus the skill's own
            entries: the stiffness profiles SPD, the default start a finite pose).
        OSError
            The file does not exist or cannot be read.
        """
        source = str(path)
        files = read_npz(path)
        with model_file_errors(source):
            return cls._from_files(files, source)

    @classmethod
    def _from_files(cls, files: dict[str, Array], source: str) -> PoseSkill:
        meta = _config_entry(
            files, "skill", "sdsrm-pose-skill", "an sdsrm pose-skill", SKILL_FORMAT_VERSION, SKILL_MIGRATIONS
        )
        skill = cls(
            _field(meta, "n_components"),
            k_p_goal=_field(meta, "k_p_goal"),
            k_o_goal=_field(meta, "k_o_goal"),
            k_p_min=_field(meta, "k_p_min"),
            k_o_min=_field(meta, "k_o_min"),
            gain=_field(meta, "gain"),
            seed=_field(meta, "seed"),
            motion_options=_field(meta, "motion_options"),
            # Skills saved before the limit existed ran without one.
            speed_limit_factor=meta.get("speed_limit_factor"),
        )
        expected = {
            "position_model": Euclidean(3),
            "orientation_model": UnitQuaternion(),
            "stiffness_p_model": SPD(3),
            "stiffness_o_model": SPD(3),
        }
        for part in cls._PARTS:
            model = SDSRM.from_arrays(files, source=source, prefix=part + "/")
            if repr(model.manifold) != repr(expected[part]):
                raise ValueError(f"'{part}' is a model on {model.manifold!r}; a pose skill's is on {expected[part]!r}")
            setattr(skill, part, model)
        skill.dt_ = positive_number(_field(meta, "dt_"), "dt_")
        report = _field(meta, "fit_report")
        if not isinstance(report, dict):
            raise ValueError(f"'fit_report' must be a JSON object, got {type(report).__name__}")
        skill.fit_report = report
        skill.default_start_ = (
            _point_entry(files, "default_start_p", Euclidean(3)),
            _point_entry(files, "default_start_q", UnitQuaternion()),
        )
        for name, attr in (
            ("stiffness_profile_p", "stiffness_profile_p_"),
            ("stiffness_profile_o", "stiffness_profile_o_"),
        ):
            raw = files.get(name)
            length = raw.shape[0] if raw is not None and raw.ndim == 3 else -1
            profile = _array_entry(files, name, (max(length, 1), 3, 3))
            if length < 1 or not np.all(SPD(3).violation(profile) <= SPD(3).default_atol):
                raise ValueError(f"'{name}' must be a list of symmetric positive definite 3x3 matrices")
            setattr(skill, attr, profile)
        return skill


def _named(name: str, fn: Callable[..., T], *args: object) -> T:
    """``fn(*args)`` with a ``DemoError`` prefixed by ``name`` (positions or orientations)."""
    try:
        return fn(*args)
    except DemoError as exc:
        raise DemoError(f"{name}: {exc}") from None


def _checked_part(check: Callable[[object, str], Array], name: str, x: object, shape: tuple[int, ...]) -> Array:
    """``check(x, name)`` for one pose part of exactly ``shape`` (a skill is not batched)."""
    given = np.shape(cast(ArrayLike, x))  # any object has a shape (0-d for a non-array)
    if given != shape:
        raise ValueError(f"{name} must have shape {shape}, got {given}")
    return check(x, name)


class PoseReproduction:
    """Online reproduction of a :class:`PoseSkill`; see :meth:`step`.

    Attributes
    ----------
    current : DesiredPose
        The latest desired pose, velocity and stiffness.
    """

    def __init__(self, skill: PoseSkill, p0: ArrayLike, q0: ArrayLike) -> None:
        self.skill = skill
        tol_p = REANCHOR_DISTANCE_M
        tol_q = REANCHOR_ANGLE_RAD / 2.0  # chart coordinates of quaternions are half angles
        p0 = _checked_part(skill.position_model.checked_state, "p0", p0, (3,))
        q0 = _checked_part(skill.orientation_model.checked_state, "q0", q0, (4,))
        self._pos: Reproduction = skill.position_model.start(
            p0, reanchor_tol=tol_p, max_speed=skill._speed_limit(skill.position_model)
        )
        self._ori: Reproduction = skill.orientation_model.start(
            q0, reanchor_tol=tol_q, max_speed=skill._speed_limit(skill.orientation_model)
        )
        kp0 = skill.stiffness_profile_p_[0]
        ko0 = skill.stiffness_profile_o_[0]
        self._kp: Reproduction = skill.stiffness_p_model.start(kp0)
        self._ko: Reproduction = skill.stiffness_o_model.start(ko0)
        self.time = 0.0
        self.current = DesiredPose(
            p=self._pos.point.copy(),
            q=self._ori.point.copy(),
            v=self._pos.velocity.copy(),
            w=self._angular_velocity(),
            K_p=kp0.copy(),
            K_o=ko0.copy(),
        )

    def _angular_velocity(self) -> Array:
        """Spatial angular velocity (full angle) of the orientation DS at its current point."""
        model = self.skill.orientation_model
        c = model.to_chart(self._ori.point)
        cdot = self._ori.velocity
        h = 1e-6
        ahead = model.from_chart(c + h * cdot)
        return 2.0 * quat_log(quat_multiply(ahead, quat_conjugate(self._ori.point))) / h

    def step(
        self, dt: float | None = None, measured_p: ArrayLike | None = None, measured_q: ArrayLike | None = None
    ) -> DesiredPose:
        """Advance by ``dt`` (default the training ``dt``) and return the new desired pose.

        ``measured_p`` / ``measured_q``: the robot's actual pose. Further than 2 cm / 0.05 rad from
        the desired pose (a push, or a blocked robot), the motion continues from where the robot
        is (closed loop); closer, the plan runs on and the impedance controller tracks it. The
        desired position and orientation move at most ``speed_limit_factor`` times as fast as
        the fastest demonstration (see :class:`sdsrm.model.Reproduction`, ``max_speed``).
        """
        dt = self.skill.dt_ if dt is None else positive_number(dt, "dt")
        # Both measurements are checked before either system moves.
        if measured_p is not None:
            measured_p = _checked_part(self.skill.position_model.checked_state, "measured_p", measured_p, (3,))
        if measured_q is not None:
            measured_q = _checked_part(self.skill.orientation_model.checked_state, "measured_q", measured_q, (4,))
        p = self._pos.step(dt, measured=measured_p)
        q = self._ori.step(dt, measured=measured_q)
        kp = self._kp.step(dt)
        ko = self._ko.step(dt)
        self.time += dt
        self.current = DesiredPose(
            p=p.copy(),
            q=q.copy(),
            v=self._pos.velocity.copy(),
            w=self._angular_velocity(),
            K_p=kp.copy(),
            K_o=ko.copy(),
        )
        return self.current
