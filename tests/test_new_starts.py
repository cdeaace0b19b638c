"""A new start far from the demonstrated one (issue 14, item 3): the goal shift follows the
demonstration's own progress, and the start orientation takes the branch that turns as far as the demonstration."""

import tempfile
import unittest
import warnings
from pathlib import Path

import numpy as np

from edmps_drake import PoseTrajectory
from edmps_drake.dmp import EDMP, DMPParameters, GeneralizationWarning, TransformationSystem
from edmps_drake.dmp.progress import progress, rotation_progress
from edmps_drake.math import quaternion as quat
from edmps_drake.reference import minimum_jerk

#: Grasp orientation of the pick-like demos: tool down (180° about a horizontal axis), yaw 30°.
GRASP = quat.from_angle_axis(np.pi, np.array([np.cos(np.radians(15.0)), np.sin(np.radians(15.0)), 0.0]))
GOAL = np.array([0.55, 0.05, 0.12])


def _early(u: np.ndarray) -> np.ndarray:
    """A progress that covers most of the way early and approaches slowly (peak speed at 15 % of τ)."""
    return minimum_jerk(u**0.6)


def _slerp(q0: np.ndarray, q1: np.ndarray, s: np.ndarray) -> np.ndarray:
    step = quat.to_rotation_vector(quat.multiply(quat.conjugate(q0), q1) * np.sign(q0 @ q1))
    return quat.multiply(q0, quat.from_rotation_vector(s[:, None] * step))


def _pick(start: np.ndarray, start_q: np.ndarray, n: int = 200, duration: float = 4.0) -> PoseTrajectory:
    """A pick from ``start``: the hand is over the object at 70 % of the progress and descends
    vertically; the tool turns along the geodesic to the grasp orientation by then. The same
    operator from any start (a known answer for a new start)."""
    t = np.linspace(0.0, duration, n)
    p = _early(t / duration)
    over = minimum_jerk(np.minimum(p / 0.7, 1.0))
    position = GOAL + np.outer(1.0 - over, start - GOAL) * [1.0, 1.0, 0.0]
    position[:, 2] = GOAL[2] + (start[2] - GOAL[2]) * (1.0 - p)
    return PoseTrajectory(t, position, quat.make_sign_continuous(_slerp(start_q, GRASP, over)))


def _quiet(function, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GeneralizationWarning)
        return function(*args, **kwargs)


def _rotation_path(q: np.ndarray) -> float:
    return float(quat.angular_distance(q[1:], q[:-1]).sum())


