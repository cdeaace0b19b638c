"""Unit quaternions, scalar first ``[w, x, y, z]``, Hamilton product.

All functions broadcast over leading batch axes. A rotation by the angle θ
about the unit axis v is ``q = [cos(θ/2), sin(θ/2) v]`` and its rotation
vector is ``θ v``.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from .._validation import as_float_array, as_unit_quaternions
from .holding import hold_last_defined

#: Rotation angles (rad) below which the rotation axis counts as undefined.
DEFAULT_MIN_AXIS_ANGLE = 1e-6


def multiply(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product ``p ⊗ q`` of quaternions ``(..., 4)``.

    Written out by component: ``np.cross`` and ``concatenate`` cost more than
    the arithmetic for the small arrays of a fit or a control step.
    """
    p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
    pw, px, py, pz = p[..., 0], p[..., 1], p[..., 2], p[..., 3]
    qw, qx, qy, qz = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    out = np.empty(np.broadcast_shapes(p.shape, q.shape))
    out[..., 0] = pw * qw - px * qx - py * qy - pz * qz
    out[..., 1] = pw * qx + px * qw + py * qz - pz * qy
    out[..., 2] = pw * qy - px * qz + py * qw + pz * qx
    out[..., 3] = pw * qz + px * qy - py * qx + pz * qw
    return out


def conjugate(q: np.ndarray) -> np.ndarray:
    """Conjugate (the inverse of a unit quaternion), ``(..., 4)``."""
    q = np.asarray(q, dtype=float)
    return np.concatenate([q[..., :1], -q[..., 1:]], axis=-1)


def from_rotation_vector(rotation_vector: np.ndarray) -> np.ndarray:
    """Exponential map: rotation vector θv ``(..., 3)`` (rad) -> unit quaternion ``(..., 4)``.

    Angles beyond π are kept (``w < 0``), so this inverts :func:`to_rotation_vector`
    exactly on the continuous branch.
    """
    r = as_float_array("rotation_vector", rotation_vector, (3,))
    # |r| through the largest component: the plain norm squares first and
    # overflows to inf for |r| beyond ~1e154, which then gives NaN.
    peak = np.max(np.abs(r), axis=-1, keepdims=True)
    theta = peak * np.linalg.norm(r / np.where(peak > 0.0, peak, 1.0), axis=-1, keepdims=True)
    half = 0.5 * theta
    # sin(θ/2)/θ with its Taylor form near 0, where the quotient is 0/0; far
    # from 0 as sin(θ/2)·(r/θ), so that a huge θ does not overflow r·(1/θ).
    small = theta < 1e-6
    safe = np.where(small, 1.0, theta)
    tiny = np.where(small, theta, 0.0)  # (both branches are evaluated: keep the unused one finite)
    vector = np.where(small, (0.5 - tiny**2 / 48.0) * np.where(small, r, 0.0), np.sin(half) * (r / safe))
    return np.concatenate([np.cos(half), vector], axis=-1)


def to_rotation_vector(q: np.ndarray) -> np.ndarray:
    """Logarithmic map: unit quaternion ``(..., 4)`` -> rotation vector θv ``(..., 3)``.

    θ = 2·atan2(|u|, w) lies in [0, 2π]; a quaternion with ``w < 0`` maps to an
    angle above π instead of being flipped, so ``from_rotation_vector`` inverts
    this exactly (except for the full turn ``[-1, 0, 0, 0]``, whose axis is
    undefined: it maps to 0). Flip the sign of ``q`` first for the shortest rotation.
    ``q`` must hold finite unit quaternions (norms within 1e-3 of 1 are
    normalized); anything else raises ``ValueError``.
    """
    q = as_unit_quaternions("q", q)
    u = q[..., 1:]
    n = np.linalg.norm(u, axis=-1, keepdims=True)
    theta = 2.0 * np.arctan2(n, q[..., :1])
    # atan2 keeps θ/|u| accurate for any |u| > 0 (θ/|u| -> 2/w near the identity); only
    # u ≈ 0 is 0/0 (and would overflow near w = -1). A full turn w = -1 has no axis: it
    # maps to 0, the identity's rotation vector, on the other cover.
    zero = n < 1e-300
    return np.where(zero, 0.0, theta / np.where(zero, 1.0, n)) * u


def make_sign_continuous(q: np.ndarray) -> np.ndarray:
    """Flips samples of a trajectory ``(..., M, 4)`` so that neighbours have ``q_k · q_{k-1} >= 0``.

    q and -q are the same rotation; without this choice a trajectory read from a
    sensor may jump between the two covers (paper Eq. 4).
    """
    q = np.asarray(q, dtype=float)
    if q.ndim < 2 or q.shape[-1] != 4:
        raise ValueError(f"q must be a quaternion trajectory of shape (..., M, 4); got shape {q.shape}")
    if q.shape[-2] < 2:
        return q.copy()
    # einsum: a sum over a short last axis costs several times more through np.sum for long batches.
    dots = np.einsum("...i,...i->...", q[..., 1:, :], q[..., :-1, :])
    flips = np.where(dots < 0.0, -1.0, 1.0)
    signs = np.concatenate([np.ones(q.shape[:-2] + (1,)), np.cumprod(flips, axis=-1)], axis=-1)
    return q * signs[..., None]


