"""System tests of the pick-up: one continuous run over two bottles away from the demonstrated goal with a
push and a moved target, phase stopping against the open-loop phase, two contexts of one diagram, bad
targets, the page."""

import json
import tempfile
import unittest
from pathlib import Path

from unittest import mock

import numpy as np
from pydrake.systems.analysis import Simulator

from edmps_drake.pickup import (
    PickupOptions,
    PickupTarget,
    ReachabilityChecker,
    build_pickup_diagram,
    learn_pickup_skill,
    plan_targets,
    robot_start_pose,
    run_pickups,
)
from edmps_drake.pickup import diagram, targets as targets_module
from edmps_drake.pickup.assess import TRACKING_BAR_ORIENTATION, TRACKING_BAR_POSITION
from edmps_drake.pickup.diagram import plan_reach_durations
from edmps_drake.pickup.run import PickupReport, planned_reach_windows, synthetic_goal_pose, write_outputs
from edmps_drake.pickup.scene import BOTTLE_NAMES

from meshcat_browser import chromium_or_skip, scene_object_names

#: The two yellow bottles of seed 0: neither stands at the demonstrated goal.
ORDER = [1, 2]
PUSH = (30.0, 0.8)  # 30 N, in the first reach
MOVE = 0.05  # 5 cm, 1 s into the second reach


def _skill_and_targets(seed=0):
    start = robot_start_pose()
    skill = learn_pickup_skill("synthetic", seed=seed, start_pose=start, progress=lambda m: None)
    return start, skill, plan_targets(skill.generalize().goal_pose, seed=seed)


