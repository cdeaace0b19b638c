"""Wires a fitted EDMP into a DiagramBuilder: the canonical system (the clock), the Cartesian and axis
transformation systems it drives, and the pose assembler."""

from __future__ import annotations

from dataclasses import dataclass

from pydrake.systems.framework import DiagramBuilder, InputPort, OutputPort

from edmps_drake.systems.edmp.axis_transformation_system import AxisTransformationSystem
from edmps_drake.systems.edmp.canonical_system import DEFAULT_ERROR_GAIN, DEFAULT_ROTATION_LENGTH, CanonicalSystem
from edmps_drake.systems.edmp.cartesian_transformation_system import CartesianTransformationSystem
from edmps_drake.systems.edmp.pose_assembler import PoseAssembler

_CARTESIAN_PORTS = ("position", "velocity", "acceleration", "angle", "angle_rate", "angle_acceleration")
_AXIS_PORTS = ("axis", "axis_rate", "axis_acceleration")


@dataclass(frozen=True)
class EdmpSystems:
    """What :func:`add_edmp_systems` added."""

    canonical: CanonicalSystem
    cartesian: CartesianTransformationSystem
    axis: AxisTransformationSystem
    assembler: PoseAssembler

    @property
    def durations(self) -> tuple:
        """τ (s) per movement."""
        return self.cartesian.durations

    @property
    def dt(self) -> float:
        return self.cartesian.dt

    def goal_pose_input_ports(self) -> tuple[InputPort, InputPort]:
        """AbstractValue[RigidTransform] (cartesian, axis): the live goal; connect both."""
        return self.cartesian.GetInputPort("goal_pose"), self.axis.GetInputPort("goal_pose")

    def start_pose_input_ports(self) -> tuple[InputPort, InputPort]:
        """AbstractValue[RigidTransform] (cartesian, axis): where a movement starts (the measured hand pose)."""
        return self.cartesian.GetInputPort("start_pose"), self.axis.GetInputPort("start_pose")

    def get_measured_pose_input_port(self) -> InputPort:
        """AbstractValue[RigidTransform]: the measured hand pose for phase stopping (optional)."""
        return self.canonical.GetInputPort("measured_pose")

    def movement_input_ports(self) -> tuple[InputPort, InputPort, InputPort]:
        """The ``movement`` inputs (canonical, cartesian, axis): connect all to one counter."""
        return (self.canonical.GetInputPort("movement"), self.cartesian.GetInputPort("movement"),
                self.axis.GetInputPort("movement"))

    def phase_input_ports(self) -> tuple[InputPort, InputPort]:
        """The ``phase`` inputs (cartesian, axis): connected to the canonical system unless the clock is external."""
        return self.cartesian.GetInputPort("phase"), self.axis.GetInputPort("phase")

    def phase_rate_input_ports(self) -> tuple[InputPort, InputPort]:
        """The ``phase_rate`` inputs (cartesian, axis)."""
        return self.cartesian.GetInputPort("phase_rate"), self.axis.GetInputPort("phase_rate")

    def get_movement_output_port(self) -> OutputPort:
        """(1): the movement the transformation systems' state belongs to."""
        return self.cartesian.GetOutputPort("movement")

    def get_desired_pose_output_port(self) -> OutputPort:
        return self.assembler.get_desired_pose_output_port()

    def get_desired_spatial_velocity_output_port(self) -> OutputPort:
        return self.assembler.get_desired_spatial_velocity_output_port()

    def get_desired_spatial_acceleration_output_port(self) -> OutputPort:
        return self.assembler.get_desired_spatial_acceleration_output_port()

    def get_phase_output_port(self) -> OutputPort:
        return self.canonical.get_phase_output_port()


def add_edmp_systems(builder: DiagramBuilder, edmp, dt: float, duration=None, *,
                     error_gain: float = DEFAULT_ERROR_GAIN, rotation_length: float = DEFAULT_ROTATION_LENGTH,
                     name: str = "edmp", phase_durations=None, phase_error_gains=None,
                     external_clock: bool = False) -> EdmpSystems:
    """Adds ``{name}_canonical``, ``{name}_cartesian``, ``{name}_axis`` and ``{name}_pose`` to ``builder``
    and connects them: phase and phase rate into both transformation systems, their outputs into the
    assembler, the assembled desired pose back into the canonical system (phase stopping).

    ``duration``: τ (s) of every movement, one per movement, or None (as demonstrated). Left to
    connect: the goal and start poses (both transformation systems), the measured pose (unconnected:
    no phase stopping) and the movement counter (unconnected: one movement from t = 0).
    ``error_gain`` = 0 turns phase stopping off; then the desired pose after ``AdvanceTo(k·dt)``
    (k >= 1) is sample k of ``edmp.generalize(goal, start, duration, dt)``.

    ``external_clock``: the canonical system is the clock of more than this EDMP (e.g. every stage of a
    task, its movements τ ``phase_durations`` and α_e ``phase_error_gains``): it is added but not connected — connect its phase (or a
    gate of it) to :meth:`EdmpSystems.phase_input_ports` and ``phase_rate_input_ports``, and its
    ``desired_pose`` to the pose actually commanded.
    """
    cartesian = builder.AddNamedSystem(f"{name}_cartesian", CartesianTransformationSystem(edmp, dt, duration))
    axis = builder.AddNamedSystem(f"{name}_axis", AxisTransformationSystem(edmp, dt, duration))
    stepper = cartesian.stepper
    canonical = builder.AddNamedSystem(f"{name}_canonical", CanonicalSystem(
        cartesian.durations if phase_durations is None else phase_durations, stepper.dt, stepper.alpha_s,
        error_gain=error_gain if phase_error_gains is None else phase_error_gains, rotation_length=rotation_length))
    assembler = builder.AddNamedSystem(f"{name}_pose", PoseAssembler(stepper))
    connect = builder.Connect
    for system in (cartesian, axis) if not external_clock else ():
        connect(canonical.get_phase_output_port(), system.GetInputPort("phase"))
        connect(canonical.get_phase_rate_output_port(), system.GetInputPort("phase_rate"))
    for port in _CARTESIAN_PORTS + ("sample_time",):
        connect(cartesian.GetOutputPort(port), assembler.GetInputPort(port))
    for port in _AXIS_PORTS:
        connect(axis.GetOutputPort(port), assembler.GetInputPort(port))
    if not external_clock:
        connect(assembler.get_desired_pose_output_port(), canonical.GetInputPort("desired_pose"))
    return EdmpSystems(canonical, cartesian, axis, assembler)
