"""Identities of the manifold math: quaternions, S², Gram-Schmidt."""

import unittest

import numpy as np

from edmps_drake.math import gram_schmidt, quaternion as quat, sphere


def random_unit(rng, n):
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


class QuaternionTest(unittest.TestCase):
    def setUp(self):
        self.rng = np.random.default_rng(7)

    def test_product_matches_rotation_matrices(self):
        p = quat.from_rotation_vector(self.rng.normal(size=(20, 3)))
        q = quat.from_rotation_vector(self.rng.normal(size=(20, 3)))
        np.testing.assert_allclose(
            quat.to_rotation_matrix(quat.multiply(p, q)),
            quat.to_rotation_matrix(p) @ quat.to_rotation_matrix(q),
            atol=1e-12,
        )

    def test_conjugate_is_inverse(self):
        q = quat.from_rotation_vector(self.rng.normal(size=(10, 3)))
        np.testing.assert_allclose(quat.multiply(q, quat.conjugate(q)), np.tile([1, 0, 0, 0], (10, 1)), atol=1e-12)

    def test_exp_log_round_trip_including_small_and_large_angles(self):
        axes = random_unit(self.rng, 6)
        angles = np.array([0.0, 1e-9, 1e-4, 1.0, np.pi - 1e-6, 1.9 * np.pi])
        r = angles[:, None] * axes
        np.testing.assert_allclose(quat.to_rotation_vector(quat.from_rotation_vector(r)), r, atol=1e-12)
        q = quat.from_rotation_vector(r)
        np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-14)

    def test_log_of_rotations_just_short_of_a_full_turn(self):
        # |u| tiny with w = -1: the angle is nearly 2π, not nearly 0.
        for gap in (1e-6, 1e-9, 1e-12):
            r = np.array([0.0, 0.0, 2.0 * np.pi - gap])
            np.testing.assert_allclose(quat.to_rotation_vector(quat.from_rotation_vector(r)), r, atol=1e-9)
        q = np.array([-1.0, 1e-10, 0.0, 0.0])
        np.testing.assert_allclose(quat.from_rotation_vector(quat.to_rotation_vector(q)), q, atol=1e-15)

    def test_sign_continuity_on_randomly_flipped_quaternions(self):
        t = np.linspace(0, 1, 300)
        q = quat.from_rotation_vector(np.column_stack([np.sin(3 * t), t, np.cos(2 * t)]))
        flipped = q * self.rng.choice([-1.0, 1.0], size=(300, 1))
        fixed = quat.make_sign_continuous(flipped)
        self.assertTrue(np.all(np.sum(fixed[1:] * fixed[:-1], axis=1) > 0))
        np.testing.assert_allclose(fixed * np.sign(fixed[0] @ q[0]), q, atol=1e-15)

    def test_angle_axis_round_trip_through_zero_and_past_pi(self):
        theta = np.linspace(0.0, np.radians(400.0), 500)  # starts at 0, crosses π and 2π
        axis = np.tile([0.0, 0.6, 0.8], (500, 1))
        q = quat.from_angle_axis(theta, axis) * self.rng.choice([-1.0, 1.0], size=(500, 1))
        got_theta, got_axis = quat.to_angle_axis(q)
        np.testing.assert_allclose(got_theta, theta, atol=1e-9)
        np.testing.assert_allclose(got_axis, axis, atol=1e-9)

    def test_angle_axis_keeps_axis_continuous_with_a_turning_axis(self):
        t = np.linspace(0, 1, 400)
        axis = np.column_stack([np.sin(t), np.zeros_like(t), np.cos(t)])
        theta = 0.5 + 4.0 * t  # runs from 0.5 rad past 2π... to 4.5 rad
        theta_got, axis_got = quat.to_angle_axis(quat.from_angle_axis(theta, axis))
        self.assertLess(np.abs(np.diff(axis_got, axis=0)).max(), 0.01)
        self.assertLess(np.abs(np.diff(theta_got)).max(), 0.02)
        np.testing.assert_allclose(
            quat.from_angle_axis(theta_got, axis_got),
            quat.make_sign_continuous(quat.from_angle_axis(theta, axis)),
            atol=1e-9,
        )

    def test_axis_held_where_angle_is_zero(self):
        theta = np.concatenate([np.zeros(5), np.linspace(0.1, 1.0, 10)])
        axis = np.tile([1.0, 0.0, 0.0], (15, 1))
        _, got_axis = quat.to_angle_axis(quat.from_angle_axis(theta, axis))
        np.testing.assert_allclose(got_axis, axis, atol=1e-12)

    def test_no_defined_axis_raises(self):
        with self.assertRaisesRegex(ValueError, "axis is undefined at every sample"):
            quat.to_angle_axis(np.tile([1.0, 0, 0, 0], (10, 1)))

    def test_non_unit_quaternion_raises_naming_argument(self):
        with self.assertRaisesRegex(ValueError, "quaternions must hold unit quaternions"):
            quat.to_angle_axis(np.tile([2.0, 0, 0, 0], (10, 1)))

    def test_single_quaternion_where_a_trajectory_is_needed_raises(self):
        with self.assertRaisesRegex(ValueError, r"must have shape \(M, 4\)"):
            quat.to_angle_axis(np.array([1.0, 0.0, 0.0, 0.0]))
        with self.assertRaisesRegex(ValueError, r"shape \(\.\.\., M, 4\)"):
            quat.make_sign_continuous(np.array([1.0, 0.0, 0.0, 0.0]))

    def test_nan_raises(self):
        q = np.tile([1.0, 0, 0, 0], (10, 1))
        q[3, 1] = np.nan
        with self.assertRaisesRegex(ValueError, "NaN"):
            quat.to_angle_axis(q)


