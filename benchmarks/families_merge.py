"""Leave-one-out over demonstrations of one task from starts up to 1 m apart (issue 14, item 2).

Run:  PYTHONPATH=. .venv/bin/python benchmarks/families_merge.py [--quick]
(also printed by ``bench_generalization.py``).

The family: ``pick_task.task_demos(seed, n, start_spread=1.0)``, 4-5 seeded
kinesthetic-like demonstrations of one pick (one goal; starts up to 1 m
apart, turned 12-127° from the grasp orientation about random axes; the
operator's arc, timing and orientation profile drawn per demo). Each fold
holds one demonstration out and generalizes to its start pose, goal pose and
duration; the held-out demonstration is the truth (it is what the operator
did from there).

Methods, side by side (figures per fold, then the median over the folds):

- ``skill``: ``learn_from_demonstrations`` on the other demos (defaults).
- ``mp``: movement_primitives' ``CartesianDMP`` (25 weights, as published;
  ``edmps_drake.baselines.MovementPrimitivesCartesianDMP``) fitted on ONE of
  the other demos: each of them in turn, the fold's figure the median over
  which one.
- ``edmp1``: the EDMP with its defaults fitted on one of the other demos, as
  mp: the same input as mp, so ``edmp1`` vs ``mp`` is the formulation's
  share of the gap (generalization to a far start), ``skill`` vs ``edmp1``
  what the merge adds.

Where the skill's error comes from, with the generator's own "twins"
(demonstrations of the same task from a given start, fresh operator draws):

- ``floor``: the skill learned from ``N_TWINS`` twins of the held-out demo
  (its start), generalized to that start: no start to move, so what is left
  is the operator's variation (arc, timing), which no model of the other
  demos can predict, plus the fit.
- ``merge0``: the skill learned from ``N_TWINS`` twins from the training
  demos' mean start (a perfect merge: demonstrations that share their start),
  generalized to the held-out start. ``merge0 - floor`` is what moving the
  start costs the EDMP (generalization); ``skill - merge0`` what merging
  demonstrations from different starts costs (the merge).

Figures: position RMS (mm) and orientation RMS (°) from the held-out demo at
its own sample times (the rollout lasts its duration, so equal normalized
time), over the whole movement and split at u = 0.5 (first half: where the
starts differ; second half: the shared approach); the skill's error at τ
against the held-out goal.

Bars (issue 14): the skill learns in every fold, is on the goal at τ
(0.1 mm, 0.05°), and its median position and orientation RMS are no worse
than mp's.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

ROOT = Path(__file__).resolve().parents[1]
for _path in (ROOT, ROOT / "benchmarks"):
    if str(_path) not in sys.path:
        sys.path.insert(0, str(_path))

from edmps_drake.dmp import EDMP  # noqa: E402
from edmps_drake.learning import learn_from_demonstrations  # noqa: E402
from edmps_drake.math import quaternion as quat  # noqa: E402
from edmps_drake.trajectory import PoseTrajectory  # noqa: E402

from pick_task import PickTask, pick_demo, task_demos  # noqa: E402

START_SPREAD = 1.0
#: (seed, number of demonstrations) of the task sets.
SETS = ((0, 5), (1, 5), (2, 5), (3, 4), (4, 4), (5, 4))
QUICK_SETS = ((1, 5),)  # the set whose folds main refused 3 of 5
N_WEIGHTS = 25
TAU_BARS = (0.1, 0.05)  # mm, °
METHODS = ("skill", "edmp1", "mp", "floor", "merge0")
N_TWINS = 4


@dataclass
class Fold:
    """One held-out demonstration: figures per method (``rms``: whole, first half, second half)."""

    name: str
    start_distance: float  # m, held-out start from the training starts' mean
    start_angle: float = np.nan  # °, the same for the start orientation
    rms: dict = field(default_factory=dict)  # method -> ((mm, °) whole, (mm, °) u<0.5, (mm, °) u>=0.5)
    tau: tuple = (np.nan, np.nan)  # skill at τ: (mm, °)
    warnings: Counter = field(default_factory=Counter)
    error: str = ""


def _at(trajectory: PoseTrajectory, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position ``(K, 3)`` and quaternion ``(K, 4)`` at times ``t`` (clipped), linear / slerp."""
    t = np.clip(t, trajectory.t[0], trajectory.t[-1])
    p = np.column_stack([np.interp(t, trajectory.t, trajectory.position[:, j]) for j in range(3)])
    q = Slerp(trajectory.t, Rotation.from_quat(trajectory.quaternion, scalar_first=True))(t)
    return p, q.as_quat(scalar_first=True)


