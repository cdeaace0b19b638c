"""TaskSequencer of the continuous pick-up and its pose segments on their own (no plant)."""
import unittest

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.analysis import Simulator

from edmps_drake.math import quaternion as quat
from edmps_drake.systems.robot.gripper import GRIPPER_CLOSED, GRIPPER_OPEN
from edmps_drake.pickup.pose_segment import PoseSegment
from edmps_drake.pickup.sequencer import STAGE_DURATIONS, STAGES, TaskSequencer

DT = 0.01


class TaskSequencerTest(unittest.TestCase):
    """Two targets: reach (until the phase has decayed) -> the timed stages -> the next reach -> done."""

    def setUp(self):
        self.sequencer = TaskSequencer([2, 0], reach_end_phase=0.01, dt=DT, open_width=GRIPPER_OPEN,
                                       closed_width=GRIPPER_CLOSED, approach_height=0.08, lift_height=0.1,
                                       place_clearance=0.003)
        self.simulator = Simulator(self.sequencer)
        self.context = self.simulator.get_mutable_context()
        self.reach_pose = RigidTransform(RotationMatrix.MakeXRotation(np.pi), [0.5, 0.1, 0.35])
        self.grasp = RigidTransform(RotationMatrix.MakeXRotation(np.pi), [0.5, 0.1, 0.2])
        self.fix("reach_pose", AbstractValue.Make(self.reach_pose))
        self.fix("grasp_pose", AbstractValue.Make(self.grasp))
        for name, value in (("reach_velocity", 1.0), ("reach_acceleration", 2.0), ("reach_stiffness", 300.0)):
            self.fix(name, np.full(6, value))
        self.fix("reach_movement", [0.0])
        self.fix("phase", [1.0])

    def fix(self, name, value):
        self.sequencer.GetInputPort(name).FixValue(self.context, value)

    def output(self, name):
        return self.sequencer.GetOutputPort(name).Eval(self.context)

    def stage(self):
        return STAGES[int(self.output("stage")[0])]

    def test_reach_waits_for_the_phase_then_the_stages_follow_in_time(self):
        self.simulator.AdvanceTo(3.0)
        self.assertEqual(self.stage(), "reach")            # the phase has not decayed: the reach goes on
        self.assertTrue(self.output("desired_pose").IsExactlyEqualTo(self.reach_pose))
        np.testing.assert_array_equal(self.output("stiffness"), np.full(6, 300.0))
        self.fix("phase", [0.005])
        t = 3.0
        for stage in STAGES[1:-1]:
            self.simulator.AdvanceTo(t + 0.02)
            self.assertEqual(self.stage(), stage)
            t += STAGE_DURATIONS[stage]
            self.simulator.AdvanceTo(t - 0.005)
            self.assertEqual(self.stage(), stage, msg=f"{stage} ended early")
        # The approach started where the reach handed over and ended on the grasp; the lift is 10 cm.
        self.simulator.AdvanceTo(t + 0.02)
        self.assertEqual(self.stage(), "reach")
        self.assertEqual(self.output("target")[0], 0.0)
        self.assertEqual(self.output("movement")[0], 1.0)

    def test_segments_and_gripper(self):
        self.fix("phase", [0.005])
        starts = {}
        t = 0.0                 # the phase is already low at the first update: the approach starts at 0
        for stage in STAGES[1:-1]:
            starts[stage] = t
            t += STAGE_DURATIONS[stage]
        samples = {}
        for stage in STAGES[1:-1]:
            self.simulator.AdvanceTo(starts[stage] + STAGE_DURATIONS[stage] - 0.001)
            self.assertEqual(self.stage(), stage)
            samples[stage] = (self.output("desired_pose").translation().copy(), self.output("width_command")[0])
        np.testing.assert_allclose(samples["approach"][0], self.grasp.translation(), atol=1e-6)
        np.testing.assert_allclose(samples["lift"][0] - self.grasp.translation(), [0, 0, 0.1], atol=1e-6)
        np.testing.assert_allclose(samples["retreat"][0] - self.grasp.translation(), [0, 0, 0.08], atol=1e-6)
        widths = {stage: width for stage, (_, width) in samples.items()}
        self.assertEqual(widths, {"approach": GRIPPER_OPEN, "close": GRIPPER_CLOSED, "lift": GRIPPER_CLOSED,
                                  "hold": GRIPPER_CLOSED, "place": GRIPPER_CLOSED, "release": GRIPPER_OPEN,
                                  "retreat": GRIPPER_OPEN})
        np.testing.assert_array_equal(self.output("stiffness"), self.sequencer._stiffness)

    def test_next_reach_holds_until_its_movement_started(self):
        self.fix("phase", [0.005])
        end = sum(STAGE_DURATIONS.values())
        self.simulator.AdvanceTo(end + 0.05)
        self.assertEqual(self.stage(), "reach")
        self.fix("phase", [1.0])
        retreat_end = self.grasp.translation() + [0.0, 0.0, 0.08]
        # The EDMP still reports movement 0: the hand holds the retreat's end, at rest.
        np.testing.assert_allclose(self.output("desired_pose").translation(), retreat_end, atol=1e-9)
        np.testing.assert_array_equal(self.output("desired_spatial_velocity"), np.zeros(6))
        self.fix("reach_movement", [1.0])
        self.assertTrue(self.output("desired_pose").IsExactlyEqualTo(self.reach_pose))
        # The second target's pick-up ends the run.
        self.fix("phase", [0.005])
        self.simulator.AdvanceTo(end + 0.1 + sum(STAGE_DURATIONS.values()))
        self.assertEqual(self.stage(), "done")
        np.testing.assert_allclose(self.output("desired_pose").translation(), retreat_end, atol=1e-9)

    def test_state_lives_in_the_context(self):
        self.fix("phase", [0.005])
        self.simulator.AdvanceTo(2.0)
        self.assertNotEqual(self.stage(), "reach")
        fresh = self.sequencer.CreateDefaultContext()
        self.assertEqual(self.sequencer.GetOutputPort("stage").Eval(fresh)[0], 0.0)

    def test_rejects_bad_parameters(self):
        common = dict(open_width=GRIPPER_OPEN, approach_height=0.08, lift_height=0.1, place_clearance=0.003)
        for kwargs, message in (({"targets": [], "reach_end_phase": 0.01}, "targets"),
                                ({"targets": [0], "reach_end_phase": 1.5}, "reach_end_phase"),
                                ({"targets": [0], "reach_end_phase": 0.01, "durations": {"lift": 1.0}}, "durations")):
            with self.subTest(message), self.assertRaisesRegex(ValueError, message):
                TaskSequencer(dt=DT, **kwargs, **common)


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


if __name__ == "__main__":
    unittest.main()
