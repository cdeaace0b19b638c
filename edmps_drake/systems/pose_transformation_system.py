"""An EDMP's transformation systems (position, angle θ, axis v) as one discrete Drake system driven by the phase."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from pydrake.common.eigen_geometry import AngleAxis, Quaternion
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from edmps_drake._validation import check_positive


def pose_vectors(X: RigidTransform) -> tuple[np.ndarray, np.ndarray]:
    """(position (3,) m, unit quaternion (4,) [w, x, y, z]) of a RigidTransform."""
    q = X.rotation().ToQuaternion()
    return X.translation().copy(), np.array([q.w(), q.x(), q.y(), q.z()])


def pose_transform(position: np.ndarray, quaternion: np.ndarray) -> RigidTransform:
    """The RigidTransform of (position (3,), quaternion (4,) [w, x, y, z])."""
    q = np.asarray(quaternion, dtype=float)
    return RigidTransform(RotationMatrix(Quaternion(q / np.linalg.norm(q))), np.asarray(position, dtype=float))


class _Sample(NamedTuple):
    """A ``StepOutput`` and its orientation as a RotationMatrix."""

    position: np.ndarray
    quaternion: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray
    acceleration: np.ndarray
    angular_acceleration: np.ndarray
    rotation: RotationMatrix


class PoseTransformationSystem(LeafSystem):
    """Steps a fitted EDMP's position, angle and axis systems at the phase it receives, toward a live goal.

    .. pydrake_system::

        name: PoseTransformationSystem
        input_ports:
        - phase
        - phase_rate
        - goal_pose
        - start_pose
        - movement (optional)
        output_ports:
        - desired_pose
        - desired_spatial_velocity
        - desired_spatial_acceleration
        - movement

    Inputs:

    - ``phase`` (1), ``phase_rate`` (1): s and ṡ (1/s) from a
      :class:`CanonicalSystem` — the forcing is evaluated at the phase
      received, so phase stopping slows the movement's shape.
    - ``goal_pose`` (AbstractValue[RigidTransform]): the goal, read at every
      update: it may move while the movement runs and the movement re-targets
      online (low-pass filter a measured goal upstream).
    - ``start_pose`` (AbstractValue[RigidTransform]): read when a movement
      starts; connect the measured hand pose, so that a movement starts from
      wherever the hand is.
    - ``movement`` (1): a counter (the one the canonical system reads); a
      value different from the state's starts a new movement from
      ``start_pose`` at s = 1 with the open-loop rate -α_s/τ (the canonical
      system's first step). Unconnected: one movement, started at the first update.

    Outputs (world frame, the conventions of ``CartesianImpedanceController``):
    ``desired_pose`` X_WG, ``desired_spatial_velocity`` [ω (rad/s); v (m/s)],
    ``desired_spatial_acceleration`` [ω̇ (rad/s²); a (m/s²)]:
    ``stepper.output`` of the state at the received phase, with the rates of
    the last step's speed κ = ṡ/ṡ_undisturbed (real-time rates of a movement
    slowed by phase stopping; computed once per update), taken to the context time by its second-order Taylor expansion
    — exact at the sample times, smooth in between for a controller that runs
    faster than the movement — and ``movement``
    (1): the counter of the movement the state belongs to (-1 before the
    first), for a sequencer to know when the outputs describe a new movement.

    Discrete state: the EDMP stepper's state (its DMP states and the frozen
    start pose), the goal of the last step and the movement counter, updated
    every ``dt`` with ``stepper.step``. With the phase of a
    :class:`CanonicalSystem` without coupling and a fixed goal, the desired
    pose after ``Simulator.AdvanceTo(k·dt)`` is sample k of
    ``EDMP.generalize(goal, start, duration, dt)``, the start being
    ``start_pose`` at t = 0 (the update at t = 0 starts the movement and
    takes its first step; before it the outputs describe the start at rest).
    """

    def __init__(self, edmp, dt: float, duration=None):
        """Constructs the system.

        Args:
            edmp: a fitted :class:`edmps_drake.dmp.EDMP`.
            dt: update period (s), > 0; choose the plant's time step (or a multiple).
            duration: τ (s) of every movement, or one per movement (movement m uses
                ``duration[m]``, the last one after the list ends; give the canonical system the
                same); None for the demonstrated duration.
        """
        LeafSystem.__init__(self)
        dt = check_positive("dt", dt)
        durations = [None] if duration is None else [check_positive("duration", d)
                                                     for d in np.atleast_1d(np.asarray(duration, dtype=float))]
        # One immutable stepper per movement duration (they hold no rollout state).
        steppers = {d: edmp.stepper(dt, d) for d in dict.fromkeys(durations)}
        self._steppers = tuple(steppers[d] for d in durations)
        self._stepper = self._steppers[0]
        n = int(self._stepper.n_state)
        self._x_index = self.DeclareDiscreteState(np.zeros(n))
        # The goal the state was last stepped toward: the outputs use it, so they depend on the state only.
        self._goal_index = self.DeclareDiscreteState(np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]))
        self._movement_index = self.DeclareDiscreteState(np.array([-1.0]))
        # The time the state describes: one period after the update that computed it.
        self._time_index = self.DeclareDiscreteState(np.array([0.0]))
        # κ = ṡ / ṡ_undisturbed of the last step: the outputs' rates are real-time rates of the slowed
        # movement (a stopped phase holds a pose at rest, not one that claims to move).
        self._speed_index = self.DeclareDiscreteState(np.array([1.0]))
        self._phase = self.DeclareVectorInputPort("phase", 1)
        self._phase_rate = self.DeclareVectorInputPort("phase_rate", 1)
        self._goal = self.DeclareAbstractInputPort("goal_pose", AbstractValue.Make(RigidTransform()))
        self._start = self.DeclareAbstractInputPort("start_pose", AbstractValue.Make(RigidTransform()))
        self._movement = self.DeclareVectorInputPort("movement", 1)
        self.DeclarePeriodicDiscreteUpdateEvent(self._stepper.dt, 0.0, self._update)
        # Every output comes from one stepper.output per update. The phase rate is not a
        # prerequisite: it only enters the update, which keeps the canonical system's coupling
        # (its rate depends on this system's desired pose) free of an algebraic loop.
        self._output_cache = self.DeclareCacheEntry(
            "stepper output", ValueProducer(allocate=lambda: AbstractValue.Make(None), calc=self._calc_output),
            {self.xd_ticket(), self._phase.ticket()})
        depends = {self._output_cache.ticket(), self.time_ticket()}
        self.DeclareAbstractOutputPort("desired_pose", lambda: AbstractValue.Make(RigidTransform()),
                                       self._calc_pose, prerequisites_of_calc=depends)
        self.DeclareVectorOutputPort("desired_spatial_velocity", 6, self._calc_velocity,
                                     prerequisites_of_calc=depends)
        self.DeclareVectorOutputPort("desired_spatial_acceleration", 6, self._calc_acceleration,
                                     prerequisites_of_calc=depends)
        self.DeclareVectorOutputPort("movement", 1, self._calc_movement, prerequisites_of_calc={self.xd_ticket()})

    @property
    def stepper(self):
        """The EDMP stepper of the first movement (immutable: τ, dt, α_s, n_state)."""
        return self._stepper

    def stepper_of(self, movement: int):
        """The stepper of movement ``movement`` (0, 1, ...)."""
        return self._steppers[min(max(int(movement), 0), len(self._steppers) - 1)]

    @property
    def durations(self) -> tuple:
        """τ (s) per movement."""
        return tuple(float(s.tau) for s in self._steppers)

    @property
    def tau(self) -> float:
        return float(self._stepper.tau)

    @property
    def dt(self) -> float:
        return float(self._stepper.dt)

    def get_desired_pose_output_port(self):
        return self.GetOutputPort("desired_pose")

    def get_desired_spatial_velocity_output_port(self):
        return self.GetOutputPort("desired_spatial_velocity")

    def get_desired_spatial_acceleration_output_port(self):
        return self.GetOutputPort("desired_spatial_acceleration")

    def get_movement_output_port(self):
        return self.GetOutputPort("movement")

    def _movement_id(self, context) -> float:
        return float(self._movement.Eval(context)[0]) if self._movement.HasValue(context) else 0.0

    def _update(self, context, discrete_state) -> None:
        goal = pose_vectors(self._goal.Eval(context))
        movement = self._movement_id(context)
        stepper = self.stepper_of(movement)
        if movement != context.get_discrete_state(self._movement_index).get_value()[0]:
            x = stepper.initial_state(*pose_vectors(self._start.Eval(context)), *goal)
            s = 1.0
            rate = -stepper.alpha_s / stepper.tau
        else:
            x = context.get_discrete_state(self._x_index).get_value()
            s = float(self._phase.Eval(context)[0])
            rate = float(self._phase_rate.Eval(context)[0])
        discrete_state.get_mutable_vector(self._x_index).SetFromVector(stepper.step(x, s, rate, *goal))
        discrete_state.get_mutable_vector(self._goal_index).SetFromVector(np.concatenate(goal))
        discrete_state.get_mutable_vector(self._movement_index).SetAtIndex(0, movement)
        discrete_state.get_mutable_vector(self._time_index).SetAtIndex(0, context.get_time() + stepper.dt)
        discrete_state.get_mutable_vector(self._speed_index).SetAtIndex(0, stepper.speed(s, rate))

    def _calc_output(self, context, value) -> None:
        goal = context.get_discrete_state(self._goal_index).get_value()
        x = context.get_discrete_state(self._x_index).get_value()
        movement = context.get_discrete_state(self._movement_index).get_value()[0]
        stepper = self.stepper_of(movement)
        if movement < 0.0:
            # Before the first update there is no movement: describe the start at rest.
            x = stepper.initial_state(*pose_vectors(self._start.Eval(context)),
                                      *pose_vectors(self._goal.Eval(context)))
            goal = np.concatenate(pose_vectors(self._goal.Eval(context)))
        s = float(self._phase.Eval(context)[0])
        kappa = context.get_discrete_state(self._speed_index).get_value()[0]
        rate = kappa * -stepper.alpha_s / stepper.tau * s
        out = stepper.output(x, s, goal[:3], goal[3:], phase_rate=rate)
        # The rotation matrix once per update, not at every controller step.
        value.set_value(_Sample(*out, rotation=pose_transform(out.position, out.quaternion).rotation()))

    def _lead(self, context) -> float:
        """t - t_k (s, in (-dt, 0]): how far the context time is from the time the state describes."""
        return context.get_time() - context.get_discrete_state(self._time_index).get_value()[0]

    def _calc_pose(self, context, output) -> None:
        out, h = self._output_cache.Eval(context), self._lead(context)
        # Second-order Taylor expansion to the context time: smooth references for a controller
        # that runs faster than the movement; exact at the sample times t_k.
        rotation = out.angular_velocity * h + 0.5 * out.angular_acceleration * h * h
        R = out.rotation
        angle = float(np.sqrt(rotation @ rotation))
        if angle > 0.0:
            R = RotationMatrix(AngleAxis(angle, rotation / angle)) @ R
        output.set_value(RigidTransform(R, out.position + out.velocity * h + 0.5 * out.acceleration * h * h))

    def _calc_velocity(self, context, output: BasicVector) -> None:
        out, h = self._output_cache.Eval(context), self._lead(context)
        output.SetFromVector(np.concatenate([out.angular_velocity + out.angular_acceleration * h,
                                             out.velocity + out.acceleration * h]))

    def _calc_acceleration(self, context, output: BasicVector) -> None:
        out = self._output_cache.Eval(context)
        output.SetFromVector(np.concatenate([out.angular_acceleration, out.acceleration]))

    def _calc_movement(self, context, output: BasicVector) -> None:
        output.SetAtIndex(0, context.get_discrete_state(self._movement_index).get_value()[0])
