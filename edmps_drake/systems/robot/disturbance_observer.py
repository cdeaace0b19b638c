"""A disturbance observer on the controller's model of the arm: what the model lacks (its gravity and inertia
errors, the joint friction it does not have, a payload), estimated from the joint motion and the torque
that drove it, and compensated while it is slow and small enough to be the model's error and not a push."""

from __future__ import annotations

import math
from typing import Optional

import numpy as np
from scipy.linalg import lapack
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import (
    Frame,
    JacobianWrtVariable,
    ModelInstanceIndex,
    MultibodyForces,
)
from pydrake.systems.framework import (
    BasicVector,
    DiagramBuilder,
    LeafSystem,
    ValueProducer,
)

from edmps_drake._validation import as_float_array, check_positive

#: L (1/s) of the first-order observer: the estimate follows the residual torque with a time constant of 1/L
#: = 20 ms. Faster than any of the arm's task-space modes under the learned stiffness (ω ≈ 8-60 rad/s), so a
#: push shows up in it within a few steps, long before the compensation (:data:`COMPENSATION_TIME`) follows.
OBSERVER_GAIN = 50.0
#: T_c (s): the compensation follows the observer's estimate with this time constant while the gate is open.
#: The model's error changes with the arm's configuration over a 1.3-2.5 s reach (gravity) and with the sign
#: of a joint's speed (dry friction, within ~0.1 rad/s): 50 ms follows both within a few mm of tracking, and
#: is 2.5 times slower than the observer, so a step of external force crosses the gate (:data:`GATE_FORCE`)
#: while the compensation has taken up only a small part of it (1.0 N of a 30 N push across a reach at
#: 2000 N/m, measured in the tests' setting).
COMPENSATION_TIME = 0.05
#: Gate (N, N·m): the compensation is frozen while the hand wrench that explains the observer's innovation
#: (estimate minus compensation) has a force above GATE_FORCE or a torque above GATE_TORQUE: a disturbance
#: that changes that much within T_c is not the model's error (which changes with the slowly moving
#: configuration) but a contact or a push, which the arm must stay compliant to. In the unperturbed pick-up
#: at F = 0.2 (seeds 0-6, the payload's 4 N and the grasps' contacts included) the innovation stays under
#: 3.5 N and 0.8 N·m, so the gate never closes there; the pushes the pick-up is tested with are 30 N and 300 N.
GATE_FORCE = 10.0
GATE_TORQUE = 2.0
#: Bound (7,) N·m of the compensation per joint, so a wrong estimate (e.g. one taken up under a slow push
#: below the gate) can never add more. The largest |c| in the unperturbed pick-up at F = 0.2 (seeds 0-6,
#: payload included) is 6.6 and 4.2 N·m on joints 2 and 4 (the pitch joints that carry the arm's weight) and
#: under 0.9 N·m on the others (joint 1 turns about the vertical: gravity never loads it): 12 N·m on joints 2
#: and 4, 3 N·m elsewhere, 1.8 times or more what was needed.
COMPENSATION_LIMIT = np.array([3.0, 12.0, 3.0, 12.0, 3.0, 3.0, 3.0])

# Discrete state layout: [q, v of the last update (7 + 7); estimate d (7); compensation c (7); started (1);
# the model's M (49, row-major), bias C v + B v - τ_g (7) and J (42, row-major) at that update's state, as
# read from the ``model_dynamics`` input (unused when it is unconnected)].
_Q, _V, _D, _C, _STARTED = slice(0, 7), slice(7, 14), slice(14, 21), slice(21, 28), 28
_DYNAMICS = slice(29, 29 + 98)
_M, _BIAS, _J = slice(29, 78), slice(78, 85), slice(85, 127)


