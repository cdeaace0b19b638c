"""Tests for edmps_drake.learning.stiffness."""

from __future__ import annotations

import unittest

import numpy as np

from edmps_drake.learning import (
    GaussianMixtureRegression,
    StiffnessSchedule,
    stiffness_schedule_from_covariance,
    stiffness_schedule_from_gmr,
)


def diagonal_covariance(variances: np.ndarray) -> np.ndarray:
    """(M, 6) variances -> (M, 6, 6) diagonal covariances."""
    m = variances.shape[0]
    cov = np.zeros((m, 6, 6))
    cov[:, np.arange(6), np.arange(6)] = variances
    return cov


def _release(k: float, d: float, m: float) -> tuple[float, float]:
    """(overshoot past rest as a fraction of the release offset, offset left after 3 undamped periods)
    of m ẍ + d ẋ + k x = 0 released at rest from x = 1, integrated by scipy to 1e-10."""
    from scipy.integrate import solve_ivp

    period = 2.0 * np.pi * np.sqrt(m / k)
    solution = solve_ivp(
        lambda t, y: [y[1], -(d * y[1] + k * y[0]) / m],
        (0.0, 3.0 * period),
        [1.0, 0.0],
        rtol=1e-10,
        atol=1e-12,
        dense_output=True,
    )
    x = solution.sol(np.linspace(0.0, 3.0 * period, 20001))[0]
    return float(max(0.0, -x.min())), float(abs(x[-1]))


class TestStiffnessMapping(unittest.TestCase):
    def setUp(self):
        rng = np.random.default_rng(0)
        self.phase = np.linspace(1.0, 0.0, 50)
        self.var = np.exp(rng.uniform(np.log(1e-6), np.log(1e-3), size=(50, 6)))
        self.sched = stiffness_schedule_from_covariance(self.phase, diagonal_covariance(self.var))

    def test_shapes(self):
        self.assertEqual(self.sched.phase.shape, (50,))
        for name in (
            "translational_stiffness",
            "rotational_stiffness",
            "translational_damping",
            "rotational_damping",
        ):
            self.assertEqual(getattr(self.sched, name).shape, (50, 3), name)
        self.assertEqual(self.sched.stiffness.shape, (50, 6))

    def test_endpoints_hit_k_min_and_k_max(self):
        kt, kr = self.sched.translational_stiffness, self.sched.rotational_stiffness
        self.assertAlmostEqual(kt.min(), 200.0, places=9)
        self.assertAlmostEqual(kt.max(), 1000.0, places=9)
        self.assertAlmostEqual(kr.min(), 10.0, places=9)
        self.assertAlmostEqual(kr.max(), 50.0, places=9)
        # Smallest variance of the block -> k_max, largest -> k_min.
        vt = self.var[:, :3]
        self.assertAlmostEqual(kt.flat[np.argmin(vt)], 1000.0, places=9)
        self.assertAlmostEqual(kt.flat[np.argmax(vt)], 200.0, places=9)

    def test_monotone_non_increasing_in_variance(self):
        for var, k in (
            (self.var[:, :3], self.sched.translational_stiffness),
            (self.var[:, 3:], self.sched.rotational_stiffness),
        ):
            order = np.argsort(var, axis=None)
            self.assertTrue(np.all(np.diff(k.flat[order]) <= 1e-12))

    def test_linear_in_precision(self):
        precision = 1.0 / self.var[:, :3]
        frac = (precision - precision.min()) / (precision.max() - precision.min())
        np.testing.assert_allclose(self.sched.translational_stiffness, 200.0 + 800.0 * frac, rtol=1e-12)

    def test_critical_damping_with_default_mass_and_inertia(self):
        # Behaviour, not the formula: a 2 kg mass (0.1 kg·m² inertia) on the scheduled spring and damper,
        # released from 1 cm, comes back without crossing (critical damping) and is not sluggish either.
        for k, d, m in (
            (self.sched.translational_stiffness, self.sched.translational_damping, 2.0),
            (self.sched.rotational_stiffness, self.sched.rotational_damping, 0.1),
        ):
            for k_i, d_i in zip(k.flat[::37], d.flat[::37]):
                overshoot, settled = _release(k_i, d_i, m)
                # ζ = 0.95 would overshoot by 7e-5; ζ = 1.05 would still be 2e-6 off after three periods,
                # where the critical (1 + ωt) e^(-ωt) has 1.2e-7 left.
                self.assertLess(overshoot, 1e-6)
                self.assertLess(settled, 1e-6)

    def test_custom_ranges_mass_and_damping_ratio(self):
        sched = stiffness_schedule_from_covariance(
            self.phase,
            diagonal_covariance(self.var),
            translational_stiffness_range=(100.0, 300.0),
            rotational_stiffness_range=(1.0, 2.0),
            translational_mass=3.0,
            rotational_inertia=0.5,
            damping_ratio=0.7,
        )
        self.assertAlmostEqual(sched.translational_stiffness.max(), 300.0)
        self.assertAlmostEqual(sched.rotational_stiffness.min(), 1.0)
        # ζ = 0.7: the classical overshoot of a released mass, exp(-π ζ / √(1 - ζ²)) = 4.6 %.
        expected = np.exp(-np.pi * 0.7 / np.sqrt(1.0 - 0.49))
        for k, d, m in (
            (sched.translational_stiffness, sched.translational_damping, 3.0),
            (sched.rotational_stiffness, sched.rotational_damping, 0.5),
        ):
            overshoot, _ = _release(k.flat[0], d.flat[0], m)
            self.assertAlmostEqual(overshoot, expected, delta=1e-4)

    def test_uses_marginal_variance_not_off_diagonals(self):
        cov = diagonal_covariance(self.var)
        corr = cov.copy()
        sd = np.sqrt(self.var)
        corr[:, 0, 1] = corr[:, 1, 0] = 0.9 * sd[:, 0] * sd[:, 1]  # strongly correlated x-y
        sched = stiffness_schedule_from_covariance(self.phase, corr)
        np.testing.assert_allclose(sched.translational_stiffness, self.sched.translational_stiffness)

    def test_degenerate_constant_covariance_gives_k_max(self):
        cov = diagonal_covariance(np.full((20, 6), 4e-6))
        with np.errstate(all="raise"):
            sched = stiffness_schedule_from_covariance(np.linspace(0, 1, 20), cov)
        np.testing.assert_array_equal(sched.translational_stiffness, 1000.0)
        np.testing.assert_array_equal(sched.rotational_stiffness, 50.0)
        np.testing.assert_allclose(sched.translational_damping, 2.0 * np.sqrt(2000.0))
        self.assertTrue(np.all(np.isfinite(sched.rotational_damping)))
        # A single-sample schedule is the same degenerate case.
        one = stiffness_schedule_from_covariance([0.5], cov[:1])
        np.testing.assert_array_equal(one.at(0.2)[0], [50.0] * 3 + [1000.0] * 3)

    def test_only_one_block_constant(self):
        var = self.var.copy()
        var[:, 3:] = 1e-4
        sched = stiffness_schedule_from_covariance(self.phase, diagonal_covariance(var))
        np.testing.assert_array_equal(sched.rotational_stiffness, 50.0)
        self.assertAlmostEqual(sched.translational_stiffness.min(), 200.0)


