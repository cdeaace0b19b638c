"""Tables 2 and 3 of the experiments (edmps_drake.experiments.tables), on the built-in case only."""
from __future__ import annotations

import csv
import importlib.util
import re
import tempfile
import unittest
from pathlib import Path

import numpy as np

from edmps_drake.experiments import MODEL_LABELS, ExperimentContext
from edmps_drake.experiments import tables
from edmps_drake.experiments.cases import BUILT_IN, ROWS

HAS_MP = importlib.util.find_spec("movement_primitives") is not None


def read_csv(path: Path) -> list[dict]:
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


def number(text: str) -> float:
    return float("nan") if text == "" else float(text)


@unittest.skipIf(not HAS_MP, "movement_primitives is not installed (pip install -e '.[experiments]')")
class TablesRunTest(unittest.TestCase):
    """One run of the stage on the built-in case, shared by the tests (it takes about a second)."""

    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.out = Path(cls.tmp.name)
        cls.messages = []
        ctx = ExperimentContext(out=cls.out, quick=True, include_shared=False, progress=cls.messages.append)
        cls.section = tables.run(ctx)
        cls.table2 = read_csv(cls.out / "table2.csv")
        cls.table3 = read_csv(cls.out / "table3.csv")

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_every_model_has_every_row(self):
        for rows in (self.table2, self.table3):
            keys = [(r["case"], r["model"], r["row"]) for r in rows]
            expected = [(BUILT_IN, m, row) for m in MODEL_LABELS for row in ROWS + (tables.AVG,)]
            self.assertEqual(sorted(keys), sorted(expected))
            self.assertEqual(len(keys), len(set(keys)))

    def test_avg_is_the_mean_of_the_rows(self):
        for rows in (self.table2, self.table3):
            names = [n for n in rows[0] if n not in tables.KEYS]
            for model in MODEL_LABELS:
                members = [r for r in rows if r["model"] == model and r["row"] in ROWS]
                avg = next(r for r in rows if r["model"] == model and r["row"] == tables.AVG)
                for name in names:
                    values = np.array([number(r[name]) for r in members])
                    expected = np.nanmean(values) if np.isfinite(values).any() else np.nan
                    np.testing.assert_allclose(number(avg[name]), expected, rtol=1e-12, atol=1e-15,
                                               err_msg=f"{model} {name}")

    def test_units_follow_the_column_names(self):
        # The same APE in m (metrics) shows as mm here: EDMP reproduces within 0.1 mm and 0.1°; movement_primitives
        # misses by a measurable amount in mm (its end error is tens of µm, far above the 1e-6 of a unit slip).
        rows = {(r["model"], r["row"]): r for r in self.table2}
        for label in tables.EDMP_LABELS:
            r = rows[(label, "R")]
            for name in ("ape_x_mm", "ape_y_mm", "ape_z_mm", "ape_theta_deg"):
                self.assertLess(abs(number(r[name])), 0.1, f"{label} R {name}")
            self.assertGreater(number(r["pccc_x"]), 0.999)
        mp = rows[(tables.MOVEMENT_PRIMITIVES, "R")]
        self.assertGreater(max(number(mp[n]) for n in ("ape_x_mm", "ape_y_mm", "ape_z_mm")), 1e-3)
        for r in self.table3:
            # Travel is from the start axis to the goal axis: a path that ends AAE short of the goal (EDMP as
            # published) is at least travel - AAE long (triangle inequality on the sphere).
            self.assertGreaterEqual(number(r["axis_arc_deg"]) + number(r["aae_deg"]) + 1e-6,
                                    number(r["axis_travel_deg"]),
                                    "a path on the sphere is at least as long as the geodesic between its ends")

    def test_edmp_as_published_misses_its_goals_by_the_papers_order(self):
        # No terminal projection: APE is what Eq. 8-9 leave at τ, of the paper's order (0.75-1.9 mm per axis,
        # AAE 0.16° in its Tables 2-3), where every library EDMP row is on its goal.
        from edmps_drake.experiments.models import EDMP_PUBLISHED

        table2 = {(r["model"], r["row"]): r for r in self.table2}
        table3 = {(r["model"], r["row"]): r for r in self.table3}
        for row in ROWS:
            ape = [number(table2[(EDMP_PUBLISHED, row)][n]) for n in ("ape_x_mm", "ape_y_mm", "ape_z_mm")]
            self.assertGreater(max(ape), 0.05, row)
            self.assertLess(max(ape), 20.0, row)
            self.assertGreater(number(table3[(EDMP_PUBLISHED, row)]["aae_deg"]), 0.01, row)
            self.assertLess(number(table3[(EDMP_PUBLISHED, row)]["aae_deg"]), 2.0, row)
            self.assertLess(number(table2[(tables.EDMP_TANGENT, row)]["ape_x_mm"]), 1e-6, row)

    def test_edmp_variants_share_theta_when_learned_in_the_scored_frame(self):
        # θ is one 1-D DMP in every axis system, so scored in the frame EDMP learned it in, the three variants'
        # θ columns agree; with the library's 'auto' frame (not the scored one) they differed by up to 0.07.
        rows = {(r["model"], r["row"]): r for r in self.table2}
        for row in ROWS:
            values = [number(rows[(label, row)]["pccc_theta"]) for label in tables.EDMP_LABELS]
            self.assertLess(max(values) - min(values), 1e-3, f"{row}: {values}")
        case = ExperimentContext(out=self.out, include_shared=False, progress=lambda m: None).cases[0]
        model = tables.fit_model(tables.EDMP_TANGENT, case)
        np.testing.assert_allclose(model.reference_quaternion_, case.frame_quaternion)

    def test_markdown_agrees_with_csv(self):
        for table, rows in ((2, self.table2), (3, self.table3)):
            text = (self.out / f"table{table}.md").read_text()
            lines = [line for line in text.splitlines() if line.startswith("| ") and not line.startswith("| Model")]
            self.assertEqual(len(lines), len(rows))
            columns = tables._columns(table)
            for line, row in zip(lines, rows):
                cells = [c.strip() for c in line.strip("|").split("|")]
                self.assertEqual(cells[:2], [row["model"], row["row"]])
                for cell, (name, _, fmt) in zip(cells[2:], columns):
                    value = number(row[name])
                    if not np.isfinite(value):
                        self.assertEqual(cell, "n/a")
                    else:
                        self.assertEqual(float(cell.rstrip("†")), float(f"{value:{fmt}}"), f"{name}: {cell}")

    def test_section_text_comes_from_the_numbers(self):
        self.assertEqual(self.section.key, "tables")
        self.assertEqual(len(self.section.tables), 2)
        self.assertEqual(set(self.section.files), {"table2.csv", "table2.md", "table3.csv", "table3.md"})
        text = " ".join(self.section.text)
        for label in tables.EDMP_LABELS:
            self.assertIn(f"{BUILT_IN}: {label} against", text)
        # The printed worst position APE is the largest Avg of the CSV, and names its model.
        averages = {r["model"]: np.mean([number(r[n]) for n in ("ape_x_mm", "ape_y_mm", "ape_z_mm")])
                    for r in self.table2 if r["row"] == tables.AVG}
        model = max(averages, key=averages.get)
        self.assertRegex(text, re.escape(f"worst {model} ({averages[model]:.3f} mm)"))
        self.assertTrue(any("tables: built-in scored" in m for m in self.messages))


