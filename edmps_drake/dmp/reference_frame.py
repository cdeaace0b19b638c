"""The reference orientation relative to which an EDMP learns θ and v.

q = q_ref ⊗ [cos θ/2, sin θ/2 v] has singular places, and the reference puts a
demonstration near them or far from them:

- θ ≈ 0 (mod 2π) at the start or the goal: the axis of a new start or goal
  near the demonstrated one is undefined there (it is noise and may jump);
- the axis path near the antipode of its goal axis, where the tangent-plane
  axis system cannot follow it. "θ passing π while v flips" ends up here:
  relative to a reference off the rotation's own circle, a turn of 360° or
  more takes q to -q, so θ runs through π while v turns into -v, and the goal
  axis becomes the antipode of the start axis;
- θ ≈ 0 mid-path: a relative rotation that passes *near* the identity (not
  through it) swings its axis round within a few samples, which no smooth
  forcing follows.

Three margins (rad) measure them: the *θ margin*, how far θ at the start and
the goal keeps from 0 (mod 2π); the *antipode margin*, how far the axis path
keeps from the antipode of its goal axis; the *swing margin*, the θ at which
the axis moves as fast, relative to the rotation, as its fastest step does
(:func:`_swing_margin`; π for an axis that stands still, small for a swing).
Their *clearance* is the smallest over the margin below which
:func:`check_frame` warns (10°, 30°, and 10° for the swing, the θ margin's
own singularity): ≥ 1 is clear of every singularity; an antipode margin under
10° (a clearance under 1/3) the tangent-plane system refuses.

:func:`choose_edmp_reference` (``EDMP(reference_quaternion="auto")``) scores
candidates in three rounds, each only when the one before finds none clear:

1. the world frame and :func:`choose_reference_orientation` (the chordal mean
   turned by 90° across the main spread, for a spread of up to a half turn);
   of the clear ones the shorter axis path, as before this search existed, so
   a demonstration either represents well keeps its reference;
2. references built from the motion: the start and the goal turned back by
   30°-180° about the three principal axes of its body-frame rotation steps
   (for a motion about one axis this keeps the axis fixed and θ clear of 0 at
   the ends), and seven orientations along the path itself (the relative
   rotation then passes through the identity exactly at a sample, where its
   axis is the direction of motion, instead of near it, where it swings: this
   represents a turn of more than 360° whose axis wobbles, or a half turn whose
   axis circles);
3. a fixed set of rotations spread over SO(3).

The choice is the largest clearance (the candidate farthest, in units of
the margins it needs, from its nearest singularity); of those within 2 % of it
the shortest axis path (the calmest decomposition). Only when no candidate
keeps the axis path 10° from the antipode of its goal axis does the choice
refuse, naming what it tried. The scoring is vectorized over the candidates
on a subsample of the demonstration (at least 100 samples, none more than
10° of rotation apart); in rounds 2 and 3 the best few are scored again on
every sample before one is kept.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..math import quaternion as quat
from ..math import sphere


def choose_reference_orientation(quaternions: np.ndarray) -> np.ndarray:
    """q_ref ``(4,)`` for sample orientations ``(N, 4)``: their chordal mean turned by 90° across the spread."""
    q = np.asarray(quaternions, dtype=float)
    mean = np.linalg.eigh(q.T @ q)[1][:, -1]  # chordal mean: principal eigenvector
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
#: where the tangent-plane axis system loses accuracy; closer than _REFUSED_ANTIPODE it cannot follow.
_THETA_MARGIN = np.radians(10.0)
_ANTIPODE_MARGIN = np.radians(30.0)
_REFUSED_ANTIPODE = np.radians(10.0)
#: Samples the automatic choice looks at (every k-th, and the last): at least this many, and none
#: further apart than _CHOICE_STEP of rotation.
_CHOICE_SAMPLES = 100
_CHOICE_STEP = np.radians(10.0)
#: How far round 2 turns the start and the goal back, and where along the path it takes orientations.
_TURN_BACK = np.radians([30.0, 60.0, 90.0, 120.0, 150.0, 180.0])
_PATH_FRACTIONS = np.arange(1, 8) / 8.0
#: Round 3: rotations spread over SO(3) (a fixed seed, so the choice is deterministic).
_SPREAD_ROTATIONS = 128
#: How many leading candidates of rounds 2 and 3 are scored again on every sample.
_RESCORED = 8
#: Candidates whose clearance is within this fraction of the best are ranked by their axis path.
_CLEARANCE_TIE = 0.02


def frame_margins(theta: np.ndarray, axis: np.ndarray) -> tuple[float, float]:
    """(θ margin, antipode margin) in rad of a decomposition θ ``(M,)``, v ``(M, 3)`` (module doc)."""
    theta_margin, antipode_margin, _ = _margins(np.asarray(theta)[None], np.asarray(axis)[None])
    return float(theta_margin[0]), float(antipode_margin[0])


def _margins(theta: np.ndarray, axis: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(θ margin, antipode margin, axis path) ``(K,)`` each, rad, of K decompositions ``(K, M)``, ``(K, M, 3)``."""
    ends = np.abs(np.angle(np.exp(1j * theta[:, [0, -1]])))  # |θ| mod 2π, in [0, π]
    antipode = np.pi - sphere.geodesic_distance(axis[:, -1:], axis).max(axis=1)
    path = sphere.geodesic_distance(axis[:, 1:], axis[:, :-1]).sum(axis=1)
    return ends.min(axis=1), antipode, path


