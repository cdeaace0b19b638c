"""Fig. 5, the satisfactory region: the goal grid, the verdict, region_map.csv and the figure."""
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
from edmps_drake.experiments.models import EDMP_PUBLISHED, EDMP_TANGENT, MOVEMENT_PRIMITIVES, UDE


class SerialEngine:
    """The engine's map contract run in this process (the sweeps tests cover the Dask engine itself)."""

    def __init__(self):
        self.calls = []

    def map(self, function, items, name):
        self.calls.append((name, len(items)))
        return [function(item) for item in items]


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

    def test_verdict_thresholds_and_still_coordinates(self):
        one = np.radians(1.0)
        aae = np.array([0.5, 1.01, 0.5, 0.5, 0.5, 0.5]) * one
        ape_theta = np.array([0.5, 0.5, 1.01, 0.5, 0.5, 0.5]) * one
        pcc_r = np.array([[0.95, 0.99, 0.9], [1, 1, 1], [1, 1, 1], [np.nan, 0.92, 0.99],
                          [np.nan, 0.89, 0.99], [np.nan, np.nan, np.nan]])
        np.testing.assert_array_equal(region.satisfactory(aae, ape_theta, pcc_r),
                                      [True, False, False, True, False, False])

    def test_no_goals_is_rejected_by_name(self):
        with self.assertRaisesRegex(ValueError, "n must be a positive"):
            region.fibonacci_sphere(0)


@unittest.skipIf(matplotlib is None, "matplotlib and pandas are needed (pip install -e '.[experiments,plot]')")
class RegionRunTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.out = Path(cls.tmp.name)
        cls.ctx = ExperimentContext(cls.out, quick=False, progress=lambda message: None, include_shared=False)
        cls.ctx._engine = SerialEngine()
        cls.n_goals = 400
        cls.section = region.run(cls.ctx, labels=(EDMP_TANGENT, EDMP_PUBLISHED, UDE, MOVEMENT_PRIMITIVES),
                                 n_goals=cls.n_goals)
        cls.table = pd.read_csv(cls.out / region.CSV)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_csv_has_a_row_per_goal_and_the_printed_fractions(self):
        counts = self.table.groupby("model").size()
        self.assertEqual(counts[EDMP_TANGENT], self.n_goals)
        self.assertEqual(counts[MOVEMENT_PRIMITIVES], self.n_goals // region.MP_STRIDE)
        text = "\n".join(self.section.text)
        for model, rows in self.table.groupby("model"):
            with self.subTest(model=model):
                verdict = region.satisfactory(rows["aae_rad"].to_numpy(), rows["ape_theta_rad"].to_numpy(),
                                              rows[["pcc_r_x", "pcc_r_y", "pcc_r_z"]].to_numpy())
                np.testing.assert_array_equal(verdict, rows["satisfactory"].to_numpy())
                printed = re.search(re.escape(model) + r": ([\d,]+) of ([\d,]+) goal axes satisfactory \(([\d.]+) %",
                                    text)
                self.assertIsNotNone(printed, text)
                self.assertEqual(int(printed.group(1).replace(",", "")), int(verdict.sum()))
                self.assertEqual(int(printed.group(2).replace(",", "")), len(rows))
                self.assertEqual(printed.group(3), f"{100.0 * verdict.mean():.1f}")

    def test_the_demonstrated_goal_axis_is_satisfactory_and_the_map_is_not_everything(self):
        case = self.ctx.cases[0]
        _, _, goal_axis = region.demonstrated_axes(case.reference, case.frame_quaternion)
        axes = region.fibonacci_sphere(self.n_goals)
        nearest = int(np.argmax(axes @ goal_axis))
        rows = self.table[self.table.model == EDMP_TANGENT]
        self.assertTrue(rows[rows.goal == nearest].satisfactory.item())
        self.assertLess(rows.satisfactory.mean(), 0.9, "a grid over the whole sphere cannot all be satisfactory")
        self.assertLess(rows.aae_rad.max(), np.radians(1.0), "EDMP ends on its goal axis wherever it points")

    def test_edmp_as_published_is_mapped_from_its_own_reference_and_misses_its_goals(self):
        case = self.ctx.cases[0]
        rows = self.table[self.table.model == EDMP_PUBLISHED]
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
        again, _, _ = region.map_goals(case.fit_model(EDMP_PUBLISHED), case.reference_for(EDMP_PUBLISHED),
                                       case.frame_quaternion, axes, theta_g)
        np.testing.assert_allclose(again.aae, near.aae_rad.to_numpy()[:2], atol=1e-12)

    def test_looping_model_maps_its_subset_in_chunks_as_one_call_would(self):
        self.assertEqual(self.ctx._engine.calls[0][1], region.MP_CHUNKS)
        rows = self.table[self.table.model == MOVEMENT_PRIMITIVES]
        subset = region.subset_indices(self.n_goals, region.MP_STRIDE)
        np.testing.assert_array_equal(rows.goal, subset)
        case = self.ctx.cases[0]
        theta_g, _, _ = region.demonstrated_axes(case.reference, case.frame_quaternion)
        axes = region.fibonacci_sphere(self.n_goals)[subset]
        whole, verdict, _ = region.map_goals(case.fit_model(MOVEMENT_PRIMITIVES), case.reference,
                                             case.frame_quaternion, axes, theta_g)
        np.testing.assert_allclose(rows.aae_rad, whole.aae, atol=1e-12)
        # Beside its fraction: the whole-grid models' on the very same goals.
        tangent = self.table[self.table.model == EDMP_TANGENT].set_index("goal").satisfactory
        same = f"{EDMP_TANGENT} {100.0 * tangent.loc[subset].mean():.1f} %"
        self.assertIn(f"on the {len(subset):,} goals {MOVEMENT_PRIMITIVES} was mapped on, {same}",
                      "\n".join(self.section.text))
        np.testing.assert_array_equal(rows.satisfactory, verdict)

    def test_figure_written_as_png_and_svg_and_not_blank(self):
        self.assertEqual(self.section.figures, ["region_map_built_in.png"])
        png = self.out / self.section.figures[0]
        self.assertTrue(png.with_suffix(".svg").stat().st_size > 10_000)
        image = matplotlib.image.imread(png)
        self.assertGreater(image[..., :3].std(), 0.05)
        # Both verdict colours are drawn (green of the satisfied goals, grey of the others).
        pixels = image[..., :3].reshape(-1, 3)
        green = np.all(np.abs(pixels - np.array([0x2a, 0x9d, 0x3a]) / 255.0) < 0.05, axis=1)
        grey = np.all(np.abs(pixels - 0xc8 / 255.0) < 0.05, axis=1)
        self.assertGreater(green.sum(), 500)
        self.assertGreater(grey.sum(), 500)


if __name__ == "__main__":
    unittest.main()
