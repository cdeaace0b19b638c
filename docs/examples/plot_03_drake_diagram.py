"""
The EDMP as a Drake diagram
===========================

:class:`~edmps_drake.systems.edmp.edmp_diagram.EdmpDiagram` plays a fitted EDMP in a Drake ``Diagram``, one
update every ``dt``: its canonical system is the clock, the Cartesian (position, θ) and axis transformation
systems step the numpy core's steppers toward a goal decomposed once a tick, and a
:class:`~edmps_drake.systems.edmp.stiffness_scheduler.StiffnessScheduler` reads the learned stiffness at the
phase. Here a learned skill runs toward a goal 8 cm from the demonstrated one; without phase stopping the
desired pose equals :meth:`EDMP.generalize <edmps_drake.dmp.EDMP.generalize>` on the same grid.
"""

import io
import shutil
import subprocess

import matplotlib.pyplot as plt
import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource

from edmps_drake.learning import learn_from_demonstrations
from edmps_drake.math import quaternion as quat
from edmps_drake.mocap import synthetic_pickup_demonstrations
from edmps_drake.systems.edmp.edmp_diagram import EdmpDiagram
from edmps_drake.systems.edmp.stiffness_scheduler import StiffnessScheduler
from edmps_drake.systems.pose import pose_transform, pose_vectors

skill = learn_from_demonstrations(synthetic_pickup_demonstrations(n_demos=5, seed=0).poses)
start = skill.mean.start_pose
goal = (skill.mean.position[-1] + np.array([0.0, 0.08, 0.0]), skill.mean.quaternion[-1])
DT = 0.01

# %%
# The diagram: constant goal and start poses in, the EDMP block (open-loop phase: no measured pose
# connected) and the stiffness scheduler on its phase.
builder = DiagramBuilder()
edmp = builder.AddNamedSystem("edmp", EdmpDiagram(skill.edmp, DT))
scheduler = builder.AddNamedSystem("stiffness", StiffnessScheduler(skill.stiffness))
goal_source = builder.AddNamedSystem("goal", ConstantValueSource(AbstractValue.Make(pose_transform(*goal))))
start_source = builder.AddNamedSystem("start", ConstantValueSource(AbstractValue.Make(pose_transform(*start))))
builder.Connect(goal_source.get_output_port(0), edmp.get_goal_pose_input_port())
builder.Connect(start_source.get_output_port(0), edmp.get_start_pose_input_port())
builder.Connect(edmp.get_phase_output_port(), scheduler.get_phase_input_port())
diagram = builder.Build()

# %%
# Simulate the movement and a little after it, sampling the block's outputs after every update.
simulator = Simulator(diagram)
context = simulator.get_mutable_context()
edmp_context = edmp.GetMyContextFromRoot(context)
scheduler_context = scheduler.GetMyContextFromRoot(context)
n_steps = int(round((skill.mean.duration + 0.3) / DT))
t, position, quaternion, phase, stiffness = [], [], [], [], []
for k in range(1, n_steps):
    simulator.AdvanceTo(k * DT)
    p, q = pose_vectors(edmp.get_desired_pose_output_port().Eval(edmp_context))
    t.append(edmp.get_sample_time_output_port().Eval(edmp_context)[0])
    position.append(p)
    quaternion.append(q)
    phase.append(edmp.get_phase_output_port().Eval(edmp_context)[0])
    stiffness.append(scheduler.get_stiffness_output_port().Eval(scheduler_context))
t, position, quaternion = np.array(t), np.array(position), np.array(quaternion)
phase, stiffness = np.array(phase), np.array(stiffness)

# The same movement from the numpy core, on the same grid: sample k of generalize is the pose after step k.
core = skill.edmp.generalize(goal, start, dt=DT, settle_time=0.3)
n = min(len(t), len(core.t) - 1)
print(
    f"{n} updates; Drake vs core: position {np.abs(position[:n] - core.position[1 : n + 1]).max():.1e} m, "
    f"orientation {quat.angular_distance(quaternion[:n], core.quaternion[1 : n + 1]).max():.1e} rad"
)
print(f"final position error {1e3 * np.linalg.norm(position[-1] - goal[0]):.3f} mm")

# %%
fig, axes = plt.subplots(1, 3, figsize=(12, 3.4))
axes[0].plot(core.t, core.position, "k:", lw=1)
axes[0].plot(t, position, lw=1.5)
axes[0].set_title("desired position (m); dotted: EDMP.generalize")
axes[1].plot(t, phase, lw=1.5)
axes[1].set_title("phase s of the canonical system")
axes[2].plot(t, stiffness[:, 3:], lw=1.5)
axes[2].set_title("scheduled stiffness k (N/m)")
axes[2].legend(["x", "y", "z"], fontsize=8)
for ax in axes:
    ax.set_xlabel("t (s)")
fig.tight_layout()
plt.show()

# %%
# Inside the EDMP block, as Drake draws it (Graphviz ``dot``, where installed): the goal geometry feeds both
# transformation systems, the canonical system is their clock, the assembler composes the pose.
dot_source = edmp.GetGraphvizString(max_depth=1)
dot = shutil.which("dot")
if dot is not None:
    png = subprocess.run([dot, "-Tpng", "-Gdpi=110"], input=dot_source.encode(), capture_output=True, check=True).stdout
    fig, ax = plt.subplots(figsize=(14, 4.2))
    ax.imshow(plt.imread(io.BytesIO(png), format="png"))
    ax.set_axis_off()
    fig.tight_layout()
    plt.show()
else:
    print("\n".join(dot_source.splitlines()[:20]) + "\n...")