class ContinuousPickupTest(unittest.TestCase):
    """One continuous simulation: home -> yellow_1 (pushed mid-reach) -> yellow_2 (moved mid-reach)."""

    @classmethod
    def setUpClass(cls):
        from pydrake.geometry import Meshcat

        cls.folder = tempfile.TemporaryDirectory()
        cls.home, cls.skill, cls.targets = _skill_and_targets()
        second_reach = planned_reach_windows(cls.skill, cls.targets, ORDER)[1]
        cls.options = PickupOptions(push=PUSH, move_target=(MOVE, second_reach[0] + 1.0))
        cls.meshcat = Meshcat()
        cls.outcome = run_pickups(
            cls.skill, cls.targets, meshcat=cls.meshcat, options=cls.options, progress=lambda m: None, only=ORDER
        )
        cls.first, cls.second = cls.outcome.targets
        run = cls.outcome.run
        report = PickupReport(
            0,
            "synthetic",
            run["realtime_factor"],
            run["sim_time_s"],
            run["wall_time_s"],
            cls.outcome.targets,
            run,
            cls.outcome.perturbations,
        )
        write_outputs(report, cls.folder.name, cls.meshcat, cls.outcome.telemetry)

    @classmethod
    def tearDownClass(cls):
        cls.folder.cleanup()

    def test_both_bottles_lifted_and_in_hand(self):
        self.assertIsNone(self.outcome.run["error"])
        for result in (self.first, self.second):
            with self.subTest(result.name):
                self.assertTrue(result.success)
                self.assertGreaterEqual(result.lift_height_m, 0.08)
                self.assertTrue(result.in_hand)
                self.assertLess(np.degrees(result.max_tilt_before_grasp_rad), 2.0)

    def test_the_second_reach_starts_where_the_hand_is(self):
        # Not from home: from the hand as measured after the first bottle's retreat (its pre-grasp pose).
        start = np.array(self.second.reach_start_position)
        self.assertLess(np.linalg.norm(start - self.first.goal_position), 5e-3)
        self.assertGreater(np.linalg.norm(start - self.home[0]), 0.1)
        np.testing.assert_allclose(self.first.reach_start_position, self.home[0], atol=1e-3)

    def test_one_continuous_run_without_a_jump(self):
        log, run = self.outcome.telemetry, self.outcome.run
        # Measured, not stated: one Initialize, no gap in the samples, no hand step over the bar.
        self.assertEqual(run["initializations"], 1)
        self.assertLessEqual(run["max_sample_gap_s"], 0.01 + 1e-9)
        self.assertLessEqual(run["max_hand_step_unperturbed_m"], run["hand_step_bar_m"])
        self.assertTrue(run["continuous"])
        self.assertEqual(run["non_finite_samples_dropped"], 0)
        self.assertEqual(run["bottles_on_floor"], [])
        self.assertLessEqual(np.diff(log.t).max(), 0.01 + 1e-9)  # >= 100 Hz over the whole run
        # Away from the push (which moves the hand itself) and the reach to the moved bottle (which
        # speeds up to its goal moved by 5 cm mid-reach), no 100 Hz step above 5 mm; there, 10 % more.
        push = self.outcome.perturbations["push"]["window_s"]
        moved = (log.t[1:] > self.outcome.perturbations["move_target"]["time_s"]) & (log.stage[1:] == 0)
        outside = ((log.t[1:] < push[0]) | (log.t[:-1] > push[1])) & ~moved
        steps = np.linalg.norm(np.diff(log.hand_position, axis=0), axis=1)
        self.assertLess(steps[outside].max(), 5e-3)
        self.assertLess(steps[moved].max(), 5.5e-3)
        self.assertEqual(sorted(set(log.target_index.tolist())), ORDER)

    def test_push_deviates_delays_the_phase_and_recovers(self):
        push = self.outcome.perturbations["push"]
        self.assertEqual(push["target"], self.targets[ORDER[0]].name)
        self.assertEqual(push["stage"], "reach")
        self.assertGreater(push["max_deviation_m"], 0.01)  # 30 N moved the hand
        self.assertTrue(np.isfinite(push["recovery_time_s"]))
        self.assertGreater(self.first.phase_delay_s, 0.1)  # phase stopping waited for it
        self.assertLess(abs(self.second.phase_delay_s), 0.05)  # an unpushed reach does not wait
        # Outside the push the reach is tracked within the bars.
        self.assertLessEqual(self.first.tracking_rms_position_unperturbed_m, TRACKING_BAR_POSITION)

    def test_moved_bottle_is_followed_and_lifted(self):
        moved = self.outcome.perturbations["move_target"]
        self.assertEqual(moved["target"], self.second.name)
        self.assertEqual(moved["stage"], "reach")
        self.assertAlmostEqual(np.linalg.norm(np.subtract(moved["to"], moved["from"])), MOVE, places=9)
        self.assertTrue(moved["lifted"])
        # The grasp went to the bottle where it was moved to, not where it stood.
        self.assertLess(np.linalg.norm(np.array(self.second.goal_position[:2]) - moved["from"][:2]), 1e-9)
        log = self.outcome.telemetry
        lifted = (log.target_index == ORDER[1]) & (log.stage == 4)
        bottle_xy = log.body_poses[lifted, ORDER[1], :2].mean(axis=0)
        self.assertLess(np.linalg.norm(bottle_xy - np.array(moved["to"][:2])), 0.01)

    def test_reach_tracking_within_bars(self):
        self.assertLessEqual(self.second.tracking_rms_position_unperturbed_m, TRACKING_BAR_POSITION)
        self.assertLessEqual(self.second.tracking_rms_orientation_unperturbed_rad, TRACKING_BAR_ORIENTATION)

    def test_report_and_trajectory_files(self):
        report = json.loads((Path(self.folder.name) / "report.json").read_text())
        run = report["run"]
        # The file holds what the run measured (the verdict and its figures), not a copy of a literal.
        for key in ("continuous", "initializations", "max_sample_gap_s", "max_hand_step_unperturbed_m"):
            self.assertEqual(run[key], self.outcome.run[key], key)
        self.assertEqual({"push", "move_target"}, set(report["perturbations"]))
        for key in ("max_deviation_m", "recovery_time_s"):
            self.assertIn(key, report["perturbations"]["push"])
        target = report["targets"][1]
        for key in (
            "name",
            "success",
            "lift_height_m",
            "tracking_rms_position_m",
            "reach_start_position",
            "reach_start_quaternion",
            "phase_delay_s",
            "indicators",
        ):
            self.assertIn(key, target)
        self.assertEqual(
            set(target["indicators"]), {"ape", "rpe", "pcc_c", "aae", "pcc_r", "orientation_error", "definitions"}
        )
        self.assertEqual(target["indicators"]["definitions"], "paper")
        self.assertEqual(len(target["indicators"]["pcc_r"]), 1, "the paper's one PCCr")
        data = np.load(Path(self.folder.name) / "trajectory.npz")
        n = len(data["t"])
        for key, shape in (
            ("hand_position", (n, 3)),
            ("hand_quaternion", (n, 4)),
            ("desired_position", (n, 3)),
            ("desired_quaternion", (n, 4)),
            ("phase", (n,)),
            ("stiffness", (n, 6)),
            ("target_index", (n,)),
            ("stage", (n,)),
            ("goal_position", (n, 3)),
            ("goal_quaternion", (n, 4)),
        ):
            self.assertEqual(data[key].shape, shape, key)
        self.assertEqual(len(data["stage_names"]), data["stage"].max() + 1)
        self.assertAlmostEqual(data["t"][-1], report["run"]["sim_time_s"], delta=0.011)
        for key, shape in (
            ("grip_force", (n, 2)),
            ("floor_force", (n,)),
            ("arm_state", (n, 14)),
            ("arm_torque", (n, 7)),
        ):
            self.assertEqual(data[key].shape, shape, key)

    def test_indicators_score_the_executed_reach_against_its_live_goal(self):
        for result in (self.first, self.second):
            with self.subTest(result.name):
                ape = np.array(result.indicators["ape"])
                # The position APE is where the logged hand handed over, measured from the live goal: not 0
                # by construction, and within the arrival bars of a tracked reach.
                self.assertAlmostEqual(np.linalg.norm(ape[:3]), result.handover_position_error_m, places=12)
                self.assertGreater(result.handover_position_error_m, 0.0)
                self.assertLess(result.handover_position_error_m, 3e-3)
                self.assertTrue(result.stages["reach"]["phase_advanced"])
        # The moved bottle's live goal is over where it was moved to; the planned goal where it stood.
        moved = self.outcome.perturbations["move_target"]
        self.assertLess(np.linalg.norm(np.array(self.second.live_goal_position[:2]) - moved["to"][:2]), 2e-3)
        self.assertGreater(
            np.linalg.norm(np.array(self.second.live_goal_position[:2]) - np.array(self.second.goal_position[:2])),
            0.045,
        )
        np.testing.assert_allclose(self.first.live_goal_position, self.first.goal_position, atol=1e-3)

    def test_forces_are_measured(self):
        # The controller's pull back against a 30 N push, from its actual torques, is of the push's size ...
        push = self.outcome.perturbations["push"]
        self.assertGreater(push["max_restoring_force_N"], 15.0)
        self.assertLess(push["max_restoring_force_N"], 60.0)
        # ... and both fingers press on the held bottle (contact results) as hard as the gripper squeezes
        # (its force limit, 40 N a finger, PandaGripperController's default).
        for result in (self.first, self.second):
            self.assertGreater(result.grip_force_hold_min_N, 20.0)
            self.assertAlmostEqual(result.grip_force_hold_mean_N, 40.0, delta=4.0)

    def test_meshcat_page_shows_panda_and_bottles(self):
        chromium = chromium_or_skip()
        names = set(scene_object_names(Path(self.folder.name) / "meshcat.html", chromium))
        self.assertIn("panda_link0", names)
        self.assertIn("panda_hand", names)
        self.assertIn("table", names)
        self.assertTrue({f"bottle_{t.name}" for t in self.targets} <= names, msg=f"scene objects: {sorted(names)}")


