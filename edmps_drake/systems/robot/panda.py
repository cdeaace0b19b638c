"""Loads a Franka Panda arm + hand into a MultibodyPlant.

The default source is the ``panda_collision.urdf`` shipped by the
``example-robot-data`` PyPI package, which works offline.  That URDF has no
actuators, declares tags Drake ignores noisily (``safety_controller``), couples
the fingers with a ``mimic`` tag, and puts arm and hand into one model.  We
therefore rewrite it in memory into two URDFs, mirroring how Drake's own
``drake_models`` Panda is organised:

- model instance ``panda`` : ``panda_link0`` ... ``panda_link8``, 7 revolute
  joints ``panda_joint1`` ... ``panda_joint7``;
- model instance ``panda_hand`` : ``panda_hand`` and the two fingers, prismatic
  joints ``panda_finger_joint1`` (left, +y of the hand) and
  ``panda_finger_joint2`` (right, -y of the hand), each 0 ... 0.04 m.

so that ``plant.get_state_output_port(arm)`` is exactly the 14-vector
[q(7); v(7)] the impedance controller wants and the hand state is the
4-vector [q_left, q_right, v_left, v_right] the gripper controller wants.

Frames (all SI units):

- ``grasp_frame`` (in model ``panda_hand``): fixed to ``panda_hand`` at
  z = 0.1034 m (Franka's TCP, between the fingertip pads).  +z points out of
  the hand (approach direction), +y points from the right finger to the left
  finger (the closing axis), x = y × z.
"""

from __future__ import annotations

import dataclasses
import importlib.metadata
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Mapping, Optional

import numpy as np

from pydrake.geometry import (
    AddContactMaterial,
    CollisionFilterDeclaration,
    ProximityProperties,
    SceneGraph,
    Sphere,
)
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import CoulombFriction, MultibodyPlant
from pydrake.multibody.tree import FixedOffsetFrame, ModelInstanceIndex

#: Names of the 7 arm joints, in the order of the arm's q and v.
ARM_JOINT_NAMES = tuple(f"panda_joint{i}" for i in range(1, 8))
#: Names of the two finger joints (left, right).
FINGER_JOINT_NAMES = ("panda_finger_joint1", "panda_finger_joint2")
#: Franka's rated joint torque limits [N·m], joints 1..7.
ARM_TORQUE_LIMITS = np.array([87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0])
#: Force limit of each finger actuator [N]. The real hand can hold 70 N
#: continuously; the gripper controller normally stays well below this.
FINGER_FORCE_LIMIT = 70.0
#: Viscous damping of each finger joint [N·s/m]: limits the free closing
#: speed to force / damping (0.2 m/s at 40 N), like the real hand's drive.
FINGER_JOINT_DAMPING = 200.0
#: Home ("ready") configuration [rad]: hand above the table pointing down.
HOME_Q = np.array([0.0, -np.pi / 4, 0.0, -3 * np.pi / 4, 0.0, np.pi / 2, np.pi / 4])
#: Offset of the grasp frame from ``panda_hand`` along its z axis [m].
GRASP_FRAME_OFFSET_Z = 0.1034
#: Maximum distance between the inner surfaces of the two fingers [m].
MAX_FINGER_GAP = 0.08
#: Name of the grasp frame.
GRASP_FRAME_NAME = "grasp_frame"

_HAND_LINKS = ("panda_hand", "panda_hand_tcp", "panda_leftfinger", "panda_rightfinger")
# X_L8H: the Franka hand is mounted on the flange rotated by -45° about z.
_X_L8H = RigidTransform(RollPitchYaw(0.0, 0.0, -np.pi / 4), [0.0, 0.0, 0.0])


@dataclasses.dataclass(frozen=True)
class PandaModel:
    """Handles to a Panda added by :func:`AddPanda`.

    Attributes:
        arm: model instance of the 7-dof arm (14 states, 7 actuators).
        hand: model instance of the hand (4 states, 2 actuators).
        grasp_frame: the grasp frame (see module docstring).
        arm_joint_names: names of the 7 arm joints in q order.
        finger_joint_names: names of the finger joints (left, right).
    """

    arm: ModelInstanceIndex
    hand: ModelInstanceIndex
    grasp_frame: FixedOffsetFrame
    arm_joint_names: tuple = ARM_JOINT_NAMES
    finger_joint_names: tuple = FINGER_JOINT_NAMES


