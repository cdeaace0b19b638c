"""Learning stays within memory (issue 18, item 3): the spread is linear in the samples; fit and learning
estimate their peak and refuse by name under EDMPS_MEMORY_LIMIT before allocating."""

import os
import tracemalloc
import unittest
import warnings
from unittest import mock

import numpy as np

from edmps_drake._memory import MemoryLimitError
from edmps_drake.dmp import EDMP
from edmps_drake.learning import learn_from_demonstrations, spread
from edmps_drake.learning.spread import demonstration_covariance
from edmps_drake.reference import reference_demonstration
from edmps_drake.trajectory import PoseTrajectory


def full_kernel(u, columns, width):
    """The definition: every sample weighted by the normalized Gaussian of its distance (M x M)."""
    kernel = np.exp(-0.5 * ((u[:, None] - u[None, :]) / width) ** 2)
    return (kernel / kernel.sum(axis=1, keepdims=True)) @ columns


def two_demos(m):
    a = reference_demonstration(n_samples=m, duration=m / 1000)
    bump = 0.01 * np.sin(np.linspace(0.0, np.pi, m))[:, None]
    return [a, PoseTrajectory(a.t, a.position + bump, a.quaternion)]


class SpreadSmoothingTest(unittest.TestCase):
    def setUp(self):
        self.rng = np.random.default_rng(0)

    def columns(self, u):
        return np.column_stack(
            [np.sin(3 * u) ** 2 + 0.3 * self.rng.random(len(u)), self.rng.random(len(u)), (u > 0.5) * 1.0]
        )

    def test_short_grids_use_the_full_kernel(self):
        u = np.linspace(0.0, 1.0, 400)
        c = self.columns(u)
        np.testing.assert_allclose(spread._smooth(u, c, 0.05), full_kernel(u, c, 0.05), rtol=1e-12, atol=1e-15)

    def test_long_grids_match_the_full_kernel(self):
        for u, width in (
            (np.linspace(0.0, 1.0, 3000), 0.05),
            (np.linspace(0.0, 1.0, 5000), 0.3),
            (np.sort(np.r_[0.0, self.rng.random(2998), 1.0]), 0.01),
        ):
            with self.subTest(m=len(u), width=width):
                c = self.columns(u)
                exact = full_kernel(u, c, width)
                error = np.abs(spread._smooth(u, c, width) - exact).max(axis=0) / np.abs(exact).max(axis=0)
                self.assertLess(error.max(), 1e-4)

    def test_a_long_grid_stays_positive_definite_and_small_in_memory(self):
        m = 25_000
        u = np.linspace(0.0, 1.0, m)
        values = self.rng.normal(scale=1e-3, size=(2, m, 6))
        tracemalloc.start()
        try:
            cov = demonstration_covariance(u, values)
            peak = tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()
        self.assertLess(peak, 200 << 20, "the M x M kernel alone would be 4.7 GiB")
        self.assertTrue(np.all(np.linalg.eigvalsh(cov) > 0))


class MemoryGuardTest(unittest.TestCase):
    def test_fit_refuses_by_name_under_a_small_limit(self):
        demo = reference_demonstration(n_samples=20_000, duration=20.0)
        with (
            mock.patch.dict(os.environ, {"EDMPS_MEMORY_LIMIT": "1M"}),
            mock.patch("edmps_drake.dmp.edmp.timing.inspect", side_effect=AssertionError("work started")),
        ):
            with self.assertRaisesRegex(
                MemoryLimitError,
                r"EDMP\.fit on a demonstration of 20000 samples .*"
                r"1\.0 MiB.*resample the demonstration",
            ):
                EDMP().fit(demo)

    def test_the_same_fit_passes_the_default_limit(self):
        demo = reference_demonstration(n_samples=20_000, duration=20.0)
        with mock.patch.dict(os.environ, {"EDMPS_MEMORY_LIMIT": ""}), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            EDMP().fit(demo)

    def test_learning_refuses_before_making_the_grids(self):
        demos = two_demos(2000)
        with mock.patch("edmps_drake.learning.skill.resample_normalized", side_effect=AssertionError("work started")):
            with mock.patch.dict(os.environ, {"EDMPS_MEMORY_LIMIT": "4M"}):
                with self.assertRaisesRegex(MemoryLimitError, "median demonstration length.*n_samples"):
                    learn_from_demonstrations(demos)
            with mock.patch.dict(os.environ, {"EDMPS_MEMORY_LIMIT": ""}):
                with self.assertRaisesRegex(MemoryLimitError, r"grid of 1000000 samples \(n_samples\)"):
                    learn_from_demonstrations(demos, n_samples=10**6)


if __name__ == "__main__":
    unittest.main()
