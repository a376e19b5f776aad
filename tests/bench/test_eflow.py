"""E-FLOW (optional, PyTorch): a tiny flow on one motion; skipped where torch is missing."""

from __future__ import annotations

import io

import numpy as np
import pytest

from sdsrm.bench.methods import METHODS, make_method
from sdsrm.bench.rlasa import applicable_methods
from sdsrm.datasets import riemannian_lasa

TINY = dict(n_iter=8, n_layers=3, n_features=16)


def test_eflow_runs_only_on_request() -> None:
    assert METHODS["E-FLOW"].on_request
    assert "E-FLOW" not in applicable_methods("uq", None)[0]
    run, notes = applicable_methods("uq", ["E-FLOW"])
    assert run == ["E-FLOW"] or any("needs PyTorch" in n for n in notes)


def test_tiny_eflow_on_one_motion() -> None:
    torch = pytest.importorskip("torch")
    from sdsrm.bench.eflow import flow_velocity, train_flow

    data = riemannian_lasa("Angle", "uq")
    m = data.manifold
    method = make_method("E-FLOW", m, progress=False, **TINY).fit(data.demos, data.dt)
    assert len(method.losses_) == TINY["n_iter"] and method.losses_[-1] < method.losses_[0]
    flow = method.flow_
    x = torch.tensor(np.random.default_rng(0).normal(size=(50, 3)), dtype=torch.float64)
    with torch.no_grad():
        np.testing.assert_allclose(flow.inverse(flow(x)).numpy(), x.numpy(), atol=1e-10)
        np.testing.assert_allclose(flow(torch.zeros(1, 3, dtype=torch.float64)).numpy(), 0.0, atol=1e-14)
    starts = np.stack([d[0] for d in data.demos])
    y = method.reproduce_many(starts, 5 * data.n_samples, data.dt)
    assert y.shape == (4, 5 * data.n_samples, 4) and np.all(m.belongs(y))
    np.testing.assert_allclose(y[:, 0], starts, atol=1e-12)
    c = m.log_coords(data.goal, y)
    assert np.all(np.linalg.norm(c[:, -1], axis=1) < 1e-3 * np.linalg.norm(c[:, 0], axis=1))
    # The rollout is the flow of the learned field: its first step agrees with -k J^-1 psi.
    h = 1e-4
    z0 = m.log_coords(data.goal, starts) / method.scale_
    step = m.log_coords(data.goal, method.reproduce_many(starts, 2, h)[:, 1]) / method.scale_
    v = flow_velocity(flow, torch.tensor(z0, dtype=torch.float64), method.gain_).detach().numpy()
    np.testing.assert_allclose((step - z0) / h, v, rtol=1e-2, atol=1e-3 * np.abs(v).max())
    # Progress goes to the stream it is given.
    out = io.StringIO()
    train_flow(z0, np.zeros_like(z0), method.gain_, method.config, progress=True, stream=out)
    assert f"iteration {TINY['n_iter']}/{TINY['n_iter']}" in out.getvalue()
