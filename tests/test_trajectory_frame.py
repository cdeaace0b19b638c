"""PoseTrajectory.relative_to: orientations written in another frame, as the indicators score them."""

from __future__ import annotations

import unittest

import numpy as np

from edmps_drake.math import quaternion as quat
from edmps_drake.reference import reference_demonstration


class RelativeToTest(unittest.TestCase):
    def test_orientations_relative_to_a_frame_compose_back_to_the_world(self):
        demo = reference_demonstration(n_samples=50)
        frame = quat.from_rotation_vector(np.array([0.3, -1.2, 2.0]))
        relative = demo.relative_to(frame)
        np.testing.assert_array_equal(relative.position, demo.position)
        np.testing.assert_array_equal(relative.t, demo.t)
        # q_f ⊗ (q_f* ⊗ q) is q again (up to the sign a sign-continuous trajectory may pick).
        back = quat.multiply(frame, relative.quaternion)
        self.assertLess(np.degrees(quat.angular_distance(back, demo.quaternion)).max(), 1e-9)
        # In its own last orientation's frame, a trajectory ends at the identity: θ = 0.
        self.assertLess(abs(demo.relative_to(demo.quaternion[-1]).angle[-1]), 1e-7)


if __name__ == "__main__":
    unittest.main()
