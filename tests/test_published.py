"""EDMP as published (edmps_drake.baselines.published): the paper's Eq. 8-17 as written, no terminal projection."""

from __future__ import annotations

import math
import unittest
import warnings

import numpy as np
from scipy.integrate import solve_ivp

from edmps_drake import metrics
from edmps_drake.baselines.published import PublishedCartesianSystem, PublishedEDMP
from edmps_drake.dmp import EDMP, DMPParameters
from edmps_drake.dmp.quality import GeneralizationWarning
from edmps_drake.math import quaternion as quat
from edmps_drake.reference import reference_demonstration
from edmps_drake.trajectory import PoseTrajectory

#: A coarser grid than the demonstration's 2 ms: Eq. 9 is stepped in Python, 1000 steps take a second or two.
DT = 0.01


def _demo() -> PoseTrajectory:
    if not hasattr(_demo, "cache"):
        _demo.cache = reference_demonstration()
    return _demo.cache


def _model() -> PublishedEDMP:
    if not hasattr(_model, "cache"):
        _model.cache = PublishedEDMP().fit(_demo())
    return _model.cache


class LwrWeightsTest(unittest.TestCase):
    def test_weights_and_forcing_match_a_hand_computation_of_eq_15_16(self):
        # A quadratic demonstration, whose derivatives the finite differences get exactly:
        # y = 0.1 + 0.3 t², τ = 1 s, so ẏ = 0.6 t, ÿ = 0.6 and Eq. 8 solved for f is known in closed form.
        t = np.linspace(0.0, 1.0, 11)
        y = 0.1 + 0.3 * t**2
        alpha, beta, alpha_s, n = 25.0, 25.0 / 4.0, 4.0, 3
        system = PublishedCartesianSystem(DMPParameters(n_basis=n, alpha=alpha, alpha_s=alpha_s)).fit(t, y[:, None])

        goal, start = 0.4, 0.1
        f = [(0.6 - alpha * (beta * (goal - (0.1 + 0.3 * tk**2)) - 0.6 * tk)) / (goal - start) for tk in t]
        s = [math.exp(-alpha_s * tk) for tk in t]
        c = [math.exp(-alpha_s * i / (n - 1)) for i in range(n)]  # centres evenly spaced in time
        h = [1.0 / (c[i + 1] - c[i]) ** 2 for i in range(n - 1)]
        h.append(h[-1])  # h_N = h_{N-1}
        psi = [[math.exp(-h[i] * (sk - c[i]) ** 2) for i in range(n)] for sk in s]
        # LWR: each basis its own weighted least squares of f on the regressor s.
        w = [
            sum(psi[k][i] * s[k] * f[k] for k in range(len(t))) / sum(psi[k][i] * s[k] ** 2 for k in range(len(t)))
            for i in range(n)
        ]
        np.testing.assert_allclose(system.weights_[:, 0], w, rtol=1e-10)

        # Eq. 15 at one time: Σ ω_i ψ_i / Σ ψ_i · s.
        tq = 0.37
        sq = math.exp(-alpha_s * tq)
        psi_q = [math.exp(-h[i] * (sq - c[i]) ** 2) for i in range(n)]
        expected = sum(wi * p for wi, p in zip(w, psi_q)) / sum(psi_q) * sq
        self.assertAlmostEqual(float(system.forcing(np.array([tq]), 1.0)[0, 0]), expected, places=10)

    def test_rollout_integrates_eq_8(self):
        # Oracle: Eq. 8 with the fitted forcing integrated by an adaptive Runge-Kutta to 1e-11.
        model = _model()
        system = model.position_
        tau, dt = model.tau_, 0.001
        y0, goal = system.y0_ + 0.02, system.goal_ + np.array([0.05, -0.03, 0.04])
        n = int(round(tau / dt)) + 1
        rolled = system.rollout(y0[None], goal[None], tau, dt, n)[0]
        alpha, beta = system.params.alpha, system.params.alpha / 4.0

        def eq8(time, state):
            y, z = state[:3], state[3:]
            f = system.forcing(np.array([time]), tau)[0]
            return np.concatenate([z / tau, (alpha * (beta * (goal - y) - z) + (goal - y0) * f) / tau])

        exact = (
            solve_ivp(
                eq8,
                (0.0, tau),
                np.concatenate([y0, np.zeros(3)]),
                t_eval=np.arange(n) * dt,
                rtol=1e-11,
                atol=1e-13,
                method="DOP853",
            )
            .y[:3]
            .T
        )
        # The forcing held at mid-step over 1 ms: second order, tens of nanometres here.
        self.assertLess(np.abs(rolled - exact).max(), 1e-6)


