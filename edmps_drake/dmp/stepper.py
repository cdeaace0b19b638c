"""Step-wise rollout of a fitted EDMP: the interface the Drake systems call.

:meth:`EDMP.generalize` evaluates a whole rollout at once; a controller needs
it one step at a time, with the phase coming from outside (a canonical system
that may slow down, "phase stopping") and a goal that may move. The stepper
holds only constants; the rollout state is a plain vector the caller keeps
(a Drake Context's discrete state), so one stepper serves any number of runs.

Two component steppers mirror the paper's decoupled structure and can run in
separate systems: :class:`CartesianStepper` (the point attractors of the
position and θ; state p (3), ṗ (3), θ, θ̇ and the frozen start p0 (3), θ0 —
12 numbers) and :class:`AxisStepper` (the tangent-plane system of the axis;
state x (2), ẋ (2), the frozen start axis v0 (3) and the goal axis the state
is expressed at (3) — 10 numbers). Both read the goal as a
:class:`GoalGeometry` (:meth:`EDMPStepper.goal`), and
:meth:`EDMPStepper.compose` turns their outputs into the desired pose, twist
and acceleration. :class:`EDMPStepper` runs both on one 27-vector whose last
5 numbers remember the branch of the last goal, so that a goal that moves is
decomposed next to where it was (θ and v stay continuous). With the
undisturbed phase s_k = exp(-α_s k dt / τ) the states equal
:meth:`EDMP.generalize` on the grid t_k = k·dt (to ~1e-11).

A step costs about a hundred microseconds: the per-step geometry (the goal's
angle and axis, the tangent basis carried to the goal axis) is written out
for single 3-vectors instead of going through the batched helpers.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .._validation import as_float_array, as_unit_quaternions, check_positive
from ..math import quaternion as quat
from ..math.rates import cross3, angular_acceleration, angular_velocity, sphere_exp_derivatives
from .basis import normalized_features
from .canonical import gate


class StepOutput(NamedTuple):
    """The desired pose and its derivatives at one step (world frame, SI units).

    ``position`` (3,) m, ``quaternion`` (4,) [w, x, y, z], ``velocity`` (3,) m/s,
    ``angular_velocity`` (3,) rad/s, ``acceleration`` (3,) m/s², ``angular_acceleration`` (3,) rad/s².
    """

    position: np.ndarray
    quaternion: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray
    acceleration: np.ndarray
    angular_acceleration: np.ndarray


class CartesianOutput(NamedTuple):
    """Position (3,) m and its rates (m/s, m/s²); θ (rad) and its rates (rad/s, rad/s²)."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    theta: float
    theta_rate: float
    theta_acceleration: float


class AxisOutput(NamedTuple):
    """The unit axis v (3,) and its rates v̇ (1/s), v̈ (1/s²), in the reference frame."""

    axis: np.ndarray
    axis_rate: np.ndarray
    axis_acceleration: np.ndarray


class GoalGeometry(NamedTuple):
    """A goal pose as the systems need it: position (3,) m, θ (rad) and axis (3,) on the demonstrated
    branch, and the tangent basis b1, b2 (3,) carried to the goal axis."""

    position: np.ndarray
    theta: float
    axis: np.ndarray
    b1: np.ndarray
    b2: np.ndarray


def _left_product_matrix(p: np.ndarray) -> np.ndarray:
    """L ``(4, 4)`` with p ⊗ q = L q (Hamilton, scalar first); orthogonal for a unit p."""
    w, x, y, z = p
    return np.array([[w, -x, -y, -z], [x, w, -z, y], [y, z, w, -x], [z, -y, x, w]])


#: Numbers of the branch memory at the end of the state: the last goal's relative quaternion (4) and θ.
_N_BRANCH = 5


