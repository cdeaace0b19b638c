"""Learning from several demonstrations (issues 7, 14): weights, ends at rest, spread, goal frame, BIC, DTW,
refusals at the goal, starts far apart, merge warnings."""

from __future__ import annotations

import tempfile
import unittest
import warnings
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from edmps_drake.datasets import shared_file
from edmps_drake.learning import (
    DurationSpreadWarning,
    GaussianMixtureRegression,
    GoalDisagreementWarning,
    LearnedSkill,
    MergeWarning,
    OppositeDemonstrationsWarning,
    learn_from_demonstrations,
)
from edmps_drake.learning.skill import MERGE_FRAMES
from edmps_drake.mocap import demonstrations_as_poses
from edmps_drake.math import quaternion as quat
from edmps_drake.mocap import hand_cluster, load_vicon_csv, synthetic_pickup_demonstrations
from edmps_drake.mocap.pipeline import demonstration_from_markers
from edmps_drake.reference import minimum_jerk
from edmps_drake.trajectory import PoseTrajectory

Q0 = quat.from_rotation_vector(np.array([0.0, 0.0, 1.2]))


def arc_demo(rate: float, duration: float = 1.0, offset=(0.0, 0.0, 0.0), profile=None) -> PoseTrajectory:
    """A lifted arc of 30 cm with a minimum-jerk profile (or ``profile(u)``), sampled at ``rate`` Hz."""
    t = np.linspace(0.0, duration, int(round(rate * duration)) + 1)
    s = minimum_jerk(t / duration) if profile is None else profile(t / duration)
    position = np.column_stack([0.3 * s, 0.1 * np.sin(np.pi * s), 0.05 * np.sin(np.pi * s) ** 2]) + offset
    q = quat.multiply(quat.from_rotation_vector(np.outer(s, [0.0, 0.6, 0.0])), Q0)
    return PoseTrajectory(t, position, q)


def speed(trajectory: PoseTrajectory) -> np.ndarray:
    return np.linalg.norm(np.gradient(trajectory.position, trajectory.t, axis=0), axis=1)


def reach_of(synthetic, k: int = 0) -> PoseTrajectory:
    start, stop = synthetic.motion[k]
    pose = synthetic.poses[k]
    return PoseTrajectory(pose.t[start:stop] - pose.t[start], pose.position[start:stop], pose.quaternion[start:stop])


def translational_tenths(skill) -> tuple[float, float]:
    """Mean translational stiffness (N/m) over the first and the last tenth of the reach."""
    u = -np.log(skill.stiffness.phase) / skill.edmp.alpha_s
    k = skill.stiffness.translational_stiffness.mean(axis=1)
    return float(k[u <= 0.1].mean()), float(k[u >= 0.9].mean())


def adl_demos(name: str, side: str) -> list[PoseTrajectory]:
    try:
        files = [shared_file("vicon_ue_adl", f"{name}{k}.csv") for k in range(1, 6)]
    except FileNotFoundError as error:
        raise unittest.SkipTest(str(error)) from None
    return [demonstration_from_markers(load_vicon_csv(f), hand_cluster(side)) for f in files]


