"""Timing of the learning stage: GMM-GMR fit and query.

Run:  .venv/bin/python benchmarks/bench_learning.py [--repeat N] [--check]

Workload (the package's typical use): 5 demonstrations x 1000 samples of a
smooth 6-D pose curve (position m + rotation vector rad) over the phase s,
2 mm / 2 mrad noise, i.e. 5000 x 7 joint samples, n_components=5.

Bars:  fit <= 150 ms;  query of 1000 phases with full covariances <= 5 ms;
whole ``learn_from_demonstrations`` on 5 pose demonstrations of about 1000
samples, components by BIC, <= 500 ms. Then the quality of the learning
stage (issue 7; ``--no-quality`` skips it): five identical demonstrations
(position std), five noisy copies of one reach (mean RMS from the truth,
variance over the noise's), the mean's start and end speed over the
demonstrations', the translational stiffness over the first and last tenth
of the reach; on real data when ``../shared/data`` is present, the reach
segments of every shared trial and UE-ADL leave-one-trial-out (learn from 4
trials, generalize to the held-out trial's start, goal and duration; PCCc
x, y, z, θ in the world frame), without and with DTW alignment.
Figures are the median and the best of ``--repeat`` runs (time.perf_counter).
If the optional ``gmr`` PyPI package is importable it is timed side by side.
``--check`` makes the exit status 1 when a bar is missed.

To extend: append ``Case(name, function, bar_seconds)`` entries to the list
returned by ``cases()``.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

try:
    from edmps_drake.learning import GaussianMixtureRegression, stiffness_schedule_from_gmr
except ImportError:  # running from a checkout without installing the package
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from edmps_drake.learning import GaussianMixtureRegression, stiffness_schedule_from_gmr

N_DEMOS, N_SAMPLES, N_COMPONENTS, NOISE_STD = 5, 1000, 5, 0.002


@dataclass
class Case:
    name: str
    function: Callable[[], object]
    bar_seconds: float | None = None


def make_demonstrations(seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Return (phase (1000,), truth (1000, 6), X_in (5000, 1), X_out (5000, 6))."""
    rng = np.random.default_rng(seed)
    s = np.linspace(1.0, 1e-3, N_SAMPLES)
    truth = np.stack(
        [
            0.3 + 0.1 * np.sin(2 * np.pi * s),
            0.1 * np.cos(np.pi * s),
            0.5 + 0.05 * s**2,
            0.2 * np.sin(np.pi * s),
            0.1 * s,
            -0.1 * np.cos(2 * np.pi * s),
        ],
        axis=1,
    )
    demos = [truth + NOISE_STD * rng.standard_normal(truth.shape) for _ in range(N_DEMOS)]
    return s, truth, np.tile(s, N_DEMOS)[:, None], np.vstack(demos)


def time_it(function: Callable[[], object], repeat: int) -> tuple[float, float]:
    """(median, best) wall time in seconds over ``repeat`` calls, after one warm-up call."""
    function()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        function()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), float(np.min(times))


def cases(repeat: int) -> list[Case]:
    s, truth, x_in, x_out = make_demonstrations()
    model = GaussianMixtureRegression(n_components=N_COMPONENTS).fit(x_in, x_out)
    query = s[:, None]
    out = [
        Case(
            "GMR fit (5x1000 samples, 7-D, K=5)",
            lambda: GaussianMixtureRegression(n_components=N_COMPONENTS).fit(x_in, x_out),
            0.150,
        ),
        Case(
            "GMR fit, n_threads=None (library threading)",
            lambda: GaussianMixtureRegression(n_components=N_COMPONENTS, n_threads=None).fit(x_in, x_out),
        ),
        Case("GMR query 1000 phases, mean + full cov", lambda: model.predict(query, return_cov=True), 0.005),
        Case("GMR query 1000 phases, mean only", lambda: model.predict(query)),
        Case("stiffness schedule from GMR (1000 phases)", lambda: stiffness_schedule_from_gmr(model, s)),
    ]
    try:
        from gmr import GMM  # optional third-party comparison (pip install gmr)
    except ImportError:
        print("(optional `gmr` package not installed: no side-by-side comparison)")
    else:
        joint = np.hstack([x_in, x_out])
        ref = GMM(n_components=N_COMPONENTS, random_state=0).from_samples(joint, init_params="kmeans++")
        out += [
            Case(
                "[gmr pkg] fit (kmeans++ init, 100 EM iters)",
                lambda: GMM(n_components=N_COMPONENTS, random_state=0).from_samples(joint, init_params="kmeans++"),
            ),
            Case("[gmr pkg] query 1000 phases, mean only", lambda: ref.predict(np.array([0]), query)),
        ]
    return out


