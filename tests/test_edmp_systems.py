"""The EDMP Drake systems: the canonical system as the clock, the pose transformation system against
the numpy core, live re-targeting, phase stopping and the stiffness scheduler."""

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
            reference_demonstration())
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
        self.DeclareAbstractOutputPort("pose", lambda: AbstractValue.Make(RigidTransform()),
                                       lambda context, out: out.set_value(
                                           self._poses[context.get_time() >= self._t]))


def _edmp_diagram(edmp, goal_source, start, duration, error_gain=0.0):
    """The EDMP block with its goal and start connected, each once."""
    builder = DiagramBuilder()
    systems = builder.AddSystem(EdmpDiagram(edmp, DT, duration, error_gain=error_gain))
    goal = builder.AddSystem(goal_source)
    start_source = builder.AddSystem(ConstantValueSource(AbstractValue.Make(pose_transform(*start))))
    builder.Connect(goal.get_output_port(0), systems.get_goal_pose_input_port())
    builder.Connect(start_source.get_output_port(0), systems.get_start_pose_input_port())
    return builder, systems


def _desired_samples(builder_or_diagram, systems, n_steps):
    """Desired (position, quaternion) after AdvanceTo(k·DT), k = 1 .. n_steps - 1 (the first
    AdvanceTo also processes the update at t = 0, so k = 0 is not the start sample)."""
    diagram = builder_or_diagram.Build() if isinstance(builder_or_diagram, DiagramBuilder) else builder_or_diagram
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    sub = systems.GetMyContextFromRoot(context)
    port = systems.get_desired_pose_output_port()
    positions, quaternions = [], []
    for k in range(1, n_steps):
        simulator.AdvanceTo(k * DT)
        p, q = pose_vectors(port.Eval(sub))
        positions.append(p)
        quaternions.append(q)
    return np.array(positions), np.array(quaternions)


class TestPoseTransformationSystem(unittest.TestCase):
    """Driven by the canonical system without coupling, the diagram replays EDMP.generalize."""

    def check_parity(self, reference: bool):
        edmp = _edmp(reference)
        goal = _changed_goal(edmp)
        start = (edmp.position_.y0_ + np.array([-0.03, 0.02, 0.0]), edmp.start_quaternion_)
        duration = 1.5
        expected = edmp.generalize(goal, start, duration, DT, settle_time=0.2)
        diagram, systems = _edmp_diagram(edmp, ConstantValueSource(AbstractValue.Make(pose_transform(*goal))),
                                         start, duration)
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
        start = (edmp.position_.y0_ + np.array([-0.2, 0.15, 0.15]),
                 quat.multiply(quat.from_angle_axis(np.radians(125.7), axis), edmp.goal_quaternion_))
        theta_0, axis_0 = edmp.decompose(start[1][None], "start")
        theta_g, axis_g = edmp.decompose(edmp.goal_quaternion_[None], "goal")
        self.assertNotAlmostEqual(float(edmp.start_angle_axis((theta_0, axis_0), theta_g, axis_g)[0][0]),
                                  float(theta_0[0]))         # the case where the branch changes
        goal = (edmp.position_.goal_, edmp.goal_quaternion_)
        expected = edmp.generalize(goal, start, 1.5, DT, settle_time=0.2)
        diagram, systems = _edmp_diagram(edmp, ConstantValueSource(AbstractValue.Make(pose_transform(*goal))),
                                         start, 1.5)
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
        self.assertLess(quat.angular_distance(quaternions[-1], second[1]),
                        0.2 * quat.angular_distance(quaternions[-1], first[1]))
        # The goal jumped by 10 cm; the commanded path did not: its steps stay those of a smooth path.
        unswitched = edmp.generalize(first, start, duration, DT)
        positions = np.vstack([start[0], positions])
        baseline = np.linalg.norm(np.diff(unswitched.position, axis=0), axis=1).max()
        steps = np.linalg.norm(np.diff(positions, axis=0), axis=1)
        self.assertLess(steps.max(), 2.0 * baseline)




class TestCanonicalSystem(unittest.TestCase):
    TAU = 2.0

    def simulate(self, offset: float, error_gain: float, until: float = 1.0):
        builder = DiagramBuilder()
        canonical = builder.AddSystem(CanonicalSystem(self.TAU, DT, error_gain=error_gain))
        desired = builder.AddSystem(ConstantValueSource(AbstractValue.Make(RigidTransform([0.5, 0.0, 0.3]))))
        measured = builder.AddSystem(ConstantValueSource(AbstractValue.Make(
            RigidTransform([0.5, offset, 0.3]))))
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
        self.assertAlmostEqual(canonical.get_phase_rate_output_port().Eval(context)[0], -4.0 / self.TAU * s,
                               places=12)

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
        for kwargs in ({"tau": 0.0, "dt": DT}, {"tau": 1.0, "dt": -1.0}, {"tau": 1.0, "dt": DT, "error_gain": -1.0},
                       {"tau": 1.0, "dt": DT, "rotation_length": np.nan}):
            with self.subTest(**kwargs), self.assertRaises(ValueError):
                CanonicalSystem(**kwargs)


class TestStiffnessScheduler(unittest.TestCase):
    def test_against_schedule(self):
        s = np.linspace(1.0, np.exp(-4.0), 7)
        ramp = np.linspace(0.0, 1.0, 7)[:, None] * np.ones(3)
        schedule = StiffnessSchedule(phase=s, translational_stiffness=200 + 800 * ramp,
                                     rotational_stiffness=10 + 40 * ramp,
                                     translational_damping=40 + 50 * ramp, rotational_damping=2 + ramp)
        scheduler = StiffnessScheduler(schedule)
        self.assertEqual(scheduler.get_phase_input_port().size(), 1)
        self.assertEqual(scheduler.get_stiffness_output_port().size(), 6)
        context = scheduler.CreateDefaultContext()
        for query in (1.2, 1.0, 0.73, 0.31, 0.05, 0.0):
            scheduler.get_phase_input_port().FixValue(context, [query])
            np.testing.assert_array_equal(scheduler.get_stiffness_output_port().Eval(context),
                                          schedule.at(query)[0])
        # Rotation first: at s = 1 the rotational block is 10 N·m/rad, the translational one 200 N/m.
        scheduler.get_phase_input_port().FixValue(context, [1.0])
        np.testing.assert_array_equal(scheduler.get_stiffness_output_port().Eval(context),
                                      [10, 10, 10, 200, 200, 200])

    def test_constant_without_schedule(self):
        scheduler = StiffnessScheduler()
        context = scheduler.CreateDefaultContext()
        scheduler.get_phase_input_port().FixValue(context, [0.5])
        np.testing.assert_array_equal(scheduler.get_stiffness_output_port().Eval(context), DEFAULT_STIFFNESS)
        with self.assertRaises(ValueError):
            StiffnessScheduler(stiffness=[1.0, 2.0])


if __name__ == "__main__":
    unittest.main()
