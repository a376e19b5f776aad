"""Variable stiffness from the variability of demonstrations (paper, eqs. 22-24).

At each time step ``l`` of ``D`` time-aligned demonstrations, the covariance of the demonstrated
values ``Sigma_l = V_l diag(lambda_l) V_l^T`` (eqs. 22-23) gives the stiffness (eq. 24)

``K_l = V_l diag(1 / (lambda_{i,l} + 1/k_goal)) V_l^T``,

so that where the demonstrations agree (``lambda = 0``, at the common goal) ``K_l = k_goal I``,
and the robot is compliant in the directions in which the teacher varied. An optional
``k_min`` bounds the eigenvalues from below.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .manifolds.base import Array


def stiffness_from_demos(aligned: ArrayLike, k_goal: float, k_min: float = 0.0) -> Array:
    """Stiffness profile from time-aligned demonstrations.

    Parameters
    ----------
    aligned : array, shape (D, L, n)
        ``D`` demonstrations of ``L`` samples each (positions in m, or orientation coordinates
        in rad), aligned in time.
    k_goal : float
        Stiffness where the demonstrations agree (the paper: 1000 N/m, 150 Nm/rad).
    k_min : float
        Lower bound on every eigenvalue of the stiffness.

    Returns
    -------
    array, shape (L, n, n)
        Symmetric positive definite stiffness matrices, ``k_goal I`` where the spread is 0.
    """
    x = np.asarray(aligned, dtype=float)
    if x.ndim != 3:
        raise ValueError(f"aligned demonstrations must have shape (D, L, n), got {x.shape}")
    if not (np.isfinite(k_goal) and k_goal > 0):
        raise ValueError(f"k_goal must be a positive number, got {k_goal}")
    if not (0.0 <= k_min <= k_goal):
        raise ValueError(f"k_min must be in [0, k_goal = {k_goal}], got {k_min}")
    if not np.all(np.isfinite(x)):
        raise ValueError("aligned demonstrations contain NaN or inf")
    diff = x - x.mean(axis=0, keepdims=True)
    # Population covariance over the demonstrations (eqs. 22-23); a single demo has none.
    cov = np.einsum("dli,dlj->lij", diff, diff) / x.shape[0]
    lam, vec = np.linalg.eigh(cov)
    lam = np.maximum(lam, 0.0)  # round-off can make a zero eigenvalue slightly negative
    k = np.maximum(1.0 / (lam + 1.0 / k_goal), k_min)
    out = (vec * k[:, None, :]) @ np.swapaxes(vec, 1, 2)
    return 0.5 * (out + np.swapaxes(out, 1, 2))
