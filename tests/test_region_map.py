"""Fig. 5, the satisfactory region: the goal grid, the verdicts, region_map.csv and the figures.

The thresholds are written here from the paper (Fig. 5's caption: "-5° - 5° AAE and 0.8-1 PCCr") and
from the project's earlier stricter set, not imported from the module under test.
"""

import re
import tempfile
import unittest
from pathlib import Path

import numpy as np

try:
    import matplotlib
    import pandas as pd
except ImportError:  # the experiments extra
    matplotlib = pd = None

from edmps_drake.experiments import region
from edmps_drake.experiments.context import ExperimentContext
from edmps_drake.experiments.cases import BUILT_IN
from edmps_drake.experiments.models import EDMP_PUBLISHED, EDMP_TANGENT, MODEL_LABELS, MOVEMENT_PRIMITIVES, UDE

#: Fig. 5 (the paper): AAE within ±5° and PCCr in 0.8-1, on its one PCCr.
PAPER_AAE_MAX_DEG, PAPER_PCC_R_MIN = 5.0, 0.8
#: The project's stricter set: AAE and APE θ at most 1°, every moving per-coordinate PCCr at least 0.9.
STRICT_AAE_MAX_DEG, STRICT_APE_THETA_MAX_DEG, STRICT_PCC_R_MIN = 1.0, 1.0, 0.9


def paper_verdict(rows) -> np.ndarray:
    """The paper's Fig. 5 criteria on region_map.csv's columns (rows of one case × model)."""
    return (rows["aae_rad"].to_numpy() <= np.radians(PAPER_AAE_MAX_DEG)) & (rows["pcc_r"].to_numpy() >= PAPER_PCC_R_MIN)


def strict_verdict(rows) -> np.ndarray:
    pcc = rows[["pcc_r_x_project", "pcc_r_y_project", "pcc_r_z_project"]].to_numpy()
    moving = np.isfinite(pcc)
    return (
        (rows["aae_rad"].to_numpy() <= np.radians(STRICT_AAE_MAX_DEG))
        & (rows["ape_theta_rad"].to_numpy() <= np.radians(STRICT_APE_THETA_MAX_DEG))
        & np.all(~moving | (pcc >= STRICT_PCC_R_MIN), axis=1)
        & moving.any(axis=1)
    )


class SerialEngine:
    """The engine's map contract run in this process (the sweeps tests cover the Dask engine itself)."""

    def __init__(self):
        self.calls = []

    def map(self, function, items, name):
        self.calls.append((name, len(items)))
        return [function(item) for item in items]

    def submit(self, function, items, name):
        """SweepEngine.submit's contract (a sweep whose gather() gives the results), run here at once."""
        results = self.map(function, items, name)
        return type("Submitted", (), {"gather": lambda _: results})()


class GridAndVerdictTest(unittest.TestCase):
    def test_fibonacci_grid_covers_the_sphere_evenly(self):
        axes = region.fibonacci_sphere(4000)
        np.testing.assert_allclose(np.linalg.norm(axes, axis=1), 1.0, atol=1e-12)
        octants = np.unique((axes > 0) @ [1, 2, 4], return_counts=True)[1]
        self.assertEqual(len(octants), 8)
        self.assertLess(np.abs(octants / 500.0 - 1.0).max(), 0.03)
        # No two points nearly coincide: the nearest neighbour of each is at a similar distance.
        sample = axes[::40]
        nearest = np.sort(np.arccos(np.clip(sample @ axes.T, -1.0, 1.0)), axis=1)[:, 1]
        self.assertGreater(nearest.min(), 0.5 * nearest.mean())

    def test_paper_verdict_is_aae_within_5_degrees_and_pcc_r_at_least_0_8(self):
        deg = np.radians(1.0)
        aae = np.array([4.99, 5.01, 0.0, 0.0, 0.0]) * deg
        ape_theta = np.array([30.0, 0.0, 0.0, 0.0, 0.0]) * deg  # the angle is not among Fig. 5's bars
        pcc_r = np.array([[0.8], [0.99], [0.7999], [np.nan], [1.0]])
        np.testing.assert_array_equal(region.satisfactory(aae, ape_theta, pcc_r), [True, False, False, False, True])

    def test_strict_verdict_thresholds_and_still_coordinates(self):
        one = np.radians(1.0)
        aae = np.array([0.5, 1.01, 0.5, 0.5, 0.5, 0.5]) * one
        ape_theta = np.array([0.5, 0.5, 1.01, 0.5, 0.5, 0.5]) * one
        pcc_r = np.array(
            [
                [0.95, 0.99, 0.9],
                [1, 1, 1],
                [1, 1, 1],
                [np.nan, 0.92, 0.99],
                [np.nan, 0.89, 0.99],
                [np.nan, np.nan, np.nan],
            ]
        )
        np.testing.assert_array_equal(
            region.satisfactory(aae, ape_theta, pcc_r, region.STRICT_CRITERIA), [True, False, False, True, False, False]
        )

    def test_no_goals_is_rejected_by_name(self):
        with self.assertRaisesRegex(ValueError, "n must be a positive"):
            region.fibonacci_sphere(0)


