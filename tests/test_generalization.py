"""Generalization on synthetic worst cases: each one failed silently before the scale-free,
terminal-constrained formulation and the tangent-plane axis system."""

import unittest
import warnings

import numpy as np

from edmps_drake import PoseTrajectory
from edmps_drake.dmp import EDMP, GeneralizationWarning
from edmps_drake.math import quaternion as quat
from edmps_drake.math import sphere
from edmps_drake.reference import minimum_jerk, reference_demonstration


def _fit(demo, **params):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GeneralizationWarning)
        return EDMP(**params).fit(demo)


def _generalize(model, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GeneralizationWarning)
        return model.generalize(*args, **kwargs)


def _angle_axis_demo(t, theta, axis, position=None):
    position = np.zeros((len(t), 3)) if position is None else position
    return PoseTrajectory(t, position, quat.from_angle_axis(theta, axis))


def _max_orientation_error(a, b) -> float:
    return float(np.degrees(quat.angular_distance(a, b)).max())


def _rotation_path(q) -> float:
    return float(quat.angular_distance(q[1:], q[:-1]).sum())


def _turned(q, degrees, axis=(0.3, -0.5, 0.8)):
    axis = np.asarray(axis) / np.linalg.norm(axis)
    return quat.multiply(quat.from_rotation_vector(np.radians(degrees) * axis), q)


class AxisThroughGoalTest(unittest.TestCase):
    """The axis path crosses the goal axis mid-movement, where polar coordinates jump by π."""

    def setUp(self):
        t = np.linspace(0.0, 2.0, 400)
        u = minimum_jerk(t / 2.0)
        goal = np.array([0.0, 0.0, 1.0])
        # A great-circle arc through the goal axis, then back to it from the other side.
        # Through the goal axis at u = 1/2, then back to it from the other side.
        x = np.radians(40.0) * (1.0 - u) * (1.0 - 2.0 * u)
        y = np.radians(15.0) * np.sin(2.0 * np.pi * u) * (1.0 - u)
        tangent = np.column_stack([x, y, np.zeros(len(t))])
        axis = sphere.exp_map(np.broadcast_to(goal, tangent.shape), tangent)
        self.demo = _angle_axis_demo(t, np.full(len(t), np.pi / 2) + 0.3 * u, axis)

    def test_reproduces_and_reaches_new_goals(self):
        model = _fit(self.demo, reference_quaternion=None)
        self.assertLess(_max_orientation_error(_generalize(model).quaternion, self.demo.quaternion), 0.5)
        goal_q = _turned(self.demo.quaternion[-1], 30.0)
        out = _generalize(model, (self.demo.position[-1], goal_q))
        self.assertLess(np.degrees(quat.angular_distance(out.quaternion[-1], goal_q)), 0.05)


