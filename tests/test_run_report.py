"""What a pick-up report measures, on telemetry built by hand and on small simulations: continuity from
the data, indicators of the executed reach against its live goal, the run monitor, a floor that stops a
dropped bottle, contact forces, nothing non-finite in the report."""

import json
import math
import unittest

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant
from pydrake.systems.analysis import Simulator, SimulatorStatus
from pydrake.systems.framework import DiagramBuilder

from edmps_drake.metrics import evaluate
from edmps_drake.pickup.assess import (
    MAX_HAND_STEP,
    Telemetry,
    continuity,
    executed_reach,
    grip_figures,
    live_goal,
    reach_span,
    stage_figures,
)
from edmps_drake.pickup.forces import ContactForceSensor, task_space_forces
from edmps_drake.pickup.monitor import MAX_STEP_ANGLE, POSITION_TOLERANCE, ArmStateMonitor
from edmps_drake.pickup.run import PickupReport, TargetResult
from edmps_drake.pickup.scene import (
    BOTTLE_MASS,
    FLOOR_HEIGHT,
    AddPickupScene,
    DefaultPlantConfig,
    bottle_top_grasp_pose,
)
from edmps_drake.pickup.sequencer import STAGES
from edmps_drake.pickup.targets import APPROACH_HEIGHT
from edmps_drake.systems.robot.panda import AddPanda, MakePandaControllerPlant
from edmps_drake.trajectory import PoseTrajectory

DOWN = np.array([0.0, 1.0, 0.0, 0.0])  # a top grasp: the grasp frame's z along world -z
PERIOD = 0.01


def telemetry(hand: np.ndarray, stage=None, target=None, bottle=None, **extra) -> Telemetry:
    """Telemetry of ``len(hand)`` 100 Hz samples: the hand at ``hand`` (N, 3) pointing down, tracked
    exactly; the phase decays; one bottle (``bottle`` (N, 7), default at rest at the origin)."""
    n = len(hand)
    t = PERIOD * np.arange(n)
    q = np.tile(DOWN, (n, 1))
    stage = np.zeros(n, int) if stage is None else np.asarray(stage)
    target = np.zeros(n, int) if target is None else np.asarray(target)
    bottle = np.tile([0.5, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0], (n, 1)) if bottle is None else bottle
    return Telemetry(
        t,
        hand,
        q,
        hand.copy(),
        q.copy(),
        np.exp(-4.0 * t / max(t[-1], PERIOD)),
        np.zeros((n, 6)),
        target,
        stage,
        bottle[:, None, :],
        **extra,
    )


def straight(start, end, n) -> np.ndarray:
    """A minimum-jerk line from ``start`` to ``end`` in n samples."""
    s = np.linspace(0.0, 1.0, n)[:, None]
    return np.asarray(start) + (10 * s**3 - 15 * s**4 + 6 * s**5) * (np.asarray(end) - np.asarray(start))


