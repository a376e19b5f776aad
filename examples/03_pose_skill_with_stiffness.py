"""A full-pose skill with variable stiffness, as the robot uses it.

Position, orientation and stiffness (eqs. 22-24) are learned from three stacking demonstrations
recorded on the simulated Panda; the online generator gives, step by step, the desired pose,
velocity and stiffness for an impedance controller, and converges to a switched goal.
"""

import numpy as np

from app.experiments.stacking import make_stacking_demos
from sdsrm.skill import PoseSkill

positions, orientations, dt = make_stacking_demos()
skill = PoseSkill(n_components=10).fit(positions, orientations, dt)
r = skill.fit_report
print(
    f"trained in {r['train_time_s'] * 1e3:.0f} ms; RMSE {r['rmse_position_m'] * 1e3:.1f} mm, "
    f"{np.degrees(r['rmse_orientation_rad']):.2f} deg"
)

rep = skill.start(positions[0][0], orientations[0][0])
first = rep.current
for _ in range(600):
    last = rep.step()
print(
    f"stiffness eigenvalues at the start {np.round(np.linalg.eigvalsh(first.K_p))} N/m, "
    f"at the goal {np.round(np.linalg.eigvalsh(last.K_p))} N/m"
)

skill.goal_position = [0.385, 0.143, 0.172]  # the moved rack
path = skill.rollout(positions[0][0], orientations[0][0], 600)
print(f"switched goal: final position error {np.linalg.norm(path[-1].p - skill.goal_position) * 1e3:.3f} mm")
