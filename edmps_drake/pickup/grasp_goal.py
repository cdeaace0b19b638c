"""Grasp and pre-grasp poses of the current target bottle from its measured pose, low-pass filtered."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem

from edmps_drake._validation import check_positive
from edmps_drake.math import quaternion as quat
from edmps_drake.pickup.scene import bottle_grasp_pose
from edmps_drake.systems.pose import pose_transform, pose_vectors

#: Time constant (s) of the goal filter: a bottle that jumps is followed within ~3 T = 0.3 s,
#: the commanded acceleration stays bounded.
DEFAULT_GOAL_TIME_CONSTANT = 0.1


def slerp(q_from: np.ndarray, q_to: np.ndarray, fraction: float) -> np.ndarray:
    """The unit quaternion ``fraction`` of the way from ``q_from`` to ``q_to`` along the short geodesic."""
    q_to = q_to if q_from @ q_to >= 0.0 else -q_to
    step = quat.to_rotation_vector(quat.multiply(q_to, quat.conjugate(q_from)))
    return quat.multiply(quat.from_rotation_vector(fraction * step), q_from)


class GraspGoal(LeafSystem):
    """Where the hand must go for the current target: the top grasp of the bottle as measured.

    .. pydrake_system::

        name: GraspGoal
        input_ports:
        - body_poses
        - target
        output_ports:
        - grasp_pose
        - pre_grasp_pose
        - measured_grasp_pose

    - ``body_poses``: ``plant.get_body_poses_output_port()``.
    - ``target`` (1): index into ``bottle_bodies`` of the bottle to grasp.
    - ``grasp_pose`` (AbstractValue[RigidTransform]): the grasp frame on the
      cap (``bottle_top_grasp_pose`` with the target's hand yaw), its position
      and rotation low-pass filtered.
    - ``pre_grasp_pose``: the grasp pose raised by ``approach_height`` (m),
      the goal of the learned reach.
    - ``measured_grasp_pose``: the grasp pose of the bottle as measured now,
      unfiltered (where the cap is: the sequencer's in-hand check).

    The filter is first order with time constant T, stepped every ``dt``, with
    gain g = 1 - e^{-dt/T}: p_f ← p_f + g (p - p_f) and q_f ← slerp(q_f, q, g)
    (the same fraction of the rotation between them); a bottle that is moved
    or turned gives a smooth goal, and the movement that follows it stays
    smooth. A new target restarts the filter at the bottle's pose (no drift
    from the previous one); until that update the outputs report the
    unfiltered pose.
    """

    def __init__(
        self,
        bottle_bodies: Sequence,
        hand_yaws: Sequence[float],
        approach_height: float,
        dt: float,
        time_constant: float = DEFAULT_GOAL_TIME_CONSTANT,
        grasp_tilts: Sequence[float] | None = None,
    ):
        """Args:
        bottle_bodies: BodyIndex of each bottle that can be a target.
        hand_yaws: hand yaw (rad) of the top grasp of each, about world z.
        approach_height: height (m) of the pre-grasp pose above the grasp pose, >= 0.
        dt: filter period (s), > 0.
        time_constant: T (s), > 0.
        grasp_tilts: the hand's tilt about its closing axis for each (rad; 0: top grasp, π/2: side grasp,
            ``bottle_grasp_pose``); None: all top grasps.
        """
        LeafSystem.__init__(self)
        self._bodies = [int(b) for b in bottle_bodies]
        self._yaws = [float(y) for y in hand_yaws]
        self._tilts = [0.0] * len(self._yaws) if grasp_tilts is None else [float(t) for t in grasp_tilts]
        if len(self._tilts) != len(self._yaws):
            raise ValueError(f"grasp_tilts must have one tilt per bottle ({len(self._yaws)}); got {len(self._tilts)}")
        if len(self._bodies) != len(self._yaws) or not self._bodies:
            raise ValueError(
                f"bottle_bodies and hand_yaws must have the same, non-zero length; got "
                f"{len(self._bodies)} and {len(self._yaws)}"
            )
        if not (np.isfinite(approach_height) and approach_height >= 0.0):
            raise ValueError(f"approach_height must be a non-negative length in m; got {approach_height!r}")
        self._lift = np.array([0.0, 0.0, float(approach_height)])
        self._gain = 1.0 - np.exp(-check_positive("dt", dt) / check_positive("time_constant", time_constant))
        # [filtered grasp position (3), quaternion (4), target it belongs to (-1: none yet)].
        self._state_index = self.DeclareDiscreteState(np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, -1.0]))
        self._poses = self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self._target = self.DeclareVectorInputPort("target", 1)
        self.DeclarePeriodicDiscreteUpdateEvent(dt, 0.0, self._update)
        depends = {self.xd_ticket(), self._poses.ticket(), self._target.ticket()}
        self.DeclareAbstractOutputPort(
            "grasp_pose", lambda: AbstractValue.Make(RigidTransform()), self._calc_grasp, prerequisites_of_calc=depends
        )
        self.DeclareAbstractOutputPort(
            "pre_grasp_pose",
            lambda: AbstractValue.Make(RigidTransform()),
            self._calc_pre_grasp,
            prerequisites_of_calc=depends,
        )
        self.DeclareAbstractOutputPort(
            "measured_grasp_pose",
            lambda: AbstractValue.Make(RigidTransform()),
            self._calc_measured,
            prerequisites_of_calc={self._poses.ticket(), self._target.ticket()},
        )

    def get_grasp_pose_output_port(self):
        return self.GetOutputPort("grasp_pose")

    def get_pre_grasp_pose_output_port(self):
        return self.GetOutputPort("pre_grasp_pose")

    def get_measured_grasp_pose_output_port(self):
        return self.GetOutputPort("measured_grasp_pose")

    def _target_index(self, context) -> int:
        index = int(round(self._target.Eval(context)[0]))
        if not 0 <= index < len(self._bodies):
            raise RuntimeError(f"GraspGoal: target {index} is not one of the {len(self._bodies)} bottles")
        return index

    def _measured(self, context, index: int) -> RigidTransform:
        return bottle_grasp_pose(self._poses.Eval(context)[self._bodies[index]], self._yaws[index], self._tilts[index])

    def _filtered(self, context) -> RigidTransform:
        index = self._target_index(context)
        measured = self._measured(context, index)
        state = context.get_discrete_state(self._state_index).get_value().copy()
        if state[7] != index:
            return measured
        return pose_transform(state[:3], state[3:7])

    def _update(self, context, discrete_state) -> None:
        index = self._target_index(context)
        p, q = pose_vectors(self._measured(context, index))
        state = context.get_discrete_state(self._state_index).get_value().copy()
        if state[7] == index:
            p_f, q_f = state[:3], state[3:7]
            p, q = p_f + self._gain * (p - p_f), slerp(q_f, q, self._gain)
        discrete_state.get_mutable_vector(self._state_index).SetFromVector([*p, *q, index])

    def _calc_grasp(self, context, output) -> None:
        output.set_value(self._filtered(context))

    def _calc_measured(self, context, output) -> None:
        output.set_value(self._measured(context, self._target_index(context)))

    def _calc_pre_grasp(self, context, output) -> None:
        X = self._filtered(context)
        output.set_value(RigidTransform(X.rotation(), X.translation() + self._lift))
