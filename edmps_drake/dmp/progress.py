"""How far a demonstration has come, 0 at its start and 1 at its goal: the profile of the goal shift.

The scale-free formulation (:mod:`transformation`) moves a rollout by the
change of start and goal along a profile ρ(t): (Δg − Δy0)·ρ(t) on top of the
demonstrated path. ``shift_profile="minimum_jerk"`` takes a generic
ρ = m(t/τ); ``"demonstrated"`` takes the demonstration's own progress, so
that a change of start is used up where the demonstration has come close to
its goal: a demonstration that covers its distance in the first third and
then spends two thirds of its time on a careful approach has the start
offset gone after the first third, not at τ. A rollout from a new start then
runs the demonstrated motion with the demonstrated timing, and converges on
the demonstrated approach where the demonstration itself arrives.

The measure (:func:`progress`, ``(M,)`` from samples ``(M, D)``) is the
projection on the start-to-goal chord, ρ_c = (y − y0)·(g − y0) / |g − y0|²:
linear in the samples (noise is not accumulated, a pause holds it), 0 at the
start and 1 at the goal, and the shape left to the forcing is the deviation
across the chord. The chord says how far a movement has come only as far as
the movement runs along it: a loop that returns near its start, or a bump
larger than the net change, has a chord that explains little of it. So ρ
blends the chord's progress with the minimum-jerk profile by the share of the
movement the chord spans, σ = |g − y0| / max_t |y − y0| ∈ (0, 1]:
ρ = σ² ρ_c + (1 − σ²) m(t/τ) — the chord's progress for a movement toward its
goal, the generic profile for a closed one, and nothing in between jumps
(ρ_c itself reaches 1/σ where a movement swings out, so σ² keeps its part
within σ).
The arc length and the distance to the goal are available for comparison
(``measure``); the arc length accumulates sensor noise, the distance is not
monotone where a movement swings out.

:func:`rotation_progress` measures a path of orientations the same way in
the log space at its goal orientation; an EDMP uses it for both θ and the
axis, so that both use up a change of start orientation at the same rate.
"""
from __future__ import annotations

import numpy as np

from ..math import quaternion as quat

MEASURES = ("chord", "arc", "distance")


def progress(t: np.ndarray, y: np.ndarray, measure: str = "chord", scale: float = 0.0) -> np.ndarray | None:
    """ρ ``(M,)`` of samples ``y (M, D)`` at times ``t (M,)`` (module doc), or None where nothing moves.

    None (the caller keeps the minimum-jerk profile) when no sample is more
    than ``scale`` (units of y) from the first.
    """
    y = np.asarray(y, dtype=float)
    return _along(np.asarray(t, dtype=float), y - y[0], measure, scale)


def rotation_progress(t: np.ndarray, q: np.ndarray, measure: str = "chord") -> np.ndarray | None:
    """ρ ``(M,)`` of unit quaternions ``q (M, 4)`` [w, x, y, z] at times ``t (M,)``, or None where it does not turn.

    Measured on e(t) = θ(t) v(t) of q_g* ⊗ q(t), the log at the goal
    orientation (e = 0 at the goal), continuous along the path with θ not
    wrapped: a demonstration that turns 361° has |e0| = 361°, not 1°.
    """
    q = np.asarray(q, dtype=float)
    if measure == "arc":
        steps = quat.angular_distance(q[:-1], q[1:])
        return _along(np.asarray(t, dtype=float), np.concatenate([[0.0], np.cumsum(steps)])[:, None], "chord")
    # From the goal backwards, so that the goal sits on the identity's own cover (e(τ) = 0).
    relative = quat.make_sign_continuous(quat.multiply(quat.conjugate(q[-1]), q)[::-1])
    relative = relative * np.where(relative[0, 0] < 0.0, -1.0, 1.0)
    if relative[:, 0].min() > -0.5:
        # Within 240° of the goal all along: the log map θ/|u|·u, θ = 2 atan2(|u|, w), is
        # continuous on this cover (the fast path; |u| > 0 there except at the goal itself).
        u = relative[:, 1:]
        norm = np.sqrt(np.einsum("ij,ij->i", u, u))
        scale = 2.0 * np.arctan2(norm, relative[:, 0]) / np.where(norm > 1e-300, norm, 1.0)
        e = (np.where(norm > 1e-300, scale, 2.0)[:, None] * u)[::-1]
    else:
        # Beyond (a turn of 361° passes a full turn from its goal): θ continued past 2π.
        try:
            theta, axis = quat.to_angle_axis(relative)
        except ValueError:                  # never leaves the goal orientation: nothing turns
            return None
        e = (theta[:, None] * axis)[::-1]
    return _along(np.asarray(t, dtype=float), e - e[0], measure)


def _along(t: np.ndarray, d: np.ndarray, measure: str, scale: float = 0.0) -> np.ndarray | None:
    """ρ of displacements from the start ``d (M, D)`` (d[0] = 0), see :func:`progress`."""
    reach = np.sqrt(np.einsum("ij,ij->i", d, d))
    extent = float(reach.max())
    if extent <= max(scale, 1e-12):
        return None
    if measure == "arc":
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(d, axis=0), axis=-1))])
        return arc / arc[-1]
    chord = d[-1]
    length = float(reach[-1])
    u = (t - t[0]) / (t[-1] - t[0])
    generic = u * u * u * (10.0 + u * (-15.0 + 6.0 * u))          # minimum jerk, m(t/τ)
    if length < 1e-12 * extent:
        return generic
    if measure == "distance":
        along = 1.0 - np.linalg.norm(d - chord, axis=-1) / length
    else:
        along = d @ (chord / length**2)
    # ρ_c reaches up to 1/share where the movement swings out: weighted by share² its part stays
    # within the share itself, and fades out for a closed movement.
    weight = (length / extent) ** 2
    return weight * along + (1.0 - weight) * generic
