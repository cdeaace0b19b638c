"""The pick-up diagram: one closed loop for all bottles — plant, the EDMP driven by its canonical system,
live goals from the bottles' measured poses, the sequencer, the controllers, telemetry and Meshcat."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np
from pydrake.geometry import Meshcat, MeshcatVisualizer, MeshcatVisualizerParams, Role
from pydrake.math import RigidTransform
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import VectorLogSink

from ..learning import LearnedSkill
from ..systems.edmp.canonical_system import DEFAULT_ERROR_GAIN, CanonicalSystem
from ..systems.edmp.edmp_diagram import EdmpDiagram
from ..systems.pose import pose_vectors
from ..systems.robot.frame_pose import FramePoseSensor
from ..systems.robot.gripper import GRIPPER_CLOSED, GRIPPER_OPEN
from .grasp_goal import DEFAULT_GOAL_TIME_CONSTANT, GraspGoal
from ..systems.robot.perturbation import BodyPush
from .telemetry import PickupTelemetry, add_telemetry_log
from .forces import ContactForceSensor
from ..systems.robot.controllers import AddPandaControllers
from ..systems.robot.model_error import ModelError
from ..systems.robot.disturbance_observer import AddDisturbanceObserver, DisturbanceObserver
from .scene import AddPandaPickupPlant
from ..systems.edmp.stiffness_scheduler import StiffnessScheduler
from .scene import BOTTLE_CAP_RADIUS
from .skill_router import SkillRouter
from .sequencer import STAGE_DURATIONS, TaskSequencer, phase_error_gains, phase_plan
from .targets import APPROACH_HEIGHT, LIFT_HEIGHT, PickupTarget

#: About this long (s) after τ the hand has arrived on the pre-grasp pose and the reach hands over
#: (the nominal plan of a run; the hand-over itself is on arrival).
SETTLE = 0.3
#: The bottle is set down this far above where it was grasped, so it lands gently.
PLACE_CLEARANCE = 0.003
#: Period (s) of the telemetry log (100 Hz).
LOG_PERIOD = 0.01
#: Period (s) of the movement systems (canonical, Cartesian and axis, goal filter, sequencer): 50 Hz;
#: the controller runs at every plant step on their outputs, taken to its time by a Taylor expansion.
MOVEMENT_PERIOD = 0.02
#: How long a push lasts (s).
PUSH_DURATION = 0.2
#: Direction of a push: horizontal, world +y (across a reach that runs mostly along x).
PUSH_DIRECTION = np.array([0.0, 1.0, 0.0])
#: Peak hand speed (m/s) a reach is planned for: a reach that would be faster at the requested
#: duration is given more time (0.45 m/s keeps every 100 Hz step under 5 mm).
SPEED_LIMIT = 0.45
#: The stiffness modes of ``build_pickup_diagram``.
STIFFNESS_MODES = ("variable", "constant")


@dataclass
class PickupDiagram:
    """The diagram of a continuous pick-up and the handles a run needs."""

    diagram: Diagram
    plant: object
    scene: object
    panda: object
    edmp: EdmpDiagram
    canonical: CanonicalSystem
    scheduler: StiffnessScheduler
    sequencer: TaskSequencer
    goal: GraspGoal
    telemetry: PickupTelemetry
    log: VectorLogSink
    targets: list
    order: list
    reach_durations: list
    time_step: float
    stiffness_mode: str
    constant_stiffness: Optional[np.ndarray]
    push: Optional[BodyPush]
    visualizer: Optional[MeshcatVisualizer]
    #: The skill whose EDMP drives each target's reach (by target index; one skill without a library).
    reach_skills: Optional[list] = None
    observer: Optional[DisturbanceObserver] = None


def constant_stiffness_of(skill: LearnedSkill) -> np.ndarray:
    """The fixed gains of ``--stiffness constant``: the schedule's mean over its phases, per axis
    ([k_rot (N·m/rad); k_trans (N/m)]) — the same average stiffness, without the modulation."""
    return np.asarray(skill.stiffness.stiffness, dtype=float).mean(axis=0)


def plan_reach_durations(
    skill: LearnedSkill,
    targets: Sequence[PickupTarget],
    order: Sequence[int],
    home_pose,
    duration: float,
    speed_limit: Optional[float] = SPEED_LIMIT,
    reach_skills: Optional[Sequence[LearnedSkill]] = None,
) -> list[float]:
    """τ (s) of each reach: ``duration``, stretched (to a tenth of a second) where the commanded path
    from the expected start — home for the first reach, the previous bottle's pre-grasp pose after
    it — would be faster than ``speed_limit`` (m/s; None: no limit). A DMP slowed by a factor keeps
    its path and divides its speed by that factor. ``reach_skills``: the skill of each target (a library's
    choice); None: ``skill`` for all."""
    durations, start = [], home_pose
    for index in order:
        skill = skill if reach_skills is None else reach_skills[index]
        goal = targets[index].pre_grasp_pose
        tau = float(duration)
        if speed_limit is not None:
            # The path at the skill's own duration: its speed scales as 1/τ for any other.
            own = float(skill.edmp.tau_)
            dt = own / 200.0
            path = skill.generalize(goal, start, own, dt=dt).position
            peak = np.linalg.norm(np.diff(path, axis=0), axis=1).max() / dt
            tau = max(tau, np.ceil(10.0 * own * peak / speed_limit) / 10.0)
        durations.append(tau)
        start = goal
    return durations


def build_pickup_diagram(
    skill: LearnedSkill,
    targets: Sequence[PickupTarget],
    *,
    order: Sequence[int] = None,
    reach_duration: float = 2.0,
    speed_limit: Optional[float] = SPEED_LIMIT,
    reach_durations: Optional[Sequence[float]] = None,
    time_step: float = 2e-3,
    stiffness: str = "variable",
    error_gain: float = DEFAULT_ERROR_GAIN,
    goal_time_constant: float = DEFAULT_GOAL_TIME_CONSTANT,
    push: Optional[tuple[float, float]] = None,
    meshcat: Optional[Meshcat] = None,
    drake_models_path=None,
    model_error: Optional[ModelError] = None,
    library=None,
    disturbance_observer: bool = True,
) -> PickupDiagram:
    """Assembles one diagram that picks up ``targets[i]`` for i in ``order`` (default: all), one after the other.

    Args:
        skill: the learned skill (its EDMP drives every reach, its schedule the stiffness).
        targets: every bottle of the scene (blue first), as placed.
        order: which of them are picked up, in this order.
        reach_duration: τ of each reach, s, at least; see :func:`plan_reach_durations`.
        speed_limit: the peak hand speed (m/s) reaches are planned for; None for ``reach_duration`` always.
        reach_durations: τ (s) of each reach in ``order``, when the caller has planned them already
            (:func:`plan_reach_durations` from the home pose); then ``reach_duration`` and ``speed_limit``
            are not read.
        time_step: discrete plant period, s (the controllers run at it; the movement systems at
            :data:`MOVEMENT_PERIOD`, a multiple of it).
        stiffness: ``"variable"`` (the learned schedule over the phase) or ``"constant"``
            (:func:`constant_stiffness_of`).
        error_gain: α_e of phase stopping in the reach (1/m²; the stages after it use
            :func:`~edmps_drake.pickup.sequencer.phase_error_gains`); 0 for the open-loop phase.
        goal_time_constant: of the low-pass filter on the measured goal, s.
        push: ``(force N, time s)``: push the hand with ``force`` along :data:`PUSH_DIRECTION`
            for :data:`PUSH_DURATION` from ``time``; None for no push.
        meshcat: record into this Meshcat when given.
        drake_models_path: a local ``drake_models`` checkout for Drake's own Panda; None for the bundled one.
        model_error: the controller's model off by these seeded inertia factors, and the plant's joints
            given its friction; None: the controller's model is the plant's Panda.
        library: a fitted :class:`~edmps_drake.learning.SkillLibrary`: each target's reach is driven by the
            skill it chooses for the target's pre-grasp orientation (one EDMP block a skill, a
            :class:`~.skill_router.SkillRouter` between them and the sequencer) and its stiffness schedule;
            ``skill`` still gives the controller's stiffness frame and ``--stiffness constant``'s gains.
            None: ``skill`` drives every reach.
        disturbance_observer: compensate what the controller's model lacks with a
            :class:`~edmps_drake.systems.robot.disturbance_observer.DisturbanceObserver` (gated against
            pushes); False: the controller alone.
    """
    if stiffness not in STIFFNESS_MODES:
        raise ValueError(f"stiffness must be one of {STIFFNESS_MODES}; got {stiffness!r}")
    order = list(range(len(targets))) if order is None else [int(i) for i in order]
    builder = DiagramBuilder()
    plant, scene_graph, panda, scene = AddPandaPickupPlant(
        builder,
        time_step=time_step,
        bottle_placements=[t.placement for t in targets],
        drake_models_path=drake_models_path,
        joint_friction=None if model_error is None else model_error.friction,
    )
    constant = constant_stiffness_of(skill) if stiffness == "constant" else None
    controller, gripper = AddPandaControllers(
        builder,
        plant,
        panda,
        drake_models_path=drake_models_path,
        controller_kwargs={"stiffness_frame": skill.reference_quaternion, "integral_period": time_step},
        model_error=model_error,
    )
    connect = builder.Connect
    observer = (
        AddDisturbanceObserver(builder, plant, panda.arm, controller, period=time_step)
        if disturbance_observer
        else None
    )

    hand_body = panda.grasp_frame.body()
    X_HG = panda.grasp_frame.GetFixedPoseInBodyFrame()
    hand = builder.AddNamedSystem("hand_pose", FramePoseSensor(hand_body.index(), X_HG))
    connect(plant.get_body_poses_output_port(), hand.GetInputPort("body_poses"))
    connect(plant.get_body_spatial_velocities_output_port(), hand.GetInputPort("body_spatial_velocities"))
    bottles = [b.body.index() for b in scene.bottles]
    goal = builder.AddNamedSystem(
        "grasp_goal",
        GraspGoal(
            bottles,
            [t.hand_yaw for t in targets],
            APPROACH_HEIGHT,
            MOVEMENT_PERIOD,
            goal_time_constant,
            [t.grasp_tilt for t in targets],
        ),
    )
    connect(plant.get_body_poses_output_port(), goal.GetInputPort("body_poses"))

    skills, skill_of = reach_skill_choice(skill, library, targets)
    reach_skills = [skills[k] for k in skill_of]
    if reach_durations is None:
        # The context lives as long as the pose read from it (a temporary one was freed under it).
        home_context = plant.CreateDefaultContext()
        home = pose_vectors(RigidTransform(panda.grasp_frame.CalcPoseInWorld(home_context)))
        durations = plan_reach_durations(skill, targets, order, home, reach_duration, speed_limit, reach_skills)
        del home_context
    else:
        durations = [float(tau) for tau in reach_durations]
        if len(durations) != len(order):
            raise ValueError(
                f"reach_durations must hold one τ per target of order ({len(order)}); got {len(durations)}"
            )
    # One clock for the whole run: the canonical system's movements are the stages of every target.
    reaches = [
        builder.AddNamedSystem(
            "reach" if len(skills) == 1 else f"reach_{k}",
            EdmpDiagram(s.edmp, MOVEMENT_PERIOD, durations, clock="external"),
        )
        for k, s in enumerate(skills)
    ]
    edmp = reaches[0]
    if len({r.alpha_s for r in reaches}) != 1:
        raise ValueError("library: its skills' EDMPs have different α_s; the run's one clock needs one")
    canonical = builder.AddNamedSystem(
        "canonical",
        CanonicalSystem(
            phase_plan(durations, STAGE_DURATIONS),
            MOVEMENT_PERIOD,
            edmp.alpha_s,
            error_gain=phase_error_gains(len(order), error_gain),
        ),
    )
    sequencer = builder.AddNamedSystem(
        "task_sequencer",
        TaskSequencer(
            order,
            durations,
            MOVEMENT_PERIOD,
            alpha_s=canonical.alpha_s,
            open_width=GRIPPER_OPEN,
            closed_width=GRIPPER_CLOSED,
            cap_width=2.0 * BOTTLE_CAP_RADIUS,
            approach_height=APPROACH_HEIGHT,
            lift_height=LIFT_HEIGHT,
            place_clearance=PLACE_CLEARANCE,
            durations=STAGE_DURATIONS,
        ),
    )
    for reach in reaches:
        connect(hand.get_pose_output_port(), reach.get_start_pose_input_port())
    connect(hand.get_pose_output_port(), canonical.GetInputPort("measured_pose"))
    # Phase stopping on the pose the controller is commanded, in every stage.
    connect(sequencer.GetOutputPort("desired_pose"), canonical.GetInputPort("desired_pose"))
    connect(sequencer.GetOutputPort("phase_movement"), canonical.GetInputPort("movement"))
    connect(canonical.get_phase_output_port(), sequencer.GetInputPort("phase"))
    connect(canonical.get_phase_rate_output_port(), sequencer.GetInputPort("phase_rate"))
    connect(canonical.GetOutputPort("movement"), sequencer.GetInputPort("phase_movement"))
    # The EDMP runs on the phase of its reach only; it waits (phase at the floor, rate 0) otherwise.
    schedulers = []
    for k, (reach, s) in enumerate(zip(reaches, skills)):
        connect(sequencer.GetOutputPort("reach_phase"), reach.get_phase_input_port())
        connect(sequencer.GetOutputPort("reach_phase_rate"), reach.get_phase_rate_input_port())
        connect(sequencer.GetOutputPort("movement"), reach.get_movement_input_port())
        schedulers.append(
            builder.AddNamedSystem(
                "stiffness_scheduler" if len(skills) == 1 else f"stiffness_scheduler_{k}",
                StiffnessScheduler(
                    s.stiffness if constant is None else None, **({} if constant is None else {"stiffness": constant})
                ),
            )
        )
        connect(sequencer.GetOutputPort("reach_phase"), schedulers[-1].get_phase_input_port())
    scheduler = schedulers[0]
    if len(skills) == 1:
        connect(goal.get_pre_grasp_pose_output_port(), edmp.get_goal_pose_input_port())
        reach_ports = (
            edmp.get_desired_pose_output_port(),
            edmp.get_desired_spatial_velocity_output_port(),
            edmp.get_desired_spatial_acceleration_output_port(),
            scheduler.get_stiffness_output_port(),
        )
    else:
        router = builder.AddNamedSystem("skill_router", SkillRouter(skill_of, [s.mean.goal_pose for s in skills]))
        connect(sequencer.GetOutputPort("target"), router.GetInputPort("target"))
        connect(goal.get_pre_grasp_pose_output_port(), router.GetInputPort("goal_pose"))
        for k, (reach, sched) in enumerate(zip(reaches, schedulers)):
            connect(router.GetOutputPort(f"goal_pose_{k}"), reach.get_goal_pose_input_port())
            connect(reach.get_desired_pose_output_port(), router.GetInputPort(f"reach_pose_{k}"))
            connect(reach.get_desired_spatial_velocity_output_port(), router.GetInputPort(f"reach_velocity_{k}"))
            connect(
                reach.get_desired_spatial_acceleration_output_port(), router.GetInputPort(f"reach_acceleration_{k}")
            )
            connect(sched.get_stiffness_output_port(), router.GetInputPort(f"reach_stiffness_{k}"))
        reach_ports = tuple(
            router.GetOutputPort(f"reach_{name}") for name in ("pose", "velocity", "acceleration", "stiffness")
        )
    for port, name in zip(reach_ports, ("reach_pose", "reach_velocity", "reach_acceleration", "reach_stiffness")):
        connect(port, sequencer.GetInputPort(name))
    connect(goal.get_grasp_pose_output_port(), sequencer.GetInputPort("grasp_pose"))
    connect(goal.get_pre_grasp_pose_output_port(), sequencer.GetInputPort("pre_grasp_pose"))
    connect(goal.get_measured_grasp_pose_output_port(), sequencer.GetInputPort("measured_grasp_pose"))
    connect(hand.get_pose_output_port(), sequencer.GetInputPort("hand_pose"))
    connect(hand.get_spatial_velocity_output_port(), sequencer.GetInputPort("hand_velocity"))
    connect(plant.get_state_output_port(panda.hand), sequencer.GetInputPort("finger_state"))
    connect(sequencer.GetOutputPort("target"), goal.GetInputPort("target"))
    connect(edmp.get_movement_output_port(), sequencer.GetInputPort("reach_movement"))
    for name in ("desired_pose", "desired_spatial_velocity", "desired_spatial_acceleration", "stiffness"):
        connect(sequencer.GetOutputPort(name), controller.GetInputPort(name))
    connect(sequencer.GetOutputPort("sample_time"), controller.GetInputPort("reference_time"))
    # The settling integral removes the static error the controller's model leaves, only while a stage
    # waits for arrival (its reference at rest): never while moving, nor against a push in a motion.
    connect(sequencer.GetOutputPort("settle"), controller.GetInputPort("settle"))
    connect(sequencer.GetOutputPort("width_command"), gripper.GetInputPort("width_command"))

    telemetry = builder.AddNamedSystem("telemetry", PickupTelemetry(bottles))
    connect(hand.get_pose_output_port(), telemetry.GetInputPort("hand_pose"))
    # The pose the controller tracks at the sample's time (the sequencer's is at its own sample time).
    connect(controller.GetOutputPort("reference_pose"), telemetry.GetInputPort("desired_pose"))
    connect(canonical.get_phase_output_port(), telemetry.GetInputPort("phase"))
    connect(sequencer.GetOutputPort("goal_pose"), telemetry.GetInputPort("goal_pose"))
    connect(sequencer.GetOutputPort("stiffness"), telemetry.GetInputPort("stiffness"))
    connect(sequencer.GetOutputPort("target"), telemetry.GetInputPort("target"))
    connect(sequencer.GetOutputPort("stage"), telemetry.GetInputPort("stage"))
    connect(plant.get_body_poses_output_port(), telemetry.GetInputPort("body_poses"))
    # Measured forces: finger-bottle and bottle-floor contact, and the controller's actual torques.
    fingers = [plant.GetBodyByName(name, panda.hand).index() for name in ("panda_leftfinger", "panda_rightfinger")]
    forces = builder.AddNamedSystem(
        "contact_forces",
        ContactForceSensor([([fingers[0]], bottles), ([fingers[1]], bottles), (bottles, [scene.floor_body.index()])]),
    )
    connect(plant.get_contact_results_output_port(), forces.get_contact_results_input_port())
    connect(forces.get_normal_forces_output_port(), telemetry.GetInputPort("contact_forces"))
    connect(plant.get_state_output_port(panda.arm), telemetry.GetInputPort("arm_state"))
    connect(controller.GetOutputPort("arm_torque"), telemetry.GetInputPort("arm_torque"))
    connect(sequencer.GetOutputPort("width_command"), telemetry.GetInputPort("width_command"))
    log = add_telemetry_log(builder, telemetry.GetOutputPort("signals"), LOG_PERIOD)

    pusher = None
    if push is not None:
        force, start = push
        pusher = builder.AddNamedSystem(
            "push", BodyPush(hand_body.index(), X_HG.translation(), float(force) * PUSH_DIRECTION, start, PUSH_DURATION)
        )
        connect(pusher.get_spatial_forces_output_port(), plant.get_applied_spatial_force_input_port())

    visualizer = None
    if meshcat is not None:
        params = MeshcatVisualizerParams(role=Role.kIllustration, publish_period=1.0 / 32.0)
        visualizer = MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, params)
    diagram = builder.Build()
    diagram.set_name("continuous_pickup")
    return PickupDiagram(
        diagram,
        plant,
        scene,
        panda,
        edmp,
        canonical,
        scheduler,
        sequencer,
        goal,
        telemetry,
        log,
        list(targets),
        order,
        durations,
        float(time_step),
        stiffness,
        constant,
        pusher,
        visualizer,
        reach_skills,
        observer,
    )


def reach_skill_choice(skill: LearnedSkill, library, targets: Sequence[PickupTarget]) -> tuple[list, list[int]]:
    """The skills that drive reaches and the index of each target's (``library``'s choice for its pre-grasp
    orientation; without a library, ``skill`` for every target)."""
    if library is None:
        return [skill], [0] * len(targets)
    chosen = [library.explain(t.pre_grasp_pose[1]).skill for t in targets]
    used = sorted(set(chosen))  # one EDMP block for each skill some target uses
    return [library.skills_[k] for k in used], [used.index(k) for k in chosen]
