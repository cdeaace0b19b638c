"""What a continuous pick-up run did, from its 100 Hz telemetry: per target and per perturbation."""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import Optional

import numpy as np

from ..dmp import canonical
from ..math import quaternion as quat
from .scene import BOTTLE_BODY_HEIGHT, BOTTLE_CAP_HEIGHT
from .sequencer import STAGES
from .stages import IN_HAND_DISTANCE

#: Success: the bottle's bottom at least this high above the table at the end of the hold ...
SUCCESS_HEIGHT = 0.08
#: ... its cap centre within IN_HAND_DISTANCE of the grasp frame (still in the hand) ...
#: ... and the reach tracked within these RMS bars (outside the perturbation windows).
TRACKING_BAR_POSITION = 3e-3
TRACKING_BAR_ORIENTATION = np.radians(1.0)
#: A perturbed hand has recovered once it stays this close to the commanded path (m).
RECOVERED_WITHIN = 3e-3
#: ... and stays there this long (s): a single sample within the band is not a recovery.
RECOVERED_FOR = 0.2
#: A stage's phase advanced when it fell by at least this much (of its range 1 -> 0) during the stage.
PHASE_ADVANCE = 0.1
#: A continuous run moves the hand at most this far (m) between consecutive 100 Hz samples.
MAX_HAND_STEP = 5e-3


@dataclass(frozen=True)
class Telemetry:
    """The run's samples (N at 100 Hz): see :func:`edmps_drake.pickup.telemetry.telemetry_layout`."""

    t: np.ndarray
    hand_position: np.ndarray
    hand_quaternion: np.ndarray
    desired_position: np.ndarray
    desired_quaternion: np.ndarray
    phase: np.ndarray
    stiffness: np.ndarray
    target_index: np.ndarray
    stage: np.ndarray
    body_poses: np.ndarray  # (N, n_bodies, 7): position, quaternion
    #: Measured forces (None where not logged): left / right finger normal contact force on the bottles
    #: (N, 2) N, the bottles' normal force on the floor (N,) N, the arm state (N, 14) and the
    #: controller's actual joint torques (N, 7) N·m.
    grip_force: Optional[np.ndarray] = None
    floor_force: Optional[np.ndarray] = None
    arm_state: Optional[np.ndarray] = None
    arm_torque: Optional[np.ndarray] = None
    #: The current stage's goal (N, 3) m and (N, 4), where logged: the live goal through the reach and the approach.
    goal_position: Optional[np.ndarray] = None
    goal_quaternion: Optional[np.ndarray] = None
    #: The gripper's commanded finger gap (N,) m, where logged.
    width_command: Optional[np.ndarray] = None

    @classmethod
    def from_log(cls, times: np.ndarray, data: np.ndarray, layout: dict) -> "Telemetry":
        """From a VectorLogSink's ``sample_times()`` and ``data()`` (signals x N)."""
        # A copy: the log's arrays are views into the Context, which dies with the simulator.
        rows = np.array(data, dtype=float).T
        part = {name: rows[:, sl] for name, sl in layout.items()}
        floor, width = part.get("floor_force"), part.get("width_command")
        return cls(
            np.asarray(times, dtype=float).copy(),
            part["hand_position"],
            part["hand_quaternion"],
            part["desired_position"],
            part["desired_quaternion"],
            part["phase"][:, 0],
            part["stiffness"],
            _indices(part["target_index"][:, 0]),
            _indices(part["stage"][:, 0]),
            part["bodies"].reshape(len(rows), -1, 7),
            part.get("grip_force"),
            None if floor is None else floor[:, 0],
            part.get("arm_state"),
            part.get("arm_torque"),
            part.get("goal_position"),
            part.get("goal_quaternion"),
            None if width is None else width[:, 0],
        )

    def arrays(self) -> dict[str, np.ndarray]:
        """The trajectory.npz fields (``stage`` indexes ``stage_names``; the measured forces and the live
        goal where logged)."""
        arrays = {
            "t": self.t,
            "hand_position": self.hand_position,
            "hand_quaternion": self.hand_quaternion,
            "desired_position": self.desired_position,
            "desired_quaternion": self.desired_quaternion,
            "phase": self.phase,
            "stiffness": self.stiffness,
            "target_index": self.target_index,
            "stage": self.stage,
            "stage_names": np.array(STAGES),
            "bottle_poses": self.body_poses,
        }
        for name in (
            "grip_force",
            "floor_force",
            "arm_state",
            "arm_torque",
            "goal_position",
            "goal_quaternion",
            "width_command",
        ):
            if getattr(self, name) is not None:
                arrays[name] = getattr(self, name)
        return arrays

    def finite_prefix(self) -> "Telemetry":
        """The samples before the first one holding a non-finite value (all of them if there is none):
        what a run that blew up did while it was still physical."""
        bad = np.zeros(len(self.t), dtype=bool)
        for f in fields(self):
            value = getattr(self, f.name)
            if value is not None and np.issubdtype(np.asarray(value).dtype, np.floating):
                bad |= ~np.isfinite(np.asarray(value).reshape(len(self.t), -1)).all(axis=1)
        if not bad.any():
            return self
        n = int(np.argmax(bad))
        return replace(
            self, **{f.name: getattr(self, f.name)[:n] for f in fields(self) if getattr(self, f.name) is not None}
        )

    @property
    def position_error(self) -> np.ndarray:
        """|p_d - p| (N,) m."""
        return np.linalg.norm(self.desired_position - self.hand_position, axis=1)

    @property
    def orientation_error(self) -> np.ndarray:
        """Angle (N,) rad between the commanded and the measured hand orientation."""
        return quat.angular_distance(self.desired_quaternion, self.hand_quaternion)

    def max_hand_step(self) -> float:
        """Largest hand displacement (m) between consecutive samples over the whole run."""
        return float(np.linalg.norm(np.diff(self.hand_position, axis=0), axis=1).max()) if len(self.t) > 1 else 0.0