class TestScheduleInterpolation(unittest.TestCase):
    def setUp(self):
        self.phase = np.array([1.0, 0.5, 0.0])  # decreasing, like a DMP phase
        self.kt = np.array([[300.0, 400.0, 500.0], [600.0, 700.0, 800.0], [900.0, 1000.0, 200.0]])
        self.kr = np.array([[10.0, 11.0, 12.0], [20.0, 21.0, 22.0], [30.0, 31.0, 32.0]])
        self.dt = 2.0 * np.sqrt(2.0 * self.kt)
        self.dr = 2.0 * np.sqrt(0.1 * self.kr)
        self.sched = StiffnessSchedule(self.phase, self.kt, self.kr, self.dt, self.dr)

    def test_ordering_rotational_first(self):
        k, d = self.sched.at(0.5)
        self.assertEqual(k.shape, (6,))
        np.testing.assert_allclose(k, np.concatenate([self.kr[1], self.kt[1]]))
        np.testing.assert_allclose(d, np.concatenate([self.dr[1], self.dt[1]]))
        np.testing.assert_allclose(self.sched.stiffness[2], np.concatenate([self.kr[2], self.kt[2]]))

    def test_reproduces_grid_and_interpolates_linearly(self):
        k, d = self.sched.at(self.phase)
        self.assertEqual(k.shape, (3, 6))
        np.testing.assert_allclose(k, np.hstack([self.kr, self.kt]))
        k_mid, d_mid = self.sched.at(0.75)  # halfway between phase 1.0 and 0.5
        np.testing.assert_allclose(k_mid, 0.5 * (np.r_[self.kr[0], self.kt[0]] + np.r_[self.kr[1], self.kt[1]]))
        np.testing.assert_allclose(d_mid, 0.5 * (np.r_[self.dr[0], self.dt[0]] + np.r_[self.dr[1], self.dt[1]]))
        k_q, _ = self.sched.at(0.1)  # 80 % of the way from phase 0.5 to 0.0
        np.testing.assert_allclose(k_q[3:], 0.2 * self.kt[1] + 0.8 * self.kt[2])

    def test_clamps_outside_range(self):
        k, d = self.sched.at(np.array([-3.0, 0.0, 1.0, 7.0]))
        np.testing.assert_allclose(k[0], k[1])
        np.testing.assert_allclose(k[3], k[2])
        np.testing.assert_allclose(k[3], np.r_[self.kr[0], self.kt[0]])
        np.testing.assert_allclose(d[0], np.r_[self.dr[2], self.dt[2]])

    def test_increasing_phase_gives_same_interpolant(self):
        flipped = StiffnessSchedule(self.phase[::-1], self.kt[::-1], self.kr[::-1], self.dt[::-1], self.dr[::-1])
        q = np.linspace(-0.2, 1.2, 31)
        np.testing.assert_allclose(flipped.at(q)[0], self.sched.at(q)[0])
        np.testing.assert_allclose(flipped.at(q)[1], self.sched.at(q)[1])

    def test_schedule_is_read_only(self):
        with self.assertRaises(ValueError):
            self.sched.translational_stiffness[0, 0] = 1.0
        self.assertEqual(self.kt[0, 0], 300.0)  # the caller's array was copied, not aliased

    def test_bad_schedule_and_query(self):
        with self.assertRaisesRegex(ValueError, r"translational_stiffness must have shape \(M, 3\)"):
            StiffnessSchedule(self.phase, self.kt[:2], self.kr, self.dt, self.dr)
        with self.assertRaisesRegex(ValueError, "strictly monotonic"):
            StiffnessSchedule(np.array([0.0, 1.0, 0.5]), self.kt, self.kr, self.dt, self.dr)
        with self.assertRaisesRegex(ValueError, "rotational_damping must be non-negative"):
            StiffnessSchedule(self.phase, self.kt, self.kr, self.dt, -self.dr)
        with self.assertRaisesRegex(ValueError, "s contains NaN"):
            self.sched.at(np.nan)
        with self.assertRaisesRegex(ValueError, r"s must be a scalar or have shape \(Q,\)"):
            self.sched.at(np.zeros((2, 2)))


