"""How far a generalization leaves what the demonstration supports: a summary and a named warning.

A generalized movement should grow only by what the change of start and goal
needs. With the scale-free formulation its path is the demonstrated shape
plus a minimum-jerk transfer of the change, so

    allowed path       = demonstrated path + |change|,
    allowed peak speed = (demonstrated peak speed · τ_demo + 1.875 |change|) / τ

(1.875 is the peak of the minimum-jerk velocity profile), and likewise for the
rotation path (the change measured as the angle between the demonstrated and
the requested start and goal orientations) and the θ range. The *envelope
ratio* is the largest of the five measured/allowed quotients; a result whose
ratio exceeds ``EDMP.envelope_factor`` raises :class:`GeneralizationWarning`
naming the quantity. The ratios relative to the demonstration alone
(``path_length_ratio`` …) are reported as well.

Two checks the envelope cannot make, each with its own warning class (both
are :class:`GeneralizationWarning` subclasses):

- **speed against the demonstration's own.** The envelope grows with the
  change of goal, so a goal 10⁶ m away passes it while moving at 10⁶ m/s.
  ``speed_factor`` and ``angular_speed_factor`` are the peak speeds over the
  demonstrated peaks at the requested duration (times τ_demo / τ; a
  demonstration slower than a minimum-jerk move of 1 cm or 5° over its
  duration counts as that fast); above :data:`SPEED_FACTOR` (10, the peak-step
  bar of the generalization benchmark) :class:`ExcessiveSpeedWarning`.
- **the goal at τ.** ``goal_position_error`` (m) and
  ``goal_orientation_error`` (rad) are the distances of the sample at τ from
  the commanded goal. Every system but the paper's axis system lands on it
  by construction; above :data:`GOAL_TOLERANCE_M` (0.1 mm) or
  :data:`GOAL_TOLERANCE_RAD` (0.05°) :class:`MissedGoalWarning`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..math import quaternion as quat

#: Peak of the minimum-jerk velocity profile, in units of distance / duration.
_MINIMUM_JERK_PEAK = 1.875
#: Floors of the allowed values (5 mm, 2°), so that a nearly still quantity plus the reproduction
#: error (a few tenths of a degree on real shapes) does not alarm.
_FLOOR_M, _FLOOR_RAD = 5e-3, np.radians(2.0)
#: A peak speed or peak angular speed beyond this many times the demonstration's (at the requested
#: duration) raises :class:`ExcessiveSpeedWarning`, whatever the envelope allows.
SPEED_FACTOR = 10.0
#: Floors of the demonstrated peak speeds in that check: a minimum-jerk move of 1 cm / 5° over the
#: demonstration's duration (a demonstration that holds its position still may still be sent a few cm).
_SPEED_FLOOR_M, _SPEED_FLOOR_RAD = 1e-2, np.radians(5.0)
#: Distances from the commanded goal at τ above these raise :class:`MissedGoalWarning`.
GOAL_TOLERANCE_M = 1e-4
GOAL_TOLERANCE_RAD = np.radians(0.05)


class GeneralizationWarning(UserWarning):
    """A generalization left what the demonstration supports (see :mod:`edmps_drake.dmp.quality`)."""


class ExcessiveSpeedWarning(GeneralizationWarning):
    """A generalization moves more than :data:`SPEED_FACTOR` times as fast as its demonstration."""


class MissedGoalWarning(GeneralizationWarning):
    """A generalization is not on its commanded goal at τ."""


def _step_lengths(values: np.ndarray) -> np.ndarray:
    """|x_{k+1} - x_k| ``(B, M - 1)`` of ``values (B, M, D)`` (a sum of squares: cheaper than linalg.norm)."""
    steps = np.diff(values, axis=1)
    squares = steps[..., 0] ** 2
    for d in range(1, values.shape[-1]):
        squares += steps[..., d] ** 2
    return np.sqrt(squares, out=squares)


def _path_and_peak(values: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Path length and largest per-second step of ``values (B, M, D)`` sampled every ``dt`` s."""
    steps = _step_lengths(values)
    return steps.sum(axis=1), steps.max(axis=1) / dt


