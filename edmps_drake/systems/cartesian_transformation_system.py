"""A fitted point-attractor transformation system (positions, the angle θ) as a discrete Drake system."""

from __future__ import annotations

import numpy as np

from pydrake.systems.framework import BasicVector, LeafSystem

from edmps_drake._validation import as_float_array, check_positive
from edmps_drake.dmp.transformation import TransformationSystem


class _DiscreteDmp:
    """The recurrence of ``TransformationSystem.rollout`` one step at a time (numpy only).

    State ``x (D, 2)`` = (z, ż) with z = y - goal; sample k is at t_k = k·dt
    after the start. Shared by :class:`CartesianTransformationSystem` and the
    polar variant of the axis system (its distance ρ is such a system).
    """

    def __init__(self, system: TransformationSystem, start, goal, tau: float, dt: float):
        if not hasattr(system, "weights_"):
            raise ValueError("the TransformationSystem is not fitted; fit it (or the EDMP) first")
        dim = len(system.goal_)
        self.start = as_float_array("start", np.atleast_1d(start), (dim,), ndim=1).copy()
        self.goal = as_float_array("goal", np.atleast_1d(goal), (dim,), ndim=1).copy()
        self.tau = check_positive("tau", tau)
        self.dt = check_positive("dt", dt)
        if self.dt > self.tau:
            raise ValueError(f"dt ({self.dt} s) must not exceed the duration tau ({self.tau} s)")
        self.system = system
        self.dim = dim
        self.spring_damper = system.spring_damper(self.tau, self.dt)
        self._stiffness = system.alpha * system.beta_
        self._damping = system.alpha * self.tau
        # The forcing depends on k only: tabulate it once over the movement (one vectorized call,
        # on the same grids as rollout) instead of evaluating 25 RBFs per step and per output.
        self._n_table = int(np.ceil(self.tau / self.dt)) + 2
        steps = np.arange(self._n_table)
        self._u_at = self._forcing(steps * self.dt)
        self._u_mid = self._forcing((steps + 0.5) * self.dt)
        # From τ on the gate and the goal shift are exactly 0, so is u; the table's last rows are
        # past τ. Checked rather than assumed: otherwise the tail is evaluated step by step.
        self._zero_tail = not np.any(self._u_at[-1]) and not np.any(self._u_mid[-1])

    def initial_state(self) -> np.ndarray:
        """x_0 ``(D, 2)``: the start relative to the goal and the (scaled) demonstrated start velocity."""
        velocity = self.system.start_velocity(self.start[None], self.goal[None], self.tau)[0]
        return np.column_stack([self.start - self.goal, velocity])

    def _forcing(self, t: np.ndarray) -> np.ndarray:
        """u(t) ``(..., D)``, t in s since the start."""
        return self.system.forcing(np.asarray(t, dtype=float), self.start, self.goal, self.tau, self.dt)

    def forcing_mid(self, k: int) -> np.ndarray:
        """u((k + 1/2)·dt) ``(D,)``, the input held over step k."""
        if k < self._n_table:
            return self._u_mid[k]
        return self._u_mid[-1] if self._zero_tail else self._forcing((k + 0.5) * self.dt)

    def forcing_at(self, k: int) -> np.ndarray:
        """u(k·dt) ``(D,)``."""
        if k < self._n_table:
            return self._u_at[k]
        return self._u_at[-1] if self._zero_tail else self._forcing(k * self.dt)

    def step(self, x: np.ndarray, k: int) -> np.ndarray:
        """x_{k+1} ``(D, 2)`` from x_k: the input is held over the step at its midpoint value, as in rollout."""
        return self.spring_damper.step(x, self.forcing_mid(k))

    def acceleration(self, x: np.ndarray, k: int) -> np.ndarray:
        """ÿ ``(D,)`` at t_k from the continuous equation τ² z̈ = -αβ z - ατ ż + u(t_k)."""
        u = self.forcing_at(k)
        return (u - self._stiffness * x[:, 0] - self._damping * x[:, 1]) / self.tau**2