def rms_from(truth: PoseTrajectory, rollout: PoseTrajectory) -> tuple[tuple[float, float], ...]:
    """(mm, °) RMS of ``rollout`` from ``truth`` at truth's sample times: whole, u < 0.5, u >= 0.5."""
    t = truth.t - truth.t[0]
    p, q = _at(rollout, rollout.t[0] + t)
    mm = np.linalg.norm(p - truth.position, axis=1) * 1e3
    deg = np.degrees(quat.angular_distance(q, truth.quaternion))
    first = t / truth.duration < 0.5

    def rms(x, keep):
        return float(np.sqrt(np.mean(x[keep] ** 2)))

    return tuple((rms(mm, keep), rms(deg, keep)) for keep in (np.ones_like(first), first, ~first))


def _mp():
    from edmps_drake.baselines.movement_primitives import MovementPrimitivesCartesianDMP

    return MovementPrimitivesCartesianDMP(n_basis=N_WEIGHTS)


def _twins(seed: int, position: np.ndarray, quaternion: np.ndarray) -> list[PoseTrajectory]:
    """``N_TWINS`` demonstrations of the task from one start pose (fresh operator draws, seeded)."""
    rng = np.random.default_rng(seed)
    rotation = Rotation.from_quat(quaternion, scalar_first=True)
    return [pick_demo(rng, position, rotation, PickTask()) for _ in range(N_TWINS)]


def _mean_start(train: list[PoseTrajectory]) -> tuple[np.ndarray, np.ndarray]:
    from edmps_drake.learning.demonstrations import chordal_mean

    return (np.mean([d.position[0] for d in train], axis=0), chordal_mean(np.array([d.quaternion[0] for d in train])))


def _learned_rms(train: list[PoseTrajectory], held: PoseTrajectory):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        skill = learn_from_demonstrations(train)
        return rms_from(held, skill.generalize(held.goal_pose, held.start_pose, duration=held.duration))


def run_fold(name: str, train: list[PoseTrajectory], held: PoseTrajectory, seed: int = 0) -> Fold:
    """Every method on one fold (module doc); ``seed`` draws the twins."""
    goal, start, tau = held.goal_pose, held.start_pose, held.duration
    mean_p, mean_q = _mean_start(train)
    fold = Fold(
        name,
        float(np.linalg.norm(held.position[0] - mean_p)),
        float(np.degrees(quat.angular_distance(held.quaternion[0], mean_q))),
    )
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            skill = learn_from_demonstrations(train)
            out = skill.generalize(goal, start, duration=tau)
            fold.rms["skill"] = rms_from(held, out)
            k = int(np.argmin(np.abs(out.t - out.t[0] - tau)))
            fold.tau = (
                float(np.linalg.norm(out.position[k] - goal[0]) * 1e3),
                float(np.degrees(quat.angular_distance(out.quaternion[k], goal[1]))),
            )
        except Exception as error:  # a benchmark records failures instead of stopping
            fold.error = f"{type(error).__name__}: {error}"
        fold.warnings.update(w.category.__name__ for w in caught)
    for label, model in (("edmp1", lambda: EDMP(n_basis=N_WEIGHTS)), ("mp", _mp)):
        one = []
        for demo in train:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                try:
                    one.append(rms_from(held, model().fit(demo).generalize(goal, start, duration=tau)))
                except Exception:  # one demo the baseline cannot fit does not end the fold
                    continue
        if one:
            fold.rms[label] = tuple(tuple(np.median(np.array(one)[:, part], axis=0)) for part in range(3))
    for label, start in (("floor", held.start_pose), ("merge0", _mean_start(train))):
        try:
            fold.rms[label] = _learned_rms(_twins(seed + 1000 * (label == "merge0"), *start), held)
        except Exception:  # an oracle that fails leaves its cell empty
            pass
    return fold


