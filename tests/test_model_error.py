"""Model mismatch: the controller's Panda model off by seeded link-inertia factors, friction in the plant only,
the option refused out of range, and one pick-up at F = 0.1."""

import math
import unittest
from unittest import mock

import numpy as np
from pydrake.systems.framework import DiagramBuilder

from cli_runner import run as run_cli
from edmps_drake.pickup import PickupOptions, learn_pickup_skill, plan_targets, robot_start_pose, run_pickups
from edmps_drake.pickup import run as run_module
from edmps_drake.pickup.assess import SUCCESS_HEIGHT
from edmps_drake.pickup.scene import AddPandaPickupPlant
from edmps_drake.systems.robot.controllers import AddPandaControllers
from edmps_drake.systems.robot.friction import PANDA_JOINT_FRICTION, JointFriction
from edmps_drake.systems.robot.model_error import MODEL_ERROR_LINKS, ModelError
from edmps_drake.systems.robot.panda import ARM_JOINT_NAMES, MakePandaControllerPlant

F = 0.1


def _central_inertia(body) -> np.ndarray:
    """The body's rotational inertia about its centre of mass (3, 3), from Drake's spatial inertia."""
    M = body.default_spatial_inertia()
    return M.Shift(M.get_com()).CalcRotationalInertia().CopyToFullMatrix3()


class InertiaFactorsTest(unittest.TestCase):
    """The controller's model against the nominal Panda, link by link."""

    @classmethod
    def setUpClass(cls):
        cls.error = ModelError(F, seed=3)
        cls.nominal, _ = MakePandaControllerPlant()
        cls.model, _ = MakePandaControllerPlant(inertia_factors=cls.error.inertia_factors)

    def test_factors_lie_in_the_band_and_vary(self):
        factors = np.array(list(self.error.inertia_factors.values()))
        self.assertEqual(factors.shape, (len(MODEL_ERROR_LINKS), 2))
        self.assertTrue(np.all((factors >= 1.0 - F) & (factors <= 1.0 + F)))
        # Random, not a constant scale: masses and inertias are off by different amounts.
        self.assertGreater(factors.std(), F / 10.0)
        self.assertFalse(np.allclose(factors[:, 0], factors[:, 1]))

    def test_reproducible_by_seed(self):
        self.assertEqual(ModelError(F, seed=3).inertia_factors, self.error.inertia_factors)
        self.assertNotEqual(ModelError(F, seed=4).inertia_factors, self.error.inertia_factors)

    def test_model_masses_and_central_inertias_are_scaled_by_the_factors(self):
        for name, (mass_factor, inertia_factor) in self.error.inertia_factors.items():
            nominal, model = self.nominal.GetBodyByName(name), self.model.GetBodyByName(name)
            with self.subTest(link=name):
                ratio = model.default_mass() / nominal.default_mass()
                self.assertAlmostEqual(ratio, mass_factor, places=12)
                self.assertTrue(1.0 - F <= ratio <= 1.0 + F)
                np.testing.assert_allclose(
                    _central_inertia(model), inertia_factor * _central_inertia(nominal), rtol=1e-9, atol=1e-15
                )
                # The centre of mass stays where it is.
                np.testing.assert_allclose(
                    model.default_spatial_inertia().get_com(), nominal.default_spatial_inertia().get_com(), atol=1e-15
                )

    def test_the_model_stays_physical(self):
        for name in MODEL_ERROR_LINKS:
            with self.subTest(link=name):
                self.assertTrue(self.model.GetBodyByName(name).default_spatial_inertia().IsPhysicallyValid())

    def test_the_model_dynamics_differ_from_the_plant(self):
        contexts = [plant.CreateDefaultContext() for plant in (self.nominal, self.model)]
        g = [plant.CalcGravityGeneralizedForces(c)[:7] for plant, c in zip((self.nominal, self.model), contexts)]
        self.assertGreater(np.abs(g[1] - g[0]).max(), 0.1)  # N·m: a visible gravity-compensation error

    def test_unknown_link_and_bad_factor_are_refused_by_name(self):
        with self.assertRaisesRegex(ValueError, "inertia_factors.*panda_link42"):
            MakePandaControllerPlant(inertia_factors={"panda_link42": (1.0, 1.0)})
        with self.assertRaisesRegex(ValueError, "inertia_factors\\['panda_link3'\\]"):
            MakePandaControllerPlant(inertia_factors={"panda_link3": (-1.0, 1.0)})


class OutOfRangeTest(unittest.TestCase):
    def test_model_error_outside_zero_one_is_refused_by_name(self):
        for bad in (1.0, 1.5, -0.01, math.nan, math.inf, "a lot"):
            with self.subTest(value=bad):
                with self.assertRaisesRegex(ValueError, "model_error.*--model-error"):
                    ModelError(bad)
                with self.assertRaisesRegex(ValueError, "model_error.*--model-error"):
                    PickupOptions(model_error=bad)

    def test_the_cli_refuses_it_naming_the_flag(self):
        code, _, err = run_cli("pickup", "--model-error", "1", "--no-meshcat")
        self.assertEqual(code, 2)
        self.assertIn("--model-error", err)
        self.assertIn("[0, 1)", err)

    def test_zero_is_the_exact_model(self):
        self.assertIsNone(PickupOptions().model_error_spec())
        self.assertEqual(PickupOptions(model_error=0.2, model_error_seed=5).model_error_spec(), ModelError(0.2, 5))

    def test_the_scenario_seeds_the_factors_with_its_seed(self):
        seen = {}

        def capture(skill, targets, *, options, **kwargs):
            seen["options"] = options
            raise KeyboardInterrupt  # stop before anything is simulated

        with mock.patch.object(run_module, "run_pickups", capture), self.assertRaises(KeyboardInterrupt):
            run_module.run_pickup_scenario(
                seed=4, with_meshcat=False, options=PickupOptions(model_error=F), progress=lambda m: None
            )
        self.assertEqual(seen["options"].model_error_spec(), ModelError(F, 4))


