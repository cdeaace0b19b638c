"""Step-wise rollout of a fitted EDMP: the interface the Drake systems call.

:meth:`EDMP.generalize` evaluates a whole rollout at once; a controller needs
it one step at a time, with the phase coming from outside (a canonical system
that may slow down, "phase stopping") and a goal that may move. The stepper
holds only constants (and memos of them); the rollout state is a plain vector
the caller keeps (a Drake Context's discrete state), so one stepper serves any
number of runs.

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

The hot path (one ``step`` and one ``output`` per control tick) is arithmetic
only: arguments are validated at the boundary, everything that depends on the
model, the grid and κ is precomputed or cached (:mod:`._attractor_step`), a
goal's geometry is memoized by value (a goal that stays put costs a
dictionary lookup), the forcing of all systems is one product with the basis
activations, and the 3-vector geometry runs on Python floats
(:mod:`._scalar_geometry`), where numpy's per-call cost would dominate.
"""

from __future__ import annotations

from math import cos, exp, isfinite, sin, sqrt
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from .._validation import QUATERNION_NORM_TOLERANCE, as_float_array, as_unit_quaternions, check_positive
from ..math import quaternion as quat
from . import _scalar_geometry as geo
from . import canonical
from ._attractor_step import Attractor, Forcing, minimum_jerk_terms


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
    branch, and the tangent basis b1, b2 (3,) carried to the goal axis (read-only arrays: shared)."""

    position: np.ndarray
    theta: float
    axis: np.ndarray
    b1: np.ndarray
    b2: np.ndarray


class _Goal:
    """A goal's geometry as floats for the hot path, with the branch memory it leaves in the state.

    ``branch``: the relative goal quaternion on the sign of (θ, v) (4) and θ; ``plane_starts``: start
    axes v0 (3 floats) -> their coordinates in the goal's tangent plane, filled as steps ask for them.
    """

    __slots__ = ("_geometry", "axis", "b1", "b2", "branch", "plane_starts", "position", "theta")

    def __init__(
        self,
        position: tuple,
        theta: float,
        axis: tuple,
        b1: tuple,
        b2: tuple,
        branch: tuple = (),
        geometry: GoalGeometry | None = None,
    ):
        self.position, self.theta, self.axis, self.b1, self.b2 = position, theta, axis, b1, b2
        self.plane_starts: dict[tuple, tuple] = {}
        self.branch, self._geometry = branch, geometry

    @property
    def geometry(self) -> GoalGeometry:
        """The public :class:`GoalGeometry` (built on first use: the hot path never needs it)."""
        if self._geometry is None:
            self._geometry = GoalGeometry(
                _read_only(self.position), self.theta, _read_only(self.axis), _read_only(self.b1), _read_only(self.b2)
            )
        return self._geometry


def _read_only(values) -> np.ndarray:
    array = np.array(values, dtype=float)
    array.flags.writeable = False
    return array


def _goal_from_geometry(goal: GoalGeometry) -> _Goal:
    """The float form of a geometry that did not come from the memo (no branch memory)."""
    return _Goal(
        tuple(goal.position.tolist()),
        float(goal.theta),
        tuple(goal.axis.tolist()),
        tuple(goal.b1.tolist()),
        tuple(goal.b2.tolist()),
        (),
        goal,
    )


#: Numbers of the branch memory at the end of the state: the last goal's relative quaternion (4) and θ.
_N_BRANCH = 5
#: Goals remembered by value; more distinct goals than this (a goal moving every tick) start afresh.
_MAX_MEMO = 32


#: Where each system's columns sit in the :class:`Forcing` product (weights, then goal-shift weights):
#: position 0-2 and 3-5, θ 6 and 7, axis plane 8-9 and 10-11 (the order :class:`_Clock` stacks them in).
_SYSTEMS = ("position", "angle", "plane")


class _Clock:
    """The phase-to-time map and the forcing of all systems, shared by the component steppers."""

    def __init__(self, model, dt: float, duration: float | None):
        self.tau = model.tau_ if duration is None else check_positive("duration", duration)
        self.dt = check_positive("dt", dt)
        if self.dt > self.tau:
            raise ValueError(f"dt ({self.dt} s) must not exceed the duration ({self.tau} s)")
        self.alpha_s = float(model.alpha_s)
        self._nominal_rate = -self.alpha_s / self.tau
        discrete = [
            model.position_.discrete_step(self.tau, self.dt),
            model.angle_.discrete_step(self.tau, self.dt),
            model.axis_.plane_.discrete_step(self.tau, self.dt),
        ]
        self.attractors = {name: Attractor(step) for name, step in zip(_SYSTEMS, discrete)}
        columns = [column for step in discrete for column in Attractor.weight_columns(step)]
        self._forcing = Forcing(model.position_.centres_, model.position_.widths_, self.alpha_s, columns)
        # The last phase asked for and its terms: the component systems (Cartesian, axis) ask for the same one.
        self._last: tuple = (None, None, None)

    def time(self, s: float) -> float:
        """Movement time (s) whose undisturbed phase is s: the clock of the time-based terms."""
        return canonical.phase_time(s, self.tau, self.alpha_s)

    def speed(self, phase: float, phase_rate: float) -> float:
        """κ = ṡ / ṡ_undisturbed ≥ 0: 1 for the undisturbed clock, 0 for a stopped phase."""
        nominal = self._nominal_rate * phase
        if nominal == 0.0:
            return 1.0
        kappa = phase_rate / nominal
        return 1.0 if abs(kappa - 1.0) < 1e-12 else max(kappa, 0.0)

    def at(self, s: float) -> tuple[list[float] | tuple[float, ...], tuple[float, float, float]]:
        """The forcing products (:class:`Forcing`) and the minimum-jerk terms of the goal shift at phase s."""
        last = self._last  # one read: another thread may replace it meanwhile
        if last[0] == s:
            return last[1], last[2]
        forcing, jerk = self._forcing.at(s), minimum_jerk_terms(self.time(s) / self.tau)
        self._last = (s, forcing, jerk)
        return forcing, jerk

    def _midpoint_phase(self, phase: float, phase_rate: float) -> float:
        """The phase s·exp(ṡ/s · dt/2) halfway through the step, where the input is held."""
        return phase * exp(phase_rate / phase * 0.5 * self.dt) if phase > 0 else 0.0

    def midpoint(self, phase: float, phase_rate: float):
        """:meth:`at` the step's midpoint phase, and κ."""
        forcing, jerk = self.at(self._midpoint_phase(phase, phase_rate))
        return forcing, jerk, self.speed(phase, phase_rate)


