"""Tables 2 and 3 of the experiments (edmps_drake.experiments.tables), on the built-in case only."""

from __future__ import annotations

import csv
import importlib.util
import re
import tempfile
import unittest
from pathlib import Path
from unittest import mock

import numpy as np

from edmps_drake.experiments import MODEL_LABELS, ExperimentContext
from edmps_drake.experiments import models, published, tables
from edmps_drake.experiments.cases import BUILT_IN, ROWS
from edmps_drake.experiments.models import EDMP_LABELS

HAS_MP = importlib.util.find_spec("movement_primitives") is not None
PAPER_TEXT = Path("/work/shared/paper/000_40f6da40b4670b6b.txt")

#: The paper's Avg rows (Liao et al. 2022, Table 2 and Table 3), typed from the paper.
PAPER_TABLE2_AVG = {
    "ape_theta_deg": 0.0402,
    "rpe_theta": 0.0035,
    "pccc_theta": 0.9979,
    "aae_deg": 0.1570,
    "pccr": 0.9944,
}
PAPER_TABLE3_AVG = {
    "ape_x_mm": 1.3155,
    "ape_y_mm": 1.8865,
    "ape_z_mm": 0.7528,
    "rpe_x": 0.0032,
    "rpe_y": 0.1393,
    "rpe_z": 0.0034,
    "pccc_x": 0.9976,
    "pccc_y": 0.9289,
    "pccc_z": 0.9999,
}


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

    def test_every_model_has_every_row_and_the_case_ends_with_the_paper(self):
        for rows in (self.table2, self.table3):
            keys = [(r["case"], r["model"], r["row"]) for r in rows]
            expected = [(BUILT_IN, m, row) for m in MODEL_LABELS for row in ROWS + (tables.AVG,)]
            self.assertEqual(sorted(keys), sorted(expected + [(BUILT_IN, tables.PAPER_MODEL, tables.AVG)]))
            self.assertEqual(len(keys), len(set(keys)))
            self.assertEqual(keys[-1], (BUILT_IN, tables.PAPER_MODEL, tables.AVG))

    def test_columns_are_the_papers(self):
        # The paper's Table 2 (orientation): angle-quaternion APE, RPE, PCCc and axis-quaternion AAE, PCCr (one
        # column); its Table 3 (positions): APE, RPE, PCCc, each per x-, y-, z-axis.
        self.assertEqual(list(self.table2[0])[3:8], ["ape_theta_deg", "rpe_theta", "pccc_theta", "aae_deg", "pccr"])
        self.assertEqual(
            list(self.table3[0])[3:],
            ["ape_x_mm", "ape_y_mm", "ape_z_mm", "rpe_x", "rpe_y", "rpe_z", "pccc_x", "pccc_y", "pccc_z"],
        )
        text = (self.out / "table2.md").read_text()
        self.assertRegex(text, r"\| APE θ \(deg\) \| RPE θ \| PCCc θ \| AAE \(deg\) \| PCCr \|")
        self.assertNotIn("PCCr x", text)
        self.assertIn("PCCr x", (self.out / "table_project.md").read_text())

    def test_paper_row_holds_the_published_values(self):
        for rows, expected in ((self.table2, PAPER_TABLE2_AVG), (self.table3, PAPER_TABLE3_AVG)):
            paper = next(r for r in rows if r["model"] == tables.PAPER_MODEL)
            for name, value in expected.items():
                self.assertEqual(number(paper[name]), value, name)
        self.assertIn("| 0.0402‡ | 0.0035 | 0.9979 | 0.1570 | 0.9944 |", (self.out / "table2.md").read_text())
        self.assertIn(
            "| 1.3155 | 1.8865 | 0.7528 | 0.0032 | 0.1393 | 0.0034 | 0.9976 | 0.9289 | 0.9999 |",
            (self.out / "table3.md").read_text(),
        )

    def test_rpe_is_the_end_error_over_the_generalized_extent(self):
        # Eq. 29 on a row with a measurable end error: regenerate movement_primitives' G2 and divide by hand.
        case = ExperimentContext(out=self.out, include_shared=False, progress=lambda m: None).cases[0]
        reference, goal = case.reference, case.goals["G2"]
        out = tables.fit_model(tables.MOVEMENT_PRIMITIVES, case).generalize(
            goal, reference.start_pose, reference.duration, float(np.median(np.diff(reference.t)))
        )
        row = next(r for r in self.table3 if r["model"] == tables.MOVEMENT_PRIMITIVES and r["row"] == "G2")
        inside = out.t - out.t[0] <= reference.duration + 1e-9
        for j, a in enumerate("xyz"):
            path = out.position[inside, j]
            self.assertGreater(abs(path[-1] - goal[0][j]), 1e-6)
            self.assertAlmostEqual(number(row[f"rpe_{a}"]), abs(path[-1] - goal[0][j]) / np.ptp(path), places=12)

    def test_avg_is_the_mean_of_the_rows(self):
        for rows in (self.table2, self.table3):
            names = [n for n in rows[0] if n not in tables.KEYS]
            for model in MODEL_LABELS:
                members = [r for r in rows if r["model"] == model and r["row"] in ROWS]
                avg = next(r for r in rows if r["model"] == model and r["row"] == tables.AVG)
                for name in names:
                    values = np.array([number(r[name]) for r in members])
                    expected = np.nanmean(values) if np.isfinite(values).any() else np.nan
                    np.testing.assert_allclose(
                        number(avg[name]), expected, rtol=1e-12, atol=1e-15, err_msg=f"{model} {name}"
                    )

    def test_units_follow_the_column_names(self):
        # The same APE in m (metrics) shows as mm here: EDMP reproduces within 0.1 mm and 0.1°; movement_primitives
        # misses by a measurable amount in mm (its end error is tens of µm, far above the 1e-6 of a unit slip).
        rows = {(r["model"], r["row"]): {**r, **r3} for r, r3 in zip(self.table2, self.table3)}
        for label in EDMP_LABELS:
            r = rows[(label, "R")]
            for name in ("ape_x_mm", "ape_y_mm", "ape_z_mm", "ape_theta_deg"):
                self.assertLess(abs(number(r[name])), 0.1, f"{label} R {name}")
            self.assertGreater(number(r["pccc_x"]), 0.999)
        mp = rows[(tables.MOVEMENT_PRIMITIVES, "R")]
        self.assertGreater(max(number(mp[n]) for n in ("ape_x_mm", "ape_y_mm", "ape_z_mm")), 1e-3)
        for r in self.table2[:-1]:
            # Travel is from the start axis to the goal axis: a path that ends AAE short of the goal (EDMP as
            # published) is at least travel - AAE long (triangle inequality on the sphere).
            self.assertGreaterEqual(
                number(r["axis_arc_deg"]) + number(r["aae_deg"]) + 1e-6,
                number(r["axis_travel_deg"]),
                "a path on the sphere is at least as long as the geodesic between its ends",
            )

    def test_edmp_as_published_misses_its_goals_by_the_papers_order(self):
        # No terminal projection: APE is what Eq. 8-9 leave at τ, of the paper's order (0.75-1.9 mm per axis,
        # AAE 0.16° in its Tables 2-3), where every library EDMP row is on its goal.
        from edmps_drake.experiments.models import EDMP_PUBLISHED

        table2 = {(r["model"], r["row"]): r for r in self.table2}
        table3 = {(r["model"], r["row"]): r for r in self.table3}
        for row in ROWS:
            ape = [number(table3[(EDMP_PUBLISHED, row)][n]) for n in ("ape_x_mm", "ape_y_mm", "ape_z_mm")]
            self.assertGreater(max(ape), 0.05, row)
            self.assertLess(max(ape), 20.0, row)
            self.assertGreater(number(table2[(EDMP_PUBLISHED, row)]["aae_deg"]), 0.01, row)
            self.assertLess(number(table2[(EDMP_PUBLISHED, row)]["aae_deg"]), 2.0, row)
            self.assertLess(number(table3[(tables.EDMP_TANGENT, row)]["ape_x_mm"]), 1e-6, row)

    def test_edmp_variants_share_theta_when_learned_in_the_scored_frame(self):
        # θ is one 1-D DMP in every axis system, so scored in the frame EDMP learned it in, the three variants'
        # θ columns agree; with the library's 'auto' frame (not the scored one) they differed by up to 0.07.
        rows = {(r["model"], r["row"]): r for r in self.table2}
        for row in ROWS:
            values = [number(rows[(label, row)]["pccc_theta"]) for label in EDMP_LABELS]
            self.assertLess(max(values) - min(values), 1e-3, f"{row}: {values}")
        case = ExperimentContext(out=self.out, include_shared=False, progress=lambda m: None).cases[0]
        model = tables.fit_model(tables.EDMP_TANGENT, case)
        np.testing.assert_allclose(model.reference_quaternion_, case.frame_quaternion)

    def test_markdown_agrees_with_csv(self):
        for table, rows in ((2, self.table2), (3, self.table3)):
            text = (self.out / f"table{table}.md").read_text()
            # The per-case block (after the Avg-only block of every case).
            block = text.split(f", {BUILT_IN}\n")[1]
            lines = [line for line in block.splitlines() if line.startswith("| ") and not line.startswith("| Model")]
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
                        self.assertEqual(float(cell.rstrip("†‡")), float(f"{value:{fmt}}"), f"{name}: {cell}")

    def test_section_text_comes_from_the_numbers(self):
        self.assertEqual(self.section.key, "tables")
        # Avg-beside-the-paper of Tables 2 and 3 first, then the per-case tables, then the project's variants.
        captions = [caption for caption, _ in self.section.tables]
        self.assertEqual(len(captions), 5)
        self.assertTrue(captions[0].startswith("Table 2") and "beside the paper's published Avg" in captions[0])
        self.assertTrue(captions[2].startswith("Table 3") and "beside the paper's published Avg" in captions[2])
        self.assertIn("not the paper's", captions[4])
        self.assertEqual(
            set(self.section.files),
            {f"{stem}.{ext}" for stem in ("table2", "table3", "table_project") for ext in ("csv", "md")},
        )
        text = " ".join(self.section.text)
        for label in EDMP_LABELS:
            self.assertIn(f"{BUILT_IN}: {label} against", text)
            self.assertIn(f"{BUILT_IN}: {label} Avg beside the paper's published Avg", text)
        self.assertIn("AAE 0.0000° vs 0.1570°", text)
        self.assertIn("the paper's own Avg misses RPE y", text, "its y RPE 0.1393 is above its own bar 0.005")
        # The printed worst position APE is the largest Avg of the CSV, and names its model.
        averages = {
            r["model"]: np.mean([number(r[n]) for n in ("ape_x_mm", "ape_y_mm", "ape_z_mm")])
            for r in self.table3
            if r["row"] == tables.AVG and r["model"] != tables.PAPER_MODEL
        }
        model = max(averages, key=averages.get)
        self.assertRegex(text, re.escape(f"worst {model} ({averages[model]:.3f} mm)"))
        self.assertTrue(any("tables: built-in scored" in m for m in self.messages))


