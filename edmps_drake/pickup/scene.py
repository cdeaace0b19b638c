"""The pick-up scene: a table, one blue and three yellow bottles, the Panda.

World frame: z up, the table top is the z = 0 plane, the floor the z = -0.75 m plane, the Panda base
(``panda_link0``) is welded at the origin, +x points away from the robot
over the table (which spans x in [-0.3, 0.9] m, y in [-0.7, 0.7] m).

Bottle model frames are at the centre of the bottle's bottom face, z along
the bottle axis; a bottle standing on the table at (x, y) has the pose
``RigidTransform(RotationMatrix.MakeZRotation(yaw), [x, y, 0])``.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Optional, Sequence, Union

import numpy as np

from pydrake.geometry import CollisionFilterDeclaration, SceneGraph
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    MultibodyPlant,
    MultibodyPlantConfig,
)
from pydrake.multibody.tree import ModelInstanceIndex, RigidBody
from pydrake.systems.framework import DiagramBuilder

from edmps_drake.systems.robot.friction import AddJointCoulombFriction, JointFriction, set_arm_joint_damping
from edmps_drake.systems.robot.panda import ARM_JOINT_NAMES, AddPanda, PandaModel

#: Bottle body radius and height, cap radius and height, mass (m, kg);
#: mirrors models/bottle_*.sdf.
BOTTLE_RADIUS = 0.033
BOTTLE_BODY_HEIGHT = 0.165
BOTTLE_CAP_RADIUS = 0.015
BOTTLE_CAP_HEIGHT = 0.035
BOTTLE_HEIGHT = BOTTLE_BODY_HEIGHT + BOTTLE_CAP_HEIGHT
BOTTLE_MASS = 0.4
#: Default bottle positions (x, y) [m] of the blue and the three yellow
#: bottles; same as models/pickup_scene.dmd.yaml.
DEFAULT_BOTTLE_XY = ((0.55, 0.0), (0.5, 0.2), (0.6, -0.2), (0.7, 0.1))
#: Model instance names of the bottles in models/pickup_scene.dmd.yaml, in the
#: order of ``PickupScene.bottles`` (blue first). The yellow ones count from 1
#: like the pick-up targets (``yellow_1`` is ``bottle_yellow_1`` in Meshcat).
BOTTLE_NAMES = ("bottle_blue", "bottle_yellow_1", "bottle_yellow_2", "bottle_yellow_3")
#: Centre (x, y) of the table top in world and its size along x and y [m];
#: mirrors the weld in models/pickup_scene.dmd.yaml and models/table.sdf.
TABLE_TOP_CENTER_XY = (0.3, 0.0)
TABLE_TOP_SIZE_XY = (1.2, 1.4)
#: Height (z, m) of the floor's top surface in world: 0.75 m below the table top; mirrors the
#: weld in models/pickup_scene.dmd.yaml. A dropped bottle comes to rest there.
FLOOR_HEIGHT = -0.75
#: Name of the package that holds models/ (see models/package.xml).
MODELS_PACKAGE = "edmps_drake_models"

#: A bottle placement: (x, y), (x, y, yaw) or a full pose in world.
BottlePlacement = Union[Sequence[float], RigidTransform]


def models_dir() -> Path:
    """Returns the repository's ``models/`` directory (table, bottles, dmd)."""
    return Path(__file__).resolve().parents[2] / "models"


def register_models_package(parser: Parser) -> None:
    """Makes ``package://edmps_drake_models/...`` resolvable by ``parser``."""
    if not parser.package_map().Contains(MODELS_PACKAGE):
        parser.package_map().AddPackageXml(str(models_dir() / "package.xml"))


@dataclasses.dataclass(frozen=True)
class Bottle:
    """A bottle in the plant: ``color`` is "blue" or "yellow"."""

    name: str
    color: str
    model: ModelInstanceIndex
    body: RigidBody


@dataclasses.dataclass(frozen=True)
class PickupScene:
    """Handles returned by :func:`AddPickupScene`; ``bottles[0]`` is blue; ``floor_body`` is the
    world-welded floor (None for a scene without one)."""

    table: ModelInstanceIndex
    table_body: RigidBody
    bottles: tuple
    floor_body: Optional[RigidBody] = None

    @property
    def blue_bottle(self) -> Bottle:
        return self.bottles[0]

    @property
    def yellow_bottles(self) -> tuple:
        return self.bottles[1:]