class PhaseStoppingTest(unittest.TestCase):
    """The same push with the open-loop phase: no delay, the commanded path runs away from the hand."""

    @classmethod
    def setUpClass(cls):
        cls.home, cls.skill, cls.targets = _skill_and_targets()
        options = PickupOptions(push=PUSH, error_gain=0.0, max_time=2.6)
        cls.outcome = run_pickups(cls.skill, cls.targets, options=options, progress=lambda m: None, only=ORDER[:1])

    def test_open_loop_phase_is_not_delayed(self):
        self.assertLess(abs(self.outcome.targets[0].phase_delay_s), 0.02)
        self.assertGreater(self.outcome.perturbations["push"]["max_deviation_m"], 0.01)

    def test_a_run_stopped_early_reports_what_it_did(self):
        self.assertIn("max_time", self.outcome.run["error"])
        self.assertFalse(self.outcome.targets[0].success)
        self.assertAlmostEqual(self.outcome.run["sim_time_s"], 2.6)
        self.assertTrue(np.isfinite(self.outcome.targets[0].tracking_rms_position_m))


class TwoContextsTest(unittest.TestCase):
    """Everything that changes lives in the Context: two contexts of one diagram give the same run."""

    def test_two_contexts_one_after_the_other(self):
        _, skill, targets = _skill_and_targets()
        pd = build_pickup_diagram(skill, targets, order=ORDER[:1])
        runs = []
        for _ in range(2):
            simulator = Simulator(pd.diagram)
            simulator.AdvanceTo(1.0)
            context = simulator.get_context()
            log = pd.log.FindLog(context)
            state = context.get_discrete_state()
            runs.append(
                (
                    log.data().copy(),
                    np.concatenate([state.get_vector(i).CopyToVector() for i in range(state.num_groups())]),
                )
            )
        np.testing.assert_array_equal(runs[0][0], runs[1][0])
        np.testing.assert_array_equal(runs[0][1], runs[1][1])
        self.assertEqual(runs[0][0].shape[1], 101)  # not appended to the first run's log