def check_frame(theta: np.ndarray, axis: np.ndarray) -> str | None:
    """A warning naming what the decomposition θ, v risks in the reference it was taken in, or None.

    ``ValueError`` for an axis path within 10° of the antipode of its goal axis
    (the tangent-plane system cannot describe it faithfully there).
    """
    theta_margin, antipode_margin = frame_margins(theta, axis)
    fix = "choose another reference_quaternion (or 'auto')"
    if antipode_margin < _REFUSED_ANTIPODE:
        raise ValueError(
            f"the demonstrated axis comes {np.degrees(antipode_margin):.1f}° close to the antipode of "
            f"its goal axis, where the tangent-plane axis system cannot follow it; {fix}"
        )
    if antipode_margin < _ANTIPODE_MARGIN:
        return (
            f"the demonstrated axis comes {np.degrees(antipode_margin):.0f}° close to the antipode of its goal "
            f"axis: reproduction and generalization lose accuracy there; {fix}"
        )
    if theta_margin < _THETA_MARGIN:
        return (
            f"θ at the start or goal is {np.degrees(theta_margin):.1f}° from 0 (mod 360°), where the rotation "
            f"axis is undefined: goals and starts near the demonstrated ones can turn the axis anywhere; {fix}"
        )
    return None


@dataclass(frozen=True)
class ReferenceChoice:
    """The outcome of :func:`search_reference`.

    ``quaternion`` ``(4,)``: the chosen reference; ``label``: what it is (e.g.
    ``"the start turned back 90° about motion axis 1"``); ``theta_margin``,
    ``antipode_margin``, ``swing_margin``, ``axis_path`` (rad) and
    ``clearance`` of the demonstration's decomposition in it (module doc);
    ``tried``: how many candidates were scored.
    """

    quaternion: np.ndarray
    label: str
    theta_margin: float
    antipode_margin: float
    swing_margin: float
    axis_path: float
    clearance: float
    tried: int


class _Scores(NamedTuple):
    """The margins (rad), axis paths (rad) and clearances of K candidates, ``(K,)`` each."""

    theta: np.ndarray
    antipode: np.ndarray
    swing: np.ndarray
    path: np.ndarray
    clearance: np.ndarray

    def extended(self, other: "_Scores") -> "_Scores":
        return _Scores(*(np.concatenate([a, b]) for a, b in zip(self, other)))


