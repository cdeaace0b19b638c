"""The pick-up scenario: learn a reach, pick up every bottle in one continuous simulation, report."""

from __future__ import annotations

import functools
import json
import math
import os
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Callable, Optional, Sequence

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.math import SpatialVelocity
from pydrake.systems.analysis import Simulator
from threadpoolctl import threadpool_limits

from .._atomic import replace_together
from .._npz import write_npz_stream
from ..learning import LearnedSkill, learn_from_demonstrations
from ..metrics import evaluate
from ..mocap import align_to_robot_start, demonstrations_as_poses, hand_cluster, synthetic_pickup_demonstrations
from ..mocap.files import load_demonstration_file
from ..systems.edmp.canonical_system import DEFAULT_ERROR_GAIN
from ..trajectory import PoseTrajectory
from ..systems.robot.model_error import ModelError, check_model_error
from .sequencer import STAGE_DURATIONS, STAGES
from .assess import (
    RECOVERED_WITHIN,
    SUCCESS_HEIGHT,
    Telemetry,
    assess_target,
    continuity,
    executed_reach,
    grip_figures,
    live_goal,
    reach_span,
    recovery,
    stage_figures,
)
from .forces import task_space_forces
from .grasp_goal import DEFAULT_GOAL_TIME_CONSTANT
from .scene import FLOOR_HEIGHT
from .diagram import (
    LOG_PERIOD,
    PUSH_DIRECTION,
    PUSH_DURATION,
    SETTLE,
    SPEED_LIMIT,
    PickupDiagram,
    build_pickup_diagram,
    plan_reach_durations,
    reach_skill_choice,
)
from .targets import APPROACH_HEIGHT, PickupTarget, ReachabilityChecker, check_placement, plan_targets
from .monitor import ArmStateMonitor

#: The demonstrated goal of the built-in demonstrations: above the blue bottle, hand turned 0.6 rad.
SYNTHETIC_BLUE_XY = (0.55, 0.05)
SYNTHETIC_HAND_YAW = 0.6
#: Where the exported Meshcat page looks from and at (m): the table from the front right.
CAMERA_POSITION = np.array([1.25, -0.95, 0.75])
CAMERA_TARGET = np.array([0.45, 0.0, 0.15])
#: EDMP parameters of the learned reach: the robot starts at rest.
PICKUP_EDMP_PARAMS = {"start_at_rest": True}
#: The simulation advances in chunks of this many seconds (progress, perturbations, the stop check).
CHUNK = 0.5
#: How ``run["error"]`` of a run stopped by Ctrl-C begins (see :func:`was_interrupted`).
INTERRUPTED = "interrupted"


def was_interrupted(report) -> bool:
    """Whether ``report`` (a ``PickupReport`` or its ``run`` dict) is of a run stopped by Ctrl-C."""
    run = report if isinstance(report, dict) else report.run
    return str(run.get("error") or "").startswith(INTERRUPTED)


@dataclass(frozen=True)
class PickupOptions:
    """How a continuous pick-up run is simulated (SI units).

    Attributes:
        reach_duration: τ of every reach, s, at least: a reach whose path would be faster than
            ``speed_limit`` at that duration is given more time.
        speed_limit: peak hand speed (m/s) the reaches are planned for; None: ``reach_duration`` always.
        time_step: plant period, s.
        stiffness: ``"variable"`` (learned schedule) or ``"constant"`` (its mean, fixed).
        error_gain: α_e of phase stopping, 1/m²; 0 for the open-loop phase.
        push: ``(F, T)``: push the hand with F newtons along world +y for 0.2 s from T s.
        move_target: ``(D, T)``: at T s relocate the current target bottle by D m in the table
            plane, directly away from its nearest neighbour (a scripted relocation).
        max_time: stop (and report what was done) after this much simulated time; None for
            1.5 x the nominal run + 10 s.
        model_error: F in [0, 1): the controller's model gets each link's mass and rotational inertia
            scaled by seeded factors in [1 - F, 1 + F] and the simulated arm a joint friction the model
            lacks (:class:`~edmps_drake.systems.robot.model_error.ModelError`); 0: the model is exact.
        model_error_seed: seed of those factors; None for the scenario's seed
            (:func:`run_pickup_scenario`), 0 in :func:`run_pickups` alone.
        disturbance_observer: the controller's model errors compensated by a gated disturbance observer
            (:mod:`~edmps_drake.systems.robot.disturbance_observer`); False: the controller alone.
    """

    reach_duration: float = 2.0
    speed_limit: Optional[float] = SPEED_LIMIT
    time_step: float = 2e-3
    stiffness: str = "variable"
    error_gain: float = DEFAULT_ERROR_GAIN
    push: Optional[tuple[float, float]] = None
    move_target: Optional[tuple[float, float]] = None
    max_time: Optional[float] = None
    model_error: float = 0.0
    model_error_seed: Optional[int] = None
    disturbance_observer: bool = True

    def __post_init__(self):
        object.__setattr__(self, "model_error", check_model_error(self.model_error))

    def model_error_spec(self) -> Optional[ModelError]:
        """The :class:`ModelError` of these options, or None for an exact model (F = 0)."""
        if self.model_error == 0.0:
            return None
        return ModelError(self.model_error, 0 if self.model_error_seed is None else self.model_error_seed)


