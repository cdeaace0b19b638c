"""Pose trajectories: time, position and orientation of an end effector."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from ._validation import QUATERNION_NORM_TOLERANCE, as_float_array, as_sample_times, as_unit_quaternions
from .math import quaternion as quat

#: A pose: position ``(3,)`` in m and unit quaternion ``(4,)`` [w, x, y, z].
PoseLike = tuple[ArrayLike, ArrayLike]


@dataclass(frozen=True)
class PoseTrajectory:
    """A sampled pose trajectory in SI units.

    Attributes:
        t: sample times ``(M,)`` in s, strictly increasing.
        position: positions ``(M, 3)`` in m.
        quaternion: unit quaternions ``(M, 4)``, scalar first ``[w, x, y, z]``.

    Quaternions whose norm is within ``QUATERNION_NORM_TOLERANCE`` (1e-3) of 1
    are normalized; others are rejected with ``ValueError``. The stored
    quaternions are made sign continuous (q and -q are the same rotation), so
    derived quantities are continuous too. At least two samples are required.
    """

    t: np.ndarray
    position: np.ndarray
    quaternion: np.ndarray
    _angle_axis: tuple = field(default=None, init=False, repr=False, compare=False)
    #: For a generalization: its :class:`~edmps_drake.dmp.quality.GeneralizationQuality`.
    quality: object = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        t = as_sample_times("t", self.t, min_samples=2)
        position = as_float_array("position", self.position, (3,), ndim=2)
        q = as_unit_quaternions("quaternion", self.quaternion, QUATERNION_NORM_TOLERANCE)
        if q.ndim != 2:
            raise ValueError(f"quaternion must have shape (M, 4); got {q.shape}")
        if position.shape[0] != len(t) or q.shape[0] != len(t):
            raise ValueError(
                f"t, position and quaternion must have the same number of samples; got "
                f"{len(t)}, {position.shape[0]} and {q.shape[0]}"
            )
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "position", position)
        object.__setattr__(self, "quaternion", quat.make_sign_continuous(q))

    @classmethod
    def from_rotation_matrices(cls, t: ArrayLike, position: ArrayLike, rotation: ArrayLike) -> "PoseTrajectory":
        """Builds a trajectory from times ``(M,)`` s, positions ``(M, 3)`` m and rotation
        matrices ``(M, 3, 3)`` (columns = body axes in world)."""
        rotation = as_float_array("rotation", rotation, (3, 3), ndim=3)
        orthogonality = np.abs(np.swapaxes(rotation, -1, -2) @ rotation - np.eye(3)).max()
        if orthogonality > 1e-6 or np.any(np.linalg.det(rotation) < 0):
            raise ValueError(
                "rotation must hold rotation matrices (orthonormal, det = +1); "
                "orthonormalize them, e.g. with edmps_drake.math.gram_schmidt"
            )
        return cls(t, position, quat.from_rotation_matrix(rotation))

    def relative_to(self, frame_quaternion: ArrayLike) -> "PoseTrajectory":
        """The same trajectory with every orientation q written relative to the frame q_f: q_f* ⊗ q.

        ``frame_quaternion`` is ``(4,)`` [w, x, y, z]; positions and times are unchanged.
        """
        q_f = quat.conjugate(np.asarray(frame_quaternion, dtype=float))
        return PoseTrajectory(self.t, self.position, quat.multiply(q_f, self.quaternion))

    @property
    def n_samples(self) -> int:
        return len(self.t)

    @property
    def duration(self) -> float:
        """Time from the first to the last sample, s."""
        return float(self.t[-1] - self.t[0])

    @property
    def sample_rate(self) -> float:
        """Samples per second, Hz, from the median sample period (robust to a few uneven steps)."""
        return float(1.0 / np.median(np.diff(self.t)))

    def _decomposed(self) -> tuple[np.ndarray, np.ndarray]:
        if self._angle_axis is None:
            object.__setattr__(self, "_angle_axis", quat.to_angle_axis(self.quaternion, name="quaternion"))
        return self._angle_axis

    @property
    def angle(self) -> np.ndarray:
        """Continuous rotation angle θ ``(M,)`` in rad (may leave [0, π])."""
        return self._decomposed()[0]

    @property
    def axis(self) -> np.ndarray:
        """Continuous rotation axis v ``(M, 3)`` on S²."""
        return self._decomposed()[1]

    @property
    def rotation_vector(self) -> np.ndarray:
        """θ v ``(M, 3)`` in rad, from the continuous decomposition."""
        theta, axis = self._decomposed()
        return theta[:, None] * axis

    @property
    def rotation_matrix(self) -> np.ndarray:
        """Rotation matrices ``(M, 3, 3)``."""
        return quat.to_rotation_matrix(self.quaternion)

    @property
    def linear_velocity(self) -> np.ndarray:
        """Linear velocity ``(M, 3)`` in m/s, second-order finite differences."""
        return np.gradient(self.position, self.t, axis=0)

    @property
    def angular_velocity(self) -> np.ndarray:
        """Angular velocity ``(M, 3)`` in rad/s, expressed in the world frame.

        ω = 2 (dq/dt) ⊗ q*, with dq/dt by second-order finite differences of
        the sign-continuous quaternions.
        """
        dq = np.gradient(self.quaternion, self.t, axis=0)
        return 2.0 * quat.multiply(dq, quat.conjugate(self.quaternion))[:, 1:]

    def pose_at(self, index: int) -> tuple[np.ndarray, np.ndarray]:
        """``(position (3,), quaternion (4,))`` of one sample."""
        return self.position[index].copy(), self.quaternion[index].copy()

    @property
    def start_pose(self) -> tuple[np.ndarray, np.ndarray]:
        return self.pose_at(0)

    @property
    def goal_pose(self) -> tuple[np.ndarray, np.ndarray]:
        return self.pose_at(-1)


@dataclass(frozen=True)
class PoseTrajectoryBatch:
    """B pose trajectories on one time grid: ``t (M,)``, ``position (B, M, 3)``, ``quaternion (B, M, 4)``."""

    t: np.ndarray
    position: np.ndarray
    quaternion: np.ndarray
    #: For generalizations: their :class:`~edmps_drake.dmp.quality.GeneralizationQuality` (fields ``(B,)``).
    quality: object = field(default=None, repr=False, compare=False)

    def __len__(self) -> int:
        return self.position.shape[0]

    def __getitem__(self, index: int) -> PoseTrajectory:
        quality = None if self.quality is None else self.quality[index]
        return PoseTrajectory(self.t, self.position[index], self.quaternion[index], quality=quality)
