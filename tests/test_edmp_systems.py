"""The EDMP Drake systems: the EDMP block against the numpy core (the undisturbed phase, a partly slowed one, a
new movement), live re-targeting, phase stopping, caches that declare what they read, the stiffness scheduler."""

import unittest

import numpy as np

from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantValueSource

from edmps_drake.dmp.edmp import EDMP
from edmps_drake.learning.stiffness import StiffnessSchedule
from edmps_drake.math import quaternion as quat
from edmps_drake.reference import reference_demonstration
from edmps_drake.systems.edmp.canonical_system import CanonicalSystem
from edmps_drake.systems.edmp.edmp_diagram import EdmpDiagram
from edmps_drake.systems.robot.impedance_controller import DEFAULT_STIFFNESS
from edmps_drake.systems.pose import pose_transform, pose_vectors
from edmps_drake.systems.edmp.stiffness_scheduler import StiffnessScheduler

DT = 0.01
#: Parity with the numpy core (the issue's bar).
PARITY_TOLERANCE = 1e-9

_FITTED = {}
#: A reference orientation for the relative-rotation case (as learn_from_demonstrations sets one).
_REFERENCE = quat.from_rotation_vector(np.array([0.4, -1.1, 0.7]))


def _edmp(reference: bool = False) -> EDMP:
    if reference not in _FITTED:
        _FITTED[reference] = EDMP(reference_quaternion=_REFERENCE.tolist() if reference else None).fit(
            reference_demonstration()
        )
    return _FITTED[reference]


def _changed_goal(edmp: EDMP):
    """A goal 10 cm away from the demonstrated one, rotated by 0.3 rad about a tilted axis."""
    turn = quat.from_angle_axis(0.3, np.array([0.0, 0.6, 0.8]))
    return edmp.position_.goal_ + np.array([0.05, -0.08, 0.04]), quat.multiply(turn, edmp.goal_quaternion_)


class _SwitchingPose(LeafSystem):
    """A pose source that jumps from ``first`` to ``second`` at ``t_switch``."""

    def __init__(self, first: RigidTransform, second: RigidTransform, t_switch: float):
        LeafSystem.__init__(self)
        self._poses, self._t = (first, second), t_switch
        self.DeclareAbstractOutputPort(
            "pose",
            lambda: AbstractValue.Make(RigidTransform()),
            lambda context, out: out.set_value(self._poses[context.get_time() >= self._t]),
        )


class _OffsetPose(LeafSystem):
    """The pose at its input moved by ``offset`` (m, world frame): a hand held a fixed distance off the
    desired pose, so phase stopping sees a constant error."""

    def __init__(self, offset):
        LeafSystem.__init__(self)
        self._offset = RigidTransform(np.asarray(offset, dtype=float))
        self._input = self.DeclareAbstractInputPort("pose", AbstractValue.Make(RigidTransform()))
        self.DeclareAbstractOutputPort(
            "pose",
            lambda: AbstractValue.Make(RigidTransform()),
            lambda context, out: out.set_value(self._offset @ self._input.Eval(context)),
        )


class _SwitchingCounter(LeafSystem):
    """A movement counter: 0, then 1 from ``t_switch`` on."""

    def __init__(self, t_switch: float):
        LeafSystem.__init__(self)
        self.DeclareVectorOutputPort(
            "movement",
            1,
            lambda context, out: out.SetAtIndex(0, float(context.get_time() >= t_switch - 1e-9)),
            prerequisites_of_calc={self.time_ticket()},
        )


def _edmp_diagram(edmp, goal_source, start, duration, error_gain=0.0, measured_offset=None, movement=None):
    """The EDMP block with each input connected once: the goal, the start, (optionally) a measured pose
    ``measured_offset`` (m) off its own desired pose, and a movement counter."""
    builder = DiagramBuilder()
    systems = builder.AddSystem(EdmpDiagram(edmp, DT, duration, error_gain=error_gain))
    goal = builder.AddSystem(goal_source)
    start_source = builder.AddSystem(ConstantValueSource(AbstractValue.Make(pose_transform(*start))))
    builder.Connect(goal.get_output_port(0), systems.get_goal_pose_input_port())
    builder.Connect(start_source.get_output_port(0), systems.get_start_pose_input_port())
    if measured_offset is not None:
        hand = builder.AddSystem(_OffsetPose(measured_offset))
        builder.Connect(systems.get_desired_pose_output_port(), hand.get_input_port(0))
        builder.Connect(hand.get_output_port(0), systems.get_measured_pose_input_port())
    if movement is not None:
        builder.Connect(builder.AddSystem(movement).get_output_port(0), systems.get_movement_input_port())
    return builder.Build(), systems