class TestCovarianceInputErrors(unittest.TestCase):
    def setUp(self):
        self.phase = np.linspace(0.0, 1.0, 10)
        self.cov = diagonal_covariance(np.full((10, 6), 1e-4) * np.linspace(1, 2, 10)[:, None])

    def test_errors(self):
        cases = [
            ((self.phase, self.cov[:, :5, :5]), {}, r"covariance must have shape \(M, 6, 6\)"),
            ((self.phase[:9], self.cov), {}, r"covariance must have shape \(M, 6, 6\) = \(9, 6, 6\)"),
            ((self.phase[::-1].copy()[[0, 2, 1, 3, 4, 5, 6, 7, 8, 9]], self.cov), {}, "strictly monotonic"),
            ((np.zeros((10, 1)), self.cov), {}, r"phase must have shape \(M,\)"),
            ((self.phase, self.cov * 0.0), {}, "strictly positive diagonal"),
            ((self.phase, self.cov), {"translational_stiffness_range": (1000.0, 200.0)}, "k_min <= k_max"),
            ((self.phase, self.cov), {"rotational_stiffness_range": (-1.0, 5.0)}, "rotational_stiffness_range"),
            ((self.phase, self.cov), {"translational_mass": 0.0}, "translational_mass"),
            ((self.phase, self.cov), {"rotational_inertia": -0.1}, "rotational_inertia"),
            ((self.phase, self.cov), {"damping_ratio": np.nan}, "damping_ratio"),
        ]
        for args, kwargs, pattern in cases:
            with self.subTest(pattern=pattern):
                with self.assertRaisesRegex(ValueError, pattern):
                    stiffness_schedule_from_covariance(*args, **kwargs)
        bad = self.cov.copy()
        bad[3, 2, 2] = np.nan
        with self.assertRaisesRegex(ValueError, "covariance contains NaN"):
            stiffness_schedule_from_covariance(self.phase, bad)


class TestScheduleFromGmr(unittest.TestCase):
    def test_stiff_where_demonstrations_agree(self):
        rng = np.random.default_rng(2)
        s = np.linspace(1.0, 1e-3, 500)
        base = np.stack([0.3 * s, 0.1 * np.sin(np.pi * s), 0.5 + 0 * s, 0.2 * s, 0 * s, -0.1 * s], axis=1)
        bump = np.sin(np.pi * s)[:, None] * np.array([1.0, 1.0, 1.0, 0.5, 0.5, 0.5])
        demos = [base + c * bump + 5e-4 * rng.standard_normal(base.shape) for c in np.linspace(-0.03, 0.03, 5)]
        gmr = GaussianMixtureRegression(n_components=8).fit(np.tile(s, 5), np.vstack(demos))
        grid = np.linspace(1.0, 0.0, 101)
        sched = stiffness_schedule_from_gmr(gmr, grid)
        k_end, _ = sched.at(np.array([0.02, 0.98]))
        k_mid, _ = sched.at(0.5)
        self.assertTrue(np.all(k_end > k_mid[None, :]))
        np.testing.assert_allclose(k_mid[3:], 200.0, atol=50.0)  # most variable -> near k_min

    def test_rejects_wrong_dimensions(self):
        rng = np.random.default_rng(0)
        gmr = GaussianMixtureRegression(n_components=2).fit(rng.random((50, 1)), rng.random((50, 3)))
        with self.assertRaisesRegex(ValueError, "6-D output"):
            stiffness_schedule_from_gmr(gmr, np.linspace(0, 1, 5))


if __name__ == "__main__":
    unittest.main()
