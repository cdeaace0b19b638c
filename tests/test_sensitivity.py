"""The sensitivity study: its indicators, its verdicts, its recommendation and the stage on a two-worker cluster."""

from __future__ import annotations

import tempfile
import unittest
from pathlib import Path
from unittest import mock

import numpy as np

try:
    import dask.distributed
    import pandas as pd
except ImportError:  # the experiments extra is not installed
    dask = pd = None
try:
    import matplotlib

    matplotlib.use("Agg")
except ImportError:
    matplotlib = None

from edmps_drake.experiments import sensitivity as S
from edmps_drake.experiments.cases import load_cases
from edmps_drake.math import quaternion as quat
from edmps_drake.trajectory import PoseTrajectory

_NEEDS = "needs pandas and dask.distributed (pip install -e '.[experiments]')"


class IndicatorsTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.experiment_case = load_cases(progress=lambda message: None, include_shared=False)[0]
        cls.case = S.CaseSpec.of(cls.experiment_case)
        cls.reference = cls.case.reference

    def point(self, system, n_basis, alpha=None):
        alpha = S.DEFAULT_ALPHA[system] if alpha is None else alpha
        return S.evaluate_point(self.case, self.reference, S.GridPoint(system, n_basis, alpha))

    def test_reproduction_error_shrinks_from_5_to_25_rbfs_in_every_system(self):
        for system in S.SYSTEMS:
            with self.subTest(system=system):
                error = S.INDICATORS[system][0][0]
                coarse, default = self.point(system, 5), self.point(system, S.DEFAULT_N_BASIS)
                self.assertTrue(coarse["fit_ok"] and default["fit_ok"])
                # Five RBFs cannot follow the demonstration: several times the error of 25.
                self.assertGreater(coarse[error], 3.0 * default[error])
                self.assertGreater(default[error], 0.0)

    def test_a_task_of_one_row_holds_every_alpha_of_one_system_and_rbf_count(self):
        points = S.grid(quick=False)
        chunks = S.tasks([self.experiment_case], points, len(S.FULL_ALPHA))
        self.assertEqual(len(chunks), len(S.SYSTEMS) * len(S.FULL_N_BASIS))
        for _, chunk in chunks:
            self.assertEqual(len({(p.system, p.n_basis) for p in chunk}), 1)
            self.assertEqual(tuple(p.alpha for p in chunk), S.FULL_ALPHA)

    def test_more_rbfs_than_samples_is_a_recorded_fit_failure_not_an_exception(self):
        n_basis = self.reference.n_samples + 1
        row = self.point("theta", n_basis)
        self.assertFalse(row["fit_ok"])
        self.assertIn(f"{n_basis} basis functions", row["error"])
        self.assertNotIn("rep_rms_theta_deg", row)  # no numbers for a model that does not exist

    def test_every_rollout_ends_on_its_goal_so_the_end_error_cannot_rank_grid_points(self):
        rows = [self.point("position", n, a) for n in (5, 50) for a in (1.0, 50.0)]
        ends = np.array([[r["ape_max_position_mm"], r["ape_max_theta_deg"], r["aae_max_deg"]] for r in rows])
        errors = np.array([r["rep_rms_position_mm"] for r in rows])
        self.assertLess(ends.max(), 1e-6)
        self.assertGreater(errors.max() / errors.min(), 10.0)  # while the reproduction error does rank them

    def test_reproduction_errors_measure_a_known_offset_per_system(self):
        ref = self.reference.relative_to(self.case.frame_quaternion)
        # 2 mm along x and 0.5° more θ about the same axis: 2 mm, 0.5°, 0° exactly.
        moved = PoseTrajectory(
            ref.t, ref.position + [2e-3, 0.0, 0.0], quat.from_angle_axis(ref.angle + np.radians(0.5), ref.axis)
        )
        theta, axis = S._angle_axis_like(moved, ref.angle[0], ref.axis[0], ref.quaternion[0])
        errors = S._reproduction_errors(ref, moved, theta, axis)
        self.assertAlmostEqual(errors["rep_rms_position_mm"], 2.0, places=6)
        self.assertAlmostEqual(errors["rep_rms_theta_deg"], 0.5, places=6)
        self.assertLess(errors["rep_rms_axis_deg"], 1e-5)
        # The same rotations written as -q (here via (-θ, -v)) are the same reproduction.
        flipped = PoseTrajectory(
            ref.t, moved.position, -quat.from_angle_axis(-(ref.angle + np.radians(0.5)), -ref.axis)
        )
        theta, axis = S._angle_axis_like(flipped, ref.angle[0], ref.axis[0], ref.quaternion[0])
        self.assertAlmostEqual(S._reproduction_errors(ref, flipped, theta, axis)["rep_rms_theta_deg"], 0.5, places=6)