class GoalScalingTest(unittest.TestCase):
    """A small net change with a large excursion: a new goal must not multiply the excursion."""

    def setUp(self):
        self.t = np.linspace(0.0, 2.0, 500)
        u = minimum_jerk(self.t / 2.0)
        bump = np.sin(np.pi * u)
        # θ: net change 3°, excursion 60°; position: net 2 cm in y with a 30 cm bump.
        theta = np.radians(90.0 + 3.0 * u + 60.0 * bump)
        position = np.column_stack([0.1 * u, 0.02 * u + 0.3 * bump, 0.1 * u])
        axis = np.tile([0.0, 0.0, 1.0], (len(self.t), 1))
        self.demo = _angle_axis_demo(self.t, theta, axis, position)

    def test_new_goals_stay_within_what_the_change_needs(self):
        model = _fit(self.demo, reference_quaternion=None)
        demo_path = np.linalg.norm(np.diff(self.demo.position, axis=0), axis=1).sum()
        demo_theta = np.ptp(self.demo.angle)
        for degrees in (20.0, 90.0, 150.0):
            goal_q = quat.multiply(quat.from_rotation_vector([0.0, 0.0, np.radians(degrees)]), self.demo.quaternion[-1])
            goal_p = self.demo.position[-1] + np.array([0.05, 0.1, 0.0])
            with self.subTest(degrees=degrees):
                out = model.generalize((goal_p, goal_q))
                path = np.linalg.norm(np.diff(out.position, axis=0), axis=1).sum()
                self.assertLess(path, demo_path + 0.12)
                self.assertLess(np.ptp(out.angle), demo_theta + np.radians(degrees) + 0.01)
                self.assertTrue(bool(out.quality.within_envelope))

    def test_no_mirrored_shape(self):
        # The new goal's net y change has the opposite sign of the demonstration's
        # (+2 cm → -2 cm): the 30 cm bump keeps its sign.
        model = _fit(self.demo, reference_quaternion=None)
        goal_p = self.demo.position[-1] + np.array([0.0, -0.04, 0.0])
        out = model.generalize((goal_p, self.demo.quaternion[-1]))
        self.assertGreater(out.position[:, 1].max(), 0.25)
        self.assertGreater(np.corrcoef(out.position[:, 1], self.demo.position[:, 1])[0, 1], 0.99)

    def test_scaled_formulation_warns_by_name(self):
        model = _fit(self.demo, reference_quaternion=None, formulation="auto")
        goal_p = self.demo.position[-1] + np.array([0.0, 0.1, 0.0])
        with self.assertWarnsRegex(GeneralizationWarning, "leave the demonstrated envelope"):
            out = model.generalize((goal_p, self.demo.quaternion[-1]))
        self.assertFalse(bool(out.quality.within_envelope))
        self.assertGreater(float(out.quality.path_length_ratio), 2.0)


class ReferenceFrameTest(unittest.TestCase):
    def setUp(self):
        t = np.linspace(0.0, 2.0, 200)
        u = minimum_jerk(t / 2.0)
        axis = np.column_stack([0.1 * np.sin(np.pi * u), np.zeros(len(t)), np.ones(len(t))])
        # Ends at the identity: θ = 0, where the world-frame axis is undefined.
        self.demo = _angle_axis_demo(
            t,
            np.radians(60.0) * (1.0 - u),
            axis / np.linalg.norm(axis, axis=1)[:, None],
            np.column_stack([0.2 * u, np.zeros(len(t)), np.zeros(len(t))]),
        )

    def test_auto_reference_keeps_goals_near_the_identity_well_defined(self):
        model = _fit(self.demo)
        for axis in ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]):
            goal_q = _turned(self.demo.quaternion[-1], 2.0, axis)
            out = _generalize(model, (self.demo.position[-1], goal_q))
            with self.subTest(axis=axis):
                self.assertLess(_max_orientation_error(out.quaternion, self.demo.quaternion), 2.5)

    def test_world_frame_at_the_identity_warns_by_name(self):
        with self.assertWarnsRegex(GeneralizationWarning, "θ at the start or goal"):
            EDMP(reference_quaternion=None).fit(self.demo)

    def test_axis_through_the_antipode_of_its_goal_axis_is_refused(self):
        t = np.linspace(0.0, 2.0, 200)
        u = minimum_jerk(t / 2.0)
        # From 178° away from the goal axis to it along a meridian.
        angle = np.radians(178.0) * (1.0 - u)
        axis = np.column_stack([np.sin(angle), np.zeros(len(t)), np.cos(angle)])
        demo = _angle_axis_demo(t, np.full(len(t), np.pi / 2), axis)
        with self.assertRaisesRegex(ValueError, "antipode of its goal axis"):
            EDMP(reference_quaternion=None).fit(demo)