@dataclass
class TargetResult:
    """Outcome of one bottle of a continuous run (SI units; NaN where the run never got there)."""

    name: str
    success: bool
    lift_height_m: float
    in_hand: bool
    max_tilt_before_grasp_rad: float
    tracking_rms_position_m: float
    tracking_rms_orientation_rad: float
    tracking_max_position_m: float
    #: Largest distance any other bottle moved from where it stood during this pick-up.
    max_neighbour_displacement_m: float
    #: The planned pre-grasp pose (where the bottle stood when the run was planned).
    goal_position: list
    goal_quaternion: list
    bottle_placement: list
    #: APE, RPE, PCC, AAE of the executed reach (logged hand poses) against its live goal at hand-over.
    indicators: dict
    #: The reach was tracked within the bars, perturbation windows left out (part of success).
    tracked: bool = False
    completed: bool = False
    #: Over the last 0.5 s of the reach's movement and its settling: how exactly the hand arrives.
    tracking_rms_position_near_grasp_m: float = math.nan
    tracking_rms_orientation_near_grasp_rad: float = math.nan
    tracking_rms_position_unperturbed_m: float = math.nan
    tracking_rms_orientation_unperturbed_rad: float = math.nan
    #: The measured hand pose the reach started from, and when.
    reach_start_time_s: float = math.nan
    reach_start_position: list = field(default_factory=list)
    reach_start_quaternion: list = field(default_factory=list)
    reach_duration_s: float = math.nan
    #: Handover later than the open-loop phase would have: what phase stopping cost.
    phase_delay_s: float = math.nan
    span_s: list = field(default_factory=list)
    #: The reach's goal at the hand-over (the live goal the EDMP was driven to; ``indicators`` score the
    #: executed reach against it), where it came from, and how far the hand was from it then (m).
    live_goal_position: list = field(default_factory=list)
    live_goal_quaternion: list = field(default_factory=list)
    live_goal_source: str = ""
    handover_position_error_m: float = math.nan
    #: Measured finger-bottle normal forces (N) during the hold and over the pick-up.
    grip_force_hold_mean_N: float = math.nan
    grip_force_hold_min_N: float = math.nan
    grip_force_max_N: float = math.nan
    #: Per stage (name): duration (s), the logged phase at its start and end, whether it advanced.
    stages: dict = field(default_factory=dict)
    #: A stage that did not hand over: {"stage", "cause", "time_s"} (None: none failed).
    failed: Optional[dict] = None
    #: The bottle left the hand between closure and release: {"time_s", "stage", "cause"}.
    dropped: Optional[dict] = None
    #: With a skill library: the skill that drove the reach and why it was chosen ({"skill", "name", "reason",
    #: "covered", "grasp_tilt_rad"}); None without one.
    skill_choice: Optional[dict] = None

    @property
    def lifted(self) -> bool:
        """In the hand and at least ``SUCCESS_HEIGHT`` up after the hold, whatever the tracking (``success``
        also needs the reach tracked within its bars)."""
        return bool(self.completed and self.in_hand and self.lift_height_m >= SUCCESS_HEIGHT)


@dataclass
class PickupReport:
    seed: int
    demos: str
    realtime_factor: float
    sim_time_s: float
    wall_time_s: float
    targets: list = field(default_factory=list)
    run: dict = field(default_factory=dict)
    perturbations: dict = field(default_factory=dict)

    @property
    def all_succeeded(self) -> bool:
        return bool(self.targets) and all(t.success for t in self.targets) and not self.run.get("error")

    def to_json(self) -> str:
        """Strict JSON: figures the run never got to (NaN) or a hand that never recovered (inf) are null."""
        return json.dumps(_finite(asdict(self)), indent=2, allow_nan=False)