def example_robot_data_root() -> Path:
    """Returns the ``share/example-robot-data`` directory of the installed
    ``example-robot-data`` distribution (the ROS package root referred to as
    ``package://example-robot-data``)."""
    dist = importlib.metadata.distribution("example-robot-data")
    # cmeel wheels install data under <site-packages>/cmeel.prefix/.
    for file in dist.files or []:
        parts = Path(file).parts
        if parts[-1] == "package.xml" and "example-robot-data" in parts:
            return Path(dist.locate_file(file)).parent
    root = Path(dist.locate_file("cmeel.prefix/share/example-robot-data"))
    if not root.is_dir():
        raise FileNotFoundError("example-robot-data is installed but its share/ dir was not found")
    return root


def _split_example_robot_data_urdf(urdf_path: Path) -> tuple[str, str]:
    """Rewrites panda_collision.urdf into an arm URDF and a hand URDF."""
    tree = ET.parse(urdf_path)
    root = tree.getroot()
    for joint in root.findall("joint"):
        # Drake ignores these with a warning; the mimic is replaced by the
        # gripper controller's symmetric command (fingers may self-centre).
        for tag in ("safety_controller", "mimic"):
            for element in joint.findall(tag):
                joint.remove(element)
    arm = ET.Element("robot", {"name": "panda"})
    hand = ET.Element("robot", {"name": "panda_hand"})
    for element in root:
        if element.tag == "link":
            (hand if element.get("name") in _HAND_LINKS else arm).append(element)
        elif element.tag == "joint":
            parent = element.find("parent").get("link")
            child = element.find("child").get("link")
            if child in _HAND_LINKS and parent in _HAND_LINKS:
                hand.append(element)
            elif child not in _HAND_LINKS:
                arm.append(element)
            # The link8 -> hand joint becomes a weld created in code.
    return ET.tostring(arm, encoding="unicode"), ET.tostring(hand, encoding="unicode")


def _scale_inertials(urdf: str, factors: Mapping[str, tuple[float, float]], scaled: set) -> str:
    """``urdf`` with each listed link's mass and central rotational inertia multiplied by its
    (mass factor, inertia factor); adds the names it found to ``scaled``.

    URDF inertia is about the centre of mass (the ``<inertial>`` origin), which stays where it is: a positive
    multiple of a valid central inertia is valid, whatever the mass.
    """
    root = ET.fromstring(urdf)
    for link in root.findall("link"):
        name, inertial = link.get("name"), link.find("inertial")
        if name not in factors or inertial is None:
            continue
        mass_factor, inertia_factor = (float(f) for f in factors[name])
        if not (mass_factor > 0.0 and inertia_factor > 0.0 and np.isfinite([mass_factor, inertia_factor]).all()):
            raise ValueError(f"inertia_factors[{name!r}] must be two finite positive factors; got {factors[name]!r}")
        mass = inertial.find("mass")
        mass.set("value", repr(float(mass.get("value")) * mass_factor))
        inertia = inertial.find("inertia")
        for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"):
            if inertia.get(key) is not None:
                inertia.set(key, repr(float(inertia.get(key)) * inertia_factor))
        scaled.add(name)
    return ET.tostring(root, encoding="unicode")


def _add_finger_pads(plant: MultibodyPlant, hand: ModelInstanceIndex) -> None:
    """Adds two small contact spheres on each finger's inner face.

    The URDF's finger collision is a vertical cylinder; against a vertical
    bottle cap that is a line contact, for which point contact returns one
    arbitrary point and the grasp wobbles.  Two spheres per finger that
    protrude 1.5 mm past the cylinder give four well-defined contact points.
    """
    props = ProximityProperties()
    AddContactMaterial(friction=CoulombFriction(1.0, 1.0), properties=props)
    radius, protrusion = 0.008, 0.0015
    for finger, sign in (("panda_leftfinger", 1.0), ("panda_rightfinger", -1.0)):
        body = plant.GetBodyByName(finger, hand)
        # The finger's inner face lies on its frame's y = 0 plane; the left
        # finger's inside is towards -y of its frame, the right finger's +y.
        y = sign * (radius - protrusion)
        for k, z in enumerate((0.038, 0.052)):
            plant.RegisterCollisionGeometry(
                body, RigidTransform([0.0, y, z]), Sphere(radius), f"{finger}_pad{k}", props
            )