def _rotation_path_and_peak(quaternions: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Rotation path (rad) and peak angular speed (rad/s) of sign-continuous quaternions ``(B, M, 4)``.

    The angle between neighbours from their chord, 4 arcsin(|q_{k+1} - q_k| / 2):
    exact for sign-continuous unit quaternions, accurate for small steps, and
    without a quaternion product per sample.
    """
    chord = _step_lengths(quaternions)
    steps = 4.0 * np.arcsin(np.minimum(0.5 * chord, 1.0))
    return steps.sum(axis=1), steps.max(axis=1) / dt


@dataclass(frozen=True)
class DemonstrationEnvelope:
    """The demonstration's own figures (the reference of every ratio).

    Path length (m), peak speed (m/s), rotation path (rad), peak angular speed
    (rad/s), θ range (rad) and duration τ (s).
    """

    path_length: float
    peak_speed: float
    rotation_path: float
    peak_angular_speed: float
    theta_range: float
    tau: float

    @classmethod
    def of(
        cls, t: np.ndarray, position: np.ndarray, quaternion: np.ndarray, theta: np.ndarray
    ) -> "DemonstrationEnvelope":
        """From a demonstration's times ``(M,)``, positions ``(M, 3)``, quaternions ``(M, 4)`` and θ ``(M,)``."""
        dt = np.diff(t)
        steps = np.linalg.norm(np.diff(position, axis=0), axis=-1)
        turns = quat.angular_distance(quaternion[1:], quaternion[:-1])  # any signs: demonstrations
        return cls(
            float(steps.sum()),
            float((steps / dt).max()),
            float(turns.sum()),
            float((turns / dt).max()),
            float(np.ptp(theta)),
            float(t[-1] - t[0]),
        )

    def to_array(self) -> np.ndarray:
        return np.array(
            [self.path_length, self.peak_speed, self.rotation_path, self.peak_angular_speed, self.theta_range, self.tau]
        )

    @classmethod
    def from_array(cls, values: np.ndarray) -> "DemonstrationEnvelope":
        return cls(*(float(v) for v in np.asarray(values, dtype=float).reshape(6)))


_QUANTITIES = ("path length", "peak speed", "rotation path", "peak angular speed", "θ range")
_SCALAR_FIELDS = ("factor", "hint", "goal_hint")


@dataclass(frozen=True)
class GeneralizationQuality:
    """Quality summary of B generalizations, every field ``(B,)`` (a scalar array for one).

    ``*_ratio`` fields: the generalization's value over the demonstration's
    (NaN where the demonstration's is 0).
    ``envelope_ratio``: the largest value over what the demonstration plus the
    change of start and goal allow (module doc); ``worst``: which quantity it
    is; ``within_envelope``: ``envelope_ratio <= factor``.
    ``peak_speed`` (m/s), ``peak_angular_speed`` (rad/s): the generalization's;
    ``speed_factor``, ``angular_speed_factor``: them over the demonstrated
    peaks at the requested duration; ``goal_position_error`` (m),
    ``goal_orientation_error`` (rad): the sample at τ against the commanded
    goal (module doc).
    """

    path_length_ratio: np.ndarray
    peak_speed_ratio: np.ndarray
    rotation_path_ratio: np.ndarray
    peak_angular_speed_ratio: np.ndarray
    theta_range_ratio: np.ndarray
    envelope_ratio: np.ndarray
    worst: np.ndarray
    within_envelope: np.ndarray
    peak_speed: np.ndarray
    peak_angular_speed: np.ndarray
    speed_factor: np.ndarray
    angular_speed_factor: np.ndarray
    goal_position_error: np.ndarray
    goal_orientation_error: np.ndarray
    factor: float
    hint: str = ""
    goal_hint: str = ""

    def _scalars(self) -> dict:
        return {"factor": self.factor, "hint": self.hint, "goal_hint": self.goal_hint}

    def __getitem__(self, index) -> "GeneralizationQuality":
        fields = {name: getattr(self, name)[index] for name in self.__dataclass_fields__ if name not in _SCALAR_FIELDS}
        return GeneralizationQuality(**self._scalars(), **fields)

    @classmethod
    def concatenate(cls, parts: list) -> "GeneralizationQuality":
        """One summary of several (chunks of one batch, in order)."""
        if len(parts) == 1:
            return parts[0]
        fields: dict[str, Any] = {
            name: np.concatenate([getattr(q, name) for q in parts])
            for name in cls.__dataclass_fields__
            if name not in _SCALAR_FIELDS
        }
        return cls(**parts[0]._scalars(), **fields)

    def warnings(self) -> list[tuple[type, str]]:
        """(warning class, message) of every check some result fails: the envelope, the speed, the goal at τ."""
        found: list[tuple[type, str]] = []
        for category, message in (
            (GeneralizationWarning, self.warning_message()),
            (ExcessiveSpeedWarning, self.speed_message()),
            (MissedGoalWarning, self.goal_message()),
        ):
            if message is not None:
                found.append((category, message))
        return found

    def speed_message(self) -> str | None:
        """One line naming how many results move beyond :data:`SPEED_FACTOR` × the demonstrated peak, or None."""
        linear, angular = np.atleast_1d(self.speed_factor), np.atleast_1d(self.angular_speed_factor)
        fast = (linear > SPEED_FACTOR) | (angular > SPEED_FACTOR)
        if not np.any(fast):
            return None
        worst = int(np.argmax(np.maximum(linear, angular)))
        if linear[worst] >= angular[worst]:
            what = (
                f"move at {np.atleast_1d(self.peak_speed)[worst]:.3g} m/s, {linear[worst]:.3g}x the "
                "demonstrated peak speed"
            )
        else:
            what = (
                f"turn at {np.degrees(np.atleast_1d(self.peak_angular_speed)[worst]):.3g}°/s, "
                f"{angular[worst]:.3g}x the demonstrated peak angular speed"
            )
        return (
            f"{int(fast.sum())} of {fast.size} generalization(s) move faster than {SPEED_FACTOR:g}x the "
            f"demonstration: goal {worst} would {what} (at the requested duration); the goal is far outside "
            "what the demonstration supports: check its units and its orientation branch, or give the "
            "movement a longer duration"
        )

    def goal_message(self) -> str | None:
        """One line naming how many results are off their goal at τ (module doc), or None."""
        position, rotation = np.atleast_1d(self.goal_position_error), np.atleast_1d(self.goal_orientation_error)
        missed = (position > GOAL_TOLERANCE_M) | (rotation > GOAL_TOLERANCE_RAD)
        if not np.any(missed):
            return None
        worst = int(np.argmax(np.maximum(position / GOAL_TOLERANCE_M, rotation / GOAL_TOLERANCE_RAD)))
        return (
            f"{int(missed.sum())} of {missed.size} generalization(s) miss their goal at τ: goal {worst} by "
            f"{np.degrees(rotation[worst]):.3g}° and {1e3 * position[worst]:.3g} mm (tolerance "
            f"{np.degrees(GOAL_TOLERANCE_RAD):g}°, {1e3 * GOAL_TOLERANCE_M:g} mm){self.goal_hint}"
        )

    def warning_message(self) -> str | None:
        """One line naming how many results left the envelope and the worst case, or None."""
        outside = ~np.atleast_1d(self.within_envelope)
        if not np.any(outside):
            return None
        ratio = np.atleast_1d(self.envelope_ratio)
        worst = int(np.argmax(ratio))
        return (
            f"{int(outside.sum())} of {outside.size} generalization(s) leave the demonstrated envelope: "
            f"the {np.atleast_1d(self.worst)[worst]} of goal {worst} is {ratio[worst]:.1f}x what the "
            f"demonstration plus the change of start and goal need (limit {self.factor}x); the goal is "
            f"outside what the demonstration supports: check the goal and its orientation branch"
            f"{self.hint}"
        )


def assess(
    envelope: DemonstrationEnvelope,
    dt: float,
    tau: float,
    position: np.ndarray,
    quaternion: np.ndarray,
    theta: np.ndarray,
    position_change: np.ndarray,
    rotation_change: np.ndarray,
    theta_change: np.ndarray,
    factor: float,
    hint: str = "",
    goal_position: np.ndarray | None = None,
    goal_quaternion: np.ndarray | None = None,
    goal_hint: str = "",
) -> GeneralizationQuality:
    """The :class:`GeneralizationQuality` of generalizations on one grid.

    Args:
        envelope: the demonstration's figures.
        dt, tau: the grid's step and the movement duration (s).
        position ``(B, M, 3)``, quaternion ``(B, M, 4)``, theta ``(B, M)``: the generalizations up to
            the sample at τ (their last).
        position_change ``(B,)`` m, rotation_change ``(B,)`` rad, theta_change ``(B,)`` rad:
            |Δgoal - Δstart| of each, against the demonstration.
        factor: the envelope factor.
        hint: what the envelope warning adds as the fix (e.g. another formulation).
        goal_position ``(B, 3)`` m, goal_quaternion ``(B, 4)``: the commanded goals (None: not checked).
        goal_hint: what the missed-goal warning adds (e.g. which axis system misses).
    """
    path, peak = _path_and_peak(position, dt)
    rotation, angular_peak = _rotation_path_and_peak(quaternion, dt)
    theta_range = np.ptp(theta, axis=1)
    measured = np.stack([path, peak, rotation, angular_peak, theta_range])
    demo = np.array(
        [
            envelope.path_length,
            envelope.peak_speed,
            envelope.rotation_path,
            envelope.peak_angular_speed,
            envelope.theta_range,
        ]
    )[:, None]
    time_scale = envelope.tau / tau
    allowed = np.stack(
        [
            np.maximum(envelope.path_length + position_change, _FLOOR_M),
            np.maximum(envelope.peak_speed * time_scale + _MINIMUM_JERK_PEAK * position_change / tau, _FLOOR_M / tau),
            np.maximum(envelope.rotation_path + rotation_change, _FLOOR_RAD),
            np.maximum(
                envelope.peak_angular_speed * time_scale + _MINIMUM_JERK_PEAK * rotation_change / tau, _FLOOR_RAD / tau
            ),
            np.maximum(envelope.theta_range + theta_change, _FLOOR_RAD),
        ]
    )
    # Relative to a demonstration that does not move in a quantity the ratio is undefined (NaN).
    ratios = np.where(demo > 0, measured / np.where(demo > 0, demo, 1.0), np.nan)
    envelope_ratios = measured / allowed
    envelope_ratio = envelope_ratios.max(axis=0)
    worst = np.array(_QUANTITIES)[envelope_ratios.argmax(axis=0)]
    # Against the demonstration's own peaks at this duration, floored for a nearly still demonstration.
    floor = _MINIMUM_JERK_PEAK / envelope.tau
    speed_factor = peak / (max(envelope.peak_speed, _SPEED_FLOOR_M * floor) * time_scale)
    angular_speed_factor = angular_peak / (max(envelope.peak_angular_speed, _SPEED_FLOOR_RAD * floor) * time_scale)
    if goal_position is None or goal_quaternion is None:
        goal_position_error = goal_orientation_error = np.zeros(len(position))
    else:
        goal_position_error = np.linalg.norm(position[:, -1] - goal_position, axis=-1)
        goal_orientation_error = quat.angular_distance(quaternion[:, -1], goal_quaternion)
    path_ratio, speed_ratio, rotation_ratio, angular_speed_ratio, theta_ratio = ratios
    return GeneralizationQuality(
        path_ratio,
        speed_ratio,
        rotation_ratio,
        angular_speed_ratio,
        theta_ratio,
        envelope_ratio,
        worst,
        envelope_ratio <= factor,
        peak,
        angular_peak,
        speed_factor,
        angular_speed_factor,
        goal_position_error,
        goal_orientation_error,
        float(factor),
        hint,
        goal_hint,
    )
