"""Putting several demonstrations on one footing before they are merged.

Three steps, each its own function so the learning stage reads as a list:

1. :func:`resample_normalized` puts every demonstration on the same grid of
   normalized time ``u = (t - t_0) / τ_i ∈ [0, 1]`` with the same number of
   samples. A GMM fitted on the raw samples weighs a demonstration by its
   sample count: one recorded at 1000 Hz outweighs one at 50 Hz twenty
   times, and a slower one outweighs a faster one at the same rate. On a
   common grid every demonstration counts once.
2. :func:`to_goal_frame` expresses every demonstration's positions relative
   to where it ends: the hand's end position is the position of the object it
   reaches for, and people agree about the grasp much better than about
   where, in the room, the trial ended. Positions are translated so that
   every end position is the mean end position. The spread left is then the
   spread of the *approach*, largest far from the object and vanishing at
   the grasp, which is what the stiffness schedule should follow (stiff where
   people agree). A translation keeps each demonstration's shape, so the mean
   is still an average of demonstrated shapes and generalizes like one; from
   starts far apart it is a path from their mean start, and the spread at
   the start says how far apart they were.
3. :func:`goal_chart` writes the orientations in the tangent space at the
   demonstrations' mean *goal* orientation: δ_i(u) = log(q̄_g* ⊗ q_i(u)),
   each demonstration on its own continuous branch (an angle beyond 180° is
   kept rather than flipped), and the mean orientation is q̄_g ⊗ exp(mean δ).
   Why there: demonstrations of one task agree at the goal and may start
   anywhere (120° and more apart), where no single chart can hold them
   clear of its singularities and an average of rotations at a fixed time
   stops being unique beyond 90° (Afsari 2011). The goal chart is exact at
   the goal, where they agree and the skill must be precise, and its
   distortion grows only where they disagree anyway; a geodesic approach to
   the goal (a slerp) is a straight line through its origin, so averaging
   approaches gives an approach; each δ_i is continuous in u, so the mean is
   a continuous, sign-consistent path from (the chart's mean of) the starts
   to the common goal, with nothing to initialise or iterate. Near the goal
   it agrees with the Riemannian mean to second order in the spread.
   Orientations are not *turned* onto a common end orientation (the
   rotational analogue of the translation in 2): the cup is round, so the end
   orientation is not the object's, and turning whole orientation paths
   changes their angle profile in the world (measured: leave-one-out PCCc of
   θ on ADL001DL4 fell from 0.91 to 0.63). Demonstrations that end far apart
   are refused before (``edmps_drake.learning.checks``).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ..math import quaternion as quat
from ..trajectory import PoseTrajectory

__all__ = [
    "resample_normalized",
    "goal_offsets",
    "to_goal_frame",
    "chordal_mean",
    "goal_chart",
    "from_goal_chart",
    "merge_coordinates",
]

#: Fraction of the movement over which the demonstrations are superposed (goal_offsets).
END_WINDOW = 0.2


def resample_normalized(demos: Sequence[PoseTrajectory], n_samples: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every demonstration at the same ``n_samples`` normalized times.

    Returns:
        ``u (M,)`` in [0, 1], positions ``(N, M, 3)`` in m and sign-continuous
        unit quaternions ``(N, M, 4)``, linearly interpolated (quaternions
        renormalized, which is within (Δθ)²/8 of slerp for the small steps of
        a sampled demonstration).
    """
    u = np.linspace(0.0, 1.0, int(n_samples))
    positions, quaternions = [], []
    for demo in demos:
        ui = (demo.t - demo.t[0]) / demo.duration
        positions.append(interp_columns(u, ui, demo.position))
        q = interp_columns(u, ui, demo.quaternion)
        quaternions.append(q / np.linalg.norm(q, axis=1, keepdims=True))
    return u, np.stack(positions), np.stack(quaternions)


def interp_columns(x: np.ndarray, xp: np.ndarray, fp: np.ndarray) -> np.ndarray:
    """``np.interp`` of every column of ``fp (len(xp), C)`` at ``x``: ``(len(x), C)``."""
    return np.column_stack([np.interp(x, xp, fp[:, j]) for j in range(fp.shape[1])])


