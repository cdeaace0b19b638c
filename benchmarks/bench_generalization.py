"""Generalization benchmark (issue 7): EDMP next to movement_primitives' CartesianDMP.

Run:  .venv/bin/python benchmarks/bench_generalization.py [--quick] [--stress] [--check] [--goal-frame world|goal]
      [--families timing] [--families starts]   (families of their own modules, e.g. ``families_timing.py``,
      printed after these)

Families (one table row each; a row's figures are the worst over its demos):

- ``lasa_s2.minrot``: every demo of every ``lasa_s2`` shape; the orientation is
  the minimal rotation taking a fixed axis a (perpendicular to the shape's
  mean direction) to the S² point v, so q·a = v. ``lasa_s2.axis90``: the S²
  point as the rotation axis at θ = 90°, q = [cos 45°, sin 45° v]. Both keep
  the position constant at (0.45, -0.10, 0.30) m: no position goal offsets,
  no position path / peak ratios, but the position errors are measured (EDMP
  must fit and generalize with still positions, and keep them still).
- ``rlasa_uq``: every demo of every ``rlasa_uq`` shape, position = ``tsPos``
  (as ``load_rlasa_uq`` gives it, read as m). Every demo ends at the identity,
  where the world-frame axis is undefined; the EDMP's default reference
  (``reference_quaternion="auto"``) chooses another frame then.
  movement_primitives needs none. Every EDMP parameter is the library's
  default (25 RBFs).
- ``long_robot``: six seeded 27-s, 10-Hz robot-like demos with quaternion sign
  flips (``generalization_cases.long_robot``); the other rows are one seeded
  synthetic worst case each (``generalization_cases.GENERATORS``).
- UE-ADL leave-one-trial-out (its own table): ADL001DR, ADL001DL, ADL002DR;
  ``learn_from_demonstrations`` on 4 trials, generalized to the held-out
  trial's start, goal and duration; movement_primitives imitates the first of
  the 4 (one demo, as the issue does). PCCc per coordinate (``edmps_drake.metrics``)
  in the world frame and, for θ, in the skill's reference frame too.
- One pick task's demos from starts up to 1 m apart, leave-one-out (its own
  table and bars, ``families_merge.py``): the skill vs movement_primitives on one demo.

Figures (EDMP | mp side by side):

- repro: rollout to the demo's own start and goal (and duration × factor);
  max over the demo's samples (the rollout interpolated at the demo's
  normalized times: slerp / linear) of the orientation error (deg) and the
  position error (mm).
- at τ: the rollout's sample at t = τ against the commanded goal, orientation
  (deg) and position (mm); the worst over the reproduction and all new goals.
  For EDMP that is its own sample at τ (its grid ends there); for mp the
  sample of its grid nearest τ (``open_loop(run_t=τ)``).
- after τ: the reproduction runs on for 0.5 τ past τ (EDMP ``settle_time``, mp
  ``run_t``); the largest distance from the goal over that time (deg, mm):
  what a demo that ends moving does after τ (no issue bar; a row whose demos
  end at rest by construction gets a note when it leaves the goal after τ by
  more than 0.05° or 0.1 mm).
- new goals: the demo's goal orientation turned by 20/45/90/150/200° about
  seeded random axes *in the world frame* (q_new = R ⊗ q_goal; ``--goal-frame
  goal``: about the goal frame's own axes, q_goal ⊗ R), the goal position
  moved by a seeded random offset of 2-5 cm (where the family has
  positions); plus a case's extra goals. ``path×``: path length up to τ
  (sum of sample-to-sample rotation angles, resp. distances) / the demo's;
  ``peak×``: the largest step per unit normalized time (step / Δt · τ) /
  the demo's; for equal durations that is the per-unit-time ratio.
- EDMP warnings, counted by category name and stage: ``(fit)``, ``(repro)``
  (the rollout to the demo's own goal, run on 0.5 τ past τ: before τ a
  warning there would be a false alarm) and ``(goal)`` (the new goals).

``--stress`` adds rows beyond the issue's families (names ending ``.turned`` or
``.stress``): every LASA-on-S² shape turned as a whole by a seeded rotation
(both encodings), long robot-like demos with seeds 7-20, and every synthetic
generator at seeds 1-3; the bars apply to them as to their base rows.

movement_primitives: ``CartesianDMP(n_weights_per_dim=25)``, default gains and
``int_dt = 1 ms``; its output period is the demo's median period (scaled with
the duration). It runs in pure Python here (no Cython build), about 0.05 s
per 2-s rollout; nothing is cached: the default run takes about 1.5 min,
``--quick`` about 20 s, ``--stress`` about 2.5 min (measured under load).

Bars (issue 7) are printed under the table, PASS/FAIL per row, judged on EDMP:
reproduction ≤ 1.0° on both LASA-on-S² encodings and R-LASA; on the long robot
demos ≤ 0.8× movement_primitives'; at τ ≤ 0.05° and ≤ 0.1 mm everywhere; new
goals: path ratio ≤ 1.2× movement_primitives' worst, peak step ≤ 10× the
demo's; an EDMP exception is a failure of its row. UE-ADL: at least 11 of 14
with all PCCc ≥ 0.9, here scaled to the available held-out trials
(⌈11/14 · 15⌉ = 12 of 15), judged in the world frame (the count with θ in the
skill frame and, where ``learn_from_demonstrations`` has ``align``, the count
with DTW alignment are printed too); coordinates the metrics report n/a (not
moving) are skipped. ``--check`` makes the exit status 1 when a bar fails.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
import warnings
import zlib
from collections import Counter
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

ROOT = Path(__file__).resolve().parents[1]
for path in (ROOT, ROOT / "benchmarks"):
    if str(path) not in sys.path:
        sys.path.insert(0, str(path))

from edmps_drake.dmp import EDMP  # noqa: E402
from edmps_drake.math import quaternion as quat  # noqa: E402
from edmps_drake.math import sphere  # noqa: E402
from edmps_drake.trajectory import PoseTrajectory  # noqa: E402

import generalization_cases as gc  # noqa: E402

NEW_GOAL_ANGLES_DEG = (20.0, 45.0, 90.0, 150.0, 200.0)
GOAL_OFFSET_RANGE_M = (0.02, 0.05)
LASA_POSITION = gc.START_POSITION
N_WEIGHTS = 25
#: Held-out-trial pass fraction of the issue: 11 of 14 subjects.
UE_ADL_FRACTION = 11 / 14
UE_ADL_GROUPS = (("ADL001", "R"), ("ADL001", "L"), ("ADL002", "R"))

METRICS = (
    "repro_deg",
    "repro_mm",
    "tau_deg",
    "tau_mm",
    "post_deg",
    "post_mm",
    "path_rot",
    "path_pos",
    "peak_rot",
    "peak_pos",
)
#: The reproduction runs on for this fraction of τ to see what happens after τ.
SETTLE_FRACTION = 0.5


# -- metric helpers (rotation angles from edmps_drake.math.quaternion) ---------------------------
def rotation_steps(q: np.ndarray) -> np.ndarray:
    """Rotation angles (rad) between successive quaternions ``(M, 4)`` -> ``(M-1,)``."""
    return quat.angular_distance(q[:-1], q[1:])


def position_steps(p: np.ndarray) -> np.ndarray:
    """Distances (m) between successive positions ``(M, 3)`` -> ``(M-1,)``."""
    return np.linalg.norm(np.diff(p, axis=0), axis=-1)


def path_lengths(trajectory: PoseTrajectory) -> tuple[float, float]:
    """(rotation path rad, position path m) of a trajectory."""
    return float(rotation_steps(trajectory.quaternion).sum()), float(position_steps(trajectory.position).sum())


def peak_rates(trajectory: PoseTrajectory) -> tuple[float, float]:
    """Largest step per unit normalized time, (rad, m) per duration: max(step / Δt) · duration."""
    dt = np.diff(trajectory.t)
    scale = trajectory.duration
    return (
        float(np.max(rotation_steps(trajectory.quaternion) / dt)) * scale,
        float(np.max(position_steps(trajectory.position) / dt)) * scale,
    )


def resample(trajectory: PoseTrajectory, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(position ``(K, 3)``, quaternion ``(K, 4)``) at times ``t`` (clipped to the trajectory's span)."""
    t = np.clip(t, trajectory.t[0], trajectory.t[-1])
    position = np.column_stack([np.interp(t, trajectory.t, trajectory.position[:, j]) for j in range(3)])
    rotations = Rotation.from_quat(trajectory.quaternion, scalar_first=True)
    q = Slerp(trajectory.t, rotations)(t).as_quat(scalar_first=True)
    return position, q


