"""EDMP: reproduction, generalization, batch, branches, persistence and bad input."""

import tempfile
import unittest
from pathlib import Path

import numpy as np

from edmps_drake import PoseTrajectory
from edmps_drake.dmp import EDMP
from edmps_drake.math import quaternion as quat
from edmps_drake.reference import reference_demonstration, single_axis_rotation


def rotated(q, rotation_vector):
    return quat.multiply(quat.from_rotation_vector(np.asarray(rotation_vector, float)), q)


class EDMPTestCase(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.demo = reference_demonstration()
        cls.model = EDMP().fit(cls.demo)

    def errors(self, trajectory, n=None):
        n = n or self.demo.n_samples
        return (
            np.linalg.norm(trajectory.position[:n] - self.demo.position[:n], axis=1),
            quat.angular_distance(trajectory.quaternion[:n], self.demo.quaternion[:n]),
        )


class ReproductionTest(EDMPTestCase):
    def test_fit_returns_self(self):
        model = EDMP()
        self.assertIs(model.fit(self.demo), model)

    def test_reproduces_demonstration(self):
        e_p, e_q = self.errors(self.model.generalize())
        self.assertLess(np.sqrt(np.mean(e_p**2)), 0.5e-3)
        self.assertLess(np.degrees(np.sqrt(np.mean(e_q**2))), 0.1)

    def test_paper_axis_system_reproduces(self):
        model = EDMP(axis_system="paper").fit(self.demo)
        _, e_q = self.errors(model.generalize())
        self.assertLess(np.degrees(e_q.max()), 0.5)

    def test_paper_axis_system_follows_an_unevenly_sampled_demonstration(self):
        # Dense samples early, sparse late: the demonstrated step must be looked up by time.
        t = 2.0 * np.linspace(0.0, 1.0, 1000) ** 1.6
        demo = self.demo
        warped = PoseTrajectory(
            t,
            np.column_stack([np.interp(t, demo.t, demo.position[:, j]) for j in range(3)]),
            self.demo_quaternions_at(t),
        )
        model = EDMP(axis_system="paper").fit(warped)
        out = model.generalize(dt=0.002)
        # Compare the axis with the demonstration at the same times.
        axis = np.array([np.interp(t, out.t, out.axis[:, j]) for j in range(3)]).T
        error = np.degrees(np.arccos(np.clip(np.sum(axis * warped.axis, axis=1), -1.0, 1.0)))
        self.assertLess(error.max(), 1.0)

    def demo_quaternions_at(self, t):
        from scipy.spatial.transform import Rotation, Slerp

        q = self.demo.quaternion
        slerp = Slerp(self.demo.t, Rotation.from_quat(q[:, [1, 2, 3, 0]]))
        return slerp(t).as_quat()[:, [3, 0, 1, 2]]

    def test_large_single_axis_rotations(self):
        for degrees in (181.0, 240.0, 300.0):
            demo = single_axis_rotation(np.radians(degrees))
            out = EDMP().fit(demo).generalize()
            error = quat.angular_distance(out.quaternion, demo.quaternion)
            self.assertLess(np.degrees(error.max()), 0.1, msg=f"{degrees} deg")


class GeneralizationTest(EDMPTestCase):
    def goals(self):
        p_g, q_g = self.demo.goal_pose
        rng = np.random.default_rng(5)
        for _ in range(6):
            offset = rng.choice([-0.1, 0.1], 3)
            rv = rng.normal(size=3)
            yield p_g + offset, rotated(q_g, np.radians(30.0) * rv / np.linalg.norm(rv))

    def test_converges_to_changed_goals_and_stays(self):
        n = self.demo.n_samples
        for goal in self.goals():
            out = self.model.generalize(goal, settle_time=1.0)
            d_p = np.linalg.norm(out.position[n - 1 :] - goal[0], axis=1)
            d_q = quat.angular_distance(out.quaternion[n - 1 :], goal[1])
            self.assertLess(d_p[0], 0.1e-3)
            self.assertLess(np.degrees(d_q[0]), 0.05)
            self.assertLess(d_p.max(), 0.05e-3)
            self.assertLess(np.degrees(d_q.max()), 0.02)

    def test_paper_axis_system_converges_after_settling(self):
        model = EDMP(axis_system="paper").fit(self.demo)
        goal = next(self.goals())
        out = model.generalize(goal, settle_time=3.0)
        self.assertLess(np.degrees(quat.angular_distance(out.quaternion[-1], goal[1])), 0.1)

    def test_new_start_is_matched(self):
        start = (self.demo.position[0] + [0.05, 0.0, -0.05], rotated(self.demo.quaternion[0], [0, 0.3, 0]))
        out = self.model.generalize(start_pose=start)
        np.testing.assert_allclose(out.position[0], start[0], atol=1e-12)
        self.assertLess(quat.angular_distance(out.quaternion[0], start[1]), 1e-9)

    def test_negated_goal_quaternion_gives_same_motion(self):
        goal_p, goal_q = next(self.goals())
        a = self.model.generalize((goal_p, goal_q))
        b = self.model.generalize((goal_p, -goal_q))
        np.testing.assert_allclose(a.quaternion, b.quaternion, atol=1e-12)

    def test_small_goal_change_gives_small_motion_change(self):
        goal_p, goal_q = self.demo.goal_pose
        out = self.model.generalize((goal_p, rotated(goal_q, [0.0, 0.0, np.radians(0.5)])))
        self.assertLess(
            np.degrees(quat.angular_distance(out.quaternion, self.model.generalize().quaternion).max()), 1.0
        )

    def test_goal_on_canonical_branch_of_large_rotation(self):
        demo = single_axis_rotation(np.radians(300.0))
        model = EDMP().fit(demo)
        goal_p, goal_q = demo.goal_pose
        canonical = goal_q if goal_q[0] >= 0 else -goal_q  # how a user would write it
        out = model.generalize((goal_p, canonical))
        self.assertLess(np.degrees(quat.angular_distance(out.quaternion, demo.quaternion).max()), 0.1)

    def test_duration_and_dt(self):
        out = self.model.generalize(duration=3.0, dt=0.01)
        self.assertEqual(len(out.t), 301)
        self.assertAlmostEqual(out.t[-1], 3.0)
        self.assertLess(np.linalg.norm(out.position[-1] - self.demo.position[-1]), 1e-4)

    def test_grid_reaches_tau_when_dt_does_not_divide_it(self):
        out = self.model.generalize(duration=1.0, dt=0.003)  # 1 / 0.003 = 333.3
        self.assertGreaterEqual(out.t[-1], 1.0)
        self.assertLess(out.t[-1], 1.003)
        self.assertLess(np.linalg.norm(out.position[-1] - self.demo.position[-1]), 1e-4)

    def test_default_grid_ends_exactly_at_tau(self):
        out = self.model.generalize(duration=1.2345)  # not a multiple of the demo's 2 ms
        self.assertAlmostEqual(out.t[-1], 1.2345, places=12)
        self.assertLess(abs(np.diff(out.t).mean() - 0.002), 1e-5)
        self.assertLess(np.linalg.norm(out.position[-1] - self.demo.position[-1]), 1e-6)

    def test_batch_equals_single(self):
        goals = list(self.goals())
        positions = np.array([g[0] for g in goals])
        quaternions = np.array([g[1] for g in goals])
        batch = self.model.generalize_batch(positions, quaternions)
        self.assertEqual(batch.position.shape, (len(goals), self.demo.n_samples, 3))
        self.assertEqual(batch.quaternion.shape, (len(goals), self.demo.n_samples, 4))
        for i, goal in enumerate(goals):
            single = self.model.generalize(goal)
            np.testing.assert_allclose(batch.position[i], single.position, atol=1e-12)
            np.testing.assert_allclose(batch.quaternion[i], single.quaternion, atol=1e-12)
        np.testing.assert_allclose(batch.t, single.t)


class PersistenceTest(EDMPTestCase):
    def test_save_load_round_trip(self):
        for axis_system in ("polar", "paper"):
            model = EDMP(axis_system=axis_system, n_basis=30).fit(self.demo)
            with tempfile.TemporaryDirectory() as folder:
                path = Path(folder) / "m.npz"
                model.save(path)
                loaded = EDMP.load(path)
            self.assertEqual(loaded.get_params(), model.get_params())
            goal = (self.demo.position[-1] + 0.05, rotated(self.demo.quaternion[-1], [0.2, 0, 0]))
            np.testing.assert_array_equal(loaded.generalize(goal).quaternion, model.generalize(goal).quaternion)

    def test_corrupt_and_foreign_files_are_rejected(self):
        with tempfile.TemporaryDirectory() as folder:
            corrupt = Path(folder) / "corrupt.npz"
            self.model.save(corrupt)
            corrupt.write_bytes(corrupt.read_bytes()[:200])
            with self.assertRaisesRegex(ValueError, "not a readable EDMP file"):
                EDMP.load(corrupt)
            foreign = Path(folder) / "foreign.npz"
            np.savez(foreign, weights=np.zeros(3))
            with self.assertRaisesRegex(ValueError, "not an EDMP file"):
                EDMP.load(foreign)
            text = Path(folder) / "text.npz"
            text.write_text("hello")
            with self.assertRaisesRegex(ValueError, "not a readable EDMP file"):
                EDMP.load(text)
            array = Path(folder) / "array.npy"
            np.save(array, np.zeros(3))
            with self.assertRaisesRegex(ValueError, "holds a single array, not a readable EDMP file"):
                EDMP.load(array)

    def test_wrong_version_is_rejected(self):
        with tempfile.TemporaryDirectory() as folder:
            path = Path(folder) / "m.npz"
            self.model.save(path)
            with np.load(path) as data:
                contents = dict(data)
            contents["version"] = np.array(99)
            np.savez(path, **contents)
            with self.assertRaisesRegex(ValueError, "version 99"):
                EDMP.load(path)


class BadInputTest(EDMPTestCase):
    def test_nan_goal(self):
        with self.assertRaisesRegex(ValueError, "goal_pose position contains NaN"):
            self.model.generalize(([np.nan, 0, 0], self.demo.quaternion[-1]))

    def test_wrong_shapes(self):
        with self.assertRaisesRegex(ValueError, "goal_positions must have"):
            self.model.generalize_batch(np.zeros((3, 2)), np.tile([1.0, 0, 0, 0], (3, 1)))
        with self.assertRaisesRegex(ValueError, "goal_quaternions must have shape"):
            self.model.generalize_batch(np.zeros((3, 3)), np.tile([1.0, 0, 0, 0], (2, 1)))
        with self.assertRaisesRegex(ValueError, "pair"):
            self.model.generalize(goal_pose=np.zeros(7))

    def test_non_unit_quaternion(self):
        with self.assertRaisesRegex(ValueError, "unit quaternions"):
            self.model.generalize((self.demo.position[-1], [0.5, 0, 0, 0]))

    def test_too_few_samples(self):
        demo = reference_demonstration(n_samples=8)
        with self.assertRaisesRegex(ValueError, "at least 25 are needed"):
            EDMP().fit(demo)

    def test_goal_equal_to_start_is_a_loop_that_returns(self):
        # Sending the demonstrated reach back to its own start keeps its shape and
        # closes the loop, instead of being refused.
        out = self.model.generalize(self.demo.start_pose)
        start_p, start_q = self.demo.start_pose
        self.assertLess(np.abs(out.position[-1] - start_p).max(), 1e-9)
        self.assertLess(np.degrees(quat.angular_distance(out.quaternion[-1], start_q)), 1e-6)
        self.assertGreater(np.linalg.norm(out.position - start_p, axis=1).max(), 0.05)

    def test_demonstration_that_does_not_move(self):
        still = PoseTrajectory(
            np.linspace(0, 1, 50),
            np.zeros((50, 3)),
            np.tile([0.9, 0.1, 0.3, 0.0] / np.linalg.norm([0.9, 0.1, 0.3, 0.0]), (50, 1)),
        )
        with self.assertRaisesRegex(ValueError, "does not move"):
            EDMP().fit(still)

    def test_antipodal_axes(self):
        axis_system = self.model.axis_
        goal = axis_system.goal_[None]
        with self.assertRaisesRegex(ValueError, "start axis is antipodal to the goal axis"):
            axis_system.rollout(-goal, goal, 2.0, 0.01, 10)
        with self.assertRaisesRegex(ValueError, "antipodal to the demonstrated goal axis"):
            axis_system.rollout(axis_system.start_[None], -goal, 2.0, 0.01, 10)

    def test_bad_time_arguments(self):
        with self.assertRaisesRegex(ValueError, "duration"):
            self.model.generalize(duration=-1.0)
        with self.assertRaisesRegex(ValueError, "dt"):
            self.model.generalize(dt=0.0)
        with self.assertRaisesRegex(ValueError, "settle_time"):
            self.model.generalize(settle_time=np.nan)

    def test_not_fitted(self):
        with self.assertRaisesRegex(ValueError, "not fitted"):
            EDMP().generalize()

    def test_paper_axis_system_checks_its_parameters(self):
        with self.assertRaisesRegex(ValueError, r"alpha(_v)? must be a positive"):
            EDMP(alpha_v=-5.0, axis_system="paper").fit(self.demo)
        with self.assertRaisesRegex(ValueError, "weight_method must be one of"):
            EDMP(weight_method="magic", axis_system="paper").fit(self.demo)

    def test_decompose_checks_its_input(self):
        with self.assertRaisesRegex(ValueError, "reference must be 'goal' or 'start'"):
            self.model.decompose(self.demo.quaternion[-1:], reference="gaol")
        with self.assertRaisesRegex(ValueError, "quaternions must hold unit quaternions"):
            self.model.decompose(np.array([[2.0, 0.0, 0.0, 0.0]]))
        with self.assertRaisesRegex(ValueError, r"quaternions must have shape \(B, 4\)"):
            self.model.decompose(self.demo.quaternion[-1])

    def test_unknown_axis_system(self):
        with self.assertRaisesRegex(ValueError, "axis_system"):
            EDMP(axis_system="spherical").fit(self.demo)

    def test_bad_trajectory_inputs(self):
        t = np.linspace(0, 1, 30)
        q = np.tile([1.0, 0, 0, 0], (30, 1))
        with self.assertRaisesRegex(ValueError, "strictly increasing"):
            PoseTrajectory(t[::-1], np.zeros((30, 3)), q)
        with self.assertRaisesRegex(ValueError, "same number of samples"):
            PoseTrajectory(t, np.zeros((29, 3)), q)
        with self.assertRaisesRegex(ValueError, "unit quaternions"):
            PoseTrajectory(t, np.zeros((30, 3)), 2 * q)


if __name__ == "__main__":
    unittest.main()