def chordal_mean(quaternions: np.ndarray) -> np.ndarray:
    """Chordal L2 mean ``(..., 4)`` of quaternions ``(..., N, 4)``: the principal eigenvector of Σ q qᵀ."""
    q = np.asarray(quaternions, dtype=float)
    mean = np.linalg.eigh(np.swapaxes(q, -1, -2) @ q)[1][..., -1]
    return mean * np.where(mean[..., :1] < 0.0, -1.0, 1.0)


def goal_offsets(u: np.ndarray, positions: np.ndarray, window: float = END_WINDOW) -> np.ndarray:
    """Translations ``(N, 3)`` that superpose the demonstrations over their final approach.

    Each demonstration is moved by the weighted mean, over the last
    ``window`` of the movement, of its distance to the demonstrations' mean,
    with weights rising linearly to 1 at the end: the weighted least-squares
    translation onto the mean approach, which puts ends together where the
    demonstrations agree at the grasp. A weighted mean rather than the last
    sample, because the noise of the sample(s) used moves the whole
    demonstration and adds its square to the spread everywhere: with the
    last sample that doubles the measured spread of noisy copies, with the
    ramp over the last fifth it adds about 4/(3 n) of the noise variance for
    n samples in the window (6 % at 100 samples per demonstration).
    """
    near = u >= 1.0 - window
    if np.count_nonzero(near) < 2:
        return positions[:, -1, :].mean(axis=0) - positions[:, -1, :]
    weight = u[near] - (1.0 - window)
    weight /= weight.sum()
    residual = positions[:, near, :].mean(axis=0, keepdims=True) - positions[:, near, :]
    return np.einsum("m,nmj->nj", weight, residual)


def to_goal_frame(positions: np.ndarray, offsets: np.ndarray | None = None) -> np.ndarray:
    """Positions ``(N, M, 3)`` moved so that the demonstrations end together (module doc, 2).

    ``offsets (N, 3)`` default to :func:`goal_offsets` on a uniform grid.
    """
    if offsets is None:
        offsets = goal_offsets(np.linspace(0.0, 1.0, positions.shape[1]), positions)
    return positions + np.asarray(offsets, dtype=float)[:, None, :]


def goal_chart(quaternions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The mean goal orientation q̄_g ``(4,)`` and every sample's δ = log(q̄_g* ⊗ q) ``(N, M, 3)`` (module doc, 3).

    Args:
        quaternions: ``(N, M, 4)`` sign-continuous along ``M`` (as from
            :func:`resample_normalized`); the last sample is the goal.

    Each demonstration is put on the cover on which its goal is the shorter
    rotation from q̄_g and followed continuously from there, so δ is
    continuous in u even where a demonstration turns more than 180° away
    from the goal (|δ| > π).
    """
    q = np.asarray(quaternions, dtype=float)
    chart = chordal_mean(q[:, -1])
    relative = quat.multiply(quat.conjugate(chart), q)
    relative *= np.where(relative[:, -1:, :1] < 0.0, -1.0, 1.0)
    return chart, quat.to_rotation_vector(relative)


def from_goal_chart(chart: np.ndarray, rotation_vectors: np.ndarray) -> np.ndarray:
    """Quaternions ``(..., 4)`` q̄_g ⊗ exp(δ) of chart coordinates δ ``(..., 3)``: the inverse of :func:`goal_chart`."""
    return quat.multiply(np.asarray(chart, dtype=float), quat.from_rotation_vector(rotation_vectors))


def merge_coordinates(
    u: np.ndarray, positions: np.ndarray, quaternions: np.ndarray, merge_frame: str = "goal"
) -> tuple[np.ndarray, np.ndarray]:
    """What the demonstrations are merged in: q̄_g ``(4,)`` and ``[position, δ]`` ``(N, M, 6)``.

    Positions ``(N, M, 3)`` moved to the goal frame (``merge_frame="goal"``,
    :func:`to_goal_frame`) or kept as recorded (``"world"``); orientations
    ``(N, M, 4)`` in the chart at their mean goal orientation (:func:`goal_chart`).
    """
    if merge_frame == "goal":
        positions = to_goal_frame(positions, goal_offsets(u, positions))
    chart, rotation = goal_chart(quaternions)
    return chart, np.concatenate([positions, rotation], axis=2)
