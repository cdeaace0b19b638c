"""SkillLibrary: choosing by each skill's region map, coverage, persistence, warnings (issue 20)."""

from __future__ import annotations

import tempfile
import unittest
import warnings
import zipfile
from pathlib import Path

import numpy as np

from edmps_drake import metrics
from edmps_drake.learning import SkillLibrary, UncoveredGoalWarning, group_by_goal, learn_from_demonstrations
from edmps_drake.learning.library import PER_COORDINATE, VECTOR, goal_angle_of
from edmps_drake.math import quaternion as quat
from edmps_drake.math import sphere
from edmps_drake.mocap.synthetic import DEFAULT_GOAL_POSITION, synthetic_pickup_demonstrations

N_GOALS = 2000
#: Off-sphere orientations of the test libraries (the default 20,000 makes the map ten times longer).
N_ORIENTATIONS = 2000
TETRAHEDRON = np.array([[0.0, 0.0, 1.0], [np.sqrt(8.0 / 9.0), 0.0, -1.0 / 3.0]])


def _demos(goal_quaternion=None, seed=0):
    goal = None if goal_quaternion is None else (DEFAULT_GOAL_POSITION, goal_quaternion)
    return synthetic_pickup_demonstrations(4, seed=seed, goal_pose=goal).poses


def _learn(demos):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return learn_from_demonstrations(demos, edmp_params={"start_at_rest": True})


class LibraryCase(unittest.TestCase):
    """Two skills: the default synthetic reach, and one whose goal axis is 109.5° away (a tetrahedron edge)."""

    @classmethod
    def setUpClass(cls):
        cls.base = _learn(_demos())
        cls.frame = cls.base.reference_quaternion
        cls.theta_g = goal_angle_of(cls.base.mean, cls.frame)
        goal_axis = quat.to_angle_axis(quat.multiply(quat.conjugate(cls.frame), cls.base.mean.quaternion))[1][-1]
        cls.axes = TETRAHEDRON @ sphere.minimal_rotation(np.array([0.0, 0.0, 1.0]), goal_axis).T
        cls.other_demos = _demos(quat.multiply(cls.frame, quat.from_angle_axis(cls.theta_g, cls.axes[1])), seed=1)
        cls.other = _learn(cls.other_demos)
        cls.library = SkillLibrary(
            [cls.base, cls.other], ["base", "other"], n_goals=N_GOALS, n_orientations=N_ORIENTATIONS
        ).fit()

    def goal(self, axis):
        return DEFAULT_GOAL_POSITION, quat.multiply(self.frame, quat.from_angle_axis(self.theta_g, axis))

    def measured_margin(self, skill, goal):
        """The margin of a real generalization, scored as the criteria say (not the map's lookup)."""
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            out = skill.generalize(goal, skill.mean.start_pose)
        row = metrics.evaluate(
            skill.mean, out, goal_pose=goal, frame_quaternion=skill.reference_quaternion, definitions=metrics.PROJECT
        )
        pcc = np.asarray(row.pcc_r, dtype=float)
        worst = np.min(pcc[np.isfinite(pcc)])
        return min((np.radians(5.0) - row.aae) / np.radians(5.0), (worst - 0.8) / 0.2)


class ChoiceTest(LibraryCase):
    def test_picks_the_skill_demonstrated_nearest_and_it_is_better(self):
        # 12° from each demonstrated goal axis, off toward a third direction: the skill demonstrated there wins.
        for k, axis in enumerate(self.axes):
            off = sphere.rotate_about(sphere.perpendicular(axis), np.radians(12.0), axis)
            goal = self.goal(off)
            trajectory, choice = self.library.generalize(goal, return_choice=True)
            self.assertEqual(choice.skill, k, choice.reason)
            self.assertIs(self.library.last_choice_, choice)
            chosen = self.measured_margin(self.library.skills_[k], goal)
            rejected = self.measured_margin(self.library.skills_[1 - k], goal)
            self.assertGreater(chosen, rejected)
            self.assertGreaterEqual(chosen, 0.0)
            np.testing.assert_allclose(trajectory.position[-1], goal[0], atol=1e-6)

    def test_batch_equals_one_by_one(self):
        rng = np.random.default_rng(3)
        axes = rng.normal(size=(40, 3))
        axes /= np.linalg.norm(axes, axis=1, keepdims=True)
        goal_q = self.library.goal_orientations(axes)
        goal_p = np.tile(DEFAULT_GOAL_POSITION, (40, 1))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            out = self.library.generalize_batch(goal_p, goal_q)
            for i in (0, 7, 39):
                one, choice = self.library.generalize((goal_p[i], goal_q[i]), return_choice=True)
                self.assertEqual(out.skill[i], choice.skill)
                np.testing.assert_allclose(out.trajectory(i).position, one.position, atol=1e-9)
        self.assertEqual(sorted(np.concatenate([index for index, _ in out.parts.values()])), list(range(40)))

    def test_warns_by_name_when_no_skill_covers(self):
        single = SkillLibrary([self.base], n_goals=N_GOALS, n_orientations=N_ORIENTATIONS).fit()
        cover = single.coverage()
        uncovered = cover.axes[np.argmin(cover.margin)]
        with self.assertWarns(UncoveredGoalWarning):
            _, choice = single.generalize(self.goal(uncovered), return_choice=True)
        self.assertFalse(choice.covered)
        with warnings.catch_warnings():
            warnings.simplefilter("error", UncoveredGoalWarning)
            single.generalize(self.goal(self.axes[0]))  # the demonstrated goal: covered, silent
        with self.assertWarns(UncoveredGoalWarning):
            single.generalize_batch(
                np.tile(DEFAULT_GOAL_POSITION, (2, 1)), single.goal_orientations(np.array([self.axes[0], uncovered]))
            )