def _phase_arguments(phase, phase_rate) -> tuple[float, float]:
    try:
        s, rate = float(phase), float(phase_rate)
    except (TypeError, ValueError):
        raise ValueError(f"phase and phase_rate must be numbers; got {phase!r}, {phase_rate!r}") from None
    if not (isfinite(s) and s >= 0.0 and isfinite(rate)):
        raise ValueError(f"phase must be a finite number >= 0 and phase_rate finite; got {phase}, {phase_rate}")
    return s, rate


def _checked_goal(goal_position, goal_quaternion) -> tuple[tuple, tuple]:
    """The goal position (3 floats) and unit quaternion (4 floats, normalized), or ValueError by name."""
    p_array, q_array = np.asarray(goal_position, dtype=float), np.asarray(goal_quaternion, dtype=float)
    if p_array.shape == (3,) and q_array.shape == (4,):
        p, q = tuple(p_array.tolist()), tuple(q_array.tolist())
        norm = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
        if all(isfinite(v) for v in p) and isfinite(norm) and abs(norm - 1.0) <= QUATERNION_NORM_TOLERANCE:
            return p, (q[0] / norm, q[1] / norm, q[2] / norm, q[3] / norm)
    # Not a valid goal: the shared checks say why, by name.
    as_float_array("goal_position", goal_position, (3,), ndim=1)
    q_checked = as_unit_quaternions("goal_quaternion", goal_quaternion)
    raise ValueError(f"goal_quaternion must have shape (4,); got {q_checked.shape}")


def _state_list(state, n: int) -> list[float]:
    state = np.asarray(state, dtype=float)
    if state.shape != (n,):
        raise ValueError(f"state must have shape ({n},), as initial_state returns; got {state.shape}")
    return state.tolist()


