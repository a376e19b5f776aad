"""Learn an orientation skill on unit quaternions and reproduce it from new starts.

Fits SDS-RM to four curved orientation demonstrations (quaternions w first), reproduces each from
its start, and rolls out 50 random starts up to 150 degrees away: all converge to the goal and
stay unit norm.
"""

import numpy as np

from sdsrm import SDSRM
from sdsrm.example import demo_orientations
from sdsrm.manifolds import UnitQuaternion

m = UnitQuaternion()
demos = demo_orientations()  # 4 arrays of shape (101, 4)
model = SDSRM(m, n_components=10).fit(demos, dt=0.03)

paths = model.rollout(np.stack([d[0] for d in demos]), n_steps=101)  # (4, 101, 4)
g = model.goal
rmse = np.sqrt(np.mean(np.sum((m.log_coords(g, paths) - m.log_coords(g, np.stack(demos))) ** 2, axis=-1)))
print(f"reproduction RMSE in the goal tangent space: {rmse:.4f} (half-angle rad)")

rng = np.random.default_rng(0)
c = rng.normal(size=(50, 3))
c *= rng.uniform(0.1, np.radians(150) / 2, size=(50, 1)) / np.linalg.norm(c, axis=1, keepdims=True)
far = model.rollout(m.exp_coords(g, c), n_steps=1500)
angle = 2 * m.dist(g[None], far[:, -1])
print(
    f"50 random starts: largest final angle to the goal {np.degrees(angle.max()):.2e} deg, "
    f"unit-norm deviation {np.abs(np.linalg.norm(far, axis=-1) - 1).max():.1e}"
)
