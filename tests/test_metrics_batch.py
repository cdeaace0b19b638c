"""evaluate_batch: the indicators of B trajectories at once, row by row those of evaluate."""

import itertools
import unittest

import numpy as np

from edmps_drake import PoseTrajectory
from edmps_drake.dmp import EDMP
from edmps_drake.math import quaternion as quat
from edmps_drake.math import sphere
from edmps_drake.metrics import IndicatorsBatch, evaluate, evaluate_batch, reference_rotation
from edmps_drake.reference import reference_demonstration
from edmps_drake.trajectory import PoseTrajectoryBatch

FIELDS = ("ape", "rpe", "pcc_c", "aae", "pcc_r", "orientation_error")


def goals_around(reference: PoseTrajectory, frame: np.ndarray, rng: np.random.Generator, n_random: int):
    """Goal poses ``(B, 3)``, ``(B, 4)`` whose angle and axis in ``frame`` include the branch edge cases."""
    relative = quat.multiply(quat.conjugate(frame), reference.quaternion)
    theta, axis = quat.to_angle_axis(relative)
    axes = rng.normal(size=(n_random, 3))
    axes = np.vstack([-axis[-1], axis[-1], axis[-1], axes / np.linalg.norm(axes, axis=1, keepdims=True)])
    angles = np.concatenate([[theta[-1], theta[-1], np.pi - 1e-7], rng.uniform(0.2, 2.0 * np.pi - 0.2, n_random)])
    positions = reference.position[-1] + rng.normal(scale=0.05, size=(len(axes), 3))
    return positions, quat.multiply(frame, quat.from_angle_axis(angles, axes))


def assert_rows_equal(test: unittest.TestCase, rows: IndicatorsBatch, single: list) -> None:
    for i, row in enumerate(single):
        for name in FIELDS:
            with test.subTest(row=i, field=name):
                np.testing.assert_allclose(getattr(rows, name)[i], getattr(row, name), rtol=0, atol=1e-12)


class EvaluateBatchTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.demo = reference_demonstration()
        cls.frame = quat.from_rotation_vector(np.array([0.3, -1.2, 0.5]))
        cls.model = EDMP(reference_quaternion=None).fit(cls.demo)

    def generalize(self, frame, n_random=12, seed=0):
        goal_p, goal_q = goals_around(self.demo, frame, np.random.default_rng(seed), n_random)
        return goal_p, goal_q, self.model.generalize_batch(goal_p, goal_q)

    def test_rows_equal_evaluate_in_world_and_frame_under_both_definitions(self):
        for frame, definitions in itertools.product((None, self.frame), ("paper", "project")):
            with self.subTest(frame=frame, definitions=definitions):
                goal_p, goal_q, batch = self.generalize(
                    quat.from_rotation_vector(np.zeros(3)) if frame is None else frame
                )
                rows = evaluate_batch(self.demo, batch, goal_p, goal_q, frame_quaternion=frame, definitions=definitions)
                self.assertEqual(len(rows), len(goal_p))
                self.assertEqual(rows.pcc_r.shape, (len(goal_p), 1 if definitions == "paper" else 3))
                single = [
                    evaluate(
                        self.demo, batch[i], (goal_p[i], goal_q[i]), frame_quaternion=frame, definitions=definitions
                    )
                    for i in range(len(batch))
                ]
                assert_rows_equal(self, rows, single)
                self.assertEqual({row.definitions for row in single} | {rows[0].definitions}, {definitions})

    def test_concatenated_parts_equal_the_whole(self):
        goal_p, goal_q, batch = self.generalize(self.frame, n_random=6, seed=2)
        rows = evaluate_batch(self.demo, batch, goal_p, goal_q, frame_quaternion=self.frame)
        parts = [
            evaluate_batch(
                self.demo,
                PoseTrajectoryBatch(batch.t, batch.position[s], batch.quaternion[s]),
                goal_p[s],
                goal_q[s],
                frame_quaternion=self.frame,
            )
            for s in (slice(0, 4), slice(4, None))
        ]
        joined = IndicatorsBatch.concatenate(parts)
        for name in FIELDS:
            np.testing.assert_array_equal(getattr(joined, name), getattr(rows, name))
        other = evaluate_batch(self.demo, batch, goal_p, goal_q, definitions="project")
        with self.assertRaisesRegex(ValueError, "one set of definitions"):
            IndicatorsBatch.concatenate([rows, other])

    def test_reached_goals_score_zero_axis_error_on_every_branch(self):
        # The opposite goal axis and θ near π put the goal on another branch of (θ, v): a wrong branch
        # choice would report AAE = π for a trajectory that does end at the goal.
        goal_p, goal_q, batch = self.generalize(self.frame)
        rows = evaluate_batch(self.demo, batch, goal_p, goal_q, frame_quaternion=self.frame)
        self.assertLess(rows.orientation_error.max(), 1e-3)
        self.assertLess(rows.aae[:3].max(), 1e-3)
        self.assertLess(np.abs(rows.ape).max(), 1e-3)

    def test_a_slice_of_the_batch_scores_as_the_whole(self):
        goal_p, goal_q, batch = self.generalize(self.frame, n_random=20, seed=3)
        rows = evaluate_batch(self.demo, batch, goal_p, goal_q, frame_quaternion=self.frame)
        part = PoseTrajectoryBatch(batch.t, batch.position[5:9], batch.quaternion[5:9])
        some = evaluate_batch(self.demo, part, goal_p[5:9], goal_q[5:9], frame_quaternion=self.frame)
        for name in FIELDS:
            np.testing.assert_array_equal(getattr(some, name), getattr(rows, name)[5:9])

    def test_duration_and_start_pose_are_passed_per_row(self):
        goal_p, goal_q, _ = self.generalize(self.frame, n_random=4)
        start = (self.demo.position[0] + 0.01, self.demo.quaternion[0])
        batch = self.model.generalize_batch(goal_p, goal_q, *start, settle_time=0.3)
        rows = evaluate_batch(
            self.demo, batch, goal_p, goal_q, start_pose=start, duration=self.demo.duration, frame_quaternion=self.frame
        )
        single = [
            evaluate(
                self.demo,
                batch[i],
                (goal_p[i], goal_q[i]),
                start_pose=start,
                duration=self.demo.duration,
                frame_quaternion=self.frame,
            )
            for i in range(len(batch))
        ]
        assert_rows_equal(self, rows, single)

    def test_still_coordinate_is_nan_and_the_others_are_not(self):
        flat = self.demo.position.copy()
        flat[:, 2] = flat[0, 2]
        still = PoseTrajectory(self.demo.t, flat, self.demo.quaternion)
        model = EDMP(reference_quaternion=None).fit(still)
        goal_p = flat[-1] + np.array([[0.0, 0.0, 0.0], [0.05, -0.03, 0.0], [-0.1, 0.02, 0.0]])
        goal_q = np.repeat(self.demo.quaternion[-1][None], 3, axis=0)
        batch = model.generalize_batch(goal_p, goal_q)
        rows = evaluate_batch(still, batch, goal_p, goal_q)
        self.assertTrue(np.isnan(rows.pcc_c[:, 2]).all())
        self.assertTrue(np.isfinite(rows.pcc_c[:, [0, 1, 3]]).all())
        assert_rows_equal(self, rows, [evaluate(still, batch[i], (goal_p[i], goal_q[i])) for i in range(3)])

    def test_bad_arguments_are_rejected_by_name(self):
        goal_p, goal_q, batch = self.generalize(self.frame, n_random=2)
        with self.assertRaisesRegex(ValueError, "batch must be a PoseTrajectoryBatch"):
            evaluate_batch(self.demo, batch[0], goal_p, goal_q)
        with self.assertRaisesRegex(ValueError, "one goal per trajectory"):
            evaluate_batch(self.demo, batch, goal_p[:2], goal_q[:2])
        with self.assertRaisesRegex(ValueError, "goal_quaternions"):
            evaluate_batch(self.demo, batch, goal_p, 2.0 * goal_q)
        with self.assertRaisesRegex(ValueError, "reference must be a PoseTrajectory"):
            evaluate_batch(batch, batch, goal_p, goal_q)