@unittest.skipIf(matplotlib is None, "matplotlib and pandas are needed (pip install -e '.[experiments,plot]')")
class RegionRunTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.out = Path(cls.tmp.name)
        # Every case (UE-ADL when the shared data are here) and every model the models module lists.
        cls.ctx = ExperimentContext(cls.out, quick=False, progress=lambda message: None, include_shared=True)
        cls.ctx._engine = SerialEngine()
        cls.n_goals = 200
        cls.section = region.run(cls.ctx, n_goals=cls.n_goals)
        cls.table = pd.read_csv(cls.out / region.CSV)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def built_in(self, model):
        return self.table[(self.table.case == BUILT_IN) & (self.table.model == model)]

    def test_headline_fraction_recomputed_from_the_csv_with_the_papers_thresholds(self):
        counts = self.table.groupby(["case", "model"]).size()
        self.assertEqual(len(counts), len(self.ctx.cases) * len(MODEL_LABELS))
        self.assertEqual(counts[(BUILT_IN, EDMP_TANGENT)], self.n_goals)
        self.assertEqual(counts[(BUILT_IN, MOVEMENT_PRIMITIVES)], self.n_goals // region.MP_STRIDE)
        text = "\n".join(self.section.text)
        table = self.section.tables[0][1]
        for (case, model), rows in self.table.groupby(["case", "model"]):
            with self.subTest(case=case, model=model):
                verdict = paper_verdict(rows)
                np.testing.assert_array_equal(verdict, rows["satisfactory"].to_numpy())
                printed = re.search(
                    re.escape(f"{case}, {model}: ") + r"([\d,]+) of ([\d,]+) goal axes satisfactory "
                    r"by the paper's criteria \(([\d.]+) %",
                    text,
                )
                self.assertIsNotNone(printed, text)
                self.assertEqual(int(printed.group(1).replace(",", "")), int(verdict.sum()))
                self.assertEqual(int(printed.group(2).replace(",", "")), len(rows))
                self.assertEqual(printed.group(3), f"{100.0 * verdict.mean():.1f}")
                self.assertIn(f"| {case} | {model} |", table)
                self.assertRegex(
                    table,
                    re.escape(f"| {case} | {model} |") + r"[^\n]*\| " + re.escape(f"{100.0 * verdict.mean():.1f} %"),
                )

    def test_stricter_set_recomputed_from_the_csv(self):
        text = "\n".join(self.section.text)
        for (case, model), rows in self.table.groupby(["case", "model"]):
            with self.subTest(model=model):
                verdict = strict_verdict(rows)
                np.testing.assert_array_equal(verdict, rows["satisfactory_strict"].to_numpy())
                self.assertIn(f"{case}, {model}: ", text)
                self.assertRegex(
                    text,
                    re.escape(f"{case}, {model}: ")
                    + r".*by the project's stricter set "
                    + re.escape(f"{int(verdict.sum()):,} ({100.0 * verdict.mean():.1f} %"),
                )

    def test_where_each_goal_lies_and_the_far_hemisphere_count(self):
        case = self.ctx.cases[0]
        _, start_axis, goal_axis = region.demonstrated_axes(case.reference, case.frame_quaternion)
        rows = self.built_in(EDMP_TANGENT)
        axes = rows[["axis_x", "axis_y", "axis_z"]].to_numpy()
        np.testing.assert_allclose(rows.from_goal_rad, np.arccos(np.clip(axes @ goal_axis, -1, 1)), atol=1e-6)
        np.testing.assert_allclose(rows.travel_rad, np.arccos(np.clip(axes @ start_axis, -1, 1)), atol=1e-6)
        np.testing.assert_array_equal(rows.far_hemisphere, axes @ goal_axis < 0.0)
        far = int((rows.satisfactory & rows.far_hemisphere).sum())
        self.assertIn(
            f"{EDMP_TANGENT} {far:,} of its {int(rows.satisfactory.sum()):,} satisfactory goals",
            "\n".join(self.section.text),
        )

    def test_the_demonstrated_goal_axis_is_satisfactory_and_the_map_is_not_everything(self):
        case = self.ctx.cases[0]
        _, _, goal_axis = region.demonstrated_axes(case.reference, case.frame_quaternion)
        axes = region.fibonacci_sphere(self.n_goals)
        nearest = int(np.argmax(axes @ goal_axis))
        rows = self.built_in(EDMP_TANGENT)
        self.assertTrue(rows[rows.goal == nearest].satisfactory.item())
        self.assertLess(rows.satisfactory_strict.mean(), 0.9, "the stricter set does not cover the whole sphere")
        self.assertLess(rows.aae_rad.max(), np.radians(1.0), "EDMP ends on its goal axis wherever it points")
        ude = self.built_in(UDE)
        self.assertLess(ude.satisfactory.mean(), 0.9, "Ude's map by the paper's criteria is not the whole sphere")

    def test_edmp_as_published_is_mapped_from_its_own_reference_and_misses_its_goals(self):
        case = self.ctx.cases[0]
        rows = self.built_in(EDMP_PUBLISHED)
        self.assertEqual(len(rows), self.n_goals)
        # Near the demonstrated goal axis it ends close to, not on, the goal (no terminal projection).
        _, _, goal_axis = region.demonstrated_axes(case.reference_for(EDMP_PUBLISHED), case.frame_quaternion)
        near = rows[region.fibonacci_sphere(self.n_goals)[rows.goal] @ goal_axis > np.cos(np.radians(20.0))]
        self.assertGreater(len(near), 3)
        self.assertTrue((near.aae_rad > np.radians(0.005)).all())
        self.assertTrue((near.aae_rad < np.radians(3.0)).all())
        self.assertGreater(near[["ape_x_m", "ape_y_m", "ape_z_m"]].to_numpy().max(), 1e-5)
        # The goals keep its reference's θ_g and goal position, so one generalization recomputes a row.
        theta_g, _, _ = region.demonstrated_axes(case.reference_for(EDMP_PUBLISHED), case.frame_quaternion)
        axes = region.fibonacci_sphere(self.n_goals)[near.goal.to_numpy()[:2]]
        again, _, _ = region.map_goals(
            case.fit_model(EDMP_PUBLISHED), case.reference_for(EDMP_PUBLISHED), case.frame_quaternion, axes, theta_g
        )
        np.testing.assert_allclose(again.aae, near.aae_rad.to_numpy()[:2], atol=1e-12)

    def test_looping_model_maps_its_subset_in_chunks_as_one_call_would(self):
        self.assertEqual(self.ctx._engine.calls[0][1], region.MP_CHUNKS)
        rows = self.built_in(MOVEMENT_PRIMITIVES)
        subset = region.subset_indices(self.n_goals, region.MP_STRIDE)
        np.testing.assert_array_equal(rows.goal, subset)
        case = self.ctx.cases[0]
        theta_g, _, _ = region.demonstrated_axes(case.reference, case.frame_quaternion)
        axes = region.fibonacci_sphere(self.n_goals)[subset]
        whole, _, _ = region.map_goals(
            case.fit_model(MOVEMENT_PRIMITIVES), case.reference, case.frame_quaternion, axes, theta_g
        )
        np.testing.assert_allclose(rows.aae_rad, whole.aae, atol=1e-12)
        np.testing.assert_allclose(rows.pcc_r, whole.pcc_r[:, 0], atol=1e-12)
        # Beside its fraction: the whole-grid models' on the very same goals.
        tangent = self.built_in(EDMP_TANGENT).set_index("goal").satisfactory
        same = f"{EDMP_TANGENT} {100.0 * tangent.loc[subset].mean():.1f} %"
        self.assertIn(
            f"on the {len(subset):,} goals {MOVEMENT_PRIMITIVES} was mapped on, by the paper's criteria, {same}",
            "\n".join(self.section.text),
        )
        # The verdict by Fig. 5's thresholds as written here, not by the function that wrote the column.
        np.testing.assert_array_equal(rows.satisfactory, paper_verdict(rows))

    def test_figure_written_as_png_and_svg_and_not_blank(self):
        self.assertEqual(self.section.figures[0], "region_map_built_in.png")
        self.assertEqual(self.section.figures[-1], "region_hemisphere.png")
        self.assertTrue((self.out / "region_hemisphere.svg").stat().st_size > 10_000)
        png = self.out / self.section.figures[0]
        self.assertTrue(png.with_suffix(".svg").stat().st_size > 10_000)
        image = matplotlib.image.imread(png)
        self.assertGreater(image[..., :3].std(), 0.05)
        # Both verdict colours are drawn (green of the satisfied goals, grey of the others).
        pixels = image[..., :3].reshape(-1, 3)
        green = np.all(np.abs(pixels - np.array([0x2A, 0x9D, 0x3A]) / 255.0) < 0.05, axis=1)
        grey = np.all(np.abs(pixels - 0xC8 / 255.0) < 0.05, axis=1)
        self.assertGreater(green.sum(), 500)
        self.assertGreater(grey.sum(), 500)


class PathShapeTest(unittest.TestCase):
    def test_turn_back_of_known_paths(self):
        t = np.linspace(0.0, 1.0, 101)[:, None]
        one_way = np.hstack([t, 2 * t, np.zeros_like(t)])
        # x goes 0 -> 1 -> 0.5: range 1, net 0.5, so half its range turns back; y there and back: all of it.
        back = np.hstack([np.where(t < 0.5, 2 * t, 1.5 - t), np.sin(np.pi * t), t])
        np.testing.assert_allclose(region._turn_back(one_way), [0.0, 0.0, 0.0], atol=1e-12)
        np.testing.assert_allclose(region._turn_back(back), [0.5, 1.0, 0.0], atol=1e-2)

    def test_a_geodesic_path_is_as_long_as_its_travel(self):
        case = ExperimentContext(Path("."), progress=lambda m: None, include_shared=False).cases[0]
        _, start_axis, goal_axis = region.demonstrated_axes(case.reference, case.frame_quaternion)
        # Goals far from the start: EDMP's axis path is close to the geodesic there (ratio near 1), and a
        # path on the sphere is never shorter than the geodesic between its ends.
        axes = region.fibonacci_sphere(200)
        far = axes[axes @ goal_axis < -0.5][:20]
        shapes = region.path_shapes(case, EDMP_TANGENT, far)
        self.assertTrue(np.all(shapes.ratio >= 1.0 - 1e-6))
        self.assertLess(np.median(shapes.ratio), 1.2)
        self.assertEqual(shapes.turn_back.shape, (len(far), 3))


if __name__ == "__main__":
    unittest.main()
