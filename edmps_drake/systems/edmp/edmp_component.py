"""What the EDMP's Cartesian and axis transformation systems share: a discrete Drake system that steps one
component stepper of the core (``EDMPStepper.cartesian`` or ``.axis``) at the phase it receives."""

from __future__ import annotations

import numpy as np

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from edmps_drake._validation import check_positive
from edmps_drake.systems.edmp.goal_geometry import GOAL_GEOMETRY_SIZE, START_GEOMETRY_SIZE, goal_geometry_of


def edmp_steppers(edmp, dt: float, duration) -> tuple:
    """One ``EDMPStepper`` per movement (``duration``: τ, one τ per movement, or None for the demonstrated
    one); steppers hold constants only, so equal durations share one."""
    dt = check_positive("dt", dt)
    durations = (
        [None]
        if duration is None
        else [check_positive("duration", d) for d in np.atleast_1d(np.asarray(duration, dtype=float))]
    )
    steppers = {d: edmp.stepper(dt, d) for d in dict.fromkeys(durations)}
    return tuple(steppers[d] for d in durations)


class EdmpComponentSystem(LeafSystem):
    """Base of :class:`CartesianTransformationSystem` and :class:`AxisTransformationSystem`.

    Inputs: ``phase`` (1) and ``phase_rate`` (1, 1/s) from a :class:`CanonicalSystem`;
    ``goal_geometry`` (13) from a :class:`GoalGeometrySystem`, read at every
    update (live goals re-target the movement); ``start_geometry`` (7) from
    the same, read when a movement starts; ``movement`` (1, optional), a
    counter whose change starts a new movement at s = 1 with the open-loop
    rate -α_s/τ (the canonical system's first step).

    Discrete state: the component's state, the goal geometry of the last
    step, the movement counter, the time the state describes (one period
    after the update that computed it) and the last step's speed
    κ = ṡ/ṡ_undisturbed. The outputs are the component's ``output`` of the
    state at the received phase with rates scaled by κ (real-time rates of a
    movement slowed by phase stopping), computed once per update, plus
    ``sample_time`` (1, s) and ``movement`` (1). They read the state and the
    phase only, so they change at updates only, however often the live goal
    and the hand pose change in between. At initialization the state is the
    start at rest toward the goal then (the first update starts the first
    movement); before it, the ``start`` and ``goal`` given to the
    constructor. Subclasses declare the value ports.
    """

    def __init__(self, steppers, start, goal):
        """Args:
        steppers: one ``EDMPStepper`` per movement (:func:`edmp_steppers`), all with one dt.
        start, goal: the ``start_geometry`` (7) and ``goal_geometry`` (13) vectors of the default
            state (a context that was not initialized), e.g. the demonstrated ones.
        """
        LeafSystem.__init__(self)
        self._steppers = tuple(steppers)
        if not self._steppers or len({s.dt for s in self._steppers}) != 1:
            raise ValueError(
                "steppers must hold at least one EDMPStepper, all with the same dt; "
                "build them with edmp_steppers(edmp, dt, duration)"
            )
        start = np.asarray(start, dtype=float)
        goal = np.asarray(goal, dtype=float)
        if start.shape != (START_GEOMETRY_SIZE,) or goal.shape != (GOAL_GEOMETRY_SIZE,):
            raise ValueError(
                f"start and goal must be the ({START_GEOMETRY_SIZE},) and ({GOAL_GEOMETRY_SIZE},) "
                f"vectors of goal_geometry.start_geometry_vector and goal_geometry_vector; got "
                f"shapes {start.shape} and {goal.shape}"
            )
        self._x_index = self.DeclareDiscreteState(self._initial_state(self._steppers[0], start, goal_geometry_of(goal)))
        self._goal_index = self.DeclareDiscreteState(goal)
        self._movement_index = self.DeclareDiscreteState(np.array([-1.0]))
        self._time_index = self.DeclareDiscreteState(np.array([0.0]))
        self._speed_index = self.DeclareDiscreteState(np.array([1.0]))
        self._phase = self.DeclareVectorInputPort("phase", 1)
        self._phase_rate = self.DeclareVectorInputPort("phase_rate", 1)
        self._goal = self.DeclareVectorInputPort("goal_geometry", GOAL_GEOMETRY_SIZE)
        self._start = self.DeclareVectorInputPort("start_geometry", START_GEOMETRY_SIZE)
        self._movement = self.DeclareVectorInputPort("movement", 1)
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)
        self.DeclarePeriodicDiscreteUpdateEvent(self._steppers[0].dt, 0.0, self._update)
        # The outputs read the state and the phase: the phase rate only enters the update (κ is kept in the
        # state), so the canonical system's coupling (its rate depends on the desired pose) stays free of an
        # algebraic loop; the goal and start only enter the updates, so the live goal and the hand pose,
        # which change at every plant step, do not invalidate the outputs between updates.
        self._output_cache = self.DeclareCacheEntry(
            "component output",
            ValueProducer(allocate=lambda: AbstractValue.Make(None), calc=self._calc_output),
            {self.xd_ticket(), self._phase.ticket()},
        )
        self.DeclareVectorOutputPort("sample_time", 1, self._calc_sample_time, prerequisites_of_calc={self.xd_ticket()})
        self.DeclareVectorOutputPort("movement", 1, self._calc_movement, prerequisites_of_calc={self.xd_ticket()})

    # -- what a subclass provides ----------------------------------------------
    @staticmethod
    def _component(stepper):
        """The component stepper of an ``EDMPStepper``."""
        raise NotImplementedError

    def _initial_state(self, stepper, start: np.ndarray, goal) -> np.ndarray:
        """The component's state at a movement's start; ``start``: the ``start_geometry`` vector (7)."""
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

    def _initialize(self, context, discrete_state) -> None:
        # The start at rest toward the goal, movement -1 (none yet): the update at t = 0 starts the first one.
        goal_vector = self._goal.Eval(context)
        x = self._initial_state(self.stepper_of(-1), self._start.Eval(context), goal_geometry_of(goal_vector))
        discrete_state.get_mutable_vector(self._x_index).SetFromVector(x)
        discrete_state.get_mutable_vector(self._goal_index).SetFromVector(goal_vector)
        discrete_state.get_mutable_vector(self._movement_index).SetAtIndex(0, -1.0)
        discrete_state.get_mutable_vector(self._time_index).SetAtIndex(0, context.get_time())
        discrete_state.get_mutable_vector(self._speed_index).SetAtIndex(0, 1.0)

    def _update(self, context, discrete_state) -> None:
        goal_vector = self._goal.Eval(context)
        goal = goal_geometry_of(goal_vector)
        movement = self._movement_id(context)
        stepper = self.stepper_of(movement)
        if movement != context.get_discrete_state(self._movement_index).get_value()[0]:
            x = self._initial_state(stepper, self._start.Eval(context), goal)
            s, rate = 1.0, -stepper.alpha_s / stepper.tau
        else:
            x = context.get_discrete_state(self._x_index).get_value().copy()
            s, rate = float(self._phase.Eval(context)[0]), float(self._phase_rate.Eval(context)[0])
        discrete_state.get_mutable_vector(self._x_index).SetFromVector(self._component(stepper).step(x, s, rate, goal))
        discrete_state.get_mutable_vector(self._goal_index).SetFromVector(goal_vector)
        discrete_state.get_mutable_vector(self._movement_index).SetAtIndex(0, movement)
        discrete_state.get_mutable_vector(self._time_index).SetAtIndex(0, context.get_time() + stepper.dt)
        discrete_state.get_mutable_vector(self._speed_index).SetAtIndex(0, stepper.speed(s, rate))

    def _calc_output(self, context, value) -> None:
        state = context.get_discrete_state
        stepper = self.stepper_of(state(self._movement_index).get_value()[0])
        # The goal the state was stepped toward (or initialized at), not the live one.
        goal = goal_geometry_of(state(self._goal_index).get_value())
        kappa = state(self._speed_index).get_value()[0]
        value.set_value(
            self._component(stepper).output(
                state(self._x_index).get_value().copy(), float(self._phase.Eval(context)[0]), goal, kappa
            )
        )

    def _calc_sample_time(self, context, output: BasicVector) -> None:
        output.SetAtIndex(0, context.get_discrete_state(self._time_index).get_value()[0])

    def _calc_movement(self, context, output: BasicVector) -> None:
        output.SetAtIndex(0, context.get_discrete_state(self._movement_index).get_value()[0])