class FullTurnTest(unittest.TestCase):
    def test_a_full_turn_sent_further_grows_by_the_change(self):
        # Relative to a fixed offset reference a full turn passes θ = π with the axis sweeping
        # around; the default reference keeps the world frame, where the axis stands still.
        t = np.linspace(0.0, 3.0, 600)
        for name, profile in (("minimum jerk", minimum_jerk(t / 3.0)), ("constant speed", t / 3.0)):
            theta = np.radians(10.0 + 361.0 * profile)
            demo = _angle_axis_demo(t, theta, np.tile([0.0, 1.0, 0.0], (len(t), 1)))
            model = _fit(demo)
            goal_q = quat.from_angle_axis(np.array([theta[-1] + np.radians(100.0)]), np.array([[0.0, 1.0, 0.0]]))[0]
            out = _generalize(model, (demo.position[-1], goal_q))
            with self.subTest(profile=name):
                self.assertLess(np.degrees(_rotation_path(out.quaternion)), 361.0 + 100.0 + 2.0)
                demo_peak = np.degrees(quat.angular_distance(demo.quaternion[1:], demo.quaternion[:-1])).max()
                peak = np.degrees(quat.angular_distance(out.quaternion[1:], out.quaternion[:-1])).max()
                # The change adds at most a minimum-jerk profile's peak, 1.875 · 100° / τ.
                self.assertLess(peak, demo_peak + 1.875 * 100.0 / 3.0 * (t[1] - t[0]) * 1.05)
                self.assertLess(np.degrees(quat.angular_distance(out.quaternion[-1], goal_q)), 0.05)


class AtGoalAtTauTest(unittest.TestCase):
    """Every rollout lands on its goal at τ: sparse, long, jittered demos and 0.1×–10× durations."""

    def _check(self, demo, **params):
        model = _fit(demo, **params)
        goals = [demo.goal_pose, (demo.position[-1] + [0.05, -0.03, 0.02], _turned(demo.quaternion[-1], 45.0))]
        for goal in goals:
            for duration in (None, 0.1 * demo.duration, 10.0 * demo.duration):
                out = _generalize(model, goal, duration=duration)
                tau = demo.duration if duration is None else duration
                k = int(np.argmin(np.abs(out.t - tau)))
                with self.subTest(duration=duration):
                    self.assertLess(np.abs(out.position[k] - goal[0]).max(), 1e-4)
                    self.assertLess(np.degrees(quat.angular_distance(out.quaternion[k], goal[1])), 0.05)

    def test_sparse_demonstration(self):
        self._check(reference_demonstration(n_samples=25))

    def test_long_demonstration_with_sign_flips(self):
        t = np.arange(271) * 0.1
        u = minimum_jerk(t / t[-1])
        theta = np.radians(30.0 + 120.0 * u + 20.0 * np.sin(6.0 * np.pi * u))
        axis = sphere.exp_map(
            np.tile([0.0, 0.0, 1.0], (len(t), 1)),
            np.column_stack([0.4 * np.sin(4 * np.pi * u), 0.3 * u, np.zeros(len(t))]),
        )
        q = quat.from_angle_axis(theta, axis)
        q[::7] *= -1.0  # recorded without sign continuity
        position = np.column_stack([0.3 * u, 0.1 * np.sin(3 * np.pi * u), 0.05 * u])
        self._check(PoseTrajectory(t, position, q))

    def test_jittered_samples_half_turn_with_circling_axis(self):
        rng = np.random.default_rng(3)
        steps = np.full(300, 1.0 / 150) * (1.0 + rng.uniform(-0.3, 0.3, 300))
        t = np.concatenate([[0.0], np.cumsum(steps)])
        u = minimum_jerk(t / t[-1])
        circle = np.column_stack([0.5 * np.cos(2 * np.pi * u), 0.5 * np.sin(2 * np.pi * u), np.ones(len(t))])
        axis = circle / np.linalg.norm(circle, axis=1, keepdims=True)
        self._check(
            _angle_axis_demo(t, np.full(len(t), np.pi), axis, np.column_stack([0.2 * u, np.zeros(len(t)), 0.1 * u]))
        )


