"""
Several demonstrations: a skill and its stiffness
=================================================

Five demonstrations of one reach (synthetic, seeded) are merged by
:func:`~edmps_drake.learning.learn_from_demonstrations` into one skill: an EDMP of their mean, a Gaussian
mixture regression (GMM–GMR) over normalized time, their covariance about the mean and a
:class:`~edmps_drake.learning.StiffnessSchedule`. Where the demonstrators agree (at the object) the variance is
small and the robot is stiff; where they differ it is compliant.
"""

import matplotlib.pyplot as plt
import numpy as np

from edmps_drake.learning import learn_from_demonstrations
from edmps_drake.mocap import synthetic_pickup_demonstrations

demos = synthetic_pickup_demonstrations(n_demos=5, seed=0).poses  # PoseTrajectory objects, m and s
skill = learn_from_demonstrations(demos, random_state=0)
print(
    f"{skill.n_demonstrations} demonstrations, {skill.gmr.n_components_} Gaussians (by BIC), "
    f"mean duration {skill.mean.duration:.2f} s"
)

# %%
# The GMR's conditional mean and covariance over normalized time u, beside the demonstrations (each shifted to
# end where the mean ends: they are merged relative to the object) and the covariance the schedule is made of.
u = skill.normalized_time
gmr_mean, gmr_cov = skill.gmr.predict(u, return_cov=True)
gmr_std = np.sqrt(np.diagonal(gmr_cov[:, :3, :3], axis1=1, axis2=2))
std = np.sqrt(np.diagonal(skill.covariance[:, :3, :3], axis1=1, axis2=2))
k_t = skill.stiffness.translational_stiffness

fig, axes = plt.subplots(1, 3, figsize=(12, 3.6))
for demo in demos:
    shifted = demo.position - demo.position[-1] + skill.mean.position[-1]
    axes[0].plot((demo.t - demo.t[0]) / demo.duration, shifted[:, 2], color="0.65", lw=1)
axes[0].plot(u, skill.mean.position[:, 2], "C0", lw=2, label="mean (EDMP learns it)")
axes[0].fill_between(
    u,
    skill.mean.position[:, 2] - 2 * std[:, 2],
    skill.mean.position[:, 2] + 2 * std[:, 2],
    color="C0",
    alpha=0.25,
    label="±2σ of the demonstrations",
)
axes[0].set_title("height z (m), demonstrations in grey")
axes[0].set_xlabel("normalized time u")
axes[0].legend(fontsize=8)
axes[1].plot(u, 1e3 * gmr_std, lw=1.5)
axes[1].plot(u, 1e3 * std, "k:", lw=1)
axes[1].set_title("GMR σ per axis (mm); dotted: the covariance's")
axes[1].set_xlabel("normalized time u")
axes[1].legend(["x", "y", "z"], fontsize=8)
axes[2].plot(skill.mean.t, k_t, lw=1.5)
axes[2].set_title("translational stiffness (N/m)")
axes[2].set_xlabel("t (s)")
axes[2].legend(["x", "y", "z"], fontsize=8)
fig.tight_layout()
plt.show()

# %%
# The schedule is tabulated over the EDMP's phase s; the controller reads it at the phase the clock is at
# (``at`` gives ``[k_rot (N·m/rad), k (N/m)]`` and the critical damping).
for label, s in (("start", skill.phase[0]), ("goal", skill.phase[-1])):
    k, _ = skill.stiffness.at(s)
    print(
        f"at the {label} (s = {s:.3f}): k = {np.round(k[3:]).tolist()} N/m, "
        f"k_rot = {np.round(k[:3], 1).tolist()} N·m/rad"
    )
