"""Which skill of a library drives the current target's reach: goals out to the skills, the chosen one's pose in."""

from __future__ import annotations

from typing import Sequence

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem

from ..systems.pose import pose_transform


class SkillRouter(LeafSystem):
    """Routes the live goal to the skill chosen for the current target and that skill's reach to the sequencer.

    .. pydrake_system::

        name: SkillRouter
        input_ports:
        - target
        - goal_pose
        - reach_pose_k, reach_velocity_k, reach_acceleration_k, reach_stiffness_k (k = 0 .. K-1)
        output_ports:
        - goal_pose_k (k = 0 .. K-1)
        - reach_pose, reach_velocity, reach_acceleration, reach_stiffness

    ``target`` (1): index into ``skill_of_target`` (the sequencer's target); ``goal_pose``: the live
    pre-grasp pose. Skill k's goal is the live goal while k drives the current target; otherwise its own
    demonstrated goal (``idle_goals[k]``), so a skill that does not drive never generalizes to a goal outside
    what it supports. The outputs are skill ``skill_of_target[target]``'s reach pose, spatial velocity and
    acceleration (6) and stiffness (6). Stateless: everything is read from the inputs.
    """

    def __init__(self, skill_of_target: Sequence[int], idle_goals: Sequence[tuple[np.ndarray, np.ndarray]]):
        LeafSystem.__init__(self)
        self._skill_of = [int(k) for k in skill_of_target]
        self._idle = [pose_transform(np.asarray(p, float), np.asarray(q, float)) for p, q in idle_goals]
        n = len(self._idle)
        if not self._skill_of or not all(0 <= k < n for k in self._skill_of):
            raise ValueError(f"skill_of_target must hold skill indices in [0, {n}); got {self._skill_of}")
        pose = lambda: AbstractValue.Make(RigidTransform())  # noqa: E731
        self._target = self.DeclareVectorInputPort("target", 1)
        self._goal = self.DeclareAbstractInputPort("goal_pose", pose())
        self._inputs = [
            {
                "pose": self.DeclareAbstractInputPort(f"reach_pose_{k}", pose()),
                "velocity": self.DeclareVectorInputPort(f"reach_velocity_{k}", 6),
                "acceleration": self.DeclareVectorInputPort(f"reach_acceleration_{k}", 6),
                "stiffness": self.DeclareVectorInputPort(f"reach_stiffness_{k}", 6),
            }
            for k in range(n)
        ]
        for k in range(n):
            self.DeclareAbstractOutputPort(
                f"goal_pose_{k}",
                pose,
                lambda c, o, k=k: self._calc_goal(c, o, k),
                prerequisites_of_calc={self._target.ticket(), self._goal.ticket()},
            )
        everything = {self.all_input_ports_ticket()}
        self.DeclareAbstractOutputPort("reach_pose", pose, self._calc_pose, prerequisites_of_calc=everything)
        for name in ("velocity", "acceleration", "stiffness"):
            self.DeclareVectorOutputPort(
                f"reach_{name}",
                6,
                lambda c, o, name=name: o.SetFromVector(self._inputs[self.chosen(c)][name].Eval(c)),
                prerequisites_of_calc=everything,
            )

    def chosen(self, context) -> int:
        """The skill driving the current target."""
        index = int(round(self._target.Eval(context)[0]))
        return self._skill_of[min(max(index, 0), len(self._skill_of) - 1)]

    def _calc_goal(self, context, output, k: int) -> None:
        output.set_value(self._goal.Eval(context) if self.chosen(context) == k else self._idle[k])

    def _calc_pose(self, context, output) -> None:
        output.set_value(self._inputs[self.chosen(context)]["pose"].Eval(context))
