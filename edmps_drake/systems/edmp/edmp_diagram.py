"""A fitted EDMP as one Drake block: the canonical system (the clock; or an external clock's phase as
inputs), the goal geometry, the Cartesian and axis transformation systems it drives and the pose assembler,
wired inside one Diagram."""

from __future__ import annotations

from typing import Optional

from pydrake.systems.framework import Diagram, DiagramBuilder, InputPort, OutputPort

from edmps_drake.systems.edmp.axis_transformation_system import AxisTransformationSystem
from edmps_drake.systems.edmp.canonical_system import DEFAULT_ERROR_GAIN, DEFAULT_ROTATION_LENGTH, CanonicalSystem
from edmps_drake.systems.edmp.cartesian_transformation_system import CartesianTransformationSystem
from edmps_drake.systems.edmp.edmp_component import edmp_steppers
from edmps_drake.systems.edmp.goal_geometry import GoalGeometrySystem, goal_geometry_vector, start_geometry_vector
from edmps_drake.systems.edmp.pose_assembler import PoseAssembler

_CARTESIAN_PORTS = ("position", "velocity", "acceleration", "angle", "angle_rate", "angle_acceleration")
_AXIS_PORTS = ("axis", "axis_rate", "axis_acceleration")
#: The clock modes of :class:`EdmpDiagram`.
CLOCKS = ("internal", "external")