def up_to(trajectory: PoseTrajectory, tau: float) -> PoseTrajectory:
    """The samples with t <= τ (+1e-9 s)."""
    keep = trajectory.t - trajectory.t[0] <= tau + 1e-9
    return PoseTrajectory(trajectory.t[keep], trajectory.position[keep], trajectory.quaternion[keep])


def error_at(trajectory: PoseTrajectory, tau: float, goal: tuple[np.ndarray, np.ndarray]) -> tuple[float, float]:
    """(orientation deg, position mm) of the sample nearest t = τ against ``goal``."""
    k = int(np.argmin(np.abs(trajectory.t - trajectory.t[0] - tau)))
    return (
        float(np.degrees(quat.angular_distance(trajectory.quaternion[k], goal[1]))),
        float(np.linalg.norm(trajectory.position[k] - goal[0]) * 1e3),
    )


# -- the two methods -------------------------------------------------------------------------------
class EdmpMethod:
    """EDMP with its default parameters and 25 RBFs, as a new user would call it."""

    label = "EDMP"

    def __init__(self, **params):
        self.params = params  # extra EDMP constructor arguments (--edmp-param)

    def fit(self, case: gc.Case):
        return EDMP(**{"n_basis": N_WEIGHTS, **self.params}).fit(case.demo)

    def rollout(self, model, start, goal, duration: float, settle: float = 0.0) -> PoseTrajectory:
        return model.generalize(goal, start, duration=duration, settle_time=settle)


