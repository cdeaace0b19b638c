"""Timing families of ``bench_generalization.py`` (issue 14): pauses, sampling jitter, long robot demos.

Run:  .venv/bin/python benchmarks/families_timing.py [--quick] [--check]
 (or  .venv/bin/python benchmarks/bench_generalization.py --families timing)

Families (one row each; a row's figures are the worst over its demos):

- ``pause.samples <P> s``: seeded pick demos (``pick_task.task_demos``, seeds 0..), the arm held
  still for P s (0.5, 2, 5, 10, 20) at a seeded fraction of the movement (0.25-0.65), the log keeping
  its 10 Hz during the hold (``with_pause(samples=True)``: an operator thinking).
- ``pause.gap <P> s``: the same, with no sample during the hold (``samples=False``: a dropped
  stream, one gap of P s in the timestamps).
- ``jitter ±50 %``: the pick demos sampled at times jittered by up to ±50 % of the period.
- ``long_robot``: the 27-s, 10-Hz robot-like demos of ``generalization_cases.long_robot``
  (seeds 1-6); ``long_pick``: pick demos with two pauses (samples kept) filling 27 s at 10 Hz.

Methods: EDMP with ``pauses="keep"``, EDMP with its defaults (``pauses="remove"``, 25 RBFs), and
movement_primitives' ``CartesianDMP`` (25 weights), each fitted to the demo as recorded.

Figures, each EDMP keep | EDMP remove | mp:

- ``repro mm``/``repro °``: the reproduction (demonstrated start and goal, the model's own duration)
  against every sample: the rollout interpolated at the sample's time (linear / slerp); for
  ``pauses="remove"`` at the sample's time on the shortened timeline (a hold's samples at its instant).
- ``path× pos``/``path× rot``: the reproduction's path (sum of sample-to-sample distances, resp.
  angles, up to τ) over the demo's.
- ``peak× pos``/``peak× rot``: the reproduction's largest step per second over the demo's.
- ``swing mm``/``swing °``: during the pause (as constructed, not as detected), the largest
  distance and angle of the rollout from the held pose; for ``pauses="remove"`` at the instant the
  hold became.

Bars (PASS/FAIL per row and EDMP mode): every demo reproduced within 10 mm and 2° of every sample,
path ≤ 1.1× the demo's (position and rotation), no swing inside pauses (≤ 10 mm, 2°: the held pose
is a sample); on ``long_robot`` and ``long_pick`` the reproduction no worse than movement_primitives'
(mm and °). ``--check``: exit status 1 when a bar fails (for the default EDMP, ``pauses="remove"``,
unless ``--judge keep``).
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

ROOT = Path(__file__).resolve().parents[1]
for path in (ROOT, ROOT / "benchmarks"):
    if str(path) not in sys.path:
        sys.path.insert(0, str(path))

from edmps_drake.dmp import EDMP  # noqa: E402
from edmps_drake.dmp.timing import time_map  # noqa: E402
from edmps_drake.math import quaternion as quat  # noqa: E402
from edmps_drake.trajectory import PoseTrajectory  # noqa: E402

import generalization_cases as gc  # noqa: E402
import pick_task as pt  # noqa: E402

PAUSES_S = (0.5, 2.0, 5.0, 10.0, 20.0)
JITTER = 0.5
LONG_DURATION = 27.0
N_WEIGHTS = 25
REPRO_MM, REPRO_DEG, PATH_FACTOR = 10.0, 2.0, 1.1
METRICS = ("repro_mm", "repro_deg", "path_pos", "path_rot", "peak_pos", "peak_rot", "swing_mm", "swing_deg")
HEADERS = (
    ("repro mm", "repro_mm"),
    ("repro °", "repro_deg"),
    ("path× pos", "path_pos"),
    ("path× rot", "path_rot"),
    ("peak× pos", "peak_pos"),
    ("peak× rot", "peak_rot"),
    ("swing mm", "swing_mm"),
    ("swing °", "swing_deg"),
)
LABELS = ("keep", "remove", "mp")


@dataclass(frozen=True)
class TimingCase:
    """A demo and, for a pause family, its holds as constructed ``(K, 2)`` (s from the first sample)."""

    row: str
    name: str
    demo: PoseTrajectory
    holds: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))


def _pause(demo: PoseTrajectory, at: float, pause: float, samples: bool) -> tuple[PoseTrajectory, np.ndarray]:
    """``pick_task.with_pause`` and the hold it made (start, end), s from the first sample."""
    k = int(np.argmin(np.abs(demo.t - at * demo.duration)))
    paused = pt.with_pause(demo, at, pause, samples)
    start = demo.t[k] - demo.t[0]
    return paused, np.array([[start, start + (paused.duration - demo.duration)]])


def pause_cases(n_demos: int, pauses=PAUSES_S) -> list[TimingCase]:
    cases = []
    for seed in range(n_demos):
        demo = pt.task_demos(seed, 1, 0.9)[0]
        at = np.random.default_rng(100 + seed).uniform(0.25, 0.65)
        for pause in pauses:
            for samples in (True, False):
                paused, holds = _pause(demo, at, pause, samples)
                row = f"pause.{'samples' if samples else 'gap'} {pause:g} s"
                cases.append(TimingCase(row, f"seed{seed}", paused, holds))
    return cases


def jitter_cases(n_demos: int) -> list[TimingCase]:
    return [
        TimingCase(f"jitter ±{JITTER:.0%}", f"seed{seed}", pt.with_jitter(pt.task_demos(seed, 1, 0.9)[0], JITTER, seed))
        for seed in range(n_demos)
    ]


def long_cases(n_demos: int) -> list[TimingCase]:
    cases = [TimingCase("long_robot", f"seed{s}", gc.long_robot(s).demo) for s in range(1, n_demos + 1)]
    for seed in range(n_demos):
        demo = pt.task_demos(50 + seed, 1, 0.9)[0]
        first = np.random.default_rng(200 + seed).uniform(0.3, 0.7) * (LONG_DURATION - demo.duration)
        paused, hold1 = _pause(demo, 0.3, first, True)
        # The second pause at 70 % of the movement: its index in the paused log is shifted by the first.
        at = (0.7 * demo.duration + first) / paused.duration
        long, hold2 = _pause(paused, at, LONG_DURATION - paused.duration, True)
        cases.append(TimingCase("long_pick", f"seed{50 + seed}", long, np.vstack([hold1, hold2])))
    return cases


# -- the methods -----------------------------------------------------------------------------------
def fit_edmp(demo: PoseTrajectory, pauses: str):
    return EDMP(n_basis=N_WEIGHTS, pauses=pauses).fit(demo)


def reproduce_edmp(model: EDMP, demo: PoseTrajectory) -> tuple[PoseTrajectory, np.ndarray, np.ndarray]:
    """(rollout up to τ, the samples' times on its timeline, the map of demo times to it)."""
    out = model.generalize()
    holds = model.fit_diagnostics_.holds if model.pauses == "remove" else np.zeros((0, 2))
    return out, time_map(demo.t - demo.t[0], holds), holds


def fit_mp(demo: PoseTrajectory):
    from bench_generalization import MovementPrimitivesMethod

    method = MovementPrimitivesMethod()
    return method, method.fit(gc.Case("timing", demo))


def reproduce_mp(fitted, demo: PoseTrajectory) -> tuple[PoseTrajectory, np.ndarray, np.ndarray]:
    method, model = fitted
    out = method.rollout(model, demo.start_pose, demo.goal_pose, demo.duration)
    return out, demo.t - demo.t[0], np.zeros((0, 2))


# -- scoring ---------------------------------------------------------------------------------------
def _steps(trajectory: PoseTrajectory) -> tuple[np.ndarray, np.ndarray]:
    return (
        np.linalg.norm(np.diff(trajectory.position, axis=0), axis=1),
        quat.angular_distance(trajectory.quaternion[1:], trajectory.quaternion[:-1]),
    )


def score(out: PoseTrajectory, at: np.ndarray, removed: np.ndarray, case: TimingCase) -> dict:
    """The figures of one rollout (module doc); ``at``: the samples' times on the rollout's timeline."""
    from bench_generalization import resample

    demo = case.demo
    t0 = out.t[0]
    p, q = resample(out, t0 + at)
    figures = {
        "repro_mm": float(np.linalg.norm(p - demo.position, axis=1).max() * 1e3),
        "repro_deg": float(np.degrees(quat.angular_distance(q, demo.quaternion).max())),
    }
    (d_out, r_out), (d_demo, r_demo) = _steps(out), _steps(demo)
    figures["path_pos"] = float(d_out.sum() / d_demo.sum())
    figures["path_rot"] = float(r_out.sum() / r_demo.sum())
    dt_out, dt_demo = np.diff(out.t), np.diff(demo.t)
    figures["peak_pos"] = float((d_out / dt_out).max() / (d_demo / dt_demo).max())
    figures["peak_rot"] = float((r_out / dt_out).max() / (r_demo / dt_demo).max())
    swing_p = swing_r = 0.0 if len(case.holds) else np.nan
    demo_t = demo.t - demo.t[0]
    for start, end in case.holds:
        held = int(np.argmin(np.abs(demo_t - start)))
        a, b = time_map(np.array([start, end]), removed)
        inside = out.t - t0
        window = np.concatenate([[a], inside[(inside > a) & (inside < b)], [b]])
        p, q = resample(out, t0 + window)
        swing_p = max(swing_p, float(np.linalg.norm(p - demo.position[held], axis=1).max() * 1e3))
        swing_r = max(swing_r, float(np.degrees(quat.angular_distance(q, demo.quaternion[held]).max())))
    figures["swing_mm"], figures["swing_deg"] = swing_p, swing_r
    return figures


@dataclass
class Row:
    name: str
    values: dict = field(default_factory=lambda: {label: {m: np.nan for m in METRICS} for label in LABELS})
    where: dict = field(default_factory=dict)
    warnings: Counter = field(default_factory=Counter)
    errors: list = field(default_factory=list)
    n: int = 0

    def worst(self, label: str, figures: dict, where: str) -> None:
        for metric, value in figures.items():
            if np.isfinite(value) and not value <= self.values[label][metric]:
                self.values[label][metric] = value
                self.where[label, metric] = where


def run(cases: list[TimingCase]) -> list[Row]:
    rows: dict[str, Row] = {}
    methods = {
        "keep": (lambda d: fit_edmp(d, "keep"), reproduce_edmp),
        "remove": (lambda d: fit_edmp(d, "remove"), reproduce_edmp),
        "mp": (fit_mp, reproduce_mp),
    }
    for case in cases:
        row = rows.setdefault(case.row, Row(case.row))
        row.n += 1
        for label, (fit, reproduce) in methods.items():
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                try:
                    out, at, removed = reproduce(fit(case.demo), case.demo)
                    row.worst(label, score(out, at, removed, case), case.name)
                except Exception as error:  # a benchmark records failures instead of stopping
                    row.errors.append(f"{label} {case.name}: {type(error).__name__}: {error}")
            if label != "mp":
                row.warnings.update(f"{w.category.__name__}({label})" for w in caught)
    return list(rows.values())


# -- bars and formatting ---------------------------------------------------------------------------
def bar_checks(rows: list[Row], label: str) -> list[tuple[str, str, float, float, bool, str]]:
    """(row, bar, value, limit, passed, worst demo) of the EDMP mode ``label`` for every bar of a row."""
    checks = []
    for row in rows:
        e, m = row.values[label], row.values["mp"]

        def add(bar, metric, limit):
            value = e[metric]
            checks.append(
                (
                    row.name,
                    bar,
                    value,
                    limit,
                    bool(np.isfinite(value) and value <= limit),
                    row.where.get((label, metric), ""),
                )
            )

        if row.name.startswith("long"):
            add("repro mm <= mp's", "repro_mm", m["repro_mm"])
            add("repro ° <= mp's", "repro_deg", m["repro_deg"])
            continue
        add(f"repro <= {REPRO_MM:g} mm", "repro_mm", REPRO_MM)
        add(f"repro <= {REPRO_DEG:g}°", "repro_deg", REPRO_DEG)
        add(f"path pos <= {PATH_FACTOR}x", "path_pos", PATH_FACTOR)
        add(f"path rot <= {PATH_FACTOR}x", "path_rot", PATH_FACTOR)
        if row.name.startswith("pause"):
            add(f"swing <= {REPRO_MM:g} mm", "swing_mm", REPRO_MM)
            add(f"swing <= {REPRO_DEG:g}°", "swing_deg", REPRO_DEG)
    for row in rows:
        if any(error.startswith(label) for error in row.errors):
            checks.append((row.name, "no exception", 1.0, 0.0, False, row.errors[0][:120]))
    return checks


def _cell(x: float) -> str:
    return f"{'n/a':>6s}" if not np.isfinite(x) else (f"{x:6.2f}" if abs(x) < 1e3 else f"{x:6.2g}")


def format_table(rows: list[Row]) -> str:
    width = max([len(r.name) for r in rows] + [12])
    head1 = f"{'':{width}s} {'n':>2s}" + "".join(f" | {h:^20s}" for h, _ in HEADERS) + " | EDMP warnings"
    head2 = f"{'':{width}s} {'':>2s}" + " | ".join([""] + [" ".join(f"{x:>6s}" for x in LABELS)] * len(HEADERS)) + " |"
    lines = [head1, head2]
    for row in rows:
        cells = "".join(" | " + " ".join(_cell(row.values[label][key]) for label in LABELS) for _, key in HEADERS)
        extra = ", ".join(f"{k}×{n}" for k, n in sorted(row.warnings.items())) or "-"
        if row.errors:
            extra += f"; {len(row.errors)} error(s): {row.errors[0][:80]}"
        lines.append(f"{row.name:{width}s} {row.n:2d}{cells} | {extra}")
    return "\n".join(lines)


def format_bars(rows: list[Row]) -> str:
    lines = []
    for label in ("keep", "remove"):
        checks = bar_checks(rows, label)
        failed = [c for c in checks if not c[4]]
        lines.append(
            f"EDMP pauses={label!r}: bars {len(checks) - len(failed)} of {len(checks)} PASS"
            + ("" if failed else " (all)")
        )
        for name, bar, value, limit, _, where in failed:
            lines.append(f"  FAIL {name:18s} {bar:20s} {value:9.4g} {limit:9.4g}  {where}")
    return "\n".join(lines)


def all_cases(quick: bool = False) -> list[TimingCase]:
    n = 2 if quick else 5
    pauses = (0.5, 5.0, 20.0) if quick else PAUSES_S
    return pause_cases(n, pauses) + jitter_cases(n) + long_cases(1 if quick else 6)


def report(quick: bool = False) -> tuple[str, bool, bool]:
    """(the printed table and bars, whether EDMP remove (the default) passes every bar, whether keep does)."""
    t0 = time.perf_counter()
    rows = run(all_cases(quick))
    text = "\n".join(
        [
            f"timing families{' (quick)' if quick else ''}: worst per row over its demos, EDMP pauses='keep' "
            "| EDMP pauses='remove' (default) | movement_primitives CartesianDMP (25 weights)",
            format_table(rows),
            "",
            format_bars(rows),
            f"(timing families {time.perf_counter() - t0:.0f} s wall, measured under load)",
        ]
    )
    passed = [all(c[4] for c in bar_checks(rows, label)) for label in ("keep", "remove")]
    return text, passed[1], passed[0]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="two demos per row, pauses of 0.5, 5 and 20 s")
    parser.add_argument("--check", action="store_true", help="exit 1 if a bar fails")
    parser.add_argument(
        "--judge",
        choices=("keep", "remove"),
        default="remove",
        help="the EDMP mode --check judges (default: the default, remove)",
    )
    args = parser.parse_args(argv)
    text, remove_ok, keep_ok = report(args.quick)
    print(text)
    ok = keep_ok if args.judge == "keep" else remove_ok
    return 1 if (args.check and not ok) else 0


if __name__ == "__main__":
    raise SystemExit(main())
