"""The bottle pick-up scenario on a simulated Franka Panda."""

from .diagram import PickupDiagram, build_pickup_diagram
from .run import (
    PickupOptions,
    PickupReport,
    PickupRun,
    TargetResult,
    learn_pickup_skill,
    robot_start_pose,
    run_pickup_scenario,
    run_pickups,
)
from .targets import PickupTarget, ReachabilityChecker, plan_targets

__all__ = [
    "PickupDiagram",
    "PickupOptions",
    "PickupReport",
    "PickupRun",
    "PickupTarget",
    "ReachabilityChecker",
    "TargetResult",
    "build_pickup_diagram",
    "learn_pickup_skill",
    "plan_targets",
    "robot_start_pose",
    "run_pickup_scenario",
    "run_pickups",
]