def bottle_pose(placement: BottlePlacement) -> RigidTransform:
    """Converts a placement ((x, y), (x, y, yaw) or pose) to X_WBottle."""
    if isinstance(placement, RigidTransform):
        return placement
    p = [float(c) for c in placement]
    if len(p) not in (2, 3):
        raise ValueError(f"bottle placement must be (x, y) or (x, y, yaw), got {placement}")
    yaw = p[2] if len(p) == 3 else 0.0
    return RigidTransform(RotationMatrix.MakeZRotation(yaw), [p[0], p[1], 0.0])


def AddTable(plant: MultibodyPlant, X_WTop: RigidTransform = RigidTransform([*TABLE_TOP_CENTER_XY, 0.0])):
    """Adds the table, welding the centre of its top surface at ``X_WTop``.

    Returns:
        (model instance, table body).
    """
    parser = Parser(plant)
    parser.SetAutoRenaming(True)
    (model,) = parser.AddModels(str(models_dir() / "table.sdf"))
    body = plant.GetBodyByName("table_top", model)
    plant.WeldFrames(plant.world_frame(), body.body_frame(), X_WTop)
    return model, body


def AddBottle(plant: MultibodyPlant, color: str, placement: BottlePlacement, name: Optional[str] = None) -> Bottle:
    """Adds a free bottle ("blue" or "yellow") standing at ``placement``."""
    if color not in ("blue", "yellow"):
        raise ValueError(f"color must be 'blue' or 'yellow', got {color!r}")
    parser = Parser(plant, name) if name else Parser(plant)
    parser.SetAutoRenaming(True)
    (model,) = parser.AddModels(str(models_dir() / f"bottle_{color}.sdf"))
    body = plant.GetBodyByName("bottle", model)
    plant.SetDefaultFloatingBaseBodyPose(body, bottle_pose(placement))
    return Bottle(plant.GetModelInstanceName(model), color, model, body)


def AddPickupScene(
    plant: MultibodyPlant,
    bottle_placements: Optional[Sequence[BottlePlacement]] = None,
) -> PickupScene:
    """Adds ``models/pickup_scene.dmd.yaml`` (table, floor + 4 bottles) to ``plant``.

    Args:
        plant: an un-finalized plant.
        bottle_placements: 4 placements (blue first, then the three yellow
            ones), each (x, y), (x, y, yaw) [m, rad] or a RigidTransform;
            ``None`` keeps the positions in the dmd file.

    Returns:
        A :class:`PickupScene`.
    """
    parser = Parser(plant)
    register_models_package(parser)
    parser.AddModels(str(models_dir() / "pickup_scene.dmd.yaml"))
    table = plant.GetModelInstanceByName("table")
    bottles = []
    for name in BOTTLE_NAMES:
        model = plant.GetModelInstanceByName(name)
        bottles.append(Bottle(name, name.split("_")[1], model, plant.GetBodyByName("bottle", model)))
    if bottle_placements is not None:
        if len(bottle_placements) != len(bottles):
            raise ValueError(f"need {len(bottles)} bottle placements, got {len(bottle_placements)}")
        for bottle, placement in zip(bottles, bottle_placements):
            plant.SetDefaultFloatingBaseBodyPose(bottle.body, bottle_pose(placement))
    return PickupScene(
        table,
        plant.GetBodyByName("table_top", table),
        tuple(bottles),
        plant.GetBodyByName("floor_top", plant.GetModelInstanceByName("floor")),
    )


def DefaultPlantConfig(time_step: float = 2e-3) -> MultibodyPlantConfig:
    """The plant configuration that grasps robustly and runs fast.

    2 ms is the default step: the pick-up runs at ~2x real time (CPU) there,
    and ~1x at 1 ms on a 2-core machine; grasps succeed at both.

    Discrete SAP with point contact: SAP is stable for stiff grasps and
    stacked contact at millisecond steps; point contact on primitive shapes
    is much cheaper than hydroelastic and, with the foot spheres on the
    bottles and the pads on the fingers, gives well-defined contacts.
    """
    return MultibodyPlantConfig(
        time_step=time_step,
        discrete_contact_approximation="sap",
        contact_model="point",
        penetration_allowance=5e-4,
    )


def FilterPandaTableCollisions(
    plant: MultibodyPlant, scene_graph: SceneGraph, panda: PandaModel, table_body: RigidBody
) -> None:
    """The base spheres of links 0 and 1 reach below the table top the robot
    is mounted on; filter them against the table."""
    links = [plant.GetBodyByName(f"panda_link{i}", panda.arm) for i in (0, 1)]
    declaration = CollisionFilterDeclaration().ExcludeBetween(
        plant.CollectRegisteredGeometries(links), plant.CollectRegisteredGeometries([table_body])
    )
    scene_graph.collision_filter_manager().Apply(declaration)


