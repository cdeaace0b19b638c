"""Mapping human demonstrations into the robot's workspace (paper Sec. 3.2).

One rigid transform is computed from the *first* demonstration, taking its
initial pose to the robot's start pose, and applied unchanged to every
demonstration, so their relative scatter (the variation the model learns) is
kept exactly.

Two placements of the rotation part are offered:

* ``"world"`` (default): pose' = T ∘ pose, T = start_robot ∘ pose_0⁻¹. The
  whole recording is rotated and translated, as if the robot had been where
  the subject was. Motion directions rotate too: if the hand's start
  orientation differs from the gripper's by ~180°, "lift" becomes "lower".
* ``"tool"``: only translation in the world, p' = p + (p_robot − p_0), and a
  constant change of body frame, q' = q ∘ (q_0⁻¹ ∘ q_robot). Motion
  directions in the world are kept; the hand frame is re-labelled as the
  gripper frame. Also rigid and identical for all demonstrations.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from .._validation import as_float_array, as_unit_quaternions
from ..math import quaternion as quat
from ..trajectory import PoseTrajectory

MODES = ("world", "tool")


def align_to_robot_start(
    demonstrations: Sequence[PoseTrajectory], start_position, start_quaternion, mode: str = "world"
) -> list[PoseTrajectory]:
    """All ``demonstrations`` moved by the one rigid transform that takes the first one's
    initial pose to ``(start_position (3,) m, start_quaternion (4,) [w, x, y, z])``.
    """
    if not demonstrations:
        raise ValueError("demonstrations must hold at least one PoseTrajectory")
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}; got {mode!r}")
    p_robot = as_float_array("start_position", start_position, (3,), ndim=1)
    q_robot = as_unit_quaternions("start_quaternion", start_quaternion)
    if q_robot.shape != (4,):
        raise ValueError(f"start_quaternion must have shape (4,); got {q_robot.shape}")
    p0, q0 = demonstrations[0].start_pose
    if mode == "world":
        q_world = quat.multiply(q_robot, quat.conjugate(q0))
        rotation = quat.to_rotation_matrix(q_world)
        translation = p_robot - rotation @ p0
        return [_world(demo, q_world, rotation, translation) for demo in demonstrations]
    q_tool = quat.multiply(quat.conjugate(q0), q_robot)
    return [
        PoseTrajectory(demo.t, demo.position + (p_robot - p0), quat.multiply(demo.quaternion, q_tool))
        for demo in demonstrations
    ]


def _world(demo: PoseTrajectory, q_world: np.ndarray, rotation: np.ndarray, translation: np.ndarray) -> PoseTrajectory:
    return PoseTrajectory(demo.t, demo.position @ rotation.T + translation, quat.multiply(q_world, demo.quaternion))
