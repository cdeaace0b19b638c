"""Reach-to-grasp segmentation on the real drinking trials and on synthetic reaches."""

from __future__ import annotations

import unittest

import numpy as np

from edmps_drake import PoseTrajectory
from edmps_drake.math import quaternion as quat
from edmps_drake.reference import minimum_jerk
from edmps_drake.mocap import (
    fill_gaps,
    hand_cluster,
    hand_poses,
    hand_speed,
    load_vicon_csv,
    lowpass_markers,
    segment_reach,
    synthetic_pickup_demonstrations,
)
from edmps_drake.mocap.segmentation import SegmentationWarning, check_reach_consistency, reach_travel
from mocap_shared_data import vicon_file


def reach_rotation_deg(trajectory: PoseTrajectory) -> float:
    return float(np.degrees(quat.angular_distance(trajectory.quaternion[0], trajectory.quaternion[-1])))


class RealDrinkingTrialsTest(unittest.TestCase):
    def test_reach_is_about_one_second_and_turns_the_hand(self) -> None:
        spec = hand_cluster("R")
        for k in range(1, 6):
            with self.subTest(trial=f"ADL001DR{k}"):
                markers = load_vicon_csv(vicon_file(f"ADL001DR{k}.csv"))
                markers = lowpass_markers(fill_gaps(markers, labels=spec.marker_labels), labels=spec.marker_labels)
                poses = hand_poses(markers, spec)
                reach = segment_reach(poses)
                self.assertGreater(reach.trajectory.duration, 0.6)
                self.assertLess(reach.trajectory.duration, 1.6)
                self.assertGreater(reach_rotation_deg(reach.trajectory), 30.0)
                self.assertLess(reach_rotation_deg(reach.trajectory), 90.0)
                self.assertEqual(reach.trajectory.t[0], 0.0)
                np.testing.assert_array_equal(reach.trajectory.position, poses.position[reach.start : reach.stop])
                # The reach starts at rest and ends slow, before the faster lift to the mouth.
                speed = hand_speed(poses)  # the speed the segmentation sees
                self.assertLess(speed[reach.start], 0.05 * speed[reach.peak] + 1e-9)
                self.assertLess(speed[reach.stop - 1], 0.2 * speed[reach.peak])
                self.assertGreater(speed[reach.stop :].max(), 1.5 * speed[reach.peak])

    def test_still_hand_of_a_left_hand_trial_is_no_reach(self) -> None:
        # The right hand rests on the table while the left hand drinks: its cluster
        # moves 0.3-0.7 mm, which the relative thresholds alone cut as a "reach".
        spec = hand_cluster("R")
        for k in (2, 4, 5):
            with self.subTest(trial=f"ADL001DL{k}"):
                markers = load_vicon_csv(vicon_file(f"ADL001DL{k}.csv"))
                markers = lowpass_markers(fill_gaps(markers, labels=spec.marker_labels), labels=spec.marker_labels)
                with self.assertRaisesRegex(ValueError, r"no reach found: .* m/s.* mm.*hand side"):
                    segment_reach(hand_poses(markers, spec))


def rest_move_rest(distance: float, duration: float) -> PoseTrajectory:
    """1 s at rest, a minimum-jerk move of ``distance`` m along x in ``duration`` s, then 1 s at rest."""
    t = np.arange(int(round(100 * (2.0 + duration)))) / 100.0
    x = distance * minimum_jerk((t - 1.0) / duration)
    return PoseTrajectory(t, np.column_stack([x, 0 * t, 0 * t]), np.tile([1.0, 0, 0, 0], (len(t), 1)))


