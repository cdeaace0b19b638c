"""DisturbanceObserver on the simulated Panda (robot only): what it estimates, what it compensates while the
hand moves, and what it leaves alone (a push)."""

import unittest

import numpy as np
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource
from test_impedance_controller import _LinePose

from edmps_drake.systems.robot.disturbance_observer import (
    COMPENSATION_LIMIT,
    AddDisturbanceObserver,
    DisturbanceObserver,
)
from edmps_drake.systems.robot.impedance_controller import CartesianImpedanceController
from edmps_drake.systems.robot.panda import AddPanda, MakePandaControllerPlant
from edmps_drake.systems.robot.perturbation import BodyPush

TIME_STEP = 2e-3
#: The learned schedule's softest translational stiffness mid-reach (N/m), where the model's error showed.
SOFT = np.array([60.0, 60.0, 60.0, 200.0, 200.0, 200.0])
#: The manipulation stages' stiffness: a 30 N push deflects the hand ~15 mm.
STIFF = np.array([60.0, 60.0, 60.0, 2000.0, 2000.0, 2000.0])
#: A 20 cm reach along world y in 1.5 s, from 0.3 s.
LINE = (np.array([0.0, 0.2, 0.0]), 0.3, 1.5)


def _run(
    force,
    start=0.0,
    duration=1e9,
    observer=True,
    line=LINE,
    end=2.4,
    stiffness=SOFT,
    hold=None,
    own_model=False,
    **observer_kwargs,
):
    """Simulates the Panda tracking ``line`` with ``force`` (3,) N on the grasp frame during
    [start, start + duration). Returns (t (n,), position errors desired - measured (n, 3) m, the observer's
    compensation c (n, 7) or None, the grasp frame's Jacobian (n, 6, 7)). ``own_model``: the observer's
    ``model_dynamics`` left unconnected (it computes the model's dynamics on its own context)."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(
        MultibodyPlantConfig(time_step=TIME_STEP, discrete_contact_approximation="sap"), builder
    )
    panda = AddPanda(plant, scene_graph)
    plant.Finalize()
    control_plant, control_panda = MakePandaControllerPlant()
    controller = builder.AddSystem(
        CartesianImpedanceController(
            control_plant, control_panda.arm, control_panda.grasp_frame, stiffness=stiffness, integral_period=TIME_STEP
        )
    )
    X_home = panda.grasp_frame.CalcPoseInWorld(plant.CreateDefaultContext())
    reference = builder.AddSystem(_LinePose(X_home.rotation(), X_home.translation(), line[0], line[1], line[2]))
    builder.Connect(plant.get_state_output_port(panda.arm), controller.GetInputPort("robot_state"))
    for i, name in enumerate(("desired_pose", "desired_spatial_velocity", "desired_spatial_acceleration")):
        builder.Connect(reference.get_output_port(i), controller.GetInputPort(name))
    builder.Connect(controller.GetOutputPort("arm_torque"), plant.get_actuation_input_port(panda.arm))
    builder.Connect(
        builder.AddSystem(ConstantVectorSource(np.zeros(2))).get_output_port(),
        plant.get_actuation_input_port(panda.hand),
    )
    push = builder.AddSystem(
        BodyPush(
            panda.grasp_frame.body().index(),
            panda.grasp_frame.GetFixedPoseInBodyFrame().translation(),
            force,
            start,
            duration,
        )
    )
    builder.Connect(push.get_spatial_forces_output_port(), plant.get_applied_spatial_force_input_port())
    obs = None
    if observer:
        obs = AddDisturbanceObserver(builder, plant, panda.arm, controller, period=TIME_STEP, **observer_kwargs)
        if own_model:
            builder.Disconnect(controller.GetOutputPort("model_dynamics"), obs.GetInputPort("model_dynamics"))
        if hold is not None:
            builder.Connect(builder.AddSystem(ConstantVectorSource([hold])).get_output_port(), obs.GetInputPort("hold"))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    root = simulator.get_mutable_context()
    plant_context = plant.GetMyContextFromRoot(root)
    times, errors, compensation, jacobians = [], [], [], []

    def monitor(context):
        t = context.get_time()
        X = panda.grasp_frame.CalcPoseInWorld(plant_context)
        times.append(t)
        errors.append(reference.pose(t).translation() - X.translation())
        jacobians.append(
            plant.CalcJacobianSpatialVelocity(
                plant_context,
                JacobianWrtVariable.kV,
                panda.grasp_frame,
                np.zeros(3),
                plant.world_frame(),
                plant.world_frame(),
            )[:, :7]
        )
        if obs is not None:
            compensation.append(obs.compensation(obs.GetMyContextFromRoot(context)))

    simulator.set_monitor(lambda c: monitor(c) and None)
    simulator.AdvanceTo(end)
    return (np.array(times), np.array(errors), np.array(compensation) if obs is not None else None, np.array(jacobians))


def _during(t, a, b):
    return (t >= a) & (t < b)


class TestDisturbanceObserver(unittest.TestCase):
    #: A force the controller does not know of, 4 N along x and down (a payload and a gravity error's size):
    #: a static deflection of 4.5 / 200 = 22 mm at the soft stiffness.
    FORCE = np.array([2.0, 0.0, -4.0])

    @classmethod
    def setUpClass(cls):
        cls.without = _run(cls.FORCE, observer=False)
        cls.with_ = _run(cls.FORCE)

    def test_the_estimate_is_the_unknown_force_at_rest(self):
        # An independent oracle: the generalized force of a hand force f is Jᵀ [0; f], J the plant's own.
        t, _, c, J = self.with_
        rest = _during(t, 0.2, 0.3)  # before the line starts, after the estimate has settled
        expected = np.einsum("nij,j->ni", J[rest].transpose(0, 2, 1), np.r_[np.zeros(3), self.FORCE])
        np.testing.assert_allclose(c[rest], expected, atol=0.05 * np.abs(expected).max())

    def test_a_constant_unknown_force_is_compensated_while_the_reference_moves(self):
        t, e_without, _, _ = self.without
        _, e_with, _, _ = self.with_
        moving = _during(t, 0.5, 1.6)

        def rms(e):
            return float(np.sqrt(np.mean(np.sum(e[moving] ** 2, axis=1))))

        # Without: the spring alone holds the force, ~|F| / k = 22 mm off the moving reference.
        self.assertGreater(rms(e_without), 15e-3)
        # With: the error left is the compensation's lag, under a tenth of that.
        self.assertLess(rms(e_with), 1.5e-3)

    def test_the_controllers_dynamics_are_the_observers_own(self):
        # The model's dynamics read from the controller (M v̇ + bias kept from the step's start) against the
        # observer's own inverse dynamics (Drake's, with the model's force elements) on its own context.
        _, _, shared, _ = self.with_
        _, _, own, _ = _run(self.FORCE, own_model=True)
        self.assertGreater(np.abs(own).max(), 0.5)
        np.testing.assert_allclose(shared, own, rtol=0.0, atol=1e-9)

    def test_a_push_is_not_compensated_away(self):
        # 30 N across the line for 0.2 s mid-motion, no other disturbance: the arm must give as without it.
        push = np.array([30.0, 0.0, 0.0])
        t, e_without, _, _ = _run(push, start=0.9, duration=0.2, observer=False, stiffness=STIFF)
        _, e_with, c, J = _run(push, start=0.9, duration=0.2, stiffness=STIFF)
        _, e_ungated, _, _ = _run(
            push,
            start=0.9,
            duration=0.2,
            gate_force=1e6,
            gate_torque=1e6,
            compensation_limit=np.full(7, 1e3),
            stiffness=STIFF,
        )
        window = _during(t, 0.9, 1.3)

        def peak(e):
            return float(np.abs(e[window, 0]).max())

        self.assertGreater(peak(e_without), 10e-3)  # 30 N on 2000 N/m: ~15 mm
        self.assertLess(abs(peak(e_with) - peak(e_without)), 0.05 * peak(e_without))
        # The gate is what keeps it: compensating everything the observer sees would take the push away.
        self.assertLess(peak(e_ungated), 0.7 * peak(e_without))
        # ... and the compensation takes up under a tenth of the push (as a hand force: the least-squares f
        # with Jᵀ [0; f] = Δc, J the plant's), then stays frozen through it.
        pushed = np.flatnonzero(_during(t, 0.9, 1.1))
        before = c[pushed[0] - 1]
        taken = max(np.linalg.norm(np.linalg.lstsq(J[i, 3:, :].T, c[i] - before, rcond=None)[0]) for i in pushed)
        self.assertLess(taken, 0.1 * np.linalg.norm(push))
        late = _during(t, 1.0, 1.1)
        np.testing.assert_allclose(c[late], np.broadcast_to(c[late][0], c[late].shape), atol=1e-12)

    def test_the_compensation_is_bounded(self):
        limit = np.full(7, 1.0)
        _, _, c, _ = _run(
            np.array([0.0, 0.0, -20.0]), end=0.6, line=(np.zeros(3), 0.3, 1.0), gate_force=1e6, compensation_limit=limit
        )
        self.assertTrue(np.all(np.abs(c) <= limit + 1e-12))
        self.assertAlmostEqual(float(np.abs(c[-1]).max()), 1.0, places=9)

    def test_hold_freezes_the_compensation(self):
        _, _, c, _ = _run(self.FORCE, end=0.3, line=(np.zeros(3), 0.3, 1.0), hold=1.0)
        np.testing.assert_array_equal(c, 0.0)

    def test_rejects_bad_parameters(self):
        plant, panda = MakePandaControllerPlant()
        for kwargs in (
            {"period": 0.0},
            {"period": 2e-3, "observer_gain": 1e3},
            {"period": 2e-3, "compensation_time": 1e-3},
            {"period": 2e-3, "compensation_limit": -COMPENSATION_LIMIT},
        ):
            with self.subTest(**{k: str(v) for k, v in kwargs.items()}), self.assertRaises(ValueError):
                DisturbanceObserver(plant, panda.arm, panda.grasp_frame, **kwargs)


if __name__ == "__main__":
    unittest.main()