class EdmpDiagram(Diagram):
    """Plays a fitted EDMP in a Drake diagram, one step every ``dt``, toward a live goal.

    .. pydrake_system::

        name: EdmpDiagram
        input_ports:
        - goal_pose
        - start_pose
        - measured_pose (optional; internal clock)
        - phase (external clock)
        - phase_rate (external clock)
        - movement (optional)
        output_ports:
        - desired_pose
        - desired_spatial_velocity
        - desired_spatial_acceleration
        - sample_time
        - phase (internal clock)
        - phase_rate (internal clock)
        - movement

    Inputs (connect each once):

    - ``goal_pose`` (AbstractValue[RigidTransform]): the live goal, read at
      every update (a moving goal re-targets the movement continuously).
    - ``start_pose`` (AbstractValue[RigidTransform]): where a movement starts,
      read at its first update (connect the measured hand pose).

      Both are also read at initialization (the outputs then describe the
      start at rest toward the goal), so they must be valid poses in the
      default context of their sources: Drake applies all initialization
      events at once.
    - ``measured_pose`` (AbstractValue[RigidTransform], internal clock): the
      hand pose for phase stopping against the EDMP's own desired pose;
      unconnected (or ``error_gain`` = 0): the open-loop phase.
    - ``phase`` (1) and ``phase_rate`` (1, 1/s), external clock: s and ṡ of a
      :class:`CanonicalSystem` outside (one that is the clock of more than
      this EDMP, e.g. of every stage of a task, or a gate of its phase), fed
      to both transformation systems. Its α_s must be :attr:`alpha_s`; its
      ``desired_pose`` is whatever pose is actually commanded.
    - ``movement`` (1): a counter; a new value starts a new movement from
      ``start_pose`` at s = 1. Unconnected: one movement from t = 0. With an
      external clock it counts this EDMP's movements, not the clock's.

    Outputs: those of :class:`PoseAssembler` (world frame, at
    ``sample_time``, s), with the internal clock the phase s and its rate ṡ
    (1/s) of its :class:`CanonicalSystem`, and ``movement`` (1), the movement
    the transformation systems' state belongs to. They change at updates only.

    Inside, per tick: :class:`GoalGeometrySystem` decomposes the goal once;
    :class:`CartesianTransformationSystem` and :class:`AxisTransformationSystem`
    step at the phase and rate (a slowed phase slows the spring-dampers too);
    the assembler composes the pose. With the internal clock (``clock`` =
    ``"internal"``) a canonical system inside drives them and takes the
    assembled pose back as the desired pose of phase stopping; with
    ``error_gain`` = 0 the desired pose after ``AdvanceTo(k·dt)`` (k >= 1) is
    sample k of ``edmp.generalize(goal, start, duration, dt)``. With
    ``clock`` = ``"external"`` there is no canonical system inside.
    """

    def __init__(
        self,
        edmp,
        dt: float,
        duration=None,
        *,
        error_gain: Optional[float] = None,
        rotation_length: Optional[float] = None,
        clock: str = "internal",
    ):
        """Builds the diagram.

        Args:
            edmp: a fitted EDMP with ``axis_system="tangent"``.
            dt: update period (s), > 0.
            duration: τ (s) of every movement, one per movement (the last one after the list ends),
                or None (as demonstrated).
            error_gain: α_e of phase stopping (1/m²), >= 0; 0 turns it off. Default
                :data:`DEFAULT_ERROR_GAIN`. Internal clock only.
            rotation_length: ℓ (m/rad) weighing the orientation error in phase stopping. Default
                :data:`DEFAULT_ROTATION_LENGTH`. Internal clock only.
            clock: ``"internal"`` (the canonical system inside) or ``"external"`` (none inside: the
                ``phase`` and ``phase_rate`` inputs drive the movement).
        """
        if clock not in CLOCKS:
            raise ValueError(f"clock must be one of {CLOCKS}; got {clock!r}")
        if clock == "external":
            for name, value in (("error_gain", error_gain), ("rotation_length", rotation_length)):
                if value is not None:
                    raise ValueError(
                        f"{name} is a parameter of the canonical system; with clock='external' "
                        f"give it to the CanonicalSystem that drives the phase inputs, not here"
                    )
        Diagram.__init__(self)
        self._clock = clock
        builder = DiagramBuilder()
        steppers = edmp_steppers(edmp, dt, duration)
        stepper = steppers[0]
        self._alpha_s = float(stepper.alpha_s)
        self._geometry = builder.AddNamedSystem("goal_geometry", GoalGeometrySystem(stepper, stepper.dt))
        # A context that was never initialized describes the demonstrated start at rest.
        goal = stepper.goal(edmp.position_.goal_, edmp.goal_quaternion_)
        default = (
            start_geometry_vector(stepper, edmp.position_.y0_, edmp.start_quaternion_, goal),
            goal_geometry_vector(goal),
        )
        self._cartesian = builder.AddNamedSystem("cartesian", CartesianTransformationSystem(steppers, *default))
        self._axis = builder.AddNamedSystem("axis", AxisTransformationSystem(steppers, *default))
        self._canonical = None
        if clock == "internal":
            self._canonical = builder.AddNamedSystem(
                "canonical",
                CanonicalSystem(
                    self._cartesian.durations,
                    stepper.dt,
                    stepper.alpha_s,
                    error_gain=DEFAULT_ERROR_GAIN if error_gain is None else error_gain,
                    rotation_length=DEFAULT_ROTATION_LENGTH if rotation_length is None else rotation_length,
                ),
            )
        self._assembler = builder.AddNamedSystem("pose", PoseAssembler(stepper))
        connect = builder.Connect
        for system in (self._cartesian, self._axis):
            connect(self._geometry.get_goal_geometry_output_port(), system.GetInputPort("goal_geometry"))
            connect(self._geometry.get_start_geometry_output_port(), system.GetInputPort("start_geometry"))
        for port in _CARTESIAN_PORTS + ("sample_time",):
            connect(self._cartesian.GetOutputPort(port), self._assembler.GetInputPort(port))
        for port in _AXIS_PORTS:
            connect(self._axis.GetOutputPort(port), self._assembler.GetInputPort(port))

        builder.ExportInput(self._geometry.GetInputPort("goal_pose"), "goal_pose")
        builder.ExportInput(self._geometry.GetInputPort("start_pose"), "start_pose")
        if self._canonical is not None:
            for system in (self._cartesian, self._axis):
                connect(self._canonical.get_phase_output_port(), system.GetInputPort("phase"))
                connect(self._canonical.get_phase_rate_output_port(), system.GetInputPort("phase_rate"))
            connect(self._assembler.get_desired_pose_output_port(), self._canonical.GetInputPort("desired_pose"))
            builder.ExportInput(self._canonical.GetInputPort("measured_pose"), "measured_pose")
            movement = builder.ExportInput(self._canonical.GetInputPort("movement"), "movement")
            counted = (self._geometry, self._cartesian, self._axis)
        else:
            # One phase for both transformation systems (the clock's, or a gate of it).
            for name in ("phase", "phase_rate"):
                port = builder.ExportInput(self._cartesian.GetInputPort(name), name)
                builder.ConnectInput(port, self._axis.GetInputPort(name))
            movement = builder.ExportInput(self._geometry.GetInputPort("movement"), "movement")
            counted = (self._cartesian, self._axis)
        # One counter for every system that keeps a movement: they restart on the same tick.
        for system in counted:
            builder.ConnectInput(movement, system.GetInputPort("movement"))
        for name in ("desired_pose", "desired_spatial_velocity", "desired_spatial_acceleration", "sample_time"):
            builder.ExportOutput(self._assembler.GetOutputPort(name), name)
        if self._canonical is not None:
            builder.ExportOutput(self._canonical.get_phase_output_port(), "phase")
            builder.ExportOutput(self._canonical.get_phase_rate_output_port(), "phase_rate")
        builder.ExportOutput(self._cartesian.GetOutputPort("movement"), "movement")
        builder.BuildInto(self)
        self.set_name("edmp")

    # -- the blocks inside (read-only handles, e.g. for their sub-contexts) ---------------
    @property
    def clock(self) -> str:
        """``"internal"`` or ``"external"`` (see the class docstring)."""
        return self._clock

    @property
    def canonical(self) -> Optional[CanonicalSystem]:
        """The canonical system inside; None with an external clock."""
        return self._canonical

    @property
    def goal_geometry(self) -> GoalGeometrySystem:
        return self._geometry

    @property
    def cartesian(self) -> CartesianTransformationSystem:
        return self._cartesian

    @property
    def axis(self) -> AxisTransformationSystem:
        return self._axis

    @property
    def assembler(self) -> PoseAssembler:
        return self._assembler

    # -- constants -------------------------------------------------------------------
    @property
    def durations(self) -> tuple:
        """τ (s) per movement."""
        return self._cartesian.durations

    @property
    def dt(self) -> float:
        """Update period (s)."""
        return self._cartesian.dt

    @property
    def alpha_s(self) -> float:
        """α_s (dimensionless) the EDMP was fitted with: s(τ) = exp(-α_s) without coupling (an external
        clock must decay at it)."""
        return self._alpha_s

    # -- ports -----------------------------------------------------------------------
    def get_goal_pose_input_port(self) -> InputPort:
        return self.GetInputPort("goal_pose")

    def get_start_pose_input_port(self) -> InputPort:
        return self.GetInputPort("start_pose")

    def get_measured_pose_input_port(self) -> InputPort:
        """Internal clock only."""
        return self.GetInputPort("measured_pose")

    def get_phase_input_port(self) -> InputPort:
        """External clock only."""
        return self.GetInputPort("phase")

    def get_phase_rate_input_port(self) -> InputPort:
        """External clock only."""
        return self.GetInputPort("phase_rate")

    def get_movement_input_port(self) -> InputPort:
        return self.GetInputPort("movement")

    def get_desired_pose_output_port(self) -> OutputPort:
        return self.GetOutputPort("desired_pose")

    def get_desired_spatial_velocity_output_port(self) -> OutputPort:
        return self.GetOutputPort("desired_spatial_velocity")

    def get_desired_spatial_acceleration_output_port(self) -> OutputPort:
        return self.GetOutputPort("desired_spatial_acceleration")

    def get_sample_time_output_port(self) -> OutputPort:
        return self.GetOutputPort("sample_time")

    def get_phase_output_port(self) -> OutputPort:
        """Internal clock only."""
        return self.GetOutputPort("phase")

    def get_phase_rate_output_port(self) -> OutputPort:
        """Internal clock only."""
        return self.GetOutputPort("phase_rate")

    def get_movement_output_port(self) -> OutputPort:
        return self.GetOutputPort("movement")
