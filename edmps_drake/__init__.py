"""edmps-drake: extended dynamic movement primitives for end-effector poses.

Learns position, rotation angle θ and rotation axis v ∈ S² from one or several
demonstrations, generalizes to new start and goal poses, scores the result
with the APE/RPE/PCC/AAE indicators, and executes it on a simulated Franka
Panda in Drake.
"""

from ._memory import MemoryLimitError, set_memory_limit
from .trajectory import PoseTrajectory, PoseTrajectoryBatch

__version__ = "0.2.0"

__all__ = ["PoseTrajectory", "PoseTrajectoryBatch", "MemoryLimitError", "set_memory_limit", "__version__"]
