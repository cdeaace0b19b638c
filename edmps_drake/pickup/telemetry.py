"""Everything a pick-up run is judged by, as one vector signal for a VectorLogSink (the log lives in the Context)."""

from __future__ import annotations

from typing import Sequence

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem, OutputPort
from pydrake.systems.primitives import LogVectorOutput, VectorLogSink

from ..systems.pose import pose_vectors


def telemetry_layout(n_bodies: int) -> dict[str, slice]:
    """Slices of the ``signals`` vector: hand / desired pose (p 3, q 4), phase, stiffness (6), target,
    stage, the current stage's goal (p 3, q 4) and the poses (p 3, q 4) of ``n_bodies`` watched bodies
    (``bodies``, flattened); then the measured forces: the left and right fingers' normal contact force on
    the bottles (``grip_force``, 2, N), the bottles' on the floor (``floor_force``, 1, N), and the arm's
    state (q, v: 14), the controller's actual joint torques (``arm_torque``, 7, N·m) and the gripper's
    commanded finger gap (``width_command``, 1, m): with the arm state, what a replay of the run needs."""
    sizes = (
        ("hand_position", 3),
        ("hand_quaternion", 4),
        ("desired_position", 3),
        ("desired_quaternion", 4),
        ("phase", 1),
        ("stiffness", 6),
        ("target_index", 1),
        ("stage", 1),
        ("goal_position", 3),
        ("goal_quaternion", 4),
        ("bodies", 7 * n_bodies),
        ("grip_force", 2),
        ("floor_force", 1),
        ("arm_state", 14),
        ("arm_torque", 7),
        ("width_command", 1),
    )
    layout, start = {}, 0
    for name, size in sizes:
        layout[name] = slice(start, start + size)
        start += size
    return layout


class PickupTelemetry(LeafSystem):
    """Packs the measured and commanded hand poses, the phase, the stiffness, the target, the stage, the
    stage's goal and the poses of the watched bodies (the bottles) into one vector.

    .. pydrake_system::

        name: PickupTelemetry
        input_ports:
        - hand_pose
        - desired_pose
        - phase
        - stiffness
        - target
        - stage
        - goal_pose
        - body_poses
        - contact_forces
        - arm_state
        - arm_torque
        - width_command
        output_ports:
        - signals

    ``contact_forces`` (3, N): a :class:`~edmps_drake.pickup.forces.ContactForceSensor`'s left finger,
    right finger (on the bottles) and bottles-on-floor normal forces; ``arm_state`` (14): the plant's
    arm state; ``arm_torque`` (7): the controller's output; ``width_command`` (1, m): the gripper's command.

    Layout: :func:`telemetry_layout`. Quaternions are [w, x, y, z] of
    either sign: compare them up to sign.
    """

    def __init__(self, watched_bodies: Sequence):
        LeafSystem.__init__(self)
        self._bodies = [int(b) for b in watched_bodies]
        self.layout = telemetry_layout(len(self._bodies))
        size = self.layout["width_command"].stop
        self._hand = self.DeclareAbstractInputPort("hand_pose", AbstractValue.Make(RigidTransform()))
        self._desired = self.DeclareAbstractInputPort("desired_pose", AbstractValue.Make(RigidTransform()))
        self._phase = self.DeclareVectorInputPort("phase", 1)
        self._stiffness = self.DeclareVectorInputPort("stiffness", 6)
        self._target = self.DeclareVectorInputPort("target", 1)
        self._stage = self.DeclareVectorInputPort("stage", 1)
        self._goal = self.DeclareAbstractInputPort("goal_pose", AbstractValue.Make(RigidTransform()))
        self._poses = self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self._contact_forces = self.DeclareVectorInputPort("contact_forces", 3)
        self._arm_state = self.DeclareVectorInputPort("arm_state", 14)
        self._arm_torque = self.DeclareVectorInputPort("arm_torque", 7)
        self._width = self.DeclareVectorInputPort("width_command", 1)
        self.DeclareVectorOutputPort("signals", size, self._calc)

    def _calc(self, context, output: BasicVector) -> None:
        poses = self._poses.Eval(context)
        parts = [
            *pose_vectors(self._hand.Eval(context)),
            *pose_vectors(self._desired.Eval(context)),
            self._phase.Eval(context),
            self._stiffness.Eval(context),
            self._target.Eval(context),
            self._stage.Eval(context),
            *pose_vectors(self._goal.Eval(context)),
        ]
        parts += [np.concatenate(pose_vectors(poses[b])) for b in self._bodies]
        parts += [
            self._contact_forces.Eval(context),
            self._arm_state.Eval(context),
            self._arm_torque.Eval(context),
            self._width.Eval(context),
        ]
        output.SetFromVector(np.concatenate(parts))


def add_telemetry_log(builder: DiagramBuilder, signals: OutputPort, period: float = 0.01) -> VectorLogSink:
    """A VectorLogSink sampling ``signals`` every ``period`` s; read it with ``sink.FindLog(root_context)``."""
    return LogVectorOutput(signals, builder, publish_period=period)
