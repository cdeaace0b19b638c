"""The measured pose of a frame fixed to a body, from the plant's body poses."""

from __future__ import annotations

from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem


class FramePoseSensor(LeafSystem):
    """X_WF = X_WB · X_BF of a frame F on body B (e.g. the Panda's grasp frame on its hand).

    .. pydrake_system::

        name: FramePoseSensor
        input_ports:
        - body_poses
        output_ports:
        - pose

    - ``body_poses``: ``plant.get_body_poses_output_port()``.
    - ``pose`` (AbstractValue[RigidTransform]): X_WF, from the plant's state
      only, so it feeds controllers and movement systems without a loop.
    """

    def __init__(self, body_index, X_BF: RigidTransform = RigidTransform()):
        """``body_index``: the BodyIndex of B; ``X_BF``: the frame's fixed pose in B."""
        LeafSystem.__init__(self)
        self._body = int(body_index)
        self._X_BF = RigidTransform(X_BF)
        self._poses = self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self.DeclareAbstractOutputPort("pose", lambda: AbstractValue.Make(RigidTransform()), self._calc_pose,
                                       prerequisites_of_calc={self._poses.ticket()})

    def get_pose_output_port(self):
        return self.GetOutputPort("pose")

    def _calc_pose(self, context, output) -> None:
        output.set_value(self._poses.Eval(context)[self._body] @ self._X_BF)
