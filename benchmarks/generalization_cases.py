"""Seeded synthetic worst cases for ``bench_generalization.py`` (issue 7).

Each generator returns a :class:`Case`: one pose demonstration built to hit
one failure class of the issue, plus what the benchmark should do with it
(replay durations, extra goals). Every generator takes a ``seed``; the same
seed gives the same demonstration. Units are SI (m, rad, s); quaternions are
scalar first [w, x, y, z].

The shapes share one time profile u(t) = m(t / τ) (minimum jerk: at rest at
both ends) unless the case is about the ends (``ends_moving``).

To extend: write a ``def my_case(seed) -> Case`` and append it to ``GENERATORS``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from edmps_drake.math import quaternion as quat
from edmps_drake.math import sphere
from edmps_drake.reference import minimum_jerk
from edmps_drake.trajectory import PoseTrajectory

Z = np.array([0.0, 0.0, 1.0])
START_POSITION = np.array([0.45, -0.10, 0.30])


@dataclass(frozen=True)
class Case:
    """One demonstration to benchmark.

    Attributes:
        name: ``row/item``: cases sharing ``row`` are one row of the table.
        demo: the demonstration.
        has_position: False when the position is a constant placeholder (no
            position goal offsets, no position path or peak ratios).
        duration_factors: replay and generalize at these multiples of the
            demo's duration (1.0: as demonstrated).
        extra_goals: case-specific goals ``(label, position (3,), quaternion (4,))``,
            generalized and scored with the five standard new goals.
        ends_at_rest: True when the demo ends at rest by construction (its
            rollouts should then stay at the goal after τ), None when unknown.
        note: what the case probes.
    """

    name: str
    demo: PoseTrajectory
    has_position: bool = True
    duration_factors: tuple[float, ...] = (1.0,)
    extra_goals: tuple = field(default=())
    ends_at_rest: bool | None = True
    note: str = ""

    @property
    def row(self) -> str:
        return self.name.split("/")[0]


def _times(n_samples: int, duration: float) -> np.ndarray:
    return np.linspace(0.0, duration, n_samples)


def _pose(t: np.ndarray, position: np.ndarray, theta: np.ndarray, axis: np.ndarray) -> PoseTrajectory:
    return PoseTrajectory(t, position, quat.from_angle_axis(theta, axis))


def _line(u: np.ndarray, displacement) -> np.ndarray:
    return START_POSITION + u[:, None] * np.asarray(displacement, float)


def _axis_from_tangent(base: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Axes exp_base(c) for 2-D tangent coordinates ``c (M, 2)`` in a fixed basis of T_base S²."""
    e1 = sphere.perpendicular(base)
    e2 = np.cross(base, e1)
    return sphere.exp_map(np.broadcast_to(base, (len(c), 3)), c[:, :1] * e1 + c[:, 1:] * e2)


def _jittered_times(rng: np.random.Generator, n_samples: int, dt: float, fraction: float) -> np.ndarray:
    """``n_samples`` times ``dt`` apart, the inner ones jittered by up to ±``fraction`` of a step."""
    t = np.arange(n_samples) * dt
    t[1:-1] += rng.uniform(-fraction, fraction, n_samples - 2) * dt
    return t


def _random_unit(rng: np.random.Generator) -> np.ndarray:
    v = rng.standard_normal(3)
    return v / np.linalg.norm(v)


