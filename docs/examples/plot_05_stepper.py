"""
One step at a time: a live goal and a paused phase
==================================================

A controller needs the movement one tick at a time, with the phase coming from outside and a goal that may move.
:meth:`EDMP.stepper <edmps_drake.dmp.EDMP.stepper>` gives that interface (the one the Drake systems call): the
caller keeps the state vector and hands in the phase s, its rate ṡ and the current goal at every step. Here the
phase is held for 0.4 s (the limit of phase stopping, which slows it smoothly while the robot is held back)
and the goal jumps 10 cm sideways half-way; the movement waits, then converges on the new goal.
"""

import matplotlib.pyplot as plt
import numpy as np

from edmps_drake.dmp import EDMP
from edmps_drake.dmp.canonical import phase
from edmps_drake.reference import reference_demonstration

demo = reference_demonstration()
model = EDMP().fit(demo)
DT = 0.002
stepper = model.stepper(DT)
first = demo.goal_pose
second = (first[0] + np.array([0.0, 0.1, 0.0]), first[1])

# %%
# The loop. The clock's nominal time u runs at the speed κ (0 while paused); s = exp(-α_s u / τ) and
# ṡ = -κ α_s s / τ.
state = stepper.initial_state(*demo.start_pose, *first)
u = 0.0
t, position, speed, phases = [], [], [], []
for k in range(int(3.0 / DT)):
    now = k * DT
    kappa = 0.0 if 0.6 <= now < 1.0 else 1.0
    goal = first if now < 1.2 else second
    s = float(phase(u, stepper.tau, stepper.alpha_s))
    rate = -kappa * stepper.alpha_s / stepper.tau * s
    out = stepper.output(state, s, *goal, phase_rate=rate)  # real-time rates: κ times the movement's
    t.append(now)
    position.append(out.position)
    speed.append(np.linalg.norm(out.velocity))
    phases.append(s)
    state = stepper.step(state, s, rate, *goal)
    u += kappa * DT
position = np.array(position)
print(f"{len(t)} steps; final distance to the new goal {1e3 * np.linalg.norm(position[-1] - second[0]):.3f} mm")

# %%
fig, axes = plt.subplots(1, 3, figsize=(12, 3.4))
axes[0].plot(t, position, lw=1.5)
axes[0].axhline(second[0][1], color="C1", ls=":", lw=1)
axes[0].set_title("position (m); dotted: the new goal's y")
axes[0].legend(["x", "y", "z"], fontsize=8)
axes[1].plot(t, speed, lw=1.5)
axes[1].set_title("real-time speed (m/s)")
axes[2].plot(t, phases, lw=1.5)
axes[2].set_title("phase s (held from 0.6 to 1.0 s)")
for ax in axes:
    ax.axvspan(0.6, 1.0, color="0.9")
    ax.axvline(1.2, color="0.5", ls="--", lw=0.8)
    ax.set_xlabel("t (s)")
fig.tight_layout()
plt.show()