def _subsampled(quaternions: np.ndarray) -> np.ndarray:
    """Every k-th sign-continuous sample and the last.

    A hundred decide the frame as well as a thousand, as long as they resolve
    the motion: k is also small enough that k samples turn by at most
    ``_CHOICE_STEP`` where the demonstration turns fastest (down to every
    sample), so that a quick swing of the axis is not skipped.
    """
    q = quat.make_sign_continuous(np.asarray(quaternions, dtype=float))
    # The chord between sign-continuous neighbours is half their angle, to first order: no products needed.
    fastest = 2.0 * np.linalg.norm(np.diff(q, axis=0), axis=1).max()
    resolving = int(_CHOICE_STEP / fastest) if fastest > 0.0 else len(q)
    stride = max(1, min(int(np.ceil(len(q) / _CHOICE_SAMPLES)), resolving))
    return np.concatenate([q[:-1:stride], q[-1:]])


def _score(q: np.ndarray, references: np.ndarray) -> _Scores:
    """The :class:`_Scores` of demonstration ``q (M, 4)`` in references ``(K, 4)``, vectorized over K.

    A candidate relative to which every sample is the identity (no axis
    anywhere) scores -inf.
    """
    relative = quat.multiply(quat.conjugate(references)[:, None], q[None])  # (K, M, 4)
    vector = relative[..., 1:]
    defined = np.einsum("kmi,kmi->km", vector, vector) > np.sin(0.5 * quat.DEFAULT_MIN_AXIS_ANGLE) ** 2
    usable = defined.any(axis=1)
    theta, antipode, swing = (np.full(len(references), -np.inf) for _ in range(3))
    path = np.full(len(references), np.inf)
    if usable.any():
        angle, axis = quat.to_angle_axis(relative[usable])
        theta[usable], antipode[usable], path[usable] = _margins(angle, axis)
        swing[usable] = _swing_margin(q, axis)
    clearance = np.minimum(np.minimum(theta, swing) / _THETA_MARGIN, antipode / _ANTIPODE_MARGIN)
    return _Scores(theta, antipode, swing, path, clearance)