class FrictionInThePlantOnlyTest(unittest.TestCase):
    """The pick-up plant with friction and the controller with model error, wired as in the pick-up."""

    @classmethod
    def setUpClass(cls):
        builder = DiagramBuilder()
        cls.friction = PANDA_JOINT_FRICTION
        cls.plant, _, cls.panda, _ = AddPandaPickupPlant(builder, joint_friction=cls.friction)
        cls.controller, _ = AddPandaControllers(builder, cls.plant, cls.panda, model_error=ModelError(F, 0))
        cls.diagram = builder.Build()

    def _damping(self, plant):
        return np.array([plant.GetJointByName(name).default_damping() for name in ARM_JOINT_NAMES])

    def test_the_plant_has_the_viscous_friction_and_the_model_does_not(self):
        np.testing.assert_array_equal(self._damping(self.plant), self.friction.viscous)
        model = self._damping(self.controller.model_plant)
        self.assertTrue(np.all(model < np.asarray(self.friction.viscous)))
        # Without friction the plant's joints are the model's: what the controller cancels exactly.
        builder = DiagramBuilder()
        plain, *_ = AddPandaPickupPlant(builder)
        np.testing.assert_array_equal(self._damping(plain), model)

    def test_the_plant_gets_the_dry_friction_opposing_the_joint_speeds(self):
        context = self.diagram.CreateDefaultContext()
        plant_context = self.plant.GetMyMutableContextFromRoot(context)
        v = np.array([0.3, -0.05, 0.0, 1.0, -0.2, 0.01, -2.0])
        self.plant.SetVelocities(plant_context, self.panda.arm, v)
        applied = self.plant.get_applied_generalized_force_input_port().Eval(plant_context)
        arm = np.zeros(self.plant.num_velocities(), dtype=bool)
        arm[[self.plant.GetJointByName(n).velocity_start() for n in ARM_JOINT_NAMES]] = True
        tau = applied[arm]
        self.assertTrue(np.all(tau * v <= 0.0))  # opposes the motion ...
        self.assertTrue(np.all(np.abs(tau) <= np.asarray(self.friction.coulomb) + 1e-15))  # ... bounded
        # Past a few v_s it is the full dry level; at rest none.
        self.assertAlmostEqual(tau[3], -self.friction.coulomb[3], places=6)
        self.assertEqual(tau[2], 0.0)
        np.testing.assert_array_equal(applied[~arm], 0.0)

    def test_friction_needs_a_finalized_plant_and_non_negative_levels(self):
        with self.assertRaisesRegex(ValueError, "finalize"):
            AddPandaPickupPlant(DiagramBuilder(), joint_friction=self.friction, finalize=False)
        with self.assertRaisesRegex(ValueError, "coulomb"):
            JointFriction(coulomb=(-0.1,) * 7)
        with self.assertRaisesRegex(ValueError, "coulomb_speed"):
            JointFriction(coulomb_speed=0.0)


class OneBottleWithModelErrorTest(unittest.TestCase):
    """The blue bottle of seed 0 with the controller's model 10 % off and friction in the arm."""

    @classmethod
    def setUpClass(cls):
        start = robot_start_pose()
        skill = learn_pickup_skill("synthetic", seed=0, start_pose=start, progress=lambda m: None)
        targets = plan_targets(skill.generalize().goal_pose, seed=0)
        cls.outcome = run_pickups(
            skill, targets, options=PickupOptions(model_error=F, model_error_seed=0), progress=lambda m: None, only=[0]
        )
        (cls.result,) = cls.outcome.targets
        alone = PickupOptions(model_error=F, model_error_seed=0, disturbance_observer=False)
        (cls.without_observer,) = run_pickups(skill, targets, options=alone, progress=lambda m: None, only=[0]).targets

    def test_the_bottle_is_lifted(self):
        r = self.result
        self.assertIsNone(self.outcome.run["error"])
        self.assertTrue(r.completed and r.in_hand, r)
        self.assertGreaterEqual(r.lift_height_m, SUCCESS_HEIGHT)

    def test_the_report_names_the_factors(self):
        facts = self.outcome.run["model_error"]
        self.assertEqual(facts["fraction"], F)
        expected = ModelError(F, 0).inertia_factors
        self.assertEqual({k: (v["mass_factor"], v["inertia_factor"]) for k, v in facts["links"].items()}, expected)
        self.assertEqual(facts["plant_joint_friction"]["coulomb_N_m"], list(PANDA_JOINT_FRICTION.coulomb))

    def test_the_mismatch_shows_in_the_tracking_without_the_observer(self):
        # The exact model tracks the reach within a millimetre; the mismatched one alone visibly worse (the
        # learned 200 N/m mid-reach against a few N the model lacks) but bounded.
        alone = self.without_observer
        self.assertGreater(alone.tracking_rms_position_m, 3e-3)
        self.assertLess(alone.tracking_max_position_m, 0.05)
        self.assertTrue(alone.lifted, alone)

    def test_the_disturbance_observer_brings_the_reach_within_the_bar(self):
        # Issue 16's bar for a model 10 % off: reach tracking RMS <= 10 mm; and well under the controller alone.
        self.assertLessEqual(self.result.tracking_rms_position_m, 0.010)
        self.assertLess(self.result.tracking_rms_position_m, 0.5 * self.without_observer.tracking_rms_position_m)
        facts = self.outcome.run["disturbance_observer"]
        self.assertEqual(facts["period_s"], PickupOptions().time_step)


if __name__ == "__main__":
    unittest.main()
