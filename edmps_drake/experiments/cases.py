"""The experiments' cases: demonstrations, the skill learned from them and the pick-up scene's targets.

Two datasets, each mapped to the Panda's start pose as the pick-up does: the
built-in synthetic demonstrations and the shared UE-ADL reach-to-grasp trials
(ADL001, right hand, trials 1-5; skipped with a message when the shared data
are absent). Rows of the paper's tables: R, the reproduction (the
demonstrated goal), and G1-G3, the pre-grasp poses of the three other bottles
of the pick-up scene (seed 0), each reached from the robot's start pose.

Every model is fitted on the case's :attr:`~ExperimentCase.reference` (the
learned skill's mean: GMM components by BIC, the smoothed cross-sectional
mean) except EDMP as published, which follows the paper's pipeline
(Sec. II-C, III): a GMM of N2 = :data:`PUBLISHED_N_COMPONENTS` Gaussians and
its GMR mean as the single trajectory (:attr:`~ExperimentCase.published_skill`);
it is fitted on, scored against and reproduces (row R) that mean.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Callable

import numpy as np

from ..datasets import shared_file
from ..learning import LearnedSkill, learn_from_demonstrations
from ..pickup.run import PICKUP_EDMP_PARAMS, pickup_demonstrations, robot_start_pose
from ..pickup.targets import plan_targets
from ..trajectory import PoseTrajectory
from .models import EDMP_PUBLISHED, FRAMED, make_model

BUILT_IN = "built-in"
UE_ADL = "UE-ADL ADL001 right"
UE_ADL_TRIALS = tuple(f"ADL001DR{i}.csv" for i in range(1, 6))
#: Seed of the pick-up scene whose bottles give G1-G3.
SCENE_SEED = 0
ROWS = ("R", "G1", "G2", "G3")
#: The paper's N2: Gaussians of the GMM whose GMR mean EDMP as published learns (Sec. III).
PUBLISHED_N_COMPONENTS = 5


@dataclass(frozen=True)
class ExperimentCase:
    """One dataset of the experiments.

    Attributes:
        name: :data:`BUILT_IN` or :data:`UE_ADL`.
        demonstrations: the demonstrations mapped to the robot's start pose.
        skill: what :func:`~edmps_drake.learning.learn_from_demonstrations` learned from them.
        goals: row label (:data:`ROWS`) -> goal pose ``(position (3,) m, quaternion (4,))``.
    """

    name: str
    demonstrations: list[PoseTrajectory]
    skill: LearnedSkill

    @property
    def reference(self) -> PoseTrajectory:
        """The mean trajectory every model is fitted on and scored against."""
        return self.skill.mean

    @cached_property
    def goals(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        # Planned once per case (the tables ask for it per model and row).
        return scene_goals(self.reference)

    @property
    def frame_quaternion(self) -> np.ndarray:
        """q_ref ``(4,)`` in which θ and v are scored: the frame the skill learned them in."""
        return self.skill.reference_quaternion

    @cached_property
    def published_skill(self) -> LearnedSkill:
        """The paper's pipeline: N2 = 5 Gaussians, the raw GMR mean (no end-speed blending) as the trajectory.

        Its q_ref is the skill's (both are chosen from the same demonstrations' orientations).
        """
        return learn_from_demonstrations(
            self.demonstrations,
            n_components=PUBLISHED_N_COMPONENTS,
            mean_method="gmr",
            boundary_window=0.0,
            edmp_params=PICKUP_EDMP_PARAMS,
        )

    def reference_for(self, label: str) -> PoseTrajectory:
        """The trajectory model ``label`` is fitted on and scored against: :attr:`reference`, or for EDMP as
        published the GMR mean of :attr:`published_skill`."""
        return self.published_skill.mean if label == EDMP_PUBLISHED else self.reference

    def goals_for(self, label: str) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """:attr:`goals` with R the goal of :meth:`reference_for` (the model's own reproduction)."""
        return {**self.goals, "R": self.reference_for(label).goal_pose}

    def fit_model(self, label: str, **params):
        """``make_model(label, **params)`` fitted on :meth:`reference_for` (label).

        The EDMP variants learn θ and v relative to :attr:`frame_quaternion`, as
        the learned skill does and as the indicators score them: with the
        library's ``"auto"`` choice (the world frame here, 122-170° away) the
        scored θ and v would not be the ones the model learned. The quaternion
        DMPs and movement_primitives have no such frame.
        """
        if label in FRAMED:
            params = {"reference_quaternion": np.asarray(self.frame_quaternion, float), **params}
        return make_model(label, **params).fit(self.reference_for(label))


def scene_goals(reference: PoseTrajectory) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """R: the reference's own goal; G1-G3: the pick-up scene's other bottles' pre-grasp poses."""
    targets = plan_targets(reference.goal_pose, seed=SCENE_SEED)
    goals = {"R": reference.goal_pose}
    for k, target in enumerate(targets[1:4], start=1):
        goals[f"G{k}"] = target.pre_grasp_pose
    return goals


def load_cases(
    progress: Callable[[str], None] = print, include_shared: bool = True, skipped: list[str] | None = None
) -> list[ExperimentCase]:
    """The built-in case and, when the shared data are present, the UE-ADL case.

    Why a case was skipped goes to ``progress`` and is appended to ``skipped`` (the report shows it).
    """
    start_pose = robot_start_pose()
    sources = [(BUILT_IN, "synthetic")]
    if include_shared:
        try:
            sources.append((UE_ADL, [shared_file("vicon_ue_adl", name) for name in UE_ADL_TRIALS]))
        except FileNotFoundError as error:
            progress(f"UE-ADL case skipped: {error}")
            if skipped is not None:
                skipped.append(f"The {UE_ADL} case was skipped: {error}")
    cases = []
    for name, demos in sources:
        mapped = pickup_demonstrations(demos, 0, start_pose, progress=lambda m: None)
        skill = learn_from_demonstrations(mapped, edmp_params=PICKUP_EDMP_PARAMS)
        low, high = skill.gmr.n_components_range
        progress(
            f"{name}: {len(mapped)} demonstrations, mean {skill.mean.duration:.2f} s, "
            f"{skill.gmr.n_components_} GMM components (BIC over {low}-{high}; EDMP as published: the "
            f"paper's {PUBLISHED_N_COMPONENTS})"
        )
        cases.append(ExperimentCase(name, mapped, skill))
    return cases
