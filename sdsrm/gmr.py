"""Gaussian mixture regression with its analytic Jacobian (paper, Appendix A, eqs. 28-31).

``y(x) = sum_k h_k(x) yhat_k(x)``, ``yhat_k(x) = mu^y_k + A_k (x - mu^x_k)`` with
``A_k = Sigma^yx_k (Sigma^xx_k)^-1`` and ``h_k ∝ pi_k N(x | mu^x_k, Sigma^xx_k)``.

Jacobian (the correct chain rule; the released MATLAB code transposes the outer product):
``J(x) = sum_k [ h_k A_k + yhat_k (grad h_k)^T ]``,
``grad h_k = h_k [ sum_i h_i P_i (x - mu^x_i) - P_k (x - mu^x_k) ]``, ``P_k = (Sigma^xx_k)^-1``.

``gate_floor = s > 0`` floors the eigenvalues of ``Sigma^xx_k`` at ``s`` in the gates ``h_k``
only, except along each component's main axis (the gains ``A_k`` keep ``Sigma^xx_k``; the
Jacobian formula holds with the gates' ``P_k``). Components fitted to demonstrations are thin
across them; without the floor, a point beside the data is claimed by whichever component is
thinnest there, and the map jumps between them.

``gate_dof = nu`` gives the gates Student-t tails: ``h_k ∝ pi_k |S_k|^-1/2 (1 + q_k/nu)^-(nu+d)/2``
with ``q_k = (x - mu^x_k)^T P_k (x - mu^x_k)``, instead of ``exp(-q_k/2)`` (the limit
``nu -> inf``). Gaussian gates harden quadratically with the distance from the data, so along a
path away from it the map switches abruptly between components' linear extrapolations; t gates
change only logarithmically there. Near the data they are the Gaussian ones for large ``nu``.
The Jacobian formula holds with ``P_k (x - mu^x_k)`` weighted by ``(nu + d) / (nu + q_k)``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from . import native
from .gmm import Array, GaussianMixture
from .preprocess import positive_number

_LOG_2PI = float(np.log(2.0 * np.pi))


def checked_gate_dof(gate_dof: float | None) -> float | None:
    """``gate_dof`` as a float, or ``None`` (Gaussian gates); ``ValueError`` unless positive and finite."""
    if gate_dof is None:
        return None
    try:
        return positive_number(gate_dof, "gate_dof")
    except ValueError:
        raise ValueError(f"gate_dof must be a positive number or None (Gaussian gates), got {gate_dof!r}") from None


class GMR:
    """Regression from a subset of a GMM's dimensions to another subset.

    Parameters
    ----------
    gmm : GaussianMixture
        A fitted joint mixture over ``D`` dimensions.
    in_dims, out_dims : sequence of int
        The input and output dimensions (indices into ``D``).
    """

    def __init__(
        self,
        gmm: GaussianMixture,
        in_dims: Sequence[int],
        out_dims: Sequence[int],
        gate_floor: float = 0.0,
        gate_dof: float | None = None,
    ) -> None:
        gmm._check_fitted()
        self._setup(gmm.weights_, gmm.means_, gmm.covariances_, in_dims, out_dims, gate_floor, gate_dof)

    @classmethod
    def from_parameters(
        cls,
        weights: ArrayLike,
        means: ArrayLike,
        covariances: ArrayLike,
        in_dims: Sequence[int],
        out_dims: Sequence[int],
        gate_floor: float = 0.0,
        gate_dof: float | None = None,
    ) -> GMR:
        """Build a regressor from mixture parameters (``(K,)``, ``(K, D)``, ``(K, D, D)``)."""
        self = cls.__new__(cls)
        self._setup(weights, means, covariances, in_dims, out_dims, gate_floor, gate_dof)
        return self

    def _setup(
        self,
        weights: ArrayLike,
        means: ArrayLike,
        covariances: ArrayLike,
        in_dims: Sequence[int],
        out_dims: Sequence[int],
        gate_floor: float = 0.0,
        gate_dof: float | None = None,
    ) -> None:
        #: Degrees of freedom of the t gates; ``None``: Gaussian gates.
        self.gate_dof = checked_gate_dof(gate_dof)
        self._kernel_nu = 0.0 if self.gate_dof is None else self.gate_dof  # the C kernels' 0: Gaussian gates
        w = np.asarray(weights, dtype=float)
        mu = np.asarray(means, dtype=float)
        cov = np.asarray(covariances, dtype=float)
        i = np.asarray(in_dims, dtype=int)
        o = np.asarray(out_dims, dtype=int)
        sxx = cov[:, i[:, None], i[None, :]]
        syx = cov[:, o[:, None], i[None, :]]
        p_reg = np.linalg.inv(sxx)
        self.gains = syx @ (0.5 * (p_reg + np.swapaxes(p_reg, 1, 2)))  # A_k, (K, d_out, d_in)
        gate = sxx
        if gate_floor > 0.0:
            # Widen the gates across each component's main axis only (see the module docstring).
            lam, vec = np.linalg.eigh(sxx)
            lam[:, :-1] = np.maximum(lam[:, :-1], gate_floor)
            gate = (vec * lam[:, None, :]) @ np.swapaxes(vec, 1, 2)
        chol = np.linalg.cholesky(gate)
        self.precisions = np.linalg.inv(gate)  # P_k of the gates, (K, d_in, d_in)
        self.precisions = 0.5 * (self.precisions + np.swapaxes(self.precisions, 1, 2))
        self.mu_in = mu[:, i]
        self.mu_out = mu[:, o]
        self.offsets = self.mu_out - np.einsum("kij,kj->ki", self.gains, self.mu_in)  # c_k
        log_det = 2.0 * np.sum(np.log(np.diagonal(chol, axis1=1, axis2=2)), axis=1)
        self.log_weights = np.log(w) - 0.5 * (log_det + len(i) * _LOG_2PI)
        self.d_in = len(i)
        self.d_out = len(o)
        # Stacked so that one matmul gives both P_k x and A_k x.
        self._stack = np.concatenate([self.precisions, self.gains], axis=1).reshape(-1, self.d_in)
        self._p_mu = np.einsum("kij,kj->ki", self.precisions, self.mu_in)
        self.packed = self._pack()

    def _pack(self) -> Array:
        """The mixture as one float64 vector, the layout of the C kernels (``sdsrm/_native.c``):
        ``log_weights (K) | mu_in (K, d_in) | precisions (K, d_in, d_in) | gains (K, d_out, d_in) |
        offsets (K, d_out)``."""
        parts = [self.log_weights, self.mu_in, self.precisions, self.gains, self.offsets]
        return np.ascontiguousarray(np.concatenate([np.ravel(p) for p in parts]), dtype=float)

    def _native_predict(self, flat: Array, with_jacobian: bool) -> tuple[Array, Array | None] | None:
        """``y`` and ``J`` of the points ``flat (B, d_in)`` from the C kernel, or ``None`` if it is off."""
        kernels = native.kernels()
        if kernels is None:
            return None
        y = np.empty((flat.shape[0], self.d_out))
        jac = np.empty((flat.shape[0], self.d_out, self.d_in)) if with_jacobian else None
        k = self.log_weights.shape[0]
        kernels.gmr_predict(
            self.packed, k, self.d_in, self.d_out, self._kernel_nu, np.ascontiguousarray(flat, dtype=float), y, jac
        )
        return y, jac

    def native_newton(
        self, target: Array, a0: Array, prior: Array, max_iter: int, mu: float, tol: float, step_tol: float
    ) -> tuple[Array, Array, Array] | None:
        """:meth:`sdsrm.SDSRM._newton` on this map (``d_in == d_out``) by the C kernel, or ``None`` if it is off.

        All arrays ``(B, d)``; returns ``a``, ``G(a) - target`` and ``J_G(a)`` ``(B, d, d)``.
        """
        kernels = native.kernels()
        if kernels is None:
            return None
        a = np.array(a0, dtype=float, order="C")
        res = np.empty_like(a)
        jac = np.empty((a.shape[0], a.shape[1], a.shape[1]))
        kernels.newton(
            self.packed,
            self.log_weights.shape[0],
            a.shape[1],
            self._kernel_nu,
            np.ascontiguousarray(target, dtype=float),
            a,
            np.ascontiguousarray(prior, dtype=float),
            int(max_iter),
            float(mu),
            tol,
            step_tol,
            res,
            jac,
        )
        return a, res, jac

    def _terms(self, x: Array) -> tuple[Array, Array, Array]:
        """Responsibilities ``h (B, K)``, the gradients of ``-log`` of the gates ``(B, K, d_in)``
        (``P_k (x - mu_k)`` for Gaussian gates) and ``yhat_k (B, K, d_out)``."""
        k = self.log_weights.shape[0]
        lin = (x @ self._stack.T).reshape(x.shape[0], k, self.d_in + self.d_out)
        pd = lin[:, :, : self.d_in] - self._p_mu[None]
        yk = lin[:, :, self.d_in :] + self.offsets[None]
        diff = x[:, None, :] - self.mu_in[None]
        quad = np.einsum("bki,bki->bk", diff, pd)
        if self.gate_dof is None:
            log_h = self.log_weights[None] - 0.5 * quad
        else:
            nu = self.gate_dof
            log_h = self.log_weights[None] - 0.5 * (nu + self.d_in) * np.log1p(quad / nu)
            pd = pd * ((nu + self.d_in) / (nu + quad))[:, :, None]
        log_h -= np.max(log_h, axis=1, keepdims=True)
        h = np.exp(log_h)
        h /= np.sum(h, axis=1, keepdims=True)
        return h, pd, yk

    def predict(self, x: ArrayLike) -> Array:
        """Conditional mean; ``x`` shape ``(..., d_in)`` -> ``(..., d_out)``."""
        x = np.asarray(x, dtype=float)
        flat = x.reshape(-1, self.d_in)
        fast = self._native_predict(flat, with_jacobian=False)
        if fast is not None:
            return fast[0].reshape(*x.shape[:-1], self.d_out)
        h, _, yk = self._terms(flat)
        y = np.einsum("bk,bki->bi", h, yk)
        return y.reshape(*x.shape[:-1], self.d_out)

    def predict_with_jacobian(self, x: ArrayLike) -> tuple[Array, Array]:
        """Conditional mean and its Jacobian.

        Parameters
        ----------
        x : array, shape (..., d_in)

        Returns
        -------
        y : array, shape (..., d_out)
        jac : array, shape (..., d_out, d_in)
            ``d y_i / d x_j``.
        """
        x = np.asarray(x, dtype=float)
        flat = x.reshape(-1, self.d_in)
        fast = self._native_predict(flat, with_jacobian=True)
        if fast is not None:
            y, jac = fast
            assert jac is not None  # computed: with_jacobian
            return y.reshape(*x.shape[:-1], self.d_out), jac.reshape(*x.shape[:-1], self.d_out, self.d_in)
        h, pd, yk = self._terms(flat)
        y = np.einsum("bk,bki->bi", h, yk)
        mean_pd = np.einsum("bk,bkj->bj", h, pd)
        grad_h = h[:, :, None] * (mean_pd[:, None, :] - pd)  # (B, K, d_in)
        jac = np.einsum("bk,kij->bij", h, self.gains) + np.einsum("bki,bkj->bij", yk, grad_h)
        return y.reshape(*x.shape[:-1], self.d_out), jac.reshape(*x.shape[:-1], self.d_out, self.d_in)