def axis_through_goal(seed: int = 0) -> Case:
    """The axis passes 0.3° from the goal axis at mid-movement, swings out and comes back.

    In the tangent plane at the goal axis g: c(u) = a (1-u)(1-2u) + b sin 2πu + e sin πu,
    zero at u = 1/2 up to the 0.3° offset e, and at u = 1. θ runs 70° -> 110°.
    """
    rng = np.random.default_rng(seed)
    t = _times(200, 2.0)
    u = minimum_jerk(t / t[-1])
    angle = rng.uniform(0, 2 * np.pi)
    a = np.radians(55.0) * np.array([np.cos(angle), np.sin(angle)])
    b = np.radians(12.0) * np.array([-np.sin(angle), np.cos(angle)])
    e = np.radians(0.3) * np.array([-np.sin(angle), np.cos(angle)])
    c = a * ((1 - u) * (1 - 2 * u))[:, None] + b * np.sin(2 * np.pi * u)[:, None] + e * np.sin(np.pi * u)[:, None]
    goal_axis = _random_unit(rng)
    theta = np.radians(70.0 + 40.0 * u)
    demo = _pose(t, _line(u, [0.2, 0.1, -0.05]), theta, _axis_from_tangent(goal_axis, c))
    return Case(f"axis_through_goal/seed{seed}", demo, note="axis path through the goal axis mid-movement")


def tiny_net_theta(seed: int = 0) -> Case:
    """θ: 90° -> 93° net with an 80° excursion (net change above scale_free_threshold = 0.57°)."""
    rng = np.random.default_rng(seed)
    t = _times(200, 2.0)
    u = minimum_jerk(t / t[-1])
    theta = np.radians(90.0 + 3.0 * u + 80.0 * np.sin(np.pi * u))
    base = _random_unit(rng)
    c = np.column_stack([np.radians(30.0) * u, np.radians(10.0) * np.sin(np.pi * u)])
    demo = _pose(t, _line(u, [0.2, 0.1, -0.05]), theta, _axis_from_tangent(base, c))
    return Case(f"tiny_net_theta/seed{seed}", demo, note="net Δθ 3°, θ excursion 80°")


def tiny_net_position(seed: int = 0) -> Case:
    """Net displacement 15 / 12 mm in x / y with 250 / 100 mm excursions; z moves 0.3 m."""
    rng = np.random.default_rng(seed)
    t = _times(200, 2.0)
    u = minimum_jerk(t / t[-1])
    bump = np.sin(np.pi * u)
    position = START_POSITION + np.column_stack([0.015 * u + 0.25 * bump, 0.012 * u - 0.10 * bump, 0.3 * u])
    base = _random_unit(rng)
    c = np.column_stack([np.radians(25.0) * u, np.zeros_like(u)])
    demo = _pose(t, position, np.radians(60.0 + 40.0 * u), _axis_from_tangent(base, c))
    return Case(f"tiny_net_position/seed{seed}", demo, note="net position change 1-2 cm, excursion 25 cm")


def full_turn(seed: int = 0) -> Case:
    """A 361° turn about one axis (θ 20° -> 381°, the axis wobbling 8°); extra goal 100° further."""
    rng = np.random.default_rng(seed)
    t = _times(300, 3.0)
    u = minimum_jerk(t / t[-1])
    base = _random_unit(rng)
    c = np.column_stack([np.radians(8.0) * np.sin(np.pi * u), np.zeros_like(u)])
    axis = _axis_from_tangent(base, c)
    demo = _pose(t, _line(u, [0.1, 0.1, 0.0]), np.radians(20.0 + 361.0 * u), axis)
    further = quat.multiply(quat.from_rotation_vector(np.radians(100.0) * axis[-1]), demo.quaternion[-1])
    return Case(
        f"full_turn_361/seed{seed}",
        demo,
        extra_goals=(("100° further", demo.position[-1], further),),
        note="361° demo; extra goal 100° further about the demo's axis",
    )


def returns_to_start(seed: int = 0) -> Case:
    """Position circle of radius 8 cm and an orientation loop, ending exactly at the start pose."""
    rng = np.random.default_rng(seed)
    t = _times(200, 2.0)
    u = minimum_jerk(t / t[-1])
    phi = 2 * np.pi * u
    position = START_POSITION + 0.08 * np.column_stack([np.sin(phi), 1 - np.cos(phi), np.zeros_like(u)])
    base = _random_unit(rng)
    c = np.radians(20.0) * np.column_stack([np.sin(phi), 1 - np.cos(phi)])
    theta = np.radians(90.0 + 40.0 * np.sin(np.pi * u) ** 2)
    demo = _pose(t, position, theta, _axis_from_tangent(base, c))
    return Case(f"returns_to_start/seed{seed}", demo, note="goal = start (closed loop)")


