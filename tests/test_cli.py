"""The command line entry point."""

import json
import tempfile
import unittest
from pathlib import Path

from edmps_drake import __version__
from cli_runner import run


class CliTest(unittest.TestCase):
    def test_version(self):
        code, out, _ = run("--version")
        self.assertEqual(code, 0)
        self.assertIn(__version__, out)

    def test_help_lists_commands(self):
        code, out, _ = run("--help")
        self.assertEqual(code, 0)
        self.assertIn("demo", out)

    def test_demo_prints_tables_and_writes_json(self):
        with tempfile.TemporaryDirectory() as folder:
            code, out, _ = run("demo", "--out", folder)
            self.assertEqual(code, 0)
            self.assertIn("Table 2", out)
            rows = json.loads((Path(folder) / "indicators.json").read_text())
        self.assertIn("reproduction", rows)
        self.assertLess(max(rows["reproduction"]["ape"]), 1e-4)

    def test_learn_synthetic_writes_a_loadable_skill(self):
        from edmps_drake.learning import LearnedSkill

        with tempfile.TemporaryDirectory() as folder:
            path = Path(folder) / "skill.npz"
            code, out, _ = run("learn", "synthetic", "--n-synthetic", "3", "--out", str(path))
            self.assertEqual(code, 0)
            self.assertIn("3 demonstration(s) ready", out)
            self.assertEqual(LearnedSkill.load(path).n_demonstrations, 3)

    def test_learn_missing_file_is_a_clear_error(self):
        code, _, err = run("learn", "no_such_file.csv", "--out", "x.npz")
        self.assertEqual(code, 2)
        self.assertIn("no demonstration file at no_such_file.csv", err)

    def test_learn_refuses_demos_that_end_apart_unless_allowed(self):
        import numpy as np

        from edmps_drake.math import quaternion as quat

        t = np.linspace(0.0, 1.0, 51)
        with tempfile.TemporaryDirectory() as folder:
            files = []
            for k, yaw in enumerate((0.0, 1.8)):  # end orientations 103° apart: two grasps
                q = quat.from_rotation_vector(np.outer(t, [0.0, 0.5, 0.0]) + [0.0, 0.0, yaw])
                rows = np.column_stack([t, 0.3 * t, 0.1 * np.sin(np.pi * t), 0.05 * t, q])
                files.append(str(Path(folder) / f"demo{k}.csv"))
                np.savetxt(files[-1], rows, delimiter=",", header="t,x,y,z,qw,qx,qy,qz", comments="")
            out = str(Path(folder) / "skill.npz")
            code, _, err = run("learn", *files, "--out", out)
            self.assertEqual(code, 2)
            self.assertIn("disagree at the goal", err)
            self.assertIn("--allow-goal-disagreement", err)
            code, _, _ = run("learn", *files, "--out", out, "--allow-goal-disagreement")
            self.assertEqual(code, 0)
            self.assertTrue(Path(out).is_file())

    def test_pickup_with_a_wrong_drake_models_folder_is_a_clear_error(self):
        with tempfile.TemporaryDirectory() as folder:
            code, out, err = run("pickup", "--drake-models", folder, "--out", folder, "--no-meshcat")
        self.assertEqual(code, 2)
        self.assertIn("is not a drake_models checkout", err)
        self.assertIn("franka_description", err)
        self.assertNotIn("simulated", out, "nothing may be simulated before the Panda is found")


if __name__ == "__main__":
    unittest.main()
