"""Seeded robot pick-task demonstrations: one task recorded from several starts (issue 14).

What a kinesthetic demonstration of a pick looks like, so that the robot-data
families of ``bench_generalization.py`` can be built without the data:

- **One goal**, many starts. The task is to grasp an object from above at the
  grasp pose (position ``goal``, tool pointing down with a task yaw). Every
  demonstration ends there; its start is anywhere within ``start_spread`` m
  of a nominal start, with an orientation turned up to ``max_start_rotation``
  from the grasp orientation (12–127° in the issue's recordings).
- **The shape is the task's near the goal and the operator's far from it.**
  The hand travels to a pre-grasp point above the object (``approach_height``)
  along an arc whose lift and sideways bend vary from demo to demo, then
  descends vertically onto the goal. The orientation turns toward the grasp
  orientation during the transit and is aligned before the descent ends
  (at a demo-specific fraction of the movement, 0.6–0.9).
- **Timing varies.** The progress along the path follows a minimum-jerk
  profile warped by a demo-specific power (peak speed early or late), the
  duration grows with the distance (about 0.25 m/s average speed), sampled at
  ``rate`` Hz with sensor noise.
- **Robot-log artefacts** are separate functions, applied to any demo:
  :func:`with_pause` (the arm holds still: an operator thinking, with samples
  all along, or a dropped stream, no samples for the pause) and
  :func:`with_jitter` (sample times jittered by a fraction of the period).

The same generator gives the "truth" for a new start: the demonstration
recorded from there (:func:`pick_demo` with that start and the same task).
Nothing here is tuned to a model: the variation (arc, timing, orientation
profile) is drawn per demonstration, so a model must keep what the demos
share (the approach) and let go of what they do not.

Units SI (m, rad, s), quaternions scalar first [w, x, y, z].
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from edmps_drake.reference import minimum_jerk
from edmps_drake.trajectory import PoseTrajectory

#: The task: grasp position (m) and the tool-down grasp orientation with a yaw of 30°.
GOAL_POSITION = np.array([0.55, 0.05, 0.12])
GOAL_ROTATION = Rotation.from_euler("zx", [30.0, 180.0], degrees=True)
NOMINAL_START = np.array([0.30, -0.35, 0.45])


@dataclass(frozen=True)
class PickTask:
    """The shared part of a task's demonstrations (see the module doc)."""

    goal_position: np.ndarray = field(default_factory=GOAL_POSITION.copy)
    goal_rotation: Rotation = field(default_factory=lambda: GOAL_ROTATION)
    approach_height: float = 0.12
    mean_speed: float = 0.25
    rate: float = 10.0
    position_noise: float = 0.4e-3
    rotation_noise_deg: float = 0.15
    #: The operator's variation per demo, drawn uniformly from these ranges (see :func:`pick_demo`):
    #: the timing power (< 1: the peak speed early, a long slow approach), the arc's lift (m) and the
    #: fraction of the progress by which the orientation is aligned.
    power_range: tuple[float, float] = (0.75, 1.35)
    lift_range: tuple[float, float] = (0.03, 0.12)
    aligned_range: tuple[float, float] = (0.6, 0.9)

    @property
    def goal_quaternion(self) -> np.ndarray:
        return _wxyz(self.goal_rotation.as_quat())


def _wxyz(xyzw: np.ndarray) -> np.ndarray:
    return np.roll(np.asarray(xyzw, float), 1, axis=-1)


def random_start(
    rng: np.random.Generator, spread: float, max_rotation_deg: float, task: PickTask | None = None
) -> tuple[np.ndarray, Rotation]:
    """A start within ``spread`` m of the nominal start (above the table) turned up to ``max_rotation_deg``
    from the grasp orientation about a random axis (at least 12°)."""
    task = task or PickTask()
    direction = rng.standard_normal(3)
    direction /= np.linalg.norm(direction)
    position = NOMINAL_START + spread * rng.uniform(0.3, 1.0) * direction
    position[2] = max(position[2], task.goal_position[2] + 0.15)
    axis = rng.standard_normal(3)
    axis /= np.linalg.norm(axis)
    angle = np.radians(rng.uniform(min(12.0, max_rotation_deg), max_rotation_deg))
    return position, Rotation.from_rotvec(angle * axis) * task.goal_rotation


def pick_demo(
    rng: np.random.Generator,
    start_position: np.ndarray,
    start_rotation: Rotation,
    task: PickTask | None = None,
    noise: bool = True,
) -> PoseTrajectory:
    """One demonstration of ``task`` from the given start (module doc); the draws of the operator's
    variation (arc, timing, orientation profile) come from ``rng``."""
    task = task or PickTask()
    start = np.asarray(start_position, float)
    pre_grasp = task.goal_position + [0.0, 0.0, task.approach_height]
    distance = np.linalg.norm(pre_grasp - start) + task.approach_height
    duration = 1.5 + distance / task.mean_speed
    t = np.arange(int(np.floor(duration * task.rate)) + 1) / task.rate
    # Operator variation: where the peak speed falls, how high the arc lifts, how far it bends
    # sideways, and when the orientation is aligned.
    power = rng.uniform(*task.power_range)
    lift = rng.uniform(*task.lift_range)
    bend = rng.uniform(-0.15, 0.15)
    aligned_at = rng.uniform(*task.aligned_range)
    descent = rng.uniform(0.22, 0.32)  # fraction of the path (by progress) spent descending
    progress = minimum_jerk((t / t[-1]) ** power)
    # The timing profile is along the arc length (a hand does not speed up where the path is long).
    grid = np.linspace(0.0, 1.0, 2001)
    curve = _path(grid, start, pre_grasp, task.goal_position, lift, bend, descent)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(curve, axis=0), axis=1))])
    along = np.interp(progress, arc / arc[-1], grid)
    position = _path(along, start, pre_grasp, task.goal_position, lift, bend, descent)
    turn = Slerp([0.0, 1.0], Rotation.concatenate([start_rotation, task.goal_rotation]))
    rotation = turn(np.clip(progress / aligned_at, 0.0, 1.0))
    if noise:
        position = position + rng.normal(0.0, task.position_noise, position.shape)
        wobble = Rotation.from_rotvec(rng.normal(0.0, np.radians(task.rotation_noise_deg), (len(t), 3)))
        rotation = rotation * wobble
        position[-1], rotation = task.goal_position, Rotation.concatenate([rotation[:-1], task.goal_rotation])
    return PoseTrajectory(t, position, _wxyz(rotation.as_quat()))