class ProgressTest(unittest.TestCase):
    """Known answers of the progress measures."""

    def setUp(self):
        self.t = np.linspace(0.0, 2.0, 301)
        self.p = _early(self.t / 2.0)

    def test_a_straight_movement_progresses_as_its_profile(self):
        y = np.array([0.3, -0.2, 0.5]) + np.outer(self.p, [0.2, 0.4, -0.3])
        np.testing.assert_allclose(progress(self.t, y), self.p, atol=1e-12)

    def test_a_swing_across_the_chord_does_not_count_as_progress(self):
        swing = 0.05 * np.sin(np.pi * self.p)
        y = np.column_stack([0.5 * self.p, swing, np.zeros_like(self.p)])
        np.testing.assert_allclose(progress(self.t, y), self.p, atol=1e-12)

    def test_backing_away_from_the_goal_is_no_progress(self):
        u = self.t / 2.0
        x = 0.5 * minimum_jerk(u) - 0.1 * np.sin(2 * np.pi * u) ** 2 * (u < 0.5)  # first 3.5 cm backwards
        rho = progress(self.t, np.column_stack([x, np.zeros_like(x)]))
        self.assertEqual(rho[u < 0.3].max(), 0.0)
        self.assertGreaterEqual(np.diff(rho).min(), 0.0)
        np.testing.assert_allclose(rho[u > 0.5], x[u > 0.5] / 0.5, atol=1e-12)

    def test_passing_the_goal_is_arrival(self):
        u = self.t / 2.0
        x = 0.5 * minimum_jerk(u) + 0.1 * np.sin(2 * np.pi * u) ** 2 * (u >= 0.5)  # 4.8 cm past it, back
        rho = progress(self.t, x[:, None])
        self.assertLessEqual(rho.max(), 1.0 + 1e-12)
        self.assertGreaterEqual(np.diff(rho).min(), -1e-12)
        self.assertAlmostEqual(rho[-1], 1.0, places=12)

    def test_a_pause_holds_the_progress(self):
        hold = (self.t > 0.5) & (self.t < 1.0)
        p = np.where(hold, self.p[np.argmax(hold)], self.p)
        rho = progress(self.t, np.outer(p, [0.2, 0.1, 0.0]))
        self.assertLess(np.ptp(rho[hold]), 1e-12)

    def test_a_closed_movement_keeps_the_minimum_jerk_profile(self):
        loop = np.column_stack([np.sin(np.pi * self.p), 1.0 - np.cos(2 * np.pi * self.p), np.zeros_like(self.p)])
        loop[-1] = loop[0]
        np.testing.assert_allclose(progress(self.t, loop), minimum_jerk(self.t / 2.0), atol=1e-12)

    def test_a_movement_with_little_net_change_stays_near_minimum_jerk(self):
        # Net 1 cm with a 20 cm bump: the chord spans 5 % of the movement.
        y = np.column_stack([0.01 * self.p, 0.2 * np.sin(np.pi * self.p)])
        self.assertLess(np.abs(progress(self.t, y) - minimum_jerk(self.t / 2.0)).max(), 0.01)

    def test_nothing_moves(self):
        self.assertIsNone(progress(self.t, np.ones((301, 2))))
        self.assertIsNone(progress(self.t, 1e-3 * np.outer(self.p, [1.0, 0.0]), scale=1e-2))

    def test_rotation_progress_of_turns_beyond_a_half_and_a_full_turn(self):
        axis = np.tile([0.0, 0.6, 0.8], (len(self.t), 1))
        for degrees in (90.0, 300.0, 361.0):
            with self.subTest(degrees=degrees):
                q = quat.from_angle_axis(np.radians(10.0 + degrees * self.p), axis)
                np.testing.assert_allclose(rotation_progress(self.t, q), self.p, atol=1e-9)

    def test_rotation_progress_of_a_geodesic_is_its_profile_in_any_frame(self):
        start = quat.from_rotation_vector(np.array([0.3, -1.2, 0.4]))
        q = _slerp(start, GRASP, self.p)
        np.testing.assert_allclose(rotation_progress(self.t, q), self.p, atol=1e-9)
        turned = quat.multiply(quat.from_rotation_vector(np.array([1.0, 0.2, -0.5])), q)
        np.testing.assert_allclose(rotation_progress(self.t, turned), self.p, atol=1e-9)

    def test_no_turn(self):
        self.assertIsNone(rotation_progress(self.t, np.tile(GRASP, (len(self.t), 1))))


