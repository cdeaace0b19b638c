"""GraspGoal: the live grasp goal follows the measured bottle through a first-order filter, position and
rotation alike."""

import unittest

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.analysis import Simulator

from edmps_drake.math import quaternion as quat
from edmps_drake.pickup.grasp_goal import GraspGoal, slerp
from edmps_drake.pickup.scene import bottle_top_grasp_pose

DT, T = 0.02, 0.1


class GraspGoalFilterTest(unittest.TestCase):
    def setUp(self):
        self.goal = GraspGoal([0], [0.3], approach_height=0.08, dt=DT, time_constant=T)
        self.simulator = Simulator(self.goal)
        self.context = self.simulator.get_mutable_context()
        self.goal.GetInputPort("target").FixValue(self.context, [0.0])
        self.place(RigidTransform([0.5, 0.0, 0.0]))
        self.simulator.AdvanceTo(0.5 * DT)  # the filter starts at the bottle

    def place(self, X):
        self.goal.GetInputPort("body_poses").FixValue(self.context, AbstractValue.Make([X]))

    def grasp(self):
        return self.goal.get_grasp_pose_output_port().Eval(self.context)

    def test_a_turned_and_moved_bottle_is_followed_with_one_gain(self):
        before = RigidTransform(self.grasp())  # a copy: the output value is reused
        moved = RigidTransform(RotationMatrix.MakeZRotation(0.4), [0.52, 0.01, 0.0])
        self.place(moved)
        target = bottle_top_grasp_pose(moved, 0.3)
        # The measured pose is reported at once; the filtered one has gone a fraction g of the way per step.
        self.assertTrue(
            self.goal.GetOutputPort("measured_grasp_pose").Eval(self.context).IsNearlyEqualTo(target, 1e-12)
        )
        gain = 1.0 - np.exp(-DT / T)
        for k in (1, 5, 20):
            self.simulator.AdvanceTo((k + 0.5) * DT)
            left = (1.0 - gain) ** k
            X = self.grasp()
            np.testing.assert_allclose(
                X.translation(), target.translation() + left * (before.translation() - target.translation()), atol=1e-12
            )
            # The top grasp's rotation is the hand yaw's whatever the bottle's (turning it changes nothing).
            np.testing.assert_allclose(X.rotation().matrix(), target.rotation().matrix(), atol=1e-9)
        pre = self.goal.get_pre_grasp_pose_output_port().Eval(self.context)
        np.testing.assert_allclose(pre.translation() - X.translation(), [0.0, 0.0, 0.08], atol=1e-12)


class SlerpTest(unittest.TestCase):
    def test_a_fraction_of_the_short_way(self):
        q0 = quat.from_rotation_vector([0.2, -0.4, 0.1])
        turn = np.array([0.3, 0.9, -0.6])
        q1 = quat.multiply(quat.from_rotation_vector(turn), q0)
        for fraction in (0.0, 0.181, 0.5, 1.0):
            expected = quat.multiply(quat.from_rotation_vector(fraction * turn), q0)
            for sign in (1.0, -1.0):  # either sign of the target: the same rotation
                with self.subTest(fraction=fraction, sign=sign):
                    self.assertAlmostEqual(abs(slerp(q0, sign * q1, fraction) @ expected), 1.0, places=12)


if __name__ == "__main__":
    unittest.main()