class EndVelocityTest(unittest.TestCase):
    def setUp(self):
        t = np.linspace(0.0, 1.0, 300)
        # Cut off at 80 % of a minimum-jerk move: it ends fast.
        u = minimum_jerk(0.8 * t) / minimum_jerk(0.8)
        self.demo = _angle_axis_demo(
            t,
            np.radians(40.0 + 60.0 * u),
            np.tile([1.0, 0.0, 0.0], (len(t), 1)),
            np.column_stack([0.3 * u, 0.0 * u, 0.1 * u]),
        )

    def test_a_demo_that_ends_moving_is_reported_and_kept(self):
        with self.assertWarnsRegex(GeneralizationWarning, "still moving.*position by up to"):
            model = EDMP().fit(self.demo)
        out = _generalize(model, settle_time=1.0)
        k = int(np.argmin(np.abs(out.t - 1.0)))
        self.assertLess(np.abs(out.position[k] - self.demo.position[-1]).max(), 1e-4)
        self.assertLess(np.abs(out.position[: k + 1] - self.demo.position).max(), 2e-3)
        speed = np.linalg.norm(np.diff(out.position, axis=0), axis=1)[k] / (out.t[1] - out.t[0])
        demo_speed = np.linalg.norm(self.demo.linear_velocity[-1])
        self.assertAlmostEqual(speed, demo_speed, delta=0.1 * demo_speed)

    def test_noise_at_a_resting_end_is_not_taken_for_motion(self):
        t = np.linspace(0.0, 10.0, 1001)
        u = minimum_jerk(t / 10.0)
        rng = np.random.default_rng(1)
        position = np.column_stack([0.3 * u, 0.1 * np.sin(np.pi * u), 0.05 * u]) + rng.normal(0, 2e-4, (len(t), 3))
        demo = _angle_axis_demo(t, np.radians(40.0 + 60.0 * u), np.tile([1.0, 0.0, 0.0], (len(t), 1)), position)
        with warnings.catch_warnings():
            warnings.simplefilter("error", GeneralizationWarning)
            model = EDMP().fit(demo)
        out = model.generalize(settle_time=5.0)
        k = int(np.argmin(np.abs(out.t - 10.0)))
        self.assertLess(np.abs(out.position[k:] - demo.position[-1]).max(), 1e-6)

    def test_rest_arrives_at_rest(self):
        model = EDMP(end_velocity="rest").fit(self.demo)
        out = model.generalize(settle_time=0.5)
        k = int(np.argmin(np.abs(out.t - 1.0)))
        self.assertLess(np.abs(out.position[k:] - self.demo.position[-1]).max(), 1e-6)