class ReproductionTest(unittest.TestCase):
    def test_reproduces_the_demonstration_within_the_lwr_fit(self):
        demo = _demo()
        out = _model().generalize(dt=DT)
        t = out.t
        position = np.column_stack([np.interp(t, demo.t, demo.position[:, j]) for j in range(3)])
        # LWR with 25 RBFs: 2.6 mm RMS and 3.8 mm at worst on this 45 cm reach (least squares: 0.005 mm).
        self.assertLess(np.abs(out.position - position).max(), 6e-3)
        near = np.array([demo.quaternion[np.argmin(np.abs(demo.t - tk))] for tk in t])
        self.assertLess(np.degrees(quat.angular_distance(out.quaternion, near)).max(), 2.0)

    def test_end_errors_are_not_zero_and_of_the_papers_order(self):
        # Without the terminal projection the end state is what Eq. 8-9 leave at τ. The paper's Table 2-3:
        # APE 0.75-1.9 mm per axis, AAE 0.12-0.21°; a factor ten either side is "of the same order".
        # On the demonstration's own 2 ms grid: Eq. 9 is stepped to first order, and on coarser grids the
        # axis happens to pass nearer its goal at τ (AAE 0.17° at 2 ms, 0.002° at 10 ms on this demonstration).
        demo = _demo()
        out = _model().generalize()
        scored = metrics.evaluate(demo, out, goal_pose=demo.goal_pose)
        self.assertTrue(np.all(scored.ape[:3] > 7.5e-5), scored.ape)
        self.assertTrue(np.all(scored.ape[:3] < 1.9e-2), scored.ape)
        self.assertGreater(np.degrees(scored.aae), 0.012)
        self.assertLess(np.degrees(scored.aae), 2.1)
        # The library's EDMP, fitted on the same demonstration, ends on the goal.
        library = EDMP(reference_quaternion=None).fit(demo).generalize(dt=DT)
        self.assertLess(np.abs(library.position[-1] - demo.position[-1]).max(), 1e-9)

    def test_the_end_error_is_dynamics_not_a_fixed_offset(self):
        # After τ the s-gated forcing dies out and the spring-damper settles on the goal.
        demo = _demo()
        model = _model()
        at_tau = np.abs(model.generalize(dt=DT).position[-1] - demo.position[-1]).max()
        settled = np.abs(
            model.generalize(dt=DT, settle_time=2.0 * demo.duration).position[-1] - demo.position[-1]
        ).max()
        self.assertLess(settled, 0.02 * at_tau)


class GeneralizationTest(unittest.TestCase):
    def test_eq_8_scales_each_coordinate_by_its_own_change(self):
        # Eq. 8's forcing (g - y0) f: a goal that multiplies every coordinate's change by c multiplies the
        # path's distance to the goal by c at every instant (the scale-free library EDMP does not).
        model = _model()
        start, goal = model.position_.y0_, model.position_.goal_
        c = np.array([1.3, 0.6, 2.0])
        base = model.generalize(dt=DT).position
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", GeneralizationWarning)
            scaled = model.generalize((start + c * (goal - start), model.goal_quaternion_), dt=DT).position
        np.testing.assert_allclose(scaled - (start + c * (goal - start)), c * (base - goal), atol=1e-12)

    def test_batch_equals_single_calls(self):
        model = _model()
        rng = np.random.default_rng(0)
        goal_p = model.position_.goal_ + rng.uniform(-0.05, 0.05, size=(3, 3))
        goal_q = quat.multiply(quat.from_rotation_vector(rng.normal(scale=0.2, size=(3, 3))), model.goal_quaternion_)
        batch = model.generalize_batch(goal_p, goal_q, dt=DT)
        for b in range(3):
            single = model.generalize((goal_p[b], goal_q[b]), dt=DT)
            np.testing.assert_allclose(batch.position[b], single.position, atol=1e-12)
            np.testing.assert_allclose(batch.quaternion[b], single.quaternion, atol=1e-12)

    def test_a_stretching_goal_warns_by_name(self):
        model = _model()
        start, goal = model.position_.y0_, model.position_.goal_
        far = goal.copy()
        far[2] = start[2] + 8.0 * (goal[2] - start[2])
        with self.assertWarnsRegex(GeneralizationWarning, "z by up to 8x"):
            model.generalize((far, model.goal_quaternion_), dt=DT)

    def test_a_goal_axis_far_from_the_demonstrated_one_keeps_its_angle(self):
        # θ ∈ [0, π] for every orientation (Eq. 6): a goal q_ref ⊗ [cos θ_g/2, sin θ_g/2 v] with v opposite the
        # demonstrated goal axis keeps θ_g, so Eq. 8 moves θ as demonstrated; on the branch nearest the
        # demonstration it would be 2π - θ_g, a change of θ many times the demonstrated one.
        model = _model()
        theta_g = model.angle_.goal_[0]
        goal_q = quat.from_angle_axis(np.array([theta_g]), -model.axis_.goal_[None])[0]
        with warnings.catch_warnings():
            warnings.simplefilter("error", GeneralizationWarning)
            far = model.generalize((model.position_.goal_, goal_q), dt=DT)
        theta, _ = quat.to_angle_axis(far.quaternion)
        np.testing.assert_allclose(theta, quat.to_angle_axis(model.generalize(dt=DT).quaternion)[0], atol=1e-9)

    def test_a_demonstrated_angle_near_pi_is_refused(self):
        from edmps_drake.reference import single_axis_rotation

        with self.assertRaisesRegex(ValueError, "clear of 0 and 180°"):
            PublishedEDMP().fit(single_axis_rotation(np.radians(200.0)))

    def test_bad_inputs_name_the_argument(self):
        demo = _demo()
        still = PoseTrajectory(demo.t, demo.position * np.array([1.0, 0.0, 1.0]), demo.quaternion)
        cases = [
            (lambda: PublishedEDMP().fit(still), "position: coordinate\\(s\\) \\[1\\]"),
            (lambda: PublishedEDMP(alpha_p=-1.0).fit(demo), "alpha_p"),
            (lambda: PublishedEDMP(n_basis=1).fit(demo), "n_basis"),
            (lambda: PublishedEDMP().generalize(), "not fitted"),
            (lambda: _model().generalize(dt=2.0 * demo.duration), "dt"),
        ]
        for call, pattern in cases:
            with self.subTest(pattern=pattern), self.assertRaisesRegex(ValueError, pattern):
                call()


if __name__ == "__main__":
    unittest.main()
