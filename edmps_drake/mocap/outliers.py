"""Marker samples that no hand could have reached: detected and turned into gaps.

A mislabelled or ghost marker shows as a sample metres away from its
neighbours. Left in, the low-pass filter smears it over the neighbouring
frames and the reach segmentation takes the jump for the movement (one 1 km
spike turned a reach into 12 samples spanning 5.65 m). A sample is an
outlier when it is farther from the median of its ±3 seen neighbours than a
hand moving at ``max_speed`` could have gone in the time to the farthest of
them; outliers become gaps, which :func:`edmps_drake.mocap.fill_gaps`
fills when short and refuses (naming the frames) when long.
"""

from __future__ import annotations

from typing import Iterable

import numpy as np

from .._validation import check_positive
from .gaps import gap_runs
from .markers import MarkerTrajectories

#: Default speed limit, m/s. Reaching and drinking movements peak near 1-2 m/s
#: and even fast throws stay below about 10 m/s at the hand; a marker sample
#: implying more is a measurement error, not a movement.
DEFAULT_MAX_SPEED_M_S = 10.0
_HALF_WINDOW = 3
#: Deviations always allowed, m (marker noise and reconstruction jitter).
_NOISE_M = 0.005


def outlier_mask(t: np.ndarray, positions: np.ndarray, max_speed: float = DEFAULT_MAX_SPEED_M_S) -> np.ndarray:
    """Boolean ``(M,)``: True at samples of ``positions (M, 3)`` m (NaN = gap) at times ``t (M,)`` s that are outliers.

    Vectorized: one sliding median over the seen samples.
    """
    positions = np.asarray(positions, dtype=float)
    seen = np.flatnonzero(~np.isnan(positions).any(axis=1))
    mask = np.zeros(len(positions), dtype=bool)
    if len(seen) <= _HALF_WINDOW:
        return mask  # too few samples to tell a spike from a movement
    p, ts = positions[seen], np.asarray(t, dtype=float)[seen]
    # Mirror padding: a spike in the first sample must not be its own median.
    padded = np.pad(p, ((_HALF_WINDOW, _HALF_WINDOW), (0, 0)), mode="reflect")
    windows = np.lib.stride_tricks.sliding_window_view(padded, 2 * _HALF_WINDOW + 1, axis=0)
    median = np.median(windows, axis=-1)
    k = np.arange(len(seen))
    reach = np.maximum(ts[np.minimum(k + _HALF_WINDOW, len(ts) - 1)] - ts, ts - ts[np.maximum(k - _HALF_WINDOW, 0)])
    mask[seen] = np.linalg.norm(p - median, axis=1) > max_speed * reach + _NOISE_M
    return mask


def remove_outliers(
    markers: MarkerTrajectories, labels: Iterable[str] | None = None, max_speed: float = DEFAULT_MAX_SPEED_M_S
) -> tuple[MarkerTrajectories, dict[str, list[tuple[int, int]]]]:
    """A copy of ``markers`` with outlier samples (module doc) set to NaN, and where they were.

    Args:
        markers: the trajectories, m; NaN for gaps.
        labels: markers to check (e.g. ``spec.marker_labels``); None checks all.
        max_speed: fastest plausible hand speed, m/s.

    Returns:
        ``(cleaned, found)``: ``found`` maps each label with outliers to its
        runs of outlier frames as (first, last) frame numbers of the source file.
    """
    max_speed = check_positive("max_speed", max_speed)
    columns = [markers.index(label) for label in labels] if labels is not None else range(len(markers.labels))
    data = np.array(markers.data)
    found: dict[str, list[tuple[int, int]]] = {}
    for column in columns:
        mask = outlier_mask(markers.t, data[:, column], max_speed)
        if mask.any():
            data[mask, column] = np.nan
            found[markers.labels[column]] = [
                (markers.frame_number(start), markers.frame_number(stop - 1)) for start, stop in gap_runs(mask)
            ]
    return (markers.with_data(data) if found else markers), found


def describe_outliers(
    found: dict[str, list[tuple[int, int]]], source: str, max_speed: float = DEFAULT_MAX_SPEED_M_S
) -> str:
    """One sentence naming the markers and frames :func:`remove_outliers` removed."""
    parts = [
        f"{label!r} at frame(s) " + ", ".join(f"{a}" if a == b else f"{a}-{b}" for a, b in runs)
        for label, runs in found.items()
    ]
    return f"{source}: samples implying a hand speed above {max_speed:g} m/s were treated as gaps: " + "; ".join(parts)
