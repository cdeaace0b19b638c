"""Canonical system, spring-damper discretization and the point-attractor transformation system."""

import unittest

import numpy as np
from scipy.integrate import solve_ivp

from edmps_drake.dmp import DMPParameters, TransformationSystem
from edmps_drake.dmp.canonical import gate, phase
from edmps_drake.dmp.spring_damper import SpringDamper
from edmps_drake.reference import minimum_jerk, reference_demonstration


class CanonicalTest(unittest.TestCase):
    def test_phase_solves_the_canonical_equation(self):
        t = np.linspace(0, 2, 201)
        s = phase(t, 2.0, 4.0)
        self.assertEqual(s[0], 1.0)
        np.testing.assert_allclose(2.0 * np.gradient(s, t)[1:-1], -4.0 * s[1:-1], rtol=2e-3)

    def test_gate_is_one_at_start_and_zero_from_tau_on(self):
        t = np.linspace(0, 3, 301)
        g = gate(phase(t, 2.0, 4.0), 4.0)
        self.assertAlmostEqual(g[0], 1.0)
        self.assertTrue(np.all(g[t >= 2.0 - 1e-12] <= 1e-12))
        self.assertTrue(np.all(g[t < 1.99] > 0))
        self.assertTrue(np.all(np.diff(g) <= 0))


class SpringDamperTest(unittest.TestCase):
    def test_recurrence_matches_continuous_solution(self):
        system = SpringDamper(alpha=25.0, beta=6.25, tau=2.0, dt=0.002)
        n = 1000
        t = np.arange(n) * system.dt
        u = np.sin(3 * (t + 0.5 * system.dt))  # held at the midpoint of each step
        x = np.array([0.3, -0.1])
        A, B = system.continuous_matrices
        free = system.free_response(n)
        z, zd = system.forced_response(u[:, None])
        predicted = free[:, 0, :] @ x + z[:, 0]
        exact = solve_ivp(
            lambda tt, xx: A @ xx + B * np.sin(3 * tt), (0, t[-1]), x, t_eval=t, rtol=1e-11, atol=1e-13
        ).y[0]
        self.assertLess(np.abs(predicted - exact).max(), 1e-6)

    def test_step_equals_filtered_response(self):
        system = SpringDamper(alpha=5.0, beta=1.25, tau=1.5, dt=0.01)
        u = np.random.default_rng(0).normal(size=(300, 2))
        z, zd = system.forced_response(u)
        state = np.zeros((2, 2))
        for k in range(300):
            np.testing.assert_allclose(state[:, 0], z[k], atol=1e-9)
            np.testing.assert_allclose(state[:, 1], zd[k], atol=1e-9)
            state = system.step(state, u[k])


