"""Quaternion exponential/logarithm and the left Jacobian of SO(3), unchecked, for the rollout loops.

The checked versions live in :mod:`edmps_drake.math.quaternion`; these skip
the input validation because they run once per time step on arrays the
rollout itself produced. Rotation vectors r = θu (rad) map to quaternions
``[cos θ/2, sin θ/2 u]`` (scalar first, Hamilton); ``log2`` is the inverse on
the quaternion as given (no sign flip), so θ ∈ [0, 2π).
"""

from __future__ import annotations

import numpy as np

from ..math.quaternion import conjugate, multiply  # noqa: F401  (the component forms, re-exported)


def exp2(r: np.ndarray) -> np.ndarray:
    """Exp of a rotation vector ``(..., 3)`` -> unit quaternion ``(..., 4)``: exp(r/2) as a quaternion."""
    theta = np.sqrt(np.einsum("...i,...i->...", r, r))[..., None]
    out = np.empty(r.shape[:-1] + (4,))
    np.cos(0.5 * theta, out=out[..., :1])
    # sin(θ/2)/θ = sinc(θ/2π)/2, which numpy evaluates without the 0/0 at θ = 0.
    np.multiply(r, 0.5 * np.sinc(theta / (2.0 * np.pi)), out=out[..., 1:])
    return out


def log2(q: np.ndarray) -> np.ndarray:
    """2 log(q) ``(..., 3)`` of unit quaternions ``(..., 4)`` taken as given: angle 2·atan2(|u|, w) ∈ [0, 2π)."""
    u = q[..., 1:]
    n = np.sqrt(np.einsum("...i,...i->...", u, u))[..., None]
    # θ/|u| -> 2/w as u -> 0 and atan2 keeps the quotient accurate; u = 0 exactly gives 0·finite.
    return u * (2.0 * np.arctan2(n, q[..., :1]) / np.maximum(n, 1e-300))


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


def right_matrix(g: np.ndarray) -> np.ndarray:
    """A ``(..., 4, 4)`` with p ⊗ g = p @ A for row quaternions p: one matrix product per goal over a whole path."""
    gw, gx, gy, gz = g[..., 0], g[..., 1], g[..., 2], g[..., 3]
    rows = [[gw, -gx, -gy, -gz], [gx, gw, gz, -gy], [gy, -gz, gw, gx], [gz, gy, -gx, gw]]
    return np.swapaxes(np.stack([np.stack(row, axis=-1) for row in rows], axis=-2), -1, -2)


# Component-first ("rows") forms for the time loops: a state of B quaternions stored as (4, B)
# keeps every per-step operation on contiguous rows instead of strided columns.
def log2_rows(q: np.ndarray) -> np.ndarray:
    """:func:`log2` of quaternions stored as rows ``(4, B)`` -> ``(3, B)``."""
    u = q[1:]
    n = np.sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2])
    return u * (2.0 * np.arctan2(n, q[0]) / np.maximum(n, 1e-300))


def times_exp2_rows(p: np.ndarray, r: np.ndarray) -> np.ndarray:
    """p ⊗ Exp(r) for quaternions ``(4, B)`` and rotation vectors ``(3, B)`` stored as rows."""
    theta = np.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    qw = np.cos(0.5 * theta)
    qx, qy, qz = r * (0.5 * np.sinc(theta / (2.0 * np.pi)))
    pw, px, py, pz = p
    return np.stack(
        [
            pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
        ]
    )