class BatchedAngleAxisTest(unittest.TestCase):
    """quat.to_angle_axis over leading axes (the batch path of the metrics) equals it row by row."""

    def test_rows_with_undefined_axes_and_large_angles_decompose_as_alone(self):
        rng = np.random.default_rng(1)
        t = np.linspace(0.0, 1.0, 60)
        rows = []
        for k in range(5):
            axis = rng.normal(size=3)
            theta = (0.5 + 7.0 * k / 4.0) * t  # from 0 (undefined axis) up to past 2π
            rows.append(quat.from_angle_axis(theta, np.broadcast_to(axis / np.linalg.norm(axis), (60, 3))))
        q = np.stack(rows) * rng.choice([-1.0, 1.0], size=(5, 60, 1))  # sign jumps between covers
        theta, axis = quat.to_angle_axis(q)
        for k in range(5):
            alone = quat.to_angle_axis(q[k])
            np.testing.assert_array_equal(theta[k], alone[0])
            np.testing.assert_array_equal(axis[k], alone[1])
        self.assertGreater(theta[-1, -1], 2.0 * np.pi)

    def test_a_row_with_no_defined_axis_is_rejected(self):
        q = np.zeros((2, 10, 4))
        q[..., 0] = 1.0
        q[0, :, 1:] = [0.0, 0.6, 0.8]
        q[0, :, 0] = 0.0
        with self.assertRaisesRegex(ValueError, "undefined at every sample"):
            quat.to_angle_axis(q)


class ReferenceRotationBatchTest(unittest.TestCase):
    def test_broadcast_over_new_axes_matches_one_at_a_time(self):
        rng = np.random.default_rng(5)
        a0, ag = (v / np.linalg.norm(v) for v in rng.normal(size=(2, 3)))
        new = rng.normal(size=(2, 6, 3))
        new /= np.linalg.norm(new, axis=-1, keepdims=True)
        R = reference_rotation(a0, ag, new[0], new[1])
        self.assertEqual(R.shape, (6, 3, 3))
        for i in range(6):
            np.testing.assert_allclose(R[i], reference_rotation(a0, ag, new[0, i], new[1, i]), atol=1e-14)
            np.testing.assert_allclose(R[i] @ ag, new[1, i], atol=1e-12)

    def test_start_antipodal_to_goal_gives_the_minimal_rotation(self):
        # The old code raised from log_map here, failing a whole batch for one goal.
        a0, ag = np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])
        goal = np.array([0.0, 0.0, 1.0])
        R = reference_rotation(a0, ag, -goal, goal)
        np.testing.assert_allclose(R, sphere.minimal_rotation(ag, goal), atol=1e-14)


if __name__ == "__main__":
    unittest.main()
