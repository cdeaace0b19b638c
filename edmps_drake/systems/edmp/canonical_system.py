"""The canonical system of an EDMP as a Drake system: the phase is its state, the clock of the movement."""

from __future__ import annotations

import numpy as np

from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, LeafSystem

from edmps_drake._validation import check_positive
from edmps_drake.dmp import canonical
from edmps_drake.dmp.canonical import DEFAULT_ALPHA_S

#: Default α_e of phase stopping (1/m²): a 2 cm pose error halves the phase speed,
#: the 1-2 mm of ordinary tracking slow it by less than 1 %.
DEFAULT_ERROR_GAIN = 2500.0
#: The phase rests here once it gets there (7 τ after the start without coupling); the forcing
#: has been off since s = exp(-α_s).
PHASE_FLOOR = 1e-12
#: Lever arm (m/rad) that turns the orientation error into a length for |e|²: 1° counts as 1.7 mm.
DEFAULT_ROTATION_LENGTH = 0.1


def _rotation_angle(R_a: np.ndarray, R_b: np.ndarray) -> float:
    """Angle (rad) of the rotation between two orientations (3x3 matrices)."""
    c = 0.5 * (np.trace(R_a.T @ R_b) - 1.0)
    return float(np.arccos(min(1.0, max(-1.0, c))))


