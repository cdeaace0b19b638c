"""CartesianImpedanceController on the simulated Panda (robot only)."""

import unittest

import numpy as np
import scipy.linalg
from scipy.optimize import least_squares

from pydrake.common.eigen_geometry import Quaternion
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import AddMultibodyPlant, ExternallyAppliedSpatialForce, MultibodyPlantConfig
from pydrake.multibody.tree import JacobianWrtVariable, MultibodyForces
from pydrake.solvers import Solve
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantValueSource, ConstantVectorSource

from edmps_drake.math import quaternion as quat
from edmps_drake.pickup.pose_segment import PoseSegment
from edmps_drake.systems.robot.impedance_controller import (
    INVERSE_INERTIA_FLOOR,
    JOINT_LIMIT_MARGIN,
    CartesianImpedanceController,
    saturate_torque,
    critical_damping,
    extrapolate_reference,
    integral_gain,
    rotation_error,
    stiffness_matrix,
)
from edmps_drake.systems.robot.panda import (
    ARM_TORQUE_LIMITS,
    HOME_Q,
    AddPanda,
    MakePandaControllerPlant,
)

TIME_STEP = 1e-3


class _LinePose(LeafSystem):
    """X(t) moving p0 -> p0 + d in T seconds with a minimum-jerk profile,
    fixed orientation R; outputs pose, [ω; v] and [α; a]."""

    def __init__(self, R, p0, d, t_start, T):
        LeafSystem.__init__(self)
        self._R, self._p0, self._d = R, np.asarray(p0), np.asarray(d)
        self._t0, self._T = t_start, T
        self.DeclareAbstractOutputPort("pose", lambda: AbstractValue.Make(RigidTransform()), self._pose)
        self.DeclareVectorOutputPort("velocity", 6, self._velocity)
        self.DeclareVectorOutputPort("acceleration", 6, self._acceleration)

    def profile(self, t):
        s = min(1.0, max(0.0, (t - self._t0) / self._T))
        T = self._T
        return (
            s**3 * (10 - 15 * s + 6 * s**2),
            30 * s**2 * (1 - s) ** 2 / T,
            60 * s * (1 - s) * (1 - 2 * s) / T**2,
        )

    def pose(self, t):
        return RigidTransform(self._R, self._p0 + self.profile(t)[0] * self._d)

    def _pose(self, context, out):
        out.set_value(self.pose(context.get_time()))

    def _velocity(self, context, out: BasicVector):
        out.SetFromVector(np.r_[np.zeros(3), self.profile(context.get_time())[1] * self._d])

    def _acceleration(self, context, out: BasicVector):
        out.SetFromVector(np.r_[np.zeros(3), self.profile(context.get_time())[2] * self._d])


class _SegmentPose(LeafSystem):
    """Plays a waypoints.PoseSegment: pose, [ω; v] and [α; a] outputs, like _LinePose."""

    def __init__(self, segment):
        LeafSystem.__init__(self)
        self.segment = segment
        self.DeclareAbstractOutputPort("pose", lambda: AbstractValue.Make(RigidTransform()), self._pose)
        self.DeclareVectorOutputPort("velocity", 6, self._velocity)
        self.DeclareVectorOutputPort("acceleration", 6, self._acceleration)

    def pose(self, t):
        p, q, _, _ = self.segment.sample(t)
        return RigidTransform(RotationMatrix(Quaternion(q)), p)

    def _pose(self, context, out):
        out.set_value(self.pose(context.get_time()))

    def _velocity(self, context, out: BasicVector):
        out.SetFromVector(self.segment.sample(context.get_time())[2])

    def _acceleration(self, context, out: BasicVector):
        out.SetFromVector(self.segment.sample(context.get_time())[3])


def _self_motion_q(joint1_offset):
    """Arm q with the grasp frame at its home pose but joint 1 turned by
    ``joint1_offset`` (the elbow swings about the shoulder-wrist line)."""
    plant, panda = MakePandaControllerPlant()
    context = plant.CreateDefaultContext()
    X = panda.grasp_frame.CalcPoseInWorld(context)
    ik = InverseKinematics(plant, with_joint_limits=True)
    world = plant.world_frame()
    ik.AddPositionConstraint(panda.grasp_frame, np.zeros(3), world, X.translation(), X.translation())
    ik.AddOrientationConstraint(panda.grasp_frame, RotationMatrix(), world, X.rotation(), 0.0)
    q1 = HOME_Q[0] + joint1_offset
    ik.prog().AddBoundingBoxConstraint(q1, q1, ik.q()[0])
    ik.prog().SetInitialGuess(ik.q(), plant.GetPositions(context))
    result = Solve(ik.prog())
    assert result.is_success()
    return result.GetSolution(ik.q())[:7]