class _Clock:
    """The phase-to-time map and the basis activations shared by the component steppers."""

    def __init__(self, model, dt: float, duration: float | None):
        self.tau = model.tau_ if duration is None else check_positive("duration", duration)
        self.dt = check_positive("dt", dt)
        if self.dt > self.tau:
            raise ValueError(f"dt ({self.dt} s) must not exceed the duration ({self.tau} s)")
        self.alpha_s = float(model.alpha_s)
        self._centres, self._widths = model.position_.centres_, model.position_.widths_

    def time(self, s: float) -> float:
        """Movement time (s) whose undisturbed phase is s: the clock of the time-based terms."""
        return float(-self.tau * np.log(max(s, 1e-300)) / self.alpha_s)

    def features(self, s: float) -> np.ndarray:
        return gate(np.array(s), self.alpha_s) * normalized_features(np.array(s), self._centres, self._widths)

    def speed(self, phase: float, phase_rate: float) -> float:
        """κ = ṡ / ṡ_undisturbed ≥ 0: 1 for the undisturbed clock, 0 for a stopped phase."""
        nominal = -self.alpha_s / self.tau * float(phase)
        if nominal == 0.0:
            return 1.0
        kappa = float(phase_rate) / nominal
        return 1.0 if abs(kappa - 1.0) < 1e-12 else max(kappa, 0.0)

    def midpoint(self, phase: float, phase_rate: float) -> tuple[np.ndarray, float, float]:
        """(features, movement time) at the step's midpoint phase s·exp(ṡ/s · dt/2), and κ."""
        s = float(phase)
        s_mid = s * np.exp(float(phase_rate) / s * 0.5 * self.dt) if s > 0 else 0.0
        return self.features(s_mid), self.time(s_mid), self.speed(s, phase_rate)


class CartesianStepper:
    """The position and θ point attractors, one step at a time (state layout in the module doc)."""

    n_state = 12

    def __init__(self, model, clock: _Clock):
        self._clock = clock
        self._position = model.position_.discrete_step(clock.tau, clock.dt)
        self._angle = model.angle_.discrete_step(clock.tau, clock.dt)

    def initial_state(self, start_position: np.ndarray, theta_0: float, goal: GoalGeometry) -> np.ndarray:
        """p = p0 and θ = θ0 at the (scaled) demonstrated start velocities."""
        state = np.zeros(self.n_state)
        state[0:3] = state[8:11] = start_position
        state[3:6] = self._position.start_velocity(start_position, goal.position)
        state[6] = state[11] = theta_0
        state[7] = self._angle.start_velocity(np.array([theta_0]), np.array([goal.theta]))[0]
        return state

    def step(self, state: np.ndarray, phase: float, phase_rate: float, goal: GoalGeometry) -> np.ndarray:
        """The state after one step (see :meth:`EDMPStepper.step`)."""
        features, t_mid, kappa = self._clock.midpoint(phase, phase_rate)
        state = np.array(state, dtype=float)
        theta_goal = np.array([goal.theta])
        u = self._position.input(features, t_mid, state[8:11], goal.position)
        state[0:3], state[3:6] = self._position.advance(state[0:3], state[3:6], u, goal.position, kappa)
        u = self._angle.input(features, t_mid, state[11:12], theta_goal)
        theta, theta_rate = self._angle.advance(state[6:7], state[7:8], u, theta_goal, kappa)
        state[6], state[7] = theta[0], theta_rate[0]
        return state

    def output(self, state: np.ndarray, phase: float, goal: GoalGeometry, kappa: float = 1.0) -> CartesianOutput:
        """Position, θ and their real-time rates (κ, κ² times the movement-time ones)."""
        clock = self._clock
        features, t = clock.features(float(phase)), clock.time(float(phase))
        state = np.asarray(state, dtype=float)
        u = self._position.input(features, t, state[8:11], goal.position)
        acceleration = self._position.acceleration(state[0:3], state[3:6], u, goal.position)
        theta_goal = np.array([goal.theta])
        u = self._angle.input(features, t, state[11:12], theta_goal)
        theta_acceleration = self._angle.acceleration(state[6:7], state[7:8], u, theta_goal)[0]
        return CartesianOutput(state[0:3].copy(), kappa * state[3:6], kappa**2 * acceleration, float(state[6]),
                               kappa * float(state[7]), kappa**2 * float(theta_acceleration))


