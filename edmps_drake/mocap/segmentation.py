"""Cutting the reach-to-grasp out of a drinking trial by the hand's speed.

A drinking trial is a sequence of speed bouts: reach to the cup, (pause while
grasping), lift to the mouth, ... The reach is the first bout:

1. **Reach peak**: the first local maximum of the speed whose prominence is
   at least ``peak_prominence`` (15 %) of the trial's maximum speed. The
   prominence test skips small fidgets at rest; a fraction of the global
   maximum (rather than of the reach itself) is needed because the lift to
   the mouth is 2-4 times faster than the reach in the shared VICON data, and
   15 % still finds reaches whose peak is a quarter of the trial maximum.
2. **Onset**: the last sample before the reach peak whose speed is below
   ``onset_fraction`` (5 %) of the reach peak, i.e. where the rise that leads
   to the peak starts. Searching backwards from the peak (instead of "first
   sample above the threshold") ignores a twitch long before the reach.
3. **Lift**: the speed bouts are the stretches between the deepest speed
   minima that separate consecutive peaks. The lift to the mouth is the
   first bout after the reach's first one in which the hand rises by at
   least ``lift_rise`` (10 cm) along ``up`` (z, as in the VICON lab frame
   and the robot's world). In the shared trials the lift rises 36-46 cm and
   every bout of a reach less than 3 cm (a hand lifting off the table before
   it transports, ADL001DL3 and DL5), so the rise separates them whatever
   the speeds: a reach with two humps stays whole (its second hump does not
   rise), and a reach that runs into the lift without slowing below 20 %
   of its peak ends before it.
4. **End**: the speed minimum before the lift. When there is a lift, the
   pause runs from the reach's last hump to the lift's peak. Without one,
   the speed must fall below ``end_fraction`` (20 %) of the reach peak after
   the peak, and the pause lasts from there to the next prominent peak or to
   the end of the trial. (Using the next peak, not the next crossing of the
   20 % level, keeps a small re-acceleration while the fingers close on the
   cup from ending the reach early; it does in ADL001DR4.) The end is the
   first sample in the pause whose speed is within ``settle_fraction`` (2 %)
   of the reach peak of the pause's minimum: the deepest point of the pause,
   or, for a trial that ends at rest, the moment the hand comes to rest (not
   a random sample of the resting noise).

5. **Floor**: the thresholds above are fractions of the trial's own speeds, so
   a hand that does not move (e.g. the right-hand cluster in a left-hand
   trial: resting noise peaks at about 0.006 m/s and wanders under 1 mm)
   would be cut as a "reach". Speed peaks below ``min_peak_speed``
   (0.05 m/s) are therefore not movement bouts, and a reach whose hand gets
   less than ``min_travel`` (2 cm) away from its onset position is refused.
   The real reaches in the shared VICON data peak at 0.15-0.29 m/s and
   travel 7-9 cm, far above both floors.

Speed is computed from positions low-pass filtered at ``smooth_hz`` (detection
only; the returned segment holds the samples of the given trajectory).

**Across trials** (:func:`check_reach_consistency`): one subject repeats one
task, so a trial whose reach lasts or travels more than 1.6 times or less
than 0.6 times the median of the others was almost surely cut wrongly (a
reach that absorbed the lift: 3.1 s and 565 mm against about 1.2 s and
95 mm; a two-hump reach cut after its first hump: 0.36 s). It is refused by
name, or, asked to keep it, kept with a :class:`SegmentationWarning`.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy.signal import find_peaks

from ..trajectory import PoseTrajectory
from .filtering import lowpass

DEFAULT_PEAK_PROMINENCE = 0.15
DEFAULT_ONSET_FRACTION = 0.05
DEFAULT_END_FRACTION = 0.20
DEFAULT_SETTLE_FRACTION = 0.02
#: Slowest speed peak (m/s) that counts as a movement bout; see the module doc, step 4.
DEFAULT_MIN_PEAK_SPEED = 0.05
#: Shortest reach (m): the farthest the hand must get from its onset position.
DEFAULT_MIN_TRAVEL = 0.02
#: Rise (m) along ``up`` that makes a speed bout the lift to the mouth; see the module doc, step 3.
DEFAULT_LIFT_RISE = 0.10
#: Outlier bounds of a trial's reach duration and travel, relative to the median of the subject's trials.
OUTLIER_RATIO = (0.6, 1.6)


class SegmentationWarning(UserWarning):
    """A reach segment is an outlier against the other trials but was kept on request."""


@dataclass(frozen=True)
class ReachSegment:
    """The reach of a trial: samples ``start:stop`` of the source trajectory.

    Attributes:
        start: index of the movement onset.
        stop: one past the index of the end (the pause before the lift).
        peak: index of the reach's speed peak.
        trajectory: the segment, times re-based to start at 0 s.
    """

    start: int
    stop: int
    peak: int
    trajectory: PoseTrajectory


def hand_speed(trajectory: PoseTrajectory, smooth_hz: float | None = 10.0) -> np.ndarray:
    """Speed ``(M,)`` in m/s of the trajectory's origin, optionally from low-passed positions."""
    position = trajectory.position
    if smooth_hz is not None:
        position = lowpass(position, trajectory.sample_rate, smooth_hz, name="trajectory position")
    return np.linalg.norm(np.gradient(position, trajectory.t, axis=0), axis=1)


