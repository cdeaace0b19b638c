"""
The satisfactory region of goal axes
====================================

Which goal orientations can one demonstration be generalized to? Like the paper's Fig. 5, keep the demonstrated
goal position and rotation angle θ_g, vary the goal's rotation axis v_g over the sphere, generalize to all of
them at once (:meth:`EDMP.generalize_batch <edmps_drake.dmp.EDMP.generalize_batch>`, no loop per goal), score
them with :func:`~edmps_drake.metrics.evaluate_batch`, and colour each goal axis by the paper's criteria
(AAE ≤ 5°, PCCr ≥ 0.8). ``edmps-drake experiments`` draws this map on 10,000 goals for every model; 1,500 here.
"""

import matplotlib.pyplot as plt
import numpy as np

from edmps_drake.dmp import EDMP
from edmps_drake.experiments.region import PAPER_CRITERIA, fibonacci_sphere
from edmps_drake.math import quaternion as quat
from edmps_drake.metrics import evaluate_batch
from edmps_drake.reference import reference_demonstration

demo = reference_demonstration()
model = EDMP().fit(demo)
frame = model.reference_quaternion_  # θ and v are learned relative to this orientation
theta, axis = quat.to_angle_axis(quat.multiply(quat.conjugate(frame), demo.quaternion))
theta_g, start_axis, goal_axis = float(theta[-1]), axis[0], axis[-1]

# %%
# 1,500 goal axes, nearly uniform on the sphere; θ_g and the goal position as demonstrated.
axes = fibonacci_sphere(1500)
goal_p = np.broadcast_to(demo.position[-1], axes.shape)
goal_q = quat.multiply(frame, quat.from_angle_axis(np.full(len(axes), theta_g), axes))
batch = model.generalize_batch(goal_p, goal_q, *demo.start_pose)
rows = evaluate_batch(demo, batch, goal_p, goal_q, frame_quaternion=frame)
reached = PAPER_CRITERIA.reached(rows.aae, rows.ape[:, 3])
similar = PAPER_CRITERIA.similar(rows.pcc_r)
print(
    f"{len(axes)} goals: {100 * reached.mean():.1f} % reached (AAE ≤ 5°), "
    f"{100 * (reached & similar).mean():.1f} % satisfactory (and PCCr ≥ 0.8)"
)


# %%
# The map in a Mollweide projection of the goal-axis sphere (the skill's frame).
def lon_lat(v):
    return np.arctan2(v[..., 1], v[..., 0]), np.arcsin(np.clip(v[..., 2], -1.0, 1.0))


fig = plt.figure(figsize=(8, 4.6))
ax = fig.add_subplot(projection="mollweide")
for mask, colour, label in (
    (reached & similar, "#2a9d3a", "satisfactory"),
    (reached & ~similar, "#fdae61", "reached, shape not kept (PCCr < 0.8)"),
    (~reached, "#c8c8c8", "goal missed (AAE > 5°)"),
):
    ax.scatter(*lon_lat(axes[mask]), s=10, c=colour, linewidths=0, label=label)
for v, marker, label in ((goal_axis, "*", "demonstrated goal axis"), (start_axis, "^", "start axis")):
    ax.scatter(*lon_lat(v), s=160, marker=marker, c="#d62728", edgecolors="black", zorder=3, label=label)
ax.grid(True, alpha=0.4)
ax.set_title(f"goal axis v_g (θ_g = {np.degrees(theta_g):.0f}°)", fontsize=10)
fig.legend(loc="lower center", ncol=3, fontsize=8, frameon=False)
fig.tight_layout(rect=(0.0, 0.1, 1.0, 1.0))
plt.show()