class ContinuityTest(unittest.TestCase):
    def setUp(self):
        self.hand = straight([0.3, 0.0, 0.5], [0.5, 0.1, 0.3], 300)  # ≤ 2 mm per sample

    def test_a_smooth_run_from_one_initialize_is_continuous(self):
        figures = continuity(telemetry(self.hand), 1, PERIOD)
        self.assertTrue(figures["continuous"])
        self.assertLess(figures["max_hand_step_m"], MAX_HAND_STEP)
        self.assertAlmostEqual(figures["max_sample_gap_s"], PERIOD)

    def test_a_jump_of_the_hand_is_not_continuous_and_is_located(self):
        hand = self.hand.copy()
        hand[150:] += [0.0, 0.02, 0.0]  # the hand teleports 2 cm at 1.5 s
        figures = continuity(telemetry(hand), 1, PERIOD)
        self.assertFalse(figures["continuous"])
        self.assertGreater(figures["max_hand_step_m"], 0.02)
        self.assertAlmostEqual(figures["max_hand_step_time_s"], 1.5)

    def test_a_jump_inside_a_push_window_is_reported_but_not_judged(self):
        hand = self.hand.copy()
        hand[150:] += [0.0, 0.02, 0.0]
        figures = continuity(telemetry(hand), 1, PERIOD, excluded=[(1.4, 1.6)])
        self.assertTrue(figures["continuous"])
        self.assertGreater(figures["max_hand_step_m"], 0.02)
        self.assertLess(figures["max_hand_step_unperturbed_m"], MAX_HAND_STEP)

    def test_two_initializes_or_a_gap_in_the_samples_is_not_continuous(self):
        self.assertFalse(continuity(telemetry(self.hand), 2, PERIOD)["continuous"])
        log = telemetry(self.hand)
        gapped = Telemetry(
            np.where(log.t > 1.0, log.t + 0.5, log.t),
            *[
                getattr(log, f)
                for f in (
                    "hand_position",
                    "hand_quaternion",
                    "desired_position",
                    "desired_quaternion",
                    "phase",
                    "stiffness",
                    "target_index",
                    "stage",
                    "body_poses",
                )
            ],
        )
        figures = continuity(gapped, 1, PERIOD)
        self.assertFalse(figures["continuous"])
        self.assertAlmostEqual(figures["max_sample_gap_s"], 0.51)


class ExecutedReachTest(unittest.TestCase):
    """The indicators score the hand as logged against the goal it was driven to at the hand-over."""

    @classmethod
    def setUpClass(cls):
        n = 201
        cls.start = np.array([0.3, 0.0, 0.5])
        cls.reference = PoseTrajectory(
            np.linspace(0.0, 2.0, n), straight(cls.start, [0.55, 0.05, 0.3], n), np.tile(DOWN, (n, 1))
        )

    def run_log(self, goal: np.ndarray, miss: np.ndarray, logged_goal: bool):
        """A reach of 200 samples to ``goal`` that ends ``miss`` off it, then 100 approach samples."""
        hand = np.vstack([straight(self.start, goal + miss, 200), np.tile(goal + miss, (100, 1))])
        stage = np.repeat([STAGES.index("reach"), STAGES.index("approach")], [200, 100])
        extra = {}
        if logged_goal:
            extra = {"goal_position": np.tile(goal, (300, 1)), "goal_quaternion": np.tile(DOWN, (300, 1))}
        return telemetry(hand, stage=stage, **extra)

    def indicators(self, log, goal_p, goal_q):
        span = reach_span(log, 0)
        return evaluate(
            self.reference,
            executed_reach(log, span),
            goal_pose=(goal_p, goal_q),
            start_pose=(log.hand_position[span[0]], log.hand_quaternion[span[0]]),
        )

    def test_a_reach_that_ends_5_mm_off_its_logged_goal_has_an_ape_of_5_mm(self):
        goal = np.array([0.6, 0.1, 0.3])
        log = self.run_log(goal, np.array([0.003, 0.004, 0.0]), logged_goal=True)
        span = reach_span(log, 0)
        self.assertEqual(span, (0, 199))
        goal_p, goal_q, source = live_goal(log, 0, span[1], 0, 0.0, APPROACH_HEIGHT, 0.1)
        self.assertEqual(source, "telemetry")
        ape = self.indicators(log, goal_p, goal_q).ape
        np.testing.assert_allclose(ape[:3], [0.003, 0.004, 0.0], atol=1e-12)
        self.assertAlmostEqual(float(np.linalg.norm(ape[:3])), 0.005, places=12)

    def test_without_a_logged_goal_it_is_rebuilt_from_the_bottle_that_moved(self):
        # The bottle stands at (0.5, 0) and is moved 5 cm along y at 1.0 s, in the middle of the reach;
        # the hand arrives exactly at the filtered pre-grasp pose over where it now stands.
        n, moved_at = 300, 100
        bottle = np.tile([0.5, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0], (n, 1))
        bottle[moved_at:, 1] = 0.05
        planned = bottle_top_grasp_pose(RigidTransform([0.5, 0.0, 0.0])).translation() + [0, 0, APPROACH_HEIGHT]
        moved = planned + [0.0, 0.05, 0.0]
        # The filter (T = 0.1 s) has followed the 5 cm to 5 cm · e^{-1 s / 0.1 s} by the hand-over at 1.99 s.
        expected = moved - [0.0, 0.05 * math.exp(-(1.99 - 1.0) / 0.1), 0.0]
        hand = np.vstack([straight(self.start, expected, 200), np.tile(expected, (100, 1))])
        stage = np.repeat([STAGES.index("reach"), STAGES.index("approach")], [200, 100])
        log = telemetry(hand, stage=stage, bottle=bottle)
        goal_p, goal_q, source = live_goal(log, 0, 199, 0, 0.0, APPROACH_HEIGHT, 0.1)
        self.assertIn("rebuilt", source)
        np.testing.assert_allclose(goal_p, expected, atol=1e-4)
        self.assertLess(np.linalg.norm(self.indicators(log, goal_p, goal_q).ape[:3]), 1e-4)
        # Against the goal where the bottle stood, the same executed reach misses by the 5 cm it moved.
        self.assertGreater(np.linalg.norm(self.indicators(log, planned, goal_q).ape[:3]), 0.049)


