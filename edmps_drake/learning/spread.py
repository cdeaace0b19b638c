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

What the rotation block measures (:func:`rotation_deviations`): each
demonstration's deviation from the mean orientation at the same ``u`` as
the world-frame rotation vector log(q_i ⊗ q̄*), the very error
``log(R_d Rᵀ)`` the Cartesian impedance controller applies its rotational
stiffness to, written in the axes of the frame the stiffness is about (the
skill's reference orientation, the controller's ``stiffness_frame``). Its
size is the angle between demonstration and mean, whatever chart the mean
was computed in, so the spread is a true angle also where demonstrations
start 120° apart.
"""
from __future__ import annotations

import numpy as np

from ..math import quaternion as quat

__all__ = ["demonstration_covariance", "rotation_deviations"]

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
    and the result is the floor. Memory O(N M) (the kernel is built in blocks,
    :func:`_smooth`), time linear in M for long grids.
    """
    n, m, d = values.shape
    cov = np.zeros((m, d, d))
    if n > 1:
        residual = values - values.mean(axis=0)
        cov = np.einsum("nmi,nmj->mij", residual, residual) / (n - 1)
        if smoothing > 0.0:
            cov = _smooth(u, cov.reshape(m, d * d), smoothing).reshape(m, d, d)
    cov[:, :3, :3] += floor[0] * np.eye(3)
    cov[:, 3:, 3:] += floor[1] * np.eye(3)
    return 0.5 * (cov + np.swapaxes(cov, 1, 2))


#: The kernel is evaluated at most this many times per smoothing width (grid points per σ); a finer grid
#: u is smoothed on a coarser one and interpolated back (linearly: a convex combination of covariances
#: stays one). At 50 points per σ the interpolation is within (1/50)²/8 = 5e-5 of the smoothed value's scale.
POINTS_PER_WIDTH = 50
#: ... but never on fewer than this many points (below it, u itself is the grid and nothing is interpolated).
MIN_GRID = 1000
#: Bytes of one block of kernel rows: the kernel of 25,000 samples would be 4.7 GiB whole.
KERNEL_BLOCK_BYTES = 32 << 20


def _smooth(u: np.ndarray, columns: np.ndarray, width: float) -> np.ndarray:
    """Row-normalized Gaussian-kernel average of ``columns (M, C)`` over ``u (M,)``, memory-bounded.

    The kernel (G x M) is built a block of rows at a time (:data:`KERNEL_BLOCK_BYTES`); for M above
    ``max(MIN_GRID, POINTS_PER_WIDTH / width)`` it is evaluated on that many points across ``u`` and
    interpolated back, so the cost is O(G M), linear in M, and the memory O(M) beyond the block.
    """
    m = len(u)
    n_grid = int(max(MIN_GRID, np.ceil(POINTS_PER_WIDTH * (u[-1] - u[0]) / width)))
    grid = u if m <= n_grid else np.linspace(u[0], u[-1], n_grid)
    rows = max(1, KERNEL_BLOCK_BYTES // (8 * m))
    smoothed = np.empty((len(grid), columns.shape[1]))
    for start in range(0, len(grid), rows):
        kernel = np.exp(-0.5 * ((grid[start:start + rows, None] - u[None, :]) / width) ** 2)
        kernel /= kernel.sum(axis=1, keepdims=True)
        smoothed[start:start + rows] = kernel @ columns
    if grid is u:
        return smoothed
    index = np.clip(np.searchsorted(grid, u, side="right") - 1, 0, len(grid) - 2)
    weight = ((u - grid[index]) / (grid[index + 1] - grid[index]))[:, None]
    return (1.0 - weight) * smoothed[index] + weight * smoothed[index + 1]


def rotation_deviations(quaternions: np.ndarray, mean: np.ndarray, frame: np.ndarray) -> np.ndarray:
    """Deviations ``(N, M, 3)`` (rad) of ``quaternions (N, M, 4)`` from ``mean (M, 4)``, in ``frame``'s axes.

    R_Fᵀ log(q_i ⊗ q̄*) (module doc), the shorter rotation: the conjugate
    q_F* ⊗ (q_i ⊗ q̄*) ⊗ q_F is the same rotation about the axis written in F.
    """
    frame = np.asarray(frame, dtype=float)
    relative = quat.multiply(quat.multiply(quat.conjugate(frame), quaternions),
                             quat.multiply(quat.conjugate(mean), frame)[None])
    relative *= np.where(relative[..., :1] < 0.0, -1.0, 1.0)
    return quat.to_rotation_vector(relative)
