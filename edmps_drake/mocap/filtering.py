"""Zero-phase low-pass Butterworth smoothing of marker and pose positions.

The standard treatment of marker data in biomechanics: a 4th-order
Butterworth low-pass at 10 Hz (human reaching has almost no power above
~6 Hz; marker noise is white), run forwards and backwards
(``scipy.signal.sosfiltfilt``) so the smoothed signal has no phase lag and
onsets are not shifted in time. Second-order sections keep the filter
numerically stable at low cut-off to sampling ratios.
"""

from __future__ import annotations

from typing import Iterable

import numpy as np
from scipy.signal import butter, sosfiltfilt

from .._validation import check_positive
from ..trajectory import PoseTrajectory
from .markers import MarkerTrajectories

DEFAULT_CUTOFF_HZ = 10.0
DEFAULT_ORDER = 4


def lowpass(
    signal: np.ndarray,
    frame_rate: float,
    cutoff_hz: float = DEFAULT_CUTOFF_HZ,
    order: int = DEFAULT_ORDER,
    name: str = "signal",
) -> np.ndarray:
    """Zero-phase Butterworth low-pass along axis 0 of ``signal`` ``(M, ...)`` sampled at ``frame_rate`` Hz.

    Raises ``ValueError`` if the cut-off is not below the Nyquist frequency,
    if ``signal`` holds NaN (fill gaps first) or if it is too short for the
    filter's edge padding (more than ``padding_length(order)`` samples needed).
    """
    frame_rate = check_positive("frame_rate", frame_rate)
    cutoff_hz = check_positive("cutoff_hz", cutoff_hz)
    if int(order) != order or order < 1:
        raise ValueError(f"order must be a positive integer; got {order}")
    if cutoff_hz >= 0.5 * frame_rate:
        raise ValueError(
            f"cutoff_hz = {cutoff_hz} Hz must be below the Nyquist frequency "
            f"{0.5 * frame_rate} Hz of the {frame_rate} Hz data"
        )
    signal = np.asarray(signal, dtype=float)
    if np.isnan(signal).any():
        raise ValueError(f"{name} has gaps (NaN); fill them first with edmps_drake.mocap.fill_gaps")
    padlen = padding_length(order)
    if signal.shape[0] <= padlen:
        raise ValueError(
            f"{name} has {signal.shape[0]} samples; zero-phase filtering of order {order} needs "
            f"more than {padlen} (edge padding); use a longer recording or a lower order"
        )
    sos = butter(int(order), cutoff_hz, fs=frame_rate, output="sos")
    return sosfiltfilt(sos, signal, axis=0, padlen=padlen)


def padding_length(order: int) -> int:
    """Edge padding (samples) used by ``sosfiltfilt`` for a Butterworth low-pass of ``order``.

    3 × (2 × n_sections + 1): scipy's default for even orders (for odd
    orders scipy pads 3 samples less). It is passed to ``sosfiltfilt``
    explicitly so the length check and the filter agree.
    """
    n_sections = (int(order) + 1) // 2
    return 3 * (2 * n_sections + 1)


def lowpass_markers(
    markers: MarkerTrajectories,
    cutoff_hz: float = DEFAULT_CUTOFF_HZ,
    order: int = DEFAULT_ORDER,
    labels: Iterable[str] | None = None,
) -> MarkerTrajectories:
    """A copy of ``markers`` with the positions of ``labels`` low-pass filtered.

    ``labels=None`` filters every marker that is seen in every frame and
    leaves the others (with gaps, or never seen) exactly as they are; name
    the markers you need explicitly to get an error for a marker with gaps.
    """
    data = np.array(markers.data)
    if labels is None:
        columns = [k for k in range(len(markers.labels)) if not np.isnan(data[:, k]).any()]
    else:
        columns = [markers.index(label) for label in labels]
    for k in columns:
        data[:, k] = lowpass(
            data[:, k], markers.frame_rate, cutoff_hz, order, name=f"marker {markers.labels[k]!r} in {markers.source}"
        )
    return markers.with_data(data)


def lowpass_poses(
    trajectory: PoseTrajectory, cutoff_hz: float = DEFAULT_CUTOFF_HZ, order: int = DEFAULT_ORDER
) -> PoseTrajectory:
    """The trajectory with its positions low-pass filtered; orientations are kept.

    For orientations, filter the markers (:func:`lowpass_markers`) before
    building the frame: the rotation is then smoothed consistently.
    """
    position = lowpass(trajectory.position, trajectory.sample_rate, cutoff_hz, order, name="trajectory position")
    return PoseTrajectory(trajectory.t, position, trajectory.quaternion)
