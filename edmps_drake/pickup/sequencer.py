"""The task sequencer of a continuous pick-up of several bottles: reach (learned) -> approach -> close -> lift
-> hold -> place -> release -> retreat -> the next reach, every stage on the canonical system's phase, each
handing over on arrival or failing by name; all of it discrete state in the Context."""

from __future__ import annotations

from typing import Mapping, Optional, Sequence

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from ..systems.edmp.canonical_system import PHASE_FLOOR
from ..systems.robot.impedance_controller import DEFAULT_STIFFNESS, as_gains
from ..systems.pose import pose_transform, pose_vectors
from .stages import (
    CAP_WIDTH_TOLERANCE,
    FINGER_STALL_SPEED,
    IN_HAND_DISTANCE,
    StagePrimitive,
    arrived,
    nominal_progress,
    phase_ran_out,
)

#: Stage codes of the ``stage`` output port, in order; ``done`` follows the last retreat.
STAGES = ("reach", "approach", "close", "lift", "hold", "place", "release", "retreat", "done")
#: Nominal durations τ (s) of the stages after the reach: the canonical system's τ of each.
STAGE_DURATIONS = {
    "approach": 1.0,
    "close": 0.6,
    "lift": 1.0,
    "hold": 1.0,
    "place": 1.0,
    "release": 0.5,
    "retreat": 0.8,
}
#: The stages after the reach are held back this much harder by a tracking error than the reach
#: (α_e x 16: with the default, a 1 cm error slows a stage to a fifth, the 15 mm of a 30 N push
#: to a tenth, the 0.65 mm sag of the payload by 2 %): the manipulation stiffness is higher than
#: the reach's, so the same push deflects the hand less.
STAGE_ERROR_GAIN_FACTOR = 16.0
#: The constant stiffness of the stages after the reach ([k_rot (N·m/rad); k_x, k_y, k_z (N/m)]):
#: stiff vertically, so the unmodelled 0.4 kg bottle sags 0.65 mm (2 mm at 2000 N/m: the whole
#: arrival tolerance), compliant horizontally, so contacts and pushes stay gentle.
MANIPULATION_STIFFNESS = np.array([*DEFAULT_STIFFNESS[:3], DEFAULT_STIFFNESS[3], DEFAULT_STIFFNESS[4], 6000.0])
#: A stage that has not handed over this long (s) after its nominal duration has failed.
TIMEOUT_MARGIN = 3.0
#: Why a stage failed (the ``cause`` of a target's outcome).
CAUSES = ("timeout", "closed on nothing", "dropped")
_TIMED = STAGES[1:-1]
_PER_TARGET = len(STAGES) - 1  # canonical movements per target: reach ... retreat
_MOVING = ("approach", "lift", "place", "retreat")
_CLOSED = ("close", "lift", "hold", "place")
#: These stages hand over on arrival (once their phase has run out), the others on the fingers.
_ARRIVING = ("reach", *_MOVING, "hold")
#: The in-hand check runs in these stages (from closure to release).
_CARRYING = ("lift", "hold", "place")
#: Where a failure goes: open the hand, then retreat up; a failed retreat goes on to the next target.
_ON_FAILURE = {
    "reach": "retreat",
    "approach": "release",
    "close": "release",
    "lift": "release",
    "hold": "release",
    "place": "release",
    "release": "retreat",
    "retreat": None,
}
# Discrete state "mode": [stage, slot, stage start (s), reach movement, phase movement, started | p0, q0 |
# latched grasp p, q | the stage's goal p, q as of the last update | u̇ of the last step (1/s)];
# "outcomes": per target [code (0 none, 1 failed, 2 dropped), stage, time (s), cause].
_STAGE, _SLOT, _START, _REACH_MOVEMENT, _PHASE_MOVEMENT, _STARTED = range(6)
_P0, _Q0, _GP, _GQ, _P1, _Q1 = slice(6, 9), slice(9, 13), slice(13, 16), slice(16, 20), slice(20, 23), slice(23, 27)
_U_RATE = 27
_RECOVERING = 28  # from a failure to the next reach: 1 braking, 2 at rest (open)
_HELD_WIDTH = 29  # the width command while braking: the failed stage's
BRAKING, AT_REST = 1.0, 2.0
#: After a failure the hand is held where it is (re-anchored to the measured pose at every update,
#: so only the damping acts), its fingers as they were, until it moves slower than this (m/s, rad/s);
#: then the fingers open (opening them on a hand in flight flings what is still between them) ...
RECOVERY_REST_SPEED = 0.05
#: ... and then retreats to the safe pose above the grasp from there; a retreat may take this long (s)
#: per metre of its path beyond its τ plus margin (a recovery can start far from where it was planned).
RETREAT_TIME_PER_METRE = 10.0
FAILED, DROPPED = 1, 2


