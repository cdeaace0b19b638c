"""The timing of a demonstration: its sampling, the pauses in it, and the uniform grid the systems are fitted on.

A robot log is sampled at a nominal rate with jitter, drops samples, and
holds still while the operator thinks. The path fit constrains the rollout
only where there are samples, so inside a long gap of the timestamps the
basis functions are free to swing. :func:`prepare` therefore gives the
systems a demonstration on a uniform grid (the typical period of the log),
interpolated in time with a shape-preserving (PCHIP) interpolant: it passes
through every sample, and between two samples it never leaves the range they
span, so the arm that held still across a gap holds still on the grid too
(a cubic spline would overshoot there, a linear one would put corners into
every jittered sample). Quaternions are interpolated component-wise on the
sign-continuous samples and renormalized: between the close samples of a log
that stays next to the geodesic, and a held orientation stays held too.

A **hold** is a stretch of at least :data:`MIN_PAUSE` s inside the movement
(not at its start or end, where every demonstration is at rest) in which the
pose stays within :data:`HOLD_POSITION` m and :data:`HOLD_ROTATION` rad (or
2 % of how far the demonstration gets from its start, if smaller) of the held
pose, the one in its middle; with samples during it or without (a dropped
stream). ``pauses="remove"``
takes the holds out of the timeline: a hold [t_a, t_b] becomes the instant
t_a and every later sample moves t_b - t_a earlier.

Units SI (s, m, rad); quaternions [w, x, y, z].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import PchipInterpolator

from ..math import quaternion as quat
from ..trajectory import PoseTrajectory
from .grid import check_demonstration

#: Shortest hold counted as a pause, s.
MIN_PAUSE = 0.4
#: How far the pose may move during a hold, m and rad (or 2 % of the demonstration's reach, if smaller).
HOLD_POSITION = 3e-3
HOLD_ROTATION = np.radians(1.0)
_HOLD_FRACTION = 0.02
#: Time over which stillness is judged at each sample, s (longer than the noise of a few samples).
_STILL_WINDOW = 0.25
#: Relative tolerance of the period under which sample times count as uniform (the path fit's own test).
_UNIFORM = 1e-9


class TimingWarning(UserWarning):
    """The demonstration's timing shapes the model: pauses kept in it (module doc)."""


@dataclass(frozen=True)
class Sampling:
    """How a demonstration is sampled, and its holds (module doc).

    ``period``: median sample period, s; ``largest_gap``: longest step, s,
    starting at ``largest_gap_at`` s (from the first sample); ``irregularity``:
    the largest |step / period - 1| (0 for uniform samples); ``holds``:
    ``(K, 2)`` start and end of each hold, s from the first sample.
    """

    period: float
    largest_gap: float
    largest_gap_at: float
    irregularity: float
    holds: np.ndarray

    @property
    def uniform(self) -> bool:
        """Whether the path fit takes the samples as they are (irregularity 0)."""
        return self.irregularity == 0.0

    @property
    def hold_time(self) -> float:
        """Total duration of the holds, s."""
        return float(np.sum(self.holds[:, 1] - self.holds[:, 0]))


def inspect(trajectory: PoseTrajectory) -> Sampling:
    """The :class:`Sampling` of a demonstration. O(M)."""
    t = trajectory.t - trajectory.t[0]
    steps = np.diff(t)
    # Exactly 0 where the path fit takes the samples as uniform: every step within 1e-9·max(τ, 1) of τ / steps.
    uniform = _is_uniform(t)
    period = t[-1] / len(steps) if uniform else float(np.median(steps))
    irregularity = 0.0 if uniform else float(np.abs(steps / period - 1.0).max())
    k = int(np.argmax(steps))
    return Sampling(
        period, float(steps[k]), float(t[k]), irregularity, detect_holds(t, trajectory.position, trajectory.quaternion)
    )


def detect_holds(
    t: np.ndarray, position: np.ndarray, quaternion: np.ndarray, min_duration: float = MIN_PAUSE
) -> np.ndarray:
    """Holds ``(K, 2)`` (start, end in the units of ``t``) of samples ``t (M,)``, ``position (M, 3)``,
    sign-continuous ``quaternion (M, 4)`` (module doc). Vectorized; a loop only over candidate stretches."""
    tol_p, tol_r = _tolerances(position, quaternion)
    m = len(t)
    # Sample k is still when the first sample _STILL_WINDOW s later (the next one, across a gap)
    # is where k is; the stretch k..j(k) is then covered by a hold candidate.
    j = np.searchsorted(t, t + _STILL_WINDOW)
    inside = j < m
    j = np.minimum(j, m - 1)
    # Rotations within tol_r of each other: |q_j · q_k| >= cos(tol_r / 2) (no quaternion product).
    cos_half = np.cos(0.5 * tol_r)
    moved = position[j] - position
    still = np.flatnonzero(inside & (np.einsum("ij,ij->i", moved, moved) <= tol_p**2))
    # Few samples are still while the arm moves: the rotations only there.
    still = still[np.abs(np.einsum("ij,ij->i", quaternion[j[still]], quaternion[still])) >= cos_half]
    if not len(still):
        return np.zeros((0, 2))
    # Merge the stretches [k, j(k)] of the still samples (in order of k) into runs.
    reach = np.maximum.accumulate(j[still])
    breaks = np.flatnonzero(still[1:] > reach[:-1])
    starts = still[np.concatenate([[0], breaks + 1])]
    ends = reach[np.concatenate([breaks, [len(still) - 1]])]
    holds = []
    for a, b in zip(starts, ends):
        # The held pose is the one at the middle of the run; the hold, the samples around it within the
        # tolerances of it (a slow approach or departure covered by the run is not part of it).
        c = a + int(np.argmin(np.abs(t[a : b + 1] - 0.5 * (t[a] + t[b]))))
        near = (
            np.einsum("ij,ij->i", position[a : b + 1] - position[c], position[a : b + 1] - position[c]) <= tol_p**2
        ) & (np.abs(quaternion[a : b + 1] @ quaternion[c]) >= cos_half)
        away = np.flatnonzero(~near) + a
        first = away[away < c].max(initial=a - 1) + 1
        last = away[away > c].min(initial=b + 1) - 1
        # Inside the movement only (every demonstration starts and ends at rest), and long enough.
        if first > 0 and last < m - 1 and t[last] - t[first] >= min_duration:
            holds.append((t[first], t[last]))
    return np.array(holds, dtype=float).reshape(-1, 2)