class MovementPrimitivesMethod:
    label = "mp"

    def __init__(self):
        from movement_primitives.dmp import CartesianDMP  # optional ([bench] extra)

        self._cls = CartesianDMP

    def fit(self, case: gc.Case):
        demo = case.demo
        t = demo.t - demo.t[0]
        dt = float(np.median(np.diff(t)))
        dmp = self._cls(execution_time=demo.duration, dt=dt, n_weights_per_dim=N_WEIGHTS)
        dmp.imitate(t, np.hstack([demo.position, demo.quaternion]))
        return dmp, demo.duration, dt

    def rollout(self, model, start, goal, duration: float, settle: float = 0.0) -> PoseTrajectory:
        dmp, tau, dt = model
        dmp.execution_time_ = duration  # the setter keeps the weights
        dmp.dt_ = dt * duration / tau
        dmp.configure(start_y=np.hstack(start), goal_y=np.hstack(goal))
        t, y = dmp.open_loop(run_t=duration + settle)
        keep = t <= duration + settle + 0.5 * dmp.dt_
        return PoseTrajectory(t[keep], y[keep, :3], y[keep, 3:])


# -- scoring ---------------------------------------------------------------------------------------
@dataclass
class Score:
    """Worst figures of one method over the demos of a row (NaN: not measured)."""

    values: dict = field(default_factory=lambda: {m: np.nan for m in METRICS})
    where: dict = field(default_factory=dict)  # metric -> "case, goal" of the worst value
    warnings: Counter = field(default_factory=Counter)
    messages: dict = field(default_factory=dict)  # "Category(stage)" -> first message, with its case
    errors: list = field(default_factory=list)
    n_demos: int = 0

    def worst(self, metric: str, value: float, where: str = "") -> None:
        if np.isfinite(value) and not value <= self.values[metric]:
            self.values[metric] = value
            self.where[metric] = where

    def merge(self, other: "Score") -> None:
        for metric, value in other.values.items():
            self.worst(metric, value, other.where.get(metric, ""))
        self.warnings.update(other.warnings)
        for key, message in other.messages.items():
            self.messages.setdefault(key, message)
        self.errors += other.errors
        self.n_demos += other.n_demos


def new_goals(case: gc.Case, frame: str = "world") -> list[tuple[str, np.ndarray, np.ndarray]]:
    """The five seeded new goals (module doc) plus the case's extra goals, ``(label, p, q)``.

    ``frame="world"`` turns the goal about world axes (R ⊗ q_goal), ``"goal"`` about axes of the
    goal's own frame (q_goal ⊗ R); the same seeded axes and offsets either way.
    """
    if frame not in ("world", "goal"):
        raise ValueError(f"frame must be 'world' or 'goal'; got {frame!r}")
    rng = np.random.default_rng(zlib.crc32(case.name.encode()))
    p_goal, q_goal = case.demo.goal_pose
    goals = []
    for angle in NEW_GOAL_ANGLES_DEG:
        axis = rng.standard_normal(3)
        turn = quat.from_rotation_vector(np.radians(angle) * axis / np.linalg.norm(axis))
        q = quat.multiply(turn, q_goal) if frame == "world" else quat.multiply(q_goal, turn)
        offset = rng.standard_normal(3)
        offset *= rng.uniform(*GOAL_OFFSET_RANGE_M) / np.linalg.norm(offset)
        goals.append((f"{angle:g}°", p_goal + (offset if case.has_position else 0.0), q))
    return goals + list(case.extra_goals)


