"""Tests for edmps_drake.learning.gmr.GaussianMixtureRegression."""

from __future__ import annotations

import unittest

import numpy as np
from scipy.stats import multivariate_normal
from sklearn.base import clone
from sklearn.exceptions import NotFittedError

from edmps_drake.learning import GaussianMixtureRegression

NOISE_STD = 0.002  # 2 mm (and 2 mrad for the rotation-vector part)


def smooth_pose_curve(s: np.ndarray) -> np.ndarray:
    """A smooth 6-D curve over the phase: position (m, 3) + rotation vector (rad, 3)."""
    return np.stack(
        [
            0.3 + 0.1 * np.sin(2 * np.pi * s),
            0.1 * np.cos(np.pi * s),
            0.5 + 0.05 * s**2,
            0.2 * np.sin(np.pi * s),
            0.1 * s,
            -0.1 * np.cos(2 * np.pi * s),
        ],
        axis=1,
    )


def reference_gmr(weights, means, covs, d_in, x_query):
    """Direct per-query, per-component implementation of Eq. 25-26 (textbook form)."""
    out_means, out_covs = [], []
    for x in x_query:
        dens = []
        comp_means = []
        comp_covs = []
        for w, mu, cov in zip(weights, means, covs):
            mu_i, mu_o = mu[:d_in], mu[d_in:]
            s_ii, s_io = cov[:d_in, :d_in], cov[:d_in, d_in:]
            s_oi, s_oo = cov[d_in:, :d_in], cov[d_in:, d_in:]
            dens.append(w * multivariate_normal(mu_i, s_ii).pdf(x))
            gain = s_oi @ np.linalg.inv(s_ii)
            comp_means.append(mu_o + gain @ (x - mu_i))
            comp_covs.append(s_oo - gain @ s_io)
        h = np.array(dens) / np.sum(dens)
        m = sum(hk * mk for hk, mk in zip(h, comp_means))
        c = sum(hk * (ck + np.outer(mk, mk)) for hk, mk, ck in zip(h, comp_means, comp_covs))
        out_means.append(m)
        out_covs.append(c - np.outer(m, m))
    return np.array(out_means), np.array(out_covs)