class WarningsTextTest(unittest.TestCase):
    def test_the_warnings_of_the_generalizations_are_named_per_model_and_row(self):
        from edmps_drake.dmp import MissedGoalWarning
        from edmps_drake.experiments.cases import load_cases

        case = load_cases(progress=lambda message: None, include_shared=False)[0]
        label = models.EDMP_PAPER
        rows = tables.score_case(case, [label, models.EDMP_TANGENT])
        # The paper axis system is not constrained at τ: its rows that miss by more than 0.05° must say so.
        missed = [r["row"] for r in rows if r["model"] == label and r["aae_deg"] > 0.05]
        named = [r["row"] for r in rows if r["model"] == label and MissedGoalWarning.__name__ in r["warnings"]]
        self.assertEqual(named, missed)
        self.assertTrue(all(r["warnings"] == [] for r in rows if r["model"] == models.EDMP_TANGENT))
        text = " ".join(tables.warnings_text(tables.with_averages(rows)))
        if missed:
            self.assertIn(f"{label}: MissedGoalWarning on {', '.join(missed)}", text)
        self.assertNotIn(f"{models.EDMP_TANGENT}:", text)


class ModelListTest(unittest.TestCase):
    def test_the_tables_score_whatever_the_models_module_lists(self):
        case = ExperimentContext(out=Path("."), include_shared=False, progress=lambda m: None).cases[0]
        listed = (models.EDMP_TANGENT, models.UDE)
        with mock.patch.object(models, "MODEL_LABELS", listed):
            rows = tables.score_case(case)
        self.assertEqual(list(dict.fromkeys(r["model"] for r in rows)), list(listed))


