"""DMPParameters: one frozen, validated set of hyper-parameters taken by every internal system."""

import dataclasses
import unittest

import numpy as np

from edmps_drake.dmp import EDMP, DMPParameters, TransformationSystem, make_axis_system
from edmps_drake.math import quaternion as quat
from edmps_drake.reference import reference_demonstration


class DMPParametersTest(unittest.TestCase):
    def test_bad_values_are_refused_by_name_at_construction(self):
        for field, value in (
            ("n_basis", 1),
            ("alpha", 0.0),
            ("alpha_s", 500.0),
            ("ridge", -1.0),
            ("beta", 0.0),
            ("formulation", "other"),
            ("end_velocity", "fast"),
            ("start_at_rest", "no"),
        ):
            with self.subTest(field=field), self.assertRaisesRegex(ValueError, field):
                DMPParameters(**{field: value})
        with self.assertRaisesRegex(ValueError, "alpha_s"):
            DMPParameters().replace(alpha_s=500.0)  # a copy is checked like the original

    def test_frozen_and_normalized_to_python_numbers(self):
        params = DMPParameters(n_basis=25.0, alpha=np.float32(5.0))
        self.assertIs(type(params.n_basis), int)
        self.assertIs(type(params.alpha), float)
        self.assertEqual(params.beta_, 1.25)
        with self.assertRaises(dataclasses.FrozenInstanceError):
            params.alpha = 1.0

    def test_with_defaults_resets_only_the_named_fields(self):
        params = DMPParameters(alpha=7.0, end_velocity="rest", shift_profile="minimum_jerk").with_defaults(
            "end_velocity"
        )
        self.assertEqual((params.alpha, params.end_velocity, params.shift_profile), (7.0, "auto", "minimum_jerk"))

    def test_systems_take_the_object_not_the_values_one_by_one(self):
        with self.assertRaises(TypeError):
            TransformationSystem(alpha=25.0)
        with self.assertRaisesRegex(ValueError, "DMPParameters"):
            TransformationSystem({"alpha": 25.0})


class AxisSystemsReadWhatTheyUseTest(unittest.TestCase):
    """What each axis system takes from the estimator's parameters, seen in its rollouts."""

    @classmethod
    def setUpClass(cls):
        demo = reference_demonstration(400)
        cls.t = demo.t
        cls.axes = quat.to_angle_axis(demo.quaternion)[1]
        cls.goal = cls.axes[-1:] @ quat.to_rotation_matrix(quat.from_rotation_vector(np.array([0.0, 0.0, 0.3]))).T

    def _rollout(self, kind, params):
        system = make_axis_system(kind, params).fit(self.t, self.axes)
        return system.rollout(self.axes[:1], self.goal, 2.0, 0.01, 201)

    def test_polar_distance_keeps_its_own_end_velocity_and_shift_profile(self):
        base = DMPParameters(alpha=5.0)
        changed = base.replace(end_velocity="rest", shift_profile="minimum_jerk", formulation="scaled")
        np.testing.assert_array_equal(self._rollout("polar", base), self._rollout("polar", changed))
        # ...but it does follow the gain it is given.
        self.assertGreater(
            np.abs(self._rollout("polar", base) - self._rollout("polar", base.replace(alpha=20.0))).max(), 1e-6
        )

    def test_tangent_plane_is_always_scale_free_but_follows_the_end_velocity(self):
        base = DMPParameters(alpha=5.0)
        np.testing.assert_array_equal(
            self._rollout("tangent", base), self._rollout("tangent", base.replace(formulation="scaled"))
        )
        self.assertGreater(
            np.abs(
                self._rollout("tangent", base) - self._rollout("tangent", base.replace(shift_profile="minimum_jerk"))
            ).max(),
            1e-6,
        )

    def test_an_edmp_gives_each_system_its_own_gain(self):
        model = EDMP(alpha_p=20.0, alpha_theta=6.0, alpha_v=7.0).fit(reference_demonstration(400))
        self.assertEqual(
            (model.position_.params.alpha, model.angle_.params.alpha, model.axis_.params.alpha), (20.0, 6.0, 7.0)
        )


if __name__ == "__main__":
    unittest.main()