def AddPandaPickupPlant(
    builder: DiagramBuilder,
    *,
    time_step: float = 2e-3,
    bottle_placements: Optional[Sequence[BottlePlacement]] = None,
    drake_models_path: Optional[str | Path] = None,
    config: Optional[MultibodyPlantConfig] = None,
    finalize: bool = True,
    joint_friction: Optional[JointFriction] = None,
) -> tuple[MultibodyPlant, SceneGraph, PandaModel, PickupScene]:
    """Adds plant + scene graph with the Panda, the table and 4 bottles.

    Args:
        builder: the diagram builder.
        time_step: discrete plant period [s] (ignored if ``config`` given);
            1e-3 also works, at half the speed.
        bottle_placements: see :func:`AddPickupScene`.
        drake_models_path: see :func:`edmps_drake.systems.robot.panda.AddPanda`.
        config: a MultibodyPlantConfig; default :func:`DefaultPlantConfig`.
        finalize: call ``plant.Finalize()`` before returning.
        joint_friction: friction of the simulated arm's joints (its viscous part
            replaces the joints' damping, its dry part is applied to the plant's
            generalized force input); None keeps the Panda's nominal damping.
            Needs ``finalize``.

    Returns:
        (plant, scene_graph, panda, scene).
    """
    if joint_friction is not None and not finalize:
        raise ValueError("joint_friction needs finalize=True: its dry part is wired to the finalized plant")
    config = config or DefaultPlantConfig(time_step)
    plant, scene_graph = AddMultibodyPlant(config, builder)
    panda = AddPanda(plant, scene_graph, drake_models_path=drake_models_path)
    if joint_friction is not None:
        set_arm_joint_damping(plant, panda.arm, ARM_JOINT_NAMES, joint_friction)
    scene = AddPickupScene(plant, bottle_placements)
    FilterPandaTableCollisions(plant, scene_graph, panda, scene.table_body)
    if finalize:
        plant.Finalize()
    if joint_friction is not None:
        AddJointCoulombFriction(builder, plant, panda.arm, joint_friction)
    return plant, scene_graph, panda, scene


def bottle_top_grasp_pose(X_WBottle: RigidTransform, yaw: float = 0.0) -> RigidTransform:
    """A top grasp of the bottle's cap: the desired ``grasp_frame`` pose.

    The grasp frame's z points down (world -z), its y (the finger closing
    axis) is horizontal at ``yaw`` [rad] about world z measured from world
    -y.  The origin is 5 mm above the cap centre, which leaves the fingertips
    7.5 mm above the bottle's shoulder and the palm 11 mm above the cap top.
    """
    return bottle_grasp_pose(X_WBottle, yaw, 0.0)


#: A side grasp's origin: below the cap top by this much (the fingers grip the cap's upper part, the hand
#: body stays clear of the bottle's shoulder) and back from the cap axis toward the palm by SIDE_GRASP_BACK.
SIDE_GRASP_BELOW_TOP = 0.008
SIDE_GRASP_BACK = 0.006


def bottle_grasp_pose(X_WBottle: RigidTransform, yaw: float = 0.0, tilt: float = 0.0) -> RigidTransform:
    """The grasp of the bottle's cap with the hand tilted by ``tilt`` [rad] about its closing axis.

    ``tilt`` 0 is :func:`bottle_top_grasp_pose`. ``tilt`` π/2 is a side grasp: the grasp frame's z (the
    approach axis) horizontal, pointing along world (cos yaw, sin yaw, 0), its y (the closing axis)
    horizontal, the fingers gripping the cap's upper part from the side (origin :data:`SIDE_GRASP_BELOW_TOP`
    below the cap top, :data:`SIDE_GRASP_BACK` back from its axis). Other tilts move the origin from the top
    grasp's to the side grasp's in proportion.
    """
    share = float(np.sin(abs(tilt)))
    top = BOTTLE_BODY_HEIGHT + 0.5 * BOTTLE_CAP_HEIGHT + 0.005
    side = BOTTLE_HEIGHT - SIDE_GRASP_BELOW_TOP
    R = RotationMatrix.MakeZRotation(yaw) @ RotationMatrix.MakeXRotation(np.pi) @ RotationMatrix.MakeYRotation(tilt)
    p = (
        X_WBottle.translation()
        + X_WBottle.rotation().col(2) * ((1.0 - share) * top + share * side)
        - share * SIDE_GRASP_BACK * R.col(2)
    )
    return RigidTransform(R, p)
