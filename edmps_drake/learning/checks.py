"""What the merge refuses and what it warns about (issue 14).

Demonstrations of one task agree where the task is, at the object, and may
differ anywhere else: they start where the arm happened to be, turned by
whatever the previous task left. So the merge refuses only demonstrations
that disagree *at the goal*, and says by name what it merged in spite of a
doubt:

- :func:`check_goal_agreement`: ``ValueError`` naming the demonstrations
  whose end lies farther than a stated tolerance from the others' (another
  task); with the override (``allow_goal_disagreement=True`` of
  ``learn_from_demonstrations``) a :class:`GoalDisagreementWarning` instead.
  Orientation: an end orientation more than :data:`GOAL_ORIENTATION_TOLERANCE`
  (45°) from the ends' mean. Demonstrations of one grasp end within 5-11° of
  it (UE-ADL and the built-in pick-ups, measured); 45° is four times that and
  half the 90° beyond which an average of rotations stops lying among the
  data. Position: an end farther from the ends' mean than the distance the
  demonstrations travel (median, start to end; :data:`GOAL_POSITION_TOLERANCE`
  = 1 times it) and than 1 cm. Lenient on purpose: the goal frame translates
  the demonstrations onto each other, so ends apart are merged correctly as
  long as they are one object's (which end within 0.08-0.19 of their travel,
  measured; a reach stretched to twice its length, 0.67); ends farther apart
  than a whole reach are other objects.
- :func:`warn_duration_spread`: durations more than
  :data:`MAX_DURATION_RATIO` (3) apart. The merge is at normalized time and
  the mean lasts the mean duration: a 0.01 s and a 100 s demonstration make
  a 50 s mean, the speed of neither (:class:`DurationSpreadWarning`).
- :func:`warn_short_mean`: a mean whose path (position or rotation) is less
  than :data:`MIN_MEAN_PATH_RATIO` (0.2) of the demonstrations' (median):
  demonstrations in opposite directions cancel (each travels 360 mm, their
  mean 0.3 mm), and the mean is then the shape of none
  (:class:`OppositeDemonstrationsWarning`).

All three warnings derive from :class:`MergeWarning`, so one filter silences
or raises every doubt of the merge.
"""

from __future__ import annotations

import warnings

import numpy as np

from ..math import quaternion as quat
from .demonstrations import chordal_mean, interp_columns

__all__ = [
    "MergeWarning",
    "GoalDisagreementWarning",
    "DurationSpreadWarning",
    "OppositeDemonstrationsWarning",
    "check_goal_agreement",
    "warn_duration_spread",
    "warn_short_mean",
    "GOAL_ORIENTATION_TOLERANCE",
    "GOAL_POSITION_TOLERANCE",
    "MAX_DURATION_RATIO",
    "MIN_MEAN_PATH_RATIO",
]

#: Largest angle (rad) between a demonstration's end orientation and the ends' mean (module doc).
GOAL_ORIENTATION_TOLERANCE = np.radians(45.0)
#: Largest distance of an end position from the ends' mean, as a fraction of the median start-to-end distance.
GOAL_POSITION_TOLERANCE = 1.0
#: End positions closer than this (m) to their mean always agree (demonstrations that hardly travel).
GOAL_POSITION_FLOOR = 0.01
#: Longest over shortest duration the merge accepts without a warning.
MAX_DURATION_RATIO = 3.0
#: The mean's path over the demonstrations' median path below which it warns.
MIN_MEAN_PATH_RATIO = 0.2
#: Paths the short-mean check ignores: demonstrations that travel less than 1 mm or turn less than 1°.
_PATH_FLOORS = (1e-3, np.radians(1.0))
#: Samples the paths are measured on (sensor noise adds to a path in proportion to its sample count).
_PATH_GRID = 50
_OVERRIDE = "allow_goal_disagreement=True (edmps-drake learn --allow-goal-disagreement)"


class MergeWarning(UserWarning):
    """A doubt about merging demonstrations (``edmps_drake.learning``); the subclasses name which."""


class GoalDisagreementWarning(MergeWarning):
    """Demonstrations that end apart were merged because ``allow_goal_disagreement=True`` asked for it."""


class DurationSpreadWarning(MergeWarning):
    """Demonstrations whose durations are more than ``MAX_DURATION_RATIO`` apart were merged."""


class OppositeDemonstrationsWarning(MergeWarning):
    """The merged mean travels much less than the demonstrations: they go in opposite directions."""


