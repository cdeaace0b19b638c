"""Bottle targets of the pick-up: placement on the table, grasp poses, validation before simulating."""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from pydrake.math import RotationMatrix
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.solvers import Solve

from .._validation import as_pose
from ..math import quaternion as quat
from ..systems.pose import pose_vectors
from ..systems.robot.panda import MakePandaControllerPlant
from .wrist import _wrap
from .scene import BOTTLE_NAMES, BOTTLE_RADIUS, TABLE_TOP_CENTER_XY, TABLE_TOP_SIZE_XY, bottle_grasp_pose, bottle_pose

#: Height of the pre-grasp pose above the grasp pose: the reach ends here, a straight approach follows.
APPROACH_HEIGHT = 0.08
#: Height of the lift above the grasp pose. Defined here, not in diagram.py (which imports this
#: module), so that the checker tests the lifted pose the diagram's lift segment goes to.
LIFT_HEIGHT = 0.10
#: Number of targets a pick-up run needs: one per bottle of the scene, in its order (blue first,
#: then the yellow ones), because every bottle stands in every pick-up.
N_TARGETS = len(BOTTLE_NAMES)
#: Colour of each target, in that order.
TARGET_COLOURS = tuple(name.split("_")[1] for name in BOTTLE_NAMES)
#: Region of the table where bottles are placed (m, robot base frame = world).
WORKSPACE_X = (0.42, 0.66)
WORKSPACE_Y = (-0.25, 0.25)
#: Smallest distance between bottle centres: the hand (about 20 cm along its closing axis)
#: passes above the neighbours' caps, and a bottle tipped by accident cannot reach another.
MIN_SPACING = 0.15
#: Grasp poses must keep the fingertips this far above the table top (z = 0).
MIN_GRASP_HEIGHT = 0.05
#: Distance from the shoulder (0, 0, 0.333) that the Panda's grasp frame can reach, m.
MAX_REACH = 0.8
#: Smallest distance of a bottle centre from the robot base axis (x = y = 0): the collision
#: geometry of panda_link0 reaches 0.18 m from it; plus the bottle radius and 3 cm.
MIN_BASE_DISTANCE = 0.25
#: Where a bottle centre may stand: the table top less the bottle radius, so the whole
#: bottom stays on the table (a bottle over the edge falls off).
TABLE_X = (
    TABLE_TOP_CENTER_XY[0] - 0.5 * TABLE_TOP_SIZE_XY[0] + BOTTLE_RADIUS,
    TABLE_TOP_CENTER_XY[0] + 0.5 * TABLE_TOP_SIZE_XY[0] - BOTTLE_RADIUS,
)
TABLE_Y = (
    TABLE_TOP_CENTER_XY[1] - 0.5 * TABLE_TOP_SIZE_XY[1] + BOTTLE_RADIUS,
    TABLE_TOP_CENTER_XY[1] + 0.5 * TABLE_TOP_SIZE_XY[1] - BOTTLE_RADIUS,
)


#: Tilt (rad) of a side grasp's hand about its closing axis, from the top grasp. 45°: tilted grasps pointing away
#: from the base are IK-solvable (pre-grasp and grasp) for every yellow bottle of seeds 0-6, a horizontal one
#: (90°) for 6 of those 21 bottles only (the cap is 0.2 m above the table: the wrist cannot get that low).
SIDE_GRASP_TILT = np.radians(45.0)
#: Offsets (rad) a flipped grasp's half turn may take, from the bottle's drawn top grasp (:func:`flipped_grasp`):
#: a top grasp turned by π about the vertical puts joint 7 near one end of its range (:mod:`.wrist`), so the
#: turn is π + δ with δ the one the reach's wrist and the goal's hemisphere prefer (:func:`plan_targets`).
#: ±50°: at ±40° seed 3 had no plan with both decompositions past 90° and a predicted wrist margin of 0.15 rad
#: (the best, 0.09 rad, stalled); δ = 50° gives one at 91.6° with 0.18 rad.
FLIP_OFFSETS = np.radians(np.arange(-50.0, 50.1, 5.0))


class UnreachableTargetError(ValueError):
    """A target pose the Panda cannot take (too low, too far, or no inverse-kinematics solution)."""


