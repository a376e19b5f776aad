"""Small quaternion helpers for the app (``(w, x, y, z)``), on top of :mod:`sdsrm.manifolds`."""

from __future__ import annotations

import numpy as np

from sdsrm.manifolds import quat_conjugate, quat_exp, quat_from_matrix, quat_log, quat_multiply, quat_to_matrix

__all__ = [
    "quat_conjugate",
    "quat_distance",
    "quat_exp",
    "quat_from_matrix",
    "quat_log",
    "quat_multiply",
    "quat_normalize",
    "quat_slerp",
    "quat_to_matrix",
]


def quat_normalize(q: np.ndarray) -> np.ndarray:
    """Unit quaternion(s) with ``w >= 0`` is *not* enforced; only the norm is fixed."""
    q = np.asarray(q, dtype=float)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def quat_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Rotation angle (rad, in [0, pi]) between the orientations ``a`` and ``b``."""
    d = abs(float(np.dot(quat_normalize(a), quat_normalize(b))))
    return 2.0 * float(np.arccos(min(d, 1.0)))


def quat_slerp(a: np.ndarray, b: np.ndarray, s: float) -> np.ndarray:
    """Spherical interpolation from ``a`` (s = 0) to ``b`` (s = 1) along the short arc."""
    a = quat_normalize(a)
    b = quat_normalize(b)
    if np.dot(a, b) < 0:
        b = -b
    rel = quat_multiply(b, quat_conjugate(a))
    return quat_normalize(quat_multiply(quat_exp(s * quat_log(rel)), a))