class PublishedValuesTest(unittest.TestCase):
    @unittest.skipIf(not PAPER_TEXT.is_file(), "the paper's text is not here")
    def test_published_constants_are_the_papers_tables(self):
        # Read Tables 2 and 3 from the paper's text (tab-separated rows R, G_1-G_3, Avg) and compare.
        text = PAPER_TEXT.read_text()
        for title, table, names in (
            ("Table 2 Reachability", published.TABLE2, tables._columns(2)[:5]),
            ("Table 3 Reachability", published.TABLE3, tables._columns(3)),
        ):
            block = text[text.index(title) :]
            for row in published.ROWS:
                label = row.replace("G", "G_") if row.startswith("G") else row
                line = next(ln for ln in block.splitlines() if ln.split("\t")[0].strip() == label)
                values = [float(v) for v in line.split("\t")[1:] if v.strip()]
                self.assertEqual(values, [table[row][name] for name, _, _ in names], f"{title} {row}")

    def test_the_criteria_are_the_papers(self):
        # Fig. 5: "-5° - 5° AAE and 0.8-1 PCCr"; Sec. 2.4: RPE below 0.005, APE within ±5°, PCCs above 0.8.
        self.assertEqual((published.FIG5_AAE_MAX_DEG, published.FIG5_PCC_R_MIN), (5.0, 0.8))
        self.assertEqual(
            (published.SEC2C_RPE_MAX, published.SEC2C_APE_MAX_DEG, published.SEC2C_PCC_MIN), (0.005, 5.0, 0.8)
        )