class SyntheticReachTest(unittest.TestCase):
    def test_segment_matches_the_generated_reach(self) -> None:
        demos = synthetic_pickup_demonstrations(seed=4)
        labels = demos.spec.marker_labels
        for markers, (start, stop) in zip(demos.markers, demos.motion):
            poses = hand_poses(lowpass_markers(fill_gaps(markers, labels=labels), labels=labels), demos.spec)
            reach = segment_reach(poses)
            true_duration = poses.t[stop - 1] - poses.t[start]
            # Minimum-jerk speed is below 5 % of its peak for the first and last ~8 % of the reach.
            self.assertLess(abs(reach.trajectory.duration - 0.84 * true_duration), 0.1 * true_duration)
            self.assertLess(abs(poses.t[reach.start] - poses.t[start] - 0.08 * true_duration), 0.05)

    def test_still_hand_is_an_error(self) -> None:
        t = np.arange(100) / 100.0
        still = PoseTrajectory(t, np.zeros((100, 3)), np.tile([1.0, 0, 0, 0], (100, 1)))
        with self.assertRaisesRegex(ValueError, "no movement"):
            segment_reach(still)

    def test_slow_tremor_is_no_reach(self) -> None:
        # 0.5 mm in 1 s: peak speed 0.94 mm/s, far below the 0.05 m/s floor.
        slow = rest_move_rest(0.0005, 1.0)
        with self.assertRaisesRegex(
            ValueError,
            r"no reach found: .*peak is 0.000\d+ m/s, below min_peak_speed "
            r"0.05 m/s.*0.5 mm",
        ):
            segment_reach(slow)
        # The floor is a parameter: turned off, the bout is segmented.
        reach = segment_reach(slow, min_peak_speed=0.0, min_travel=0.0)
        self.assertAlmostEqual(float(np.ptp(reach.trajectory.position[:, 0])), 0.0005, delta=1e-4)

    def test_short_fast_bout_is_no_reach(self) -> None:
        # 1 cm in 0.2 s peaks at 0.09 m/s (above the speed floor) but travels less than 2 cm.
        short = rest_move_rest(0.01, 0.2)
        with self.assertRaisesRegex(ValueError, r"no reach found: .*only (9\.\d+|10) mm, below min_travel 20 mm"):
            segment_reach(short)
        self.assertGreater(segment_reach(short, min_travel=0.005).trajectory.duration, 0.1)

    def test_floors_must_be_non_negative(self) -> None:
        t = np.arange(10) / 100.0
        still = PoseTrajectory(t, np.zeros((10, 3)), np.tile([1.0, 0, 0, 0], (10, 1)))
        with self.assertRaisesRegex(ValueError, "min_travel must be a finite number >= 0"):
            segment_reach(still, min_travel=-0.01)

    def test_recording_that_starts_moving_is_an_error(self) -> None:
        t = np.arange(100) / 100.0
        moving = PoseTrajectory(
            t, np.column_stack([t - 0.1 * np.cos(2 * np.pi * t), 0 * t, 0 * t]), np.tile([1.0, 0, 0, 0], (100, 1))
        )
        with self.assertRaisesRegex(ValueError, "already moving"):
            segment_reach(moving)


def drinking_trial(submovements, rate: float = 100.0, total: float = 6.0) -> PoseTrajectory:
    """Rest, then a sum of minimum-jerk submovements ``(start s, duration s, displacement (3,) m)``, z up."""
    t = np.arange(int(round(rate * total))) / rate
    position = np.zeros((len(t), 3))
    for begin, duration, displacement in submovements:
        position += np.outer(minimum_jerk((t - begin) / duration), displacement)
    return PoseTrajectory(t, position, np.tile([1.0, 0, 0, 0], (len(t), 1)))


#: A reach of 95 mm in 1.2 s, then (after a pause) the lift of 40 cm up to the mouth in 1.1 s.
REACH = (0.5, 1.2, np.array([0.095, 0.0, 0.0]))
LIFT_UP = np.array([-0.10, 0.0, 0.40])


def reach_into_lift() -> PoseTrajectory:
    """The lift starts while the reach is still at 30-40 % of its peak speed: no pause below 20 %."""
    return drinking_trial([REACH, (1.45, 1.1, LIFT_UP), (3.4, 1.1, -LIFT_UP)])


def two_hump_reach() -> PoseTrajectory:
    """A reach in two submovements (60 mm in 0.45 s, a near stop, 45 mm in 0.5 s), a pause, then the lift."""
    return drinking_trial(
        [
            (0.5, 0.45, np.array([0.06, 0.0, 0.0])),
            (1.0, 0.5, np.array([0.045, 0.01, -0.005])),
            (2.0, 1.0, LIFT_UP),
            (3.8, 1.0, -LIFT_UP),
        ]
    )


