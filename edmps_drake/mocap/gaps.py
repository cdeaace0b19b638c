"""Filling short gaps (occluded frames) in marker trajectories.

Policy:

* Interior gaps up to ``max_gap_s`` are interpolated, by default with a
  cubic spline through all seen samples of the marker (C² continuous, so the
  filled part has no velocity kink), or linearly (``method="linear"``).
* Leading and trailing gaps up to ``max_gap_s`` are filled by holding the
  first / last seen position: a spline would extrapolate (and diverge), and
  at the ends of a trial the hand is at rest, so holding is physically right.
* Longer gaps are never invented. In the markers that must be complete
  (``labels``) they raise ``ValueError`` naming the marker, the file and the
  frame range; in other markers they stay NaN.
"""

from __future__ import annotations

from typing import Iterable

import numpy as np
from scipy.interpolate import CubicSpline

from .._validation import check_positive
from .markers import MarkerTrajectories

#: Default longest gap that is filled, s. 0.1 s is 10 frames at 100 Hz: in
#: that time a reaching hand (peak speed ~0.6 m/s) moves a few cm along a
#: smooth path that a spline through the neighbouring samples reproduces to a
#: few mm; longer occlusions cover a large part of a ~1 s reach and would be
#: invented motion, not measured motion.
DEFAULT_MAX_GAP_S = 0.1

METHODS = ("cubic", "linear")


def fill_gaps(
    markers: MarkerTrajectories,
    max_gap_s: float = DEFAULT_MAX_GAP_S,
    labels: Iterable[str] | None = None,
    method: str = "cubic",
) -> MarkerTrajectories:
    """A copy of ``markers`` with gaps of at most ``max_gap_s`` seconds filled (see module doc).

    Args:
        markers: the trajectories, NaN for gaps.
        max_gap_s: longest gap filled, in s (default 0.1 s, see ``DEFAULT_MAX_GAP_S``).
        labels: markers that must come out complete (e.g. ``spec.marker_labels``
            of a hand frame): any gap left in them raises ``ValueError``, as
            does a marker never seen. Only these markers are processed. With
            ``None`` every marker is filled where possible and longer gaps
            (and never-seen markers) are left as NaN.
        method: ``"cubic"`` (spline) or ``"linear"`` interpolation of interior gaps.
    """
    max_gap_s = check_positive("max_gap_s", max_gap_s)
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}; got {method!r}")
    max_frames = int(np.floor(max_gap_s * markers.frame_rate + 1e-9))
    required = labels is not None
    columns = [markers.index(label) for label in labels] if required else range(len(markers.labels))
    data = np.array(markers.data)
    for column in columns:
        data[:, column] = _fill_marker(markers, column, max_frames, method, required)
    return markers.with_data(data)


def gap_runs(missing: np.ndarray) -> list[tuple[int, int]]:
    """``[(start, stop), ...]`` index ranges of consecutive True values in a boolean ``(M,)``."""
    padded = np.concatenate([[False], missing, [False]]).astype(int)
    edges = np.flatnonzero(np.diff(padded))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist()))


def _fill_marker(markers: MarkerTrajectories, column: int, max_frames: int, method: str, required: bool) -> np.ndarray:
    p = np.array(markers.data[:, column])
    missing = np.isnan(p).any(axis=1)
    label = markers.labels[column]
    if missing.all():
        if required:
            markers.positions(label)  # raises the "never seen" error
        return p
    seen = np.flatnonzero(~missing)
    interpolant = _interpolant(markers.t[seen], p[seen], method)
    for start, stop in gap_runs(missing):
        if stop - start > max_frames:
            if required:
                _raise_long_gap(markers, label, start, stop, max_frames)
            continue
        if start == 0:
            p[start:stop] = p[stop]
        elif stop == len(p):
            p[start:stop] = p[start - 1]
        else:
            p[start:stop] = interpolant(markers.t[start:stop])
    return p


def _interpolant(t: np.ndarray, p: np.ndarray, method: str):
    if method == "cubic" and len(t) >= 4:
        return CubicSpline(t, p, axis=0)
    return lambda query: np.stack([np.interp(query, t, p[:, k]) for k in range(3)], axis=-1)


def _raise_long_gap(markers: MarkerTrajectories, label: str, start: int, stop: int, max_frames: int) -> None:
    where = "leading" if start == 0 else "trailing" if stop == markers.n_frames else "interior"
    raise ValueError(
        f"marker {label!r} in {markers.source} has a gap of {stop - start} frames ({where}, "
        f"{(stop - start) / markers.frame_rate:.3f} s) at frames {markers.frame_number(start)}-"
        f"{markers.frame_number(stop - 1)}, longer than the {max_frames} frames that may be filled; "
        "raise max_gap_s if a longer interpolation is acceptable, or cut the trial "
        "(MarkerTrajectories.slice_frames) to the part where the marker is seen"
    )
