"""Bad parameters and arguments: a ValueError naming the argument, never a TypeError or a NaN (issue 8)."""

import os
import unittest
from unittest import mock

import numpy as np

from edmps_drake import _memory
from edmps_drake.dmp import EDMP
from edmps_drake.dmp.parameters import DMPParameters
from edmps_drake.dmp.transformation import TransformationSystem
from edmps_drake.math import gram_schmidt
from edmps_drake.math import quaternion as quat
from edmps_drake.reference import reference_demonstration


class EDMPParameterTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.demo = reference_demonstration(200)
        cls.model = EDMP().fit(cls.demo)

    def test_constructor_arguments_of_the_wrong_kind_are_named(self):
        cases = {
            "n_basis": (None, "n_basis must be an integer"),
            "alpha_p": ("5", "alpha_p must be a positive"),
            "alpha_theta": (True, "alpha_theta must be a positive"),
            "scale_free_threshold": (np.nan, "scale_free_threshold must be a non-negative"),
            "start_at_rest": ("no", "start_at_rest must be True or False"),
            "ridge": (-1e-3, "ridge must be a non-negative"),
            "axis_system": ("polr", "axis_system must be one of"),
        }
        for name, (value, message) in cases.items():
            with self.subTest(name=name), self.assertRaisesRegex(ValueError, message):
                EDMP(**{name: value}).fit(self.demo)
        with self.assertRaisesRegex(ValueError, "scale_free_threshold must be a non-negative"):
            EDMP(scale_free_threshold=-1).fit(self.demo)

    def test_a_too_large_alpha_s_is_refused_instead_of_fitting_nan(self):
        with self.assertRaisesRegex(ValueError, "alpha_s must be a positive finite number of at most 12"):
            EDMP(alpha_s=500).fit(self.demo)
        with self.assertRaisesRegex(ValueError, "alpha_s must be a positive"):
            TransformationSystem(DMPParameters(alpha_s=500)).fit(self.demo.t, self.demo.position)
        # Up to the limit the fit stays finite and reproduces the demonstration to millimetres.
        model = EDMP(alpha_s=12).fit(self.demo)
        out = model.generalize()
        self.assertTrue(np.all(np.isfinite(model.position_.weights_)))
        self.assertLess(np.abs(out.position[: self.demo.n_samples] - self.demo.position).max(), 0.002)

    def test_transformation_system_refuses_none_n_basis_by_name(self):
        with self.assertRaisesRegex(ValueError, "n_basis must be an integer"):
            TransformationSystem(DMPParameters(n_basis=None)).fit(self.demo.t, self.demo.position)

    def test_integral_floats_and_numpy_numbers_are_still_accepted(self):
        model = EDMP(n_basis=25.0, alpha_p=np.float32(25), start_at_rest=np.bool_(False)).fit(self.demo)
        self.assertEqual(model.position_.weights_.shape, (25, 3))
        self.assertAlmostEqual(model.generalize(duration=np.array(1.0) * 2, settle_time=np.int64(0)).t[-1], 2.0)

    def test_generalize_arguments_are_named(self):
        cases = [
            ({"settle_time": None}, "settle_time must be a non-negative"),
            ({"settle_time": -1.0}, "settle_time must be a non-negative"),
            ({"duration": 1e-300}, r"duration must be a finite number >= 1e-06"),
            ({"duration": "2"}, "duration must be"),
            ({"dt": 0.0}, "dt must be a positive"),
            ({"dt": float("inf")}, "dt must be a positive"),
        ]
        for kwargs, message in cases:
            with self.subTest(**{k: repr(v) for k, v in kwargs.items()}), self.assertRaisesRegex(ValueError, message):
                self.model.generalize(**kwargs)

    def test_generalize_batch_gives_finite_output_for_the_defaults(self):
        goals = self.demo.position[-1] + np.array([[0.05, 0.0, 0.0], [0.0, -0.05, 0.02]])
        batch = self.model.generalize_batch(goals, np.tile(self.demo.quaternion[-1], (2, 1)))
        self.assertTrue(np.all(np.isfinite(batch.position)))


class MemoryGuardTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.model = EDMP().fit(reference_demonstration(200))

    def setUp(self):
        self.previous = _memory.set_memory_limit(None)
        self.addCleanup(_memory.set_memory_limit, self.previous)

    def test_huge_grids_are_refused_before_allocating(self):
        for kwargs in ({"dt": 1e-6}, {"settle_time": 1e6}):
            with self.subTest(**kwargs), mock.patch.dict(os.environ, {}, clear=False):
                os.environ.pop(_memory.ENVIRONMENT_VARIABLE, None)
                with self.assertRaisesRegex(
                    _memory.MemoryLimitError,
                    r"would allocate about [0-9.]+ GiB, more than the memory limit of "
                    r"1\.0 GiB.*EDMPS_MEMORY_LIMIT",
                ):
                    self.model.generalize(**kwargs)

    def test_the_limit_is_a_value_error_and_configurable(self):
        self.assertTrue(issubclass(_memory.MemoryLimitError, ValueError))
        with mock.patch.dict(os.environ, {_memory.ENVIRONMENT_VARIABLE: "1M"}):
            with self.assertRaisesRegex(ValueError, r"memory limit of 1\.0 MiB"):
                self.model.generalize(dt=1e-4)
        with mock.patch.dict(os.environ, {_memory.ENVIRONMENT_VARIABLE: "64 MiB"}):
            self.assertEqual(len(self.model.generalize(dt=1e-4).t), 20001)
        _memory.set_memory_limit(1 << 20)
        with self.assertRaisesRegex(ValueError, r"memory limit of 1\.0 MiB"):
            self.model.generalize(dt=1e-4)

    def test_the_estimate_is_an_upper_bound_of_what_is_allocated(self):
        import tracemalloc

        model = EDMP().fit(reference_demonstration(200))
        goals = np.tile(model.position_.goal_ + [0.01, 0.0, 0.0], (20, 1))
        tracemalloc.start()
        out = model.generalize_batch(goals, np.tile(model.goal_quaternion_, (20, 1)), dt=1e-4)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        estimate = _memory.rollout_bytes(20, len(out.t), 25)
        self.assertGreater(estimate, peak)
        self.assertLess(estimate, 3 * peak, "the estimate should not refuse calls that fit easily")

    def test_environment_values(self):
        self.assertEqual(_memory.parse_size("2G"), 2 << 30)
        self.assertEqual(_memory.parse_size("1073741824"), 1 << 30)
        self.assertIsNone(_memory.parse_size("none"))
        with self.assertRaisesRegex(ValueError, "EDMPS_MEMORY_LIMIT must be a size"):
            _memory.parse_size("lots")
        with mock.patch.dict(os.environ, {_memory.ENVIRONMENT_VARIABLE: "2 parsecs"}):
            with self.assertRaisesRegex(ValueError, "EDMPS_MEMORY_LIMIT"):
                self.model.generalize()


