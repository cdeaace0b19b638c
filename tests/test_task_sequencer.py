"""TaskSequencer, the pick-up timeline, its pose segments and the pick-up logger on their own."""
import unittest

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource, ConstantVectorSource

from edmps_drake.math import quaternion as quat
from edmps_drake.pickup.diagram import STAGE_DURATIONS, SETTLE, pickup_segments, pickup_timeline
from edmps_drake.pickup.targets import PickupTarget
from edmps_drake.systems.pose_segment import PoseSegment
from edmps_drake.systems.gripper import GRIPPER_CLOSED, GRIPPER_OPEN
from edmps_drake.systems.pickup_logger import PickupLogger
from edmps_drake.systems.task_sequencer import STAGES, TaskSequencer


class TaskSequencerTest(unittest.TestCase):
    def setUp(self):
        self.target = PickupTarget("blue", "blue", (0.55, 0.0, 0.0), 0.3)
        self.timeline = pickup_timeline(1.0, 2.0)
        reach_end = (self.target.pre_grasp_pose[0] + [0.0, 0.0, -0.003], self.target.pre_grasp_pose[1])
        self.segments = pickup_segments(self.timeline, self.target, reach_end)
        self.sequencer = TaskSequencer(self.timeline, self.segments, GRIPPER_OPEN)
        self.context = self.sequencer.CreateDefaultContext()
        self.reach_pose = RigidTransform([0.1, 0.2, 0.3])
        self.sequencer.GetInputPort("reach_pose").FixValue(self.context, AbstractValue.Make(self.reach_pose))
        for name, value in (("reach_velocity", 1.0), ("reach_acceleration", 2.0), ("reach_stiffness", 300.0),
                            ("reach_damping", 30.0)):
            self.sequencer.GetInputPort(name).FixValue(self.context, np.full(6, value))

    def output(self, name, t):
        self.context.SetTime(t)
        value = self.sequencer.GetOutputPort(name).Eval(self.context)
        return value

    def test_ports(self):
        self.assertEqual(self.sequencer.num_input_ports(), 5)
        for name, size in (("desired_spatial_velocity", 6), ("stiffness", 6), ("width_command", 1), ("stage", 1)):
            self.assertEqual(self.sequencer.GetOutputPort(name).size(), size)

    def test_timeline(self):
        self.assertAlmostEqual(self.timeline.start_of("approach"), 1.0 + 2.0 + SETTLE)
        self.assertAlmostEqual(self.timeline.end - self.timeline.start_of("approach"),
                               sum(STAGE_DURATIONS.values()))
        self.assertEqual([self.timeline.stage_at(self.timeline.start_of(s) + 1e-6) for s in STAGES],
                         list(range(len(STAGES))))

    def test_reach_is_passed_through(self):
        self.assertTrue(self.output("desired_pose", 2.0).IsExactlyEqualTo(self.reach_pose))
        np.testing.assert_array_equal(self.output("stiffness", 2.0), np.full(6, 300.0))
        np.testing.assert_array_equal(self.output("desired_spatial_velocity", 2.0), np.ones(6))
        self.assertEqual(self.output("width_command", 2.0)[0], GRIPPER_OPEN)

    def test_gripper_closes_for_lift_and_opens_for_release(self):
        for stage, width in (("approach", GRIPPER_OPEN), ("close", GRIPPER_CLOSED), ("lift", GRIPPER_CLOSED),
                             ("hold", GRIPPER_CLOSED), ("release", GRIPPER_OPEN)):
            t = self.timeline.start_of(stage) + 0.05
            self.assertEqual(self.output("width_command", t)[0], width, msg=stage)
            self.assertEqual(self.output("stage", t)[0], STAGES.index(stage))

    def test_segments_are_continuous_and_lift_10_cm(self):
        for before, after in zip(STAGES[1:-1], STAGES[2:]):
            t = self.timeline.start_of(after)
            end = self.segments[before].sample(t)[0]
            start = self.segments[after].sample(t)[0]
            np.testing.assert_allclose(end, start, atol=1e-12, err_msg=f"{before} -> {after}")
        grasp = self.target.grasp_pose[0]
        lifted = self.output("desired_pose", self.timeline.start_of("hold") + 0.5).translation()
        np.testing.assert_allclose(lifted - grasp, [0.0, 0.0, 0.10], atol=1e-12)

    def test_approach_starts_where_the_reach_hands_over(self):
        start = self.output("desired_pose", self.timeline.start_of("approach")).translation()
        np.testing.assert_allclose(start, self.target.pre_grasp_pose[0] + [0.0, 0.0, -0.003], atol=1e-12)
        velocity = self.output("desired_spatial_velocity", self.timeline.start_of("approach") + 0.5)
        self.assertLess(velocity[5], 0.0)          # moving down onto the cap

    def test_rejects_bad_parameters(self):
        incomplete = {stage: segment for stage, segment in self.segments.items() if stage != "retreat"}
        with self.assertRaisesRegex(ValueError, r"segments .*\['retreat'\]"):
            TaskSequencer(self.timeline, incomplete, GRIPPER_OPEN)
        for name, value in (("stiffness", np.ones(3)), ("stiffness", [np.nan] * 6), ("damping", [-1.0] * 6)):
            with self.subTest(name, value=value), self.assertRaisesRegex(ValueError, name):
                TaskSequencer(self.timeline, self.segments, GRIPPER_OPEN, **{name: value})
        with self.assertRaisesRegex(ValueError, "open_width"):
            TaskSequencer(self.timeline, self.segments, -0.01)