def score_case(method, case: gc.Case, goal_frame: str = "world") -> Score:
    """Fits ``method`` to the case's demo and scores reproduction and new goals at every duration factor."""
    score = Score(n_demos=1)
    demo = case.demo
    demo_path = path_lengths(demo)
    demo_peak = peak_rates(demo)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            model = method.fit(case)
        except Exception as error:  # a benchmark records failures instead of stopping
            score.errors.append(f"{case.name}: fit: {type(error).__name__}: {error}")
            model = None
        _take_warnings(score, caught, "fit", case.name)
        for factor in case.duration_factors if model is not None else ():
            tau = factor * demo.duration
            goal = demo.goal_pose
            try:
                whole = method.rollout(model, demo.start_pose, goal, tau, SETTLE_FRACTION * tau)
                out = up_to(whole, tau)
                after = whole.t - whole.t[0] > tau + 1e-9
                score.worst(
                    "post_deg",
                    float(np.degrees(quat.angular_distance(whole.quaternion[after], goal[1])).max(initial=0.0)),
                    f"{case.name} reproduction x{factor:g}",
                )
                score.worst(
                    "post_mm",
                    float(np.linalg.norm(whole.position[after] - goal[0], axis=-1).max(initial=0.0) * 1e3),
                    f"{case.name} reproduction x{factor:g}",
                )
                p, q = resample(out, out.t[0] + factor * (demo.t - demo.t[0]))
                where = f"{case.name} reproduction x{factor:g}"
                score.worst("repro_deg", float(np.degrees(quat.angular_distance(q, demo.quaternion).max())), where)
                score.worst("repro_mm", float(np.linalg.norm(p - demo.position, axis=-1).max() * 1e3), where)
                _score_tau(score, out, tau, goal, where)
            except Exception as error:
                score.errors.append(f"{case.name}: reproduction ×{factor:g}: {type(error).__name__}: {error}")
            _take_warnings(score, caught, "repro", case.name)
            for label, p_goal, q_goal in new_goals(case, goal_frame):
                try:
                    out = up_to(method.rollout(model, demo.start_pose, (p_goal, q_goal), tau), tau)
                except Exception as error:
                    score.errors.append(f"{case.name}: goal {label} ×{factor:g}: {type(error).__name__}: {error}")
                    continue
                finally:
                    _take_warnings(score, caught, "goal", f"{case.name} goal {label}")
                where = f"{case.name} goal {label} x{factor:g}"
                _score_tau(score, out, tau, (p_goal, q_goal), where)
                path, peak = path_lengths(out), peak_rates(out)
                score.worst("path_rot", path[0] / demo_path[0], where)
                score.worst("peak_rot", peak[0] / demo_peak[0], where)
                if case.has_position and demo_path[1] > 1e-9:
                    score.worst("path_pos", path[1] / demo_path[1], where)
                    score.worst("peak_pos", peak[1] / demo_peak[1], where)
    return score


def _take_warnings(score: Score, caught: list, stage: str, where: str = "") -> None:
    """Counts the warnings recorded so far as ``Category(stage)`` (keeping the first message) and empties the record."""
    for w in caught:
        key = f"{w.category.__name__}({stage})"
        score.warnings[key] += 1
        score.messages.setdefault(key, f"{where}: {w.message}")
    caught.clear()


def _score_tau(score: Score, out: PoseTrajectory, tau: float, goal, where: str) -> None:
    deg, mm = error_at(out, tau, goal)
    score.worst("tau_deg", deg, where)
    score.worst("tau_mm", mm, where)


@dataclass
class Row:
    name: str
    scores: dict  # method label -> Score
    note: str = ""
    ends_at_rest: bool | None = None  # every demo of the row ends at rest by construction


def run_rows(cases: list[gc.Case], methods: list | None = None, goal_frame: str = "world") -> list[Row]:
    """Scores every case with every method and merges the cases of a row (worst figures)."""
    methods = methods if methods is not None else [EdmpMethod(), MovementPrimitivesMethod()]
    rows: dict[str, Row] = {}
    for case in cases:
        row = rows.setdefault(
            case.row, Row(case.row, {m.label: Score() for m in methods}, case.note, case.ends_at_rest)
        )
        row.ends_at_rest = row.ends_at_rest and case.ends_at_rest
        for method in methods:
            row.scores[method.label].merge(score_case(method, case, goal_frame))
    return list(rows.values())


# -- the families on the shared data ---------------------------------------------------------------
def lasa_s2_cases(encoding: str, quick: bool = False, turned: bool = False) -> list[gc.Case]:
    """Every (or, quick, the first demo of two) ``lasa_s2`` shape(s) as pose demos (module doc).

    ``turned``: each shape first rotated as a whole by a seeded random rotation (the
    ``--stress`` rows ``lasa_s2.<encoding>.turned``: the same paths placed elsewhere on S²).
    """
    from edmps_drake.datasets import LASA_S2_SHAPES, load_lasa_s2

    cases = []
    row = f"lasa_s2.{encoding}" + (".turned" if turned else "")
    for shape in ("Angle", "Sine") if quick else LASA_S2_SHAPES:
        t, demos = load_lasa_s2(shape)
        demos = demos[:1] if quick else demos
        if turned:
            rng = np.random.default_rng(zlib.crc32(shape.encode()))
            R = Rotation.from_rotvec(rng.uniform(0.5, 3.0) * _unit(rng.standard_normal(3))).as_matrix()
            demos = [v @ R.T for v in demos]
        mean = np.concatenate(demos).mean(axis=0)
        fixed = sphere.perpendicular(mean / np.linalg.norm(mean))
        for k, v in enumerate(demos):
            if encoding == "minrot":
                q = quat.from_rotation_matrix(sphere.minimal_rotation(fixed, v))
            else:
                q = quat.from_angle_axis(np.full(len(v), 0.5 * np.pi), v)
            demo = PoseTrajectory(t, np.broadcast_to(LASA_POSITION, (len(t), 3)), q)
            cases.append(gc.Case(f"{row}/{shape}#{k}", demo, has_position=False, ends_at_rest=None))
    return cases


