"""Evaluation indicators (APE, RPE, PCCc, AAE, PCCr) and their printer."""
import unittest

import numpy as np

from edmps_drake import PoseTrajectory
from edmps_drake.dmp import EDMP
from edmps_drake.math import quaternion as quat
from edmps_drake.math import sphere
from edmps_drake.metrics import evaluate, format_tables, pearson, reference_rotation
from edmps_drake.reference import reference_demonstration


class MetricsTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.demo = reference_demonstration()
        cls.model = EDMP(reference_quaternion=None).fit(cls.demo)   # θ and v in the world frame, as evaluate()

    def test_perfect_reproduction_scores_zero_error_and_unit_correlation(self):
        row = evaluate(self.demo, self.demo)
        np.testing.assert_allclose(row.ape, 0.0, atol=1e-12)
        np.testing.assert_allclose(row.pcc_c, 1.0, atol=1e-12)
        np.testing.assert_allclose(row.pcc_r, 1.0, atol=1e-12)
        self.assertLess(row.aae, 1e-12)

    def test_known_end_offset_gives_ape_and_rpe(self):
        shifted = PoseTrajectory(self.demo.t, self.demo.position + np.array([0.002, 0.0, 0.0]) *
                                 np.linspace(0, 1, self.demo.n_samples)[:, None], self.demo.quaternion)
        row = evaluate(self.demo, shifted)
        np.testing.assert_allclose(row.ape, [0.002, 0, 0, 0], atol=1e-12)
        self.assertAlmostEqual(row.rpe[0], 0.002 / np.linalg.norm([0.2, 0.45, 0.15]), places=9)

    def test_mirrored_generalization_keeps_positive_pcc(self):
        # x mirrored about the start: displacement 0.2 -> -0.2, so η = -1 and the
        # paper's PCCc compares the path with the mirrored demonstration.
        position = self.demo.position.copy()
        position[:, 0] = 2.0 * position[0, 0] - position[:, 0]
        mirrored = PoseTrajectory(self.demo.t, position, self.demo.quaternion)
        goal = (position[-1], self.demo.quaternion[-1])
        row = evaluate(self.demo, mirrored, goal_pose=goal)
        self.assertGreater(row.pcc_c[0], 0.999)
        self.assertLess(row.ape[:3].max(), 1e-12)

    def test_axis_error_measured_on_sphere(self):
        p_g, q_g = self.demo.goal_pose
        goal = (p_g, quat.multiply(quat.from_rotation_vector([0.4, 0.0, 0.0]), q_g))
        wrong = self.model.generalize()            # ends at the demonstrated goal, not the new one
        row = evaluate(self.demo, wrong, goal_pose=goal)
        _, axis_new = self.model.decompose(goal[1][None])
        self.assertAlmostEqual(row.aae, float(sphere.geodesic_distance(self.demo.axis[-1], axis_new[0])), delta=1e-5)
        self.assertAlmostEqual(row.orientation_error, 0.4, delta=1e-5)

    def test_reference_rotation_maps_goal_and_start_direction(self):
        rng = np.random.default_rng(2)
        a0, ag, b0, bg = (v / np.linalg.norm(v) for v in rng.normal(size=(4, 3)))
        R = reference_rotation(a0, ag, b0, bg)
        np.testing.assert_allclose(R @ ag, bg, atol=1e-12)
        n1, n2 = np.cross(bg, R @ a0), np.cross(bg, b0)
        self.assertAlmostEqual(n1 @ n2 / np.linalg.norm(n1) / np.linalg.norm(n2), 1.0, places=9)

    def test_pearson_of_constant_series_is_nan(self):
        self.assertTrue(np.isnan(pearson(np.ones(10), np.arange(10.0))))
        self.assertAlmostEqual(float(pearson(np.arange(10.0), 3 * np.arange(10.0) + 1)), 1.0)

    def test_tables_print_mm_and_degrees(self):
        text = format_tables({"reproduction": evaluate(self.demo, self.model.generalize())})
        self.assertIn("Table 2", text)
        self.assertIn("Table 3", text)
        self.assertIn("reproduction", text)
        row = evaluate(self.demo, self.demo)
        as_json = row.as_dict()
        self.assertEqual(len(as_json["ape"]), 4)


