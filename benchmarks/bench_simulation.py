"""Benchmark of the continuous pick-up: real-time factor with Meshcat recording, tracking, success, perturbations.

Runs the whole scenario as ``edmps-drake pickup`` does — built-in
demonstrations, four bottles picked up in one continuous simulation — and
prints simulated seconds per wall second (``time.perf_counter`` around the
simulator's ``AdvanceTo``), the reach tracking, the lift heights and the
largest hand step between 100 Hz samples:

- seed 0 with Meshcat recording (the real-time-factor bar: >= 2) and without;
- seeds 1..K without Meshcat (other demonstrations and bottle placements);
- ``--push 30@T`` in the first reach, with variable and with constant
  stiffness: deviation from the commanded path, recovery, phase delay, the
  controller's restoring force, tracking near the grasp;
- ``--move-target 0.05@T`` in the second reach;
- the stage bars (one bottle, yellow_2 of the seed): a 30 N push 0.2 s into its lift (the lift's extra
  time: its phase stopped), the bottle moved 5 cm at 90 % of its reach (the hand's distance from the moved
  pre-grasp pose when the approach starts), a 300 N push 0.3 s into the hold of a two-bottle run (dropped
  by name, the next bottle lifted);
- ``--model-error F``: every run with the controller's model off by F (the reach tracking against 10 mm),
  and seed 0 again without the disturbance observer beside it (``--no-disturbance-observer``: all without);
- the plant's own speed (issue 17): the seed's run without Meshcat replayed on the same plant (contact
  model, time step, bottles) by Drake's C++ ``InverseDynamicsController`` along the recorded joint
  trajectory and the gripper's law as C++ primitives (``edmps_drake.pickup.replay``), no Python inside;
  **overhead = pick-up wall time / replay wall time** (and the same for process CPU time), the two
  simulations advanced in turn 0.5 s at a time in the same process (so that both meet the same load),
  ``--overhead-rounds`` times.

Bars (issues 9, 16): 28 of 28 bottles lifted over seeds 0-6; no hand step above
5 mm; reach tracking RMS <= 3 mm and <= 1° on every target (<= 10 mm with ``--model-error 0.1``);
RTF >= 2 with Meshcat; overhead <= 1.5 (issue 17). The machine is shared: the load average is printed with
the figures.

Run: ``.venv/bin/python benchmarks/bench_simulation.py [--seed N] [--other-seeds K] [--no-perturbations]
[--model-error F] [--overhead-rounds R] [--overhead-only]``
"""

from __future__ import annotations

import argparse
import os
import time
from dataclasses import replace

import numpy as np
from pydrake.systems.analysis import Simulator
from threadpoolctl import threadpool_limits

from edmps_drake.pickup import (
    PickupOptions,
    learn_pickup_skill,
    plan_targets,
    robot_start_pose,
    run_pickup_scenario,
    run_pickups,
)
from edmps_drake.pickup.diagram import build_pickup_diagram
from edmps_drake.pickup.monitor import ArmStateMonitor
from edmps_drake.pickup.replay import build_replay_diagram, run_replay
from edmps_drake.pickup.run import planned_reach_windows
from edmps_drake.pickup.sequencer import STAGES

#: The stage bars' bottle (yellow_2) and the one after it in the drop run (yellow_3).
STAGE_BOTTLE, NEXT_BOTTLE = 2, 3


def _load() -> str:
    return "load average " + " ".join(f"{x:.2f}" for x in os.getloadavg())


def _summary(report) -> str:
    targets = report.targets
    return (
        f"{sum(t.success for t in targets)} of {len(targets)} lifted (heights "
        + ", ".join(f"{100 * t.lift_height_m:.1f}" for t in targets)
        + " cm), real-time factor "
        f"{report.realtime_factor:.2f} (per CPU second {report.run['realtime_factor_cpu']:.2f}), worst reach tracking RMS "
        f"{1e3 * max(t.tracking_rms_position_m for t in targets):.2f} mm / "
        f"{np.degrees(max(t.tracking_rms_orientation_rad for t in targets)):.2f} deg, largest hand step "
        f"{1e3 * report.run['max_hand_step_m']:.2f} mm"
        + (f", ERROR {report.run['error']}" if report.run["error"] else "")
    )


