"""What SDS-RM does, as data for the teaching view (no viser here).

SDS-RM learns, in the tangent space at the goal (a 3-D chart for positions and for unit
quaternions alike), a diffeomorphism ``psi`` that maps the straight, exponentially converging
*base* trajectories ``a_l = a_0 (1 - k dt)^l`` onto the demonstrations ``b_l``. Reproducing
the skill is running the base system and mapping it through ``psi``; switching the goal moves
the tangent space (its origin) to the new goal and reuses the same ``psi`` there.

:func:`teaching_data` extracts, for one part of a trained pose skill (``"position"`` or
``"orientation"``), the demos and base trajectories in the learned chart and ``psi`` of the
base trajectories, ready to draw.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal, Sequence

import numpy as np

Part = Literal["position", "orientation"]


@dataclass
class TeachingData:
    """Chart-space curves of one learned system.

    Attributes
    ----------
    part : {"position", "orientation"}
    demos : list of arrays, shape (L_d, 3)
        Demonstrations in the learned chart (goal tangent space coordinates; metres for
        positions, half-angle radians for orientations).
    base : list of arrays, shape (L_d, 3)
        Base trajectories (straight lines to the origin).
    mapped : list of arrays, shape (L_d, 3)
        ``psi`` applied to the base trajectories (should lie on the demos).
    gain : float
        Base gain ``k`` (1/s).
    unit : str
        Unit of the coordinates.
    """

    part: Part
    demos: list[np.ndarray]
    base: list[np.ndarray]
    mapped: list[np.ndarray]
    gain: float
    unit: str
    model: Any = None

    @property
    def extent(self) -> float:
        """Largest absolute coordinate of all curves (for scaling the drawing)."""
        vals = [np.max(np.abs(c)) for c in self.demos + self.base + self.mapped if len(c)]
        return float(max(vals)) if vals else 1.0

    def current(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Chart coordinates ``b`` of a point (with the *current* goal) and its base state ``a``.

        The base state uses the swapped GMR (a cheap approximation of ``psi^-1``).
        """
        m = self.model
        b = np.asarray(m.to_chart(np.asarray(x, float)), float)
        a = np.asarray(m.psi_inverse_gmr(b), float)
        return b, a


def find_models(skill: Any) -> dict[Part, Any]:
    """The SDS-RM models inside a pose skill, found by their manifold (position: Euclidean(3),
    orientation: unit quaternions); empty when the skill has none (e.g. a stand-in)."""
    try:
        from sdsrm.manifolds import Euclidean, UnitQuaternion
        from sdsrm.model import SDSRM
    except ImportError:
        return {}
    found: dict[Part, Any] = {}
    for value in vars(skill).values():
        if isinstance(value, SDSRM) and hasattr(value, "goal_"):
            if isinstance(value.manifold, UnitQuaternion) and "orientation" not in found:
                found["orientation"] = value
            elif isinstance(value.manifold, Euclidean) and value.manifold.dim == 3 and "position" not in found:
                found["position"] = value
    return found


def teaching_data(
    skill: Any,
    part: Part,
    positions: Sequence[np.ndarray],
    orientations: Sequence[np.ndarray],
    dt: float,
) -> TeachingData | None:
    """Chart-space demos, base trajectories and ``psi`` of them, for one part of the skill.

    Parameters
    ----------
    skill : PoseSkill
        Fitted.
    part : {"position", "orientation"}
    positions, orientations : sequences of arrays, shapes (L_d, 3) and (L_d, 4)
        The training data as given to ``fit``.
    dt : float
        Their sampling time.

    Returns
    -------
    TeachingData or None
        None when the skill exposes no SDS-RM model for ``part``.
    """
    model = find_models(skill).get(part)
    if model is None:
        return None
    m = model.manifold
    data = positions if part == "position" else orientations
    demos, base, mapped = [], [], []
    k = float(model.gain_)
    for x in data:
        x = m.canonical(model.goal_, np.asarray(x, float))  # q or -q: the goal's side, as fit takes it
        c = np.asarray(m.log_coords(model.goal_, x), float).reshape(len(x), -1)
        a = model.base_trajectory(c[0], len(c), dt)
        demos.append(c)
        base.append(a)
        mapped.append(np.asarray(model.psi(a), float))
    unit = "m" if part == "position" else "rad (half angle)"
    return TeachingData(part, demos, base, mapped, k, unit, model)


EXPLANATION = """\
**How SDS-RM learned this skill**

The small scene beside the table is the *tangent space at the goal* of the {part}
(the goal is its origin, **{unit}**). There:

- **coloured lines** are the demonstrations,
- **grey lines** are the *base* trajectories: a simple stable system that goes straight to
  the origin, `da/dt = -k a` with k = {gain:.2f} 1/s,
- **thin lines** show the learned map ψ (a Gaussian mixture regression with {k} Gaussians)
  taking each base point to a demonstration point; the dashed white curves are ψ of the
  base trajectories, which lie on the demos.

Because ψ(0) = 0 and the base system always reaches 0, the robot always converges to the goal.
When you **drag the goal**, the tangent space moves with it (the yellow frame at the goal in
the robot scene) and the same ψ is reused there: the shape is kept, the end point changes.
During playback the **white dot** is the robot's state in this space and the **grey dot**
its base state, which slides straight to the origin.
"""
