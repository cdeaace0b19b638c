"""The plant-speed baseline: a recorded pick-up replayed by Drake's C++ systems follows the recorded arm."""

import dataclasses
import unittest

import numpy as np

from edmps_drake.pickup import learn_pickup_skill, plan_targets, robot_start_pose, run_pickups
from edmps_drake.pickup.replay import build_replay_diagram, run_replay


class ReplayTest(unittest.TestCase):
    """One bottle picked up (reach, grasp, lift with its payload, place, release), then replayed."""

    @classmethod
    def setUpClass(cls):
        skill = learn_pickup_skill("synthetic", seed=0, start_pose=robot_start_pose(), progress=lambda m: None)
        cls.targets = plan_targets(skill.generalize().goal_pose, seed=0)
        cls.outcome = run_pickups(skill, cls.targets, progress=lambda m: None, only=[1])
        cls.replay = build_replay_diagram(cls.targets, cls.outcome.telemetry)
        cls.result = run_replay(cls.replay, cls.outcome.telemetry)

    def test_the_run_was_a_pick_up(self):
        self.assertTrue(self.outcome.targets[0].lifted)
        self.assertGreater(np.ptp(self.outcome.telemetry.width_command), 0.05)  # the hand opened and closed

    def test_replay_follows_the_recorded_arm(self):
        r = self.result
        self.assertAlmostEqual(r.sim_time_s, float(self.outcome.telemetry.t[-1]))
        # The arm travels about a radian per joint; the replay stays within 1e-2 rad of it everywhere
        # (the payload is unknown to the IDC's model) and ends on it.
        travel = np.ptp(r.q_recorded, axis=0).max()
        self.assertGreater(travel, 0.3)
        self.assertLess(np.abs(r.q - r.q_recorded).max(), 1e-2)
        self.assertLess(r.final_error_rad, 2e-3)
        self.assertLess(r.rms_error_rad, 3e-3)

    def test_no_python_system_runs_in_the_replay(self):
        python = [
            s.get_name() for s in self.replay.diagram.GetSystems() if not type(s).__module__.startswith("pydrake")
        ]
        self.assertEqual(python, [])

    def test_a_log_without_the_gripper_command_is_refused_by_name(self):
        log = dataclasses.replace(self.outcome.telemetry, width_command=None)
        with self.assertRaisesRegex(ValueError, "width_command"):
            build_replay_diagram(self.targets, log)


if __name__ == "__main__":
    unittest.main()