class CompareTest(unittest.TestCase):
    def test_verdicts_respect_direction_and_tolerance(self):
        self.assertEqual(tables.compare(0.1, 0.5, lower=True, tolerance=0.01), "win")
        self.assertEqual(tables.compare(0.1, 0.5, lower=False, tolerance=0.01), "loss")
        self.assertEqual(tables.compare(0.5, 0.505, lower=False, tolerance=0.01), "tie")
        self.assertEqual(tables.compare(np.nan, 0.5, lower=True, tolerance=0.01), "n/a")

    def test_avg_skips_nan_cells(self):
        blank = {name: 1.0 for name, _, _ in tables._columns(2)}
        rows = [
            {**blank, "case": "c", "model": "m", "row": r, "pccr": v} for r, v in zip(ROWS, (1.0, np.nan, 0.5, 0.0))
        ]
        rows += [{**blank, "case": "c", "model": "n", "row": r, "pccr": np.nan} for r in ROWS]
        averaged = tables.with_averages(rows)
        avg = {r["model"]: r["pccr"] for r in averaged if r["row"] == tables.AVG}
        self.assertAlmostEqual(avg["m"], 0.5)
        self.assertTrue(np.isnan(avg["n"]))
        markdown = tables.markdown(averaged, 2, "c")
        self.assertIn("0.5000†", markdown)

    def test_sec_2_4_bars(self):
        # Literal from the paper: RPE below 0.005, angle errors within ±5°, PCCc and PCCr above 0.8.
        good = {**PAPER_TABLE2_AVG, **PAPER_TABLE3_AVG, "rpe_y": 0.0049}
        self.assertTrue(all(tables.satisfactory_by_sec_2_4(good).values()))
        for name, value, bar in (
            ("rpe_x", 0.005, "RPE x"),
            ("ape_theta_deg", 5.01, "θ APE"),
            ("aae_deg", 5.01, "AAE"),
            ("pccc_theta", 0.8, "PCCc θ"),
            ("pccr", 0.8, "PCCr"),
        ):
            verdict = tables.satisfactory_by_sec_2_4({**good, name: value})
            self.assertEqual([k for k, v in verdict.items() if not v], [bar])


if __name__ == "__main__":
    unittest.main()
