"""Generalizations that used to come back without a word: the paper axis system off its goal at τ, and
goals so far away that the rollout moves many times faster than the demonstration, which the change-of-goal
envelope lets through. Each warns by name, and not on a benign case."""

import unittest
import warnings

import numpy as np

from edmps_drake import PoseTrajectory
from edmps_drake.dmp import EDMP, ExcessiveSpeedWarning, GeneralizationWarning, MissedGoalWarning
from edmps_drake.dmp.quality import GOAL_TOLERANCE_RAD, SPEED_FACTOR
from edmps_drake.math import quaternion as quat
from edmps_drake.reference import minimum_jerk, reference_demonstration


def _caught(function):
    """(result, warnings recorded while calling ``function()``)."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = function()
    return result, caught


def _of(caught, category) -> list:
    return [w for w in caught if issubclass(w.category, category)]


def _turned(q, degrees, axis=(0.3, -0.5, 0.8)):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    return quat.multiply(quat.from_rotation_vector(np.radians(degrees) * axis), q)


def _turn_demo() -> PoseTrajectory:
    """A 361° turn about one axis from θ = 20°, moving 0.2 m: the paper's axis system misses new goals."""
    t = np.linspace(0.0, 3.0, 300)
    u = minimum_jerk(t / 3.0)
    axis = np.tile(np.array([1.0, 2.0, 3.0]) / np.sqrt(14.0), (len(t), 1))
    position = np.array([0.45, -0.1, 0.3]) + u[:, None] * np.array([0.2, 0.0, 0.0])
    return PoseTrajectory(t, position, quat.from_angle_axis(np.radians(20.0 + 361.0 * u), axis))


class WarningClassesTest(unittest.TestCase):
    def test_both_are_generalization_warnings(self):
        # Code that filters or counts GeneralizationWarning keeps seeing them.
        self.assertTrue(issubclass(ExcessiveSpeedWarning, GeneralizationWarning))
        self.assertTrue(issubclass(MissedGoalWarning, GeneralizationWarning))


class MissedGoalTest(unittest.TestCase):
    def setUp(self):
        self.demo = _turn_demo()
        self.goal_q = _turned(self.demo.quaternion[-1], 45.0)
        self.goal = (self.demo.position[-1], self.goal_q)

    def _miss(self, out) -> float:
        k = int(np.argmin(np.abs(out.t - self.demo.duration)))
        return float(quat.angular_distance(out.quaternion[k], self.goal_q))

    def test_paper_axis_system_off_its_goal_warns_by_name(self):
        model = EDMP(axis_system="paper").fit(self.demo)
        out, caught = _caught(lambda: model.generalize(self.goal))
        miss = self._miss(out)
        self.assertGreater(miss, GOAL_TOLERANCE_RAD)  # the silent case exists
        messages = [str(w.message) for w in _of(caught, MissedGoalWarning)]
        self.assertEqual(len(messages), 1, [str(w.message) for w in caught])
        self.assertIn("miss their goal at τ", messages[0])
        self.assertIn("axis_system='paper'", messages[0])
        self.assertIn(f"{np.degrees(miss):.3g}°", messages[0])
        self.assertAlmostEqual(float(out.quality.goal_orientation_error), miss, places=9)

    def test_batch_counts_the_goals_that_miss(self):
        model = EDMP(axis_system="paper").fit(self.demo)
        goals_q = np.stack([self.demo.quaternion[-1], self.goal_q, _turned(self.demo.quaternion[-1], 90.0)])
        goals_p = np.tile(self.demo.position[-1], (3, 1))
        batch, caught = _caught(lambda: model.generalize_batch(goals_p, goals_q))
        missed = batch.quality.goal_orientation_error > GOAL_TOLERANCE_RAD
        self.assertGreater(missed.sum(), 0)
        (warning,) = _of(caught, MissedGoalWarning)
        self.assertIn(f"{int(missed.sum())} of 3 generalization(s) miss their goal", str(warning.message))

    def test_tangent_system_on_its_goal_does_not_warn(self):
        model = EDMP().fit(self.demo)
        out, caught = _caught(lambda: model.generalize(self.goal))
        self.assertLess(self._miss(out), 1e-9)
        self.assertEqual(_of(caught, MissedGoalWarning), [])

    def test_paper_reproduction_on_its_goal_does_not_warn(self):
        model = EDMP(axis_system="paper").fit(reference_demonstration())
        _, caught = _caught(model.generalize)
        self.assertEqual(_of(caught, MissedGoalWarning), [])


