"""Step-wise rollout of a fitted EDMP: the interface the Drake systems call.

:meth:`EDMP.generalize` evaluates a whole rollout at once; a controller needs
it one step at a time, with the phase coming from outside (a canonical system
that may slow down, "phase stopping") and a goal that may move. The stepper
holds only constants; the rollout state is a plain vector the caller keeps
(a Drake Context's discrete state), so one stepper serves any number of runs.

State vector (``n_state = 19``): position y (3), ẏ (3); angle θ, θ̇; tangent-plane
coordinates x (2), ẋ (2) of the axis; then the frozen start: position (3),
θ0 (1), start axis v0 (3). With the undisturbed phase s_k = exp(-α_s k dt / τ)
the states equal :meth:`EDMP.generalize` on the grid t_k = k·dt (to ~1e-11).

A step costs tens of microseconds: the per-step geometry (the goal's angle
and axis, the tangent basis carried to the goal axis) is written out for
single 3-vectors instead of going through the batched, validating helpers.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .._validation import as_float_array, as_unit_quaternions, check_positive
from ..math import quaternion as quat
from ..math.rates import _cross, angular_acceleration, angular_velocity, sphere_exp_derivatives
from .basis import normalized_features
from .canonical import gate

_P, _PD, _TH, _THD, _X, _XD, _P0, _TH0, _V0 = (slice(0, 3), slice(3, 6), 6, 7, slice(8, 10), slice(10, 12),
                                               slice(12, 15), 15, slice(16, 19))
N_STATE = 19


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


class _Goal(NamedTuple):
    position: np.ndarray
    theta: float
    axis: np.ndarray
    b1: np.ndarray
    b2: np.ndarray


def _left_product_matrix(p: np.ndarray) -> np.ndarray:
    """L ``(4, 4)`` with p ⊗ q = L q (Hamilton, scalar first); orthogonal for a unit p."""
    w, x, y, z = p
    return np.array([[w, -x, -y, -z], [x, w, -z, y], [y, z, w, -x], [z, -y, x, w]])


class EDMPStepper:
    """Advances a fitted EDMP by ``dt`` per call (see the module doc).

    Args:
        model: a fitted :class:`~edmps_drake.dmp.EDMP` with ``axis_system="tangent"``.
        dt: step (s).
        duration: movement duration τ (s); None for the demonstrated one.
    """

    def __init__(self, model, dt: float, duration: float | None = None):
        model._check_fitted()
        if model.axis_.kind != "tangent":
            raise ValueError(f"the step-wise interface needs axis_system='tangent'; this model uses "
                             f"{model.axis_.kind!r}: refit it with EDMP(axis_system='tangent')")
        self.tau = model.tau_ if duration is None else check_positive("duration", duration)
        self.dt = check_positive("dt", dt)
        if self.dt > self.tau:
            raise ValueError(f"dt ({self.dt} s) must not exceed the duration ({self.tau} s)")
        self.alpha_s = float(model.alpha_s)
        self.n_state = N_STATE
        axis = model.axis_
        self._position = model.position_.discrete_step(self.tau, self.dt)
        self._angle = model.angle_.discrete_step(self.tau, self.dt)
        self._plane = axis.plane_.discrete_step(self.tau, self.dt)
        self._centres, self._widths = model.position_.centres_, model.position_.widths_
        q_ref = model.reference_quaternion_
        # Products with the constant reference as 4×4 matrices: q_ref ⊗ q = L q, q_ref* ⊗ q = Lᵀ q.
        self._L_ref = _left_product_matrix(q_ref)
        self._R_ref = quat.to_rotation_matrix(q_ref)
        # The demonstrated goal, on whose branch every goal is decomposed.
        self._goal_near = (self._L_ref.T @ model.goal_quaternion_, float(model.angle_.goal_[0]), model.axis_.goal_)
        self._start_model = model
        self._demo_axis_goal, self._b1, self._b2 = axis.goal_, axis.b1_, axis.b2_
        self._memo = (None, None)

    # -- phase ----------------------------------------------------------------
    def phase_at(self, t: float) -> float:
        """The undisturbed phase exp(-α_s t / τ) at movement time t (s)."""
        return float(np.exp(-self.alpha_s * t / self.tau))

    def _time(self, s: float) -> float:
        """Movement time (s) whose undisturbed phase is s: the clock of the time-based terms."""
        return float(-self.tau * np.log(max(s, 1e-300)) / self.alpha_s)

    def _features(self, s: float) -> np.ndarray:
        return gate(np.array(s), self.alpha_s) * normalized_features(np.array(s), self._centres, self._widths)

    # -- geometry of one goal ---------------------------------------------------
    def _goal(self, goal_position: ArrayLike, goal_quaternion: ArrayLike) -> _Goal:
        """:meth:`_goal_geometry`, reused while the goal stays the same (step and output share it).

        A memo of a pure function of its arguments: it changes no result, so
        one stepper still serves any number of independent runs.
        """
        key = (np.asarray(goal_position, dtype=float).tobytes(), np.asarray(goal_quaternion, dtype=float).tobytes())
        if self._memo[0] != key:
            self._memo = (key, self._goal_geometry(goal_position, goal_quaternion))
        return self._memo[1]

    def _goal_geometry(self, goal_position: ArrayLike, goal_quaternion: ArrayLike) -> _Goal:
        """The goal's θ and axis on the demonstrated branch, and the tangent basis carried to its axis."""
        goal_p = as_float_array("goal_position", goal_position, (3,), ndim=1)
        q = self._L_ref.T @ as_unit_quaternions("goal_quaternion", goal_quaternion)
        q_near, theta_near, axis_near = self._goal_near
        theta, axis = quat.to_angle_axis_near(q, q_near, theta_near, axis_near)
        # Minimal rotation from the demonstrated goal axis to this one, as a half-angle quaternion (w, x).
        a, b = self._demo_axis_goal, axis
        half = np.sqrt(max(0.0, 2.0 + 2.0 * float(a @ b)))
        if half < 1e-6:
            raise ValueError("goal axis is antipodal to the demonstrated goal axis, so the tangent basis "
                             "cannot be carried to it uniquely; choose another goal orientation")
        w, x = 0.5 * half, _cross(a, b) / half

        def rotate(v: np.ndarray) -> np.ndarray:
            c = _cross(x, v)
            return v + 2.0 * w * c + 2.0 * _cross(x, c)

        return _Goal(goal_p, float(theta), axis, rotate(self._b1), rotate(self._b2))

    @staticmethod
    def _plane_start(goal: _Goal, start_axis: np.ndarray) -> np.ndarray:
        """Coordinates ``(2,)`` of Log_goal(start axis) in the goal's tangent basis."""
        g = goal.axis
        cos_d = float(g @ start_axis)
        sin_d = float(np.sqrt(max(0.0, 1.0 - cos_d * cos_d)))
        if sin_d < 1e-6 and cos_d < 0:
            raise ValueError("start axis is antipodal to the goal axis: the geodesic between them is not "
                             "unique; change the start or goal orientation")
        d = np.arctan2(sin_d, cos_d)
        factor = 1.0 + d * d / 6.0 if d < 1e-6 else d / sin_d
        tangent = factor * (start_axis - cos_d * g)
        return np.array([tangent @ goal.b1, tangent @ goal.b2])

    # -- the interface ------------------------------------------------------------
    def initial_state(self, start_position: ArrayLike, start_quaternion: ArrayLike, goal_position: ArrayLike,
                      goal_quaternion: ArrayLike) -> np.ndarray:
        """The state ``(n_state,)`` at t = 0: the start pose, at the (scaled) demonstrated start velocity."""
        start_p = as_float_array("start_position", start_position, (3,), ndim=1)
        start_q = as_unit_quaternions("start_quaternion", start_quaternion)
        theta_0, axis_0 = self._start_model.decompose(start_q[None], "start")
        goal = self._goal(goal_position, goal_quaternion)
        x0 = self._plane_start(goal, axis_0[0])
        state = np.zeros(N_STATE)
        state[_P], state[_P0] = start_p, start_p
        state[_PD] = self._position.start_velocity(start_p, goal.position)
        state[_TH], state[_TH0] = theta_0[0], theta_0[0]
        state[_THD] = self._angle.start_velocity(theta_0, np.array([goal.theta]))[0]
        state[_X] = x0
        state[_XD] = self._plane.start_velocity(x0, np.zeros(2))
        state[_V0] = axis_0[0]
        return state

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
        state = np.array(state, dtype=float)
        goal = self._goal(goal_position, goal_quaternion)
        s = float(phase)
        s_mid = s * np.exp(float(phase_rate) / s * 0.5 * self.dt) if s > 0 else 0.0
        kappa = self.speed(s, phase_rate)
        features, t_mid = self._features(s_mid), self._time(s_mid)
        theta_goal, zero = np.array([goal.theta]), np.zeros(2)
        x0 = self._plane_start(goal, state[_V0])
        u = self._position.input(features, t_mid, state[_P0], goal.position)
        state[_P], state[_PD] = self._position.advance(state[_P], state[_PD], u, goal.position, kappa)
        u = self._angle.input(features, t_mid, state[_TH0:_TH0 + 1], theta_goal)
        theta, theta_rate = self._angle.advance(state[_TH:_TH + 1], state[_THD:_THD + 1], u, theta_goal, kappa)
        state[_TH], state[_THD] = theta[0], theta_rate[0]
        u = self._plane.input(features, t_mid, x0, zero)
        state[_X], state[_XD] = self._plane.advance(state[_X], state[_XD], u, zero, kappa)
        return state

    def speed(self, phase: float, phase_rate: float) -> float:
        """κ = ṡ / ṡ_undisturbed ≥ 0: 1 for the undisturbed clock, 0 for a stopped phase."""
        nominal = -self.alpha_s / self.tau * float(phase)
        if nominal == 0.0:
            return 1.0
        kappa = float(phase_rate) / nominal
        return 1.0 if abs(kappa - 1.0) < 1e-12 else max(kappa, 0.0)

    def output(self, state: ArrayLike, phase: float, goal_position: ArrayLike,
               goal_quaternion: ArrayLike, phase_rate: float | None = None) -> StepOutput:
        """The desired pose, twist and acceleration at ``state`` and phase s (see :class:`StepOutput`).

        With ``phase_rate`` the rates are real-time rates of the slowed
        primitive (κ times the movement-time rates, κ² for accelerations).
        """
        kappa = 1.0 if phase_rate is None else self.speed(phase, phase_rate)
        state = np.asarray(state, dtype=float)
        goal = self._goal(goal_position, goal_quaternion)
        s = float(phase)
        features, t = self._features(s), self._time(s)
        position, velocity = state[_P], state[_PD]
        u = self._position.input(features, t, state[_P0], goal.position)
        acceleration = self._position.acceleration(position, velocity, u, goal.position)
        theta, theta_rate, theta_goal = state[_TH:_TH + 1], state[_THD:_THD + 1], np.array([goal.theta])
        u = self._angle.input(features, t, state[_TH0:_TH0 + 1], theta_goal)
        theta_acceleration = self._angle.acceleration(theta, theta_rate, u, theta_goal)[0]
        x, x_rate, zero = state[_X], state[_XD], np.zeros(2)
        u = self._plane.input(features, t, self._plane_start(goal, state[_V0]), zero)
        x_acceleration = self._plane.acceleration(x, x_rate, u, zero)
        basis = np.stack([goal.b1, goal.b2], axis=1)                                  # (3, 2)
        axis, axis_rate, axis_acceleration = sphere_exp_derivatives(goal.axis, basis @ x, basis @ x_rate,
                                                                    basis @ x_acceleration)
        theta, theta_rate = float(theta[0]), float(theta_rate[0])
        half = 0.5 * theta
        relative = np.concatenate([[np.cos(half)], np.sin(half) * axis])
        omega = angular_velocity(theta, theta_rate, axis, axis_rate)
        omega_rate = angular_acceleration(theta, theta_rate, theta_acceleration, axis, axis_rate,
                                          axis_acceleration)
        return StepOutput(position.copy(), self._L_ref @ relative, kappa * velocity,
                          kappa * (self._R_ref @ omega), kappa**2 * acceleration,
                          kappa**2 * (self._R_ref @ omega_rate))
