"""learn_from_demonstrations and LearnedSkill: the whole learning stage."""

import tempfile
import unittest
from pathlib import Path

import numpy as np

from edmps_drake.datasets import shared_file
from edmps_drake.learning import LearnedSkill, learn_from_demonstrations
from edmps_drake.math import quaternion as quat
from edmps_drake.metrics import evaluate
from edmps_drake.mocap import demonstrations_as_poses, hand_cluster, load_vicon_csv, synthetic_pickup_demonstrations
from edmps_drake.mocap.pipeline import demonstration_from_markers


class SyntheticSkillTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.synthetic = synthetic_pickup_demonstrations(n_demos=5, seed=3)
        cls.skill = learn_from_demonstrations(cls.synthetic.poses)

    def test_mean_lies_among_the_demonstrations(self):
        ends = np.array([p.position[-1] for p in self.synthetic.poses])
        self.assertLess(np.linalg.norm(self.skill.mean.position[-1] - ends.mean(0)), 0.01)
        starts = np.array([p.position[0] for p in self.synthetic.poses])
        self.assertLess(np.linalg.norm(self.skill.mean.position[0] - starts.mean(0)), 0.01)

    def test_edmp_reproduces_the_mean(self):
        out = self.skill.generalize()
        self.assertLess(np.abs(out.position - self.skill.mean.position).max(), 2e-3)
        self.assertLess(np.degrees(quat.angular_distance(out.quaternion, self.skill.mean.quaternion).max()), 0.5)

    def test_stiff_at_the_grasp_where_the_demonstrations_agree(self):
        m = self.skill.mean.n_samples
        self.assertEqual(self.skill.covariance.shape, (m, 6, 6))
        k = self.skill.stiffness
        # The demonstrations end on one grasp (they are merged in the goal frame) and start apart, by
        # millimetres along every axis as measured from them directly...
        starts = np.array([p.position[0] - p.position[-1] for p in self.synthetic.poses])
        self.assertGreater(starts.std(axis=0).min(), 3e-3)
        # ...so the schedule, which starts at s = 1, is compliant at the start and stiff at the grasp, per axis.
        self.assertEqual(k.phase[0], 1.0)
        np.testing.assert_array_less(3.0 * k.translational_stiffness[0], k.translational_stiffness[-1])
        # Stiff where the demonstrations agree: stiffness falls as the variance rises.
        variance = self.skill.covariance[:, 0, 0]
        order = np.argsort(variance)
        self.assertGreater(k.translational_stiffness[order[0], 0], k.translational_stiffness[order[-1], 0])

    def test_reference_keeps_relative_angle_clear_of_zero_and_pi(self):
        q_rel = quat.multiply(quat.conjugate(self.skill.reference_quaternion), self.skill.mean.quaternion)
        angle = quat.angular_distance(np.array([1.0, 0, 0, 0]), q_rel)
        self.assertGreater(angle.min(), np.radians(30))
        self.assertLess(angle.max(), np.radians(150))

    def test_generalizes_to_a_new_goal(self):
        goal = (
            self.skill.mean.position[-1] + [0.05, -0.05, 0.0],
            quat.multiply(quat.from_rotation_vector([0, 0, 0.4]), self.skill.mean.quaternion[-1]),
        )
        out = self.skill.generalize(goal)
        row = evaluate(self.skill.mean, out, goal_pose=goal)
        self.assertLess(row.ape[:3].max(), 1e-4)
        self.assertLess(np.degrees(row.orientation_error), 0.05)

    def test_save_load_round_trip_and_rejections(self):
        with tempfile.TemporaryDirectory() as folder:
            path = Path(folder) / "skill.npz"
            self.skill.save(path)
            loaded = LearnedSkill.load(path)
            np.testing.assert_array_equal(loaded.generalize().position, self.skill.generalize().position)
            u = self.skill.normalized_time[:, None]
            np.testing.assert_allclose(loaded.gmr.predict(u), self.skill.gmr.predict(u))
            self.assertEqual(loaded.gmr_input, "normalized_time")
            self.assertEqual(loaded.gmr.n_components_, self.skill.gmr.n_components_)
            np.testing.assert_array_equal(loaded.stiffness.at(0.5)[0], self.skill.stiffness.at(0.5)[0])
            edmp_file = Path(folder) / "edmp.npz"
            self.skill.edmp.save(edmp_file)
            with self.assertRaisesRegex(ValueError, "not a LearnedSkill file"):
                LearnedSkill.load(edmp_file)
            inconsistent = Path(folder) / "inconsistent.npz"
            with np.load(path) as data:
                arrays = {key: data[key] for key in data.files}
            arrays["covariance"] = arrays["covariance"][:3]
            np.savez(inconsistent, **arrays)
            with self.assertRaisesRegex(ValueError, "corrupt skill file.*covariance"):
                LearnedSkill.load(inconsistent)
            path.write_bytes(path.read_bytes()[:100])
            with self.assertRaisesRegex(ValueError, "not a readable skill file"):
                LearnedSkill.load(path)