@dataclass(frozen=True)
class PickupTarget:
    """One bottle to pick up: where it stands and how the hand grasps it.

    Attributes:
        name: e.g. ``"blue"``, ``"yellow_1"``.
        colour: ``"blue"`` (the demonstrated target) or ``"yellow"``.
        placement: (x, y, yaw) of the bottle on the table, m and rad.
        hand_yaw: yaw of the hand's closing axis about world z, rad.
        grasp_tilt: the hand tilted about its closing axis, rad: 0 a top grasp, π/2 a side grasp
            (:func:`~edmps_drake.pickup.scene.bottle_grasp_pose`).
        flip_turn: a flipped grasp (:func:`flipped_grasp`): the drawn top grasp turned by this (rad, π + δ)
            about the vertical, ``hand_yaw`` the turned yaw; 0 for any other grasp.
    """

    name: str
    colour: str
    placement: tuple[float, float, float]
    hand_yaw: float
    grasp_tilt: float = 0.0
    flip_turn: float = 0.0

    def __post_init__(self) -> None:
        # A NaN reaches Drake's MakeZRotation, which aborts the process (SystemExit), not a ValueError.
        if len(self.placement) != 3:
            raise ValueError(
                f"PickupTarget {self.name!r}: placement must be (x, y, yaw) in m and rad; got {self.placement!r}"
            )
        for field, value in (
            *zip(("x", "y", "yaw"), self.placement),
            ("hand_yaw", self.hand_yaw),
            ("grasp_tilt", self.grasp_tilt),
            ("flip_turn", self.flip_turn),
        ):
            if not np.isfinite(float(value)):
                raise ValueError(f"PickupTarget {self.name!r}: {field} must be a finite number; got {value}")

    @property
    def flipped(self) -> bool:
        """A flipped grasp (:func:`flipped_grasp`)."""
        return self.flip_turn != 0.0

    @property
    def grasp_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """(position (3,), quaternion (4,)) of the grasp frame on the cap."""
        return pose_vectors(bottle_grasp_pose(bottle_pose(self.placement), self.hand_yaw, self.grasp_tilt))

    @property
    def pre_grasp_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """The grasp pose raised by ``APPROACH_HEIGHT``: the goal of the learned reach."""
        p, q = self.grasp_pose
        return p + np.array([0.0, 0.0, APPROACH_HEIGHT]), q


def hand_yaw_of(quaternion: np.ndarray) -> float:
    """The top-grasp hand yaw closest to an orientation: from its y axis projected on the table."""
    y_axis = quat.to_rotation_matrix(np.asarray(quaternion, float))[:, 1]
    return float(np.arctan2(y_axis[0], -y_axis[1]))


def check_placement(name: str, placement) -> None:
    """``ValueError`` naming the bottle when it would not stand on the table clear of the robot base."""
    x, y = float(placement[0]), float(placement[1])
    if not (TABLE_X[0] <= x <= TABLE_X[1] and TABLE_Y[0] <= y <= TABLE_Y[1]):
        raise ValueError(
            f"target {name!r}: bottle at ({x:.3f}, {y:.3f}) is not fully on the table; its centre "
            f"must be in x {np.round(TABLE_X, 3)}, y {np.round(TABLE_Y, 3)} m"
        )
    if np.hypot(x, y) < MIN_BASE_DISTANCE:
        raise ValueError(
            f"target {name!r}: bottle at ({x:.3f}, {y:.3f}) is {np.hypot(x, y):.3f} m from the "
            f"robot base; move it at least {MIN_BASE_DISTANCE} m away"
        )


def check_placements(targets: list[PickupTarget]) -> None:
    """``ValueError`` unless ``targets`` has one target per scene bottle, in its colour order, every
    bottle on the table clear of the base and at least ``MIN_SPACING`` from the others."""
    if len(targets) != N_TARGETS:
        raise ValueError(
            f"targets: the scene has {N_TARGETS} bottles and every one needs a placement "
            f"({', '.join(TARGET_COLOURS)}); got {len(targets)} targets (use `only` to pick "
            "up fewer of them)"
        )
    for target, colour in zip(targets, TARGET_COLOURS):
        if target.colour != colour:
            raise ValueError(
                f"target {target.name!r}: is {target.colour!r} but the scene's bottle at its "
                f"index is {colour!r}; order the targets {', '.join(TARGET_COLOURS)}"
            )
        check_placement(target.name, target.placement)
    for i, a in enumerate(targets):
        for b in targets[i + 1 :]:
            distance = np.hypot(a.placement[0] - b.placement[0], a.placement[1] - b.placement[1])
            if distance < MIN_SPACING:
                raise ValueError(
                    f"targets {a.name!r} and {b.name!r}: bottles are {distance:.3f} m apart; "
                    f"place them at least {MIN_SPACING} m apart"
                )