class SphereTest(unittest.TestCase):
    def setUp(self):
        self.rng = np.random.default_rng(11)

    def test_exp_log_identity(self):
        a, b = random_unit(self.rng, 50), random_unit(self.rng, 50)
        np.testing.assert_allclose(sphere.exp_map(a, sphere.log_map(a, b)), b, atol=1e-12)

    def test_log_is_tangent_with_geodesic_length(self):
        a, b = random_unit(self.rng, 50), random_unit(self.rng, 50)
        v = sphere.log_map(a, b)
        np.testing.assert_allclose(np.sum(v * a, axis=1), 0.0, atol=1e-12)
        np.testing.assert_allclose(np.linalg.norm(v, axis=1), np.arccos(np.clip(np.sum(a * b, 1), -1, 1)), atol=1e-7)

    def test_small_angle_forms_are_accurate(self):
        a = np.array([0.0, 0.0, 1.0])
        for eps in (1e-12, 1e-8, 1e-5):
            b = np.array([np.sin(eps), 0.0, np.cos(eps)])
            np.testing.assert_allclose(sphere.log_map(a, b), [eps, 0, 0], rtol=1e-9, atol=1e-20)
            np.testing.assert_allclose(sphere.exp_map(a, np.array([eps, 0, 0])), b, atol=1e-15)
            self.assertAlmostEqual(float(sphere.geodesic_distance(a, b)), eps, delta=eps * 1e-9)

    def test_geodesic_distance_near_pi(self):
        a = np.array([1.0, 0.0, 0.0])
        b = np.array([-np.cos(1e-7), np.sin(1e-7), 0.0])
        self.assertAlmostEqual(float(sphere.geodesic_distance(a, b)), np.pi - 1e-7, delta=1e-14)

    def test_transport_keeps_norm_and_tangency(self):
        a, b = random_unit(self.rng, 40), random_unit(self.rng, 40)
        u = self.rng.normal(size=(40, 3))
        u -= np.sum(u * a, 1, keepdims=True) * a
        moved = sphere.parallel_transport(a, b, u)
        np.testing.assert_allclose(np.linalg.norm(moved, axis=1), np.linalg.norm(u, axis=1), rtol=1e-12)
        np.testing.assert_allclose(np.sum(moved * b, axis=1), 0.0, atol=1e-12)

    def test_transport_of_log_gives_minus_log_back(self):
        a, b = random_unit(self.rng, 20), random_unit(self.rng, 20)
        np.testing.assert_allclose(
            sphere.parallel_transport(a, b, sphere.log_map(a, b)), -sphere.log_map(b, a), atol=1e-10
        )

    def test_minimal_rotation_including_antipodal(self):
        a = random_unit(self.rng, 30)
        b = np.concatenate([random_unit(self.rng, 28), -a[28:]])
        R = sphere.minimal_rotation(a, b)
        np.testing.assert_allclose(np.einsum("nij,nj->ni", R, a), b, atol=1e-12)
        np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)
        np.testing.assert_allclose(R @ np.swapaxes(R, 1, 2), np.broadcast_to(np.eye(3), R.shape), atol=1e-12)

    def test_minimal_rotation_stays_orthonormal_near_the_antipode(self):
        a = np.array([0.0, 0.0, 1.0])
        for gap in (1e-3, 2e-6, 1.4e-6, 1e-8):
            b = np.array([np.sin(np.pi - gap), 0.0, np.cos(np.pi - gap)])
            R = sphere.minimal_rotation(a, b)
            np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-14)
            np.testing.assert_allclose(R @ a, b, atol=1e-14)
            # The transported x axis keeps pointing the same way right up to the tolerance.
            np.testing.assert_allclose(
                sphere.parallel_transport(a, b, np.array([1.0, 0.0, 0.0]))[0], -np.cos(gap), atol=1e-12
            )

    def test_log_of_antipodal_points_raises(self):
        with self.assertRaisesRegex(ValueError, "antipodal"):
            sphere.log_map(np.array([0, 0, 1.0]), np.array([0, 0, -1.0]))


class GramSchmidtTest(unittest.TestCase):
    def test_noisy_axes_give_rotation_matrices(self):
        rng = np.random.default_rng(3)
        R_true = quaternion_matrices(rng, 100)
        x = R_true[:, :, 0] + 0.05 * rng.normal(size=(100, 3))
        y = R_true[:, :, 1] + 0.05 * rng.normal(size=(100, 3)) + 0.2 * R_true[:, :, 0]  # not orthogonal
        R = gram_schmidt(x, y)
        np.testing.assert_allclose(R @ np.swapaxes(R, 1, 2), np.broadcast_to(np.eye(3), R.shape), atol=1e-12)
        np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)
        angle = np.arccos(np.clip((np.trace(np.swapaxes(R, 1, 2) @ R_true, axis1=1, axis2=2) - 1) / 2, -1, 1))
        self.assertLess(np.degrees(angle).max(), 15.0)
        np.testing.assert_allclose(R[:, :, 0], x / np.linalg.norm(x, axis=1, keepdims=True), atol=1e-12)

    def test_degenerate_axes_raise(self):
        with self.assertRaisesRegex(ValueError, "y_direction"):
            gram_schmidt(np.array([1.0, 0, 0]), np.array([2.0, 0, 0]))

    def test_left_handed_z_raises(self):
        with self.assertRaisesRegex(ValueError, "left-handed"):
            gram_schmidt(np.array([1.0, 0, 0]), np.array([0, 1.0, 0]), np.array([0, 0, -1.0]))


def quaternion_matrices(rng, n):
    return quat.to_rotation_matrix(quat.from_rotation_vector(rng.normal(size=(n, 3))))


if __name__ == "__main__":
    unittest.main()
