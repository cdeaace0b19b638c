"""The pick-up through a skill library: side grasps, the skill router, the CLI's library options (issue 20)."""

from __future__ import annotations

import tempfile
import unittest
import warnings
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import BasicVector
from scipy.spatial.transform import Rotation

from cli_runner import run
from edmps_drake.math import quaternion as quat
from edmps_drake.pickup.library import pickup_library
from edmps_drake.pickup.run import library_targets, synthetic_goal_pose
from edmps_drake.pickup.scene import (
    BOTTLE_CAP_RADIUS,
    BOTTLE_HEIGHT,
    BOTTLE_BODY_HEIGHT,
    bottle_grasp_pose,
    bottle_pose,
    bottle_top_grasp_pose,
)
from edmps_drake.pickup.skill_router import SkillRouter
from edmps_drake.pickup.targets import (
    SIDE_GRASP_TILT,
    PickupTarget,
    ReachabilityChecker,
    flipped_grasp,
    pick_order,
    plan_targets,
)
from edmps_drake.pickup.wrist import WRIST_LIMIT, predicted_wrist_angles


class SideGraspTest(unittest.TestCase):
    def test_tilt_zero_is_the_top_grasp(self):
        X = bottle_pose((0.5, -0.1, 0.3))
        a, b = bottle_top_grasp_pose(X, 0.4), bottle_grasp_pose(X, 0.4, 0.0)
        self.assertTrue(a.IsExactlyEqualTo(b))

    def test_side_grasp_points_away_from_the_base_at_the_cap_and_is_reachable(self):
        checker = ReachabilityChecker()
        for seed in range(7):
            targets = plan_targets(synthetic_goal_pose(), seed=seed, side_grasps=1)
            tilted = [t for t in targets if t.grasp_tilt]
            self.assertEqual(len(tilted), 1)
            side = tilted[0]
            self.assertEqual(targets[0].grasp_tilt, 0.0)  # the demonstrated bottle stays a top grasp
            farthest = max(targets[1:], key=lambda t: np.hypot(*t.placement[:2]))
            self.assertEqual(side.name, farthest.name)
            p, q = side.grasp_pose
            approach = quat.to_rotation_matrix(q)[:, 2]
            # 45° below the horizontal, horizontally along the bottle's azimuth from the base.
            self.assertAlmostEqual(np.degrees(np.arcsin(-approach[2])), 90.0 - np.degrees(SIDE_GRASP_TILT), places=6)
            outward = np.array([side.placement[0], side.placement[1], 0.0])
            self.assertGreater(approach @ outward / np.linalg.norm(outward), 0.7)
            # Between the cap's bottom and top, within the cap's radius of its axis.
            self.assertTrue(BOTTLE_BODY_HEIGHT < p[2] < BOTTLE_HEIGHT)
            self.assertLess(np.hypot(p[0] - side.placement[0], p[1] - side.placement[1]), BOTTLE_CAP_RADIUS)
            for pose in (side.pre_grasp_pose, side.grasp_pose):
                checker.check(side.name, *pose)  # raises when the Panda cannot take it

    def test_bad_side_grasps_are_refused_by_name(self):
        for bad in (-1, 4, 1.5, True):
            with self.subTest(bad=bad), self.assertRaisesRegex(ValueError, "side_grasps"):
                plan_targets(synthetic_goal_pose(), side_grasps=bad)


def _rotvec_in(frame: np.ndarray, q: np.ndarray) -> np.ndarray:
    """scipy's rotation vector of q relative to frame (both [w, x, y, z]): an oracle independent of the library's."""
    as_scipy = [Rotation.from_quat(np.r_[x[1:], x[0]]) for x in (frame, q)]
    return (as_scipy[0].inv() * as_scipy[1]).as_rotvec()


class FlippedGraspTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            cls.library = pickup_library(progress=lambda m: None, n_goals=2000, n_orientations=0)
        cls.checker = ReachabilityChecker()

    def test_flipped_goal_is_a_half_turned_top_grasp_on_the_other_hemisphere_reachable_and_covered(self):
        skill = self.library.skills_[0]
        demonstrated = _rotvec_in(skill.reference_quaternion, skill.mean.quaternion[-1])
        for seed in range(7):
            with self.subTest(seed=seed):
                targets = library_targets(self.library, seed, 1, 1, self.checker)
                flipped = [t for t in targets if t.flipped]
                self.assertEqual(len(flipped), 1)
                flip = flipped[0]
                self.assertEqual(flip.grasp_tilt, 0.0)
                goal = self.library.skills_[0].edmp.generalize().goal_pose
                drawn = next(t for t in plan_targets(goal, seed=seed) if t.name == flip.name)
                R, R0 = (quat.to_rotation_matrix(t.grasp_pose[1]) for t in (flip, drawn))
                np.testing.assert_allclose(R[:, 2], [0.0, 0.0, -1.0], atol=1e-9)  # still a top grasp
                # The closing axis turned about the vertical by about half a turn (π + δ, |δ| <= 50°, FLIP_OFFSETS).
                self.assertLess(R[:, 1] @ R0[:, 1], -np.cos(np.radians(50.0)) + 1e-9)
                np.testing.assert_allclose(flip.grasp_pose[0], drawn.grasp_pose[0], atol=1e-12)
                goal = _rotvec_in(skill.reference_quaternion, flip.pre_grasp_pose[1])
                angle = np.degrees(np.arccos(goal @ demonstrated / np.linalg.norm(goal) / np.linalg.norm(demonstrated)))
                self.assertGreater(angle, 90.0)
                # ... and as the demonstrated skill's EDMP decomposes it (its own branch choice).
                _, v = skill.edmp.decompose(flip.pre_grasp_pose[1][None], "goal")
                self.assertGreater(
                    np.degrees(np.arccos(v[0] @ skill.edmp.axis_.goal_ / np.linalg.norm(skill.edmp.axis_.goal_))), 90.0
                )
                self.assertAlmostEqual(
                    np.degrees(self.library.demonstrated_axis_angle(flip.pre_grasp_pose[1])[0]), angle, places=6
                )
                self.checker.check_target_poses(flip)  # raises when the Panda cannot take it
                choice = self.library.explain(flip.pre_grasp_pose[1])
                self.assertTrue(choice.covered, choice.reason)

    def test_bad_flipped_grasps_are_refused_by_name(self):
        for bad in (-1, 3, 1.5, True):
            with self.subTest(bad=bad), self.assertRaisesRegex(ValueError, "flipped_grasps"):
                plan_targets(synthetic_goal_pose(), side_grasps=1, flipped_grasps=bad)
        target = plan_targets(synthetic_goal_pose(), side_grasps=1)
        with self.assertRaisesRegex(ValueError, "yellow_"):
            flipped_grasp(next(t for t in target if t.grasp_tilt))


class WristTest(unittest.TestCase):
    def test_wrist_limit_is_the_models(self):
        plant, _ = ReachabilityChecker().robot_model
        joint = plant.GetJointByName("panda_joint7")
        self.assertAlmostEqual(joint.position_upper_limits()[0], WRIST_LIMIT, places=4)
        self.assertAlmostEqual(joint.position_lower_limits()[0], -WRIST_LIMIT, places=4)

    def test_a_half_turned_top_grasp_is_found_past_the_wrist_limit_from_home(self):
        checker = ReachabilityChecker()
        target = PickupTarget("yellow_2", "yellow", (0.42, 0.24, 0.0), np.radians(-153.9))
        q = checker.solve(*target.grasp_pose)
        self.assertIsNotNone(q)
        plant, panda = checker.robot_model
        context = plant.CreateDefaultContext()
        plant.SetPositions(context, q)
        X = panda.grasp_frame.CalcPoseInWorld(context)  # forward kinematics: the oracle of the solution
        np.testing.assert_allclose(X.translation(), target.grasp_pose[0], atol=1.5e-3)
        self.assertLess(
            quat.angular_distance(quat.from_rotation_matrix(X.rotation().matrix()), target.grasp_pose[1]),
            np.radians(1.1),
        )
        self.assertLess(q[6], -1.5)  # the wrist turned the other way from home's +0.79

    def test_predicted_wrist_is_the_inverse_kinematics_one_for_a_reach_from_home(self):
        checker = ReachabilityChecker()
        for placement, yaw in (((0.55, 0.0, 0.0), 0.0), ((0.45, -0.2, 0.0), 0.5), ((0.6, 0.2, 0.0), -0.7)):
            with self.subTest(placement=placement, yaw=yaw):
                target = PickupTarget("yellow_1", "yellow", placement, yaw)
                q = checker.solve(*target.pre_grasp_pose)  # a local solution from home: the same branch
                self.assertAlmostEqual(predicted_wrist_angles([target])[0], q[6], delta=0.1)

    def test_pick_order_keeps_the_listed_order_without_flips(self):
        targets = plan_targets(synthetic_goal_pose(), seed=1, side_grasps=1)
        self.assertEqual(pick_order(targets), [0, 1, 2, 3])