class PoseSegmentTest(unittest.TestCase):
    def test_twist_and_acceleration_match_finite_differences(self):
        # A generic start orientation and a tilted rotation, so a body-frame ω or a wrong
        # sign/order of the quaternion product would not match the world-frame derivative.
        q0 = quat.from_rotation_vector([0.3, -0.5, 0.9])
        q1 = quat.multiply(quat.from_rotation_vector(0.8 * np.array([1.0, 2.0, -1.0]) / np.sqrt(6.0)), q0)
        segment = PoseSegment(0.5, 1.2, np.array([0.5, 0.1, 0.3]), q0, np.array([0.4, -0.1, 0.4]), q1, 0.0)
        h = 1e-5
        for t in (0.6, 0.9, 1.1, 1.5):
            p_minus, q_minus, V_minus, _ = segment.sample(t - h)
            p_plus, q_plus, V_plus, _ = segment.sample(t + h)
            _, _, V, A = segment.sample(t)
            # World-frame ω: q(t + h) = exp(ω 2h) q(t - h).
            omega = quat.to_rotation_vector(quat.multiply(q_plus, quat.conjugate(q_minus))) / (2 * h)
            np.testing.assert_allclose(V[:3], omega, atol=1e-6, err_msg=f"ω at t = {t}")
            np.testing.assert_allclose(V[3:], (p_plus - p_minus) / (2 * h), atol=1e-6, err_msg=f"v at t = {t}")
            np.testing.assert_allclose(A, (V_plus - V_minus) / (2 * h), atol=1e-5, err_msg=f"A at t = {t}")
            self.assertGreater(np.linalg.norm(V[:3]), 0.1)


class PickupLoggerTest(unittest.TestCase):
    def test_each_simulation_starts_an_empty_log(self):
        builder = DiagramBuilder()
        poses = [RigidTransform([0.0, 0.0, 0.0]), RigidTransform([0.5, 0.0, 0.1]), RigidTransform([0.6, 0.2, 0.0])]
        logger = builder.AddSystem(PickupLogger(0, RigidTransform(), 1, neighbour_body_indices=[2]))
        body_poses = builder.AddSystem(ConstantValueSource(AbstractValue.Make(poses)))
        desired = builder.AddSystem(ConstantValueSource(AbstractValue.Make(RigidTransform())))
        stage = builder.AddSystem(ConstantVectorSource([3.0]))
        builder.Connect(body_poses.get_output_port(), logger.GetInputPort("body_poses"))
        builder.Connect(desired.get_output_port(), logger.GetInputPort("desired_pose"))
        builder.Connect(stage.get_output_port(), logger.GetInputPort("stage"))
        diagram = builder.Build()
        for start in (1.0, 1.0, 0.0):           # the same diagram simulated again, from another time too
            simulator = Simulator(diagram)
            simulator.get_mutable_context().SetTime(start)
            simulator.Initialize()
            simulator.AdvanceTo(start + 0.05)
            log = logger.samples()
            np.testing.assert_allclose(log["t"], start + 0.01 * np.arange(6), atol=1e-12)
            self.assertEqual(log["stage"].tolist(), [3] * 6)
            np.testing.assert_allclose(log["bottle"][:, :3, 3], np.tile([0.5, 0.0, 0.1], (6, 1)))
            np.testing.assert_allclose(log["neighbours"], np.tile([0.6, 0.2, 0.0], (6, 1, 1)))


if __name__ == "__main__":
    unittest.main()