def _build(target_source_factory, **controller_kwargs):
    """Panda-only plant + controller; the factory gets X_home and returns a
    system with pose / velocity / acceleration outputs (ports 0, 1, 2)."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=TIME_STEP, discrete_contact_approximation="sap"), builder
    )
    panda = AddPanda(plant, scene_graph)
    plant.Finalize()
    control_plant, control_panda = MakePandaControllerPlant()
    controller = builder.AddSystem(
        CartesianImpedanceController(control_plant, control_panda.arm, control_panda.grasp_frame, **controller_kwargs)
    )
    X_home = panda.grasp_frame.CalcPoseInWorld(plant.CreateDefaultContext())
    source = builder.AddSystem(target_source_factory(X_home))
    fingers = builder.AddSystem(ConstantVectorSource(np.zeros(2)))
    builder.Connect(plant.get_state_output_port(panda.arm), controller.GetInputPort("robot_state"))
    builder.Connect(source.get_output_port(0), controller.GetInputPort("desired_pose"))
    builder.Connect(source.get_output_port(1), controller.GetInputPort("desired_spatial_velocity"))
    builder.Connect(source.get_output_port(2), controller.GetInputPort("desired_spatial_acceleration"))
    builder.Connect(controller.GetOutputPort("arm_torque"), plant.get_actuation_input_port(panda.arm))
    builder.Connect(fingers.get_output_port(), plant.get_actuation_input_port(panda.hand))
    diagram = builder.Build()
    return diagram, plant, panda, controller, source


class _Recorder:
    """Simulator monitor: grasp-frame pose errors and torques each step."""

    def __init__(self, plant, panda, controller, diagram_context, desired):
        self._plant_context = plant.GetMyContextFromRoot(diagram_context)
        self._controller_context = controller.GetMyContextFromRoot(diagram_context)
        self._frame, self._controller, self._desired = panda.grasp_frame, controller, desired
        self.position_errors, self.angle_errors, self.torques = [], [], []

    def __call__(self, root_context):
        X = self._frame.CalcPoseInWorld(self._plant_context)
        Xd = self._desired(root_context.get_time())
        self.position_errors.append(np.linalg.norm(Xd.translation() - X.translation()))
        self.angle_errors.append(np.linalg.norm(rotation_error(Xd.rotation().matrix(), X.rotation().matrix())))
        self.torques.append(self._controller.GetOutputPort("arm_torque").Eval(self._controller_context).copy())


def _simulate(diagram, plant, panda, controller, source, desired, duration):
    simulator = Simulator(diagram)
    recorder = _Recorder(plant, panda, controller, simulator.get_mutable_context(), desired)
    simulator.set_monitor(lambda c: recorder(c) and None)
    simulator.AdvanceTo(duration)
    return recorder


class TestRotationError(unittest.TestCase):
    def test_matches_angle_axis(self):
        rng = np.random.default_rng(3)
        for _ in range(20):
            R1 = RotationMatrix(RollPitchYaw(rng.uniform(-3, 3, 3)))
            R2 = RotationMatrix(RollPitchYaw(rng.uniform(-3, 3, 3)))
            aa = (R1 @ R2.inverse()).ToAngleAxis()
            np.testing.assert_allclose(rotation_error(R1.matrix(), R2.matrix()), aa.angle() * aa.axis(), atol=1e-9)
        np.testing.assert_allclose(rotation_error(np.eye(3), np.eye(3)), np.zeros(3))
        # θ = π exactly: any sign of the axis is a valid log.
        e = rotation_error(RotationMatrix.MakeZRotation(np.pi).matrix(), np.eye(3))
        np.testing.assert_allclose(np.abs(e), [0, 0, np.pi], atol=1e-9)


class TestCartesianImpedanceController(unittest.TestCase):
    def test_ports(self):
        plant, panda = MakePandaControllerPlant()
        controller = CartesianImpedanceController(plant, panda.arm, panda.grasp_frame)
        expected_inputs = {
            "robot_state": 14,
            "desired_spatial_velocity": 6,
            "desired_spatial_acceleration": 6,
            "stiffness": 6,
            "compensation_torque": 7,
        }
        names = [controller.get_input_port(i).get_name() for i in range(controller.num_input_ports())]
        self.assertEqual(
            names,
            [
                "robot_state",
                "desired_pose",
                "desired_spatial_velocity",
                "desired_spatial_acceleration",
                "stiffness",
                "reference_time",
                "settle",
                "compensation_torque",
            ],
        )
        for name, size in expected_inputs.items():
            self.assertEqual(controller.GetInputPort(name).size(), size, name)
        self.assertEqual(controller.num_output_ports(), 3)
        self.assertEqual(controller.GetOutputPort("arm_torque").size(), 7)
        self.assertEqual(controller.GetOutputPort("model_dynamics").size(), 98)
        self.assertIsInstance(controller.GetInputPort("desired_pose").Allocate().get_value(), RigidTransform)
        self.assertTrue(controller.HasDirectFeedthrough(0, 0))

    def test_model_dynamics_are_the_models_inverse_dynamics(self):
        # Oracle: Drake's inverse dynamics (with the model's force elements: gravity, joint damping) on a
        # context of the model of our own: ID(q, v, 0) is the bias, ID(q, v, e_i) - bias M's i-th column.
        plant, panda = MakePandaControllerPlant()
        controller = CartesianImpedanceController(plant, panda.arm, panda.grasp_frame)
        context = controller.CreateDefaultContext()
        rng = np.random.default_rng(5)
        q, v = HOME_Q + rng.uniform(-0.3, 0.3, 7), rng.uniform(-1.0, 1.0, 7)
        controller.GetInputPort("robot_state").FixValue(context, np.r_[q, v])
        out = controller.GetOutputPort("model_dynamics").Eval(context)
        pc = plant.CreateDefaultContext()
        for model, qf in controller.model_finger_positions.items():
            plant.SetPositions(pc, model, qf)
        plant.SetPositions(pc, panda.arm, q)
        plant.SetVelocities(pc, panda.arm, v)
        forces = MultibodyForces(plant)
        plant.CalcForceElementsContribution(pc, forces)
        idx = [
            plant.get_joint(j).velocity_start()
            for j in plant.GetJointIndices(panda.arm)
            if plant.get_joint(j).num_velocities() == 1
        ]

        def inverse_dynamics(vdot_arm):
            vdot = np.zeros(plant.num_velocities())
            vdot[idx] = vdot_arm
            return plant.CalcInverseDynamics(pc, vdot, forces)[idx]

        bias = inverse_dynamics(np.zeros(7))
        M = np.column_stack([inverse_dynamics(np.eye(7)[i]) - bias for i in range(7)])
        J = plant.CalcJacobianSpatialVelocity(
            pc, JacobianWrtVariable.kV, panda.grasp_frame, np.zeros(3), plant.world_frame(), plant.world_frame()
        )[:, idx]
        self.assertGreater(np.abs(bias).max(), 1.0)  # gravity: the output is not zero by accident
        np.testing.assert_allclose(out[:49].reshape(7, 7), M, atol=1e-9)
        np.testing.assert_allclose(out[49:56], bias, atol=1e-9)
        np.testing.assert_allclose(out[56:].reshape(6, 7), J, atol=1e-12)

    def test_holds_pose_under_gravity(self):
        # A target 5 cm and 10° away from home: the arm must get there and
        # stay, with gravity compensated by the controller's model.
        def factory(X_home):
            R = RotationMatrix(RollPitchYaw(0.0, np.radians(10), 0.0)) @ X_home.rotation()
            self.X_target = RigidTransform(R, X_home.translation() + [0.05, -0.03, -0.02])
            return _LinePose(R, self.X_target.translation(), np.zeros(3), 0.0, 1.0)

        system = _build(factory)
        recorder = _simulate(*system, desired=lambda t: self.X_target, duration=2.5)
        self.assertLess(recorder.position_errors[-1], 1e-3)
        self.assertLess(np.degrees(recorder.angle_errors[-1]), 0.5)
        # It started away from the target, so the test can fail.
        self.assertGreater(recorder.position_errors[0], 0.04)

    def test_tracks_min_jerk_line(self):
        direction = np.array([0.06, 0.08, 0.0])  # 10 cm, diagonal in the xy plane
        sources = []

        def factory(X_home):
            sources.append(_LinePose(X_home.rotation(), X_home.translation(), direction, 0.2, 2.0))
            return sources[0]

        system = _build(factory)
        recorder = _simulate(*system, desired=lambda t: sources[0].pose(t), duration=2.5)
        rms_position = np.sqrt(np.mean(np.square(recorder.position_errors)))
        rms_angle = np.degrees(np.sqrt(np.mean(np.square(recorder.angle_errors))))
        self.assertLessEqual(rms_position, 5e-3)
        self.assertLessEqual(rms_angle, 2.0)
        # And it got there (rules out a target that never moved).
        self.assertLess(recorder.position_errors[-1], 1e-3)
        torques = np.abs(np.array(recorder.torques))
        self.assertTrue(np.all(torques <= ARM_TORQUE_LIMITS + 1e-9))

    def test_tracks_rotation_about_a_tilted_axis(self):
        # 40° about a tilted axis (peak |ω| 0.87 rad/s) while moving 4 cm: the desired
        # twist has both halves nonzero, so reading it as [v; ω] instead of [ω; v]
        # (or dropping the feed-forward) leaves errors of cm and degrees.
        sources = []

        def factory(X_home):
            q = X_home.rotation().ToQuaternion()
            q0 = np.array([q.w(), q.x(), q.y(), q.z()])
            axis = np.array([1.0, -1.0, 2.0]) / np.sqrt(6.0)
            q1 = quat.multiply(quat.from_rotation_vector(np.radians(40.0) * axis), q0)
            p0 = X_home.translation()
            segment = PoseSegment(0.2, 1.5, p0, q0, p0 + [0.03, 0.0, -0.03], q1, 0.0)
            sources.append(_SegmentPose(segment))
            return sources[0]

        system = _build(factory)
        recorder = _simulate(*system, desired=lambda t: sources[0].pose(t), duration=2.2)
        self.assertGreater(np.linalg.norm(sources[0].segment.sample(0.95)[2][:3]), 0.5)
        self.assertLess(np.sqrt(np.mean(np.square(recorder.position_errors))), 1e-3)
        self.assertLess(np.degrees(max(recorder.angle_errors)), 0.5)
        # It rotated: the end pose is 40° from the start.
        X_end = sources[0].pose(2.2)
        angle = np.linalg.norm(rotation_error(X_end.rotation().matrix(), sources[0].pose(0.0).rotation().matrix()))
        self.assertAlmostEqual(np.degrees(angle), 40.0, places=6)

    def test_null_space_posture_drives_joints_to_nominal_q(self):
        # Start at the home grasp pose but with the elbow swung (joint 1 + 0.4 rad):
        # the task term is satisfied, only the posture term moves the joints to
        # nominal_q (= HOME_Q), and that motion must not disturb the pose.
        q0 = _self_motion_q(0.4)
        holder = []

        def factory(X_home):
            holder.append(X_home)
            return _LinePose(X_home.rotation(), X_home.translation(), np.zeros(3), 0.0, 1.0)

        diagram, plant, panda, controller, _ = _build(factory, nominal_q=HOME_Q)
        simulator = Simulator(diagram)
        plant_context = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
        plant.SetPositions(plant_context, panda.arm, q0)
        recorder = _Recorder(plant, panda, controller, simulator.get_mutable_context(), lambda t: holder[0])
        simulator.set_monitor(lambda c: recorder(c) and None)
        simulator.AdvanceTo(3.0)
        q = plant.GetPositions(plant_context, panda.arm)
        self.assertGreater(np.linalg.norm(q0 - HOME_Q), 0.4)
        self.assertLess(np.linalg.norm(q - HOME_Q), 0.1 * np.linalg.norm(q0 - HOME_Q))
        self.assertLess(max(recorder.position_errors), 1e-3)
        self.assertLess(np.degrees(max(recorder.angle_errors)), 0.5)

    def test_rejects_bad_parameters(self):
        plant, panda = MakePandaControllerPlant()
        cases = {
            "stiffness": [100.0] * 5,
            "damping_ratio": 0.0,
            "stiffness_frame": [0.0, 0.0, 0.0, 0.0],
            "nominal_q": HOME_Q[:6],
            "torque_limits": -ARM_TORQUE_LIMITS,
            "nullspace_stiffness": -1.0,
            "nullspace_damping": np.inf,
        }
        cases_more = (("stiffness", [np.nan] * 6), ("stiffness", [-1.0] * 6), ("torque_limits", [87.0] * 6))
        for name, value in (*cases.items(), *cases_more):
            with self.subTest(name, value=value), self.assertRaisesRegex(ValueError, name):
                CartesianImpedanceController(plant, panda.arm, panda.grasp_frame, **{name: value})

    def test_torques_saturate_at_limits(self):
        # A target 40 cm away with very stiff gains demands far more than the
        # Panda's joints can give: the output must be clipped, not exceed.
        def factory(X_home):
            return _LinePose(X_home.rotation(), X_home.translation() + [0.3, 0.2, -0.15], np.zeros(3), 0.0, 1.0)

        system = _build(
            factory,
            stiffness=[500.0] * 3 + [20000.0] * 3,
        )
        recorder = _simulate(*system, desired=lambda t: RigidTransform(), duration=0.3)
        torques = np.abs(np.array(recorder.torques))
        self.assertTrue(np.all(torques <= ARM_TORQUE_LIMITS + 1e-9))
        # Some joint was actually driven into its limit.
        self.assertTrue(np.any(np.isclose(torques, ARM_TORQUE_LIMITS).any(axis=0)))


def _homogeneous_response(t, omega, zeta):
    """e(t)/e(0) of ë + 2ζω ė + ω² e = 0 from rest."""
    if abs(zeta - 1.0) < 1e-6:
        return (1.0 + omega * t) * np.exp(-omega * t)
    root = omega * np.sqrt(complex(zeta**2 - 1.0))
    r1, r2 = -zeta * omega + root, -zeta * omega - root
    return np.real((r2 * np.exp(r1 * t) - r1 * np.exp(r2 * t)) / (r2 - r1))


def _fit_second_order(t, y):
    """(ω, ζ) of the second-order step response that fits y(t) (normalized, y(0) = 1) best."""
    fit = least_squares(
        lambda p: _homogeneous_response(t, p[0], p[1]) - y, x0=[20.0, 0.7], bounds=([0.5, 0.05], [2000.0, 10.0])
    )
    return fit.x


class TestCriticalDamping(unittest.TestCase):
    """Step responses of the closed loop around the home pose: every task-space mode critically damped.

    The modes are the generalized eigenvectors of (K, Λ(q_home)); a step of the
    desired pose along each one is projected back onto it and fitted with a
    second-order response. With the damping of the old controller (a diagonal
    D for an assumed 2 kg / 0.1 kg·m²) the ratios were 0.40-0.68 in translation
    and 0.44-3.8 in rotation.
    """

    STEP_TIME = 2e-3  # the pick-up's plant step
    DURATION = 0.5

    @classmethod
    def setUpClass(cls):
        cls.stiffness = np.array([60.0, 60.0, 60.0, 2000.0, 2000.0, 2000.0])
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlant(
            MultibodyPlantConfig(time_step=cls.STEP_TIME, discrete_contact_approximation="sap"), builder
        )
        panda = AddPanda(plant, scene_graph)
        plant.Finalize()
        control_plant, control_panda = MakePandaControllerPlant()
        controller = builder.AddSystem(
            CartesianImpedanceController(
                control_plant,
                control_panda.arm,
                control_panda.grasp_frame,
                stiffness=cls.stiffness,
                finger_positions={control_panda.hand: [0.04, 0.04]},
            )
        )
        cls.X_home = panda.grasp_frame.CalcPoseInWorld(plant.CreateDefaultContext())
        zero = builder.AddSystem(ConstantVectorSource(np.zeros(6)))
        fingers = builder.AddSystem(ConstantVectorSource(np.zeros(2)))
        builder.Connect(plant.get_state_output_port(panda.arm), controller.GetInputPort("robot_state"))
        builder.Connect(zero.get_output_port(), controller.GetInputPort("desired_spatial_velocity"))
        builder.Connect(controller.GetOutputPort("arm_torque"), plant.get_actuation_input_port(panda.arm))
        builder.Connect(fingers.get_output_port(), plant.get_actuation_input_port(panda.hand))
        cls.diagram = builder.Build()
        cls.plant, cls.panda, cls.controller = plant, panda, controller
        context = cls.diagram.CreateDefaultContext()
        controller.GetInputPort("desired_pose").FixValue(controller.GetMyContextFromRoot(context), cls.X_home)
        cls.Lambda = controller.task_space_inertia(controller.GetMyContextFromRoot(context))
        omega_sq, cls.modes = scipy.linalg.eigh(stiffness_matrix(cls.stiffness, np.eye(3)), cls.Lambda)
        cls.omega = np.sqrt(omega_sq)
        cls.fits = [cls._step_response(mode) for mode in cls.modes.T]

    @classmethod
    def _step_response(cls, mode):
        """Fitted (ω, ζ) of the modal coordinate after a step of the desired pose along ``mode``."""
        # Small enough to stay linear: at most 3 mm and 1.5°.
        scale = min(3e-3 / max(np.linalg.norm(mode[3:]), 1e-12), np.radians(1.5) / max(np.linalg.norm(mode[:3]), 1e-12))
        step = scale * mode
        X_d = RigidTransform(
            RotationMatrix(quat.to_rotation_matrix(quat.from_rotation_vector(step[:3]))) @ cls.X_home.rotation(),
            cls.X_home.translation() + step[3:],
        )
        simulator = Simulator(cls.diagram)
        context = simulator.get_mutable_context()
        cls.controller.GetInputPort("desired_pose").FixValue(cls.controller.GetMyMutableContextFromRoot(context), X_d)
        plant_context = cls.plant.GetMyContextFromRoot(context)
        projector = cls.modes.T @ cls.Lambda  # modal coordinates of an error: Φᵀ Λ e
        times, coordinate = [], []

        def record(root):
            X = cls.panda.grasp_frame.CalcPoseInWorld(plant_context)
            e = np.concatenate(
                [rotation_error(X_d.rotation().matrix(), X.rotation().matrix()), X_d.translation() - X.translation()]
            )
            times.append(root.get_time())
            coordinate.append(projector @ e)

        simulator.set_monitor(lambda root: record(root) and None)
        simulator.AdvanceTo(cls.DURATION)
        coordinate = np.array(coordinate)
        index = int(np.argmax(np.abs(projector @ step)))
        y = coordinate[:, index] / coordinate[0, index]
        return _fit_second_order(np.array(times) - times[0], y)

    def test_every_mode_is_critically_damped(self):
        for i, (omega, zeta) in enumerate(self.fits):
            with self.subTest(mode=i, predicted_omega=self.omega[i]):
                self.assertGreaterEqual(zeta, 0.8)
                self.assertLessEqual(zeta, 1.2)

    def test_the_modes_are_the_predicted_ones(self):
        # The fit found the mode's own frequency: the response was of the mode that was stepped.
        # (The 2 ms step stiffens the fastest, wrist modes: +24 % at 95 rad/s, +1 % at 1 ms.)
        np.testing.assert_allclose([omega for omega, _ in self.fits], self.omega, rtol=0.3)

    def test_inertia_is_the_panda_s_not_an_assumed_one(self):
        # The case the damping must cover: translation and rotation inertias that differ per axis.
        eigenvalues = np.linalg.eigvalsh(self.Lambda[3:, 3:])
        self.assertGreater(eigenvalues.max() / eigenvalues.min(), 1.5)

    def test_world_axis_steps_do_not_overshoot(self):
        # A step along a world axis mixes modes; none of them rings, so neither does the axis
        # (ζ = 0.8 would overshoot by 1.5 %).
        for axis in range(6):
            mode = np.zeros(6)
            mode[axis] = 1.0
            with self.subTest(axis=axis):
                self.assertGreater(self._step_response(mode)[1], 0.8)


class TestReferenceExtrapolation(unittest.TestCase):
    def test_a_slow_reference_is_taken_to_the_controller_time(self):
        # A reference sampled every 10 ms, taken 8 ms on, is where the path is then (error O(h³)).
        q0 = quat.from_rotation_vector([0.3, -0.5, 0.9])
        q1 = quat.multiply(quat.from_rotation_vector([0.4, 0.2, -0.6]), q0)
        segment = PoseSegment(0.0, 1.0, np.array([0.5, 0.1, 0.3]), q0, np.array([0.4, -0.1, 0.4]), q1, 0.0)
        p, q, V, A = segment.sample(0.4)
        X, V_h = extrapolate_reference(RigidTransform(RotationMatrix(Quaternion(q)), p), V, A, 0.008)
        p_true, q_true, V_true, _ = segment.sample(0.408)
        self.assertLess(np.linalg.norm(X.translation() - p_true), 1e-6)
        q_X = X.rotation().ToQuaternion()
        self.assertLess(quat.angular_distance(np.array([q_X.w(), q_X.x(), q_X.y(), q_X.z()]), q_true), 2e-6)
        np.testing.assert_allclose(V_h, V_true, atol=1e-3)  # jerk h² / 2
        # Held instead, the pose would be off by the 8 ms of motion.
        self.assertGreater(np.linalg.norm(p - p_true), 1e-3)


class TestStiffnessFrame(unittest.TestCase):
    def test_rotational_gains_are_about_the_learned_frame_axes(self):
        # A schedule learned from rotation vectors relative to q_ref is stiff about q_ref's axes,
        # not the world's: an error about F's x axis meets k_rx, about F's z axis k_rz.
        # Known answer: F is the world turned 120° about (1, 1, 1), so F's x, y, z axes are the world's
        # y, z, x. Then the world y axis meets k_rx, z meets k_ry and x meets k_rz.
        R_WF = quat.to_rotation_matrix(quat.from_rotation_vector(np.full(3, 2.0 * np.pi / 3.0 / np.sqrt(3.0))))
        np.testing.assert_allclose(R_WF, [[0, 0, 1], [1, 0, 0], [0, 1, 0]], atol=1e-12)
        k = np.array([10.0, 25.0, 50.0, 200.0, 600.0, 1000.0])
        np.testing.assert_allclose(
            stiffness_matrix(k, R_WF), np.diag([50.0, 10.0, 25.0, 200.0, 600.0, 1000.0]), atol=1e-12
        )
        # A small error about F's z axis (world x) is resisted by k_rz alone: 50 N·m/rad.
        error = np.array([1e-3, 0.0, 0.0, 0.0, 0.0, 0.0])
        np.testing.assert_allclose(stiffness_matrix(k, R_WF) @ error, [0.05, 0, 0, 0, 0, 0], atol=1e-12)


class TestBeyondTheWorkspace(unittest.TestCase):
    """What keeps a thrown arm under control: saturation by priority, a bounded Λ at the stretched-out
    singularity, the joint-limit buffer."""

    def _controller(self, **kwargs):
        plant, panda = MakePandaControllerPlant()
        controller = CartesianImpedanceController(plant, panda.arm, panda.grasp_frame, **kwargs)
        return plant, panda, controller, controller.CreateDefaultContext()

    def _torque(self, controller, context, plant, panda, q, v, offset=np.zeros(3)):
        plant_context = plant.CreateDefaultContext()
        plant.SetPositions(plant_context, panda.arm, q)
        X = panda.grasp_frame.CalcPoseInWorld(plant_context)
        controller.GetInputPort("robot_state").FixValue(context, np.concatenate([q, v]))
        controller.GetInputPort("desired_pose").FixValue(
            context, AbstractValue.Make(RigidTransform(X.rotation(), X.translation() + offset))
        )
        controller.GetInputPort("desired_spatial_velocity").FixValue(context, np.zeros(6))
        return controller.GetOutputPort("arm_torque").Eval(context).copy()

    def test_saturation_keeps_the_first_part_and_the_direction_of_the_second(self):
        rng = np.random.default_rng(7)
        for _ in range(200):
            first = rng.uniform(-0.9, 0.9, 7) * ARM_TORQUE_LIMITS
            second = rng.normal(0.0, 1.0, 7) * ARM_TORQUE_LIMITS * rng.uniform(0.1, 3.0)
            tau = saturate_torque(first, second, ARM_TORQUE_LIMITS)
            self.assertTrue(np.all(np.abs(tau) <= ARM_TORQUE_LIMITS + 1e-12))
            added = tau - first
            beta = added @ second / (second @ second)
            np.testing.assert_allclose(added, beta * second, atol=1e-9)  # its direction, scaled
            self.assertGreaterEqual(beta, 0.0)
            self.assertLessEqual(beta, 1.0 + 1e-12)
            if np.all(np.abs(first + second) <= ARM_TORQUE_LIMITS):
                np.testing.assert_allclose(tau, first + second, atol=1e-12)  # within the limits: the sum
            else:  # the largest β: a joint at its limit
                self.assertAlmostEqual(np.max(np.abs(tau) / ARM_TORQUE_LIMITS), 1.0, places=9)

    def test_task_space_inertia_is_bounded_at_the_stretched_out_singularity(self):
        plant, panda, controller, context = self._controller()
        upper_elbow = plant.GetJointByName("panda_joint4").position_upper_limits()[0]
        stretched = np.array([0.0, 0.0, 0.0, upper_elbow - 0.23, 0.0, 1.5, 0.0])  # elbow almost straight
        for q in (HOME_Q, stretched):
            controller.GetInputPort("robot_state").FixValue(context, np.concatenate([q, np.zeros(7)]))
            plant_context = plant.CreateDefaultContext()
            plant.SetPositions(plant_context, panda.arm, q)
            J = plant.CalcJacobianSpatialVelocity(
                plant_context,
                JacobianWrtVariable.kV,
                panda.grasp_frame,
                np.zeros(3),
                plant.world_frame(),
                plant.world_frame(),
            )[:, :7]
            exact_inverse = J @ np.linalg.solve(plant.CalcMassMatrix(plant_context)[:7, :7], J.T)
            Lambda = controller.task_space_inertia(context)
            if np.linalg.eigvalsh(exact_inverse)[0] >= INVERSE_INERTIA_FLOOR:  # home: as it was
                np.testing.assert_allclose(Lambda, np.linalg.inv(exact_inverse), rtol=1e-9, atol=1e-9)
            else:
                self.assertLessEqual(np.linalg.eigvalsh(Lambda)[-1], (1.0 + 1e-9) / INVERSE_INERTIA_FLOOR)
                v = np.full(7, 2.0)  # moving, 5 cm off
                tau = self._torque(controller, context, plant, panda, q, v, offset=np.array([0.05, 0.0, -0.05]))
                self.assertTrue(np.all(np.isfinite(tau)))
        self.assertLess(np.linalg.eigvalsh(exact_inverse)[0], INVERSE_INERTIA_FLOOR)  # the floor was tested

    def test_the_joint_limit_buffer_pushes_a_joint_off_its_limit(self):
        plant, panda, buffered, context = self._controller()
        _, _, bare, bare_context = self._controller(joint_limit_margin=0.0)
        lower = plant.GetJointByName("panda_joint4").position_lower_limits()[0]
        q = HOME_Q.copy()
        q[3] = lower + 0.5 * JOINT_LIMIT_MARGIN  # halfway into the buffer
        spring = ARM_TORQUE_LIMITS[3] / JOINT_LIMIT_MARGIN * 0.5 * JOINT_LIMIT_MARGIN
        at_rest = None
        for v4 in (0.0, 1.0, -1.0):  # at rest, away, towards
            v = np.zeros(7)
            v[3] = v4
            tau = self._torque(buffered, context, plant, panda, q, v)
            extra = tau - self._torque(bare, bare_context, plant, panda, q, v)
            np.testing.assert_allclose(np.delete(extra, 3), 0.0, atol=1e-9)  # that joint only
            if v4 >= 0.0:
                self.assertAlmostEqual(extra[3], spring, delta=1e-6)  # up, off the lower limit
                at_rest = tau[3] if v4 == 0.0 else at_rest
            else:
                self.assertGreater(tau[3], at_rest + 1.0)  # and braked towards it


class _Settle(LeafSystem):
    """settle = 1 from ``t_on`` until ``t_off`` (s), else 0."""

    def __init__(self, t_on, t_off=np.inf):
        LeafSystem.__init__(self)
        self._on, self._off = t_on, t_off
        self.DeclareVectorOutputPort(
            "settle", 1, lambda c, o: o.SetAtIndex(0, 1.0 if self._on <= c.get_time() < self._off else 0.0)
        )


class TestIntegralGain(unittest.TestCase):
    """The linear closed loop Λ ë + D ė + K e + K_I ∫e = 0 (an independent oracle: its 18 eigenvalues)."""

    @staticmethod
    def _worst_real_part(Lambda, K, K_I, D):
        A = np.linalg.inv(Lambda)
        Z, E = np.zeros((6, 6)), np.eye(6)
        system = np.block([[Z, E, Z], [-A @ K, -A @ D, -A @ K_I], [E, Z, Z]])  # state [e; ė; ∫e]
        return float(np.linalg.eigvals(system).real.max())

    def test_every_mode_is_stable_where_a_fixed_time_constant_is_not(self):
        rng = np.random.default_rng(16)
        fixed_unstable = 0
        for _ in range(100):
            # The Panda's task-space inertia range and the learned schedule's (10-60 N·m/rad, 200-2000 N/m).
            G = rng.normal(size=(6, 6))
            Lambda = G @ G.T * rng.uniform(0.02, 1.0) + np.diag([0.02, 0.02, 0.02, 2.0, 2.0, 2.0])
            k = np.r_[rng.uniform(10.0, 60.0, 3), rng.uniform(200.0, 2000.0, 3)]
            K = stiffness_matrix(k, RotationMatrix(RollPitchYaw(rng.uniform(-3, 3, 3))).matrix())
            C = np.linalg.cholesky(np.linalg.inv(Lambda))
            C_inv = np.linalg.inv(C)
            D = critical_damping(Lambda, K)
            self.assertLess(self._worst_real_part(Lambda, K, integral_gain(C, C_inv, K, 1.0), D), -1e-6)
            fixed_unstable += self._worst_real_part(Lambda, K, K / 0.12, D) > 0.0
        self.assertGreater(fixed_unstable, 0)  # the test can fail: K / T alone is not always stable


class TestSettlingIntegral(unittest.TestCase):
    """The settling integral against a constant force on the hand the controller does not know of."""

    #: A 5 N push along world x on the grasp frame: a static error of 2.5 mm at 2000 N/m.
    FORCE = np.array([5.0, 0.0, 0.0])

    def _run(self, settle=None, source=None, duration=2.0, **controller_kwargs):
        """(errors (n, 3) desired - measured grasp position [m], integral wrenches (n, 6)) every step."""
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlant(
            MultibodyPlantConfig(time_step=TIME_STEP, discrete_contact_approximation="sap"), builder
        )
        panda = AddPanda(plant, scene_graph)
        plant.Finalize()
        control_plant, control_panda = MakePandaControllerPlant()
        controller = builder.AddSystem(
            CartesianImpedanceController(
                control_plant,
                control_panda.arm,
                control_panda.grasp_frame,
                integral_period=TIME_STEP,
                **controller_kwargs,
            )
        )
        X_home = panda.grasp_frame.CalcPoseInWorld(plant.CreateDefaultContext())
        reference = builder.AddSystem(
            source(X_home) if source else _LinePose(X_home.rotation(), X_home.translation(), np.zeros(3), 0.0, 1.0)
        )
        builder.Connect(plant.get_state_output_port(panda.arm), controller.GetInputPort("robot_state"))
        for i, name in enumerate(("desired_pose", "desired_spatial_velocity", "desired_spatial_acceleration")):
            builder.Connect(reference.get_output_port(i), controller.GetInputPort(name))
        builder.Connect(controller.GetOutputPort("arm_torque"), plant.get_actuation_input_port(panda.arm))
        fingers = builder.AddSystem(ConstantVectorSource(np.zeros(2)))
        builder.Connect(fingers.get_output_port(), plant.get_actuation_input_port(panda.hand))
        if settle is not None:
            builder.Connect(builder.AddSystem(settle).get_output_port(), controller.GetInputPort("settle"))
        push = ExternallyAppliedSpatialForce()
        push.body_index = panda.grasp_frame.body().index()
        push.p_BoBq_B = panda.grasp_frame.GetFixedPoseInBodyFrame().translation()
        push.F_Bq_W = SpatialForce(np.zeros(3), self.FORCE)
        forces = builder.AddSystem(ConstantValueSource(AbstractValue.Make([push])))
        builder.Connect(forces.get_output_port(), plant.get_applied_spatial_force_input_port())
        diagram = builder.Build()
        simulator = Simulator(diagram)
        root = simulator.get_mutable_context()
        plant_context, controller_context = plant.GetMyContextFromRoot(root), controller.GetMyContextFromRoot(root)
        errors, wrenches = [], []

        def monitor(context):
            X = panda.grasp_frame.CalcPoseInWorld(plant_context)
            desired = controller.GetOutputPort("reference_pose").Eval(controller_context)
            errors.append(desired.translation() - X.translation())
            wrenches.append(controller.integral_wrench(controller_context))

        simulator.set_monitor(lambda c: monitor(c) and None)
        simulator.AdvanceTo(duration)
        return np.array(errors), np.array(wrenches)

    def test_a_held_force_is_removed_at_rest_and_not_without_the_integral(self):
        without, w0 = self._run()
        errors, wrenches = self._run(settle=_Settle(0.5))
        # Without it the spring leaves F / k = 2.5 mm; the integral (from 0.5 s) takes it under 0.5 mm
        # within a second, and its force is then the push's, opposed.
        self.assertGreater(np.linalg.norm(without[-1]), 2e-3)
        np.testing.assert_array_equal(w0, 0.0)
        self.assertLess(np.linalg.norm(errors[-1]), 0.5e-3)
        np.testing.assert_allclose(wrenches[-1, 3:], -self.FORCE, atol=1.0)
        # Nothing before the settle input rose: the same as without.
        n = int(0.5 / TIME_STEP) - 2
        np.testing.assert_allclose(errors[:n], without[:n], atol=1e-9)

    def test_the_clamp_bounds_the_integral_wrench(self):
        limit = np.array([1.0, 1.0, 1.0, 2.0, 2.0, 2.0])
        errors, wrenches = self._run(settle=_Settle(0.2), integral_limit=limit)
        self.assertTrue(np.all(np.abs(wrenches) <= limit + 1e-12))
        self.assertAlmostEqual(wrenches[-1, 3], -2.0, places=9)  # it is at the clamp ...
        # ... so only 2 of the 5 N are taken off the spring: (5 - 2) N / 2000 N/m.
        self.assertAlmostEqual(errors[-1][0], -3.0 / 2000.0, delta=0.2e-3)

    def test_it_resets_when_the_settling_ends(self):
        errors, wrenches = self._run(settle=_Settle(0.2, 1.4), duration=2.0)
        at_end_of_settle = int(1.4 / TIME_STEP) - 5
        self.assertGreater(abs(wrenches[at_end_of_settle, 3]), 4.0)
        # A new motion: the integral is gone, and the spring alone is left with the push again.
        np.testing.assert_array_equal(wrenches[int(1.41 / TIME_STEP) :], 0.0)
        self.assertGreater(np.linalg.norm(errors[-1]), 2e-3)

    def test_no_integration_while_moving(self):
        # A 10 cm line from 0.2 s to 1.2 s, settling only once it has ended (at 1.3 s).
        def line(X_home):
            return _LinePose(X_home.rotation(), X_home.translation(), [0.0, 0.1, 0.0], 0.2, 1.0)

        errors, wrenches = self._run(settle=_Settle(1.3), source=line, duration=2.0)
        np.testing.assert_array_equal(wrenches[: int(1.3 / TIME_STEP) - 1], 0.0)
        self.assertLess(np.linalg.norm(errors[-1]), 0.5e-3)


if __name__ == "__main__":
    unittest.main()
