"""Goal switching on SPD matrices: the learned profile moves with its goal.

A stiffness-like SPD(2) skill is learned towards ``G``; setting ``model.goal`` to ``G'``
transports the learned dynamics to the new goal's tangent space (Section 5.3 as reconstructed in
the docs): the rollout converges to ``G'`` and every sample stays positive definite.
"""

import numpy as np

from sdsrm import SDSRM
from sdsrm.manifolds import SPD

m = SPD(2)
goal = np.diag([3.0, 1.0])
s = np.linspace(0, 1, 120)[:, None]
demos = [
    m.exp_coords(
        goal, (1 - s) ** 2 * np.array([1.0, -0.5, 0.4]) * k + 0.2 * np.sin(np.pi * s) * np.array([0.0, 1.0, 0.0])
    )
    for k in (0.8, 1.0, 1.2)
]
model = SDSRM(m, n_components=8).fit(demos, dt=0.02)

model.goal = np.array([[2.0, 0.5], [0.5, 1.5]])
path = model.rollout(demos[1][0], n_steps=800)
print(f"distance to the new goal at the end: {m.dist(model.goal, path[-1]):.2e}")
print(f"smallest eigenvalue along the path: {np.linalg.eigvalsh(path)[:, 0].min():.3f} (> 0)")