def run(quick: bool = False) -> list[Fold]:
    """Every fold of every task set."""
    folds = []
    for seed, n in QUICK_SETS if quick else SETS:
        demos = task_demos(seed, n, START_SPREAD)
        for k, held in enumerate(demos):
            train = [d for j, d in enumerate(demos) if j != k]
            folds.append(run_fold(f"seed{seed}/n{n}/#{k}", train, held, seed=100 * seed + k))
    return folds


def medians(folds: list[Fold], method: str, part: int = 0) -> tuple[float, float]:
    """Median (mm, °) over the folds where ``method`` was measured."""
    values = np.array([f.rms[method][part] for f in folds if method in f.rms])
    return tuple(np.median(values, axis=0)) if values.size else (np.nan, np.nan)


def bars(folds: list[Fold]) -> list[tuple[str, bool, str]]:
    """(bar, passed, figures) of the issue's leave-one-out bars."""
    learned = sum(not f.error for f in folds)
    tau = np.array([f.tau for f in folds if not f.error]).reshape(-1, 2)
    worst = tau.max(axis=0) if tau.size else np.array([np.nan, np.nan])
    skill, mp = medians(folds, "skill"), medians(folds, "mp")
    return [
        ("learns in every fold", learned == len(folds), f"{learned} of {len(folds)}"),
        (
            f"at τ <= {TAU_BARS[0]} mm, {TAU_BARS[1]}°",
            bool(np.all(worst <= TAU_BARS)),
            f"worst {worst[0]:.3g} mm, {worst[1]:.3g}°",
        ),
        ("median position RMS <= mp's", bool(skill[0] <= mp[0]), f"{skill[0]:.1f} vs {mp[0]:.1f} mm"),
        ("median orientation RMS <= mp's", bool(skill[1] <= mp[1]), f"{skill[1]:.2f} vs {mp[1]:.2f}°"),
    ]


def format_report(folds: list[Fold]) -> str:
    """The per-fold table, the medians (whole and per half), the warnings and the bars."""
    lines = [
        f"leave-one-out, one pick task from starts up to {START_SPREAD:g} m apart (benchmarks/pick_task.py): "
        "skill = learn_from_demonstrations on the others; edmp1 / mp = EDMP / movement_primitives "
        "CartesianDMP (25 weights) on one of the others (median over which one); floor / merge0 = the "
        f"skill from {N_TWINS} twins from the held-out / the others' mean start (module doc)",
        f"{'fold':14s} {'start Δ m, °':>12s} | "
        + " | ".join(f"{m:>6s} mm {'°':>6s}" for m in METHODS)
        + f" | {'skill at τ mm, °':>17s} | warnings",
    ]
    for f in folds:
        if f.error:
            lines.append(f"{f.name:14s} {f.start_distance:5.2f} {f.start_angle:6.1f} | skill error: {f.error[:160]}")
            continue
        cells = " | ".join(
            f"{f.rms[m][0][0]:9.1f} {f.rms[m][0][1]:6.2f}" if m in f.rms else f"{'n/a':>16s}" for m in METHODS
        )
        warned = ", ".join(f"{k}×{n}" for k, n in sorted(f.warnings.items())) or "-"
        lines.append(
            f"{f.name:14s} {f.start_distance:5.2f} {f.start_angle:6.1f} | {cells} | "
            f"{f.tau[0]:8.4f} {f.tau[1]:8.4f} | {warned}"
        )
    for part, label in ((0, "whole movement"), (1, "first half (u < 0.5)"), (2, "second half (u >= 0.5)")):
        cells = ", ".join(f"{m} {medians(folds, m, part)[0]:.1f} mm {medians(folds, m, part)[1]:.2f}°" for m in METHODS)
        lines.append(f"median over {len(folds)} folds, {label}: {cells}")
    lines += [f"  {'PASS' if ok else 'FAIL'} {bar}: {text}" for bar, ok, text in bars(folds)]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help=f"{len(QUICK_SETS)} task sets instead of {len(SETS)}")
    parser.add_argument("--check", action="store_true", help="exit 1 if a bar fails")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    folds = run(args.quick)
    print(format_report(folds))
    print(f"({time.perf_counter() - t0:.0f} s wall, measured under load)")
    return 1 if args.check and not all(ok for _, ok, _ in bars(folds)) else 0


if __name__ == "__main__":
    raise SystemExit(main())
