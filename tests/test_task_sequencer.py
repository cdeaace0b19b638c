"""TaskSequencer of the continuous pick-up, its stage primitive and the pose segments, on their own (no plant):
the stages run on the phase, hand over on arrival, and fail (or drop) by name."""

import unittest

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.analysis import Simulator

from edmps_drake.math import quaternion as quat
from edmps_drake.systems.robot.gripper import GRIPPER_CLOSED, GRIPPER_OPEN
from edmps_drake.pickup.pose_segment import PoseSegment
from edmps_drake.pickup.sequencer import STAGE_DURATIONS, STAGES, TIMEOUT_MARGIN, TaskSequencer
from edmps_drake.pickup.stages import StagePrimitive, nominal_progress

DT = 0.01
ALPHA_S = 4.0
CAP = 0.03
#: A phase that has run out (u = 1) and one halfway through its stage (u = 0.5).
SPENT, HALFWAY = 0.005, float(np.exp(-0.5 * ALPHA_S))


class TaskSequencerTest(unittest.TestCase):
    """Two targets; the inputs the plant and the canonical system would give are fixed by hand."""

    def setUp(self):
        self.sequencer = TaskSequencer(
            [2, 0],
            [2.0, 2.5],
            DT,
            alpha_s=ALPHA_S,
            open_width=GRIPPER_OPEN,
            closed_width=GRIPPER_CLOSED,
            cap_width=CAP,
            approach_height=0.08,
            lift_height=0.1,
            place_clearance=0.003,
        )
        self.simulator = Simulator(self.sequencer)
        self.context = self.simulator.get_mutable_context()
        down = RotationMatrix.MakeXRotation(np.pi)
        self.grasp = RigidTransform(down, [0.5, 0.1, 0.2])
        self.pre_grasp = RigidTransform(down, [0.5, 0.1, 0.28])
        self.reach_pose = self.pre_grasp
        self.fix("reach_pose", AbstractValue.Make(self.reach_pose))
        self.fix("grasp_pose", AbstractValue.Make(self.grasp))
        self.fix("pre_grasp_pose", AbstractValue.Make(self.pre_grasp))
        self.fix("measured_grasp_pose", AbstractValue.Make(self.grasp))
        for name, value in (("reach_velocity", 1.0), ("reach_acceleration", 2.0), ("reach_stiffness", 300.0)):
            self.fix(name, np.full(6, value))
        self.fix("reach_movement", [0.0])
        self.fix("phase_movement", [0.0])
        self.fix("phase", [1.0])
        self.fix("phase_rate", [-ALPHA_S / 2.0])
        self.hand_at(self.pre_grasp)
        self.fingers(GRIPPER_OPEN)
        # Between ticks from here on: every step below is exactly one update.
        self.simulator.AdvanceTo(0.5 * DT)

    # -- the plant and the canonical system, by hand -------------------------------------
    def fix(self, name, value):
        self.sequencer.GetInputPort(name).FixValue(self.context, value)

    def output(self, name):
        return self.sequencer.GetOutputPort(name).Eval(self.context)

    def stage(self):
        return STAGES[int(self.output("stage")[0])]

    def hand_at(self, X, speed=0.0):
        self.fix("hand_pose", AbstractValue.Make(X))
        self.fix("hand_velocity", np.array([0.0, 0.0, 0.0, speed, 0.0, 0.0]))

    def fingers(self, gap, rate=0.0):
        self.fix("finger_state", np.array([0.5 * gap, 0.5 * gap, 0.5 * rate, 0.5 * rate]))

    def step(self, phase=None):
        """One update; then the canonical system (and the EDMP) follow the counters, as they do a step later."""
        self.simulator.AdvanceTo(self.context.get_time() + DT)
        self.fix("phase_movement", self.output("phase_movement"))
        self.fix("reach_movement", self.output("movement"))
        if phase is not None:
            self.fix("phase", [phase])

    def desired(self):
        return self.output("desired_pose").translation().copy()

    def run_through(self, stage, phase=SPENT):
        """Steps (every phase spent, the hand on every goal) until ``stage`` has begun; then its phase is ``phase``."""
        for _ in range(20):
            if self.stage() == stage:
                self.fix("phase", [phase])
                return
            self.hand_at(self.output("goal_pose"))
            carrying = self.stage() in ("lift", "hold", "place")
            self.fix("measured_grasp_pose", AbstractValue.Make(self.output("goal_pose") if carrying else self.grasp))
            self.fingers(CAP if self.stage() in ("close", "lift", "hold", "place") else GRIPPER_OPEN)
            self.step(SPENT)
        self.fail(f"did not get to {stage}; at {self.stage()}")

    # -- tests ---------------------------------------------------------------------------
    def test_reach_hands_over_on_arrival_not_when_its_phase_ends(self):
        self.hand_at(RigidTransform(self.pre_grasp.rotation(), [0.5, 0.1, 0.31]))  # 3 cm short
        self.step(SPENT)
        self.step()
        self.assertEqual(self.stage(), "reach")  # the phase has run out, the hand is not there
        self.assertTrue(self.output("desired_pose").IsExactlyEqualTo(self.reach_pose))
        np.testing.assert_array_equal(self.output("stiffness"), np.full(6, 300.0))
        self.hand_at(RigidTransform(self.pre_grasp.rotation(), [0.5, 0.1, 0.2815]))  # 1.5 mm: there ...
        self.hand_at(RigidTransform(self.pre_grasp.rotation(), [0.5, 0.1, 0.2815]), speed=0.02)
        self.step()
        self.assertEqual(self.stage(), "reach")  # ... but still moving at 2 cm/s
        self.hand_at(RigidTransform(self.pre_grasp.rotation(), [0.5, 0.1, 0.2815]), speed=0.005)
        self.step(1.0)
        self.assertEqual(self.stage(), "approach")
        # The approach starts where the reach was commanded, at rest, until its own phase has started.
        np.testing.assert_allclose(self.desired(), self.reach_pose.translation(), atol=1e-12)
        np.testing.assert_array_equal(self.output("desired_spatial_velocity"), np.zeros(6))

    def test_settle_is_set_only_while_a_stage_waits_for_arrival(self):
        short = RigidTransform(self.pre_grasp.rotation(), [0.5, 0.1, 0.283])  # 3 mm short
        self.hand_at(short)
        self.assertEqual(self.output("settle")[0], 0.0)  # the reach's phase runs: moving
        self.step(SPENT)
        self.step()
        self.assertEqual(self.stage(), "reach")
        self.assertEqual(self.output("settle")[0], 1.0)  # run out, not there: settling
        self.hand_at(self.pre_grasp)
        self.step(1.0)
        self.assertEqual(self.stage(), "approach")  # a new motion: no settling
        self.assertEqual(self.output("settle")[0], 0.0)
        self.run_through("lift", phase=HALFWAY)
        self.assertEqual(self.output("settle")[0], 0.0)  # halfway through the lift
        self.fix("phase", [SPENT])
        self.assertEqual(self.output("settle")[0], 1.0)
        self.run_through("release", phase=SPENT)  # on the fingers, not on arrival
        self.assertEqual(self.output("settle")[0], 0.0)

    def test_a_stage_moves_with_its_phase_not_with_time(self):
        self.run_through("lift", phase=HALFWAY)
        lift = self.grasp.translation() + [0.0, 0.0, 0.1]
        halfway = self.desired()
        np.testing.assert_allclose(halfway, 0.5 * (self.grasp.translation() + lift), atol=1e-9)
        # Time goes on with the phase held (a pushed hand, phase stopping): the lift waits.
        for _ in range(30):
            self.step()
        self.assertEqual(self.stage(), "lift")
        np.testing.assert_allclose(self.desired(), halfway, atol=1e-12)
        # Its speed is the phase's (of the last step): a phase running at half speed halves the velocity.
        self.fix("phase_rate", [-ALPHA_S / STAGE_DURATIONS["lift"] * HALFWAY])
        self.step()
        v_full = self.output("desired_spatial_velocity")[5]
        self.fix("phase_rate", [-ALPHA_S / STAGE_DURATIONS["lift"] * HALFWAY * 0.5])
        self.step()
        v_half = self.output("desired_spatial_velocity")[5]
        self.assertGreater(v_full, 0.0)
        self.assertAlmostEqual(v_half, 0.5 * v_full, places=12)
        self.fix("phase", [SPENT])
        np.testing.assert_allclose(self.desired(), lift, atol=1e-12)

    def test_the_approach_follows_the_live_goal_until_the_fingers_close(self):
        self.run_through("approach", phase=SPENT)
        moved = RigidTransform(RotationMatrix.MakeZRotation(0.1) @ self.grasp.rotation(), [0.52, 0.1, 0.2])
        self.fix("grasp_pose", AbstractValue.Make(moved))
        self.step()  # sampled at the update
        self.assertTrue(self.output("desired_pose").IsNearlyEqualTo(moved, 1e-9))
        self.assertTrue(self.output("goal_pose").IsNearlyEqualTo(moved, 1e-9))
        self.run_through("close")
        # Closed: the goal is latched; the bottle moving on does not move the hand.
        self.fix("grasp_pose", AbstractValue.Make(self.grasp))
        self.fingers(0.05, rate=-0.1)
        self.step()
        self.assertEqual(self.stage(), "close")
        self.assertTrue(self.output("desired_pose").IsNearlyEqualTo(moved, 1e-9))
        self.assertEqual(self.output("width_command")[0], GRIPPER_CLOSED)

    def test_close_hands_over_when_the_fingers_stop_on_the_cap(self):
        self.run_through("close")
        self.fingers(0.05, rate=-0.1)  # still closing
        self.step()
        self.fingers(CAP + 0.002, rate=-0.05)  # on the cap, still squeezing in
        self.step()
        self.assertEqual(self.stage(), "close")
        self.fingers(CAP + 0.002, rate=-0.001)
        self.step()
        self.assertEqual(self.stage(), "lift")
        self.assertEqual(self.sequencer.outcomes(self.context), [None, None])

    def test_fingers_closed_on_nothing_fail_by_name_and_the_run_goes_on(self):
        self.run_through("close")
        self.fingers(0.001)
        self.step()
        self.step()
        self.assertEqual(self.stage(), "release")
        outcome = self.sequencer.outcomes(self.context)[0]
        self.assertEqual(
            (outcome["outcome"], outcome["stage"], outcome["cause"]), ("failed", "close", "closed on nothing")
        )
        self.assertEqual(self.output("width_command")[0], GRIPPER_OPEN)
        self.run_through("retreat")
        # The retreat goes up from where the hand was, to the pre-grasp height, then to the next target.
        self.assertGreater(self.output("goal_pose").translation()[2], self.grasp.translation()[2] + 0.079)
        self.run_through("reach")
        self.assertEqual(self.output("target")[0], 0.0)
        self.assertEqual(self.output("movement")[0], 1.0)

    def test_a_dropped_bottle_is_reported_and_the_hand_opens_and_retreats(self):
        self.run_through("hold", phase=HALFWAY)
        self.hand_at(self.output("goal_pose"))
        self.fix("measured_grasp_pose", AbstractValue.Make(self.output("goal_pose")))
        self.step()
        self.assertEqual(self.stage(), "hold")
        fallen = RigidTransform(self.grasp.rotation(), self.output("goal_pose").translation() - [0.0, 0.0, 0.05])
        self.fix("measured_grasp_pose", AbstractValue.Make(fallen))  # the cap left the hand: 5 cm
        t = self.context.get_time()
        self.step()
        self.assertEqual(self.stage(), "release")
        dropped = self.sequencer.outcomes(self.context)[0]
        self.assertEqual((dropped["outcome"], dropped["stage"], dropped["cause"]), ("dropped", "hold", "dropped"))
        self.assertAlmostEqual(dropped["time_s"], t + 0.5 * DT, delta=1e-9)
        self.step()  # the hand is at rest: it opens
        self.assertEqual(self.output("width_command")[0], GRIPPER_OPEN)
        self.run_through("retreat")
        self.run_through("reach")
        self.assertIsNone(self.sequencer.outcomes(self.context)[1])

    def test_a_thrown_hand_is_braked_where_it_is_and_retreats_from_there(self):
        self.run_through("hold", phase=HALFWAY)
        held = self.output("goal_pose").translation().copy()
        self.hand_at(self.output("goal_pose"))
        self.fix("measured_grasp_pose", AbstractValue.Make(self.output("goal_pose")))
        self.step()
        down = self.grasp.rotation()
        thrown = RigidTransform(down, held + [0.0, 0.4, -0.05])  # a push threw the hand 40 cm
        self.hand_at(thrown, speed=2.0)
        self.fix("measured_grasp_pose", AbstractValue.Make(RigidTransform(down, held)))  # the bottle stayed
        self.step()
        self.assertEqual(self.stage(), "release")
        # Held where the hand is, not pulled back 40 cm across the table by the spring, and the
        # fingers kept closed while it flies (opening them would fling what is still between them).
        np.testing.assert_allclose(self.desired(), thrown.translation(), atol=1e-12)
        self.assertEqual(self.output("width_command")[0], GRIPPER_CLOSED)
        further = RigidTransform(down, held + [0.0, 0.45, -0.05])
        self.hand_at(further, speed=1.0)
        self.step()
        self.assertEqual(self.stage(), "release")
        np.testing.assert_allclose(self.desired(), further.translation(), atol=1e-12)
        self.assertEqual(self.output("width_command")[0], GRIPPER_CLOSED)
        self.hand_at(further, speed=0.0)
        self.step()
        self.assertEqual(self.output("width_command")[0], GRIPPER_OPEN)  # at rest: now the hand opens
        self.fingers(GRIPPER_OPEN)
        self.step(1.0)
        self.assertEqual(self.stage(), "retreat")  # open: up from where it is
        np.testing.assert_allclose(self.desired(), further.translation(), atol=1e-12)
        self.assertGreater(self.output("goal_pose").translation()[2], self.grasp.translation()[2] + 0.079)

    def test_a_stage_that_does_not_arrive_times_out(self):
        self.run_through("lift", phase=SPENT)
        self.hand_at(self.grasp)  # held down 10 cm below the lift
        self.fix("measured_grasp_pose", AbstractValue.Make(self.grasp))  # with the bottle in it
        start = self.context.get_time()
        while self.stage() == "lift" and self.context.get_time() < start + 10.0:
            self.step()
        failed = self.sequencer.outcomes(self.context)[0]
        self.assertEqual((failed["stage"], failed["cause"]), ("lift", "timeout"))
        self.assertAlmostEqual(failed["time_s"] - start, STAGE_DURATIONS["lift"] + TIMEOUT_MARGIN, delta=2 * DT)

    def test_every_stage_has_its_own_phase_movement(self):
        plan = self.sequencer.phase_plan()
        self.assertEqual(len(plan), 2 * (len(STAGES) - 1))
        self.assertEqual(plan[0], 2.0)
        self.assertEqual(plan[len(STAGES) - 1], 2.5)  # the second target's reach
        seen = [self.output("phase_movement")[0]]
        for stage in (*STAGES[1:-1], "reach"):
            self.run_through(stage)
            seen.append(self.output("phase_movement")[0])
        self.assertEqual(seen, list(range(len(STAGES))))  # the next reach: movement 8

    def test_the_edmp_gets_the_phase_of_its_reach_only(self):
        self.fix("phase", [0.3])
        self.assertEqual(self.output("reach_phase")[0], 0.3)
        self.run_through("approach", phase=0.3)
        self.assertLess(self.output("reach_phase")[0], 1e-9)
        self.assertEqual(self.output("reach_phase_rate")[0], 0.0)

    def test_state_lives_in_the_context(self):
        self.run_through("lift")
        fresh = self.sequencer.CreateDefaultContext()
        self.assertEqual(self.sequencer.GetOutputPort("stage").Eval(fresh)[0], 0.0)

    def test_rejects_bad_parameters(self):
        common = dict(
            alpha_s=ALPHA_S,
            open_width=GRIPPER_OPEN,
            cap_width=CAP,
            approach_height=0.08,
            lift_height=0.1,
            place_clearance=0.003,
        )
        for kwargs, message in (
            ({"targets": [], "reach_durations": 2.0}, "targets"),
            ({"targets": [0], "reach_durations": -1.0}, "reach_durations"),
            ({"targets": [0], "reach_durations": 2.0, "durations": {"lift": 1.0}}, "durations"),
        ):
            with self.subTest(message), self.assertRaisesRegex(ValueError, message):
                TaskSequencer(dt=DT, **kwargs, **common)