def _add_actuators(plant: MultibodyPlant, model: ModelInstanceIndex, names, limits) -> None:
    for name, limit in zip(names, limits):
        joint = plant.GetJointByName(name, model)
        # drake_models' URDFs already declare transmissions.
        if any(
            plant.get_joint_actuator(a).joint().index() == joint.index() for a in plant.GetJointActuatorIndices(model)
        ):
            continue
        plant.AddJointActuator(f"{name}_actuator", joint, float(limit))


def AddPanda(
    plant: MultibodyPlant,
    scene_graph: Optional[SceneGraph] = None,
    *,
    X_WBase: RigidTransform = RigidTransform(),
    drake_models_path: Optional[str | Path] = None,
    add_finger_pads: bool = True,
    inertia_factors: Optional[Mapping[str, tuple[float, float]]] = None,
) -> PandaModel:
    """Adds the Panda arm + hand to ``plant`` (before Finalize).

    The base ``panda_link0`` is welded to the world at ``X_WBase``.  Adds the
    7 arm joint actuators (torque limits :data:`ARM_TORQUE_LIMITS`, N·m) and
    two finger actuators (force limit :data:`FINGER_FORCE_LIMIT`, N), filters
    self-collisions, and adds the ``grasp_frame``.

    Args:
        plant: an un-finalized plant.
        scene_graph: the SceneGraph the plant is registered with (required
            if it is; pydrake offers no accessor to it from the plant, and
            it is needed to apply the self-collision filter).
        X_WBase: pose of the robot base in world.
        drake_models_path: optional local checkout of Drake's ``drake_models``
            (the directory that contains ``franka_description/``).  When given,
            ``franka_description/urdf/panda_arm.urdf`` and ``hand.urdf`` are
            loaded from it instead of example-robot-data.  The default
            (``None``) works offline.
        add_finger_pads: add the small contact spheres on the finger faces
            (see ``_add_finger_pads``); recommended for grasping.
        inertia_factors: optional {link name: (mass factor, inertia factor)}
            applied to the URDFs' inertials before parsing (mass and the
            rotational inertia about the centre of mass; a controller's
            imperfect model, see :mod:`edmps_drake.systems.robot.model_error`).
            A name that is no link with an inertial of the Panda is refused.

    Returns:
        A :class:`PandaModel` with the model instances and the grasp frame.
    """
    parser = Parser(plant)
    parser.SetAutoRenaming(True)
    if drake_models_path is None:
        root = example_robot_data_root()
        parser.package_map().Add("example-robot-data", str(root))
        urdf = root / "robots" / "panda_description" / "urdf" / "panda_collision.urdf"
        urdfs = _split_example_robot_data_urdf(urdf)
    else:
        models = Path(drake_models_path)
        urdf_dir = models / "franka_description" / "urdf"
        missing = [name for name in ("panda_arm.urdf", "hand.urdf") if not (urdf_dir / name).is_file()]
        if missing:
            raise ValueError(
                f"drake_models_path={str(models)!r} is not a drake_models checkout: "
                f"{', '.join(missing)} missing under {urdf_dir}; point it to the folder that "
                "holds franka_description/, or leave it unset for the bundled Panda"
            )
        parser.package_map().Add("drake_models", str(models))
        urdfs = (
            None
            if inertia_factors is None
            else tuple((urdf_dir / name).read_text() for name in ("panda_arm.urdf", "hand.urdf"))
        )
    if urdfs is None:
        (arm,) = parser.AddModels(str(urdf_dir / "panda_arm.urdf"))
        (hand,) = parser.AddModels(str(urdf_dir / "hand.urdf"))
    else:
        if inertia_factors is not None:
            scaled: set = set()
            urdfs = tuple(_scale_inertials(text, inertia_factors, scaled) for text in urdfs)
            unknown = sorted(set(inertia_factors) - scaled)
            if unknown:
                raise ValueError(
                    f"inertia_factors: {unknown} are not links with an inertial of the Panda; "
                    "use link names such as 'panda_link3' or 'panda_hand'"
                )
        (arm,) = parser.AddModelsFromString(urdfs[0], "urdf")
        (hand,) = parser.AddModelsFromString(urdfs[1], "urdf")

    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("panda_link0", arm), X_WBase)
    plant.WeldFrames(plant.GetFrameByName("panda_link8", arm), plant.GetFrameByName("panda_hand", hand), _X_L8H)
    _add_actuators(plant, arm, ARM_JOINT_NAMES, ARM_TORQUE_LIMITS)
    _add_actuators(plant, hand, FINGER_JOINT_NAMES, [FINGER_FORCE_LIMIT] * 2)
    for name in ARM_JOINT_NAMES:
        joint = plant.GetJointByName(name, arm)
        # A little viscous joint friction (the URDF's 0.003 N·m·s/rad is
        # negligible next to a real Panda's).  The controller does not model
        # it, so keep it small.
        joint.set_default_damping(max(joint.default_damping(), 0.1))
        joint.set_default_angle(HOME_Q[ARM_JOINT_NAMES.index(name)])
    for name in FINGER_JOINT_NAMES:
        joint = plant.GetJointByName(name, hand)
        joint.set_default_translation(0.04)
        # Stands in for the hand's geared, non-backdrivable drive.  The
        # discrete solver treats joint damping implicitly; the same damping
        # as explicit controller feedback would be unstable for a 15 g
        # finger at a millisecond step (needs d·dt/m < 2, i.e. d < 30 N·s/m).
        joint.set_default_damping(FINGER_JOINT_DAMPING)
    if add_finger_pads and plant.geometry_source_is_registered():
        _add_finger_pads(plant, hand)

    hand_frame = plant.GetFrameByName("panda_hand", hand)
    grasp_frame = plant.AddFrame(
        FixedOffsetFrame(GRASP_FRAME_NAME, hand_frame, RigidTransform([0.0, 0.0, GRASP_FRAME_OFFSET_Z]), hand)
    )
    if plant.geometry_source_is_registered():
        if scene_graph is None:
            raise ValueError("AddPanda: pass the plant's scene_graph to filter self-collisions")
        _filter_self_collisions(plant, scene_graph, arm, hand)
    return PandaModel(arm=arm, hand=hand, grasp_frame=grasp_frame)


