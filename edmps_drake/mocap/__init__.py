"""Motion-capture input: marker files, gap filling, smoothing, hand frames, segmentation.

Typical pipeline for one Vicon trial::

    markers = load_vicon_csv("ADL001DR1.csv")            # m, s
    spec = hand_cluster("R")
    markers, outliers = remove_outliers(markers, labels=spec.marker_labels)
    markers = fill_gaps(markers, labels=spec.marker_labels)
    markers = lowpass_markers(markers, labels=spec.marker_labels)
    reach = segment_reach(hand_poses(markers, spec)).trajectory
    demos = align_to_robot_start([reach, ...], robot_position, robot_quaternion)
"""

from .c3d import load_c3d, save_c3d
from .filtering import lowpass, lowpass_markers, lowpass_poses
from .gaps import DEFAULT_MAX_GAP_S, fill_gaps
from .hand_frame import HandFrameSpec, VirtualMarker, frames_from_markers, hand_cluster, hand_poses, styloids
from .markers import MarkerTrajectories, strip_subject
from .outliers import DEFAULT_MAX_SPEED_M_S, remove_outliers
from .pipeline import demonstration_from_markers, demonstrations_as_poses
from .posefile import load_pose_file, save_pose_file
from .segmentation import ReachSegment, hand_speed, segment_reach
from .synthetic import SyntheticDemos, synthetic_pickup_demonstrations
from .transform import align_to_robot_start
from .vicon import load_vicon_csv

__all__ = [
    "MarkerTrajectories",
    "strip_subject",
    "load_vicon_csv",
    "load_c3d",
    "save_c3d",
    "load_pose_file",
    "save_pose_file",
    "fill_gaps",
    "DEFAULT_MAX_GAP_S",
    "remove_outliers",
    "DEFAULT_MAX_SPEED_M_S",
    "lowpass",
    "lowpass_markers",
    "lowpass_poses",
    "HandFrameSpec",
    "VirtualMarker",
    "frames_from_markers",
    "hand_cluster",
    "styloids",
    "hand_poses",
    "ReachSegment",
    "hand_speed",
    "segment_reach",
    "demonstration_from_markers",
    "demonstrations_as_poses",
    "align_to_robot_start",
    "SyntheticDemos",
    "synthetic_pickup_demonstrations",
]