def learning_stage_cases() -> list[Case]:
    from edmps_drake.learning import learn_from_demonstrations
    from edmps_drake.mocap import synthetic_pickup_demonstrations

    # 600 Hz gives about 1000 samples per demonstration (reach plus rest).
    synthetic = synthetic_pickup_demonstrations(n_demos=5, seed=0, frame_rate=600.0)
    poses = synthetic.poses
    samples = int(np.mean([p.n_samples for p in poses]))
    return [
        Case(
            f"learn_from_demonstrations (5 demos x ~{samples} poses, BIC)",
            lambda: learn_from_demonstrations(poses),
            0.500,
        ),
        Case("learn_from_demonstrations, n_components=5", lambda: learn_from_demonstrations(poses, n_components=5)),
    ]


def real_data_report() -> None:
    from edmps_drake.datasets import shared_file
    from edmps_drake.learning import learn_from_demonstrations
    from edmps_drake.metrics import evaluate, format_tables
    from edmps_drake.mocap import hand_cluster, load_vicon_csv
    from edmps_drake.mocap.pipeline import demonstration_from_markers

    try:
        files = [shared_file("vicon_ue_adl", f"ADL001DR{i}.csv") for i in range(1, 6)]
    except FileNotFoundError as error:
        print(f"real data skipped: {error}")
        return
    spec = hand_cluster("R")
    demos = [demonstration_from_markers(load_vicon_csv(f), spec) for f in files]
    t0 = time.perf_counter()
    skill = learn_from_demonstrations(demos[:4])
    elapsed = time.perf_counter() - t0
    held_out = demos[4]
    generalized = skill.generalize(held_out.goal_pose, held_out.start_pose, duration=held_out.duration)
    print(
        f"real data: learned from ADL001DR1-4 (hand cluster, reach segments of "
        f"{', '.join(f'{d.duration:.2f}' for d in demos[:4])} s) in {elapsed * 1e3:.0f} ms; "
        f"generalized to the start and goal of ADL001DR5 ({held_out.duration:.2f} s)"
    )
    print(
        format_tables(
            {
                "ADL001DR5, world frame": evaluate(held_out, generalized),
                "ADL001DR5, skill frame": evaluate(held_out, generalized, frame_quaternion=skill.reference_quaternion),
            }
        )
    )


def quality_report() -> None:
    """Show that the tuned EM settings (tol=1e-3) do not cost accuracy."""
    s, truth, x_in, x_out = make_demonstrations()
    for label, kwargs in (("default tol=1e-3", {}), ("tight tol=1e-6, max_iter=2000", {"tol": 1e-6, "max_iter": 2000})):
        model = GaussianMixtureRegression(n_components=N_COMPONENTS, **kwargs).fit(x_in, x_out)
        mean, cov = model.predict(s, return_cov=True)
        rms = np.sqrt(np.mean((mean - truth) ** 2))
        std = np.sqrt(np.median(np.diagonal(cov, axis1=1, axis2=2)))
        print(
            f"  {label:32s} EM iters {model.n_iter_:4d}  RMS(mean - truth) {rms * 1e3:6.3f} mm  "
            f"median cond. std {std * 1e3:5.2f} mm  (noise {NOISE_STD * 1e3:.1f} mm)"
        )


def _speed(trajectory) -> np.ndarray:
    return np.linalg.norm(np.gradient(trajectory.position, trajectory.t, axis=0), axis=1)


def _tenths(skill) -> tuple[float, float]:
    u = -np.log(skill.stiffness.phase) / skill.edmp.alpha_s
    k = skill.stiffness.translational_stiffness.mean(axis=1)
    return float(k[u <= 0.1].mean()), float(k[u >= 0.9].mean())


def _ends_line(label: str, demos, skill) -> str:
    mean_speed = _speed(skill.mean)
    ratios = [mean_speed[e] / np.median([_speed(d)[e] for d in demos]) for e in (0, -1)]
    first, last = _tenths(skill)
    return (
        f"  {label:34s} start/end speed over the demos' median {ratios[0]:.2f} / {ratios[1]:.2f};  "
        f"translational stiffness first/last tenth {first:.0f} / {last:.0f} N/m"
    )


