"""One goal-geometry step per tick: the live goal pose (and, when a movement starts, the start pose)
decomposed once into what the EDMP's Cartesian and axis transformation systems both read."""

from __future__ import annotations

import numpy as np

from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from edmps_drake.dmp.stepper import GoalGeometry
from edmps_drake.systems.pose import pose_vectors

#: Size of the ``goal_geometry`` vector: position (3) m, θ (rad), axis (3), b1 (3), b2 (3).
GOAL_GEOMETRY_SIZE = 13
#: Size of the ``start_geometry`` vector: position (3) m, θ0 (rad), axis v0 (3).
START_GEOMETRY_SIZE = 7


def goal_geometry_vector(goal: GoalGeometry) -> np.ndarray:
    """The ``(13,)`` port vector of a :class:`GoalGeometry` (layout in :data:`GOAL_GEOMETRY_SIZE`)."""
    return np.concatenate([goal.position, [goal.theta], goal.axis, goal.b1, goal.b2])


def goal_geometry_of(vector) -> GoalGeometry:
    """Inverse of :func:`goal_geometry_vector`."""
    v = np.asarray(vector, dtype=float)
    return GoalGeometry(v[0:3].copy(), float(v[3]), v[4:7].copy(), v[7:10].copy(), v[10:13].copy())


def start_geometry_vector(stepper, start_position, start_quaternion, goal: GoalGeometry) -> np.ndarray:
    """The ``(7,)`` port vector of a start pose toward ``goal``: position (3) m, θ0 (rad), v0 (3), the branch
    ``EDMPStepper.start_angle_axis`` takes."""
    theta_0, axis_0 = stepper.start_angle_axis(start_quaternion, goal)
    return np.concatenate([np.asarray(start_position, dtype=float), [theta_0], axis_0])


class GoalGeometrySystem(LeafSystem):
    """Decomposes the goal pose into (position, θ, v, tangent basis) once per tick, on a continuous branch.

    .. pydrake_system::

        name: GoalGeometrySystem
        input_ports:
        - goal_pose
        - start_pose
        - movement (optional)
        output_ports:
        - goal_geometry
        - start_geometry

    - ``goal_pose``, ``start_pose`` (AbstractValue[RigidTransform]): the live
      goal, and where a movement starts (the measured hand pose).
    - ``movement`` (1, optional): the counter of the transformation systems;
      unconnected: one movement from t = 0.
    - ``goal_geometry`` (13): ``EDMPStepper.goal`` of the goal pose as a vector
      (:func:`goal_geometry_of` reads it), on the branch (θ mod 4π, sign of v)
      nearest the one of the last tick, so θ and v stay continuous while the
      goal moves; on a movement's first tick on the demonstrated goal's branch.
    - ``start_geometry`` (7): the start position (3) m and its (θ0, v0) as
      ``EDMPStepper.start_angle_axis`` takes them toward that goal. Read only
      when a movement starts.

    Discrete state: the movement of the last tick and the branch [known, θ, v]
    of the goal then, updated every ``dt`` (at the times of the transformation
    systems' updates, which read ``goal_geometry`` in the same tick: one
    decomposition serves both).
    """

    def __init__(self, stepper, dt: float):
        """``stepper``: an ``EDMPStepper`` of the EDMP (its goal and start decomposition, independent of τ);
        ``dt``: the update period (s) of the transformation systems."""
        LeafSystem.__init__(self)
        self._stepper = stepper
        # [movement of the last tick (-1: none yet), known (0/1), θ, axis (3)].
        self._state_index = self.DeclareDiscreteState(np.array([-1.0, 0.0, 0.0, 0.0, 0.0, 1.0]))
        self._goal = self.DeclareAbstractInputPort("goal_pose", AbstractValue.Make(RigidTransform()))
        self._start = self.DeclareAbstractInputPort("start_pose", AbstractValue.Make(RigidTransform()))
        self._movement = self.DeclareVectorInputPort("movement", 1)
        self._geometry = self.DeclareCacheEntry(
            "goal geometry",
            ValueProducer(allocate=lambda: AbstractValue.Make(None), calc=self._calc_geometry),
            {self._goal.ticket(), self._movement.ticket(), self.xd_ticket()},
        )
        self.DeclareVectorOutputPort(
            "goal_geometry", GOAL_GEOMETRY_SIZE, self._calc_goal_output, prerequisites_of_calc={self._geometry.ticket()}
        )
        self.DeclareVectorOutputPort(
            "start_geometry",
            START_GEOMETRY_SIZE,
            self._calc_start_output,
            prerequisites_of_calc={self._geometry.ticket(), self._start.ticket()},
        )
        self.DeclarePeriodicDiscreteUpdateEvent(dt, 0.0, self._update)

    def get_goal_geometry_output_port(self):
        return self.GetOutputPort("goal_geometry")

    def get_start_geometry_output_port(self):
        return self.GetOutputPort("start_geometry")

    def geometry(self, context) -> GoalGeometry:
        """The goal's :class:`GoalGeometry` at this context (the value ``goal_geometry`` reports)."""
        return self._geometry.Eval(context)

    def _movement_id(self, context) -> float:
        return float(self._movement.Eval(context)[0]) if self._movement.HasValue(context) else 0.0

    def _calc_geometry(self, context, value) -> None:
        last_movement, known, theta, *axis = context.get_discrete_state(self._state_index).get_value()
        goal_p, goal_q = pose_vectors(self._goal.Eval(context))
        if not known or self._movement_id(context) != last_movement:
            # A new movement plans toward its goal as EDMP.generalize does: from the demonstrated branch.
            value.set_value(self._stepper.goal(goal_p, goal_q))
            return
        axis = np.array(axis)
        near = (np.concatenate([[np.cos(0.5 * theta)], np.sin(0.5 * theta) * axis]), float(theta), axis)
        value.set_value(self._stepper.goal(goal_p, goal_q, near))

    def _calc_goal_output(self, context, output: BasicVector) -> None:
        output.SetFromVector(goal_geometry_vector(self._geometry.Eval(context)))

    def _calc_start_output(self, context, output: BasicVector) -> None:
        position, quaternion = pose_vectors(self._start.Eval(context))
        output.SetFromVector(start_geometry_vector(self._stepper, position, quaternion, self._geometry.Eval(context)))

    def _update(self, context, discrete_state) -> None:
        goal = self._geometry.Eval(context)
        discrete_state.get_mutable_vector(self._state_index).SetFromVector(
            np.concatenate([[self._movement_id(context), 1.0, goal.theta], goal.axis])
        )
