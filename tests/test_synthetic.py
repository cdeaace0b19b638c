"""The synthetic demonstration generator: seeding and ranges of variation."""

from __future__ import annotations

import unittest

import numpy as np

from edmps_drake.math import quaternion as quat
from edmps_drake.mocap import hand_poses, synthetic_pickup_demonstrations
from edmps_drake.mocap.synthetic import CLUSTER_LAYOUT, DEFAULT_GOAL_POSITION, DEFAULT_START_POSITION


class SeedingTest(unittest.TestCase):
    def test_same_seed_same_demonstrations(self) -> None:
        a, b = synthetic_pickup_demonstrations(seed=7), synthetic_pickup_demonstrations(seed=7)
        for ma, mb, pa, pb in zip(a.markers, b.markers, a.poses, b.poses):
            np.testing.assert_array_equal(ma.data, mb.data)
            np.testing.assert_array_equal(pa.quaternion, pb.quaternion)

    def test_other_seed_other_demonstrations(self) -> None:
        a, b = synthetic_pickup_demonstrations(seed=7), synthetic_pickup_demonstrations(seed=8)
        self.assertFalse(np.allclose(a.poses[0].position[-1], b.poses[0].position[-1]))


class VariationTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls) -> None:
        cls.demos = synthetic_pickup_demonstrations(n_demos=8, seed=0)

    def test_count_rate_and_labels(self) -> None:
        self.assertEqual(len(self.demos.markers), 8)
        self.assertEqual(len(self.demos.poses), 8)
        for markers in self.demos.markers:
            self.assertAlmostEqual(markers.frame_rate, 100.0, places=6)
            self.assertEqual(markers.labels, ("SYN:RHAN1", "SYN:RHAN2", "SYN:RHAN3", "SYN:RHAN4"))

    def test_durations_within_15_percent(self) -> None:
        durations = [(stop - start - 1) / 100.0 for start, stop in self.demos.motion]
        self.assertTrue(all(0.85 - 0.011 <= d <= 1.15 + 0.011 for d in durations), durations)
        self.assertGreater(np.ptp(durations), 0.05)

    def test_start_and_goal_scatter_is_a_few_cm(self) -> None:
        starts = np.array([p.position[0] for p in self.demos.poses])
        goals = np.array([p.position[-1] for p in self.demos.poses])
        self.assertLess(np.linalg.norm(starts - DEFAULT_START_POSITION, axis=1).max(), 0.05)
        self.assertLess(np.linalg.norm(goals - DEFAULT_GOAL_POSITION, axis=1).max(), 0.10)
        self.assertGreater(goals.std(axis=0).mean(), 0.005)

    def test_rests_then_moves_smoothly_and_lifts(self) -> None:
        for pose, (start, stop) in zip(self.demos.poses, self.demos.motion):
            speed = np.linalg.norm(pose.linear_velocity, axis=1)
            self.assertLess(speed[:start].max(initial=0.0), 1e-9)
            self.assertLess(speed[stop:].max(initial=0.0), 1e-9)
            self.assertGreater(speed.max(), 0.3)
            chord_height = np.linspace(pose.position[start, 2], pose.position[stop - 1, 2], stop - start)
            self.assertGreater((pose.position[start:stop, 2] - chord_height).max(), 0.04)  # the via point

    def test_hand_turns_40_to_70_degrees_and_never_nears_identity(self) -> None:
        for pose in self.demos.poses:
            turn = np.degrees(quat.angular_distance(pose.quaternion[0], pose.quaternion[-1]))
            self.assertGreater(turn, 40.0)
            self.assertLess(turn, 70.0)
            identity = np.tile([1.0, 0, 0, 0], (pose.n_samples, 1))
            self.assertGreater(np.degrees(quat.angular_distance(pose.quaternion, identity)).min(), 90.0)
            # gripper-like: the body z axis points down
            self.assertLess(pose.rotation_matrix[0, 2, 2], -0.8)

    def test_marker_noise_is_about_1_mm(self) -> None:
        clean = synthetic_pickup_demonstrations(n_demos=1, seed=3, noise_m=0.0, gaps_per_demo=0)
        noisy = synthetic_pickup_demonstrations(n_demos=1, seed=3, gaps_per_demo=0)
        np.testing.assert_allclose(
            hand_poses(clean.markers[0], clean.spec).position, clean.poses[0].position, atol=1e-12
        )
        self.assertAlmostEqual(float(np.std(noisy.markers[0].data - clean.markers[0].data)), 0.001, delta=2e-4)

    def test_cluster_axes_are_not_orthogonal(self) -> None:
        edge_x = CLUSTER_LAYOUT[1] - CLUSTER_LAYOUT[0]
        edge_y = CLUSTER_LAYOUT[3] - CLUSTER_LAYOUT[0]
        cosine = edge_x @ edge_y / np.linalg.norm(edge_x) / np.linalg.norm(edge_y)
        self.assertGreater(abs(cosine), 0.05)

    def test_gaps_are_short_and_present(self) -> None:
        for markers in self.demos.markers:
            self.assertGreater(int(np.isnan(markers.data).any(axis=2).sum()), 0)
            self.assertLessEqual(int(np.isnan(markers.data).any(axis=2).sum(axis=0).max()), 12)

    def test_bad_arguments(self) -> None:
        with self.assertRaisesRegex(ValueError, "n_demos"):
            synthetic_pickup_demonstrations(n_demos=0)
        with self.assertRaisesRegex(ValueError, "goal_pose"):
            synthetic_pickup_demonstrations(goal_pose=([0.5, 0, 0.1],))


if __name__ == "__main__":
    unittest.main()