def _desired_samples(diagram, systems, n_steps, with_phase=False):
    """Desired (position, quaternion) after AdvanceTo(k·DT), k = 1 .. n_steps - 1 (the first
    AdvanceTo also processes the update at t = 0, so k = 0 is not the start sample); with
    ``with_phase`` also the spatial velocity (6), the phase and its rate there."""
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    sub = systems.GetMyContextFromRoot(context)
    port = systems.get_desired_pose_output_port()
    positions, quaternions, extra = [], [], []
    for k in range(1, n_steps):
        simulator.AdvanceTo(k * DT)
        p, q = pose_vectors(port.Eval(sub))
        positions.append(p)
        quaternions.append(q)
        if with_phase:
            extra.append(
                np.concatenate(
                    [
                        systems.get_desired_spatial_velocity_output_port().Eval(sub),
                        systems.get_phase_output_port().Eval(sub),
                        systems.get_phase_rate_output_port().Eval(sub),
                    ]
                )
            )
    if with_phase:
        return np.array(positions), np.array(quaternions), np.array(extra)
    return np.array(positions), np.array(quaternions)


def _max_angle(quaternions, expected) -> float:
    """Largest rotation angle (rad) between two ``(M, 4)`` quaternion sequences."""
    relative = quat.multiply(quat.conjugate(expected), quaternions)
    relative *= np.sign(relative[:, :1])
    return float(np.linalg.norm(quat.to_rotation_vector(relative), axis=1).max())


class TestPoseTransformationSystem(unittest.TestCase):
    """Driven by the canonical system without coupling, the diagram replays EDMP.generalize."""

    def check_parity(self, reference: bool):
        edmp = _edmp(reference)
        goal = _changed_goal(edmp)
        start = (edmp.position_.y0_ + np.array([-0.03, 0.02, 0.0]), edmp.start_quaternion_)
        duration = 1.5
        expected = edmp.generalize(goal, start, duration, DT, settle_time=0.2)
        diagram, systems = _edmp_diagram(
            edmp, ConstantValueSource(AbstractValue.Make(pose_transform(*goal))), start, duration
        )
        positions, quaternions = _desired_samples(diagram, systems, len(expected.t))
        np.testing.assert_allclose(positions, expected.position[1:], atol=PARITY_TOLERANCE, rtol=0)
        relative = quat.multiply(quat.conjugate(expected.quaternion[1:]), quaternions)
        relative *= np.sign(relative[:, :1])
        self.assertLess(np.linalg.norm(quat.to_rotation_vector(relative), axis=1).max(), PARITY_TOLERANCE)
        # It went somewhere: the goal is 10 cm from the start.
        self.assertGreater(np.linalg.norm(positions[-1] - positions[0]), 0.05)

    def test_parity_with_generalize(self):
        self.check_parity(reference=False)

    def test_parity_for_a_far_start_on_another_branch(self):
        # 30 cm away, turned 126° from the goal: the start's (θ, v) is taken on the branch that turns the
        # short way, as EDMP.generalize takes it, and the goal shift follows the demonstrated progress.
        edmp = _edmp()
        axis = np.array([-0.368, 0.248, 0.896]) / np.linalg.norm([-0.368, 0.248, 0.896])
        start = (
            edmp.position_.y0_ + np.array([-0.2, 0.15, 0.15]),
            quat.multiply(quat.from_angle_axis(np.radians(125.7), axis), edmp.goal_quaternion_),
        )
        theta_0, axis_0 = edmp.decompose(start[1][None], "start")
        theta_g, axis_g = edmp.decompose(edmp.goal_quaternion_[None], "goal")
        self.assertNotAlmostEqual(
            float(edmp.start_angle_axis((theta_0, axis_0), theta_g, axis_g)[0][0]), float(theta_0[0])
        )  # the case where the branch changes
        goal = (edmp.position_.goal_, edmp.goal_quaternion_)
        expected = edmp.generalize(goal, start, 1.5, DT, settle_time=0.2)
        diagram, systems = _edmp_diagram(
            edmp, ConstantValueSource(AbstractValue.Make(pose_transform(*goal))), start, 1.5
        )
        positions, quaternions = _desired_samples(diagram, systems, len(expected.t))
        np.testing.assert_allclose(positions, expected.position[1:], atol=PARITY_TOLERANCE, rtol=0)
        relative = quat.multiply(quat.conjugate(expected.quaternion[1:]), quaternions)
        relative *= np.sign(relative[:, :1])
        self.assertLess(np.linalg.norm(quat.to_rotation_vector(relative), axis=1).max(), PARITY_TOLERANCE)

    def test_parity_with_a_reference_orientation(self):
        self.check_parity(reference=True)

    def test_retargets_online_without_a_jump(self):
        edmp = _edmp()
        start = (edmp.position_.y0_, edmp.start_quaternion_)
        first = (edmp.position_.goal_, edmp.goal_quaternion_)
        second = _changed_goal(edmp)
        duration, switch = 1.5, 0.6
        source = _SwitchingPose(pose_transform(*first), pose_transform(*second), switch)
        diagram, systems = _edmp_diagram(edmp, source, start, duration)
        n = int(round((duration + 1.5) / DT))
        positions, quaternions = _desired_samples(diagram, systems, n)
        # Re-targeted: it ends at the second goal, not the first.
        np.testing.assert_allclose(positions[-1], second[0], atol=1e-4)
        self.assertGreater(np.linalg.norm(positions[-1] - first[0]), 0.09)
        # The orientation is on its way (the angle system's α = 5 converges slowly after a goal that
        # turned 0.3 rad mid-movement: measured 1.1° left 1.5 s after τ).
        self.assertLess(quat.angular_distance(quaternions[-1], second[1]), np.radians(2.0))
        self.assertLess(
            quat.angular_distance(quaternions[-1], second[1]), 0.2 * quat.angular_distance(quaternions[-1], first[1])
        )
        # The goal jumped by 10 cm; the commanded path did not: its steps stay those of a smooth path.
        unswitched = edmp.generalize(first, start, duration, DT)
        positions = np.vstack([start[0], positions])
        baseline = np.linalg.norm(np.diff(unswitched.position, axis=0), axis=1).max()
        steps = np.linalg.norm(np.diff(positions, axis=0), axis=1)
        self.assertLess(steps.max(), 2.0 * baseline)


