"""From a marker recording to one reach demonstration: outliers, gaps, smoothing, hand frame, segment."""
from __future__ import annotations

import warnings

from ..trajectory import PoseTrajectory
from .filtering import DEFAULT_CUTOFF_HZ, lowpass_markers
from .gaps import DEFAULT_MAX_GAP_S, fill_gaps
from .hand_frame import HandFrameSpec, hand_poses
from .markers import MarkerTrajectories
from .outliers import DEFAULT_MAX_SPEED_M_S, describe_outliers, remove_outliers
from .segmentation import segment_reach


class MarkerOutlierWarning(UserWarning):
    """Marker samples beyond any hand speed were treated as gaps and filled."""


def demonstration_from_markers(markers: MarkerTrajectories, spec: HandFrameSpec, segment: bool = True,
                               max_gap_s: float = DEFAULT_MAX_GAP_S,
                               cutoff_hz: float = DEFAULT_CUTOFF_HZ,
                               max_speed: float = DEFAULT_MAX_SPEED_M_S) -> PoseTrajectory:
    """Hand poses of a recording: drop outliers, fill gaps, low-pass, Gram-Schmidt frame, and (optionally) the reach.

    Only the markers the hand frame needs are processed, so a long gap
    elsewhere does not stop the pipeline; a long gap in a needed marker
    raises ``ValueError`` naming it, the file and the frames. Samples that
    would need a hand faster than ``max_speed`` (m/s) become gaps: filled
    with a :class:`MarkerOutlierWarning` naming the frames when short,
    refused (the error names them too) when longer than ``max_gap_s``.
    """
    labels = spec.marker_labels
    markers, outliers = remove_outliers(markers, labels, max_speed)
    try:
        filled = fill_gaps(markers, max_gap_s=max_gap_s, labels=labels)
    except ValueError as error:
        if outliers:
            raise ValueError(f"{error} ({describe_outliers(outliers, markers.source, max_speed)})") from None
        raise
    if outliers:
        warnings.warn(describe_outliers(outliers, markers.source, max_speed) + "; they were filled",
                      MarkerOutlierWarning, stacklevel=2)
    poses = hand_poses(lowpass_markers(filled, cutoff_hz=cutoff_hz, labels=labels), spec)
    return segment_reach(poses).trajectory if segment else poses
