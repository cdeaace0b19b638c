"""A fitted EDMP as one Drake block: the canonical system (the clock), the goal geometry, the Cartesian and
axis transformation systems it drives and the pose assembler, wired inside one Diagram."""

from __future__ import annotations

from pydrake.systems.framework import Diagram, DiagramBuilder, InputPort, OutputPort

from edmps_drake.systems.edmp.axis_transformation_system import AxisTransformationSystem
from edmps_drake.systems.edmp.canonical_system import DEFAULT_ERROR_GAIN, DEFAULT_ROTATION_LENGTH, CanonicalSystem
from edmps_drake.systems.edmp.cartesian_transformation_system import CartesianTransformationSystem
from edmps_drake.systems.edmp.edmp_component import edmp_steppers
from edmps_drake.systems.edmp.goal_geometry import GoalGeometrySystem, goal_geometry_vector, start_geometry_vector
from edmps_drake.systems.edmp.pose_assembler import PoseAssembler

_CARTESIAN_PORTS = ("position", "velocity", "acceleration", "angle", "angle_rate", "angle_acceleration")
_AXIS_PORTS = ("axis", "axis_rate", "axis_acceleration")


class EdmpDiagram(Diagram):
    """Plays a fitted EDMP in a Drake diagram, one step every ``dt``, toward a live goal.

    .. pydrake_system::

        name: EdmpDiagram
        input_ports:
        - goal_pose
        - start_pose
        - measured_pose (optional)
        - movement (optional)
        output_ports:
        - desired_pose
        - desired_spatial_velocity
        - desired_spatial_acceleration
        - sample_time
        - phase
        - phase_rate
        - movement

    Inputs (connect each once):

    - ``goal_pose`` (AbstractValue[RigidTransform]): the live goal, read at
      every update (a moving goal re-targets the movement continuously).
    - ``start_pose`` (AbstractValue[RigidTransform]): where a movement starts,
      read at its first update (connect the measured hand pose).

    Both are also read at initialization (the outputs then describe the start
    at rest toward the goal), so they must be valid poses in the default
    context of their sources: Drake applies all initialization events at once.
    - ``measured_pose`` (AbstractValue[RigidTransform]): the hand pose for
      phase stopping against the EDMP's own desired pose; unconnected (or
      ``error_gain`` = 0): the open-loop phase.
    - ``movement`` (1): a counter; a new value starts a new movement from
      ``start_pose`` at s = 1. Unconnected: one movement from t = 0.

    Outputs: those of :class:`PoseAssembler` (world frame, at
    ``sample_time``, s), the phase s and its rate ṡ (1/s) of
    :class:`CanonicalSystem`, and ``movement`` (1), the movement the
    transformation systems' state belongs to. They change at updates only.

    Inside, per tick: :class:`GoalGeometrySystem` decomposes the goal once;
    :class:`CartesianTransformationSystem` and :class:`AxisTransformationSystem`
    step at the canonical system's phase and rate (a slowed phase slows the
    spring-dampers too); the assembler composes the pose, which goes back to
    the canonical system as the desired pose of phase stopping. With
    ``error_gain`` = 0 the desired pose after ``AdvanceTo(k·dt)`` (k >= 1) is
    sample k of ``edmp.generalize(goal, start, duration, dt)``.
    """

    def __init__(self, edmp, dt: float, duration=None, *, error_gain: float = DEFAULT_ERROR_GAIN,
                 rotation_length: float = DEFAULT_ROTATION_LENGTH):
        """Builds the diagram.

        Args:
            edmp: a fitted EDMP with ``axis_system="tangent"``.
            dt: update period (s), > 0.
            duration: τ (s) of every movement, one per movement (the last one after the list ends),
                or None (as demonstrated).
            error_gain: α_e of phase stopping (1/m²), >= 0; 0 turns it off.
            rotation_length: ℓ (m/rad) weighing the orientation error in phase stopping.
        """
        Diagram.__init__(self)
        builder = DiagramBuilder()
        steppers = edmp_steppers(edmp, dt, duration)
        stepper = steppers[0]
        self._geometry = builder.AddNamedSystem("goal_geometry", GoalGeometrySystem(stepper, stepper.dt))
        # A context that was never initialized describes the demonstrated start at rest.
        goal = stepper.goal(edmp.position_.goal_, edmp.goal_quaternion_)
        default = (start_geometry_vector(stepper, edmp.position_.y0_, edmp.start_quaternion_, goal),
                   goal_geometry_vector(goal))
        self._cartesian = builder.AddNamedSystem("cartesian", CartesianTransformationSystem(steppers, *default))
        self._axis = builder.AddNamedSystem("axis", AxisTransformationSystem(steppers, *default))
        self._canonical = builder.AddNamedSystem("canonical", CanonicalSystem(
            self._cartesian.durations, stepper.dt, stepper.alpha_s, error_gain=error_gain,
            rotation_length=rotation_length))
        self._assembler = builder.AddNamedSystem("pose", PoseAssembler(stepper))
        connect = builder.Connect
        for system in (self._cartesian, self._axis):
            connect(self._canonical.get_phase_output_port(), system.GetInputPort("phase"))
            connect(self._canonical.get_phase_rate_output_port(), system.GetInputPort("phase_rate"))
            connect(self._geometry.get_goal_geometry_output_port(), system.GetInputPort("goal_geometry"))
            connect(self._geometry.get_start_geometry_output_port(), system.GetInputPort("start_geometry"))
        for port in _CARTESIAN_PORTS + ("sample_time",):
            connect(self._cartesian.GetOutputPort(port), self._assembler.GetInputPort(port))
        for port in _AXIS_PORTS:
            connect(self._axis.GetOutputPort(port), self._assembler.GetInputPort(port))
        connect(self._assembler.get_desired_pose_output_port(), self._canonical.GetInputPort("desired_pose"))

        builder.ExportInput(self._geometry.GetInputPort("goal_pose"), "goal_pose")
        builder.ExportInput(self._geometry.GetInputPort("start_pose"), "start_pose")
        builder.ExportInput(self._canonical.GetInputPort("measured_pose"), "measured_pose")
        # One counter for every system that keeps a movement: they restart on the same tick.
        movement = builder.ExportInput(self._canonical.GetInputPort("movement"), "movement")
        for system in (self._geometry, self._cartesian, self._axis):
            builder.ConnectInput(movement, system.GetInputPort("movement"))
        for name in ("desired_pose", "desired_spatial_velocity", "desired_spatial_acceleration", "sample_time"):
            builder.ExportOutput(self._assembler.GetOutputPort(name), name)
        builder.ExportOutput(self._canonical.get_phase_output_port(), "phase")
        builder.ExportOutput(self._canonical.get_phase_rate_output_port(), "phase_rate")
        builder.ExportOutput(self._cartesian.GetOutputPort("movement"), "movement")
        builder.BuildInto(self)
        self.set_name("edmp")

    # -- the blocks inside (read-only handles, e.g. for their sub-contexts) ---------------
    @property
    def canonical(self) -> CanonicalSystem:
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
        """α_s of the canonical system (dimensionless): s(τ) = exp(-α_s) without coupling."""
        return self._canonical.alpha_s

    # -- ports -----------------------------------------------------------------------
    def get_goal_pose_input_port(self) -> InputPort:
        return self.GetInputPort("goal_pose")

    def get_start_pose_input_port(self) -> InputPort:
        return self.GetInputPort("start_pose")

    def get_measured_pose_input_port(self) -> InputPort:
        return self.GetInputPort("measured_pose")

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
        return self.GetOutputPort("phase")

    def get_phase_rate_output_port(self) -> OutputPort:
        return self.GetOutputPort("phase_rate")

    def get_movement_output_port(self) -> OutputPort:
        return self.GetOutputPort("movement")