class AcrossPeopleTest(unittest.TestCase):
    """The two failures of issue 7 on new subjects, rebuilt as synthetic trials."""

    def test_reach_that_runs_into_the_lift_ends_before_it(self) -> None:
        trial = reach_into_lift()
        speed = hand_speed(trial)
        reach = segment_reach(trial)
        self.assertGreater(speed[reach.stop - 1 : int(1.9 * 100)].min(), 0.2 * speed[reach.peak])  # no 20 % pause
        self.assertLess(reach.trajectory.duration, 1.5)
        self.assertAlmostEqual(reach_travel(reach.trajectory), 0.095, delta=0.015)
        self.assertLess(np.ptp(reach.trajectory.position[:, 2]), 0.03)  # none of the lift's rise

    def test_two_hump_reach_is_kept_whole(self) -> None:
        trial = two_hump_reach()
        reach = segment_reach(trial)
        self.assertGreater(reach.trajectory.duration, 0.9)
        self.assertAlmostEqual(reach_travel(reach.trajectory), 0.105, delta=0.01)
        self.assertLess(trial.t[reach.stop - 1], 2.05)  # before the lift

    def test_lift_test_can_be_turned_off(self) -> None:
        # Without the lift test a two-hump reach ends at its first stop, as before.
        reach = segment_reach(two_hump_reach(), lift_rise=np.inf)
        self.assertLess(reach.trajectory.duration, 0.6)
        with self.assertRaisesRegex(ValueError, "lift_rise must be > 0"):
            segment_reach(two_hump_reach(), lift_rise=0.0)
        with self.assertRaisesRegex(ValueError, "up must be"):
            segment_reach(two_hump_reach(), up=(0.0, 0.0, 0.0))

    def test_shared_trials_segment_alike(self) -> None:
        for name, side in (("ADL001DR", "R"), ("ADL001DL", "L"), ("ADL002DR", "R")):
            spec = hand_cluster(side)
            reaches = []
            for k in range(1, 6):
                markers = load_vicon_csv(vicon_file(f"{name}{k}.csv"))
                markers = lowpass_markers(fill_gaps(markers, labels=spec.marker_labels), labels=spec.marker_labels)
                reaches.append(segment_reach(hand_poses(markers, spec)).trajectory)
            with self.subTest(subject=name):
                check_reach_consistency(reaches, [f"{name}{k}" for k in range(1, 6)])
                self.assertTrue(all(0.7 < r.duration < 1.6 and 0.06 < reach_travel(r) < 0.11 for r in reaches))


def reach(distance: float, duration: float) -> PoseTrajectory:
    """The segmented reach of :func:`rest_move_rest`."""
    return segment_reach(rest_move_rest(distance, duration)).trajectory


class OutlierTrialTest(unittest.TestCase):
    def setUp(self) -> None:
        self.normal = [reach(0.09 + 0.005 * k, 1.1 + 0.05 * k) for k in range(4)]
        self.sources = [f"S01R{k}.csv" for k in range(1, 6)]

    def test_long_reach_is_refused_by_name(self) -> None:
        absorbed = reach(0.565, 3.1)  # a reach that absorbed the lift
        with self.assertRaisesRegex(
            ValueError,
            r"S01R5.csv: reach duration [\d.]+ s is 2\.\d+x the median.*"
            r"S01R5.csv: reach travel 56\d mm.*keep_outlier_segments=True",
        ):
            check_reach_consistency(self.normal + [absorbed], self.sources)

    def test_short_reach_is_refused_and_can_be_kept(self) -> None:
        cut = reach(0.045, 0.36)  # a reach cut after its first hump
        with self.assertRaisesRegex(ValueError, r"S01R5.csv: reach duration .* is 0\.\d+x"):
            check_reach_consistency(self.normal + [cut], self.sources)
        with self.assertWarnsRegex(SegmentationWarning, "S01R5.csv"):
            check_reach_consistency(self.normal + [cut], self.sources, keep_outliers=True)

    def test_consistent_trials_pass(self) -> None:
        check_reach_consistency(self.normal + [reach(0.1, 1.3)], self.sources)

    def test_markers_entering_as_poses_check_the_segments(self) -> None:
        from edmps_drake.mocap import MarkerTrajectories, demonstrations_as_poses

        synthetic = synthetic_pickup_demonstrations(n_demos=4, seed=1)
        first = synthetic.markers[0]
        # Demo 0 twice as far: the same markers, their displacement from the start doubled.
        stretched = first.data + (first.data - first.data[:1])
        markers = [MarkerTrajectories(first.t, first.labels, stretched, source="far.c3d")] + synthetic.markers[1:]
        with self.assertRaisesRegex(ValueError, r"far.c3d: reach travel .*keep_outlier_segments"):
            demonstrations_as_poses(markers, synthetic.spec)
        with self.assertWarnsRegex(SegmentationWarning, "far.c3d"):
            demonstrations_as_poses(markers, synthetic.spec, keep_outlier_segments=True)


if __name__ == "__main__":
    unittest.main()
