"""Hand frames from markers: SO(3), presets on real data, recovery on synthetic data."""

from __future__ import annotations

import unittest

import numpy as np

from edmps_drake.math import quaternion as quat
from edmps_drake.mocap import (
    HandFrameSpec,
    MarkerTrajectories,
    align_to_robot_start,
    fill_gaps,
    frames_from_markers,
    hand_cluster,
    hand_poses,
    load_vicon_csv,
    lowpass_markers,
    styloids,
    synthetic_pickup_demonstrations,
)
from mocap_shared_data import vicon_file


def assert_rotations(test: unittest.TestCase, rotation: np.ndarray) -> None:
    identity = np.broadcast_to(np.eye(3), rotation.shape)
    np.testing.assert_allclose(np.swapaxes(rotation, -1, -2) @ rotation, identity, atol=1e-9)
    np.testing.assert_allclose(np.linalg.det(rotation), 1.0, atol=1e-9)


class RealDataPresetsTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls) -> None:
        cls.trial = load_vicon_csv(vicon_file("ADL001DR1.csv"))
        cls.static = load_vicon_csv(vicon_file("ADL001_static.csv"))

    def test_cluster_frame_is_in_so3_and_smooth(self) -> None:
        origin, rotation = frames_from_markers(self.trial, hand_cluster("R"))
        assert_rotations(self, rotation)
        # Raw ADL001DR1 has single-frame marker glitches of ~1 cm (HAN1 at frame 80,
        # HAN4 at frame 599), so smoothness is checked after the 10 Hz low-pass.
        smooth = lowpass_markers(self.trial, labels=hand_cluster("R").marker_labels)
        poses = hand_poses(smooth, hand_cluster("R"))
        step = np.degrees(quat.angular_distance(poses.quaternion[1:], poses.quaternion[:-1]))
        self.assertLess(step.max(), 5.0)  # no flips or jumps between 10 ms frames

    def test_styloid_frame_follows_the_cluster(self) -> None:
        cluster = hand_poses(self.trial, hand_cluster("R"))
        wrist = hand_poses(self.trial, styloids("R", static=self.static))
        assert_rotations(self, wrist.rotation_matrix)
        distance = np.linalg.norm(wrist.position - cluster.position, axis=1)
        # The styloids' midpoint sits ~7 cm proximal of the back-of-hand cluster, rigidly.
        self.assertLess(distance.max(), 0.10)
        self.assertLess(np.ptp(distance), 1e-9)
        relative = quat.multiply(quat.conjugate(cluster.quaternion), wrist.quaternion)
        self.assertLess(np.degrees(quat.angular_distance(relative, relative[0])).max(), 1e-6)

    def test_styloid_preset_needs_the_static_trial(self) -> None:
        with self.assertRaisesRegex(ValueError, "static trial"):
            styloids("R")

    def test_cluster_markers_of_the_left_hand(self) -> None:
        self.assertEqual(hand_cluster("L").marker_labels, ("LHAN1", "LHAN2", "LHAN3", "LHAN4"))
        with self.assertRaisesRegex(ValueError, "side"):
            hand_cluster("right")


class SpecTest(unittest.TestCase):
    def markers(self) -> MarkerTrajectories:
        points = np.array([[0.0, 0, 0], [1, 0, 0], [0.3, 1, 0], [0, 0, 1]])
        return MarkerTrajectories(
            np.arange(3) / 100.0, ["O", "X", "Y", "Z"], np.repeat(points[None], 3, 0), source="spec.csv"
        )

    def test_non_orthogonal_axes_are_orthonormalized(self) -> None:
        spec = HandFrameSpec(origin="O", x_from="O", x_to="X", y_from="O", y_to="Y")
        origin, rotation = frames_from_markers(self.markers(), spec)
        np.testing.assert_allclose(rotation[0], np.eye(3), atol=1e-12)
        np.testing.assert_allclose(origin[0], 0.0)

    def test_collinear_markers_are_an_error(self) -> None:
        spec = HandFrameSpec(origin="O", x_from="O", x_to="X", y_from="X", y_to="O")
        with self.assertRaisesRegex(ValueError, "spec.csv.*collinear"):
            frames_from_markers(self.markers(), spec)

    def test_gap_in_needed_marker_names_frames(self) -> None:
        markers = self.markers()
        data = np.array(markers.data)
        data[1, 1] = np.nan
        spec = HandFrameSpec(origin="O", x_from="O", x_to="X", y_from="O", y_to="Y")
        with self.assertRaisesRegex(ValueError, "'X' in spec.csv has 1 missing frame.*frames 1-1.*fill_gaps"):
            hand_poses(markers.with_data(data), spec)


class SyntheticRecoveryTest(unittest.TestCase):
    def test_smoothed_cluster_frame_recovers_ground_truth(self) -> None:
        demos = synthetic_pickup_demonstrations(seed=1)
        labels = demos.spec.marker_labels
        for markers, truth in zip(demos.markers, demos.poses):
            raw = hand_poses(fill_gaps(markers, labels=labels), demos.spec)
            smooth = hand_poses(lowpass_markers(fill_gaps(markers, labels=labels), labels=labels), demos.spec)
            raw_error = np.degrees(quat.angular_distance(raw.quaternion, truth.quaternion))
            error = np.degrees(quat.angular_distance(smooth.quaternion, truth.quaternion))
            self.assertLess(error.mean(), 1.0)
            self.assertLess(np.percentile(error, 95), 2.2)
            self.assertLess(error.mean(), raw_error.mean())
            self.assertLess(np.abs(smooth.position - truth.position).max(), 0.003)


class AlignToRobotTest(unittest.TestCase):
    def setUp(self) -> None:
        self.demos = synthetic_pickup_demonstrations(seed=2).poses
        self.p = np.array([0.4, 0.0, 0.3])
        self.q = quat.from_rotation_vector(np.array([np.pi, 0.0, 0.0]))

    def test_first_start_maps_to_robot_start_and_scatter_is_kept(self) -> None:
        for mode in ("world", "tool"):
            aligned = align_to_robot_start(self.demos, self.p, self.q, mode=mode)
            np.testing.assert_allclose(aligned[0].position[0], self.p, atol=1e-12)
            self.assertLess(quat.angular_distance(aligned[0].quaternion[0], self.q), 1e-9)
            for before, after in zip(self.demos, aligned):
                gap_before = np.linalg.norm(before.position[-1] - self.demos[0].position[-1])
                gap_after = np.linalg.norm(after.position[-1] - aligned[0].position[-1])
                self.assertAlmostEqual(gap_before, gap_after, places=12)
                turn_before = quat.angular_distance(before.quaternion[0], before.quaternion[-1])
                turn_after = quat.angular_distance(after.quaternion[0], after.quaternion[-1])
                self.assertAlmostEqual(float(turn_before), float(turn_after), places=9)

    def test_tool_mode_keeps_world_motion_directions(self) -> None:
        aligned = align_to_robot_start(self.demos, self.p, self.q, mode="tool")
        np.testing.assert_allclose(
            np.diff(aligned[1].position, axis=0), np.diff(self.demos[1].position, axis=0), atol=1e-12
        )

    def test_bad_start_pose(self) -> None:
        with self.assertRaisesRegex(ValueError, "start_quaternion"):
            align_to_robot_start(self.demos, self.p, [2.0, 0, 0, 0])
        with self.assertRaisesRegex(ValueError, "mode"):
            align_to_robot_start(self.demos, self.p, self.q, mode="joint")


if __name__ == "__main__":
    unittest.main()