class StepperTest(unittest.TestCase):
    def test_a_goal_moving_across_the_branch_boundary_stays_continuous(self):
        # A goal axis crossing 90° from the demonstrated one flips the nearest-to-demonstration
        # branch (θ → -θ, v → -v); decomposed next to the previous goal the command stays smooth.
        demo = _angle_axis_demo(
            np.linspace(0, 2, 400), np.radians(np.linspace(20, 60, 400)), np.tile([0.0, 0.0, 1.0], (400, 1))
        )
        model = _fit(demo, reference_quaternion=None)
        stepper = model.stepper(0.004)
        goal_at = [
            quat.from_angle_axis(np.radians([60.0]), np.array([[np.sin(a), 0.0, np.cos(a)]]))[0]
            for a in np.radians(np.linspace(89.0, 91.0, 600))
        ]
        state = stepper.initial_state(*demo.start_pose, demo.position[-1], goal_at[0])
        s, previous, largest = 1.0, None, 0.0
        for k in range(600):
            out = stepper.output(state, s, demo.position[-1], goal_at[k])
            if previous is not None:
                largest = max(largest, np.degrees(quat.angular_distance(previous, out.quaternion)))
            previous = out.quaternion
            rate = -stepper.alpha_s / stepper.tau * s
            state = stepper.step(state, s, rate, demo.position[-1], goal_at[k])
            s *= np.exp(rate / s * stepper.dt)
        self.assertLess(largest, 1.0)

    def test_bad_state_and_goal_shapes_are_refused_by_name(self):
        stepper = EDMP().fit(reference_demonstration(200)).stepper(0.01)
        goal = reference_demonstration(200).goal_pose
        state = stepper.initial_state(*reference_demonstration(200).start_pose, *goal)
        with self.assertRaisesRegex(ValueError, "goal_quaternion must have shape"):
            stepper.step(state, 1.0, -2.0, goal[0], goal[1][None])
        with self.assertRaisesRegex(ValueError, "state must have shape"):
            stepper.step(state[:-1], 1.0, -2.0, *goal)
        with self.assertRaisesRegex(ValueError, "phase must be a finite"):
            stepper.step(state, float("nan"), -2.0, *goal)

    @classmethod
    def setUpClass(cls):
        cls.demo = reference_demonstration()
        cls.model = EDMP().fit(cls.demo)

    def _run(self, goal_at, phase_rate_scale=lambda k: 1.0, n=1100, dt=0.002):
        stepper = self.model.stepper(dt)
        state = stepper.initial_state(*self.demo.start_pose, *goal_at(0))
        s = 1.0
        outputs = []
        for k in range(n):
            outputs.append(stepper.output(state, s, *goal_at(k)))
            rate = -stepper.alpha_s / stepper.tau * s * phase_rate_scale(k)
            state = stepper.step(state, s, rate, *goal_at(k))
            s *= np.exp(rate / s * dt)
        return outputs

    def test_equals_generalize_without_coupling(self):
        goal = (self.demo.position[-1] + [0.05, -0.03, 0.02], _turned(self.demo.quaternion[-1], 20.0))
        reference = self.model.generalize(goal, dt=0.002, settle_time=0.2)
        outputs = self._run(lambda k: goal, n=len(reference.t))
        n = len(reference.t)
        position = np.array([o.position for o in outputs[:n]])
        quaternion = np.array([o.quaternion for o in outputs[:n]])
        self.assertLess(np.abs(position - reference.position).max(), 1e-9)
        self.assertLess(quat.angular_distance(quaternion, reference.quaternion).max(), 1e-9)
        # The twist output is the derivative of the pose output.
        velocity = np.array([o.velocity for o in outputs[:n]])
        omega = np.array([o.angular_velocity for o in outputs[:n]])
        np.testing.assert_allclose(velocity[1:-1], reference.linear_velocity[1:-1], atol=2e-3)
        np.testing.assert_allclose(omega[5:-5], reference.angular_velocity[5:-5], atol=5e-3)

    def test_live_goal_and_paused_phase(self):
        first = (self.demo.position[-1], self.demo.quaternion[-1])
        second = (self.demo.position[-1] + [0.0, 0.1, 0.0], _turned(self.demo.quaternion[-1], 15.0))

        def goal_at(k):
            return first if k < 300 else second

        # The phase stands still for 200 steps: the movement waits, then converges on the new goal
        # (exactly at τ only for a goal that stays put: a switch leaves the α_θ = 5 attractor to finish).
        outputs = self._run(goal_at, lambda k: 0.0 if 100 <= k < 300 else 1.0, n=4000)
        position = np.array([o.position for o in outputs])
        self.assertLess(np.abs(position[-1] - second[0]).max(), 1e-6)
        self.assertLess(np.degrees(quat.angular_distance(outputs[-1].quaternion, second[1])), 0.05)
        # Re-targeting keeps the desired orientation continuous (no step at the switch).
        turns = [np.degrees(quat.angular_distance(a.quaternion, b.quaternion)) for a, b in zip(outputs, outputs[1:])]
        self.assertLess(max(turns[290:310]), 3.0 * max(turns[:290]) + 0.05)
        # Stopped phase: the desired pose stands still (the attractor does not drift on).
        self.assertLess(np.abs(position[299] - position[101]).max(), 1e-12)
        self.assertGreater(np.linalg.norm(position[101] - position[0]), 1e-3)


if __name__ == "__main__":
    unittest.main()
