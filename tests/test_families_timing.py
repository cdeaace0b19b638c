"""The timing families' harness (benchmarks/families_timing.py) on cheap cases."""

import importlib.util
import sys
import unittest
from pathlib import Path

import numpy as np

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"
HAVE_MP = importlib.util.find_spec("movement_primitives") is not None


def _families():
    if str(BENCH) not in sys.path:
        sys.path.insert(0, str(BENCH))
    import families_timing

    return families_timing


class ScoreTest(unittest.TestCase):
    def test_the_demo_scored_against_itself_is_perfect(self):
        ft = _families()
        case = ft.pause_cases(1, (2.0,))[1]  # the gap variant
        self.assertEqual(case.row, "pause.gap 2 s")
        demo = case.demo
        figures = ft.score(demo, demo.t - demo.t[0], np.zeros((0, 2)), case)
        self.assertAlmostEqual(figures["repro_mm"], 0.0, places=9)
        self.assertAlmostEqual(figures["repro_deg"], 0.0, places=5)
        self.assertAlmostEqual(figures["path_pos"], 1.0, places=12)
        self.assertAlmostEqual(figures["peak_rot"], 1.0, places=12)
        self.assertAlmostEqual(figures["swing_mm"], 0.0, places=9)

    def test_the_constructed_hold_is_where_the_demo_holds_still(self):
        ft = _families()
        for case in ft.pause_cases(1, (5.0,)):
            start, end = case.holds[0]
            self.assertAlmostEqual(end - start, 5.0, places=9)
            inside = (case.demo.t >= start) & (case.demo.t <= end)
            self.assertEqual(np.ptp(case.demo.position[inside], axis=0).max(), 0.0)


@unittest.skipUnless(HAVE_MP, "movement_primitives not installed (pip install -e '.[bench]')")
class RunTest(unittest.TestCase):
    def test_one_pause_row_side_by_side_with_bars(self):
        ft = _families()
        rows = ft.run(ft.pause_cases(1, (0.5,))[1:])
        self.assertEqual([r.name for r in rows], ["pause.gap 0.5 s"])
        for label in ft.LABELS:
            self.assertTrue(np.isfinite(rows[0].values[label]["repro_mm"]), label)
        lines = ft.format_table(rows).splitlines()
        self.assertEqual(len(lines), 3)
        self.assertIn("remove", lines[1])
        checks = ft.bar_checks(rows, "remove")
        self.assertIn("swing <= 10 mm", {c[1] for c in checks})
        self.assertIn("EDMP pauses='keep'", ft.format_bars(rows))


if __name__ == "__main__":
    unittest.main()