def segment_reach(
    trajectory: PoseTrajectory,
    peak_prominence: float = DEFAULT_PEAK_PROMINENCE,
    onset_fraction: float = DEFAULT_ONSET_FRACTION,
    end_fraction: float = DEFAULT_END_FRACTION,
    settle_fraction: float = DEFAULT_SETTLE_FRACTION,
    smooth_hz: float | None = 10.0,
    min_peak_speed: float = DEFAULT_MIN_PEAK_SPEED,
    min_travel: float = DEFAULT_MIN_TRAVEL,
    lift_rise: float = DEFAULT_LIFT_RISE,
    up=(0.0, 0.0, 1.0),
) -> ReachSegment:
    """Finds the reach-to-grasp (onset to the pause before the lift) in ``trajectory``; see module doc.

    ``min_peak_speed`` (m/s) and ``min_travel`` (m) are the absolute floors
    of step 5; 0 turns a floor off. ``lift_rise`` (m, ``inf`` turns the lift
    test off) and ``up`` (3,) define the lift of step 3. Raises ``ValueError``
    when no reach is found.
    """
    for name, value in (
        ("peak_prominence", peak_prominence),
        ("onset_fraction", onset_fraction),
        ("end_fraction", end_fraction),
        ("settle_fraction", settle_fraction),
    ):
        if not 0.0 < value < 1.0:
            raise ValueError(f"{name} must be in (0, 1); got {value}")
    for name, value in (("min_peak_speed", min_peak_speed), ("min_travel", min_travel)):
        if not (np.isfinite(value) and value >= 0.0):
            raise ValueError(f"{name} must be a finite number >= 0 (0 turns the floor off); got {value}")
    if not lift_rise > 0.0:
        raise ValueError(f"lift_rise must be > 0 m (inf turns the lift test off); got {lift_rise}")
    up = np.asarray(up, dtype=float)
    if up.shape != (3,) or not np.all(np.isfinite(up)) or np.linalg.norm(up) == 0.0:
        raise ValueError(f"up must be a finite, non-zero 3-vector (the vertical); got {up}")
    speed = hand_speed(trajectory, smooth_hz)
    peaks = _prominent_peaks(speed, peak_prominence)
    # Before the onset search: 5 % of a noise peak is noise too, and would
    # report "already moving" for a hand that never moves.
    fast = peaks[speed[peaks] >= min_peak_speed]
    if len(fast) == 0:
        _no_reach(
            f"its fastest speed peak is {speed[peaks].max():.3g} m/s, below min_peak_speed {min_peak_speed:.3g} m/s",
            _travel(trajectory.position),
        )
    peaks = fast
    rise = _lift_start(trajectory.position @ (up / np.linalg.norm(up)), speed, peaks, lift_rise)
    if rise is None:
        peak = int(peaks[0])
        start = _onset(speed, peak, onset_fraction)
        end = _end(speed, peak, peaks, end_fraction, settle_fraction)
    else:
        # The reach is what happens before the lift rises: its humps are the prominent peaks there. When
        # the lift masked them (a shallow valley under a 2-4 times faster peak), they are judged
        # against the fastest speed before the rise instead of the trial's.
        humps = peaks[peaks <= rise]
        if len(humps) == 0:
            before = speed[: rise + 1]
            humps = find_peaks(before, prominence=peak_prominence * before.max())[0]
            humps = humps[before[humps] >= min_peak_speed]
        if len(humps) == 0:
            _no_reach(
                f"the hand rises to the lift (by {lift_rise * 1e3:.3g} mm or more) before any speed peak "
                f"of {min_peak_speed:.3g} m/s",
                _travel(trajectory.position[: rise + 1]),
            )
        peak = int(humps[np.argmax(speed[humps])])
        start = _onset(speed, int(humps[0]), onset_fraction)
        end = _settle(speed, int(humps[-1]), rise + 1, speed[peak], settle_fraction)
    travel = _travel(trajectory.position[start : end + 1])
    if travel < min_travel:
        _no_reach(
            f"the bout found (peak {speed[peak]:.3g} m/s) moves the hand only {travel * 1e3:.3g} mm, "
            f"below min_travel {min_travel * 1e3:.3g} mm",
            travel,
        )
    t = trajectory.t[start : end + 1]
    segment = PoseTrajectory(t - t[0], trajectory.position[start : end + 1], trajectory.quaternion[start : end + 1])
    return ReachSegment(start=start, stop=end + 1, peak=peak, trajectory=segment)


def _prominent_peaks(speed: np.ndarray, peak_prominence: float) -> np.ndarray:
    peaks, _ = find_peaks(speed, prominence=peak_prominence * speed.max())
    if speed.max() <= 0.0 or len(peaks) == 0:
        raise ValueError(
            f"no movement found: the speed has no peak with a prominence of "
            f"{peak_prominence:.0%} of its maximum ({speed.max():.3g} m/s); is the hand moving?"
        )
    return peaks


