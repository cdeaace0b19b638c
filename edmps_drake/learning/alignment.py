"""Temporal alignment of demonstrations by dynamic time warping (DTW).

Two repetitions of a reach rarely share their timing: one accelerates
early, another late; a two-hump reach puts its humps at different moments.
Averaging them at equal normalized time blurs the shape (the mean is slower
and flatter than any demonstration) and inflates the spread mid-movement.
DTW finds, per demonstration, a monotone warp ``w_i: [0, 1] -> [0, 1]`` of
its normalized time so that ``y_i(w_i(u))`` matches a common template.

What is matched: the *progress* along the demonstration's own path (arc
length over total arc length, 0 -> 1) and its speed profile (speed over the
peak speed). Both are free of the demonstration's position in space and of
its size, so demonstrations towards scattered goals still align by what they
share, the timing of the movement. The template starts as the mean profile
and is re-estimated from the warped demonstrations (DTW barycenter
averaging, Petitjean et al. 2011), two rounds by default.

The DTW runs on a coarse grid (``DTW_GRID`` points) with a Sakoe-Chiba band
(the warp may move a sample by at most ``band`` of the duration); each warp
is smoothed and made strictly increasing, then interpolated to the full grid.
The ends are pinned (w(0) = 0, w(1) = 1): the movement still starts and ends
where it did.
"""

from __future__ import annotations

import numpy as np

from .demonstrations import interp_columns

__all__ = ["time_warps", "apply_warps", "progress_and_speed"]

DTW_GRID = 100
DEFAULT_BAND = 0.15


def progress_and_speed(u: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """Features ``(N, M, 2)``: arc-length progress in [0, 1] and speed over peak speed of ``(N, M, 3)``."""
    step = np.linalg.norm(np.diff(positions, axis=1), axis=2)  # (N, M-1)
    arc = np.concatenate([np.zeros((positions.shape[0], 1)), np.cumsum(step, axis=1)], axis=1)
    progress = arc / np.maximum(arc[:, -1:], 1e-12)
    speed = np.linalg.norm(np.gradient(positions, u, axis=1), axis=2)
    return np.stack([progress, speed / np.maximum(speed.max(axis=1, keepdims=True), 1e-12)], axis=2)


def _dtw_path(cost: np.ndarray, band: int) -> tuple[np.ndarray, np.ndarray]:
    """Optimal monotone path (rows, cols) through ``cost (G, G)`` within ``|i - j| <= band``."""
    g = cost.shape[0]
    acc = np.full((g + 1, g + 1), np.inf)
    acc[0, 0] = 0.0
    for i in range(1, g + 1):
        lo, hi = max(1, i - band), min(g, i + band)
        diag_up = np.minimum(acc[i - 1, lo - 1 : hi], acc[i - 1, lo : hi + 1])  # from (i-1, j-1) or (i-1, j)
        row = cost[i - 1, lo - 1 : hi] + diag_up
        # The left neighbour (i, j-1) makes the row a running minimum: acc[j] = min(row[j], acc[j-1] + c[j]).
        for j in range(1, len(row)):
            row[j] = min(row[j], row[j - 1] + cost[i - 1, lo - 1 + j])
        acc[i, lo : hi + 1] = row
    i, j, rows, cols = g, g, [], []
    while i > 0 and j > 0:
        rows.append(i - 1)
        cols.append(j - 1)
        step = np.argmin([acc[i - 1, j - 1], acc[i - 1, j], acc[i, j - 1]])
        i, j = (i - 1, j - 1) if step == 0 else (i - 1, j) if step == 1 else (i, j - 1)
    return np.array(rows[::-1]), np.array(cols[::-1])


def _warp_from_path(rows: np.ndarray, cols: np.ndarray, g: int) -> np.ndarray:
    """Warp ``(G,)`` in [0, 1]: the mean matched demo time per template time, smoothed, strictly increasing."""
    matched = np.bincount(rows, weights=cols, minlength=g) / np.maximum(np.bincount(rows, minlength=g), 1)
    kernel = np.ones(5) / 5.0
    smooth = np.convolve(np.pad(matched, 2, mode="edge"), kernel, mode="valid")
    warp = smooth / (g - 1)
    warp = (warp - warp[0]) / max(warp[-1] - warp[0], 1e-12)
    # Strictly increasing: a warp may slow time down, never stop or reverse it.
    warp = np.maximum.accumulate(warp + np.linspace(0.0, 1e-6, g)) / (1.0 + 1e-6)
    warp[0], warp[-1] = 0.0, 1.0
    return warp


def time_warps(u: np.ndarray, positions: np.ndarray, band: float = DEFAULT_BAND, n_rounds: int = 2) -> np.ndarray:
    """Per-demonstration warps ``(N, M)`` of normalized time onto a common template (module doc).

    Args:
        u: the common normalized-time grid ``(M,)``.
        positions: ``(N, M, 3)`` demonstrations on that grid, m.
        band: largest shift of a sample, as a fraction of the duration.
        n_rounds: template re-estimations.
    """
    if not 0.0 < band <= 1.0:
        raise ValueError(f"alignment band must be in (0, 1]; got {band}")
    grid = np.linspace(0.0, 1.0, DTW_GRID)
    coarse = np.stack([interp_columns(grid, u, p[:, :3]) for p in positions])
    features = progress_and_speed(grid, coarse)  # (N, G, 2)
    width = max(1, int(round(band * (DTW_GRID - 1))))
    warps = np.tile(grid, (len(positions), 1))
    template = features.mean(axis=0)
    for _ in range(max(1, int(n_rounds))):
        for i, f in enumerate(features):
            cost = np.sum((template[:, None, :] - f[None, :, :]) ** 2, axis=2)
            warps[i] = _warp_from_path(*_dtw_path(cost, width), DTW_GRID)
        warped = apply_warps(grid, features, warps)
        template = warped.mean(axis=0)
    return np.stack([np.interp(u, grid, w) for w in warps])


def apply_warps(u: np.ndarray, values: np.ndarray, warps: np.ndarray) -> np.ndarray:
    """``values (N, M, D)`` on grid ``u`` resampled at the warped times: ``y_i(w_i(u))``."""
    return np.stack([interp_columns(w, u, v) for v, w in zip(values, warps)])
