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
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..math import quaternion as quat

#: Peak of the minimum-jerk velocity profile, in units of distance / duration.
_MINIMUM_JERK_PEAK = 1.875
#: Floors of the allowed values (5 mm, 2°), so that a nearly still quantity plus the reproduction
#: error (a few tenths of a degree on real shapes) does not alarm.
_FLOOR_M, _FLOOR_RAD = 5e-3, np.radians(2.0)


class GeneralizationWarning(UserWarning):
    """A generalization left the demonstrated envelope (see :mod:`edmps_drake.dmp.quality`)."""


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
    def of(cls, t: np.ndarray, position: np.ndarray, quaternion: np.ndarray, theta: np.ndarray
           ) -> "DemonstrationEnvelope":
        """From a demonstration's times ``(M,)``, positions ``(M, 3)``, quaternions ``(M, 4)`` and θ ``(M,)``."""
        dt = np.diff(t)
        steps = np.linalg.norm(np.diff(position, axis=0), axis=-1)
        turns = quat.angular_distance(quaternion[1:], quaternion[:-1])   # any signs: demonstrations
        return cls(float(steps.sum()), float((steps / dt).max()), float(turns.sum()), float((turns / dt).max()),
                   float(np.ptp(theta)), float(t[-1] - t[0]))

    def to_array(self) -> np.ndarray:
        return np.array([self.path_length, self.peak_speed, self.rotation_path, self.peak_angular_speed,
                         self.theta_range, self.tau])

    @classmethod
    def from_array(cls, values: np.ndarray) -> "DemonstrationEnvelope":
        return cls(*(float(v) for v in np.asarray(values, dtype=float).reshape(6)))


_QUANTITIES = ("path length", "peak speed", "rotation path", "peak angular speed", "θ range")


@dataclass(frozen=True)
class GeneralizationQuality:
    """Quality summary of B generalizations, every field ``(B,)`` (a scalar array for one).

    ``*_ratio`` fields: the generalization's value over the demonstration's
    (NaN where the demonstration's is 0).
    ``envelope_ratio``: the largest value over what the demonstration plus the
    change of start and goal allow (module doc); ``worst``: which quantity it
    is; ``within_envelope``: ``envelope_ratio <= factor``.
    """

    path_length_ratio: np.ndarray
    peak_speed_ratio: np.ndarray
    rotation_path_ratio: np.ndarray
    peak_angular_speed_ratio: np.ndarray
    theta_range_ratio: np.ndarray
    envelope_ratio: np.ndarray
    worst: np.ndarray
    within_envelope: np.ndarray
    factor: float
    hint: str = ""

    def __getitem__(self, index) -> "GeneralizationQuality":
        fields = {name: getattr(self, name)[index] for name in self.__dataclass_fields__
                  if name not in ("factor", "hint")}
        return GeneralizationQuality(factor=self.factor, hint=self.hint, **fields)

    @classmethod
    def concatenate(cls, parts: list) -> "GeneralizationQuality":
        """One summary of several (chunks of one batch, in order)."""
        if len(parts) == 1:
            return parts[0]
        fields = {name: np.concatenate([getattr(q, name) for q in parts]) for name in cls.__dataclass_fields__
                  if name not in ("factor", "hint")}
        return cls(factor=parts[0].factor, hint=parts[0].hint, **fields)

    def warning_message(self) -> str | None:
        """One line naming how many results left the envelope and the worst case, or None."""
        outside = ~np.atleast_1d(self.within_envelope)
        if not np.any(outside):
            return None
        ratio = np.atleast_1d(self.envelope_ratio)
        worst = int(np.argmax(ratio))
        return (f"{int(outside.sum())} of {outside.size} generalization(s) leave the demonstrated envelope: "
                f"the {np.atleast_1d(self.worst)[worst]} of goal {worst} is {ratio[worst]:.1f}x what the "
                f"demonstration plus the change of start and goal need (limit {self.factor}x); the goal is "
                f"outside what the demonstration supports: check the goal and its orientation branch"
                f"{self.hint}")


def assess(envelope: DemonstrationEnvelope, dt: float, tau: float, position: np.ndarray,
           quaternion: np.ndarray, theta: np.ndarray, position_change: np.ndarray,
           rotation_change: np.ndarray, theta_change: np.ndarray, factor: float, hint: str = ""
           ) -> GeneralizationQuality:
    """The :class:`GeneralizationQuality` of generalizations on one grid.

    Args:
        envelope: the demonstration's figures.
        dt, tau: the grid's step and the movement duration (s).
        position ``(B, M, 3)``, quaternion ``(B, M, 4)``, theta ``(B, M)``: the generalizations.
        position_change ``(B,)`` m, rotation_change ``(B,)`` rad, theta_change ``(B,)`` rad:
            |Δgoal - Δstart| of each, against the demonstration.
        factor: the envelope factor.
        hint: what the warning adds as the fix (e.g. another formulation).
    """
    path, peak = _path_and_peak(position, dt)
    rotation, angular_peak = _rotation_path_and_peak(quaternion, dt)
    theta_range = np.ptp(theta, axis=1)
    measured = np.stack([path, peak, rotation, angular_peak, theta_range])
    demo = np.array([envelope.path_length, envelope.peak_speed, envelope.rotation_path,
                     envelope.peak_angular_speed, envelope.theta_range])[:, None]
    time_scale = envelope.tau / tau
    allowed = np.stack([
        np.maximum(envelope.path_length + position_change, _FLOOR_M),
        np.maximum(envelope.peak_speed * time_scale + _MINIMUM_JERK_PEAK * position_change / tau, _FLOOR_M / tau),
        np.maximum(envelope.rotation_path + rotation_change, _FLOOR_RAD),
        np.maximum(envelope.peak_angular_speed * time_scale + _MINIMUM_JERK_PEAK * rotation_change / tau,
                   _FLOOR_RAD / tau),
        np.maximum(envelope.theta_range + theta_change, _FLOOR_RAD),
    ])
    # Relative to a demonstration that does not move in a quantity the ratio is undefined (NaN).
    ratios = np.where(demo > 0, measured / np.where(demo > 0, demo, 1.0), np.nan)
    envelope_ratios = measured / allowed
    envelope_ratio = envelope_ratios.max(axis=0)
    worst = np.array(_QUANTITIES)[envelope_ratios.argmax(axis=0)]
    return GeneralizationQuality(*ratios, envelope_ratio, worst, envelope_ratio <= factor, float(factor), hint)
