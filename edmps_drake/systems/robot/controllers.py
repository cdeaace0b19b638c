"""The Panda's controllers wired to a plant: the Cartesian impedance controller on the arm, the gripper on the hand."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Diagram, DiagramBuilder

from edmps_drake.systems.robot.gripper import MakePandaGripperLaw
from edmps_drake.systems.robot.impedance_controller import CartesianImpedanceController
from edmps_drake.systems.robot.model_error import ModelError
from edmps_drake.systems.robot.panda import MakePandaControllerPlant, PandaModel


def AddPandaControllers(
    builder: DiagramBuilder,
    plant: MultibodyPlant,
    panda: PandaModel,
    *,
    drake_models_path: Optional[str | Path] = None,
    controller_kwargs: Optional[dict] = None,
    gripper_kwargs: Optional[dict] = None,
    model_error: Optional[ModelError] = None,
) -> tuple[CartesianImpedanceController, Diagram]:
    """Adds the impedance controller and the gripper controller, wired to
    the plant's Panda state inputs and actuation outputs.

    Left for the caller to connect: the controller's ``desired_pose``,
    ``desired_spatial_velocity`` (required), ``desired_spatial_acceleration``,
    ``stiffness`` (optional) and the gripper's
    ``width_command`` (required).  The controller's dynamics model is a
    robot-only plant (:func:`MakePandaControllerPlant`) with the fingers at
    0.02 m each; it controls that model's ``grasp_frame``, which matches
    ``panda.grasp_frame`` in ``plant``. With ``model_error`` the model's link
    masses and inertias are off by its seeded factors (the plant's friction
    is the plant's business: see ``AddPandaPickupPlant(joint_friction=...)``).

    Returns:
        (controller, gripper).
    """
    control_plant, control_panda = MakePandaControllerPlant(
        drake_models_path, inertia_factors=None if model_error is None else model_error.inertia_factors
    )
    controller = builder.AddSystem(
        CartesianImpedanceController(
            control_plant,
            control_panda.arm,
            control_panda.grasp_frame,
            finger_positions={control_panda.hand: [0.02, 0.02]},
            **(controller_kwargs or {}),
        )
    )
    controller.set_name("cartesian_impedance_controller")
    # The gripper's law as C++ primitives (MakePandaGripperLaw): it runs at every plant step.
    gripper = builder.AddSystem(MakePandaGripperLaw(**(gripper_kwargs or {})))
    gripper.set_name("gripper_controller")
    builder.Connect(plant.get_state_output_port(panda.arm), controller.GetInputPort("robot_state"))
    builder.Connect(controller.GetOutputPort("arm_torque"), plant.get_actuation_input_port(panda.arm))
    builder.Connect(plant.get_state_output_port(panda.hand), gripper.GetInputPort("hand_state"))
    builder.Connect(gripper.GetOutputPort("finger_force"), plant.get_actuation_input_port(panda.hand))
    return controller, gripper