def _path(
    progress: np.ndarray,
    start: np.ndarray,
    pre_grasp: np.ndarray,
    goal: np.ndarray,
    lift: float,
    bend: float,
    descent: float,
) -> np.ndarray:
    """Positions at path progress ``(M,)`` in [0, 1]: an arc to the pre-grasp point, then straight down.

    The transit's arc rises by ``lift`` m and bends sideways by ``bend`` times its length; the two
    pieces meet with a common tangent direction blended over the last part of the transit, so the
    path has no corner.
    """
    transit = np.clip(progress / (1.0 - descent), 0.0, 1.0)
    down = np.clip((progress - (1.0 - descent)) / descent, 0.0, 1.0)
    chord = pre_grasp - start
    side = np.cross(chord, [0.0, 0.0, 1.0])
    side = side / max(np.linalg.norm(side), 1e-9) * np.linalg.norm(chord)
    hump = np.sin(np.pi * transit)[:, None]
    arc = start + transit[:, None] * chord + hump * (lift * np.array([0.0, 0.0, 1.0]) + bend * side)
    # Round the corner at the pre-grasp point: the last 15 % of the transit already sinks a little.
    sink = 0.3 * (pre_grasp[2] - goal[2]) * np.clip((transit - 0.85) / 0.15, 0.0, 1.0) ** 2
    arc[:, 2] -= sink * (down == 0.0)
    descend = pre_grasp - (0.3 * (pre_grasp[2] - goal[2]) + (0.7 * (pre_grasp[2] - goal[2])) * down)[
        :, None
    ] * np.array([0.0, 0.0, 1.0])
    return np.where((progress <= 1.0 - descent)[:, None], arc, descend)


def task_demos(
    seed: int, n: int, start_spread: float, max_start_rotation_deg: float = 127.0, task: PickTask | None = None
) -> list[PoseTrajectory]:
    """``n`` demonstrations of one task from starts up to ``start_spread`` m apart (seeded)."""
    task = task or PickTask()
    rng = np.random.default_rng(seed)
    return [
        pick_demo(rng, *random_start(rng, start_spread / 2.0, max_start_rotation_deg, task), task) for _ in range(n)
    ]


def with_pause(demo: PoseTrajectory, at: float, pause: float, samples: bool = True) -> PoseTrajectory:
    """The demo with the arm held still for ``pause`` s from the sample nearest ``at`` (fraction of τ).

    ``samples=True``: the log keeps its rate during the hold (an operator thinking); ``False``: no
    sample during the hold (a dropped stream), one gap of ``pause`` s in the timestamps.
    """
    k = int(np.argmin(np.abs(demo.t - at * demo.duration)))
    period = float(np.median(np.diff(demo.t)))
    if samples:
        held = demo.t[k] + period * np.arange(1, int(round(pause / period)) + 1)
    else:
        held = np.array([demo.t[k] + pause])
    shift = held[-1] - demo.t[k]
    t = np.concatenate([demo.t[: k + 1], held, demo.t[k + 1 :] + shift])
    position = np.concatenate(
        [demo.position[: k + 1], np.repeat(demo.position[k : k + 1], len(held), 0), demo.position[k + 1 :]]
    )
    quaternion = np.concatenate(
        [demo.quaternion[: k + 1], np.repeat(demo.quaternion[k : k + 1], len(held), 0), demo.quaternion[k + 1 :]]
    )
    return PoseTrajectory(t, position, quaternion)


def with_jitter(demo: PoseTrajectory, fraction: float, seed: int = 0) -> PoseTrajectory:
    """The demo sampled at times jittered by up to ±``fraction`` of its median period (ends kept)."""
    rng = np.random.default_rng(seed)
    period = float(np.median(np.diff(demo.t)))
    t = demo.t.copy()
    t[1:-1] += rng.uniform(-fraction, fraction, len(t) - 2) * period
    # The poses belong to the jittered times: the recording is the same motion sampled off-beat.
    u = np.interp(t, demo.t, np.arange(len(demo.t)))
    k = np.clip(np.floor(u).astype(int), 0, len(t) - 2)
    f = (u - k)[:, None]
    position = (1 - f) * demo.position[k] + f * demo.position[k + 1]
    turn = Slerp(demo.t, Rotation.from_quat(np.roll(demo.quaternion, -1, axis=1)))
    return PoseTrajectory(t, position, _wxyz(turn(np.clip(t, demo.t[0], demo.t[-1])).as_quat()))
