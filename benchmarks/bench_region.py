"""Region-map benchmark (issue 10, Fig. 5): the 10,000-goal map per model.

Run:  .venv/bin/python benchmarks/bench_region.py [--runs 5] [--mp-goals 20] [--no-shared]

For each case (built-in; UE-ADL ADL001 right when the shared data are present)
and each vectorized model: the map of :func:`edmps_drake.experiments.region.map_goals`
on the Fibonacci grid of 10,000 goal axes (one generalize_batch call on the
model's own time grid + evaluate_batch + verdict; fit excluded), median of
``--runs`` runs (wall; the process's CPU time beside it, which a busy machine
inflates less), with its wall split (generalize / score) and the load average
before and after. The bar is ≤ 2 s per model. movement_primitives' CartesianDMP
loops per goal: it maps ``--mp-goals`` goals spread over the same grid in this
process, and its per-goal time is extrapolated to 10,000 goals.
Timings on a shared machine are only as good as its load: the load average is printed beside them.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
import warnings

import numpy as np

from edmps_drake.experiments import region
from edmps_drake.experiments.cases import load_cases
from edmps_drake.experiments.models import MODEL_LABELS, VECTORIZED

BAR_SECONDS = 2.0


def load() -> str:
    return "/".join(f"{x:.2f}" for x in os.getloadavg())


def bench_case(case, runs: int, mp_goals: int) -> None:
    reference, frame = case.reference, case.frame_quaternion
    theta_g, _, _ = region.demonstrated_axes(reference, frame)
    axes = region.fibonacci_sphere(region.N_GOALS)
    print(f"\n{case.name}: {len(axes):,} goal axes, {reference.n_samples} reference samples, "
          f"dt = {1e3 / reference.sample_rate:.2f} ms (the models' own grid)")
    print(f"{'model':34s} {'median s':>9s} {'min s':>7s} {'cpu s':>6s} {'generalize':>10s} {'score':>7s} "
          f"{'covered':>8s}  bar  load before -> after")
    for label in MODEL_LABELS:
        model = case.fit_model(label)
        # EDMP as published is mapped from its own reference (the paper's GMR mean), as the experiments do.
        reference = case.reference_for(label)
        theta_g, _, _ = region.demonstrated_axes(reference, frame)
        before = load()
        if label in VECTORIZED:
            totals, splits, cpu = [], [], []
            for _ in range(runs):
                timing = {}
                started = time.process_time()
                _, verdict, seconds = region.map_goals(model, reference, frame, axes, theta_g, timing)
                cpu.append(time.process_time() - started)
                totals.append(seconds)
                splits.append((timing["generalize"], timing["score"]))
            median = float(np.median(totals))
            generalize, score = np.median(splits, axis=0)
            print(f"{label:34s} {median:9.2f} {min(totals):7.2f} {np.median(cpu):6.2f} {generalize:10.2f} {score:7.2f} "
                  f"{100 * verdict.mean():7.1f}%  {'met' if median <= BAR_SECONDS else 'MISSED'}"
                  f"  {before} -> {load()}")
        else:
            subset = axes[np.linspace(0, len(axes) - 1, mp_goals).astype(int)]
            _, verdict, seconds = region.map_goals(model, reference, frame, subset, theta_g)
            per_goal = seconds / mp_goals
            print(f"{label:34s} {per_goal * len(axes):9.0f} (extrapolated: {1e3 * per_goal:.1f} ms a goal x "
                  f"{len(axes):,}, measured on {mp_goals} goals; covered {100 * verdict.mean():.0f}% of them)"
                  f"  {before} -> {load()}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5, help="runs per vectorized model (median)")
    parser.add_argument("--mp-goals", type=int, default=20, help="goals for movement_primitives' per-goal time")
    parser.add_argument("--no-shared", action="store_true", help="the built-in case only")
    args = parser.parse_args(argv)
    if args.runs < 1 or args.mp_goals < 1:
        print("bench_region: --runs and --mp-goals must be >= 1", file=sys.stderr)
        return 2
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        cases = load_cases(print, include_shared=not args.no_shared)
    print(f"cores: {os.cpu_count()}, load average (1/5/15 min): {load()}; bar: <= {BAR_SECONDS:g} s per model")
    for case in cases:
        bench_case(case, args.runs, args.mp_goals)
    return 0


if __name__ == "__main__":
    sys.exit(main())