def phase_plan(reach_durations: Sequence[float], durations: Mapping[str, float] = STAGE_DURATIONS) -> tuple[float, ...]:
    """The canonical system's τ (s) per movement of a run: per target its reach τ, then each stage's."""
    return tuple(float(tau) for reach in reach_durations for tau in (reach, *(durations[s] for s in _TIMED)))


def phase_error_gains(n_targets: int, error_gain: float, factor: float = STAGE_ERROR_GAIN_FACTOR) -> tuple[float, ...]:
    """The canonical system's α_e (1/m²) per movement of :func:`phase_plan`: ``error_gain`` for each
    reach, ``factor`` times it for the stages after it (0 turns phase stopping off everywhere)."""
    return tuple(
        float(error_gain) * (1.0 if stage == 0 else float(factor))
        for _ in range(n_targets)
        for stage in range(_PER_TARGET)
    )


class TaskSequencer(LeafSystem):
    """Switches the controller's references through the stages of picking up bottle after bottle.

    .. pydrake_system::

        name: TaskSequencer
        input_ports:
        - reach_pose
        - reach_velocity
        - reach_acceleration
        - reach_stiffness
        - reach_movement
        - phase
        - phase_rate
        - phase_movement
        - grasp_pose
        - pre_grasp_pose
        - measured_grasp_pose
        - hand_pose
        - hand_velocity
        - finger_state
        output_ports:
        - desired_pose
        - desired_spatial_velocity
        - desired_spatial_acceleration
        - stiffness
        - width_command
        - stage
        - target
        - movement
        - phase_movement
        - reach_phase
        - reach_phase_rate
        - goal_pose
        - sample_time
        - settle

    **One clock.** Every stage is a movement of the one canonical system
    (``phase``, ``phase_rate``, and ``phase_movement``: the movement the
    phase belongs to): ``phase_movement`` (output) counts the stages of the
    flat plan (:meth:`phase_plan`, the canonical system's τ per movement),
    and its desired-pose input must be this system's ``desired_pose`` — phase
    stopping acts in every stage. The reach passes the learned movement
    through (``reach_*``, from the EDMP's pose assembler and the stiffness
    schedule) once ``reach_movement`` (the transformation systems' counter)
    shows that the movement it asked for (``movement``) has started;
    ``reach_phase`` / ``reach_phase_rate`` give the EDMP the phase during its
    reach only (the floor and 0 otherwise: the EDMP waits). Approach, lift,
    place and retreat are :class:`StagePrimitive` motions in the phase's
    nominal progress from the commanded pose at hand-over to the stage's
    goal; close, hold and release hold the pose while the phase runs on.

    **Hand-over on arrival.** A moving stage (and the reach, and the hold)
    ends when its phase has run out and the measured hand (``hand_pose``,
    ``hand_velocity`` [ω; v]) has arrived on the stage's goal (:func:`arrived`);
    the close when the fingers (``finger_state``: [q_l, q_r, v_l, v_r]) have
    stopped on the cap; the release when they are open. A stage that does
    not hand over within its τ + ``timeout_margin`` fails (``timeout``); a
    close whose fingers stop on nothing fails (``closed on nothing``); from
    closure to release the cap's grasp frame (``measured_grasp_pose``) must
    stay within ``in_hand_distance`` of the hand, or the bottle is
    ``dropped``. A failed or dropped target is recorded (:meth:`outcomes`),
    and the sequence goes on safely: open, retreat up, the next target.

    **Goals.** The reach goes to ``pre_grasp_pose`` and the approach to
    ``grasp_pose``, both live (the filtered measured bottle) until the
    fingers close; then the grasp pose is latched and the lift (by
    ``lift_height``), the put-down (``place_clearance`` above the grasp) and
    the retreat (``approach_height`` above it) are relative to it.
    ``goal_pose`` is the current stage's goal. Every output changes at
    updates only: the live goals are sampled at the update, and a stage
    moves at the phase rate of the step that started there (as the EDMP's κ).

    - The desired pose, twist and acceleration describe ``sample_time`` (1, s),
      one period after the last update: connect it to the controller's
      ``reference_time``.
    - ``stage`` (1): index in :data:`STAGES`; ``target`` (1): the bottle being
      picked up; ``movement`` (1): the reach counter (0 for the first target);
      ``width_command`` (1, m) for the gripper.

    State (all in the Context, discrete, updated every ``dt``): stage, slot in
    ``targets``, stage start time, both movement counters, the stage's start
    pose, the latched grasp pose, the stage's goal, the last step's u̇, and
    per target its outcome.
    """

    def __init__(
        self,
        targets: Sequence[int],
        reach_durations,
        dt: float,
        *,
        alpha_s: float,
        open_width: float,
        closed_width: float = 0.0,
        cap_width: float,
        approach_height: float,
        lift_height: float,
        place_clearance: float,
        durations: Mapping[str, float] = STAGE_DURATIONS,
        timeout_margin: float = TIMEOUT_MARGIN,
        in_hand_distance: float = IN_HAND_DISTANCE,
        stiffness=MANIPULATION_STIFFNESS,
    ):
        """Args:
        targets: the bottles to pick up, in order (indices for the ``target`` output, e.g. into a
            :class:`GraspGoal`'s bottles); at least one.
        reach_durations: τ (s) of each target's reach (one, or one per target).
        dt: update period (s).
        alpha_s: the canonical system's α_s (the phase's nominal progress).
        open_width, closed_width: gripper commands (m).
        cap_width: the gap (m) of fingers closed on the cap.
        approach_height: height (m) of the pre-grasp pose over the grasp pose (the retreat's end).
        lift_height: how far (m) the bottle is lifted.
        place_clearance: the bottle is put down this far (m) above where it was grasped.
        durations: nominal τ (s) per stage after the reach (every key of ``STAGE_DURATIONS``).
        timeout_margin: s beyond a stage's τ after which it has failed.
        in_hand_distance: m, the in-hand check's bound.
        stiffness: the 6-vector used after the reach.
        """
        LeafSystem.__init__(self)
        self._targets = [int(t) for t in targets]
        if not self._targets:
            raise ValueError("targets must name at least one bottle to pick up")
        taus = np.atleast_1d(np.asarray(reach_durations, dtype=float))
        if not (taus.size and np.all(np.isfinite(taus) & (taus > 0.0))):
            raise ValueError(
                f"reach_durations must be positive durations in s, one or one per target; got {reach_durations!r}"
            )
        missing = [stage for stage in _TIMED if not float(durations.get(stage, 0.0)) > 0.0]
        if missing:
            raise ValueError(
                f"durations must give every stage after the reach a positive time in s; "
                f"missing or not positive: {missing}"
            )
        if not (np.isfinite(float(open_width)) and float(open_width) > 0.0):
            raise ValueError(f"open_width must be a positive gripper opening in m; got {open_width!r}")
        self._reach_taus = tuple(float(t) for t in taus)
        self._durations = {stage: float(durations[stage]) for stage in _TIMED}
        self._alpha_s = float(alpha_s)
        self._open, self._closed, self._cap = float(open_width), float(closed_width), float(cap_width)
        self._up = {"approach": float(approach_height), "lift": float(lift_height), "place": float(place_clearance)}
        self._timeout_margin = float(timeout_margin)
        self._in_hand = float(in_hand_distance)
        self._stiffness = as_gains("stiffness", stiffness, 6)
        mode = np.zeros(30)
        mode[_Q0.start] = mode[_GQ.start] = mode[_Q1.start] = 1.0
        self._mode = self.DeclareDiscreteState(mode)
        self._sample_time_index = self.DeclareDiscreteState(np.array([0.0]))
        self._outcome_index = self.DeclareDiscreteState(np.zeros(4 * len(self._targets)))
        self._dt = float(dt)
        pose = lambda: AbstractValue.Make(RigidTransform())  # noqa: E731
        self._reach_pose = self.DeclareAbstractInputPort("reach_pose", pose())
        self._reach_velocity = self.DeclareVectorInputPort("reach_velocity", 6)
        self._reach_acceleration = self.DeclareVectorInputPort("reach_acceleration", 6)
        self._reach_stiffness = self.DeclareVectorInputPort("reach_stiffness", 6)
        self._reach_movement = self.DeclareVectorInputPort("reach_movement", 1)
        self._phase = self.DeclareVectorInputPort("phase", 1)
        self._phase_rate = self.DeclareVectorInputPort("phase_rate", 1)
        self._phase_movement = self.DeclareVectorInputPort("phase_movement", 1)
        self._grasp = self.DeclareAbstractInputPort("grasp_pose", pose())
        self._pre_grasp = self.DeclareAbstractInputPort("pre_grasp_pose", pose())
        self._measured_grasp = self.DeclareAbstractInputPort("measured_grasp_pose", pose())
        self._hand = self.DeclareAbstractInputPort("hand_pose", pose())
        self._hand_velocity = self.DeclareVectorInputPort("hand_velocity", 6)
        self._fingers = self.DeclareVectorInputPort("finger_state", 4)
        self.DeclarePeriodicDiscreteUpdateEvent(dt, 0.0, self._update)

        # Every output changes at updates only (state, and the phase: the canonical system's state), so
        # the controller's steps between updates evaluate nothing here: the goal is sampled at the
        # update, and the stage moves at the phase rate of the last step (as the EDMP's κ).
        state = {self.xd_ticket()}
        own = state | {self._phase_movement.ticket()}
        self._goal_cache = self.DeclareCacheEntry(
            "stage goal", ValueProducer(allocate=lambda: AbstractValue.Make(None), calc=self._calc_goal), state
        )
        self._passing_cache = self.DeclareCacheEntry(
            "passing",
            ValueProducer(allocate=lambda: AbstractValue.Make(False), calc=self._calc_passing),
            state | {self._reach_movement.ticket()},
        )
        self._pose_cache = self.DeclareCacheEntry(
            "stage pose",
            ValueProducer(allocate=lambda: AbstractValue.Make(None), calc=self._calc_stage_pose),
            own | {self._goal_cache.ticket(), self._phase.ticket()},
        )
        passing = state | {self._passing_cache.ticket()}
        self.DeclareAbstractOutputPort(
            "desired_pose",
            pose,
            self._calc_pose,
            prerequisites_of_calc=passing | {self._pose_cache.ticket(), self._reach_pose.ticket()},
        )
        rates = own | {self._goal_cache.ticket(), self._phase.ticket()}
        self.DeclareVectorOutputPort(
            "desired_spatial_velocity",
            6,
            self._calc_velocity,
            prerequisites_of_calc=passing | rates | {self._reach_velocity.ticket()},
        )
        self.DeclareVectorOutputPort(
            "desired_spatial_acceleration",
            6,
            self._calc_acceleration,
            prerequisites_of_calc=passing | rates | {self._reach_acceleration.ticket()},
        )
        self.DeclareVectorOutputPort(
            "stiffness", 6, self._calc_stiffness, prerequisites_of_calc=passing | {self._reach_stiffness.ticket()}
        )
        self.DeclareVectorOutputPort("width_command", 1, self._calc_width, prerequisites_of_calc=state)
        self.DeclareVectorOutputPort("stage", 1, self._calc_stage, prerequisites_of_calc=state)
        self.DeclareVectorOutputPort("target", 1, self._calc_target, prerequisites_of_calc=state)
        self.DeclareVectorOutputPort("movement", 1, self._state_output(_REACH_MOVEMENT), prerequisites_of_calc=state)
        self.DeclareVectorOutputPort(
            "phase_movement", 1, self._state_output(_PHASE_MOVEMENT), prerequisites_of_calc=state
        )
        self.DeclareVectorOutputPort(
            "reach_phase", 1, self._calc_reach_phase, prerequisites_of_calc=own | {self._phase.ticket()}
        )
        self.DeclareVectorOutputPort(
            "reach_phase_rate", 1, self._calc_reach_phase_rate, prerequisites_of_calc=own | {self._phase_rate.ticket()}
        )
        self.DeclareAbstractOutputPort(
            "goal_pose", pose, self._calc_goal_pose, prerequisites_of_calc={self._goal_cache.ticket()}
        )
        self.DeclareVectorOutputPort("sample_time", 1, self._calc_sample_time, prerequisites_of_calc=state)
        self.DeclareVectorOutputPort(
            "settle",
            1,
            self._calc_settle,
            prerequisites_of_calc=own | {self._phase.ticket(), self._reach_movement.ticket()},
        )

    # -- the plan ------------------------------------------------------------
    @property
    def targets(self) -> list[int]:
        return list(self._targets)

    def reach_duration(self, slot: int) -> float:
        return self._reach_taus[min(slot, len(self._reach_taus) - 1)]

    def phase_plan(self) -> tuple[float, ...]:
        """τ (s) of every canonical movement, in order: per target its reach, then the stages after it."""
        return phase_plan([self.reach_duration(slot) for slot in range(len(self._targets))], self._durations)

    @staticmethod
    def phase_movement_of(slot: int, stage: str) -> int:
        """The canonical movement of ``stage`` of the ``slot``-th target (an index into :meth:`phase_plan`)."""
        return slot * _PER_TARGET + STAGES.index(stage)

    # -- state -------------------------------------------------------------
    def _x(self, context) -> np.ndarray:
        return context.get_discrete_state(self._mode).get_value()

    def stage(self, context) -> str:
        """The name of the current stage."""
        return STAGES[int(self._x(context)[_STAGE])]

    def slot(self, context) -> int:
        """Which target of the order (its position in it) the sequence is at."""
        return int(self._x(context)[_SLOT])

    def outcomes(self, context) -> list[Optional[dict]]:
        """Per target of the order: None (not failed, so far), or {"outcome": "failed" | "dropped",
        "stage", "cause", "time_s"}."""
        rows = context.get_discrete_state(self._outcome_index).get_value().reshape(-1, 4)
        return [
            None
            if code == 0
            else {
                "outcome": "dropped" if code == DROPPED else "failed",
                "stage": STAGES[int(stage)],
                "cause": CAUSES[int(cause)],
                "time_s": float(time),
            }
            for code, stage, time, cause in rows
        ]

    def _own_phase(self, context) -> bool:
        """Whether the canonical system's phase belongs to the current stage (it restarts one step after)."""
        return float(self._phase_movement.Eval(context)[0]) == self._x(context)[_PHASE_MOVEMENT]

    def _progress(self, context) -> tuple[float, float]:
        """(u, u̇) of the current stage at the sample time: 0 until its phase has started; u̇ of the last step."""
        if not self._own_phase(context):
            return 0.0, 0.0
        u = nominal_progress(float(self._phase.Eval(context)[0]), 0.0, self._alpha_s)[0]
        return u, (self._x(context)[_U_RATE] if u < 1.0 else 0.0)

    # -- goals and the stage pose ---------------------------------------------
    def _calc_goal(self, context, value) -> None:
        """(goal p, goal q, primitive or None) of the current stage, as of the last update."""
        x = self._x(context)
        p0, q0, p1, q1 = x[_P0].copy(), x[_Q0].copy(), x[_P1].copy(), x[_Q1].copy()
        moving = STAGES[int(x[_STAGE])] in _MOVING
        value.set_value((p1, q1, StagePrimitive(p0, q0, p1, q1) if moving else None))

    def _goal_now(self, context, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The goal (p, q) of the stage in ``x`` (a state vector) from the inputs now (the live goals)."""
        name = STAGES[int(x[_STAGE])]
        p0, q0, grasp_p, grasp_q = x[_P0].copy(), x[_Q0].copy(), x[_GP].copy(), x[_GQ].copy()
        up = np.array([0.0, 0.0, 1.0])
        if name == "reach":
            p1, q1 = pose_vectors(self._pre_grasp.Eval(context))
        elif name == "approach":
            p1, q1 = pose_vectors(self._grasp.Eval(context))
        elif name in ("lift", "place"):
            p1, q1 = grasp_p + self._up[name] * up, grasp_q
        elif name == "retreat":
            p1, q1 = grasp_p + self._up["approach"] * up, grasp_q
            p1[2] = max(p1[2], p0[2])  # never down: a retreat after a failure goes up or stays
        else:  # close, hold, release, done: hold the start pose
            p1, q1 = p0, q0
        return p1, q1

    def _calc_stage_pose(self, context, value) -> None:
        x = self._x(context)
        _, _, primitive = self._goal_cache.Eval(context)
        if primitive is None:
            value.set_value((x[_P0].copy(), x[_Q0].copy()))
            return
        value.set_value(primitive.pose(self._progress(context)[0]))

    def _rates(self, context) -> tuple[np.ndarray, np.ndarray]:
        primitive = self._goal_cache.Eval(context)[2]
        if primitive is None:
            return np.zeros(6), np.zeros(6)
        return primitive.rates(*self._progress(context))

    def _reach_started(self, context) -> bool:
        return float(self._reach_movement.Eval(context)[0]) == self._x(context)[_REACH_MOVEMENT]

    def _calc_passing(self, context, value) -> None:
        """Whether the outputs are the reach's: in the reach stage once the reach has started (before
        the first hand-over always: the transformation system describes the start at rest until then)."""
        x = self._x(context)
        value.set_value(bool(x[_STAGE] == 0 and (x[_STARTED] == 0.0 or self._reach_started(context))))

    def _commanded(self, context) -> tuple[np.ndarray, np.ndarray]:
        """The pose the controller is commanded now (p, q)."""
        if self._passing_cache.Eval(context):
            return pose_vectors(self._reach_pose.Eval(context))
        return self._pose_cache.Eval(context)

    # -- the update: hand-over, failure, the next stage ------------------------
    def _hand_motion(self, context):
        p, q = pose_vectors(self._hand.Eval(context))
        return p, q, float(np.linalg.norm(self._hand_velocity.Eval(context)[3:]))

    def _handed_over(self, context, name: str) -> bool:
        if name in ("close", "release"):
            q_left, q_right, v_left, v_right = self._fingers.Eval(context)
            gap, stopped = q_left + q_right, abs(v_left + v_right) < FINGER_STALL_SPEED
            if name == "release":
                return bool(gap >= self._open - CAP_WIDTH_TOLERANCE and self._x(context)[_RECOVERING] != BRAKING)
            return bool(self._own_phase(context) and stopped and abs(gap - self._cap) <= CAP_WIDTH_TOLERANCE)
        if name == "reach" and not self._reach_started(context):
            return False
        if not (self._own_phase(context) and phase_ran_out(float(self._phase.Eval(context)[0]), self._alpha_s)):
            return False
        return arrived(*self._hand_motion(context), *self._goal_now(context, self._x(context)))

    def _at_rest(self, context) -> bool:
        twist = self._hand_velocity.Eval(context)
        return bool(np.linalg.norm(twist[3:]) < RECOVERY_REST_SPEED and np.linalg.norm(twist[:3]) < RECOVERY_REST_SPEED)

    def _failure(self, context, name: str, elapsed: float) -> Optional[tuple[int, str]]:
        """(outcome code, cause) when the current stage has failed now, else None."""
        if name in _CARRYING:
            cap = self._measured_grasp.Eval(context).translation()
            if np.linalg.norm(cap - self._hand.Eval(context).translation()) > self._in_hand:
                return DROPPED, "dropped"
        if name == "close":
            q_left, q_right, v_left, v_right = self._fingers.Eval(context)
            if q_left + q_right < self._cap - CAP_WIDTH_TOLERANCE and abs(v_left + v_right) < FINGER_STALL_SPEED:
                return FAILED, "closed on nothing"
        slot = int(self._x(context)[_SLOT])
        x = self._x(context)
        tau = self.reach_duration(slot) if name == "reach" else self._durations[name]
        if name == "retreat":
            tau += RETREAT_TIME_PER_METRE * float(np.linalg.norm(x[_P1] - x[_P0]))
        if elapsed > tau + self._timeout_margin:
            return FAILED, "timeout"
        return None

    def _update(self, context, discrete_state) -> None:
        t = context.get_time()
        discrete_state.get_mutable_vector(self._sample_time_index).SetAtIndex(0, t + self._dt)
        x = self._x(context).copy()
        name = STAGES[int(x[_STAGE])]
        if name == "done":
            return
        slot = int(x[_SLOT])
        # The phase rate of the step that starts now (the canonical system's own; restarting from s = 1
        # when its phase is not yet the stage's): the stage's speed until the next update.
        s_now = float(self._phase.Eval(context)[0]) if self._own_phase(context) else 1.0
        _, x[_U_RATE] = nominal_progress(s_now, float(self._phase_rate.Eval(context)[0]), self._alpha_s)
        failure = self._failure(context, name, t - x[_START])
        if failure is not None:
            code, cause = failure
            outcomes = context.get_discrete_state(self._outcome_index).get_value().copy()
            if outcomes[4 * slot] == 0.0:  # the first failure is the target's (a drop, not what follows)
                outcomes[4 * slot : 4 * slot + 4] = [code, STAGES.index(name), t, CAUSES.index(cause)]
                discrete_state.get_mutable_vector(self._outcome_index).SetFromVector(outcomes)
            following = _ON_FAILURE[name]
        elif self._handed_over(context, name):
            following = STAGES[STAGES.index(name) + 1] if name != "retreat" else None
        else:
            if x[_RECOVERING] == BRAKING and name == "release":
                # Braking: the hold is re-anchored to the measured hand, so no spring pulls the
                # thrown arm back across its workspace; the damping alone brings it to rest.
                x[_P0], x[_Q0] = pose_vectors(self._hand.Eval(context))
                if self._at_rest(context):
                    x[_RECOVERING] = AT_REST
            x[_P1], x[_Q1] = self._goal_now(context, x)
            discrete_state.get_mutable_vector(self._mode).SetFromVector(x)
            return
        # A failed stage, and the braking after it, hand over from where the hand is (it may be far
        # from where it was commanded).
        from_hand = failure is not None or (x[_RECOVERING] and name == "release")
        p, q = pose_vectors(self._hand.Eval(context)) if from_hand else self._commanded(context)
        if failure is not None:
            x[_RECOVERING] = BRAKING
            x[_HELD_WIDTH] = self._closed if name in _CLOSED else self._open
        if name in ("reach", "approach"):
            # The fingers close (or the reach gave up) here: the live grasp goal is latched.
            x[_GP], x[_GQ] = pose_vectors(self._grasp.Eval(context))
        if following is None:  # after the retreat: the next target's reach, or done
            if slot + 1 < len(self._targets):
                slot, following = slot + 1, "reach"
                x[_REACH_MOVEMENT] += 1
                x[_RECOVERING] = 0.0
            else:
                following = "done"
        x[_STAGE], x[_SLOT], x[_START], x[_STARTED] = STAGES.index(following), slot, t, 1.0
        if following != "done":
            x[_PHASE_MOVEMENT] = self.phase_movement_of(slot, following)
        x[_P0], x[_Q0] = p, q
        x[_P1], x[_Q1] = self._goal_now(context, x)
        discrete_state.get_mutable_vector(self._mode).SetFromVector(x)

    # -- outputs -------------------------------------------------------------
    def _calc_pose(self, context, output) -> None:
        output.set_value(
            pose_transform(*self._commanded(context))
            if not self._passing_cache.Eval(context)
            else self._reach_pose.Eval(context)
        )

    def _calc_velocity(self, context, output: BasicVector) -> None:
        output.SetFromVector(
            self._reach_velocity.Eval(context) if self._passing_cache.Eval(context) else self._rates(context)[0]
        )

    def _calc_acceleration(self, context, output: BasicVector) -> None:
        output.SetFromVector(
            self._reach_acceleration.Eval(context) if self._passing_cache.Eval(context) else self._rates(context)[1]
        )

    def _calc_stiffness(self, context, output: BasicVector) -> None:
        # The schedule only once the reach's own movement has started (the pose's gate): before that
        # the phase still belongs to the previous movement and the schedule is at its end.
        output.SetFromVector(
            self._reach_stiffness.Eval(context) if self._passing_cache.Eval(context) else self._stiffness
        )

    def _calc_width(self, context, output: BasicVector) -> None:
        x = self._x(context)
        if x[_RECOVERING] == BRAKING and STAGES[int(x[_STAGE])] == "release":
            output.SetAtIndex(0, x[_HELD_WIDTH])
            return
        output.SetAtIndex(0, self._closed if self.stage(context) in _CLOSED else self._open)

    def _calc_stage(self, context, output: BasicVector) -> None:
        output.SetAtIndex(0, self._x(context)[_STAGE])

    def _calc_target(self, context, output: BasicVector) -> None:
        output.SetAtIndex(0, float(self._targets[int(self._x(context)[_SLOT])]))

    def _state_output(self, index: int):
        def calc(context, output: BasicVector) -> None:
            output.SetAtIndex(0, self._x(context)[index])

        return calc

    def _reaching(self, context) -> bool:
        return self._x(context)[_STAGE] == 0 and self._own_phase(context)

    def _calc_reach_phase(self, context, output: BasicVector) -> None:
        output.SetAtIndex(0, float(self._phase.Eval(context)[0]) if self._reaching(context) else PHASE_FLOOR)

    def _calc_reach_phase_rate(self, context, output: BasicVector) -> None:
        output.SetAtIndex(0, float(self._phase_rate.Eval(context)[0]) if self._reaching(context) else 0.0)

    def _calc_goal_pose(self, context, output) -> None:
        p, q, _ = self._goal_cache.Eval(context)
        output.set_value(pose_transform(p, q))

    def settling(self, context) -> bool:
        """Whether the stage is waiting for arrival: one that hands over on arrival (:data:`_ARRIVING`)
        whose own phase has run out (its reference is at rest on the goal), so what still separates
        the hand from it is static, for the controller's settling integral to remove."""
        name = self.stage(context)
        if name not in _ARRIVING or (name == "reach" and not self._reach_started(context)):
            return False
        return bool(self._own_phase(context) and phase_ran_out(float(self._phase.Eval(context)[0]), self._alpha_s))

    def _calc_settle(self, context, output: BasicVector) -> None:
        output.SetAtIndex(0, 1.0 if self.settling(context) else 0.0)

    def _calc_sample_time(self, context, output: BasicVector) -> None:
        output.SetAtIndex(0, float(context.get_discrete_state(self._sample_time_index).get_value()[0]))
