"""The reference orientation relative to which an EDMP learns θ and v.

q = q_ref ⊗ [cos θ/2, sin θ/2 v] has two singular places: θ ≈ 0, where the
axis v is undefined (it is noise and may jump), and θ ≈ π, where θv flips
between v and -v. A demonstration in the world frame can pass either (the
R-LASA shapes all end at the identity, θ = 0). The reference chosen here puts
the demonstrated orientations near θ = 90°: the chordal mean of the samples,
turned by 90° about an axis across their main spread, so the spread moves θ
and v the least.

That choice suits a spread of up to a half turn (human reaches). A single
demonstration may turn further (a full turn about one axis): relative to any
fixed reference its θ then passes π while the axis sweeps around, where in
the world frame the axis simply stands still. :func:`choose_edmp_reference`
therefore keeps the world frame when its decomposition is the calmer one and
is well-defined at the start and the goal.
"""
from __future__ import annotations

import numpy as np

from ..math import quaternion as quat
from ..math import sphere


def choose_reference_orientation(quaternions: np.ndarray) -> np.ndarray:
    """q_ref ``(4,)`` for sample orientations ``(N, 4)`` (module doc)."""
    q = np.asarray(quaternions, dtype=float)
    mean = np.linalg.eigh(q.T @ q)[1][:, -1]              # chordal mean: principal eigenvector
    relative = quat.multiply(quat.conjugate(mean), q)
    relative *= np.where(relative[:, :1] < 0.0, -1.0, 1.0)
    spread = quat.to_rotation_vector(relative)
    if np.abs(spread).max() > 1e-9:
        main = np.linalg.svd(spread - spread.mean(0), full_matrices=False)[2][0]
    else:
        main = np.array([1.0, 0.0, 0.0])
    offset_axis = sphere.perpendicular(main)
    return quat.multiply(mean, quat.from_rotation_vector(-0.5 * np.pi * offset_axis))


#: A reference must keep θ at the start and the goal this far from 0 (mod 2π), where the axis of a
#: new start or goal is undefined, and the axis path this far from the antipode of its goal axis,
#: where the tangent-plane axis system loses accuracy.
_THETA_MARGIN = np.radians(10.0)
#: Samples the automatic choice looks at (every k-th, and the last).
_CHOICE_SAMPLES = 100
_ANTIPODE_MARGIN = np.radians(30.0)


def frame_margins(theta: np.ndarray, axis: np.ndarray) -> tuple[float, float]:
    """(θ margin, antipode margin) in rad of a decomposition θ ``(M,)``, v ``(M, 3)``.

    The θ margin is how far θ at the start and the goal keeps from 0 (mod 2π);
    the antipode margin how far the axis path keeps from the antipode of its
    goal axis.
    """
    ends = np.abs(np.angle(np.exp(1j * np.asarray(theta)[[0, -1]])))        # |θ| mod 2π, in [0, π]
    return float(ends.min()), float(np.pi - sphere.geodesic_distance(axis[-1], axis).max())


def check_frame(theta: np.ndarray, axis: np.ndarray) -> str | None:
    """A warning naming what the decomposition θ, v risks in the reference it was taken in, or None.

    ``ValueError`` for an axis path within 10° of the antipode of its goal axis
    (the tangent-plane system cannot describe it faithfully there).
    """
    theta_margin, antipode_margin = frame_margins(theta, axis)
    fix = "choose another reference_quaternion (or 'auto')"
    if antipode_margin < np.radians(10.0):
        raise ValueError(f"the demonstrated axis comes {np.degrees(antipode_margin):.1f}° close to the antipode of "
                         f"its goal axis, where the tangent-plane axis system cannot follow it; {fix}")
    if antipode_margin < _ANTIPODE_MARGIN:
        return (f"the demonstrated axis comes {np.degrees(antipode_margin):.0f}° close to the antipode of its goal "
                f"axis: reproduction and generalization lose accuracy there; {fix}")
    if theta_margin < _THETA_MARGIN:
        return (f"θ at the start or goal is {np.degrees(theta_margin):.1f}° from 0 (mod 360°), where the rotation "
                f"axis is undefined: goals and starts near the demonstrated ones can turn the axis anywhere; {fix}")
    return None


def _decomposition(quaternions: np.ndarray, reference: np.ndarray) -> tuple[float, float, float] | None:
    """(axis path length, θ margin at the ends, antipode margin) in rad, or None where the axis is undefined."""
    try:
        theta, axis = quat.to_angle_axis(quat.multiply(quat.conjugate(reference), quaternions))
    except ValueError:
        return None
    return (float(sphere.geodesic_distance(axis[1:], axis[:-1]).sum()),) + frame_margins(theta, axis)


def choose_edmp_reference(quaternions: np.ndarray) -> np.ndarray:
    """The reference of ``EDMP(reference_quaternion="auto")`` for a demonstration ``(M, 4)``.

    Of the world frame and :func:`choose_reference_orientation`: first those
    whose axis path keeps ≥ 30° from the antipode of its goal axis (else the
    reproduction itself suffers), then those that keep θ at both ends ≥ 10°
    from 0 (mod 2π) (else goals and starts near the demonstrated ones have an
    undefined axis), then the shorter axis path. A rotation whose axis stands
    still in the world (a full turn, a single-axis motion) keeps the world
    frame; a demonstration that starts or ends at the identity gets the offset.
    """
    # A hundred samples decide the frame as well as a thousand do, at a fraction of the cost.
    quaternions = np.asarray(quaternions, dtype=float)
    stride = max(1, int(np.ceil(len(quaternions) / _CHOICE_SAMPLES)))
    quaternions = np.concatenate([quaternions[:-1:stride], quaternions[-1:]])
    candidates = [np.array([1.0, 0.0, 0.0, 0.0]), choose_reference_orientation(quaternions)]
    scored = []
    for reference in candidates:
        decomposition = _decomposition(quaternions, reference)
        if decomposition is None:
            continue
        path, theta_margin, antipode_margin = decomposition
        # The antipode spoils the reproduction itself, θ near 0 only goals and starts near the
        # demonstrated ones: that is the order of precedence.
        scored.append(((antipode_margin >= _ANTIPODE_MARGIN, theta_margin >= _THETA_MARGIN,
                        -path if antipode_margin >= _ANTIPODE_MARGIN else antipode_margin), reference))
    if not scored:
        return candidates[1]
    return max(scored, key=lambda item: item[0])[1]