def _generic_turn():
    # A generic start orientation and a tilted rotation, so a body-frame ω or a wrong
    # sign/order of the quaternion product would not match the world-frame derivative.
    q0 = quat.from_rotation_vector([0.3, -0.5, 0.9])
    q1 = quat.multiply(quat.from_rotation_vector(0.8 * np.array([1.0, 2.0, -1.0]) / np.sqrt(6.0)), q0)
    return np.array([0.5, 0.1, 0.3]), q0, np.array([0.4, -0.1, 0.4]), q1


class StagePrimitiveTest(unittest.TestCase):
    def test_rates_match_finite_differences_of_a_slowed_phase(self):
        # The phase at a constant κ = 0.6 of its open-loop speed: s(t) = exp(-α_s κ t / τ).
        p0, q0, p1, q1 = _generic_turn()
        primitive, tau, kappa = StagePrimitive(p0, q0, p1, q1), 1.2, 0.6
        phase = lambda t: np.exp(-ALPHA_S * kappa * t / tau)  # noqa: E731
        rate = lambda t: -ALPHA_S * kappa / tau * phase(t)  # noqa: E731
        pose = lambda t: primitive.pose(nominal_progress(phase(t), rate(t), ALPHA_S)[0])  # noqa: E731
        twist = lambda t: primitive.rates(*nominal_progress(phase(t), rate(t), ALPHA_S))  # noqa: E731
        h = 1e-5
        for t in (0.3, 0.9, 1.4):
            (p_minus, q_minus), (p_plus, q_plus) = pose(t - h), pose(t + h)
            V, A = twist(t)
            omega = quat.to_rotation_vector(quat.multiply(q_plus, quat.conjugate(q_minus))) / (2 * h)
            np.testing.assert_allclose(V[:3], omega, atol=1e-6, err_msg=f"ω at t = {t}")
            np.testing.assert_allclose(V[3:], (p_plus - p_minus) / (2 * h), atol=1e-6, err_msg=f"v at t = {t}")
            np.testing.assert_allclose(
                A, (twist(t + h)[0] - twist(t - h)[0]) / (2 * h), atol=1e-5, err_msg=f"A at t = {t}"
            )
            self.assertGreater(np.linalg.norm(V[:3]), 0.1)
        # The slowed stage ends at τ / κ, on the goal, at rest.
        p_end, q_end = pose(tau / kappa + 1e-9)
        np.testing.assert_allclose(p_end, p1, atol=1e-9)
        self.assertAlmostEqual(abs(q_end @ q1), 1.0, places=12)
        np.testing.assert_array_equal(twist(tau / kappa + 0.1)[0], np.zeros(6))

    def test_progress_is_the_nominal_time_over_tau(self):
        tau = 0.8
        for t in (0.0, 0.2, 0.5, 0.8, 2.0):
            s = np.exp(-ALPHA_S * t / tau)
            u, u_rate = nominal_progress(s, -ALPHA_S / tau * s, ALPHA_S)
            self.assertAlmostEqual(u, min(t / tau, 1.0), places=12)
            self.assertAlmostEqual(u_rate, 1.0 / tau if t < tau else 0.0, places=9)


class PoseSegmentTest(unittest.TestCase):
    """The time-indexed segment the controller tests still play."""

    def test_twist_and_acceleration_match_finite_differences(self):
        p0, q0, p1, q1 = _generic_turn()
        segment = PoseSegment(0.5, 1.2, p0, q0, p1, q1, 0.0)
        h = 1e-5
        for t in (0.6, 0.9, 1.1, 1.5):
            p_minus, q_minus, V_minus, _ = segment.sample(t - h)
            p_plus, q_plus, V_plus, _ = segment.sample(t + h)
            _, _, V, A = segment.sample(t)
            omega = quat.to_rotation_vector(quat.multiply(q_plus, quat.conjugate(q_minus))) / (2 * h)
            np.testing.assert_allclose(V[:3], omega, atol=1e-6, err_msg=f"ω at t = {t}")
            np.testing.assert_allclose(V[3:], (p_plus - p_minus) / (2 * h), atol=1e-6, err_msg=f"v at t = {t}")
            np.testing.assert_allclose(A, (V_plus - V_minus) / (2 * h), atol=1e-5, err_msg=f"A at t = {t}")


if __name__ == "__main__":
    unittest.main()
