"""Evaluation indicators of a generalized pose trajectory (paper Sec. II-C, Eq. 28–32).

The paper groups them as *reachability* (does the movement end at the goal)
and *similarity* (does it keep the demonstrated shape). Hats are the
generalized movement (commanded goal ĝ, produced samples ŷ_i), plain symbols
the demonstration (reference). By default (``definitions="paper"``) every
indicator is the paper's, literally:

- APE (Eq. 28), absolute position error: |ŷ_j(τ) - ĝ_j| per position axis j
  and for the angle θ (m, rad), at the end of the movement.
- RPE (Eq. 29), relative position error: APE_j / max_{i≠k} |ŷ_{i,j} - ŷ_{k,j}|,
  the end error over the largest distance between two samples of the
  generalized trajectory, per axis (its extent along that axis; Table 3's
  RPE differs per axis, so the denominator is per axis). 0/0 (a coordinate
  that neither moves nor misses) is NaN, x/0 is inf.
- PCCc (Eq. 31), Pearson correlation per Cartesian axis and for θ between the
  generalized path and the reference scaled by η = |ĝ - ŷ_0| / |g - y_0| (the
  paper's η, positive: a generalization that runs opposite to the
  demonstration correlates negatively). A positive factor leaves a
  correlation unchanged, so PCCc is the plain correlation of the two paths.
- AAE (Eq. 30), absolute angular error on the sphere: arccos(v̂_gᵀ v̂(τ)), the
  geodesic distance between the final axis and the goal axis (rad).
- PCCr (Eq. 32), **one** coefficient (Table 2 prints one): the correlation of
  the axis paths as vector series, cov(R{v}, {v̂}) / (σ_R{v} σ_{v̂}) with
  cov(a, b) = mean_i (a_i - ā)·(b_i - b̄) and σ_a² = cov(a, a), where
  R = R_o^ô is the paper's rotation (Eq. 10–13): the least rotation taking
  o = v_g - v_0 (the demonstration's start-to-goal chord) to ô = v̂_g - v̂_0
  (the commanded one), identity where either chord vanishes. The vector form
  is the paper's formula read for vectors; unlike a per-coordinate mean it
  does not depend on the world frame (rotating both paths leaves it unchanged).

``definitions="project"`` keeps the project's earlier variants (labelled
wherever printed, :data:`DEFINITION_LABELS`):

- RPE over the commanded movement: APE_j / |ĝ - ŷ0| for the position axes
  (the Euclidean displacement) and APE_θ / ∠(q̂0, q̂_g) for θ;
- PCCc with the signed η_j = (ĝ_j - ŷ0_j) / (g_j - y0_j): η < 0 mirrors the
  reference, so a mirrored generalization still scores +1;
- PCCr per coordinate ``(3,)``, against the reference rotated by
  :func:`reference_rotation` (the reference's goal axis onto the new one, then
  turned about it until its start lies in the new start's direction).

The reference is resampled at the generalized trajectory's normalized times,
so trajectories of different durations compare by phase. A correlation of a
coordinate that does not move — its range below 1 % of the largest range
among the coordinates compared with it (position axes; θ on its own; the
axis coordinates of the per-coordinate PCCr) — is reported as NaN (printed
``n/a``): its correlation would only measure rounding noise (θ of a top grasp
turning about the vertical stays at π, for instance), and no number would be
honest. The paper's one PCCr is NaN only when an axis path does not move at
all (extent below 1e-6 rad).

θ and v are those of the orientation in the world frame unless
``frame_quaternion`` q_f is given: then every orientation q is first written
as q_f* ⊗ q, relative to that frame. Pass a ``LearnedSkill``'s
``reference_quaternion`` to score the very angle and axis its EDMP learned
(chosen clear of θ = 0 and π, so none of them is still by construction).

:func:`evaluate_batch` scores B trajectories on one time grid at once (a
``generalize_batch`` result), vectorized over B; :func:`evaluate` is its
case B = 1; :func:`evaluate_batch_each` scores them under both sets of
definitions from one decomposition.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, Sequence

import numpy as np
from numpy.typing import ArrayLike

from ._validation import as_pose, as_unit_quaternions, check_positive
from .math import quaternion as quat
from .math import sphere
from .dmp.grid import batch_poses
from .trajectory import PoseLike, PoseTrajectory, PoseTrajectoryBatch

_STILL = 1e-6
_AXES = ("x", "y", "z")

#: The two sets of definitions (module doc): the paper's Eq. 28–32 (the default) and the project's variants.
PAPER = "paper"
PROJECT = "project"
DEFINITIONS = (PAPER, PROJECT)
#: How each set is named wherever indicators are printed.
DEFINITION_LABELS = {
    PAPER: "the paper's Eq. 28–32: η = |ĝ - ŷ0| / |g - y0|, RPE over the trajectory's extent per axis, one PCCr",
    PROJECT: "project variants, not the paper's: signed η, RPE over the commanded displacement, PCCr per coordinate",
}


def check_definitions(definitions: str) -> str:
    """``definitions`` if it is one of :data:`DEFINITIONS`; ValueError naming the choices otherwise."""
    if definitions not in DEFINITIONS:
        raise ValueError(
            f"definitions must be {PAPER!r} (the paper's Eq. 28-32) or {PROJECT!r} (the project's "
            f"variants); got {definitions!r}"
        )
    return definitions


@dataclass(frozen=True)
class Indicators:
    """One generalization's indicators (the paper's Tables 2 and 3), in SI units.

    ``ape`` (m, rad), ``rpe`` (ratio) and ``pcc_c`` are ``(4,)``: x, y, z and θ;
    ``pcc_r`` is ``(1,)``, the paper's one coefficient, or ``(3,)``, one per
    axis coordinate x, y, z, under ``definitions="project"``; ``aae`` (rad).
    ``orientation_error`` is the full rotation angle between the final and the
    goal orientation (rad). ``definitions`` names the set they follow
    (:data:`DEFINITIONS`).
    """

    ape: np.ndarray
    rpe: np.ndarray
    pcc_c: np.ndarray
    aae: float
    pcc_r: np.ndarray
    orientation_error: float
    definitions: str = PAPER

    def as_dict(self) -> dict:
        """JSON-friendly dict (NaN becomes None; inf stays a float, which JSON writes as Infinity)."""

        def clean(value):
            array = np.atleast_1d(np.asarray(value, dtype=float))
            items = [None if np.isnan(x) else float(x) for x in array]
            return items if np.ndim(value) else items[0]

        data = {key: clean(value) for key, value in asdict(self).items() if key != "definitions"}
        return {**data, "definitions": self.definitions}

    @classmethod
    def from_dict(cls, data: dict) -> "Indicators":
        """Inverse of :meth:`as_dict` (None back to NaN). A dict without ``definitions`` predates the
        option and holds the project's variants."""

        def restore(value):
            if isinstance(value, list):
                return np.array([np.nan if x is None else x for x in value], dtype=float)
            return np.nan if value is None else float(value)

        data = dict(data)
        definitions = check_definitions(data.pop("definitions", PROJECT))
        return cls(**{key: restore(value) for key, value in data.items()}, definitions=definitions)


