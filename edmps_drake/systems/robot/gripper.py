"""A force-limited width controller for the Panda hand's two fingers."""

from __future__ import annotations

import numpy as np

from pydrake.systems.framework import BasicVector, Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import MatrixGain, Multiplexer, Saturation

from edmps_drake.systems.robot.panda import MAX_FINGER_GAP

#: Command value that opens the hand fully [m].
GRIPPER_OPEN = MAX_FINGER_GAP
#: Command value that closes the hand; on an object it squeezes with the
#: controller's force limit.
GRIPPER_CLOSED = 0.0
#: The law's defaults: squeeze force limit per finger [N], gap and centring stiffness [N/m]
#: (see :class:`PandaGripperController`).
GRIPPER_MAX_FORCE = 40.0
GRIPPER_K_WIDTH = 2000.0
GRIPPER_K_CENTER = 100.0


class PandaGripperController(LeafSystem):
    """Drives the finger gap to a commanded width with a squeeze-force limit.

    .. pydrake_system::

        name: PandaGripperController
        input_ports:
        - hand_state
        - width_command
        output_ports:
        - finger_force

    Ports (SI units):

    - ``hand_state`` (4): [q_left, q_right, v_left, v_right], each finger's
      opening travel [m] and rate [m/s]; the gap between the finger pads is
      q_left + q_right (0 ... 0.08 m).  Connect
      ``plant.get_state_output_port(panda.hand)``.
    - ``width_command`` (1): desired gap between the pads [m].
      :data:`GRIPPER_OPEN` (0.08) opens fully, :data:`GRIPPER_CLOSED` (0)
      closes; on an object narrower than the command's complement the
      fingers stall on it and squeeze with ``max_force``.
    - ``finger_force`` (2): [f_left, f_right] [N], positive opens.  Connect
      to ``plant.get_actuation_input_port(panda.hand)``.

    Law: f_sq = clip(k_width (w_cmd - w), -max_force, max_force) on both
    fingers, plus a weak centring term ∓k_center (q_left - q_right) that
    keeps the fingers symmetric in free motion but lets them settle on an
    object that is slightly off-centre instead of shoving it (an unequal
    stiff coupling is what knocks bottles over).  Damping comes from the
    finger joints' (implicit) viscous damping, see
    :data:`edmps_drake.systems.robot.panda.FINGER_JOINT_DAMPING`.
    """

    def __init__(
        self,
        *,
        max_force: float = GRIPPER_MAX_FORCE,
        k_width: float = GRIPPER_K_WIDTH,
        k_center: float = GRIPPER_K_CENTER,
    ):
        """Args:
        max_force: squeeze (and opening) force limit per finger [N].  40 N
            holds a 0.4 kg bottle by its cap with a safety factor of ~15 at
            μ = 0.9, without crushing anything a real hand would not.
        k_width: gap stiffness [N/m] (saturates 2 cm short of the target).
        k_center: centring stiffness [N/m].
        """
        LeafSystem.__init__(self)
        self._max_force = float(max_force)
        self._k_width = float(k_width)
        self._k_center = float(k_center)
        self._state_port = self.DeclareVectorInputPort("hand_state", 4)
        self._command_port = self.DeclareVectorInputPort("width_command", 1)
        self.DeclareVectorOutputPort("finger_force", 2, self._calc_force)

    def get_hand_state_input_port(self):
        return self._state_port

    def get_width_command_input_port(self):
        return self._command_port

    def get_finger_force_output_port(self):
        return self.get_output_port(0)

    def _calc_force(self, context, output: BasicVector) -> None:
        q_left, q_right = self._state_port.Eval(context)[:2]
        w_cmd = self._command_port.Eval(context)[0]
        f = self._k_width * (w_cmd - (q_left + q_right))
        f = min(self._max_force, max(-self._max_force, f))
        f_center = self._k_center * (q_left - q_right)
        output.SetFromVector(np.array([f - f_center, f + f_center]))


def MakePandaGripperLaw(
    *, max_force: float = GRIPPER_MAX_FORCE, k_width: float = GRIPPER_K_WIDTH, k_center: float = GRIPPER_K_CENTER
) -> Diagram:
    """:class:`PandaGripperController`'s law as a Diagram of Drake's C++ primitives (two gains, a
    saturation): the same ports (``hand_state``, ``width_command`` in; ``finger_force`` out) and the same
    forces (to rounding), without a Python call at every plant step.
    """
    builder = DiagramBuilder()
    # [w_cmd, q_l, q_r, v_l, v_r]
    inputs = builder.AddSystem(Multiplexer([1, 4]))
    builder.ExportInput(inputs.get_input_port(1), "hand_state")
    builder.ExportInput(inputs.get_input_port(0), "width_command")
    squeeze = builder.AddSystem(MatrixGain(np.array([[k_width, -k_width, -k_width, 0.0, 0.0]])))
    limit = builder.AddSystem(Saturation([-float(max_force)], [float(max_force)]))
    builder.Connect(inputs.get_output_port(), squeeze.get_input_port())
    builder.Connect(squeeze.get_output_port(), limit.get_input_port())
    # [f_sq, w_cmd, q_l, q_r, v_l, v_r] -> [f_sq - k_c (q_l - q_r), f_sq + k_c (q_l - q_r)]
    both = builder.AddSystem(Multiplexer([1, 5]))
    builder.Connect(limit.get_output_port(), both.get_input_port(0))
    builder.Connect(inputs.get_output_port(), both.get_input_port(1))
    k = float(k_center)
    fingers = builder.AddSystem(MatrixGain(np.array([[1.0, 0.0, -k, k, 0.0, 0.0], [1.0, 0.0, k, -k, 0.0, 0.0]])))
    builder.Connect(both.get_output_port(), fingers.get_input_port())
    builder.ExportOutput(fingers.get_output_port(), "finger_force")
    diagram = builder.Build()
    diagram.set_name("gripper_law")
    return diagram
