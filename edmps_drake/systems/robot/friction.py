"""Joint friction of the simulated Panda (the plant's, never the controller's model): viscous damping in the
joints and a smooth Coulomb friction applied as a generalized force."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem

from edmps_drake._validation import as_float_array, check_positive


@dataclass(frozen=True)
class JointFriction:
    """Friction of the 7 arm joints, τ_f = -b v - τ_c tanh(v / v_s) (joint order, SI units).

    Attributes:
        viscous: b (7,) N·m·s/rad, set as the joints' damping: the discrete plant applies it implicitly,
            so any value is stable.
        coulomb: τ_c (7,) N·m, the level of the dry friction (reached above a few v_s).
        coulomb_speed: v_s rad/s, the width of the smooth sign. The dry part is an input to the plant,
            applied over a step explicitly: its slope τ_c / v_s times the step over the smallest modal
            inertia (the wrist's 0.0065 kg·m²) must stay well under 2, i.e. v_s no smaller than ~0.1 rad/s
            at 0.2 N·m and a 2 ms step.
    """

    viscous: tuple = (0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2)
    coulomb: tuple = (0.5, 0.5, 0.5, 0.5, 0.2, 0.2, 0.2)
    coulomb_speed: float = 0.1

    def __post_init__(self):
        for name in ("viscous", "coulomb"):
            value = as_float_array(name, getattr(self, name), (7,), ndim=1)
            if np.any(value < 0.0):
                raise ValueError(f"{name} friction must be >= 0 per joint (it opposes motion); got {value}")
            object.__setattr__(self, name, tuple(float(x) for x in value))
        object.__setattr__(self, "coulomb_speed", check_positive("coulomb_speed", self.coulomb_speed))

    def torque(self, v: np.ndarray) -> np.ndarray:
        """τ_f (7,) N·m at joint speeds v (7,) rad/s: both parts, opposing v."""
        return -np.asarray(self.viscous) * v - np.asarray(self.coulomb) * np.tanh(v / self.coulomb_speed)

    def as_dict(self) -> dict:
        return {
            "model": "tau = -b v - tau_c tanh(v / v_s) per arm joint",
            "viscous_N_m_s_per_rad": list(self.viscous),
            "coulomb_N_m": list(self.coulomb),
            "coulomb_speed_rad_per_s": self.coulomb_speed,
        }


#: Friction the simulated arm gets with a model error, of the order of a real Panda's (its identified joint
#: friction is mostly dry, a few tenths of a N·m per joint, smoothed over ~0.1-0.4 rad/s): 0.5 N·m on the big
#: joints, 0.2 N·m on the wrist, and twice the model's nominal 0.1 N·m·s/rad of viscous damping. The
#: controller's model knows only that nominal damping.
PANDA_JOINT_FRICTION = JointFriction()


class JointCoulombFriction(LeafSystem):
    """The dry part of :class:`JointFriction`, -τ_c tanh(v / v_s), as the plant's generalized force.

    .. pydrake_system::

        name: JointCoulombFriction
        input_ports:
        - arm_state
        output_ports:
        - generalized_force

    ``arm_state`` (14): [q; v] of the arm, from ``plant.get_state_output_port(arm)``.
    ``generalized_force`` (plant nv): zero but at the arm's velocities; connect to
    ``plant.get_applied_generalized_force_input_port()``.
    """

    def __init__(self, plant: MultibodyPlant, arm: ModelInstanceIndex, friction: JointFriction):
        LeafSystem.__init__(self)
        if plant.num_velocities(arm) != 7:
            raise ValueError("arm must be the Panda's 7-joint model instance")
        self._nv = plant.num_velocities()
        self._v_idx = np.array(
            sorted(
                plant.get_joint(j).velocity_start()
                for j in plant.GetJointIndices(arm)
                if plant.get_joint(j).num_velocities() == 1
            )
        )
        self._coulomb = np.asarray(friction.coulomb, float)
        self._speed = friction.coulomb_speed
        self._state = self.DeclareVectorInputPort("arm_state", 14)
        self.DeclareVectorOutputPort("generalized_force", self._nv, self._calc)

    def _calc(self, context, output: BasicVector) -> None:
        tau = np.zeros(self._nv)
        tau[self._v_idx] = -self._coulomb * np.tanh(self._state.Eval(context)[7:] / self._speed)
        output.SetFromVector(tau)


def set_arm_joint_damping(plant: MultibodyPlant, arm: ModelInstanceIndex, joint_names, friction: JointFriction):
    """Sets the viscous part of ``friction`` as the arm joints' damping (before Finalize)."""
    for name, b in zip(joint_names, friction.viscous):
        plant.GetJointByName(name, arm).set_default_damping(b)


def AddJointCoulombFriction(
    builder: DiagramBuilder, plant: MultibodyPlant, arm: ModelInstanceIndex, friction: JointFriction
) -> JointCoulombFriction:
    """Adds :class:`JointCoulombFriction` wired to the (finalized) plant's arm state and applied generalized
    force input (which it then owns)."""
    system = builder.AddNamedSystem("joint_coulomb_friction", JointCoulombFriction(plant, arm, friction))
    builder.Connect(plant.get_state_output_port(arm), system.GetInputPort("arm_state"))
    builder.Connect(system.GetOutputPort("generalized_force"), plant.get_applied_generalized_force_input_port())
    return system
