"""Euclideanizing flows (E-FLOW; Rana et al. 2020), written from the method's description.

A learned invertible map ``psi`` (a stack of affine coupling layers) takes the data to a space
where the DS is linear, ``dy/dt = -k y``. Pulled back, the DS is the natural-gradient flow of
the potential ``|psi(x)|^2 / 2`` under the metric ``J^T J``:

``dx/dt = -k J_psi(x)^-1 psi(x)``,

so that ``d psi(x)/dt = J dx/dt = -k psi(x)``: every start converges to ``psi^-1(0)``. Here
``psi(x) = f(x) - f(0)`` with ``f`` the coupling stack, so the goal (the origin) is the fixed
point. ``psi`` is trained by matching the demonstrated velocities, mean ``|dx/dt - v_demo|^2``,
with Adam; the flow is then evaluated exactly, ``x(t) = psi^-1(exp(-k t) psi(x_0))``.

Coupling layer (RealNVP style, on a fixed binary mask ``m``):
``y = m x + (1 - m) (x exp(s(m x)) + t(m x))``, with ``s = scale_limit * tanh(.)`` and ``s``, ``t``
linear in random Fourier features ``cos(W (m x) + b)`` (fixed ``W``, ``b``; Rana et al. use such
features), so the inverse is explicit: ``x = m y + (1 - m) (y - t(m y)) exp(-s(m y))``.

PyTorch is imported only here (the ``eflow`` extra); nothing else in :mod:`sdsrm` needs it.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from typing import Any, TextIO

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


@dataclass(frozen=True)
class FlowConfig:
    """Size and training of the flow.

    Attributes
    ----------
    n_layers : int
        Coupling layers (their masks cycle through every non-trivial split of the coordinates).
    n_features : int
        Random Fourier features per layer.
    length_scale : float
        Length scale of the features (units: the data divided by their largest norm).
    scale_limit : float
        Bound of each layer's log-scale ``|s|``.
    n_iter : int
        Adam iterations (full batch).
    learning_rate : float
    """

    n_layers: int = 8
    n_features: int = 100
    length_scale: float = 0.45
    scale_limit: float = 2.0
    n_iter: int = 1000
    learning_rate: float = 5e-3


def _masks(dim: int, n_layers: int) -> list[Array]:
    """Binary masks for the coupling layers: each coordinate is updated by some layer."""
    if dim == 1:
        raise ValueError("a coupling flow needs at least 2 dimensions")
    splits = [np.array([(i >> b) & 1 for b in range(dim)], dtype=float) for i in range(1, 2**dim - 1)]
    return [splits[j % len(splits)] for j in range(n_layers)]


def build_flow(dim: int, config: FlowConfig, seed: int) -> Any:
    """A ``torch.nn.Module`` with ``forward(x)`` and ``inverse(y)`` on ``(B, dim)`` tensors."""
    import torch
    from torch import nn

    gen = torch.Generator().manual_seed(int(seed))

    class Coupling(nn.Module):
        def __init__(self, mask: Array) -> None:
            super().__init__()
            self.register_buffer("mask", torch.tensor(mask, dtype=torch.float64))
            self.register_buffer(
                "freq", torch.randn(dim, config.n_features, generator=gen, dtype=torch.float64) / config.length_scale
            )
            self.register_buffer("phase", 2 * np.pi * torch.rand(config.n_features, generator=gen, dtype=torch.float64))
            # Zero outputs: every layer starts as the identity.
            self.scale = nn.Linear(config.n_features, dim, dtype=torch.float64)
            self.shift = nn.Linear(config.n_features, dim, dtype=torch.float64)
            for lin in (self.scale, self.shift):
                nn.init.zeros_(lin.weight)
                nn.init.zeros_(lin.bias)

        def _st(self, fixed: Any) -> tuple[Any, Any]:
            feat = torch.cos(fixed @ self.freq + self.phase) / np.sqrt(config.n_features)
            free = 1.0 - self.mask
            return config.scale_limit * torch.tanh(self.scale(feat)) * free, self.shift(feat) * free

        def forward(self, x: Any) -> Any:
            fixed = x * self.mask
            s, t = self._st(fixed)
            return fixed + (1.0 - self.mask) * (x * torch.exp(s) + t)

        def inverse(self, y: Any) -> Any:
            fixed = y * self.mask
            s, t = self._st(fixed)
            return fixed + (1.0 - self.mask) * ((y - t) * torch.exp(-s))

    class Flow(nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.layers = nn.ModuleList([Coupling(m) for m in _masks(dim, config.n_layers)])

        def raw(self, x: Any) -> Any:
            for layer in self.layers:
                x = layer(x)
            return x

        def forward(self, x: Any) -> Any:
            """``psi(x) = f(x) - f(0)``: the origin stays fixed."""
            return self.raw(x) - self.raw(torch.zeros(1, dim, dtype=x.dtype))

        def inverse(self, y: Any) -> Any:
            x = y + self.raw(torch.zeros(1, dim, dtype=y.dtype))
            for layer in reversed(self.layers):
                x = layer.inverse(x)
            return x

    return Flow()


def flow_velocity(flow: Any, x: Any, gain: float) -> Any:
    """``-k J_psi(x)^-1 psi(x)`` for a batch ``(B, dim)`` of tensors (differentiable)."""
    import torch
    from torch.func import jacrev, vmap

    def single(p: Any) -> Any:
        return flow(p[None])[0]

    jac = vmap(jacrev(single))(x)  # (B, dim, dim)
    return -gain * torch.linalg.solve(jac, flow(x)[..., None])[..., 0]


def train_flow(
    positions: Array,
    velocities: Array,
    gain: float,
    config: FlowConfig,
    *,
    seed: int = 0,
    progress: bool = False,
    stream: TextIO | None = None,
    label: str = "E-FLOW",
) -> tuple[Any, list[float]]:
    """Fit the flow to demonstrated positions and velocities by velocity matching.

    Parameters
    ----------
    positions, velocities : array, shape (N, dim)
        Samples of the demonstrations (already scaled to unit size) and their velocities.
    gain : float
        ``k`` of the latent DS ``dy/dt = -k y``.
    config : FlowConfig
    seed : int
    progress : bool
        Report the iteration and the loss on ``stream`` (stderr) about every 10 % of the run.

    Returns
    -------
    flow : torch.nn.Module
    losses : list of float
        The loss at each iteration.
    """
    import torch

    torch.manual_seed(int(seed))
    x = torch.tensor(positions, dtype=torch.float64)
    v = torch.tensor(velocities, dtype=torch.float64)
    flow = build_flow(x.shape[1], config, seed)
    opt = torch.optim.Adam(flow.parameters(), lr=config.learning_rate)
    out = stream if stream is not None else sys.stderr
    losses: list[float] = []
    t0 = time.perf_counter()
    every = max(1, config.n_iter // 10)
    for it in range(config.n_iter):
        opt.zero_grad()
        loss = torch.mean(torch.sum((flow_velocity(flow, x, gain) - v) ** 2, dim=1))
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
        if progress and ((it + 1) % every == 0 or it + 1 == config.n_iter):
            out.write(
                f"{label}: iteration {it + 1}/{config.n_iter}, loss {losses[-1]:.4g}, "
                f"{time.perf_counter() - t0:.1f} s\n"
            )
            out.flush()
    return flow, losses


def flow_rollout(flow: Any, x0: Array, n_steps: int, dt: float, gain: float) -> Array:
    """The exact flow ``psi^-1(exp(-k t) psi(x_0))`` at ``t = 0, dt, ...``; ``(B, dim) -> (B, n, dim)``."""
    import torch

    with torch.no_grad():
        x = torch.tensor(np.asarray(x0, dtype=float), dtype=torch.float64)
        y0 = flow(x)  # (B, dim)
        decay = torch.exp(-gain * dt * torch.arange(int(n_steps), dtype=torch.float64))  # (n,)
        ys = decay[None, :, None] * y0[:, None, :]
        xs = flow.inverse(ys.reshape(-1, x.shape[1])).reshape(ys.shape)
    return xs.numpy()
