"""Figs. 3, 4 and 6 of the experiments (edmps_drake.experiments.figures), on the built-in case only."""

from __future__ import annotations

import importlib.util
import tempfile
import unittest
from pathlib import Path

import numpy as np

from edmps_drake.experiments import ExperimentContext
from edmps_drake.experiments.cases import BUILT_IN

HAS_PLOT = importlib.util.find_spec("matplotlib") is not None


@unittest.skipIf(not HAS_PLOT, "matplotlib is not installed (pip install -e '.[plot]')")
class FiguresRunTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        from edmps_drake.experiments import figures

        cls.figures = figures
        cls.tmp = tempfile.TemporaryDirectory()
        cls.out = Path(cls.tmp.name)
        cls.ctx = ExperimentContext(out=cls.out, quick=True, include_shared=False, progress=lambda m: None)
        cls.section = figures.run(cls.ctx)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_every_figure_is_written_with_an_svg_twin(self):
        stem = self.figures.slug(BUILT_IN)
        self.assertEqual(self.section.figures, [f"fig{n}_{stem}.png" for n in (3, 4, 6)])
        for name in self.section.figures:
            self.assertTrue((self.out / name).is_file(), name)
            svg = (self.out / name).with_suffix(".svg")
            self.assertTrue(svg.is_file(), svg)
            self.assertIn("<svg", svg.read_text()[:2000])

    def test_figures_are_not_blank(self):
        from matplotlib.image import imread

        for name in self.section.figures:
            pixels = imread(self.out / name)[..., :3]
            self.assertGreater(pixels.shape[0], 300)
            self.assertGreater(float(pixels.var()), 1e-3, f"{name} looks blank")
            # Some ink: at least 2 % of the pixels are clearly not white.
            self.assertGreater(float(np.mean(pixels.min(axis=-1) < 0.8)), 0.02, name)

    def test_gmm_coordinates_are_those_the_gmm_was_fitted_in(self):
        # The GMR mean of the fitted mixture must run through the demonstrations it was fitted on, so
        # a frame or unit slip in gmm_coordinates (world instead of goal frame, another q_ref) shows here.
        case = self.ctx.cases[0]
        u, demos = self.figures.gmm_coordinates(case)
        predicted = case.skill.gmr.predict(u[:, None])
        spread = demos.std(axis=0).max(axis=0)
        error = np.abs(predicted - demos.mean(axis=0)).max(axis=0)
        np.testing.assert_array_less(error, 3.0 * spread + 1e-6)
        # In the goal frame the demonstrations end together, within the GMR's spread at u = 1 (in the world
        # frame the built-in ones end 15-24 mm apart, several times that spread).
        _, covariance = case.skill.gmr.predict(np.array([[1.0]]), return_cov=True)
        sigma_end = np.sqrt(np.diag(covariance[0]))[:3]
        np.testing.assert_array_less(demos[:, -1, :3].std(axis=0), sigma_end)

    def test_fig6_sets_the_papers_schedule_beside_the_library_floor(self):
        # Both are Eq. 27 (linear in the precision). The library's covariance, the demonstrations' spread in the
        # goal frame, vanishes at the grasp, so its schedule sits at k_min over most of the reach; the paper's,
        # of the N2 = 5 GMR covariance (Eq. 26), holds its fitting error and leaves it earlier on average
        # (measured with the GMM in the goal chart: 67-84 % per axis against 81-84 %).
        case = self.ctx.cases[0]
        paper = self.figures.paper_stiffness(case)
        library = self.figures.time_at_floor(case.skill.stiffness.translational_stiffness)
        published = self.figures.time_at_floor(paper.translational_stiffness)
        self.assertTrue(np.all(library > 0.7), library)
        self.assertLess(published.mean(), library.mean(), (published, library))
        np.testing.assert_allclose(paper.phase, case.skill.phase)
        text = " ".join(self.section.text)
        self.assertIn(f"x {100 * library[0]:.0f} %", text)
        self.assertIn(f"x {100 * published[0]:.0f} %", text)
        self.assertIn("5-component GMM", text)

    def test_time_at_floor_counts_samples_near_the_blocks_minimum(self):
        k = np.array([[200.0, 300.0, 1000.0], [210.0, 200.0, 1000.0], [600.0, 215.0, 1000.0], [1000.0, 201.0, 200.0]])
        # Range 800 N/m: within 2 % is up to 216 N/m.
        np.testing.assert_allclose(self.figures.time_at_floor(k), [0.5, 0.75, 0.25])

    def test_section_text_reports_the_stiffness_range(self):
        k = self.ctx.cases[0].skill.stiffness
        text = " ".join(self.section.text)
        self.assertIn(f"{k.translational_stiffness.max():.0f} N/m", text)
        self.assertEqual(self.section.key, "figures")


class SlugTest(unittest.TestCase):
    def test_slug(self):
        from edmps_drake.experiments.figures import slug

        self.assertEqual(slug("UE-ADL ADL001 right"), "ue_adl_adl001_right")
        self.assertEqual(slug("built-in"), "built_in")


if __name__ == "__main__":
    unittest.main()
