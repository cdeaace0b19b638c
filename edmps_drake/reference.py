"""Built-in reference demonstrations (analytic, noise free, start and end at rest)."""

from __future__ import annotations

import numpy as np

from .math import quaternion as quat
from .trajectory import PoseTrajectory


def minimum_jerk(x: np.ndarray) -> np.ndarray:
    """m(x) = 10x³ - 15x⁴ + 6x⁵: 0 → 1 with zero velocity and acceleration at both ends.

    ``x`` is clipped to [0, 1], so the profile holds still before and after the movement.
    """
    return minimum_jerk_with_derivatives(np.asarray(x, dtype=float))[0]


def minimum_jerk_with_derivatives(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(m(x), dm/dx, d²m/dx²) of :func:`minimum_jerk`, with ``x`` clipped to [0, 1].

    Divide the derivatives by the duration (and its square) for time derivatives.
    """
    # A Python float stays one (the step-wise rollout calls this per step); arrays are clipped by numpy.
    x = min(max(x, 0.0), 1.0) if isinstance(x, float) else np.clip(x, 0.0, 1.0)
    return x**3 * (10.0 - 15.0 * x + 6.0 * x**2), 30.0 * x**2 * (1.0 - x) ** 2, 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x)


def reference_demonstration(n_samples: int = 1000, duration: float = 2.0) -> PoseTrajectory:
    """The benchmark's reference pose demonstration.

    With x = t / duration: position (0.4, -0.2, 0.3) m + m(x)·(0.2, 0.45, 0.15) m,
    plus a bump 0.08·64·x³(1-x)³ m in z and a wiggle 0.03·sin(2πx)·sin²(πx) m
    in x; orientation a rotation of 120°·m(x) about a slowly turning axis,
    applied after a 20° rotation about x (so θ never approaches 0).
    """
    t = np.linspace(0.0, duration, n_samples)
    x = t / duration
    m = minimum_jerk(x)
    position = np.array([0.4, -0.2, 0.3]) + m[:, None] * np.array([0.2, 0.45, 0.15])
    position[:, 2] += 0.08 * 64.0 * x**3 * (1.0 - x) ** 3
    position[:, 0] += 0.03 * np.sin(2.0 * np.pi * x) * np.sin(np.pi * x) ** 2
    # The turning axis: polar angle 35° → 65°, azimuth 20° → 80°, both along m(x).
    polar = np.radians(35.0 + 30.0 * m)
    azimuth = np.radians(20.0 + 60.0 * m)
    axis = np.stack([np.sin(polar) * np.cos(azimuth), np.sin(polar) * np.sin(azimuth), np.cos(polar)], -1)
    turn = quat.from_angle_axis(np.radians(120.0) * m, axis)
    tilt = quat.from_angle_axis(np.radians(20.0), np.array([1.0, 0.0, 0.0]))
    return PoseTrajectory(t, position, quat.multiply(turn, tilt))


def single_axis_rotation(
    angle: float, n_samples: int = 1000, duration: float = 2.0, axis=(0.0, 0.6, 0.8)
) -> PoseTrajectory:
    """A demonstration rotating by ``angle`` rad (e.g. 181°–300°) about one fixed axis.

    The position follows the reference's minimum-jerk path; the rotation starts
    at the identity and follows m(x), so it starts and ends at rest.
    """
    t = np.linspace(0.0, duration, n_samples)
    m = minimum_jerk(t / duration)
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    position = np.array([0.4, -0.2, 0.3]) + m[:, None] * np.array([0.2, 0.45, 0.15])
    return PoseTrajectory(t, position, quat.from_angle_axis(angle * m, np.tile(axis, (n_samples, 1))))