def _indices(column: np.ndarray) -> np.ndarray:
    """A logged integer code (target, stage) as ints; -1 where it is not finite (a blown-up sample)."""
    finite = np.isfinite(column)
    return np.where(finite, np.rint(np.where(finite, column, -1.0)), -1).astype(int)


def _nominal_time(phase: np.ndarray, tau: float, alpha_s: float) -> np.ndarray:
    return canonical.phase_time(phase, tau, alpha_s)


def phase_delay(log: Telemetry, reach: np.ndarray, tau: float, alpha_s: float) -> float:
    """How much later (s) than the open-loop phase the reach handed over: elapsed time minus the time
    the open-loop phase takes between the first and the last reach sample."""
    index = np.flatnonzero(reach)
    if len(index) < 2:
        return float("nan")
    # The reach stage opens a step before the phase restarts: count from the highest phase.
    first, last = index[int(np.argmax(log.phase[index]))], index[-1]
    nominal = _nominal_time(log.phase[[first, last]], tau, alpha_s)
    return float((log.t[last] - log.t[first]) - (nominal[1] - nominal[0]))


def recovery(log: Telemetry, start: float, end: float, until: float) -> tuple[float, float]:
    """(largest deviation (m) from the commanded path in [start, until], time (s) from ``end`` until the
    hand is back within :data:`RECOVERED_WITHIN` and stays there for :data:`RECOVERED_FOR`).

    ``until`` bounds the search (the end of the perturbed target's part of the run, any stage); the
    recovery time is inf when the hand is not back by then, also when nothing was logged after ``end``.
    """
    window = (log.t >= start) & (log.t <= until)
    if not np.any(window):
        return float("nan"), float("inf")
    error = log.position_error
    deviation = float(error[window].max())
    after = np.flatnonzero((log.t >= end) & (log.t <= until))
    if len(after) == 0:
        return deviation, float("inf")
    inside = error[after] <= RECOVERED_WITHIN
    span = max(1, int(round(RECOVERED_FOR / max(float(np.median(np.diff(log.t))), 1e-9))))
    for k in np.flatnonzero(inside):
        if np.all(inside[k : k + span]):  # shorter at the end of the search: what is left
            return deviation, float(max(log.t[after[k]] - end, 0.0))
    return deviation, float("inf")