def to_angle_axis(
    quaternions: np.ndarray, min_angle: float = DEFAULT_MIN_AXIS_ANGLE, name: str = "quaternions"
) -> tuple[np.ndarray, np.ndarray]:
    """Decomposes quaternion trajectories ``(..., M, 4)`` into a continuous angle and axis.

    Returns ``theta (..., M)`` in rad and ``axis (..., M, 3)`` unit vectors such that
    ``q_k = ±[cos(θ_k/2), sin(θ_k/2) v_k]`` with the sign of the sign-continuous
    trajectory (paper Eq. 4–7); leading axes are independent trajectories. θ is
    continuous and may leave [0, π] (it runs
    past π for large rotations and turns negative where keeping v continuous
    requires it); v is continuous: of v and -v the one closer to the previous
    sample is taken. Where the rotation angle is below ``min_angle`` the axis is
    undefined and the last defined axis is held (the first defined one before
    it). Raises ``ValueError`` if a trajectory has no sample with a defined axis.
    """
    q = as_unit_quaternions(name, quaternions)
    if q.ndim < 2:
        raise ValueError(f"{name} must have shape (M, 4); got {q.shape}")
    q = make_sign_continuous(q)
    u = q[..., 1:]
    n = np.sqrt(np.einsum("...i,...i->...", u, u))
    # sin(θ/2) small means θ near 0 or 2π: the axis direction is noise there.
    defined = n > np.sin(0.5 * min_angle)
    if not np.all(np.any(defined, axis=-1)):
        raise ValueError(
            f"{name}: the rotation axis is undefined at every sample (all rotation angles "
            f"are below {min_angle} rad); express the orientations relative to a reference "
            "orientation that keeps the angle away from 0"
        )
    axis = u / np.where(defined, n, 1.0)[..., None]
    if not np.all(defined):
        axis = np.take_along_axis(axis, hold_last_defined(defined)[..., None], axis=-2)
    dots = np.einsum("...i,...i->...", axis[..., 1:, :], axis[..., :-1, :])
    flips = np.cumprod(np.where(dots < 0.0, -1.0, 1.0), axis=-1)
    axis *= np.concatenate([np.ones(flips.shape[:-1] + (1,)), flips], axis=-1)[..., None]
    theta = 2.0 * np.arctan2(np.einsum("...i,...i->...", u, axis), q[..., 0])
    return np.unwrap(theta, period=4.0 * np.pi, axis=-1), axis


