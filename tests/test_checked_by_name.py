"""Every bad parameter or file is a ValueError naming it and the fix (issue 18, item 6)."""

import tempfile
import unittest
import warnings
from pathlib import Path
from unittest import mock

import numpy as np

from edmps_drake.dmp import EDMP
from edmps_drake.learning import LearnedSkill, learn_from_demonstrations
from edmps_drake.mocap import demonstrations_as_poses, synthetic_pickup_demonstrations
from edmps_drake.reference import reference_demonstration
from edmps_drake.trajectory import PoseTrajectory


class ParametersTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        synthetic = synthetic_pickup_demonstrations(n_demos=3, seed=0)
        cls.demos = demonstrations_as_poses(synthetic.markers, synthetic.spec)

    def assertRefusedBeforeWork(self, message, **kwargs):
        with mock.patch("edmps_drake.learning.skill._without_holds", side_effect=AssertionError("work started")):
            with self.assertRaisesRegex(ValueError, message):
                learn_from_demonstrations(self.demos, **kwargs)

    def test_learning_arguments_are_named(self):
        cases = [
            ({"edmp_params": {"n_basis": -3}}, r"edmp_params\['n_basis'\].*pass n_basis="),
            ({"edmp_params": {"foo": 1}}, r"edmp_params has the unknown key 'foo'; EDMP takes .*alpha_p"),
            ({"edmp_params": {"alpha_p": -1.0}}, r"edmp_params: alpha_p must be"),
            ({"edmp_params": {"reference_quaternion": [1, 0, 0, 0]}}, r"edmp_params\['reference_quaternion'\]"),
            ({"edmp_params": [("pauses", "keep")]}, "edmp_params must be a dict"),
            ({"random_state": "x"}, "random_state must be None, an integer"),
            ({"random_state": -1}, "random_state must be"),
            ({"covariance_smoothing": float("nan")}, "covariance_smoothing must be"),
            ({"covariance_smoothing": -0.1}, "covariance_smoothing must be"),
            ({"variance_floor": (1e-8,)}, "variance_floor must be a pair"),
            ({"variance_floor": (1e-8, float("inf"))}, r"variance_floor\[1\]"),
            ({"translational_stiffness_range": (0.0, 500.0)}, r"translational_stiffness_range must lie in \(0"),
            ({"rotational_stiffness_range": (10.0, 1e308)}, "rotational_stiffness_range must lie in"),
            ({"n_components": 0}, "n_components must be an integer >= 1"),
        ]
        for kwargs, message in cases:
            with self.subTest(**{k: repr(v) for k, v in kwargs.items()}):
                self.assertRefusedBeforeWork(message, **kwargs)

    def test_accepted_edmp_params_still_reach_the_edmp(self):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            skill = learn_from_demonstrations(self.demos, edmp_params={"alpha_p": 30.0})
        self.assertEqual(skill.edmp.alpha_p, 30.0)

    def test_huge_gains_are_named_not_a_linalg_error(self):
        for name in ("alpha_p", "alpha_theta", "alpha_v"):
            with self.subTest(name=name), self.assertRaisesRegex(ValueError, f"{name} must be .* at most 1000"):
                EDMP(**{name: 1e12}).fit(reference_demonstration())

    def test_complex_input_is_refused_not_truncated(self):
        demo = reference_demonstration()
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # a ComplexWarning would mean the imaginary part was dropped
            with self.assertRaisesRegex(ValueError, "position must hold real numbers; got complex"):
                PoseTrajectory(demo.t, demo.position + 1e-3j, demo.quaternion)
            with self.assertRaisesRegex(ValueError, "quaternion must hold real numbers"):
                PoseTrajectory(demo.t, demo.position, demo.quaternion.astype(complex))


class SkillFileMeaningTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls._tmp = tempfile.TemporaryDirectory()
        cls.dir = Path(cls._tmp.name)
        synthetic = synthetic_pickup_demonstrations(n_demos=3, seed=0)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            skill = learn_from_demonstrations(demonstrations_as_poses(synthetic.markers, synthetic.spec))
        cls.path = cls.dir / "skill.npz"
        skill.save(cls.path)
        with np.load(cls.path) as data:
            cls.arrays = dict(data)

    @classmethod
    def tearDownClass(cls):
        cls._tmp.cleanup()

    def edited(self, **changes):
        path = self.dir / "edited.npz"
        np.savez(path, **{**self.arrays, **changes})
        return path

    def test_edited_files_are_refused_on_load_naming_file_and_key(self):
        a = self.arrays
        cases = {
            "complex covariance": ({"covariance": a["covariance"].astype(complex)}, "'covariance' has the complex"),
            "complex weights": ({"edmp.position_.weights_": a["edmp.position_.weights_"] + 0j}, "complex dtype"),
            "tau 1e308": ({"edmp.edmp.tau_": np.array(1e308)}, r"'(edmp\.)?edmp\.tau_' = 1e\+308 s, longer than"),
            "negated covariance": ({"covariance": -a["covariance"]}, "'covariance' is not positive definite"),
            "zero stiffness": (
                {"stiffness.translational_stiffness": 0 * a["stiffness.translational_stiffness"]},
                r"'stiffness.translational_stiffness' must lie in \(0, 10000\] N/m",
            ),
            "1e308 stiffness": (
                {"stiffness.rotational_stiffness": a["stiffness.rotational_stiffness"] * 0 + 1e308},
                r"'stiffness.rotational_stiffness' must lie in \(0, 1000\]",
            ),
            "zero reference quaternion": (
                {"reference_quaternion": np.zeros(4)},
                "'reference_quaternion' must hold unit quaternions",
            ),
            "1-D n_demonstrations": ({"n_demonstrations": np.array([3, 4])}, "'n_demonstrations' must be at"),
            "float n_demonstrations": ({"n_demonstrations": np.array(2.5)}, "'n_demonstrations' must be at"),
        }
        for case, (changes, message) in cases.items():
            with (
                self.subTest(case=case),
                self.assertRaisesRegex(ValueError, "edited.npz is a corrupt model file: .*" + message),
            ):
                LearnedSkill.load(self.edited(**changes))
        self.assertEqual(LearnedSkill.load(self.path).n_demonstrations, 3)

    def test_a_complex_edmp_file_is_refused(self):
        path = self.dir / "edmp.npz"
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            EDMP().fit(reference_demonstration()).save(path)
        with np.load(path) as data:
            arrays = dict(data)
        arrays["position_.weights_"] = arrays["position_.weights_"].astype(complex)
        np.savez(path, **arrays)
        with self.assertRaisesRegex(
            ValueError, "edmp.npz is a corrupt model file: array 'position_.weights_' has the complex dtype"
        ):
            EDMP.load(path)


if __name__ == "__main__":
    unittest.main()
