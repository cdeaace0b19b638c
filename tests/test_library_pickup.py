"""The pick-up through a skill library: side grasps, the skill router, the CLI's library options (issue 20)."""

from __future__ import annotations

import tempfile
import unittest
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import BasicVector

from cli_runner import run
from edmps_drake.math import quaternion as quat
from edmps_drake.pickup.run import synthetic_goal_pose
from edmps_drake.pickup.scene import (
    BOTTLE_CAP_RADIUS,
    BOTTLE_HEIGHT,
    BOTTLE_BODY_HEIGHT,
    bottle_grasp_pose,
    bottle_pose,
    bottle_top_grasp_pose,
)
from edmps_drake.pickup.skill_router import SkillRouter
from edmps_drake.pickup.targets import SIDE_GRASP_TILT, ReachabilityChecker, plan_targets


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
