"""Putting several demonstrations on one footing before they are merged.

Three steps, each its own function so the learning stage reads as a list:

1. :func:`resample_normalized` puts every demonstration on the same grid of
   normalized time ``u = (t - t_0) / τ_i ∈ [0, 1]`` with the same number of
   samples. A GMM fitted on the raw samples weighs a demonstration by its
   sample count: one recorded at 1000 Hz outweighs one at 50 Hz twenty
   times, and a slower one outweighs a faster one at the same rate. On a
   common grid every demonstration counts once.
2. :func:`check_orientation_spread` refuses demonstrations whose
   orientations cannot be averaged: the average of rotations (chordal or
   Riemannian) is unique and lies among the data only when they fit in a
   geodesic ball of radius below 90° (Afsari 2011, convexity radius of
   SO(3) with the angle metric). Beyond it the mean can end far from every
   demonstration (with a ±120° spread, 29-148° from each).
3. :func:`to_goal_frame` expresses every demonstration relative to where it
   ends: the hand's end position is the position of the object it reaches
   for, and people agree about the grasp much better than about where, in
   the room, the trial ended. Positions are translated so that every end
   position is the mean end position. The spread left is then the spread of
   the *approach*, largest far from the object and vanishing at the grasp,
   which is what the stiffness schedule should follow (stiff where people
   agree). A translation keeps each demonstration's shape, so the mean is
   still an average of demonstrated shapes and generalizes like one.
   Orientations are left as recorded: the cup is round, so the end
   orientation is not the object's, and turning whole orientation paths to
   a common end orientation changes their angle profile in the world
   (measured: leave-one-out PCCc of θ on ADL001DL4 fell from 0.91 to 0.63).
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from ..math import quaternion as quat
from ..trajectory import PoseTrajectory

__all__ = ["resample_normalized", "check_orientation_spread", "goal_offsets", "to_goal_frame", "chordal_mean"]

#: Largest angle (rad) between a demonstration and the demonstrations' mean orientation (module doc, 2).
MAX_ORIENTATION_SPREAD = np.radians(90.0)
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


def check_orientation_spread(quaternions: np.ndarray, max_spread: float = MAX_ORIENTATION_SPREAD) -> None:
    """``ValueError`` naming the demonstrations when, at some normalized time, they are too far apart.

    Args:
        quaternions: ``(N, M, 4)`` on a common grid (from :func:`resample_normalized`).
        max_spread: largest angle (rad) any demonstration may lie from the
            mean orientation at the same normalized time.
    """
    q = np.asarray(quaternions, dtype=float)
    n = q.shape[0]
    if n < 2:
        return
    mean = chordal_mean(np.swapaxes(q, 0, 1))                       # (M, 4)
    angle = quat.angular_distance(q, mean[None])                    # (N, M)
    if angle.max() < max_spread:
        return
    worst = np.argmax(angle.max(axis=1))
    far = [int(i) for i in np.flatnonzero(angle.max(axis=1) >= max_spread)]
    raise ValueError(
        f"the demonstrations' orientations are too far apart to be averaged: demos {far} lie up to "
        f"{np.degrees(angle.max()):.0f}° from the mean orientation (demos[{worst}] at normalized time "
        f"{np.argmax(angle[worst]) / max(q.shape[1] - 1, 1):.2f}), more than "
        f"{np.degrees(max_spread):.0f}°, where an average of rotations stops lying among the data. Check "
        "their hand frames (marker labels, hand side), or learn groups of similar demonstrations separately")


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
    """Positions ``(N, M, 3)`` moved so that the demonstrations end together (module doc, 3).

    ``offsets (N, 3)`` default to :func:`goal_offsets` on a uniform grid.
    """
    if offsets is None:
        offsets = goal_offsets(np.linspace(0.0, 1.0, positions.shape[1]), positions)
    return positions + np.asarray(offsets, dtype=float)[:, None, :]