class TransformationSystemTest(unittest.TestCase):
    def setUp(self):
        self.demo = reference_demonstration()
        self.dt = float(self.demo.t[1])

    def test_reproduces_demonstration(self):
        ts = TransformationSystem(DMPParameters(alpha=25.0)).fit(self.demo.t, self.demo.position)
        y, yd = ts.rollout(self.demo.position[:1], self.demo.position[-1:], 2.0, self.dt, 1000, with_velocity=True)
        self.assertLess(np.abs(y[0] - self.demo.position).max(), 2e-5)
        np.testing.assert_allclose(yd[0], self.demo.linear_velocity, atol=1e-3)

    def test_lwr_is_available_and_less_accurate(self):
        ls = TransformationSystem(DMPParameters(weight_method="least_squares")).fit(self.demo.t, self.demo.position)
        lwr = TransformationSystem(DMPParameters(weight_method="lwr")).fit(self.demo.t, self.demo.position)
        args = (self.demo.position[:1], self.demo.position[-1:], 2.0, self.dt, 1000)
        err_ls = np.abs(ls.rollout(*args)[0][0] - self.demo.position).max()
        err_lwr = np.abs(lwr.rollout(*args)[0][0] - self.demo.position).max()
        self.assertLess(err_lwr, 0.01)  # still a faithful fit at 1 cm
        self.assertLess(err_ls, err_lwr)

    def test_batch_of_goals_converges_without_overshoot_after_tau(self):
        ts = TransformationSystem().fit(self.demo.t, self.demo.position)
        goals = self.demo.position[-1] + np.random.default_rng(1).uniform(-0.1, 0.1, (20, 3))
        y, _ = ts.rollout(np.tile(self.demo.position[0], (20, 1)), goals, 2.0, self.dt, 1500)
        self.assertLess(np.abs(y[:, 999:] - goals[:, None]).max(), 5e-5)

    def test_scale_free_chosen_for_tiny_displacement_and_keeps_shape_bounded(self):
        t = np.linspace(0, 1, 500)
        bump = 0.05 * np.sin(np.pi * t) ** 2
        y = np.column_stack([0.3 * minimum_jerk(t), bump + 1e-4 * minimum_jerk(t)])
        auto = TransformationSystem(DMPParameters(formulation="auto")).fit(t, y)
        self.assertEqual(list(auto.scale_free_), [False, True])
        scaled = TransformationSystem(DMPParameters(formulation="scaled")).fit(t, y)
        y0, goal = y[:1], y[-1:] + np.array([[0.0, 0.1]])
        out_auto = auto.rollout(y0, goal, 1.0, t[1], 500)[0][0]
        out_scaled = scaled.rollout(y0, goal, 1.0, t[1], 500)[0][0]
        # Classic scaling multiplies the 5 cm bump by 0.1 / 1e-4 = 1000; scale-free keeps it.
        self.assertGreater(np.abs(out_scaled[:, 1]).max(), 10.0)
        self.assertLess(np.abs(out_auto[:, 1]).max(), 0.2)
        self.assertAlmostEqual(out_auto[-1, 1], goal[0, 1], delta=1e-4)
        reproduction = auto.rollout(y[:1], y[-1:], 1.0, t[1], 500)[0][0]
        # The gate removes the forcing at τ, where the bump still decelerates: ~1e-4 is left there.
        self.assertLess(np.abs(reproduction - y).max(), 2e-4)

    def test_bad_parameters_raise(self):
        with self.assertRaisesRegex(ValueError, "formulation"):
            TransformationSystem(DMPParameters(formulation="other")).fit(self.demo.t, self.demo.position)
        with self.assertRaisesRegex(ValueError, "n_basis"):
            TransformationSystem(DMPParameters(n_basis=1)).fit(self.demo.t, self.demo.position)

    def test_bad_samples_and_parameters_are_rejected_by_name(self):
        t, y = self.demo.t, self.demo.position
        cases = [
            ((t, y[:, 0]), {}, "y must have 2 dimension"),
            ((t[:-1], y), {}, "one row per sample time"),
            ((t[::-1], y), {}, "t must be strictly increasing"),
            ((t[:2], y[:2]), {}, "at least 3 samples"),
            ((t, y), {"beta": 0.0}, "beta must be a positive"),
            ((t, y), {"alpha": float("nan")}, "alpha must be a positive"),
            ((t, y), {"ridge": -1.0}, "ridge must be a non-negative"),
        ]
        for args, params, message in cases:
            with self.subTest(message=message), self.assertRaisesRegex(ValueError, message):
                TransformationSystem(DMPParameters(**params)).fit(*args)

    def test_scaled_formulation_refuses_a_dimension_that_does_not_move(self):
        y = self.demo.position.copy()
        y[:, 2] = 0.3 + 0.01 * np.sin(np.pi * self.demo.t / self.demo.t[-1])  # ends where it starts
        with self.assertRaisesRegex(ValueError, r"dimension\(s\) \[2\].*formulation='scale_free'"):
            TransformationSystem(DMPParameters(formulation="scaled")).fit(self.demo.t, y)
        auto = TransformationSystem(DMPParameters(formulation="auto")).fit(self.demo.t, y)
        out, _ = auto.rollout(y[:1], y[-1:], 2.0, 0.002, 1001)
        self.assertTrue(np.all(np.isfinite(out)))


if __name__ == "__main__":
    unittest.main()