def to_angle_axis_near(
    q: np.ndarray, q_near: np.ndarray, theta_near: float, axis_near: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(θ ``(...)``, v ``(..., 3)``) of quaternions ``(..., 4)`` on the branch nearest a known one.

    q and -q, θ and θ + 4π, (θ, v) and (-θ, -v) all describe one rotation.
    The sign of q is the one closest to ``q_near``; of (θ, v) and (-θ, -v),
    each with θ taken closest to ``theta_near`` modulo 4π, the pair nearer to
    (``theta_near``, ``axis_near``) in |Δθ| + angle(v, v_near) (rad). Judging
    by the axis alone would flip θ's sign where v passes 90° from
    ``axis_near`` even though θ stays put; with both the choice changes only
    far from the known branch. Where the axis is undefined (θ ≈ 0)
    ``axis_near`` is used.
    """
    q = np.where((q @ q_near)[..., None] < 0.0, -q, q)
    u = q[..., 1:]
    n = np.linalg.norm(u, axis=-1, keepdims=True)
    axis = np.where(n > 1e-9, u / np.where(n > 1e-9, n, 1.0), axis_near)
    cos_near = np.clip(axis @ axis_near, -1.0, 1.0)
    theta = 2.0 * np.arctan2(np.sum(u * axis, axis=-1), q[..., 0])
    theta = theta + 4.0 * np.pi * np.round((theta_near - theta) / (4.0 * np.pi))
    flipped = -theta + 4.0 * np.pi * np.round((theta_near + theta) / (4.0 * np.pi))
    cost = np.abs(theta - theta_near) + np.arccos(cos_near)
    cost_flipped = np.abs(flipped - theta_near) + np.arccos(-cos_near)
    flip = cost_flipped < cost
    return np.where(flip, flipped, theta), np.where(flip[..., None], -axis, axis)


#: Gauss-Legendre nodes and weights on [0, 1] for the path-length integral below (8 points).
_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(8)
_NODES, _WEIGHTS = 0.5 * (_NODES + 1.0), 0.5 * _WEIGHTS


def angle_axis_path_length(
    theta_0: np.ndarray, axis_0: np.ndarray, theta_1: np.ndarray, axis_1: np.ndarray
) -> np.ndarray:
    """Rotation angle (rad) swept by [cos θ/2, sin θ/2 v] as θ moves linearly from θ0 to θ1 and v
    along the great circle from v0 to v1 at a uniform rate; angles ``(...)``, unit axes ``(..., 3)``.

    |ω|² = θ̇² + 4 sin²(θ/2) |v̇|² for this parametrization, integrated by 8-point Gauss-Legendre.
    """
    d_theta = np.asarray(theta_1, float) - np.asarray(theta_0, float)
    turn = np.arccos(np.clip(np.sum(axis_0 * axis_1, axis=-1), -1.0, 1.0))
    theta = np.asarray(theta_0, float)[..., None] + _NODES * d_theta[..., None]
    speed = np.sqrt(d_theta[..., None] ** 2 + (2.0 * np.sin(0.5 * theta) * turn[..., None]) ** 2)
    return speed @ _WEIGHTS


def angle_axis_matching(
    theta: np.ndarray, axis: np.ndarray, theta_from, axis_from: np.ndarray, theta_to: np.ndarray, axis_to: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Of the (θ, v) that describe one rotation, the one whose way to a goal is as long as a known start's.

    (θ + 2πk, v) and (-θ + 2πk, -v) (k = -1, 0, 1) are one rotation, but their
    (θ, v) ways to the goal (``theta_to``, ``axis_to``) differ: near θ = π the
    axes v and -v describe almost the same rotation, one of them far from the
    goal axis, so the branch nearest a demonstrated start can reach the goal the
    long way round where the demonstration went the short way. The one kept
    makes L(it → to) closest to L(from → to), L the
    :func:`angle_axis_path_length` and ``from`` (``theta_from``,
    ``axis_from``) the demonstrated start: a new start turns about as far as
    the demonstration does, the short way after a demonstration that turns the
    short way and the long way after one that turns the long way on purpose;
    the demonstrated start itself (and any start near it) keeps its own
    branch. On a tie the given (θ, v) stays. Shapes ``(B,)``, ``(B, 3)``;
    ``theta_from`` a float or ``(B,)``, ``axis_from`` ``(3,)`` or ``(B, 3)``.
    """
    shifts = 2.0 * np.pi * np.array([0.0, -1.0, 1.0])
    thetas = np.concatenate([theta[:, None] + shifts, -theta[:, None] + shifts], axis=1)  # (B, 6)
    axes = np.repeat(np.stack([axis, -axis], axis=1), 3, axis=1)  # (B, 6, 3)
    theta_from = np.broadcast_to(np.asarray(theta_from, float), theta.shape)
    axis_from = np.broadcast_to(axis_from, axis.shape)
    demonstrated = angle_axis_path_length(theta_from, axis_from, theta_to, axis_to)
    mismatch = np.abs(
        angle_axis_path_length(thetas, axes, theta_to[:, None], axis_to[:, None, :]) - demonstrated[:, None]
    )
    # Only a clearly closer match changes the branch (rounding must not flip a tie).
    mismatch[:, 1:] += 1e-9 * (1.0 + demonstrated[:, None])
    best = np.argmin(mismatch, axis=1)
    rows = np.arange(len(theta))
    return thetas[rows, best], axes[rows, best]


def from_angle_axis(theta: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """``[cos(θ/2), sin(θ/2) v]`` for angles ``(...)`` in rad and unit axes ``(..., 3)``."""
    theta = np.asarray(theta, dtype=float)
    axis = np.asarray(axis, dtype=float)
    q = np.empty(np.broadcast_shapes(theta.shape + (3,), axis.shape)[:-1] + (4,))
    q[..., 0] = np.cos(0.5 * theta)
    np.multiply(np.sin(0.5 * theta)[..., None], axis, out=q[..., 1:])
    return q


def angular_distance(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Rotation angle (rad, in [0, π]) between the rotations ``p`` and ``q`` ``(..., 4)``."""
    d = multiply(conjugate(p), q)
    return 2.0 * np.arctan2(np.linalg.norm(d[..., 1:], axis=-1), np.abs(d[..., 0]))


def to_rotation_matrix(q: np.ndarray) -> np.ndarray:
    """Unit quaternions ``(..., 4)`` -> rotation matrices ``(..., 3, 3)``."""
    q = as_float_array("q", q, (4,))
    flat = q.reshape(-1, 4)
    return Rotation.from_quat(flat, scalar_first=True).as_matrix().reshape(q.shape[:-1] + (3, 3))


def from_rotation_matrix(matrix: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` -> unit quaternions ``(..., 4)`` with ``w >= 0``."""
    m = as_float_array("matrix", matrix, (3, 3))
    flat = m.reshape(-1, 3, 3)
    q = Rotation.from_matrix(flat).as_quat(scalar_first=True, canonical=True)
    return q.reshape(m.shape[:-2] + (4,))
