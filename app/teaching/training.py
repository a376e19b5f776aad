"""Training in the background: :class:`TrainingJob` runs :meth:`sdsrm.skill.PoseSkill.fit` in a thread.

The GUI keeps running while the job works; it polls :attr:`TrainingJob.status`,
:attr:`TrainingJob.progress` and :attr:`TrainingJob.message`. Errors never escape the thread:
they end the job in the ``"failed"`` state with a message meant for the user.
"""

from __future__ import annotations

import inspect
import threading
import time
import traceback
from typing import Any, Callable, Sequence

import numpy as np

from app.robot.defaults import RUNTIME
from app.teaching.storage import Demo
from sdsrm.manifolds import Euclidean, UnitQuaternion, quat_continuous
from sdsrm.preprocess import interpolate

SkillFactory = Callable[..., Any]

#: Longest demonstration length handed to the learner (longer ones are resampled): keeps the
#: time from pressing Train to the robot moving short.
MAX_TRAIN_SAMPLES = 120


def default_skill_factory(**kwargs: Any) -> Any:
    """Build a :class:`sdsrm.skill.PoseSkill`, passing only the keyword arguments it accepts."""
    try:
        from sdsrm.skill import PoseSkill
    except ImportError as exc:
        raise RuntimeError(f"the learner sdsrm.skill.PoseSkill is not available ({exc})") from None
    params = inspect.signature(PoseSkill).parameters
    accepted = {k: v for k, v in kwargs.items() if k in params and v is not None}
    return PoseSkill(**accepted)


def skill_available() -> bool:
    """Whether :mod:`sdsrm.skill` can be imported."""
    try:
        import sdsrm.skill  # noqa: F401
    except ImportError:
        return False
    return True


def prepare_demos(
    demos: Sequence[Demo], *, max_samples: int = MAX_TRAIN_SAMPLES
) -> tuple[list[np.ndarray], list[np.ndarray], float]:
    """Resample demos to one common sampling period for the learner (along geodesics).

    Parameters
    ----------
    demos : sequence of Demo
        At least one.
    max_samples : int
        The longest demo gets at most this many samples.

    Returns
    -------
    positions : list of arrays, shape (L_d, 3)
    orientations : list of arrays, shape (L_d, 4)
        Sign-continuous unit quaternions ``(w, x, y, z)``.
    dt : float
        The common sampling period in seconds.
    """
    if not demos:
        raise ValueError("no demonstration to train on: record one or import a demo file")
    dt = float(np.median([d.dt for d in demos]))
    longest = max(d.duration for d in demos)
    dt = max(dt, longest / max(max_samples - 1, 1))
    positions, orientations = [], []
    for d in demos:
        t0 = d.t - d.t[0]
        n = max(int(round(t0[-1] / dt)) + 1, 2)
        tt = np.minimum(np.arange(n) * dt, t0[-1])
        tt[-1] = t0[-1]
        positions.append(interpolate(Euclidean(3), t0, d.p, tt))
        orientations.append(interpolate(UnitQuaternion(), t0, quat_continuous(d.q), tt))
    return positions, orientations, dt


