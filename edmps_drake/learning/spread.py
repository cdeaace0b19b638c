"""The demonstrations' spread over normalized time.

The GMR covariance (Eq. 26) adds to the demonstrations' spread the mixture's
own approximation error: each Gaussian is linear in the input, so where a
component covers a curved stretch its conditional covariance absorbs the
curvature. Five identical demonstrations then still show a 1.3-11 mm
position std, and a stiffness schedule built on it follows where the mixture
is coarse rather than where people disagree. Here the covariance is measured
where it lives, in the data: at each normalized time ``u`` the sample
covariance (1/(N-1), unbiased) of the N demonstrations, already on one grid,
in the goal frame and (optionally) time-aligned, about their
cross-sectional mean, smoothed over ``u`` with a Gaussian kernel.

The smoothing is needed because N is small: 5 demonstrations give a
per-sample estimate with 4 degrees of freedom (±70 %). A kernel of 5 % of
the movement pools about 18 % of it (some 20-180 samples per demonstration),
which brings the estimate within about ±25 % while the spread's rise and fall,
on the time scale of the whole movement, is kept. A floor keeps the
covariance positive definite; identical demonstrations give exactly the
floor, whose default, (0.1 mm)² and (0.1°)², is below the resolution of
motion capture.
"""
from __future__ import annotations

import numpy as np

__all__ = ["demonstration_covariance"]

DEFAULT_SMOOTHING = 0.05
#: Variance floors: (0.1 mm)² for position, (0.1°)² for the rotation vector.
DEFAULT_POSITION_FLOOR = 1e-8
DEFAULT_ROTATION_FLOOR = np.radians(0.1) ** 2


def demonstration_covariance(u: np.ndarray, values: np.ndarray, smoothing: float = DEFAULT_SMOOTHING,
                             floor: tuple[float, float] = (DEFAULT_POSITION_FLOOR, DEFAULT_ROTATION_FLOOR)
                             ) -> np.ndarray:
    """Smoothed cross-sectional covariance ``(M, 6, 6)`` of ``values (N, M, 6)`` on the grid ``u (M,)``.

    Position (m²) then rotation-vector (rad²) blocks; ``floor`` is added to
    their diagonals. With one demonstration there is no spread to measure
    and the result is the floor.
    """
    n, m, d = values.shape
    cov = np.zeros((m, d, d))
    if n > 1:
        residual = values - values.mean(axis=0)
        cov = np.einsum("nmi,nmj->mij", residual, residual) / (n - 1)
        if smoothing > 0.0:
            kernel = np.exp(-0.5 * ((u[:, None] - u[None, :]) / smoothing) ** 2)
            kernel /= kernel.sum(axis=1, keepdims=True)
            cov = (kernel @ cov.reshape(m, d * d)).reshape(m, d, d)
    cov[:, :3, :3] += floor[0] * np.eye(3)
    cov[:, 3:, 3:] += floor[1] * np.eye(3)
    return 0.5 * (cov + np.swapaxes(cov, 1, 2))