class MonitorTest(unittest.TestCase):
    """The monitor names what went wrong: a non-finite state, a joint beyond its position or speed limit."""

    @classmethod
    def setUpClass(cls):
        builder = DiagramBuilder()
        cls.plant = builder.AddSystem(MultibodyPlant(2e-3))
        cls.panda = AddPanda(cls.plant)
        cls.plant.Finalize()
        cls.diagram = builder.Build()

    def simulator(self, q=None, v=None):
        simulator = Simulator(self.diagram)
        monitor = ArmStateMonitor(self.plant, self.panda.arm)
        simulator.set_monitor(monitor)
        context = self.plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
        if q is not None:
            self.plant.SetPositions(context, self.panda.arm, q)
        if v is not None:
            self.plant.SetVelocities(context, self.panda.arm, v)
        return simulator, monitor

    def home(self):
        return self.plant.GetPositions(self.plant.CreateDefaultContext(), self.panda.arm)

    def test_a_joint_beyond_its_position_limit(self):
        q = self.home()
        q[3] = self.plant.GetJointByName("panda_joint4").position_lower_limits()[0] - 2 * POSITION_TOLERANCE
        simulator, monitor = self.simulator(q=q)
        status = simulator.AdvanceTo(1.0)
        self.assertEqual(status.reason(), SimulatorStatus.ReturnReason.kReachedTerminationCondition)
        self.assertLess(simulator.get_context().get_time(), 0.01)
        self.assertRegex(
            monitor.failure,
            r"^arm joint 4 beyond its position limit \(-3\.\d+ rad, limit "
            r"-3\.0718\) at 0\.00 s$",
        )

    def test_a_joint_thrown_beyond_its_velocity_limit(self):
        # Faster than a quarter radian a plant step: stopped by name.
        v = np.zeros(7)
        v[1] = -1.2 * MAX_STEP_ANGLE / self.plant.time_step()
        simulator, monitor = self.simulator(v=v)
        simulator.AdvanceTo(1.0)
        self.assertRegex(monitor.failure, r"^arm joint 2 beyond its velocity limit \(-\d+\.\d\d rad/s")

    def test_a_thrown_arm_still_resolved_by_the_step_is_recorded_not_stopped(self):
        # 30x the rated speed (what a 300 N push gives the elbow), well under a quarter radian a step.
        v = np.zeros(7)
        v[1] = -30.0 * self.plant.GetJointByName("panda_joint2").velocity_upper_limits()[0]
        self.assertLess(abs(v[1]) * self.plant.time_step(), MAX_STEP_ANGLE)
        simulator, monitor = self.simulator(v=v)
        simulator.AdvanceTo(0.004)
        self.assertIsNone(monitor.failure)
        self.assertGreater(monitor.peak_speed_ratio[1], 1.0)
        self.assertFalse(np.isnan(monitor.first_over_speed_s[1]))

    def test_a_non_finite_state_is_named(self):
        # (Drake refuses to set a NaN position, so the state the monitor reads is given to its check.)
        monitor = ArmStateMonitor(self.plant, self.panda.arm)
        x = self.plant.GetPositionsAndVelocities(self.plant.CreateDefaultContext())
        x[2] = np.nan
        x[-1] = np.inf
        self.assertEqual(
            monitor.check(x, 12.345),
            "non-finite plant state (panda_panda_joint3_q, panda_hand_panda_finger_joint2_v) at 12.35 s",
        )
        self.assertIsNone(monitor.check(np.nan_to_num(x, nan=0.0, posinf=0.0), 12.345))

    def test_a_healthy_state_runs_to_the_end_and_records_the_peak_speed(self):
        # The unactuated arm sags under gravity: within its limits for 0.1 s, and moving.
        simulator, monitor = self.simulator()
        status = simulator.AdvanceTo(0.1)
        self.assertEqual(status.reason(), SimulatorStatus.ReturnReason.kReachedBoundaryTime)
        self.assertIsNone(monitor.failure)
        self.assertGreater(monitor.peak_speed_ratio.max(), 0.0)
        self.assertTrue(np.all(monitor.peak_limit_excursion <= 0.0))

    def test_bad_bars(self):
        for kwargs in ({"position_tolerance": -0.1}, {"velocity_factor": 0.0}, {"velocity_factor": np.nan}):
            with self.subTest(**kwargs), self.assertRaises(ValueError):
                ArmStateMonitor(self.plant, self.panda.arm, **kwargs)


