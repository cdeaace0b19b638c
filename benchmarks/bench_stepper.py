"""Per-tick cost of the step-wise interface (``EDMP.stepper``), the one a 1 kHz control loop calls.

One tick is what a controller does per period: ``output`` (the desired pose,
twist and acceleration at the current state) and ``step`` (the next state),
both at the phase and phase rate of the tick, toward a goal moved from the
demonstrated one. The reference demonstration is played over τ = ticks·dt
(10 s for the default 10,000 ticks at dt = 1 ms), so that every tick is
inside the movement (after τ the forcing is off and a tick is cheaper). Each
tick is timed on its own (the four kinds take turns in blocks of 100 ticks,
so that they meet the same load), in wall time (time.perf_counter_ns) and in the
thread's CPU time (time.thread_time_ns: what is left when other processes take
the core in between — on a loaded machine the wall p99 and max are scheduler
slices, not the code); the run prints the median, p99 and max at κ = 1
(undisturbed phase) and κ = 0.5 (a phase slowed to half speed: the
spring-damper steps over κ·dt), and, without a bar, at κ = 1 with
a goal that turns a little at every tick (its geometry is recomputed at every
call instead of looked up). movement_primitives' ``CartesianDMP.step`` on the
same demonstration, τ, dt and tick count runs in the same repetition, and the
ratios of the issue's bars are printed next to the figures:

- ours median / their median (bar ≤ 0.5),
- ours p99 / ours median (bar ≤ 3).

Run: ``.venv/bin/python benchmarks/bench_stepper.py [--ticks 10000] [--repeats 3]``
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from edmps_drake.dmp import EDMP
from edmps_drake.math import quaternion as quat
from edmps_drake.reference import reference_demonstration

DT = 0.001
#: Ticks each kind runs before the next takes its turn (module doc).
BLOCK = 100


def percentiles(samples_ns: list[int]) -> tuple[float, float, float]:
    """(median, p99, max) in µs."""
    us = np.asarray(samples_ns, dtype=float) * 1e-3
    return float(np.median(us)), float(np.percentile(us, 99)), float(us.max())


def timed_ticks(ticks: list, n_ticks: int) -> list[tuple[list[int], list[int]]]:
    """Wall and CPU ns of each ``tick(k)`` in ``ticks`` for k < n_ticks, each call timed on its own.

    The ticks take turns in blocks of ``BLOCK`` ticks, so that all of them meet the same load (on a
    shared machine it changes within seconds) while each runs on warm caches, as a loop would.
    """
    samples = [([], []) for _ in ticks]
    wall_clock, cpu_clock = time.perf_counter_ns, time.thread_time_ns
    for first in range(0, n_ticks, BLOCK):
        for tick, (wall, cpu) in zip(ticks, samples):
            for k in range(first, min(first + BLOCK, n_ticks)):
                start, start_cpu = wall_clock(), cpu_clock()
                tick(k)
                end_cpu, end = cpu_clock(), wall_clock()
                wall.append(end - start)
                cpu.append(end_cpu - start_cpu)
    return samples


def goal_of(demo):
    """The demonstrated goal moved by (5, -3, 2) cm and turned by 20° about x."""
    turn = quat.from_rotation_vector(np.array([np.radians(20.0), 0.0, 0.0]))
    return demo.position[-1] + [0.05, -0.03, 0.02], quat.multiply(turn, demo.quaternion[-1])


def moving_goals(goal, n_ticks: int) -> list:
    """``goal`` turning about z by 10° over the run, one pose per tick."""
    turns = quat.from_rotation_vector(np.outer(np.linspace(0.0, np.radians(10.0), n_ticks), [0.0, 0.0, 1.0]))
    return [(goal[0], q) for q in quat.multiply(turns, goal[1])]


def our_tick(stepper, demo, goals: list, kappa: float, n_ticks: int):
    """tick(k): ``output`` + ``step`` of tick k at speed κ (phase rate κ times the undisturbed one)."""
    state = stepper.initial_state(*demo.start_pose, *goals[0])
    phases = [1.0]
    for _ in range(n_ticks):  # the phase of each tick, integrated as a canonical system would
        s = phases[-1]
        phases.append(s * np.exp(-kappa * stepper.alpha_s / stepper.tau * stepper.dt))
    rate_factor = -kappa * stepper.alpha_s / stepper.tau

    def tick(k: int) -> None:
        nonlocal state
        goal_p, goal_q = goals[k % len(goals)]
        s = phases[k]
        stepper.output(state, s, goal_p, goal_q, rate_factor * s)
        state = stepper.step(state, s, rate_factor * s, goal_p, goal_q)

    return tick


def movement_primitives_dmp(demo, goal, tau: float):
    """Their CartesianDMP fitted on the demonstration and configured for ``goal``; None if not installed."""
    try:
        from movement_primitives.dmp import CartesianDMP
    except ImportError:
        return None
    Y = np.column_stack([demo.position, demo.quaternion])
    dmp = CartesianDMP(execution_time=demo.duration, dt=DT, n_weights_per_dim=25, int_dt=DT)
    dmp.imitate(demo.t, Y)
    dmp.execution_time_ = tau  # keeps the weights, as our duration argument
    dmp.configure(start_y=Y[0], goal_y=np.concatenate(goal))
    return dmp


def their_tick(dmp):
    """tick(k): ``CartesianDMP.step`` (their default integrators), from the start at rest."""
    dmp.reset()
    y, yd = dmp.start_y.copy(), np.zeros(6)

    def tick(k: int) -> None:
        nonlocal y, yd
        y, yd = dmp.step(y, yd)

    return tick


def ratios(figures: tuple[float, float, float], reference) -> str:
    text = f"p99/median {figures[1] / figures[0]:5.2f} (bar 3)"
    if reference is not None:
        text = f"median/theirs {figures[0] / reference[0]:5.2f} (bar 0.5)  " + text
    return text


def report(name: str, samples: tuple[list[int], list[int]], reference=None, note: str = "") -> tuple:
    """Prints the wall and CPU figures of one run (ratios against ``reference``'s); returns them."""
    wall, cpu = percentiles(samples[0]), percentiles(samples[1])
    for clock, figures, ref in (
        ("wall", wall, None if reference is None else reference[0]),
        ("cpu", cpu, None if reference is None else reference[1]),
    ):
        extra = ratios(figures, ref) + note if reference is not None or name.startswith("edmps") else ""
        print(f"{name:34s}{clock:>5s}{figures[0]:9.1f}{figures[1]:9.1f}{figures[2]:10.1f}  {extra}")
    return wall, cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=10_000)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    demo = reference_demonstration()
    model = EDMP(axis_system="tangent").fit(demo)
    goal = goal_of(demo)
    tau = args.ticks * DT
    stepper = model.stepper(DT, duration=tau)
    theirs = movement_primitives_dmp(demo, goal, tau)
    print(
        f"step-wise interface, reference demonstration over τ = {tau:g} s, dt = {1e3 * DT:g} ms, {args.ticks} "
        f"ticks per run; load average {' '.join(f'{x:.2f}' for x in os.getloadavg())} on {os.cpu_count()} cores"
    )
    if theirs is None:
        print("movement_primitives not installed: pip install -e '.[bench]' for the side-by-side figures")
    else:
        from movement_primitives.dmp import _cartesian_dmp

        print(
            f"movement_primitives CartesianDMP.step integrators: position {_cartesian_dmp.DEFAULT_DMP_STEP_FUNCTION},"
            f" orientation {_cartesian_dmp.DEFAULT_CARTESIAN_DMP_STEP_FUNCTION}"
        )
    timed_ticks([our_tick(stepper, demo, [goal], 1.0, 50)], 50)  # warm caches (and any first-call cost)
    moving = moving_goals(goal, args.ticks)
    for repeat in range(args.repeats):
        print(f"\nrepetition {repeat + 1}/{args.repeats}{'':16s}clock median [µs]  p99 [µs]  max [µs]")
        names = [f"edmps_drake output + step, κ = {kappa:g}" for kappa in (1.0, 0.5)] + [
            "  the same, κ = 1, goal turning"
        ]
        ticks = [our_tick(stepper, demo, [goal], kappa, args.ticks) for kappa in (1.0, 0.5)] + [
            our_tick(stepper, demo, moving, 1.0, args.ticks)
        ]
        if theirs is not None:
            names, ticks = ["movement_primitives step"] + names, [their_tick(theirs)] + ticks
        samples = timed_ticks(ticks, args.ticks)
        reference = report(names[0], samples[0]) if theirs is not None else None
        for name, run in zip(names[-3:], samples[-3:]):
            report(name, run, reference, "  (no bar)" if "turning" in name else "")
    print(f"\nload average at the end {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