class CartesianStepper:
    """The position and θ point attractors, one step at a time (state layout in the module doc).

    The per-tick kernels (:meth:`_step`, :meth:`_output`) are written out per
    coordinate on Python floats: a call per 3-vector operation would cost more
    than the arithmetic (module doc).
    """

    n_state = 12

    def __init__(self, model, clock: _Clock, goal_of=_goal_from_geometry):
        self._clock = clock
        self._position, self._angle = clock.attractors["position"], clock.attractors["angle"]
        self._goal_of = goal_of  # GoalGeometry -> its float form (a lookup for memoized ones)

    def initial_state(self, start_position: np.ndarray, theta_0: float, goal: GoalGeometry) -> np.ndarray:
        """p = p0 and θ = θ0 at the (scaled) demonstrated start velocities."""
        p0 = np.asarray(start_position, dtype=float).tolist()
        theta_0 = float(theta_0)
        velocity = self._position.start_velocity(p0, goal.position.tolist())
        theta_rate = self._angle.start_velocity([theta_0], [float(goal.theta)])
        return np.array(p0 + velocity + [theta_0] + theta_rate + p0 + [theta_0])

    def step(self, state: np.ndarray, phase: float, phase_rate: float, goal: GoalGeometry) -> np.ndarray:
        """The state after one step (see :meth:`EDMPStepper.step`)."""
        s, rate = _phase_arguments(phase, phase_rate)
        forcing, jerk, kappa = self._clock.midpoint(s, rate)
        return np.array(self._step(_state_list(state, self.n_state), forcing, jerk, kappa, self._goal_of(goal)))

    def _inputs(self, x: list, F: list, jerk, goal: _Goal) -> tuple[float, float, float, float]:
        """The held inputs u of the position (3) and θ (:meth:`DiscreteStep.input`, per coordinate)."""
        P, A = self._position, self._angle
        r, r_dot, r_ddot = jerk
        k = P.k
        q = 1.0 - (r_ddot + P.alpha * r_dot + k * r) / k
        fx, fy, fz = P.scale_free
        gx, gy, gz = goal.position
        dx, dy, dz = gx - x[8], gy - x[9], gz - x[10]
        ux = k * F[0] - k * dx * (q + F[3]) if fx else dx * F[0]
        uy = k * F[1] - k * dy * (q + F[4]) if fy else dy * F[1]
        uz = k * F[2] - k * dz * (q + F[5]) if fz else dz * F[2]
        k = A.k
        q = 1.0 - (r_ddot + A.alpha * r_dot + k * r) / k
        d = goal.theta - x[11]
        u_theta = k * F[6] - k * d * (q + F[7]) if A.scale_free[0] else d * F[6]
        return ux, uy, uz, u_theta

    def _step(self, x: list, forcing, jerk, kappa: float, goal: _Goal) -> list:
        if kappa <= 0.0:
            return x
        ux, uy, uz, u_theta = self._inputs(x, forcing, jerk, goal)
        a00, a01, a10, a11, b0, b1 = self._position.matrices(kappa)
        gx, gy, gz = goal.position
        zx, zy, zz = x[0] - gx, x[1] - gy, x[2] - gz
        vx, vy, vz = x[3], x[4], x[5]
        out = [
            a00 * zx + a01 * vx + b0 * ux + gx,
            a00 * zy + a01 * vy + b0 * uy + gy,
            a00 * zz + a01 * vz + b0 * uz + gz,
            a10 * zx + a11 * vx + b1 * ux,
            a10 * zy + a11 * vy + b1 * uy,
            a10 * zz + a11 * vz + b1 * uz,
        ]
        a00, a01, a10, a11, b0, b1 = self._angle.matrices(kappa)
        g = goal.theta
        z, v = x[6] - g, x[7]
        out += [a00 * z + a01 * v + b0 * u_theta + g, a10 * z + a11 * v + b1 * u_theta]
        return out + x[8:12]

    def output(self, state: np.ndarray, phase: float, goal: GoalGeometry, kappa: float = 1.0) -> CartesianOutput:
        """Position, θ and their real-time rates (κ, κ² times the movement-time ones)."""
        s, kappa = _phase_arguments(phase, kappa)  # κ: finite like a phase rate
        forcing, jerk = self._clock.at(s)
        x = _state_list(state, self.n_state)
        ax, ay, az, a_theta = self._output(x, forcing, jerk, self._goal_of(goal))
        k2 = kappa * kappa
        return CartesianOutput(
            np.array(x[0:3]),
            np.array([kappa * x[3], kappa * x[4], kappa * x[5]]),
            np.array([k2 * ax, k2 * ay, k2 * az]),
            x[6],
            kappa * x[7],
            k2 * a_theta,
        )

    def _output(self, x: list, forcing, jerk, goal: _Goal) -> tuple[float, float, float, float]:
        """Movement-time accelerations of the position (3) and of θ at the state ``x``
        (τ² ÿ = k (g - y) - α τ ẏ + u, :meth:`DiscreteStep.acceleration`)."""
        ux, uy, uz, u_theta = self._inputs(x, forcing, jerk, goal)
        P, A = self._position, self._angle
        k, damping, tau2 = P.k, P.alpha * P.tau, P.tau * P.tau
        gx, gy, gz = goal.position
        return (
            (k * (gx - x[0]) - damping * x[3] + ux) / tau2,
            (k * (gy - x[1]) - damping * x[4] + uy) / tau2,
            (k * (gz - x[2]) - damping * x[5] + uz) / tau2,
            (A.k * (goal.theta - x[6]) - A.alpha * A.tau * x[7] + u_theta) / (A.tau * A.tau),
        )


