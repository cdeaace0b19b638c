"""Notebook 02 (generalization and the region map) runs, in order, and reaches its results."""

from __future__ import annotations

import unittest
from pathlib import Path

import numpy as np

from test_notebooks import matplotlib, run_code_cells

NOTEBOOK = Path(__file__).resolve().parents[1] / "notebooks" / "02_generalization_and_region_map.ipynb"


@unittest.skipIf(matplotlib is None, "matplotlib is not installed (pip install -e '.[plot]')")
class RegionNotebookTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.ns = run_code_cells(NOTEBOOK)

    def test_new_goals_are_reached(self):
        rows = self.ns["rows"]
        self.assertEqual(sorted(rows), ["G1", "G2", "G3", "R"])
        for name, row in rows.items():
            with self.subTest(goal=name):
                self.assertLess(row.ape[:3].max(), 1e-3, "position error at τ above 1 mm")
                self.assertLess(np.degrees(row.orientation_error), 0.1)
                # The paper's η is positive: an axis the new goal mirrors (y for G1 and G3) correlates near -1,
                # the others near +1; either way the demonstrated shape is kept.
                self.assertGreater(np.nanmin(np.abs(row.pcc_c)), 0.8)
                self.assertGreater(row.pcc_r[0], 0.8)

    def test_region_map_covers_part_of_the_sphere_and_the_demonstrated_axis(self):
        ns = self.ns
        _, _, goal_axis = ns["region"].demonstrated_axes(ns["reference"], ns["frame"])
        nearest = int(np.argmax(ns["axes"] @ goal_axis))
        for m in ns["maps"]:
            with self.subTest(model=m.model):
                self.assertEqual(len(m.verdict), 2000)
                self.assertTrue(m.verdict[nearest], "the demonstrated goal axis is not satisfactory")
                self.assertGreater(ns["fractions"][m.model], 0.5, ns["fractions"])
                self.assertTrue(0.02 < ns["strict"][m.model] < 0.9, ns["strict"])
        self.assertEqual(len(ns["figure"].axes), 2)


if __name__ == "__main__":
    unittest.main()