def check_goal_agreement(positions: np.ndarray, quaternions: np.ndarray, allow: bool = False) -> None:
    """``ValueError`` naming the demonstrations that end apart from the others (module doc).

    Args:
        positions: ``(N, M, 3)`` in m, on a common grid of normalized time, as recorded (world frame).
        quaternions: ``(N, M, 4)`` on the same grid.
        allow: warn (:class:`GoalDisagreementWarning`) instead of raising.
    """
    if positions.shape[0] < 2:
        return
    problems = []
    ends_q = quaternions[:, -1]
    angle = quat.angular_distance(ends_q, chordal_mean(ends_q)[None])  # (N,)
    far = np.flatnonzero(angle > GOAL_ORIENTATION_TOLERANCE)
    if far.size:
        apart = quat.angular_distance(ends_q[:, None], ends_q[None]).max()
        problems.append(
            f"demos {far.tolist()} end {np.degrees(angle.max()):.0f}° from the demonstrations' mean "
            f"end orientation (tolerance {np.degrees(GOAL_ORIENTATION_TOLERANCE):.0f}°), their end "
            f"orientations up to {np.degrees(apart):.0f}° apart"
        )
    ends_p = positions[:, -1]
    distance = np.linalg.norm(ends_p - ends_p.mean(axis=0), axis=1)
    travel = float(np.median(np.linalg.norm(ends_p - positions[:, 0], axis=1)))
    limit = max(GOAL_POSITION_TOLERANCE * travel, GOAL_POSITION_FLOOR)
    far = np.flatnonzero(distance > limit)
    if far.size:
        problems.append(
            f"demos {far.tolist()} end {distance.max() * 1e3:.0f} mm from the demonstrations' mean end "
            f"position (tolerance {limit * 1e3:.0f} mm: {GOAL_POSITION_TOLERANCE:g} of the "
            f"{travel * 1e3:.0f} mm they travel, at least {GOAL_POSITION_FLOOR * 1e3:.0f} mm)"
        )
    if not problems:
        return
    text = (
        f"the demonstrations disagree at the goal: {'; '.join(problems)}. Demonstrations of one task may "
        "start anywhere but end at the same grasp; these look like another task (or another hand frame)"
    )
    if not allow:
        raise ValueError(
            f"{text}: learn groups of demonstrations of one task separately, or pass {_OVERRIDE} to merge them anyway"
        )
    warnings.warn(
        f"{text}; merged anyway, as allow_goal_disagreement asks: the mean ends between their goals",
        GoalDisagreementWarning,
        stacklevel=3,
    )


def warn_duration_spread(durations: np.ndarray) -> None:
    """:class:`DurationSpreadWarning` when the longest of ``durations (N,)`` (s) is more than 3x the shortest."""
    durations = np.asarray(durations, dtype=float)
    if durations.size < 2 or durations.max() <= MAX_DURATION_RATIO * durations.min():
        return
    warnings.warn(
        f"the demonstrations last {durations.min():.3g}-{durations.max():.3g} s, more than "
        f"{MAX_DURATION_RATIO:g}x apart (demos {int(np.argmin(durations))} and "
        f"{int(np.argmax(durations))}): merged at normalized time, the mean lasts their mean "
        f"{durations.mean():.3g} s, the speed of none of them; check the recordings' time stamps and "
        "segmentation, or learn demonstrations of similar speed together",
        DurationSpreadWarning,
        stacklevel=3,
    )


def warn_short_mean(
    u: np.ndarray,
    positions: np.ndarray,
    quaternions: np.ndarray,
    mean_position: np.ndarray,
    mean_quaternion: np.ndarray,
) -> None:
    """:class:`OppositeDemonstrationsWarning` when the mean's path is much shorter than the demonstrations'.

    Args:
        u: the common grid ``(M,)``.
        positions, quaternions: the demonstrations ``(N, M, 3)``, ``(N, M, 4)`` on it.
        mean_position, mean_quaternion: the merged mean ``(M, 3)``, ``(M, 4)`` on it.
    """
    grid = np.linspace(0.0, 1.0, min(len(u), _PATH_GRID))

    def paths(p: np.ndarray, q: np.ndarray) -> tuple[float, float]:
        p, q = interp_columns(grid, u, p), interp_columns(grid, u, q)
        q /= np.linalg.norm(q, axis=1, keepdims=True)
        return (
            float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()),
            float(quat.angular_distance(q[1:], q[:-1]).sum()),
        )

    demo = np.median([paths(p, q) for p, q in zip(positions, quaternions)], axis=0)
    mean = paths(mean_position, mean_quaternion)
    for name, scale, unit, d, m, floor in zip(
        ("position", "rotation"), (1e3, np.degrees(1.0)), ("mm", "°"), demo, mean, _PATH_FLOORS
    ):
        if d > floor and m < MIN_MEAN_PATH_RATIO * d:
            warnings.warn(
                f"the merged mean's {name} path is {m * scale:.3g} {unit}, {m / d:.2g} of the "
                f"demonstrations' ({d * scale:.3g} {unit}, median): they go in opposite directions "
                "and cancel, so the mean is the shape of none of them; learn the directions as "
                "separate skills",
                OppositeDemonstrationsWarning,
                stacklevel=3,
            )