@unittest.skipIf(pd is None, _NEEDS)
class VerdictsTest(unittest.TestCase):
    @staticmethod
    def frame(changes):
        """Five position points of one case; the first reproduces best."""
        rows = []
        for k, n in enumerate((50, 25, 15, 10, 5)):
            rows.append(
                {
                    "case": "c",
                    "system": "position",
                    "n_basis": n,
                    "alpha": 25.0,
                    "fit_ok": True,
                    "warnings": 0,
                    "rep_rms_position_mm": 0.01 * (k + 1),
                    "pcc_position_min": 0.9,
                    "peak_position_ratio": 1.3,
                    "is_default": n == S.DEFAULT_N_BASIS,
                }
            )
        frame = pd.DataFrame(rows)
        for (index, column), value in changes.items():
            frame.loc[index, column] = value
        return frame

    def test_each_criterion_names_the_point_that_fails_it(self):
        frame = self.frame(
            {
                (1, "warnings"): 2,
                (2, "rep_rms_position_mm"): 1.5,
                (3, "pcc_position_min"): 0.9 - 2 * S.PCC_MARGIN,
                (4, "peak_position_ratio"): 1.3 * (1 - 2 * S.PEAK_MARGIN),
            }
        )
        self.assertEqual(list(S.verdicts(frame)), ["good", "warning", "reproduction", "similarity", "peak rate"])

    def test_failed_fits_are_judged_failures_and_do_not_become_the_reference(self):
        frame = self.frame({(0, "fit_ok"): False, (0, "rep_rms_position_mm"): np.nan, (2, "peak_position_ratio"): 2.0})
        verdicts = list(S.verdicts(frame))
        self.assertEqual(verdicts[0], "fit fails")
        # The reference is now the 25-RBF point: 2.0 is 54 % above its peak ratio.
        self.assertEqual(verdicts[1:], ["good", "peak rate", "good", "good"])

    def test_recommendation_follows_the_data_not_the_defaults(self):
        def table(good_n):
            return pd.DataFrame([[n in good_n] * 2 for n in (10, 25, 50)], index=[10, 25, 50], columns=[5.0, 25.0])

        tables = {"position": table({50}), "theta": table({25, 50}), "axis": table({10, 50})}
        tables["theta"].loc[50, 5.0] = False  # at 50 RBFs only α_θ = 25 is good for θ
        n_basis, alphas = S.recommend(tables)
        self.assertEqual((n_basis, alphas["theta"]), (50, 25.0))
        self.assertIn("not the library's defaults", S.describe_recommendation((n_basis, alphas)))
        self.assertEqual(S.recommend({s: table(set()) for s in S.SYSTEMS})[0], None)