class ShiftProfileTest(unittest.TestCase):
    """The transformation system with the demonstrated goal shift."""

    def setUp(self):
        self.t = np.linspace(0.0, 2.0, 401)
        self.dt = float(self.t[1])
        self.p = _early(self.t / 2.0)
        self.delta = np.array([0.4, 0.3, 0.0])
        swing = 0.05 * np.sin(np.pi * self.p)[:, None] * np.array([0.0, 0.0, 1.0])  # up and back down
        self.y0 = np.array([0.1, -0.3, 0.5])
        self.swing = swing
        self.y = self.y0 + np.outer(self.p, self.delta) + swing

    def _rollout(self, system, y0, goal, tau=2.0, dt=None, n=None):
        dt = self.dt if dt is None else dt
        n = int(round(tau / dt)) + 1 if n is None else n
        return system.rollout(np.atleast_2d(y0), np.atleast_2d(goal), tau, dt, n, with_velocity=True)

    def test_a_new_start_runs_the_demonstrated_motion_from_there(self):
        # Known answer: the same movement from y0' (the same progress and swing) ends at the same goal.
        goal = self.y[-1]
        new_start = self.y0 + np.array([-0.3, 0.5, 0.0])
        expected = new_start + np.outer(self.p, goal - new_start) + self.swing
        shift = np.linalg.norm(new_start - self.y0)
        demonstrated = TransformationSystem().fit(self.t, self.y)
        old = TransformationSystem(DMPParameters(shift_profile="minimum_jerk")).fit(self.t, self.y)
        error = np.abs(self._rollout(demonstrated, new_start, goal)[0][0] - expected).max()
        error_old = np.abs(self._rollout(old, new_start, goal)[0][0] - expected).max()
        self.assertLess(error, 0.01 * shift)
        self.assertGreater(error_old, 0.2 * shift)  # the generic profile lags the demonstration

    def test_the_demonstrated_start_reproduces_as_before(self):
        errors = {}
        for profile in ("demonstrated", "minimum_jerk"):
            system = TransformationSystem(DMPParameters(shift_profile=profile)).fit(self.t, self.y)
            errors[profile] = np.abs(self._rollout(system, self.y0, self.y[-1])[0][0] - self.y).max()
        self.assertLess(errors["minimum_jerk"], 1e-4)
        self.assertLess(errors["demonstrated"], 1.5 * errors["minimum_jerk"])

    def test_a_minimum_jerk_progress_is_the_minimum_jerk_profile(self):
        y = self.y0 + np.outer(minimum_jerk(self.t / 2.0), [0.4, 0.3, -0.2])
        demonstrated = TransformationSystem().fit(self.t, y)
        old = TransformationSystem(DMPParameters(shift_profile="minimum_jerk")).fit(self.t, y)
        args = (self.y0 + [0.3, -0.2, 0.1], y[-1] + [0.05, 0.0, -0.1])  # moved by 0.38 m, 0.11 m
        for tau, dt in ((2.0, self.dt), (3.0, 0.01)):
            with self.subTest(tau=tau):
                np.testing.assert_allclose(
                    self._rollout(demonstrated, *args, tau, dt)[0], self._rollout(old, *args, tau, dt)[0], atol=1e-4
                )

    def test_on_the_goal_at_rest_at_tau_on_every_grid(self):
        for method in ("least_squares", "lwr"):
            system = TransformationSystem(DMPParameters(weight_method=method)).fit(self.t, self.y)
            starts = self.y0 + np.random.default_rng(0).uniform(-0.5, 0.5, (5, 3))
            goals = self.y[-1] + np.random.default_rng(1).uniform(-0.3, 0.3, (5, 3))
            for tau, dt in ((2.0, self.dt), (3.1, 0.007), (0.9, 0.01)):
                with self.subTest(method=method, tau=tau, dt=dt):
                    n = int(np.ceil(tau / dt - 1e-9)) + 1
                    y, yd = system.rollout(starts, goals, tau, dt, n, with_velocity=True)
                    self.assertLess(np.abs(y[:, -1] - goals).max(), 1e-9)
                    self.assertLess(np.abs(yd[:, -1]).max(), 1e-8)

    def test_state_round_trip_and_a_state_saved_before(self):
        system = TransformationSystem().fit(self.t, self.y)
        restored = TransformationSystem().set_state(system.state())
        args = (self.y0 + [0.3, 0.0, 0.0], self.y[-1])
        np.testing.assert_array_equal(self._rollout(restored, *args)[0], self._rollout(system, *args)[0])
        # A model saved before the demonstrated shift has no shift weights: it keeps the minimum-jerk one.
        old = TransformationSystem(DMPParameters(shift_profile="minimum_jerk")).fit(self.t, self.y)
        state = {k: v for k, v in old.state().items() if k != "shift_weights_"}
        np.testing.assert_allclose(
            self._rollout(TransformationSystem().set_state(state), *args)[0], self._rollout(old, *args)[0], atol=1e-12
        )

    def test_progress_given_from_outside(self):
        # The demonstrated x-coordinate, told to follow a minimum-jerk progress, shifts as minimum jerk.
        given = TransformationSystem().fit(self.t, self.y[:, :1], progress=minimum_jerk(self.t / 2.0))
        old = TransformationSystem(DMPParameters(shift_profile="minimum_jerk")).fit(self.t, self.y[:, :1])
        own = TransformationSystem().fit(self.t, self.y[:, :1])
        args = (self.y0[:1] - 0.3, self.y[-1, :1])
        np.testing.assert_allclose(self._rollout(given, *args)[0], self._rollout(old, *args)[0], atol=1e-4)
        self.assertGreater(np.abs(self._rollout(own, *args)[0] - self._rollout(old, *args)[0]).max(), 0.03)
        with self.assertRaisesRegex(ValueError, "progress"):
            TransformationSystem().fit(self.t, self.y, progress=np.zeros(3))
        with self.assertRaisesRegex(ValueError, "progress"):
            TransformationSystem().fit(self.t, self.y, progress=np.full(len(self.t), np.nan))

    def test_bad_profile_is_refused_by_name(self):
        with self.assertRaisesRegex(ValueError, "shift_profile"):
            TransformationSystem(DMPParameters(shift_profile="arc")).fit(self.t, self.y)
        with self.assertRaisesRegex(ValueError, "shift_profile"):
            EDMP(shift_profile="linear").fit(_pick(np.array([0.3, -0.35, 0.45]), GRASP))
        with self.assertRaisesRegex(ValueError, "start_branch"):
            EDMP(start_branch="shortest").fit(_pick(np.array([0.3, -0.35, 0.45]), GRASP))


