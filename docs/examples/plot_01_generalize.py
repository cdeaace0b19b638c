"""
One demonstration, a new goal
=============================

Fit an :class:`~edmps_drake.dmp.EDMP` to one demonstration (position, rotation angle θ and rotation axis v on
S²) and generalize it to a goal pose 10 cm and 30° away from the demonstrated one. The generalization reaches
its goal at τ, carries a :class:`~edmps_drake.dmp.GeneralizationQuality`, and is scored with the paper's
indicators (:func:`edmps_drake.metrics.evaluate`).
"""

import matplotlib.pyplot as plt
import numpy as np

from edmps_drake.dmp import EDMP
from edmps_drake.math import quaternion as quat
from edmps_drake.metrics import evaluate, format_tables
from edmps_drake.reference import reference_demonstration

demo = reference_demonstration()  # a built-in 2 s reach: t (M,), position (M, 3) m, quaternion (M, 4) [w, x, y, z]
model = EDMP(n_basis=25, alpha_p=25.0, alpha_theta=5.0, alpha_v=5.0).fit(demo)

# %%
# A new goal: moved 10 cm and turned 30° about a tilted axis.
p_goal, q_goal = demo.goal_pose
new_goal = (
    p_goal + np.array([0.06, -0.05, 0.06]),
    quat.multiply(quat.from_angle_axis(np.radians(30.0), np.array([0.0, 0.6, 0.8])), q_goal),
)
out = model.generalize(goal_pose=new_goal)
print(
    f"end position error {1e3 * np.linalg.norm(out.position[-1] - new_goal[0]):.2g} mm, "
    f"end rotation error {np.degrees(quat.angular_distance(out.quaternion[-1], new_goal[1])):.2g}°"
)
print(f"envelope ratio {out.quality.envelope_ratio:.2f} (above {model.envelope_factor:g} warns by name)")

# %%
# The paper's indicators of the new movement, against the demonstration.
print(format_tables({"new goal": evaluate(demo, out, goal_pose=new_goal)}))

# %%
# Position, the rotation angle θ and the rotation axis v on the sphere.
fig = plt.figure(figsize=(11, 3.8))
ax = fig.add_subplot(1, 3, 1, projection="3d")
ax.plot(*demo.position.T, "k", lw=2.5, label="demonstration")
ax.plot(*out.position.T, "C1", lw=1.5, label="new goal")
ax.scatter(*new_goal[0], c="C1", s=20)
ax.set_title("position (m)")
ax.legend(fontsize=8)
ax2 = fig.add_subplot(1, 3, 2)
ax2.plot(demo.t, np.degrees(demo.angle), "k", lw=2.5)
ax2.plot(out.t, np.degrees(out.angle), "C1", lw=1.5)
ax2.set_xlabel("t (s)")
ax2.set_title("rotation angle θ (deg)")
ax3 = fig.add_subplot(1, 3, 3, projection="3d")
u, w = np.mgrid[0 : 2 * np.pi : 24j, 0 : np.pi : 12j]
ax3.plot_wireframe(np.cos(u) * np.sin(w), np.sin(u) * np.sin(w), np.cos(w), color="0.85", lw=0.4)
ax3.plot(*demo.axis.T, "k", lw=2.5)
ax3.plot(*out.axis.T, "C1", lw=1.5)
ax3.set_title("rotation axis v on S²")
fig.tight_layout()
plt.show()