class ThrownArmTest(unittest.TestCase):
    """A 10⁹ N push throws the arm: the run stops by name, the report and the trajectory are still written,
    nothing non-finite in either, and it is not a success (the CLI exits 1)."""

    def test_a_push_that_throws_the_arm_is_a_named_failure(self):
        import tempfile
        from pathlib import Path

        from edmps_drake.pickup import PickupOptions, learn_pickup_skill, plan_targets, robot_start_pose, run_pickups
        from edmps_drake.pickup.run import write_outputs

        skill = learn_pickup_skill("synthetic", seed=0, start_pose=robot_start_pose(), progress=lambda m: None)
        targets = plan_targets(skill.generalize().goal_pose, seed=0)
        outcome = run_pickups(
            skill, targets, options=PickupOptions(push=(1e9, 0.3), max_time=1.0), progress=lambda m: None, only=[1]
        )
        run = outcome.run
        self.assertRegex(
            run["error"],
            r"^arm joint \d beyond its (position|velocity) limit .* at 0\.3\d s; "
            r"stage 'reach'$",
        )
        self.assertLess(run["sim_time_s"], 0.35)
        self.assertFalse(outcome.targets[0].success)
        report = PickupReport(
            0,
            "synthetic",
            run["realtime_factor"],
            run["sim_time_s"],
            run["wall_time_s"],
            outcome.targets,
            run,
            outcome.perturbations,
        )
        self.assertFalse(report.all_succeeded)
        with tempfile.TemporaryDirectory() as folder:
            write_outputs(report, folder, telemetry=outcome.telemetry)
            written = json.loads((Path(folder) / "report.json").read_text())  # strict JSON: no NaN, inf
            self.assertEqual(written["run"]["error"], run["error"])
            data = np.load(Path(folder) / "trajectory.npz")
            for key in data.files:
                if data[key].dtype.kind in "fc":  # stage_names are strings
                    self.assertTrue(np.isfinite(data[key]).all(), key)
            self.assertGreater(len(data["t"]), 25)  # what it did until then


