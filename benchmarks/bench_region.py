"""Region-map benchmark (issue 10, Fig. 5): the 10,000-goal map per model.

Run:  .venv/bin/python benchmarks/bench_region.py [--runs 5] [--mp-goals 20] [--no-shared] [--library-only]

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

The skill library (issue 20, :mod:`edmps_drake.learning.library`): the pick-up library
(:func:`edmps_drake.pickup.library.pickup_library`: the built-in skill and three synthetic
skills toward the other vertices of a goal-axis tetrahedron) and, with the shared data, a
library of the UE-ADL groups (ADL001 right, ADL001 left, ADL002 right). For each: every
single skill's covered fraction and the library's over the same 10,000 goal axes by the
paper's bars (AAE <= 5°, PCCr >= 0.8) in both readings of PCCr (per coordinate; the one
vector coefficient), and the time to choose the skill for 10,000 goals and generalize them
(median of ``--runs``; wall and CPU). Bars: <= 4 skills cover >= 95 %; <= 2 s.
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
    print(
        f"\n{case.name}: {len(axes):,} goal axes, {reference.n_samples} reference samples, "
        f"dt = {1e3 / reference.sample_rate:.2f} ms (the models' own grid)"
    )
    print(
        f"{'model':34s} {'median s':>9s} {'min s':>7s} {'cpu s':>6s} {'generalize':>10s} {'score':>7s} "
        f"{'covered':>8s}  bar  load before -> after"
    )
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
            print(
                f"{label:34s} {median:9.2f} {min(totals):7.2f} {np.median(cpu):6.2f} {generalize:10.2f} {score:7.2f} "
                f"{100 * verdict.mean():7.1f}%  {'met' if median <= BAR_SECONDS else 'MISSED'}"
                f"  {before} -> {load()}"
            )
        else:
            subset = axes[np.linspace(0, len(axes) - 1, mp_goals).astype(int)]
            _, verdict, seconds = region.map_goals(model, reference, frame, subset, theta_g)
            per_goal = seconds / mp_goals
            print(
                f"{label:34s} {per_goal * len(axes):9.0f} (extrapolated: {1e3 * per_goal:.1f} ms a goal x "
                f"{len(axes):,}, measured on {mp_goals} goals; covered {100 * verdict.mean():.0f}% of them)"
                f"  {before} -> {load()}"
            )


LIBRARY_BAR = 0.95


def bench_library(title: str, skills, names, runs: int) -> None:
    from edmps_drake.learning import SkillLibrary

    print(f"\nskill library, {title}: goal sphere of {names[0]}'s frame and goal angle, 10,000 goal axes")
    # The vector reading's library on the sphere only (its coverage is the sphere's); the per-coordinate one keeps
    # the SO(3) grid the choice looks goals up in.
    libraries = {
        c: SkillLibrary(skills, names, criteria=c, **({} if c == "per_coordinate" else {"n_orientations": 0})).fit()
        for c in ("per_coordinate", "vector")
    }
    print(f"{'':28s} {'per-coordinate PCCr':>20s} {'vector PCCr':>12s}")
    for k, name in enumerate(names):
        print(
            f"{'single: ' + name:28s} {100 * libraries['per_coordinate'].coverage().per_skill[k]:19.1f}% "
            f"{100 * libraries['vector'].coverage().per_skill[k]:11.1f}%"
        )
    for n in range(2, len(skills) + 1):
        sub = (
            {
                c: SkillLibrary(
                    skills[:n], names[:n], lib.frame_quaternion_, lib.goal_angle_, c, n_orientations=0
                ).fit()
                for c, lib in libraries.items()
            }
            if n < len(skills)
            else libraries
        )
        fractions = {c: lib.coverage().fraction for c, lib in sub.items()}
        best = max(libraries["per_coordinate"].coverage().per_skill[:n])
        print(
            f"{f'library of the first {n}':28s} {100 * fractions['per_coordinate']:19.1f}% "
            f"{100 * fractions['vector']:11.1f}%   (best single of them {100 * best:.1f} %; bar >= "
            f"{100 * LIBRARY_BAR:g} %: {'met' if fractions['per_coordinate'] >= LIBRARY_BAR else 'missed'})"
        )
    library = libraries["per_coordinate"]
    rng = np.random.default_rng(0)
    axes = rng.normal(size=(region.N_GOALS, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    goal_q = library.goal_orientations(axes)
    goal_p = np.broadcast_to(skills[0].mean.position[-1], axes.shape)
    walls, cpus, chooses = [], [], []
    before = load()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for _ in range(runs):
            started, cpu = time.perf_counter(), time.process_time()
            library.choose(goal_q)
            chosen = time.perf_counter()
            out = library.generalize_batch(goal_p, goal_q)
            walls.append(time.perf_counter() - started)
            chooses.append(chosen - started)
            cpus.append(time.process_time() - cpu)
    counts = ", ".join(f"{names[k]} {len(index):,}" for k, (index, _) in sorted(out.parts.items()))
    median = float(np.median(walls))
    print(
        f"choose + generalize 10,000 random goals: median {median:.2f} s wall (min {min(walls):.2f}, cpu "
        f"{np.median(cpus):.2f} s; choosing alone {1e3 * np.median(chooses):.0f} ms), "
        f"{100 * out.covered.mean():.1f} % predicted covered; goals per skill: {counts}; bar <= "
        f"{BAR_SECONDS:g} s: {'met' if median <= BAR_SECONDS else 'MISSED'}; load {before} -> {load()}"
    )


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5, help="runs per vectorized model (median)")
    parser.add_argument("--mp-goals", type=int, default=20, help="goals for movement_primitives' per-goal time")
    parser.add_argument("--no-shared", action="store_true", help="the built-in case only")
    parser.add_argument("--library-only", action="store_true", help="only the skill library's figures")
    args = parser.parse_args(argv)
    if args.runs < 1 or args.mp_goals < 1:
        print("bench_region: --runs and --mp-goals must be >= 1", file=sys.stderr)
        return 2
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        cases = [] if args.library_only else load_cases(print, include_shared=not args.no_shared)
    print(f"cores: {os.cpu_count()}, load average (1/5/15 min): {load()}; bar: <= {BAR_SECONDS:g} s per model")
    if not args.library_only:
        for case in cases:
            bench_case(case, args.runs, args.mp_goals)
    from edmps_drake.pickup.library import pickup_library, ue_adl_skills

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        pickup = pickup_library(progress=lambda m: None)
    bench_library("the pick-up (built-in + 3 synthetic hemisphere skills)", pickup.skills_, pickup.names_, args.runs)
    if not args.no_shared:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                skills, names = ue_adl_skills()
        except FileNotFoundError as error:
            print(f"UE-ADL library skipped: {error}")
        else:
            bench_library("UE-ADL (ADL001 right, ADL001 left, ADL002 right)", skills, names, args.runs)
    return 0


if __name__ == "__main__":
    sys.exit(main())