class MarkerPipelineTest(unittest.TestCase):
    def test_markers_with_preset_give_a_skill_close_to_the_ground_truth(self):
        synthetic = synthetic_pickup_demonstrations(n_demos=4, seed=1)
        from_markers = learn_from_demonstrations(demonstrations_as_poses(synthetic.markers, synthetic.spec))
        ends = np.array([p.position[-1] for p in synthetic.poses])
        self.assertLess(np.linalg.norm(from_markers.mean.position[-1] - ends.mean(0)), 0.015)
        goal_q = np.array([p.quaternion[-1] for p in synthetic.poses])
        errors = [quat.angular_distance(from_markers.mean.quaternion[-1], q) for q in goal_q]
        self.assertLess(np.degrees(np.min(errors)), 10.0)

    def test_markers_without_hand_frame_raise(self):
        synthetic = synthetic_pickup_demonstrations(n_demos=2, seed=1)
        with self.assertRaisesRegex(ValueError, "pass hand_frame"):
            demonstrations_as_poses(synthetic.markers)

    def test_bad_sampling_arguments_raise_by_name(self):
        demos = synthetic_pickup_demonstrations(n_demos=2, seed=0).poses
        for kwargs, message in (
            ({"n_samples": 0}, "n_samples must be an integer of at least 3"),
            ({"n_samples": 2.5}, "n_samples must be an integer"),
            ({"alpha_s": 0.0}, "alpha_s must be a finite positive"),
            ({"alpha_s": -1.0}, "alpha_s must be a finite positive"),
        ):
            with self.subTest(**kwargs), self.assertRaisesRegex(ValueError, message):
                learn_from_demonstrations(demos, **kwargs)

    def test_empty_and_wrong_inputs_raise(self):
        with self.assertRaisesRegex(ValueError, "demos is empty"):
            learn_from_demonstrations([])
        with self.assertRaisesRegex(ValueError, r"demos\[0\] must be"):
            learn_from_demonstrations([np.zeros((10, 7))])


class RealViconSkillTest(unittest.TestCase):
    def test_learn_dr1_to_dr4_and_generalize_to_dr5(self):
        try:
            files = [shared_file("vicon_ue_adl", f"ADL001DR{i}.csv") for i in range(1, 6)]
        except FileNotFoundError as error:
            raise unittest.SkipTest(str(error))
        spec = hand_cluster("R")
        demos = [demonstration_from_markers(load_vicon_csv(f), spec) for f in files]
        skill = learn_from_demonstrations(demos[:4])
        held_out = demos[4]
        out = skill.generalize(held_out.goal_pose, held_out.start_pose, duration=held_out.duration)
        row = evaluate(held_out, out)
        self.assertLess(row.ape[:3].max(), 1e-3)
        self.assertLess(np.degrees(row.orientation_error), 0.1)
        self.assertGreater(row.pcc_c.min(), 0.9)


if __name__ == "__main__":
    unittest.main()
