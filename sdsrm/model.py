"""SDS-RM: stable dynamical systems on Riemannian manifolds (Saveriano, Abu-Dakka & Kyrki 2023).

The estimator works in a **chart**: coordinates ``c`` of the tangent space at the goal
(``c = Log_g(x)``, the released code's choice and the default) or of one fixed tangent space
(the "Lie algebra", ``c = Log_e(x) - Log_e(g)``, for the paper's Section 5.4 comparison). In
the chart the goal is the origin, the base DS (eq. 8) is ``da/dt = -k a`` (exactly so in the
goal chart, where geodesics to the goal are straight lines). Eq. 13's step
``a_{l+1} = Exp_{a_l}(dt k Log_{a_l}(g))`` is ``(1 - k dt) a_l`` there; we use the exact flow
``a_{l+1} = exp(-k dt) a_l`` instead, so that a reproduction at another sampling time (the
data-efficiency test) follows the same motion in time.

A GMM on the pairs (base coordinates, demonstration coordinates) gives the diffeomorphism
``psi`` by GMR; ``psi(0) = 0`` holds exactly (one component's mean is pinned to the origin
through EM, and the tiny remaining offset ``GMR(0)`` is subtracted).

Reproduction (eq. 11), ``db/dt = -k J_psi(a) a`` with ``a = psi^-1(b)``. A GMR is not a global
diffeomorphism, so ``psi^-1`` may not exist far from the demonstrations. The state is therefore
the pair ``(a, r)``: ``a = argmin |psi(a) - b|`` (an exact Newton inverse where one exists, so
``r = b - psi(a) = 0``) and the residual ``r``, which decays at the base rate:

``b(t) = psi(a(t)) + r(t)``,  ``da/dt = -k a``,  ``dr/dt = -k r``.

Where ``psi`` is invertible this is exactly eq. 11; everywhere, ``a -> 0`` and ``r -> 0``
exponentially, so ``b -> psi(0) = 0``: the goal, from any start, and the first sample is the
start itself. Closed loop means the state is re-read from a measurement
(:meth:`Reproduction.step`): when the measured point differs from the predicted one (a push),
``(a, r)`` is re-anchored on it by a Newton solve warm-started at the current ``a``.

Inputs are checked where they enter (:meth:`SDSRM.checked_state`, :func:`sdsrm.preprocess.validate_demos`):
a bad argument raises ``ValueError`` naming it (``x0``, ``measured``, ``goal``, ``dt``, demo and
sample), never a NaN. Unit quaternions: ``q`` and ``-q`` are one rotation; every state that enters
(start, measured point, point of :meth:`SDSRM.velocity` / :meth:`SDSRM.step`, a new goal) is taken
as its representative nearest the goal (:meth:`sdsrm.manifolds.Manifold.canonical`), so a
reproduction turns the short way and a start at ``-goal`` is the goal; demonstrations are made
sign-continuous and each is taken in the goal's hemisphere, so negated demonstrations train the
same skill. Saved files (:meth:`SDSRM.save`) are written atomically and checked when loaded
(:class:`sdsrm.fileio.ModelFileError`).
"""

from __future__ import annotations

import contextlib
import copy
import json
import math
import time
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from .fileio import Migration, ModelFileError, atomic_write_bytes, migrated, npz_bytes, read_npz, set_version
from .gmm import GaussianMixture
from .gmr import GMR, checked_gate_dof
from .manifolds import Manifold
from .manifolds.base import Array
from .preprocess import (
    DemoError,
    align_to_goal,
    checked_point,
    checked_points,
    consistent_quaternions,
    positive_number,
    real_number,
    validate_demos,
    whole_number,
)

TangentSpace = Literal["goal", "fixed"]
Inverse = Literal["newton", "gmr"]
Mode = Literal["closed_loop", "open_loop"]

#: Default gain: the base state shrinks to this fraction of its start over a demonstration.
BASE_DECAY_AT_END = 0.01
#: Residual (in standardised units) below which the Newton inverse counts as exact.
INVERSE_TOL = 1e-10
#: Standard deviation (standardised units) of the background identity component.
BACKGROUND_STD = 3.0
#: Newton stops when its step (standardised units) is shorter than this. With a prior the
#: optimum has a residual and Gauss-Newton converges only linearly; the residual carries
#: whatever a is off by, so the reproduction still starts exactly at the point.
STEP_TOL = 1e-7
#: Points closer than this (rad) to the antipode of the goal are rejected on spheres.
ANTIPODE_MARGIN = 1e-6
#: A demonstration that starts closer to its goal than this fraction of its farthest sample
#: returns to where it started (a loop): the base state starts at the goal and never moves.
LOOP_FRACTION = 1e-2
#: States further than this many data scales (``scale_``) from the goal are refused: the
#: map's quadratic forms would overflow (NaN) not far beyond.
MAX_STATE_SCALES = 1e12
#: Demonstrations whose chart coordinates exceed this are refused (their squares overflow).
MAX_DEMO_COORD = 1e150
#: The model file format that :meth:`SDSRM.save` writes and :meth:`SDSRM.load` reads (the
#: ``version`` of its config); older versions are read through :data:`MODEL_MIGRATIONS`.
FORMAT_VERSION = 1
#: Version ``v`` of a model config -> the migration to ``v + 1``. Version 0 is a config without a
#: ``version`` (its fields are those of version 1). Fields added within version 1 are optional
#: (``gate_dof``, ``max_demo_speed_``: absent in older files).
MODEL_MIGRATIONS: dict[int, Migration] = {0: set_version(1)}
#: Largest number of Gaussians a model file may declare (its manifold's size:
#: :data:`sdsrm.manifolds.base.MAX_SPEC_SIZE`).
MAX_FILE_COMPONENTS = 100_000


def _cap_norm(v: Array, limit: float) -> tuple[Array, Array]:
    """The rows of ``v`` (shape ``(B, d)``) longer than ``limit`` scaled to that length, the
    others as they are (the same array values); and which rows were capped, shape ``(B, 1)``."""
    norm = np.sqrt(np.einsum("bi,bi->b", v, v))[:, None]
    over = norm > limit
    return np.where(over, v * (limit / np.maximum(norm, 1e-300)), v), over


@contextlib.contextmanager
def unchanged_on_failure(obj: object) -> Iterator[None]:
    """Run a block that updates ``obj``; if it raises, put every attribute of ``obj`` back.

    A failed ``fit`` leaves a model as it was (fitted or not), never half updated.
    """
    saved = dict(vars(obj))
    try:
        yield
    except BaseException:
        vars(obj).clear()
        vars(obj).update(saved)
        raise


@contextlib.contextmanager
def model_file_errors(source: str) -> Iterator[None]:
    """Turn what a malformed file makes the loading code raise into :class:`ModelFileError`."""
    try:
        yield
    except ModelFileError:
        raise
    except (ValueError, TypeError, KeyError, np.linalg.LinAlgError) as exc:
        raise ModelFileError(f"{source}: {_describe(exc)}") from None


class NotFittedError(ValueError):
    """A method that needs a fitted model was called before :meth:`SDSRM.fit`."""