class TestEdmpDiagram(unittest.TestCase):
    """The EDMP as one block: one port per input, and one movement counter restarts everything inside."""

    def test_one_port_per_input(self):
        systems = EdmpDiagram(_edmp(), DT, [1.5, 1.0])
        inputs = [systems.get_input_port(i).get_name() for i in range(systems.num_input_ports())]
        self.assertEqual(inputs, ["goal_pose", "start_pose", "measured_pose", "movement"])
        outputs = {systems.get_output_port(i).get_name() for i in range(systems.num_output_ports())}
        self.assertEqual(
            outputs,
            {
                "desired_pose",
                "desired_spatial_velocity",
                "desired_spatial_acceleration",
                "sample_time",
                "phase",
                "phase_rate",
                "movement",
            },
        )
        self.assertEqual(systems.durations, (1.5, 1.0))

    def test_a_new_movement_replays_generalize_from_the_start_pose(self):
        # The counter, connected once, restarts the phase (with the second τ), the goal geometry and both
        # transformation systems on the same tick: the second movement is generalize's from its start.
        edmp = _edmp(reference=True)
        goal = _changed_goal(edmp)
        start = (edmp.position_.y0_ + np.array([0.02, -0.03, 0.01]), edmp.start_quaternion_)
        k_switch, durations = 120, (1.5, 1.0)
        expected = edmp.generalize(goal, start, durations[1], DT, settle_time=0.2)
        diagram, systems = _edmp_diagram(
            edmp,
            ConstantValueSource(AbstractValue.Make(pose_transform(*goal))),
            start,
            list(durations),
            movement=_SwitchingCounter(k_switch * DT),
        )
        positions, quaternions = _desired_samples(diagram, systems, k_switch + len(expected.t))
        after = slice(k_switch, None)  # AdvanceTo((k_switch + j)·DT): sample j of movement 1
        np.testing.assert_allclose(positions[after], expected.position[1:], atol=PARITY_TOLERANCE, rtol=0)
        self.assertLess(_max_angle(quaternions[after], expected.quaternion[1:]), PARITY_TOLERANCE)
        # Movement 0 had nearly arrived at the goal: the restart really went back to the start.
        self.assertGreater(np.linalg.norm(positions[k_switch - 1] - positions[k_switch]), 0.05)