class FiniteReportTest(unittest.TestCase):
    def test_the_telemetry_stops_before_the_first_non_finite_sample(self):
        hand = straight([0.3, 0.0, 0.5], [0.5, 0.1, 0.3], 100)
        log = telemetry(hand.copy(), grip_force=np.zeros((100, 2)))
        log.grip_force[60, 1] = np.inf
        log.hand_position[70] = np.nan
        cut = log.finite_prefix()
        self.assertEqual(len(cut.t), 60)
        self.assertEqual(cut.grip_force.shape, (60, 2))
        self.assertTrue(all(np.isfinite(a).all() for a in cut.arrays().values() if a.dtype.kind in "fc"))
        whole = telemetry(hand)
        self.assertIs(whole.finite_prefix(), whole)

    def test_a_run_with_an_error_is_not_a_success_and_its_report_is_strict_json(self):
        lifted = TargetResult(
            "blue",
            True,
            0.1,
            True,
            0.0,
            1e-3,
            1e-3,
            1e-3,
            0.0,
            [0.0] * 3,
            [1.0, 0, 0, 0],
            [0.5, 0.0, 0.0],
            {"ape": [math.nan, 0.0]},
        )
        report = PickupReport(0, "synthetic", 1.0, 1.0, 1.0, [lifted], {"error": None, "x": math.inf})
        self.assertTrue(report.all_succeeded)
        self.assertIsNone(json.loads(report.to_json())["run"]["x"])
        report.run["error"] = "arm joint 4 beyond its position limit (-3.2 rad, limit -3.0718) at 1.00 s"
        self.assertFalse(report.all_succeeded)  # the CLI exits 1


def _scene_simulator(placements):
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(DefaultPlantConfig(), builder)
    scene = AddPickupScene(plant, placements)
    plant.Finalize()
    bottles = [b.body.index() for b in scene.bottles]
    sensor = builder.AddSystem(
        ContactForceSensor([(bottles, [scene.floor_body.index()]), (bottles, [scene.table_body.index()])])
    )
    builder.Connect(plant.get_contact_results_output_port(), sensor.get_contact_results_input_port())
    diagram = builder.Build()
    return Simulator(diagram), plant, scene, sensor


class FloorTest(unittest.TestCase):
    def test_a_bottle_dropped_beside_the_table_comes_to_rest_on_the_floor(self):
        # The blue bottle 0.6 m above the floor, beside the table (which ends at x = 0.9 m).
        dropped = RigidTransform([1.2, 0.0, FLOOR_HEIGHT + 0.6])
        simulator, plant, scene, sensor = _scene_simulator([dropped, (0.5, 0.2), (0.6, -0.2), (0.7, 0.1)])
        simulator.AdvanceTo(1.5)
        context = plant.GetMyContextFromRoot(simulator.get_context())
        X = plant.EvalBodyPoseInWorld(context, scene.blue_bottle.body)
        V = plant.EvalBodySpatialVelocityInWorld(context, scene.blue_bottle.body)
        self.assertAlmostEqual(X.translation()[2], FLOOR_HEIGHT, delta=2e-3)  # standing on it
        self.assertLess(np.linalg.norm(V.translational()), 1e-2)
        np.testing.assert_allclose(X.translation()[:2], [1.2, 0.0], atol=0.02)
        table = plant.EvalBodyPoseInWorld(context, scene.table_body)
        np.testing.assert_allclose(table.translation(), [0.3, 0.0, 0.0], atol=1e-12)  # the table stays
        # The contact forces measured: the floor carries the dropped bottle, the table the other three.
        floor, on_table = sensor.get_normal_forces_output_port().Eval(
            sensor.GetMyContextFromRoot(simulator.get_context())
        )
        weight = BOTTLE_MASS * 9.81
        self.assertAlmostEqual(floor, weight, delta=0.02 * weight)
        self.assertAlmostEqual(on_table, 3 * weight, delta=0.02 * 3 * weight)


