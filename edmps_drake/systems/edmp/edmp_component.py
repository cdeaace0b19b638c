"""What the EDMP's Cartesian and axis transformation systems share: a discrete Drake system that steps one
component stepper of the core (``EDMPStepper.cartesian`` or ``.axis``) at the phase it receives."""

from __future__ import annotations

import numpy as np

from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from edmps_drake._validation import check_positive
from edmps_drake.systems.pose import pose_vectors


def edmp_steppers(edmp, dt: float, duration) -> tuple:
    """One ``EDMPStepper`` per movement (``duration``: τ, one τ per movement, or None for the demonstrated
    one); steppers hold constants only, so equal durations share one."""
    dt = check_positive("dt", dt)
    durations = [None] if duration is None else [check_positive("duration", d)
                                                 for d in np.atleast_1d(np.asarray(duration, dtype=float))]
    steppers = {d: edmp.stepper(dt, d) for d in dict.fromkeys(durations)}
    return tuple(steppers[d] for d in durations)


class EdmpComponentSystem(LeafSystem):
    """Base of :class:`CartesianTransformationSystem` and :class:`AxisTransformationSystem`.

    Inputs: ``phase`` (1) and ``phase_rate`` (1, 1/s) from a :class:`CanonicalSystem`;
    ``goal_pose`` (AbstractValue[RigidTransform]), read at every update (live
    goals re-target the movement); ``start_pose`` (AbstractValue[RigidTransform]),
    read when a movement starts (connect the measured hand pose);
    ``movement`` (1, optional), a counter whose change starts a new movement
    at s = 1 with the open-loop rate -α_s/τ (the canonical system's first step).

    Discrete state: the component's state, the goal of the last step, the
    movement counter, the time the state describes (one period after the
    update that computed it), the last step's speed κ = ṡ/ṡ_undisturbed and
    the branch (θ, v) of the last goal, next to which a moving goal is
    decomposed (continuous θ and v, as ``EDMPStepper.step`` does).
    The outputs are the component's ``output`` of the state at the received
    phase with rates scaled by κ (real-time rates of a movement slowed by
    phase stopping), computed once per update, plus ``sample_time`` (1, s)
    and ``movement`` (1). Subclasses declare the value ports.
    """

    def __init__(self, edmp, dt: float, duration=None):
        LeafSystem.__init__(self)
        self._steppers = edmp_steppers(edmp, dt, duration)
        n = int(self._component(self._steppers[0]).n_state)
        self._x_index = self.DeclareDiscreteState(np.zeros(n))
        self._goal_index = self.DeclareDiscreteState(np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]))
        self._movement_index = self.DeclareDiscreteState(np.array([-1.0]))
        self._time_index = self.DeclareDiscreteState(np.array([0.0]))
        self._speed_index = self.DeclareDiscreteState(np.array([1.0]))
        # Branch of the last goal [known (0/1), θ, axis]: a moving goal is decomposed next to it, so θ
        # and v stay continuous across the quaternion's branch boundaries (as EDMPStepper.step).
        self._branch_index = self.DeclareDiscreteState(np.array([0.0, 0.0, 0.0, 0.0, 1.0]))
        self._phase = self.DeclareVectorInputPort("phase", 1)
        self._phase_rate = self.DeclareVectorInputPort("phase_rate", 1)
        self._goal = self.DeclareAbstractInputPort("goal_pose", AbstractValue.Make(RigidTransform()))
        self._start = self.DeclareAbstractInputPort("start_pose", AbstractValue.Make(RigidTransform()))
        self._movement = self.DeclareVectorInputPort("movement", 1)
        self.DeclarePeriodicDiscreteUpdateEvent(self._steppers[0].dt, 0.0, self._update)
        # The phase rate only enters the update: the canonical system's coupling (its rate depends on
        # the desired pose) stays free of an algebraic loop, and the outputs change at updates only.
        self._output_cache = self.DeclareCacheEntry(
            "component output", ValueProducer(allocate=lambda: AbstractValue.Make(None), calc=self._calc_output),
            {self.xd_ticket(), self._phase.ticket()})
        self.DeclareVectorOutputPort("sample_time", 1, self._calc_sample_time,
                                     prerequisites_of_calc={self.xd_ticket()})
        self.DeclareVectorOutputPort("movement", 1, self._calc_movement, prerequisites_of_calc={self.xd_ticket()})

    # -- what a subclass provides ----------------------------------------------
    @staticmethod
    def _component(stepper):
        """The component stepper of an ``EDMPStepper``."""
        raise NotImplementedError

    def _initial_state(self, stepper, start: RigidTransform, goal) -> np.ndarray:
        raise NotImplementedError

    # -- shared ------------------------------------------------------------------
    @property
    def durations(self) -> tuple:
        """τ (s) per movement."""
        return tuple(float(s.tau) for s in self._steppers)

    @property
    def stepper(self):
        """The ``EDMPStepper`` of the first movement (immutable: τ, dt, α_s)."""
        return self._steppers[0]

    @property
    def dt(self) -> float:
        return float(self._steppers[0].dt)

    def stepper_of(self, movement: int):
        """The ``EDMPStepper`` of movement ``movement`` (0, 1, ...; the last one after the list)."""
        return self._steppers[min(max(int(movement), 0), len(self._steppers) - 1)]

    def output_value(self, context):
        """The component output (with real-time rates) the value ports report."""
        return self._output_cache.Eval(context)

    def _movement_id(self, context) -> float:
        return float(self._movement.Eval(context)[0]) if self._movement.HasValue(context) else 0.0

    def _goal_geometry(self, context, stepper, goal_p, goal_q, restart: bool = False):
        """The goal's GoalGeometry, on the branch of the last goal (the demonstrated one's at a restart)."""
        known, theta, *axis = context.get_discrete_state(self._branch_index).get_value().copy()
        if restart or not known:
            return stepper.goal(goal_p, goal_q)
        axis = np.array(axis)
        near = (np.concatenate([[np.cos(0.5 * theta)], np.sin(0.5 * theta) * axis]), float(theta), axis)
        return stepper.goal(goal_p, goal_q, near)

    def _update(self, context, discrete_state) -> None:
        goal_p, goal_q = pose_vectors(self._goal.Eval(context))
        movement = self._movement_id(context)
        stepper = self.stepper_of(movement)
        restart = movement != context.get_discrete_state(self._movement_index).get_value()[0]
        goal = self._goal_geometry(context, stepper, goal_p, goal_q, restart)
        if restart:
            x = self._initial_state(stepper, self._start.Eval(context), goal)
            s, rate = 1.0, -stepper.alpha_s / stepper.tau
        else:
            x = context.get_discrete_state(self._x_index).get_value().copy()
            s, rate = float(self._phase.Eval(context)[0]), float(self._phase_rate.Eval(context)[0])
        discrete_state.get_mutable_vector(self._x_index).SetFromVector(self._component(stepper).step(x, s, rate,
                                                                                                    goal))
        discrete_state.get_mutable_vector(self._goal_index).SetFromVector(np.concatenate([goal_p, goal_q]))
        discrete_state.get_mutable_vector(self._movement_index).SetAtIndex(0, movement)
        discrete_state.get_mutable_vector(self._time_index).SetAtIndex(0, context.get_time() + stepper.dt)
        discrete_state.get_mutable_vector(self._speed_index).SetAtIndex(0, stepper.speed(s, rate))
        discrete_state.get_mutable_vector(self._branch_index).SetFromVector(np.concatenate([[1.0, goal.theta],
                                                                                             goal.axis]))

    def _calc_output(self, context, value) -> None:
        movement = context.get_discrete_state(self._movement_index).get_value()[0]
        stepper = self.stepper_of(movement)
        if movement < 0.0:
            # Before the first update there is no movement: describe the start at rest.
            goal = stepper.goal(*pose_vectors(self._goal.Eval(context)))
            x = self._initial_state(stepper, self._start.Eval(context), goal)
        else:
            g = context.get_discrete_state(self._goal_index).get_value().copy()
            goal = self._goal_geometry(context, stepper, g[:3], g[3:])
            x = context.get_discrete_state(self._x_index).get_value().copy()
        kappa = context.get_discrete_state(self._speed_index).get_value()[0]
        value.set_value(self._component(stepper).output(x, float(self._phase.Eval(context)[0]), goal, kappa))

    def _calc_sample_time(self, context, output: BasicVector) -> None:
        output.SetAtIndex(0, context.get_discrete_state(self._time_index).get_value()[0])

    def _calc_movement(self, context, output: BasicVector) -> None:
        output.SetAtIndex(0, context.get_discrete_state(self._movement_index).get_value()[0])