def plan_targets(
    demonstrated_goal: tuple[np.ndarray, np.ndarray],
    seed: int = 0,
    n_yellow: int = 3,
    side_grasps: int = 0,
    prefer=None,
    flipped_grasps: int = 0,
    prefer_flipped=None,
) -> list[PickupTarget]:
    """The blue bottle at the demonstrated goal and ``n_yellow`` seeded random yellow ones.

    The blue bottle stands under the demonstrated goal position, grasped with
    the top-grasp yaw nearest the demonstrated goal orientation. Yellow bottles
    are drawn uniformly in the workspace (at least ``MIN_SPACING`` from every
    other bottle) with random bottle and hand yaw, hand yaw within ±0.8 rad.
    A pick-up run needs ``N_TARGETS - 1`` yellow bottles (the default). ``side_grasps`` yellow bottles
    are grasped from the side: the hand tilted by :data:`SIDE_GRASP_TILT` about its closing axis, pointing
    away from the robot base (its yaw the bottle's azimuth) — goals a single skill does not cover, for a
    skill library. Which: those ``prefer`` (a side-grasp target -> a sortable key, larger first) ranks first;
    by default the farthest from the base (a near bottle's tilted grasp bends the wrist to its limits: on
    seeds 2, 4 and 6 the approach to bottles 0.46-0.54 m out stalled with joint 6 at 3.59 of its 3.75 rad).
    ``flipped_grasps`` yellow bottles (chosen before the side grasps, which go to the others) get a flipped grasp
    (:func:`flipped_grasp`): a grasp whose goal axis lies on the other hemisphere, turned by π + δ, δ in
    :data:`FLIP_OFFSETS`. Which bottles and δ: of every such plan (side grasps applied), the one
    ``prefer_flipped`` (a plan, list of targets -> a sortable key, larger first) ranks first; by default the one
    whose predicted wrist margin (:func:`~edmps_drake.pickup.wrist.wrist_margin`, in :func:`pick_order`) reaches
    :data:`~edmps_drake.pickup.wrist.WRIST_MARGIN`, then the smallest |δ|, then the drawn yaws nearest the
    demonstrated one (the blue bottle's), whose half turn is then farthest from it.
    """
    goal_p, goal_q = as_pose("demonstrated_goal", demonstrated_goal)
    if isinstance(n_yellow, bool) or not isinstance(n_yellow, (int, np.integer)) or n_yellow < 0:
        raise ValueError(f"n_yellow must be a non-negative int; got {n_yellow!r}")
    blue = PickupTarget("blue", "blue", (float(goal_p[0]), float(goal_p[1]), 0.0), hand_yaw_of(goal_q))
    check_placement("blue (under demonstrated_goal)", blue.placement)
    rng = np.random.default_rng(seed)
    targets = [blue]
    for attempt in range(10_000):
        # Checked before drawing, so n_yellow = 0 draws nothing and the last bottle may be placed
        # on the last attempt; the length check below is then the only failure.
        if len(targets) == n_yellow + 1:
            break
        x, y = rng.uniform(*WORKSPACE_X), rng.uniform(*WORKSPACE_Y)
        if all(np.hypot(x - t.placement[0], y - t.placement[1]) >= MIN_SPACING for t in targets):
            targets.append(
                PickupTarget(
                    f"yellow_{len(targets)}",
                    "yellow",
                    (float(x), float(y), float(rng.uniform(-np.pi, np.pi))),
                    float(rng.uniform(-0.8, 0.8)),
                )
            )
    if len(targets) < n_yellow + 1:
        raise ValueError(
            f"n_yellow: only {len(targets) - 1} of {n_yellow} yellow bottles fit {MIN_SPACING} m "
            "apart in the workspace; ask for fewer"
        )
    if (
        isinstance(side_grasps, bool)
        or not isinstance(side_grasps, (int, np.integer))
        or not 0 <= side_grasps <= n_yellow
    ):
        raise ValueError(f"side_grasps must be an int from 0 to n_yellow ({n_yellow}); got {side_grasps!r}")
    if (
        isinstance(flipped_grasps, bool)
        or not isinstance(flipped_grasps, (int, np.integer))
        or not 0 <= flipped_grasps <= n_yellow - side_grasps
    ):
        raise ValueError(
            f"flipped_grasps must be an int from 0 to n_yellow - side_grasps ({n_yellow - side_grasps})"
            f"; got {flipped_grasps!r}"
        )

    # Flipped grasps first: on seed 6 the only bottle whose flip is reachable and on the other hemisphere is also
    # the farthest, which the side grasps would otherwise take.
    def with_sides(plan: list[PickupTarget]) -> list[PickupTarget]:
        sides = {k: side_grasp(plan[k]) for k in range(1, len(plan)) if not plan[k].flipped}
        key = prefer or (lambda t: float(np.hypot(t.placement[0], t.placement[1])))
        for k in sorted(sides, key=lambda k: key(sides[k]), reverse=True)[: int(side_grasps)]:
            plan[k] = sides[k]
        return plan

    plans = []
    for chosen in itertools.combinations(range(1, len(targets)), int(flipped_grasps)):
        for offsets in itertools.product(FLIP_OFFSETS, repeat=len(chosen)):
            plan = list(targets)
            for k, offset in zip(chosen, offsets):
                plan[k] = flipped_grasp(plan[k], float(offset))
            plans.append(with_sides(plan))
    return max(plans, key=prefer_flipped or (lambda plan: default_flip_preference(plan, blue.hand_yaw)))


