"""The stepper's per-tick geometry on single poses, in Python floats.

The batched helpers (:mod:`edmps_drake.math.quaternion`, :mod:`edmps_drake.math.rates`)
cost about a microsecond per numpy call even for one 3-vector, and a control
tick makes dozens of them; the same formulas on tuples of floats cost tens of
nanoseconds per operation. Vectors are tuples ``(x, y, z)``, quaternions
``(w, x, y, z)`` (scalar first, Hamilton). Inputs are trusted: the stepper
validates at its boundary. Each function mirrors a batched one, named in its
docstring, and agrees with it to rounding.
"""

from __future__ import annotations

from math import acos, atan2, cos, pi, sin, sqrt

Vector = tuple[float, float, float]

_FOUR_PI = 4.0 * pi


def dot(a, b) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a, b) -> Vector:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def rotate_by_half_angle(w: float, x: Vector, v) -> Vector:
    """v rotated by the unit quaternion (w, x): v + 2w (x × v) + 2 x × (x × v)."""
    c = cross(x, v)
    cc = cross(x, c)
    return (v[0] + 2.0 * (w * c[0] + cc[0]), v[1] + 2.0 * (w * c[1] + cc[1]), v[2] + 2.0 * (w * c[2] + cc[2]))


def angle_axis_near(q, q_near, theta_near: float, axis_near) -> tuple[float, Vector]:
    """(θ, v) of one quaternion on the branch nearest a known one (:func:`quaternion.to_angle_axis_near`)."""
    if q[0] * q_near[0] + q[1] * q_near[1] + q[2] * q_near[2] + q[3] * q_near[3] < 0.0:
        q = (-q[0], -q[1], -q[2], -q[3])
    n = sqrt(q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    axis = (q[1] / n, q[2] / n, q[3] / n) if n > 1e-9 else tuple(axis_near)
    cos_near = min(max(dot(axis, axis_near), -1.0), 1.0)
    theta = 2.0 * atan2(q[1] * axis[0] + q[2] * axis[1] + q[3] * axis[2], q[0])
    # round() is half-to-even like np.round, so the branch choice is the batched one's.
    theta = theta + _FOUR_PI * round((theta_near - theta) / _FOUR_PI)
    flipped = -theta + _FOUR_PI * round((theta_near + theta) / _FOUR_PI)
    if abs(flipped - theta_near) + acos(-cos_near) < abs(theta - theta_near) + acos(cos_near):
        return flipped, (-axis[0], -axis[1], -axis[2])
    return theta, axis


def tangent_coordinates(g, b1, b2, v) -> tuple[float, float]:
    """Coordinates of Log_g(v) in the basis (b1, b2) of the tangent plane at the unit g.

    Raises ValueError where the geodesic is not unique (v antipodal to g).
    """
    cos_d = dot(g, v)
    sin_d = sqrt(max(0.0, 1.0 - cos_d * cos_d))
    if sin_d < 1e-6 and cos_d < 0:
        raise ValueError(
            "the axis is antipodal to the goal axis: the geodesic between them is not unique; "
            "change the start or goal orientation"
        )
    d = atan2(sin_d, cos_d)
    factor = 1.0 + d * d / 6.0 if d < 1e-6 else d / sin_d
    t = (factor * (v[0] - cos_d * g[0]), factor * (v[1] - cos_d * g[1]), factor * (v[2] - cos_d * g[2]))
    return dot(t, b1), dot(t, b2)


def in_basis(b1, b2, x1: float, x2: float) -> Vector:
    """x1 b1 + x2 b2."""
    return (x1 * b1[0] + x2 * b2[0], x1 * b1[1] + x2 * b2[1], x1 * b1[2] + x2 * b2[2])


def _exp_coefficients(r: float) -> tuple[float, float, float, float]:
    """cos r, S = sin r / r, T = (cos r - S) / r², U = -(S + 3T) / r² (:func:`rates._exp_coefficients`)."""
    if r < 1e-2:
        r2 = r * r
        return (
            cos(r),
            1.0 - r2 / 6.0 + r2 * r2 / 120.0,
            -1.0 / 3.0 + r2 / 30.0 - r2 * r2 / 840.0,
            1.0 / 15.0 - r2 / 210.0,
        )
    c, S = cos(r), sin(r) / r
    T = (c - S) / (r * r)
    return c, S, T, -(S + 3.0 * T) / (r * r)


def sphere_exp(g, X) -> Vector:
    """Exp_g(X) for a tangent X at the unit g."""
    c, S, _, _ = _exp_coefficients(sqrt(dot(X, X)))
    return (c * g[0] + S * X[0], c * g[1] + S * X[1], c * g[2] + S * X[2])


def sphere_exp_derivatives(g, X, Xd, Xdd) -> tuple[Vector, Vector, Vector]:
    """(v, v̇, v̈) of v = Exp_g(X(t)) at a fixed g (:func:`rates.sphere_exp_derivatives`)."""
    x0, x1, x2 = X
    d0, d1, d2 = Xd
    c, S, T, U = _exp_coefficients(sqrt(x0 * x0 + x1 * x1 + x2 * x2))
    a = x0 * d0 + x1 * d1 + x2 * d2
    a_rate = d0 * d0 + d1 * d1 + d2 * d2 + (x0 * Xdd[0] + x1 * Xdd[1] + x2 * Xdd[2])
    v = (c * g[0] + S * X[0], c * g[1] + S * X[1], c * g[2] + S * X[2])
    kg, kx = -S * a, T * a
    vd = (kg * g[0] + kx * X[0] + S * Xd[0], kg * g[1] + kx * X[1] + S * Xd[1], kg * g[2] + kx * X[2] + S * Xd[2])
    kg, kx, kxd = -(T * a * a + S * a_rate), U * a * a + T * a_rate, 2.0 * T * a
    vdd = (
        kg * g[0] + kx * X[0] + kxd * Xd[0] + S * Xdd[0],
        kg * g[1] + kx * X[1] + kxd * Xd[1] + S * Xdd[1],
        kg * g[2] + kx * X[2] + kxd * Xd[2] + S * Xdd[2],
    )
    return v, vd, vdd


def angular_velocity_and_acceleration(
    theta: float, theta_rate: float, theta_acceleration: float, v, vd, vdd
) -> tuple[Vector, Vector]:
    """ω and ω̇ of R = exp(θ [v]×) (:func:`rates.angular_velocity`, :func:`rates.angular_acceleration`)."""
    s, c = sin(theta), cos(theta)
    m = 1.0 - c
    v0, v1, v2 = v
    d0, d1, d2 = vd
    e0, e1, e2 = vdd
    c0, c1, c2 = v1 * d2 - v2 * d1, v2 * d0 - v0 * d2, v0 * d1 - v1 * d0  # v × v̇
    f0, f1, f2 = v1 * e2 - v2 * e1, v2 * e0 - v0 * e2, v0 * e1 - v1 * e0  # v × v̈
    omega = (theta_rate * v0 + s * d0 + m * c0, theta_rate * v1 + s * d1 + m * c1, theta_rate * v2 + s * d2 + m * c2)
    k_vd, k_cross, a = (1.0 + c) * theta_rate, s * theta_rate, theta_acceleration
    omega_rate = (
        a * v0 + k_vd * d0 + s * e0 + k_cross * c0 + m * f0,
        a * v1 + k_vd * d1 + s * e1 + k_cross * c1 + m * f1,
        a * v2 + k_vd * d2 + s * e2 + k_cross * c2 + m * f2,
    )
    return omega, omega_rate
