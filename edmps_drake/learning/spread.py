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


def demonstration_covariance(
    u: np.ndarray,
    values: np.ndarray,
    smoothing: float = DEFAULT_SMOOTHING,
    floor: tuple[float, float] = (DEFAULT_POSITION_FLOOR, DEFAULT_ROTATION_FLOOR),
) -> np.ndarray:
    """Smoothed cross-sectional covariance ``(M, 6, 6)`` of ``values (N, M, 6)`` on the grid ``u (M,)``.

    Position (m²) then rotation-vector (rad²) blocks; ``floor`` is added to
    their diagonals. With one demonstration there is no spread to measure
    and the result is the floor. Memory O(N M), time linear in M for long
    grids (:func:`_smooth`).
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


#: Up to this many samples the M x M kernel is applied as it is (8 MB at most).
MIN_GRID = 1000
#: A longer grid is smoothed on a uniform one of this many points per smoothing width σ (or MIN_GRID).
POINTS_PER_WIDTH = 50
#: The kernel is cut at this many σ: exp(-8²/2) = 1.3e-14 of its peak.
KERNEL_REACH = 8.0


def _smooth(u: np.ndarray, columns: np.ndarray, width: float) -> np.ndarray:
    """Row-normalized Gaussian-kernel average of ``columns (M, C)`` over ``u (M,)``; linear in M beyond
    :data:`MIN_GRID` samples.

    Up to ``MIN_GRID`` samples the M x M kernel is applied as it is. Beyond, the M x M kernel (4.7 GiB
    and quadratic time at 25,000 samples) is replaced by linear binning, as in binned kernel density
    estimation: each sample's value and weight are shared between its two neighbours on a uniform grid
    of ``G = max(MIN_GRID, POINTS_PER_WIDTH / σ)`` points, the bins are convolved with the kernel (cut
    at ``KERNEL_REACH`` σ), and the result is interpolated back to u (linearly: a convex combination of
    covariances stays one). With 50 grid points per σ the binning and interpolation change the smoothed
    value by about 2e-5 of its range (measured against the full kernel at 3,000 and 12,000 samples).
    Time O(M C + G C reach), memory O(M C + G C).
    """
    from scipy.ndimage import convolve1d

    m = len(u)
    if m <= MIN_GRID:
        kernel = np.exp(-0.5 * ((u[:, None] - u[None, :]) / width) ** 2)
        return (kernel @ columns) / kernel.sum(axis=1, keepdims=True)
    n_grid = int(max(MIN_GRID, np.ceil(POINTS_PER_WIDTH * (u[-1] - u[0]) / width)))
    grid = np.linspace(u[0], u[-1], n_grid)
    step = grid[1] - grid[0]
    index = np.clip(np.searchsorted(grid, u, side="right") - 1, 0, n_grid - 2)
    upper = (u - grid[index]) / step  # (M,) share of the upper neighbour
    lower = 1.0 - upper

    def bins(values: np.ndarray) -> np.ndarray:
        return np.bincount(index, lower * values, n_grid) + np.bincount(index + 1, upper * values, n_grid)

    binned = np.column_stack([bins(column) for column in columns.T] + [bins(np.ones(m))])  # last: the weights
    reach = min(n_grid - 1, int(np.ceil(KERNEL_REACH * width / step)))
    taps = np.exp(-0.5 * (np.arange(-reach, reach + 1) * step / width) ** 2)
    smoothed = convolve1d(binned, taps, axis=0, mode="constant", cval=0.0)
    smoothed = smoothed[:, :-1] / smoothed[:, -1:]
    return lower[:, None] * smoothed[index] + upper[:, None] * smoothed[index + 1]


def rotation_deviations(quaternions: np.ndarray, mean: np.ndarray, frame: np.ndarray) -> np.ndarray:
    """Deviations ``(N, M, 3)`` (rad) of ``quaternions (N, M, 4)`` from ``mean (M, 4)``, in ``frame``'s axes.

    R_Fᵀ log(q_i ⊗ q̄*) (module doc), the shorter rotation: the conjugate
    q_F* ⊗ (q_i ⊗ q̄*) ⊗ q_F is the same rotation about the axis written in F.
    """
    frame = np.asarray(frame, dtype=float)
    relative = quat.multiply(
        quat.multiply(quat.conjugate(frame), quaternions), quat.multiply(quat.conjugate(mean), frame)[None]
    )
    relative *= np.where(relative[..., :1] < 0.0, -1.0, 1.0)
    return quat.to_rotation_vector(relative)