@unittest.skipIf(pd is None or matplotlib is None, _NEEDS + " and matplotlib")
class HeatMapTest(unittest.TestCase):
    def test_the_default_cell_is_outlined(self):
        import matplotlib.pyplot as plt
        from matplotlib.patches import Rectangle

        alphas = (1.0, S.DEFAULT_ALPHA["theta"], 50.0)
        table = pd.DataFrame(np.zeros((3, 3)), index=[5, S.DEFAULT_N_BASIS, 100], columns=alphas)
        figure, axes = plt.subplots()
        S._grid_axes(axes, table, "theta", "θ")
        outlines = [p for p in axes.patches if isinstance(p, Rectangle)]
        plt.close(figure)
        self.assertEqual([(p.get_x(), p.get_y()) for p in outlines], [(0.5, 0.5)])  # column 1, row 1


@unittest.skipIf(pd is None or matplotlib is None, _NEEDS + " and matplotlib")
class SensitivityStageTest(unittest.TestCase):
    """The stage on the built-in case, a tiny grid and a two-worker LocalCluster."""

    N_BASIS = (5, S.DEFAULT_N_BASIS, 100)  # 100 > the built-in reference's 95 samples: fails
    ALPHA = (1.0, 5.0, 25.0)

    @classmethod
    def setUpClass(cls):
        from edmps_drake.experiments import ExperimentContext

        cls.tmp = tempfile.TemporaryDirectory()
        cls.out = Path(cls.tmp.name)
        cls.messages = []
        ctx = ExperimentContext(
            out=cls.out, quick=True, include_shared=False, n_workers=2, progress=cls.messages.append
        )
        try:
            with mock.patch.object(S, "QUICK_N_BASIS", cls.N_BASIS), mock.patch.object(S, "QUICK_ALPHA", cls.ALPHA):
                cls.section = S.run(ctx)
            cls.workers = ctx.engine.n_running_workers
        finally:
            ctx.close()
        cls.frame = pd.read_parquet(cls.out / "sensitivity.parquet")

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_the_parquet_holds_every_grid_point_once(self):
        self.assertEqual(self.workers, 2)
        keys = set(zip(self.frame["system"], self.frame["n_basis"], self.frame["alpha"]))
        expected = {(s, n, a) for s in S.SYSTEMS for n in self.N_BASIS for a in self.ALPHA}
        self.assertEqual(keys, expected)
        self.assertEqual(len(self.frame), len(expected))
        self.assertEqual(self.section.files, ["sensitivity.parquet"])

    def test_exactly_the_default_point_is_marked_per_system(self):
        marked = self.frame[self.frame["is_default"]]
        self.assertEqual(sorted(marked["system"]), sorted(S.SYSTEMS))
        for _, row in marked.iterrows():
            self.assertEqual((row["n_basis"], row["alpha"]), (S.DEFAULT_N_BASIS, S.DEFAULT_ALPHA[row["system"]]))

    def test_failures_and_verdicts_reach_the_parquet_and_the_text(self):
        failed = self.frame[~self.frame["fit_ok"]]
        self.assertEqual(set(failed["n_basis"]), {100})
        self.assertTrue((failed["verdict"] == "fit fails").all())
        self.assertTrue(failed["rep_rms_position_mm"].isna().all())
        text = "\n".join(self.section.text)
        self.assertIn(f"{len(failed)} fits fail, at n_basis ∈ {{100}}", text)
        # Each system's sentence says inside/outside as its default row's verdict does.
        for system, sentence in zip(S.SYSTEMS, self.section.text[-4:-1]):
            verdict = self.frame[self.frame["is_default"] & (self.frame["system"] == system)]["verdict"].item()
            self.assertIn("the default is inside" if verdict == "good" else "the default is outside", sentence)

    def test_every_figure_has_a_png_and_an_svg_twin(self):
        self.assertEqual(self.section.key, "sensitivity")
        self.assertEqual(len(self.section.figures), 2)  # the region over the cases, one per case
        for name in self.section.figures:
            png = self.out / name
            self.assertGreater(png.stat().st_size, 20_000)
            self.assertTrue(png.with_suffix(".svg").exists())