class CoverageTest(LibraryCase):
    def test_one_skill_coverage_is_the_region_map_fraction(self):
        from edmps_drake.experiments import region

        grid = region.fibonacci_sphere(N_GOALS)
        rows, project_pcc_r, _ = region.score_goals(self.base.edmp, self.base.mean, self.frame, grid, self.theta_g)
        per_coordinate = region.Criteria("", "", 5.0, None, 0.8, metrics.PROJECT).verdict(
            rows.aae, rows.ape[:, 3], project_pcc_r
        )
        vector = region.PAPER_CRITERIA.verdict(rows.aae, rows.ape[:, 3], rows.pcc_r)
        for criteria, verdict in ((PER_COORDINATE, per_coordinate), (VECTOR, vector)):
            library = SkillLibrary([self.base], criteria=criteria, n_goals=N_GOALS, n_orientations=0).fit()
            np.testing.assert_array_equal(library.coverage().covered, verdict)
            self.assertEqual(library.coverage().fraction, float(verdict.mean()))
        self.assertLess(per_coordinate.mean(), 0.8)  # one skill leaves part of the sphere uncovered

    def test_two_skills_cover_more_and_suggestions_are_weak_and_spread(self):
        cover = self.library.coverage()
        self.assertGreater(cover.fraction, max(cover.per_skill) + 0.05)
        suggested = self.library.suggest_goals(4)
        self.assertEqual(suggested.shape, (4, 3))
        index = [int(np.argmin(np.linalg.norm(cover.axes - s, axis=1))) for s in suggested]
        self.assertFalse(np.any(cover.covered[index]))
        distance = sphere.geodesic_distance(suggested[:, None], suggested[None])
        self.assertGreater(np.min(distance[~np.eye(4, dtype=bool)]), np.radians(15.0))


class PersistenceTest(LibraryCase):
    def test_round_trip_is_exact(self):
        with tempfile.TemporaryDirectory() as folder:
            path = Path(folder) / "library.npz"
            self.library.save(path)
            loaded = SkillLibrary.load(path)
        np.testing.assert_array_equal(loaded.map_aae_, self.library.map_aae_)
        np.testing.assert_array_equal(loaded.map_pcc_r_, self.library.map_pcc_r_)
        np.testing.assert_array_equal(loaded.frame_quaternion_, self.library.frame_quaternion_)
        self.assertEqual(
            (loaded.names_, loaded.goal_angle_, loaded.criteria_),
            (self.library.names_, self.library.goal_angle_, self.library.criteria_),
        )
        goal = self.goal(self.axes[1])
        a, choice_a = self.library.generalize(goal, return_choice=True)
        b, choice_b = loaded.generalize(goal, return_choice=True)
        self.assertEqual(choice_a.skill, choice_b.skill)
        np.testing.assert_array_equal(a.position, b.position)
        np.testing.assert_array_equal(a.quaternion, b.quaternion)
        for k in range(2):
            np.testing.assert_array_equal(loaded.skills_[k].covariance, self.library.skills_[k].covariance)

    def test_damaged_files_are_value_errors_naming_them(self):
        with tempfile.TemporaryDirectory() as folder:
            path = Path(folder) / "library.npz"
            self.library.save(path)
            data = path.read_bytes()
            truncated = Path(folder) / "truncated.npz"
            truncated.write_bytes(data[: len(data) // 2])
            flipped = Path(folder) / "flipped.npz"
            middle = len(data) // 2
            flipped.write_bytes(data[:middle] + bytes([data[middle] ^ 0xFF]) + data[middle + 1 :])
            with np.load(path) as contents:
                arrays = {key: contents[key] for key in contents.files}
            newer = Path(folder) / "newer.npz"
            np.savez(newer, **{**arrays, "version": np.array(99)})
            partial = Path(folder) / "partial.npz"
            np.savez(partial, **{k: v for k, v in arrays.items() if not k.startswith("skill1/")})
            skill_file = Path(folder) / "skill.npz"
            self.base.save(skill_file)
            for bad in (truncated, flipped, newer, partial, skill_file):
                with self.subTest(bad.name), self.assertRaises(ValueError) as raised:
                    SkillLibrary.load(bad)
                self.assertIn(str(bad), str(raised.exception))
            self.assertTrue(zipfile.is_zipfile(path))


class GroupingTest(LibraryCase):
    def test_groups_demonstrations_by_where_they_end(self):
        base_demos = _demos()
        mixed = [base_demos[0], self.other_demos[0], base_demos[1], self.other_demos[1], self.other_demos[2]]
        groups = group_by_goal(mixed)
        self.assertEqual(groups, [[1, 3, 4], [0, 2]])

    def test_fit_from_groups_learns_one_skill_each(self):
        library = SkillLibrary(n_goals=500, n_orientations=0, learn_params={"edmp_params": {"start_at_rest": True}})
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            self.assertIs(library.fit([_demos(), self.other_demos]), library)
        self.assertEqual(len(library.skills_), 2)
        self.assertEqual(library.map_aae_.shape, (2, 500))
        with self.assertRaises(ValueError):
            SkillLibrary().fit([])


if __name__ == "__main__":
    unittest.main()