class LearningInputTest(unittest.TestCase):
    def test_none_and_a_hand_frame_name_are_named(self):
        from edmps_drake.learning import learn_from_demonstrations
        from edmps_drake.mocap import demonstrations_as_poses, synthetic_pickup_demonstrations

        for convert in (learn_from_demonstrations, demonstrations_as_poses):
            with self.subTest(convert=convert.__name__):
                with self.assertRaisesRegex(ValueError, "demos must be a list"):
                    convert(None)
                with self.assertRaisesRegex(ValueError, "demos must be a list"):
                    convert("demo.csv")
        markers = synthetic_pickup_demonstrations(n_demos=1).markers
        with self.assertRaisesRegex(ValueError, "hand_frame must be a HandFrameSpec"):
            demonstrations_as_poses(markers, hand_frame="x")
        # Markers are converted where they enter: learning refuses them with the way to do it.
        with self.assertRaisesRegex(ValueError, r"demos\[0\] holds markers.*demonstrations_as_poses"):
            learn_from_demonstrations(markers)


class QuaternionInputTest(unittest.TestCase):
    def test_to_rotation_vector_refuses_nan_wrong_shape_and_non_rotations(self):
        with self.assertRaisesRegex(ValueError, "q contains NaN"):
            quat.to_rotation_vector([np.nan, 0.0, 0.0, 0.0])
        with self.assertRaisesRegex(ValueError, r"trailing shape \(4,\)"):
            quat.to_rotation_vector([1.0, 0.0, 0.0])
        with self.assertRaisesRegex(ValueError, "unit quaternions"):
            quat.to_rotation_vector([0.0, 0.0, 0.0, 0.0])

    def test_huge_rotation_vectors_give_unit_quaternions(self):
        for magnitude in (1e154, 1e200, 1e308):
            with self.subTest(magnitude=magnitude):
                q = quat.from_rotation_vector([magnitude, 0.0, 0.0])
                self.assertTrue(np.all(np.isfinite(q)))
                self.assertAlmostEqual(float(np.linalg.norm(q)), 1.0, places=12)
                self.assertEqual(q[2], 0.0)
        with self.assertRaisesRegex(ValueError, "rotation_vector contains NaN"):
            quat.from_rotation_vector([np.inf, 0.0, 0.0])


class GramSchmidtInputTest(unittest.TestCase):
    def test_near_parallel_inputs_raise_or_are_orthonormal(self):
        rng = np.random.default_rng(3)
        x = rng.normal(size=(200, 3))
        perpendicular = np.cross(x, rng.normal(size=(200, 3)))
        perpendicular /= np.linalg.norm(perpendicular, axis=1, keepdims=True)
        for scale, offset in ((1e3, 2e-9), (1e3, 1e-6), (1.0, 3e-9)):
            y = scale * x + offset * perpendicular
            with self.subTest(scale=scale, offset=offset):
                try:
                    R = gram_schmidt(x, y)
                except ValueError as error:
                    self.assertIn("nearly) parallel to x_direction at frame", str(error))
                    continue
                error = np.abs(np.swapaxes(R, 1, 2) @ R - np.eye(3)).max()
                self.assertLess(error, 1e-12)

    def test_slightly_non_parallel_inputs_are_orthonormal_to_rounding(self):
        x = np.array([1.0, 2.0, 3.0])
        y = 1000.0 * x + np.array([1e-2, 0.0, 0.0])  # 1e-5 rad from x
        R = gram_schmidt(x, y)
        self.assertLess(np.abs(R.T @ R - np.eye(3)).max(), 1e-12)

    def test_huge_and_tiny_coordinates_give_the_frame_of_the_directions(self):
        for scale in (1e300, 1e-300):
            with self.subTest(scale=scale):
                R = gram_schmidt(np.array([scale, 0.0, 0.0]), np.array([scale, scale, 0.0]))
                np.testing.assert_allclose(R, np.eye(3), atol=1e-15)

    def test_zero_direction_names_the_axis(self):
        with self.assertRaisesRegex(ValueError, "x_direction is zero at frame 1"):
            gram_schmidt(np.array([[1.0, 0, 0], [0, 0, 0]]), np.array([[0, 1.0, 0], [0, 1.0, 0]]))


if __name__ == "__main__":
    unittest.main()
