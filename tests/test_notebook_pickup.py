"""notebooks/03_closed_loop_pickup.ipynb runs and shows what phase stopping does under a push."""

from __future__ import annotations

import unittest
from pathlib import Path

import numpy as np

from test_notebooks import matplotlib, run_code_cells

NOTEBOOK = Path(__file__).resolve().parents[1] / "notebooks" / "03_closed_loop_pickup.ipynb"


@unittest.skipIf(matplotlib is None, "matplotlib is not installed (pip install -e '.[plot]')")
class ClosedLoopPickupNotebookTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.ns = run_code_cells(NOTEBOOK)
        cls.runs = cls.ns["runs"]

    def result(self, name):
        (result,) = self.runs[name].targets
        return result

    def test_every_run_lifts_the_blue_bottle_the_pushed_ones_too(self):
        for name in ("no push", "push, phase stopping", "push, open-loop phase"):
            with self.subTest(run=name):
                result = self.result(name)
                self.assertEqual(result.name, "blue")
                self.assertTrue(result.success, f"{name}: the blue bottle was not lifted")

    def test_the_push_moved_the_hand(self):
        for name in ("push, phase stopping", "push, open-loop phase"):
            push = self.runs[name].perturbations["push"]
            self.assertEqual(push["stage"], "reach")
            self.assertGreater(push["max_deviation_m"], 0.03)
            self.assertTrue(np.isfinite(push["recovery_time_s"]), f"{name}: the hand never came back")
        self.assertLess(self.result("no push").tracking_rms_position_m, 2e-3)

    def test_the_phase_lags_during_the_push_only_with_phase_stopping(self):
        after = self.ns["phase_after_push"]
        self.assertGreater(after["push, phase stopping"], after["push, open-loop phase"] + 0.02)
        self.assertAlmostEqual(after["push, open-loop phase"], after["no push"], delta=0.005)
        self.assertGreater(self.result("push, phase stopping").phase_delay_s, 0.3)
        self.assertLess(abs(self.result("push, open-loop phase").phase_delay_s), 0.05)
        self.assertLess(abs(self.result("no push").phase_delay_s), 0.05)


if __name__ == "__main__":
    unittest.main()