def _travel(position: np.ndarray) -> float:
    """Farthest distance (m) of the hand from its first position."""
    return float(np.linalg.norm(position - position[0], axis=1).max())


def _no_reach(reason: str, travel: float) -> None:
    raise ValueError(
        f"no reach found: {reason} (the hand travels at most {travel * 1e3:.3g} mm from where it "
        "starts); is this the moving hand? Check the hand side and markers (e.g. hand_cluster('L') "
        "for a left-hand trial), or lower min_peak_speed / min_travel for a slow or short reach"
    )


def _onset(speed: np.ndarray, peak: int, onset_fraction: float) -> int:
    below = np.flatnonzero(speed[:peak] < onset_fraction * speed[peak])
    if len(below) == 0:
        raise ValueError(
            f"the hand is already moving at the first sample (speed {speed[0]:.3g} m/s, above "
            f"{onset_fraction:.0%} of the reach peak {speed[peak]:.3g} m/s); the recording must "
            "start at rest"
        )
    return int(below[-1])


def _lift_start(height: np.ndarray, speed: np.ndarray, peaks: np.ndarray, lift_rise: float) -> int | None:
    """Last sample before the lift's peak at which the hand is still within a fifth of ``lift_rise`` of the
    height where the lift's bout begins; None without a lift (module doc, step 3)."""
    if not np.isfinite(lift_rise):
        return None
    valleys = [int(a + np.argmin(speed[a:b])) for a, b in zip(peaks[:-1], peaks[1:])]
    bounds = [0] + valleys + [len(speed) - 1]
    for k, peak in enumerate(peaks):
        a, b = bounds[k], bounds[k + 1]
        if height[a : b + 1].max() - height[a] >= lift_rise:
            low = np.flatnonzero(height[a : peak + 1] - height[a] <= 0.2 * lift_rise)
            return a + int(low[-1])
    return None


def _settle(speed: np.ndarray, begin: int, stop: int, peak_speed: float, settle_fraction: float) -> int:
    """First sample of ``speed[begin:stop]`` within ``settle_fraction`` of the peak of the interval's minimum."""
    pause = speed[begin:stop]
    settled = np.flatnonzero(pause <= pause.min() + settle_fraction * peak_speed)
    return begin + int(settled[0])


def _end(speed: np.ndarray, peak: int, peaks: np.ndarray, end_fraction: float, settle_fraction: float) -> int:
    level = end_fraction * speed[peak]
    low = np.flatnonzero(speed[peak:] < level)
    if len(low) == 0:
        raise ValueError(
            f"the hand never slows below {end_fraction:.0%} of the reach peak ({level:.3g} m/s) "
            "after the reach; the recording ends during the movement"
        )
    first_low = peak + int(low[0])
    later = peaks[peaks > first_low]
    lift = int(later[0]) if len(later) else len(speed)
    return _settle(speed, first_low, lift, speed[peak], settle_fraction)


def reach_travel(reach: PoseTrajectory) -> float:
    """Farthest distance (m) of the hand from where the reach starts."""
    return _travel(reach.position)


def check_reach_consistency(
    reaches: Sequence[PoseTrajectory],
    sources: Sequence[str],
    keep_outliers: bool = False,
    bounds: tuple[float, float] = OUTLIER_RATIO,
) -> None:
    """Refuses (``ValueError``) or warns about reaches that are outliers among one subject's trials.

    A reach is an outlier when its duration or travel is below ``bounds[0]``
    or above ``bounds[1]`` times the median over ``reaches`` (module doc).
    With ``keep_outliers`` a :class:`SegmentationWarning` names them instead.
    Fewer than three reaches have no meaningful median and are not checked.

    Args:
        reaches: the segmented reaches.
        sources: a name per reach (file path), quoted in the message.
    """
    if len(reaches) < 3:
        return
    lo, hi = bounds
    measures = {
        "duration": np.array([r.duration for r in reaches]),
        "travel": np.array([reach_travel(r) for r in reaches]),
    }
    units = {"duration": (1.0, "s"), "travel": (1e3, "mm")}
    medians = {name: float(np.median(values)) for name, values in measures.items()}
    problems = []
    for i, source in enumerate(sources):
        for name, values in measures.items():
            median = medians[name]
            ratio = values[i] / median if median > 0 else 1.0
            if not lo <= ratio <= hi:
                scale, unit = units[name]
                problems.append(
                    f"{source}: reach {name} {values[i] * scale:.3g} {unit} is {ratio:.2f}x the "
                    f"median {median * scale:.3g} {unit} of the {len(reaches)} trials"
                )
    if not problems:
        return
    message = (
        "reach segmentation looks wrong for " + "; ".join(problems) + f" (allowed {lo}-{hi}x). Check that "
        "trial's speed profile (edmps_drake.mocap.hand_speed), or leave it out; to keep it anyway pass "
        "keep_outlier_segments=True"
    )
    if keep_outliers:
        warnings.warn(message, SegmentationWarning, stacklevel=2)
    else:
        raise ValueError(message)