def quality_of_learning() -> None:
    """The issue 7 figures of the learning stage (module doc)."""
    import warnings

    from edmps_drake.learning import learn_from_demonstrations
    from edmps_drake.mocap import demonstrations_as_poses
    from edmps_drake.mocap import synthetic_pickup_demonstrations
    from edmps_drake.pickup.run import learn_pickup_skill
    from edmps_drake.trajectory import PoseTrajectory

    synthetic = synthetic_pickup_demonstrations(n_demos=5, seed=0)
    start, stop = synthetic.motion[0]
    pose = synthetic.poses[0]
    reach = PoseTrajectory(pose.t[start:stop] - pose.t[start], pose.position[start:stop], pose.quaternion[start:stop])
    skill = learn_from_demonstrations([reach] * 5)
    std = np.sqrt(np.diagonal(skill.covariance[:, :3, :3], axis1=1, axis2=2))
    print(f"  five identical demonstrations:     largest position std {std.max() * 1e3:.2f} mm")
    for seed in range(3):
        rng = np.random.default_rng(seed)
        noisy = [
            PoseTrajectory(reach.t, reach.position + rng.normal(0.0, 0.004, reach.position.shape), reach.quaternion)
            for _ in range(5)
        ]
        skill = learn_from_demonstrations(noisy)
        u = skill.mean.t / skill.mean.duration
        truth = np.column_stack([np.interp(u, reach.t / reach.duration, reach.position[:, j]) for j in range(3)])
        rms = np.sqrt(np.mean(np.sum((skill.mean.position - truth) ** 2, axis=1)))
        ratio = np.diagonal(skill.covariance[:, :3, :3], axis1=1, axis2=2) / 0.004**2
        print(
            f"  five copies + 4 mm noise (seed {seed}): mean {rms * 1e3:.2f} mm RMS (3-D) from the truth; "
            f"variance / noise variance median {np.median(ratio):.2f}, 5-95 % {np.percentile(ratio, 5):.2f}-"
            f"{np.percentile(ratio, 95):.2f}"
        )
    demos = demonstrations_as_poses(synthetic.markers, synthetic.spec)
    print(_ends_line("built-in demos (markers, seed 0):", demos, learn_from_demonstrations(demos)))
    first, last = _tenths(learn_pickup_skill("synthetic", seed=0, progress=lambda m: None))
    print(f"  {'built-in pick-up skill:':34s} translational stiffness first/last tenth {first:.0f} / {last:.0f} N/m")
    groups = _shared_groups()
    if groups is None:
        return
    for name, trials in groups.items():
        print(_ends_line(f"{name}1-5:", trials, learn_from_demonstrations(trials)))
    print("  leave-one-trial-out, PCCc x, y, z, θ (world frame); * marks a trial with all >= 0.9:")
    from edmps_drake.metrics import evaluate

    for align in (False, True):
        for name, trials in groups.items():
            cells, good = [], 0
            for i, held_out in enumerate(trials):
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    skill = learn_from_demonstrations([d for j, d in enumerate(trials) if j != i], align=align)
                    out = skill.generalize(held_out.goal_pose, held_out.start_pose, duration=held_out.duration)
                pcc = evaluate(held_out, out).pcc_c
                ok = bool(np.nanmin(pcc) >= 0.9)
                good += ok
                cells.append(" ".join(f"{x:.3f}" for x in pcc) + ("*" if ok else " "))
            print(f"    {'DTW ' if align else 'plain'} {name}: {good}/5  " + " | ".join(cells))


def _shared_groups():
    from edmps_drake.datasets import shared_file
    from edmps_drake.mocap import hand_cluster, hand_poses, load_vicon_csv
    from edmps_drake.mocap.filtering import lowpass_markers
    from edmps_drake.mocap.gaps import fill_gaps
    from edmps_drake.mocap.segmentation import reach_travel, segment_reach

    groups = {}
    try:
        for name, side in (("ADL001DR", "R"), ("ADL001DL", "L"), ("ADL002DR", "R")):
            spec, trials, rows = hand_cluster(side), [], []
            for k in range(1, 6):
                markers = load_vicon_csv(shared_file("vicon_ue_adl", f"{name}{k}.csv"))
                markers = lowpass_markers(fill_gaps(markers, labels=spec.marker_labels), labels=spec.marker_labels)
                trials.append(segment_reach(hand_poses(markers, spec)).trajectory)
                rows.append(f"{k}: {trials[-1].duration:.2f} s {reach_travel(trials[-1]) * 1e3:.0f} mm")
            print(f"  reach segments {name}  " + ",  ".join(rows))
            groups[name] = trials
    except FileNotFoundError as error:
        print(f"  real data skipped: {error}")
        return None
    return groups


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=30, help="timed repetitions per case")
    parser.add_argument("--check", action="store_true", help="exit 1 if a bar is missed")
    parser.add_argument("--no-quality", action="store_true", help="skip the learning-quality figures")
    args = parser.parse_args(argv)

    print(f"bench_learning: {N_DEMOS} demos x {N_SAMPLES} samples, K={N_COMPONENTS}, repeat={args.repeat}")
    missed = 0
    for case in cases(args.repeat) + learning_stage_cases():
        median, best = time_it(case.function, args.repeat)
        line = f"  {case.name:48s} median {median * 1e3:8.2f} ms   best {best * 1e3:8.2f} ms"
        if case.bar_seconds is not None:
            ok = median <= case.bar_seconds
            missed += not ok
            line += f"   bar {case.bar_seconds * 1e3:.0f} ms: {'PASS' if ok else 'MISS'}"
        print(line)
    print("accuracy of the fitted model:")
    quality_report()
    print()
    real_data_report()
    if not args.no_quality:
        print("\nquality of the learning stage (issue 7):")
        quality_of_learning()
    return 1 if (args.check and missed) else 0


if __name__ == "__main__":
    raise SystemExit(main())
