"""From marker recordings to reach demonstrations (hand poses): outliers, gaps, smoothing, hand frame, segment."""

from __future__ import annotations

import warnings

from ..trajectory import PoseTrajectory
from .filtering import DEFAULT_CUTOFF_HZ, lowpass_markers
from .gaps import DEFAULT_MAX_GAP_S, fill_gaps
from .hand_frame import HandFrameSpec, hand_poses
from .markers import MarkerTrajectories
from .outliers import DEFAULT_MAX_SPEED_M_S, describe_outliers, remove_outliers
from .segmentation import check_reach_consistency, segment_reach


class MarkerOutlierWarning(UserWarning):
    """Marker samples beyond any hand speed were treated as gaps and filled."""


def demonstration_from_markers(
    markers: MarkerTrajectories,
    spec: HandFrameSpec,
    segment: bool = True,
    max_gap_s: float = DEFAULT_MAX_GAP_S,
    cutoff_hz: float = DEFAULT_CUTOFF_HZ,
    max_speed: float = DEFAULT_MAX_SPEED_M_S,
) -> PoseTrajectory:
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
        warnings.warn(
            describe_outliers(outliers, markers.source, max_speed) + "; they were filled",
            MarkerOutlierWarning,
            stacklevel=2,
        )
    poses = hand_poses(lowpass_markers(filled, cutoff_hz=cutoff_hz, labels=labels), spec)
    return segment_reach(poses).trajectory if segment else poses


def demonstration_list(demos) -> list:
    """``demos`` as a non-empty list: one ``PoseTrajectory`` or ``MarkerTrajectories``, or an iterable of them.

    ``ValueError`` naming the argument: ``None``, a number or a string is not a collection of
    demonstrations (a file name is loaded with :func:`edmps_drake.mocap.files.load_demonstration_file`).
    """
    if isinstance(demos, (PoseTrajectory, MarkerTrajectories)):
        return [demos]
    if demos is None or isinstance(demos, (str, bytes)) or not hasattr(demos, "__iter__"):
        raise ValueError(
            f"demos must be a list of PoseTrajectory or MarkerTrajectories demonstrations; got "
            f"{type(demos).__name__}; load files with edmps_drake.mocap.files.load_demonstration_file"
        )
    demos = list(demos)
    if not demos:
        raise ValueError("demos is empty; give at least one demonstration")
    return demos


def demonstrations_as_poses(
    demos, hand_frame: HandFrameSpec | None = None, segment: bool = True, keep_outlier_segments: bool = False
) -> list[PoseTrajectory]:
    """Demonstrations as hand poses, converted once where they enter: ``PoseTrajectory`` kept, marker
    recordings turned into poses with ``hand_frame`` (:func:`demonstration_from_markers`).

    Args:
        demos: one demonstration or an iterable of ``PoseTrajectory`` / ``MarkerTrajectories``.
        hand_frame: the ``HandFrameSpec`` for marker recordings (e.g. ``hand_cluster("R")``); unused for poses.
        segment: cut marker recordings to the reach (onset to the pause before the lift); False keeps them whole.
        keep_outlier_segments: keep (with a ``SegmentationWarning``) a recording whose segmented reach
            lasts or travels more than 1.6x or less than 0.6x the median of the others, instead of
            refusing it (``ValueError`` naming its file;
            :func:`~edmps_drake.mocap.segmentation.check_reach_consistency`).

    ``ValueError`` naming the argument for anything else, and for markers without ``hand_frame``.
    """
    if hand_frame is not None and not isinstance(hand_frame, HandFrameSpec):
        raise ValueError(
            f"hand_frame must be a HandFrameSpec (e.g. edmps_drake.mocap.hand_cluster('R') or "
            f"styloids('R', static)) or None; got {hand_frame!r} ({type(hand_frame).__name__})"
        )
    poses, segmented = [], []
    for i, demo in enumerate(demonstration_list(demos)):
        if isinstance(demo, PoseTrajectory):
            poses.append(demo)
        elif isinstance(demo, MarkerTrajectories):
            if hand_frame is None:
                raise ValueError(
                    f"demos[{i}] holds markers; pass hand_frame (e.g. "
                    "edmps_drake.mocap.hand_cluster('R')) to build hand poses from them"
                )
            poses.append(demonstration_from_markers(demo, hand_frame, segment=segment))
            segmented.append((poses[-1], demo.source))
        else:
            raise ValueError(f"demos[{i}] must be a PoseTrajectory or MarkerTrajectories; got {type(demo).__name__}")
    if segment and segmented:
        check_reach_consistency(*zip(*segmented), keep_outliers=keep_outlier_segments)
    return poses