class CanonicalSystem(LeafSystem):
    """Owns the phase s of an EDMP and advances it: the clock every other EDMP system reads.

    .. pydrake_system::

        name: CanonicalSystem
        input_ports:
        - movement (optional)
        - desired_pose (optional)
        - measured_pose (optional)
        output_ports:
        - phase
        - phase_rate
        - movement

    Phase stopping (temporal coupling, Ijspeert et al. 2013, Eq. 2.12)::

        τ ṡ = -α_s s / (1 + α_e |e|²),   |e|² = |p_d - p|² + (ℓ ∠(R_d, R))²

    with e the error between the movement's desired pose and the measured
    hand pose: a hand held back (pushed, blocked) slows the phase, so the
    movement waits for it instead of running away. α_e = 0 (or leaving the
    pose inputs unconnected) gives the open-loop τ ṡ = -α_s s.

    - ``movement`` (1): a counter; a value different from the one the current
      phase belongs to starts a new movement: the update steps from s = 1 (the
      first step without coupling, as the Cartesian and axis transformation systems assume).
      Unconnected: one movement from t = 0.
    - ``desired_pose``, ``measured_pose`` (AbstractValue[RigidTransform]): the
      two poses of the error e.
    - ``phase`` (1): s, dimensionless: the state (it changes at updates only).
    - ``phase_rate`` (1): ṡ (1/s) of the step that starts now, including the
      coupling (of the new movement's first step when one starts).
    - ``movement`` (1): the movement the phase belongs to (-1 before the first update): a
      consumer that starts a movement knows from it when the phase is its own.

    Discrete state: s and the movement it belongs to, updated every ``dt``
    with the exact solution over the step for the rate held at its value at
    the step start: s_{k+1} = s_k exp(ṡ_k / s_k · dt). Without coupling this
    is s_k = exp(-α_s k dt / τ), the grid ``EDMP.generalize`` samples.
    """

    def __init__(
        self,
        tau,
        dt: float,
        alpha_s: float = DEFAULT_ALPHA_S,
        *,
        error_gain=DEFAULT_ERROR_GAIN,
        rotation_length: float = DEFAULT_ROTATION_LENGTH,
    ):
        """Constructs the canonical system.

        Args:
            tau: movement duration τ (s), > 0; or one per movement (movement m uses ``tau[m]``,
                the last one after the list ends).
            dt: update period (s), > 0; use the period of the transformation systems.
            alpha_s: decay rate α_s (dimensionless), > 0; s(τ) = exp(-α_s) without coupling.
            error_gain: α_e of phase stopping (1/m²), >= 0; 0 turns phase stopping off; or one per
                movement (as ``tau``: movements of different kinds may be held back differently).
            rotation_length: ℓ (m/rad), >= 0, weighs the orientation error against the position error.
        """
        LeafSystem.__init__(self)
        self._taus = tuple(check_positive("tau", t) for t in np.atleast_1d(np.asarray(tau, dtype=float)))
        if not self._taus:
            raise ValueError("tau must give at least one duration")
        self._dt = check_positive("dt", dt)
        self._alpha_s = check_positive("alpha_s", alpha_s)
        gains = np.atleast_1d(np.asarray(error_gain, dtype=float))
        for name, value in (("error_gain", gains), ("rotation_length", np.atleast_1d(rotation_length))):
            if not (value.size and np.all(np.isfinite(value) & (value >= 0.0))):
                raise ValueError(
                    f"{name} must be a finite non-negative number (error_gain: or one per movement); got {value!r}"
                )
        self._error_gains = tuple(float(g) for g in gains)
        self._rotation_length = float(rotation_length)
        # [s, movement]; movement -1 means "no movement started yet".
        self._state_index = self.DeclareDiscreteState(np.array([1.0, -1.0]))
        self._movement = self.DeclareVectorInputPort("movement", 1)
        self._desired = self.DeclareAbstractInputPort("desired_pose", AbstractValue.Make(RigidTransform()))
        self._measured = self.DeclareAbstractInputPort("measured_pose", AbstractValue.Make(RigidTransform()))
        self.DeclarePeriodicDiscreteUpdateEvent(self._dt, 0.0, self._update)
        # The phase is the state: everything downstream that depends on it only changes at updates.
        self.DeclareVectorOutputPort("phase", 1, self._calc_phase, prerequisites_of_calc={self.xd_ticket()})
        self.DeclareVectorOutputPort(
            "phase_rate",
            1,
            self._calc_rate,
            prerequisites_of_calc={
                self.xd_ticket(),
                self._movement.ticket(),
                self._desired.ticket(),
                self._measured.ticket(),
            },
        )
        self.DeclareVectorOutputPort("movement", 1, self._calc_movement, prerequisites_of_calc={self.xd_ticket()})

    @property
    def tau(self) -> float:
        """τ (s) of the first movement."""
        return self._taus[0]

    def tau_of(self, movement: int) -> float:
        """τ (s) of movement ``movement`` (0, 1, ...)."""
        return self._taus[min(max(int(movement), 0), len(self._taus) - 1)]

    @property
    def dt(self) -> float:
        return self._dt

    @property
    def alpha_s(self) -> float:
        return self._alpha_s

    @property
    def error_gain(self) -> float:
        """α_e (1/m²) of the first movement."""
        return self._error_gains[0]

    def error_gain_of(self, movement: int) -> float:
        """α_e (1/m²) of movement ``movement`` (the last one after the list ends)."""
        return self._error_gains[min(max(int(movement), 0), len(self._error_gains) - 1)]

    def get_phase_output_port(self):
        return self.GetOutputPort("phase")

    def get_phase_rate_output_port(self):
        return self.GetOutputPort("phase_rate")

    def nominal_time(self, s: float, movement: int = 0) -> float:
        """The time (s) since the start of ``movement`` at which the open-loop phase equals s."""
        return canonical.phase_time(float(s), self.tau_of(movement), self._alpha_s)

    def _movement_id(self, context) -> float:
        return float(self._movement.Eval(context)[0]) if self._movement.HasValue(context) else 0.0

    def _current(self, context) -> tuple[float, bool]:
        """(s of the step that starts now, whether it is the first step of a new movement)."""
        s, movement = context.get_discrete_state(self._state_index).get_value().copy()
        restarting = self._movement_id(context) != movement
        return (1.0 if restarting else float(s)), restarting

    def squared_error(self, context) -> float:
        """|e|² (m²) between the desired and the measured pose; 0 when either is unconnected."""
        if not (self._desired.HasValue(context) and self._measured.HasValue(context)):
            return 0.0
        X_d, X = self._desired.Eval(context), self._measured.Eval(context)
        position = X_d.translation() - X.translation()
        angle = _rotation_angle(X_d.rotation().matrix(), X.rotation().matrix())
        return float(position @ position + (self._rotation_length * angle) ** 2)

    def _decay(self, context, restarting: bool) -> float:
        """ṡ / s (1/s) of the current step."""
        # A restarting movement has no desired pose of its own yet: no coupling on its first step.
        gain = self.error_gain_of(self._movement_id(context))
        coupling = 0.0 if (restarting or gain == 0.0) else gain * self.squared_error(context)
        return -self._alpha_s / (self.tau_of(self._movement_id(context)) * (1.0 + coupling))

    def _rate(self, context, s: float, restarting: bool) -> float:
        return self._decay(context, restarting) * s

    def _update(self, context, discrete_state) -> None:
        s, restarting = self._current(context)
        # The floor keeps s (and ṡ / s downstream) finite long after the movement ended.
        s_next = max(s * np.exp(self._decay(context, restarting) * self._dt), PHASE_FLOOR)
        discrete_state.get_mutable_vector(self._state_index).SetFromVector([s_next, self._movement_id(context)])

    def _calc_phase(self, context, output: BasicVector) -> None:
        output.SetAtIndex(0, context.get_discrete_state(self._state_index).get_value()[0])

    def _calc_movement(self, context, output: BasicVector) -> None:
        output.SetAtIndex(0, context.get_discrete_state(self._state_index).get_value()[1])

    def _calc_rate(self, context, output: BasicVector) -> None:
        s, restarting = self._current(context)
        output.SetAtIndex(0, self._rate(context, s, restarting))