class TestPartlySlowedPhase(unittest.TestCase):
    """0 < κ < 1: a hand held 2 cm off the desired pose halves the phase speed (α_e = 2500 /m²), and the
    whole primitive, its spring-dampers included, runs at half speed."""

    OFFSET = np.array([0.0, 0.02, 0.0])
    ERROR_GAIN = 2500.0
    TAU = 1.5

    @classmethod
    def setUpClass(cls):
        edmp = cls.edmp = _edmp()
        cls.goal = _changed_goal(edmp)
        cls.start = (edmp.position_.y0_ + np.array([-0.03, 0.02, 0.0]), edmp.start_quaternion_)
        diagram, systems = _edmp_diagram(
            edmp,
            ConstantValueSource(AbstractValue.Make(pose_transform(*cls.goal))),
            cls.start,
            cls.TAU,
            error_gain=cls.ERROR_GAIN,
            measured_offset=cls.OFFSET,
        )
        cls.n = int(round(2.0 * cls.TAU / DT)) + 20
        cls.positions, cls.quaternions, extra = _desired_samples(diagram, systems, cls.n, with_phase=True)
        cls.velocities, cls.phase, cls.phase_rate = extra[:, :6], extra[:, 6], extra[:, 7]
        a = edmp.alpha_s
        # The canonical system's first step of a movement is uncoupled; every later one at κ = 1/(1 + α_e |e|²).
        cls.expected_phase = np.exp(-a * DT / cls.TAU) * np.exp(-a * DT / (2.0 * cls.TAU)) ** np.arange(cls.n - 1)

    def test_the_phase_runs_at_half_speed(self):
        np.testing.assert_allclose(self.phase, self.expected_phase, rtol=1e-12, atol=0)
        kappa = self.phase_rate / (-self.edmp.alpha_s / self.TAU * self.phase)
        np.testing.assert_allclose(kappa, 0.5, rtol=1e-12)

    def rollout(self, slowed: bool):
        """The numpy core's step-wise rollout on the slowed phase; ``slowed=False`` steps the spring-dampers
        at full speed (the rate of an undisturbed clock) under the same, slowed forcing."""
        stepper, a = self.edmp.stepper(DT, self.TAU), self.edmp.alpha_s
        phases = np.concatenate([[1.0], self.expected_phase])
        rates = np.concatenate([[-a / self.TAU], -a / (2.0 * self.TAU) * self.expected_phase])
        x, out = stepper.initial_state(*self.start, *self.goal), []
        for k in range(self.n - 1):
            rate = rates[k] if slowed else -a / self.TAU * phases[k]
            x = stepper.step(x, phases[k], rate, *self.goal)
            # The outputs' rates are at the speed of the step that led to them (the first one's: κ = 1).
            out.append(stepper.output(x, phases[k + 1], *self.goal, rate * phases[k + 1] / phases[k]))
        return out

    def test_matches_the_core_stepped_on_the_slowed_phase(self):
        expected = self.rollout(slowed=True)
        np.testing.assert_allclose(self.positions, [o.position for o in expected], atol=PARITY_TOLERANCE, rtol=0)
        self.assertLess(_max_angle(self.quaternions, np.array([o.quaternion for o in expected])), PARITY_TOLERANCE)
        # Real-time rates: half the movement-time ones (ω first, as the controller takes them).
        twist = np.array([np.concatenate([o.angular_velocity, o.velocity]) for o in expected])
        np.testing.assert_allclose(self.velocities, twist, atol=PARITY_TOLERANCE, rtol=0)

    def test_is_generalize_at_twice_the_duration(self):
        # An independent oracle: half speed throughout is the movement of duration 2τ. The first step runs
        # at full speed, so after k + 1 steps the movement is at (k + 2)·dt/2 of the τ clock: sample k + 2
        # of the 2τ rollout. The two grids' forcing differ slightly (the weights end at rest on their own
        # grid; measured 1.5 µm), spring-dampers left at full speed by centimetres.
        expected = self.edmp.generalize(self.goal, self.start, 2.0 * self.TAU, DT, settle_time=0.3)
        m = min(len(self.positions), len(expected.t) - 2)
        error = np.linalg.norm(self.positions[:m] - expected.position[2 : m + 2], axis=1).max()
        self.assertLess(error, 1e-5)
        self.assertLess(_max_angle(self.quaternions[:m], expected.quaternion[2 : m + 2]), 1e-4)
        # The oracle tells: spring-dampers left at full speed under the slowed forcing miss it by centimetres.
        unslowed = np.array([o.position for o in self.rollout(slowed=False)])
        self.assertGreater(np.linalg.norm(unslowed[:m] - expected.position[2 : m + 2], axis=1).max(), 1000 * error)


class _ShiftedCounter(LeafSystem):
    """The counter at its input plus ``shift``: the task clock counts more movements than the EDMP."""

    def __init__(self, shift: float):
        LeafSystem.__init__(self)
        self._input = self.DeclareVectorInputPort("movement", 1)
        self.DeclareVectorOutputPort(
            "movement", 1, lambda context, out: out.SetAtIndex(0, self._input.Eval(context)[0] + shift)
        )


