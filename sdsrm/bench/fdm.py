"""Fast diffeomorphic matching (FDM; Perrin & Schlehuber-Caissier 2016), written from its description.

The diffeomorphism is a composition of locally weighted translations of ``R^d``

``phi_j(z) = z + rho_j * exp(-beta_j^2 |z - c_j|^2) * v_j``,  ``|v_j| = 1``,  ``rho_j >= 0``,

``Phi(z) = phi_K o ... o phi_1 (z) - phi_K o ... o phi_1 (0)``.

The constant shift keeps the origin (the goal) fixed, ``Phi(0) = 0``, and is a translation, so
``Phi`` is a diffeomorphism whenever every ``phi_j`` is one.

Invertibility of one translation
--------------------------------
Write ``k(z) = exp(-beta^2 |z - c|^2)``. The Jacobian of ``phi_j`` is the rank-one update
``I + rho v grad(k)^T`` with ``grad(k) = -2 beta^2 (z - c) k(z)``, so by the matrix determinant
lemma ``det = 1 + rho v^T grad(k)``. Along the unit vector ``v`` (with ``s = v^T (z - c)``),
``|v^T grad(k)| <= 2 beta^2 |s| exp(-beta^2 s^2)``, whose maximum over ``s`` is at
``s = 1 / (sqrt(2) beta)``: ``sqrt(2) beta exp(-1/2)``. Hence

``det J_phi_j > 0`` everywhere  iff  ``rho beta sqrt(2) exp(-1/2) < 1``.

Under that condition ``phi_j`` is also a bijection: it moves points only along ``v``, and on
every line parallel to ``v`` the map ``t -> t + rho k`` is strictly increasing (its derivative
is the determinant above) and differs from the identity by at most ``rho``. Its inverse is
therefore a 1-D monotone root along ``v``, bracketed in ``[t - rho, t]`` (``k`` lies in
``(0, 1]``), which :meth:`Translations.inverse` solves by safeguarded Newton. The fit keeps
``rho beta sqrt(2) exp(-1/2) <= max_lipschitz < 1``.

Fitting (the greedy matching of the method)
-------------------------------------------
A source curve ``z_l`` (here: the straight line from the demonstration's start to the goal,
timed by the linear DS ``dz/dt = -k z``) is bent onto the target ``y_l`` (the mean
demonstration). At each of ``K`` iterations the sample with the largest remaining error
``|y_i - Phi_{j-1}(z_i)|`` gives the centre ``c_j = Phi_{j-1}(z_i)`` and the direction ``v_j``
(towards ``y_i``); for each width on a grid the least-squares ``rho`` has a closed form and is
clipped to the invertibility bound; the width that lowers the squared error most is kept.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]

#: ``sqrt(2) exp(-1/2)``: the largest slope of ``exp(-beta^2 s^2)`` along a line is this times ``beta``.
SLOPE_FACTOR = float(np.sqrt(2.0) * np.exp(-0.5))


def lipschitz_bound(rho: ArrayLike, beta: ArrayLike) -> Array:
    """``rho beta sqrt(2) exp(-1/2)``: below 1 exactly when the translation is invertible."""
    return np.asarray(rho, dtype=float) * np.asarray(beta, dtype=float) * SLOPE_FACTOR


@dataclass
class Translations:
    """A fitted chain of locally weighted translations (see the module docstring).

    Attributes
    ----------
    centres : array, shape (K, d)
    directions : array, shape (K, d)
        Unit vectors ``v_j``.
    rho : array, shape (K,)
        Magnitudes (non-negative).
    beta : array, shape (K,)
        Inverse widths.
    offset : array, shape (d,)
        ``phi_K o ... o phi_1 (0)``, subtracted so that the origin stays fixed.
    """

    centres: Array
    directions: Array
    rho: Array
    beta: Array
    offset: Array

    @property
    def n_kernels(self) -> int:
        """Number of translations ``K``."""
        return int(self.rho.shape[0])

    def _chain(self, z: Array) -> Array:
        for c, v, rho, beta in zip(self.centres, self.directions, self.rho, self.beta):
            d = z - c
            z = z + (rho * np.exp(-(beta**2) * np.einsum("...i,...i->...", d, d)))[..., None] * v
        return z

    def forward(self, z: ArrayLike) -> Array:
        """``Phi(z)``; ``(..., d) -> (..., d)``."""
        return self._chain(np.asarray(z, dtype=float)) - self.offset

    def forward_with_jacobian(self, z: ArrayLike) -> tuple[Array, Array]:
        """``Phi(z)`` and its Jacobian; shapes ``(..., d)`` and ``(..., d, d)``."""
        y = np.asarray(z, dtype=float)
        dim = y.shape[-1]
        jac = np.broadcast_to(np.eye(dim), (*y.shape[:-1], dim, dim)).copy()
        for c, v, rho, beta in zip(self.centres, self.directions, self.rho, self.beta):
            d = y - c
            w = rho * np.exp(-(beta**2) * np.einsum("...i,...i->...", d, d))
            grad = (-2.0 * beta**2 * w)[..., None] * d  # gradient of rho k(z)
            # J_j = I + v grad^T; the chain rule multiplies on the left.
            jac = jac + v[:, None] * np.einsum("...i,...ij->...j", grad, jac)[..., None, :]
            y = y + w[..., None] * v
        return y - self.offset, jac

    def inverse(self, x: ArrayLike, tol: float = 1e-13, max_iter: int = 60) -> Array:
        """``Phi^-1(x)`` by undoing the translations one by one, each a 1-D monotone root.

        Parameters
        ----------
        x : array, shape (..., d)
        tol : float
            Stop when every 1-D residual is below this (units of ``x``).
        max_iter : int
            Newton/bisection iterations per translation.

        Returns
        -------
        array, shape (..., d)
        """
        y = np.asarray(x, dtype=float) + self.offset
        for c, v, rho, beta in zip(self.centres[::-1], self.directions[::-1], self.rho[::-1], self.beta[::-1]):
            if rho == 0.0:
                continue
            rel = y - c
            s = rel @ v  # coordinate along v of the point to invert
            perp2 = np.einsum("...i,...i->...", rel, rel) - s * s  # unchanged by phi_j
            b2 = beta**2
            base = rho * np.exp(-b2 * np.maximum(perp2, 0.0))
            # Solve g(t) = t + base exp(-b2 t^2) - s = 0, g' >= 1 - lipschitz > 0; root in [s - rho, s].
            lo, hi = s - rho, s.copy()
            t = s - base * np.exp(-b2 * s * s)
            for _ in range(max_iter):
                e = np.exp(-b2 * t * t)
                g = t + base * e - s
                if np.all(np.abs(g) < tol):
                    break
                lo = np.where(g < 0.0, t, lo)
                hi = np.where(g > 0.0, t, hi)
                t_new = t - g / (1.0 - 2.0 * b2 * t * base * e)
                # Newton inside the bracket, bisection where it would leave it.
                outside = (t_new < lo) | (t_new > hi)
                t = np.where(outside, 0.5 * (lo + hi), t_new)
            y = y + (t - s)[..., None] * v
        return y


def fit_translations(
    source: ArrayLike,
    target: ArrayLike,
    n_kernels: int = 250,
    *,
    max_lipschitz: float = 0.95,
    widths: ArrayLike | None = None,
    tol: float = 1e-10,
) -> Translations:
    """Greedy matching of ``source`` onto ``target`` by ``n_kernels`` translations.

    Parameters
    ----------
    source, target : array, shape (N, d)
        Corresponding points; include ``(0, 0)`` to keep the fit honest near the goal.
    n_kernels : int
        Number of translations ``K`` (250 in the paper's Table 3).
    max_lipschitz : float
        Upper bound of ``rho beta sqrt(2) exp(-1/2)`` for every translation (< 1).
    widths : array, shape (W,), optional
        Candidate widths ``1 / beta`` (units of the data); default 24 widths log-spaced from
        1 % to 200 % of the largest distance of ``target`` from the origin.
    tol : float
        Stop early when the largest remaining error is below this.

    Returns
    -------
    Translations
    """
    src = np.asarray(source, dtype=float)
    tgt = np.asarray(target, dtype=float)
    if src.shape != tgt.shape or src.ndim != 2:
        raise ValueError(f"source and target must both have shape (N, d), got {src.shape} and {tgt.shape}")
    if not 0.0 < max_lipschitz < 1.0:
        raise ValueError(f"max_lipschitz must be in (0, 1), got {max_lipschitz}")
    if widths is None:
        size = float(np.max(np.linalg.norm(tgt, axis=1)))
        widths = np.geomspace(0.01, 2.0, 24) * (size if size > 0 else 1.0)
    betas = 1.0 / np.asarray(widths, dtype=float)  # (W,)
    rho_max = max_lipschitz / (betas * SLOPE_FACTOR)
    pts = src.copy()
    centres, directions, rhos, beta_used = [], [], [], []
    for _ in range(int(n_kernels)):
        res = tgt - pts
        err2 = np.einsum("ni,ni->n", res, res)
        i = int(np.argmax(err2))
        if err2[i] < tol**2:
            break
        centre = pts[i].copy()
        v = res[i] / np.sqrt(err2[i])
        d2 = np.sum((pts - centre) ** 2, axis=1)  # (N,)
        k = np.exp(-(betas[:, None] ** 2) * d2[None, :])  # (W, N)
        along = res @ v  # (N,)
        kk = np.einsum("wn,wn->w", k, k)
        # Signed: where the neighbours pull the other way a translation against v helps most.
        rho = np.clip((k @ along) / kk, -rho_max, rho_max)
        # Change of the squared error: -2 rho <k, along> + rho^2 <k, k> (the rest of res is untouched).
        gain = 2.0 * rho * (k @ along) - rho**2 * kk
        w = int(np.argmax(gain))
        if gain[w] <= 0.0:
            break
        pts = pts + (rho[w] * k[w])[:, None] * v
        centres.append(centre)
        directions.append(np.sign(rho[w]) * v)
        rhos.append(float(abs(rho[w])))
        beta_used.append(float(betas[w]))
    dim = src.shape[1]
    chain = Translations(
        centres=np.array(centres).reshape(-1, dim),
        directions=np.array(directions).reshape(-1, dim),
        rho=np.array(rhos, dtype=float),
        beta=np.array(beta_used, dtype=float),
        offset=np.zeros(dim),
    )
    chain.offset = chain._chain(np.zeros(dim))
    return chain
