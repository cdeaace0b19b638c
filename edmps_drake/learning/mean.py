"""The mean of demonstrations on a common grid, starting and ending as they do.

Why not the GMR mean: a GMR mean is a blend of K linear pieces. On one
noise-free reach (the built-in synthetic demonstration) it is 8.7, 4.2, 1.4
and 0.7 mm RMS from the reach itself for K = 3, 5, 10 and 12, i.e. its
approximation error is of the order of the demonstrations' spread; and at the
ends of the input range one component takes over, so the mean moves with
that component's slope (the secant of a curved stretch) instead of the
demonstrations' end velocity: 0.17 m/s against 0.02-0.04 m/s. Correcting the
GMR mean by a smooth fit of the demonstrations' residual about it still left
1.6-2.0 mm RMS on five copies of one reach with 4 mm noise, because the
mixture's kinks between components pass through.

What is used instead: the demonstrations are on one grid of normalized time
(and, optionally, aligned), so their cross-sectional mean is an unbiased
estimate of the mean path; it carries the samples' noise divided by N. It
is smoothed per coordinate by a Whittaker smoother (penalized least squares
on third differences, Whittaker 1923 / Eilers 2003, the discrete cousin of a
smoothing spline) whose penalty is chosen by generalized cross-validation
(Craven & Wahba 1979): the data decide how much to smooth, so identical
demonstrations are kept as they are and five noisy copies of one reach lose
most of their noise.

End speeds: averaging velocity vectors that point in scattered directions
shortens them (their spread parts cancel), so the mean would start and end
slower than a typical demonstration (0.73-0.86 of their speed on ADL001).
The mean's start and end velocity keep their direction and get the
demonstrations' typical speed (the median of their start or end speeds, each
from its own smoothed curve), blended in with a quintic Hermite term over the
first and last ``window`` of the movement that changes neither the start and
end values nor value, slope and curvature at the window's inner edge.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline

from .demonstrations import interp_columns

__all__ = ["whittaker", "smooth_columns", "smooth_mean", "match_end_speeds"]

DEFAULT_BOUNDARY_WINDOW = 0.1
#: Order of the difference penalty of the smoother (whittaker).
PENALTY_ORDER = 3
#: Largest grid the smoother works on (finer grids are smoothed there and interpolated back).
SMOOTHING_GRID = 200
#: The penalties GCV chooses from.
_PENALTIES = np.logspace(-6, 14, 81)


def whittaker(values: np.ndarray, order: int = PENALTY_ORDER) -> np.ndarray:
    """Whittaker smoother of the columns of ``values (M, C)`` on a uniform grid, each with its GCV penalty.

    Minimizes ``|y - z|² + λ |Δ^order z|²`` per column, ``λ`` chosen from a
    log grid by generalized cross-validation, ``GCV(λ) = M |y - z|² / (M -
    tr H)²``. One eigen decomposition of ``DᵀD`` serves every ``λ`` and
    every column. A third-order penalty leaves quadratics free, so at the ends
    the fit may keep decelerating into the last sample; a second-order one,
    like a natural spline, pulls the ends towards straight lines (measured:
    the mean then starts and ends 1.3-1.5 times faster than the demonstrations).
    """
    m = values.shape[0]
    if m <= order + 2:
        return values.copy()
    diff = np.diff(np.eye(m), n=order, axis=0)
    eigval, eigvec = np.linalg.eigh(diff.T @ diff)
    eigval = np.clip(eigval, 0.0, None)
    coef = eigvec.T @ values  # (M, C)
    shrink = 1.0 / (1.0 + _PENALTIES[:, None] * eigval[None, :])  # (L, M)
    residual = ((1.0 - shrink) ** 2) @ (coef**2)  # (L, C): |y - z|² in the eigenbasis
    dof = m - shrink.sum(axis=1, keepdims=True)  # (L, 1)
    best = np.argmin(residual / np.maximum(dof, 1e-9) ** 2, axis=0)  # (C,)
    return eigvec @ (shrink[best].T * coef)


def smooth_columns(u: np.ndarray, columns: np.ndarray) -> np.ndarray:
    """:func:`whittaker` of ``columns (M, C)`` on the uniform grid ``u``, via a coarser grid when M is large."""
    if len(u) <= SMOOTHING_GRID:
        return whittaker(columns)
    grid = np.linspace(u[0], u[-1], SMOOTHING_GRID)
    coarse = interp_columns(grid, u, columns)
    return CubicSpline(grid, whittaker(coarse), axis=0)(u)


def smooth_mean(u: np.ndarray, values: np.ndarray) -> np.ndarray:
    """The smoothed cross-sectional mean ``(M, D)`` of ``values (N, M, D)`` on the uniform grid ``u (M,)``."""
    return smooth_columns(u, values.mean(axis=0))


def _end_slopes(u: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each demonstration's start and end slope ``(N, D)`` (per unit u), from its own smoothed curve.

    Smoothed like the mean, so that the slopes compared are estimated alike
    and the samples' noise is taken out as far as the data allow (a finite
    difference of raw samples would be mostly noise).
    """
    n, m, d = values.shape
    smooth = smooth_columns(u, np.moveaxis(values, 0, 1).reshape(m, n * d)).reshape(m, n, d)
    slope = np.gradient(smooth, u, axis=0, edge_order=2)
    return slope[0], slope[-1]