def rlasa_cases(quick: bool = False) -> list[gc.Case]:
    from edmps_drake.datasets import RLASA_UQ_SHAPES, load_rlasa_uq

    cases = []
    for shape in ("Angle", "Sine") if quick else RLASA_UQ_SHAPES:
        demos = load_rlasa_uq(shape)
        for k, demo in enumerate(demos[:1] if quick else demos):
            cases.append(gc.Case(f"rlasa_uq/{shape}#{k}", demo, ends_at_rest=None))
    return cases


def shared_cases(quick: bool) -> list[gc.Case]:
    """The shared-data families, or [] with a message when the shared data is absent."""
    try:
        return lasa_s2_cases("minrot", quick) + lasa_s2_cases("axis90", quick) + rlasa_cases(quick)
    except FileNotFoundError as error:
        print(f"shared data skipped: {error}")
        return []


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def all_cases(quick: bool) -> list[gc.Case]:
    return shared_cases(quick) + gc.long_robot_cases(1 if quick else 6) + gc.synthetic_cases(0)


def stress_cases() -> list[gc.Case]:
    """Beyond the issue's families: turned LASA shapes, 14 more long demos, every generator at seeds 1-3.

    Rows keep their names with ``.stress`` appended, so they never mix with the default rows.
    """
    cases = []
    try:
        cases += lasa_s2_cases("minrot", turned=True) + lasa_s2_cases("axis90", turned=True)
    except FileNotFoundError as error:
        print(f"shared data skipped: {error}")
    more = [gc.long_robot(seed) for seed in range(7, 21)]
    more += [case for seed in (1, 2, 3) for case in gc.synthetic_cases(seed)]
    return cases + [replace(c, name=c.row + ".stress/" + c.name.split("/", 1)[1]) for c in more]


# -- UE-ADL leave-one-trial-out ----------------------------------------------------------------------
@dataclass
class HeldOut:
    name: str
    pcc: dict  # method label -> (world PCCc (4,), θ PCCc in the skill frame)
    tau: dict  # method label -> (deg, mm) at τ
    warnings: Counter
    error: str = ""
    message: str = ""  # the first warning's text


def ue_adl_rows(quick: bool = False, **learn_kwargs) -> list[HeldOut]:
    """One :class:`HeldOut` per trial; ``learn_kwargs`` go to ``learn_from_demonstrations``."""
    from edmps_drake.datasets import shared_file
    from edmps_drake.learning import learn_from_demonstrations
    from edmps_drake.metrics import evaluate
    from edmps_drake.mocap import hand_cluster, load_vicon_csv
    from edmps_drake.mocap.pipeline import demonstration_from_markers

    mp = MovementPrimitivesMethod()
    rows = []
    for subject, side in UE_ADL_GROUPS[:1] if quick else UE_ADL_GROUPS:
        try:
            files = [shared_file("vicon_ue_adl", f"{subject}D{side}{i}.csv") for i in range(1, 6)]
        except FileNotFoundError as error:
            print(f"UE-ADL skipped: {error}")
            return rows
        demos = [demonstration_from_markers(load_vicon_csv(f), hand_cluster(side)) for f in files]
        for k, held in enumerate(demos):
            train = [d for j, d in enumerate(demos) if j != k]
            name = f"{subject}D{side}{k + 1}"
            goal, start = held.goal_pose, held.start_pose
            pcc, tau = {}, {}
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                try:
                    skill = learn_from_demonstrations(train, **learn_kwargs)
                    out = up_to(skill.generalize(goal, start, duration=held.duration), held.duration)
                except Exception as error:
                    rows.append(HeldOut(name, {}, {}, Counter(), f"{type(error).__name__}: {error}"))
                    continue
            frame = skill.reference_quaternion
            demo0 = train[0]
            demo0 = PoseTrajectory(demo0.t - demo0.t[0], demo0.position, demo0.quaternion)
            mp_out = mp.rollout(mp.fit(gc.Case(name, demo0)), start, goal, held.duration)
            for label, traj in (("EDMP", out), ("mp", mp_out)):
                pcc[label] = (evaluate(held, traj).pcc_c, evaluate(held, traj, frame_quaternion=frame).pcc_c[3])
                tau[label] = error_at(traj, held.duration, goal)
            first = f"{caught[0].category.__name__}: {caught[0].message}" if caught else ""
            rows.append(HeldOut(name, pcc, tau, Counter(w.category.__name__ for w in caught), message=first))
    return rows