class ReachDurationTest(unittest.TestCase):
    def test_a_too_short_duration_is_stretched_to_the_speed_limit(self):
        # `pickup --duration 0.002` used to fail after learning (dt above the duration) or,
        # before, to run reaches no arm could track.
        start = robot_start_pose()
        skill = learn_pickup_skill("synthetic", seed=1, start_pose=start, progress=lambda m: None)
        targets = plan_targets(synthetic_goal_pose(), seed=0)
        order = list(range(len(targets)))
        short = plan_reach_durations(skill, targets, order, start, 0.002)
        self.assertEqual(short, plan_reach_durations(skill, targets, order, start, 0.01))
        self.assertGreaterEqual(min(short), 0.5)
        self.assertEqual(plan_reach_durations(skill, targets, order, start, 30.0), [30.0] * len(targets))


class PlannedOnceTest(unittest.TestCase):
    """run_pickups plans the reaches once, from one robot model, and the diagram runs that plan."""

    @classmethod
    def setUpClass(cls):
        cls.start, cls.skill, cls.targets = _skill_and_targets()

    def test_the_plan_is_made_once_and_handed_to_the_diagram(self):
        from edmps_drake.pickup import run as run_module
        from edmps_drake.systems.robot import panda as panda_module

        class Built(Exception):
            pass

        returned = []
        plans = mock.Mock(side_effect=lambda *a, **k: returned.append(plan_reach_durations(*a, **k)) or returned[-1])
        models = mock.Mock(wraps=panda_module.MakePandaControllerPlant)
        with (
            mock.patch.object(run_module, "plan_reach_durations", plans),
            mock.patch.object(targets_module, "MakePandaControllerPlant", models),
            mock.patch.object(run_module, "build_pickup_diagram", side_effect=Built) as build,
            self.assertRaises(Built),
        ):
            run_module.run_pickups(
                self.skill, self.targets, options=PickupOptions(move_target=(0.05, 1.0)), progress=lambda m: None
            )
        self.assertEqual(plans.call_count, 1)
        self.assertEqual(models.call_count, 1)
        np.testing.assert_array_equal(plans.call_args.args[3][0], self.start[0])  # from the home pose
        self.assertEqual(build.call_args.kwargs["reach_durations"], returned[0])

    def test_the_diagram_runs_the_durations_it_is_given(self):
        pd = build_pickup_diagram(self.skill, self.targets, order=ORDER, reach_durations=[3.0, 2.5])
        self.assertEqual(pd.reach_durations, [3.0, 2.5])
        planned = build_pickup_diagram(self.skill, self.targets, order=ORDER)
        self.assertEqual(
            planned.reach_durations, plan_reach_durations(self.skill, self.targets, ORDER, self.start, 2.0)
        )
        with self.assertRaisesRegex(ValueError, "reach_durations must hold one τ per target"):
            build_pickup_diagram(self.skill, self.targets, order=ORDER, reach_durations=[3.0])