def run(seed: int, with_meshcat: bool, options: PickupOptions = PickupOptions()):
    start = time.perf_counter()
    report = run_pickup_scenario(
        "synthetic", seed=seed, with_meshcat=with_meshcat, options=options, progress=lambda m: None
    )
    total = time.perf_counter() - start
    label = "with Meshcat recording" if with_meshcat else "without Meshcat"
    print(
        f"\nseed {seed}, {label}: {report.sim_time_s:.1f} s simulated in {report.wall_time_s:.1f} s of "
        f"simulation ({total:.1f} s including learning and set-up; {_load()})"
    )
    print(f"  {_summary(report)}")
    print(f"  {'target':10s}{'lifted':>7s}{'cm':>6s}{'RMS mm':>8s}{'RMS deg':>9s}{'max mm':>8s}{'delay s':>9s}")
    for t in report.targets:
        print(
            f"  {t.name:10s}{'yes' if t.success else 'NO':>7s}{100 * t.lift_height_m:6.1f}"
            f"{1e3 * t.tracking_rms_position_m:8.2f}{np.degrees(t.tracking_rms_orientation_rad):9.2f}"
            f"{1e3 * t.tracking_max_position_m:8.2f}{t.phase_delay_s:9.3f}"
        )
    return report


def perturbations(seed: int) -> None:
    print(f"\nperturbations, seed {seed}, without Meshcat")
    for stiffness in ("variable", "constant"):
        report = run_pickup_scenario(
            "synthetic",
            seed=seed,
            with_meshcat=False,
            progress=lambda m: None,
            options=PickupOptions(push=(30.0, 0.8), stiffness=stiffness),
        )
        push, first = report.perturbations["push"], report.targets[0]
        print(
            f"  push 30 N @ 0.8 s, {stiffness} stiffness: deviation {1e3 * push['max_deviation_m']:.1f} mm, "
            f"restoring force {push['max_restoring_force_N']:.1f} N, recovered within 3 mm "
            f"{push['recovery_time_s']:.2f} s after the push, phase delay {first.phase_delay_s:.3f} s; "
            f"tracking near the grasp (unpushed targets) "
            f"{1e3 * max(t.tracking_rms_position_near_grasp_m for t in report.targets[1:]):.2f} mm / "
            f"{np.degrees(max(t.tracking_rms_orientation_near_grasp_rad for t in report.targets[1:])):.2f} deg; "
            f"{_summary(report)}"
        )
    start = robot_start_pose()
    skill = learn_pickup_skill("synthetic", seed=seed, start_pose=start, progress=lambda m: None)
    at = planned_reach_windows(skill, plan_targets(skill.generalize().goal_pose, seed=seed))[1][0] + 1.0
    report = run_pickup_scenario(
        "synthetic",
        seed=seed,
        with_meshcat=False,
        progress=lambda m: None,
        options=PickupOptions(move_target=(0.05, at)),
    )
    moved = report.perturbations["move_target"]
    print(
        f"  move-target 0.05 m @ {at:.1f} s ({moved.get('target')}, {moved.get('stage')}): moved bottle "
        f"{'lifted' if moved.get('lifted') else 'NOT lifted'}, deviation {1e3 * moved['max_deviation_m']:.1f} mm; "
        f"{_summary(report)}"
    )


def _spans(log, target: int, stage: str) -> list[tuple[int, int]]:
    """(first, last) sample of each stretch of ``stage`` of ``target`` in a run's telemetry."""
    mine = (log.target_index == target) & (log.stage == STAGES.index(stage))
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mine.astype(int), [0]])))
    return [(int(a), int(b) - 1) for a, b in zip(edges[::2], edges[1::2])]


def _stage_time(log, target: int, stage: str) -> tuple[float, float]:
    """(start, duration) s of ``target``'s first ``stage``."""
    first, last = _spans(log, target, stage)[0]
    return float(log.t[first]), float(log.t[last] - log.t[first])


