"""The generalization benchmark's harness on one cheap synthetic case (skipped without movement_primitives)."""

import importlib.util
import sys
import unittest
from pathlib import Path

import numpy as np

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"
HAVE_MP = importlib.util.find_spec("movement_primitives") is not None


def _bench():
    if str(BENCH) not in sys.path:
        sys.path.insert(0, str(BENCH))
    import bench_generalization
    import generalization_cases

    return bench_generalization, generalization_cases


@unittest.skipUnless(HAVE_MP, "movement_primitives not installed (pip install -e '.[bench]')")
class QuickFamilyTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.bg, cls.gc = _bench()
        cls.case = cls.gc.sparse(0)
        cls.rows = cls.bg.run_rows([cls.case])

    def test_table_has_header_and_one_row_per_family(self):
        lines = self.bg.format_table(self.rows).splitlines()
        self.assertEqual(len(lines), 3)
        self.assertIn("EDMP", lines[1])
        self.assertIn("mp", lines[1])
        self.assertTrue(lines[2].startswith("sparse_25"))

    def test_both_methods_measured(self):
        for label in ("EDMP", "mp"):
            values = self.rows[0].scores[label].values
            for key in ("repro_deg", "repro_mm", "tau_deg", "tau_mm", "path_rot", "peak_rot"):
                self.assertTrue(np.isfinite(values[key]), f"{label} {key} not measured")
            # Five new goals turned by up to 200° cannot all keep the demo's rotation path.
            self.assertGreater(values["path_rot"], 1.0)

    def test_json_holds_the_table_figures(self):
        import json
        import tempfile

        with tempfile.TemporaryDirectory() as folder:
            path = Path(folder) / "run.json"
            self.bg.write_json(str(path), self.rows, self.bg.bar_checks(self.rows), [])
            data = json.loads(path.read_text())
        for label in ("EDMP", "mp"):
            stored = data["rows"]["sparse_25"][label]["values"]
            self.assertAlmostEqual(stored["path_rot"], self.rows[0].scores[label].values["path_rot"])
        self.assertEqual({bar["row"] for bar in data["bars"]}, {"sparse_25"})

    def test_bars_cover_tau_and_new_goals(self):
        bars = {bar for row, bar, *_ in self.bg.bar_checks(self.rows) if row == "sparse_25"}
        self.assertIn("at τ <= 0.05°", bars)
        self.assertIn("at τ <= 0.1 mm", bars)
        self.assertIn("peak step rot <= 10x demo's", bars)
        self.assertNotIn("repro max orientation error <= 1.0°", bars)  # a LASA / R-LASA bar only


class MetricHelperTest(unittest.TestCase):
    def test_path_and_peak_of_a_uniform_turn(self):
        bg, _ = _bench()
        from edmps_drake.math import quaternion as quat
        from edmps_drake.trajectory import PoseTrajectory

        t = np.linspace(0.0, 2.0, 101)
        angle = np.radians(90.0) * t / 2.0  # 45°/s about z, 0.1 m/s along x
        demo = PoseTrajectory(
            t, np.column_stack([0.1 * t, 0 * t, 0 * t]), quat.from_rotation_vector(angle[:, None] * [0.0, 0.0, 1.0])
        )
        rotation, position = bg.path_lengths(demo)
        self.assertAlmostEqual(rotation, np.pi / 2, places=9)
        self.assertAlmostEqual(position, 0.2, places=9)
        peak_rot, peak_pos = bg.peak_rates(demo)  # per unit normalized time: rate x duration
        self.assertAlmostEqual(peak_rot, np.pi / 2, places=6)
        self.assertAlmostEqual(peak_pos, 0.2, places=9)

    def test_goal_offsets_are_seeded_and_sized(self):
        bg, gc = _bench()
        case = gc.sparse(0)
        first, second = bg.new_goals(case), bg.new_goals(case)
        p_goal = case.demo.goal_pose[0]
        for (_, p1, q1), (_, p2, q2) in zip(first, second):
            np.testing.assert_array_equal(p1, p2)
            np.testing.assert_array_equal(q1, q2)
            self.assertTrue(0.02 - 1e-12 <= np.linalg.norm(p1 - p_goal) <= 0.05 + 1e-12)


class _Alarm(UserWarning):
    pass


class WarningCountTest(unittest.TestCase):
    def test_warnings_counted_by_category_and_stage(self):
        bg, gc = _bench()
        import warnings

        class Warning_(bg.EdmpMethod):
            def rollout(self, model, start, goal, duration, settle=0.0):
                warnings.warn("left the envelope", _Alarm)
                return super().rollout(model, start, goal, duration, settle)

        case = gc.sparse(0)
        score = bg.score_case(Warning_(), case)
        self.assertEqual(score.warnings["_Alarm(repro)"], 1)
        self.assertEqual(score.warnings["_Alarm(goal)"], len(bg.new_goals(case)))
        self.assertEqual(score.warnings["_Alarm(fit)"], 0)