class BadTargetTest(unittest.TestCase):
    """Invalid targets are reported before anything is simulated."""

    @classmethod
    def setUpClass(cls):
        cls.start = robot_start_pose()
        cls.skill = learn_pickup_skill("synthetic", seed=1, start_pose=cls.start, progress=lambda m: None)

    def setUp(self):
        self.valid = plan_targets(synthetic_goal_pose(), seed=0)

    def run_with(self, target=None, targets=None):
        """Runs a valid set of targets with ``target`` in place of the last yellow one."""
        targets = targets if targets is not None else self.valid[:-1] + [target]
        return run_pickups(self.skill, targets, progress=self.fail_if_simulating)

    def fail_if_simulating(self, message):
        self.fail(f"simulation started for an invalid target: {message}")

    def yellow(self, x, y, hand_yaw=0.0):
        return PickupTarget("yellow_3", "yellow", (x, y, 0.0), hand_yaw)

    def test_unreachable_target(self):
        with self.assertRaisesRegex(ValueError, "outside the Panda's reach"):
            self.run_with(self.yellow(0.85, 0.45))  # on the table, 0.98 m from the shoulder

    def test_target_the_arm_cannot_orient_to(self):
        with self.assertRaisesRegex(ValueError, "no joint configuration"):
            self.run_with(self.yellow(-0.2, -0.2))  # behind the robot

    def test_nan_target(self):
        # A NaN yaw used to reach Drake's MakeZRotation, which exits the process.
        for field, placement, hand_yaw in (
            ("x", (np.nan, 0.0, 0.0), 0.0),
            ("y", (0.5, np.inf, 0.0), 0.0),
            ("yaw", (0.5, 0.0, np.nan), 0.0),
            ("hand_yaw", (0.5, 0.0, 0.0), np.nan),
        ):
            with self.subTest(field), self.assertRaisesRegex(ValueError, f"{field} must be a finite number"):
                PickupTarget("nan", "yellow", placement, hand_yaw)

    def test_target_inside_the_table(self):
        with self.assertRaisesRegex(ValueError, "inside or too close to the table"):
            ReachabilityChecker().check("sunk", [0.5, 0.0, -0.05], [0.0, 1.0, 0.0, 0.0])

    def test_bottle_off_the_table(self):
        # (0.2, 0.75) fell off the table edge (y = 0.7) and was reported 1.7 m below it.
        for x, y in ((0.2, 0.75), (-0.35, 0.3), (0.89, 0.0), (0.5, -0.68)):
            with self.subTest(x=x, y=y), self.assertRaisesRegex(ValueError, "not fully on the table"):
                self.run_with(self.yellow(x, y))

    def test_bottles_too_close_together(self):
        blue = self.valid[0]
        with self.assertRaisesRegex(ValueError, "'blue' and 'yellow_3'.*apart"):
            self.run_with(self.yellow(blue.placement[0] + 0.01, blue.placement[1]))

    def test_bottle_on_the_robot_base(self):
        with self.assertRaisesRegex(ValueError, "from the robot base"):
            self.run_with(self.yellow(0.15, -0.1))

    def test_one_target_per_scene_bottle(self):
        with self.assertRaisesRegex(ValueError, "the scene has 4 bottles"):
            self.run_with(targets=self.valid[:1])
        with self.assertRaisesRegex(ValueError, "order the targets blue, yellow"):
            self.run_with(targets=self.valid[::-1])

    def test_move_target_must_fall_in_a_reach(self):
        first_reach_end = planned_reach_windows(self.skill, self.valid)[0][1]
        with self.assertRaisesRegex(ValueError, "--move-target .*T must fall in a reach"):
            run_pickups(
                self.skill,
                self.valid,
                options=PickupOptions(move_target=(0.05, first_reach_end + 0.5)),
                progress=self.fail_if_simulating,
            )

    def test_lifted_pose_uses_the_diagram_lift_height(self):
        self.assertEqual(diagram.LIFT_HEIGHT, targets_module.LIFT_HEIGHT)
        with (
            mock.patch.object(targets_module, "LIFT_HEIGHT", 2.0),
            self.assertRaisesRegex(ValueError, r"'blue \(lift\)'.*outside the Panda's reach"),
        ):
            ReachabilityChecker().check_targets(self.valid)


