"""The step-wise interface's float kernels against the numpy forms they replace, at a slowed phase (κ = 0.5),
and its boundary checks (the hot path trusts what passed them)."""

import unittest

import numpy as np

from edmps_drake.dmp import EDMP
from edmps_drake.dmp._attractor_step import Attractor
from edmps_drake.dmp.basis import normalized_features
from edmps_drake.dmp.canonical import gate
from edmps_drake.dmp.spring_damper import SpringDamper
from edmps_drake.dmp.transformation import DiscreteStep
from edmps_drake.math import quaternion as quat
from edmps_drake.reference import reference_demonstration


def _goal(demo):
    turn = quat.from_rotation_vector(np.array([np.radians(20.0), 0.0, 0.0]))
    return demo.position[-1] + [0.05, -0.03, 0.02], quat.multiply(turn, demo.quaternion[-1])


def _run(stepper, demo, goal, kappa, n):
    """Outputs (with real-time rates) of n ticks at constant speed κ from the demonstrated start."""
    state = stepper.initial_state(*demo.start_pose, *goal)
    s, outputs = 1.0, []
    for _ in range(n):
        rate = -kappa * stepper.alpha_s / stepper.tau * s
        outputs.append(stepper.output(state, s, *goal, phase_rate=rate))
        state = stepper.step(state, s, rate, *goal)
        s *= np.exp(rate / s * stepper.dt)
    return outputs


class HalfSpeedTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.demo = reference_demonstration()
        cls.model = EDMP().fit(cls.demo)
        cls.goal = _goal(cls.demo)

    def test_half_speed_follows_generalize_on_the_half_step_grid(self):
        # At constant κ the primitive runs on movement time κ·t: tick k is generalize's sample k on the grid
        # κ·dt, with rates κ times its own. Not to rounding: the stepper keeps the forcing weights its own
        # grid (dt) was corrected for, which leave ~1e-7 m / 6e-6 rad on the finer grid; a κ missing from
        # the spring-damper or the rates would be off by millimetres.
        dt, kappa = 0.004, 0.5
        reference = self.model.generalize(self.goal, dt=kappa * dt, settle_time=0.2)
        n = len(reference.t)
        outputs = _run(self.model.stepper(dt), self.demo, self.goal, kappa, n)
        position = np.array([o.position for o in outputs])
        self.assertLess(np.abs(position - reference.position).max(), 1e-6)
        quaternion = np.array([o.quaternion for o in outputs])
        self.assertLess(quat.angular_distance(quaternion, reference.quaternion).max(), 2e-5)
        velocity = np.array([o.velocity for o in outputs])
        np.testing.assert_allclose(velocity[1:-1], kappa * reference.linear_velocity[1:-1], atol=2e-3)

    def test_half_speed_position_equals_the_numpy_recurrence(self):
        # Oracle: the transformation system's own DiscreteStep (SpringDamper's matrix exponential over κ·dt,
        # the batched normalized features) stepped in numpy, as the stepper did before its float kernels.
        dt, kappa, n = 0.004, 0.5, 800
        stepper = self.model.stepper(dt)
        outputs = _run(stepper, self.demo, self.goal, kappa, n)
        system = self.model.position_.discrete_step(stepper.tau, dt)
        y0, goal = self.demo.position[0], np.asarray(self.goal[0])
        y, yd, s = y0.copy(), system.start_velocity(y0, goal), 1.0
        centres, widths = self.model.position_.centres_, self.model.position_.widths_
        worst = 0.0
        for k in range(n):
            worst = max(worst, np.abs(outputs[k].position - y).max())
            rate = -kappa * stepper.alpha_s / stepper.tau * s
            s_mid = s * np.exp(rate / s * 0.5 * dt)
            features = gate(np.array(s_mid), stepper.alpha_s) * normalized_features(np.array(s_mid), centres, widths)
            t_mid = -stepper.tau * np.log(s_mid) / stepper.alpha_s
            y, yd = system.advance(y, yd, system.input(features, t_mid, y0, goal), goal, kappa)
            s *= np.exp(rate / s * dt)
        self.assertLess(worst, 1e-12)

    def test_per_speed_matrices_equal_the_matrix_exponential(self):
        # Critically damped (β = α/4, the default), underdamped and overdamped spring-dampers.
        tau, dt = 2.0, 0.002
        for alpha, beta in [(25.0, 6.25), (25.0, 12.0), (25.0, 2.0), (5.0, 1.25)]:
            Ad, Bd = SpringDamper(alpha, beta, tau, dt).discrete_matrices
            step = DiscreteStep(
                Ad, Bd, np.zeros((3, 1)), np.zeros((3, 1)), alpha, alpha * beta, tau, dt, np.array([True]), np.zeros(1)
            )
            for kappa in (0.5, 0.137, 1.0, 2.0):
                expected_A, expected_B = SpringDamper(alpha, beta, tau, kappa * dt).discrete_matrices
                np.testing.assert_allclose(
                    Attractor(step).matrices(kappa),
                    np.concatenate([expected_A.ravel(), expected_B]),
                    rtol=1e-12,
                    atol=1e-15,
                    err_msg=f"alpha={alpha}, beta={beta}, kappa={kappa}",
                )


class BoundaryTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.demo = reference_demonstration(200)
        cls.stepper = EDMP().fit(cls.demo).stepper(0.01)
        cls.goal = cls.demo.goal_pose
        cls.state = cls.stepper.initial_state(*cls.demo.start_pose, *cls.goal)

    def test_a_goal_that_was_accepted_once_is_still_checked_when_it_changes(self):
        self.stepper.step(self.state, 1.0, -2.0, *self.goal)
        with self.assertRaisesRegex(ValueError, "goal_position contains NaN"):
            self.stepper.step(self.state, 1.0, -2.0, self.goal[0] + [np.nan, 0.0, 0.0], self.goal[1])
        with self.assertRaisesRegex(ValueError, "goal_quaternion must hold unit quaternions"):
            self.stepper.output(self.state, 1.0, self.goal[0], 2.0 * self.goal[1])
        with self.assertRaisesRegex(ValueError, "phase must be a finite"):
            self.stepper.output(self.state, -0.5, *self.goal)

    def test_a_near_unit_goal_quaternion_is_normalized_like_generalize_does(self):
        state = self.stepper.step(self.state, 1.0, -2.0, *self.goal)
        nearly = self.stepper.step(self.state, 1.0, -2.0, self.goal[0], self.goal[1] * (1.0 + 5e-4))
        np.testing.assert_allclose(nearly, state, atol=1e-12)

    def test_shared_goal_geometry_cannot_be_changed_by_a_caller(self):
        geometry = self.stepper.goal(*self.goal)
        self.assertIs(self.stepper.goal(*self.goal), geometry)
        with self.assertRaises(ValueError):
            geometry.position[0] = 1.0


if __name__ == "__main__":
    unittest.main()
