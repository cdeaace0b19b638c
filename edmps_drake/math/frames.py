"""Orthonormal frames from measured, noisy axis directions (paper Eq. 1–3)."""

from __future__ import annotations

import numpy as np

from .._validation import as_float_array

#: Smallest sine of the angle between x_direction and y_direction accepted: below
#: it the y axis is (nearly) parallel to x, and its component orthogonal to x is
#: dominated by rounding and marker noise, so the frame would be arbitrary.
MIN_SINE = 1e-6


def _scaled(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``v / max|v_i|`` per vector (exact powers do not matter) and which vectors are zero.

    Dividing by the largest component first keeps the norm finite for
    coordinates near the float limit (1e300² overflows) and above the
    underflow for tiny ones.
    """
    peak = np.max(np.abs(v), axis=-1, keepdims=True)
    zero = peak[..., 0] == 0.0
    return v / np.where(peak == 0.0, 1.0, peak), zero


def _first(mask: np.ndarray) -> int:
    return int(np.argmax(mask.reshape(-1)))


def gram_schmidt(x_direction: np.ndarray, y_direction: np.ndarray, z_direction: np.ndarray | None = None) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` from non-orthogonal axis directions ``(..., 3)``.

    The x axis keeps the direction of ``x_direction``; y is ``y_direction``
    with its x component removed; z completes a right-handed frame (x × y), so
    the result is in SO(3) (orthonormal to rounding, det = +1). Columns are the
    axes. The directions may have any finite length (they are scaled first).

    When ``z_direction`` is given it only fixes handedness: it must point to
    the same side as x × y, otherwise the markers describe a left-handed frame
    and a ``ValueError`` says so. A zero direction, or a y within
    ``MIN_SINE`` rad of parallel to x, raises ``ValueError`` naming the frame.
    """
    x = as_float_array("x_direction", x_direction, (3,))
    y = as_float_array("y_direction", y_direction, (3,))
    x, x_zero = _scaled(x)
    y, y_zero = _scaled(y)
    for name, zero in (("x_direction", x_zero), ("y_direction", y_zero)):
        if np.any(zero):
            raise ValueError(f"{name} is zero at frame {_first(zero)}; check that the markers defining it are distinct")
    ex = x / np.linalg.norm(x, axis=-1, keepdims=True)
    ey = y - np.sum(y * ex, axis=-1, keepdims=True) * ex
    # A second pass removes what rounding left of the x component (classical
    # Gram-Schmidt loses orthogonality in proportion to 1/sin(angle)).
    ey -= np.sum(ey * ex, axis=-1, keepdims=True) * ex
    sine = np.linalg.norm(ey, axis=-1) / np.linalg.norm(y, axis=-1)
    degenerate = sine < MIN_SINE
    if np.any(degenerate):
        k = _first(degenerate)
        raise ValueError(
            f"y_direction is (nearly) parallel to x_direction at frame {k} (sine of the angle "
            f"{sine.reshape(-1)[k]:.3g}, at least {MIN_SINE:g} needed), so the frame is undefined; "
            "check that the markers defining the axes are not collinear"
        )
    ey /= np.linalg.norm(ey, axis=-1, keepdims=True)
    ez = np.cross(ex, ey)
    if z_direction is not None:
        z = as_float_array("z_direction", z_direction, (3,))
        if np.any(np.sum(_scaled(z)[0] * ez, axis=-1) <= 0.0):
            raise ValueError(
                "z_direction points opposite to x × y: the axis directions form a "
                "left-handed frame; swap two of them or negate z_direction"
            )
    return np.stack([ex, ey, ez], axis=-1)
