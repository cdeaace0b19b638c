"""New starts far from the demonstrated one (issue 14, item 3): one pick demo, the truth recorded elsewhere.

Run:  .venv/bin/python benchmarks/families_starts.py [--seeds 5] [--quick] [--no-variants] [--edmp LABEL=JSON ...]
      .venv/bin/python benchmarks/families_starts.py --diagnose [--seeds 8]
      (in bench_generalization.py: ``--families starts``, 2-3 seeds, PASS/FAIL on the issue's bar)

The family (``start_family``): per seed, one demonstration of the pick task
of :mod:`pick_task` from the nominal start A (its own start orientation,
12–127° from the grasp, and its own operator draws). New starts lie
0.2–1 m from A in several directions: horizontally at azimuths 0, 60, …,
300° from the A→goal direction (0°: toward the goal and, beyond 0.47 m, past
it, so the demonstrated transit runs backwards), and straight up; each gets
a start orientation 12–127° from the grasp about a random axis. The truth
for a new start is the demonstration the generator records from there, with
its own operator draws (arc, timing, orientation profile): what a second
kinesthetic demo from that start would be. Every method generalizes the one
demo to the truth's start pose, goal pose and duration, and is scored by the
position RMS (mm) and orientation RMS (°) from the truth at normalized time
(the rollout interpolated at the truth's t/τ: linear, slerp).

The truth model is a model: ``TRUTH_VARIANTS`` changes its timing power,
lift and alignment ranges (:class:`pick_task.PickTask`) to check that a
conclusion does not hinge on one of them.

Methods: EDMP with its defaults, EDMP as before issue 14 (minimum-jerk goal
shift, start branch nearest the demonstrated start), EDMP with the scaled
formulation, any variants asked for, and movement_primitives'
``CartesianDMP`` (25 weights, through
:class:`edmps_drake.baselines.movement_primitives.MovementPrimitivesCartesianDMP`).
Medians and worst over the cases; the bar (issue 14): EDMP's median position
and orientation RMS no worse than movement_primitives'.

``--diagnose`` measures where the error of a far start comes from, on
independent truths and on truths recorded with the demo's own operator draws
(what is left there is the formulation's): the goal shift's profile, the
start velocity, the shape's frame (oracles: the demo turned about its goal
toward the new start, about the vertical or in 3-D), the start orientation's
(θ, v) branch, and the orientation's space (an oracle adding the change of
start in the log space at the goal orientation).

Units SI inside; quaternions scalar first [w, x, y, z].
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

ROOT = Path(__file__).resolve().parents[1]
for path in (ROOT, ROOT / "benchmarks"):
    if str(path) not in sys.path:
        sys.path.insert(0, str(path))

from edmps_drake.dmp import EDMP  # noqa: E402
from edmps_drake.dmp.progress import rotation_progress  # noqa: E402
from edmps_drake.math import quaternion as quat  # noqa: E402
from edmps_drake.math import sphere  # noqa: E402
from edmps_drake.trajectory import PoseTrajectory  # noqa: E402

import pick_task as pt  # noqa: E402

DISTANCES_M = (0.2, 0.4, 0.6, 0.8, 1.0)
#: Horizontal azimuths (deg) of the new starts from the A→goal direction, and "up".
AZIMUTHS_DEG = (0.0, 60.0, 120.0, 180.0, 240.0, 300.0)
MAX_START_ROTATION_DEG = 127.0
N_WEIGHTS = 25
#: The truth model's operator ranges, changed one at a time (defaults of PickTask otherwise).
TRUTH_VARIANTS = {
    "default": {},
    "power 0.4-0.6": {"power_range": (0.4, 0.6)},
    "power 0.6-1.0": {"power_range": (0.6, 1.0)},
    "power 1.1-1.6": {"power_range": (1.1, 1.6)},
    "lift 0-0.03": {"lift_range": (0.0, 0.03)},
    "lift 0.12-0.25": {"lift_range": (0.12, 0.25)},
    "aligned 0.3-0.5": {"aligned_range": (0.3, 0.5)},
    "aligned 0.95-1": {"aligned_range": (0.95, 1.0)},
}


@dataclass(frozen=True)
class StartCase:
    """One new start: the demo from A, the truth recorded from the new start, and where that is."""

    name: str
    demo: PoseTrajectory
    truth: PoseTrajectory
    distance: float
    direction: str

    @property
    def start_rotation_deg(self) -> float:
        """The truth's start orientation from the grasp orientation (deg)."""
        return float(np.degrees(quat.angular_distance(self.truth.quaternion[0], self.truth.quaternion[-1])))