def _filter_self_collisions(plant: MultibodyPlant, scene_graph: SceneGraph, arm, hand) -> None:
    """Filters the Panda's self-collisions.

    Drake already filters bodies connected by a joint.  The primitive
    collision capsules are generous, so neighbours two links apart overlap in
    ordinary configurations too; we exclude every pair of links at most two
    joints apart, and the whole wrist group (links 5-7, hand, fingers), whose
    spheres overlap at the home pose.  Contacts that remain possible are
    the arm folding back onto its base/shoulder.
    """
    arm_bodies = [plant.GetBodyByName(f"panda_link{i}", arm) for i in range(8)]
    hand_bodies = [plant.GetBodyByName(n, hand) for n in ("panda_hand", "panda_leftfinger", "panda_rightfinger")]
    declaration = CollisionFilterDeclaration()
    for i in range(len(arm_bodies) - 2):
        declaration.ExcludeWithin(plant.CollectRegisteredGeometries(arm_bodies[i : i + 3]))
    declaration.ExcludeWithin(plant.CollectRegisteredGeometries(arm_bodies[5:] + hand_bodies))
    scene_graph.collision_filter_manager().Apply(declaration)


def MakePandaControllerPlant(
    drake_models_path: Optional[str | Path] = None,
    *,
    inertia_factors: Optional[Mapping[str, tuple[float, float]]] = None,
) -> tuple[MultibodyPlant, PandaModel]:
    """A finalized, robot-only, continuous plant for controllers' models.

    Same kinematics as the simulated Panda, no geometry, so dynamics queries
    cost only the robot's 9 dofs (not the bottles'). Same inertias, unless
    ``inertia_factors`` ({link: (mass factor, inertia factor)}, see
    :func:`AddPanda`) makes it an imperfect model; its joints keep the
    nominal viscous damping whatever friction the simulated arm is given.
    """
    plant = MultibodyPlant(0.0)
    panda = AddPanda(plant, drake_models_path=drake_models_path, add_finger_pads=False, inertia_factors=inertia_factors)
    plant.Finalize()
    return plant, panda
