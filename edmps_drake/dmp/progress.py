"""How far a demonstration has come, 0 at its start and 1 at its goal: the profile of the goal shift.

The scale-free formulation (:mod:`transformation`) moves a rollout by the
change of start and goal along a profile ρ(t): (Δg − Δy0)·ρ(t) on top of the
demonstrated path. ``"minimum_jerk"`` takes a generic ρ = m(t/τ);
``"demonstrated"`` takes the demonstration's own progress, so that the start
offset is used up where the demonstration has come close to its goal — a
demonstration that covers its distance in the first third and then spends
two thirds of its time on a careful approach has the offset gone after the
first third, not at τ.

Measures (``(M,)`` from samples ``(M, D)``), each 0 at the first sample and 1
at the last:

- ``"chord"``: the projection on the start-to-goal chord,
  ρ = (y − y0)·(g − y0) / |g − y0|². Linear in the samples (noise is not
  accumulated, a pause holds it), and the shape left to the forcing is the
  deviation perpendicular to the chord.
- ``"arc"``: the travelled path length over the whole (accumulates noise).
- ``"distance"``: 1 − |y − g| / |y0 − g|.

:func:`rotation_progress` is the same for a path of orientations (in the log
space at the goal orientation, angles, and angles to the goal), shared by the
θ and axis systems so that both use up a change of start orientation at the
same rate.
"""
from __future__ import annotations

import numpy as np

from ..math import quaternion as quat

PROGRESS_MEASURES = ("chord", "arc", "distance", "chord_max")
#: A demonstration whose start-to-goal distance is below this fraction of its
#: largest distance from the start has no chord to measure progress along.
_MIN_CHORD_FRACTION = 0.05


def progress(y: np.ndarray, measure: str = "chord", scale: float = 0.0) -> np.ndarray | None:
    """ρ ``(M,)`` of samples ``y (M, D)``, or None where the demonstration has no progress to measure.

    None (the caller falls back to a generic profile) when the path does not
    move by more than ``scale`` (units of y) or, for ``"chord"`` and
    ``"distance"``, when its goal is within 5 % of its extent from its start
    (a closed loop, a coordinate that returns): there the chord is noise.
    """
    y = np.asarray(y, dtype=float)
    chord = y[-1] - y[0]
    extent = float(np.max(np.linalg.norm(y - y[0], axis=-1)))
    if extent <= max(scale, 1e-12):
        return None
    if measure == "arc":
        steps = np.linalg.norm(np.diff(y, axis=0), axis=-1)
        arc = np.concatenate([[0.0], np.cumsum(steps)])
        return arc / arc[-1]
    length = float(np.linalg.norm(chord))
    if length < _MIN_CHORD_FRACTION * extent:
        return None
    if measure == "distance":
        return 1.0 - np.linalg.norm(y - y[-1], axis=-1) / length
    if measure == "chord_max":
        return np.maximum.accumulate((y - y[0]) @ chord / length**2)
    return (y - y[0]) @ chord / length**2


def rotation_progress(q: np.ndarray, measure: str = "chord") -> np.ndarray | None:
    """ρ ``(M,)`` of unit quaternions ``q (M, 4)`` [w, x, y, z] (module doc), or None where it does not turn.

    ``"chord"`` and ``"distance"`` are measured in the log space at the goal orientation,
    e(t) = log(q_g* ⊗ q(t)) (e = 0 at the goal, continuous along the path): ρ = 1 − e·e0/|e0|²
    and 1 − |e|/|e0|.
    """
    q = np.asarray(q, dtype=float)
    if measure == "arc":
        steps = quat.angular_distance(q[:-1], q[1:])
        if steps.sum() < 1e-9:
            return None
        arc = np.concatenate([[0.0], np.cumsum(steps)])
        return arc / arc[-1]
    relative = quat.multiply(quat.conjugate(q[-1]), q)[::-1]
    relative = quat.make_sign_continuous(relative * np.sign(relative[0, 0] + 1e-300))[::-1]
    e = quat.to_rotation_vector(relative)
    e0 = e[0]
    start = float(np.linalg.norm(e0))
    extent = float(np.max(np.linalg.norm(e - e0, axis=-1)))
    if extent < 1e-9 or start < _MIN_CHORD_FRACTION * extent:
        return None
    if measure == "distance":
        return 1.0 - np.linalg.norm(e, axis=-1) / start
    if measure == "chord_max":
        return np.maximum.accumulate(1.0 - e @ e0 / start**2)
    return 1.0 - e @ e0 / start**2
