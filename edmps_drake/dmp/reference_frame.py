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
therefore keeps the world frame when its decomposition is the calmer one.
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


def _axis_path(quaternions: np.ndarray, reference: np.ndarray) -> float:
    """Length (rad) of the continuous axis path of ``quaternions`` relative to ``reference``."""
    _, axis = quat.to_angle_axis(quat.multiply(quat.conjugate(reference), quaternions))
    return float(sphere.geodesic_distance(axis[1:], axis[:-1]).sum())


def choose_edmp_reference(quaternions: np.ndarray) -> np.ndarray:
    """The reference of ``EDMP(reference_quaternion="auto")`` for a demonstration ``(M, 4)``.

    Of the world frame and :func:`choose_reference_orientation`, the one whose
    axis path is shorter: a rotation whose axis stands still in the world
    (a full turn, a single-axis motion) keeps it; a demonstration whose
    world-frame θ passes 0 (axis undefined: noise, jumps) or π gets the offset
    reference.
    """
    identity = np.array([1.0, 0.0, 0.0, 0.0])
    offset = choose_reference_orientation(quaternions)
    try:
        world = _axis_path(quaternions, identity)
    except ValueError:                      # the axis is undefined everywhere in the world frame
        return offset
    return identity if world <= _axis_path(quaternions, offset) else offset
