"""Cartesian impedance control of the Panda's grasp frame, damped critically for the arm's task-space inertia."""

from __future__ import annotations

import math
from typing import Optional, Sequence

import numpy as np
from scipy.linalg import lapack

from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, JacobianWrtVariable, ModelInstanceIndex
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from edmps_drake._validation import as_float_array
from edmps_drake.math import quaternion as quat
from edmps_drake.systems.robot.panda import ARM_TORQUE_LIMITS, HOME_Q

#: Smallest eigenvalue (1/kg, 1/(kg·m²)) of the inverse task-space inertia J M⁻¹ Jᵀ the controller uses:
#: the Panda's is 0.086 at home and 0.082 or more over the whole unperturbed pick-up (seed 0); it goes
#: to 0 at a singularity (a stretched-out arm, where a hard push throws it), where Λ would be unbounded.
INVERSE_INERTIA_FLOOR = 0.01
#: Width (rad) of the buffer inside each joint's position limits where the controller pushes the joint
#: off its limit (the pick-up keeps every joint 0.66 rad or more from its limits unperturbed).
JOINT_LIMIT_MARGIN = 0.2
#: Default diagonal stiffness [rot x, y, z (N·m/rad); trans x, y, z (N/m)].
DEFAULT_STIFFNESS = np.array([60.0, 60.0, 60.0, 2000.0, 2000.0, 2000.0])
#: The settling integral's time constant in a mode of angular frequency ω is T = max(INTEGRAL_TIME,
#: INTEGRAL_MODE_RATIO / (ζ ω)): the mode's loop Λ ë + D ė + K e + (K / T) ∫e = 0 has the characteristic
#: polynomial s³ + 2ζω s² + ω² s + ω² / T, stable for ζ ω T > 1/2; at 3 (six times that) its slowest poles
#: decay at 0.26 ω with a damping ratio of 0.55. A fixed T would make the learned schedule's softest
#: modes unstable (10 N·m/rad about an axis, ω ≈ 3.4 rad/s: T must exceed 0.15 s).
INTEGRAL_MODE_RATIO = 3.0
#: ... and no shorter than this (s), in the stiff modes (2000 N/m, ω ≈ 60 rad/s). So an error left at rest
#: decays with a time constant of about 1 / (0.26 ω): 0.2-0.4 s for the translations at the end of a reach
#: (500-1000 N/m, ω ≈ 10-20 rad/s), ~1 s in the softest rotational mode, well within a stage's timeout.
INTEGRAL_TIME = 0.1
#: Anti-windup: the largest integral wrench per component [torque x, y, z (N·m); force x, y, z (N)]
#: (world axes). Sized from the errors at F = 0.1 (orientation 1.2-3.8° RMS during the reaches, at the end
#: of a reach's 10-20 N·m/rad: 0.2-1.3 N·m; a few mm at 500-1000 N/m: a few N), so a push while settling
#: meets the spring plus at most this, never an unbounded force.
INTEGRAL_LIMIT = np.array([1.0, 1.0, 1.0, 10.0, 10.0, 10.0])