class SkillRouterTest(unittest.TestCase):
    def test_routes_the_goal_out_and_the_chosen_reach_in(self):
        idle = [
            (np.array([0.1, 0.0, 0.2]), np.array([1.0, 0.0, 0.0, 0.0])),
            (np.array([0.0, 0.3, 0.2]), np.array([0.0, 1.0, 0.0, 0.0])),
        ]
        router = SkillRouter([0, 1, 1], idle)
        context = router.CreateDefaultContext()
        live = RigidTransform(RotationMatrix.MakeZRotation(0.3), [0.5, 0.1, 0.3])
        router.GetInputPort("goal_pose").FixValue(context, live)
        for k in range(2):
            router.GetInputPort(f"reach_pose_{k}").FixValue(context, RigidTransform([float(k), 0.0, 0.0]))
            for name in ("velocity", "acceleration", "stiffness"):
                router.GetInputPort(f"reach_{name}_{k}").FixValue(context, BasicVector(np.full(6, 10.0 * k + 1)))
        for target, chosen in ((0, 0), (1, 1), (2, 1)):
            router.GetInputPort("target").FixValue(context, [float(target)])
            self.assertEqual(router.chosen(context), chosen)
            goal = router.GetOutputPort(f"goal_pose_{chosen}").Eval(context)
            self.assertTrue(goal.IsExactlyEqualTo(live))
            other = router.GetOutputPort(f"goal_pose_{1 - chosen}").Eval(context)
            np.testing.assert_array_equal(other.translation(), idle[1 - chosen][0])
            self.assertEqual(router.GetOutputPort("reach_pose").Eval(context).translation()[0], float(chosen))
            np.testing.assert_array_equal(
                router.GetOutputPort("reach_stiffness").Eval(context), np.full(6, 10.0 * chosen + 1)
            )

    def test_refuses_a_skill_index_it_does_not_have(self):
        with self.assertRaisesRegex(ValueError, "skill_of_target"):
            SkillRouter([0, 2], [(np.zeros(3), np.array([1.0, 0, 0, 0]))] * 2)


class LibraryCliTest(unittest.TestCase):
    def assertOneLine(self, code, err, pattern):
        self.assertEqual(code, 2, err)
        self.assertEqual(len(err.strip().splitlines()), 1, err)
        self.assertRegex(err, pattern)

    def test_bad_library_input_is_one_line_and_exit_2(self):
        with tempfile.TemporaryDirectory() as folder:
            folder = Path(folder)
            damaged = folder / "library.npz"
            damaged.write_bytes(b"PK\x03\x04 not really a zip")
            code, _, err = run("pickup", "--library", str(damaged), "--out", str(folder / "out"), "--no-meshcat")
            self.assertOneLine(code, err, str(damaged))
            code, _, err = run("pickup", "--side-grasps", "1", "--out", str(folder / "out"), "--no-meshcat")
            self.assertOneLine(code, err, "--side-grasps needs --library")
            code, _, err = run("pickup", "--flipped-grasps", "1", "--out", str(folder / "out"), "--no-meshcat")
            self.assertOneLine(code, err, "--flipped-grasps needs --library")
            code, _, err = run(
                "pickup",
                "--library",
                str(damaged),
                "--flipped-grasps",
                "3",
                "--out",
                str(folder / "out"),
                "--no-meshcat",
            )
            self.assertOneLine(code, err, "more than the 3 yellow bottles")
            (folder / "groups" / "empty").mkdir(parents=True)
            code, _, err = run("learn", "--library", str(folder / "groups"), "--out", str(folder / "lib.npz"))
            self.assertOneLine(code, err, "holds no demonstration file")
            code, _, err = run(
                "learn", "synthetic", "--library", str(folder / "groups"), "--out", str(folder / "lib.npz")
            )
            self.assertOneLine(code, err, "not both")
            self.assertFalse((folder / "lib.npz").exists())


if __name__ == "__main__":
    unittest.main()
