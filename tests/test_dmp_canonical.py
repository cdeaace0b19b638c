"""phase_time: the one phase -> time conversion, the inverse of the canonical system's phase."""

import unittest

import numpy as np

from edmps_drake.dmp.canonical import phase, phase_time


class PhaseTimeTest(unittest.TestCase):
    def test_known_answers(self):
        # s = 1 at the start; s = exp(-α_s) at τ; s = exp(-α_s / 2) halfway.
        self.assertEqual(phase_time(1.0, 2.0, 4.0), 0.0)
        self.assertAlmostEqual(phase_time(np.exp(-4.0), 2.0, 4.0), 2.0, places=12)
        np.testing.assert_allclose(phase_time(np.array([1.0, np.exp(-2.0)]), 3.0, 4.0), [0.0, 1.5], atol=1e-12)

    def test_inverts_phase_for_floats_and_arrays(self):
        t = np.linspace(0.0, 5.0, 11)
        np.testing.assert_allclose(phase_time(phase(t, 2.5, 6.0), 2.5, 6.0), t, atol=1e-12)
        self.assertIsInstance(phase_time(float(phase(0.3, 1.0, 4.0)), 1.0, 4.0), float)

    def test_a_stopped_phase_gives_a_finite_time(self):
        self.assertTrue(np.isfinite(phase_time(0.0, 1.0, 4.0)))
        self.assertTrue(np.all(np.isfinite(phase_time(np.array([0.0, -1e-3]), 1.0, 4.0))))


if __name__ == "__main__":
    unittest.main()
