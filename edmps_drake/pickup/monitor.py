"""A simulator monitor that stops a run by name when the plant's state is non-finite or the arm leaves
its joint limits (a push that throws the arm), before SceneGraph or the report meet the garbage."""

from __future__ import annotations

import math
from typing import Optional, Sequence

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import EventStatus

#: How far (rad) a joint may pass its position limit before the run is stopped: the discrete solver
#: models a limit as a stiff constraint, which a hard contact presses a little beyond.
POSITION_TOLERANCE = 0.05
#: A joint may turn at most this far (rad) in one plant step before the run is stopped: beyond it the
#: discrete solver no longer resolves the motion (and no motor turns that fast). The simulated arm has no
#: velocity limiter (a real Panda's reflex would stop it at its rated speed): a 300 N push during a hold
#: drives joints 3 and 5 to 21-32x their rated speed (about 0.09 rad a 2 ms step) and the controller still
#: brings the hand back, while a 10^9 N push reaches 100-1200x (0.4-5 rad a step) in one step. Passing the
#: rated speed is recorded (``first_over_speed_s``, ``peak_speed_ratio``), not a failure.
MAX_STEP_ANGLE = 0.25


class ArmStateMonitor:
    """``Simulator.set_monitor(ArmStateMonitor(plant, arm))``: called after every step.

    Returns ``EventStatus.ReachedTermination`` (the simulator returns early from ``AdvanceTo``) with a
    message naming the first problem it finds, which it also keeps in :attr:`failure`:

    - a non-finite position or velocity of the plant (any body): ``"non-finite plant state (position
      of bottle_blue_qw, ...) at 12.34 s"``;
    - an arm joint beyond its position limit by more than ``position_tolerance`` (rad): ``"arm joint 4
      beyond its position limit (-3.2000 rad, limit -3.0718) at 12.34 s"``;
    - an arm joint faster than ``velocity_factor`` times its velocity limit (default: as fast as
      :data:`MAX_STEP_ANGLE` per plant step): ``"arm joint 2 beyond its velocity limit (140.10 rad/s,
      limit 2.17 x 57.5) at 12.34 s"``.

    Joints are numbered 1-7 as the Panda's ``panda_joint1..7``. The check reads the plant's state
    once per step (a few microseconds), vectorized.
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        arm_model,
        *,
        position_tolerance: Optional[float] = None,
        velocity_factor: Optional[float] = None,
        joint_names: Optional[Sequence[str]] = None,
    ):
        """``position_tolerance`` (rad, default :data:`POSITION_TOLERANCE`), ``velocity_factor`` (default:
        :data:`MAX_STEP_ANGLE` per ``plant.time_step()``, per joint, over its rated speed); ``joint_names``: the arm joints to watch (default: every 1-dof joint
        of ``arm_model``, in order)."""
        position_tolerance = POSITION_TOLERANCE if position_tolerance is None else float(position_tolerance)
        if not (np.isfinite(position_tolerance) and position_tolerance >= 0.0):
            raise ValueError(f"position_tolerance must be a non-negative angle in rad; got {position_tolerance!r}")
        if velocity_factor is not None and not (np.isfinite(velocity_factor) and velocity_factor > 0.0):
            raise ValueError(
                f"velocity_factor must be a positive multiple of the velocity limits; got {velocity_factor!r}"
            )
        self._plant = plant
        joints = [
            plant.get_joint(j) for j in plant.GetJointIndices(arm_model) if plant.get_joint(j).num_positions() == 1
        ]
        if joint_names is not None:
            by_name = {j.name(): j for j in joints}
            joints = [by_name[n] for n in joint_names]
        self._names = [j.name() for j in joints]
        n = len(joints)
        self._rated_lower = np.array([j.position_lower_limits()[0] for j in joints])
        self._rated_upper = np.array([j.position_upper_limits()[0] for j in joints])
        self._speed = np.array([j.velocity_upper_limits()[0] for j in joints])
        if velocity_factor is None:
            # The speed at which a joint turns MAX_STEP_ANGLE in one step, over its rated speed.
            step = plant.time_step() if plant.time_step() > 0.0 else 1e-3
            self._factor = MAX_STEP_ANGLE / step / np.where(np.isfinite(self._speed), self._speed, np.inf)
        else:
            self._factor = np.full(len(joints), float(velocity_factor))
        # One vectorized test per step: r = |x[index] - centre| / half, over the arm's positions (centre and
        # half-width of the rated range) then velocities (0 and the rated speed); r > 1 is beyond a rated
        # limit, r > stop beyond the stop bar (the position tolerance, the velocity factor).
        self._index = np.concatenate(
            [
                [j.position_start() for j in joints],
                plant.num_positions() + np.array([j.velocity_start() for j in joints]),
            ]
        )
        # A joint without a finite limit is not tested on it (r stays 0).
        limited = np.isfinite(np.concatenate([self._rated_upper - self._rated_lower, self._speed]))
        half = np.where(limited[:n], 0.5 * (self._rated_upper - self._rated_lower), 1.0)
        self._centre = np.concatenate(
            [np.where(limited[:n], 0.5 * (self._rated_upper + self._rated_lower), 0.0), np.zeros(n)]
        )
        self._inverse_half = np.where(
            limited, 1.0 / np.concatenate([half, np.where(limited[n:], self._speed, 1.0)]), 0.0
        )
        self._stop = np.concatenate([(half + position_tolerance) / half, self._factor])
        self._n = n
        self._state_names = None
        self._root = self._plant_context = None
        #: The message of the first failure, None while the run is healthy.
        self.failure: Optional[str] = None
        # Largest r seen so far, per arm position and velocity.
        self._peak = np.zeros(2 * n)
        #: When (s) each arm joint first moved faster than its rated velocity limit (NaN: never);
        #: below the stop bar that is recorded, not a failure.
        self.first_over_speed_s = np.full(n, np.nan)

    @property
    def peak_speed_ratio(self) -> np.ndarray:
        """Largest |v| / rated velocity limit seen so far, per arm joint."""
        return self._peak[self._n :].copy()

    @property
    def peak_limit_excursion(self) -> np.ndarray:
        """Farthest (rad) each arm joint went beyond its rated position limit so far (0: never)."""
        half = np.nan_to_num(0.5 * (self._rated_upper - self._rated_lower), posinf=0.0)
        return np.maximum(self._peak[: self._n] - 1.0, 0.0) * half

    def __call__(self, root_context) -> EventStatus:
        if root_context is not self._root:  # the simulator passes the same root context every step
            self._root, self._plant_context = root_context, self._plant.GetMyContextFromRoot(root_context)
        message = self.check(self._plant.GetPositionsAndVelocities(self._plant_context), root_context.get_time())
        if message is None:
            return EventStatus.Succeeded()
        self.failure = message
        return EventStatus.ReachedTermination(self._plant, message)

    def check(self, x: np.ndarray, time: float) -> Optional[str]:
        """The failure message for plant state ``x`` (positions then velocities) at ``time`` s, or None."""
        if not math.isfinite(x.sum()):
            bad = np.flatnonzero(~np.isfinite(x))
            names = self._state_name_list()
            listed = ", ".join(names[i] for i in bad[:3]) + (", ..." if len(bad) > 3 else "")
            return f"non-finite plant state ({listed}) at {time:.2f} s"
        ratio = np.abs(x[self._index] - self._centre)
        ratio *= self._inverse_half
        np.maximum(self._peak, ratio, out=self._peak)
        if ratio.max() <= 1.0:  # the common case: everything within its rated limits
            return None
        n = self._n
        over = (ratio[n:] > 1.0) & np.isnan(self.first_over_speed_s)
        self.first_over_speed_s[over] = time
        beyond = np.flatnonzero(ratio > self._stop)
        if len(beyond) == 0:
            return None
        k = int(beyond[0])
        value = x[self._index[k]]
        if k < n:
            rated = self._rated_lower[k] if value < self._centre[k] else self._rated_upper[k]
            return f"arm joint {k + 1} beyond its position limit ({value:.4f} rad, limit {rated:.4f}) at {time:.2f} s"
        k -= n
        return (
            f"arm joint {k + 1} beyond its velocity limit ({value:.2f} rad/s, limit {self._speed[k]:.2f} "
            f"x {self._factor[k]:.3g}) at {time:.2f} s"
        )

    def _state_name_list(self) -> list:
        if self._state_names is None:
            self._state_names = [*self._plant.GetPositionNames(), *self._plant.GetVelocityNames()]
        return self._state_names