def _externally_clocked(edmp, goal, start, durations, error_gain, offset, t_switch):
    """``EdmpDiagram(clock="external")`` driven by a CanonicalSystem outside it (the counter shifted by 3,
    as the clock of a task whose earlier movements were not this EDMP's), phase stopping on the EDMP's
    own desired pose against a hand ``offset`` (m) off it."""
    builder = DiagramBuilder()
    systems = builder.AddSystem(EdmpDiagram(edmp, DT, list(durations), clock="external"))
    clock = builder.AddSystem(
        CanonicalSystem([9.0, 9.0, 9.0] + list(durations), DT, systems.alpha_s, error_gain=error_gain)
    )
    hand = builder.AddSystem(_OffsetPose(offset))
    counter = builder.AddSystem(_SwitchingCounter(t_switch))
    shifted = builder.AddSystem(_ShiftedCounter(3.0))
    connect = builder.Connect
    connect(
        builder.AddSystem(ConstantValueSource(AbstractValue.Make(pose_transform(*goal)))).get_output_port(0),
        systems.get_goal_pose_input_port(),
    )
    connect(
        builder.AddSystem(ConstantValueSource(AbstractValue.Make(pose_transform(*start)))).get_output_port(0),
        systems.get_start_pose_input_port(),
    )
    connect(clock.get_phase_output_port(), systems.get_phase_input_port())
    connect(clock.get_phase_rate_output_port(), systems.get_phase_rate_input_port())
    connect(systems.get_desired_pose_output_port(), clock.GetInputPort("desired_pose"))
    connect(systems.get_desired_pose_output_port(), hand.get_input_port(0))
    connect(hand.get_output_port(0), clock.GetInputPort("measured_pose"))
    connect(counter.get_output_port(0), systems.get_movement_input_port())
    connect(counter.get_output_port(0), shifted.get_input_port(0))
    connect(shifted.get_output_port(0), clock.GetInputPort("movement"))
    return builder.Build(), systems


class TestExternalClock(unittest.TestCase):
    """``clock="external"``: no canonical system inside; one phase and one phase-rate input drive both
    transformation systems, and a canonical system outside makes it the block with the clock inside."""

    def test_one_port_per_input_and_no_clock_inside(self):
        edmp = _edmp()
        systems = EdmpDiagram(edmp, DT, [1.5, 1.0], clock="external")
        inputs = [systems.get_input_port(i).get_name() for i in range(systems.num_input_ports())]
        self.assertEqual(inputs, ["goal_pose", "start_pose", "phase", "phase_rate", "movement"])
        outputs = {systems.get_output_port(i).get_name() for i in range(systems.num_output_ports())}
        self.assertEqual(
            outputs,
            {"desired_pose", "desired_spatial_velocity", "desired_spatial_acceleration", "sample_time", "movement"},
        )
        self.assertIsNone(systems.canonical)
        self.assertEqual(systems.clock, "external")
        self.assertEqual(systems.alpha_s, edmp.alpha_s)

    def test_a_clock_outside_drives_it_as_the_one_inside(self):
        # A partly slowed phase (κ = 0.5 from a hand held 2 cm off) and a new movement half-way: the phase
        # and its rate reach both transformation systems, the counter all three systems that keep a
        # movement, exactly as inside.
        edmp = _edmp(reference=True)
        goal = _changed_goal(edmp)
        start = (edmp.position_.y0_ + np.array([-0.03, 0.02, 0.0]), edmp.start_quaternion_)
        durations, offset, gain, k_switch = (1.5, 1.0), np.array([0.0, 0.02, 0.0]), 2500.0, 150
        inside, inside_systems = _edmp_diagram(
            edmp,
            ConstantValueSource(AbstractValue.Make(pose_transform(*goal))),
            start,
            list(durations),
            error_gain=gain,
            measured_offset=offset,
            movement=_SwitchingCounter(k_switch * DT),
        )
        outside, outside_systems = _externally_clocked(edmp, goal, start, durations, gain, offset, k_switch * DT)
        n = k_switch + 150
        expected = _desired_samples(inside, inside_systems, n, with_phase=True)
        got = _desired_samples(outside, outside_systems, n)
        np.testing.assert_array_equal(got[0], expected[0])
        np.testing.assert_array_equal(got[1], expected[1])
        # The run was slowed (κ = 0.5 but on a movement's first step) and restarted.
        kappa = expected[2][:, 7] / (-edmp.alpha_s / durations[0] * expected[2][:, 6])
        self.assertTrue(np.allclose(kappa[1 : k_switch - 1], 0.5, rtol=1e-9))
        self.assertGreater(np.linalg.norm(got[0][k_switch - 1] - got[0][k_switch]), 0.02)

    def test_a_held_phase_holds_the_pose(self):
        # The phase at a value with rate 0 (a gate that waits): both systems stand still, position and
        # rotation, after the first step of the movement (which runs on its own open-loop rate).
        edmp = _edmp(reference=True)
        goal = _changed_goal(edmp)
        systems = EdmpDiagram(edmp, DT, 1.5, clock="external")
        context = systems.CreateDefaultContext()
        systems.get_goal_pose_input_port().FixValue(context, pose_transform(*goal))
        systems.get_start_pose_input_port().FixValue(
            context, pose_transform(edmp.position_.y0_, edmp.start_quaternion_)
        )
        systems.get_phase_input_port().FixValue(context, [0.6])
        systems.get_phase_rate_input_port().FixValue(context, [0.0])
        simulator = Simulator(systems, context)
        simulator.AdvanceTo(2 * DT)
        sub = simulator.get_context()
        before = systems.get_desired_pose_output_port().Eval(sub).GetAsMatrix4()
        simulator.AdvanceTo(20 * DT)
        np.testing.assert_allclose(
            systems.get_desired_pose_output_port().Eval(sub).GetAsMatrix4(), before, atol=1e-12, rtol=0
        )
        np.testing.assert_allclose(systems.get_desired_spatial_velocity_output_port().Eval(sub), 0.0, atol=1e-12)

    def test_refuses_by_name(self):
        with self.assertRaisesRegex(ValueError, "clock"):
            EdmpDiagram(_edmp(), DT, 1.5, clock="outside")
        for name in ("error_gain", "rotation_length"):
            with self.subTest(name), self.assertRaisesRegex(ValueError, name):
                EdmpDiagram(_edmp(), DT, 1.5, clock="external", **{name: 1.0})