class TaskSpaceForceTest(unittest.TestCase):
    def test_torques_of_a_known_hand_force_give_it_back(self):
        # τ = -τ_g + Jᵀ F puts F at the grasp frame beyond gravity: the operational-space map returns it.
        from pydrake.multibody.tree import JacobianWrtVariable

        plant, panda = MakePandaControllerPlant()
        context = plant.CreateDefaultContext()
        q = plant.GetPositions(context, panda.arm) + [0.1, 0.2, -0.1, 0.3, 0.0, -0.2, 0.1]
        plant.SetPositions(context, panda.arm, q)
        arm_v = plant.GetVelocitiesFromArray(panda.arm, np.arange(plant.num_velocities(), dtype=float)).astype(int)
        J = plant.CalcJacobianSpatialVelocity(
            context, JacobianWrtVariable.kV, panda.grasp_frame, [0, 0, 0], plant.world_frame(), plant.world_frame()
        )[:, arm_v]
        force = np.array([3.0, -30.0, 12.0])
        tau = -plant.CalcGravityGeneralizedForces(context)[arm_v] + J.T @ np.concatenate([[0, 0, 0], force])
        measured = task_space_forces(
            plant, panda.grasp_frame, np.concatenate([q, np.zeros(7)])[None], tau[None], panda.arm
        )
        np.testing.assert_allclose(measured[0], force, atol=1e-8)


class StageFiguresTest(unittest.TestCase):
    def test_the_phase_is_read_in_the_stage_it_belongs_to(self):
        # The reach's phase decays to 1e-3; a stage after it either sits there (the phase stopped with
        # the reach) or restarts its own phase one sample in and lets it decay.
        n = 200
        stage = np.repeat([STAGES.index("reach"), STAGES.index("approach")], 100)
        log = telemetry(np.zeros((n, 3)), stage=stage)
        phase = log.phase
        phase[:100] = np.exp(np.linspace(0.0, np.log(1e-3), 100))
        phase[100:] = 1e-3
        sitting = stage_figures(log, 0)
        self.assertEqual(list(sitting), ["reach", "approach"])
        self.assertTrue(sitting["reach"]["phase_advanced"])
        self.assertAlmostEqual(sitting["reach"]["phase_end"], 1e-3)
        self.assertFalse(sitting["approach"]["phase_advanced"])
        self.assertAlmostEqual(sitting["approach"]["duration_s"], 1.0)
        phase[100:] = np.exp(np.linspace(np.log(9e-3), np.log(4e-3), 100))  # the reach's decay running on
        self.assertFalse(stage_figures(log, 0)["approach"]["phase_advanced"])
        phase[101:] = np.exp(np.linspace(0.0, -3.0, 99))
        running = stage_figures(log, 0)["approach"]
        self.assertTrue(running["phase_advanced"])
        self.assertAlmostEqual(running["phase_start"], 1.0)
        self.assertAlmostEqual(running["phase_end"], np.exp(-3.0))


class GripFiguresTest(unittest.TestCase):
    def test_grip_forces_over_the_hold(self):
        n = 300
        stage = np.repeat([STAGES.index("close"), STAGES.index("hold"), STAGES.index("place")], 100)
        grip = np.zeros((n, 2))
        grip[100:200] = [40.0, 38.0]
        grip[150, 1] = 20.0
        grip[50] = [60.0, 0.0]
        figures = grip_figures(telemetry(np.zeros((n, 3)), stage=stage, grip_force=grip), 0)
        self.assertAlmostEqual(figures["grip_force_hold_min_N"], 20.0)
        self.assertAlmostEqual(figures["grip_force_max_N"], 60.0)
        self.assertAlmostEqual(figures["grip_force_hold_mean_N"], (40.0 * 100 + 38.0 * 99 + 20.0) / 200)
        self.assertTrue(math.isnan(grip_figures(telemetry(np.zeros((n, 3)), stage=stage), 0)["grip_force_max_N"]))


if __name__ == "__main__":
    unittest.main()