class FarStartTest(unittest.TestCase):
    """One pick demo generalized to a start 0.6 m away; the truth is the same operator's pick from there."""

    @classmethod
    def setUpClass(cls):
        cls.start_a = np.array([0.30, -0.35, 0.45])
        cls.q_a = quat.multiply(quat.from_rotation_vector(np.radians(70.0) * np.array([0.0, 0.6, 0.8])), GRASP)
        cls.demo = _pick(cls.start_a, cls.q_a)
        cls.start_b = cls.start_a + np.array([-0.6, 0.1, 0.1])
        # The start orientation whose nearest (θ, v) branch reaches the grasp the long way round.
        axis = np.array([0.47, -0.44, -0.77]) / np.linalg.norm([0.47, -0.44, -0.77])
        cls.q_b = quat.multiply(quat.from_rotation_vector(np.radians(117.0) * axis), GRASP)
        cls.truth = _pick(cls.start_b, cls.q_b)

    def _generalize(self, **params):
        model = _quiet(EDMP(**params).fit, self.demo)
        return model, _quiet(model.generalize, self.truth.goal_pose, self.truth.start_pose)

    def test_converges_onto_the_demonstrated_approach(self):
        _, out = self._generalize()
        _, old = self._generalize(shift_profile="minimum_jerk")
        late = self.truth.t >= 0.5 * self.truth.duration  # the hand is over the object by then
        error = np.linalg.norm(out.position[late] - self.truth.position[late], axis=1).max()
        error_old = np.linalg.norm(old.position[late] - self.truth.position[late], axis=1).max()
        # What is left is the chord's: it cannot tell the transit from the descent (0.6 m shift).
        self.assertLess(error, 0.06)
        self.assertGreater(error_old, 3.0 * error)
        angle = np.degrees(quat.angular_distance(out.quaternion, self.truth.quaternion))
        self.assertLess(angle[late].max(), 3.0)

    def test_the_start_orientation_turns_the_short_way_as_the_demonstration(self):
        geodesic = float(quat.angular_distance(self.q_b, GRASP))
        _, out = self._generalize()
        _, nearest = self._generalize(start_branch="nearest")
        self.assertLess(_rotation_path(out.quaternion), 1.2 * geodesic)
        self.assertGreater(_rotation_path(nearest.quaternion), 1.8 * geodesic)  # the long way round
        self.assertLess(np.degrees(quat.angular_distance(out.quaternion[-1], GRASP)), 0.05)
        self.assertLess(np.degrees(quat.angular_distance(out.quaternion[0], self.q_b)), 1e-9)

    def test_the_demonstrated_start_keeps_its_branch(self):
        # A demonstration that turns 300° on purpose: from its own start, the same 300°.
        t = np.linspace(0.0, 3.0, 400)
        q = quat.from_angle_axis(np.radians(20.0 + 300.0 * minimum_jerk(t / 3.0)), np.tile([0.0, 1.0, 0.0], (400, 1)))
        demo = PoseTrajectory(t, np.outer(minimum_jerk(t / 3.0), [0.2, 0.0, 0.0]), q)
        for branch in ("matching", "nearest"):
            with self.subTest(start_branch=branch):
                out = _quiet(_quiet(EDMP(start_branch=branch).fit, demo).generalize)
                self.assertAlmostEqual(np.degrees(_rotation_path(out.quaternion)), 300.0, delta=0.5)

    def test_the_stepper_equals_generalize_for_a_far_start(self):
        model, out = self._generalize()
        stepper = model.stepper(float(out.t[1]))
        goal = self.truth.goal_pose
        state = stepper.initial_state(*self.truth.start_pose, *goal)
        s = 1.0
        for k in range(len(out.t)):
            pose = stepper.output(state, s, *goal)
            self.assertLess(np.abs(pose.position - out.position[k]).max(), 1e-9)
            self.assertLess(quat.angular_distance(pose.quaternion, out.quaternion[k]), 1e-9)
            rate = -stepper.alpha_s / stepper.tau * s
            state = stepper.step(state, s, rate, *goal)
            s *= np.exp(rate / s * stepper.dt)

    def test_save_and_load_keep_the_generalization(self):
        model, out = self._generalize()
        with tempfile.TemporaryDirectory() as folder:
            path = Path(folder) / "model.npz"
            model.save(path)
            loaded = EDMP.load(path)
        self.assertEqual(loaded.get_params()["shift_profile"], "demonstrated")
        again = _quiet(loaded.generalize, self.truth.goal_pose, self.truth.start_pose)
        np.testing.assert_array_equal(again.position, out.position)
        np.testing.assert_array_equal(again.quaternion, out.quaternion)


if __name__ == "__main__":
    unittest.main()