def pick_order(targets: list[PickupTarget]) -> list[int]:
    """The order the pick-up takes ``targets`` in: as listed, unless some are flipped grasps; then, the blue
    bottle first, the order whose predicted wrist margin (:func:`~edmps_drake.pickup.wrist.wrist_margin`) is
    largest, up to :data:`~edmps_drake.pickup.wrist.WRIST_MARGIN`, among those whose reaches turn the hand clear of
    a half turn (:func:`wrist_preference`; ties: the first in lexicographic order). A half
    turn winds the wrist toward one limit or the other by which way the reach before it turns (seed 1's flipped
    bottle after one at yaw 41°: joint 7 to -2.72 rad, and the next reach turned on past the limit and failed)."""
    listed = list(range(len(targets)))
    if not any(t.flipped for t in targets):
        return listed
    orders = [[0, *rest] for rest in itertools.permutations(listed[1:])]
    return max(orders, key=lambda order: wrist_preference(targets, order))


def wrist_preference(targets: list[PickupTarget], order: list[int]) -> tuple[float, float]:
    """Larger first: every reach's turn clear of a half turn up to ``TURN_CLEARANCE``, then joint 7's margin up to
    ``WRIST_MARGIN`` (:mod:`~edmps_drake.pickup.wrist`)."""
    from .wrist import TURN_CLEARANCE, WRIST_MARGIN, turn_clearance, wrist_margin

    return (min(turn_clearance(targets, order), TURN_CLEARANCE), min(wrist_margin(targets, order), WRIST_MARGIN))


def flip_offset(target: PickupTarget) -> float:
    """δ (rad) of a flipped grasp's turn π + δ."""
    return _wrap(target.flip_turn - np.pi) if target.flipped else 0.0


def default_flip_preference(plan: list[PickupTarget], demonstrated_yaw: float) -> tuple:
    """:func:`plan_targets`' default ranking of flipped-grasp plans (larger first)."""
    flips = [t for t in plan if t.flipped]
    return (
        *wrist_preference(plan, pick_order(plan)),
        -sum(abs(flip_offset(t)) for t in flips),
        -sum(abs(_wrap(t.hand_yaw - t.flip_turn - demonstrated_yaw)) for t in flips),
    )


def flipped_grasp(target: PickupTarget, offset: float = 0.0) -> PickupTarget:
    """``target``'s top grasp with the hand turned by π + ``offset`` (rad) about the vertical: for the parallel
    gripper the same grasp turned by ``offset``, but a goal whose axis lies on the other hemisphere from the
    demonstrated one when ``target``'s yaw is near it (measured per run: ``SkillLibrary.demonstrated_axis_angle``,
    each target's ``skill_choice`` in the report)."""
    if target.grasp_tilt or target.flipped:
        raise ValueError(
            f"target {target.name!r}: only an unflipped top grasp can be flipped; got grasp_tilt "
            f"{target.grasp_tilt}, flip_turn {target.flip_turn}"
        )
    turn = np.pi + float(offset)
    return PickupTarget(target.name, target.colour, target.placement, _wrap(target.hand_yaw + turn), 0.0, turn)


def side_grasp(target: PickupTarget) -> PickupTarget:
    """``target`` grasped from the side: tilted by :data:`SIDE_GRASP_TILT`, pointing away from the base."""
    return PickupTarget(
        target.name,
        target.colour,
        target.placement,
        float(np.arctan2(target.placement[1], target.placement[0])),
        float(SIDE_GRASP_TILT),
    )