class AxisStepper:
    """The axis system in the tangent plane at the goal axis, one step at a time.

    State: x (2), ẋ (2) in the tangent basis of the goal axis g the state was
    last expressed at, the frozen start axis v0 (3), and that g (3). When the
    goal axis moves, the state is re-expressed at the new one first, so the
    axis itself (and its rate) stays continuous: storing coordinates relative
    to a moving goal would carry the axis along with the goal in one step.
    """

    n_state = 10

    def __init__(self, model, clock: _Clock, basis_at):
        self._clock = clock
        self._plane = model.axis_.plane_.discrete_step(clock.tau, clock.dt)
        self._basis_at = basis_at          # goal axis (3,) -> (b1, b2) carried from the demonstrated goal axis

    @staticmethod
    def plane_start(goal: GoalGeometry, start_axis: np.ndarray) -> np.ndarray:
        """Coordinates ``(2,)`` of Log_goal(start axis) in the goal's tangent basis."""
        return _plane_coordinates(goal.axis, goal.b1, goal.b2, start_axis)

    def initial_state(self, start_axis: np.ndarray, goal: GoalGeometry) -> np.ndarray:
        """x = the start axis in the goal's tangent plane, at the demonstrated start velocity."""
        x0 = self.plane_start(goal, start_axis)
        return np.concatenate([x0, self._plane.start_velocity(x0, np.zeros(2)), start_axis, goal.axis])

    def expressed_at(self, state: np.ndarray, goal: GoalGeometry) -> np.ndarray:
        """``state`` re-expressed in the tangent plane of ``goal``'s axis (a copy; the same if it has not moved)."""
        state = np.array(state, dtype=float)
        old = state[7:10]
        if np.array_equal(old, goal.axis):
            return state
        b1, b2 = self._basis_at(old)
        basis = np.stack([b1, b2], axis=1)
        zero = np.zeros(3)
        v, v_rate, _ = sphere_exp_derivatives(old, basis @ state[0:2], basis @ state[2:4], zero)
        x = _plane_coordinates(goal.axis, goal.b1, goal.b2, v)
        # The rate through the differential of the log map, by a forward difference along v̇.
        h = 1e-7
        moved = v + h * v_rate
        x_moved = _plane_coordinates(goal.axis, goal.b1, goal.b2, moved / np.linalg.norm(moved))
        state[0:2], state[2:4], state[7:10] = x, (x_moved - x) / h, goal.axis
        return state

    def step(self, state: np.ndarray, phase: float, phase_rate: float, goal: GoalGeometry) -> np.ndarray:
        """The state after one step toward ``goal`` (re-expressed at its axis first)."""
        features, t_mid, kappa = self._clock.midpoint(phase, phase_rate)
        state = self.expressed_at(state, goal)
        zero = np.zeros(2)
        u = self._plane.input(features, t_mid, self.plane_start(goal, state[4:7]), zero)
        state[0:2], state[2:4] = self._plane.advance(state[0:2], state[2:4], u, zero, kappa)
        return state

    def output(self, state: np.ndarray, phase: float, goal: GoalGeometry, kappa: float = 1.0) -> AxisOutput:
        """v = Exp_goal(x1 b1 + x2 b2) and its real-time rates."""
        clock = self._clock
        features, t = clock.features(float(phase)), clock.time(float(phase))
        state = self.expressed_at(state, goal)
        x, x_rate, zero = state[0:2], state[2:4], np.zeros(2)
        u = self._plane.input(features, t, self.plane_start(goal, state[4:7]), zero)
        x_acceleration = self._plane.acceleration(x, x_rate, u, zero)
        basis = np.stack([goal.b1, goal.b2], axis=1)                                  # (3, 2)
        axis, axis_rate, axis_acceleration = sphere_exp_derivatives(goal.axis, basis @ x, basis @ x_rate,
                                                                    basis @ x_acceleration)
        return AxisOutput(axis, kappa * axis_rate, kappa**2 * axis_acceleration)