def directions(task: pt.PickTask | None = None) -> dict[str, np.ndarray]:
    """Unit directions ``(3,)`` from A by name: ``az<deg>`` horizontal from the A→goal direction, ``up``."""
    task = task or pt.PickTask()
    toward = task.goal_position[:2] - pt.NOMINAL_START[:2]
    heading = np.arctan2(toward[1], toward[0])
    out = {
        f"az{int(a)}": np.array([np.cos(heading + np.radians(a)), np.sin(heading + np.radians(a)), 0.0])
        for a in AZIMUTHS_DEG
    }
    out["up"] = np.array([0.0, 0.0, 1.0])
    return out


def _start_rotation(rng: np.random.Generator, task: pt.PickTask, max_deg: float) -> Rotation:
    axis = rng.standard_normal(3)
    axis /= np.linalg.norm(axis)
    angle = np.radians(rng.uniform(min(12.0, max_deg), max_deg))
    return Rotation.from_rotvec(angle * axis) * task.goal_rotation


def start_family(
    seed: int,
    task: pt.PickTask | None = None,
    distances=DISTANCES_M,
    max_start_rotation_deg: float = MAX_START_ROTATION_DEG,
    same_operator: bool = False,
) -> list[StartCase]:
    """The cases of one seed (module doc): one demo from A, one truth per direction and distance.

    ``same_operator=True`` records every truth with the demo's own operator draws (arc, timing,
    orientation profile, noise): a diagnostic, in which what is left of an error is the
    formulation's, not the operator's.
    """
    task = task or pt.PickTask()
    rng = np.random.default_rng(seed)
    # Each recording's operator draws come from a generator of its own, so that a truth can
    # repeat the demo's (same_operator) without changing the rest of the family.
    demo_operator = int(rng.integers(2**32))
    demo = pt.pick_demo(
        np.random.default_rng(demo_operator), pt.NOMINAL_START, _start_rotation(rng, task, max_start_rotation_deg), task
    )
    cases = []
    for name, direction in directions(task).items():
        for distance in distances:
            start = pt.NOMINAL_START + distance * direction
            rotation = _start_rotation(rng, task, max_start_rotation_deg)
            operator = demo_operator if same_operator else int(rng.integers(2**32))
            truth = pt.pick_demo(np.random.default_rng(operator), start, rotation, task)
            cases.append(StartCase(f"seed{seed}/{name}/{distance:.1f}m", demo, truth, float(distance), name))
    return cases


def rms_errors(rollout: PoseTrajectory, truth: PoseTrajectory) -> tuple[float, float]:
    """(position RMS mm, orientation RMS °) of ``rollout`` from ``truth`` at the truth's normalized times."""
    u = (rollout.t - rollout.t[0]) / (rollout.t[-1] - rollout.t[0])
    v = (truth.t - truth.t[0]) / (truth.t[-1] - truth.t[0])
    position = np.column_stack([np.interp(v, u, rollout.position[:, d]) for d in range(3)])
    k = np.clip(np.searchsorted(u, v, side="right") - 1, 0, len(u) - 2)
    f = np.clip((v - u[k]) / (u[k + 1] - u[k]), 0.0, 1.0)
    q0, q1 = rollout.quaternion[k], rollout.quaternion[k + 1]
    q1 = np.where((np.sum(q0 * q1, -1) < 0)[:, None], -q1, q1)
    # Slerp between neighbouring samples: q0 ⊗ exp(f log(q0* ⊗ q1)).
    step = quat.to_rotation_vector(quat.multiply(quat.conjugate(q0), q1))
    q = quat.multiply(q0, quat.from_rotation_vector(f[:, None] * step))
    position_rms = np.sqrt(np.mean(np.sum((position - truth.position) ** 2, -1))) * 1e3
    angle = quat.angular_distance(q, truth.quaternion)
    return float(position_rms), float(np.degrees(np.sqrt(np.mean(angle**2))))


