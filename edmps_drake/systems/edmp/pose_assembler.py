"""Assembles the EDMP's position, angle θ and axis v into the controller's desired pose, twist and acceleration."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from edmps_drake.dmp.stepper import AxisOutput, CartesianOutput
from edmps_drake.systems.pose import pose_transform


class _Pose(NamedTuple):
    """A composed ``StepOutput`` and its orientation as a RotationMatrix."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    angular_velocity: np.ndarray
    angular_acceleration: np.ndarray
    rotation: RotationMatrix


class PoseAssembler(LeafSystem):
    """Composes the pose q = q_ref ⊗ [cos θ/2, sin θ/2 v], p and their rates, at the context time.

    .. pydrake_system::

        name: PoseAssembler
        input_ports:
        - position
        - velocity
        - acceleration
        - angle
        - angle_rate
        - angle_acceleration
        - axis
        - axis_rate
        - axis_acceleration
        - sample_time
        output_ports:
        - desired_pose
        - desired_spatial_velocity
        - desired_spatial_acceleration
        - sample_time

    Inputs: the outputs of a :class:`CartesianTransformationSystem` and an
    :class:`AxisTransformationSystem` (same names), and ``sample_time`` (1, s),
    the time their values describe. The composition is ``EDMPStepper.compose``
    (ω = θ̇ v + sin θ v̇ + (1 - cos θ) v × v̇ and its derivative, rotated by the
    reference), computed once per change of the inputs.

    Outputs, world frame, the conventions of ``CartesianImpedanceController``:
    ``desired_pose`` X_WG, ``desired_spatial_velocity`` [ω (rad/s); v (m/s)],
    ``desired_spatial_acceleration`` [ω̇ (rad/s²); a (m/s²)], all at
    ``sample_time`` (passed through): they change at updates only. A
    controller that runs faster takes them to its own time (the
    ``reference_time`` input of ``CartesianImpedanceController``).
    """

    def __init__(self, stepper):
        """``stepper``: an ``EDMPStepper`` of the EDMP (for its reference orientation and ``compose``)."""
        LeafSystem.__init__(self)
        self._stepper = stepper
        sizes = (
            ("position", 3),
            ("velocity", 3),
            ("acceleration", 3),
            ("angle", 1),
            ("angle_rate", 1),
            ("angle_acceleration", 1),
            ("axis", 3),
            ("axis_rate", 3),
            ("axis_acceleration", 3),
            ("sample_time", 1),
        )
        self._inputs = {name: self.DeclareVectorInputPort(name, size) for name, size in sizes}
        value_inputs = {port.ticket() for name, port in self._inputs.items() if name != "sample_time"}
        self._pose_cache = self.DeclareCacheEntry(
            "composed pose",
            ValueProducer(allocate=lambda: AbstractValue.Make(None), calc=self._calc_composed),
            value_inputs,
        )
        depends = {self._pose_cache.ticket()}
        self.DeclareAbstractOutputPort(
            "desired_pose", lambda: AbstractValue.Make(RigidTransform()), self._calc_pose, prerequisites_of_calc=depends
        )
        self.DeclareVectorOutputPort("desired_spatial_velocity", 6, self._calc_velocity, prerequisites_of_calc=depends)
        self.DeclareVectorOutputPort(
            "desired_spatial_acceleration", 6, self._calc_acceleration, prerequisites_of_calc=depends
        )
        self.DeclareVectorOutputPort(
            "sample_time", 1, self._calc_sample_time, prerequisites_of_calc={self._inputs["sample_time"].ticket()}
        )

    def get_desired_pose_output_port(self):
        return self.GetOutputPort("desired_pose")

    def get_desired_spatial_velocity_output_port(self):
        return self.GetOutputPort("desired_spatial_velocity")

    def get_desired_spatial_acceleration_output_port(self):
        return self.GetOutputPort("desired_spatial_acceleration")

    def _value(self, context, name: str) -> np.ndarray:
        return self._inputs[name].Eval(context)

    def _calc_composed(self, context, value) -> None:
        get = lambda name: self._value(context, name)  # noqa: E731
        cartesian = CartesianOutput(
            get("position"),
            get("velocity"),
            get("acceleration"),
            float(get("angle")[0]),
            float(get("angle_rate")[0]),
            float(get("angle_acceleration")[0]),
        )
        axis = AxisOutput(get("axis"), get("axis_rate"), get("axis_acceleration"))
        out = self._stepper.compose(cartesian, axis)
        # The rotation matrix once per movement update, not at every controller step.
        value.set_value(
            _Pose(
                out.position,
                out.velocity,
                out.acceleration,
                out.angular_velocity,
                out.angular_acceleration,
                pose_transform(out.position, out.quaternion).rotation(),
            )
        )

    def _calc_pose(self, context, output) -> None:
        out = self._pose_cache.Eval(context)
        output.set_value(RigidTransform(out.rotation, out.position))

    def _calc_velocity(self, context, output: BasicVector) -> None:
        out = self._pose_cache.Eval(context)
        output.SetFromVector(np.concatenate([out.angular_velocity, out.velocity]))

    def _calc_acceleration(self, context, output: BasicVector) -> None:
        out = self._pose_cache.Eval(context)
        output.SetFromVector(np.concatenate([out.angular_acceleration, out.acceleration]))

    def _calc_sample_time(self, context, output: BasicVector) -> None:
        output.SetAtIndex(0, float(self._value(context, "sample_time")[0]))