def stage_bars(seed: int, options: PickupOptions) -> None:
    """The issue-16 bars on one bottle: a push in the lift, a late move, a push in the hold."""
    skill = learn_pickup_skill("synthetic", seed=seed, start_pose=robot_start_pose(), progress=lambda m: None)
    targets = plan_targets(skill.generalize().goal_pose, seed=seed)

    def pick(order=(STAGE_BOTTLE,), **extra):
        return run_pickups(
            skill,
            targets,
            options=PickupOptions(
                model_error=options.model_error, disturbance_observer=options.disturbance_observer, **extra
            ),
            progress=lambda m: None,
            only=list(order),
        )

    print(f"\nstage bars, seed {seed}, {targets[STAGE_BOTTLE].name} alone")
    base = pick()
    lift_start, lift = _stage_time(base.telemetry, STAGE_BOTTLE, "lift")
    pushed = pick(push=(30.0, round(lift_start + 0.2, 2)))
    print(
        f"  30 N push 0.2 s into the lift: lift {_stage_time(pushed.telemetry, STAGE_BOTTLE, 'lift')[1]:.2f} s "
        f"against {lift:.2f} s unpushed (bar: >= 0.2 s longer), "
        f"{'lifted' if pushed.targets[0].success else 'NOT lifted'}"
    )
    _, tau = planned_reach_windows(skill, targets, [STAGE_BOTTLE])[0]
    late = pick(move_target=(0.05, round(0.9 * tau, 2)))
    log = late.telemetry
    first = _spans(log, STAGE_BOTTLE, "approach")[0][0]
    live = np.asarray(late.targets[0].live_goal_position) if late.targets[0].live_goal_position else np.nan
    print(
        f"  bottle moved 5 cm at 90 % of its reach ({0.9 * tau:.2f} s): hand "
        f"{1e3 * np.linalg.norm(log.hand_position[first] - live):.2f} mm from the moved pre-grasp pose when "
        f"the approach starts (bar 3 mm), {'lifted' if late.targets[0].success else 'NOT lifted'}"
    )
    hold_start, _ = _stage_time(base.telemetry, STAGE_BOTTLE, "hold")
    drop = pick(order=(STAGE_BOTTLE, NEXT_BOTTLE), push=(300.0, round(hold_start + 0.3, 2)))
    first_bottle, second = drop.targets
    print(
        f"  300 N push 0.3 s into the hold: {first_bottle.name} "
        + (
            f"dropped in {first_bottle.dropped['stage']} at {first_bottle.dropped['time_s']:.2f} s"
            if first_bottle.dropped
            else "NOT reported dropped"
        )
        + f", {second.name} {'lifted' if second.success else 'NOT lifted'}, run error {drop.run['error']}, "
        f"non-finite samples dropped {drop.run['non_finite_samples_dropped']}"
    )


def _interleaved(pd, replay, chunk: float) -> np.ndarray:
    """(k, 4): wall and CPU seconds of the pick-up's and of the replay's ``AdvanceTo`` over each ``chunk`` s
    of simulated time, the two advanced in turn, so that both meet the same load at every moment."""
    pickup = Simulator(pd.diagram)
    pickup.set_monitor(ArmStateMonitor(pd.plant, pd.panda.arm))
    plain = Simulator(replay.diagram)
    pickup.Initialize()
    plain.Initialize()
    rows, t = [], 0.0
    with threadpool_limits(limits=1, user_api="blas"):
        while t < replay.end_time - 1e-9:
            t = min(t + chunk, replay.end_time)
            row = []
            for simulator in (pickup, plain):
                start, start_cpu = time.perf_counter(), time.process_time()
                simulator.AdvanceTo(t)
                row += [time.perf_counter() - start, time.process_time() - start_cpu]
            rows.append([row[0], row[1], row[2], row[3]])
    return np.array(rows)