class SDSRM:
    """Stable dynamical system on a Riemannian manifold learned from demonstrations.

    Parameters
    ----------
    manifold : Manifold
        Where the demonstrations live (Euclidean, UnitQuaternion, Sphere, SPD).
    n_components : int
        Gaussians of the diffeomorphism (the paper: 10).
    gain : float, optional
        Base DS gain ``k`` (1/s). Default: ``ln(1/0.01) / T`` with ``T`` the mean duration of the
        demonstrations, so the base state shrinks to 1 % over a demonstration (the released code
        uses ``L dt / 5``, which leaves 16 %).
    tangent_space : {"goal", "fixed"}
        Chart: the tangent space at the goal, or one fixed tangent space at
        ``manifold.identity()`` (the Lie algebra).
    inverse : {"newton", "gmr"}
        ``psi^-1``: an exact Newton (Gauss-Newton/Levenberg-Marquardt) solve of ``psi(a) = b``,
        or the swapped GMR of eq. 17 (approximate; the residual is then carried as ``r``).
    reg : float or tuple of float
        Covariance regulariser of EM, on standardised data. Given several, one model is fitted
        per value and the one whose closed-loop rollouts reproduce the demonstrations best is
        kept (``reg_``, scores in ``reg_scores_``): widely spread demonstrations (LASA) want a
        tiny one, a few similar ones (a teacher's three) a larger one.
    max_iter, tol : int, float
        EM stopping rule (at most 20 iterations, relative log-likelihood change 1e-5): on the
        Riemannian LASA benchmark more iterations or a tighter tolerance did not lower the
        reproduction error (measured with ``sdsrm-bench rlasa``), and EM is most of the
        training time.
    seed : int
        Seed of the GMM initialisation.
    max_em_samples : int
        EM runs on at most this many training pairs, every n-th of them in time order; the
        reproduction error that chooses the regulariser uses every sample.
    identity_reg : float
        Variance of the correlated noise ``(n, n)`` added to the joint covariances (standardised
        units): the map tends to the identity in directions the demonstrations do not span.
    background_weight : float
        Prior of one broad Gaussian (std 3 data scales, at the origin) whose regression is the
        identity: far from every demonstration, where a GMR would extrapolate one local
        linear map without bound, ``psi`` tends to the identity, which is invertible.
    gate_floor : float
        Floor (standardised units) of the GMR gates' variances across each component's main
        axis (:class:`sdsrm.gmr.GMR`): smoother between and beside demonstrations.
    gate_dof : float, optional
        Degrees of freedom of Student-t gates in the GMR of ``psi`` (:class:`sdsrm.gmr.GMR`);
        default ``None``, the Gaussian gates of the paper. Heavy-tailed gates keep the map
        smooth far from the demonstrations (used by :class:`sdsrm.skill.PoseSkill`).
    inverse_prior : float
        Weight ``mu`` of the prior in the Newton inverse (see :meth:`psi_inverse`); 0 is the
        exact inverse.

    Attributes
    ----------
    goal_ : array, shape point_shape
        The goal of the training data (after alignment).
    gain_ : float
        The base gain in use.
    dt_ : float
        The sampling time of the training data.
    train_time_ : float
        Wall time of pre-processing and fitting (s).
    max_demo_speed_ : float or None
        The fastest sample-to-sample speed of the demonstrations in the chart (units per
        second), a reference for :meth:`start`'s ``max_speed``; ``None`` for :meth:`base_only`
        models and models saved before it was recorded.
    """

    def __init__(
        self,
        manifold: Manifold,
        n_components: int = 10,
        *,
        gain: float | None = None,
        tangent_space: TangentSpace = "goal",
        inverse: Inverse = "newton",
        reg: float | tuple[float, ...] = (1e-7, 1e-4),
        max_iter: int = 20,
        tol: float = 1e-5,
        seed: int = 0,
        max_em_samples: int = 1000,
        inverse_prior: float = 10.0,
        identity_reg: float = 1e-6,
        background_weight: float = 1e-4,
        gate_floor: float = 0.0,
        gate_dof: float | None = None,
    ) -> None:
        if not isinstance(manifold, Manifold):
            raise TypeError(f"manifold must be an sdsrm.manifolds.Manifold, got {type(manifold).__name__}")
        if tangent_space not in ("goal", "fixed"):
            raise ValueError(f"tangent_space must be 'goal' or 'fixed', got {tangent_space!r}")
        if inverse not in ("newton", "gmr"):
            raise ValueError(f"inverse must be 'newton' or 'gmr', got {inverse!r}")
        self.manifold = manifold
        self.n_components = whole_number(n_components, "n_components")
        self.gain = None if gain is None else positive_number(gain, "gain")
        self.tangent_space: TangentSpace = tangent_space
        self.inverse: Inverse = inverse
        regs: tuple[object, ...]
        if isinstance(reg, (tuple, list, np.ndarray)) and np.ndim(reg) == 1:
            several, regs = True, tuple(reg)
        else:
            several, regs = False, (reg,)
        if len(regs) == 0:
            raise ValueError("reg must be a non-negative number or a tuple of them, got an empty tuple")
        checked_regs = tuple(real_number(r, "reg", lower=0.0) for r in regs)
        self.reg: float | tuple[float, ...] = checked_regs if several else checked_regs[0]
        self.max_iter = whole_number(max_iter, "max_iter")
        self.tol = real_number(tol, "tol", lower=0.0)
        self.seed = whole_number(seed, "seed", lower=0)
        self.max_em_samples = whole_number(max_em_samples, "max_em_samples")
        self.inverse_prior = real_number(inverse_prior, "inverse_prior", lower=0.0)
        self.identity_reg = real_number(identity_reg, "identity_reg", lower=0.0)
        self.background_weight = real_number(background_weight, "background_weight", lower=0.0, upper=0.5)
        self.gate_floor = real_number(gate_floor, "gate_floor", lower=0.0)
        self.gate_dof = checked_gate_dof(gate_dof)

    # ------------------------------------------------------------------------ fitting
    def fit(self, demos: Iterable[ArrayLike], dt: float, goal: ArrayLike | None = None) -> SDSRM:
        """Learn the skill.

        Parameters
        ----------
        demos : list of array, shape (L_d, *point_shape)
            Demonstrations; lengths may differ; any iterable (a generator is consumed once).
            Unit quaternions are made sign-continuous and each demonstration is taken in the
            goal's hemisphere (``q`` and ``-q`` are one rotation: negated demonstrations train
            the same skill); demonstrations whose ends differ are brought to one goal.
        dt : float
            Sampling time (s), a finite number > 0.
        goal : array, shape point_shape, optional
            The common goal; default the mean of the demonstrations' end points (for unit
            quaternions, in the hemisphere of the first demonstration's end).

        Returns
        -------
        SDSRM
            ``self``.

        Raises
        ------
        DemoError
            Bad demonstrations, naming the demo and the sample (see
            :func:`sdsrm.preprocess.validate_demos`), or demonstrations that cannot be learned:
            none moves, or one returns to where it started (a loop).
        ValueError
            A bad ``dt`` or ``goal`` (naming it), more Gaussians than samples, or a fit that
            is not finite for any regulariser.
        """
        with unchanged_on_failure(self):
            return self._fit(demos, dt, goal)

    def _fit(self, demos: Iterable[ArrayLike], dt: float, goal: ArrayLike | None) -> SDSRM:
        start = time.perf_counter()
        dt = positive_number(dt, "dt")
        m = self.manifold
        clean = validate_demos(m, demos)
        if goal is not None:
            goal = checked_point(m, goal, "goal")
        clean = consistent_quaternions(m, clean, reference=goal)
        if goal is not None:
            self._check_not_antipodal(goal, [(f"the end of demo {i}", d[-1]) for i, d in enumerate(clean)], "goal")
        clean, g = align_to_goal(m, clean, goal)
        self.goal_ = g
        self._goal = g.copy()
        self._update_chart()
        coords = [self._to_chart_checked(d, what="demo", index=i) for i, d in enumerate(clean)]
        peak = max(float(np.max(np.abs(c))) for c in coords)
        if not peak <= MAX_DEMO_COORD:
            raise DemoError(
                f"the demonstrations are too far from the goal to be represented: chart coordinates up to "
                f"{peak:.3g} (at most {MAX_DEMO_COORD:g}); rescale the data"
            )
        for i, c in enumerate(coords):
            reach = float(np.max(np.linalg.norm(c, axis=1)))
            begin = float(np.linalg.norm(c[0]))
            if reach > 0.0 and begin <= LOOP_FRACTION * reach:
                raise DemoError(
                    f"demo {i} starts at its goal ({begin:.3g} from it, while it moves up to {reach:.3g} away): a "
                    "motion that returns to where it started (a loop) cannot be learned by a stable dynamical "
                    "system, which only ever approaches its goal; start the demonstration away from the goal, "
                    "or split the loop into two skills"
                )

        n_total = sum(len(c) for c in coords)
        if self.n_components > n_total:
            raise ValueError(
                f"n_components={self.n_components} is more than the {n_total} samples of the "
                f"demonstrations; use at most {n_total}"
            )
        durations = [(len(c) - 1) * dt for c in coords]
        # The fastest the teacher moved (chart units/s): a reference for speed limits (PoseSkill).
        self.max_demo_speed_: float | None = (
            max(float(np.max(np.linalg.norm(np.diff(c, axis=0), axis=1))) for c in coords) / dt
        )
        k = self.gain if self.gain is not None else float(np.log(1.0 / BASE_DECAY_AT_END) / np.mean(durations))
        self.gain_ = float(k)
        self.dt_ = float(dt)

        # Base trajectories (eq. 13, exact flow) from each demonstration's first point.
        base = [self.base_trajectory(c[0], len(c)) for c in coords]
        a = np.concatenate(base)
        b = np.concatenate(coords)
        if not peak > 0.0:
            raise DemoError("the demonstrations do not move: every sample is at the goal")
        # RMS computed on b / peak: b * b could underflow to 0 or overflow to inf.
        scale = peak * float(np.sqrt(np.mean((b / peak) ** 2)))
        self.scale_ = scale
        d = m.dim
        # Regularise with correlated noise on (a, b) as well as a small independent term: where the
        # data say nothing (directions the few demonstrations do not span), the regression then
        # tends to the identity instead of collapsing, so psi stays invertible there.
        eye = np.eye(d)
        data = np.concatenate([a, b], axis=1) / scale
        # Densely sampled demonstrations carry no more for a few Gaussians than every n-th sample:
        # EM sees at most max_em_samples pairs (on LASA at 1000 samples per demo: RMSE 0.0295 with
        # every 4th vs 0.0303 with all, 3.4x faster to fit).
        stride = max(1, int(np.ceil(len(data) / self.max_em_samples)))
        if stride > 1 and len(data) // stride >= self.n_components:
            data = data[::stride]
        starts = np.stack([c[0] for c in coords])
        n_max = max(len(c) for c in coords)
        best: tuple[float, float, tuple[Array, Array, Array], int] | None = None
        self.reg_scores_: dict[float, float] = {}
        pinned = {self.n_components - 1: np.zeros(2 * d)}
        means_init = GaussianMixture(self.n_components, seed=self.seed).initial_means(data, pinned)
        for reg in self.reg if isinstance(self.reg, tuple) else (self.reg,):
            reg_matrix = self.identity_reg * np.block([[eye, eye], [eye, eye]]) + reg * np.eye(2 * d)
            # Later candidates start from the first one's means and need fewer EM iterations.
            em_iters = self.max_iter if best is None else max(1, self.max_iter // 3)
            gmm = GaussianMixture(self.n_components, reg=reg_matrix, max_iter=em_iters, tol=self.tol, seed=self.seed)
            gmm.fit(data, pinned=pinned, means_init=means_init)
            means_init = gmm.means_
            self.reg_ = float(reg)
            self._set_mixture(*self._with_background(gmm.weights_, gmm.means_, gmm.covariances_))
            if not isinstance(self.reg, tuple):
                break
            # Several regularisers: keep the one that reproduces the demonstrations best (RMSE of
            # the closed-loop rollouts from their starts, in the chart). Small ones fit well-spread
            # data closely; larger ones keep a few similar demonstrations from being over-fitted.
            paths = self.to_chart(self.rollout(self.from_chart(starts), n_max))
            err = float(np.mean([np.mean(np.sum((p[: len(c)] - c) ** 2, axis=1)) for p, c in zip(paths, coords)]))
            self.reg_scores_[float(reg)] = math.sqrt(err) if err >= 0.0 else math.nan
            # A candidate whose mixture or rollouts are not finite never wins (NaN < x is False
            # both ways, so it must be excluded, not compared).
            if math.isfinite(err) and self._mixture_is_finite() and (best is None or err < best[0]):
                best = (err, float(reg), (self.weights_, self.means_, self.covariances_), gmm.n_iter_)
        self.n_iter_ = gmm.n_iter_
        if isinstance(self.reg, tuple):
            if best is None:
                raise ValueError(
                    f"fitting failed: for every regulariser {list(self.reg)} the mixture or its reproduction "
                    f"of the demonstrations is not finite (errors {self.reg_scores_})"
                )
            _, self.reg_, mixture, self.n_iter_ = best
            self._set_mixture(*mixture)
        elif not self._mixture_is_finite():
            raise ValueError(f"fitting failed: the mixture fitted with reg={self.reg} is not finite")
        self.train_time_ = time.perf_counter() - start
        return self

    @classmethod
    def base_only(cls, manifold: Manifold, goal: ArrayLike, dt: float, gain: float) -> SDSRM:
        """A model of the base DS alone (``psi`` = identity, eq. 8) converging to ``goal``.

        For a system whose demonstrations only hold the goal (e.g. an orientation that the
        teacher never turned), where :meth:`fit` has nothing to learn and raises.
        """
        gain = positive_number(gain, "gain")
        dt = positive_number(dt, "dt")
        model = cls(manifold, 1, gain=gain, reg=0.0, background_weight=0.0)
        g = checked_point(manifold, goal, "goal")
        model.goal_, model._goal = g, g.copy()
        model._update_chart()
        model.gain_, model.dt_, model.scale_, model.reg_ = float(gain), float(dt), 1.0, 0.0
        d = manifold.dim
        eye = np.eye(d)
        # One Gaussian whose regression is exactly the identity.
        cov = np.block([[eye, eye], [eye, (1.0 + 1e-9) * eye]])
        model._set_mixture(np.ones(1), np.zeros((1, 2 * d)), cov[None])
        model.n_iter_, model.train_time_, model.reg_scores_ = 0, 0.0, {}
        model.max_demo_speed_ = None  # no demonstrations
        return model

    def _with_background(self, weights: Array, means: Array, covariances: Array) -> tuple[Array, Array, Array]:
        """Append a broad identity component (see ``background_weight``)."""
        if self.background_weight <= 0.0:
            return weights, means, covariances
        d = self.manifold.dim
        eye = np.eye(d)
        var = BACKGROUND_STD**2
        cov = np.block([[var * eye, var * eye], [var * eye, (var + self.reg_) * eye]])
        w = np.append(weights * (1.0 - self.background_weight), self.background_weight)
        return w, np.vstack([means, np.zeros(2 * d)]), np.concatenate([covariances, cov[None]])

    def _set_mixture(self, weights: Array, means: Array, covariances: Array) -> None:
        d = self.manifold.dim
        self.weights_, self.means_, self.covariances_ = weights, means, covariances
        self._forward = GMR.from_parameters(
            weights, means, covariances, range(d), range(d, 2 * d), self.gate_floor, self.gate_dof
        )
        self._backward = GMR.from_parameters(weights, means, covariances, range(d, 2 * d), range(d))
        zero = np.zeros(d)
        self._forward_offset = self._forward.predict(zero)
        self._backward_offset = self._backward.predict(zero)

    def _mixture_is_finite(self) -> bool:
        return bool(
            np.isfinite(self.weights_).all()
            and np.isfinite(self.means_).all()
            and np.isfinite(self.covariances_).all()
            and np.isfinite(self._forward_offset).all()
        )

    def _check_not_antipodal(self, ref: Array, named_points: list[tuple[str, Array]], centre: str) -> None:
        """Raise if a point is antipodal to ``ref`` on a sphere factor (the map there is undefined)."""
        for name, p in named_points:
            if bool(np.any(self.manifold.near_cut_locus(ref, p, ANTIPODE_MARGIN))):
                raise ValueError(f"{name} is antipodal to the {centre}; the logarithmic map is undefined there")

    def _check_fitted(self) -> None:
        if not hasattr(self, "_forward"):
            raise NotFittedError("this SDSRM model is not fitted yet; call fit(demos, dt) first")

    # -------------------------------------------------------------------------- chart
    @property
    def goal(self) -> Array:
        """The point the skill converges to; set it to switch goals (Section 5.3)."""
        self._check_fitted()
        return self._goal.copy()

    @goal.setter
    def goal(self, new_goal: ArrayLike) -> None:
        self._check_fitted()
        m = self.manifold
        # The same rotation, on the side the skill was learned (unit quaternions).
        g = m.canonical(self.goal_, m.projection(checked_point(m, new_goal, "goal")))
        if self.tangent_space == "goal":
            self._check_not_antipodal(self.goal_, [("the new goal", g)], "training goal")
        self._goal = g
        self._update_chart()

    def _update_chart(self) -> None:
        m = self.manifold
        if self.tangent_space == "goal":
            # Coordinates at the new goal, transported into the training goal's tangent space.
            self._to_model = m.transport_matrix(self._goal, self.goal_)
            self._from_model = np.linalg.inv(self._to_model)
        else:
            self._origin = m.identity()
            self._goal_coords = m.log_coords(self._origin, self._goal)

    def base_trajectory(self, a0: ArrayLike, n_samples: int, dt: float | None = None) -> Array:
        """The base system's path from ``a0``: ``a_l = exp(-k dt l) a0`` (eq. 13, its exact flow).

        Parameters
        ----------
        a0 : array, shape (dim,)
            Start in chart coordinates.
        n_samples : int
            Samples ``l = 0 .. n_samples - 1``.
        dt : float, optional
            Sampling time; default the demonstrations' ``dt_``.

        Returns
        -------
        array, shape (n_samples, dim)
            The base trajectories the map was fitted on, for ``a0`` a demonstration's start.
        """
        if not hasattr(self, "gain_"):  # set early in fit, which uses this method
            raise NotFittedError("this SDSRM model is not fitted yet; call fit(demos, dt) first")
        step = self.dt_ if dt is None else positive_number(dt, "dt")
        a0 = np.asarray(a0, dtype=float).reshape(1, -1)
        return a0 * np.exp(-self.gain_ * step * np.arange(whole_number(n_samples, "n_samples")))[:, None]

    def to_chart(self, x: ArrayLike) -> Array:
        """Chart coordinates (the learned map's space); ``(..., *point_shape)`` -> ``(..., dim)``."""
        x = np.asarray(x, dtype=float)
        m = self.manifold
        if self.tangent_space == "goal":
            # ndarray.dot: the same product as ``@``, with less overhead for one point
            return m.log_coords(self._goal, x).dot(self._to_model.T)
        return m.log_coords(self._origin, x) - self._goal_coords

    def from_chart(self, c: ArrayLike) -> Array:
        """Inverse of :meth:`to_chart`; ``(..., dim)`` -> ``(..., *point_shape)``."""
        c = np.asarray(c, dtype=float)
        m = self.manifold
        if self.tangent_space == "goal":
            return m.exp_coords(self._goal, c.dot(self._from_model.T))
        return m.exp_coords(self._origin, c + self._goal_coords)

    def _to_chart_checked(self, x: Array, what: str, index: int | None = None, bounded: str | None = None) -> Array:
        """:meth:`to_chart` that rejects points at the antipode of the goal (spheres) and, for
        states of a fitted model (``bounded``: the argument's name), points further than
        :data:`MAX_STATE_SCALES` data scales from it."""
        c = self.to_chart(x)
        if bounded is not None:
            self._check_bounded(c, bounded)
        m = self.manifold
        ref = self._goal if self.tangent_space == "goal" else self._origin
        bad = m.near_cut_locus(ref, x, ANTIPODE_MARGIN)
        if bad.any():
            bad = bad.reshape(-1)
            j = int(np.argmax(bad))
            x_j = x.reshape(-1, *m.point_shape)[j]
            angle = max(
                float(f.dist(r, p))
                for (f, r), (_, p) in zip(m.parts(ref), m.parts(x_j))
                if f.near_cut_locus(r, p, ANTIPODE_MARGIN)
            )
            where = f"{what} {index}, sample {j}" if index is not None else f"{what} {j}"
            centre = "goal" if self.tangent_space == "goal" else "base point of the fixed tangent space"
            raise ValueError(
                f"{where} is antipodal to the {centre} (angle {angle:.6f} rad); the logarithmic map is undefined there"
            )
        return c

    def checked_state(self, x: object, name: str = "x") -> Array:
        """A state as the model takes it: checked and taken as its representative nearest the goal.

        Every state that enters the model (a start, a measured point, the point of
        :meth:`velocity` or :meth:`step`) goes through this: real numbers of shape
        ``(*batch, *point_shape)``, finite, on the manifold
        (:func:`sdsrm.preprocess.checked_points`; ``ValueError`` naming ``name``), then
        :meth:`Manifold.canonical` at the goal (``-q`` for a unit quaternion ``q`` with
        ``q . goal < 0``: the same rotation, the short way to the goal).
        """
        return self.manifold.canonical(self._goal, checked_points(self.manifold, x, name))

    def _check_bounded(self, c: Array, what: str) -> None:
        limit = MAX_STATE_SCALES * self.scale_
        if c.ndim == 1:
            if math.hypot(*c.tolist()) <= limit:
                return
            dist = np.array([math.hypot(*c.tolist())])
        else:
            dist = np.sqrt(np.einsum("...i,...i->...", c, c)).reshape(-1)
            if np.all(dist <= limit):
                return
        j = int(np.argmax(~(dist <= limit)))
        where = what if c.ndim == 1 else f"{what}[{', '.join(map(str, np.unravel_index(j, c.shape[:-1])))}]"
        raise ValueError(
            f"{where} is {dist[j]:.3g} from the goal in the chart, more than {MAX_STATE_SCALES:g} times the "
            f"demonstrations' scale ({self.scale_:.3g}); the learned map is not defined numerically there"
        )

    # ----------------------------------------------------------------- the diffeomorphism
    def psi(self, a: ArrayLike) -> Array:
        """The learned diffeomorphism ``psi`` in chart coordinates; ``(..., dim)`` -> ``(..., dim)``."""
        self._check_fitted()
        a = np.asarray(a, dtype=float)
        return self.scale_ * (self._forward.predict(a / self.scale_) - self._forward_offset)

    def psi_with_jacobian(self, a: ArrayLike) -> tuple[Array, Array]:
        """``psi(a)`` and ``J_psi(a)``; shapes ``(..., dim)`` and ``(..., dim, dim)``."""
        self._check_fitted()
        y, jac = self._forward.predict_with_jacobian(np.asarray(a, dtype=float) / self.scale_)
        return self.scale_ * (y - self._forward_offset), jac

    def psi_inverse_gmr(self, b: ArrayLike) -> Array:
        """The swapped-GMR approximation of ``psi^-1`` (eq. 17); exact at 0."""
        self._check_fitted()
        b = np.asarray(b, dtype=float)
        return self.scale_ * (self._backward.predict(b / self.scale_) - self._backward_offset)

    def psi_inverse(
        self, b: ArrayLike, prior: ArrayLike | None = None, max_iter: int = 50, prior_weight: float | None = None
    ) -> tuple[Array, Array]:
        """The base state ``a`` for the point ``b`` and the residual ``b - psi(a)``.

        With ``inverse="newton"``, ``a`` minimises ``|psi(a) - b|^2 + mu |a - prior|^2`` in
        standardised units (``mu = inverse_prior``), by damped Gauss-Newton started from the
        prior and from the swapped-GMR guess, keeping the better. With ``mu = 0`` this is the
        exact inverse wherever ``psi`` is invertible (residual below ``1e-10`` of the data
        scale). A small ``mu`` keeps ``a`` near the prior where ``psi`` compresses (its
        Jacobian is nearly singular) instead of jumping along a flat direction; the residual
        carries the rest, so the reproduction still starts exactly at ``b``. With
        ``inverse="gmr"`` it is the swapped GMR of eq. 17 and its residual.

        Parameters
        ----------
        b : array, shape (..., dim)
        prior : array, shape (..., dim), optional
            Where ``a`` is expected: the current state when re-anchoring; default ``b`` itself
            (``psi`` is close to the identity at the demonstrations' starts, where ``a_1 = b_1``).
        prior_weight : float, optional
            ``mu``; default ``inverse_prior``. 0 asks for the exact inverse.

        Returns
        -------
        a, residual : array, shape (..., dim)
        """
        self._check_fitted()
        b = np.asarray(b, dtype=float)
        flat = b.reshape(-1, self.manifold.dim) / self.scale_
        pri = None if prior is None else np.asarray(prior, dtype=float).reshape(-1, self.manifold.dim) / self.scale_
        a, res, _ = self._inverse_std(flat, pri, max_iter, prior_weight)
        return (a * self.scale_).reshape(b.shape), (-res * self.scale_).reshape(b.shape)

    def _inverse_std(
        self, flat: Array, prior: Array | None, max_iter: int = 50, prior_weight: float | None = None
    ) -> tuple[Array, Array, Array]:
        """:meth:`psi_inverse` in standardised units, batched ``(B, d)``: ``a``, ``G(a) - target``
        (minus the residual) and the Jacobian at ``a``."""
        target = flat + self._forward_offset
        if self.inverse == "gmr":
            a = self._backward.predict(flat) - self._backward_offset
            y, jac = self._forward.predict_with_jacobian(a)
            return a, y - target, jac
        pri = flat if prior is None else prior
        mu = self.inverse_prior if prior_weight is None else float(prior_weight)
        a, res, jac = self._newton(target, pri, pri, max_iter, mu)
        if mu != 0.0:
            return a, res, jac
        # With a prior the objective is dominated near it; without, psi may have several
        # branches, so the swapped-GMR guess gets a second chance where no exact root was found.
        todo = np.flatnonzero(np.einsum("bi,bi->b", res, res) > INVERSE_TOL**2)
        if todo.size:
            guess_gmr = self._backward.predict(flat[todo]) - self._backward_offset
            a2, res2, jac2 = self._newton(target[todo], guess_gmr, pri[todo], max_iter, mu)
            better = np.einsum("bi,bi->b", res2, res2) < np.einsum("bi,bi->b", res[todo], res[todo])
            idx = todo[better]
            a[idx], res[idx], jac[idx] = a2[better], res2[better], jac2[better]
        return a, res, jac

    def _newton(self, target: Array, a0: Array, prior: Array, max_iter: int, mu: float) -> tuple[Array, Array, Array]:
        """Damped Gauss-Newton on ``|G(a) - target|^2 + mu |a - prior|^2``, batched ``(B, d)``.

        Returns ``a``, ``G(a) - target`` and ``J_G(a)``. Each point is solved on its own; the C
        kernel (:mod:`sdsrm.native`) runs the same iteration point by point."""
        fwd = self._forward
        fast = fwd.native_newton(target, a0, prior, max_iter, mu, INVERSE_TOL, STEP_TOL)
        if fast is not None:
            return fast
        a = a0.copy()
        y, jac = fwd.predict_with_jacobian(a)
        res = y - target
        cost = np.einsum("bi,bi->b", res, res) + mu * np.einsum("bi,bi->b", a - prior, a - prior)
        lam = np.full(a.shape[0], 1e-9)
        eye = np.eye(a.shape[1])
        # Keeps the normal equations solvable where J_psi is singular and mu = 0.
        lam_floor = 1e-12 * (1.0 + np.einsum("bij,bij->b", jac, jac))
        for _ in range(max_iter):
            active = np.flatnonzero((cost > INVERSE_TOL**2) & (lam < 1e8))
            if active.size == 0:
                break
            j = jac[active]
            jt = np.swapaxes(j, 1, 2)
            grad = (jt @ res[active][:, :, None])[:, :, 0] + mu * (a[active] - prior[active])
            lhs = jt @ j + (lam[active] + mu + lam_floor[active])[:, None, None] * eye
            step = -np.linalg.solve(lhs, grad[:, :, None])[:, :, 0]
            # Cap the step: a GMR is only trustworthy about one data scale away.
            norm = np.linalg.norm(step, axis=1, keepdims=True)
            step *= np.minimum(1.0, 1.0 / np.maximum(norm, 1e-300))
            a_new = a[active] + step
            y_new, jac_new = fwd.predict_with_jacobian(a_new)
            res_new = y_new - target[active]
            dev = a_new - prior[active]
            cost_new = np.einsum("bi,bi->b", res_new, res_new) + mu * np.einsum("bi,bi->b", dev, dev)
            ok = cost_new < cost[active]
            stalled = np.einsum("bi,bi->b", step, step) < STEP_TOL**2
            idx = active[ok]
            a[idx], jac[idx], res[idx], cost[idx] = a_new[ok], jac_new[ok], res_new[ok], cost_new[ok]
            lam[idx] = np.maximum(lam[idx] * 0.1, lam_floor[idx])
            lam[active[~ok]] = lam[active[~ok]] * 10.0 + 1e-6
            lam[active[stalled]] = np.inf  # converged to a minimum with a non-zero residual
        return a, res, jac

    # --------------------------------------------------------------------- reproduction
    def velocity(self, x: ArrayLike) -> Array:
        """The learned vector field (eq. 11) in chart coordinates, stateless.

        ``a = psi^-1(b)`` is the exact Newton inverse (whatever ``inverse_prior``), so this is
        eq. 11 wherever ``psi`` is invertible; elsewhere the residual term ``-k r`` is added.
        A reproduction (:meth:`rollout`, :meth:`start`) carries its state instead of solving
        for it at every point, which is faster and keeps the anchoring it started with.

        Parameters
        ----------
        x : array, shape (..., *point_shape)
            Finite points on the manifold (unit quaternions: either sign, see
            :meth:`checked_state`); ``ValueError`` naming ``x`` otherwise.

        Returns
        -------
        array, shape (..., dim)
            ``d b / dt`` in the coordinates of :meth:`to_chart`.
        """
        self._check_fitted()
        c = self._to_chart_checked(self.checked_state(x, "x"), what="point", bounded="x")
        a, res, jac = self._inverse_std(c.reshape(-1, self.manifold.dim) / self.scale_, None, prior_weight=0.0)
        # J a + r in chart units, with r = -scale * res
        v = -self.gain_ * self.scale_ * ((jac @ a[:, :, None])[:, :, 0] - res)
        return v.reshape(c.shape)

    def step(self, x: ArrayLike, dt: float | None = None) -> Array:
        """One step of the closed-loop DS from ``x`` (eqs. 11-13), stateless; shape as ``x``.

        Like :meth:`velocity` it solves ``a = psi^-1(b)`` exactly, then advances ``(a, r)`` by
        ``dt`` along the base flow.
        """
        self._check_fitted()
        dt = self._check_dt(dt)
        c = self._to_chart_checked(self.checked_state(x, "x"), what="point", bounded="x")
        a, r = self.psi_inverse(c, prior_weight=0.0)
        decay = np.exp(-self.gain_ * dt)
        return self.from_chart(self.psi(decay * a) + decay * r)

    def start(
        self,
        x0: ArrayLike,
        mode: Mode = "closed_loop",
        reanchor_tol: float | None = None,
        max_speed: float | None = None,
    ) -> Reproduction:
        """A stateful reproduction from ``x0`` (shape ``(*batch, *point_shape)``) for online use.

        ``reanchor_tol`` is the chart distance between a measured and the predicted point above
        which the state is re-read from the measurement; ``max_speed`` (chart units per second,
        closed loop only) limits how fast the point moves (see :class:`Reproduction`).
        """
        self._check_fitted()
        return Reproduction(self, x0, mode, reanchor_tol, max_speed)

    def rollout(self, x0: ArrayLike, n_steps: int, dt: float | None = None, mode: Mode = "closed_loop") -> Array:
        """Reproduce the skill from ``x0``.

        Parameters
        ----------
        x0 : array, shape (*batch, *point_shape)
            Start point(s); any leading batch axes are rolled out together, vectorised.
        n_steps : int
            Number of samples returned (including ``x0``).
        dt : float, optional
            Sampling time; default the training ``dt``. A smaller ``dt`` with proportionally
            more steps reproduces the same motion more finely.
        mode : {"closed_loop", "open_loop"}
            ``closed_loop`` (default): the state ``(a, r)`` of eq. 11 from ``x0`` (the exact inverse
            where it exists). ``open_loop``: the released scripts' form, ``a_0 = b_0`` and
            ``b_{l+1} = psi(a_l) + dt J_psi(a_l)(-k a_l)``.

        Returns
        -------
        array, shape (*batch, n_steps, *point_shape)
            Row 0 is ``x0`` (for unit quaternions its representative nearest the goal: ``-x0``
            where ``x0 . goal < 0``, the same rotation; the motion takes the short way round).
        """
        self._check_fitted()
        n_steps = whole_number(n_steps, "n_steps")
        rep = Reproduction(self, x0, mode)
        return rep.run(n_steps, self._check_dt(dt))

    def _check_dt(self, dt: object) -> float:
        return self.dt_ if dt is None else positive_number(dt, "dt")

    # --------------------------------------------------------------------- save / load
    def save(self, path: str | Path) -> None:
        """Save the fitted model to a portable ``.npz`` file (no pickle) at exactly ``path``.

        The file is written whole to a temporary file beside it and then moved into place
        (:func:`sdsrm.fileio.atomic_write_bytes`): a save that fails (no space, an I/O error)
        leaves a file that was at ``path`` unchanged. An unfitted model raises
        :class:`NotFittedError` before anything is written.
        """
        atomic_write_bytes(path, npz_bytes(self.to_arrays()))

    def to_arrays(self, prefix: str = "") -> dict[str, Array]:
        """Everything :meth:`from_arrays` needs, as plain arrays (keys prefixed by ``prefix``)."""
        self._check_fitted()
        config = {
            "format": "sdsrm-model",
            "version": FORMAT_VERSION,
            "manifold": self.manifold.to_spec(),
            "n_components": self.n_components,
            "gain": self.gain,
            "tangent_space": self.tangent_space,
            "inverse": self.inverse,
            "reg": self.reg,
            "max_iter": self.max_iter,
            "tol": self.tol,
            "seed": self.seed,
            "max_em_samples": self.max_em_samples,
            "inverse_prior": self.inverse_prior,
            "identity_reg": self.identity_reg,
            "background_weight": self.background_weight,
            "gate_floor": self.gate_floor,
            "gate_dof": self.gate_dof,
            "gain_": self.gain_,
            "dt_": self.dt_,
            "scale_": self.scale_,
            "reg_": self.reg_,
            "max_demo_speed_": self.max_demo_speed_,
        }
        arrays = {
            "config": np.array(json.dumps(config)),
            "goal_train": self.goal_,
            "goal": self._goal,
            "weights": self.weights_,
            "means": self.means_,
            "covariances": self.covariances_,
        }
        return {prefix + k: v for k, v in arrays.items()}

    @classmethod
    def load(cls, path: str | Path) -> SDSRM:
        """Load a model written by :meth:`save`.

        Raises
        ------
        ModelFileError
            A file that is not a valid model file, naming the file and the problem: not an
            ``.npz`` archive, truncated, arrays missing, of the wrong shape, not finite or out
            of range (a gain <= 0, covariances not SPD, weights not summing to 1, ...), an
            unknown format version or manifold. Nothing in the file is unpickled.
        OSError
            The file does not exist or cannot be read.
        """
        return cls.from_arrays(read_npz(path), source=str(path))

    @classmethod
    def from_arrays(cls, data: dict[str, Array], source: str = "arrays", prefix: str = "") -> SDSRM:
        """Rebuild a model from the arrays of :meth:`save` (keys optionally prefixed), checking
        everything; :class:`ModelFileError` naming ``source`` and the problem (see :meth:`load`)."""
        with model_file_errors(source):
            return cls._from_arrays(data, prefix)

    @classmethod
    def _from_arrays(cls, data: dict[str, Array], prefix: str) -> SDSRM:
        config = _config_entry(
            data, prefix + "config", "sdsrm-model", "an sdsrm model", FORMAT_VERSION, MODEL_MIGRATIONS
        )
        spec = config.get("manifold")
        try:
            manifold = Manifold.from_spec(spec)
        except ValueError as exc:
            raise ValueError(f"bad manifold in '{prefix}config': {exc}") from None
        model = cls(
            manifold,
            _field(config, "n_components"),
            gain=_field(config, "gain"),
            tangent_space=_field(config, "tangent_space"),
            inverse=_field(config, "inverse"),
            reg=_field(config, "reg"),
            max_iter=_field(config, "max_iter"),
            tol=_field(config, "tol"),
            seed=_field(config, "seed"),
            max_em_samples=_field(config, "max_em_samples"),
            inverse_prior=_field(config, "inverse_prior"),
            identity_reg=_field(config, "identity_reg"),
            background_weight=_field(config, "background_weight"),
            gate_floor=_field(config, "gate_floor"),
            gate_dof=config.get("gate_dof"),  # absent in older files: Gaussian gates
        )
        model.gain_ = positive_number(_field(config, "gain_"), "gain_")
        model.dt_ = positive_number(_field(config, "dt_"), "dt_")
        model.scale_ = positive_number(_field(config, "scale_"), "scale_")
        model.reg_ = real_number(_field(config, "reg_"), "reg_", lower=0.0)
        speed = config.get("max_demo_speed_")  # absent in older files: no limit known
        model.max_demo_speed_ = None if speed is None else real_number(speed, "max_demo_speed_", lower=0.0)
        d = manifold.dim
        n_mix = model.n_components + (1 if model.background_weight > 0.0 else 0)
        if n_mix > MAX_FILE_COMPONENTS:
            raise ValueError(f"n_components={model.n_components} is more than {MAX_FILE_COMPONENTS}")
        weights = _array_entry(data, prefix + "weights", (n_mix,))
        means = _array_entry(data, prefix + "means", (n_mix, 2 * d))
        covariances = _array_entry(data, prefix + "covariances", (n_mix, 2 * d, 2 * d))
        if not np.all(weights > 0.0) or abs(float(np.sum(weights)) - 1.0) > 1e-6:
            raise ValueError(f"'{prefix}weights' must be positive and sum to 1, got {weights}")
        asym = np.max(np.abs(covariances - np.swapaxes(covariances, 1, 2)), axis=(1, 2))
        size = np.max(np.abs(covariances), axis=(1, 2))
        min_eig = np.linalg.eigvalsh(0.5 * (covariances + np.swapaxes(covariances, 1, 2)))[:, 0]
        bad = (asym > 1e-9 * size) | ~(min_eig > 1e-14 * size)
        if np.any(bad):
            k = int(np.argmax(bad))
            raise ValueError(
                f"'{prefix}covariances' [{k}] is not symmetric positive definite "
                f"(asymmetry {asym[k]:.3g}, smallest eigenvalue {min_eig[k]:.3g})"
            )
        model.goal_ = _point_entry(data, prefix + "goal_train", manifold)
        goal = _point_entry(data, prefix + "goal", manifold)
        if model.tangent_space == "goal":
            model._check_not_antipodal(model.goal_, [(f"'{prefix}goal'", goal)], f"'{prefix}goal_train'")
        model._set_mixture(weights, means, covariances)
        model._goal = manifold.canonical(model.goal_, goal)
        model._update_chart()
        chart = model._to_model if model.tangent_space == "goal" else model._goal_coords
        finite = model._mixture_is_finite() and np.isfinite(model._backward_offset).all() and np.isfinite(chart).all()
        if not finite:
            raise ValueError("the mixture or the goal does not give a finite map")
        return model

    def __repr__(self) -> str:
        return (
            f"SDSRM({self.manifold!r}, n_components={self.n_components}, tangent_space="
            f"{self.tangent_space!r}, inverse={self.inverse!r})"
        )


def _describe(exc: BaseException) -> str:
    """An exception as a message for a file error (a missing key names the entry)."""
    if isinstance(exc, KeyError):
        return f"entry {exc.args[0]!r} is missing"
    return str(exc)


def _config_entry(
    data: dict[str, Array], key: str, kind: str, what: str, current: int, migrations: dict[int, Migration]
) -> dict[str, Any]:
    """The JSON object stored as text under ``key``, checked to be of format ``kind`` and brought
    up to version ``current`` through ``migrations`` (:func:`sdsrm.fileio.migrated`)."""
    if key not in data:
        raise ValueError(f"not {what} file (no '{key}' entry)")
    raw = data[key]
    if raw.dtype.kind != "U" or raw.shape != ():
        raise ValueError(f"'{key}' must be one text entry, got {raw.dtype} of shape {raw.shape}")
    try:
        config = json.loads(str(raw))
    except ValueError as exc:  # json.JSONDecodeError is a ValueError
        raise ValueError(f"'{key}' is not valid JSON ({exc})") from None
    if not isinstance(config, dict) or config.get("format") != kind:
        raise ValueError(f"not {what} file ('{key}' does not say format {kind!r})")
    return migrated(config, migrations, current, source=f"'{key}'")


def _field(config: dict[str, Any], key: str) -> Any:
    """The JSON value ``config[key]`` (of any JSON type: the code that receives it checks it)."""
    if key not in config:
        raise ValueError(f"the config has no {key!r} field")
    return config[key]


def _array_entry(data: dict[str, Array], key: str, shape: tuple[int, ...]) -> Array:
    """The finite real array ``data[key]`` of exactly ``shape``, as float."""
    if key not in data:
        raise ValueError(f"entry '{key}' is missing")
    raw = data[key]
    if raw.dtype.kind not in "iuf":
        raise ValueError(f"'{key}' has dtype {raw.dtype}; expected real numbers")
    if raw.shape != shape:
        raise ValueError(f"'{key}' has shape {raw.shape}; expected {shape}")
    arr = raw.astype(float)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"'{key}' contains NaN or inf")
    return arr


