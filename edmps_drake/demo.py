"""The learning-and-generalization demo on the built-in reference demonstration."""

from __future__ import annotations

import numpy as np

from .dmp import EDMP
from .math import quaternion as quat
from .metrics import Indicators, evaluate
from .reference import reference_demonstration

#: Changed goals of the demo: (position offset m, rotation vector rad applied in the world frame).
DEMO_GOAL_CHANGES = {
    "+10 cm x, +30° x": ((0.10, 0.0, 0.0), (np.radians(30.0), 0.0, 0.0)),
    "-10 cm y, -30° z": ((0.0, -0.10, 0.0), (0.0, 0.0, -np.radians(30.0))),
    "+10 cm z, +30° y": ((0.0, 0.0, 0.10), (0.0, np.radians(30.0), 0.0)),
    "-10 cm xyz, 30° xy": ((-0.10, -0.10, -0.10), tuple(np.radians(30.0) * np.array([1, 1, 0]) / np.sqrt(2))),
}


def run_reference_demo(axis_system: str = "polar") -> dict[str, Indicators]:
    """Learns the reference demonstration and generalizes it to the demo goals; returns indicator rows."""
    demo = reference_demonstration()
    model = EDMP(axis_system=axis_system).fit(demo)
    rows = {"reproduction": evaluate(demo, model.generalize())}
    goal_p, goal_q = demo.goal_pose
    for name, (offset, rotation) in DEMO_GOAL_CHANGES.items():
        goal = (goal_p + np.asarray(offset), quat.multiply(quat.from_rotation_vector(rotation), goal_q))
        rows[name] = evaluate(demo, model.generalize(goal), goal_pose=goal)
    return rows