def _typical_speed(slopes: np.ndarray, durations: np.ndarray) -> np.ndarray:
    """Typical velocity ``(D,)`` (per unit u, for the mean duration) of ``slopes (N, D)`` per unit u.

    Per 3-block (position, rotation): the direction of their mean, and the
    median of the demonstrations' speeds in physical units (slope / τ_i,
    robust to one demonstration that ends in a hurry) times the mean duration.
    """
    out = slopes.mean(axis=0)
    for block in (slice(0, 3), slice(3, 6)):
        norm = np.linalg.norm(out[block])
        if norm > 1e-12:
            speed = np.median(np.linalg.norm(slopes[:, block], axis=1) / durations)
            out[block] *= speed * durations.mean() / norm
    return out


def match_end_speeds(
    u: np.ndarray,
    mean: np.ndarray,
    values: np.ndarray,
    window: float = DEFAULT_BOUNDARY_WINDOW,
    durations: np.ndarray | None = None,
) -> np.ndarray:
    """``mean (M, 6)`` with its start and end velocity set to the demonstrations' typical one (module doc).

    Position (first 3 columns) and rotation (last 3) are treated separately;
    the mean keeps its start and end value; the change fades out over
    ``window`` (a fraction of the movement; 0 turns it off). ``durations
    (N,)`` are the demonstrations' τ_i in s (default: all equal), the mean
    lasting their mean.
    """
    if not 0.0 <= window < 0.5:
        raise ValueError(f"boundary_window must be in [0, 0.5) (a fraction of the movement); got {window}")
    if window == 0.0 or np.count_nonzero(u <= window) < 2 or len(u) < 5:
        return mean
    durations = np.ones(values.shape[0]) if durations is None else np.asarray(durations, dtype=float)
    out = mean.copy()
    slope_mean = np.gradient(mean, u, axis=0, edge_order=2)
    for (at, edge, sign), slopes_i in zip(((0.0, 0, 1.0), (1.0, -1, -1.0)), _end_slopes(u, values)):
        change = _typical_speed(slopes_i, durations) - slope_mean[edge]
        x = np.abs(u - at) / window
        inside = x < 1.0
        xi = x[inside][:, None]
        h_slope = xi - 6.0 * xi**3 + 8.0 * xi**4 - 3.0 * xi**5  # slope 1 at x = 0; value, slope, curvature 0 at 1
        # d/du = sign / window * d/dx: a slope change c needs sign * window * c in x units.
        out[inside] += h_slope * (sign * window * change)
    return out
