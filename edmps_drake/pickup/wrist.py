"""The wrist (joint 7) angle a pick-up's reaches wind to, predicted before simulating.

Which way a reach of nearly a half turn goes is not predicted: :func:`turn_clearance` is its distance from π.

A top grasp's hand yaw is, to first order, joint 1 (which turns the arm
toward the bottle's azimuth) minus joint 7, and every reach turns the hand
the short way from the yaw it starts at to the goal's. So through the pick
order, each reach moves joint 7 by (change of azimuth) − (short-way change of
hand yaw). Measured on seeds 0-2 of the flipped-grasp pick-up: within 0.05 rad
of the simulated joint 7 at every reach's end until a reach reached the limit.

A flipped grasp turns the hand by about π from the demonstrated grasp, so it
puts joint 7 near one end of its ±2.90 rad range: on seeds 0-2 the reaches to
them stalled 2° short of the goal with joint 7 at 2.72-2.75 rad (seeds 0, 2)
or −2.72 (seed 1, whose next reach, turning on the same way, failed too).
"""

from __future__ import annotations

from functools import lru_cache
from typing import Sequence

import numpy as np

from ..systems.robot.panda import HOME_Q

#: The Panda's joint 7 range, ±rad (the robot model's limits).
WRIST_LIMIT = 2.8973
#: Predicted joint-7 margin from the limit a plan needs, rad: the stalled reaches ended 0.15-0.18 rad from it;
#: IK finds the flipped grasps at y > 0.2 m 0.6-0.95 rad from it.
WRIST_MARGIN = 0.5
#: Predicted joint-7 margin (rad) below which a run warns (:func:`~edmps_drake.pickup.run.warn_of_wrist`): flipped
#: reaches stalled at predicted margins 0.09, 0.11 and 0.14 rad and were lifted at 0.13 (once), 0.16 and above.
STALL_MARGIN = 0.15
#: Turn clearance (rad, :func:`turn_clearance`) a plan needs: 15°.
TURN_CLEARANCE = np.radians(10.0)
#: (joint 7 rad, hand yaw rad, hand azimuth rad) at the home configuration, where every pick-up starts.
HOME_WRIST = (float(HOME_Q[6]), 0.0, 0.0)


def _wrap(angle: float) -> float:
    return float(np.mod(angle + np.pi, 2.0 * np.pi) - np.pi)


@lru_cache(maxsize=None)
def _goal_yaw(target) -> float:
    """The hand yaw (rad) of ``target``'s pre-grasp pose, once per target: the planner asks it of the same
    (frozen, hashable) targets for every candidate plan and pick order."""
    from .targets import hand_yaw_of

    return hand_yaw_of(target.pre_grasp_pose[1])


def predicted_wrist_angles(
    targets: Sequence, order: Sequence[int] | None = None, start: tuple[float, float, float] = HOME_WRIST
) -> np.ndarray:
    """Joint 7 (rad) ``(len(order),)`` at the end of each reach, picking ``targets`` (
    :class:`~edmps_drake.pickup.targets.PickupTarget`) in ``order`` (default: as listed) from ``start``."""
    q7, yaw, azimuth = start
    out = []
    for k in range(len(targets)) if order is None else order:
        target = targets[int(k)]
        goal_yaw = _goal_yaw(target)
        goal_azimuth = float(np.arctan2(target.placement[1], target.placement[0]))
        q7 += (goal_azimuth - azimuth) - _wrap(goal_yaw - yaw)
        yaw, azimuth = goal_yaw, goal_azimuth
        out.append(q7)
    return np.array(out)


def hand_turns(
    targets: Sequence, order: Sequence[int] | None = None, start: tuple[float, float, float] = HOME_WRIST
) -> np.ndarray:
    """The short-way turn (rad, -π..π) of the hand's yaw in each reach ``(len(order),)``."""
    yaws = [start[1]] + [_goal_yaw(targets[int(k)]) for k in (range(len(targets)) if order is None else order)]
    return np.array([_wrap(b - a) for a, b in zip(yaws[:-1], yaws[1:])])


def wrist_margin(targets: Sequence, order: Sequence[int] | None = None) -> float:
    """The smallest predicted distance (rad) of joint 7 from its limits over the reaches (negative: beyond)."""
    return float(WRIST_LIMIT - np.max(np.abs(predicted_wrist_angles(targets, order))))


def turn_clearance(targets: Sequence, order: Sequence[int] | None = None) -> float:
    """The smallest distance (rad) of a reach's hand turn from a half turn, where which way the hand turns is
    not the short way's for sure: seed 4's reach turning the hand by 177° the short way turned it by -183°,
    joint 7 to +2.77 rad instead of the predicted -2.21, and stalled at the limit (turns of 176° and 178° on
    seeds 2, 3 went the short way)."""
    return float(np.min(np.pi - np.abs(hand_turns(targets, order))))
