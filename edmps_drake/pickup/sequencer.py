"""The task sequencer of a continuous pick-up of several bottles: reach (learned) -> approach -> close -> lift
-> hold -> place -> release -> retreat -> the next reach, as discrete state in the Context."""
from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from ..systems.robot.impedance_controller import DEFAULT_STIFFNESS, as_gains
from .pose_segment import PoseSegment
from ..systems.pose import pose_transform, pose_vectors

#: Stage codes of the ``stage`` output port, in order; ``done`` follows the last retreat.
STAGES = ("reach", "approach", "close", "lift", "hold", "place", "release", "retreat", "done")
#: Default durations (s) of the stages after the reach.
STAGE_DURATIONS = {"approach": 1.0, "close": 0.6, "lift": 1.0, "hold": 1.0, "place": 1.0,
                   "release": 0.5, "retreat": 0.8}
_TIMED = STAGES[1:-1]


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
        - grasp_pose
        output_ports:
        - desired_pose
        - desired_spatial_velocity
        - desired_spatial_acceleration
        - stiffness
        - width_command
        - stage
        - target
        - movement
        - sample_time

    During ``reach`` it passes the learned movement through (``reach_*``,
    from the pose assembler of the EDMP systems, and the scheduled
    ``reach_stiffness``) once ``reach_movement`` (the transformation
    system's ``movement``) shows that the movement it asked for has
    started; until then (one update) it holds the last pose. The reach ends when the ``phase`` has decayed to
    ``reach_end_phase`` — so a movement slowed by phase stopping is given the
    time it needs. The later stages are straight minimum-jerk segments
    (:class:`PoseSegment`) at the constant manipulation ``stiffness``: the
    approach from the commanded pose where the reach handed over to
    ``grasp_pose`` (the target bottle's grasp pose as measured then), the
    lift, the hold, the put-down, the release and the retreat to the
    pre-grasp pose; then the reach to the next target starts, from wherever
    the hand is (``movement`` counts up, which restarts the EDMP).

    - The desired pose, twist and acceleration describe ``sample_time`` (1, s),
      one period after the last update (as the transformation systems'
      outputs do): they change at updates only; connect ``sample_time`` to
      the controller's ``reference_time``, which takes them to its own time.
    - ``stage`` (1): index in :data:`STAGES`; ``target`` (1): the bottle
      being picked up (an entry of ``targets``); ``movement`` (1): the
      reach counter (0 for the first target) for the EDMP systems;
      ``width_command`` (1, m) for the gripper.

    State (all in the Context, discrete, updated every ``dt``): stage, slot
    in ``targets``, stage start time (s), movement, the current segment
    (t0, duration, p0, q0, p1, q1, width; a hold between reaches) and the
    grasp pose (p, q) of the current target.
    """

    def __init__(self, targets: Sequence[int], reach_end_phase: float, dt: float, *, open_width: float,
                 closed_width: float = 0.0, approach_height: float, lift_height: float, place_clearance: float,
                 durations: Mapping[str, float] = STAGE_DURATIONS, stiffness=DEFAULT_STIFFNESS):
        """Args:
            targets: the bottles to pick up, in order (indices for the ``target`` output, e.g. into a
                :class:`GraspGoal`'s bottles); at least one.
            reach_end_phase: the phase s at which the reach hands over, in (0, 1); or one per target.
            dt: update period (s).
            open_width, closed_width: gripper commands (m).
            approach_height: height (m) of the pre-grasp pose over the grasp pose (the retreat's end).
            lift_height: how far (m) the bottle is lifted.
            place_clearance: the bottle is put down this far (m) above where it was grasped.
            durations: seconds per stage after the reach (every key of ``STAGE_DURATIONS``).
            stiffness: the 6-vector used after the reach.
        """
        LeafSystem.__init__(self)
        self._targets = [int(t) for t in targets]
        if not self._targets:
            raise ValueError("targets must name at least one bottle to pick up")
        ends = np.atleast_1d(np.asarray(reach_end_phase, dtype=float))
        if not (ends.size and np.all((ends > 0.0) & (ends < 1.0))):
            raise ValueError(f"reach_end_phase must be a phase in (0, 1), or one per target; got {reach_end_phase!r}")
        missing = [stage for stage in _TIMED if not float(durations.get(stage, 0.0)) > 0.0]
        if missing:
            raise ValueError(f"durations must give every stage after the reach a positive time in s; "
                             f"missing or not positive: {missing}")
        if not (np.isfinite(float(open_width)) and float(open_width) > 0.0):
            raise ValueError(f"open_width must be a positive gripper opening in m; got {open_width!r}")
        self._reach_ends = tuple(float(e) for e in ends)
        self._durations = {stage: float(durations[stage]) for stage in _TIMED}
        self._open, self._closed = float(open_width), float(closed_width)
        self._up = {"approach": float(approach_height), "lift": float(lift_height),
                    "place": float(place_clearance)}
        self._stiffness = as_gains("stiffness", stiffness, 6)
        # [stage, slot, stage start (s), movement | segment (17) | grasp p, q (7)]
        self._mode = self.DeclareDiscreteState(np.concatenate([np.zeros(4), np.zeros(17), np.zeros(7)]))
        # The time the outputs describe: one period after the last update (the transformation
        # systems' sample time), so that every output changes at updates only.
        self._dt = float(dt)
        self._sample_time_index = self.DeclareDiscreteState(np.array([0.0]))
        self._reach_pose = self.DeclareAbstractInputPort("reach_pose", AbstractValue.Make(RigidTransform()))
        self._reach_velocity = self.DeclareVectorInputPort("reach_velocity", 6)
        self._reach_acceleration = self.DeclareVectorInputPort("reach_acceleration", 6)
        self._reach_stiffness = self.DeclareVectorInputPort("reach_stiffness", 6)
        self._reach_movement = self.DeclareVectorInputPort("reach_movement", 1)
        self._phase = self.DeclareVectorInputPort("phase", 1)
        self._grasp = self.DeclareAbstractInputPort("grasp_pose", AbstractValue.Make(RigidTransform()))
        self.DeclarePeriodicDiscreteUpdateEvent(dt, 0.0, self._update)
        state = {self.xd_ticket()}
        # The segment and its sample at the context time, once per step for all outputs.
        self._segment_cache = self.DeclareCacheEntry(
            "segment", ValueProducer(allocate=lambda: AbstractValue.Make(None), calc=self._calc_segment), state)
        self._sample_cache = self.DeclareCacheEntry(
            "segment sample", ValueProducer(allocate=lambda: AbstractValue.Make(None), calc=self._calc_sample),
            {self._segment_cache.ticket(), self.xd_ticket()})
        # Whether the outputs pass the reach through: once per step for every output.
        self._passing_cache = self.DeclareCacheEntry(
            "passing", ValueProducer(allocate=lambda: AbstractValue.Make(False), calc=self._calc_passing),
            state | {self._reach_movement.ticket()})
        passing = state | {self._passing_cache.ticket(), self._sample_cache.ticket()}
        self.DeclareAbstractOutputPort(
            "desired_pose", lambda: AbstractValue.Make(RigidTransform()), self._calc_pose,
            prerequisites_of_calc=passing | {self._reach_pose.ticket()})
        self.DeclareVectorOutputPort("desired_spatial_velocity", 6, self._calc_velocity,
                                     prerequisites_of_calc=passing | {self._reach_velocity.ticket()})
        self.DeclareVectorOutputPort("desired_spatial_acceleration", 6, self._calc_acceleration,
                                     prerequisites_of_calc=passing | {self._reach_acceleration.ticket()})
        self.DeclareVectorOutputPort("stiffness", 6, self._calc_stiffness,
                                     prerequisites_of_calc=state | {self._reach_stiffness.ticket()})
        self.DeclareVectorOutputPort("width_command", 1, self._calc_width, prerequisites_of_calc=state)
        self.DeclareVectorOutputPort("stage", 1, self._calc_stage, prerequisites_of_calc=state)
        self.DeclareVectorOutputPort("target", 1, self._calc_target, prerequisites_of_calc=state)
        self.DeclareVectorOutputPort("movement", 1, self._calc_movement, prerequisites_of_calc=state)
        self.DeclareVectorOutputPort("sample_time", 1, self._calc_sample_time, prerequisites_of_calc=state)

    @property
    def targets(self) -> list[int]:
        return list(self._targets)

    # -- state -------------------------------------------------------------
    def _read(self, context) -> tuple[int, int, float, int]:
        stage, slot, start, movement = context.get_discrete_state(self._mode).get_value()[:4].copy()
        return int(stage), int(slot), float(start), int(movement)

    def stage(self, context) -> str:
        """The name of the current stage."""
        return STAGES[self._read(context)[0]]

    def slot(self, context) -> int:
        """Which target of the order (its position in it) the sequence is at."""
        return self._read(context)[1]

    def _calc_segment(self, context, value) -> None:
        x = context.get_discrete_state(self._mode).get_value().copy()
        # No segment before the first reach (zero duration); during later reaches, the hold before it.
        value.set_value(None if x[5] <= 0.0 else PoseSegment(x[4], x[5], x[6:9], x[9:13], x[13:16], x[16:20],
                                                             x[20]))

    def _calc_sample(self, context, value) -> None:
        segment = self._segment_cache.Eval(context)
        value.set_value(None if segment is None else segment.sample(self._sample_time(context)))

    def _sample_time(self, context) -> float:
        return float(context.get_discrete_state(self._sample_time_index).get_value()[0])

    def _update(self, context, discrete_state) -> None:
        discrete_state.get_mutable_vector(self._sample_time_index).SetAtIndex(0, context.get_time() + self._dt)
        stage, slot, start, movement = self._read(context)
        t = context.get_time()
        x = context.get_discrete_state(self._mode).get_value().copy()
        segment = self._segment_cache.Eval(context)
        grasp = (x[21:24], x[24:28])
        name = STAGES[stage]
        if name == "reach":
            end = self._reach_ends[min(slot, len(self._reach_ends) - 1)]
            if not self._reach_started(context) or float(self._phase.Eval(context)[0]) > end:
                return
            grasp = pose_vectors(self._grasp.Eval(context))
            handover = pose_vectors(self._reach_pose.Eval(context))
            stage, segment = stage + 1, self._plan_stage("approach", t, handover, grasp)
        elif name == "done" or t < start + self._durations[name] - 1e-9:
            return
        elif name == "retreat":
            # The hand holds the retreat's end until the next reach has started.
            segment = PoseSegment(t, 1.0, segment.p1, segment.q1, segment.p1, segment.q1, self._open)
            if slot + 1 < len(self._targets):
                stage, slot, movement = 0, slot + 1, movement + 1
            else:
                stage = STAGES.index("done")
        else:
            stage += 1
            segment = self._plan_stage(STAGES[stage], t, (segment.p1, segment.q1), grasp)
        discrete_state.get_mutable_vector(self._mode).SetFromVector(np.concatenate([
            [stage, slot, t, movement, segment.t0, segment.duration], segment.p0, segment.q0, segment.p1,
            segment.q1, [segment.width], grasp[0], grasp[1]]))

    def _plan_stage(self, name: str, t: float, start, grasp) -> PoseSegment:
        """The segment of stage ``name`` from pose ``start`` (p, q), for the target grasped at ``grasp``."""
        p0, q0 = start
        p_grasp, q = grasp
        up = np.array([0.0, 0.0, 1.0])
        ends = {"approach": (p_grasp, self._open), "close": (p_grasp, self._closed),
                "lift": (p_grasp + self._up["lift"] * up, self._closed),
                "hold": (p0, self._closed), "place": (p_grasp + self._up["place"] * up, self._closed),
                "release": (p0, self._open), "retreat": (p_grasp + self._up["approach"] * up, self._open)}
        p1, width = ends[name]
        return PoseSegment(t, self._durations[name], np.asarray(p0, float), np.asarray(q0, float),
                           np.asarray(p1, float), q, width)

    # -- outputs -------------------------------------------------------------
    def _reach_started(self, context) -> bool:
        return float(self._reach_movement.Eval(context)[0]) == self._read(context)[3]

    def _calc_passing(self, context, value) -> None:
        """Whether the outputs are the reach's: in the reach stage once the reach has started (the
        first reach from the start: the transformation system describes the start at rest until then)."""
        value.set_value(bool(self._read(context)[0] == 0 and (self._reach_started(context)
                                                              or self._segment_cache.Eval(context) is None)))

    def _passing(self, context) -> bool:
        return self._passing_cache.Eval(context)

    def _reaching(self, context) -> bool:
        return self._read(context)[0] == 0

    def _held(self, context):
        """(p, q, twist, acceleration) of the segment, or of the hold before a reach starts."""
        return self._sample_cache.Eval(context)

    def _calc_pose(self, context, output) -> None:
        if self._passing(context):
            output.set_value(self._reach_pose.Eval(context))
        else:
            p, q, _, _ = self._held(context)
            output.set_value(pose_transform(p, q))

    def _calc_velocity(self, context, output: BasicVector) -> None:
        output.SetFromVector(self._reach_velocity.Eval(context) if self._passing(context)
                             else self._held(context)[2])

    def _calc_acceleration(self, context, output: BasicVector) -> None:
        output.SetFromVector(self._reach_acceleration.Eval(context) if self._passing(context)
                             else self._held(context)[3])

    def _calc_stiffness(self, context, output: BasicVector) -> None:
        # The schedule only once the reach's own movement has started (the pose's gate): before that
        # the phase still belongs to the previous movement and the schedule is at its end.
        output.SetFromVector(self._reach_stiffness.Eval(context) if self._passing(context) else self._stiffness)

    def _calc_width(self, context, output: BasicVector) -> None:
        output.SetAtIndex(0, self._open if self._reaching(context)
                          else context.get_discrete_state(self._mode).get_value()[20])

    def _calc_stage(self, context, output: BasicVector) -> None:
        output.SetAtIndex(0, float(self._read(context)[0]))

    def _calc_target(self, context, output: BasicVector) -> None:
        output.SetAtIndex(0, float(self._targets[self._read(context)[1]]))

    def _calc_movement(self, context, output: BasicVector) -> None:
        output.SetAtIndex(0, float(self._read(context)[3]))

    def _calc_sample_time(self, context, output: BasicVector) -> None:
        output.SetAtIndex(0, self._sample_time(context))
