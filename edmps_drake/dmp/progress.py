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

The measure is the projection on the start-to-goal chord,
ρ_c = (y − y0)·(g − y0) / |g − y0|², taken as far as the movement has come at
most so far and at most to the goal, ρ_c ← max_{t' ≤ t} min(ρ_c(t'), 1):
linear in the samples (noise is not accumulated, a pause holds it), 0 at the
start and 1 at the goal, and never going back, so that a demonstration that
first backs away from its goal (or passes it and returns) does not grow the
offset of a new start again. The chord says how far a movement has come only
as far as the movement runs along it: a loop that returns near its start, or
a bump larger than the net change, has a chord that explains little of it.
So ρ blends the chord's progress with the minimum-jerk profile by the share
of the movement the chord spans, σ = |g − y0| / max_t |y − y0| ∈ (0, 1]:
ρ = σ² ρ_c + (1 − σ²) m(t/τ) — the chord's progress for a movement toward its
goal, the generic profile for a closed one (whose chord would have it arrive
wherever it crosses the plane of its goal; at |g − y0| = 20 % of its extent it
keeps 96 % of the generic profile), and nothing in between jumps.

:func:`progress` measures a path of positions as one vector (the same in
every frame: only the shape across the chord is left to the forcing), and
:func:`rotation_progress` a path of orientations the same way in the log
space at its goal orientation; an EDMP uses the latter for θ and the axis
alike, so that both use up a change of start orientation at the same rate.
Measured against per-coordinate progress (which for a coordinate that moves
steadily toward its goal reduces to the classic per-coordinate scaling, and
collapses a demonstration sent back to its own start), see
``benchmarks/families_starts.py``.
"""

from __future__ import annotations

import numpy as np

from ..math import quaternion as quat


def progress(t: np.ndarray, y: np.ndarray, scale: float = 0.0) -> np.ndarray | None:
    """ρ ``(M,)`` of samples ``y (M, D)`` at times ``t (M,)`` (module doc), or None where nothing moves.

    None (the caller keeps the minimum-jerk profile) when no sample is more
    than ``scale`` (units of y) from the first.
    """
    y = np.asarray(y, dtype=float)
    return _along(np.asarray(t, dtype=float), y - y[0], scale)


def rotation_progress(t: np.ndarray, q: np.ndarray) -> np.ndarray | None:
    """ρ ``(M,)`` of unit quaternions ``q (M, 4)`` [w, x, y, z] at times ``t (M,)``, or None where it does not turn.

    Measured on e(t) = θ(t) v(t) of q_g* ⊗ q(t), the log at the goal
    orientation (e = 0 at the goal): the chord is e(τ) - e(0) = -e0 and
    σ = |e0| / max_t |e(t) - e0| (module doc). A path that goes further than
    240° from its goal (a turn of 361° passes a full turn from it, where the
    log's axis is undefined) is measured by the angle it has turned so far.
    """
    q = np.asarray(q, dtype=float)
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
        # Beyond (a turn of 361° passes a full turn from its goal, where the log's axis is
        # undefined and e swings about it): the turned angle so far is the progress.
        steps = quat.angular_distance(q[:-1], q[1:])
        return np.concatenate([[0.0], np.cumsum(steps)]) / steps.sum()
    return _along(np.asarray(t, dtype=float), e - e[0], 1e-9)


def _along(t: np.ndarray, d: np.ndarray, scale: float) -> np.ndarray | None:
    """ρ ``(M,)`` of displacements from the start ``d (M, D)`` (d[0] = 0), see the module doc."""
    reach = np.sqrt(np.einsum("ij,ij->i", d, d))
    extent = float(reach.max())
    if extent <= max(scale, 1e-12):
        return None
    chord = d[-1]
    generic = _minimum_jerk(t)
    length2 = float(chord @ chord)
    if length2 <= (1e-12 * extent) ** 2:
        return generic
    along = np.maximum.accumulate(np.minimum(d @ (chord / length2), 1.0))
    weight = length2 / extent**2  # σ²
    return weight * along + (1.0 - weight) * generic


def _minimum_jerk(t: np.ndarray) -> np.ndarray:
    """m(t/τ) ``(M,)`` over the samples' span."""
    u = (t - t[0]) / (t[-1] - t[0])
    return u * u * u * (10.0 + u * (-15.0 + 6.0 * u))