def _finite(value):
    """``value`` with every non-finite float (NaN, inf) replaced by None, recursively."""
    if isinstance(value, dict):
        return {key: _finite(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(item) for item in value]
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


@dataclass
class PickupRun:
    """What :func:`run_pickups` returns: per-target results, run facts, perturbation figures, telemetry."""

    targets: list
    run: dict
    perturbations: dict
    telemetry: Telemetry


def robot_start_pose(drake_models_path=None) -> tuple[np.ndarray, np.ndarray]:
    """The grasp-frame pose of the Panda at its home configuration (position, quaternion); the robot
    model is built once per ``drake_models_path`` and process."""
    position, quaternion = _home_pose(drake_models_path)
    return position.copy(), quaternion.copy()


@functools.lru_cache(maxsize=4)
def _home_pose(drake_models_path) -> tuple[np.ndarray, np.ndarray]:
    return ReachabilityChecker(drake_models_path).home_pose()


def synthetic_goal_pose() -> tuple[np.ndarray, np.ndarray]:
    """Where the built-in demonstrations end: the blue bottle's pre-grasp pose."""
    target = PickupTarget("blue", "blue", (*SYNTHETIC_BLUE_XY, 0.0), SYNTHETIC_HAND_YAW)
    return target.pre_grasp_pose


def pickup_demonstrations(
    demos: str | Sequence = "synthetic", seed: int = 0, start_pose=None, progress: Callable[[str], None] = print
) -> list[PoseTrajectory]:
    """The reach demonstrations, segmented and mapped to the robot's start pose (paper Sec. 3.2).

    ``demos`` is ``"synthetic"`` (five seeded built-in demonstrations, as markers),
    a list of files (Vicon CSV, C3D or pose CSV/NPZ; markers use the HAN1-4
    hand cluster), or a list of ``PoseTrajectory``.
    """
    start_pose = robot_start_pose() if start_pose is None else start_pose
    if isinstance(demos, str) and demos == "synthetic":
        synthetic = synthetic_pickup_demonstrations(
            n_demos=5, seed=seed, start_pose=start_pose, goal_pose=synthetic_goal_pose()
        )
        poses = demonstrations_as_poses(synthetic.markers, synthetic.spec)
        progress(f"built-in demonstrations: {len(poses)} synthetic marker recordings (seed {seed})")
    else:
        loaded = [load_demonstration_file(d) if isinstance(d, (str, Path)) else d for d in demos]
        poses = demonstrations_as_poses(loaded, hand_cluster("R"))
        progress(f"read {len(poses)} demonstrations")
    return align_to_robot_start(poses, *start_pose)


def learn_pickup_skill(
    demos: str | Sequence = "synthetic", seed: int = 0, start_pose=None, progress: Callable[[str], None] = print
) -> LearnedSkill:
    """Learns the reach from :func:`pickup_demonstrations` (same arguments)."""
    mapped = pickup_demonstrations(demos, seed, start_pose, progress)
    # The robot starts at rest, whatever speed the segmented demonstrations start with.
    return learn_from_demonstrations(mapped, edmp_params=PICKUP_EDMP_PARAMS, progress=lambda m: progress(f"  {m}"))


def nominal_cycle(reach_duration: float) -> float:
    """Seconds of one bottle's pick-up without perturbation: reach, settle, the timed stages."""
    return reach_duration + SETTLE + sum(STAGE_DURATIONS.values())


def reach_windows(durations: Sequence[float]) -> list[tuple[float, float]]:
    """Nominal (start, end) of each reach (s), for reaches of these durations one bottle after the other."""
    windows, t = [], 0.0
    for tau in durations:
        windows.append((t, t + tau))
        t += nominal_cycle(tau)
    return windows


def moved_placement(
    targets: list[PickupTarget], index: int, distance: float, placement=None
) -> tuple[tuple[float, float, float], np.ndarray]:
    """Where ``--move-target`` puts bottle ``index``: ``distance`` m in the table plane, directly away
    from its nearest neighbour; returns (placement, unit direction (2,))."""
    here = np.asarray(targets[index].placement[:2] if placement is None else placement[:2], float)
    others = [np.asarray(t.placement[:2], float) for i, t in enumerate(targets) if i != index]
    nearest = min(others, key=lambda p: np.linalg.norm(p - here))
    direction = (here - nearest) / np.linalg.norm(here - nearest)
    x, y = here + distance * direction
    return (float(x), float(y), float(targets[index].placement[2])), direction


def planned_reach_windows(
    skill: LearnedSkill,
    targets: list[PickupTarget],
    order: Sequence[int] | None = None,
    options: PickupOptions = PickupOptions(),
    drake_models_path=None,
) -> list[tuple]:
    """Nominal (start, end) times (s) of the reaches of a run without perturbations, e.g. to place a
    ``move_target`` in one."""
    order = list(range(len(targets))) if order is None else list(order)
    return reach_windows(
        plan_reach_durations(
            skill, targets, order, robot_start_pose(drake_models_path), options.reach_duration, options.speed_limit
        )
    )


def _check_move(targets, order, durations, options: PickupOptions, checker: ReachabilityChecker) -> None:
    """``ValueError`` unless ``--move-target`` falls in a reach and moves the bottle somewhere reachable."""
    distance, at = options.move_target
    windows = reach_windows(durations)
    slot = next((k for k, (a, b) in enumerate(windows) if a < at < b), None)
    if slot is None:
        raise ValueError(
            f"--move-target {distance}@{at}: T must fall in a reach; the reaches run at "
            + ", ".join(f"{a:.1f}-{b:.1f} s" for a, b in windows)
        )
    index = order[slot]
    placement, _ = moved_placement(targets, index, distance)
    moved = PickupTarget(
        targets[index].name, targets[index].colour, placement, targets[index].hand_yaw, targets[index].grasp_tilt
    )
    check_placement(f"{moved.name} (moved by --move-target)", placement)
    for stage, (p, q) in (("pre-grasp", moved.pre_grasp_pose), ("grasp", moved.grasp_pose)):
        checker.check(f"{moved.name} moved by --move-target ({stage})", p, q)


def _relocate(pd: PickupDiagram, context, distance: float) -> dict:
    """Moves the current target bottle (a scripted relocation, at rest); returns what was done."""
    seq_context = pd.sequencer.GetMyContextFromRoot(context)
    index = int(pd.sequencer.GetOutputPort("target").Eval(seq_context)[0])
    plant_context = pd.plant.GetMyMutableContextFromRoot(context)
    body = pd.scene.bottles[index].body
    X = pd.plant.EvalBodyPoseInWorld(plant_context, body)
    before = X.translation().copy()
    placement, direction = moved_placement(pd.targets, index, distance, before)
    check_placement(f"{pd.targets[index].name} (moved by --move-target)", placement)
    after = np.array([placement[0], placement[1], before[2]])
    pd.plant.SetFreeBodyPose(plant_context, body, RigidTransform(RotationMatrix(X.rotation()), after))
    pd.plant.SetFreeBodySpatialVelocity(plant_context, body, SpatialVelocity.Zero())
    return {
        "target": pd.targets[index].name,
        "target_index": index,
        "from": before.tolist(),
        "to": after.tolist(),
        "direction": [float(direction[0]), float(direction[1]), 0.0],
        "stage": pd.sequencer.stage(seq_context),
    }


def _simulate(pd: PickupDiagram, options: PickupOptions, progress) -> tuple[dict, Telemetry]:
    """Runs the one continuous simulation until every bottle is done (or max_time, or an error).

    An :class:`~edmps_drake.pickup.monitor.ArmStateMonitor` checks the plant after every step and stops
    the run by name (``facts["error"]``) on a non-finite state or an arm beyond its joint limits; the
    telemetry returned holds only the samples before the first non-finite one."""
    simulator = Simulator(pd.diagram)
    monitor = ArmStateMonitor(pd.plant, pd.panda.arm)
    simulator.set_monitor(monitor)
    context = simulator.get_mutable_context()
    seq_context = pd.sequencer.GetMyContextFromRoot(context)
    nominal = sum(nominal_cycle(tau) for tau in pd.reach_durations)
    max_time = options.max_time if options.max_time is not None else 1.5 * nominal + 10.0
    if pd.visualizer is not None:
        pd.visualizer.StartRecording(set_transforms_while_recording=False)
    facts = {"error": None, "move_target": None, "initializations": 0}
    wall = cpu = 0.0
    slot_seen = 0
    move_at = None if options.move_target is None else float(options.move_target[1])
    try:
        simulator.Initialize()
        facts["initializations"] += 1
        t = context.get_time()
        # A single BLAS thread: the controller's 6x6 / 7x7 algebra runs every step, and thread
        # hand-offs cost far more than the arithmetic (10x on a busy 2-core machine).
        with threadpool_limits(limits=1, user_api="blas"):
            while monitor.failure is None and pd.sequencer.stage(seq_context) != "done" and t < max_time - 1e-9:
                stop = min(t + CHUNK, max_time)
                if move_at is not None and t < move_at <= stop:
                    stop = move_at
                start, start_cpu = time.perf_counter(), time.process_time()
                simulator.AdvanceTo(stop)
                wall += time.perf_counter() - start
                cpu += time.process_time() - start_cpu
                t = context.get_time()  # earlier than ``stop`` when the monitor stopped the run
                if monitor.failure is not None:
                    break
                if move_at is not None and abs(t - move_at) < 1e-12:
                    facts["move_target"] = _relocate(pd, context, float(options.move_target[0]))
                    move_at = None
                slot = pd.sequencer.slot(seq_context)
                if slot != slot_seen:
                    progress(f"  {pd.targets[pd.order[slot_seen]].name} done at {t:.1f} s simulated")
                    slot_seen = slot
        if monitor.failure is not None:
            facts["error"] = f"{monitor.failure}; stage {pd.sequencer.stage(seq_context)!r}"
        elif pd.sequencer.stage(seq_context) != "done":
            facts["error"] = (
                f"stopped at {t:.1f} s simulated (max_time) before every bottle was done; "
                f"stage {pd.sequencer.stage(seq_context)!r}"
            )
    except KeyboardInterrupt:
        # Ctrl-C: the run stops here, and what was simulated is kept: the report of the bottles
        # done so far and the trajectory up to now are written as after any other early stop.
        facts["error"] = f"{INTERRUPTED} at {context.get_time():.1f} s simulated (Ctrl-C)"
    except (RuntimeError, ValueError) as error:
        facts["error"] = f"{type(error).__name__} at {context.get_time():.2f} s simulated: {error}"
    finally:
        log = pd.log.FindLog(context)
        facts.update(
            sim_time_s=float(context.get_time()),
            wall_time_s=wall,
            cpu_time_s=cpu,
            peak_joint_speed_ratio=monitor.peak_speed_ratio.tolist(),
            peak_joint_limit_excursion_rad=monitor.peak_limit_excursion.tolist(),
            first_over_speed_s=monitor.first_over_speed_s.tolist(),
        )
        full = Telemetry.from_log(log.sample_times(), log.data(), pd.telemetry.layout)
        finite = full.finite_prefix()
        facts["non_finite_samples_dropped"] = int(len(full.t) - len(finite.t))
        facts["telemetry"] = finite
        facts["outcomes"] = pd.sequencer.outcomes(seq_context)
    return facts, facts.pop("telemetry")


def run_pickups(
    skill: LearnedSkill,
    targets: list[PickupTarget],
    *,
    meshcat=None,
    options: PickupOptions = PickupOptions(),
    progress: Callable[[str], None] = print,
    only: Sequence[int] | None = None,
    drake_models_path=None,
    library=None,
) -> PickupRun:
    """Picks up ``targets`` (all, or those in ``only``, in order) in one continuous simulation.

    Every target is checked first (placement on the table and reachability),
    so a bad one stops the run before anything is simulated. All bottles stand
    in the scene, so ``targets`` must hold one target per scene bottle
    (``targets.N_TARGETS`` = 4: blue, then three yellow). The robot starts at
    home; each reach starts from the hand pose measured when it begins, and
    its goal follows the bottle's measured pose. With ``library`` (a fitted
    :class:`~edmps_drake.learning.SkillLibrary`) each reach is driven by the skill it chooses for that
    target's pre-grasp orientation (``skill`` keeps the controller's stiffness frame).
    """
    # One robot model for the checks, the home pose and the perturbation figures.
    checker = ReachabilityChecker(drake_models_path)
    checker.check_targets(targets)
    order = list(range(len(targets))) if only is None else [int(i) for i in only]
    skills, chosen = reach_skill_choice(skill, library, targets)
    durations = plan_reach_durations(
        skill,
        targets,
        order,
        checker.home_pose(),
        options.reach_duration,
        options.speed_limit,
        [skills[k] for k in chosen],
    )
    if options.move_target is not None:
        _check_move(targets, order, durations, options, checker)
    model_error = options.model_error_spec()
    pd = build_pickup_diagram(
        skill,
        targets,
        order=order,
        reach_durations=durations,
        time_step=options.time_step,
        stiffness=options.stiffness,
        error_gain=options.error_gain,
        push=options.push,
        meshcat=meshcat,
        drake_models_path=drake_models_path,
        model_error=model_error,
        library=library,
        disturbance_observer=options.disturbance_observer,
    )
    facts, log = _simulate(pd, options, progress)
    perturbations = _perturbation_figures(pd, options, facts, log, checker.robot_model)
    excluded = [tuple(p["window_s"]) for p in perturbations.values() if p.get("window_s")]
    outcomes = facts.pop("outcomes")
    results = [
        _with_outcome(_target_result(pd.reach_skills[index], pd, log, index, excluded, options), outcome)
        for index, outcome in zip(order, outcomes)
    ]
    if library is not None:
        for index, r in zip(order, results):
            choice = library.explain(targets[index].pre_grasp_pose[1])
            r.skill_choice = {
                "skill": choice.skill,
                "name": choice.name,
                "covered": choice.covered,
                "reason": choice.reason,
                "grasp_tilt_rad": targets[index].grasp_tilt,
            }
            if not choice.covered:
                import warnings

                from ..learning import UncoveredGoalWarning

                warnings.warn(
                    f"target {r.name!r}: no skill of the library covers its pre-grasp orientation; it was "
                    f"reached with the best predicted, {choice.reason}",
                    UncoveredGoalWarning,
                    stacklevel=2,
                )
    for r in results:
        verdict = (
            "lifted"
            if r.success
            else f"DROPPED in {r.dropped['stage']}"
            if r.dropped
            else f"FAILED in {r.failed['stage']} ({r.failed['cause']})"
            if r.failed
            else "FAILED"
        )
        via = f" (skill {r.skill_choice['name']})" if r.skill_choice else ""
        progress(
            f"  {r.name}{via}: {verdict} - bottle {100 * r.lift_height_m:.1f} cm "
            f"above the table, reach tracking RMS {1e3 * r.tracking_rms_position_m:.2f} mm / "
            f"{np.degrees(r.tracking_rms_orientation_rad):.2f} deg"
        )
    if "move_target" in perturbations:
        moved = next((r for r in results if r.name == perturbations["move_target"]["target"]), None)
        perturbations["move_target"]["lifted"] = bool(moved is not None and moved.success)
    # Every perturbation's window: a push moves the hand itself, a bottle moved mid-reach makes the reach
    # speed up to its new goal; both are reported on their own (deviation, recovery).
    windows = [tuple(p["window_s"]) for p in perturbations.values() if p.get("window_s")]
    windows += _moved_reach_window(log, perturbations.get("move_target"))
    continuity_figures = continuity(log, facts["initializations"], LOG_PERIOD, windows)
    run = {
        **continuity_figures,
        "stiffness": options.stiffness,
        "constant_stiffness": None if pd.constant_stiffness is None else pd.constant_stiffness.tolist(),
        "phase_stopping_gain": options.error_gain,
        "reach_duration_s": options.reach_duration,
        "speed_limit_m_per_s": options.speed_limit,
        "reach_durations_s": list(pd.reach_durations),
        "time_step_s": options.time_step,
        "log_rate_hz": 1.0 / LOG_PERIOD,
        "order": [targets[i].name for i in order],
        "sim_time_s": facts["sim_time_s"],
        "wall_time_s": facts["wall_time_s"],
        "realtime_factor": facts["sim_time_s"] / facts["wall_time_s"] if facts["wall_time_s"] > 0 else 0.0,
        # CPU seconds of this process (all its threads): what the wall time would be on an idle machine.
        "cpu_time_s": facts["cpu_time_s"],
        "realtime_factor_cpu": facts["sim_time_s"] / facts["cpu_time_s"] if facts["cpu_time_s"] > 0 else 0.0,
        "load_average": list(os.getloadavg()),
        # What the monitor saw: the fastest each arm joint moved, as a fraction of its velocity limit.
        "peak_joint_speed_ratio": facts["peak_joint_speed_ratio"],
        "peak_joint_limit_excursion_rad": facts["peak_joint_limit_excursion_rad"],
        # When each joint first passed its rated speed (null: never): recorded, a failure only far beyond.
        "first_over_speed_s": facts["first_over_speed_s"],
        "non_finite_samples_dropped": facts["non_finite_samples_dropped"],
        "bottles_on_floor": _bottles_on_floor(pd, log),
        "error": facts["error"],
        "model_error": None if model_error is None else model_error.as_dict(),
        "disturbance_observer": None if pd.observer is None else pd.observer.as_dict(),
    }
    return PickupRun(results, run, perturbations, log)


def _with_outcome(result: TargetResult, outcome: Optional[dict]) -> TargetResult:
    """``result`` with the sequencer's verdict on it: a failed stage or a dropped bottle is no success."""
    if outcome is not None:
        entry = {key: outcome[key] for key in ("time_s", "stage", "cause")}
        if outcome["outcome"] == "dropped":
            result.dropped = entry
        else:
            result.failed = entry
        result.success = False
    return result


def _target_result(skill, pd: PickupDiagram, log: Telemetry, index: int, excluded, options) -> TargetResult:
    target = pd.targets[index]
    goal_p, goal_q = target.pre_grasp_pose
    tau = pd.reach_durations[pd.order.index(index)]
    figures = assess_target(log, index, index, tau, pd.canonical.alpha_s, excluded)
    span = reach_span(log, index)
    if figures is None or span is None:
        nan = math.nan
        return TargetResult(
            target.name,
            False,
            nan,
            False,
            nan,
            nan,
            nan,
            nan,
            nan,
            goal_p.tolist(),
            goal_q.tolist(),
            list(target.placement),
            {},
        )
    indicators, live = {}, {}
    first, last = span
    handed_over = bool(np.any((log.target_index == index) & (log.stage > STAGES.index("reach"))))
    if handed_over and last > first:
        # The executed reach (the hand as logged, from the phase's restart to the hand-over) against the
        # goal it was driven to at the hand-over; θ and v relative to the skill's reference orientation
        # (the quantities its EDMP learned: in the world frame θ of a top grasp stays at π).
        live_p, live_q, source = live_goal(
            log, index, last, index, target.hand_yaw, APPROACH_HEIGHT, DEFAULT_GOAL_TIME_CONSTANT, target.grasp_tilt
        )
        start = (log.hand_position[first], log.hand_quaternion[first])
        indicators = evaluate(
            skill.mean,
            executed_reach(log, span),
            goal_pose=(live_p, live_q),
            start_pose=start,
            frame_quaternion=skill.reference_quaternion,
        ).as_dict()
        live = {
            "live_goal_position": live_p.tolist(),
            "live_goal_quaternion": live_q.tolist(),
            "live_goal_source": source,
            "handover_position_error_m": float(np.linalg.norm(log.hand_position[last] - live_p)),
        }
    success, lift, in_hand, tilt = (
        figures.pop(k) for k in ("success", "lift_height_m", "in_hand", "max_tilt_before_grasp_rad")
    )
    return TargetResult(
        target.name,
        success,
        lift,
        in_hand,
        tilt,
        **figures,
        goal_position=goal_p.tolist(),
        goal_quaternion=goal_q.tolist(),
        bottle_placement=list(target.placement),
        indicators=indicators,
        **live,
        **grip_figures(log, index),
        stages=stage_figures(log, index),
    )


def _moved_reach_window(log: Telemetry, moved: Optional[dict]) -> list[tuple[float, float]]:
    """[(from the relocation to the end of the moved bottle's reach, s)]: the reach re-targeted mid-way,
    which speeds up to its new goal (empty without a relocation)."""
    if not moved or "target_index" not in moved:
        return []
    at = float(moved["time_s"])
    reach = (log.target_index == moved["target_index"]) & (log.stage == STAGES.index("reach")) & (log.t >= at)
    return [(at, float(log.t[np.flatnonzero(reach)[-1]]))] if reach.any() else []


def _bottles_on_floor(pd: PickupDiagram, log: Telemetry) -> list:
    """Names of the bottles lying on the floor at the end of the run (their frame within 10 cm of it)."""
    if not len(log.t):
        return []
    z = log.body_poses[-1, :, 2]
    return [pd.targets[k].name for k in range(len(pd.targets)) if z[k] < FLOOR_HEIGHT + 0.1]


def _span_end(log: Telemetry, target: Optional[int], fallback: float) -> float:
    """Time (s) of the last sample of ``target``'s part of the run (all its stages), or ``fallback``."""
    mine = np.flatnonzero(log.target_index == target) if target is not None else np.zeros(0, int)
    return float(log.t[mine[-1]]) if len(mine) else float(fallback)


def _restoring_force(log: Telemetry, start: float, end: float, robot_model) -> tuple[float, float]:
    """(largest pull back (N) of the controller against the push direction in [start, end], its time (s));
    NaN where the arm's state and torques were not logged or no sample falls in the window.
    ``robot_model``: (plant, panda) of the nominal robot-only Panda."""
    window = np.flatnonzero((log.t >= start) & (log.t <= end))
    if log.arm_state is None or log.arm_torque is None or len(window) == 0:
        return math.nan, math.nan
    plant, panda = robot_model
    force = task_space_forces(plant, panda.grasp_frame, log.arm_state[window], log.arm_torque[window], panda.arm)
    against = -force @ PUSH_DIRECTION
    k = int(np.argmax(against))
    return float(against[k]), float(log.t[window[k]])


def _perturbation_figures(pd: PickupDiagram, options: PickupOptions, facts: dict, log: Telemetry, robot_model) -> dict:
    """Deviation from the commanded path, recovery time and phase delay of each perturbation
    (``robot_model``: (plant, panda) of the nominal robot-only Panda, for the restoring force)."""
    figures = {}
    if options.push is not None:
        force, start = options.push
        end = start + PUSH_DURATION
        during = (log.t >= start) & (log.t < end)
        target = int(log.target_index[np.flatnonzero(log.t >= start)[0]]) if np.any(log.t >= start) else None
        until = _span_end(log, target, end)
        deviation, recovered = recovery(log, start, end, until)
        window_end = end + recovered if np.isfinite(recovered) else until
        restoring, restoring_time = _restoring_force(log, start, window_end, robot_model)
        figures["push"] = {
            "force_N": float(force),
            "time_s": float(start),
            "duration_s": PUSH_DURATION,
            "direction": PUSH_DIRECTION.tolist(),
            "target": None if target is None else pd.targets[target].name,
            "stage": STAGES[int(log.stage[np.flatnonzero(during)[0]])] if np.any(during) else None,
            "max_deviation_m": deviation,
            "recovery_time_s": recovered,
            "recovered_within_m": RECOVERED_WITHIN,
            "max_restoring_force_N": restoring,
            "max_restoring_force_time_s": restoring_time,
            "restoring_force_how": "largest component against the push of the task-space force "
            "Λ J M⁻¹ (τ + τ_g) of the controller's actual joint torques at the grasp "
            "frame (Drake's model of the Panda), from the push to the recovery",
            # Left out of the tracking bars: until the hand is back, or to the end of the pushed
            # target's part of the run (never beyond it: later bottles are judged on their own).
            "window_s": [float(start), float(window_end)],
        }
    if options.move_target is not None:
        distance, at = options.move_target
        moved = facts.get("move_target") or {}
        entry = {
            "distance_m": float(distance),
            "time_s": float(at),
            "how": "scripted relocation of the bottle "
            "(SetFreeBodyPose, at rest), directly away from its nearest neighbour",
            **moved,
        }
        if moved:
            until = _span_end(log, moved["target_index"], at)
            deviation, recovered = recovery(log, at, at, until)
            entry.update(
                max_deviation_m=deviation,
                recovery_time_s=recovered,
                window_s=[float(at), float(at + recovered) if np.isfinite(recovered) else until],
            )
        figures["move_target"] = entry
    return figures


def run_pickup_scenario(
    demos: str | Sequence = "synthetic",
    seed: int = 0,
    out_dir=None,
    with_meshcat: bool = True,
    options: PickupOptions = PickupOptions(),
    progress: Callable[[str], None] = print,
    drake_models_path=None,
    library=None,
    side_grasps: int | None = None,
) -> PickupReport:
    """Learns, plans the four bottles, picks them all up in one continuous simulation, and writes
    ``report.json``, ``trajectory.npz`` and ``meshcat.html`` — also when the run fails part-way
    (the report then says where, in ``run.error``).

    With ``library`` (a fitted :class:`~edmps_drake.learning.SkillLibrary`, e.g. ``SkillLibrary.load``) nothing
    is learned: its first skill is the demonstrated one (the blue bottle stands at its goal), ``side_grasps``
    yellow bottles (default 1 with a library, 0 without; those some skill covers, the farthest from the base
    first) are grasped from the side (:func:`~edmps_drake.pickup.targets.plan_targets`), and each reach is
    driven by the skill the library chooses for it."""
    if options.model_error_seed is None:
        options = replace(options, model_error_seed=seed)
    start_pose = robot_start_pose(drake_models_path)
    if library is None:
        skill = learn_pickup_skill(demos, seed, start_pose, progress)
    else:
        skill = library.skills_[0]
        demos = "library"
        progress(f"skill library: {len(library.skills_)} skills ({', '.join(library.names_)})")
    side_grasps = (0 if library is None else 1) if side_grasps is None else side_grasps
    prefer = None
    if library is not None:
        # Side-grasp the bottles some skill covers, the farthest from the base first (see plan_targets).
        def prefer(target):
            return (library.explain(target.pre_grasp_pose[1]).covered, float(np.hypot(*target.placement[:2])))

    targets = plan_targets(skill.edmp.generalize().goal_pose, seed=seed, side_grasps=side_grasps, prefer=prefer)
    meshcat = None
    if with_meshcat:
        from pydrake.geometry import Meshcat

        meshcat = Meshcat()
        meshcat.SetCameraPose(CAMERA_POSITION, CAMERA_TARGET)
    # A failure inside the simulation comes back as run["error"] with everything up to it.
    outcome = run_pickups(
        skill,
        targets,
        meshcat=meshcat,
        options=options,
        progress=progress,
        drake_models_path=drake_models_path,
        library=library,
    )
    run = outcome.run
    report = PickupReport(
        seed,
        demos if isinstance(demos, str) else ",".join(map(str, demos)),
        run["realtime_factor"],
        run["sim_time_s"],
        run["wall_time_s"],
        outcome.targets,
        run,
        outcome.perturbations,
    )
    if out_dir is not None:
        write_outputs(report, out_dir, meshcat, outcome.telemetry)
    return report


def write_outputs(report: PickupReport, out_dir, meshcat=None, telemetry: Optional[Telemetry] = None) -> None:
    """``report.json``, ``trajectory.npz`` (the 100 Hz telemetry) and, with a recording Meshcat,
    the standalone ``meshcat.html``, swapped in together (``edmps_drake._atomic.replace_together``):
    a write that fails leaves the previous run's files as they were, and a file this run does not
    produce (no Meshcat, no telemetry) is removed, so it is never taken for this run's."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    page = None
    if meshcat is not None:
        meshcat.StopRecording()
        meshcat.PublishRecording()
        html = meshcat.StaticHtml()
        page = lambda stream: stream.write(html)  # noqa: E731
    replace_together(
        out,
        {
            "report.json": lambda stream: stream.write(report.to_json()),
            "trajectory.npz": None
            if telemetry is None
            else lambda stream: write_npz_stream(stream, telemetry.arrays()),
            "meshcat.html": page,
        },
        binary={"trajectory.npz": True},
    )
