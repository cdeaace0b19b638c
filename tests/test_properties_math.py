"""Property-based tests (hypothesis, seeded profile in hypothesis_profile.py) of the manifold math."""

import unittest

import numpy as np
from hypothesis import assume, given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import hypothesis_profile  # noqa: F401  (loads the seeded, bounded profile)
from edmps_drake.math import gram_schmidt
from edmps_drake.math import quaternion as quat
from edmps_drake.math import sphere

finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)
vectors = hnp.arrays(np.float64, (3,), elements=finite)
pairs = st.integers(1, 6).flatmap(
    lambda n: st.tuples(
        hnp.arrays(np.float64, (n, 3), elements=finite), hnp.arrays(np.float64, (n, 3), elements=finite)
    )
)
small_angles = hnp.arrays(np.float64, (3,), elements=st.floats(-3.6, 3.6, allow_nan=False))
#: Scales from tiny to near the float limit: the frame must not depend on units.
scales = st.sampled_from([1e-300, 1e-150, 1e-9, 1.0, 1e3, 1e150, 1e300])


def unit(v):
    # Scaled by the largest component first: the squares of 1e-285 underflow to 0.
    v = v / np.abs(v).max(axis=-1, keepdims=True)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def quaternions_from(v):
    """Unit quaternions from non-zero 4-vectors."""
    return unit(v)


quaternion_arrays = (
    hnp.arrays(np.float64, (4,), elements=st.floats(-1, 1, allow_nan=False))
    .filter(lambda q: np.linalg.norm(q) > 1e-3)
    .map(quaternions_from)
)


class QuaternionProperties(unittest.TestCase):
    @given(quaternion_arrays)
    def test_log_then_exp_is_the_same_rotation(self, q):
        r = quat.to_rotation_vector(q)
        self.assertLessEqual(np.linalg.norm(r), 2 * np.pi + 1e-9)
        back = quat.from_rotation_vector(r)
        self.assertLess(float(quat.angular_distance(back, q)), 1e-7)

    @given(small_angles)
    def test_exp_is_unit_and_log_inverts_it_below_a_full_turn(self, r):
        q = quat.from_rotation_vector(r)
        self.assertAlmostEqual(float(np.linalg.norm(q)), 1.0, places=12)
        theta = np.linalg.norm(r)
        assume(theta < 2 * np.pi - 1e-3)
        np.testing.assert_allclose(quat.to_rotation_vector(q), r, atol=1e-8 * max(1.0, theta))

    @given(hnp.arrays(np.float64, (3,), elements=st.floats(-1e300, 1e300, allow_nan=False)))
    def test_exp_of_any_finite_vector_is_a_unit_quaternion(self, r):
        q = quat.from_rotation_vector(r)
        self.assertTrue(np.all(np.isfinite(q)))
        self.assertAlmostEqual(float(np.linalg.norm(q)), 1.0, places=12)

    @given(quaternion_arrays, quaternion_arrays)
    def test_product_is_a_rotation_and_conjugate_inverts(self, p, q):
        pq = quat.multiply(p, q)
        self.assertAlmostEqual(float(np.linalg.norm(pq)), 1.0, places=12)
        self.assertLess(float(quat.angular_distance(quat.multiply(pq, quat.conjugate(q)), p)), 1e-7)
        R = quat.to_rotation_matrix(pq)
        np.testing.assert_allclose(R, quat.to_rotation_matrix(p) @ quat.to_rotation_matrix(q), atol=1e-12)

    @given(quaternion_arrays)
    def test_matrix_round_trip(self, q):
        back = quat.from_rotation_matrix(quat.to_rotation_matrix(q))
        self.assertLess(float(quat.angular_distance(back, q)), 1e-7)
        self.assertGreaterEqual(back[0], 0.0)


class SphereProperties(unittest.TestCase):
    @given(vectors, vectors)
    def test_exp_of_log_returns_the_point(self, a, b):
        assume(np.linalg.norm(a) > 1e-3 and np.linalg.norm(b) > 1e-3)
        a, b = unit(a), unit(b)
        assume(sphere.geodesic_distance(a, b) < np.pi - 1e-3)
        tangent = sphere.log_map(a, b)
        self.assertLess(abs(float(tangent @ a)), 1e-9)
        np.testing.assert_allclose(sphere.exp_map(a, tangent), b, atol=1e-9)

    @given(vectors, vectors)
    def test_minimal_rotation_takes_a_to_b(self, a, b):
        assume(np.linalg.norm(a) > 1e-3 and np.linalg.norm(b) > 1e-3)
        a, b = unit(a), unit(b)
        R = sphere.minimal_rotation(a, b)
        np.testing.assert_allclose(R @ a, b, atol=1e-9)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
        self.assertAlmostEqual(float(np.linalg.det(R)), 1.0, places=12)


class GramSchmidtProperties(unittest.TestCase):
    @given(pairs, scales, scales)
    def test_a_frame_or_a_clear_error(self, xy, scale_x, scale_y):
        x, y = xy
        for v, scale in ((x, scale_x), (y, scale_y)):  # no underflow to subnormal coordinates
            assume(np.all((v == 0) | (np.abs(scale * v) > 1e-290)))
        try:
            R = gram_schmidt(scale_x * x, scale_y * y)
        except ValueError as error:
            self.assertRegex(str(error), r"(x_direction|y_direction) is (zero|\(nearly\) parallel)")
            return
        np.testing.assert_allclose(np.swapaxes(R, 1, 2) @ R, np.broadcast_to(np.eye(3), R.shape), atol=1e-12)
        np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)
        np.testing.assert_allclose(R[..., 0], unit(x), atol=1e-12)
        # y lies in the plane of the first two axes, on the positive side of the second.
        self.assertTrue(np.all(np.einsum("ni,ni->n", R[..., 1], y) > 0))

    @given(pairs, scales)
    def test_does_not_depend_on_units(self, xy, scale):
        x, y = xy
        for v in (x, y):  # units, not underflow: the scaled coordinates must stay normal floats
            assume(np.all((v == 0) | (np.abs(scale * v) > 1e-290)))
        try:
            R = gram_schmidt(x, y)
        except ValueError:
            return
        np.testing.assert_allclose(gram_schmidt(scale * x, scale * y), R, atol=1e-12)


if __name__ == "__main__":
    unittest.main()