def assess_target(
    log: Telemetry, index: int, bottle_slot: int, tau: float, alpha_s: float, excluded: list[tuple[float, float]] = ()
) -> Optional[dict]:
    """Figures of the pick-up of bottle ``index`` (``bottle_slot`` in ``body_poses``), or None if its
    reach never started. ``excluded``: time windows (perturbations) left out of the tracking bars."""
    mine = log.target_index == index
    reach = mine & (log.stage == STAGES.index("reach"))
    if not np.any(reach):
        return None
    first = int(np.flatnonzero(reach)[np.argmax(log.phase[reach])])
    error_p, error_q = log.position_error[reach], log.orientation_error[reach]
    kept = np.ones(len(log.t), dtype=bool)
    for start, end in excluded:
        kept &= ~((log.t >= start) & (log.t <= end))
    clean = reach & kept
    rms = lambda x: float(np.sqrt(np.mean(x**2))) if x.size else float("nan")  # noqa: E731
    tracked_p, tracked_q = rms(log.position_error[clean]), rms(log.orientation_error[clean])
    tracked = bool(tracked_p <= TRACKING_BAR_POSITION and tracked_q <= TRACKING_BAR_ORIENTATION)
    hold = np.flatnonzero(mine & (log.stage == STAGES.index("hold")))
    completed = len(hold) > 0 and np.any(mine & (log.stage > STAGES.index("hold")))
    bottles = log.body_poses
    if completed:
        end_hold = int(hold[-1])
        bottle = bottles[end_hold, bottle_slot]
        axis = quat.to_rotation_matrix(bottle[3:])[:, 2]
        cap = bottle[:3] + axis * (BOTTLE_BODY_HEIGHT + 0.5 * BOTTLE_CAP_HEIGHT)
        lift = float(bottle[2])
        in_hand = bool(np.linalg.norm(cap - log.hand_position[end_hold]) < IN_HAND_DISTANCE)
    else:
        lift, in_hand = float("nan"), False
    before_close = np.flatnonzero(mine & (log.stage <= STAGES.index("approach")))
    w, x, y, z = bottles[before_close, bottle_slot, 3:].T
    tilt = float(np.arccos(np.clip(1.0 - 2.0 * (x**2 + y**2), -1.0, 1.0)).max()) if len(before_close) else 0.0
    span = np.flatnonzero(mine)
    others = [k for k in range(bottles.shape[1]) if k != bottle_slot]
    moved = np.linalg.norm(bottles[span][:, others, :3] - bottles[span[0]][None, others, :3], axis=-1)
    reach_index = np.flatnonzero(reach)
    # Near the grasp: the last half second of the movement (phase past its value at τ - 0.5 s) and the settling.
    near = reach & (log.phase <= canonical.phase(max(tau - 0.5, 0.0), tau, alpha_s)) & (log.t > log.t[first])
    return {
        "success": bool(completed and lift >= SUCCESS_HEIGHT and in_hand and tracked),
        "completed": bool(completed),
        "lift_height_m": lift,
        "in_hand": in_hand,
        "tracked": tracked,
        "max_tilt_before_grasp_rad": tilt,
        "tracking_rms_position_m": rms(error_p),
        "tracking_rms_orientation_rad": rms(error_q),
        "tracking_max_position_m": float(error_p.max()),
        "tracking_rms_position_near_grasp_m": rms(log.position_error[near]),
        "tracking_rms_orientation_near_grasp_rad": rms(log.orientation_error[near]),
        "tracking_rms_position_unperturbed_m": tracked_p,
        "tracking_rms_orientation_unperturbed_rad": tracked_q,
        "max_neighbour_displacement_m": float(moved.max()) if moved.size else 0.0,
        "reach_start_time_s": float(log.t[first]),
        "reach_start_position": log.hand_position[first].tolist(),
        "reach_start_quaternion": log.hand_quaternion[first].tolist(),
        "reach_duration_s": float(log.t[reach_index[-1]] - log.t[first]),
        "phase_delay_s": phase_delay(log, reach, tau, alpha_s),
        "span_s": [float(log.t[span[0]]), float(log.t[span[-1]])],
    }


def continuity(
    log: Telemetry,
    initializations: int,
    period: float,
    excluded: list[tuple[float, float]] = (),
    bar: float = MAX_HAND_STEP,
) -> dict:
    """Whether the run was one continuous simulation, measured from its telemetry.

    Continuous: the simulator was initialized once (``initializations``), the samples run from the start
    every ``period`` s without a gap, and the largest hand step between consecutive samples outside the
    ``excluded`` windows (perturbations: a push moves the hand itself, a moved goal speeds the reach up) is at most ``bar`` (m). Returns the
    verdict and the figures it rests on (SI units; the step over the whole run too)."""
    t = log.t
    steps = np.linalg.norm(np.diff(log.hand_position, axis=0), axis=1)
    outside = np.ones(len(steps), dtype=bool)
    for start, end in excluded:
        outside &= (t[1:] < start) | (t[:-1] > end)
    gap = float(np.diff(t).max()) if len(t) > 1 else float("inf")
    starts = bool(len(t) and t[0] <= period + 1e-9)

    def largest(mask):
        if not mask.any():
            return 0.0, float("nan")
        k = int(np.flatnonzero(mask)[np.argmax(steps[mask])])
        return float(steps[k]), float(t[k + 1])

    step, step_time = largest(outside)
    whole, whole_time = largest(np.ones(len(steps), dtype=bool))
    return {
        "continuous": bool(initializations == 1 and starts and gap <= period * (1 + 1e-6) and step <= bar),
        "initializations": int(initializations),
        "samples": int(len(t)),
        "max_sample_gap_s": gap,
        "hand_step_bar_m": float(bar),
        "max_hand_step_m": whole,
        "max_hand_step_time_s": whole_time,
        "max_hand_step_unperturbed_m": step,
        "max_hand_step_unperturbed_time_s": step_time,
    }


