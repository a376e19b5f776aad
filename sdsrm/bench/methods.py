"""The methods compared on the Riemannian LASA benchmark, behind one small interface.

Every method is built for one manifold, learns from a list of demonstrations sampled at ``dt``
and reproduces a motion from a start point::

    m = make_method("SDS-RM", manifold)
    m.fit(demos, dt)                 # demos: list of arrays (L, *manifold.point_shape)
    y = m.reproduce(x0, n_steps, dt) # (n_steps, *manifold.point_shape), y[0] == x0 (*)

(*) except for the time-driven R-GMM, which ignores ``x0``: it outputs the same trajectory
whatever the start (as the paper notes).

Methods
-------
``SDS-RM``
    :class:`sdsrm.SDSRM` on the manifold, K = 10.
``DS+Normalize`` (unit quaternions)
    The same Euclidean DS (``SDSRM(Euclidean(4))``: base DS eq. 7 + Euclidean GMM
    diffeomorphism) on the raw 4-D quaternion, renormalised after every step; the normalised
    point is fed back as the measured state of the closed loop (``SDSRM.start``).
``DS+Cholesky`` (SPD)
    ``SDSRM(Euclidean(3))`` on ``[L11, L22, sqrt2 L21]`` of the Cholesky factor ``S = L L^T``,
    rebuilt into ``L L^T`` after every step.
``R-GMM``
    Time-driven GMR in the goal tangent space: a K = 10 GMM on ``[t, Log_g(x)]`` with
    :class:`sdsrm.gmm.GaussianMixture`, regressed by :class:`sdsrm.gmr.GMR` and mapped back with
    ``Exp_g``. The time is clamped to the demonstrated duration for longer rollouts.
``DMP`` (unit quaternions, optional peer)
    The quaternion ``CartesianDMP`` of ``movement-primitives`` (Ude et al. 2014), learnt from the
    mean demonstration (a DMP learns one demonstration, like FDM in the paper) and started from
    each demo's own first point.
``FDM``
    Fast diffeomorphic matching (Perrin & Schlehuber-Caissier 2016, :mod:`sdsrm.bench.fdm`)
    in the goal tangent space: 250 locally weighted translations bend the straight line from
    the mean demonstration's start to the goal onto the mean demonstration; the DS is the
    pullback of ``dz/dt = -k z``, started from any point through the inverse map.
``E-FLOW`` (optional, PyTorch; only when named)
    Euclideanizing flows (Rana et al. 2020, :mod:`sdsrm.bench.eflow`): a coupling-layer flow
    to a space where the DS is linear, trained by matching velocities.

SDS-RM and the Euclidean baselines also take ``rollout`` (:data:`ROLLOUTS`): the paper's eq. 11
or the released scripts' open loop instead of the stateful reproduction.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any, ClassVar, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..manifolds import SPD, Euclidean, Manifold, UnitQuaternion

if TYPE_CHECKING:
    from ..model import Mode

Array = NDArray[np.float64]

#: Methods of the paper's Table 3 that this benchmark leaves out, with the reason (none now).
NOT_IMPLEMENTED: dict[str, str] = {}


def _check_demos(demos: Sequence[ArrayLike], manifold: Manifold) -> list[Array]:
    out: list[Array] = []
    for i, d in enumerate(demos):
        a = np.asarray(d, dtype=float)
        if a.ndim != 1 + len(manifold.point_shape) or a.shape[1:] != manifold.point_shape:
            raise ValueError(
                f"demo {i} has shape {a.shape}; expected (L, {', '.join(map(str, manifold.point_shape))}) "
                f"for {manifold!r}"
            )
        if a.shape[0] < 2:
            raise ValueError(f"demo {i} has {a.shape[0]} samples; need at least 2")
        out.append(a)
    if not out:
        raise ValueError("no demonstrations given")
    return out


class Method(ABC):
    """A learning method of the benchmark.

    Parameters
    ----------
    manifold : Manifold
        The manifold of the demonstrations.
    n_components : int
        Gaussians of the mixture (K = 10 in the paper).
    seed : int
        Seed of the mixture initialisation.
    """

    #: Name shown in tables and used on the command line.
    name: ClassVar[str]
    #: Which benchmark manifolds (``"uq"``, ``"spd"``) the method applies to.
    manifolds: ClassVar[tuple[str, ...]] = ("uq", "spd")
    #: Whether the method is an optional peer whose package may be missing.
    optional: ClassVar[bool] = False
    #: Whether it runs only when named (``--methods``), not in the default set (slow methods).
    on_request: ClassVar[bool] = False
    #: Whether the benchmark fits once untimed before timing (imports, caches); not worth it
    #: for a method whose fit takes far longer than any one-off cost.
    warm_up: ClassVar[bool] = True

    def __init__(self, manifold: Manifold, *, n_components: int = 10, seed: int = 0) -> None:
        self.manifold = manifold
        self.n_components = int(n_components)
        self.seed = int(seed)

    @classmethod
    def available(cls) -> tuple[bool, str]:
        """Whether the method can run here, and a note if not."""
        return True, ""

    @abstractmethod
    def fit(self, demos: Sequence[ArrayLike], dt: float) -> Method:
        """Learn from demonstrations.

        Parameters
        ----------
        demos : list of arrays, each shape (L, *point_shape)
            Demonstrations that end at a common goal.
        dt : float
            Sampling time (s).

        Returns
        -------
        Method
            ``self``.
        """

    @abstractmethod
    def reproduce(self, x0: ArrayLike, n_steps: int, dt: float) -> Array:
        """Generate a motion.

        Parameters
        ----------
        x0 : array, shape point_shape
            Start point.
        n_steps : int
            Number of samples to return, including the start.
        dt : float
            Sampling time (s); may differ from the training one.

        Returns
        -------
        array, shape (n_steps, *point_shape)
        """

    def reproduce_many(self, x0s: ArrayLike, n_steps: int, dt: float) -> Array:
        """:meth:`reproduce` for several starts ``(B, *point_shape)`` -> ``(B, n_steps, *point_shape)``.

        The default loops over the starts; methods with a batched rollout override it.
        """
        return np.stack([self.reproduce(x, n_steps, dt) for x in np.asarray(x0s, dtype=float)])

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.manifold!r}, n_components={self.n_components})"


# --------------------------------------------------------------------------------- SDS-RM
class SDSRMMethod(Method):
    """SDS-RM (ours): :class:`sdsrm.SDSRM` with its defaults, closed-loop rollout.

    Extra keyword arguments are passed to :class:`sdsrm.SDSRM` (e.g. ``gain``, ``inverse``);
    ``rollout`` (:data:`ROLLOUTS`) replaces the stateful reproduction by the paper's eq. 11
    integrated by explicit Euler steps in the chart (for comparisons of the reproduction).
    """

    name = "SDS-RM"

    def __init__(
        self,
        manifold: Manifold,
        *,
        n_components: int = 10,
        seed: int = 0,
        rollout: str = "stateful",
        **model_kwargs: Any,
    ) -> None:
        super().__init__(manifold, n_components=n_components, seed=seed)
        self.rollout = _check_rollout(rollout)
        self.model_kwargs = model_kwargs

    def fit(self, demos: Sequence[ArrayLike], dt: float) -> SDSRMMethod:
        from ..model import SDSRM

        demos_ = _check_demos(demos, self.manifold)
        self.model_ = SDSRM(self.manifold, n_components=self.n_components, seed=self.seed, **self.model_kwargs)
        # cast: SDSRM.fit is annotated list[ArrayLike], which list[Array] does not match (invariance).
        self.model_.fit(cast("list[ArrayLike]", demos_), dt)
        return self

    def reproduce(self, x0: ArrayLike, n_steps: int, dt: float) -> Array:
        return self.reproduce_many(np.asarray(x0, dtype=float)[None], n_steps, dt)[0]

    def reproduce_many(self, x0s: ArrayLike, n_steps: int, dt: float) -> Array:
        x0 = np.asarray(x0s, dtype=float)
        if self.rollout.startswith("eq11"):
            return euler_eq11(self.model_, x0, n_steps, dt, self.rollout, self.manifold.projection)
        mode: Mode = "open_loop" if self.rollout == "open-loop" else "closed_loop"
        return np.asarray(self.model_.rollout(x0, int(n_steps), dt, mode=mode))


# ------------------------------------------------------------------ Euclidean baselines
#: How an SDS-RM model is rolled out: its stateful reproduction, the released scripts' open loop
#: (``sdsrm.SDSRM.rollout(mode="open_loop")``), or the paper's eq. 11 at the current point per step.
ROLLOUTS = ("stateful", "open-loop", "eq11-newton", "eq11-gmr")


def _check_rollout(rollout: str) -> str:
    if rollout not in ROLLOUTS:
        raise ValueError(f"unknown rollout {rollout!r}; valid: {', '.join(ROLLOUTS)}")
    return rollout


def eq11_velocity(model: Any, coords: Array, inverse: str) -> Array:
    """Eq. 11, ``db/dt = -k J_psi(a) a`` with ``a = psi^-1(b)``, stateless, in chart coordinates.

    Parameters
    ----------
    model : sdsrm.SDSRM
        A fitted model.
    coords : array, shape (B, dim)
        Points in the model's chart.
    inverse : {"eq11-newton", "eq11-gmr"}
        The exact Newton inverse (:meth:`sdsrm.SDSRM.velocity`) or the swapped GMR of eq. 17.

    Returns
    -------
    array, shape (B, dim)
    """
    if inverse == "eq11-newton":
        return np.asarray(model.velocity(model.from_chart(coords)))
    a = model.psi_inverse_gmr(coords)
    _, jac = model.psi_with_jacobian(a)
    return -model.gain_ * np.einsum("bij,bj->bi", jac, a)


def euler_eq11(
    model: Any, x0: Array, n_steps: int, dt: float, inverse: str, project: Callable[[Array], Array]
) -> Array:
    """Explicit Euler on eq. 11 from points ``x0`` ``(B, *point_shape)``, ``project`` after each step.

    Returns
    -------
    array, shape (B, n_steps, *point_shape)
    """
    x = project(np.asarray(x0, dtype=float))
    out = [x]
    for _ in range(int(n_steps) - 1):
        c = np.asarray(model.to_chart(x))
        x = project(model.from_chart(c + dt * eq11_velocity(model, c, inverse)))
        out.append(x)
    return np.stack(out, axis=1)


class _EuclideanDS(Method):
    """A Euclidean SDS-RM on a vector representation, mapped back to the manifold every step.

    Parameters
    ----------
    manifold : Manifold
    n_components, seed : int
    rollout : {"stateful", "eq11-newton", "eq11-gmr"}
        ``"stateful"`` (default): :meth:`sdsrm.SDSRM.start`'s reproduction, the projected point
        fed back as the measured state (this implementation's stable reproduction).
        ``"open-loop"``: the released scripts' open loop (the base state alone drives it; the
        projected point is only the output).
        ``"eq11-newton"`` / ``"eq11-gmr"``: the paper's reproduction, eq. 11 evaluated at the
        current (projected) point and integrated by explicit Euler steps, with the exact Newton
        inverse or with the swapped GMR of eq. 17 (``db/dt = -k J_psi(a) a``, ``a = psi^-1(b)``).
    **model_kwargs
        Passed to :class:`sdsrm.SDSRM` (e.g. ``gain``).
    """

    def __init__(
        self,
        manifold: Manifold,
        *,
        n_components: int = 10,
        seed: int = 0,
        rollout: str = "stateful",
        **model_kwargs: Any,
    ) -> None:
        super().__init__(manifold, n_components=n_components, seed=seed)
        self.rollout = _check_rollout(rollout)
        self.model_kwargs = model_kwargs

    @abstractmethod
    def _encode(self, x: Array) -> Array:
        """Points ``(..., *point_shape)`` to vectors ``(..., n)``."""

    @abstractmethod
    def _decode(self, v: Array) -> Array:
        """Vectors ``(..., n)`` to points on the manifold ``(..., *point_shape)``."""

    def fit(self, demos: Sequence[ArrayLike], dt: float) -> _EuclideanDS:
        from ..model import SDSRM

        vecs = [self._encode(d) for d in _check_demos(demos, self.manifold)]
        self.model_ = SDSRM(
            Euclidean(vecs[0].shape[1]), n_components=self.n_components, seed=self.seed, **self.model_kwargs
        )
        self.model_.fit(cast("list[ArrayLike]", vecs), dt)
        return self

    def reproduce(self, x0: ArrayLike, n_steps: int, dt: float) -> Array:
        return self.reproduce_many(np.asarray(x0, dtype=float)[None], n_steps, dt)[0]

    def reproduce_many(self, x0s: ArrayLike, n_steps: int, dt: float) -> Array:
        x = self._encode(self._decode(self._encode(np.asarray(x0s, dtype=float))))
        if self.rollout.startswith("eq11"):
            vecs = euler_eq11(self.model_, x, n_steps, dt, self.rollout, lambda v: self._encode(self._decode(v)))
            return self._decode(vecs)
        # The Euclidean DS run as on a robot (sdsrm.SDSRM.start): after every step the point is
        # mapped back onto the manifold (the baseline's "extra normalisation step") and fed back
        # as the measured state, so the next step starts from the projected point.
        rep = self.model_.start(x, mode="open_loop" if self.rollout == "open-loop" else "closed_loop")
        out = [self._decode(x)]
        for _ in range(int(n_steps) - 1):
            x = self._encode(self._decode(np.asarray(rep.step(dt, measured=x))))
            out.append(self._decode(x))
        return np.stack(out, axis=1)


class DSNormalize(_EuclideanDS):
    """DS+Normalize: a Euclidean DS on the raw quaternion ``(w, x, y, z)``, renormalised each step."""

    name = "DS+Normalize"
    manifolds = ("uq",)

    def _encode(self, x: Array) -> Array:
        return np.asarray(x, dtype=float)

    def _decode(self, v: Array) -> Array:
        return v / np.linalg.norm(v, axis=-1, keepdims=True)


def cholesky_vector(s: ArrayLike) -> Array:
    """``[L11, L22, sqrt2 L21]`` of the Cholesky factor of 2x2 SPD matrices; ``(..., 2, 2) -> (..., 3)``."""
    low = np.linalg.cholesky(np.asarray(s, dtype=float))
    return np.stack([low[..., 0, 0], low[..., 1, 1], np.sqrt(2.0) * low[..., 1, 0]], axis=-1)


def cholesky_rebuild(v: ArrayLike) -> Array:
    """``L L^T`` from ``[L11, L22, sqrt2 L21]``; ``(..., 3) -> (..., 2, 2)``."""
    v = np.asarray(v, dtype=float)
    low = np.zeros((*v.shape[:-1], 2, 2))
    low[..., 0, 0] = v[..., 0]
    low[..., 1, 1] = v[..., 1]
    low[..., 1, 0] = v[..., 2] / np.sqrt(2.0)
    return low @ np.swapaxes(low, -1, -2)


class DSCholesky(_EuclideanDS):
    """DS+Cholesky: a Euclidean DS on the Mandel-style vector of the Cholesky factor (SPD(2))."""

    name = "DS+Cholesky"
    manifolds = ("spd",)

    def __init__(self, manifold: Manifold, **kwargs: Any) -> None:
        if not (isinstance(manifold, SPD) and manifold.n == 2):
            raise ValueError(f"DS+Cholesky is implemented for SPD(2), got {manifold!r}")
        super().__init__(manifold, **kwargs)

    def _encode(self, x: Array) -> Array:
        return cholesky_vector(x)

    def _decode(self, v: Array) -> Array:
        return cholesky_rebuild(v)


# --------------------------------------------------------------------------------- FDM
class FDM(Method):
    """Fast diffeomorphic matching in the tangent space at the goal (the paper's FDM baseline).

    In goal-tangent coordinates divided by the mean demonstration's largest distance from the
    goal (the widths of the translations are relative to it), :func:`sdsrm.bench.fdm.fit_translations`
    matches the source ``z_l = z_0 exp(-k t_l)`` (the linear DS from the mean demonstration's
    start ``z_0``; ``k = ln(100) / T``, as SDS-RM's default gain) onto the mean demonstration
    ``y_l`` (mean over the demos of the goal-tangent coordinates at each time step), plus the
    pair ``(0, 0)``. The learned DS is the pullback of ``dz/dt = -k z`` through ``Phi``:
    ``dx/dt = J_Phi(z) (-k z)``, ``z = Phi^-1(x)``; its flow is ``Phi(exp(-k t) Phi^-1(x_0))``,
    which :meth:`reproduce` evaluates exactly. ``Phi(0) = 0``, so every start converges to the
    goal. ``n_components`` is not used (FDM has ``n_kernels`` translations instead).

    Parameters
    ----------
    manifold : Manifold
    n_components, seed : int
        Accepted for the common interface; FDM is deterministic.
    n_kernels : int
        Translations (the paper's Table 3: 250).
    max_lipschitz : float
        Bound of ``rho beta sqrt(2) exp(-1/2)`` per translation (< 1: invertible).
    """

    name = "FDM"

    def __init__(
        self,
        manifold: Manifold,
        *,
        n_components: int = 10,
        seed: int = 0,
        n_kernels: int = 250,
        max_lipschitz: float = 0.95,
    ) -> None:
        super().__init__(manifold, n_components=n_components, seed=seed)
        self.n_kernels = int(n_kernels)
        self.max_lipschitz = float(max_lipschitz)

    def fit(self, demos: Sequence[ArrayLike], dt: float) -> FDM:
        from .fdm import fit_translations

        demos_ = _check_demos(demos, self.manifold)
        m = self.manifold
        n = min(d.shape[0] for d in demos_)
        self.goal_ = m.mean(np.stack([d[-1] for d in demos_]))
        mean_demo = np.mean([m.log_coords(self.goal_, d[:n]) for d in demos_], axis=0)  # (n, dim)
        self.scale_ = float(np.max(np.linalg.norm(mean_demo, axis=1)))
        if not self.scale_ > 0.0:
            raise ValueError("the mean demonstration does not move: every sample is at the goal")
        self.gain_ = float(np.log(100.0) / (dt * (n - 1)))
        target = mean_demo / self.scale_
        source = target[0][None, :] * np.exp(-self.gain_ * dt * np.arange(n))[:, None]
        zero = np.zeros((1, m.dim))
        self.map_ = fit_translations(
            np.vstack([source, zero]), np.vstack([target, zero]), self.n_kernels, max_lipschitz=self.max_lipschitz
        )
        return self

    def velocity(self, coords: ArrayLike) -> Array:
        """The learned DS ``J_Phi(z) (-k z)``, ``z = Phi^-1(x)``, in goal-tangent coordinates ``(..., dim)``."""
        x = np.asarray(coords, dtype=float) / self.scale_
        z = self.map_.inverse(x)
        _, jac = self.map_.forward_with_jacobian(z)
        return -self.gain_ * self.scale_ * np.einsum("...ij,...j->...i", jac, z)

    def reproduce(self, x0: ArrayLike, n_steps: int, dt: float) -> Array:
        return self.reproduce_many(np.asarray(x0, dtype=float)[None], n_steps, dt)[0]

    def reproduce_many(self, x0s: ArrayLike, n_steps: int, dt: float) -> Array:
        m = self.manifold
        x0 = np.asarray(x0s, dtype=float)
        z0 = self.map_.inverse(np.asarray(m.log_coords(self.goal_, x0)) / self.scale_)  # (B, dim)
        decay = np.exp(-self.gain_ * dt * np.arange(int(n_steps)))  # (n,)
        coords = self.map_.forward(decay[None, :, None] * z0[:, None, :]) * self.scale_  # (B, n, dim)
        out = np.asarray(m.exp_coords(self.goal_, coords))
        out[:, 0] = x0  # the flow starts at x0; Phi(Phi^-1(x0)) differs from it by round-off only
        return out


# ------------------------------------------------------------------------------ E-FLOW
class EFlow(Method):
    """Euclideanizing flows (Rana et al. 2020, :mod:`sdsrm.bench.eflow`) in the goal tangent space.

    Optional (needs PyTorch: ``pip install 'sdsrm[eflow]'``) and slow, so it runs only when
    named (``--methods E-FLOW``). The data are the 4 demos' goal-tangent coordinates divided by
    their largest norm, the velocities their central differences; the latent DS is
    ``dy/dt = -k y`` with ``k = ln(100) / T`` (as SDS-RM's and FDM's base DS; ``dy/dt = -y`` in
    units of ``T / ln 100``). Reproduction is the exact pullback flow, so it starts at ``x0`` and
    converges to the goal. Training reports its progress on stderr (``progress=False`` silences it).

    Parameters
    ----------
    manifold : Manifold
    n_components : int
        Not used (the flow's size is in ``n_layers``, ``n_features``).
    seed : int
        Seed of the random features and of the initialisation.
    n_iter, n_layers, n_features, length_scale, learning_rate
        See :class:`sdsrm.bench.eflow.FlowConfig`.
    progress : bool
    """

    name = "E-FLOW"
    optional = True
    on_request = True
    warm_up = False

    @classmethod
    def available(cls) -> tuple[bool, str]:
        import importlib.util

        try:  # find, not import: importing torch takes seconds
            found = importlib.util.find_spec("torch") is not None
        except (ImportError, ValueError):
            found = False
        if not found:
            return False, "E-FLOW needs PyTorch: pip install 'sdsrm[eflow]' (the CPU build, torch==2.13.0)"
        return True, ""

    def __init__(
        self,
        manifold: Manifold,
        *,
        n_components: int = 10,
        seed: int = 0,
        n_iter: int = 1000,
        n_layers: int = 8,
        n_features: int = 100,
        length_scale: float = 0.45,
        learning_rate: float = 5e-3,
        progress: bool = True,
    ) -> None:
        from .eflow import FlowConfig

        super().__init__(manifold, n_components=n_components, seed=seed)
        self.config = FlowConfig(
            n_layers=int(n_layers),
            n_features=int(n_features),
            length_scale=float(length_scale),
            n_iter=int(n_iter),
            learning_rate=float(learning_rate),
        )
        self.progress = bool(progress)

    def fit(self, demos: Sequence[ArrayLike], dt: float) -> EFlow:
        import torch

        from .eflow import train_flow

        demos_ = _check_demos(demos, self.manifold)
        m = self.manifold
        self.goal_ = m.mean(np.stack([d[-1] for d in demos_]))
        coords = [np.asarray(m.log_coords(self.goal_, d)) for d in demos_]
        self.scale_ = float(max(np.max(np.linalg.norm(c, axis=1)) for c in coords))
        if not self.scale_ > 0.0:
            raise ValueError("the demonstrations do not move: every sample is at the goal")
        self.gain_ = float(np.log(100.0) / np.mean([dt * (c.shape[0] - 1) for c in coords]))
        pos = np.concatenate(coords) / self.scale_
        vel = np.concatenate([np.gradient(c, dt, axis=0) for c in coords]) / self.scale_
        threads = torch.get_num_threads()
        torch.set_num_threads(1)  # as the benchmark pins BLAS for every method
        try:
            self.flow_, self.losses_ = train_flow(
                pos, vel, self.gain_, self.config, seed=self.seed, progress=self.progress
            )
        finally:
            torch.set_num_threads(threads)
        return self

    def reproduce(self, x0: ArrayLike, n_steps: int, dt: float) -> Array:
        return self.reproduce_many(np.asarray(x0, dtype=float)[None], n_steps, dt)[0]

    def reproduce_many(self, x0s: ArrayLike, n_steps: int, dt: float) -> Array:
        from .eflow import flow_rollout

        m = self.manifold
        x0 = np.asarray(x0s, dtype=float)
        c0 = np.asarray(m.log_coords(self.goal_, x0)) / self.scale_
        coords = flow_rollout(self.flow_, c0, n_steps, dt, self.gain_) * self.scale_
        out = np.asarray(m.exp_coords(self.goal_, coords))
        out[:, 0] = x0  # psi^-1(psi(x0)) differs from x0 by round-off only
        return out


# ------------------------------------------------------------------------------- R-GMM
class RGMM(Method):
    """Time-driven GMR in the tangent space at the goal (R-GMM of the paper, simplified).

    Parameters
    ----------
    manifold : Manifold
    n_components : int
    seed : int
    scale : float or None
        Coordinates are divided by this before fitting (``None``: 100 for SPD, 1 otherwise, so
        that the covariance regulariser acts on data of size about 1).
    """

    name = "R-GMM"

    def __init__(
        self, manifold: Manifold, *, n_components: int = 10, seed: int = 0, scale: float | None = None
    ) -> None:
        super().__init__(manifold, n_components=n_components, seed=seed)
        self.scale = float(scale) if scale is not None else (100.0 if isinstance(manifold, SPD) else 1.0)

    def fit(self, demos: Sequence[ArrayLike], dt: float) -> RGMM:
        from ..gmm import GaussianMixture
        from ..gmr import GMR

        demos_ = _check_demos(demos, self.manifold)
        m = self.manifold
        self.goal_ = m.mean(np.stack([d[-1] for d in demos_]))
        rows = []
        for d in demos_:
            t = dt * np.arange(d.shape[0])
            rows.append(np.column_stack([t, m.log_coords(self.goal_, d) / self.scale]))
        data = np.concatenate(rows)
        self.t_end_ = float(max(dt * (d.shape[0] - 1) for d in demos_))
        gmm = GaussianMixture(self.n_components, seed=self.seed).fit(data)
        self.gmr_ = GMR(gmm, in_dims=[0], out_dims=list(range(1, data.shape[1])))
        return self

    def reproduce(self, x0: ArrayLike, n_steps: int, dt: float) -> Array:
        t = np.minimum(dt * np.arange(int(n_steps)), self.t_end_)
        coords = self.gmr_.predict(t[:, None]) * self.scale
        return np.asarray(self.manifold.exp_coords(self.goal_, coords))


# --------------------------------------------------------------------------------- DMP
class QuaternionDMP(Method):
    """The quaternion DMP (``movement_primitives.dmp.CartesianDMP``) as an optional peer.

    Learns the mean demonstration (mean of the goal-tangent coordinates per time step, mapped
    back with ``Exp_g``) with zero positions, ``n_weights_per_dim = n_components``, and is
    started from each demo's own first point. The reproduction runs for
    ``(n_steps - 1) dt`` seconds; the DMP's execution time is the demonstrated duration.
    """

    name = "DMP"
    manifolds = ("uq",)
    optional = True

    @classmethod
    def available(cls) -> tuple[bool, str]:
        try:
            import movement_primitives.dmp  # noqa: F401
            import pytransform3d  # noqa: F401
        except ImportError as exc:
            return False, f"the DMP peer needs `pip install movement-primitives pytransform3d` ({exc})"
        return True, ""

    def __init__(self, manifold: Manifold, *, n_components: int = 10, seed: int = 0) -> None:
        if not isinstance(manifold, UnitQuaternion):
            raise ValueError(f"the quaternion DMP needs UnitQuaternion(), got {manifold!r}")
        super().__init__(manifold, n_components=n_components, seed=seed)

    def fit(self, demos: Sequence[ArrayLike], dt: float) -> QuaternionDMP:
        from movement_primitives.dmp import CartesianDMP

        demos_ = _check_demos(demos, self.manifold)
        n = min(d.shape[0] for d in demos_)
        m = self.manifold
        goal = m.mean(np.stack([d[-1] for d in demos_]))
        mean_coords = np.mean([m.log_coords(goal, d[:n]) for d in demos_], axis=0)
        q = m.exp_coords(goal, mean_coords)
        y = np.hstack([np.zeros((n, 3)), q])
        t = dt * np.arange(n)
        self.dmp_ = CartesianDMP(execution_time=float(t[-1]), dt=dt, n_weights_per_dim=self.n_components)
        self.dmp_.imitate(t, y)
        self.goal_y_ = y[-1].copy()
        return self

    def reproduce(self, x0: ArrayLike, n_steps: int, dt: float) -> Array:
        n_steps = int(n_steps)
        start = np.concatenate([np.zeros(3), np.asarray(x0, dtype=float)])
        self.dmp_.dt_ = dt
        self.dmp_.configure(start_y=start, goal_y=self.goal_y_)
        _, y = self.dmp_.open_loop(run_t=dt * (n_steps - 1))
        q = np.asarray(y[:, 3:], dtype=float)
        if q.shape[0] >= n_steps:
            q = q[:n_steps]
        else:  # pad with the last sample (rounding of run_t / dt)
            q = np.vstack([q, np.repeat(q[-1:], n_steps - q.shape[0], axis=0)])
        q = q / np.linalg.norm(q, axis=-1, keepdims=True)
        # movement_primitives may return either sign; keep the hemisphere of the start.
        flip = np.sum(q * q[:1], axis=-1) < 0.0
        q[flip] *= -1.0
        return q


#: All methods, by name (the order of the tables).
METHODS: dict[str, type[Method]] = {
    cls.name: cls for cls in (SDSRMMethod, DSNormalize, DSCholesky, RGMM, FDM, QuaternionDMP, EFlow)
}


def sdsrm_settings(**overrides: Any) -> str:
    """The keyword settings of :class:`sdsrm.SDSRM` the SDS-RM method uses (its defaults + overrides)."""
    import inspect

    from ..model import SDSRM

    params = {
        k: v.default
        for k, v in inspect.signature(SDSRM.__init__).parameters.items()
        if k not in ("self", "manifold") and v.default is not inspect.Parameter.empty
    }
    params.update(overrides)
    return ", ".join(f"{k}={v!r}" for k, v in params.items())


def method_names(manifold: str | None = None) -> list[str]:
    """Names of the methods that apply to a benchmark manifold (``"uq"``/``"spd"``), or all."""
    return [n for n, c in METHODS.items() if manifold is None or manifold in c.manifolds]


def resolve_method(name: str) -> type[Method]:
    """The method class of a name (case-insensitive), with a clear error for unknown names."""
    for n, c in METHODS.items():
        if n.lower() == name.lower():
            return c
    raise ValueError(f"unknown method {name!r}; valid: {', '.join(METHODS)}")


def make_method(name: str, manifold: Manifold, **kwargs: Any) -> Method:
    """Instantiate a method by name for a manifold."""
    return resolve_method(name)(manifold, **kwargs)
