"""Time derivatives of the EDMP's orientation and axis maps, in closed form.

The Drake systems need the desired angular velocity and acceleration of
q(t) = [cos θ/2, sin θ/2 v] and of the axis v(t) = Exp_g(X(t)) from the
states of the θ and tangent-plane DMPs; differentiating the maps analytically
avoids finite differences inside the control loop.
"""

from __future__ import annotations

import numpy as np


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b of two 3-vectors."""
    # np.cross costs ~20 µs for 3-vectors (axis handling); these run at every control step.
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def angular_velocity(theta: float, theta_rate: float, axis: np.ndarray, axis_rate: np.ndarray) -> np.ndarray:
    """Spatial angular velocity ω (3,) in rad/s of R(t) = exp(θ(t) [v(t)]×).

    ω = θ̇ v + sin θ v̇ + (1 - cos θ) (v × v̇), for a unit v with v·v̇ = 0
    (the left Jacobian of SO(3) applied to d(θv)/dt).
    """
    return theta_rate * axis + np.sin(theta) * axis_rate + (1.0 - np.cos(theta)) * cross3(axis, axis_rate)


def angular_acceleration(
    theta: float,
    theta_rate: float,
    theta_acceleration: float,
    axis: np.ndarray,
    axis_rate: np.ndarray,
    axis_acceleration: np.ndarray,
) -> np.ndarray:
    """ω̇ (3,) in rad/s², the time derivative of :func:`angular_velocity` (v̇ × v̇ = 0 drops out)."""
    s, c = np.sin(theta), np.cos(theta)
    return (
        theta_acceleration * axis
        + (1.0 + c) * theta_rate * axis_rate
        + s * axis_acceleration
        + s * theta_rate * cross3(axis, axis_rate)
        + (1.0 - c) * cross3(axis, axis_acceleration)
    )


def _exp_coefficients(r: float) -> tuple[float, float, float, float]:
    """cos r, S = sin r / r, T = (cos r - S) / r², U = -(S + 3T) / r², with series near r = 0."""
    if r < 1e-2:
        r2 = r * r
        return (
            np.cos(r),
            1.0 - r2 / 6.0 + r2 * r2 / 120.0,
            -1.0 / 3.0 + r2 / 30.0 - r2 * r2 / 840.0,
            1.0 / 15.0 - r2 / 210.0,
        )
    c, S = np.cos(r), np.sin(r) / r
    T = (c - S) / r**2
    return c, S, T, -(S + 3.0 * T) / r**2


def sphere_exp_derivatives(
    goal: np.ndarray, X: np.ndarray, X_rate: np.ndarray, X_acceleration: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(v, v̇, v̈) ``(3,)`` each of v(t) = Exp_goal(X(t)) for a tangent X at a fixed unit ``goal``.

    With r = |X|, S = sin r / r and a = X·Ẋ: v = cos r g + S X,
    v̇ = -S a g + T a X + S Ẋ and
    v̈ = -(T a² + S ȧ) g + (U a² + T ȧ) X + 2 T a Ẋ + S Ẍ, where
    ȧ = Ẋ·Ẋ + X·Ẍ and T, U are the smooth coefficients of :func:`_exp_coefficients`.
    """
    c, S, T, U = _exp_coefficients(float(np.sqrt(X @ X)))
    a = X @ X_rate
    a_rate = X_rate @ X_rate + X @ X_acceleration
    v = c * goal + S * X
    v_rate = -S * a * goal + T * a * X + S * X_rate
    v_acceleration = (
        -(T * a * a + S * a_rate) * goal + (U * a * a + T * a_rate) * X + 2.0 * T * a * X_rate + S * X_acceleration
    )
    return v, v_rate, v_acceleration
