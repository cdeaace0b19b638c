"""The measured pose of a frame fixed to a body, from the plant's body poses."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialVelocity
from pydrake.systems.framework import BasicVector, LeafSystem


class FramePoseSensor(LeafSystem):
    """X_WF = X_WB · X_BF of a frame F on body B (e.g. the Panda's grasp frame on its hand).

    .. pydrake_system::

        name: FramePoseSensor
        input_ports:
        - body_poses
        - body_spatial_velocities (optional)
        output_ports:
        - pose
        - spatial_velocity

    - ``body_poses``: ``plant.get_body_poses_output_port()``.
    - ``body_spatial_velocities``: ``plant.get_body_spatial_velocities_output_port()``; only
      ``spatial_velocity`` reads it.
    - ``pose`` (AbstractValue[RigidTransform]): X_WF, from the plant's state
      only, so it feeds controllers and movement systems without a loop.
    - ``spatial_velocity`` (6): [ω; v] of F in the world frame (rad/s, m/s),
      v = v_B + ω × (R_WB p_BF): how fast the frame itself moves.
    """

    def __init__(self, body_index, X_BF: RigidTransform = RigidTransform()):
        """``body_index``: the BodyIndex of B; ``X_BF``: the frame's fixed pose in B."""
        LeafSystem.__init__(self)
        self._body = int(body_index)
        self._X_BF = RigidTransform(X_BF)
        self._poses = self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self.DeclareAbstractOutputPort(
            "pose",
            lambda: AbstractValue.Make(RigidTransform()),
            self._calc_pose,
            prerequisites_of_calc={self._poses.ticket()},
        )
        self._velocities = self.DeclareAbstractInputPort(
            "body_spatial_velocities", AbstractValue.Make([SpatialVelocity()])
        )
        self.DeclareVectorOutputPort(
            "spatial_velocity",
            6,
            self._calc_velocity,
            prerequisites_of_calc={self._poses.ticket(), self._velocities.ticket()},
        )

    def get_pose_output_port(self):
        return self.GetOutputPort("pose")

    def _calc_pose(self, context, output) -> None:
        output.set_value(self._poses.Eval(context)[self._body] @ self._X_BF)

    def get_spatial_velocity_output_port(self):
        return self.GetOutputPort("spatial_velocity")

    def _calc_velocity(self, context, output: BasicVector) -> None:
        V = self._velocities.Eval(context)[self._body]
        R_WB = self._poses.Eval(context)[self._body].rotation()
        omega = V.rotational()
        output.SetFromVector(
            np.concatenate([omega, V.translational() + np.cross(omega, R_WB.multiply(self._X_BF.translation()))])
        )