class StillCoordinateTest(unittest.TestCase):
    def test_coordinate_that_does_not_move_has_no_correlation(self):
        demo = reference_demonstration()
        flat = demo.position.copy()
        flat[:, 2] = 0.3 + 1e-7 * np.sin(np.linspace(0, 20, demo.n_samples))   # z still, up to noise
        still = PoseTrajectory(demo.t, flat, demo.quaternion)
        row = evaluate(still, still)
        self.assertTrue(np.isnan(row.pcc_c[2]))
        np.testing.assert_allclose(row.pcc_c[[0, 1, 3]], 1.0, atol=1e-12)


class BadArgumentTest(unittest.TestCase):
    def test_bad_arguments_are_rejected_by_name(self):
        demo = reference_demonstration()
        goal_p, goal_q = demo.goal_pose
        cases = [({"duration": 0.0}, "duration must be a finite positive"),
                 ({"duration": "long"}, "duration must be a finite positive"),
                 ({"goal_pose": (goal_p * np.nan, goal_q)}, "goal_pose position contains NaN"),
                 ({"goal_pose": (goal_p[:2], goal_q)}, r"goal_pose position must have trailing shape \(3,\)"),
                 ({"goal_pose": (goal_p, 2.0 * goal_q)}, "goal_pose quaternion must hold unit quaternions"),
                 ({"start_pose": goal_p}, "start_pose must be a pair")]
        for kwargs, message in cases:
            with self.subTest(message=message), self.assertRaisesRegex(ValueError, message):
                evaluate(demo, demo, **kwargs)
        with self.assertRaisesRegex(ValueError, "generalized must be a PoseTrajectory"):
            evaluate(demo, demo.position)


class FrameQuaternionTest(unittest.TestCase):
    """Indicators of the orientation relative to a frame (a skill's reference orientation)."""

    @classmethod
    def setUpClass(cls):
        # A top grasp turning 55° about the vertical: in the world frame θ stays at π.
        t = np.linspace(0.0, 1.0, 200)
        yaw = np.radians(55.0) * (10 * t**3 - 15 * t**4 + 6 * t**5)
        down = quat.from_rotation_vector(np.array([np.pi, 0.0, 0.0]))
        q = quat.multiply(quat.from_rotation_vector(yaw[:, None] * np.array([0.0, 0.0, 1.0])), down)
        position = np.column_stack([0.5 + 0.1 * t, 0.05 * t, 0.3 - 0.1 * t])
        cls.top_grasp = PoseTrajectory(t, position, q)
        cls.frame = quat.multiply(down, quat.from_rotation_vector(np.array([0.0, np.pi / 2, 0.0])))

    def test_world_angle_of_a_top_grasp_is_still_and_scored_in_the_frame(self):
        world = evaluate(self.top_grasp, self.top_grasp)
        self.assertTrue(np.isnan(world.pcc_c[3]), "θ of a top grasp stays at π in the world frame")
        framed = evaluate(self.top_grasp, self.top_grasp, frame_quaternion=self.frame)
        np.testing.assert_allclose(framed.pcc_c, 1.0, atol=1e-9)
        np.testing.assert_allclose(framed.pcc_r, 1.0, atol=1e-9)

    def test_frame_leaves_position_and_orientation_errors_unchanged(self):
        perturbed = PoseTrajectory(self.top_grasp.t, self.top_grasp.position + 0.001,
                                   quat.multiply(quat.from_rotation_vector(np.array([0.0, 0.01, 0.0])),
                                                 self.top_grasp.quaternion))
        world = evaluate(self.top_grasp, perturbed)
        framed = evaluate(self.top_grasp, perturbed, frame_quaternion=self.frame)
        np.testing.assert_allclose(framed.ape[:3], world.ape[:3])
        self.assertAlmostEqual(framed.orientation_error, world.orientation_error, places=12)
        self.assertGreater(framed.aae, 1e-3)

    def test_bad_frame_is_rejected_by_name(self):
        with self.assertRaisesRegex(ValueError, "frame_quaternion"):
            evaluate(self.top_grasp, self.top_grasp, frame_quaternion=[1.0, 0.0, 0.0, 0.5])


if __name__ == "__main__":
    unittest.main()