class CartesianTransformationSystem(LeafSystem):
    """Rolls out a fitted D-dimensional ``TransformationSystem`` in discrete time.

    .. pydrake_system::

        name: CartesianTransformationSystem
        output_ports:
        - position
        - velocity
        - acceleration

    Used with D = 3 for the position (m) and D = 1 for the rotation angle θ
    (rad); the port names are the same in both cases.

    - ``position`` (D): y = goal + z (m, or rad for θ).
    - ``velocity`` (D): ẏ = ż (m/s, or rad/s); zero before ``start_time``.
    - ``acceleration`` (D): ÿ from the continuous-time equation
      τ² z̈ = -αβ z - ατ ż + u(t) at the state's sample time (m/s², or
      rad/s²), a feedforward for the controller; zero before ``start_time``.

    Discrete state: (z, ż) per dimension and the step count k. A periodic
    update with period dt and offset ``start_time`` applies the exact
    zero-order-hold recurrence of :class:`SpringDamper` with the forcing
    evaluated at the step's midpoint — exactly what ``TransformationSystem.rollout``
    (and so ``EDMP.generalize``) computes. Drake's update at t_k = start_time +
    k·dt produces the state of t_{k+1}, so during (t_{k-1}, t_k] the outputs
    are sample k of the rollout; in particular after ``Simulator.AdvanceTo(t_k)``
    they equal sample k. Times inside the recurrence come from k, not from the
    context clock, so rounding of the clock cannot shift the forcing.

    Before ``start_time`` the system holds the start (state x_0, zero
    velocity). After τ the forcing is zero and the system keeps stepping,
    converging to the goal.
    """

    def __init__(self, transformation: TransformationSystem, start, goal, tau: float, dt: float,
                 start_time: float = 0.0):
        """Constructs the system.

        Args:
            transformation: a fitted ``TransformationSystem`` of D dimensions
                (e.g. ``edmp.position_`` or ``edmp.angle_``).
            start: y0 ``(D,)`` (m or rad).
            goal: g ``(D,)`` (m or rad).
            tau: movement duration τ (s).
            dt: update period (s), 0 < dt ≤ τ; the sample period of the rollout.
            start_time: time (s) at which the movement starts.
        """
        LeafSystem.__init__(self)
        self._dmp = _DiscreteDmp(transformation, start, goal, tau, dt)
        if not np.isfinite(start_time):
            raise ValueError(f"start_time must be finite; got {start_time}")
        self._start_time = float(start_time)
        dim = self._dmp.dim
        self._dim = dim
        # Row-major (D, 2) flattened: [z_0, ż_0, z_1, ż_1, ...].
        self._state_index = self.DeclareDiscreteState(self._dmp.initial_state().ravel())
        self._step_index = self.DeclareDiscreteState(1)
        self.DeclarePeriodicDiscreteUpdateEvent(self._dmp.dt, self._start_time, self._update)
        depends = {self.xd_ticket(), self.time_ticket()}
        self.DeclareVectorOutputPort("position", dim, self._calc_position,
                                     prerequisites_of_calc={self.xd_ticket()})
        self.DeclareVectorOutputPort("velocity", dim, self._calc_velocity, prerequisites_of_calc=depends)
        self.DeclareVectorOutputPort("acceleration", dim, self._calc_acceleration,
                                     prerequisites_of_calc=depends)

    @property
    def dimension(self) -> int:
        return self._dim

    @property
    def start_time(self) -> float:
        return self._start_time

    @property
    def tau(self) -> float:
        return self._dmp.tau

    @property
    def dt(self) -> float:
        return self._dmp.dt

    def get_position_output_port(self):
        return self.GetOutputPort("position")

    def get_velocity_output_port(self):
        return self.GetOutputPort("velocity")

    def get_acceleration_output_port(self):
        return self.GetOutputPort("acceleration")

    def _read(self, context) -> tuple[np.ndarray, int]:
        x = context.get_discrete_state(self._state_index).get_value().reshape(self._dim, 2)
        k = int(context.get_discrete_state(self._step_index).get_value()[0])
        return x, k

    def _waiting(self, context, k: int) -> bool:
        return k == 0 and context.get_time() < self._start_time

    def _update(self, context, discrete_state) -> None:
        x, k = self._read(context)
        discrete_state.get_mutable_vector(self._state_index).SetFromVector(self._dmp.step(x, k).ravel())
        discrete_state.get_mutable_vector(self._step_index).SetAtIndex(0, k + 1)

    def _calc_position(self, context, output: BasicVector) -> None:
        x, _ = self._read(context)
        output.SetFromVector(self._dmp.goal + x[:, 0])

    def _calc_velocity(self, context, output: BasicVector) -> None:
        x, k = self._read(context)
        # Holding the start means standing still, whatever the start velocity of the rollout.
        output.SetFromVector(np.zeros(self._dim) if self._waiting(context, k) else x[:, 1])

    def _calc_acceleration(self, context, output: BasicVector) -> None:
        x, k = self._read(context)
        output.SetFromVector(np.zeros(self._dim) if self._waiting(context, k)
                             else self._dmp.acceleration(x, k))