def _point_entry(data: dict[str, Array], key: str, manifold: Manifold) -> Array:
    """A point of ``manifold`` stored under ``key``, finite and on the manifold."""
    arr = _array_entry(data, key, manifold.point_shape)
    viol = float(manifold.violation(arr))
    if not viol <= manifold.default_atol:
        raise ValueError(f"'{key}' is not on {manifold!r} (deviation {viol:.3g})")
    return arr


class Reproduction:
    """A stateful, batched reproduction of a fitted :class:`SDSRM` (see the module docstring).

    Parameters
    ----------
    model : SDSRM
    x0 : array, shape (*batch, *point_shape)
    mode : {"closed_loop", "open_loop"}
    reanchor_tol : float, optional
        See :meth:`step`.
    max_speed : float, optional
        A speed limit (chart units per second; closed loop only). Far from every demonstration
        the GMR map can be steep, and ``psi(a(t))`` can then move much faster than anything
        demonstrated. With a limit, a step that would move the point further than
        ``max_speed * dt`` moves it that far towards where it would go, and the residual ``r``
        takes up the rest, as after a push: it decays at the base rate, so the motion still
        converges to the goal (``a`` is untouched; once ``psi(a)`` changes slowly, the cap can
        only slow the decay of ``r`` down to ``max_speed``). Where the limit does not act, the
        motion is exactly the unlimited one.
        The reported velocity is capped at ``max_speed`` too.

    Attributes
    ----------
    point : array, shape (*batch, *point_shape)
        The current point.
    velocity : array, shape (*batch, dim)
        ``d b / dt`` at the current point, in chart coordinates.
    """

    def __init__(
        self,
        model: SDSRM,
        x0: ArrayLike,
        mode: Mode = "closed_loop",
        reanchor_tol: float | None = None,
        max_speed: float | None = None,
    ) -> None:
        if mode not in ("closed_loop", "open_loop"):
            raise ValueError(f"mode must be 'closed_loop' or 'open_loop', got {mode!r}")
        if max_speed is not None:
            max_speed = positive_number(max_speed, "max_speed")
            if mode != "closed_loop":
                raise ValueError("max_speed needs mode='closed_loop' (the residual takes up what the limit holds back)")
        m = model.manifold
        x0 = model.checked_state(x0, "x0")
        self.model = model
        self.mode: Mode = mode
        self.max_speed = None if max_speed is None else float(max_speed)
        self.batch_shape = x0.shape[: x0.ndim - len(m.point_shape)]
        self.reanchor_tol = (
            1e-9 * model.scale_ if reanchor_tol is None else real_number(reanchor_tol, "reanchor_tol", lower=0.0)
        )
        c0 = model._to_chart_checked(m.projection(x0), what="start", bounded="x0").reshape(-1, m.dim)
        if mode == "closed_loop":
            a_std, res, jac = model._inverse_std(c0 / model.scale_, None)
            self.a, self.r = a_std * model.scale_, -res * model.scale_
        else:
            self.a, self.r = c0.copy(), np.zeros_like(c0)
            _, jac = model.psi_with_jacobian(self.a)
        self.c = c0
        self.point = x0.copy()
        self.velocity = self._velocity(jac)

    def _velocity(self, jac: Array) -> Array:
        v = -self.model.gain_ * (np.einsum("bij,bj->bi", jac, self.a) + self.r)
        if self.max_speed is not None:
            v, _ = _cap_norm(v, self.max_speed)
        return v.reshape(*self.batch_shape, self.model.manifold.dim)

    def step(self, dt: float | None = None, measured: ArrayLike | None = None) -> Array:
        """Advance one sample.

        Parameters
        ----------
        dt : float, optional
            Default the model's training ``dt``.
        measured : array, shape (*batch, *point_shape), optional
            The actually measured point (closed loop). Where it differs from the current point by
            more than ``reanchor_tol`` (chart distance; default ``1e-9`` of the data scale), the state is
            re-anchored on it first. Finite points on the manifold, of the batch's shape (unit
            quaternions: either sign); ``ValueError`` naming ``measured`` otherwise.

        Returns
        -------
        array, shape (*batch, *point_shape)
            The next point.
        """
        model = self.model
        dt = model._check_dt(dt)
        if measured is not None:
            meas = model.checked_state(measured, "measured")
            if meas.shape != self.point.shape:
                raise ValueError(
                    f"measured has shape {meas.shape}; the reproduction's points have shape {self.point.shape}"
                )
            if self.mode == "closed_loop":
                self._reanchor(meas)
        decay = np.exp(-model.gain_ * dt)
        if self.mode == "closed_loop":
            self.a = decay * self.a
            self.r = decay * self.r
            y, jac = model.psi_with_jacobian(self.a)
            c_new = y + self.r
            if self.max_speed is not None:
                move, over = _cap_norm(c_new - self.c, self.max_speed * dt)
                if np.any(over):  # elsewhere the step stays exactly the unlimited one
                    c_new = np.where(over, self.c + move, c_new)
                    self.r = np.where(over, c_new - y, self.r)
            self.c = c_new
        else:
            y, jac = model.psi_with_jacobian(self.a)
            self.c = y + dt * np.einsum("bij,bj->bi", jac, -model.gain_ * self.a)
            self.a = decay * self.a
            _, jac = model.psi_with_jacobian(self.a)
        self.velocity = self._velocity(jac)
        self.point = model.from_chart(self.c).reshape(*self.batch_shape, *model.manifold.point_shape)
        return self.point

    def _reanchor(self, measured: Array) -> None:
        model = self.model
        c_meas = model._to_chart_checked(
            model.manifold.projection(measured), what="measured point", bounded="measured"
        ).reshape(-1, model.manifold.dim)
        moved = np.linalg.norm(c_meas - self.c, axis=1) > self.reanchor_tol
        if not np.any(moved):
            return
        a_new, r_new = model.psi_inverse(c_meas[moved], prior=self.a[moved])
        self.a[moved], self.r[moved], self.c[moved] = a_new, r_new, c_meas[moved]

    def run(self, n_steps: int, dt: float) -> Array:
        """``n_steps`` samples from the current state (row 0 the current point), vectorised.

        The base state is known in closed form, ``a_l = exp(-k dt l) a_0``, so every sample is
        computed in one batched evaluation of ``psi``; the result equals ``n_steps - 1`` calls of
        :meth:`step` (tested). With ``max_speed`` it is those calls. It does not advance this
        object's state.
        """
        model = self.model
        m = model.manifold
        if self.max_speed is not None:
            # The limit depends on the path so far: step a copy of the state.
            clone = copy.copy(self)
            rows = [self.point] + [clone.step(dt) for _ in range(n_steps - 1)]
            out = np.stack(rows, axis=len(self.batch_shape))
            return out
        decay = np.exp(-model.gain_ * dt * np.arange(1, n_steps))[:, None, None]  # (n-1, 1, 1)
        if n_steps > 1:
            if self.mode == "closed_loop":
                c = model.psi(decay * self.a[None]) + decay * self.r[None]
            else:
                a_prev = np.concatenate([self.a[None], decay[:-1] * self.a[None]])
                y, jac = model.psi_with_jacobian(a_prev)
                c = y + dt * np.einsum("nbij,nbj->nbi", jac, -model.gain_ * a_prev)
            pts = model.from_chart(c)  # (n-1, B, *ps)
            out = np.concatenate([self.point.reshape(1, -1, *m.point_shape), pts])
        else:
            out = self.point.reshape(1, -1, *m.point_shape)
        out = np.moveaxis(out, 0, 1)  # (B, n, *ps)
        return out.reshape(*self.batch_shape, n_steps, *m.point_shape)
