"""Recovery figures of a perturbation, on telemetry built by hand (no simulation)."""

import unittest

import numpy as np

from edmps_drake.pickup.assess import RECOVERED_WITHIN, Telemetry, recovery
from edmps_drake.pickup.run import _span_end


def telemetry(error: np.ndarray, target_index: np.ndarray, rate: float = 100.0) -> Telemetry:
    n = len(error)
    desired = np.zeros((n, 3))
    hand = np.column_stack([error, np.zeros(n), np.zeros(n)])
    q = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    return Telemetry(
        np.arange(n) / rate,
        hand,
        q,
        desired,
        q.copy(),
        np.ones(n),
        np.zeros((n, 6)),
        np.asarray(target_index),
        np.zeros(n, int),
        np.zeros((n, 1, 7)),
    )


class RecoveryTest(unittest.TestCase):
    def test_recovery_is_when_the_hand_stays_back(self):
        # 5 cm off during a push at 1.0-1.2 s, one sample back inside the band at 1.3 s, back for good at 1.6 s.
        error = np.zeros(400)
        error[100:160] = 0.05
        error[130] = 0.0
        log = telemetry(error, np.zeros(400, int))
        deviation, recovered = recovery(log, 1.0, 1.2, 3.99)
        self.assertAlmostEqual(deviation, 0.05)
        self.assertAlmostEqual(recovered, 0.4, places=6)

    def test_a_hand_still_off_at_the_end_of_the_search_is_not_recovered(self):
        error = np.full(300, 2 * RECOVERED_WITHIN)
        log = telemetry(error, np.zeros(300, int))
        self.assertEqual(recovery(log, 1.0, 1.2, 2.99)[1], float("inf"))
        self.assertEqual(recovery(log, 2.9, 3.5, 2.99)[1], float("inf"))  # nothing logged after the push

    def test_the_window_of_an_unrecovered_push_ends_with_its_target(self):
        # A push that is never recovered is left out of the tracking bars only up to the end of the
        # pushed target's part of the run, never for the later bottles.
        target = np.repeat([0, 1, 2], 100)
        log = telemetry(np.full(300, 2 * RECOVERED_WITHIN), target)
        self.assertAlmostEqual(_span_end(log, 1, 0.0), 1.99)
        self.assertAlmostEqual(_span_end(log, None, 0.5), 0.5)


if __name__ == "__main__":
    unittest.main()
