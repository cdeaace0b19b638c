"""The unit sphere S²: log/exp maps, geodesic distance, transport, minimal rotation.

Points and tangent vectors are ``(..., 3)`` arrays; every function broadcasts
over leading batch axes. Points are assumed to be unit vectors and tangents
orthogonal to their base point (these are inner-loop functions; the public
API checks its inputs with ``edmps_drake._validation.as_unit_vectors``).
"""

from __future__ import annotations

import numpy as np

#: Points closer than this (rad) to each other's antipode have no unique geodesic.
ANTIPODAL_TOLERANCE = 1e-9


def geodesic_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Great-circle angle (rad) between unit vectors, in the atan2 form.

    ``atan2(|a × b|, a · b)`` keeps full precision near 0 and π, where
    ``arccos(a · b)`` loses half the digits.
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    # |a × b| by components (np.cross has a large constant overhead for small arrays).
    cx = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    cy = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    cz = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return np.arctan2(np.sqrt(cx * cx + cy * cy + cz * cz), np.sum(a * b, axis=-1))


def _check_not_antipodal(distance: np.ndarray, what: str) -> None:
    if np.any(distance > np.pi - ANTIPODAL_TOLERANCE):
        raise ValueError(
            f"{what}: the points are antipodal, so the geodesic between them is not "
            "unique; move one of them off the antipode of the other"
        )


def log_map(base: np.ndarray, point: np.ndarray) -> np.ndarray:
    """Log_base(point): the tangent vector at ``base`` pointing to ``point``, length = distance.

    Raises ``ValueError`` for antipodal points, where the direction is undefined.
    """
    base, point = np.asarray(base, dtype=float), np.asarray(point, dtype=float)
    d = geodesic_distance(base, point)
    _check_not_antipodal(d, "log_map")
    cos_d = np.sum(base * point, axis=-1, keepdims=True)
    d = d[..., None]
    # d / sin(d) -> 1 + d²/6 near 0, where the quotient is 0/0.
    small = d < 1e-6
    factor = np.where(small, 1.0 + d**2 / 6.0, d / np.where(small, 1.0, np.sin(d)))
    return factor * (point - cos_d * base)


def exp_map(base: np.ndarray, tangent: np.ndarray) -> np.ndarray:
    """Exp_base(tangent): walk the geodesic from ``base`` along ``tangent`` by its length."""
    base, tangent = np.asarray(base, dtype=float), np.asarray(tangent, dtype=float)
    n = np.linalg.norm(tangent, axis=-1, keepdims=True)
    small = n < 1e-8
    sinc = np.where(small, 1.0 - n**2 / 6.0, np.sin(n) / np.where(small, 1.0, n))
    point = np.cos(n) * base + sinc * tangent
    # Renormalize: keeps a long chain of exp steps exactly on the sphere.
    return point / np.linalg.norm(point, axis=-1, keepdims=True)


def perpendicular(a: np.ndarray) -> np.ndarray:
    """A unit vector orthogonal to each ``a`` (deterministic choice)."""
    a = np.asarray(a, dtype=float)
    least = np.argmin(np.abs(a), axis=-1)
    e = np.zeros_like(a)
    np.put_along_axis(e, least[..., None], 1.0, axis=-1)
    p = np.cross(a, e)
    return p / np.linalg.norm(p, axis=-1, keepdims=True)


def minimal_rotation(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotation matrix ``(..., 3, 3)`` of least angle taking unit vector ``a`` to ``b``.

    Its axis is ``a × b``. For vectors within ``ANTIPODAL_TOLERANCE`` of
    antipodal every axis orthogonal to ``a`` works; a deterministic one is
    chosen, so the result is always defined.
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    a, b = np.broadcast_arrays(a, b)
    # The half-angle quaternion [|a+b|/2, (a × b)/|a+b|]: |a + b| = 2cos(θ/2) keeps its
    # relative precision near the antipode, where 1 + a·b cancels.
    s = np.linalg.norm(a + b, axis=-1)
    antipodal = s < 2.0 * np.sin(0.5 * ANTIPODAL_TOLERANCE)
    w = 0.5 * s
    x = np.cross(a, b) / np.where(antipodal, 1.0, s)[..., None]
    R = (
        (w**2 - np.sum(x * x, axis=-1))[..., None, None] * np.eye(3)
        + 2.0 * x[..., :, None] * x[..., None, :]
        + 2.0 * w[..., None, None] * _skew(x)
    )
    if np.any(antipodal):
        p = perpendicular(a[antipodal])
        R[antipodal] = 2.0 * p[..., :, None] * p[..., None, :] - np.eye(3)
    return R


def parallel_transport(start: np.ndarray, end: np.ndarray, tangent: np.ndarray) -> np.ndarray:
    """Transports ``tangent`` at ``start`` along the geodesic to ``end``.

    On S² this is the minimal rotation from ``start`` to ``end`` applied to the
    vector: it keeps its length and stays tangent. Antipodal points raise.
    """
    start, end = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    _check_not_antipodal(geodesic_distance(start, end), "parallel_transport")
    return np.einsum("...ij,...j->...i", minimal_rotation(start, end), np.asarray(tangent, dtype=float))


def rotate_about(axis: np.ndarray, angle: np.ndarray, vector: np.ndarray) -> np.ndarray:
    """Rodrigues' formula: ``vector`` rotated by ``angle`` (rad) about the unit ``axis``."""
    axis, vector = np.asarray(axis, dtype=float), np.asarray(vector, dtype=float)
    angle = np.asarray(angle, dtype=float)[..., None]
    return (
        vector * np.cos(angle)
        + np.cross(axis, vector) * np.sin(angle)
        + axis * np.sum(axis * vector, axis=-1, keepdims=True) * (1.0 - np.cos(angle))
    )


def _skew(k: np.ndarray) -> np.ndarray:
    K = np.zeros(k.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2] = -k[..., 2], k[..., 1]
    K[..., 1, 0], K[..., 1, 2] = k[..., 2], -k[..., 0]
    K[..., 2, 0], K[..., 2, 1] = -k[..., 1], k[..., 0]
    return K


def fibonacci_sphere(n: int) -> np.ndarray:
    """``n`` nearly uniform unit vectors ``(n, 3)`` (Fibonacci lattice: equal-area bands in z, golden-angle turns)."""
    if int(n) < 1:
        raise ValueError(f"n must be a positive number of goal axes; got {n!r}")
    k = np.arange(int(n)) + 0.5
    z = 1.0 - 2.0 * k / n
    phi = np.pi * (3.0 - np.sqrt(5.0)) * k
    r = np.sqrt(1.0 - z * z)
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])
