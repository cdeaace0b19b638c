"""Quaternion exponential/logarithm and the left Jacobian of SO(3), unchecked, for the rollout loops.

The checked versions live in :mod:`edmps_drake.math.quaternion`; these skip
the input validation because they run once per time step on arrays the
rollout itself produced. Rotation vectors r = θu (rad) map to quaternions
``[cos θ/2, sin θ/2 u]`` (scalar first, Hamilton); ``log2`` is the inverse on
the quaternion as given (no sign flip), so θ ∈ [0, 2π).
"""
from __future__ import annotations

import numpy as np


def exp2(r: np.ndarray) -> np.ndarray:
    """Exp of a rotation vector ``(..., 3)`` -> unit quaternion ``(..., 4)``: exp(r/2) as a quaternion."""
    theta = np.sqrt(np.sum(r * r, axis=-1, keepdims=True))
    half = 0.5 * theta
    small = theta < 1e-8
    # sin(θ/2)/θ -> 1/2 at θ = 0 (Taylor), where the quotient is 0/0.
    factor = np.where(small, 0.5 - theta**2 / 48.0, np.sin(half) / np.where(small, 1.0, theta))
    return np.concatenate([np.cos(half), factor * r], axis=-1)


def log2(q: np.ndarray) -> np.ndarray:
    """2 log(q) ``(..., 3)`` of unit quaternions ``(..., 4)`` taken as given: angle 2·atan2(|u|, w) ∈ [0, 2π)."""
    u = q[..., 1:]
    n = np.sqrt(np.sum(u * u, axis=-1, keepdims=True))
    theta = 2.0 * np.arctan2(n, q[..., :1])
    small = n < 1e-12
    return np.where(small, 2.0 / np.where(q[..., :1] < 0, -1.0, 1.0), theta / np.where(small, 1.0, n)) * u


def multiply(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product p ⊗ q ``(..., 4)`` (broadcasting)."""
    pw, px, py, pz = p[..., 0], p[..., 1], p[..., 2], p[..., 3]
    qw, qx, qy, qz = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack([pw * qw - px * qx - py * qy - pz * qz,
                     pw * qx + px * qw + py * qz - pz * qy,
                     pw * qy - px * qz + py * qw + pz * qx,
                     pw * qz + px * qy - py * qx + pz * qw], axis=-1)


def conjugate(q: np.ndarray) -> np.ndarray:
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def left_jacobian(r: np.ndarray) -> np.ndarray:
    """J_l(r) ``(..., 3, 3)``: the world angular velocity of Exp(r(t)) ⊗ g is ω = J_l(r) ṙ."""
    theta = np.sqrt(np.sum(r * r, axis=-1))[..., None, None]
    skew = np.zeros(r.shape[:-1] + (3, 3))
    skew[..., 0, 1], skew[..., 0, 2], skew[..., 1, 2] = -r[..., 2], r[..., 1], -r[..., 0]
    skew[..., 1, 0], skew[..., 2, 0], skew[..., 2, 1] = r[..., 2], -r[..., 1], r[..., 0]
    small = theta < 1e-6
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 0.5 - theta**2 / 24.0, (1.0 - np.cos(theta)) / safe**2)
    b = np.where(small, 1.0 / 6.0 - theta**2 / 120.0, (theta - np.sin(theta)) / safe**3)
    return np.eye(3) + a * skew + b * (skew @ skew)


def rate_from_angular_velocity(r: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """ṙ ``(..., 3)`` = J_l(r)⁻¹ ω for rotation vectors r and world angular velocities ω ``(..., 3)``."""
    return np.linalg.solve(left_jacobian(r), omega[..., None])[..., 0]
