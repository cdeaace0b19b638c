"""Variable impedance over the phase: a StiffnessSchedule as a Drake system."""

from __future__ import annotations

from typing import Optional, Sequence

import numpy as np

from pydrake.systems.framework import BasicVector, LeafSystem

from edmps_drake.learning.stiffness import StiffnessSchedule
from edmps_drake.systems.robot.impedance_controller import DEFAULT_STIFFNESS


class StiffnessScheduler(LeafSystem):
    """Looks up the diagonal stiffness at the phase it receives.

    .. pydrake_system::

        name: StiffnessScheduler
        input_ports:
        - phase
        output_ports:
        - stiffness

    - ``phase`` (1): s, dimensionless (connect a :class:`CanonicalSystem`:
      when phase stopping slows the movement, the stiffness follows the phase,
      not the clock).
    - ``stiffness`` (6): [k_rot (N·m/rad); k_trans x, y, z (N/m)], the order
      of ``StiffnessSchedule.at`` and of ``CartesianImpedanceController``'s
      ``stiffness`` input. The rotational gains are about the axes the schedule
      was learned in (the skill's reference orientation): give the controller
      that frame as its ``stiffness_frame``.

    With a schedule the values are ``schedule.at(s)`` (piecewise linear,
    clamped outside its phase range); without one they are the constant
    ``stiffness``, which lets a diagram keep the same wiring with variable and
    constant impedance. The damping is not scheduled: the controller computes
    it from the stiffness and the arm's task-space inertia.
    """

    def __init__(self, schedule: Optional[StiffnessSchedule] = None, *, stiffness: Sequence[float] = DEFAULT_STIFFNESS):
        """Constructs the scheduler.

        Args:
            schedule: the learned schedule, or None for constant values.
            stiffness: the constant 6-vector used when ``schedule`` is None.
        """
        LeafSystem.__init__(self)
        if schedule is not None and not isinstance(schedule, StiffnessSchedule):
            raise ValueError(f"schedule must be a StiffnessSchedule or None; got {type(schedule).__name__}")
        self._schedule = schedule
        self._stiffness = _six("stiffness", stiffness)
        self._phase = self.DeclareVectorInputPort("phase", 1)
        self.DeclareVectorOutputPort("stiffness", 6, self._calc_stiffness, prerequisites_of_calc={self._phase.ticket()})

    @property
    def schedule(self) -> Optional[StiffnessSchedule]:
        return self._schedule

    def get_phase_input_port(self):
        return self._phase

    def get_stiffness_output_port(self):
        return self.GetOutputPort("stiffness")

    def _calc_stiffness(self, context, output: BasicVector) -> None:
        if self._schedule is None:
            output.SetFromVector(self._stiffness)
        else:
            output.SetFromVector(self._schedule.at(float(self._phase.Eval(context)[0]))[0])


def _six(name: str, value) -> np.ndarray:
    array = np.asarray(value, dtype=float).copy()
    if array.shape != (6,) or not np.all(np.isfinite(array)) or np.any(array < 0.0):
        raise ValueError(f"{name} must be 6 finite non-negative numbers [rot x, y, z; trans x, y, z]; got {value!r}")
    return array
