"""Seeded synthetic pick-up demonstrations, as markers and as ground-truth poses.

Each demonstration: the hand rests, reaches from the start to the goal along
a lifted arc (a via point above the straight line) with a minimum-jerk time
profile (bell-shaped speed, at rest at both ends), rotates about an oblique
axis on the way, and rests again. Variation between demonstrations, like a
human repeating a task: duration ±15 %, start scatter ~1 cm / ~2°, goal
scatter ~2 cm / ~3°, arc height 5-9 cm and a sideways bow of ~1.5 cm, and a
rotation angle within ±8° of the nominal one.

The hand carries a rigid 4-marker cluster with a non-orthogonal,
non-planar layout (like the VICON ``HAN1-4`` cluster) labelled so that
:func:`edmps_drake.mocap.hand_frame.hand_cluster` applies; the layout is
chosen so that this preset, on noise-free markers, gives back exactly the
ground-truth pose. Markers get 1 mm white noise and a few short gaps, so
the whole pipeline (gaps, smoothing, hand frame, segmentation) runs on them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import as_pose, check_positive
from ..math import quaternion as quat
from ..reference import minimum_jerk
from ..trajectory import PoseTrajectory
from .hand_frame import HandFrameSpec, hand_cluster
from .markers import MarkerTrajectories

#: Default scene (robot-like workspace, m): start on the table to the right,
#: goal further out and lower. The start orientation points a gripper-like
#: z axis down (180° about x, turned 20° about the vertical), so rotation
#: angles stay far from 0 where the rotation axis is undefined.
DEFAULT_START_POSITION = np.array([0.35, -0.25, 0.25])
DEFAULT_GOAL_POSITION = np.array([0.55, 0.05, 0.12])
DEFAULT_START_QUATERNION = quat.multiply(
    quat.from_angle_axis(np.radians(20.0), np.array([0.0, 0.0, 1.0])),
    quat.from_angle_axis(np.pi, np.array([1.0, 0.0, 0.0])),
)
#: Nominal rotation of the hand during the reach: 55° about an oblique body axis.
DEFAULT_REACH_ROTATION = np.radians(55.0) * np.array([0.3, 0.5, 0.81]) / np.linalg.norm([0.3, 0.5, 0.81])

NOMINAL_DURATION_S = 1.0
DURATION_SPREAD = 0.15
START_SCATTER_M, START_SCATTER_RAD = 0.01, np.radians(2.0)
GOAL_SCATTER_M, GOAL_SCATTER_RAD = 0.02, np.radians(3.0)
ARC_HEIGHT_RANGE_M = (0.05, 0.09)
BOW_SCATTER_M = 0.015
ROTATION_ANGLE_SPREAD_RAD = np.radians(8.0)

#: Cluster layout in the hand frame (HAN1 radial-proximal, HAN2 ulnar-
#: proximal, HAN3 ulnar-distal, HAN4 radial-distal). HAN4 is fixed by the
#: others so the hand_cluster preset's x direction is exactly +x and its y
#: direction lies in the xy plane; diagonal pairs sit at different heights,
#: so the cluster is not planar and its edges are not orthogonal. The
#: layout is in mm and scaled by 1.5 (edges 48-77 mm, a typical rigid plate;
#: the VICON HAN cluster is 29-57 mm): with 1 mm noise on the smaller real
#: layout a Gram–Schmidt frame would be ~1.1° noisy even after smoothing.
_LAYOUT_MM = np.array([[-24.0, -16.0, 3.0], [27.0, -14.0, -4.0], [13.0, 15.0, 3.0], [-19.0, 17.0, -4.0]])
CLUSTER_LAYOUT = (_LAYOUT_MM - _LAYOUT_MM.mean(axis=0)) * 1.5e-3


@dataclass(frozen=True)
class SyntheticDemos:
    """Synthetic demonstrations.

    Attributes:
        markers: per demonstration, the noisy cluster markers (m, with gaps).
        poses: per demonstration, the ground-truth hand pose at every frame.
        spec: the hand-frame preset that recovers ``poses`` from ``markers``.
        motion: per demonstration, ``(start, stop)`` sample indices of the reach.
    """

    markers: list[MarkerTrajectories]
    poses: list[PoseTrajectory]
    spec: HandFrameSpec
    motion: list[tuple[int, int]]


def synthetic_pickup_demonstrations(
    n_demos: int = 5,
    seed: int = 0,
    start_pose=None,
    goal_pose=None,
    frame_rate: float = 100.0,
    rest_s: float = 0.3,
    noise_m: float = 0.001,
    gaps_per_demo: int = 2,
) -> SyntheticDemos:
    """``n_demos`` seeded pick-up demonstrations (see module doc).

    Args:
        start_pose, goal_pose: nominal ``(position (3,) m, quaternion (4,))``;
            defaults are the scene above (goal = start rotated 55°).
        frame_rate: marker sampling rate, Hz.
        rest_s: time at rest before and after each reach, s.
        noise_m: standard deviation of the white marker noise, m.
        gaps_per_demo: number of short (2-6 frame) gaps put in random markers.
    """
    if int(n_demos) != n_demos or n_demos < 1:
        raise ValueError(f"n_demos must be a positive integer; got {n_demos}")
    frame_rate, rest_s = check_positive("frame_rate", frame_rate), check_positive("rest_s", rest_s)
    if noise_m < 0 or gaps_per_demo < 0:
        raise ValueError(f"noise_m and gaps_per_demo must be >= 0; got {noise_m}, {gaps_per_demo}")
    p_start, q_start = as_pose("start_pose", start_pose, (DEFAULT_START_POSITION, DEFAULT_START_QUATERNION))
    default_goal = (DEFAULT_GOAL_POSITION, quat.multiply(q_start, quat.from_rotation_vector(DEFAULT_REACH_ROTATION)))
    p_goal, q_goal = as_pose("goal_pose", goal_pose, default_goal)
    reach_rotation = quat.to_rotation_vector(_shortest(quat.multiply(quat.conjugate(q_start), q_goal)))
    rng = np.random.default_rng(seed)
    spec = hand_cluster("R")
    demos = [
        _demo(rng, k, p_start, q_start, p_goal, reach_rotation, frame_rate, rest_s, noise_m, gaps_per_demo)
        for k in range(int(n_demos))
    ]
    return SyntheticDemos(
        markers=[d[0] for d in demos], poses=[d[1] for d in demos], spec=spec, motion=[d[2] for d in demos]
    )


def _shortest(q: np.ndarray) -> np.ndarray:
    return q if q[0] >= 0.0 else -q


def _random_rotation(rng: np.random.Generator, sigma_rad: float) -> np.ndarray:
    return quat.from_rotation_vector(rng.normal(0.0, sigma_rad, 3))


def _demo(rng, k, p_start, q_start, p_goal, reach_rotation, frame_rate, rest_s, noise_m, gaps_per_demo):
    duration = NOMINAL_DURATION_S * (1.0 + rng.uniform(-DURATION_SPREAD, DURATION_SPREAD))
    start = p_start + rng.normal(0.0, START_SCATTER_M, 3)
    goal = p_goal + rng.normal(0.0, GOAL_SCATTER_M, 3)
    q0 = quat.multiply(q_start, _random_rotation(rng, START_SCATTER_RAD))
    angle = np.linalg.norm(reach_rotation) + rng.uniform(-ROTATION_ANGLE_SPREAD_RAD, ROTATION_ANGLE_SPREAD_RAD)
    axis = quat.to_rotation_vector(
        quat.multiply(quat.from_rotation_vector(reach_rotation), _random_rotation(rng, GOAL_SCATTER_RAD))
    )
    rotation = angle * axis / np.linalg.norm(axis)
    height, bow = rng.uniform(*ARC_HEIGHT_RANGE_M), rng.normal(0.0, BOW_SCATTER_M)

    n_rest, n_move = int(round(rest_s * frame_rate)), int(round(duration * frame_rate))
    t = np.arange(2 * n_rest + n_move + 1) / frame_rate
    s = minimum_jerk((t - t[n_rest]) / (n_move / frame_rate))
    position = _arc(start, goal, s, height, bow)
    quaternion = quat.multiply(q0, quat.from_rotation_vector(s[:, None] * rotation))
    pose = PoseTrajectory(t, position, quaternion)

    markers = position[:, None, :] + np.einsum("mij,lj->mli", pose.rotation_matrix, CLUSTER_LAYOUT)
    markers = markers + rng.normal(0.0, noise_m, markers.shape)
    _punch_gaps(rng, markers, gaps_per_demo, n_rest, n_rest + n_move)
    labels = [f"SYN:RHAN{i}" for i in range(1, 5)]
    trajectories = MarkerTrajectories(t, labels, markers, source=f"synthetic pick-up demo {k}")
    return trajectories, pose, (n_rest, n_rest + n_move + 1)


def _arc(start: np.ndarray, goal: np.ndarray, s: np.ndarray, height: float, bow: float) -> np.ndarray:
    """Straight line lifted by ``height`` and bowed sideways by ``bow`` at mid-path (the via point)."""
    line = start + s[:, None] * (goal - start)
    horizontal = np.array([goal[1] - start[1], start[0] - goal[0], 0.0])
    side = horizontal / max(np.linalg.norm(horizontal), 1e-9)
    bump = np.sin(np.pi * s)[:, None]
    return line + bump * (height * np.array([0.0, 0.0, 1.0]) + bow * side)


def _punch_gaps(rng, markers: np.ndarray, n_gaps: int, first: int, last: int) -> None:
    for _ in range(n_gaps):
        length = int(rng.integers(2, 7))
        begin = int(rng.integers(first, max(first + 1, last - length)))
        markers[begin : begin + length, int(rng.integers(markers.shape[1]))] = np.nan
