"""What a continuous pick-up run did, from its 100 Hz telemetry: per target and per perturbation."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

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
    #: The current stage's goal (N, 3) m and (N, 4): the live goal through the reach and the approach.
    goal_position: Optional[np.ndarray] = None
    goal_quaternion: Optional[np.ndarray] = None

    @classmethod
    def from_log(cls, times: np.ndarray, data: np.ndarray, layout: dict) -> "Telemetry":
        """From a VectorLogSink's ``sample_times()`` and ``data()`` (signals x N)."""
        # A copy: the log's arrays are views into the Context, which dies with the simulator.
        rows = np.array(data, dtype=float).T
        part = {name: rows[:, sl] for name, sl in layout.items()}
        return cls(np.asarray(times, dtype=float).copy(), part["hand_position"], part["hand_quaternion"],
                   part["desired_position"], part["desired_quaternion"], part["phase"][:, 0],
                   part["stiffness"], np.rint(part["target_index"][:, 0]).astype(int),
                   np.rint(part["stage"][:, 0]).astype(int), part["bodies"].reshape(len(rows), -1, 7),
                   part["goal_position"], part["goal_quaternion"])

    def arrays(self) -> dict[str, np.ndarray]:
        """The trajectory.npz fields (``stage`` indexes ``stage_names``)."""
        fields = {"t": self.t, "hand_position": self.hand_position, "hand_quaternion": self.hand_quaternion,
                  "desired_position": self.desired_position, "desired_quaternion": self.desired_quaternion,
                  "phase": self.phase, "stiffness": self.stiffness, "target_index": self.target_index,
                  "stage": self.stage, "stage_names": np.array(STAGES), "bottle_poses": self.body_poses}
        if self.goal_position is not None:
            fields.update(goal_position=self.goal_position, goal_quaternion=self.goal_quaternion)
        return fields

    @property
    def position_error(self) -> np.ndarray:
        """|p_d - p| (N,) m."""
        return np.linalg.norm(self.desired_position - self.hand_position, axis=1)

    @property
    def orientation_error(self) -> np.ndarray:
        """Angle (N,) rad between the commanded and the measured hand orientation."""
        dot = np.abs(np.sum(self.desired_quaternion * self.hand_quaternion, axis=1))
        return 2.0 * np.arccos(np.clip(dot, -1.0, 1.0))

    def max_hand_step(self) -> float:
        """Largest hand displacement (m) between consecutive samples over the whole run."""
        return float(np.linalg.norm(np.diff(self.hand_position, axis=0), axis=1).max()) if len(self.t) > 1 else 0.0


def _nominal_time(phase: np.ndarray, tau: float, alpha_s: float) -> np.ndarray:
    return -tau / alpha_s * np.log(np.maximum(phase, 1e-300))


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
        if np.all(inside[k:k + span]):          # shorter at the end of the search: what is left
            return deviation, float(max(log.t[after[k]] - end, 0.0))
    return deviation, float("inf")


def assess_target(log: Telemetry, index: int, bottle_slot: int, tau: float, alpha_s: float,
                  excluded: list[tuple[float, float]] = ()) -> Optional[dict]:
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
    near = reach & (log.phase <= np.exp(-alpha_s * max(tau - 0.5, 0.0) / tau)) & (log.t > log.t[first])
    return {"success": bool(completed and lift >= SUCCESS_HEIGHT and in_hand and tracked),
            "completed": bool(completed), "lift_height_m": lift, "in_hand": in_hand, "tracked": tracked,
            "max_tilt_before_grasp_rad": tilt,
            "tracking_rms_position_m": rms(error_p), "tracking_rms_orientation_rad": rms(error_q),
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
            "span_s": [float(log.t[span[0]]), float(log.t[span[-1]])]}