class ExcessiveSpeedTest(unittest.TestCase):
    def setUp(self):
        self.demo = reference_demonstration()
        self.model = EDMP().fit(self.demo)
        steps = np.linalg.norm(np.diff(self.demo.position, axis=0), axis=1) / np.diff(self.demo.t)
        self.demo_peak = float(steps.max())

    def test_a_goal_a_million_metres_away_warns_by_name(self):
        goal = (self.demo.position[-1] + np.array([1e6, 0.0, 0.0]), self.demo.quaternion[-1])
        out, caught = _caught(lambda: self.model.generalize(goal))
        peak = float((np.linalg.norm(np.diff(out.position, axis=0), axis=1) / np.diff(out.t)).max())
        # The envelope allows the change of goal, so it alone would not say anything.
        self.assertTrue(bool(out.quality.within_envelope))
        (warning,) = _of(caught, ExcessiveSpeedWarning)
        message = str(warning.message)
        self.assertIn(f"would move at {peak:.3g} m/s", message)
        self.assertIn(f"{peak / self.demo_peak:.3g}x the demonstrated peak speed", message)
        self.assertAlmostEqual(float(out.quality.speed_factor) / (peak / self.demo_peak), 1.0, places=6)

    def test_turning_far_faster_than_demonstrated_warns_by_name(self):
        # A demonstration that turns 5°, sent to a goal turned 170° further: 30x its angular speed.
        t = np.linspace(0.0, 2.0, 400)
        u = minimum_jerk(t / 2.0)
        axis = np.tile([0.0, 0.0, 1.0], (len(t), 1))
        demo = PoseTrajectory(
            t, np.column_stack([0.3 * u, 0.1 * u, 0.0 * u]), quat.from_angle_axis(np.radians(60.0 + 5.0 * u), axis)
        )
        model = EDMP().fit(demo)
        goal = (
            demo.position[-1],
            quat.multiply(quat.from_rotation_vector([0.0, 0.0, np.radians(170.0)]), demo.quaternion[-1]),
        )
        out, caught = _caught(lambda: model.generalize(goal))
        (warning,) = _of(caught, ExcessiveSpeedWarning)
        self.assertIn("x the demonstrated peak angular speed", str(warning.message))
        self.assertGreater(float(out.quality.angular_speed_factor), SPEED_FACTOR)

    def test_ordinary_goals_and_durations_do_not_warn(self):
        rng = np.random.default_rng(0)
        goals_p = self.demo.position[-1] + rng.uniform(-0.1, 0.1, (50, 3))
        goals_q = quat.multiply(quat.from_rotation_vector(rng.uniform(-0.8, 0.8, (50, 3))), self.demo.quaternion[-1])
        for duration in (None, 0.1 * self.demo.duration, 10.0 * self.demo.duration):
            with self.subTest(duration=duration):
                batch, caught = _caught(lambda: self.model.generalize_batch(goals_p, goals_q, duration=duration))
                self.assertEqual(_of(caught, ExcessiveSpeedWarning), [])
                # A shorter movement is faster by the factor asked for, not beyond the demonstration's.
                self.assertLess(float(batch.quality.speed_factor.max()), 3.0)

    def test_a_still_demonstration_may_be_moved_a_few_centimetres(self):
        # The position never moves in the demonstration: the floor keeps a 3 cm goal from alarming.
        t = np.linspace(0.0, 2.0, 200)
        demo = PoseTrajectory(
            t,
            np.tile([0.4, 0.0, 0.3], (len(t), 1)),
            quat.from_angle_axis(
                np.radians(40.0 + 80.0 * minimum_jerk(t / 2.0)), np.tile([0.0, 1.0, 0.0], (len(t), 1))
            ),
        )
        model = EDMP().fit(demo)
        _, caught = _caught(lambda: model.generalize((demo.position[-1] + [0.03, 0.0, 0.0], demo.quaternion[-1])))
        self.assertEqual(_of(caught, ExcessiveSpeedWarning), [])


if __name__ == "__main__":
    unittest.main()