def _output_values(system, context) -> list:
    """Every output of ``system`` at ``context``, as arrays (a RigidTransform as its 4x4 matrix)."""
    values = []
    for i in range(system.num_output_ports()):
        value = system.get_output_port(i).Eval(context)
        values.append(value.GetAsMatrix4() if isinstance(value, RigidTransform) else np.array(value, dtype=float))
    return values


def _fresh_context(system, context):
    """A new context with ``context``'s time, state and input values: nothing cached."""
    fresh = system.CreateDefaultContext()
    fresh.SetTimeStateAndParametersFrom(context)
    for i in range(system.num_input_ports()):
        port = system.get_input_port(i)
        if port.HasValue(context):
            port.FixValue(fresh, port.EvalAbstract(context).Clone())
    return fresh


class TestCachesDeclareWhatTheyRead(unittest.TestCase):
    """Change one input of a system whose outputs were evaluated (cached), at the same state: every output
    must equal that of a fresh context. A cache that reads an input it does not declare keeps its stale value."""

    def check(self, system, context, changes, changing):
        """``changes``: input name -> new value; ``changing``: the inputs whose change must change an output."""
        for name, value in changes.items():
            with self.subTest(system=system.get_name() or type(system).__name__, input=name):
                work = context.Clone()
                before = _output_values(system, work)
                system.GetInputPort(name).FixValue(work, value)
                after = _output_values(system, work)
                for got, expected in zip(after, _output_values(system, _fresh_context(system, work))):
                    np.testing.assert_array_equal(got, expected)
                if name in changing:
                    self.assertTrue(any(not np.array_equal(a, b) for a, b in zip(before, after)))

    @staticmethod
    def advanced(system, context, until=3 * DT):
        simulator = Simulator(system, context)
        simulator.AdvanceTo(until)
        return simulator.get_context().Clone()

    def poses(self):
        edmp = _edmp(reference=True)
        goal, start = _changed_goal(edmp), (edmp.position_.y0_ + np.array([-0.03, 0.02, 0.0]), edmp.start_quaternion_)
        other_goal = (
            goal[0] + np.array([0.01, 0.02, -0.01]),
            quat.multiply(quat.from_angle_axis(0.2, np.array([1.0, 0.0, 0.0])), goal[1]),
        )
        return edmp, pose_transform(*goal), pose_transform(*start), pose_transform(*other_goal)

    def test_edmp_diagram(self):
        edmp, goal, start, other = self.poses()
        systems = EdmpDiagram(edmp, DT, [1.5, 1.0])
        context = systems.CreateDefaultContext()
        systems.get_goal_pose_input_port().FixValue(context, goal)
        systems.get_start_pose_input_port().FixValue(context, start)
        systems.get_measured_pose_input_port().FixValue(context, start)
        systems.get_movement_input_port().FixValue(context, [0.0])
        context = self.advanced(systems, context)
        # The desired pose changes at updates only; the phase rate follows the measured pose and the counter.
        self.check(
            systems,
            context,
            {"goal_pose": other, "start_pose": other, "measured_pose": other, "movement": [1.0]},
            changing={"measured_pose", "movement"},
        )

    def test_edmp_diagram_with_an_external_clock(self):
        edmp, goal, start, other = self.poses()
        systems = EdmpDiagram(edmp, DT, [1.5, 1.0], clock="external")
        context = systems.CreateDefaultContext()
        systems.get_goal_pose_input_port().FixValue(context, goal)
        systems.get_start_pose_input_port().FixValue(context, start)
        systems.get_phase_input_port().FixValue(context, [0.8])
        systems.get_phase_rate_input_port().FixValue(context, [-1.0])
        systems.get_movement_input_port().FixValue(context, [0.0])
        context = self.advanced(systems, context)
        # Between updates the outputs follow the received phase only.
        self.check(
            systems,
            context,
            {"goal_pose": other, "start_pose": other, "phase": [0.4], "phase_rate": [-0.1], "movement": [1.0]},
            changing={"phase"},
        )

    def test_each_system_inside(self):
        edmp, goal, start, other = self.poses()
        systems = EdmpDiagram(edmp, DT, [1.5, 1.0])
        root = systems.CreateDefaultContext()
        systems.get_goal_pose_input_port().FixValue(root, goal)
        systems.get_start_pose_input_port().FixValue(root, start)
        systems.get_measured_pose_input_port().FixValue(root, other)
        root = self.advanced(systems, root)
        for system, changes, changing in (
            (
                systems.goal_geometry,
                {"goal_pose": other, "start_pose": other, "movement": [1.0]},
                {"goal_pose", "start_pose"},
            ),
            (
                systems.canonical,
                {"desired_pose": goal, "measured_pose": goal, "movement": [1.0]},
                {"desired_pose", "measured_pose", "movement"},
            ),
            (
                systems.cartesian,
                {
                    "phase": [0.4],
                    "phase_rate": [-0.1],
                    "goal_geometry": np.ones(13),
                    "start_geometry": np.ones(7),
                    "movement": [1.0],
                },
                {"phase"},
            ),
            (
                systems.axis,
                {
                    "phase": [0.4],
                    "phase_rate": [-0.1],
                    "goal_geometry": np.ones(13),
                    "start_geometry": np.ones(7),
                    "movement": [1.0],
                },
                {"phase"},
            ),
            (
                systems.assembler,
                {
                    name: 0.5 * np.ones(size)
                    for name, size in (
                        ("position", 3),
                        ("velocity", 3),
                        ("acceleration", 3),
                        ("angle", 1),
                        ("angle_rate", 1),
                        ("angle_acceleration", 1),
                        ("axis", 3),
                        ("axis_rate", 3),
                        ("axis_acceleration", 3),
                        ("sample_time", 1),
                    )
                },
                {
                    "position",
                    "velocity",
                    "acceleration",
                    "angle",
                    "angle_rate",
                    "angle_acceleration",
                    "axis",
                    "axis_rate",
                    "axis_acceleration",
                    "sample_time",
                },
            ),
        ):
            sub = system.GetMyContextFromRoot(root)
            context = system.CreateDefaultContext()
            context.SetTimeStateAndParametersFrom(sub)
            for i in range(system.num_input_ports()):
                port = system.get_input_port(i)
                if port.HasValue(sub):
                    port.FixValue(context, port.EvalAbstract(sub).Clone())
            self.check(system, context, changes, changing)

    def test_stiffness_scheduler(self):
        s = np.linspace(1.0, 0.0, 5)
        ramp = np.linspace(0.0, 1.0, 5)[:, None] * np.ones(3)
        scheduler = StiffnessScheduler(
            StiffnessSchedule(
                phase=s,
                translational_stiffness=200 + 800 * ramp,
                rotational_stiffness=10 + 40 * ramp,
                translational_damping=40 + 50 * ramp,
                rotational_damping=2 + ramp,
            )
        )
        context = scheduler.CreateDefaultContext()
        scheduler.get_phase_input_port().FixValue(context, [0.9])
        self.check(scheduler, context, {"phase": [0.3]}, changing={"phase"})