def _tolerances(position: np.ndarray, quaternion: np.ndarray) -> tuple[float, float]:
    """(m, rad) a hold may move: the absolute limits, or 2 % of how far the demonstration gets from its
    start pose (distance, angle) if smaller."""
    reach = np.sqrt(np.einsum("ij,ij->i", position - position[0], position - position[0]).max())
    turn = float(quat.angular_distance(quaternion[0], quaternion).max())
    # The floor keeps a still coordinate (a constant position) still against rounding.
    return (min(HOLD_POSITION, _HOLD_FRACTION * reach) + 1e-12, min(HOLD_ROTATION, _HOLD_FRACTION * turn) + 1e-12)


def rotation_steps(quaternion: np.ndarray) -> np.ndarray:
    """Angles (rad) between successive unit quaternions ``(M, 4)`` -> ``(M - 1,)``."""
    return quat.angular_distance(quaternion[:-1], quaternion[1:])


def time_map(t: np.ndarray, holds: np.ndarray) -> np.ndarray:
    """Times ``t`` (s from the first sample) on the timeline without the ``holds`` ``(K, 2)``:
    a time inside a hold maps to its start, a later one moves earlier by the hold's duration."""
    t = np.asarray(t, dtype=float)
    if len(holds) == 0:
        return t.copy()
    return t - np.clip(t[..., None] - holds[:, 0], 0.0, holds[:, 1] - holds[:, 0]).sum(axis=-1)


def prepare(trajectory: PoseTrajectory, sampling: Sampling, pauses: str) -> tuple[PoseTrajectory, bool]:
    """(The demonstration the systems are fitted on, starting at t = 0; whether it was interpolated).

    ``pauses="remove"`` takes the holds out (module doc); then, unless the
    samples are uniform, they are interpolated onto a uniform grid of about
    the median period (never fewer steps than samples). Uniform samples
    without holds to remove are returned as they are (the fit's fast path).
    """
    t = trajectory.t - trajectory.t[0]
    position, quaternion = trajectory.position, trajectory.quaternion
    if pauses == "remove" and len(sampling.holds):
        keep = np.ones(len(t), dtype=bool)
        for start, end in sampling.holds:
            keep &= ~((t > start) & (t <= end))
        t, position, quaternion = time_map(t[keep], sampling.holds), position[keep], quaternion[keep]
        uniform = _is_uniform(t)
    else:
        if sampling.uniform:
            return trajectory, False
        uniform = False
    if uniform:
        return PoseTrajectory(t, position, quaternion), False
    return _uniform(t, position, quaternion, sampling.period), True


def check_without_holds(trajectory: PoseTrajectory, n_basis: int) -> None:
    """``ValueError`` unless the demonstration without its holds still has enough samples to fit."""
    try:
        check_demonstration(trajectory, n_basis)
    except ValueError as error:
        raise ValueError(f"without its holds (pauses='remove'), the {error}; use pauses='keep'") from None


def _is_uniform(t: np.ndarray) -> bool:
    """The path fit's test (``TransformationSystem._fit_samples``) of uniform sample times ``t (M,)`` from 0."""
    return bool(np.abs(np.diff(t) - t[-1] / (len(t) - 1)).max() < _UNIFORM * max(t[-1], 1.0))


def _uniform(t: np.ndarray, position: np.ndarray, quaternion: np.ndarray, period: float) -> PoseTrajectory:
    """PCHIP of positions and sign-continuous quaternion components (renormalized) on t_k = k·τ/n (module doc)."""
    n = max(int(round(t[-1] / period)), len(t) - 1)
    grid = np.linspace(0.0, t[-1], n + 1)
    grid[-1] = t[-1]
    values = PchipInterpolator(t, np.hstack([position, quaternion]), axis=0)(grid)
    values[-1] = np.concatenate([position[-1], quaternion[-1]])  # the goal exactly
    q = values[:, 3:]
    return PoseTrajectory(grid, values[:, :3], q / np.linalg.norm(q, axis=1, keepdims=True))