def _plane_coordinates(g: np.ndarray, b1: np.ndarray, b2: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Coordinates ``(2,)`` of Log_g(v) in the basis (b1, b2) of the tangent plane at the unit g."""
    cos_d = float(g @ v)
    sin_d = float(np.sqrt(max(0.0, 1.0 - cos_d * cos_d)))
    if sin_d < 1e-6 and cos_d < 0:
        raise ValueError("the axis is antipodal to the goal axis: the geodesic between them is not unique; "
                         "change the start or goal orientation")
    d = np.arctan2(sin_d, cos_d)
    factor = 1.0 + d * d / 6.0 if d < 1e-6 else d / sin_d
    tangent = factor * (v - cos_d * g)
    return np.array([tangent @ b1, tangent @ b2])


class EDMPStepper:
    """Advances a fitted EDMP by ``dt`` per call (see the module doc).

    Args:
        model: a fitted :class:`~edmps_drake.dmp.EDMP` with ``axis_system="tangent"``.
        dt: step (s).
        duration: movement duration τ (s); None for the demonstrated one.

    Attributes:
        cartesian: the :class:`CartesianStepper` (state ``x[:12]`` of the full vector).
        axis: the :class:`AxisStepper` (state ``x[12:22]``); ``x[22:]`` remembers the branch of the
            last goal, so that a goal that moves is decomposed continuously.
    """

    def __init__(self, model, dt: float, duration: float | None = None):
        model._check_fitted()
        if model.axis_.kind != "tangent":
            raise ValueError(f"the step-wise interface needs axis_system='tangent'; this model uses "
                             f"{model.axis_.kind!r}: refit it with EDMP(axis_system='tangent')")
        self._clock = _Clock(model, dt, duration)
        self.tau, self.dt, self.alpha_s = self._clock.tau, self._clock.dt, self._clock.alpha_s
        self.cartesian = CartesianStepper(model, self._clock)
        self.axis = AxisStepper(model, self._clock, self._basis_at)
        self.n_state = CartesianStepper.n_state + AxisStepper.n_state + _N_BRANCH
        q_ref = model.reference_quaternion_
        # Products with the constant reference as 4×4 matrices: q_ref ⊗ q = L q, q_ref* ⊗ q = Lᵀ q.
        self._L_ref = _left_product_matrix(q_ref)
        self._R_ref = quat.to_rotation_matrix(q_ref)
        # The demonstrated goal and start, on whose branches every goal and start are decomposed.
        self._goal_near = (self._L_ref.T @ model.goal_quaternion_, float(model.angle_.goal_[0]), model.axis_.goal_)
        self._start_near = (self._L_ref.T @ model.start_quaternion_, float(model.angle_.y0_[0]),
                            model.axis_.start_)
        self._demo_axis_goal, self._b1, self._b2 = model.axis_.goal_, model.axis_.b1_, model.axis_.b2_
        self._matching = getattr(model, "start_branch", "nearest") == "matching"

    # -- phase ----------------------------------------------------------------
    def speed(self, phase: float, phase_rate: float) -> float:
        """κ = ṡ / ṡ_undisturbed ≥ 0: 1 for the undisturbed clock, 0 for a stopped phase."""
        return self._clock.speed(phase, phase_rate)

    # -- geometry of poses ------------------------------------------------------
    def goal(self, goal_position: ArrayLike, goal_quaternion: ArrayLike, near=None) -> GoalGeometry:
        """The :class:`GoalGeometry` of a goal pose, on the branch (sign of q, θ mod 4π, sign of v) nearest
        ``near`` = (relative quaternion (4,), θ, axis (3,)) — the demonstrated goal's by default.

        Computed afresh at every call (tens of microseconds): the stepper holds no state that
        changes while it is used, so one stepper serves any number of systems and runs.
        """
        near = self._goal_near if near is None else near
        return self._goal_geometry(np.array(goal_position, dtype=float), np.array(goal_quaternion, dtype=float),
                                   near)

    def _goal_geometry(self, goal_position: np.ndarray, goal_quaternion: np.ndarray, near) -> GoalGeometry:
        goal_p = as_float_array("goal_position", goal_position, (3,), ndim=1)
        goal_q = as_unit_quaternions("goal_quaternion", goal_quaternion)
        if goal_q.shape != (4,):
            raise ValueError(f"goal_quaternion must have shape (4,); got {goal_q.shape}")
        theta, axis = quat.to_angle_axis_near(self._L_ref.T @ goal_q, *near)
        b1, b2 = self._basis_at(axis)
        return GoalGeometry(goal_p, float(theta), axis, b1, b2)

    def _basis_at(self, axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The demonstrated tangent basis carried to the goal ``axis`` by the minimal rotation."""
        a = self._demo_axis_goal
        half = np.sqrt(max(0.0, 2.0 + 2.0 * float(a @ axis)))
        if half < 1e-6:
            raise ValueError("goal axis is antipodal to the demonstrated goal axis, so the tangent basis "
                             "cannot be carried to it uniquely; choose another goal orientation")
        # The rotation as a half-angle quaternion (w, x), applied to the two basis vectors.
        w, x = 0.5 * half, cross3(a, axis) / half

        def rotate(v: np.ndarray) -> np.ndarray:
            c = cross3(x, v)
            return v + 2.0 * w * c + 2.0 * cross3(x, c)

        return rotate(self._b1), rotate(self._b2)

    def _state_goal(self, state: np.ndarray, goal_position: ArrayLike, goal_quaternion: ArrayLike
                    ) -> GoalGeometry:
        """The goal on the branch nearest the one the state last moved toward (continuous re-targeting)."""
        memory = state[self.n_state - _N_BRANCH:]
        axis_goal = state[CartesianStepper.n_state + 7:CartesianStepper.n_state + 10]
        return self.goal(goal_position, goal_quaternion, (memory[:4], float(memory[4]), axis_goal))

    def _check_state(self, state: ArrayLike, phase: float, phase_rate: float | None = None) -> np.ndarray:
        state = np.asarray(state, dtype=float)
        if state.shape != (self.n_state,):
            raise ValueError(f"state must have shape ({self.n_state},), as initial_state returns; got {state.shape}")
        if not (np.isfinite(phase) and phase >= 0.0) or (phase_rate is not None and not np.isfinite(phase_rate)):
            raise ValueError(f"phase must be a finite number >= 0 and phase_rate finite; got {phase}, {phase_rate}")
        return state

    def start_angle_axis(self, start_quaternion: ArrayLike, goal: GoalGeometry | None = None
                         ) -> tuple[float, np.ndarray]:
        """(θ0, v0 (3,)) of a start orientation on the branch nearest the demonstrated start or, for a
        model with ``start_branch="matching"`` and a ``goal``, on the branch :meth:`EDMP.generalize`
        takes toward that goal (its way there as long as the demonstrated start's)."""
        q = self._L_ref.T @ as_unit_quaternions("start_quaternion", start_quaternion)
        theta, axis = quat.to_angle_axis_near(q, *self._start_near)
        if goal is not None and self._matching:
            theta, axis = quat.angle_axis_matching(np.array([theta]), axis[None], self._start_near[1],
                                                   self._start_near[2], np.array([goal.theta]), goal.axis[None])
            theta, axis = theta[0], axis[0]
        return float(theta), axis

    def compose(self, cartesian: CartesianOutput, axis: AxisOutput) -> StepOutput:
        """The world pose, twist and acceleration of q = q_ref ⊗ [cos θ/2, sin θ/2 v] and the position."""
        theta, v = cartesian.theta, axis.axis
        half = 0.5 * theta
        relative = np.concatenate([[np.cos(half)], np.sin(half) * v])
        omega = angular_velocity(theta, cartesian.theta_rate, v, axis.axis_rate)
        omega_rate = angular_acceleration(theta, cartesian.theta_rate, cartesian.theta_acceleration, v,
                                          axis.axis_rate, axis.axis_acceleration)
        return StepOutput(cartesian.position, self._L_ref @ relative, cartesian.velocity, self._R_ref @ omega,
                          cartesian.acceleration, self._R_ref @ omega_rate)

    # -- both systems on one state vector -----------------------------------------
    def initial_state(self, start_position: ArrayLike, start_quaternion: ArrayLike, goal_position: ArrayLike,
                      goal_quaternion: ArrayLike) -> np.ndarray:
        """The state ``(n_state,)`` at t = 0: the start pose, at the (scaled) demonstrated start velocity."""
        start_p = as_float_array("start_position", start_position, (3,), ndim=1)
        goal = self.goal(goal_position, goal_quaternion)
        theta_0, axis_0 = self.start_angle_axis(start_quaternion, goal)
        return np.concatenate([self.cartesian.initial_state(start_p, theta_0, goal),
                               self.axis.initial_state(axis_0, goal), self._branch(goal_quaternion, goal)])

    def _branch(self, goal_quaternion: ArrayLike, goal: GoalGeometry) -> np.ndarray:
        """The branch memory (relative goal quaternion on its chosen sign (4), θ_g) for the next goal."""
        q = self._L_ref.T @ np.asarray(goal_quaternion, dtype=float)
        q = q if q @ self._branch_sign_reference(goal) >= 0.0 else -q
        return np.append(q, goal.theta)

    @staticmethod
    def _branch_sign_reference(goal: GoalGeometry) -> np.ndarray:
        # The sign of q that goes with (θ, v): q = ±[cos θ/2, sin θ/2 v].
        half = 0.5 * goal.theta
        return np.concatenate([[np.cos(half)], np.sin(half) * goal.axis])

    def step(self, state: ArrayLike, phase: float, phase_rate: float, goal_position: ArrayLike,
             goal_quaternion: ArrayLike) -> np.ndarray:
        """The state after one step of ``dt`` from ``state`` at phase s with rate ṡ (1/s).

        The input is held at the step's midpoint phase s·exp(ṡ/s · dt/2): the
        undisturbed clock gives exactly the rollout of :meth:`EDMP.generalize`.
        A slower clock (phase stopping) slows the whole primitive by the same
        factor κ = ṡ / ṡ_undisturbed — the spring-dampers too, so a stopped
        phase holds the desired pose still instead of letting the attractor
        drift toward the goal under a frozen forcing. The goal may change
        between calls: the attractors and the goal shift follow it.
        """
        state = self._check_state(state, phase, phase_rate)
        goal = self._state_goal(state, goal_position, goal_quaternion)
        n, m = CartesianStepper.n_state, CartesianStepper.n_state + AxisStepper.n_state
        return np.concatenate([self.cartesian.step(state[:n], phase, phase_rate, goal),
                               self.axis.step(state[n:m], phase, phase_rate, goal),
                               self._branch(goal_quaternion, goal)])

    def output(self, state: ArrayLike, phase: float, goal_position: ArrayLike,
               goal_quaternion: ArrayLike, phase_rate: float | None = None) -> StepOutput:
        """The desired pose, twist and acceleration at ``state`` and phase s (see :class:`StepOutput`).

        With ``phase_rate`` the rates are real-time rates of the slowed
        primitive (κ times the movement-time rates, κ² for accelerations).
        """
        state = self._check_state(state, phase, phase_rate)
        kappa = 1.0 if phase_rate is None else self.speed(phase, phase_rate)
        goal = self._state_goal(state, goal_position, goal_quaternion)
        n, m = CartesianStepper.n_state, CartesianStepper.n_state + AxisStepper.n_state
        return self.compose(self.cartesian.output(state[:n], phase, goal, kappa),
                            self.axis.output(state[n:m], phase, goal, kappa))
