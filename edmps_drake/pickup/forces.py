"""Forces a pick-up run measures rather than states: contact normal forces from the plant's contact
results (grip, floor) and the task-space force of the controller's actual joint torques (the pull back
of a push)."""

from __future__ import annotations

from typing import Sequence

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import ContactResults, MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import BasicVector, LeafSystem


class ContactForceSensor(LeafSystem):
    """Normal contact force (N) between groups of bodies, from ``plant.get_contact_results_output_port()``.

    .. pydrake_system::

        name: ContactForceSensor
        input_ports:
        - contact_results
        output_ports:
        - normal_forces

    ``pairs[k] = (bodies_A, bodies_B)`` (BodyIndex sequences): ``normal_forces[k]`` is the sum over every
    point contact between a body of A and a body of B of |f · n̂|, the normal part of the contact force
    (N, ≥ 0); 0 when they do not touch. Point contact only (the scene's contact model); a hydroelastic
    contact is not counted.
    """

    def __init__(self, pairs: Sequence[tuple[Sequence, Sequence]]):
        LeafSystem.__init__(self)
        if not pairs:
            raise ValueError("pairs must name at least one (bodies_A, bodies_B) pair of body groups")
        # (body A, body B) as ints, either order -> the pairs it counts in: one dict look-up per contact.
        self._pairs: dict[tuple[int, int], list[int]] = {}
        for k, (side_a, side_b) in enumerate(pairs):
            for a in {int(b) for b in side_a}:
                for b in {int(b) for b in side_b}:
                    for key in ((a, b), (b, a)):
                        if k not in self._pairs.setdefault(key, []):
                            self._pairs[key].append(k)
        self._n = len(pairs)
        self._results = self.DeclareAbstractInputPort("contact_results", AbstractValue.Make(ContactResults()))
        self.DeclareVectorOutputPort(
            "normal_forces", self._n, self._calc, prerequisites_of_calc={self._results.ticket()}
        )

    def get_contact_results_input_port(self):
        return self._results

    def get_normal_forces_output_port(self):
        return self.GetOutputPort("normal_forces")

    def _calc(self, context, output: BasicVector) -> None:
        results = self._results.Eval(context)
        forces = np.zeros(self._n)
        pairs = self._pairs
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            counted = pairs.get((int(info.bodyA_index()), int(info.bodyB_index())))
            if counted:
                normal = abs(float(np.dot(info.contact_force(), info.point_pair().nhat_BA_W)))
                for k in counted:
                    forces[k] += normal
        output.SetFromVector(forces)


def task_space_forces(
    plant: MultibodyPlant, frame, arm_state: np.ndarray, arm_torque: np.ndarray, arm_model
) -> np.ndarray:
    """The force (N, world, (N, 3)) the arm's joint torques exert at ``frame`` beyond gravity.

    For each sample of ``arm_state`` ``(N, 14)`` (q, v of the 7 arm joints) and ``arm_torque`` ``(N, 7)``
    (the controller's actual output), the operational-space force F = Λ J M⁻¹ (τ + τ_g(q)) with
    Λ = (J M⁻¹ Jᵀ)⁻¹, J the spatial Jacobian of ``frame`` (6 x 7), M the arm's mass matrix and τ_g the
    generalized gravity force, from ``plant`` (a robot-only plant such as ``MakePandaControllerPlant``;
    its other joints stay where its default context puts them). The dynamically consistent inverse
    maps null-space (posture) torques to zero, so F is the wrench the controller applies at the hand:
    the spring-damper's pull back, plus its small feed-forward terms.
    """
    arm_state = np.atleast_2d(np.asarray(arm_state, float))
    arm_torque = np.atleast_2d(np.asarray(arm_torque, float))
    if arm_state.shape[1:] != (14,) or arm_torque.shape != (len(arm_state), 7):
        raise ValueError(
            f"arm_state must be (N, 14) and arm_torque (N, 7); got {arm_state.shape} and {arm_torque.shape}"
        )
    context = plant.CreateDefaultContext()
    arm_v = plant.GetVelocitiesFromArray(arm_model, np.arange(plant.num_velocities(), dtype=float)).astype(int)
    world = plant.world_frame()
    forces = np.zeros((len(arm_state), 3))
    for k, (x, tau) in enumerate(zip(arm_state, arm_torque)):
        plant.SetPositions(context, arm_model, x[:7])
        M = plant.CalcMassMatrix(context)[np.ix_(arm_v, arm_v)]
        tau_g = plant.CalcGravityGeneralizedForces(context)[arm_v]
        J = plant.CalcJacobianSpatialVelocity(context, JacobianWrtVariable.kV, frame, [0.0, 0.0, 0.0], world, world)[
            :, arm_v
        ]
        M_inv_J = np.linalg.solve(M, J.T)
        wrench = np.linalg.solve(J @ M_inv_J, M_inv_J.T @ (tau + tau_g))
        forces[k] = wrench[3:]
    return forces
