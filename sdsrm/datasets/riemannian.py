"""The Riemannian LASA data set (Saveriano et al. 2023, Section 6.1) and an "N" on the sphere.

Riemannian LASA
---------------
Each LASA motion has 7 planar demonstrations of 1000 samples. Stack their ``x, y`` rows into
a 14 x 1000 matrix ``C`` (row ``2d`` is ``x`` of demo ``d``, row ``2d + 1`` its ``y``) and
take the rows ``[0, 1, 2]``, ``[4, 5, 6]``, ``[8, 9, 10]`` and ``[12, 13, 0]``: four
three-dimensional demonstrations whose third component is the ``x`` row of another demo.
These are read as coordinates in the tangent space at the goal and mapped onto the manifold
with the exponential map, as the released data files do:

* unit quaternions (``"uq"``): coordinates = position / 100 (mm / 100, about [-0.5, 0.5]),
  ``q = Exp_1(c)`` with the identity quaternion as goal (half-angle convention of
  :class:`sdsrm.manifolds.UnitQuaternion`);
* 2 x 2 SPD matrices (``"spd"``): coordinates = position in mm, read as the Mandel vector
  ``[s11, s22, sqrt2 s12]`` of a tangent matrix at ``G = diag(100, 100)``,
  ``S = Exp_G(mandel_inverse(c))``.

The sampling time is 0.003 s for the 1000 samples. With ``subsample=True`` (the benchmark
protocol of the released scripts) every 10th sample plus the last one is kept: 101 samples
at 0.03 s.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from ..manifolds import SPD, Manifold, Sphere, UnitQuaternion
from .lasa import N_SAMPLES, load_lasa

Array = NDArray[np.float64]

#: Rows of the 14 x 1000 matrix ``C`` that form the four 3-D demonstrations (paper, 6.1).
C_ROWS: tuple[tuple[int, int, int], ...] = ((0, 1, 2), (4, 5, 6), (8, 9, 10), (12, 13, 0))
#: Sampling time of the 1000-sample demonstrations (s).
DT_FULL = 0.003
#: Subsampling step of the benchmark protocol.
SUBSAMPLE_STEP = 10
#: Scale from LASA millimetres to quaternion tangent coordinates (coords = mm / UQ_SCALE).
UQ_SCALE = 100.0
#: Goal of the SPD data, ``G = SPD_GOAL_DIAG * I``.
SPD_GOAL_DIAG = 100.0
#: Errors of SPD data are divided by this to be comparable with the quaternion ones (paper).
SPD_ERROR_SCALE = 100.0

ManifoldName = Literal["uq", "spd"]
MANIFOLD_NAMES: tuple[str, ...] = ("uq", "spd")


@dataclass(frozen=True)
class RiemannianDemos:
    """Demonstrations of one motion on a Riemannian manifold.

    Attributes
    ----------
    name : str
        Motion name (e.g. ``"Angle"``) or ``"N_S2"``.
    manifold : Manifold
        The manifold the points live on.
    demos : list of arrays, each shape (L, *manifold.point_shape)
        The demonstrations on the manifold: ``(L, 4)`` quaternions ``(w, x, y, z)``,
        ``(L, 2, 2)`` SPD matrices, or ``(L, 3)`` points of ``S^2``.
    tangent : list of arrays, each shape (L, manifold.dim)
        ``manifold.log_coords(goal, demo)``: the demonstrations in goal-tangent coordinates
        (the space in which the benchmark measures errors).
    goal : array, shape manifold.point_shape
        The common end point of the demonstrations.
    dt : float
        Sampling time (s).
    error_scale : float
        Divide errors in tangent coordinates by this to report them (100 for SPD, else 1).
    description : str
        How the data were built.
    """

    name: str
    manifold: Manifold
    demos: list[Array]
    tangent: list[Array]
    goal: Array
    dt: float
    error_scale: float = 1.0
    description: str = field(default="", repr=False)

    @property
    def n_samples(self) -> int:
        """Samples per demonstration ``L``."""
        return int(self.demos[0].shape[0])


def subsample_indices(n: int, step: int = SUBSAMPLE_STEP) -> NDArray[np.intp]:
    """Every ``step``-th index of ``range(n)`` plus the last one (1000 -> 101 indices)."""
    idx = np.arange(0, n, step)
    if idx[-1] != n - 1:
        idx = np.append(idx, n - 1)
    return idx


def lasa_3d(name: str) -> Array:
    """The four 3-D demonstrations of a LASA motion, in mm, before any projection.

    Parameters
    ----------
    name : str
        LASA motion name.

    Returns
    -------
    array, shape (4, 1000, 3)
        ``out[i] = C[C_ROWS[i], :].T`` with ``C`` the 14 x 1000 stack of the 7 demos.
    """
    pos = load_lasa(name)  # (7, 2, 1000)
    c = pos.reshape(14, pos.shape[-1])  # row 2d = x of demo d, row 2d + 1 = y of demo d
    return np.stack([c[list(rows), :].T for rows in C_ROWS])


def riemannian_lasa(name: str, manifold: ManifoldName | str = "uq", subsample: bool = True) -> RiemannianDemos:
    """One motion of the Riemannian LASA data set (see the module docstring).

    Parameters
    ----------
    name : str
        LASA motion name, e.g. ``"Angle"`` (see :data:`sdsrm.datasets.LASA_MOTIONS`).
    manifold : {"uq", "spd"}
        Unit quaternions (goal: identity) or 2 x 2 SPD matrices (goal: ``diag(100, 100)``).
    subsample : bool
        Keep every 10th sample plus the last (101 samples, ``dt = 0.03``) instead of all 1000
        (``dt = 0.003``).

    Returns
    -------
    RiemannianDemos
        4 demonstrations of shape ``(L, 4)`` or ``(L, 2, 2)``.

    Raises
    ------
    ValueError
        For an unknown motion or manifold name.
    """
    if manifold not in MANIFOLD_NAMES:
        raise ValueError(f"unknown manifold {manifold!r}; valid: {', '.join(MANIFOLD_NAMES)}")
    raw = lasa_3d(name)  # (4, 1000, 3) in mm
    dt = DT_FULL
    if subsample:
        raw = raw[:, subsample_indices(N_SAMPLES), :]
        dt = DT_FULL * SUBSAMPLE_STEP
    m: Manifold
    if manifold == "uq":
        m = UnitQuaternion()
        goal = m.identity()
        coords = raw / UQ_SCALE
        scale = 1.0
        desc = "LASA position / 100 as tangent coordinates at the identity quaternion, q = Exp_1(c)"
    else:
        m = SPD(2)
        goal = SPD_GOAL_DIAG * np.eye(2)
        coords = raw
        scale = SPD_ERROR_SCALE
        desc = "LASA position (mm) as Mandel coordinates at G = diag(100, 100), S = Exp_G(c)"
    points = m.exp_coords(goal, coords)
    demos = [np.ascontiguousarray(p) for p in points]
    tangent = [np.asarray(m.log_coords(goal, p)) for p in demos]
    return RiemannianDemos(
        name=name,
        manifold=m,
        demos=demos,
        tangent=tangent,
        goal=np.asarray(goal, dtype=float),
        dt=dt,
        error_scale=scale,
        description=desc + f"; rows {list(C_ROWS)} of the 14 x 1000 stack; dt = {dt:g} s",
    )


def n_shape_s2(span_deg: float = 120.0, n_demos: int = 7, subsample: bool = True) -> RiemannianDemos:
    """An "N" drawn on the sphere ``S^2`` across both hemispheres (for the test of Section 5.4).

    The paper uses the "N" of Zeestraten et al. (2017), which is not distributed with it. This
    one is built from the LASA ``NShape`` motion (7 demos, starting bottom-left and ending
    top-right at ``(0, 0)``): its positions are centred on their bounding box and read as
    longitude and latitude in degrees, scaled so that the vertical extent is ``span_deg``
    (the horizontal extent gets the same scale), then mapped to
    ``(cos lat cos lon, cos lat sin lon, sin lat)``. With the default 120 degrees the demos
    start near latitude -60 deg (150 deg from the north pole ``(0, 0, 1)``, the base of the
    fixed tangent space / "Lie algebra" of :class:`sdsrm.manifolds.Sphere`) and end at the goal
    near latitude +60 deg. A latitude-longitude chart is used instead of an exponential map so
    that neither tangent space represents the data without distortion by construction.

    Parameters
    ----------
    span_deg : float
        Latitude range covered by the demonstrations, in degrees (0 < span_deg < 180).
    n_demos : int
        How many of the 7 LASA ``NShape`` demos to use (1 to 7).
    subsample : bool
        Keep every 10th sample plus the last (101 samples, ``dt = 0.03``).

    Returns
    -------
    RiemannianDemos
        Demos of shape ``(L, 3)`` on ``Sphere(2)``, all ending at the same goal.
    """
    if not 0.0 < span_deg < 180.0:
        raise ValueError(f"span_deg must be in (0, 180) degrees, got {span_deg}")
    if not 1 <= n_demos <= 7:
        raise ValueError(f"n_demos must be between 1 and 7, got {n_demos}")
    pos = load_lasa("NShape")[:n_demos]  # (D, 2, 1000) mm
    all_pos = load_lasa("NShape")
    lo = all_pos.min(axis=(0, 2))
    hi = all_pos.max(axis=(0, 2))
    centre = 0.5 * (lo + hi)
    k = np.deg2rad(span_deg) / (hi[1] - lo[1])  # rad per mm
    dt = DT_FULL
    if subsample:
        pos = pos[:, :, subsample_indices(N_SAMPLES)]
        dt = DT_FULL * SUBSAMPLE_STEP
    lon = k * (pos[:, 0, :] - centre[0])
    lat = k * (pos[:, 1, :] - centre[1])
    pts = np.stack([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)], axis=-1)
    m = Sphere(2)
    goal = pts[0, -1].copy()  # every LASA demo ends exactly at (0, 0)
    demos = [np.ascontiguousarray(p) for p in pts]
    tangent = [np.asarray(m.log_coords(goal, p)) for p in demos]
    return RiemannianDemos(
        name="N_S2",
        manifold=m,
        demos=demos,
        tangent=tangent,
        goal=goal,
        dt=dt,
        error_scale=1.0,
        description=(
            f"LASA NShape as longitude/latitude on S^2, latitude span {span_deg:g} deg, {n_demos} demos, dt = {dt:g} s"
        ),
    )