class ReachabilityChecker:
    """Rejects target poses the Panda cannot take, before anything is simulated.

    Checks, in order: finite numbers and a unit quaternion, height above the
    table, distance from the shoulder, then inverse kinematics (position
    within 1 mm, orientation within 1°, joint limits) on the robot model.
    """

    def __init__(self, drake_models_path=None):
        self._plant, self._panda = MakePandaControllerPlant(drake_models_path)
        self._context = self._plant.CreateDefaultContext()
        # Joint 7's index among the plant's positions.
        self._wrist = self._plant.GetJointByName("panda_joint7").position_start()

    @property
    def robot_model(self):
        """(plant, panda) of the robot-only Panda model the checks use (:func:`MakePandaControllerPlant`),
        for whatever else a run computes on the nominal model."""
        return self._plant, self._panda

    def home_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """The grasp-frame pose (position (3,) m, quaternion (4,)) of the Panda at its home configuration."""
        return pose_vectors(self._panda.grasp_frame.CalcPoseInWorld(self._plant.CreateDefaultContext()))

    def check(self, name: str, position, quaternion) -> None:
        """``ValueError`` naming the target when the pose is malformed; :class:`UnreachableTargetError`
        (a ``ValueError``) naming it and the reason when the Panda cannot take it."""
        p = np.asarray(position, dtype=float)
        q = np.asarray(quaternion, dtype=float)
        if p.shape != (3,) or q.shape != (4,) or not (np.all(np.isfinite(p)) and np.all(np.isfinite(q))):
            raise ValueError(
                f"target {name!r}: pose must be a finite position (3,) and quaternion (4,); got {p} and {q}"
            )
        if abs(np.linalg.norm(q) - 1.0) > 1e-3:
            raise ValueError(f"target {name!r}: quaternion {q} is not a unit quaternion [w, x, y, z]")
        if p[2] < MIN_GRASP_HEIGHT:
            raise UnreachableTargetError(
                f"target {name!r}: grasp position {p} is inside or too close to the table "
                f"(z must be at least {MIN_GRASP_HEIGHT} m above the top at z = 0)"
            )
        reach = np.linalg.norm(p - np.array([0.0, 0.0, 0.333]))
        if reach > MAX_REACH:
            raise UnreachableTargetError(
                f"target {name!r}: {p} is {reach:.2f} m from the shoulder, outside the Panda's "
                f"reach of {MAX_REACH} m; move the bottle closer"
            )
        if not self._inverse_kinematics(p, q):
            raise UnreachableTargetError(
                f"target {name!r}: no joint configuration puts the hand at {np.round(p, 3)} "
                "with the requested orientation within the joint limits; change the "
                "bottle position or the grasp yaw"
            )

    def _inverse_kinematics(self, p: np.ndarray, q: np.ndarray) -> bool:
        return self.solve(p, q) is not None

    def solve(self, p: np.ndarray, q: np.ndarray) -> np.ndarray | None:
        """Joint positions (the plant's) putting the grasp frame at position ``p`` (3,) m within 1 mm and
        orientation ``q`` (4,) within 1°, inside the joint limits; None when none is found.

        Started from home, then from home with the wrist (joint 7) turned by -π: a local solver from home alone
        cannot cross the wrist's limit, and found no solution for top grasps turned half a turn (hand yaw
        -154..-162° at y 0.21-0.24 m) that the turned start solves with joint 7 at -2.3 rad."""
        ik = InverseKinematics(self._plant, with_joint_limits=True)
        frame, world = self._panda.grasp_frame, self._plant.world_frame()
        ik.AddPositionConstraint(frame, np.zeros(3), world, p - 1e-3, p + 1e-3)
        R = RotationMatrix(quat.to_rotation_matrix(q / np.linalg.norm(q)))
        ik.AddOrientationConstraint(frame, RotationMatrix(), world, R, np.radians(1.0))
        home = self._plant.GetPositions(self._context)
        turned = home.copy()
        turned[self._wrist] -= np.pi
        for guess in (home, turned):
            ik.prog().SetInitialGuess(ik.q(), guess)
            result = Solve(ik.prog())
            if result.is_success():
                return result.GetSolution(ik.q())
        return None

    def check_targets(self, targets: list[PickupTarget]) -> None:
        """Checks the placements (:func:`check_placements`: exactly ``N_TARGETS``, on the table,
        apart, clear of the base), then the pre-grasp, grasp and lifted poses of every target."""
        check_placements(targets)
        for target in targets:
            self.check_target_poses(target)

    def check_target_poses(self, target: PickupTarget) -> None:
        """Checks ``target``'s pre-grasp, grasp and lifted poses (:meth:`check`)."""
        for stage, (p, q) in (("pre-grasp", target.pre_grasp_pose), ("grasp", target.grasp_pose)):
            self.check(f"{target.name} ({stage})", p, q)
        p, q = target.grasp_pose
        self.check(f"{target.name} (lift)", p + np.array([0.0, 0.0, LIFT_HEIGHT]), q)