class TrainingJob:
    """Fit a pose skill on demonstrations in a background thread.

    Parameters
    ----------
    demos : sequence of Demo
        Visible demos to learn from.
    n_components : int
        Number of Gaussians of each learned map.
    k_p_goal, k_o_goal : float
        Stiffness at the goal (N/m, Nm/rad).
    gain : float or None
        Gain of the base dynamics (1/s); ``None`` keeps the learner's default.
    skill_factory : callable, optional
        ``factory(n_components=..., k_p_goal=..., k_o_goal=..., gain=..., seed=...)`` returning an
        object with the ``PoseSkill`` interface; tests pass a fake.
    on_done : callable, optional
        Called with the job from the worker thread when it ends (either state), before
        :meth:`wait` returns.

    Attributes
    ----------
    status : {"queued", "running", "done", "failed"}
    progress : float
        From 0 to 1.
    message : str
        Human-readable state.
    skill : object or None
        The fitted skill once ``status == "done"``.
    report : dict
        The learner's ``fit_report`` plus ``"wall_time_s"`` and ``"n_demos"``.
    """

    def __init__(
        self,
        demos: Sequence[Demo],
        *,
        n_components: int = 10,
        k_p_goal: float = RUNTIME.goal_stiffness[0],
        k_o_goal: float = RUNTIME.goal_stiffness[1],
        gain: float | None = None,
        seed: int = 0,
        skill_factory: SkillFactory | None = None,
        on_done: Callable[["TrainingJob"], None] | None = None,
    ) -> None:
        self.demos = list(demos)
        self.params = dict(
            n_components=int(n_components), k_p_goal=float(k_p_goal), k_o_goal=float(k_o_goal), gain=gain, seed=seed
        )
        self._factory = skill_factory or default_skill_factory
        self._on_done = on_done
        self.status = "queued"
        self.progress = 0.0
        self.message = "Waiting to start"
        self.skill: Any = None
        self.report: dict[str, Any] = {}
        self.error: str | None = None
        self.prepared: tuple[list[np.ndarray], list[np.ndarray], float] | None = None
        self.traceback: str | None = None
        self.started_at: float | None = None
        self.finished_at: float | None = None
        self._thread: threading.Thread | None = None
        self._done = threading.Event()

    def start(self) -> "TrainingJob":
        """Start the worker thread; returns ``self``."""
        self.started_at = time.perf_counter()
        self._thread = threading.Thread(target=self._run, name="sdsrm-training", daemon=True)
        self._thread.start()
        return self

    def run(self) -> "TrainingJob":
        """Run in the calling thread (tests, benchmarks); returns ``self``."""
        self.started_at = time.perf_counter()
        self._run()
        return self

    def wait(self, timeout: float | None = None) -> bool:
        """Block until the job ends; returns whether it did within ``timeout``."""
        return self._done.wait(timeout)

    @property
    def finished(self) -> bool:
        """Whether the job ended (done or failed)."""
        return self._done.is_set()

    def _run(self) -> None:
        try:
            self.status = "running"
            self.progress = 0.1
            self.message = f"Preparing {len(self.demos)} demo(s)"
            positions, orientations, dt = prepare_demos(self.demos)
            self.prepared = (positions, orientations, dt)
            self.progress = 0.2
            k = self.params["n_components"]
            self.message = f"Fitting position, orientation and stiffness ({k} Gaussians)"
            skill = self._factory(**self.params)
            t0 = time.perf_counter()
            skill.fit(positions, orientations, dt)
            wall = time.perf_counter() - t0
            report = dict(getattr(skill, "fit_report", {}) or {})
            report.setdefault("train_time_s", wall)
            report["wall_time_s"] = wall
            report["n_demos"] = len(self.demos)
            report["dt"] = dt
            self.skill = skill
            self.report = report
            self.progress = 1.0
            self.status = "done"
            self.message = "Trained: " + format_report(report)
        except Exception as exc:  # noqa: BLE001 - shown to the user, never raised into the GUI
            self.error = f"{type(exc).__name__}: {exc}"
            self.traceback = traceback.format_exc()
            self.status = "failed"
            self.progress = 0.0
            self.message = f"Training failed: {exc}"
        finally:
            self.finished_at = time.perf_counter()
            # The callback first: whoever waits for the job then sees its owner updated too.
            if self._on_done is not None:
                try:
                    self._on_done(self)
                except Exception:  # noqa: BLE001
                    traceback.print_exc()
            self._done.set()


def format_report(report: dict[str, Any]) -> str:
    """One line for the GUI: training time and fit errors."""
    parts = [f"{report.get('train_time_s', float('nan')):.2f} s"]
    if "rmse_position_m" in report:
        parts.append(f"position RMSE {1000 * float(report['rmse_position_m']):.1f} mm")
    if "rmse_orientation_rad" in report:
        parts.append(f"orientation RMSE {np.degrees(float(report['rmse_orientation_rad'])):.2f} deg")
    if "n_demos" in report:
        parts.append(f"{report['n_demos']} demo(s)")
    return ", ".join(parts)
