"""Controller + gripper + scene pick a bottle up from the top, without the EDMP (waypoints).

Each case simulates the full scene (Panda, table, 4 bottles; 2 ms SAP point
contact): approach 10 cm above the cap, descend straight onto it, close,
lift 10 cm, hold 1 s.  Success = bottle bottom >= 8 cm above the table at
the end, cap within 3 cm of the grasp frame (in the hand), and the bottle
tilted < 5° before the fingers closed (not knocked).
"""

import unittest

import numpy as np


from waypoint_pickup import run_pickup
from edmps_drake.systems.robot.gripper import GRIPPER_CLOSED, GRIPPER_OPEN, MakePandaGripperLaw, PandaGripperController
from edmps_drake.systems.robot.panda import ARM_TORQUE_LIMITS


class TestGripperController(unittest.TestCase):
    def test_ports_and_force_limit(self):
        gripper = PandaGripperController(max_force=40.0)
        self.assertEqual(gripper.GetInputPort("hand_state").size(), 4)
        self.assertEqual(gripper.GetInputPort("width_command").size(), 1)
        self.assertEqual(gripper.GetOutputPort("finger_force").size(), 2)
        context = gripper.CreateDefaultContext()
        gripper.GetInputPort("hand_state").FixValue(context, [0.02, 0.02, 0.0, 0.0])
        force = gripper.GetOutputPort("finger_force")
        gripper.GetInputPort("width_command").FixValue(context, [GRIPPER_CLOSED])
        np.testing.assert_allclose(force.Eval(context), [-40.0, -40.0])  # squeeze, clipped
        gripper.GetInputPort("width_command").FixValue(context, [GRIPPER_OPEN])
        np.testing.assert_allclose(force.Eval(context), [40.0, 40.0])
        gripper.GetInputPort("width_command").FixValue(context, [0.041])
        np.testing.assert_allclose(force.Eval(context), [2.0, 2.0])  # 1 mm · 2000 N/m

    def test_the_primitive_law_gives_the_controller_s_forces(self):
        # The pick-up runs the law as C++ primitives; the Python controller is its oracle, over states
        # that squeeze, open, saturate or not and are off-centre.
        law, python = (
            MakePandaGripperLaw(max_force=30.0, k_width=1500.0, k_center=80.0),
            PandaGripperController(max_force=30.0, k_width=1500.0, k_center=80.0),
        )
        contexts = law.CreateDefaultContext(), python.CreateDefaultContext()
        rng = np.random.default_rng(3)
        saturated = 0
        for _ in range(200):
            state, width = rng.uniform([0, 0, -0.1, -0.1], [0.04, 0.04, 0.1, 0.1]), rng.uniform(0.0, 0.08)
            forces = []
            for system, context in zip((law, python), contexts):
                system.GetInputPort("hand_state").FixValue(context, state)
                system.GetInputPort("width_command").FixValue(context, [width])
                forces.append(system.GetOutputPort("finger_force").Eval(context).copy())
            np.testing.assert_allclose(forces[0], forces[1], rtol=0, atol=1e-12)
            saturated += abs(forces[1].sum()) > 59.0
        self.assertGreater(saturated, 10)


class TestGraspPrototype(unittest.TestCase):
    def _check(self, target, hand_yaw, **kwargs):
        result = run_pickup(target, hand_yaw=hand_yaw, **kwargs)
        print(f"pickup {target} yaw {hand_yaw}: {result}")
        self.assertGreaterEqual(result.lifted_height, 0.08)
        self.assertLess(result.distance_to_hand, 0.03)
        self.assertLess(np.degrees(result.max_tilt_before_grasp), 5.0)
        self.assertTrue(np.all(result.max_abs_torque <= ARM_TORQUE_LIMITS + 1e-9))
        self.assertTrue(result.success)

    def test_centre(self):
        self._check((0.55, 0.0), 0.0)

    def test_near_left_rotated(self):
        self._check((0.45, 0.22, 0.7), 0.8)

    def test_far_right_rotated(self):
        self._check((0.65, -0.25, -1.0), -1.0)

    def test_far_left(self):
        self._check((0.62, 0.25), 0.4)

    def test_tolerates_misestimated_bottle_position(self):
        # The hand aims 1.5 cm beside and 5 mm below the cap's true position
        # (e.g. a learned trajectory that is slightly off): the open fingers
        # (8 cm gap around a 3 cm cap) still straddle it and centre it.
        self._check((0.5, -0.1), 0.3, grasp_offset=(0.01, -0.011, -0.005))

    def test_no_grasp_without_closing(self):
        # Control: with the gripper left open, the same motion must NOT lift
        # the bottle -- the success criteria can fail.
        result = run_pickup((0.55, 0.0), keep_gripper_open=True)
        self.assertLess(result.lifted_height, 0.01)
        self.assertFalse(result.success)


if __name__ == "__main__":
    unittest.main()