class TestCanonicalSystem(unittest.TestCase):
    TAU = 2.0

    def simulate(self, offset: float, error_gain: float, until: float = 1.0):
        builder = DiagramBuilder()
        canonical = builder.AddSystem(CanonicalSystem(self.TAU, DT, error_gain=error_gain))
        desired = builder.AddSystem(ConstantValueSource(AbstractValue.Make(RigidTransform([0.5, 0.0, 0.3]))))
        measured = builder.AddSystem(ConstantValueSource(AbstractValue.Make(RigidTransform([0.5, offset, 0.3]))))
        builder.Connect(desired.get_output_port(0), canonical.GetInputPort("desired_pose"))
        builder.Connect(measured.get_output_port(0), canonical.GetInputPort("measured_pose"))
        diagram = builder.Build()
        simulator = Simulator(diagram)
        simulator.AdvanceTo(until)
        context = canonical.GetMyContextFromRoot(simulator.get_context())
        return canonical, context

    def test_open_loop_phase_is_the_core_s(self):
        canonical, context = self.simulate(0.02, error_gain=0.0)
        s = canonical.get_phase_output_port().Eval(context)[0]
        self.assertAlmostEqual(s, np.exp(-4.0 * 1.0 / self.TAU), places=12)
        self.assertAlmostEqual(canonical.get_phase_rate_output_port().Eval(context)[0], -4.0 / self.TAU * s, places=12)

    def test_phase_stopping_slows_the_phase_with_the_error(self):
        # 2 cm of error at α_e = 2500 /m² halves the speed: after 1 s the phase is where it was at 0.5 s.
        canonical, context = self.simulate(0.02, error_gain=2500.0)
        s = canonical.get_phase_output_port().Eval(context)[0]
        self.assertAlmostEqual(s, np.exp(-4.0 * (DT + (1.0 - DT) / 2.0) / self.TAU), places=9)
        self.assertAlmostEqual(canonical.nominal_time(s), 0.505, places=6)
        # No error, no slowing.
        canonical, context = self.simulate(0.0, error_gain=2500.0)
        self.assertAlmostEqual(canonical.get_phase_output_port().Eval(context)[0], np.exp(-2.0), places=12)

    def test_rejects_bad_parameters(self):
        for kwargs in (
            {"tau": 0.0, "dt": DT},
            {"tau": 1.0, "dt": -1.0},
            {"tau": 1.0, "dt": DT, "error_gain": -1.0},
            {"tau": 1.0, "dt": DT, "rotation_length": np.nan},
        ):
            with self.subTest(**kwargs), self.assertRaises(ValueError):
                CanonicalSystem(**kwargs)