def _smooth_movement(rng: np.random.Generator, t: np.ndarray, u: np.ndarray) -> PoseTrajectory:
    """θ 40° -> 120°, a 50° axis arc with a bend, a 0.3 m reach with a bump."""
    base = _random_unit(rng)
    c = np.column_stack([np.radians(50.0) * u, np.radians(10.0) * np.sin(np.pi * u)])
    position = _line(u, [0.25, 0.15, -0.05]) + np.column_stack(
        [np.zeros_like(u), np.zeros_like(u), 0.06 * np.sin(np.pi * u)]
    )
    return _pose(t, position, np.radians(40.0 + 80.0 * u), _axis_from_tangent(base, c))


def sparse(seed: int = 0) -> Case:
    """A smooth movement sampled 25 times over 2 s (as many samples as RBFs)."""
    rng = np.random.default_rng(seed)
    t = _times(25, 2.0)
    return Case(f"sparse_25/seed{seed}", _smooth_movement(rng, t, minimum_jerk(t / t[-1])), note="25 samples")


def long_robot(seed: int = 0) -> Case:
    """27 s at 10 Hz: a wandering tool pose near a top grasp, raw quaternion signs flipped at random.

    Orientation: 180° about x (tool down) times exp of a rotation vector made of
    three random sinusoids of u (amplitude about 60°); position: 0.4 m of
    random smooth wander. About 30 % of the samples carry -q, as a sensor
    log may (``PoseTrajectory`` makes them sign continuous for the EDMP; the
    movement_primitives fit gets the same continuous quaternions).
    """
    rng = np.random.default_rng(seed)
    t = np.arange(271) * 0.1
    u = minimum_jerk(t / t[-1])
    rotvec = np.zeros((len(t), 3))
    position = START_POSITION + u[:, None] * rng.uniform(-0.25, 0.25, 3)
    for k in (1, 2, 3):
        rotvec += np.radians(60.0 / k) * np.sin(k * np.pi * u + rng.uniform(0, np.pi))[:, None] * _random_unit(rng)
        position += 0.08 / k * np.sin(k * np.pi * u)[:, None] * _random_unit(rng)
    rotvec -= rotvec[0]
    down = np.array([0.0, 1.0, 0.0, 0.0])
    q = quat.multiply(down, quat.from_rotation_vector(rotvec))
    q *= np.where(rng.random(len(t)) < 0.3, -1.0, 1.0)[:, None]
    return Case(f"long_robot/seed{seed}", PoseTrajectory(t, position, q), note="27 s at 10 Hz, quaternion sign flips")


def jittered_theta_180(seed: int = 0) -> Case:
    """θ held at 180° while the axis circles 300° around a cone of 30°; times jittered ±30 % of a step."""
    rng = np.random.default_rng(seed)
    t = _jittered_times(rng, 201, 0.01, 0.3)
    u = minimum_jerk(t / t[-1])
    phi = np.radians(300.0) * u
    c = np.radians(30.0) * np.column_stack([np.cos(phi), np.sin(phi)])
    axis = _axis_from_tangent(_random_unit(rng), c)
    demo = _pose(t, _line(u, [0.2, 0.1, -0.05]), np.full(len(t), np.pi), axis)
    return Case(f"jitter_theta180/seed{seed}", demo, note="θ = 180°, axis circling, jittered sample times")