class AxisStepper:
    """The axis system in the tangent plane at the goal axis, one step at a time.

    State: x (2), ẋ (2) in the tangent basis of the goal axis g the state was
    last expressed at, the frozen start axis v0 (3), and that g (3). When the
    goal axis moves, the state is re-expressed at the new one first, so the
    axis itself (and its rate) stays continuous: storing coordinates relative
    to a moving goal would carry the axis along with the goal in one step.
    """

    n_state = 10

    def __init__(self, model, clock: _Clock, basis_at, goal_of=_goal_from_geometry):
        self._clock = clock
        self._plane = clock.attractors["plane"]
        self._basis_at = basis_at  # goal axis (3 floats) -> (b1, b2) carried from the demonstrated goal axis
        self._goal_of = goal_of

    @staticmethod
    def plane_start(goal: GoalGeometry, start_axis: np.ndarray) -> np.ndarray:
        """Coordinates ``(2,)`` of Log_goal(start axis) in the goal's tangent basis."""
        return np.array(
            geo.tangent_coordinates(
                goal.axis.tolist(), goal.b1.tolist(), goal.b2.tolist(), np.asarray(start_axis, dtype=float).tolist()
            )
        )

    def initial_state(self, start_axis: np.ndarray, goal: GoalGeometry) -> np.ndarray:
        """x = the start axis in the goal's tangent plane, at the demonstrated start velocity."""
        x0 = self.plane_start(goal, start_axis).tolist()
        return np.array(
            x0
            + self._plane.start_velocity(x0, (0.0, 0.0))
            + np.asarray(start_axis, dtype=float).tolist()
            + goal.axis.tolist()
        )

    def expressed_at(self, state: np.ndarray, goal: GoalGeometry) -> np.ndarray:
        """``state`` re-expressed in the tangent plane of ``goal``'s axis (a copy; the same if it has not moved)."""
        return np.array(self._expressed_at(_state_list(state, self.n_state), self._goal_of(goal)))

    def _expressed_at(self, x: list, goal: _Goal) -> list:
        old, axis = x[7:10], goal.axis
        if old[0] == axis[0] and old[1] == axis[1] and old[2] == axis[2]:
            return x
        b1, b2 = self._basis_at(old)
        v, v_rate, _ = geo.sphere_exp_derivatives(
            old, geo.in_basis(b1, b2, x[0], x[1]), geo.in_basis(b1, b2, x[2], x[3]), (0.0, 0.0, 0.0)
        )
        x1, x2 = geo.tangent_coordinates(axis, goal.b1, goal.b2, v)
        # The rate through the differential of the log map, by a forward difference along v̇.
        h = 1e-7
        moved = (v[0] + h * v_rate[0], v[1] + h * v_rate[1], v[2] + h * v_rate[2])
        n = sqrt(geo.dot(moved, moved))
        m1, m2 = geo.tangent_coordinates(axis, goal.b1, goal.b2, (moved[0] / n, moved[1] / n, moved[2] / n))
        return [x1, x2, (m1 - x1) / h, (m2 - x2) / h] + x[4:7] + list(axis)

    def step(self, state: np.ndarray, phase: float, phase_rate: float, goal: GoalGeometry) -> np.ndarray:
        """The state after one step toward ``goal`` (re-expressed at its axis first)."""
        s, rate = _phase_arguments(phase, phase_rate)
        forcing, jerk, kappa = self._clock.midpoint(s, rate)
        return np.array(self._step(_state_list(state, self.n_state), forcing, jerk, kappa, self._goal_of(goal)))

    def _inputs(self, x: list, F: list, jerk, goal: _Goal) -> tuple[float, float]:
        """The held input u (2) toward the origin of the goal's plane from the start's coordinates there."""
        P = self._plane
        r, r_dot, r_ddot = jerk
        k = P.k
        q = 1.0 - (r_ddot + P.alpha * r_dot + k * r) / k
        v0 = (x[4], x[5], x[6])
        start = goal.plane_starts.get(v0)
        if start is None:
            start = geo.tangent_coordinates(goal.axis, goal.b1, goal.b2, v0)
            if len(goal.plane_starts) < 8:
                goal.plane_starts[v0] = start
        x01, x02 = start
        d1, d2 = 0.0 - x01, 0.0 - x02
        f1, f2 = P.scale_free
        return (
            k * F[8] - k * d1 * (q + F[10]) if f1 else d1 * F[8],
            k * F[9] - k * d2 * (q + F[11]) if f2 else d2 * F[9],
        )

    def _step(self, x: list, forcing, jerk, kappa: float, goal: _Goal) -> list:
        x = self._expressed_at(x, goal)
        if kappa <= 0.0:
            return x
        u1, u2 = self._inputs(x, forcing, jerk, goal)
        a00, a01, a10, a11, b0, b1 = self._plane.matrices(kappa)
        z1, z2, v1, v2 = x[0], x[1], x[2], x[3]
        return [
            a00 * z1 + a01 * v1 + b0 * u1,
            a00 * z2 + a01 * v2 + b0 * u2,
            a10 * z1 + a11 * v1 + b1 * u1,
            a10 * z2 + a11 * v2 + b1 * u2,
        ] + x[4:10]

    def output(self, state: np.ndarray, phase: float, goal: GoalGeometry, kappa: float = 1.0) -> AxisOutput:
        """v = Exp_goal(x1 b1 + x2 b2) and its real-time rates."""
        s, kappa = _phase_arguments(phase, kappa)
        forcing, jerk = self._clock.at(s)
        v, v_rate, v_acceleration = self._output(_state_list(state, self.n_state), forcing, jerk, self._goal_of(goal))
        k2 = kappa * kappa
        return AxisOutput(
            np.array(v), np.array([kappa * r for r in v_rate]), np.array([k2 * a for a in v_acceleration])
        )

    def _output(self, x: list, forcing, jerk, goal: _Goal):
        """(v, v̇, v̈) in movement time at the state ``x``."""
        x = self._expressed_at(x, goal)
        u1, u2 = self._inputs(x, forcing, jerk, goal)
        P = self._plane
        k, damping, tau2 = P.k, P.alpha * P.tau, P.tau * P.tau
        x1, x2, v1, v2 = x[0], x[1], x[2], x[3]
        a1 = (k * (0.0 - x1) - damping * v1 + u1) / tau2
        a2 = (k * (0.0 - x2) - damping * v2 + u2) / tau2
        (p0, p1, p2), (q0, q1, q2) = goal.b1, goal.b2
        return geo.sphere_exp_derivatives(
            goal.axis,
            (x1 * p0 + x2 * q0, x1 * p1 + x2 * q1, x1 * p2 + x2 * q2),
            (v1 * p0 + v2 * q0, v1 * p1 + v2 * q1, v1 * p2 + v2 * q2),
            (a1 * p0 + a2 * q0, a1 * p1 + a2 * q1, a1 * p2 + a2 * q2),
        )


