"""The teaching app's settings and the ranges of every value a browser may send.

The GUI builds its sliders from these ranges and the session checks every incoming value
against the same ones: a browser (or a page pretending to be one) can send any number, NaN
included, whatever the slider shows. A value outside its range is refused with a message that
names it and gives the range; it is never clamped silently.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from app.robot.defaults import RUNTIME


class InputError(ValueError):
    """A value from the user is not acceptable; the message names it and says what is expected."""


@dataclass(frozen=True)
class Range:
    """A closed interval of acceptable values, with the step and default the GUI shows."""

    low: float
    high: float
    step: float
    default: float
    unit: str = ""
    integer: bool = False

    def check(self, value: Any, name: str) -> float:
        """``value`` as a float (an int for integer ranges) if it lies in the range.

        Raises
        ------
        InputError
            If it is not a finite number (booleans are not numbers here) or lies outside.
        """
        unit = f" {self.unit}" if self.unit else ""
        if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise InputError(f"{name} must be a number, got {value!r}")
        v = float(value)
        if not math.isfinite(v) or not self.low <= v <= self.high:
            raise InputError(f"{name} must be between {self.low:g} and {self.high:g}{unit}, got {value!r}")
        if self.integer:
            if v != int(v):
                raise InputError(f"{name} must be a whole number, got {value!r}")
            return int(v)
        return v


#: Gaussians per GMM.
GAUSSIANS = Range(1, 20, 1, 10, integer=True)
#: Gain of the base system (1/s); 0 picks it from the demonstrations' duration.
GAIN = Range(0.0, 20.0, 0.1, 0.0, "1/s")
#: Translational stiffness at the goal (N/m).
GOAL_STIFFNESS = Range(200.0, 3000.0, 50.0, RUNTIME.goal_stiffness[0], "N/m")
#: Rotational stiffness at the goal (Nm/rad).
GOAL_ROTATIONAL_STIFFNESS = Range(10.0, 500.0, 10.0, RUNTIME.goal_stiffness[1], "Nm/rad")
#: Push force (N) and how long a push lasts (s of simulated time).
PUSH_FORCE = Range(5.0, 60.0, 5.0, 30.0, "N")
PUSH_DURATION = Range(0.05, 2.0, 0.05, 0.25, "s")
#: Playback speeds the GUI offers, in words, and the skill seconds per second each means.
PLAYBACK_SPEEDS: dict[str, float] = {
    "slow motion (half speed)": 0.5,
    "as demonstrated": 1.0,
    "faster (1.5 times)": 1.5,
}
DEFAULT_PLAYBACK_SPEED = "as demonstrated"
#: Recordings are stopped after this long (s of simulated time).
MAX_RECORDING_S = 60.0
#: How long the push arrow stays on screen at least (s of simulated time).
PUSH_SHOWN_S = 1.5
#: Goal orientation as roll, pitch, yaw (deg, extrinsic x-y-z) in the GUI's goal fields.
GOAL_ANGLE = Range(-180.0, 180.0, 1.0, 0.0, "deg")
#: Box (m, robot base frame) that goals and hand targets must lie in: the Panda's reach and a bit.
WORKSPACE_LOW = np.array([-1.0, -1.0, -0.1])
WORKSPACE_HIGH = np.array([1.2, 1.0, 1.4])
#: How far from unit norm a quaternion from a file or a browser may be before it is refused
#: (it is normalised when accepted).
UNIT_QUATERNION_TOLERANCE = 0.05


def check_point(value: Any, name: str) -> np.ndarray:
    """A position (3,) inside the workspace box, as floats.

    Raises
    ------
    InputError
        If it is not three finite numbers inside :data:`WORKSPACE_LOW` .. :data:`WORKSPACE_HIGH`.
    """
    try:
        p = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be three numbers (m), got {value!r}") from None
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise InputError(f"{name} must be three finite numbers (m), got {value!r}")
    if np.any(p < WORKSPACE_LOW) or np.any(p > WORKSPACE_HIGH):
        raise InputError(
            f"{name} {np.round(p, 3).tolist()} m is out of reach; it must lie within "
            f"{WORKSPACE_LOW.tolist()} .. {WORKSPACE_HIGH.tolist()} m"
        )
    return p


def check_quaternion(value: Any, name: str) -> np.ndarray:
    """A unit quaternion (4,) ``(w, x, y, z)``, normalised.

    Raises
    ------
    InputError
        If it is not four finite numbers within :data:`UNIT_QUATERNION_TOLERANCE` of unit norm.
    """
    try:
        q = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a quaternion (w, x, y, z), got {value!r}") from None
    if q.shape != (4,) or not np.all(np.isfinite(q)):
        raise InputError(f"{name} must be four finite numbers (w, x, y, z), got {value!r}")
    n = float(np.linalg.norm(q))
    if abs(n - 1.0) > UNIT_QUATERNION_TOLERANCE:
        raise InputError(f"{name} must be a unit quaternion (w, x, y, z); its norm is {n:.3g}")
    return q / n
