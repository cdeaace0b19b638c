"""movement_primitives' CartesianDMP behind the EDMP API (the experiments' third baseline)."""

from __future__ import annotations

import unittest

import numpy as np

from edmps_drake.math import quaternion as quat
from edmps_drake.reference import reference_demonstration

try:
    import movement_primitives  # noqa: F401
except ImportError:
    movement_primitives = None
else:
    from edmps_drake.baselines.movement_primitives import MovementPrimitivesCartesianDMP


@unittest.skipIf(movement_primitives is None, "movement_primitives is not installed (pip install -e '.[experiments]')")
class MovementPrimitivesAdapterTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.demo = reference_demonstration(n_samples=300)
        cls.model = MovementPrimitivesCartesianDMP().fit(cls.demo)

    def test_reproduction_is_the_package_own_on_the_demonstration_grid(self):
        from movement_primitives.dmp import CartesianDMP

        out = self.model.generalize()
        np.testing.assert_allclose(out.t, self.demo.t - self.demo.t[0], atol=1e-9)
        t = self.demo.t - self.demo.t[0]
        direct = CartesianDMP(execution_time=t[-1], dt=t[1] - t[0], n_weights_per_dim=25)
        direct.imitate(t, np.hstack([self.demo.position, self.demo.quaternion]))
        direct.configure(start_y=np.hstack(self.demo.start_pose), goal_y=np.hstack(self.demo.goal_pose))
        y = direct.open_loop()[1][: len(t)]
        np.testing.assert_allclose(out.position, y[:, :3], atol=1e-9)
        self.assertLess(np.degrees(quat.angular_distance(out.quaternion, y[:, 3:])).max(), 1e-6)
        # 25 weights on 300 samples: the package's own accuracy, a few mm.
        self.assertLess(np.abs(out.position - self.demo.position).max(), 5e-3)

    def test_batch_rows_equal_single_calls_for_other_goals_and_durations(self):
        goal_p = self.demo.position[-1] + np.array([[0.05, 0.0, 0.0], [0.0, -0.05, 0.02]])
        turn = quat.from_rotation_vector(np.array([[0.3, 0.0, 0.0], [0.0, 0.0, -0.4]]))
        goal_q = quat.multiply(turn, self.demo.quaternion[-1])
        batch = self.model.generalize_batch(goal_p, goal_q, duration=3.0)
        self.assertAlmostEqual(batch.t[-1], 3.0, places=6)
        for b in range(2):
            single = self.model.generalize((goal_p[b], goal_q[b]), duration=3.0)
            np.testing.assert_allclose(batch.position[b], single.position, atol=1e-12)
            # Slower and to a new goal, yet it arrives (movement_primitives converges near, not at, τ).
            self.assertLess(np.linalg.norm(single.position[-1] - goal_p[b]), 5e-3)

    def test_unfitted_model_and_bad_parameters_say_what_to_do(self):
        with self.assertRaisesRegex(ValueError, "not fitted"):
            MovementPrimitivesCartesianDMP().generalize()
        with self.assertRaisesRegex(ValueError, "alpha_y"):
            MovementPrimitivesCartesianDMP(alpha_y=-1.0).fit(self.demo)


if __name__ == "__main__":
    unittest.main()