class EdmpMethod:
    """EDMP with 25 RBFs and the given constructor arguments (defaults otherwise)."""

    def __init__(self, label: str = "EDMP", **params):
        self.label, self.params = label, params

    def fit(self, demo: PoseTrajectory):
        return EDMP(**{"n_basis": N_WEIGHTS, **self.params}).fit(demo)

    @staticmethod
    def generalize(model, truth: PoseTrajectory) -> PoseTrajectory:
        return model.generalize(truth.goal_pose, truth.start_pose, duration=truth.duration)


class MovementPrimitivesMethod:
    """movement_primitives' CartesianDMP, 25 weights per dimension, default gains."""

    label = "mp"

    def __init__(self):
        from edmps_drake.baselines.movement_primitives import MovementPrimitivesCartesianDMP

        self._cls = MovementPrimitivesCartesianDMP

    def fit(self, demo: PoseTrajectory):
        return self._cls(n_basis=N_WEIGHTS).fit(demo)

    @staticmethod
    def generalize(model, truth: PoseTrajectory) -> PoseTrajectory:
        return model.generalize(truth.goal_pose, truth.start_pose, duration=truth.duration)


def score_cases(methods, cases: list[StartCase]) -> dict[str, np.ndarray]:
    """Per method label, ``(n_cases, 2)`` (position RMS mm, orientation RMS °); NaN where a method raised."""
    scores = {m.label: np.full((len(cases), 2), np.nan) for m in methods}
    fitted: dict = {}
    for i, case in enumerate(cases):
        for method in methods:
            key = (method.label, id(case.demo))
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # the far starts warn by design; scored, not counted
                try:
                    if key not in fitted:
                        fitted[key] = method.fit(case.demo)
                    rollout = method.generalize(fitted[key], case.truth)
                except ValueError:
                    continue
            scores[method.label][i] = rms_errors(rollout, case.truth)
    return scores


def family_cases(
    seeds, task: pt.PickTask | None = None, distances=DISTANCES_M, same_operator: bool = False
) -> list[StartCase]:
    """The cases of several seeds (:func:`start_family`)."""
    return [case for seed in seeds for case in start_family(seed, task, distances, same_operator=same_operator)]


def summary(scores: dict[str, np.ndarray]) -> dict[str, dict[str, float]]:
    """Median and worst of each figure per method (NaN-aware: a failure counts as worst = inf)."""
    out = {}
    for label, values in scores.items():
        failed = np.isnan(values[:, 0])
        worst = np.where(failed[:, None], np.inf, values)
        out[label] = {
            "median_mm": float(np.nanmedian(values[:, 0])),
            "median_deg": float(np.nanmedian(values[:, 1])),
            "worst_mm": float(worst[:, 0].max()),
            "worst_deg": float(worst[:, 1].max()),
            "failed": int(failed.sum()),
        }
    return out


def passes(figures: dict[str, dict[str, float]], label: str = "EDMP", baseline: str = "mp") -> bool:
    """The issue's bar: median position and orientation RMS no worse than the baseline's."""
    ours, theirs = figures[label], figures[baseline]
    return (
        ours["failed"] == 0 and ours["median_mm"] <= theirs["median_mm"] and ours["median_deg"] <= theirs["median_deg"]
    )


def format_summary(figures: dict[str, dict[str, float]], title: str) -> str:
    lines = [f"{title}", f"  {'method':<28} {'median mm':>10} {'median °':>9} {'worst mm':>9} {'worst °':>8}"]
    for label, f in figures.items():
        failed = f" ({f['failed']} raised)" if f["failed"] else ""
        lines.append(
            f"  {label:<28} {f['median_mm']:>10.1f} {f['median_deg']:>9.1f} {f['worst_mm']:>9.1f} "
            f"{f['worst_deg']:>8.1f}{failed}"
        )
    return "\n".join(lines)


