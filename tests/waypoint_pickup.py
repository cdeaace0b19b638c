"""Test fixture: a waypoint pick-up that checks controller + gripper + scene alone.

Not the project's pick-up pipeline (``edmps_drake.pickup`` drives the grasp
frame with the learned movement primitives); this one drives it through
hand-written waypoints with minimum-jerk segments, so a grasp failure can be
told apart from an EDMP failure:

    home -> 10 cm above the cap -> straight down onto the cap -> close
    -> lift 10 cm -> hold 1 s

and reports whether the bottle ended up in the hand, lifted.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Sequence

import numpy as np

from pydrake.common.eigen_geometry import AngleAxis
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem

from edmps_drake.systems.robot.gripper import GRIPPER_CLOSED, GRIPPER_OPEN
from edmps_drake.systems.robot.controllers import AddPandaControllers
from edmps_drake.pickup.scene import (
    AddPandaPickupPlant,
    BottlePlacement,
    bottle_pose,
    bottle_top_grasp_pose,
)


def _min_jerk(s: float) -> tuple[float, float, float]:
    """Minimum-jerk time scaling σ(s), dσ/ds, d²σ/ds² for s in [0, 1]."""
    s = min(1.0, max(0.0, s))
    return (
        s**3 * (10 - 15 * s + 6 * s**2),
        30 * s**2 * (1 - s) ** 2,
        60 * s * (1 - s) * (1 - 2 * s),
    )


class WaypointPoseSource(LeafSystem):
    """Piecewise minimum-jerk pose trajectory plus a gripper width schedule.

    Output ports: ``desired_pose`` (RigidTransform), ``desired_spatial_velocity``
    (6, [ω; v] world), ``desired_spatial_acceleration`` (6), ``width_command``
    (1, m).  Each segment moves straight (position) and along the geodesic
    (orientation) from the previous waypoint to its own, rest to rest.
    """

    def __init__(self, X_start: RigidTransform, segments: Sequence[tuple]):
        """Args:
        X_start: the initial pose.
        segments: (duration [s], X_target, width_command [m]) triples;
            the width command applies from the segment's start.
        """
        LeafSystem.__init__(self)
        self._segments = []
        t0, X0 = 0.0, X_start
        for duration, X1, width in segments:
            R_rel = X1.rotation() @ X0.rotation().inverse()
            aa = R_rel.ToAngleAxis()
            self._segments.append((t0, float(duration), X0, X1, aa.axis() * aa.angle(), float(width)))
            t0, X0 = t0 + duration, X1
        self.end_time = t0
        self._cache_time, self._cache = None, None
        self.DeclareAbstractOutputPort("desired_pose", lambda: AbstractValue.Make(RigidTransform()), self._calc_pose)
        self.DeclareVectorOutputPort("desired_spatial_velocity", 6, self._calc_velocity)
        self.DeclareVectorOutputPort("desired_spatial_acceleration", 6, self._calc_acceleration)
        self.DeclareVectorOutputPort("width_command", 1, self._calc_width)

    def _segment(self, t: float):
        for seg in self._segments:
            if t < seg[0] + seg[1]:
                return seg
        return self._segments[-1]

    def _eval(self, t: float):
        # All four outputs are evaluated at the same time each step; compute
        # the sample once.
        if self._cache_time == t:
            return self._cache
        self._cache_time, self._cache = t, self._sample(t)
        return self._cache

    def _sample(self, t: float):
        t0, T, X0, X1, rotvec, width = self._segment(t)
        s, ds, dds = _min_jerk((t - t0) / T)
        dp = X1.translation() - X0.translation()
        angle = np.linalg.norm(rotvec)
        R = X0.rotation()
        if angle > 0:
            R = RotationMatrix(AngleAxis(s * angle, rotvec / angle)) @ X0.rotation()
        X = RigidTransform(R, X0.translation() + s * dp)
        V = np.concatenate([rotvec * ds / T, dp * ds / T])
        A = np.concatenate([rotvec * dds / T**2, dp * dds / T**2])
        return X, V, A, width

    def _calc_pose(self, context, output) -> None:
        output.set_value(self._eval(context.get_time())[0])

    def _calc_velocity(self, context, output: BasicVector) -> None:
        output.SetFromVector(self._eval(context.get_time())[1])

    def _calc_acceleration(self, context, output: BasicVector) -> None:
        output.SetFromVector(self._eval(context.get_time())[2])

    def _calc_width(self, context, output: BasicVector) -> None:
        output.SetFromVector([self._eval(context.get_time())[3]])


@dataclasses.dataclass
class PickupResult:
    """Outcome of :func:`run_pickup` (lengths m, angles rad)."""

    lifted_height: float  # bottle bottom above the table at the end
    distance_to_hand: float  # cap-centre to grasp-frame distance at the end
    max_tilt_before_grasp: float  # bottle tilt until the gripper closes
    max_abs_torque: np.ndarray  # (7,) N·m
    realtime_factor: float  # sim time / wall time (depends on machine load)
    cpu_realtime_factor: float  # sim time / this process's CPU time
    sim_time: float

    @property
    def success(self) -> bool:
        return (
            self.lifted_height >= 0.08 and self.distance_to_hand < 0.03 and self.max_tilt_before_grasp < np.radians(5)
        )


#: Default placements of the three bystander yellow bottles, well away from
#: the pick-up workspace.
BYSTANDERS = ((0.85, -0.45), (0.85, 0.0), (0.85, 0.45))


def run_pickup(
    target: BottlePlacement = (0.55, 0.0),
    *,
    hand_yaw: float = 0.0,
    time_step: float = 2e-3,
    bystanders: Sequence[BottlePlacement] = BYSTANDERS,
    keep_gripper_open: bool = False,
    grasp_offset: Sequence[float] = (0.0, 0.0, 0.0),
    meshcat=None,
) -> PickupResult:
    """Simulates a top grasp of the blue bottle standing at ``target``.

    Args:
        target: blue bottle placement (x, y[, yaw]) on the table [m, rad].
        hand_yaw: yaw of the finger closing axis about world z [rad].
        time_step: discrete plant step [s].
        bystanders: placements of the three yellow bottles.
        keep_gripper_open: never close (a control experiment).
        grasp_offset: world-frame error [m] added to the commanded grasp
            position (to check tolerance to a misestimated bottle pose).
        meshcat: optional Meshcat to visualise (off in tests).
    """
    builder = DiagramBuilder()
    plant, scene_graph, panda, scene = AddPandaPickupPlant(
        builder, time_step=time_step, bottle_placements=[target, *bystanders]
    )
    controller, gripper = AddPandaControllers(builder, plant, panda)

    X_WBottle = bottle_pose(target)
    X_grasp = bottle_top_grasp_pose(X_WBottle, hand_yaw)
    X_grasp.set_translation(X_grasp.translation() + np.asarray(grasp_offset, float))
    above = RigidTransform(X_grasp.rotation(), X_grasp.translation() + [0, 0, 0.10])
    # Home pose of the grasp frame (the plant's default configuration).
    X_home = panda.grasp_frame.CalcPoseInWorld(plant.CreateDefaultContext())
    t_close = 1.5 + 1.0
    closed = GRIPPER_OPEN if keep_gripper_open else GRIPPER_CLOSED
    source = builder.AddSystem(
        WaypointPoseSource(
            X_home,
            [
                (1.5, above, GRIPPER_OPEN),
                (1.0, X_grasp, GRIPPER_OPEN),
                (0.6, X_grasp, closed),
                (1.0, above, closed),
                (1.0, above, closed),
            ],
        )
    )
    for name in ("desired_pose", "desired_spatial_velocity", "desired_spatial_acceleration"):
        builder.Connect(source.GetOutputPort(name), controller.GetInputPort(name))
    builder.Connect(source.GetOutputPort("width_command"), gripper.GetInputPort("width_command"))
    if meshcat is not None:
        from pydrake.visualization import AddDefaultVisualization

        AddDefaultVisualization(builder, meshcat)
    diagram = builder.Build()

    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyContextFromRoot(context)
    controller_context = controller.GetMyContextFromRoot(context)
    body = scene.blue_bottle.body
    max_tilt = 0.0
    max_torque = np.zeros(7)

    def monitor(root_context):
        nonlocal max_tilt, max_torque
        tau = controller.GetOutputPort("arm_torque").Eval(controller_context)
        max_torque = np.maximum(max_torque, np.abs(tau))
        if root_context.get_time() <= t_close:
            z = plant.EvalBodyPoseInWorld(plant_context, body).rotation().col(2)
            max_tilt = max(max_tilt, float(np.arccos(np.clip(z[2], -1.0, 1.0))))
        return None

    simulator.set_monitor(monitor)
    simulator.Initialize()
    start, start_cpu = time.perf_counter(), time.process_time()
    simulator.AdvanceTo(source.end_time)
    wall, cpu = time.perf_counter() - start, time.process_time() - start_cpu

    X_B = plant.EvalBodyPoseInWorld(plant_context, body)
    X_G = panda.grasp_frame.CalcPoseInWorld(plant_context)
    cap = X_B.multiply([0, 0, 0.1825])
    return PickupResult(
        lifted_height=float(X_B.translation()[2]),
        distance_to_hand=float(np.linalg.norm(cap - X_G.translation())),
        max_tilt_before_grasp=max_tilt,
        max_abs_torque=max_torque,
        realtime_factor=source.end_time / wall,
        cpu_realtime_factor=source.end_time / cpu,
        sim_time=source.end_time,
    )


if __name__ == "__main__":
    for time_step in (2e-3, 1e-3):
        for target, yaw in [((0.55, 0.0), 0.0), ((0.45, 0.2), 0.5), ((0.65, -0.25), -0.6)]:
            r = run_pickup(target, hand_yaw=yaw, time_step=time_step)
            print(
                f"dt={time_step * 1e3:.0f} ms target={target} yaw={yaw:+.1f}: "
                f"success={r.success} lifted={r.lifted_height * 100:.1f} cm "
                f"cap-to-grasp-frame={r.distance_to_hand * 1e3:.1f} mm "
                f"RTF wall={r.realtime_factor:.2f} cpu={r.cpu_realtime_factor:.2f}"
            )