def _swing_margin(q: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """How far (rad) the axis paths ``(K, M, 3)`` keep from swinging round near θ ≡ 0 mid-path, ``(K,)``.

    Where only the axis moves, a rotation step of the demonstration ``q (M, 4)``
    is 2 sin(θ/2) times the axis step, so the largest axis step per rotation
    step, A, reads as the θ at which the axis moves: 2 arcsin(1 / 2A) (π for
    A ≤ 1/2). A path through the identity exactly at a sample keeps its axis
    (the direction of motion) and a large margin; one that passes near it
    swings the axis round within a few samples and has a small one.
    """
    rotation = quat.angular_distance(q[1:], q[:-1])
    turning = sphere.geodesic_distance(axis[:, 1:], axis[:, :-1])
    amplification = (turning / np.maximum(rotation, 1e-12)).max(axis=1)
    return 2.0 * np.arcsin(np.minimum(1.0, 0.5 / np.maximum(amplification, 1e-12)))


def _motion_axes(q: np.ndarray) -> np.ndarray:
    """The principal axes ``(3, 3)`` (rows) of the body-frame rotation steps of ``q (M, 4)``, the first signed
    along the net motion."""
    steps = quat.to_rotation_vector(quat.multiply(quat.conjugate(q[:-1]), q[1:]))
    axes = np.linalg.svd(steps, full_matrices=False)[2]
    if axes[0] @ steps.sum(axis=0) < 0.0:
        axes[0] = -axes[0]
    return axes


def _motion_candidates(q: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """Round 2 (module doc): references ``(K, 4)`` made from the start, the goal and the path, with labels."""
    axes = _motion_axes(q)
    turns = np.concatenate([axes, -axes])[:, None, :] * _TURN_BACK[None, :, None]  # (6, T, 3)
    back = quat.from_rotation_vector(-turns.reshape(-1, 3))  # (6 T, 4)
    ends = quat.multiply(np.stack([q[0], q[-1]])[:, None], back[None]).reshape(-1, 4)
    path_index = np.unique(np.round(_PATH_FRACTIONS * (len(q) - 1)).astype(int))
    labels = [
        f"the {end} turned back {degrees:.0f}° about {sign}motion axis {i}"
        for end in ("start", "goal")
        for sign in ("", "-")
        for i in range(3)
        for degrees in np.degrees(_TURN_BACK)
    ]
    labels += [f"the demonstrated orientation at {index / (len(q) - 1):.0%} of the path" for index in path_index]
    return np.concatenate([ends, q[path_index]]), labels


def _spread_rotations() -> np.ndarray:
    """Round 3: ``_SPREAD_ROTATIONS`` unit quaternions ``(N, 4)`` spread over SO(3) (uniform draws, fixed seed)."""
    q = np.random.default_rng(20240514).standard_normal((_SPREAD_ROTATIONS, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def _best(scores: _Scores) -> int:
    """Index of the largest clearance; of those within ``_CLEARANCE_TIE`` of it, the shortest axis path."""
    top = scores.clearance.max()
    if not np.isfinite(top):
        return int(np.argmax(scores.clearance))
    near = scores.clearance >= top - _CLEARANCE_TIE * abs(top)
    return int(np.flatnonzero(near)[np.argmin(scores.path[near])])


def search_reference(quaternions: np.ndarray) -> ReferenceChoice:
    """The reference of ``EDMP(reference_quaternion="auto")`` for a demonstration ``(M, 4)``, with its margins.

    Three rounds, each only when the one before finds none clear (module
    doc); never raises (:func:`choose_edmp_reference` refuses).
    """
    q = _subsampled(quaternions)
    references = np.stack([np.array([1.0, 0.0, 0.0, 0.0]), choose_reference_orientation(q)])
    labels = ["the world frame", "the offset reference (chordal mean turned 90°)"]
    scores = _score(q, references)
    clear = scores.clearance >= 1.0
    tried = len(references)
    if clear.any():
        # As before the search: the world frame or the offset, whichever clear one is calmer.
        best = int(np.flatnonzero(clear)[np.argmin(scores.path[clear])])
    else:
        spread = _spread_rotations()
        rounds = (_motion_candidates(q), (spread, [f"spread rotation {i}" for i in range(len(spread))]))
        for more, more_labels in rounds:
            more_scores = _score(q, more)
            references = np.concatenate([references, more])
            labels += more_labels
            scores = scores.extended(more_scores)
            if more_scores.clearance.max() >= 1.0:
                break
        # The subsample may still round off a margin: the leaders are judged again on every sample.
        leaders = np.argsort(-scores.clearance, kind="stable")[:_RESCORED]
        references, labels, tried = references[leaders], [labels[i] for i in leaders], len(references)
        scores = _score(np.asarray(quaternions, dtype=float), references)
        best = _best(scores)
    return ReferenceChoice(
        references[best].copy(),
        labels[best],
        float(scores.theta[best]),
        float(scores.antipode[best]),
        float(scores.swing[best]),
        float(scores.path[best]),
        float(scores.clearance[best]),
        tried,
    )


def choose_edmp_reference(quaternions: np.ndarray, refuse: bool = False) -> np.ndarray:
    """q_ref ``(4,)`` of ``EDMP(reference_quaternion="auto")`` for a demonstration ``(M, 4)`` (module doc).

    With ``refuse`` (the tangent-plane axis system), ``ValueError`` when no
    reference tried keeps the axis path 10° from the antipode of its goal axis,
    naming what was tried and how close the best came.
    """
    choice = search_reference(quaternions)
    if refuse and choice.antipode_margin < _REFUSED_ANTIPODE:
        raise ValueError(
            f"no reference orientation represents this demonstration for the tangent-plane axis system: of "
            f"{choice.tried} references tried (the world frame, the offset reference, the start and the goal "
            f"turned back by {np.degrees(_TURN_BACK[0]):.0f}-{np.degrees(_TURN_BACK[-1]):.0f}° about the three "
            f"principal axes of the motion, {len(_PATH_FRACTIONS)} orientations along the path and "
            f"{_SPREAD_ROTATIONS} rotations spread over SO(3)) the best, {choice.label}, keeps the demonstrated "
            f"axis only {np.degrees(max(choice.antipode_margin, 0.0)):.1f}° from the antipode of its goal axis "
            f"({np.degrees(_REFUSED_ANTIPODE):.0f}° needed): the orientation wanders through nearly every "
            f"rotation axis; split the demonstration into shorter movements, or fit it with "
            f"axis_system='polar' or 'paper'"
        )
    return choice.quaternion
