"""Assembles the EDMP's position, angle θ and axis v into the controller's desired pose, twist and acceleration."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from pydrake.common.eigen_geometry import AngleAxis
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from edmps_drake.dmp.stepper import AxisOutput, CartesianOutput
from edmps_drake.systems.edmp_component import pose_transform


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

    Inputs: the outputs of a :class:`CartesianTransformationSystem` and an
    :class:`AxisTransformationSystem` (same names), and ``sample_time`` (1, s),
    the time their values describe. The composition is ``EDMPStepper.compose``
    (ω = θ̇ v + sin θ v̇ + (1 - cos θ) v × v̇ and its derivative, rotated by the
    reference), computed once per change of the inputs.

    Outputs, world frame, the conventions of ``CartesianImpedanceController``:
    ``desired_pose`` X_WG, ``desired_spatial_velocity`` [ω (rad/s); v (m/s)],
    ``desired_spatial_acceleration`` [ω̇ (rad/s²); a (m/s²)], taken from the
    sample time to the context time t by their second-order Taylor expansion
    — exact at the sample times, smooth in between for a controller that runs
    faster than the movement systems.
    """

    def __init__(self, stepper):
        """``stepper``: an ``EDMPStepper`` of the EDMP (for its reference orientation and ``compose``)."""
        LeafSystem.__init__(self)
        self._stepper = stepper
        sizes = (("position", 3), ("velocity", 3), ("acceleration", 3), ("angle", 1), ("angle_rate", 1),
                 ("angle_acceleration", 1), ("axis", 3), ("axis_rate", 3), ("axis_acceleration", 3),
                 ("sample_time", 1))
        self._inputs = {name: self.DeclareVectorInputPort(name, size) for name, size in sizes}
        value_inputs = {port.ticket() for name, port in self._inputs.items() if name != "sample_time"}
        self._pose_cache = self.DeclareCacheEntry(
            "composed pose", ValueProducer(allocate=lambda: AbstractValue.Make(None), calc=self._calc_composed),
            value_inputs)
        depends = {self._pose_cache.ticket(), self._inputs["sample_time"].ticket(), self.time_ticket()}
        self.DeclareAbstractOutputPort("desired_pose", lambda: AbstractValue.Make(RigidTransform()),
                                       self._calc_pose, prerequisites_of_calc=depends)
        self.DeclareVectorOutputPort("desired_spatial_velocity", 6, self._calc_velocity, prerequisites_of_calc=depends)
        self.DeclareVectorOutputPort("desired_spatial_acceleration", 6, self._calc_acceleration,
                                     prerequisites_of_calc={self._pose_cache.ticket()})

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
        cartesian = CartesianOutput(get("position"), get("velocity"), get("acceleration"), float(get("angle")[0]),
                                    float(get("angle_rate")[0]), float(get("angle_acceleration")[0]))
        axis = AxisOutput(get("axis"), get("axis_rate"), get("axis_acceleration"))
        out = self._stepper.compose(cartesian, axis)
        # The rotation matrix once per movement update, not at every controller step.
        value.set_value(_Pose(out.position, out.velocity, out.acceleration, out.angular_velocity,
                              out.angular_acceleration, pose_transform(out.position, out.quaternion).rotation()))

    def _lead(self, context) -> float:
        """t - t_k (s): how far the context time is from the sample time (in (-dt, 0] in a simulation)."""
        return context.get_time() - float(self._value(context, "sample_time")[0])

    def _calc_pose(self, context, output) -> None:
        out, h = self._pose_cache.Eval(context), self._lead(context)
        rotation = out.angular_velocity * h + 0.5 * out.angular_acceleration * h * h
        R = out.rotation
        angle = float(np.sqrt(rotation @ rotation))
        if angle > 0.0:
            R = RotationMatrix(AngleAxis(angle, rotation / angle)) @ R
        output.set_value(RigidTransform(R, out.position + out.velocity * h + 0.5 * out.acceleration * h * h))

    def _calc_velocity(self, context, output: BasicVector) -> None:
        out, h = self._pose_cache.Eval(context), self._lead(context)
        output.SetFromVector(np.concatenate([out.angular_velocity + out.angular_acceleration * h,
                                             out.velocity + out.acceleration * h]))

    def _calc_acceleration(self, context, output: BasicVector) -> None:
        out = self._pose_cache.Eval(context)
        output.SetFromVector(np.concatenate([out.angular_acceleration, out.acceleration]))
