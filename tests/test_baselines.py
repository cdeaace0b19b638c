"""The quaternion-DMP baselines (Ude et al. 2014, Koutras & Doulgeri) behind the EDMP API."""

from __future__ import annotations

import unittest

import numpy as np

from edmps_drake.baselines import KoutrasQuaternionDMP, UdeQuaternionDMP
from edmps_drake.baselines import _so3
from edmps_drake.math import quaternion as quat
from edmps_drake.reference import reference_demonstration, single_axis_rotation
from edmps_drake.trajectory import PoseTrajectory, PoseTrajectoryBatch

MODELS = (UdeQuaternionDMP, KoutrasQuaternionDMP)
SCALES = ("diagonal", "identity")


def _demo():
    if not hasattr(_demo, "cache"):
        _demo.cache = reference_demonstration()
    return _demo.cache


def _goals(n: int, max_angle_deg: float = 40.0, seed: int = 0):
    """Goals around the demonstrated one: positions ±5 cm, orientations up to ``max_angle_deg`` away."""
    demo = _demo()
    rng = np.random.default_rng(seed)
    direction = rng.normal(size=(n, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    rotation = direction * np.radians(max_angle_deg) * rng.uniform(size=(n, 1))
    goal_q = quat.multiply(quat.from_rotation_vector(rotation), demo.quaternion[-1])
    goal_p = demo.position[-1] + rng.uniform(-0.05, 0.05, size=(n, 3))
    return goal_p, goal_q


class TestReproduction(unittest.TestCase):
    def test_reproduces_the_reference_demonstration(self):
        demo = _demo()
        for cls in MODELS:
            for scale in SCALES:
                with self.subTest(model=cls.__name__, forcing_scale=scale):
                    rollout = cls(forcing_scale=scale).fit(demo).generalize()
                    self.assertIsInstance(rollout, PoseTrajectory)
                    self.assertEqual(rollout.n_samples, demo.n_samples)
                    np.testing.assert_allclose(rollout.t, demo.t, atol=1e-12)
                    # Measured: 0.0038 mm and 0.0052° at worst (least squares on 25 RBFs, RK2 at 2 ms).
                    self.assertLess(np.linalg.norm(rollout.position - demo.position, axis=1).max(), 1e-5)
                    rotation_error = quat.angular_distance(rollout.quaternion, demo.quaternion)
                    self.assertLess(np.degrees(rotation_error.max()), 0.02)

    def test_rotations_beyond_pi_are_reproduced(self):
        # The logarithms are taken on the sign-continuous quaternions, not the shortest way round.
        demo = single_axis_rotation(np.radians(300.0))
        for cls in MODELS:
            with self.subTest(model=cls.__name__):
                rollout = cls(forcing_scale="identity").fit(demo).generalize()
                error = quat.angular_distance(rollout.quaternion, demo.quaternion)
                self.assertLess(np.degrees(error.max()), 0.05)

    def test_quaternions_stay_unit_without_renormalization(self):
        goal_p, goal_q = _goals(5, 90.0, seed=3)
        for cls in MODELS:
            batch = cls(forcing_scale="identity").fit(_demo()).generalize_batch(goal_p, goal_q, settle_time=2.0)
            self.assertLess(np.abs(np.linalg.norm(batch.quaternion, axis=-1) - 1.0).max(), 1e-12)


class TestIntegrator(unittest.TestCase):
    def test_the_fixed_step_integrator_is_second_order(self):
        # Explicit midpoint: halving dt divides the error against a fine grid by about 4 (measured 4.1);
        # a first-order (Euler) step would give 2.
        goal_q = quat.multiply(quat.from_angle_axis(1.2, np.array([0.0, 0.6, 0.8])), _demo().quaternion[-1])
        goal = (_demo().position[-1], goal_q)
        for cls in MODELS:
            with self.subTest(model=cls.__name__):
                model = cls(forcing_scale="identity").fit(_demo())
                fine = model.generalize(goal, dt=2.0 / 4000).quaternion
                errors = [
                    quat.angular_distance(model.generalize(goal, dt=2.0 / 4000 * k).quaternion, fine[::k]).max()
                    for k in (40, 20)
                ]
                self.assertGreater(errors[0] / errors[1], 3.5)
                self.assertLess(errors[0] / errors[1], 4.6)


class TestNewGoals(unittest.TestCase):
    def test_new_goals_are_reached_near_tau_and_after_settling(self):
        goal_p, goal_q = _goals(200)
        n_tau = _demo().n_samples - 1
        # Bounds at τ from the measured worst cases over these goals (Ude diagonal 0.90°, identity 0.11°,
        # Koutras 0.0025°); after 1 s of settling every model is within 0.004°.
        at_tau = {
            (UdeQuaternionDMP, "diagonal"): 1.5,
            (UdeQuaternionDMP, "identity"): 0.2,
            (KoutrasQuaternionDMP, "diagonal"): 0.01,
            (KoutrasQuaternionDMP, "identity"): 0.01,
        }
        for cls in MODELS:
            for scale in SCALES:
                with self.subTest(model=cls.__name__, forcing_scale=scale):
                    batch = cls(forcing_scale=scale).fit(_demo()).generalize_batch(goal_p, goal_q, settle_time=1.0)
                    self.assertIsInstance(batch, PoseTrajectoryBatch)
                    error_tau = np.degrees(quat.angular_distance(batch.quaternion[:, n_tau], goal_q))
                    error_end = np.degrees(quat.angular_distance(batch.quaternion[:, -1], goal_q))
                    self.assertLess(error_tau.max(), at_tau[cls, scale])
                    self.assertLess(error_end.max(), 0.01)
                    self.assertLess(error_end.max(), error_tau.max())  # still converging after τ
                    # Positions: the library's point attractor, at the goal at τ.
                    self.assertLess(np.abs(batch.position[:, n_tau] - goal_p).max(), 1e-9)

    def test_koutras_error_at_tau_is_linear_in_the_goal(self):
        # Koutras's error obeys a linear DMP, so with the diagonal scale every new goal leaves
        # the demonstrated residual at τ scaled per component; Ude's form has no such bound.
        goal_p, goal_q = _goals(50, 60.0, seed=1)
        n_tau = _demo().n_samples - 1
        errors = {}
        for cls in MODELS:
            batch = cls().fit(_demo()).generalize_batch(goal_p, goal_q)
            errors[cls] = np.degrees(quat.angular_distance(batch.quaternion[:, n_tau], goal_q)).max()
        self.assertLess(errors[KoutrasQuaternionDMP], 0.01)
        self.assertGreater(errors[UdeQuaternionDMP], 10 * errors[KoutrasQuaternionDMP])

    def test_a_goal_of_either_sign_gives_the_same_motion(self):
        goal_p, goal_q = _goals(4, 60.0, seed=2)
        for cls in MODELS:
            model = cls().fit(_demo())
            plus = model.generalize_batch(goal_p, goal_q).quaternion
            minus = model.generalize_batch(goal_p, -goal_q).quaternion
            self.assertLess(quat.angular_distance(plus, minus).max(), 1e-9)


class TestBatchAndGrid(unittest.TestCase):
    def test_batch_equals_single_calls(self):
        goal_p, goal_q = _goals(3, 50.0, seed=4)
        start_p, start_q = _goals(3, 20.0, seed=5)
        start_q = quat.multiply(start_q, quat.multiply(quat.conjugate(_demo().quaternion[-1]), _demo().quaternion[0]))
        for cls in MODELS:
            model = cls().fit(_demo())
            batch = model.generalize_batch(goal_p, goal_q, start_p, start_q, duration=1.5, settle_time=0.3)
            for b in range(3):
                single = model.generalize(
                    (goal_p[b], goal_q[b]), (start_p[b], start_q[b]), duration=1.5, settle_time=0.3
                )
                np.testing.assert_allclose(single.position, batch.position[b], atol=1e-12)
                np.testing.assert_allclose(single.quaternion, batch[b].quaternion, atol=1e-12)
                self.assertLess(quat.angular_distance(single.quaternion[0], start_q[b]), 1e-12)

    def test_time_grid_follows_the_edmp_rule(self):
        for cls in MODELS:
            model = cls().fit(_demo())
            rollout = model.generalize(duration=1.0, dt=0.003, settle_time=0.1)
            np.testing.assert_allclose(rollout.t, np.arange(len(rollout.t)) * 0.003, atol=1e-12)
            self.assertEqual(len(rollout.t), 334 + 1 + 33)  # first sample at or after τ, then 0.1 s
            default = model.generalize(duration=1.0)
            # dt: the demonstration's period (2/999 s) adjusted to a whole number of periods in τ.
            self.assertAlmostEqual(default.t[1], 1.0 / 500, places=12)
            self.assertAlmostEqual(default.t[-1], 1.0, places=12)


class TestGoalSwitch(unittest.TestCase):
    """Switching the goal to 170° about (1, 1, 0)/√2 away at t = 0.5 s, with the identity forcing scale.

    Measured: Ude's orientation passes the new goal (its error projected on the
    error direction at the switch turns negative by 0.92°), Koutras's never does
    (< 1e-5°): its error obeys the same critically damped linear dynamics after the
    switch. Both converge. With the diagonal scale both swing far past (41–125°),
    because D = diag(2 log(g ⊗ q̄0)) jumps with the goal.
    """

    def _overshoot(self, cls):
        demo = _demo()
        axis = np.array([1.0, 1.0, 0.0]) / np.sqrt(2.0)
        new_goal = quat.multiply(quat.from_angle_axis(np.radians(170.0), axis), demo.quaternion[-1])
        model = cls(forcing_scale="identity").fit(demo)
        t, q = model.orientation_with_goal_switch(demo.quaternion[-1], new_goal, 0.5, settle_time=2.0)
        error = _so3.log2(quat.multiply(q, quat.conjugate(new_goal)))
        after = t >= 0.5
        k = int(np.argmax(after))
        direction = error[k] / np.linalg.norm(error[k])
        self.assertLess(quat.angular_distance(q[-1], new_goal), np.radians(1e-3))  # converges
        # ω is carried over: across the switch it changes by no more than over the next step, where
        # the jumped attractor accelerates it (measured 0.13 and 0.25 rad/s; 0.52 at the switch when
        # Koutras's state keeps the old goal's error rate instead of J_l(e')⁻¹ ω).
        omega = _so3.log2(quat.multiply(q[1:], quat.conjugate(q[:-1]))) / t[1]
        change = np.linalg.norm(np.diff(omega, axis=0), axis=1)
        self.assertLess(change[k - 1], 1.2 * change[k])
        return -np.degrees((error[after] @ direction).min())

    def test_koutras_does_not_pass_the_new_goal_where_ude_does(self):
        self.assertLess(self._overshoot(KoutrasQuaternionDMP), 1e-4)
        self.assertGreater(self._overshoot(UdeQuaternionDMP), 0.5)


class TestSo3(unittest.TestCase):
    def test_left_jacobian_maps_error_rates_to_angular_velocity(self):
        rng = np.random.default_rng(6)
        r, rate, goal = rng.normal(size=3) * 1.2, rng.normal(size=3), quat.from_rotation_vector(rng.normal(size=3))
        h = 1e-6
        q_plus, q_minus = (quat.multiply(_so3.exp2(r + s * h * rate), goal) for s in (1.0, -1.0))
        q = quat.multiply(_so3.exp2(r), goal)
        omega = 2.0 * quat.multiply((q_plus - q_minus) / (2 * h), quat.conjugate(q))[1:]
        np.testing.assert_allclose(_so3.left_jacobian(r) @ rate, omega, atol=1e-7)
        np.testing.assert_allclose(_so3.rate_from_angular_velocity(r, omega), rate, atol=1e-6)


class TestBadInputs(unittest.TestCase):
    def test_bad_parameters_and_inputs_name_the_argument(self):
        demo = _demo()
        cases = [
            (lambda: UdeQuaternionDMP(forcing_scale="full").fit(demo), "forcing_scale"),
            (lambda: KoutrasQuaternionDMP(alpha_q=-1.0).fit(demo), "alpha_q"),
            (lambda: UdeQuaternionDMP(n_basis=1).fit(demo), "n_basis"),
            (lambda: UdeQuaternionDMP().fit(demo.position), "trajectory"),
            (lambda: KoutrasQuaternionDMP().generalize(), "not fitted"),
            # A demonstrated rotation vector with a zero component: the diagonal scale cannot learn it.
            (lambda: UdeQuaternionDMP().fit(single_axis_rotation(np.radians(90.0))), "forcing_scale"),
        ]
        model = KoutrasQuaternionDMP().fit(demo)
        goal_p, goal_q = _goals(2)
        cases += [
            (lambda: model.generalize_batch(goal_p, goal_q * 2.0), "goal_quaternions"),
            (lambda: model.generalize_batch(goal_p[:1], goal_q), "goal_positions"),
            (lambda: model.generalize_batch(goal_p, goal_q, start_position=np.zeros((3, 3))), "start_position"),
            (lambda: model.generalize(duration=1.0, dt=2.0), "dt"),
            (lambda: model.generalize(settle_time=-1.0), "settle_time"),
            (lambda: model.generalize(goal_pose=(np.zeros(3), np.ones(3))), "goal_pose"),
            (lambda: model.orientation_with_goal_switch(goal_q[0], goal_q[1], -0.1), "switch_time"),
        ]
        for call, name in cases:
            with self.subTest(name=name):
                with self.assertRaisesRegex(ValueError, name):
                    call()

    def test_failed_refit_keeps_the_fitted_model(self):
        model = UdeQuaternionDMP().fit(_demo())
        before = model.generalize().quaternion
        model.forcing_scale = "diagonal"
        with self.assertRaises(ValueError):
            model.fit(single_axis_rotation(np.radians(90.0)))
        np.testing.assert_array_equal(model.generalize().quaternion, before)


class TestGlobalScaling(unittest.TestCase):
    """Koutras & Doulgeri's frame-independent scaling (RO-MAN 2020): D = (|d|/|d_demo|) R_min(d_demo -> d)."""

    @staticmethod
    def _rotated(demo: PoseTrajectory, r: np.ndarray) -> PoseTrajectory:
        """The demonstration written in a world frame turned by the unit quaternion r (q -> r ⊗ q, p -> R p)."""
        matrix = quat.to_rotation_matrix(r)
        return PoseTrajectory(demo.t, demo.position @ matrix.T, quat.multiply(r, demo.quaternion))

    def test_rotating_demonstration_and_goal_rotates_the_result(self):
        demo = _demo()
        goal_p, goal_q = _goals(6, 50.0, seed=3)
        r = quat.from_rotation_vector(np.array([0.4, -1.1, 0.7]))
        rotated = self._rotated(demo, r)
        errors = {}
        for scale in ("global", "diagonal"):
            base = KoutrasQuaternionDMP(forcing_scale=scale, start_at_rest=True).fit(demo)
            turned = KoutrasQuaternionDMP(forcing_scale=scale, start_at_rest=True).fit(rotated)
            q = base.generalize_batch(goal_p, goal_q).quaternion
            q_turned = turned.generalize_batch(
                goal_p @ quat.to_rotation_matrix(r).T, quat.multiply(r, goal_q)
            ).quaternion
            errors[scale] = float(np.degrees(quat.angular_distance(quat.multiply(r, q), q_turned)).max())
        self.assertLess(errors["global"], 1e-6)
        # The per-component scale depends on the frame: the same test moves its paths by degrees.
        self.assertGreater(errors["diagonal"], 0.1)

    def test_a_rotated_and_scaled_start_to_goal_rotation_rotates_and_scales_the_error(self):
        # Known answer: a goal whose start-to-goal rotation vector is d = c R d_demo (R about an axis
        # orthogonal to d_demo, so R is the rotation of least angle) gets D = c R, and Koutras's error
        # e = 2 log(q ⊗ ḡ) obeys a linear system started at rest at e0 = -d = D e0_demo: e(t) = c R e_demo(t).
        from scipy.spatial.transform import Rotation

        demo = _demo()
        model = KoutrasQuaternionDMP(forcing_scale="global", start_at_rest=True).fit(demo)
        start, goal = demo.quaternion[0], demo.quaternion[-1]
        d_demo = Rotation.from_quat(np.roll(quat.multiply(goal, quat.conjugate(start)), -1)).as_rotvec()
        axis = np.cross(d_demo, [0.0, 0.0, 1.0])
        R = Rotation.from_rotvec(np.radians(35.0) * axis / np.linalg.norm(axis)).as_matrix()
        c = 0.7
        d_new = c * R @ d_demo
        new_goal = quat.multiply(np.roll(Rotation.from_rotvec(d_new).as_quat(), 1), start)
        reproduction = model.generalize().quaternion
        generalized = model.generalize((demo.position[-1], new_goal)).quaternion

        def error(q, g):
            relative = quat.multiply(q, quat.conjugate(g))
            return Rotation.from_quat(np.roll(relative, -1, axis=-1)).as_rotvec()

        np.testing.assert_allclose(error(generalized, new_goal), error(reproduction, goal) @ (c * R).T, atol=1e-9)

    def test_a_single_axis_demonstration_is_learned_where_the_diagonal_scale_refuses(self):
        demo = single_axis_rotation(np.radians(90.0))
        with self.assertRaisesRegex(ValueError, "forcing_scale='global'"):
            KoutrasQuaternionDMP(forcing_scale="diagonal").fit(demo)
        model = KoutrasQuaternionDMP(forcing_scale="global").fit(demo)
        out = model.generalize()
        self.assertLess(np.degrees(quat.angular_distance(out.quaternion, demo.quaternion)).max(), 0.5)
        with self.assertRaisesRegex(ValueError, "forcing_scale"):
            KoutrasQuaternionDMP(forcing_scale="global").fit(single_axis_rotation(np.radians(0.01)))


if __name__ == "__main__":
    unittest.main()