def by_group(scores: dict[str, np.ndarray], cases: list[StartCase], attribute: str) -> str:
    """Median (mm, °) per method for each value of a case attribute (distance or direction)."""
    values = [getattr(c, attribute) for c in cases]
    keys = list(dict.fromkeys(values))
    lines = [f"  median by {attribute}: " + "  ".join(f"{label}" for label in scores)]
    for key in keys:
        mask = np.array([v == key for v in values])
        cells = "  ".join(
            f"{np.nanmedian(s[mask, 0]):6.0f} mm {np.nanmedian(s[mask, 1]):5.1f}°" for s in scores.values()
        )
        lines.append(f"    {str(key):>6}: {cells}")
    return "\n".join(lines)


def bench_row(seeds=(0, 1, 2)) -> tuple[str, bool]:
    """The line ``bench_generalization.py`` prints for this family (defaults against mp) and its verdict."""
    methods = [EdmpMethod(), MovementPrimitivesMethod()]
    figures = summary(score_cases(methods, family_cases(seeds, distances=(0.2, 0.6, 1.0))))
    ok = passes(figures)
    e, m = figures["EDMP"], figures["mp"]
    return (
        f"starts 0.2-1 m from the demo's (pick task, {len(seeds)} seeds x 7 directions x 3 distances), "
        f"median RMS from the truth: EDMP {e['median_mm']:.0f} mm {e['median_deg']:.1f}° | "
        f"mp {m['median_mm']:.0f} mm {m['median_deg']:.1f}° (worst EDMP {e['worst_mm']:.0f} mm "
        f"{e['worst_deg']:.1f}° | mp {m['worst_mm']:.0f} mm {m['worst_deg']:.1f}°), bar median <= mp's: "
        f"{'PASS' if ok else 'FAIL'}"
    ), ok


# -- diagnosis: which term costs ---------------------------------------------------------------
#: EDMP before issue 14: the minimum-jerk goal shift and the start branch nearest the demonstrated start.
BEFORE = {"shift_profile": "minimum_jerk", "start_branch": "nearest"}


class TurnedDemoMethod(EdmpMethod):
    """Oracle for the shape's frame: the demo turned about its goal so that its start lies in the
    direction of the new start (``"yaw"``: about the vertical; ``"full"``: the minimal rotation), then
    fitted and generalized as EDMP; one fit per case."""

    def __init__(self, label: str, turn: str, **params):
        super().__init__(label, **params)
        self.turn = turn

    def fit(self, demo: PoseTrajectory):
        return demo

    def generalize(self, demo, truth: PoseTrajectory) -> PoseTrajectory:
        goal = demo.position[-1]
        a, b = demo.position[0] - goal, truth.position[0] - goal
        if self.turn == "yaw":
            angle = np.arctan2(b[1], b[0]) - np.arctan2(a[1], a[0])
            turn = Rotation.from_rotvec([0.0, 0.0, angle]).as_matrix()
        else:
            turn = sphere.minimal_rotation(a / np.linalg.norm(a), b / np.linalg.norm(b))
        turned = PoseTrajectory(demo.t, (demo.position - goal) @ turn.T + goal, demo.quaternion)
        return EdmpMethod.generalize(super().fit(turned), truth)


class LogSpaceOracle:
    """Oracle for the orientation's space: the demo's own path with the change of start added in the
    log space at the goal orientation, e(t) = log(q_g* ⊗ q(t)) + (1 - ρ(t)) (e_new(0) - e(0)), ρ the
    demo's rotation progress; no DMP (positions: the demo's). Exact for a geodesic demo and truth."""

    label = "log-space oracle"

    @staticmethod
    def fit(demo: PoseTrajectory):
        return demo

    @staticmethod
    def generalize(demo: PoseTrajectory, truth: PoseTrajectory) -> PoseTrajectory:
        goal = demo.quaternion[-1]
        relative = quat.multiply(quat.conjugate(goal), demo.quaternion)[::-1]
        theta, axis = quat.to_angle_axis(relative * np.sign(relative[0, 0]))
        e = (theta[:, None] * axis)[::-1]
        new = quat.multiply(quat.conjugate(goal), truth.quaternion[0])
        e_new = quat.to_rotation_vector(new * np.sign(new[0]))
        rho = rotation_progress(demo.t, demo.quaternion)
        q = quat.multiply(goal, quat.from_rotation_vector(e + np.outer(1.0 - rho, e_new - e[0])))
        return PoseTrajectory(demo.t, demo.position, quat.make_sign_continuous(q))