class EveryDemonstrationCountsOnceTest(unittest.TestCase):
    def test_rate_does_not_weigh(self) -> None:
        # A at 1000 Hz, A + 4 cm at 50 Hz: the mean belongs half way, 20 mm from each.
        a, b = arc_demo(1000.0), arc_demo(50.0, offset=(0.0, 0.04, 0.0))
        for kwargs in ({}, {"merge_frame": "world"}):
            with self.subTest(**kwargs):
                skill = learn_from_demonstrations([a, b], **kwargs)
                middle = skill.mean.position[len(skill.mean.t) // 2]
                self.assertAlmostEqual(middle[1] - a.position[len(a.t) // 2, 1], 0.02, delta=2e-3)

    def test_duration_does_not_weigh(self) -> None:
        # Same rate, one three times slower (three times the samples): still half way.
        a, b = arc_demo(100.0, 0.8), arc_demo(100.0, 2.4, offset=(0.0, 0.04, 0.0))
        skill = learn_from_demonstrations([a, b])
        offset = skill.mean.position[:, 1] - np.interp(
            skill.mean.t / skill.mean.duration, a.t / a.duration, a.position[:, 1]
        )
        self.assertLess(np.abs(offset - 0.02).max(), 2e-3)


class MeanStartsAndEndsAsTheDemosTest(unittest.TestCase):
    def check(self, demos: list[PoseTrajectory]) -> None:
        skill = learn_from_demonstrations(demos)
        mean_speed = speed(skill.mean)
        for end in (0, -1):
            demo_speed = np.median([speed(d)[end] for d in demos])
            with self.subTest(end="start" if end == 0 else "end"):
                self.assertLess(abs(mean_speed[end] / demo_speed - 1.0), 0.2)

    def test_built_in_demonstrations(self) -> None:
        synthetic = synthetic_pickup_demonstrations(n_demos=5, seed=0)
        self.check(demonstrations_as_poses(synthetic.markers, synthetic.spec))

    def test_adl001_right_hand(self) -> None:
        self.check(adl_demos("ADL001DR", "R"))


class SpreadNotApproximationErrorTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls) -> None:
        cls.reach = reach_of(synthetic_pickup_demonstrations(n_demos=1, seed=0))

    def test_identical_demonstrations_have_no_spread(self) -> None:
        skill = learn_from_demonstrations([self.reach] * 5)
        std = np.sqrt(np.diagonal(skill.covariance[:, :3, :3], axis1=1, axis2=2))
        self.assertLess(std.max(), 0.5e-3)
        self.assertLess(np.abs(skill.mean.position - self.reach.position[: skill.mean.n_samples]).max(), 0.5e-3)

    def test_noisy_copies_give_the_path_and_the_noise(self) -> None:
        noise = 0.004
        for seed in range(3):
            rng = np.random.default_rng(seed)
            shape = (self.reach.n_samples, 3)
            demos = [
                PoseTrajectory(self.reach.t, self.reach.position + rng.normal(0.0, noise, shape), self.reach.quaternion)
                for _ in range(5)
            ]
            skill = learn_from_demonstrations(demos)
            u = skill.mean.t / skill.mean.duration
            truth = np.column_stack(
                [np.interp(u, self.reach.t / self.reach.duration, self.reach.position[:, j]) for j in range(3)]
            )
            error = np.linalg.norm(skill.mean.position - truth, axis=1)
            variance = np.diagonal(skill.covariance[:, :3, :3], axis1=1, axis2=2) / noise**2
            with self.subTest(seed=seed):
                self.assertLess(np.sqrt(np.mean(error**2)), 1.5e-3)
                low, high = np.percentile(variance, [5, 95])
                self.assertGreater(low, 1 / 1.5)
                self.assertLess(high, 1.5)


class GoalFrameStiffnessTest(unittest.TestCase):
    def test_built_in_pickup_skill_is_stiff_at_the_grasp(self) -> None:
        from edmps_drake.pickup.run import learn_pickup_skill

        skill = learn_pickup_skill("synthetic", seed=0, progress=lambda m: None)
        first, last = translational_tenths(skill)
        self.assertGreaterEqual(last, first)
        self.assertGreater(last, 300.0)

    def test_adl001_is_stiff_at_the_grasp(self) -> None:
        first, last = translational_tenths(learn_from_demonstrations(adl_demos("ADL001DR", "R")))
        self.assertGreaterEqual(last, first)

    def test_goal_frame_keeps_the_goal_and_the_shape(self) -> None:
        demos = [arc_demo(100.0, offset=(0.0, dy, 0.0)) for dy in (-0.02, 0.0, 0.03)]
        skill = learn_from_demonstrations(demos)
        ends = np.array([d.position[-1] for d in demos])
        np.testing.assert_allclose(skill.mean.position[-1], ends.mean(axis=0), atol=1e-3)
        # Translated copies of one arc: in the goal frame they coincide, so there is no spread at all.
        std = np.sqrt(np.diagonal(skill.covariance[:, :3, :3], axis1=1, axis2=2))
        self.assertLess(std.max(), 0.5e-3)


class ComponentsByBICTest(unittest.TestCase):
    def test_three_linear_gaussians_give_three_components(self) -> None:
        # Data drawn from a 3-component mixture that is linear within each component.
        rng = np.random.default_rng(0)
        piece = rng.integers(0, 3, 3000)
        x = rng.normal(np.array([0.0, 2.0, 4.0])[piece], 0.3)
        y = np.array([1.0, -2.0, 0.5])[piece] * x + np.array([0.0, 5.0, -1.0])[piece] + rng.normal(0.0, 0.05, x.size)
        gmr = GaussianMixtureRegression(n_components=None).fit(x, y)
        self.assertEqual(gmr.n_components_, 3)
        self.assertIn(3, gmr.bic_)
        self.assertTrue(all(gmr.bic_[3] <= value for value in gmr.bic_.values()))

    def test_fewer_effective_samples_choose_fewer_components(self) -> None:
        # Samples along smooth curves are not independent: with the effective count the BIC stops early.
        u = np.tile(np.linspace(0.0, 1.0, 200), 5)
        y = np.sin(3.0 * u) + 0.2 * u**3
        plain = GaussianMixtureRegression(n_components=None).fit(u, y)
        effective = GaussianMixtureRegression(n_components=None, bic_samples=10).fit(u, y)
        self.assertLess(effective.n_components_, plain.n_components_)
        with self.assertRaisesRegex(ValueError, "bic_samples"):
            GaussianMixtureRegression(n_components=None, bic_samples=0.5).fit(u, y)

    def test_learning_chooses_within_the_range(self) -> None:
        demos = synthetic_pickup_demonstrations(n_demos=3, seed=2).poses
        skill = learn_from_demonstrations(demos, n_components_range=(2, 6))
        self.assertIsNone(skill.gmr.n_components)
        self.assertTrue(2 <= skill.gmr.n_components_ <= 6)

    def test_bad_range(self) -> None:
        with self.assertRaisesRegex(ValueError, "n_components_range"):
            GaussianMixtureRegression(n_components=None, n_components_range=(5, 2)).fit(
                np.arange(10.0), np.arange(10.0)
            )


class TemporalAlignmentTest(unittest.TestCase):
    def test_alignment_keeps_the_mean_on_the_path(self) -> None:
        # One path, three timings: averaging at equal time cuts corners, aligned averaging does not.
        profiles = [lambda u, g=g: minimum_jerk(u**g) for g in (0.6, 1.0, 1.7)]
        demos = [arc_demo(200.0, profile=p) for p in profiles]
        path = arc_demo(2000.0).position

        def off_path(skill) -> float:
            distance = np.linalg.norm(skill.mean.position[:, None, :] - path[None, :, :], axis=2).min(axis=1)
            return float(distance.max())

        plain = off_path(learn_from_demonstrations(demos))
        aligned = off_path(learn_from_demonstrations(demos, align=True))
        self.assertGreater(plain, 3e-3)
        self.assertLess(aligned, 0.3 * plain)

    def test_bad_band(self) -> None:
        with self.assertRaisesRegex(ValueError, "alignment band"):
            learn_from_demonstrations([arc_demo(100.0), arc_demo(80.0)], align=True, alignment_band=0.0)


class OrientationSpreadTest(unittest.TestCase):
    def turned(self, degrees: float) -> PoseTrajectory:
        demo = arc_demo(100.0)
        q = quat.multiply(quat.from_rotation_vector(np.array([0.0, 0.0, np.radians(degrees)])), demo.quaternion)
        return PoseTrajectory(demo.t, demo.position, q)

    def test_whole_paths_120_degrees_apart_end_apart_and_are_refused_by_name(self) -> None:
        # Turned as a whole, the demonstrations also end 120° apart: another grasp, refused with the override named.
        demos = [self.turned(a) for a in (-120.0, 0.0, 120.0)]
        with self.assertRaisesRegex(
            ValueError,
            r"disagree at the goal: demos \[.*\].*learn groups.*"
            r"allow_goal_disagreement=True",
        ):
            learn_from_demonstrations(demos)
        with self.assertWarns(GoalDisagreementWarning):
            learn_from_demonstrations(demos, allow_goal_disagreement=True)

    def test_spread_of_30_degrees_is_learned(self) -> None:
        demos = [self.turned(a) for a in (-15.0, 0.0, 15.0)]
        skill = learn_from_demonstrations(demos)
        ends = [d.quaternion[-1] for d in demos]
        self.assertLess(np.degrees(quat.angular_distance(skill.mean.quaternion[-1], ends[1])), 3.0)


def approach_demo(
    start_turn: np.ndarray, start_offset=(0.0, 0.0, 0.0), rate: float = 100.0, goal_turn=(0.0, 0.0, 0.0)
) -> PoseTrajectory:
    """The arc, its orientation slerped from Q0 turned by ``start_turn`` (world rotation vector, rad) to Q0
    (turned by ``goal_turn``); the start moved by ``start_offset`` m, fading out towards the goal."""
    base = arc_demo(rate)
    s = minimum_jerk(base.t / base.duration)
    goal_q = quat.multiply(quat.from_rotation_vector(np.asarray(goal_turn, float)), Q0)
    turn = quat.from_rotation_vector(np.outer(1.0 - s, start_turn))
    position = base.position + np.outer(1.0 - s, start_offset)
    return PoseTrajectory(base.t, position, quat.multiply(turn, goal_q))


class StartsApartGoalTogetherTest(unittest.TestCase):
    """Demonstrations of one task: starts 120-130° and 0.6 m apart, one goal."""

    @classmethod
    def setUpClass(cls) -> None:
        a = np.radians(65.0)
        cls.turns = [np.array([a, 0.0, 0.0]), np.array([-a, 0.0, 0.0]), np.array([0.0, a, 0.0])]
        offsets = [(0.0, 0.3, 0.1), (0.0, -0.3, 0.1), (-0.2, 0.0, 0.2)]
        cls.demos = [approach_demo(r, o) for r, o in zip(cls.turns, offsets)]
        cls.starts = np.array([d.quaternion[0] for d in cls.demos])
        with warnings.catch_warnings():
            warnings.simplefilter("error", MergeWarning)  # a benign set: no doubt to report
            cls.skill = learn_from_demonstrations(cls.demos)

    def test_starts_are_as_far_apart_as_intended(self) -> None:
        pairwise = quat.angular_distance(self.starts[:, None], self.starts[None])
        self.assertGreater(np.degrees(pairwise.max()), 120.0)

    def test_mean_ends_at_the_goal_and_starts_between_the_starts(self) -> None:
        mean = self.skill.mean.quaternion
        self.assertLess(np.degrees(quat.angular_distance(mean[-1], self.demos[0].quaternion[-1])), 0.1)
        # Between: nearer every start than the starts are to each other, and at their chordal mean (scipy's).
        pairwise = quat.angular_distance(self.starts[:, None], self.starts[None]).max()
        self.assertLess(quat.angular_distance(mean[0], self.starts).max(), 0.75 * pairwise)
        chordal = Rotation.from_quat(self.starts, scalar_first=True).mean().as_quat(scalar_first=True)
        self.assertLess(np.degrees(quat.angular_distance(mean[0], chordal)), 5.0)

    def test_mean_orientation_is_continuous(self) -> None:
        step = np.degrees(quat.angular_distance(self.skill.mean.quaternion[1:], self.skill.mean.quaternion[:-1]))
        self.assertLess(step.max(), 1.5)
        self.assertGreater(np.min(np.sum(self.skill.mean.quaternion[1:] * self.skill.mean.quaternion[:-1], 1)), 0)

    def test_spread_is_large_at_the_start_and_small_at_the_goal(self) -> None:
        cov = self.skill.covariance
        rotation_std = np.degrees(np.sqrt(np.trace(cov[:, 3:, 3:], axis1=1, axis2=2)))
        position_std = np.sqrt(np.trace(cov[:, :3, :3], axis1=1, axis2=2))
        self.assertGreater(rotation_std[0], 30.0)
        self.assertLess(rotation_std[-1], 1.0)
        self.assertGreater(position_std[0], 0.1)
        self.assertLess(position_std[-1], 2e-3)

    def test_stiffness_is_soft_at_the_start_and_stiffest_at_the_grasp(self) -> None:
        k = self.skill.stiffness
        for stiffness, (low, high) in (
            (k.rotational_stiffness, (10.0, 50.0)),
            (k.translational_stiffness, (200.0, 1000.0)),
        ):
            with self.subTest(range=(low, high)):
                self.assertTrue(np.all(stiffness >= low - 1e-9) and np.all(stiffness <= high + 1e-9))
                # The floor where they start apart; every axis stiffest at the grasp, the block's k_max there.
                np.testing.assert_allclose(stiffness[0], low, atol=0.01 * (high - low))
                np.testing.assert_array_equal(np.argmax(stiffness, axis=0), len(stiffness) - 1)
                self.assertAlmostEqual(stiffness[-1].max(), high)

    def test_generalizes_on_the_goal(self) -> None:
        goal = (self.demos[0].position[-1], self.demos[0].quaternion[-1])
        for demo in self.demos:
            out = self.skill.generalize(goal, demo.start_pose, duration=demo.duration)
            self.assertLess(np.linalg.norm(out.position[-1] - goal[0]), 1e-4)
            self.assertLess(np.degrees(quat.angular_distance(out.quaternion[-1], goal[1])), 0.05)

    def test_save_and_load_keep_the_mixture_chart(self) -> None:
        with tempfile.TemporaryDirectory() as folder:
            path = Path(folder) / "skill.npz"
            self.skill.save(path)
            loaded = LearnedSkill.load(path)
        np.testing.assert_array_equal(loaded.gmr_reference, self.skill.chart_quaternion)
        # The GMR's rotation coordinates are relative to the chart: its mean at u = 1 is the goal.
        delta = loaded.gmr.predict(np.array([[1.0]]))[0, 3:]
        goal = quat.multiply(loaded.gmr_reference, quat.from_rotation_vector(delta))
        self.assertLess(np.degrees(quat.angular_distance(goal, self.demos[0].quaternion[-1])), 2.0)


class PausedDemonstrationTest(unittest.TestCase):
    def test_a_pause_in_one_demo_is_taken_out_before_the_merge_and_named(self):
        from edmps_drake.dmp import TimingWarning

        a, b = arc_demo(50.0, 2.0), arc_demo(50.0, 2.0, offset=(0.0, 0.01, 0.0))
        # b held still for 8 s halfway, the log keeping its rate (an operator thinking).
        k = len(b.t) // 2
        held = b.t[k] + 0.02 * np.arange(1, 401)
        paused = PoseTrajectory(
            np.concatenate([b.t[: k + 1], held, b.t[k + 1 :] + 8.0]),
            np.concatenate([b.position[: k + 1], np.repeat(b.position[k : k + 1], 400, 0), b.position[k + 1 :]]),
            np.concatenate([b.quaternion[: k + 1], np.repeat(b.quaternion[k : k + 1], 400, 0), b.quaternion[k + 1 :]]),
        )
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            merged = learn_from_demonstrations([a, paused], n_components=3)
        named = [str(w.message) for w in caught if w.category is TimingWarning and "demos[1]" in str(w.message)]
        self.assertEqual(len(named), 1, [str(w.message) for w in caught])
        reference = learn_from_demonstrations([a, b], n_components=3)
        # Without the hold, the paused demo merges as the unpaused one: same duration, same mean path.
        self.assertAlmostEqual(merged.mean.duration, reference.mean.duration, delta=0.05)
        error = np.linalg.norm(merged.mean.position - reference.mean.position, axis=1).max()
        self.assertLess(error, 2e-3)
        # Kept, the pause drags the mean's movement to other normalized times.
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            kept = learn_from_demonstrations([a, paused], n_components=3, edmp_params={"pauses": "keep"})
        self.assertGreater(kept.mean.duration, reference.mean.duration + 3.0)


class GoalDisagreementTest(unittest.TestCase):
    def test_goals_turned_apart_are_refused_and_accepted_with_the_override(self) -> None:
        demos = [approach_demo(np.zeros(3), goal_turn=(0.0, 0.0, a)) for a in (0.0, np.radians(100.0))]
        with self.assertRaisesRegex(
            ValueError,
            r"demos \[.*\] end 50° from .*tolerance 45°.*"
            r"allow_goal_disagreement=True",
        ):
            learn_from_demonstrations(demos)
        with self.assertWarnsRegex(GoalDisagreementWarning, "merged anyway"):
            skill = learn_from_demonstrations(demos, allow_goal_disagreement=True)
        # Merged anyway: the mean ends between the two goals.
        ends = [d.quaternion[-1] for d in demos]
        np.testing.assert_allclose(
            np.degrees(quat.angular_distance(skill.mean.quaternion[-1], np.array(ends))), 50.0, atol=1.0
        )

    def test_goals_far_apart_in_position_are_refused_in_both_frames(self) -> None:
        # Each arc travels 0.3 m; ends 0.8 m apart (0.4 m from their mean) are two objects.
        demos = [arc_demo(100.0), arc_demo(100.0, offset=(0.0, 0.8, 0.0))]
        for frame in MERGE_FRAMES:
            with self.subTest(merge_frame=frame):
                with self.assertRaisesRegex(ValueError, r"end 400 mm from .*allow_goal_disagreement=True"):
                    learn_from_demonstrations(demos, merge_frame=frame)
                with self.assertWarns(GoalDisagreementWarning):
                    learn_from_demonstrations(demos, merge_frame=frame, allow_goal_disagreement=True)

    def test_the_spread_of_one_grasp_is_accepted(self) -> None:
        # 20° apart at the goal and 4 cm apart in position (a tenth of the travel): one task.
        demos = [approach_demo(np.zeros(3), goal_turn=(0.0, 0.0, a)) for a in (-0.17, 0.17)]
        demos.append(arc_demo(100.0, offset=(0.0, 0.04, 0.0)))
        with warnings.catch_warnings():
            warnings.simplefilter("error", MergeWarning)
            learn_from_demonstrations(demos)


class MergeWarningsTest(unittest.TestCase):
    def test_opposite_directions_warn_by_name(self) -> None:
        # From opposite sides onto one goal, 0.36 m each: their mean moves by 5 mm.
        t = np.linspace(0.0, 1.0, 101)
        s = minimum_jerk(t)[:, None]
        demos = [PoseTrajectory(t, (1.0 - s) * [d, 0.0, 0.0], np.tile(Q0, (len(t), 1))) for d in (-0.36, 0.35)]
        for frame in MERGE_FRAMES:
            with (
                self.subTest(merge_frame=frame),
                self.assertWarnsRegex(OppositeDemonstrationsWarning, "position path .* opposite directions"),
            ):
                learn_from_demonstrations(demos, merge_frame=frame)

    def test_opposite_directions_from_one_start_warn_by_name(self) -> None:
        # The arc and (nearly) its point reflection from one start: each travels 0.3 m, their mean 10 mm. Their
        # ends lie as far from their mean as they travel, within the goal tolerance: warned, not refused.
        a = arc_demo(100.0)
        b = PoseTrajectory(a.t, -0.95 * a.position, a.quaternion)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            learn_from_demonstrations([a, b])
        self.assertEqual({w.category for w in caught}, {OppositeDemonstrationsWarning})

    def test_opposite_turns_warn_by_name(self) -> None:
        demos = [approach_demo(np.array([0.0, 0.0, a])) for a in (-1.0, 1.0)]
        with self.assertWarnsRegex(OppositeDemonstrationsWarning, "rotation path"):
            learn_from_demonstrations(demos)

    def test_durations_far_apart_warn_by_name(self) -> None:
        demos = [arc_demo(1000.0, 0.01), arc_demo(10.0, 100.0)]
        with self.assertWarnsRegex(DurationSpreadWarning, r"0.01-100 s.*mean lasts their mean 50 s"):
            # Kept whole: at 100 s for 30 cm its slowest stretches count as holds, which the default removes.
            learn_from_demonstrations(demos, edmp_params={"pauses": "keep"})

    def test_benign_sets_do_not_warn(self) -> None:
        sets = {
            "three times slower": [arc_demo(100.0, 0.8), arc_demo(100.0, 2.4, offset=(0.0, 0.04, 0.0))],
            "arcs bent apart": [arc_demo(100.0, offset=(0.0, dy, 0.0)) for dy in (-0.02, 0.0, 0.03)],
        }
        for name, demos in sets.items():
            with self.subTest(name), warnings.catch_warnings():
                warnings.simplefilter("error", MergeWarning)
                learn_from_demonstrations(demos)


class OptionErrorsTest(unittest.TestCase):
    def test_bad_options_name_themselves(self) -> None:
        demos = [arc_demo(100.0), arc_demo(80.0)]
        for kwargs, message in (
            ({"merge_frame": "room"}, "merge_frame must be one of"),
            ({"mean_method": "median"}, "mean_method must be one of"),
            ({"boundary_window": 0.7}, "boundary_window must be in"),
        ):
            with self.subTest(**kwargs), self.assertRaisesRegex(ValueError, message):
                learn_from_demonstrations(demos, **kwargs)


if __name__ == "__main__":
    unittest.main()