def pearson(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pearson correlation along axis 0 of ``(M, ...)`` arrays (broadcast); NaN where either is constant."""
    # A scalar series is a vector series of one coordinate.
    a, b = np.broadcast_arrays(np.asarray(a, dtype=float), np.asarray(b, dtype=float))
    return vector_pearson(a[..., None], b[..., None])


def vector_pearson(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Correlation of vector series ``(M, ..., D)`` along axis 0: Σ (a - ā)·(b - b̄) / √(Σ|a - ā|² Σ|b - b̄|²).

    The Pearson coefficient with the covariance of the D-vectors' dot product
    (one number for D coordinates; :func:`pearson` when D = 1). Returns
    ``(...)``; NaN where either series is constant.
    """
    a = a - a.mean(axis=0)
    b = b - b.mean(axis=0)
    # Sums of products along axis 0 by einsum: no (M, ...) temporaries for the products.
    aa, bb, ab = (np.einsum("i...k,i...k->...", x, y) for x, y in ((a, a), (b, b), (a, b)))
    norm = np.sqrt(aa * bb)
    scale = np.sqrt(np.maximum(aa, bb))
    constant = norm <= (1e-12 * np.maximum(scale, 1e-300)) ** 2 + 1e-300
    return np.where(constant, np.nan, ab / np.where(constant, 1.0, norm))


def _moving_pcc(
    reference: np.ndarray, generalized: np.ndarray, scale: ArrayLike = 0.0, gain: ArrayLike = 1.0
) -> np.ndarray:
    """Pearson over time of ``gain · reference`` and ``generalized`` -> ``(B, D)``; NaN for coordinates that
    move less than 1 % of the largest range of their row (or of ``scale`` ``(B,)``).

    ``reference`` ``(M, B, D)`` or ``(M, 1, D)``, ``generalized`` ``(M, B, D)``, ``gain`` ``(B, D)``: a
    shared reference stays unscaled, since a gain only scales its range and signs its correlation.
    """
    gain = np.asarray(gain, dtype=float)
    ranges = np.maximum(np.abs(gain) * np.ptp(reference, axis=0), np.ptp(generalized, axis=0))
    largest = np.maximum(ranges.max(axis=-1), scale)[..., None]
    still = (ranges < 0.01 * largest) | (ranges < 1e-9) | (gain == 0.0)
    return np.where(still, np.nan, np.sign(gain) * pearson(reference, generalized))


def _resample(reference: PoseTrajectory, fraction: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Reference position, θ and axis at normalized times ``fraction`` ∈ [0, 1]."""
    tr = (reference.t - reference.t[0]) / reference.duration
    position = np.column_stack([np.interp(fraction, tr, reference.position[:, j]) for j in range(3)])
    theta = np.interp(fraction, tr, reference.angle)
    axis = np.column_stack([np.interp(fraction, tr, reference.axis[:, j]) for j in range(3)])
    return position, theta, axis / np.linalg.norm(axis, axis=-1, keepdims=True)


def chord_rotation(
    ref_start: np.ndarray, ref_goal: np.ndarray, new_start: np.ndarray, new_goal: np.ndarray
) -> np.ndarray:
    """The paper's R_o^ô ``(..., 3, 3)`` (Eq. 10–13): the least rotation taking o = v_g - v_0 to ô = v̂_g - v̂_0.

    Its angle is that between the chords o and ô, its axis o × ô (Rodrigues).
    Axes ``(..., 3)`` broadcast. Where a chord vanishes (a start on its goal
    axis) the direction is undefined and R is the identity.
    """
    o = np.asarray(ref_goal, float) - np.asarray(ref_start, float)
    o_hat = np.asarray(new_goal, float) - np.asarray(new_start, float)
    o, o_hat = np.broadcast_arrays(o, o_hat)
    length, length_hat = np.linalg.norm(o, axis=-1), np.linalg.norm(o_hat, axis=-1)
    degenerate = (length < _STILL) | (length_hat < _STILL)
    # A stand-in unit chord where one vanishes (its R is replaced by I): no 0/0 inside minimal_rotation.
    unit = np.array([1.0, 0.0, 0.0])
    o = np.where(degenerate[..., None], unit, o / np.where(degenerate, 1.0, length)[..., None])
    o_hat = np.where(degenerate[..., None], unit, o_hat / np.where(degenerate, 1.0, length_hat)[..., None])
    return np.where(degenerate[..., None, None], np.eye(3), sphere.minimal_rotation(o, o_hat))


def reference_rotation(
    ref_start: np.ndarray, ref_goal: np.ndarray, new_start: np.ndarray, new_goal: np.ndarray
) -> np.ndarray:
    """R_o^ô ``(..., 3, 3)``: takes the reference goal axis to the new one, and its start toward the new start.

    Axes ``(..., 3)`` broadcast. Where a start lies on its goal axis or on its
    antipode, the direction to turn it toward is undefined: R is then the
    minimal rotation alone.
    """
    R = sphere.minimal_rotation(ref_goal, new_goal)
    moved_start = np.einsum("...ij,...j->...i", R, ref_start)
    new_goal, moved_start, new_start = np.broadcast_arrays(new_goal, moved_start, new_start)
    # The turn about the goal axis between the two starts' tangent directions (their log maps, up to a
    # positive factor, which the angle ignores).
    a = moved_start - np.sum(new_goal * moved_start, axis=-1, keepdims=True) * new_goal
    b = new_start - np.sum(new_goal * new_start, axis=-1, keepdims=True) * new_goal
    degenerate = np.zeros(new_goal.shape[:-1], dtype=bool)
    for start in (moved_start, new_start):
        distance = sphere.geodesic_distance(new_goal, start)
        degenerate |= (distance < _STILL) | (distance > np.pi - sphere.ANTIPODAL_TOLERANCE)
    turn = np.where(degenerate, 0.0, np.arctan2(np.sum(new_goal * np.cross(a, b), axis=-1), np.sum(a * b, axis=-1)))
    # Rows of rotate_about(g, turn, I) are the rotated basis vectors: swap the last axes for the matrix.
    twist = np.swapaxes(sphere.rotate_about(new_goal[..., None, :], turn[..., None], np.eye(3)), -1, -2)
    return twist @ R


@dataclass(frozen=True)
class IndicatorsBatch:
    """:class:`Indicators` of B trajectories: every array field with a leading axis B.

    ``ape``, ``rpe``, ``pcc_c`` ``(B, 4)``; ``aae`` ``(B,)``; ``pcc_r`` ``(B, 1)``
    (``(B, 3)`` under ``definitions="project"``); ``orientation_error`` ``(B,)``.
    ``batch[i]`` is the :class:`Indicators` of row i.
    """

    ape: np.ndarray
    rpe: np.ndarray
    pcc_c: np.ndarray
    aae: np.ndarray
    pcc_r: np.ndarray
    orientation_error: np.ndarray
    definitions: str = PAPER

    #: The per-trajectory array fields (all but ``definitions``).
    ARRAYS = ("ape", "rpe", "pcc_c", "aae", "pcc_r", "orientation_error")

    def __len__(self) -> int:
        return len(self.aae)

    def __getitem__(self, index: int) -> Indicators:
        return Indicators(
            self.ape[index].copy(),
            self.rpe[index].copy(),
            self.pcc_c[index].copy(),
            float(self.aae[index]),
            self.pcc_r[index].copy(),
            float(self.orientation_error[index]),
            self.definitions,
        )

    @classmethod
    def concatenate(cls, parts: "Sequence[IndicatorsBatch]") -> "IndicatorsBatch":
        """The batches of ``parts`` (one set of definitions) joined in order."""
        kinds = {part.definitions for part in parts}
        if len(kinds) != 1:
            raise ValueError(f"parts must follow one set of definitions; got {sorted(kinds)}")
        arrays: dict[str, Any] = {name: np.concatenate([getattr(part, name) for part in parts]) for name in cls.ARRAYS}
        return cls(**arrays, definitions=kinds.pop())


def evaluate(
    reference: PoseTrajectory,
    generalized: PoseTrajectory,
    goal_pose: PoseLike | None = None,
    start_pose: PoseLike | None = None,
    duration: float | None = None,
    frame_quaternion: ArrayLike | None = None,
    definitions: str = PAPER,
) -> Indicators:
    """Indicators of ``generalized`` against ``reference``.

    Args:
        reference: the demonstration (or a held-out trial) whose shape is expected.
        generalized: the produced trajectory.
        goal_pose, start_pose: the commanded ``(position, quaternion)``; None
            means the reference's own (a reproduction).
        duration: τ of the generalized movement in s; None means its last sample
            (pass it when the trajectory runs on past τ).
        frame_quaternion: q_f ``(4,)``; None means the world frame (module doc).
        definitions: ``"paper"`` (Eq. 28–32 as written) or ``"project"`` (the
            project's variants: signed η, RPE over the displacement, PCCr per
            coordinate); module doc.
    """
    if not isinstance(generalized, PoseTrajectory):
        raise ValueError(f"generalized must be a PoseTrajectory; got {type(generalized).__name__}")
    _check_reference(reference)
    goal_p, goal_q = as_pose("goal_pose", goal_pose, reference.goal_pose)
    start = as_pose("start_pose", start_pose, reference.start_pose)
    batch = PoseTrajectoryBatch(generalized.t, generalized.position[None], generalized.quaternion[None])
    return evaluate_batch(reference, batch, goal_p[None], goal_q[None], start, duration, frame_quaternion, definitions)[
        0
    ]


def evaluate_batch(
    reference: PoseTrajectory,
    batch: PoseTrajectoryBatch,
    goal_positions: ArrayLike,
    goal_quaternions: ArrayLike,
    start_pose: PoseLike | None = None,
    duration: float | None = None,
    frame_quaternion: ArrayLike | None = None,
    definitions: str = PAPER,
) -> IndicatorsBatch:
    """:func:`evaluate` of B trajectories on one time grid at once, vectorized over B.

    Args:
        reference: as for :func:`evaluate`.
        batch: the produced trajectories, ``t (M,)``, ``position (B, M, 3)`` m,
            ``quaternion (B, M, 4)`` (e.g. a ``generalize_batch`` result).
        goal_positions, goal_quaternions: the commanded goals ``(B, 3)`` m and ``(B, 4)``.
        start_pose: the commanded start ``(position (3,) or (B, 3), quaternion (4,) or (B, 4))``;
            None means the reference's own.
        duration, frame_quaternion, definitions: as for :func:`evaluate`.

    Returns:
        :class:`IndicatorsBatch`; row i equals ``evaluate`` of ``batch[i]`` and goal i.
    """
    return evaluate_batch_each(
        reference, batch, goal_positions, goal_quaternions, start_pose, duration, frame_quaternion, (definitions,)
    )[definitions]


def evaluate_batch_each(
    reference: PoseTrajectory,
    batch: PoseTrajectoryBatch,
    goal_positions: ArrayLike,
    goal_quaternions: ArrayLike,
    start_pose: PoseLike | None = None,
    duration: float | None = None,
    frame_quaternion: ArrayLike | None = None,
    definitions: Sequence[str] = DEFINITIONS,
) -> dict[str, IndicatorsBatch]:
    """:func:`evaluate_batch` under each set of ``definitions`` (default both), from one decomposition.

    The batch's angle and axis, its sign and branch, and the resampled reference
    do not depend on the definitions; they are computed once and every set's
    indicators are read from them (the region map scores 10⁴ rollouts under
    both). Arguments as for :func:`evaluate_batch`; returns definitions -> its
    :class:`IndicatorsBatch`, each equal to ``evaluate_batch(..., definitions=d)``.
    """
    if isinstance(definitions, str) or not len(definitions):
        raise ValueError(f"definitions must be a non-empty sequence of {DEFINITIONS}; got {definitions!r}")
    names = tuple(dict.fromkeys(check_definitions(d) for d in definitions))
    decomposed = _decompose(reference, batch, goal_positions, goal_quaternions, start_pose, duration, frame_quaternion)
    return {name: _indicators(decomposed, name) for name in names}


@dataclass(frozen=True)
class _Decomposed:
    """What every set of definitions reads of one batch (:func:`_decompose`); time first, ``(M, B, D)``."""

    end: int
    y_p: np.ndarray
    y_theta: np.ndarray
    gen_axis: np.ndarray
    y_goal: np.ndarray
    y_start: np.ndarray
    start_q: np.ndarray
    goal_q: np.ndarray
    axis_0: np.ndarray
    axis_g: np.ndarray
    theta_0: np.ndarray
    theta_g: np.ndarray
    ref_p: np.ndarray
    ref_theta: np.ndarray
    ref_axis: np.ndarray
    orientation_error: np.ndarray


def _decompose(
    reference, batch, goal_positions, goal_quaternions, start_pose, duration, frame_quaternion
) -> _Decomposed:
    """Checks the arguments and decomposes the batch and the reference (the definitions' common part)."""
    _check_reference(reference)
    if not isinstance(batch, PoseTrajectoryBatch):
        raise ValueError(f"batch must be a PoseTrajectoryBatch; got {type(batch).__name__}")
    start_p, start_q = _start_pose(start_pose, reference)
    goal_p, goal_q, start_p, start_q = batch_poses(goal_positions, goal_quaternions, start_p, start_q, None, None)
    if len(goal_p) != len(batch) or batch.position.shape[:2] != (len(batch), len(batch.t)):
        raise ValueError(
            f"batch holds {len(batch)} trajectories of position shape {batch.position.shape} on "
            f"{len(batch.t)} times; pass one goal per trajectory (got {len(goal_p)})"
        )
    gen_quaternion = batch.quaternion
    if frame_quaternion is not None:
        frame = as_unit_quaternions("frame_quaternion", frame_quaternion)
        if frame.shape != (4,):
            raise ValueError(f"frame_quaternion must have shape (4,); got {frame.shape}")
        q_f = quat.conjugate(frame)
        reference = reference.relative_to(frame)
        # q_f ⊗ q as q times the matrix of left multiplication: one BLAS product for B·M quaternions.
        gen_quaternion = gen_quaternion @ quat.multiply(q_f, np.eye(4))
        goal_q, start_q = quat.multiply(q_f, goal_q), quat.multiply(q_f, start_q)
    t = batch.t - batch.t[0]
    tau = t[-1] if duration is None else check_positive("duration", duration)
    end = int(np.flatnonzero(t <= tau + 1e-9)[-1])
    inside = slice(0, end + 1)  # t increases: the samples up to τ are a prefix (views, no copies)
    fraction = t[inside] / tau

    theta_g, axis_g = quat.to_angle_axis_near(goal_q, reference.quaternion[-1], reference.angle[-1], reference.axis[-1])
    theta_0, axis_0 = quat.to_angle_axis_near(start_q, reference.quaternion[0], reference.angle[0], reference.axis[0])
    # Same cover as the goal (q and -q are one rotation, their θ differ by 2π): the sign-continuous
    # trajectory must end on the goal's side. to_angle_axis makes it continuous from its first sample,
    # so the sign of the whole is set by that of the start, found from the end's sign relative to it.
    gen_q = gen_quaternion[:, inside]
    end_sign = np.prod(np.where(np.einsum("...i,...i->...", gen_q[:, 1:], gen_q[:, :-1]) < 0.0, -1.0, 1.0), axis=-1)
    aligned_goal = np.where((goal_q @ reference.quaternion[-1] >= 0.0)[:, None], goal_q, -goal_q)
    sign = np.where(end_sign * np.einsum("bi,bi->b", gen_q[:, end], aligned_goal) >= 0.0, 1.0, -1.0)
    gen_theta, gen_axis = quat.to_angle_axis(gen_q * sign[:, None, None], name="batch.quaternion")
    # Put the generalized angle on the goal's branch (θ and -θ with -v are one rotation).
    flip = np.where(np.einsum("bi,bi->b", gen_axis[:, -1], axis_g) < 0.0, -1.0, 1.0)
    gen_theta *= flip[:, None]
    gen_theta += 4.0 * np.pi * np.round((theta_g - gen_theta[:, -1]) / (4.0 * np.pi))[:, None]

    ref_p, ref_theta, ref_axis = _resample(reference, fraction)
    # Time first from here on, (M, B, D), as pearson correlates along axis 0.
    return _Decomposed(
        end=end,
        y_p=np.ascontiguousarray(np.swapaxes(batch.position[:, inside], 0, 1)),
        y_theta=np.ascontiguousarray(gen_theta.T[..., None]),
        gen_axis=np.multiply(np.swapaxes(gen_axis, 0, 1), flip[:, None]),  # (M, B, 3), C order
        y_goal=np.column_stack([goal_p, theta_g]),
        y_start=np.column_stack([start_p, theta_0]),
        start_q=start_q,
        goal_q=goal_q,
        axis_0=axis_0,
        axis_g=axis_g,
        theta_0=theta_0,
        theta_g=theta_g,
        ref_p=ref_p,
        ref_theta=ref_theta,
        ref_axis=ref_axis,
        orientation_error=quat.angular_distance(gen_quaternion[:, end], goal_q),
    )


def _indicators(d: _Decomposed, definitions: str) -> IndicatorsBatch:
    """The indicators of a decomposed batch under one set of ``definitions`` (module doc)."""
    y_p, y_theta, gen_axis, end = d.y_p, d.y_theta, d.gen_axis, d.end
    ape = np.abs(np.column_stack([y_p[end], y_theta[end]]) - d.y_goal)
    displacement = d.y_goal - d.y_start
    if definitions == PAPER:
        # Eq. 29: max |ŷ_i - ŷ_k| over pairs of samples is each coordinate's range over the movement.
        extent = np.concatenate([np.ptp(y_p, axis=0), np.ptp(y_theta, axis=0)], axis=-1)
        rpe = _ratio(ape, extent)
    else:
        movement = np.column_stack(
            [
                np.repeat(np.linalg.norm(displacement[:, :3], axis=-1)[:, None], 3, axis=1),
                quat.angular_distance(d.start_q, d.goal_q),
            ]
        )
        rpe = ape / np.maximum(movement, _STILL)

    ref_y = np.column_stack([d.ref_p, d.ref_theta])
    ref_disp = ref_y[-1] - ref_y[0]
    moving = np.abs(ref_disp) > _STILL
    eta = np.where(moving, displacement / np.where(moving, ref_disp, 1.0), 1.0)
    if definitions == PAPER:
        eta = np.abs(eta)  # η = |ĝ - ŷ0| / |g - y0| (Eq. 31's text)
    shape = (ref_y - ref_y[0])[:, None, :]
    pcc_c = np.concatenate(
        [
            _moving_pcc(shape[..., :3], y_p, gain=eta[:, :3]),
            _moving_pcc(shape[..., 3:], y_theta, scale=np.abs(d.theta_g - d.theta_0), gain=eta[:, 3:]),
        ],
        axis=-1,
    )

    ref_axis = d.ref_axis
    rotation = chord_rotation if definitions == PAPER else reference_rotation
    R = rotation(ref_axis[0], ref_axis[-1], d.axis_0, d.axis_g)
    # R_b applied to every reference axis as one matrix product: (M, 3) @ (3, 3B) -> (M, B, 3).
    rotated = (ref_axis @ R.reshape(-1, 3).T).reshape(len(ref_axis), gen_axis.shape[1], 3)
    if definitions == PAPER:
        # One coefficient; NaN only for an axis path that does not move (its extent is rotation-invariant).
        still = (np.linalg.norm(np.ptp(gen_axis, axis=0), axis=-1) < _STILL) | (
            np.linalg.norm(np.ptp(ref_axis, axis=0)) < _STILL
        )
        pcc_r = np.where(still, np.nan, vector_pearson(rotated, gen_axis))[:, None]
    else:
        pcc_r = _moving_pcc(rotated, gen_axis)
    aae = sphere.geodesic_distance(gen_axis[end], d.axis_g)
    return IndicatorsBatch(ape, rpe, pcc_c, aae, pcc_r, d.orientation_error.copy(), definitions)


def _ratio(error: np.ndarray, extent: np.ndarray) -> np.ndarray:
    """``error / extent``; a still coordinate (extent below 1e-6) gives NaN if it also did not miss, else inf."""
    still = extent < _STILL
    return np.where(still, np.where(error < _STILL, np.nan, np.inf), error / np.where(still, 1.0, extent))


def _check_reference(reference) -> None:
    if not isinstance(reference, PoseTrajectory):
        raise ValueError(f"reference must be a PoseTrajectory; got {type(reference).__name__}")


def _start_pose(start_pose, reference: PoseTrajectory) -> tuple[np.ndarray, np.ndarray]:
    """The commanded start as arrays ``(3,)``/``(B, 3)`` and ``(4,)``/``(B, 4)``; None gives the reference's."""
    if start_pose is None:
        return reference.start_pose
    try:
        position, quaternion = start_pose
    except (TypeError, ValueError) as error:
        raise ValueError(f"start_pose must be a pair (position (3,), quaternion (4,)); got {start_pose!r}") from error
    return position, quaternion


def format_tables(rows: dict[str, Indicators]) -> str:
    """The paper's Tables 2 (orientation) and 3 (positions) for named rows, APE in mm and degrees.

    Table 2: θ APE (deg), RPE, PCCc; AAE (deg), PCCr (one column, or x, y, z
    under the project's definitions), and the full orientation error (deg, not
    in the paper). Table 3: APE (mm), RPE and PCCc per position axis. RPE is
    the dimensionless ratio, as the paper prints it. The first line names the
    definitions the rows follow; rows following different ones raise ValueError.
    """
    kinds = {row.definitions for row in rows.values()}
    if len(kinds) > 1:
        raise ValueError(f"rows must follow one set of definitions to share a table; got {sorted(kinds)}")
    definitions = kinds.pop() if kinds else PAPER
    per_coordinate = definitions == PROJECT

    def cell(x, scale=1.0, width=10, digits=4):
        return f"{'n/a':>{width}s}" if not np.isfinite(x) else f"{x * scale:{width}.{digits}f}"

    def header(names):
        return f"{'':{name_width}s}" + "".join(f"{n:>10s}" for n in names)

    deg = np.degrees(1.0)
    name_width = max([len(name) for name in rows] + [8])
    pcc_r_names = [f"PCCr {a}" for a in _AXES] if per_coordinate else ["PCCr"]
    lines = [
        f"Indicators: {DEFINITION_LABELS[definitions]}",
        "",
        "Table 2 - orientation: angle θ (APE in deg) and axis v on S² (AAE in deg)",
        header(["APE θ", "RPE θ", "PCCc θ", "AAE", *pcc_r_names, "orient."]),
    ]
    for name, row in rows.items():
        lines.append(
            f"{name:{name_width}s}"
            + cell(row.ape[3], deg)
            + cell(row.rpe[3])
            + cell(row.pcc_c[3])
            + cell(row.aae, deg)
            + "".join(cell(x) for x in np.atleast_1d(row.pcc_r))
            + cell(row.orientation_error, deg)
        )
    lines += [
        "",
        "Table 3 - positions (APE in mm)",
        header([f"{k} {a}" for k in ("APE", "RPE", "PCCc") for a in _AXES]),
    ]
    for name, row in rows.items():
        lines.append(
            f"{name:{name_width}s}"
            + "".join(cell(x, 1e3) for x in row.ape[:3])
            + "".join(cell(x) for x in row.rpe[:3])
            + "".join(cell(x) for x in row.pcc_c[:3])
        )
    return "\n".join(lines)