def full_turn_any_start(seed: int = 0) -> Case:
    """The 361° turn about a world axis wobbling 8°, from a random start orientation off that axis.

    Relative to the world frame and to the offset reference θ passes π while
    the axis flips to its antipode (issue 14); extra goal 100° further about
    the final motion axis.
    """
    rng = np.random.default_rng(seed)
    t = _times(300, 3.0)
    u = minimum_jerk(t / t[-1])
    c = np.column_stack([np.radians(8.0) * np.sin(np.pi * u), np.zeros_like(u)])
    axis = _axis_from_tangent(_random_unit(rng), c)
    start = quat.from_rotation_vector(rng.uniform(-2.0, 2.0, 3))
    q = quat.multiply(quat.from_angle_axis(np.radians(361.0) * u, axis), start)
    demo = PoseTrajectory(t, _line(u, [0.1, 0.1, 0.0]), q)
    further = quat.multiply(quat.from_rotation_vector(np.radians(100.0) * axis[-1]), q[-1])
    return Case(
        f"full_turn_any_start/seed{seed}",
        demo,
        extra_goals=(("100° further", demo.position[-1], further),),
        note="361° turn from a start off its axis; extra goal 100° further about it",
    )


def circling_half_turn(seed: int = 0) -> Case:
    """θ held at 180° while the axis circles 300° on a great circle; times jittered ±30 % of a step.

    In the world frame the axis path passes the antipode of its goal axis
    (issue 14); extra goals: the goal turned 100° about each world axis.
    """
    rng = np.random.default_rng(seed)
    t = _jittered_times(rng, 201, 0.01, 0.3)
    u = minimum_jerk(t / t[-1])
    phi = np.radians(300.0) * u
    c = np.radians(90.0) * np.column_stack([np.cos(phi), np.sin(phi)])
    demo = _pose(t, _line(u, [0.2, 0.1, -0.05]), np.full(len(t), np.pi), _axis_from_tangent(_random_unit(rng), c))
    extra = tuple(
        (
            f"100° about {name}",
            demo.position[-1],
            quat.multiply(quat.from_rotation_vector(np.radians(100.0) * axis), demo.quaternion[-1]),
        )
        for name, axis in zip("xyz", np.eye(3))
    )
    return Case(
        f"circling_half_turn/seed{seed}",
        demo,
        extra_goals=extra,
        note="θ = 180°, axis circling a great circle, jittered sample times",
    )


def ends_moving(seed: int = 0) -> Case:
    """The smooth movement cut at 75 % of its minimum-jerk profile: it ends at full speed's 56 %."""
    rng = np.random.default_rng(seed)
    t = _times(150, 1.5)
    u = minimum_jerk(0.75 * t / t[-1]) / minimum_jerk(0.75)
    return Case(
        f"ends_moving/seed{seed}", _smooth_movement(rng, t, u), ends_at_rest=False, note="ends with non-zero velocity"
    )


def replay(factor: float) -> Callable[[int], Case]:
    def make(seed: int = 0) -> Case:
        rng = np.random.default_rng(seed)
        t = _times(200, 2.0)
        return Case(
            f"replay_{factor:g}x/seed{seed}",
            _smooth_movement(rng, t, minimum_jerk(t / t[-1])),
            duration_factors=(factor,),
            note=f"replayed and generalized at {factor:g}x the demo's duration",
        )

    make.__name__ = f"replay_{factor:g}x"
    return make


#: The generators of single synthetic cases (long_robot is a family of seeds, see ``long_robot_cases``).
GENERATORS: tuple[Callable[[int], Case], ...] = (
    axis_through_goal,
    tiny_net_theta,
    tiny_net_position,
    full_turn,
    returns_to_start,
    sparse,
    jittered_theta_180,
    ends_moving,
    replay(0.1),
    replay(10.0),
    full_turn_any_start,
    circling_half_turn,
)


def synthetic_cases(seed: int = 0) -> list[Case]:
    """One case per generator."""
    return [make(seed) for make in GENERATORS]


def long_robot_cases(n: int = 6) -> list[Case]:
    """``n`` long robot-like demos, seeds 1..n (the issue's six 27-s demos)."""
    return [long_robot(seed) for seed in range(1, n + 1)]