def _passes(pcc: np.ndarray) -> bool:
    finite = pcc[np.isfinite(pcc)]
    return bool(finite.size) and bool(np.all(finite >= 0.9))


# -- formatting ----------------------------------------------------------------------------------------
def _cell(x: float, width: int = 7) -> str:
    if not np.isfinite(x):
        return f"{'n/a':>{width}s}"
    return f"{x:{width}.3f}" if abs(x) < 1e3 else f"{x:{width}.3g}"


HEADERS = (
    ("repro °", "repro_deg"),
    ("repro mm", "repro_mm"),
    ("at τ °", "tau_deg"),
    ("at τ mm", "tau_mm"),
    ("after τ °", "post_deg"),
    ("after τ mm", "post_mm"),
    ("path× rot", "path_rot"),
    ("path× pos", "path_pos"),
    ("peak× rot", "peak_rot"),
    ("peak× pos", "peak_pos"),
)


def format_table(rows: list[Row]) -> str:
    """One line per row: every figure as EDMP | mp, then EDMP's warnings and errors."""
    width = max([len(r.name) for r in rows] + [10])
    head1 = f"{'':{width}s} {'n':>3s}" + "".join(f" | {h:^15s}" for h, _ in HEADERS) + " | EDMP warnings, errors"
    head2 = f"{'':{width}s} {'':>3s}" + " | ".join([""] + [f"{'EDMP':>7s} {'mp':>7s}"] * len(HEADERS)) + " |"
    lines = [head1, head2]
    for row in rows:
        e, m = row.scores["EDMP"], row.scores.get("mp", Score())
        cells = "".join(f" | {_cell(e.values[key])} {_cell(m.values[key])}" for _, key in HEADERS)
        extra = ", ".join(f"{name}×{n}" for name, n in sorted(e.warnings.items())) or "-"
        if e.errors:
            extra += f"; {len(e.errors)} error(s)"
        if m.errors:
            extra += f"; mp {len(m.errors)} error(s)"
        lines.append(f"{row.name:{width}s} {e.n_demos:3d}{cells} | {extra}")
    return "\n".join(lines)


def bar_checks(rows: list[Row]) -> list[tuple[str, str, float, float, bool, str]]:
    """(row, bar, EDMP value, limit, passed, where the worst value is) for every bar that applies to a row."""
    checks = []
    for row in rows:
        e, m = row.scores["EDMP"], row.scores.get("mp", Score())

        def add(bar, metric, limit):
            value = e.values[metric]
            checks.append(
                (row.name, bar, value, limit, bool(np.isfinite(value) and value <= limit), e.where.get(metric, ""))
            )

        if row.name.startswith(("lasa_s2", "rlasa_uq")):
            add("repro max orientation error <= 1.0°", "repro_deg", 1.0)
        if row.name.startswith("long_robot"):
            add("repro orientation <= 0.8x mp's", "repro_deg", 0.8 * m.values["repro_deg"])
        add("at τ <= 0.05°", "tau_deg", 0.05)
        add("at τ <= 0.1 mm", "tau_mm", 0.1)
        add("path ratio rot <= 1.2x mp's worst", "path_rot", 1.2 * m.values["path_rot"])
        if np.isfinite(m.values["path_pos"]):
            add("path ratio pos <= 1.2x mp's worst", "path_pos", 1.2 * m.values["path_pos"])
        add("peak step rot <= 10x demo's", "peak_rot", 10.0)
        if np.isfinite(m.values["peak_pos"]):
            add("peak step pos <= 10x demo's", "peak_pos", 10.0)
        if e.errors:
            checks.append((row.name, "no exception", float(len(e.errors)), 0.0, False, e.errors[0][:120]))
    return checks


def format_bars(checks, rows: list[Row] | None = None) -> str:
    """The failing bars; with ``rows``, also reproductions above 1° where the issue sets no bar (notes)."""
    failed = [c for c in checks if not c[4]]
    lines = [f"bars: {len(checks) - len(failed)} of {len(checks)} pass; failing (EDMP value, limit, worst at):"]
    width = max([len(c[0]) for c in failed] + [10])
    for name, bar, value, limit, _, where in failed:
        lines.append(f"  FAIL {name:{width}s} {bar:34s} {value:9.4g} {limit:9.4g}  {where}")
    barred = {c[0] for c in checks if c[1].startswith("repro")}
    for row in rows or ():
        e = row.scores["EDMP"]
        if row.name not in barred and e.values["repro_deg"] > 1.0:
            lines.append(
                f"  note (no issue bar) {row.name}: reproduction {e.values['repro_deg']:.4g}° > 1° "
                f"(mp {row.scores['mp'].values['repro_deg']:.4g}°) at {e.where.get('repro_deg', '')}"
            )
        if row.ends_at_rest and (e.values["post_deg"] > 0.05 or e.values["post_mm"] > 0.1):
            lines.append(
                f"  note (no issue bar) {row.name}: its demos end at rest, yet the reproduction leaves the "
                f"goal after τ by {e.values['post_deg']:.3g}° / {e.values['post_mm']:.3g} mm"
            )
    return "\n".join(lines)


