"""A simulator monitor that stops a run by name when the plant's state is non-finite or the arm leaves
its joint limits (a push that throws the arm), before SceneGraph or the report meet the garbage."""
from __future__ import annotations

from typing import Optional, Sequence

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import EventStatus

#: How far (rad) a joint may pass its position limit before the run is stopped: the discrete solver
#: models a limit as a stiff constraint, which a hard contact presses a little beyond.
POSITION_TOLERANCE = 0.05
#: A joint's speed may reach this multiple of its rated limit before the run is stopped. The simulated
#: arm has no velocity limiter (a real Panda's reflex would stop it at 1x): a 300 N push during a hold
#: drives the wrist joints to 11x their rated speed and the controller still brings the hand back
#: (0.6 s, joints within their position limits), while a 10^9 N push reaches 100-1200x in one step.
#: Passing 1x is recorded (``first_over_speed_s``), not a failure.
VELOCITY_FACTOR = 20.0


class ArmStateMonitor:
    """``Simulator.set_monitor(ArmStateMonitor(plant, arm))``: called after every step.

    Returns ``EventStatus.ReachedTermination`` (the simulator returns early from ``AdvanceTo``) with a
    message naming the first problem it finds, which it also keeps in :attr:`failure`:

    - a non-finite position or velocity of the plant (any body): ``"non-finite plant state (position
      of bottle_blue_qw, ...) at 12.34 s"``;
    - an arm joint beyond its position limit by more than ``position_tolerance`` (rad): ``"arm joint 4
      beyond its position limit (-3.2000 rad, limit -3.0718) at 12.34 s"``;
    - an arm joint faster than ``velocity_factor`` times its velocity limit: ``"arm joint 2 beyond its
      velocity limit (4.10 rad/s, limit 2.17 x 1.5) at 12.34 s"``.

    Joints are numbered 1-7 as the Panda's ``panda_joint1..7``. The check reads the plant's state
    once per step (a few microseconds), vectorized.
    """

    def __init__(self, plant: MultibodyPlant, arm_model, *, position_tolerance: Optional[float] = None,
                 velocity_factor: Optional[float] = None, joint_names: Optional[Sequence[str]] = None):
        """``position_tolerance`` (rad, default :data:`POSITION_TOLERANCE`), ``velocity_factor`` (default
        :data:`VELOCITY_FACTOR`); ``joint_names``: the arm joints to watch (default: every 1-dof joint
        of ``arm_model``, in order)."""
        position_tolerance = POSITION_TOLERANCE if position_tolerance is None else float(position_tolerance)
        velocity_factor = VELOCITY_FACTOR if velocity_factor is None else float(velocity_factor)
        if not (np.isfinite(position_tolerance) and position_tolerance >= 0.0):
            raise ValueError(f"position_tolerance must be a non-negative angle in rad; got {position_tolerance!r}")
        if not (np.isfinite(velocity_factor) and velocity_factor > 0.0):
            raise ValueError(f"velocity_factor must be a positive multiple of the velocity limits; "
                             f"got {velocity_factor!r}")
        self._plant = plant
        joints = [plant.get_joint(j) for j in plant.GetJointIndices(arm_model)
                  if plant.get_joint(j).num_positions() == 1]
        if joint_names is not None:
            by_name = {j.name(): j for j in joints}
            joints = [by_name[n] for n in joint_names]
        self._names = [j.name() for j in joints]
        self._q = np.array([j.position_start() for j in joints])
        self._v = plant.num_positions() + np.array([j.velocity_start() for j in joints])
        self._rated_lower = np.array([j.position_lower_limits()[0] for j in joints])
        self._rated_upper = np.array([j.position_upper_limits()[0] for j in joints])
        self._lower = self._rated_lower - position_tolerance
        self._upper = self._rated_upper + position_tolerance
        self._speed = np.array([j.velocity_upper_limits()[0] for j in joints])
        self._factor = float(velocity_factor)
        self._max_speed = self._factor * self._speed
        self._state_names = None
        #: The message of the first failure, None while the run is healthy.
        self.failure: Optional[str] = None
        #: Largest |v| / velocity limit seen so far, per arm joint.
        self.peak_speed_ratio = np.zeros(len(joints))
        #: Farthest (rad) each arm joint went beyond its rated position limit so far (0: never).
        self.peak_limit_excursion = np.zeros(len(joints))
        #: When (s) each arm joint first moved faster than its rated velocity limit (NaN: never);
        #: below the stop bar that is recorded, not a failure.
        self.first_over_speed_s = np.full(len(joints), np.nan)

    def __call__(self, root_context) -> EventStatus:
        plant_context = self._plant.GetMyContextFromRoot(root_context)
        x = self._plant.GetPositionsAndVelocities(plant_context)
        message = self.check(x, root_context.get_time())
        if message is None:
            return EventStatus.Succeeded()
        self.failure = message
        return EventStatus.ReachedTermination(self._plant, message)

    def check(self, x: np.ndarray, time: float) -> Optional[str]:
        """The failure message for plant state ``x`` (positions then velocities) at ``time`` s, or None."""
        if not np.isfinite(x.sum()):
            bad = np.flatnonzero(~np.isfinite(x))
            names = self._state_name_list()
            listed = ", ".join(names[i] for i in bad[:3]) + (", ..." if len(bad) > 3 else "")
            return f"non-finite plant state ({listed}) at {time:.2f} s"
        q, v = x[self._q], x[self._v]
        ratio = np.abs(v) / self._speed
        np.maximum(self.peak_speed_ratio, ratio, out=self.peak_speed_ratio)
        np.maximum(self.peak_limit_excursion, np.maximum(self._rated_lower - q, q - self._rated_upper),
                   out=self.peak_limit_excursion)
        over = (ratio > 1.0) & np.isnan(self.first_over_speed_s)
        if over.any():
            self.first_over_speed_s[over] = time
        low, high = q < self._lower, q > self._upper
        if low.any() or high.any():
            k = int(np.flatnonzero(low | high)[0])
            rated = self._rated_lower[k] if low[k] else self._rated_upper[k]
            return (f"arm joint {k + 1} beyond its position limit ({q[k]:.4f} rad, limit {rated:.4f}) "
                    f"at {time:.2f} s")
        fast = np.abs(v) > self._max_speed
        if fast.any():
            k = int(np.flatnonzero(fast)[0])
            return (f"arm joint {k + 1} beyond its velocity limit ({v[k]:.2f} rad/s, limit {self._speed[k]:.2f} "
                    f"x {self._factor:g}) at {time:.2f} s")
        return None

    def _state_name_list(self) -> list:
        if self._state_names is None:
            self._state_names = [*self._plant.GetPositionNames(), *self._plant.GetVelocityNames()]
        return self._state_names
