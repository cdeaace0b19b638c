"""Learning from several demonstrations: GMM-GMR and variable-stiffness schedules."""

from edmps_drake.learning.gmr import GaussianMixtureRegression
from edmps_drake.learning.stiffness import (
    StiffnessSchedule,
    stiffness_schedule_from_covariance,
    stiffness_schedule_from_gmr,
)
from edmps_drake.learning.skill import LearnedSkill, choose_reference_orientation, learn_from_demonstrations
from edmps_drake.learning.checks import (
    DurationSpreadWarning,
    GoalDisagreementWarning,
    MergeWarning,
    OppositeDemonstrationsWarning,
)

from edmps_drake.learning.library import (
    LibraryBatch,
    LibraryCoverage,
    SkillChoice,
    SkillLibrary,
    UncoveredGoalWarning,
    group_by_goal,
)

__all__ = [
    "GaussianMixtureRegression",
    "StiffnessSchedule",
    "stiffness_schedule_from_covariance",
    "stiffness_schedule_from_gmr",
    "LearnedSkill",
    "choose_reference_orientation",
    "learn_from_demonstrations",
    "MergeWarning",
    "GoalDisagreementWarning",
    "DurationSpreadWarning",
    "OppositeDemonstrationsWarning",
    "SkillLibrary",
    "SkillChoice",
    "LibraryBatch",
    "LibraryCoverage",
    "UncoveredGoalWarning",
    "group_by_goal",
]