def format_ue_adl(rows: list[HeldOut]) -> tuple[str, bool]:
    """The held-out table and the count lines; also whether EDMP meets the bar (world and skill frame)."""
    lines = [
        f"{'held out':10s} | {'EDMP PCCc x, y, z, θ (world) | θ skill':>42s} | "
        f"{'mp PCCc x, y, z, θ (world) | θ skill':>40s} | at τ °, mm EDMP | mp"
    ]
    counts = Counter()
    for r in rows:
        if r.error:
            lines.append(f"{r.name:10s} | EDMP error: {r.error}")
            continue
        cells = []
        for label in ("EDMP", "mp"):
            world, skill = r.pcc[label]
            counts[label, "world"] += _passes(world)
            counts[label, "skill"] += _passes(np.append(world[:3], skill))
            cells.append("".join(_cell(x, 7) for x in world) + " |" + _cell(skill, 7))
        tau = "  ".join(f"{r.tau[k][0]:6.2f} {r.tau[k][1]:6.2f}" for k in ("EDMP", "mp"))
        warn = ", ".join(f"{k}×{n}" for k, n in r.warnings.items())
        lines.append(f"{r.name:10s} | {cells[0]:>42s} | {cells[1]:>40s} | {tau} {warn}")
    for r in rows:
        if r.message:
            lines.append(f"  {r.name} warned: {' '.join(r.message.split())[:200]}")
    n = len(rows)
    need = math.ceil(UE_ADL_FRACTION * n)
    measured = [r for r in rows if not r.error]
    worst = [max([r.tau["EDMP"][j] for r in measured], default=np.nan) for j in (0, 1)]
    ok = bool(measured) and worst[0] <= 0.05 and worst[1] <= 0.1
    lines.append(
        f"EDMP at τ, worst over the held-out goals: {_cell(worst[0]).strip()}° (bar 0.05), "
        f"{_cell(worst[1]).strip()} mm (bar 0.1): {'PASS' if ok else 'FAIL'}"
    )
    for frame in ("world", "skill"):
        e, m = counts["EDMP", frame], counts["mp", frame]
        verdict = f"bar >= {need} of {n}: {'PASS' if e >= need else 'FAIL'}" if frame == "world" else "(no bar)"
        ok &= frame != "world" or e >= need
        lines.append(
            f"all PCCc >= 0.9 ({frame} frame{'' if frame == 'world' else ' for θ'}): EDMP {e} of {n}, "
            f"mp (one demo) {m} of {n}; {verdict}"
        )
    return "\n".join(lines), ok


def ue_adl_counts(rows: list[HeldOut]) -> tuple[int, int, int]:
    """(EDMP trials with all PCCc >= 0.9 in the world frame, the same with θ in the skill frame, trials)."""
    good = [r for r in rows if not r.error]
    world = sum(_passes(r.pcc["EDMP"][0]) for r in good)
    skill = sum(_passes(np.append(r.pcc["EDMP"][0][:3], r.pcc["EDMP"][1])) for r in good)
    return world, skill, len(rows)


def _finite(x):
    x = float(x)
    return x if np.isfinite(x) else None


def write_json(path: str, rows: list[Row], checks, held: list[HeldOut]) -> None:
    """Every figure of the run as JSON (NaN as null), for scripts that compare runs."""
    import json

    data = {
        "rows": {
            row.name: {
                label: {
                    "values": {k: _finite(v) for k, v in score.values.items()},
                    "where": score.where,
                    "warnings": dict(score.warnings),
                    "errors": score.errors,
                    "n_demos": score.n_demos,
                }
                for label, score in row.scores.items()
            }
            for row in rows
        },
        "bars": [
            {"row": c[0], "bar": c[1], "value": _finite(c[2]), "limit": _finite(c[3]), "passed": c[4], "where": c[5]}
            for c in checks
        ],
        "ue_adl": [
            {
                "trial": r.name,
                "error": r.error,
                "pcc_c_world": {k: [_finite(x) for x in v[0]] for k, v in r.pcc.items()},
                "pcc_theta_skill": {k: _finite(v[1]) for k, v in r.pcc.items()},
                "at_tau_deg_mm": {k: [_finite(x) for x in v] for k, v in r.tau.items()},
            }
            for r in held
        ],
    }
    Path(path).write_text(json.dumps(data, indent=1, ensure_ascii=False))