class DisturbanceObserver(LeafSystem):
    """First-order disturbance observer on a model of the arm, and the gated compensation it gives.

    .. pydrake_system::

        name: DisturbanceObserver
        input_ports:
        - robot_state
        - arm_torque
        - hold (optional)
        - model_dynamics (optional)
        output_ports:
        - compensation_torque
        - disturbance_torque

    - ``robot_state`` (14): [q (7, rad); v (7, rad/s)] of the arm.
    - ``arm_torque`` (7, N·m): the joint torque the arm's last step was driven with: the plant's net
      actuation output (Drake's discrete plant samples it at its step, so at an update it holds the
      torque of the step just taken); on a real arm the measured joint torque. (The controller's own
      output read at the update does not pair with the last step's velocity change: with an exact
      model it left a residual of 0.3 N·m in a 20 cm reach, the net actuation one under 10⁻³ N·m.)
    - ``hold`` (1): > 0.5 freezes the compensation (e.g. while the fingers close on a bottle).
      Unconnected: not held.
    - ``model_dynamics`` (98): the model's [M (49); C v + B v − τ̂_g (7); J (42)] at ``robot_state``, as the
      controller computes them for its torque (its ``model_dynamics`` output, wired so by
      :func:`AddDisturbanceObserver`): the observer keeps them to the next update, where they are the
      step's start. Unconnected: the observer computes them itself on its own context of the model
      (the same figures, at the cost of the model's inverse dynamics and a Jacobian every update).
    - ``disturbance_torque`` (7, N·m): d, the estimate of every generalized force the model lacks.
    - ``compensation_torque`` (7, N·m): −c, to be added to the commanded torque (the controller's
      ``compensation_torque`` input).

    *Observer.* With the model's M̂, Ĉ, τ̂_g and nominal joint damping B̂, the arm obeys
    M̂ v̇ + Ĉ v + B̂ v − τ̂_g = τ + d: d holds the model's errors, the plant's friction, the payload and
    any contact or push. At every ``period`` h the residual r = ID(q⁻, v⁻, (v − v⁻)/h) − τ (the model's
    inverse dynamics, its gravity and joint damping included, of the last step's velocity change at the
    state the step started from, as the discrete plant takes it, minus the torque that drove the step)
    is filtered, d ← d + L h (r − d): the discrete form of De Luca's first-order
    generalized-momentum observer, ḋ = L (d_true − d), written on the velocity difference (which the
    discrete plant gives exactly) instead of on the momentum, so Ṁ and Cᵀ are not needed.

    *Compensation, gated.* Cancelling all of d would cancel a push too: the arm would become stiff to
    anything that holds it. So only what can be the model's error is compensated: c follows d with the
    time constant ``compensation_time`` (slower than the observer), bounded per joint by
    ``compensation_limit``, and is frozen while the innovation d − c, seen as a wrench at the hand
    (the least-squares w with Jᵀ w = d − c), exceeds ``gate_force`` / ``gate_torque``: a force that
    changes that fast is a contact or a push. A push therefore meets the compliant controller with
    the model's error compensated as it was just before. A contact that stays above the gate keeps the
    compensation frozen (no leak: what it holds is the model's error at the contact's onset, still
    the best estimate of it) until the contact ends and the innovation falls back under the gate. A
    force that builds up more slowly than T_c and stays under the gate cannot be told from a model
    error; it is compensated up to the bound, which is why the bound is sized from the model's errors
    and no larger.

    The compensation is not gated on the phase: the model's error itself slows the phase (phase stopping
    on the tracking error), so freezing it there would stop compensating where it matters. It is not
    reset per movement either: the model's error is a function of the arm's state, not of the movement,
    and a reset would be a step of torque at the start of every motion.

    State (discrete, in the Context, updated every ``period``): the last update's q and v (and the model's
    dynamics there, when ``model_dynamics`` is connected), d and c. The model's own context (used when
    ``model_dynamics`` is unconnected) is a cache entry of this system's Context.
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        arm: ModelInstanceIndex,
        frame: Frame,
        *,
        period: float,
        observer_gain: float = OBSERVER_GAIN,
        compensation_time: float = COMPENSATION_TIME,
        gate_force: float = GATE_FORCE,
        gate_torque: float = GATE_TORQUE,
        compensation_limit=COMPENSATION_LIMIT,
        finger_positions: Optional[dict] = None,
    ):
        """Args:
        plant: the controller's model of the arm (e.g. ``controller.model_plant``), finalized.
        arm: its 7-joint arm model instance.
        frame: the frame the gate's wrench is taken at (the controlled frame).
        period: update period h (s), the plant's step (the residual uses the step's velocity change).
        observer_gain: L (1/s), L h ≤ 1.
        compensation_time: T_c (s), ≥ h.
        gate_force, gate_torque: the gate (N, N·m).
        compensation_limit: |c| per joint (7,) N·m.
        finger_positions: {model instance: q} of the model's other joints (as the controller's).
        """
        LeafSystem.__init__(self)
        if plant.num_positions(arm) != 7 or plant.num_velocities(arm) != 7:
            raise ValueError("arm must be the 7-joint arm model instance of plant")
        self._h = check_positive("period", period)
        self._L = check_positive("observer_gain", observer_gain)
        self._T = check_positive("compensation_time", compensation_time)
        if self._L * self._h > 1.0 or self._T < self._h:
            raise ValueError(
                f"observer_gain * period must be <= 1 and compensation_time >= period (a filter "
                f"step must not overshoot); got L = {observer_gain}, T_c = {compensation_time}, "
                f"h = {period}"
            )
        self._gate = (check_positive("gate_force", gate_force), check_positive("gate_torque", gate_torque))
        self._limit = as_float_array("compensation_limit", compensation_limit, (7,), ndim=1).copy()
        if np.any(self._limit < 0.0):
            raise ValueError(f"compensation_limit must be >= 0 per joint (N·m); got {self._limit}")
        self._lower = -self._limit
        self._plant, self._arm, self._frame = plant, arm, frame
        self._finger_positions = {m: np.asarray(q, float) for m, q in (finger_positions or {}).items()}
        joints = [plant.get_joint(j) for j in plant.GetJointIndices(arm) if plant.get_joint(j).num_velocities() == 1]
        self._v_idx = np.array(sorted(j.velocity_start() for j in joints))
        self._state_port = self.DeclareVectorInputPort("robot_state", 14)
        self._torque_port = self.DeclareVectorInputPort("arm_torque", 7)
        self._hold_port = self.DeclareVectorInputPort("hold", 1)
        self._dynamics_port = self.DeclareVectorInputPort("model_dynamics", 98)
        self._x = self.DeclareDiscreteState(np.zeros(29 + 98))
        self.DeclarePeriodicDiscreteUpdateEvent(self._h, 0.0, self._update)
        # The model's context (and a forces buffer) per Context of this system, set to the state at each update.
        self._model = self.DeclareCacheEntry(
            "model context",
            ValueProducer(allocate=self._allocate, calc=lambda context, value: None),
            {self.nothing_ticket()},
        )
        state = {self.xd_ticket()}
        self.DeclareVectorOutputPort("compensation_torque", 7, self._calc_compensation, prerequisites_of_calc=state)
        self.DeclareVectorOutputPort("disturbance_torque", 7, self._calc_disturbance, prerequisites_of_calc=state)

    def _allocate(self) -> AbstractValue:
        pc = self._plant.CreateDefaultContext()
        for model, q in self._finger_positions.items():
            self._plant.SetPositions(pc, model, q)
        return AbstractValue.Make((pc, MultibodyForces(self._plant)))

    def as_dict(self) -> dict:
        """Its parameters, for a run's report (SI units)."""
        return {
            "observer_gain_per_s": self._L,
            "compensation_time_s": self._T,
            "gate_force_N": self._gate[0],
            "gate_torque_N_m": self._gate[1],
            "compensation_limit_N_m": self._limit.tolist(),
            "period_s": self._h,
        }

    def get_compensation_output_port(self):
        return self.GetOutputPort("compensation_torque")

    def compensation(self, context) -> np.ndarray:
        """c (7,) N·m: the compensated part of the estimate (the output is −c)."""
        return context.get_discrete_state(self._x).get_value()[_C].copy()

    def disturbance(self, context) -> np.ndarray:
        """d (7,) N·m: the observer's estimate."""
        return context.get_discrete_state(self._x).get_value()[_D].copy()

    def _calc_compensation(self, context, output: BasicVector) -> None:
        output.SetFromVector(-context.get_discrete_state(self._x).get_value()[_C])

    def _calc_disturbance(self, context, output: BasicVector) -> None:
        output.SetFromVector(context.get_discrete_state(self._x).get_value()[_D])

    def _residual_from_dynamics(
        self, before: np.ndarray, v: np.ndarray, tau: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`_residual` from the model's dynamics kept in ``before`` (read from ``model_dynamics`` at the
        step's start): ID = M̂ v̇ + (Ĉ v + B̂ v − τ̂_g), the same inverse dynamics without recomputing it."""
        vdot = (v - before[_V]) / self._h
        return before[_M].reshape(7, 7) @ vdot + before[_BIAS] - tau, before[_J].reshape(6, 7)

    def _residual(self, context, before: np.ndarray, v: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(r (7,) N·m, J (6, 7)): the residual of the step from the state ``before`` (this system's state
        vector) to the joint speeds ``v`` driven by ``tau``, and the frame's Jacobian at the step's start."""
        plant = self._plant
        pc, forces = self._model.Eval(context)
        v_before = before[_V]
        plant.SetPositions(pc, self._arm, before[_Q])
        plant.SetVelocities(pc, self._arm, v_before)
        vdot = np.zeros(plant.num_velocities())
        vdot[self._v_idx] = (v - v_before) / self._h
        # Gravity and the joints' damping (the model's force elements) as applied forces:
        # ID = M̂ v̇ + Ĉ v + B̂ v − τ̂_g.
        plant.CalcForceElementsContribution(pc, forces)
        tau_id = plant.CalcInverseDynamics(pc, vdot, forces)[self._v_idx]
        J = plant.CalcJacobianSpatialVelocity(
            pc, JacobianWrtVariable.kV, self._frame, np.zeros(3), plant.world_frame(), plant.world_frame()
        )[:, self._v_idx]
        return tau_id - tau, J

    def _gate_open(self, J: np.ndarray, innovation: np.ndarray) -> bool:
        """Whether the innovation (7,) N·m is small enough, as a hand wrench, to be the model's error."""
        # Least squares by QR (LAPACK's dgels, what lstsq's SVD gives for a J of full rank, at a fraction of
        # numpy's per-call cost); lstsq for a rank-deficient J (an exact singularity).
        _, solution, info = lapack.dgels(J.T, innovation)
        wrench = solution[:6] if info == 0 else np.linalg.lstsq(J.T, innovation, rcond=None)[0]
        # √(w·w): what np.linalg.norm computes for a vector, without its per-call overhead.
        force, torque = wrench[3:], wrench[:3]
        return math.sqrt(force @ force) <= self._gate[0] and math.sqrt(torque @ torque) <= self._gate[1]

    def _update(self, context, discrete_state) -> None:
        x = context.get_discrete_state(self._x).get_value()
        new = x.copy()
        arm_state = self._state_port.Eval(context)
        q, v = arm_state[:7], arm_state[7:]
        new[_Q], new[_V], new[_STARTED] = q, v, 1.0
        shared = self._dynamics_port.HasValue(context)
        if shared:
            new[_DYNAMICS] = self._dynamics_port.Eval(context)
        if x[_STARTED] > 0.5:
            tau = self._torque_port.Eval(context)
            residual, J = self._residual_from_dynamics(x, v, tau) if shared else self._residual(context, x, v, tau)
            d = x[_D] + self._L * self._h * (residual - x[_D])
            c = x[_C]
            held = self._hold_port.HasValue(context) and float(self._hold_port.Eval(context)[0]) > 0.5
            if not held and np.all(np.isfinite(d)) and self._gate_open(J, d - c):
                c = np.minimum(np.maximum(c + (self._h / self._T) * (d - c), self._lower), self._limit)
            new[_D], new[_C] = d, c
        discrete_state.get_mutable_vector(self._x).SetFromVector(new)


def AddDisturbanceObserver(
    builder: DiagramBuilder, plant: MultibodyPlant, arm: ModelInstanceIndex, controller, **kwargs
) -> DisturbanceObserver:
    """Adds a :class:`DisturbanceObserver` on ``controller``'s model, wired to the arm's state and net
    actuation in ``plant`` (discrete, sampled output ports: Drake's default) and the controller's
    ``compensation_torque`` input, and reading the controller's ``model_dynamics`` (the model's M, bias and J
    it computes anyway) instead of recomputing them. ``kwargs`` go to the observer
    (``period`` is required: the plant's step)."""
    model = controller.model_plant
    observer = builder.AddNamedSystem(
        "disturbance_observer",
        DisturbanceObserver(
            model,
            controller.model_arm,
            controller.controlled_frame,
            finger_positions=controller.model_finger_positions,
            **kwargs,
        ),
    )
    builder.Connect(plant.get_state_output_port(arm), observer.GetInputPort("robot_state"))
    builder.Connect(plant.get_net_actuation_output_port(arm), observer.GetInputPort("arm_torque"))
    builder.Connect(observer.get_compensation_output_port(), controller.GetInputPort("compensation_torque"))
    builder.Connect(controller.GetOutputPort("model_dynamics"), observer.GetInputPort("model_dynamics"))
    return observer