def diagnose(seeds, task: pt.PickTask | None = None, distances=DISTANCES_M, with_mp: bool = True) -> str:
    """The hypotheses of issue 14 item 3, measured: a table of median / p90 / worst RMS per variant,
    on independent truths and on truths recorded with the demo's own operator draws."""
    variants = [
        EdmpMethod("before (min-jerk shift, nearest branch)", **BEFORE),
        EdmpMethod("before + start at rest", start_at_rest=True, **BEFORE),
        EdmpMethod("demonstrated shift, nearest branch", start_branch="nearest"),
        EdmpMethod("demonstrated shift + matching branch (default)"),
        TurnedDemoMethod("default + shape turned (yaw)", "yaw"),
        TurnedDemoMethod("default + shape turned (3-D)", "full"),
        LogSpaceOracle(),
    ]
    lines = []
    for same in (False, True):
        cases = family_cases(seeds, task, distances, same_operator=same)
        methods = variants + ([MovementPrimitivesMethod()] if with_mp and not same else [])
        scores = score_cases(methods, cases)
        lines.append(
            f"truths {'with the demo operator draws' if same else 'independent'} ({len(cases)} cases): "
            "position mm | orientation °, median / p90 / worst"
        )
        for label, values in scores.items():
            cells = [f"{np.nanmedian(v):6.1f} {np.nanpercentile(v, 90):6.1f} {np.nanmax(v):6.1f}" for v in values.T]
            if label == LogSpaceOracle.label:
                cells[0] = f"{'(the demo positions)':>20}"
            lines.append(f"  {label:<46} {cells[0]} | {cells[1]}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5, help="seeds 0..N-1 (one demo each)")
    parser.add_argument("--quick", action="store_true", help="distances 0.2/0.6/1.0 m only, default truth only")
    parser.add_argument(
        "--edmp",
        action="append",
        default=[],
        metavar="LABEL=JSON",
        help="an EDMP variant: a label and its constructor arguments as a JSON object; repeatable",
    )
    parser.add_argument("--no-variants", action="store_true", help="the default truth model only")
    parser.add_argument("--diagnose", action="store_true", help="only the hypotheses table (diagnose)")
    args = parser.parse_args(argv)
    if args.diagnose:
        print(diagnose(range(args.seeds), distances=(0.2, 0.6, 1.0) if args.quick else DISTANCES_M))
        return 0
    methods = [EdmpMethod(), EdmpMethod("EDMP before", **BEFORE), EdmpMethod("EDMP scaled", formulation="scaled")]
    for item in args.edmp:
        label, _, params = item.partition("=")
        methods.append(EdmpMethod(label, **json.loads(params)))
    methods.append(MovementPrimitivesMethod())
    distances = (0.2, 0.6, 1.0) if args.quick else DISTANCES_M
    variants = {"default": {}} if (args.quick or args.no_variants) else TRUTH_VARIANTS
    t0 = time.perf_counter()
    ok = True
    for name, change in variants.items():
        task = replace(pt.PickTask(), **change)
        cases = family_cases(range(args.seeds), task, distances)
        scores = score_cases(methods, cases)
        figures = summary(scores)
        verdict = "PASS" if passes(figures) else "FAIL"
        ok &= verdict == "PASS" or name != "default"
        print(format_summary(figures, f"truth model {name} ({len(cases)} cases): EDMP median <= mp's: {verdict}"))
        if name == "default":
            print(by_group(scores, cases, "distance"))
            print(by_group(scores, cases, "direction"))
        print()
    print(f"(total {time.perf_counter() - t0:.0f} s wall, measured under load)")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
