"""Wires a fitted EDMP into a DiagramBuilder: the canonical system (the clock) and the pose transformation system."""

from __future__ import annotations

from dataclasses import dataclass
from pydrake.systems.framework import DiagramBuilder, InputPort, OutputPort

from edmps_drake.systems.canonical_system import DEFAULT_ERROR_GAIN, DEFAULT_ROTATION_LENGTH, CanonicalSystem
from edmps_drake.systems.pose_transformation_system import PoseTransformationSystem


@dataclass(frozen=True)
class EdmpSystems:
    """What :func:`add_edmp_systems` added: the canonical system and the transformation system it drives."""

    canonical: CanonicalSystem
    transformation: PoseTransformationSystem

    @property
    def tau(self) -> float:
        return self.transformation.tau

    @property
    def dt(self) -> float:
        return self.transformation.dt

    def get_goal_pose_input_port(self) -> InputPort:
        """AbstractValue[RigidTransform]: the goal, live."""
        return self.transformation.GetInputPort("goal_pose")

    def get_start_pose_input_port(self) -> InputPort:
        """AbstractValue[RigidTransform]: where a movement starts (the measured hand pose)."""
        return self.transformation.GetInputPort("start_pose")

    def get_measured_pose_input_port(self) -> InputPort:
        """AbstractValue[RigidTransform]: the measured hand pose for phase stopping (optional)."""
        return self.canonical.GetInputPort("measured_pose")

    def movement_input_ports(self) -> tuple[InputPort, InputPort]:
        """The two ``movement`` inputs (canonical, transformation): connect both to one counter."""
        return self.canonical.GetInputPort("movement"), self.transformation.GetInputPort("movement")

    def get_desired_pose_output_port(self) -> OutputPort:
        return self.transformation.get_desired_pose_output_port()

    def get_desired_spatial_velocity_output_port(self) -> OutputPort:
        return self.transformation.get_desired_spatial_velocity_output_port()

    def get_desired_spatial_acceleration_output_port(self) -> OutputPort:
        return self.transformation.get_desired_spatial_acceleration_output_port()

    def get_phase_output_port(self) -> OutputPort:
        return self.canonical.get_phase_output_port()


def add_edmp_systems(builder: DiagramBuilder, edmp, dt: float, duration=None, *,
                     error_gain: float = DEFAULT_ERROR_GAIN, rotation_length: float = DEFAULT_ROTATION_LENGTH,
                     name: str = "edmp") -> EdmpSystems:
    """Adds ``{name}_canonical`` (a :class:`CanonicalSystem`) and ``{name}_transformation`` (a
    :class:`PoseTransformationSystem`) to ``builder`` and connects them: phase and phase rate into the
    transformation system, its desired pose back into the canonical system (phase stopping).

    ``duration``: τ (s) of every movement, one per movement, or None (as demonstrated). Left to connect: the goal and start poses, the measured pose (unconnected: no phase stopping) and
    the movement counter (unconnected: one movement from t = 0). ``error_gain`` = 0 turns phase
    stopping off. With phase stopping off, the desired pose after ``AdvanceTo(k·dt)`` is sample k of
    ``edmp.generalize(goal, start, duration, dt)``.
    """
    transformation = builder.AddNamedSystem(f"{name}_transformation",
                                            PoseTransformationSystem(edmp, dt, duration))
    stepper = transformation.stepper
    canonical = builder.AddNamedSystem(f"{name}_canonical", CanonicalSystem(
        transformation.durations, stepper.dt, stepper.alpha_s, error_gain=error_gain,
        rotation_length=rotation_length))
    builder.Connect(canonical.get_phase_output_port(), transformation.GetInputPort("phase"))
    builder.Connect(canonical.get_phase_rate_output_port(), transformation.GetInputPort("phase_rate"))
    builder.Connect(transformation.get_desired_pose_output_port(), canonical.GetInputPort("desired_pose"))
    return EdmpSystems(canonical, transformation)
