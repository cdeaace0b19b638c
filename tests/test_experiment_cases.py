"""The experiments' cases and model registry: what every table, map and sweep is built on."""

from __future__ import annotations

import unittest

import numpy as np

from edmps_drake.experiments.cases import BUILT_IN, PUBLISHED_N_COMPONENTS, ROWS, load_cases
from edmps_drake.experiments.models import EDMP_PUBLISHED, EDMP_TANGENT, MODEL_LABELS, make_model
from edmps_drake.pickup.run import robot_start_pose
from edmps_drake.pickup.targets import APPROACH_HEIGHT


class ExperimentCasesTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.case = load_cases(progress=lambda message: None, include_shared=False)[0]

    def test_built_in_case_starts_at_the_robot_and_goals_are_the_scene_bottles(self):
        self.assertEqual(self.case.name, BUILT_IN)
        self.assertEqual(tuple(self.case.goals), ROWS)
        goals = np.array([self.case.goals[row][0] for row in ROWS])
        # R is the demonstrated goal; G1-G3 are other bottles, at least 15 cm from it and each other.
        np.testing.assert_allclose(goals[0], self.case.reference.position[-1])
        distances = np.linalg.norm(goals[:, None, :2] - goals[None, :, :2], axis=-1)
        self.assertGreater(distances[np.triu_indices(4, 1)].min(), 0.14)
        # The demonstrations were mapped to the robot: the mean starts within 3 cm of its home pose.
        self.assertLess(np.linalg.norm(self.case.reference.position[0] - robot_start_pose()[0]), 0.03)
        self.assertGreater(goals[1:, 2].min(), APPROACH_HEIGHT)

    def test_every_model_reproduces_the_reference_within_a_centimetre(self):
        for label in MODEL_LABELS:
            with self.subTest(model=label):
                # As the experiments fit them: EDMP as published on its own reference, in the skill's frame
                # (in the world frame this case's θ is 179-180°, where its θ ∈ [0, π] refuses to learn).
                reference = self.case.reference_for(label)
                out = self.case.fit_model(label).generalize()
                self.assertEqual(out.position.shape, reference.position.shape)
                # movement_primitives' 25 weights per dimension: about 6 mm; the others far below.
                self.assertLess(np.abs(out.position - reference.position).max(), 1e-2)

    def test_edmp_as_published_learns_the_papers_n2_5_gmr_mean_in_the_scored_frame(self):
        skill = self.case.published_skill
        self.assertEqual(skill.gmr.n_components_, PUBLISHED_N_COMPONENTS)
        self.assertEqual(PUBLISHED_N_COMPONENTS, 5)
        # Its reference is the raw GMR mean (not the library's smoothed mean) ...
        u = skill.normalized_time
        np.testing.assert_allclose(skill.mean.position, skill.gmr.predict(u[:, None])[:, :3], atol=1e-12)
        self.assertIs(self.case.reference_for(EDMP_PUBLISHED), skill.mean)
        self.assertIs(self.case.reference_for(EDMP_TANGENT), self.case.reference)
        self.assertGreater(np.abs(skill.mean.position - self.case.reference.position).max(), 1e-4)
        # ... its R row is that mean's goal, and it learns θ and v in the frame the indicators score them in.
        np.testing.assert_array_equal(self.case.goals_for(EDMP_PUBLISHED)["R"][0], skill.mean.position[-1])
        np.testing.assert_array_equal(self.case.goals_for(EDMP_PUBLISHED)["G2"][0], self.case.goals["G2"][0])
        np.testing.assert_allclose(skill.reference_quaternion, self.case.frame_quaternion, atol=1e-12)
        model = self.case.fit_model(EDMP_PUBLISHED)
        np.testing.assert_allclose(model.reference_quaternion_, self.case.frame_quaternion)

    def test_unknown_model_label_names_the_choices(self):
        with self.assertRaisesRegex(ValueError, "EDMP \\(tangent\\)"):
            make_model("EDMP (spherical)")


class SkippedCaseIsReportedTest(unittest.TestCase):
    def test_a_missing_shared_case_is_named_on_the_page_and_in_the_summary(self):
        import json
        import os
        import tempfile
        from pathlib import Path
        from unittest import mock

        from edmps_drake.experiments import run_experiments

        with tempfile.TemporaryDirectory() as tmp, mock.patch.dict(os.environ, {"EDMPS_SHARED_DATA": tmp}):
            out = Path(tmp) / "out"
            run_experiments(out, quick=True, stages=["tables"], progress=lambda message: None)
            summary = json.loads((out / "summary.json").read_text())
            page = (out / "index.html").read_text()
        self.assertEqual(len(summary["skipped"]), 1)
        self.assertIn("UE-ADL ADL001 right case was skipped", summary["skipped"][0])
        self.assertIn("UE-ADL ADL001 right case was skipped", page)


if __name__ == "__main__":
    unittest.main()