def reach_span(log: Telemetry, index: int) -> Optional[tuple[int, int]]:
    """(first, last) sample of target ``index``'s reach: from where its phase restarted to the hand-over;
    None if it never started."""
    reach = np.flatnonzero((log.target_index == index) & (log.stage == STAGES.index("reach")))
    if len(reach) == 0:
        return None
    return int(reach[int(np.argmax(log.phase[reach]))]), int(reach[-1])


def live_goal(
    log: Telemetry,
    index: int,
    at: int,
    bottle_slot: int,
    hand_yaw: float,
    approach_height: float,
    time_constant: float,
    grasp_tilt: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, str]:
    """The reach's live goal (pre-grasp position (3,), quaternion (4,)) at sample ``at``, and where it came
    from: the logged goal (``"telemetry"``) or, where the telemetry has none, rebuilt from the logged pose
    of the bottle in ``bottle_slot`` as :class:`~edmps_drake.pickup.grasp_goal.GraspGoal` builds it — the
    grasp at ``hand_yaw`` and ``grasp_tilt`` (0: the top grasp), its position low-pass filtered
    (``time_constant`` s) from the target's first sample, raised by ``approach_height`` (``"rebuilt from the
    logged bottle poses"``)."""
    if log.goal_position is not None and log.goal_quaternion is not None:
        return log.goal_position[at].copy(), log.goal_quaternion[at].copy(), "telemetry"
    from ..systems.pose import pose_transform, pose_vectors
    from .scene import bottle_grasp_pose

    def grasp(k):
        return bottle_grasp_pose(
            pose_transform(log.body_poses[k, bottle_slot, :3], log.body_poses[k, bottle_slot, 3:]), hand_yaw, grasp_tilt
        )

    mine = np.flatnonzero((log.target_index == index) & (np.arange(len(log.t)) <= at))
    # The target's samples up to ``at`` since it last became the target (the filter restarts there).
    start = mine[0]
    breaks = np.flatnonzero(np.diff(mine) > 1)
    if len(breaks):
        start = mine[breaks[-1] + 1]
    p_f = grasp(start).translation()
    for k in range(start + 1, at + 1):
        gain = 1.0 - np.exp(-(log.t[k] - log.t[k - 1]) / time_constant)
        p_f = p_f + gain * (grasp(k).translation() - p_f)
    _, q = pose_vectors(grasp(at))
    return (p_f + np.array([0.0, 0.0, approach_height]), q, "rebuilt from the logged bottle poses")


def executed_reach(log: Telemetry, span: tuple[int, int]):
    """The logged hand poses over a reach ``span`` (first, last) as a PoseTrajectory (times from 0)."""
    from ..trajectory import PoseTrajectory

    first, last = span
    rows = slice(first, last + 1)
    return PoseTrajectory(log.t[rows] - log.t[first], log.hand_position[rows], log.hand_quaternion[rows])


def grip_figures(log: Telemetry, index: int) -> dict:
    """The measured finger-bottle normal forces (N) while target ``index`` is held: the mean over the
    hold of the two fingers' mean, the least finger's minimum over it, and the largest over the whole
    pick-up; NaN where the hold was never reached or the forces were not logged."""
    nan = float("nan")
    if log.grip_force is None:
        return {"grip_force_hold_mean_N": nan, "grip_force_hold_min_N": nan, "grip_force_max_N": nan}
    mine = log.target_index == index
    hold = mine & (log.stage == STAGES.index("hold"))
    force = log.grip_force
    return {
        "grip_force_hold_mean_N": float(force[hold].mean()) if hold.any() else nan,
        "grip_force_hold_min_N": float(force[hold].min()) if hold.any() else nan,
        "grip_force_max_N": float(force[mine].max()) if mine.any() else nan,
    }


def stage_figures(log: Telemetry, index: int) -> dict:
    """Per stage of target ``index`` (by name, in the order run): its duration (s), the logged phase at
    its start (the highest: a stage opens a step before its phase restarts) and at its end, and whether
    the phase advanced in it — fell by at least :data:`PHASE_ADVANCE` of its unit range (the tail of a
    previous stage's decay, 0.009 -> 0.004, is not a phase running). The phase is read in the stage it
    belongs to, not the reach's."""
    mine = log.target_index == index
    period = float(np.median(np.diff(log.t))) if len(log.t) > 1 else 0.0
    figures = {}
    for code in sorted(set(log.stage[mine].tolist())):
        if not 0 <= code < len(STAGES):
            continue
        rows = np.flatnonzero(mine & (log.stage == code))
        start, end = float(log.phase[rows].max()), float(log.phase[rows[-1]])
        figures[STAGES[code]] = {
            "duration_s": float(log.t[rows[-1]] - log.t[rows[0]]) + period,
            "phase_start": start,
            "phase_end": end,
            "phase_advanced": bool(start - end >= PHASE_ADVANCE),
        }
    return figures