class CompareTest(unittest.TestCase):
    def test_verdicts_respect_direction_and_tolerance(self):
        self.assertEqual(tables.compare(0.1, 0.5, lower=True, tolerance=0.01), "win")
        self.assertEqual(tables.compare(0.1, 0.5, lower=False, tolerance=0.01), "loss")
        self.assertEqual(tables.compare(0.5, 0.505, lower=False, tolerance=0.01), "tie")
        self.assertEqual(tables.compare(np.nan, 0.5, lower=True, tolerance=0.01), "n/a")

    def test_avg_skips_nan_cells(self):
        blank = {name: 1.0 for name, _, _ in tables._columns(3)}
        rows = [{**blank, "case": "c", "model": "m", "row": r, "pccr_x": v}
                for r, v in zip(ROWS, (1.0, np.nan, 0.5, 0.0))]
        rows += [{**blank, "case": "c", "model": "n", "row": r, "pccr_x": np.nan} for r in ROWS]
        averaged = tables.with_averages(rows)
        avg = {r["model"]: r["pccr_x"] for r in averaged if r["row"] == tables.AVG}
        self.assertAlmostEqual(avg["m"], 0.5)
        self.assertTrue(np.isnan(avg["n"]))
        markdown = tables.markdown(averaged, 3, "c")
        self.assertIn("0.5000†", markdown)


if __name__ == "__main__":
    unittest.main()
