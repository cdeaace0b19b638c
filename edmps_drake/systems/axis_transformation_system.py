"""The rotation-axis system of an EDMP (v on S²) as a discrete Drake system, both variants."""

from __future__ import annotations

import numpy as np

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from edmps_drake._validation import as_unit_vectors, check_positive
from edmps_drake.dmp.axis_polar import PolarAxisSystem
from edmps_drake.dmp.basis import normalized_features
from edmps_drake.dmp.canonical import phase
from edmps_drake.math import sphere
from edmps_drake.math.rates import sphere_exp_derivatives
from edmps_drake.systems.cartesian_transformation_system import _DiscreteDmp


class _PolarStepper:
    """Polar variant: state (ρ, ρ̇) of the radial DMP; v = Exp_g(ρ (cos φ' b1 + sin φ' b2))."""

    def __init__(self, axis: PolarAxisSystem, start, goal, tau, dt):
        self._axis = axis
        self.goal = goal
        self.frame = axis.frame(start[None], goal[None], tau)
        rho0 = self.frame[0]
        # ρ is a 1-D DMP from ρ0 to 0, so the goal is reached exactly when ρ is.
        self._radial = _DiscreteDmp(axis.radial_, rho0, [0.0], tau, dt)
        self.tau, self.dt = self._radial.tau, self._radial.dt
        self.size = 2

    def initial_state(self) -> np.ndarray:
        return self._radial.initial_state().ravel()

    def step(self, x: np.ndarray, k: int) -> np.ndarray:
        return self._radial.step(x.reshape(1, 2), k).ravel()

    def axis(self, x: np.ndarray, k: int) -> np.ndarray:
        # axis_at is the exp map at the goal: the output is on S² by construction.
        return self._axis.axis_at(x[:1], k * self.dt, self.tau, self.goal[None], self.frame)[0]

    def derivatives(self, x: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        """(v̇, v̈) at t_k, analytic in (ρ, ρ̇, ρ̈) and (φ, φ̇, φ̈)."""
        rho, rho_d = x
        rho_dd = self._radial.acceleration(x.reshape(1, 2), k)[0]
        phi, phi_d, phi_dd = self._direction_derivatives(k * self.dt)
        _, b1, b2, offset = self.frame
        phi = phi + offset[0]
        u = np.cos(phi) * b1[0] + np.sin(phi) * b2[0]
        u_perp = -np.sin(phi) * b1[0] + np.cos(phi) * b2[0]
        g = self.goal
        c, s = np.cos(rho), np.sin(rho)
        radial = -s * g + c * u                       # ∂v/∂ρ
        v_d = rho_d * radial + phi_d * s * u_perp
        v_dd = (rho_dd * radial - rho_d**2 * (c * g + s * u) + 2.0 * rho_d * phi_d * c * u_perp
                + phi_dd * s * u_perp - phi_d**2 * s * u)
        return v_d, v_dd

    def _direction_derivatives(self, t: float) -> tuple[float, float, float]:
        """φ(t), φ̇, φ̈ of the learned polar angle, through the Gaussian RBFs in s."""
        axis = self._axis
        s = float(phase(t, self.tau, axis.alpha_s))
        n = normalized_features(np.array(s), axis.centres_, axis.widths_)
        h, c, w = axis.widths_, axis.centres_, axis.direction_weights_
        a = -2.0 * h * (s - c)                        # ∂ log ψ_i / ∂s
        a_mean = n @ a
        n_s = n * (a - a_mean)
        n_ss = n_s * (a - a_mean) - n * (2.0 * h + n_s @ a - n @ (2.0 * h))
        rate = axis.alpha_s / self.tau
        s_d, s_dd = -rate * s, rate**2 * s
        phi_s, phi_ss = n_s @ w, n_ss @ w
        return float(n @ w), phi_s * s_d, phi_ss * s_d**2 + phi_s * s_dd


class _TangentStepper:
    """Tangent variant: state (x, ẋ) of the 2-D DMP in the tangent plane at the goal axis."""

    def __init__(self, axis, start, goal, tau, dt):
        self.goal = goal
        x0, b1, b2 = axis.frame(start[None], goal[None])
        self._basis = np.stack([b1[0], b2[0]], axis=1)                       # (3, 2)
        self._plane = _DiscreteDmp(axis.plane_, x0[0], [0.0, 0.0], tau, dt)
        self.tau, self.dt = self._plane.tau, self._plane.dt
        self.size = 4

    def initial_state(self) -> np.ndarray:
        return self._plane.initial_state().ravel()

    def step(self, x: np.ndarray, k: int) -> np.ndarray:
        return self._plane.step(x.reshape(2, 2), k).ravel()

    def _all(self, x: np.ndarray, k: int):
        z = x.reshape(2, 2)
        acceleration = self._plane.acceleration(z, k)
        return sphere_exp_derivatives(self.goal, self._basis @ z[:, 0], self._basis @ z[:, 1],
                                      self._basis @ acceleration)

    def axis(self, x: np.ndarray, k: int) -> np.ndarray:
        return self._all(x, k)[0]

    def derivatives(self, x: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        return self._all(x, k)[1:]


class _PaperStepper:
    """Paper variant: state (v, λ) stepped with ``PaperAxisSystem.step`` (exp map at v)."""

    def __init__(self, axis, start, goal, tau, dt):
        self._axis = axis
        self.goal = goal
        self.start = start
        self.tau, self.dt = check_positive("tau", tau), check_positive("dt", dt)
        if self.dt > self.tau:
            raise ValueError(f"dt ({self.dt} s) must not exceed the duration tau ({self.tau} s)")
        self._r0 = sphere.geodesic_distance(goal, start)
        self.size = 4
        # As in rollout, the forcing depends on time only: tabulate it over the movement.
        self._n_table = int(np.ceil(self.tau / self.dt)) + 2
        steps = np.arange(self._n_table)
        self._f_at = self._axis.forcing(steps * self.dt, self.tau, self._r0)
        self._f_mid = self._axis.forcing((steps + 0.5) * self.dt, self.tau, self._r0)
        # The gate makes f exactly 0 from τ on (checked, not assumed).
        self._zero_tail = self._f_at[-1] == 0.0 and self._f_mid[-1] == 0.0

    def initial_state(self) -> np.ndarray:
        return np.append(self.start, 0.0)

    def _forcing(self, table: np.ndarray, t: float, k: int) -> np.ndarray:
        """f ``(1,)`` from ``table`` at step k, or evaluated at t beyond the table."""
        if k < self._n_table:
            return table[k:k + 1]
        if self._zero_tail:
            return table[-1:]
        return self._axis.forcing(np.array([t]), self.tau, self._r0)

    def step(self, x: np.ndarray, k: int) -> np.ndarray:
        forcing = self._forcing(self._f_mid, (k + 0.5) * self.dt, k)
        v, lam = self._axis.step(x[None, :3], x[3:], self.goal[None], forcing, k * self.dt, self.tau, self.dt)
        return np.append(v[0], lam)

    def axis(self, x: np.ndarray, k: int) -> np.ndarray:
        return x[:3]

    def derivatives(self, x: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        """(v̇, v̈) of the geodesic step from v_k: speed σ = λ/τ along u (shortened near the goal).

        The acceleration keeps the direction u fixed (it ignores how u turns):
        v̈ = σ̇ u - σ² v, the along-track and centripetal terms on the great circle.
        """
        axis, v, lam, t = self._axis, x[:3], x[3], k * self.dt
        r = float(sphere.geodesic_distance(self.goal, v))
        u = axis.direction(v[None], self.goal[None], t, self.tau)[0]
        speed = lam / self.tau
        if speed * self.dt >= r:  # the step lands on the goal: constant speed, no more acceleration
            return r / self.dt * u, np.zeros(3)
        speed_d = (axis.alpha * (axis.beta * r - lam) + self._forcing(self._f_at, t, k)[0]) / self.tau**2
        return speed * u, speed_d * u - speed**2 * v


class AxisTransformationSystem(LeafSystem):
    """Rolls out a fitted EDMP axis system (``PolarAxisSystem`` or ``PaperAxisSystem``) in discrete time.

    .. pydrake_system::

        name: AxisTransformationSystem
        output_ports:
        - axis
        - axis_velocity
        - axis_acceleration

    - ``axis`` (3): the unit rotation axis v (dimensionless, world frame).
    - ``axis_velocity`` (3): v̇ (1/s), tangent to S² at v; zero before ``start_time``.
    - ``axis_acceleration`` (3): v̈ (1/s²); zero before ``start_time``.

    Both variants are discrete with period dt and offset ``start_time``, with
    the same timing as :class:`CartesianTransformationSystem`: after
    ``AdvanceTo(start_time + k·dt)`` the outputs are sample k of the numpy
    ``rollout``, and the step count k (not the clock) gives the times used by
    the recurrence.

    - ``"polar"``: state (ρ, ρ̇), the geodesic distance to the goal axis and
      its rate, stepped by the radial 1-D ``TransformationSystem``; the axis is
      ``PolarAxisSystem.axis_at``, the exp map at the goal, so it never leaves
      the sphere and reaches the goal when ρ does. v̇ and v̈ are analytic (chain
      rule through ρ and the learned polar angle φ(s)); ρ̈ is from the
      continuous-time equation.
    - ``"paper"``: state (v, λ) stepped by ``PaperAxisSystem.step`` (the exp map
      at v). v̇ = (λ/τ) u along the step direction u; v̈ is an approximation
      (fixed u, see ``_PaperStepper.derivatives``).

    Before ``start_time`` the output holds the start axis.
    """

    def __init__(self, axis_system, start, goal, tau: float, dt: float, start_time: float = 0.0):
        """Constructs the system.

        Args:
            axis_system: a fitted ``PolarAxisSystem`` or ``PaperAxisSystem``
                (``edmp.axis_``).
            start: start axis ``(3,)``, unit.
            goal: goal axis ``(3,)``, unit. Use ``EDMP.decompose`` to pick the
                branch of a quaternion's (θ, v) nearest the demonstration's.
            tau: movement duration τ (s).
            dt: update period (s), 0 < dt ≤ τ.
            start_time: time (s) at which the movement starts.
        """
        LeafSystem.__init__(self)
        if not hasattr(axis_system, "goal_"):
            raise ValueError("the axis system is not fitted; fit it (or the EDMP) first")
        start = as_unit_vectors("start", np.reshape(np.asarray(start, dtype=float), 3))
        goal = as_unit_vectors("goal", np.reshape(np.asarray(goal, dtype=float), 3))
        kind = getattr(axis_system, "kind", None)
        if kind == "tangent":
            self._stepper = _TangentStepper(axis_system, start, goal, tau, dt)
        elif kind == "polar":
            self._stepper = _PolarStepper(axis_system, start, goal, tau, dt)
        elif kind == "paper":
            self._stepper = _PaperStepper(axis_system, start, goal, tau, dt)
        else:
            raise ValueError(f"axis_system must be a PolarAxisSystem or PaperAxisSystem; got "
                             f"{type(axis_system).__name__}")
        if not np.isfinite(start_time):
            raise ValueError(f"start_time must be finite; got {start_time}")
        self._kind = kind
        self._start_time = float(start_time)
        self._state_index = self.DeclareDiscreteState(self._stepper.initial_state())
        self._step_index = self.DeclareDiscreteState(1)
        self.DeclarePeriodicDiscreteUpdateEvent(self._stepper.dt, self._start_time, self._update)
        # v̇ and v̈ share most of their work: compute both once per context change.
        self._derivatives_cache = self.DeclareCacheEntry(
            "axis derivatives [v̇; v̈]",
            ValueProducer(allocate=lambda: AbstractValue.Make(np.zeros(6)), calc=self._calc_derivatives),
            {self.xd_ticket(), self.time_ticket()})
        depends = {self._derivatives_cache.ticket()}
        self.DeclareVectorOutputPort("axis", 3, self._calc_axis, prerequisites_of_calc={self.xd_ticket()})
        self.DeclareVectorOutputPort("axis_velocity", 3, self._calc_velocity, prerequisites_of_calc=depends)
        self.DeclareVectorOutputPort("axis_acceleration", 3, self._calc_acceleration,
                                     prerequisites_of_calc=depends)

    @property
    def kind(self) -> str:
        """``"polar"`` or ``"paper"``."""
        return self._kind

    @property
    def start_time(self) -> float:
        return self._start_time

    def get_axis_output_port(self):
        return self.GetOutputPort("axis")

    def get_axis_velocity_output_port(self):
        return self.GetOutputPort("axis_velocity")

    def get_axis_acceleration_output_port(self):
        return self.GetOutputPort("axis_acceleration")

    def _read(self, context) -> tuple[np.ndarray, int]:
        x = context.get_discrete_state(self._state_index).get_value().copy()
        k = int(context.get_discrete_state(self._step_index).get_value()[0])
        return x, k

    def _calc_derivatives(self, context, value) -> None:
        x, k = self._read(context)
        if k == 0 and context.get_time() < self._start_time:
            value.set_value(np.zeros(6))  # holding the start axis: at rest
            return
        value.set_value(np.concatenate(self._stepper.derivatives(x, k)))

    def _update(self, context, discrete_state) -> None:
        x, k = self._read(context)
        discrete_state.get_mutable_vector(self._state_index).SetFromVector(self._stepper.step(x, k))
        discrete_state.get_mutable_vector(self._step_index).SetAtIndex(0, k + 1)

    def _calc_axis(self, context, output: BasicVector) -> None:
        x, k = self._read(context)
        output.SetFromVector(self._stepper.axis(x, k))

    def _calc_velocity(self, context, output: BasicVector) -> None:
        output.SetFromVector(self._derivatives_cache.Eval(context)[:3])

    def _calc_acceleration(self, context, output: BasicVector) -> None:
        output.SetFromVector(self._derivatives_cache.Eval(context)[3:])
