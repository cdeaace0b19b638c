"""The scene models parse, have the documented content, and are stable."""

import unittest

import numpy as np

from pydrake.geometry import Box, Cylinder, Role
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from edmps_drake.pickup.scene import (
    BOTTLE_BODY_HEIGHT,
    BOTTLE_CAP_RADIUS,
    BOTTLE_MASS,
    BOTTLE_RADIUS,
    TABLE_TOP_CENTER_XY,
    TABLE_TOP_SIZE_XY,
    AddPandaPickupPlant,
    AddPickupScene,
    DefaultPlantConfig,
    models_dir,
)


class TestModels(unittest.TestCase):
    def test_each_model_parses(self):
        for name in ("table.sdf", "bottle_blue.sdf", "bottle_yellow.sdf"):
            plant = MultibodyPlant(0.0)
            models = Parser(plant).AddModels(str(models_dir() / name))
            self.assertEqual(len(models), 1, name)
            plant.Finalize()
            self.assertGreater(plant.num_bodies(), 1, name)

    def test_bottle_inertia(self):
        plant = MultibodyPlant(0.0)
        (model,) = Parser(plant).AddModels(str(models_dir() / "bottle_blue.sdf"))
        body = plant.GetBodyByName("bottle", model)
        self.assertAlmostEqual(body.default_mass(), BOTTLE_MASS)
        self.assertTrue(0.3 <= body.default_mass() <= 0.5)


class TestPickupScene(unittest.TestCase):
    def setUp(self):
        builder = DiagramBuilder()
        self.plant, self.scene_graph, self.panda, self.scene = AddPandaPickupPlant(builder)
        self.diagram = builder.Build()
        self.context = self.diagram.CreateDefaultContext()
        self.plant_context = self.plant.GetMyContextFromRoot(self.context)

    def _geometries(self, body, role):
        """(shape, geometry id) of ``body``'s geometries with ``role``."""
        inspector = self.scene_graph.model_inspector()
        frame = self.plant.GetBodyFrameIdOrThrow(body.index())
        return [(inspector.GetShape(g), g) for g in inspector.GetGeometries(frame, role)]

    def test_four_bottles_with_colours(self):
        bottles = self.scene.bottles
        self.assertEqual(len(bottles), 4)
        self.assertEqual([b.color for b in bottles], ["blue", "yellow", "yellow", "yellow"])
        inspector = self.scene_graph.model_inspector()
        for bottle in bottles:
            colours = []
            for shape, g in self._geometries(bottle.body, Role.kIllustration):
                rgba = inspector.GetIllustrationProperties(g).GetProperty("phong", "diffuse")
                colours.append(rgba)
            self.assertEqual(len(colours), 2)  # body + cap
            for rgba in colours:
                r, g, b = rgba.r(), rgba.g(), rgba.b()
                if bottle.color == "blue":
                    self.assertTrue(b > 0.5 and b > 2 * r and b > 1.5 * g, (bottle.name, rgba))
                else:
                    self.assertTrue(r > 0.5 and g > 0.4 and b < 0.3, (bottle.name, rgba))

    def test_bottle_sizes(self):
        for bottle in self.scene.bottles:
            cylinders = sorted(
                (shape.radius(), shape.length())
                for shape, _ in self._geometries(bottle.body, Role.kProximity)
                if isinstance(shape, Cylinder)
            )
            self.assertEqual(len(cylinders), 2, bottle.name)  # cap, body
            (cap_r, _), (body_r, body_len) = cylinders
            self.assertAlmostEqual(cap_r, BOTTLE_CAP_RADIUS)
            self.assertAlmostEqual(body_r, BOTTLE_RADIUS)
            self.assertTrue(0.065 <= 2 * body_r <= 0.075)
            self.assertAlmostEqual(body_len, BOTTLE_BODY_HEIGHT, delta=0.003)

    def test_no_contacts_at_rest_except_bottles_on_table(self):
        query = self.plant.get_geometry_query_input_port().Eval(self.plant_context)
        inspector = query.inspector()
        table = self.plant.GetBodyFrameIdOrThrow(self.scene.table_body.index())
        for pair in query.ComputePointPairPenetration():
            frames = {inspector.GetFrameId(pair.id_A), inspector.GetFrameId(pair.id_B)}
            self.assertIn(table, frames)
            self.assertLess(pair.depth, 1e-4)
        # The robot actually has collision geometry and starts clear of it.
        self.assertGreater(len(self.plant.GetCollisionGeometriesForBody(self.plant.GetBodyByName("panda_hand"))), 0)

    def test_table_extent_matches_the_constants(self):
        # The placement checks of the pick-up use these constants: they must be the model's.
        X = self.plant.EvalBodyPoseInWorld(self.plant_context, self.scene.table_body)
        np.testing.assert_allclose(X.translation(), [*TABLE_TOP_CENTER_XY, 0.0], atol=1e-12)
        (box,) = [shape for shape, _ in self._geometries(self.scene.table_body, Role.kProximity)]
        self.assertIsInstance(box, Box)
        np.testing.assert_allclose([box.width(), box.depth()], TABLE_TOP_SIZE_XY)

    def test_placements_override_dmd(self):
        builder = DiagramBuilder()
        plant, _, _, scene = AddPandaPickupPlant(
            builder, bottle_placements=[(0.5, 0.1, 0.3), (0.6, -0.1), (0.7, 0.2), (0.8, -0.2)]
        )
        context = plant.CreateDefaultContext()
        X = plant.EvalBodyPoseInWorld(context, scene.blue_bottle.body)
        np.testing.assert_allclose(X.translation(), [0.5, 0.1, 0.0], atol=1e-12)
        self.assertAlmostEqual(X.rotation().ToRollPitchYaw().yaw_angle(), 0.3)


class TestBottlesStandStill(unittest.TestCase):
    def test_bottles_stable_on_table_for_one_second(self):
        builder = DiagramBuilder()
        plant, _ = AddMultibodyPlant(DefaultPlantConfig(), builder)
        scene = AddPickupScene(plant)
        plant.Finalize()
        diagram = builder.Build()
        simulator = Simulator(diagram)
        context = plant.GetMyContextFromRoot(simulator.get_mutable_context())
        X0 = [plant.EvalBodyPoseInWorld(context, b.body) for b in scene.bottles]
        simulator.AdvanceTo(1.0)
        for bottle, X_start in zip(scene.bottles, X0):
            X = plant.EvalBodyPoseInWorld(context, bottle.body)
            self.assertLess(np.linalg.norm(X.translation() - X_start.translation()), 1e-3)
            tilt = np.degrees(np.arccos(np.clip(X.rotation().col(2)[2], -1, 1)))
            self.assertLess(tilt, 0.5)
            V = plant.EvalBodySpatialVelocityInWorld(context, bottle.body)
            self.assertLess(np.linalg.norm(V.translational()), 1e-3)
            # Resting on the table: its bottom is at z = 0 (within contact
            # penetration) -- it neither sank through nor floated.
            self.assertLess(abs(X.translation()[2]), 1e-3)


if __name__ == "__main__":
    unittest.main()
