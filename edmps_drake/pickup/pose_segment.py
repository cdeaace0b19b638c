"""Straight rest-to-rest pose segments on the clock: a :class:`~edmps_drake.pickup.stages.StagePrimitive`
whose progress is time, u = (t - t0) / duration (for references played by time, e.g. controller tests)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .stages import StagePrimitive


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
        object.__setattr__(self, "_primitive", StagePrimitive(self.p0, self.q0, self.p1, self.q1))

    @property
    def t1(self) -> float:
        return self.t0 + self.duration

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(position (3,), quaternion (4,), twist [ω; v] (6,), acceleration [ω̇; a] (6,)) at time t."""
        u = (t - self.t0) / self.duration
        position, quaternion = self._primitive.pose(u)
        twist, acceleration = self._primitive.rates(u, 1.0 / self.duration)
        return position, quaternion, twist, acceleration