class TargetPlanTest(unittest.TestCase):
    def test_blue_at_demonstrated_goal_and_yellows_apart(self):
        goal = (np.array([0.55, 0.05, 0.27]), np.array([0.0, 1.0, 0.0, 0.0]))
        targets = plan_targets(goal, seed=4)
        self.assertEqual([t.colour for t in targets], ["blue", "yellow", "yellow", "yellow"])
        np.testing.assert_allclose(targets[0].placement[:2], goal[0][:2])
        xy = np.array([t.placement[:2] for t in targets])
        distances = np.linalg.norm(xy[:, None] - xy[None], axis=-1)[np.triu_indices(4, 1)]
        self.assertGreaterEqual(distances.min(), 0.15)
        self.assertEqual(plan_targets(goal, seed=4), targets)  # seeded
        self.assertNotEqual(plan_targets(goal, seed=5), targets)

    def test_target_names_are_the_scene_bottle_names(self):
        targets = plan_targets(synthetic_goal_pose(), seed=0)
        self.assertEqual(tuple(f"bottle_{t.name}" for t in targets), BOTTLE_NAMES)

    def test_too_many_bottles_asks_for_fewer(self):
        # The for/else raised RuntimeError here, so the ValueError was dead code.
        with self.assertRaisesRegex(ValueError, "n_yellow: only .* ask for fewer"):
            plan_targets(synthetic_goal_pose(), seed=0, n_yellow=30)

    def test_blue_bottle_must_stand_on_the_table(self):
        goal = (np.array([0.2, 0.8, 0.3]), np.array([0.0, 1.0, 0.0, 0.0]))
        with self.assertRaisesRegex(ValueError, "demonstrated_goal.*not fully on the table"):
            plan_targets(goal, seed=0)


class SuccessNeedsTrackingTest(unittest.TestCase):
    """A bottle lifted after a reach that was not tracked is not a success (issue 8: 215-309 mm RMS
    reaches were counted as lifted)."""

    @staticmethod
    def telemetry(reach_error: float):
        from edmps_drake.pickup.assess import Telemetry

        n = 400
        t = 0.01 * np.arange(n)
        stage = np.repeat([0, 1, 2, 3, 4, 5], [100, 60, 60, 60, 60, 60])
        hand = np.tile([0.5, 0.0, 0.3], (n, 1))
        desired = hand.copy()
        desired[stage == 0, 0] += reach_error
        q = np.tile([0.0, 1.0, 0.0, 0.0], (n, 1))
        bottle = np.tile([0.5, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0], (n, 2, 1))
        bottle[stage == 4, 0, 2] = 0.1  # lifted 10 cm during the hold ...
        hand[stage == 4, 2] = 0.1 + 0.2 - 0.0175  # ... with the cap in the hand
        phase = np.exp(-2.0 * t)
        return Telemetry(t, hand, q, desired, q, phase, np.full((n, 6), 500.0), np.zeros(n, int), stage, bottle)

    def test_untracked_reach_fails(self):
        from edmps_drake.pickup.assess import assess_target

        good = assess_target(self.telemetry(1e-3), 0, 0, 2.0, 4.0)
        bad = assess_target(self.telemetry(0.2), 0, 0, 2.0, 4.0)
        self.assertTrue(good["success"])
        self.assertGreaterEqual(bad["lift_height_m"], 0.08)
        self.assertTrue(bad["in_hand"])
        self.assertFalse(bad["tracked"])
        self.assertFalse(bad["success"])


if __name__ == "__main__":
    unittest.main()