def _hamilton(p, q) -> tuple[float, float, float, float]:
    pw, px, py, pz = p
    qw, qx, qy, qz = q
    return (
        pw * qw - px * qx - py * qy - pz * qz,
        pw * qx + px * qw + py * qz - pz * qy,
        pw * qy - px * qz + py * qw + pz * qx,
        pw * qz + px * qy - py * qx + pz * qw,
    )


def _times(R, v) -> tuple[float, float, float]:
    r0, r1, r2 = R
    return (
        r0[0] * v[0] + r0[1] * v[1] + r0[2] * v[2],
        r1[0] * v[0] + r1[1] * v[1] + r1[2] * v[2],
        r2[0] * v[0] + r2[1] * v[1] + r2[2] * v[2],
    )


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
            raise ValueError(
                f"the step-wise interface needs axis_system='tangent'; this model uses "
                f"{model.axis_.kind!r}: refit it with EDMP(axis_system='tangent')"
            )
        self._clock = _Clock(model, dt, duration)
        self.tau, self.dt, self.alpha_s = self._clock.tau, self._clock.dt, self._clock.alpha_s
        self._demo_axis_goal = tuple(model.axis_.goal_.tolist())
        self._b1, self._b2 = tuple(model.axis_.b1_.tolist()), tuple(model.axis_.b2_.tolist())
        self._memo: dict = {}
        self._by_geometry: dict = {}
        # The component steppers read this stepper's (memoized) geometries as floats without converting them.
        self.cartesian = CartesianStepper(model, self._clock, self._goal_of)
        self.axis = AxisStepper(model, self._clock, self._basis_at, self._goal_of)
        self.n_state = CartesianStepper.n_state + AxisStepper.n_state + _N_BRANCH
        q_ref = np.asarray(model.reference_quaternion_, dtype=float)
        self._q_ref = tuple(q_ref.tolist())
        self._q_ref_conjugate = (self._q_ref[0], -self._q_ref[1], -self._q_ref[2], -self._q_ref[3])
        self._R_ref = tuple(tuple(row) for row in quat.to_rotation_matrix(q_ref).tolist())
        self._identity_reference = self._q_ref == (1.0, 0.0, 0.0, 0.0)
        # The demonstrated goal and start, on whose branches every goal and start are decomposed.
        self._L_ref_T = _left_product_matrix(q_ref).T
        self._goal_near = (
            tuple(_hamilton(self._q_ref_conjugate, model.goal_quaternion_.tolist()))
            + (float(model.angle_.goal_[0]),)
            + self._demo_axis_goal
        )
        self._start_near = (self._L_ref_T @ model.start_quaternion_, float(model.angle_.y0_[0]), model.axis_.start_)
        self._matching = getattr(model, "start_branch", "nearest") == "matching"

    # -- phase ----------------------------------------------------------------
    def speed(self, phase: float, phase_rate: float) -> float:
        """κ = ṡ / ṡ_undisturbed ≥ 0: 1 for the undisturbed clock, 0 for a stopped phase."""
        return self._clock.speed(float(phase), float(phase_rate))

    # -- geometry of poses ------------------------------------------------------
    def goal(self, goal_position: ArrayLike, goal_quaternion: ArrayLike, near=None) -> GoalGeometry:
        """The :class:`GoalGeometry` of a goal pose, on the branch (sign of q, θ mod 4π, sign of v) nearest
        ``near`` = (relative quaternion (4,), θ, axis (3,)) — the demonstrated goal's by default.

        Memoized by value (the geometry of a goal depends on nothing else), so a goal that stays put
        costs a lookup; its arrays are read-only because they are shared.
        """
        if near is None:
            near_key = self._goal_near
        else:
            q_near, theta_near, axis_near = near
            near_key = (
                tuple(np.asarray(q_near, dtype=float).tolist())
                + (float(theta_near),)
                + tuple(np.asarray(axis_near, dtype=float).tolist())
            )
        goal = self._goal(goal_position, goal_quaternion, near_key)
        geometry = goal.geometry
        if len(self._by_geometry) >= _MAX_MEMO:
            self._by_geometry.clear()
        self._by_geometry[id(geometry)] = goal  # the memo keeps the geometry alive: its id stays its own
        return geometry

    def _goal(self, goal_position: ArrayLike, goal_quaternion: ArrayLike, near: tuple) -> _Goal:
        """The goal as floats on the branch nearest ``near`` = (q (4), θ, axis (3)) as one tuple (memoized)."""
        p = np.asarray(goal_position, dtype=float)
        q = np.asarray(goal_quaternion, dtype=float)
        if p.shape == (3,) and q.shape == (4,):
            key = (p.tobytes(), q.tobytes(), near)
            goal = self._memo.get(key)
            if goal is not None:
                return goal
        else:
            key = None
        goal = self._goal_geometry(goal_position, goal_quaternion, near)
        if key is not None:
            if len(self._memo) >= _MAX_MEMO:
                self._memo.clear()
            self._memo[key] = goal
        return goal

    def _goal_geometry(self, goal_position: ArrayLike, goal_quaternion: ArrayLike, near: tuple) -> _Goal:
        position, goal_q = _checked_goal(goal_position, goal_quaternion)
        relative = _hamilton(self._q_ref_conjugate, goal_q)
        theta, axis = geo.angle_axis_near(relative, near[0:4], near[4], near[5:8])
        b1, b2 = self._basis_at(axis)
        # The branch memory: the relative goal quaternion with the sign that goes with (θ, v),
        # q = ±[cos θ/2, sin θ/2 v].
        c, s = cos(0.5 * theta), sin(0.5 * theta)
        if relative[0] * c + s * geo.dot(relative[1:], axis) < 0.0:
            relative = (-relative[0], -relative[1], -relative[2], -relative[3])
        return _Goal(position, float(theta), axis, b1, b2, relative + (float(theta),))

    def _goal_of(self, goal: GoalGeometry) -> _Goal:
        """The float form of a :class:`GoalGeometry` (a lookup for one this stepper made)."""
        known = self._by_geometry.get(id(goal))
        return known if known is not None and known._geometry is goal else _goal_from_geometry(goal)

    def _basis_at(self, axis) -> tuple[tuple, tuple]:
        """The demonstrated tangent basis carried to the goal ``axis`` (3 floats) by the minimal rotation."""
        a = self._demo_axis_goal
        half = sqrt(max(0.0, 2.0 + 2.0 * geo.dot(a, axis)))
        if half < 1e-6:
            raise ValueError(
                "goal axis is antipodal to the demonstrated goal axis, so the tangent basis "
                "cannot be carried to it uniquely; choose another goal orientation"
            )
        # The rotation as a half-angle quaternion (w, x), applied to the two basis vectors.
        w, x = 0.5 * half, geo.cross(a, axis)
        x = (x[0] / half, x[1] / half, x[2] / half)
        return geo.rotate_by_half_angle(w, x, self._b1), geo.rotate_by_half_angle(w, x, self._b2)

    def _state_goal(self, x: list, goal_position: ArrayLike, goal_quaternion: ArrayLike) -> _Goal:
        """The goal on the branch nearest the one the state last moved toward (continuous re-targeting)."""
        n = CartesianStepper.n_state
        return self._goal(
            goal_position, goal_quaternion, tuple(x[n + AxisStepper.n_state :]) + tuple(x[n + 7 : n + 10])
        )

    def start_angle_axis(
        self, start_quaternion: ArrayLike, goal: GoalGeometry | None = None
    ) -> tuple[float, np.ndarray]:
        """(θ0, v0 (3,)) of a start orientation on the branch nearest the demonstrated start or, for a
        model with ``start_branch="matching"`` and a ``goal``, on the branch :meth:`EDMP.generalize`
        takes toward that goal (its way there as long as the demonstrated start's)."""
        q = self._L_ref_T @ as_unit_quaternions("start_quaternion", start_quaternion)
        theta, axis = quat.to_angle_axis_near(q, *self._start_near)
        if goal is not None and self._matching:
            theta, axis = quat.angle_axis_matching(
                np.array([theta]),
                axis[None],
                self._start_near[1],
                self._start_near[2],
                np.array([goal.theta]),
                goal.axis[None],
            )
            theta, axis = theta[0], axis[0]
        return float(theta), axis

    def compose(self, cartesian: CartesianOutput, axis: AxisOutput) -> StepOutput:
        """The world pose, twist and acceleration of q = q_ref ⊗ [cos θ/2, sin θ/2 v] and the position."""
        return self._compose(
            np.asarray(cartesian.position, dtype=float).tolist(),
            np.asarray(cartesian.velocity, dtype=float).tolist(),
            np.asarray(cartesian.acceleration, dtype=float).tolist(),
            float(cartesian.theta),
            float(cartesian.theta_rate),
            float(cartesian.theta_acceleration),
            np.asarray(axis.axis, dtype=float).tolist(),
            np.asarray(axis.axis_rate, dtype=float).tolist(),
            np.asarray(axis.axis_acceleration, dtype=float).tolist(),
        )

    def _compose(
        self, p, v, a, theta, theta_rate, theta_acceleration, axis, axis_rate, axis_acceleration
    ) -> StepOutput:
        """:meth:`compose` of floats (real-time rates), into one array viewed as the six outputs."""
        s = sin(0.5 * theta)
        q = (cos(0.5 * theta), s * axis[0], s * axis[1], s * axis[2])
        omega, omega_rate = geo.angular_velocity_and_acceleration(
            theta, theta_rate, theta_acceleration, axis, axis_rate, axis_acceleration
        )
        if not self._identity_reference:  # (the default reference; the products would be exact copies)
            q = _hamilton(self._q_ref, q)
            omega, omega_rate = _times(self._R_ref, omega), _times(self._R_ref, omega_rate)
        out = np.array([*p, *q, *v, *omega, *a, *omega_rate])
        return StepOutput(out[0:3], out[3:7], out[7:10], out[10:13], out[13:16], out[16:19])

    # -- both systems on one state vector -----------------------------------------
    def initial_state(
        self,
        start_position: ArrayLike,
        start_quaternion: ArrayLike,
        goal_position: ArrayLike,
        goal_quaternion: ArrayLike,
    ) -> np.ndarray:
        """The state ``(n_state,)`` at t = 0: the start pose, at the (scaled) demonstrated start velocity."""
        start_p = as_float_array("start_position", start_position, (3,), ndim=1)
        goal = self._goal(goal_position, goal_quaternion, self._goal_near)
        theta_0, axis_0 = self.start_angle_axis(start_quaternion, goal.geometry)
        return np.concatenate(
            [
                self.cartesian.initial_state(start_p, theta_0, goal.geometry),
                self.axis.initial_state(axis_0, goal.geometry),
                goal.branch,
            ]
        )

    def step(
        self, state: ArrayLike, phase: float, phase_rate: float, goal_position: ArrayLike, goal_quaternion: ArrayLike
    ) -> np.ndarray:
        """The state after one step of ``dt`` from ``state`` at phase s with rate ṡ (1/s).

        The input is held at the step's midpoint phase s·exp(ṡ/s · dt/2): the
        undisturbed clock gives exactly the rollout of :meth:`EDMP.generalize`.
        A slower clock (phase stopping) slows the whole primitive by the same
        factor κ = ṡ / ṡ_undisturbed — the spring-dampers too, so a stopped
        phase holds the desired pose still instead of letting the attractor
        drift toward the goal under a frozen forcing. The goal may change
        between calls: the attractors and the goal shift follow it.
        """
        x = _state_list(state, self.n_state)
        s, rate = _phase_arguments(phase, phase_rate)
        goal = self._state_goal(x, goal_position, goal_quaternion)
        forcing, jerk, kappa = self._clock.midpoint(s, rate)
        n, m = CartesianStepper.n_state, CartesianStepper.n_state + AxisStepper.n_state
        return np.array(
            self.cartesian._step(x[:n], forcing, jerk, kappa, goal)
            + self.axis._step(x[n:m], forcing, jerk, kappa, goal)
            + list(goal.branch)
        )

    def output(
        self,
        state: ArrayLike,
        phase: float,
        goal_position: ArrayLike,
        goal_quaternion: ArrayLike,
        phase_rate: float | None = None,
    ) -> StepOutput:
        """The desired pose, twist and acceleration at ``state`` and phase s (see :class:`StepOutput`).

        With ``phase_rate`` the rates are real-time rates of the slowed
        primitive (κ times the movement-time rates, κ² for accelerations).
        """
        x = _state_list(state, self.n_state)
        s, rate = _phase_arguments(phase, 0.0 if phase_rate is None else phase_rate)
        kappa = 1.0 if phase_rate is None else self._clock.speed(s, rate)
        goal = self._state_goal(x, goal_position, goal_quaternion)
        forcing, jerk = self._clock.at(s)
        n, m = CartesianStepper.n_state, CartesianStepper.n_state + AxisStepper.n_state
        ax, ay, az, a_theta = self.cartesian._output(x[:n], forcing, jerk, goal)
        v, v_rate, v_acceleration = self.axis._output(x[n:m], forcing, jerk, goal)
        k2 = kappa * kappa
        return self._compose(
            x[0:3],
            (kappa * x[3], kappa * x[4], kappa * x[5]),
            (k2 * ax, k2 * ay, k2 * az),
            x[6],
            kappa * x[7],
            k2 * a_theta,
            v,
            (kappa * v_rate[0], kappa * v_rate[1], kappa * v_rate[2]),
            (k2 * v_acceleration[0], k2 * v_acceleration[1], k2 * v_acceleration[2]),
        )


def _left_product_matrix(p: np.ndarray) -> np.ndarray:
    """L ``(4, 4)`` with p ⊗ q = L q (Hamilton, scalar first); orthogonal for a unit p."""
    w, x, y, z = p
    return np.array([[w, -x, -y, -z], [x, w, -z, y], [y, z, w, -x], [z, -y, x, w]])
