"""The pick-up's skill library: the built-in reach and synthetic reaches toward the other goal hemispheres.

The built-in demonstrations (:func:`~edmps_drake.pickup.run.pickup_demonstrations`)
end at the blue bottle's pre-grasp pose; its skill covers about half the
sphere of goal axes (:mod:`edmps_drake.learning.library`). The other groups are
made the same way (:func:`~edmps_drake.mocap.synthetic.synthetic_pickup_demonstrations`:
seeded markers, the same start and goal position, mapped to the robot's
start) but end at goal orientations q_f ⊗ (θ_g, v_k) whose axes v_k complete
a regular tetrahedron with the built-in goal axis (in the built-in skill's
frame q_f, at its goal angle θ_g): four axes 109.5° apart, so every goal axis
lies within 70.5° of one of them.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from ..learning import LearnedSkill, SkillLibrary, learn_from_demonstrations
from ..learning.library import goal_angle_of

from ..math import quaternion as quat
from ..math import sphere
from ..mocap.pipeline import demonstrations_as_poses
from ..mocap.synthetic import synthetic_pickup_demonstrations
from ..mocap.transform import align_to_robot_start
from .run import PICKUP_EDMP_PARAMS, learn_pickup_skill, robot_start_pose, synthetic_goal_pose

#: The UE-ADL groups of a library: (name, trial files, hand side) — right- and left-hand reaches.
UE_ADL_GROUPS = (
    ("ADL001 right", tuple(f"ADL001DR{i}.csv" for i in range(1, 6)), "R"),
    ("ADL001 left", tuple(f"ADL001DL{i}.csv" for i in range(1, 6)), "L"),
    ("ADL002 right", tuple(f"ADL002DR{i}.csv" for i in range(1, 6)), "R"),
)

#: A regular tetrahedron's vertices, the first on +z.
_TETRAHEDRON = np.array(
    [
        [0.0, 0.0, 1.0],
        [np.sqrt(8.0 / 9.0), 0.0, -1.0 / 3.0],
        [-np.sqrt(2.0 / 9.0), np.sqrt(2.0 / 3.0), -1.0 / 3.0],
        [-np.sqrt(2.0 / 9.0), -np.sqrt(2.0 / 3.0), -1.0 / 3.0],
    ]
)


def tetrahedron_axes(first: np.ndarray) -> np.ndarray:
    """Four unit axes ``(4, 3)`` of a regular tetrahedron, the first ``first`` ``(3,)``."""
    first = np.asarray(first, dtype=float) / np.linalg.norm(first)
    return _TETRAHEDRON @ sphere.minimal_rotation(np.array([0.0, 0.0, 1.0]), first).T


def hemisphere_groups(base: LearnedSkill, n_skills: int = 4, n_demos: int = 5, start_pose=None) -> list[list]:
    """Demonstration groups 1 .. ``n_skills`` - 1 toward the tetrahedron's other axes (module doc)."""
    if int(n_skills) != n_skills or not 1 <= n_skills <= 4:
        raise ValueError(f"n_skills must be 1 to 4 (the tetrahedron's vertices); got {n_skills!r}")
    start_pose = robot_start_pose() if start_pose is None else start_pose
    frame = base.reference_quaternion
    theta_g = goal_angle_of(base.mean, frame)
    goal_axis = quat.to_angle_axis(quat.multiply(quat.conjugate(frame), base.mean.quaternion))[1][-1]
    groups = []
    for k, axis in enumerate(tetrahedron_axes(goal_axis)[1 : int(n_skills)], start=1):
        goal = (synthetic_goal_pose()[0], quat.multiply(frame, quat.from_angle_axis(theta_g, axis)))
        synthetic = synthetic_pickup_demonstrations(n_demos=n_demos, seed=k, start_pose=start_pose, goal_pose=goal)
        groups.append(align_to_robot_start(demonstrations_as_poses(synthetic.markers, synthetic.spec), *start_pose))
    return groups


def pickup_library(
    n_skills: int = 4, start_pose=None, criteria: str = "per_coordinate", progress: Callable[[str], None] = print
) -> SkillLibrary:
    """The built-in skill and ``n_skills`` - 1 hemisphere skills, on the built-in skill's goal sphere."""
    start_pose = robot_start_pose() if start_pose is None else start_pose
    base = learn_pickup_skill("synthetic", 0, start_pose, progress=lambda m: None)
    skills = [base] + [
        learn_from_demonstrations(group, edmp_params=PICKUP_EDMP_PARAMS)
        for group in hemisphere_groups(base, n_skills, start_pose=start_pose)
    ]
    names = ["built-in"] + [f"hemisphere {k}" for k in range(1, len(skills))]
    library = SkillLibrary(skills, names, criteria=criteria).fit()
    progress(
        f"skill library: {len(skills)} skills, covering {100.0 * library.coverage().fraction:.1f} % of "
        f"{len(library.axes_):,} goal axes ({library.criteria_} criteria)"
    )
    return library


def ue_adl_skills(start_pose=None) -> tuple[list[LearnedSkill], list[str]]:
    """One skill per :data:`UE_ADL_GROUPS` group, mapped to the robot's start as the pick-up does, and their
    names; ``FileNotFoundError`` when the shared data are absent."""
    from ..datasets import shared_file
    from ..mocap import hand_cluster
    from ..mocap.files import load_demonstration_file

    start_pose = robot_start_pose() if start_pose is None else start_pose
    skills = []
    for _, files, side in UE_ADL_GROUPS:
        loaded = [load_demonstration_file(shared_file("vicon_ue_adl", f)) for f in files]
        poses = align_to_robot_start(demonstrations_as_poses(loaded, hand_cluster(side)), *start_pose)
        skills.append(learn_from_demonstrations(poses, edmp_params=PICKUP_EDMP_PARAMS))
    return skills, [name for name, _, _ in UE_ADL_GROUPS]