def overhead(seed: int, options: PickupOptions, rounds: int) -> None:
    """The pick-up against its replay by C++ systems only (see the module docs), ``rounds`` times."""
    skill = learn_pickup_skill("synthetic", seed=seed, start_pose=robot_start_pose(), progress=lambda m: None)
    targets = plan_targets(skill.generalize().goal_pose, seed=seed)
    model_error = options.model_error_spec()
    # The recording: one pick-up as `pickup` runs it; its arm trajectory and gripper command are replayed.
    outcome = run_pickups(skill, targets, options=options, progress=lambda m: None)
    print(
        f"\noverhead, seed {seed}: the pick-up (no Meshcat) and its replay on the same plant by Drake's C++ "
        f"InverseDynamicsController along the recorded joint trajectory, advanced in turn 0.5 s at a time"
    )
    totals = []
    for k in range(rounds):
        replay = build_replay_diagram(
            targets,
            outcome.telemetry,
            time_step=options.time_step,
            joint_friction=None if model_error is None else model_error.friction,
        )
        pd = build_pickup_diagram(
            skill,
            targets,
            reach_duration=options.reach_duration,
            speed_limit=options.speed_limit,
            time_step=options.time_step,
            stiffness=options.stiffness,
            error_gain=options.error_gain,
            model_error=model_error,
            disturbance_observer=options.disturbance_observer,
        )
        chunks = _interleaved(pd, replay, 0.5)
        total = chunks.sum(axis=0)
        totals.append(total)
        ratio = chunks[:, 1] / chunks[:, 3]
        print(
            f"  round {k + 1}: {replay.end_time:.1f} s simulated; pick-up {total[0]:.1f} s wall, {total[1]:.1f} s "
            f"CPU; replay {total[2]:.1f} s wall, {total[3]:.1f} s CPU ({_load()})"
        )
        print(
            f"  round {k + 1}: overhead = pick-up / replay wall time {total[0] / total[2]:.2f}, CPU time "
            f"{total[1] / total[3]:.2f} (per 0.5 s chunk, CPU: median {np.median(ratio):.2f}, "
            f"quartiles {np.percentile(ratio, 25):.2f}-{np.percentile(ratio, 75):.2f})"
        )
    result = run_replay(
        build_replay_diagram(
            targets,
            outcome.telemetry,
            time_step=options.time_step,
            joint_friction=None if model_error is None else model_error.friction,
        ),
        outcome.telemetry,
    )
    total = np.sum(totals, axis=0)
    print(
        f"overhead ({rounds} round(s)): wall {total[0] / total[2]:.2f}, CPU {total[1] / total[3]:.2f} (bar: <= 1.5); "
        f"replay tracking of the recorded arm: joint error max {np.abs(result.q - result.q_recorded).max():.4f} "
        f"rad, at the end {result.final_error_rad:.1e} rad"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--other-seeds", type=int, default=6, metavar="K", help="also run seeds 1..K without Meshcat (0: none)"
    )
    parser.add_argument("--no-perturbations", action="store_true")
    parser.add_argument(
        "--model-error",
        type=float,
        default=0.0,
        metavar="F",
        help="the controller's model off by F (link masses and inertias), friction in the arm",
    )
    parser.add_argument(
        "--no-disturbance-observer",
        action="store_true",
        help="the controller without the disturbance observer's compensation",
    )
    parser.add_argument(
        "--overhead-rounds",
        type=int,
        default=1,
        metavar="R",
        help="interleaved pick-up and C++ replay rounds for the overhead (0: none)",
    )
    parser.add_argument("--overhead-only", action="store_true", help="only the overhead")
    args = parser.parse_args()
    options = PickupOptions(model_error=args.model_error, disturbance_observer=not args.no_disturbance_observer)
    print(
        f"bench_simulation: continuous pick-up of 4 bottles, seed {args.seed}, plant step 2 ms, model error "
        f"{args.model_error:g}, disturbance observer {'on' if options.disturbance_observer else 'off'} ({_load()})"
    )
    if args.overhead_rounds > 0:
        overhead(args.seed, options, args.overhead_rounds)
    if args.overhead_only:
        return
    reports = [run(args.seed, with_meshcat=True, options=options)]
    run(args.seed, with_meshcat=False, options=options)
    for seed in range(1, args.other_seeds + 1):
        reports.append(run(seed, with_meshcat=False, options=options))
    targets = [t for r in reports for t in r.targets]
    print(
        f"\nall seeds: {sum(t.success for t in targets)} of {len(targets)} lifted; lift "
        f"{100 * min(t.lift_height_m for t in targets):.1f}-{100 * max(t.lift_height_m for t in targets):.1f} cm; "
        f"worst reach tracking RMS {1e3 * max(t.tracking_rms_position_m for t in targets):.2f} mm / "
        f"{np.degrees(max(t.tracking_rms_orientation_rad for t in targets)):.2f} deg (bars 3 mm / 1 deg); "
        f"largest hand step {1e3 * max(r.run['max_hand_step_m'] for r in reports):.2f} mm (bar 5 mm)"
    )
    if args.model_error:
        rms = np.array([t.tracking_rms_position_m for t in targets])
        print(
            f"model error {args.model_error:g}: {sum(t.lifted for t in targets)} of {len(targets)} in hand "
            f"and lifted whatever the tracking; reach tracking RMS median {1e3 * np.median(rms):.2f}, max "
            f"{1e3 * rms.max():.2f} mm; {int(np.sum(rms <= 0.010))} of {len(rms)} reaches within 10 mm"
        )
        if options.disturbance_observer:
            print("the peer: seed 0 without the disturbance observer")
            peer = run(args.seed, with_meshcat=False, options=replace(options, disturbance_observer=False))
            print(
                f"  seed {args.seed} reach tracking RMS with / without the observer (mm): "
                + ", ".join(
                    f"{t.name} {1e3 * t.tracking_rms_position_m:.2f} / {1e3 * p.tracking_rms_position_m:.2f}"
                    for t, p in zip(reports[0].targets, peer.targets)
                )
            )
    if not args.no_perturbations:
        perturbations(args.seed)
        stage_bars(args.seed, options)


if __name__ == "__main__":
    main()
