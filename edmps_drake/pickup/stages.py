"""The stage primitive of the pick-up: a straight minimum-jerk pose motion driven by the canonical system's
phase (not by the clock), and the arrival test every stage hands over on."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from edmps_drake.dmp import canonical
from edmps_drake.math import quaternion as quat
from edmps_drake.reference import minimum_jerk_with_derivatives

#: A stage has arrived when the measured hand is this close to the stage's goal (m) ...
ARRIVAL_POSITION = 2e-3
#: ... and turned this little from it (rad) ...
ARRIVAL_ANGLE = np.radians(1.0)
#: ... and moves slower than this (m/s), once its phase has run out.
ARRIVAL_SPEED = 0.01


def nominal_progress(phase: float, phase_rate: float, alpha_s: float) -> tuple[float, float]:
    """(u, u̇ (1/s)): the stage's nominal progress u = clip(-ln(s)/α_s, 0, 1) and its rate.

    Without coupling s = exp(-α_s t/τ), so u = t/τ: the phase is the stage's clock. Phase stopping
    slows ṡ and with it u̇ = -ṡ/(α_s s) — a held-back hand holds the stage back. Past u = 1 the
    rate is 0 (the motion has ended; the phase still decays).
    """
    s = max(float(phase), canonical.PHASE_MIN)
    u = canonical.phase_time(s, 1.0, alpha_s)
    if u >= 1.0:
        return 1.0, 0.0
    return max(u, 0.0), -float(phase_rate) / (alpha_s * s)


def phase_ran_out(phase: float, alpha_s: float) -> bool:
    """Whether the nominal progress has reached 1 (s <= exp(-α_s))."""
    return bool(nominal_progress(phase, 0.0, alpha_s)[0] >= 1.0)


@dataclass(frozen=True)
class StagePrimitive:
    """From pose (p0, q0) to (p1, q1), straight and along the geodesic, minimum-jerk in the progress u.

    The goal may move between samples (a live goal): the primitive is re-made with it at every
    update; its rate of change is left out of the twist (the goal is low-pass filtered, slow).
    """

    p0: np.ndarray
    q0: np.ndarray
    p1: np.ndarray
    q1: np.ndarray

    def __post_init__(self) -> None:
        # The rotation is read by pose and rates alike: computed once per primitive.
        q1 = self.q1 if self.q1 @ self.q0 >= 0.0 else -self.q1  # the short way round
        object.__setattr__(self, "_rotation", quat.to_rotation_vector(quat.multiply(q1, quat.conjugate(self.q0))))

    def pose(self, u: float) -> tuple[np.ndarray, np.ndarray]:
        """(position (3,) m, quaternion (4,)) at progress u in [0, 1]."""
        sigma = minimum_jerk_with_derivatives(float(u))[0]
        q = quat.multiply(quat.from_rotation_vector(sigma * self._rotation), self.q0)
        return self.p0 + sigma * (self.p1 - self.p0), q

    def rates(self, u: float, u_rate: float) -> tuple[np.ndarray, np.ndarray]:
        """(twist [ω; v] (6,), acceleration [ω̇; a] (6,)) at progress u moving at u̇ (1/s).

        Chain rule: σ̇ = σ'(u) u̇, σ̈ = σ''(u) u̇² (u̇ is constant over a movement step: the
        canonical system holds ṡ/s over it).
        """
        _, d1, d2 = minimum_jerk_with_derivatives(float(u))
        sigma_dot, sigma_ddot = d1 * u_rate, d2 * u_rate**2
        rotation, dp = self._rotation, self.p1 - self.p0
        return (
            np.concatenate([rotation * sigma_dot, dp * sigma_dot]),
            np.concatenate([rotation * sigma_ddot, dp * sigma_ddot]),
        )


def pose_distance(p_a, q_a, p_b, q_b) -> tuple[float, float]:
    """(distance (m), angle (rad)) between two poses (quaternions of either sign)."""
    return (
        float(np.linalg.norm(np.asarray(p_a) - np.asarray(p_b))),
        float(quat.angular_distance(np.asarray(q_a, float), np.asarray(q_b, float))),
    )


def arrived(hand_p, hand_q, hand_speed: float, goal_p, goal_q) -> bool:
    """Whether the measured hand is on the goal and at rest: within :data:`ARRIVAL_POSITION` /
    :data:`ARRIVAL_ANGLE` of it and slower than :data:`ARRIVAL_SPEED`."""
    distance, angle = pose_distance(hand_p, hand_q, goal_p, goal_q)
    return bool(distance <= ARRIVAL_POSITION and angle <= ARRIVAL_ANGLE and hand_speed < ARRIVAL_SPEED)


#: A bottle is in the hand while its cap's grasp frame is this close to the hand's (m); further away
#: it has been dropped (the check runs every tick from closure to release).
IN_HAND_DISTANCE = 0.03
#: The fingers have stopped (on the cap, or on nothing) once the gap changes slower than this (m/s).
FINGER_STALL_SPEED = 5e-3
#: The fingers are on the cap when the gap is within this of the cap's width (m).
CAP_WIDTH_TOLERANCE = 0.01