class TestStiffnessScheduler(unittest.TestCase):
    def test_against_schedule(self):
        s = np.linspace(1.0, np.exp(-4.0), 7)
        ramp = np.linspace(0.0, 1.0, 7)[:, None] * np.ones(3)
        schedule = StiffnessSchedule(
            phase=s,
            translational_stiffness=200 + 800 * ramp,
            rotational_stiffness=10 + 40 * ramp,
            translational_damping=40 + 50 * ramp,
            rotational_damping=2 + ramp,
        )
        scheduler = StiffnessScheduler(schedule)
        self.assertEqual(scheduler.get_phase_input_port().size(), 1)
        self.assertEqual(scheduler.get_stiffness_output_port().size(), 6)
        context = scheduler.CreateDefaultContext()
        # The table is linear in s (samples evenly spaced in s, ramp evenly spaced in index), so between its
        # ends the gains are k(s) = k(1) + (k(s_end) - k(1)) (1 - s)/(1 - s_end), clamped outside [s_end, 1].
        s_end = np.exp(-4.0)
        for query in (1.2, 1.0, 0.73, 0.31, 0.05, 0.0):
            fraction = (1.0 - np.clip(query, s_end, 1.0)) / (1.0 - s_end)
            expected = np.concatenate([np.full(3, 10 + 40 * fraction), np.full(3, 200 + 800 * fraction)])
            scheduler.get_phase_input_port().FixValue(context, [query])
            np.testing.assert_allclose(scheduler.get_stiffness_output_port().Eval(context), expected, rtol=1e-12)
        # Rotation first: at s = 1 the rotational block is 10 N·m/rad, the translational one 200 N/m.
        scheduler.get_phase_input_port().FixValue(context, [1.0])
        np.testing.assert_array_equal(scheduler.get_stiffness_output_port().Eval(context), [10, 10, 10, 200, 200, 200])

    def test_constant_without_schedule(self):
        scheduler = StiffnessScheduler()
        context = scheduler.CreateDefaultContext()
        scheduler.get_phase_input_port().FixValue(context, [0.5])
        np.testing.assert_array_equal(scheduler.get_stiffness_output_port().Eval(context), DEFAULT_STIFFNESS)
        with self.assertRaises(ValueError):
            StiffnessScheduler(stiffness=[1.0, 2.0])


if __name__ == "__main__":
    unittest.main()
