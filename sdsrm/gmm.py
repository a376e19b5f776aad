"""Gaussian mixture models fitted by expectation-maximisation (vectorised, seeded).

Initialisation is k-means++ followed by a few Lloyd iterations; components may have **pinned
means** that EM never moves (SDS-RM pins one component to the goal, the origin of the goal
tangent space, as the authors' released code does). A regulariser ``reg * I`` is added to every
covariance so that no component collapses on the 1-D curves that demonstrations are.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]

_LOG_2PI = float(np.log(2.0 * np.pi))


def gaussian_log_density(x: Array, means: Array, covariances: Array) -> Array:
    """Log densities of every point under every Gaussian.

    Parameters
    ----------
    x : array, shape (N, D)
    means : array, shape (K, D)
    covariances : array, shape (K, D, D)

    Returns
    -------
    array, shape (N, K)
    """
    return _log_density_kn(means, covariances, x[None, :, :] - means[:, None, :]).T


def _log_density_kn(means: Array, covariances: Array, diff: Array) -> Array:
    """Log densities ``(K, N)`` given ``diff = x - means`` of shape ``(K, N, D)``."""
    chol = np.linalg.cholesky(covariances)
    z = diff @ np.swapaxes(np.linalg.inv(chol), 1, 2)
    maha = np.einsum("kni,kni->kn", z, z)
    log_det = 2.0 * np.log(np.diagonal(chol, axis1=1, axis2=2)).sum(axis=1)
    return -0.5 * (maha + (log_det + diff.shape[2] * _LOG_2PI)[:, None])


def _logsumexp(a: Array, axis: int) -> Array:
    m = np.max(a, axis=axis, keepdims=True)
    return np.squeeze(m, axis=axis) + np.log(np.sum(np.exp(a - m), axis=axis))


class GaussianMixture:
    """A Gaussian mixture model with full covariances, fitted by EM.

    Parameters
    ----------
    n_components : int
        Number of Gaussians ``K``.
    reg : float or array of shape (D, D)
        Added to every covariance: ``reg * I`` for a float (in the units of the data, so
        standardise), or the given symmetric positive semi-definite matrix.
    max_iter : int
        Maximum number of EM iterations.
    tol : float
        Stop when the relative change of the mean log-likelihood falls below ``tol``.
    seed : int
        Seed of the k-means++ initialisation; the same seed gives the same model.
    n_lloyd : int
        Lloyd (k-means) iterations after k-means++ seeding.

    Attributes
    ----------
    weights_ : array, shape (K,)
    means_ : array, shape (K, D)
    covariances_ : array, shape (K, D, D)
    n_iter_ : int
        EM iterations run.
    log_likelihood_ : float
        Mean log-likelihood of the training data at the end.
    """

    def __init__(
        self,
        n_components: int,
        *,
        reg: float | ArrayLike = 1e-5,
        max_iter: int = 100,
        tol: float = 1e-8,
        seed: int = 0,
        n_lloyd: int = 10,
    ) -> None:
        if int(n_components) < 1:
            raise ValueError(f"n_components must be >= 1, got {n_components}")
        reg_arr = np.asarray(reg, dtype=float)
        if reg_arr.ndim == 0 and not reg_arr >= 0.0:
            raise ValueError(f"reg must be >= 0, got {float(reg_arr):g}")
        if reg_arr.ndim not in (0, 2):
            raise ValueError(f"reg must be a number or a (D, D) matrix, got shape {reg_arr.shape}")
        self.n_components = int(n_components)
        self.reg = reg_arr
        self.max_iter = int(max_iter)
        self.tol = float(tol)
        self.seed = int(seed)
        self.n_lloyd = int(n_lloyd)

    # ----------------------------------------------------------------------------- fit
    def fit(
        self, x: ArrayLike, pinned: Mapping[int, ArrayLike] | None = None, means_init: ArrayLike | None = None
    ) -> GaussianMixture:
        """Fit the mixture to data.

        Parameters
        ----------
        x : array, shape (N, D)
        pinned : mapping of int to array of shape (D,), optional
            Components whose mean is fixed to the given value through initialisation and EM.
        means_init : array, shape (K, D), optional
            Initial means instead of k-means++ and Lloyd (e.g. :meth:`initial_means` computed
            once for several fits of the same data).

        Returns
        -------
        GaussianMixture
            ``self``.
        """
        x = np.asarray(x, dtype=float)
        if x.ndim != 2:
            raise ValueError(f"GMM data must have shape (N, D), got {x.shape}")
        n, d = x.shape
        k = self.n_components
        if n < k:
            raise ValueError(f"cannot fit {k} components to {n} samples; use at most {n} components")
        if not np.all(np.isfinite(x)):
            raise ValueError("GMM data contain NaN or inf")
        pinned_idx = np.array(sorted(pinned or {}), dtype=int)
        if np.any((pinned_idx < 0) | (pinned_idx >= k)):
            raise ValueError(f"pinned component indices must be in [0, {k}), got {pinned_idx.tolist()}")
        pinned_means = (
            np.array([np.asarray(pinned[i], dtype=float) for i in pinned_idx]).reshape(-1, d)
            if pinned
            else np.zeros((0, d))
        )
        free = np.setdiff1d(np.arange(k), pinned_idx)
        if self.reg.ndim == 2 and self.reg.shape != (d, d):
            raise ValueError(f"reg matrix has shape {self.reg.shape}; the data need ({d}, {d})")
        reg_matrix = self.reg * np.eye(d) if self.reg.ndim == 0 else self.reg

        if means_init is None:
            means = self._init_means(x, pinned_idx, pinned_means, free)
        else:
            means = np.array(means_init, dtype=float)
            if means.shape != (k, d):
                raise ValueError(f"means_init has shape {means.shape}; expected ({k}, {d})")
            means[pinned_idx] = pinned_means
        labels = np.argmin(np.einsum("nkd,nkd->nk", x[:, None, :] - means[None], x[:, None, :] - means[None]), axis=1)
        # Responsibilities are kept as (K, N): reductions over K then run along contiguous rows.
        resp = np.full((k, n), 1e-10)  # no empty component in the first M-step
        resp[labels, np.arange(n)] = 1.0
        resp /= resp.sum(0, keepdims=True)

        prev = -np.inf
        ll = -np.inf
        self.n_iter_ = 0
        for it in range(self.max_iter):
            # M-step
            nk = resp.sum(1) + 10.0 * np.finfo(float).eps
            weights = nk / n
            means = (resp @ x) / nk[:, None]
            means[pinned_idx] = pinned_means
            diff = x[None, :, :] - means[:, None, :]  # (K, N, D)
            cov = (np.swapaxes(diff * resp[:, :, None], 1, 2) @ diff) / nk[:, None, None]
            cov = 0.5 * (cov + np.swapaxes(cov, 1, 2)) + reg_matrix
            # E-step
            log_p = _log_density_kn(means, cov, diff) + np.log(weights)[:, None]
            top = log_p.max(axis=0)
            log_norm = top + np.log(np.exp(log_p - top).sum(axis=0))
            resp = np.exp(log_p - log_norm)
            ll = float(np.mean(log_norm))
            self.n_iter_ = it + 1
            if abs(ll - prev) <= self.tol * max(abs(ll), 1.0):
                break
            prev = ll
        self.weights_ = weights
        self.means_ = means
        self.covariances_ = cov
        self.log_likelihood_ = ll
        return self

    def initial_means(self, x: ArrayLike, pinned: Mapping[int, ArrayLike] | None = None) -> Array:
        """The k-means++/Lloyd initial means that :meth:`fit` would use; shape ``(K, D)``."""
        x = np.asarray(x, dtype=float)
        d = x.shape[1]
        pinned_idx = np.array(sorted(pinned or {}), dtype=int)
        pinned_means = (
            np.array([np.asarray(pinned[i], dtype=float) for i in pinned_idx]).reshape(-1, d)
            if pinned
            else np.zeros((0, d))
        )
        return self._init_means(x, pinned_idx, pinned_means, np.setdiff1d(np.arange(self.n_components), pinned_idx))

    def _init_means(self, x: Array, pinned_idx: Array, pinned_means: Array, free: Array) -> Array:
        """k-means++ seeding around the pinned means, then Lloyd iterations."""
        rng = np.random.default_rng(self.seed)
        n, d = x.shape
        centers = np.zeros((self.n_components, d))
        centers[pinned_idx] = pinned_means
        chosen = list(pinned_idx)
        if len(chosen) == 0:
            first = free[0]
            centers[first] = x[rng.integers(n)]
            chosen.append(first)
        d2 = np.min(((x[:, None, :] - centers[chosen][None]) ** 2).sum(-1), axis=1)
        for idx in free:
            if idx in chosen:
                continue
            total = d2.sum()
            pick = rng.choice(n, p=d2 / total) if total > 0 else rng.integers(n)
            centers[idx] = x[pick]
            chosen.append(idx)
            d2 = np.minimum(d2, ((x - centers[idx]) ** 2).sum(-1))
        for _ in range(self.n_lloyd):
            labels = np.argmin(((x[:, None, :] - centers[None]) ** 2).sum(-1), axis=1)
            counts = np.bincount(labels, minlength=self.n_components)
            sums = np.zeros_like(centers)
            np.add.at(sums, labels, x)
            moved = counts > 0
            moved[pinned_idx] = False
            centers[moved] = sums[moved] / counts[moved, None]
        return centers

    # ---------------------------------------------------------------------- inference
    def score_samples(self, x: ArrayLike) -> Array:
        """Log-likelihood of each sample; ``x`` shape ``(N, D)`` -> ``(N,)``."""
        self._check_fitted()
        x = np.asarray(x, dtype=float)
        log_p = gaussian_log_density(x, self.means_, self.covariances_) + np.log(self.weights_)[None, :]
        return _logsumexp(log_p, axis=1)

    def _check_fitted(self) -> None:
        if not hasattr(self, "means_"):
            raise RuntimeError("this GaussianMixture is not fitted yet; call fit() first")
