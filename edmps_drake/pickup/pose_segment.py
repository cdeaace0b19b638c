"""Straight rest-to-rest pose segments with a minimum-jerk time law (approach, lift, place, retreat)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from edmps_drake.math import quaternion as quat
from edmps_drake.reference import minimum_jerk_with_derivatives


@dataclass(frozen=True)
class PoseSegment:
    """From pose (p0, q0) to (p1, q1) over [t0, t0 + duration], straight and along the geodesic.

    ``width`` is the gripper opening commanded during the segment (m).
    """

    t0: float
    duration: float
    p0: np.ndarray
    q0: np.ndarray
    p1: np.ndarray
    q1: np.ndarray
    width: float

    def __post_init__(self) -> None:
        # Sampled at every control step: everything constant is computed once here.
        q1 = self.q1 if self.q1 @ self.q0 >= 0.0 else -self.q1        # the short way round
        rotation = quat.to_rotation_vector(quat.multiply(q1, quat.conjugate(self.q0)))   # world frame
        object.__setattr__(self, "_rotation", rotation)
        object.__setattr__(self, "_turns", bool(np.linalg.norm(rotation) > 1e-12))

    @property
    def t1(self) -> float:
        return self.t0 + self.duration

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(position (3,), quaternion (4,), twist [ω; v] (6,), acceleration [ω̇; a] (6,)) at time t."""
        sigma, sigma_dot, sigma_ddot = minimum_jerk_with_derivatives((t - self.t0) / self.duration)
        sigma_dot, sigma_ddot = sigma_dot / self.duration, sigma_ddot / self.duration**2
        rotation = self._rotation
        dp = self.p1 - self.p0
        q = quat.multiply(quat.from_rotation_vector(sigma * rotation), self.q0) if self._turns else self.q0
        twist = np.concatenate([rotation * sigma_dot, dp * sigma_dot])
        acceleration = np.concatenate([rotation * sigma_ddot, dp * sigma_ddot])
        return self.p0 + sigma * dp, q, twist, acceleration