class TestSingleComponentLinearGaussian(unittest.TestCase):
    """y = A x + b + e with Gaussian x and e: the conditional is known in closed form."""

    def setUp(self):
        rng = np.random.default_rng(0)
        self.n = 20000
        self.x = rng.normal(0.5, 0.3, size=(self.n, 1))
        self.a = np.array([[2.0], [-1.0]])
        self.b = np.array([0.1, 0.3])
        self.noise_cov = np.array([[0.04, 0.01], [0.01, 0.09]])
        noise = rng.multivariate_normal(np.zeros(2), self.noise_cov, size=self.n)
        self.y = self.x @ self.a.T + self.b + noise

    def test_matches_least_squares_exactly(self):
        gmr = GaussianMixtureRegression(n_components=1, covariance_floor=0.0).fit(self.x, self.y)
        design = np.hstack([self.x, np.ones((self.n, 1))])
        coef, *_ = np.linalg.lstsq(design, self.y, rcond=None)
        residual = self.y - design @ coef
        residual_cov = residual.T @ residual / self.n  # maximum-likelihood (1/N)

        xq = np.linspace(-1.0, 2.0, 7)[:, None]
        mean, cov = gmr.predict(xq, return_cov=True)
        np.testing.assert_allclose(mean, np.hstack([xq, np.ones((7, 1))]) @ coef, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(cov, np.broadcast_to(residual_cov, (7, 2, 2)), rtol=1e-8, atol=1e-14)

    def test_close_to_true_model(self):
        gmr = GaussianMixtureRegression(n_components=1).fit(self.x, self.y)
        xq = np.array([[0.0], [1.0]])
        mean, cov = gmr.predict(xq, return_cov=True)
        # Standard errors at N = 20000 are ~2e-3; allow 5 sigma-ish.
        np.testing.assert_allclose(mean, xq @ self.a.T + self.b, atol=0.01)
        np.testing.assert_allclose(cov[0], self.noise_cov, atol=0.005)

    def test_relative_floor_is_scaled_by_column_variance(self):
        data = np.hstack([self.x, self.y])
        emp = np.cov(data.T, bias=True)
        floor = 1e-3
        gmr = GaussianMixtureRegression(n_components=1, covariance_floor=floor).fit(self.x, self.y)
        np.testing.assert_allclose(gmr.covariances_[0], emp + floor * np.diag(np.diag(emp)), rtol=1e-9, atol=1e-14)

    def test_absolute_floor_is_added_as_is(self):
        data = np.hstack([self.x, self.y])
        emp = np.cov(data.T, bias=True)
        floor = 1e-3
        gmr = GaussianMixtureRegression(n_components=1, covariance_floor=floor, covariance_floor_mode="absolute").fit(
            self.x, self.y
        )
        np.testing.assert_allclose(gmr.covariances_[0], emp + floor * np.eye(3), rtol=1e-9, atol=1e-14)


class TestTwoComponentAgainstReference(unittest.TestCase):
    def setUp(self):
        rng = np.random.default_rng(3)
        n = 1500
        x1 = rng.normal([0.0, 0.0], 0.4, size=(n, 2))
        x2 = rng.normal([2.0, 1.0], 0.3, size=(n, 2))
        y1 = x1 @ np.array([[1.0, 0.5], [-0.3, 0.2]]).T + 0.1 * rng.standard_normal((n, 2))
        y2 = np.sin(x2) + [1.0, -2.0] + 0.2 * rng.standard_normal((n, 2))
        self.x = np.vstack([x1, x2])
        self.y = np.vstack([y1, y2])
        self.gmr = GaussianMixtureRegression(n_components=2).fit(self.x, self.y)
        # Queries on and between the two clusters (where both components matter).
        t = np.linspace(-0.5, 2.5, 25)[:, None]
        self.xq = np.hstack([t, 0.5 * t]) + rng.normal(0.0, 0.1, size=(25, 2))

    def test_mean_and_covariance_match_reference(self):
        mean, cov = self.gmr.predict(self.xq, return_cov=True)
        ref_mean, ref_cov = reference_gmr(self.gmr.weights_, self.gmr.means_, self.gmr.covariances_, 2, self.xq)
        np.testing.assert_allclose(mean, ref_mean, rtol=1e-9, atol=1e-10)
        np.testing.assert_allclose(cov, ref_cov, rtol=1e-8, atol=1e-10)
        # Both components must actually contribute somewhere, or the test is trivial.
        h = self.gmr.predict_responsibilities(self.xq)
        self.assertTrue(np.any((h[:, 0] > 0.1) & (h[:, 1] > 0.1)))

    def test_responsibilities_and_covariance_properties(self):
        h = self.gmr.predict_responsibilities(self.xq)
        self.assertEqual(h.shape, (25, 2))
        np.testing.assert_allclose(h.sum(axis=1), 1.0, rtol=1e-12)
        _, cov = self.gmr.predict(self.xq, return_cov=True)
        np.testing.assert_allclose(cov, np.swapaxes(cov, 1, 2), atol=1e-15)
        self.assertTrue(np.all(np.linalg.eigvalsh(cov) > 0))

    def test_predict_components_consistent_with_predict(self):
        h, means, covs = self.gmr.predict_components(self.xq)
        self.assertEqual(means.shape, (25, 2, 2))
        self.assertEqual(covs.shape, (2, 2, 2))
        np.testing.assert_allclose(np.einsum("qk,qki->qi", h, means), self.gmr.predict(self.xq))


class TestLogSpaceResponsibilities(unittest.TestCase):
    def test_far_query_between_two_identical_components_splits_evenly(self):
        # Two exact translates of a mirror-symmetric cluster: fitted covariances are
        # equal with zero input cross-covariance, so a query on the bisector, far away
        # (squared Mahalanobis distance ~1e5, densities underflow to 0 in linear
        # space), must still get responsibilities 1/2 each.
        rng = np.random.default_rng(5)
        p = 0.1 * rng.standard_normal((250, 2))
        cluster = np.vstack([p, p * [-1, 1], p * [1, -1], p * [-1, -1]])
        x = np.vstack([cluster, cluster + [1.0, 0.0]])
        y = np.hstack([x[:, :1] ** 2, x[:, 1:]]) + 0.01 * rng.standard_normal((len(x), 2))
        gmr = GaussianMixtureRegression(n_components=2).fit(x, y)
        np.testing.assert_allclose(gmr.weights_, 0.5, atol=1e-9)
        query = np.array([[0.5, 30.0]])
        h = gmr.predict_responsibilities(query)
        np.testing.assert_allclose(h, [[0.5, 0.5]], atol=1e-6)
        self.assertTrue(np.all(np.isfinite(gmr.predict(query, return_cov=True)[1])))


class TestNoisyDemonstrations(unittest.TestCase):
    """Five noisy copies (2 mm) of one smooth 6-D curve over the phase."""

    @classmethod
    def setUpClass(cls):
        rng = np.random.default_rng(7)
        cls.s = np.linspace(1.0, 1e-3, 1000)
        cls.truth = smooth_pose_curve(cls.s)
        demos = [cls.truth + NOISE_STD * rng.standard_normal(cls.truth.shape) for _ in range(5)]
        cls.gmr = GaussianMixtureRegression(n_components=15).fit(np.tile(cls.s, 5), np.vstack(demos))
        cls.mean, cls.cov = cls.gmr.predict(cls.s, return_cov=True)

    def test_mean_recovers_curve(self):
        rms = np.sqrt(np.mean((self.mean - self.truth) ** 2))
        self.assertLess(rms, 0.25 * NOISE_STD, f"RMS error {rms:.2e} not well below noise")

    def test_covariance_diagonal_matches_noise_variance(self):
        ratio = np.diagonal(self.cov, axis1=1, axis2=2) / NOISE_STD**2  # (M, 6)
        # Typical phase: within 25 %; every phase and axis: within a factor 2.5
        # (component-scale curvature adds a little bias variance in places).
        self.assertLess(abs(np.median(ratio) - 1.0), 0.25)
        self.assertTrue(np.all(ratio > 1 / 2.5) and np.all(ratio < 2.5), (ratio.min(), ratio.max()))

    def test_shapes_and_query_forms(self):
        self.assertEqual(self.mean.shape, (1000, 6))
        self.assertEqual(self.cov.shape, (1000, 6, 6))
        np.testing.assert_allclose(self.gmr.predict(0.5), self.gmr.predict(np.array([[0.5]])))
        self.assertEqual(self.gmr.predict(0.5).shape, (1, 6))

    def test_far_away_queries_are_finite(self):
        far = np.array([-1e3, -10.0, 10.0, 1e3, 1e6, 1e150])
        h = self.gmr.predict_responsibilities(far)
        mean, cov = self.gmr.predict(far[:4], return_cov=True)
        self.assertTrue(np.all(np.isfinite(h)))
        np.testing.assert_allclose(h.sum(axis=1), 1.0)
        # Far from all data the nearest component takes all the weight.
        np.testing.assert_allclose(h.max(axis=1), 1.0)
        self.assertTrue(np.all(np.isfinite(mean)) and np.all(np.isfinite(cov)))
        self.assertTrue(np.all(np.linalg.eigvalsh(cov) > 0))
        self.assertTrue(np.all(np.isfinite(self.gmr.predict(far[4:5]))))

    def test_sample_statistics(self):
        draws = self.gmr.sample(np.array([0.3, 0.7]), n_samples=4000, random_state=1)
        self.assertEqual(draws.shape, (4000, 2, 6))
        mean, cov = self.gmr.predict(np.array([0.3, 0.7]), return_cov=True)
        np.testing.assert_allclose(draws.mean(axis=0), mean, atol=5 * NOISE_STD / np.sqrt(4000) * 3)
        emp_var = draws.var(axis=0)
        np.testing.assert_allclose(emp_var, np.diagonal(cov, axis1=1, axis2=2), rtol=0.15)


class TestCovarianceShrinksWhereDemosAgree(unittest.TestCase):
    def test_ends_vs_middle(self):
        rng = np.random.default_rng(11)
        s = np.linspace(1.0, 1e-3, 1000)
        base = smooth_pose_curve(s)
        bump = np.sin(np.pi * s)[:, None] * np.array([1.0, -0.5, 0.8, 0.6, 0.3, -0.4])
        demos = [base + c * bump + 0.001 * rng.standard_normal(base.shape) for c in np.linspace(-0.04, 0.04, 5)]
        gmr = GaussianMixtureRegression(n_components=10).fit(np.tile(s, 5), np.vstack(demos))
        _, cov = gmr.predict(np.array([0.02, 0.5, 0.98]), return_cov=True)
        trace = np.trace(cov, axis1=1, axis2=2)
        self.assertLess(trace[0], 0.1 * trace[1])
        self.assertLess(trace[2], 0.1 * trace[1])


class TestEstimatorConventionsAndErrors(unittest.TestCase):
    def setUp(self):
        rng = np.random.default_rng(0)
        self.x = rng.random((200, 1))
        self.y = np.hstack([np.sin(3 * self.x), self.x**2]) + 0.01 * rng.standard_normal((200, 2))

    def test_constructor_stores_params_and_fit_returns_self(self):
        est = GaussianMixtureRegression(n_components=3, covariance_floor=1e-4, max_iter=50)
        self.assertEqual(est.get_params()["n_components"], 3)
        self.assertFalse(hasattr(est, "weights_"))
        self.assertIs(est.fit(self.x, self.y), est)
        self.assertEqual(est.weights_.shape, (3,))
        self.assertEqual(est.means_.shape, (3, 3))
        self.assertEqual(est.covariances_.shape, (3, 3, 3))
        self.assertEqual((est.n_features_in_, est.n_outputs_), (1, 2))
        self.assertFalse(hasattr(clone(est), "weights_"))

    def test_deterministic_for_fixed_random_state(self):
        a = GaussianMixtureRegression(n_components=4).fit(self.x, self.y).predict(self.x)
        b = GaussianMixtureRegression(n_components=4).fit(self.x, self.y).predict(self.x)
        np.testing.assert_array_equal(a, b)
        c = GaussianMixtureRegression(n_components=4, n_threads=None).fit(self.x, self.y)
        np.testing.assert_allclose(c.predict(self.x), a, rtol=1e-10, atol=1e-12)

    def test_predict_before_fit(self):
        with self.assertRaisesRegex(NotFittedError, "not fitted"):
            GaussianMixtureRegression().predict(self.x)
        self.assertTrue(issubclass(NotFittedError, ValueError))

    def test_nan_and_inf_inputs(self):
        x = self.x.copy()
        x[5, 0] = np.nan
        with self.assertRaisesRegex(ValueError, "X_in contains 1 NaN"):
            GaussianMixtureRegression(n_components=2).fit(x, self.y)
        y = self.y.copy()
        y[0, 1] = np.inf
        with self.assertRaisesRegex(ValueError, "X_out contains"):
            GaussianMixtureRegression(n_components=2).fit(self.x, y)
        gmr = GaussianMixtureRegression(n_components=2).fit(self.x, self.y)
        with self.assertRaisesRegex(ValueError, "X_in contains"):
            gmr.predict(np.array([0.1, np.nan]))

    def test_shape_errors(self):
        with self.assertRaisesRegex(ValueError, "same number of rows"):
            GaussianMixtureRegression(n_components=2).fit(self.x, self.y[:-1])
        with self.assertRaisesRegex(ValueError, r"X_out must have shape \(N, D\)"):
            GaussianMixtureRegression(n_components=2).fit(self.x, self.y[:, :, None])
        gmr = GaussianMixtureRegression(n_components=2).fit(self.x, self.y)
        with self.assertRaisesRegex(ValueError, r"X_in must have shape \(Q, 1\)"):
            gmr.predict(np.zeros((4, 2)))
        gmr2 = GaussianMixtureRegression(n_components=2).fit(np.hstack([self.x, self.x**3]), self.y)
        with self.assertRaisesRegex(ValueError, "reshape"):
            gmr2.predict(np.array([0.1, 0.2]))
        with self.assertRaisesRegex(ValueError, "real numeric"):
            GaussianMixtureRegression(n_components=2).fit([["a"]] * 10, self.y[:10])

    def test_singular_covariance_without_floor(self):
        y = np.hstack([self.x * 2.0, self.y])  # exactly linearly dependent on the input
        with self.assertRaisesRegex(ValueError, "increase covariance_floor"):
            GaussianMixtureRegression(n_components=2, covariance_floor=0.0).fit(self.x, y)
        # The default floor makes the same data fit fine.
        gmr = GaussianMixtureRegression(n_components=2).fit(self.x, y)
        np.testing.assert_allclose(gmr.predict(self.x)[:, 0], 2.0 * self.x[:, 0], atol=1e-3)

    def test_too_few_samples(self):
        with self.assertRaisesRegex(ValueError, "Too few samples.*n_components"):
            GaussianMixtureRegression(n_components=5).fit(self.x[:4], self.y[:4])

    def test_bad_parameters(self):
        for kwargs, pattern in [
            ({"n_components": 0}, "n_components"),
            ({"n_components": 2.5}, "n_components"),
            ({"covariance_floor": -1.0}, "covariance_floor"),
            ({"covariance_floor": np.nan}, "covariance_floor"),
            ({"covariance_floor_mode": "percent"}, "covariance_floor_mode"),
            ({"max_iter": 0}, "max_iter"),
            ({"n_init": 0}, "n_init"),
            ({"tol": -1.0}, "tol"),
            ({"n_threads": 0}, "n_threads"),
        ]:
            with self.subTest(**{k: str(v) for k, v in kwargs.items()}):
                with self.assertRaisesRegex(ValueError, pattern):
                    GaussianMixtureRegression(**kwargs).fit(self.x, self.y)

    def test_constant_output_column_is_handled(self):
        y = np.hstack([self.y, np.full((200, 1), 0.7)])
        gmr = GaussianMixtureRegression(n_components=3).fit(self.x, y)
        mean, cov = gmr.predict(self.x[:10], return_cov=True)
        np.testing.assert_allclose(mean[:, 2], 0.7, atol=1e-9)
        self.assertTrue(np.all(np.isfinite(cov)))
        self.assertTrue(np.all(cov[:, 2, 2] > 0))


if __name__ == "__main__":
    unittest.main()