def rotation_error(R_desired: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Orientation error as a rotation vector in world [rad], shape (3,).

    Returns θ·k, the rotation log of R_desired Rᵀ with 0 ≤ θ ≤ π (the short
    way round): rotating ``R`` by θ about world axis k gives ``R_desired``.
    Args are 3x3 rotation matrices (orientations of a frame in world).
    """
    E = R_desired @ R.T
    # sin θ·k from the skew part, cos θ from the trace; atan2 of the pair is
    # accurate for all θ except the (ambiguous) θ = π neighbourhood. Scalar arithmetic: a tick
    # needs one of these, and numpy's per-call cost on 3-vectors is most of it.
    (e00, e01, e02), (e10, e11, e12), (e20, e21, e22) = E.tolist()
    v0, v1, v2 = 0.5 * (e21 - e12), 0.5 * (e02 - e20), 0.5 * (e10 - e01)
    s = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    c = 0.5 * (e00 + e11 + e22 - 1.0)
    if s < 1e-9:
        if c > 0.0:
            return np.array([v0, v1, v2])  # θ ≈ 0: log ≈ the skew part itself
        # θ ≈ π: the axis from the symmetric part, E + I = 2 k kᵀ.
        S = E + np.eye(3)
        k = S[:, np.argmax(np.diag(S))]
        return np.pi * k / np.linalg.norm(k)
    scale = math.atan2(s, c) / s
    return np.array([scale * v0, scale * v1, scale * v2])


def as_gains(name: str, value, size: int) -> np.ndarray:
    """A finite, non-negative gain vector (a negative gain drives away from the target)."""
    v = as_float_array(name, value, (size,), ndim=1).copy()
    if np.any(v < 0.0):
        raise ValueError(f"{name} must be non-negative; got {v}")
    return v


def extrapolate_reference(X_d: RigidTransform, V_d: np.ndarray, A_d: np.ndarray, h: float):
    """(X, V) of a reference (pose X_d, twist V_d = [ω; v], acceleration A_d = [ω̇; a], world frame)
    taken h seconds on by its second-order Taylor expansion: p + v h + a h²/2, exp([ω h + ω̇ h²/2]×) R,
    V + A h."""
    if h == 0.0:
        return X_d, V_d
    R, p, V = _extrapolated(X_d.rotation().matrix(), X_d.translation(), V_d, A_d, h)
    return RigidTransform(RotationMatrix(R), p), V


def _extrapolated(R: np.ndarray, p: np.ndarray, V: np.ndarray, A: np.ndarray, h: float):
    """:func:`extrapolate_reference` on arrays: (R (3, 3), p (3,), V (6,)) h seconds on (h != 0)."""
    rotation = V[:3] * h + 0.5 * A[:3] * h * h
    angle = math.sqrt(float(rotation @ rotation))
    if angle > 0.0:
        # Rodrigues: exp([a k]×) = I + sin a [k]× + (1 - cos a) [k]×², k the unit axis.
        x, y, z = (rotation / angle).tolist()
        sa, ca = math.sin(angle), 1.0 - math.cos(angle)
        turn = np.array(
            [
                [1.0 - ca * (y * y + z * z), ca * x * y - sa * z, ca * x * z + sa * y],
                [ca * x * y + sa * z, 1.0 - ca * (x * x + z * z), ca * y * z - sa * x],
                [ca * x * z - sa * y, ca * y * z + sa * x, 1.0 - ca * (x * x + y * y)],
            ]
        )
        R = turn @ R
    return R, p + V[3:] * h + 0.5 * A[3:] * h * h, V + A * h


def saturate_torque(first: np.ndarray, second: np.ndarray, limits: np.ndarray) -> np.ndarray:
    """first + β·second (7,) [N·m] with the largest β in [0, 1] that keeps every joint within ±limits.

    ``first`` has priority: it is clipped (β = 0) when it alone is beyond a limit. β scales all
    of ``second`` (not joint by joint), so what it adds keeps its direction.
    """
    tau = first + second
    if (np.abs(tau) <= limits).all():
        return tau
    first = np.clip(first, -limits, limits)
    with np.errstate(divide="ignore", invalid="ignore"):
        room = np.where(second > 0.0, limits - first, -limits - first)
        ratio = np.where(second != 0.0, room / second, np.inf)
    beta = float(np.clip(ratio.min(), 0.0, 1.0))
    return np.clip(first + beta * second, -limits, limits)


def stiffness_matrix(stiffness: np.ndarray, R_WF: np.ndarray) -> np.ndarray:
    """The 6x6 task-space stiffness K of a diagonal ``stiffness`` (6,) [k_rot (N·m/rad); k_trans (N/m)].

    The rotational diagonal is about the axes of frame F (``R_WF`` (3, 3), e.g. the
    skill's reference orientation, in which the GMR covariance it comes from was
    expressed): K_rot = R_WF diag(k_rot) R_WFᵀ in world. The translational
    diagonal is along the world axes.
    """
    K = np.zeros((6, 6))
    K[:3, :3] = (R_WF * stiffness[:3]) @ R_WF.T
    K[3:, 3:] = np.diag(stiffness[3:])
    return K


def critical_damping(
    inertia: np.ndarray, stiffness: np.ndarray, ratio: float = 1.0, inverse_inertia: Optional[np.ndarray] = None
) -> np.ndarray:
    """Damping D (6, 6) that gives every mode of Λ ë + D ė + K e = 0 the damping ratio ``ratio``.

    Double diagonalization: the generalized eigenvectors Φ of K φ = ω² Λ φ
    (ΦᵀΛΦ = I) decouple the modes, and D = ΛΦ diag(2 ζ ω) ΦᵀΛ gives each the
    modal damping 2ζω. Unlike D = Λ^½K^½ + K^½Λ^½ this is exact when Λ and K do
    not commute (the Panda's Λ is far from diagonal in world axes).

    Computed from the Cholesky factor C of Λ⁻¹ = C Cᵀ (``inverse_inertia``,
    which the controller has anyway): Φ = C Ψ with Ψ the eigenvectors of the
    symmetric Cᵀ K C, and ΛΦ = C⁻ᵀ Ψ.
    """
    A = np.linalg.inv(inertia) if inverse_inertia is None else inverse_inertia
    C = np.linalg.cholesky(A)
    return _modal_damping(C, np.linalg.inv(C), stiffness, ratio)


def integral_gain(
    C: np.ndarray,
    C_inv: np.ndarray,
    stiffness: np.ndarray,
    ratio: float,
    time: float = INTEGRAL_TIME,
    mode_ratio: float = INTEGRAL_MODE_RATIO,
) -> np.ndarray:
    """K_I (6, 6): the settling integral's gain, K / T mode by mode (w' = K_I e).

    In the modes of :func:`critical_damping` (K = B diag(ω²) Bᵀ, D = B diag(2ζω) Bᵀ), each gets
    ω² / T with T = max(``time``, ``mode_ratio`` / (ζ ω)) (see :data:`INTEGRAL_MODE_RATIO`), so the
    modes stay decoupled and each is stable. C: Cholesky factor of Λ⁻¹ = C Cᵀ, C_inv its inverse.
    """
    return _integral_of_modes(*_stiffness_modes(C, C_inv, stiffness), ratio, time, mode_ratio)


def _stiffness_modes(C: np.ndarray, C_inv: np.ndarray, stiffness: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(B (6, 6), ω (6,) rad/s): K = B diag(ω²) Bᵀ and Λ⁻¹ = C Cᵀ decoupled (ΛΦ = B), from a factor
    C of Λ⁻¹ (any: B and ω do not depend on which) and its inverse; what the damping and the integral
    gain are both made of."""
    omega_sq, psi = _symmetric_eigen(C.T @ stiffness @ C)
    return C_inv.T @ psi, np.sqrt(np.maximum(omega_sq, 0.0))


def _symmetric_eigen(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(eigenvalues ascending, eigenvectors as columns) of the symmetric A from its lower triangle, as
    ``np.linalg.eigh``; LAPACK's dsyevd called directly (numpy's checks cost more than the 6x6 solve)."""
    w, U, info = lapack.dsyevd(A, compute_v=1, lower=1)
    if info != 0:
        return np.linalg.eigh(A)
    return w, U


def _damping_of_modes(B: np.ndarray, omega: np.ndarray, ratio: float) -> np.ndarray:
    return (B * (2.0 * ratio * omega)) @ B.T


def _integral_of_modes(B: np.ndarray, omega: np.ndarray, ratio: float, time: float, mode_ratio: float) -> np.ndarray:
    with np.errstate(divide="ignore"):
        T = np.maximum(time, mode_ratio / (ratio * omega))
    return (B * (omega**2 / T)) @ B.T


def _modal_damping(C: np.ndarray, C_inv: np.ndarray, stiffness: np.ndarray, ratio: float) -> np.ndarray:
    """:func:`critical_damping` from the Cholesky factor C of Λ⁻¹ = C Cᵀ and its inverse."""
    return _damping_of_modes(*_stiffness_modes(C, C_inv, stiffness), ratio)


class _ArmModel:
    """The controller's scratch model of the arm: a plant context and what it yields for one state.

    It is the value of a cache entry, so every Context of the controller owns
    its own plant context (two simulations of one diagram cannot interfere)
    and it is recomputed only when ``robot_state`` changes.
    """

    def __init__(self, plant_context):
        self.plant_context = plant_context
        self.R_WG = np.eye(3)
        self.p_WG = np.zeros(3)
        self.q = np.zeros(7)
        self.v = np.zeros(7)
        self.J = np.zeros((6, 7))
        self.Lambda = np.eye(6)
        self.Lambda_inv = np.eye(6)
        self.C = np.eye(6)
        self.C_inv = np.eye(6)
        self.J_bar = np.zeros((7, 6))
        self.Jdot_v = np.zeros(6)
        self.bias = np.zeros(7)
        self.gravity = np.zeros(7)
        self.velocity_bias = np.zeros(7)
        self.M_diag = np.ones(7)
        self.M = np.eye(7)


#: Layout of the ``model_dynamics`` output: [M (7x7, row-major); bias (7); J (6x7, row-major)].
MODEL_DYNAMICS_SIZE = 49 + 7 + 42


class CartesianImpedanceController(LeafSystem):
    """Torque-level Cartesian impedance controller for the Panda arm.

    .. pydrake_system::

        name: CartesianImpedanceController
        input_ports:
        - robot_state
        - desired_pose
        - desired_spatial_velocity
        - desired_spatial_acceleration (optional)
        - stiffness (optional)
        - reference_time (optional)
        - settle (optional)
        - compensation_torque (optional)
        output_ports:
        - arm_torque
        - reference_pose
        - model_dynamics

    Ports (all world-frame quantities, SI units):

    - ``robot_state`` (14): [q (7, rad); v (7, rad/s)] of the 7 arm joints,
      as given by ``plant.get_state_output_port(panda.arm)``.
    - ``desired_pose`` (AbstractValue[RigidTransform]): X_WG_desired, the
      desired pose of the controlled frame (the grasp frame) in world.
    - ``desired_spatial_velocity`` (6): V_WG_desired = [ω (rad/s); v (m/s)],
      angular first, of the controlled frame's origin, expressed in world.
    - ``desired_spatial_acceleration`` (6): [α (rad/s²); a (m/s²)], same
      convention. Optional: zero if unconnected.
    - ``stiffness`` (6): diagonal [k_r1, k_r2, k_r3 (N·m/rad); k_x, k_y, k_z
      (N/m)]; the rotational gains are about the axes of ``stiffness_frame``,
      the translational ones along world x, y, z. Optional: the constructor's
      value if unconnected.
    - ``reference_time`` (1): the time (s) the reference (pose, twist,
      acceleration) describes, for references that are updated more slowly
      than the controller runs (the EDMP systems at 50 Hz): the controller
      takes them to its own time t by their second-order Taylor expansion
      (:func:`extrapolate_reference`, h = t - reference_time). Unconnected:
      the reference is used as given.
    - ``settle`` (1): > 0.5 while the commanded motion is settling (its
      phase has run out and the hand is expected to come to rest on the
      reference): the settling integral runs; otherwise (moving, or
      unconnected) it is held at zero. See *Settling integral* below.
    - ``compensation_torque`` (7): joint torques [N·m] added to τ with the
      gravity compensation (e.g. a disturbance observer's estimate of what
      the model lacks, :mod:`~edmps_drake.systems.robot.disturbance_observer`).
      Unconnected: zero.
    - ``arm_torque`` (7): joint torques [N·m], saturated to ±torque_limits.
      Connect to ``plant.get_actuation_input_port(panda.arm)``.
    - ``reference_pose`` (AbstractValue[RigidTransform]): the desired pose
      the controller tracks at the context time (after the extrapolation).
    - ``model_dynamics`` (98): the model's dynamics at ``robot_state``, as the torque uses them:
      [M (7x7 mass matrix, kg·m², row-major); C(q, v) v + B v - τ_g(q) (7, N·m); J (6x7, row-major)],
      for a disturbance observer on this model (copied from the cache entry, not recomputed).

    Control law, with J the 6x7 world-frame spatial-velocity Jacobian of the
    controlled frame, M the arm mass matrix, Λ = (J M⁻¹ Jᵀ)⁻¹ the task-space
    inertia at the current q::

        e   = [log(R_d Rᵀ); p_d - p]             pose error
        ė   = V_d - J v                          twist error
        K   = blockdiag(R_F diag(k_rot) R_Fᵀ, diag(k_trans))
        D   = ΛΦ diag(2 ζ ω) ΦᵀΛ,  K Φ = Λ Φ diag(ω²), ΦᵀΛΦ = I
        F   = K e + D ė + Λ (A_d - J̇ v)           task wrench, [torque; force]
        τ   = Jᵀ F + N (K_n (q_n - q) - D_n v) + C(q, v) v - τ_g(q) + B v
        N   = I - Jᵀ J̄ᵀ,  J̄ = M⁻¹ Jᵀ Λ           dynamically consistent
        τ  += τ_limit(q, v)                       joint-limit buffer, on top

    τ_limit acts only on a joint within ``joint_limit_margin`` m_0 of a
    position limit (m its margin): a spring k (m_0 - m) away from the limit,
    k = τ_max / m_0 (the joint's full torque at the limit), and a damper
    2 √(k M_ii) on motion towards it. The Panda's elbow limit (-0.07 rad) is
    next to the stretched-out singularity, where the task-space law loses
    the direction back: a push that throws the arm there would leave it
    stuck (Λ is bounded there, see :data:`INVERSE_INERTIA_FLOOR`). The
    buffer bends it off the limit and brakes a joint before it hits one. It
    is not projected into the null space: keeping off the limits comes first.

    (B: the model's viscous joint damping, compensated like gravity; the
    simulated arm's friction may differ, see ``model_error``.)
    With the model exact, the closed loop is Λ ë + D ė + K e = 0: D, recomputed
    at every step from the current Λ(q), damps every mode with the ratio ζ
    (``damping_ratio``, 1 = critical) whatever the stiffness and the arm's pose.

    The model used (mass matrix, bias, gravity) is the controller's own copy
    of the Panda: pass a plant that contains the Panda as added by
    :func:`edmps_drake.systems.robot.panda.AddPanda` (it may be the simulation
    plant itself, or a robot-only plant; only the arm's and hand's joints are
    read, the fingers are held at ``finger_positions`` in the model). Its
    context lives in a cache entry of this system's Context, not on the system.
    The hand's payload (e.g. a grasped bottle) is not modelled: it causes a
    static sag of m g / k (2 mm for 0.4 kg at 2000 N/m).

    *Settling integral.* What the model lacks (a wrong gravity model, the
    arm's dry joint friction, the payload) leaves a static error e = F/K at
    rest. While ``settle`` is set, a task-space wrench w (6, world axes,
    [torque; force]) is added to F: at every ``integral_period``
    w ← clip(w + period · K_I e, ±``integral_limit``), K_I = K / T mode by
    mode (:func:`integral_gain`: T ≥ ``integral_time``, and slow enough for
    each mode to stay stable); clamping each component is the anti-windup,
    so a push while settling meets the spring plus a bounded w. w is reset to zero
    at every update without ``settle``, so each motion starts from none
    and a moving reference is never integrated. w is discrete state of the
    Context (:meth:`integral_wrench`).
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        arm: ModelInstanceIndex,
        frame: Frame,
        *,
        stiffness: Sequence[float] = DEFAULT_STIFFNESS,
        stiffness_frame: Optional[Sequence[float]] = None,
        damping_ratio: float = 1.0,
        nullspace_stiffness: float = 10.0,
        nullspace_damping: float = 2.0,
        nominal_q: Sequence[float] = HOME_Q,
        torque_limits: Sequence[float] = ARM_TORQUE_LIMITS,
        finger_positions: Optional[dict] = None,
        joint_limit_margin: float = JOINT_LIMIT_MARGIN,
        integral_time: float = INTEGRAL_TIME,
        integral_limit: Sequence[float] = INTEGRAL_LIMIT,
        integral_period: float = 2e-3,
    ):
        """Constructs the controller.

        Args:
            plant: a finalized plant containing the Panda (model only; every
                Context of the controller gets its own context of it).
            arm: the arm model instance (7 joints).
            frame: the controlled frame, usually ``panda.grasp_frame``.
            stiffness: default 6-vector K (see class docs for ordering).
            stiffness_frame: quaternion [w, x, y, z] of the frame F whose axes
                the rotational stiffness is about (e.g. a skill's reference
                orientation); None for the world axes.
            damping_ratio: ζ of every task-space mode, > 0 (1 = critical).
            nullspace_stiffness: K_n [N·m/rad] of the posture term.
            nullspace_damping: D_n [N·m·s/rad] of the posture term.
            nominal_q: posture q_n (7) [rad] the null space is pulled to.
            torque_limits: |τ_i| limits (7) [N·m].
            finger_positions: optional {model_instance: q} of other movable
                joints in ``plant`` (e.g. the fingers) to set in the model.
            joint_limit_margin: m_0 [rad] of the joint-limit buffer (0: none).
            integral_time: the shortest time constant T [s] of the settling integral (> 0).
            integral_limit: its clamp per component (6) [N·m ×3; N ×3] (0: no integral).
            integral_period: the period [s] it is updated at (the plant's step).
        """
        LeafSystem.__init__(self)
        if plant.num_positions(arm) != 7 or plant.num_velocities(arm) != 7:
            raise ValueError("the arm model instance must have 7 positions and velocities")
        self._plant = plant
        self._arm = arm
        self._frame = frame
        self._finger_positions = {model: np.asarray(q, float) for model, q in (finger_positions or {}).items()}
        self._world = plant.world_frame()
        # Column indices of the arm in the plant's full v vector. The
        # Jacobian / mass matrix are computed for all of v and sliced.
        joints = [plant.get_joint(j) for j in plant.GetJointIndices(arm)]
        v_idx = sorted(j.velocity_start() for j in joints if j.num_velocities() == 1)
        # A slice (the usual case: the arm's v is contiguous) avoids fancy
        # indexing copies of the mass matrix every step.
        if v_idx == list(range(v_idx[0], v_idx[0] + 7)):
            self._v_idx = slice(v_idx[0], v_idx[0] + 7)
        else:
            self._v_idx = np.array(v_idx)
        # Checked here: a wrong length would only fail (or broadcast) in the first torque
        # evaluation, and a negative limit makes np.clip output a constant torque.
        self._K_default = as_gains("stiffness", stiffness, 6)
        if stiffness_frame is None:
            self._R_WF = np.eye(3)
        else:
            q_F = as_float_array("stiffness_frame", stiffness_frame, (4,), ndim=1)
            if not np.linalg.norm(q_F) > 0.5:
                raise ValueError(f"stiffness_frame must be a unit quaternion [w, x, y, z]; got {q_F}")
            self._R_WF = quat.to_rotation_matrix(q_F / np.linalg.norm(q_F))
        self._zeta = float(as_gains("damping_ratio", [damping_ratio], 1)[0])
        if self._zeta <= 0.0:
            raise ValueError(f"damping_ratio must be positive (1 = critical); got {damping_ratio}")
        self._kn = float(as_gains("nullspace_stiffness", [nullspace_stiffness], 1)[0])
        self._dn = float(as_gains("nullspace_damping", [nullspace_damping], 1)[0])
        self._q_nominal = as_float_array("nominal_q", nominal_q, (7,), ndim=1).copy()
        self._tau_max = as_float_array("torque_limits", torque_limits, (7,), ndim=1).copy()
        if np.any(self._tau_max <= 0.0):
            raise ValueError(f"torque_limits must be positive |τ| bounds [N·m]; got {self._tau_max}")
        # The joints' viscous friction is part of the model: compensated like gravity, so the
        # task-space damping is the one the controller chose (it adds up to ζ ≈ 0.3 at the wrist).
        self._limit_margin = float(as_gains("joint_limit_margin", [joint_limit_margin], 1)[0])
        arm_joints = [plant.get_joint(j) for j in plant.GetJointIndices(arm) if plant.get_joint(j).num_positions() == 1]
        self._q_lower = np.array([j.position_lower_limits()[0] for j in arm_joints])
        self._q_upper = np.array([j.position_upper_limits()[0] for j in arm_joints])
        self._limit_gain = self._tau_max / self._limit_margin if self._limit_margin > 0.0 else np.zeros(7)
        self._joint_damping = np.array(
            [
                plant.get_joint(j).default_damping()
                for j in plant.GetJointIndices(arm)
                if plant.get_joint(j).num_velocities() == 1
            ]
        )
        self._integral_time = float(as_gains("integral_time", [integral_time], 1)[0])
        self._integral_period = float(as_gains("integral_period", [integral_period], 1)[0])
        if self._integral_time <= 0.0 or self._integral_period <= 0.0:
            raise ValueError(
                f"integral_time and integral_period must be positive (s); got {integral_time}, {integral_period}"
            )
        self._integral_limit = as_gains("integral_limit", integral_limit, 6)
        self._zero3 = np.zeros(3)
        self._zero6 = np.zeros(6)

        self._state_port = self.DeclareVectorInputPort("robot_state", 14)
        self._pose_port = self.DeclareAbstractInputPort("desired_pose", AbstractValue.Make(RigidTransform()))
        self._velocity_port = self.DeclareVectorInputPort("desired_spatial_velocity", 6)
        self._acceleration_port = self.DeclareVectorInputPort("desired_spatial_acceleration", 6)
        self._stiffness_port = self.DeclareVectorInputPort("stiffness", 6)
        self._reference_time_port = self.DeclareVectorInputPort("reference_time", 1)
        self._settle_port = self.DeclareVectorInputPort("settle", 1)
        self._compensation_port = self.DeclareVectorInputPort("compensation_torque", 7)
        self._integral = self.DeclareDiscreteState(np.zeros(6))
        self.DeclarePeriodicDiscreteUpdateEvent(self._integral_period, 0.0, self._update_integral)
        # What one tick needs, each computed once and shared by the torque, the reference_pose output
        # (telemetry) and the integral's update, each recomputed only when what it reads changes:
        # the arm model (one plant context set, one Jacobian, one mass matrix, one Λ) on robot_state;
        # the reference taken to the context time on the reference inputs and the time; K on the
        # stiffness input (it changes at the movement systems' rate, not every tick); K's modes
        # against Λ(q) and the damping; the pose error.
        self._model = self.DeclareCacheEntry(
            "arm model at robot_state",
            ValueProducer(allocate=self._allocate_model, calc=self._calc_model),
            {self._state_port.ticket()},
        )
        self._reference_entry = self.DeclareCacheEntry(
            "reference at the context time",
            ValueProducer(allocate=lambda: AbstractValue.Make(None), calc=self._calc_reference),
            {
                self._pose_port.ticket(),
                self._velocity_port.ticket(),
                self._acceleration_port.ticket(),
                self._reference_time_port.ticket(),
                self.time_ticket(),
            },
        )
        self._stiffness_entry = self.DeclareCacheEntry(
            "task-space stiffness K",
            ValueProducer(allocate=lambda: AbstractValue.Make(None), calc=self._calc_stiffness),
            {self._stiffness_port.ticket()},
        )
        # K and its modes against Λ(q): read by the torque (damping) and, while settling, by the integral's
        # update (its gain) — one eigendecomposition per step for both.
        self._modes = self.DeclareCacheEntry(
            "stiffness and its task-space modes",
            ValueProducer(allocate=lambda: AbstractValue.Make(None), calc=self._calc_modes),
            {self._model.ticket(), self._stiffness_entry.ticket()},
        )
        self._error = self.DeclareCacheEntry(
            "pose error",
            ValueProducer(allocate=lambda: AbstractValue.Make(None), calc=self._calc_error),
            {self._model.ticket(), self._reference_entry.ticket()},
        )
        self.DeclareVectorOutputPort("arm_torque", 7, self._calc_torque)
        self.DeclareAbstractOutputPort(
            "reference_pose",
            lambda: AbstractValue.Make(RigidTransform()),
            self._calc_reference_pose,
            {self._reference_entry.ticket()},
        )
        # The arm model's dynamics at robot_state, copied from the model cache entry (no recomputation), for
        # a disturbance observer on the same model (it would otherwise redo them on a plant context of its own).
        self.DeclareVectorOutputPort(
            "model_dynamics",
            MODEL_DYNAMICS_SIZE,
            self._calc_model_dynamics,
            prerequisites_of_calc={self._model.ticket()},
        )

    @property
    def model_plant(self) -> MultibodyPlant:
        """The plant the controller computes its dynamics from (its model of the Panda)."""
        return self._plant

    @property
    def model_arm(self) -> ModelInstanceIndex:
        """The arm's model instance in :attr:`model_plant`."""
        return self._arm

    @property
    def controlled_frame(self) -> Frame:
        """The controlled frame, in :attr:`model_plant`."""
        return self._frame

    @property
    def model_finger_positions(self) -> dict:
        """{model instance: q} the model's other joints are held at."""
        return {model: q.copy() for model, q in self._finger_positions.items()}

    @property
    def stiffness_frame(self) -> RotationMatrix:
        """R_WF: the frame whose axes the rotational stiffness is about."""
        return RotationMatrix(self._R_WF)

    def get_robot_state_input_port(self):
        return self._state_port

    def get_desired_pose_input_port(self):
        return self._pose_port

    def get_desired_spatial_velocity_input_port(self):
        return self._velocity_port

    def get_desired_spatial_acceleration_input_port(self):
        return self._acceleration_port

    def get_stiffness_input_port(self):
        return self._stiffness_port

    def get_settle_input_port(self):
        return self._settle_port

    def integral_wrench(self, context) -> np.ndarray:
        """The settling integral w (6,) [N·m ×3; N ×3], world axes, in ``context``."""
        return context.get_discrete_state(self._integral).get_value().copy()

    def get_arm_torque_output_port(self):
        return self.get_output_port(0)

    def _allocate_model(self) -> AbstractValue:
        plant_context = self._plant.CreateDefaultContext()
        for model, q in self._finger_positions.items():
            self._plant.SetPositions(plant_context, model, q)
        return AbstractValue.Make(_ArmModel(plant_context))

    def _calc_model(self, context, value) -> None:
        model = value.get_mutable_value()
        x = self._state_port.Eval(context)
        plant, pc, idx = self._plant, model.plant_context, self._v_idx
        plant.SetPositionsAndVelocities(pc, self._arm, x)
        model.q, model.v = x[:7], x[7:]
        X_WG = self._frame.CalcPoseInWorld(pc)
        model.R_WG, model.p_WG = X_WG.rotation().matrix(), X_WG.translation()
        J = plant.CalcJacobianSpatialVelocity(
            pc, JacobianWrtVariable.kV, self._frame, self._zero3, self._world, self._world
        )[:, idx]
        M = plant.CalcMassMatrix(pc)[idx][:, idx]
        # Operational-space inertia; M is SPD (7x7), so M⁻¹ Jᵀ is one Cholesky solve, and J M⁻¹ Jᵀ is
        # well conditioned away from singularities (the workspace keeps the arm there).
        _, Minv_Jt, info = lapack.dposv(M, J.T, lower=1)
        if info != 0:
            Minv_Jt = np.linalg.solve(M, J.T)
        model.J = J
        model.Lambda_inv = J @ Minv_Jt
        # Λ from a factor of Λ⁻¹ = C Cᵀ, which the damping needs too: C = U √λ from the eigenvalues,
        # which are also what is bounded. Near a singularity (a stretched arm, e.g. one thrown by a
        # push) an eigenvalue of Λ⁻¹ goes to 0 and Λ, the damping and the feed-forward blow up: the
        # eigenvalues are floored (a task-space inertia of at most 1 / INVERSE_INERTIA_FLOOR), which
        # leaves the arm's usual workspace exactly as it was.
        eigenvalues, U = _symmetric_eigen(model.Lambda_inv)
        if eigenvalues[0] < INVERSE_INERTIA_FLOOR:
            eigenvalues = np.maximum(eigenvalues, INVERSE_INERTIA_FLOOR)
            model.Lambda_inv = (U * eigenvalues) @ U.T
        root = np.sqrt(eigenvalues)
        model.C, model.C_inv = U * root, (U / root).T
        model.Lambda = (U / eigenvalues) @ U.T
        model.J_bar = Minv_Jt @ model.Lambda  # 7x6 dynamically consistent inverse
        model.Jdot_v = plant.CalcBiasSpatialAcceleration(
            pc, JacobianWrtVariable.kV, self._frame, self._zero3, self._world, self._world
        ).get_coeffs()
        model.M = M
        model.M_diag = M.diagonal().copy()
        model.gravity = -plant.CalcGravityGeneralizedForces(pc)[idx]
        model.velocity_bias = plant.CalcBiasTerm(pc)[idx] + self._joint_damping * x[7:]
        model.bias = model.gravity + model.velocity_bias

    def _calc_model_dynamics(self, context, output: BasicVector) -> None:
        model = self._model.Eval(context)
        out = output.get_mutable_value()
        out[:49] = model.M.ravel()
        out[49:56] = model.bias
        out[56:] = model.J.ravel()

    def task_space_inertia(self, context) -> np.ndarray:
        """Λ(q) (6, 6) at the context's ``robot_state``, [rotation; translation] blocks."""
        return self._model.Eval(context).Lambda.copy()

    def _reference(self, context):
        """(R_d (3, 3), p_d (3,), V_d (6,), A_d (6,)) at the context time (the cache entry's value)."""
        return self._reference_entry.Eval(context)

    def _calc_reference(self, context, value) -> None:
        X_d = self._pose_port.Eval(context)
        R, p = X_d.rotation().matrix(), X_d.translation()
        V_d = self._velocity_port.Eval(context)
        A_d = self._acceleration_port.Eval(context) if self._acceleration_port.HasValue(context) else self._zero6
        if self._reference_time_port.HasValue(context):
            h = context.get_time() - float(self._reference_time_port.Eval(context)[0])
            if h != 0.0:
                R, p, V_d = _extrapolated(R, p, V_d, A_d, h)
        value.set_value((R, p, V_d, A_d))

    def _calc_reference_pose(self, context, output) -> None:
        R, p, _, _ = self._reference(context)
        output.set_value(RigidTransform(RotationMatrix(R), p))

    def _limit_torque(self, q: np.ndarray, v: np.ndarray, M_diag: np.ndarray) -> np.ndarray:
        """τ_limit (7,) [N·m]: zero unless a joint is within the margin of a limit (see the class docs)."""
        if self._limit_margin == 0.0:
            return np.zeros(7)
        below, above = q - self._q_lower, self._q_upper - q
        depth = np.maximum(self._limit_margin - np.minimum(below, above), 0.0)
        if not depth.any():
            return np.zeros(7)
        away = np.where(below < above, 1.0, -1.0)  # the direction off the nearer limit
        towards = np.minimum(away * v, 0.0)  # speed towards it (<= 0)
        damping = 2.0 * np.sqrt(self._limit_gain * M_diag)
        return np.where(depth > 0.0, away * (self._limit_gain * depth - damping * towards), 0.0)

    def _calc_modes(self, context, value) -> None:
        model = self._model.Eval(context)
        K = self._stiffness_entry.Eval(context)
        B, omega = _stiffness_modes(model.C, model.C_inv, K)
        value.set_value((K, B, omega, _damping_of_modes(B, omega, self._zeta)))

    def _calc_stiffness(self, context, value) -> None:
        """K (6, 6) from the stiffness input (or the default)."""
        k = self._stiffness_port.Eval(context) if self._stiffness_port.HasValue(context) else self._K_default
        value.set_value(stiffness_matrix(k, self._R_WF))

    def _calc_error(self, context, value) -> None:
        """e (6,) = [log(R_d Rᵀ); p_d - p], world frame."""
        R_d, p_d, _, _ = self._reference(context)
        model = self._model.Eval(context)
        e = np.empty(6)
        e[:3] = rotation_error(R_d, model.R_WG)
        e[3:] = p_d - model.p_WG
        value.set_value(e)

    def _update_integral(self, context, discrete_state) -> None:
        settling = self._settle_port.HasValue(context) and float(self._settle_port.Eval(context)[0]) > 0.5
        w = discrete_state.get_mutable_vector(self._integral)
        if not settling:
            # Reset, not held: the next motion's static error is another (another pose, payload). The
            # update starts from the current state, so a wrench already at zero is left as it is.
            if w.get_value().any():
                w.SetFromVector(self._zero6)
            return
        e = self._error.Eval(context)
        _, B, omega, _ = self._modes.Eval(context)
        gain = _integral_of_modes(B, omega, self._zeta, self._integral_time, INTEGRAL_MODE_RATIO)
        step = self._integral_period * (gain @ e)
        limit = self._integral_limit
        w.SetFromVector(np.clip(w.get_value() + step, -limit, limit))

    def _calc_torque(self, context, output: BasicVector) -> None:
        model = self._model.Eval(context)
        q, v = model.q, model.v
        _, _, V_d, A_d = self._reference(context)
        K, _, _, D = self._modes.Eval(context)

        e = self._error.Eval(context)
        e_dot = V_d - model.J @ v
        feedback = K @ e + D @ e_dot + context.get_discrete_state(self._integral).get_value()
        feedforward = model.Lambda @ (A_d - model.Jdot_v)

        # N τ0 with N = I - Jᵀ J̄ᵀ, as two matrix-vector products.
        tau_0 = self._kn * (self._q_nominal - q) - self._dn * v
        tau_null = tau_0 - model.J.T @ (model.J_bar.T @ tau_0)

        # Within the torque limits this is the law of the class docs. Beyond them (an arm thrown
        # fast, where C(q, v) v and Λ J̇ v reach thousands of N·m that mostly cancel) clipping the sum
        # per joint would inject energy; the passive part (gravity, the spring-dampers, the buffer)
        # comes first and the model's feed-forward gets what room is left.
        passive = model.gravity + model.J.T @ feedback + tau_null + self._limit_torque(q, v, model.M_diag)
        if self._compensation_port.HasValue(context):
            passive = passive + self._compensation_port.Eval(context)  # with gravity: what the model lacks
        active = model.J.T @ feedforward + model.velocity_bias
        output.SetFromVector(saturate_torque(passive, active, self._tau_max))