def _parse_params(items: list[str]) -> dict:
    """``NAME=VALUE`` strings -> dict, VALUE as JSON where it parses, else the string."""
    import json

    params = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name:
            raise SystemExit(f"--edmp-param must be NAME=VALUE; got {item!r}")
        try:
            params[name] = json.loads(value)
        except json.JSONDecodeError:
            params[name] = value
    return params


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--quick",
        action="store_true",
        help="a subset (two shapes per shared family, one long demo, one UE-ADL group), well under a minute",
    )
    parser.add_argument("--check", action="store_true", help="exit 1 if a bar fails")
    parser.add_argument(
        "--stress",
        action="store_true",
        help="also run stress rows beyond the issue's "
        "families: turned LASA shapes, 14 more long demos, every generator at seeds 1-3",
    )
    parser.add_argument(
        "--json", metavar="PATH", help="also write every row's figures, the bars and the UE-ADL rows to this JSON file"
    )
    parser.add_argument(
        "--edmp-param",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="an EDMP constructor argument for every fit, VALUE read as JSON where it parses "
        "(e.g. axis_system='\"paper\"' or end_velocity=rest); repeatable",
    )
    parser.add_argument(
        "--goal-frame",
        choices=("world", "goal"),
        default="world",
        help="turn the new goals about world axes (R ⊗ q_goal, default) or about the goal "
        "frame's own axes (q_goal ⊗ R)",
    )
    parser.add_argument(
        "--families",
        action="append",
        default=[],
        choices=("timing", "starts"),
        help="also run these families: timing (pauses, jitter, long robot demos: "
        "families_timing.py), starts (new starts 0.2-1 m away: families_starts.py); "
        "repeatable",
    )
    args = parser.parse_args(argv)
    try:
        MovementPrimitivesMethod()
    except ImportError:
        print("movement_primitives is not installed: pip install -e '.[bench]'", file=sys.stderr)
        return 2

    t0 = time.perf_counter()
    cases = all_cases(args.quick) + (stress_cases() if args.stress else [])
    edmp_params = _parse_params(args.edmp_param)
    rows = run_rows(cases, [EdmpMethod(**edmp_params), MovementPrimitivesMethod()], goal_frame=args.goal_frame)
    if edmp_params:
        print(f"EDMP extra parameters: {edmp_params} (the UE-ADL table uses learn_from_demonstrations' defaults)")
    print(
        f"bench_generalization{' --quick' if args.quick else ''}: worst figure per row over its demos, "
        "EDMP | movement_primitives CartesianDMP (25 weights)"
    )
    turned = (
        "in the world frame (q = R ⊗ q_goal)"
        if args.goal_frame == "world"
        else "in the goal's own frame (q = q_goal ⊗ R)"
    )
    print(f"new goals: 20/45/90/150/200° about seeded axes {turned}, position +2-5 cm where the row has positions")
    print("EDMP with its defaults (reference_quaternion='auto') on every case")
    print(format_table(rows))
    checks = bar_checks(rows)
    print()
    print(format_bars(checks, rows))
    messages = [(row.name, key, text) for row in rows for key, text in row.scores["EDMP"].messages.items()]
    if messages:
        print("EDMP warnings, the first message per row and kind:")
        for name, key, text in messages:
            print(f"  {name}: {key}: {' '.join(text.split())[:200]}")
    print()
    print("UE-ADL leave-one-trial-out (EDMP: learn_from_demonstrations on 4 trials; mp: the first of the 4)")
    held = ue_adl_rows(args.quick)
    ue_ok = True
    if held:
        text, ue_ok = format_ue_adl(held)
        print(text)
        world, skill, n = ue_adl_counts(ue_adl_rows(args.quick, align=True))
        print(
            f"with DTW alignment (learn_from_demonstrations(align=True)): EDMP {world} of {n} (world frame), "
            f"{skill} of {n} (θ in the skill frame)"
        )
    if "timing" in args.families:
        import families_timing

        text, timing_ok, _ = families_timing.report(args.quick)
        print("\n" + text)
        ue_ok &= timing_ok  # judged on the default EDMP (pauses='remove'), as every row here
    import families_merge  # issue 14: leave-one-out over one task's demos from starts up to 1 m apart

    merge_folds = families_merge.run(args.quick)
    print("\n" + families_merge.format_report(merge_folds))
    ue_ok &= all(ok for _, ok, _ in families_merge.bars(merge_folds))
    if "starts" in args.families:
        import families_starts  # one demo generalized to new starts 0.2-1 m away (issue 14)

        text, starts_ok = families_starts.bench_row(seeds=(0, 1) if args.quick else (0, 1, 2))
        print("\n" + text)
        ue_ok &= starts_ok
    if args.json:
        write_json(args.json, rows, checks, held)
    print(f"\n(total {time.perf_counter() - t0:.0f} s wall, measured under load)")
    failed = any(not c[4] for c in checks) or not ue_ok
    return 1 if (args.check and failed) else 0


if __name__ == "__main__":
    raise SystemExit(main())
