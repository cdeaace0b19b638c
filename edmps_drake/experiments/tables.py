"""The paper's Tables 2 and 3: every model's indicators on R, G1-G3 and their average, per case.

Each model of :data:`~.models.MODEL_LABELS` (read when the stage runs, so a
model added there is scored too) is fitted on the case's reference (the
learned mean; EDMP as published on its own GMR mean,
``ExperimentCase.reference_for``; EDMP with θ and v relative to the skill's
q_ref, the frame they are scored in: :func:`fit_model`) and generalized from the reference's start
to each row's goal (R: the demonstrated goal; G1-G3: the pick-up scene's
other bottles) over the demonstrated duration, on the reference's own time
step; :func:`edmps_drake.metrics.evaluate` scores it against the reference,
with θ and v in the frame the skill learned them in.

The tables follow the paper's numbering, columns and definitions (Eq. 28-32):

- **Table 2**, the orientation: angle θ (APE in degrees, RPE, PCCc) and axis
  v (AAE in degrees, one PCCr), then two diagnostics of the axis path not in
  the paper: its arc length on S² and the commanded travel (the geodesic from
  the start axis to the goal axis), both in degrees. They tell a path that
  shrinks with the commanded travel from one that keeps the demonstrated
  excursion.
- **Table 3**, the positions: APE (mm), RPE and PCCc per axis x, y, z.

RPE is the paper's dimensionless ratio. Each case's table ends with a
**paper** row, the published Avg (:mod:`.published`), beside the models'
Avg; it is the paper's own demonstration and goals, a reference point rather
than a like-for-like comparison. ``table_project.*`` holds the project's
earlier variants of the indicators (signed η, RPE over the commanded
displacement, PCCr per coordinate), labelled as not the paper's.

**Avg** is the mean over R-G3 of the rows that have a number: a coefficient
of a still coordinate is NaN (``n/a``, see :mod:`edmps_drake.metrics`) and is
skipped (NaN only when every row is); an Avg over fewer than four rows is
marked ``†`` in the Markdown.
"""

from __future__ import annotations

import csv
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional, Sequence

import numpy as np

from .._atomic import atomic_open, write_text
from .. import metrics
from ..math import quaternion as quat
from ..math import sphere
from ..trajectory import PoseTrajectory
from . import models, published
from .cases import ROWS, ExperimentCase
from .context import ExperimentContext
from .models import (
    EDMP_TANGENT,
    KOUTRAS,
    KOUTRAS_GLOBAL,
    MOVEMENT_PRIMITIVES,
    MOVEMENT_PRIMITIVES_SMOOTH,
    UDE,
    make_model,
)
from .section import Section

AVG = "Avg"
KEYS = ("case", "model", "row")
#: Per-row entries that are not indicators (the warning classes a generalization raised).
_NOT_INDICATORS = KEYS + ("warnings",)
#: The row of each case's tables that carries the paper's published Avg.
PAPER_MODEL = f"paper ({published.CITATION}, published)"
QUATERNION_DMPS = (UDE, KOUTRAS, KOUTRAS_GLOBAL)
_DEG = float(np.degrees(1.0))
#: Marks a published value whose unit the paper prints oddly (published.UNIT_AS_PRINTED).
AS_PRINTED = "‡"


@dataclass(frozen=True)
class Column:
    """One indicator column: CSV name (with its unit), Markdown header, value from Indicators, print format."""

    name: str
    header: str
    value: Callable[[metrics.Indicators], float]
    fmt: str


def _position(i: int) -> tuple[Column, Column, Column]:
    a = "xyz"[i]
    return (
        Column(f"ape_{a}_mm", f"APE {a} (mm)", lambda r, i=i: r.ape[i] * 1e3, ".4f"),
        Column(f"rpe_{a}", f"RPE {a}", lambda r, i=i: r.rpe[i], ".4f"),
        Column(f"pccc_{a}", f"PCCc {a}", lambda r, i=i: r.pcc_c[i], ".4f"),
    )


#: Table 2 (the paper's): θ APE (deg), RPE, PCCc; AAE (deg), PCCr (one coefficient).
TABLE2 = (
    Column("ape_theta_deg", "APE θ (deg)", lambda r: r.ape[3] * _DEG, ".4f"),
    Column("rpe_theta", "RPE θ", lambda r: r.rpe[3], ".4f"),
    Column("pccc_theta", "PCCc θ", lambda r: r.pcc_c[3], ".4f"),
    Column("aae_deg", "AAE (deg)", lambda r: r.aae * _DEG, ".4f"),
    Column("pccr", "PCCr", lambda r: r.pcc_r[0], ".4f"),
)
_PER_AXIS = [_position(i) for i in range(3)]
#: Table 3 (the paper's): APE x, y, z (mm); RPE x, y, z; PCCc x, y, z.
TABLE3 = tuple(group[k] for k in range(3) for group in _PER_AXIS)
#: Table 2's diagnostics of the axis path (module doc), filled by :func:`path_diagnostics`.
DIAGNOSTICS = (("axis_arc_deg", "axis arc (deg)", ".2f"), ("axis_travel_deg", "axis travel (deg)", ".2f"))
#: The project's variants (metrics ``definitions="project"``), scored beside the paper's: not the paper's.
_COORDINATES = (("x", "x"), ("y", "y"), ("z", "z"), ("theta", "θ"))
PROJECT = (
    *(
        Column(f"rpe_{a}_displacement", f"RPE {label} / displacement", lambda r, i=i: r.rpe[i], ".4f")
        for i, (a, label) in enumerate(_COORDINATES)
    ),
    *(
        Column(f"pccc_{a}_signed_eta", f"PCCc {label}, signed η", lambda r, i=i: r.pcc_c[i], ".4f")
        for i, (a, label) in enumerate(_COORDINATES)
    ),
    *(Column(f"pccr_{a}", f"PCCr {a}", lambda r, j=j: r.pcc_r[j], ".4f") for j, a in enumerate("xyz")),
)
PROJECT_LABEL = metrics.DEFINITION_LABELS[metrics.PROJECT]


def path_diagnostics(
    reference: PoseTrajectory, generalized: PoseTrajectory, goal_quaternion: np.ndarray, frame_quaternion: np.ndarray
) -> dict[str, float]:
    """Arc length of the generalized axis path and the start-to-goal axis travel (deg); signed η_θ; |θ|'s range.

    The signed η_θ = (θ_g - θ_0) / (θ_ref(τ) - θ_ref(0)): negative when the
    goal's θ change runs opposite to the demonstrated one (the paper's η is its
    absolute value). θ and v are taken on the reference's branch as
    ``metrics.evaluate`` does.
    """
    ref, gen = reference.relative_to(frame_quaternion), generalized.relative_to(frame_quaternion)
    q_goal = quat.multiply(quat.conjugate(np.asarray(frame_quaternion, float)), goal_quaternion)
    theta_g, axis_g = quat.to_angle_axis_near(q_goal, ref.quaternion[-1], ref.angle[-1], ref.axis[-1])
    # The arc length does not depend on the (θ, v) / (-θ, -v) branch; the travel does, so start on the goal's.
    start_axis = gen.axis[0] if gen.axis[-1] @ axis_g >= 0.0 else -gen.axis[0]
    arc = float(np.sum(sphere.geodesic_distance(gen.axis[1:], gen.axis[:-1])))
    demonstrated = ref.angle[-1] - ref.angle[0]
    eta = (theta_g - ref.angle[0]) / demonstrated if abs(demonstrated) > 1e-9 else np.nan
    return {
        "axis_arc_deg": arc * _DEG,
        "axis_travel_deg": float(sphere.geodesic_distance(start_axis, axis_g)) * _DEG,
        "eta_theta": float(eta),
        "theta_min_deg": float(np.abs(gen.angle).min() * _DEG),
        "theta_max_deg": float(np.abs(gen.angle).max() * _DEG),
    }


def fit_model(label: str, case: ExperimentCase, edmp_reference: str = "skill"):
    """The model of ``label`` fitted on the case's reference (:meth:`ExperimentCase.fit_model`).

    ``edmp_reference="skill"`` (the tables): EDMP learns θ and v in the
    frame they are scored in. ``"auto"``: the library's own choice, kept for
    the frame diagnostic (θ and v scored in another frame than the one
    learned are not the model's).
    """
    if edmp_reference not in ("skill", "auto"):
        raise ValueError(f"edmp_reference must be 'skill' or 'auto'; got {edmp_reference!r}")
    if label in models.EDMP_LABELS and edmp_reference == "auto":
        return make_model(label).fit(case.reference)
    return case.fit_model(label)


def model_labels() -> tuple[str, ...]:
    """The models the tables score: whatever :data:`.models.MODEL_LABELS` lists when asked."""
    return tuple(models.MODEL_LABELS)


def edmp_labels(labels: Sequence[str]) -> list[str]:
    """The EDMP variants among ``labels`` (those the models module files as EDMP, or named so)."""
    return [label for label in labels if label in models.EDMP_LABELS or label.startswith("EDMP")]


def score_case(
    case: ExperimentCase, labels: Optional[Sequence[str]] = None, edmp_reference: str = "skill"
) -> list[dict]:
    """One dict per model × row (R, G1-G3): the keys, Table 2's and 3's columns, the project's variants
    (:data:`PROJECT`) and the diagnostics. ``labels`` None: :func:`model_labels`."""
    rows = []
    for label in model_labels() if labels is None else labels:
        # EDMP as published has its own reference (the paper's GMR mean): cases.ExperimentCase.reference_for.
        reference = case.reference_for(label)
        dt = float(np.median(np.diff(reference.t)))
        model = fit_model(label, case, edmp_reference)
        for row in ROWS:
            goal = case.goals_for(label)[row]
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                out = model.generalize(goal, reference.start_pose, reference.duration, dt)
            paper, project = (
                metrics.evaluate(reference, out, goal_pose=goal, frame_quaternion=case.frame_quaternion, definitions=d)
                for d in (metrics.PAPER, metrics.PROJECT)
            )
            record = {"case": case.name, "model": label, "row": row}
            record.update({c.name: float(c.value(paper)) for c in TABLE2 + TABLE3})
            record.update({c.name: float(c.value(project)) for c in PROJECT})
            record.update(path_diagnostics(reference, out, goal[1], case.frame_quaternion))
            # The generalization's warnings belong to the table's text, not to the console of the run.
            record["warnings"] = sorted({w.category.__name__ for w in caught})
            rows.append(record)
    return rows


def warnings_text(rows: Sequence[dict]) -> list[str]:
    """One sentence per case naming the models whose generalizations warned, by warning class and rows."""
    text = []
    for case in dict.fromkeys(r["case"] for r in rows):
        named: dict[tuple[str, str], list[str]] = {}
        for r in rows:
            if r["case"] == case:
                for name in r.get("warnings", ()):
                    named.setdefault((r["model"], name), []).append(r["row"])
        if named:
            listed = "; ".join(f"{model}: {name} on {', '.join(where)}" for (model, name), where in named.items())
            text.append(f"{case}: generalizations that warned (by warning class, rows): {listed}.")
        else:
            text.append(f"{case}: no generalization of any model warned.")
    return text


def with_averages(rows: Sequence[dict]) -> list[dict]:
    """``rows`` with an Avg row after each case × model: the NaN-skipping mean of its R-G3 rows."""
    out = []
    groups: dict[tuple, list[dict]] = {}
    for row in rows:
        groups.setdefault((row["case"], row["model"]), []).append(row)
    for (case, model), members in groups.items():
        avg = {"case": case, "model": model, "row": AVG}
        for name in members[0]:
            if name not in _NOT_INDICATORS:
                values = np.array([m[name] for m in members], dtype=float)
                avg[name] = float(np.nanmean(values)) if np.isfinite(values).any() else float("nan")
        out += list(members) + [avg]
    return out


def with_paper_rows(rows: Sequence[dict]) -> list[dict]:
    """``rows`` with, after each case's rows, the paper's published Avg (:data:`PAPER_MODEL`); NaN where the
    paper has no such column (the diagnostics, the project's variants)."""
    names = [n for n in rows[0] if n not in _NOT_INDICATORS] if rows else []
    out = []
    for case in dict.fromkeys(r["case"] for r in rows):
        out += [r for r in rows if r["case"] == case]
        values = {**published.TABLE2[AVG], **published.TABLE3[AVG]}
        out.append({"case": case, "model": PAPER_MODEL, "row": AVG, **{n: float(values.get(n, np.nan)) for n in names}})
    return out


def _columns(table: int | str) -> list[tuple[str, str, str]]:
    """(CSV name, Markdown header, format) of Table 2 or 3, or of the project's variants (``"project"``)."""
    if table == 2:
        return [(c.name, c.header, c.fmt) for c in TABLE2] + list(DIAGNOSTICS)
    if table == 3:
        return [(c.name, c.header, c.fmt) for c in TABLE3]
    if table == "project":
        return [(c.name, c.header, c.fmt) for c in PROJECT]
    raise ValueError(f"table must be 2, 3 or 'project'; got {table!r}")


def write_csv(rows: Sequence[dict], table: int | str, path: Path) -> Path:
    """Tidy CSV: case, model, row, then one column per indicator (unit in the name); NaN as empty."""
    names = [name for name, _, _ in _columns(table)]
    with atomic_open(path) as handle:
        writer = csv.writer(handle)
        writer.writerow(list(KEYS) + names)
        for row in rows:
            writer.writerow(
                [row[k] for k in KEYS] + ["" if not np.isfinite(row[n]) else repr(float(row[n])) for n in names]
            )
    return path


def _cell(value: float, fmt: str, mark: str = "") -> str:
    if not np.isfinite(value):
        return "n/a"
    return f"{value:{fmt}}" + mark


def markdown(rows: Sequence[dict], table: int | str, case: Optional[str] = None, only: Optional[str] = None) -> str:
    """The paper's layout: rows R, G1-G3, Avg per model (and the paper's row), n/a for still coordinates.

    ``case`` None: every case, with a Case column. ``only``: just the rows of that label (e.g. ``"Avg"``).
    """
    columns = _columns(table)
    members = [r for r in rows if (case is None or r["case"] == case) and (only is None or r["row"] == only)]
    lead = ["Case", "Model", "Row"] if case is None else ["Model", "Row"]
    lines = [
        "| " + " | ".join(lead + [h for _, h, _ in columns]) + " |",
        "|" + "---|" * len(lead) + "---:|" * len(columns),
    ]
    for row in members:
        same = [m for m in rows if m["case"] == row["case"] and m["model"] == row["model"] and m["row"] != AVG]
        cells = []
        for name, _, fmt in columns:
            partial = row["row"] == AVG and sum(np.isfinite(m[name]) for m in same) < len(same)
            odd = row["model"] == PAPER_MODEL and name in published.UNIT_AS_PRINTED
            cells.append(_cell(row[name], fmt, "†" if partial else AS_PRINTED if odd else ""))
        keys = [row["case"], row["model"], row["row"]] if case is None else [row["model"], row["row"]]
        lines.append("| " + " | ".join(keys + cells) + " |")
    return "\n".join(lines)


# -- the wins/losses statement, generated from the numbers (the paper's definitions) ------------------

#: (name, columns averaged, lower is better, tie tolerance, unit, format) of each indicator group.
GROUPS = (
    ("position APE", ("ape_x_mm", "ape_y_mm", "ape_z_mm"), True, 0.01, " mm", ".3f"),
    ("θ APE", ("ape_theta_deg",), True, 0.01, "°", ".3f"),
    ("AAE", ("aae_deg",), True, 0.01, "°", ".3f"),
    ("position RPE", ("rpe_x", "rpe_y", "rpe_z"), True, 1e-4, "", ".4f"),
    ("θ RPE", ("rpe_theta",), True, 1e-4, "", ".4f"),
    ("position PCCc", ("pccc_x", "pccc_y", "pccc_z"), False, 0.005, "", ".3f"),
    ("θ PCCc", ("pccc_theta",), False, 0.005, "", ".3f"),
    ("PCCr", ("pccr",), False, 0.005, "", ".3f"),
)


def group_value(row: dict, columns: Sequence[str]) -> float:
    values = np.array([row[c] for c in columns], dtype=float)
    return float(np.nanmean(values)) if np.isfinite(values).any() else float("nan")


def _fmt(value: float, unit: str, fmt: str = ".3f") -> str:
    return "n/a" if not np.isfinite(value) else f"{value:{fmt}}{unit}"


def compare(ours: float, theirs: float, lower: bool, tolerance: float) -> str:
    """ "win", "tie" or "loss" of ``ours`` against ``theirs`` (NaN on either side: "n/a")."""
    if not (np.isfinite(ours) and np.isfinite(theirs)):
        return "n/a"
    if abs(ours - theirs) <= tolerance:
        return "tie"
    return "win" if (ours < theirs) == lower else "loss"


def _best_worst(averages: dict[str, dict], columns, lower: bool, tolerance: float, unit: str, fmt: str) -> str:
    values = {label: group_value(row, columns) for label, row in averages.items()}
    finite = {k: v for k, v in values.items() if np.isfinite(v)}
    if not finite:
        return "n/a for every model"
    best = min(finite.values()) if lower else max(finite.values())
    worst = max(finite.values()) if lower else min(finite.values())
    tied_best = [k for k, v in finite.items() if abs(v - best) <= tolerance]
    tied_worst = [k for k, v in finite.items() if abs(v - worst) <= tolerance]
    if len(tied_best) == len(finite):
        return f"all models tie ({_fmt(best, unit, fmt)})"
    return (
        f"best {_who(tied_best, finite)} ({_fmt(best, unit, fmt)}), "
        f"worst {_who(tied_worst, finite)} ({_fmt(worst, unit, fmt)})"
    )


def _who(labels: Sequence[str], every: Sequence[str]) -> str:
    """``labels`` by name, or as "all but ..." when that is shorter."""
    rest = [k for k in every if k not in labels]
    if len(labels) > 2 and len(rest) < len(labels):
        return "all but " + ", ".join(rest)
    return ", ".join(labels)


def _verdicts(averages: dict[str, dict], ours: str, others: Sequence[str]) -> dict[str, list[str]]:
    """Indicator groups by verdict of ``ours`` against the best of ``others`` per group."""
    verdicts: dict[str, list[str]] = {"win": [], "tie": [], "loss": [], "n/a": []}
    for name, columns, lower, tolerance, unit, fmt in GROUPS:
        mine = group_value(averages[ours], columns)
        theirs = [group_value(averages[o], columns) for o in others]
        theirs = [v for v in theirs if np.isfinite(v)]
        best = (min(theirs) if lower else max(theirs)) if theirs else float("nan")
        verdict = compare(mine, best, lower, tolerance)
        detail = name if verdict == "tie" else f"{name} ({_fmt(mine, unit, fmt)} vs {_fmt(best, unit, fmt)})"
        if len(columns) > 1:
            # A group mean can hide a split between the axes: name the axes that disagree with it.
            per_axis = {}
            for column in columns:
                theirs_c = [averages[o][column] for o in others if np.isfinite(averages[o][column])]
                best_c = (min(theirs_c) if lower else max(theirs_c)) if theirs_c else float("nan")
                per_axis[column] = compare(averages[ours][column], best_c, lower, tolerance)
            if set(per_axis.values()) != {verdict}:
                detail += " [per axis: " + ", ".join(f"{c.split('_')[1]} {v}" for c, v in per_axis.items()) + "]"
        verdicts[verdict].append(detail)
    return verdicts


def _verdict_text(verdicts: dict[str, list[str]]) -> str:
    parts = [
        f"{word} on {', '.join(verdicts[key])}"
        for key, word in (("win", "wins"), ("tie", "ties"), ("loss", "loses"))
        if verdicts[key]
    ]
    return "; ".join(parts) if parts else "no indicator to compare"


def summary(rows: Sequence[dict], case: str) -> list[str]:
    """Paragraphs, from the Avg rows of ``case`` (the paper's definitions): best/worst per indicator group,
    each EDMP variant's wins and losses, and its Avg beside the paper's published one."""
    averages = {r["model"]: r for r in rows if r["case"] == case and r["row"] == AVG and r["model"] != PAPER_MODEL}
    text = [
        f"{case}, Avg over R-G3 per indicator group, by the paper's definitions (ties within 0.01 mm or "
        "0.01° for APE and AAE, 0.0001 for RPE, 0.005 for the PCCs): "
        + "; ".join(
            f"{name}: {_best_worst(averages, columns, lower, tolerance, unit, fmt)}"
            for name, columns, lower, tolerance, unit, fmt in GROUPS
        )
        + "."
    ]
    for label in edmp_labels(list(averages)):
        against_q = _verdicts(averages, label, [q for q in QUATERNION_DMPS if q in averages])
        sentence = f"{case}: {label} against the better of the quaternion DMPs per group {_verdict_text(against_q)}"
        for mp_label, name in (
            (MOVEMENT_PRIMITIVES, "movement_primitives"),
            (MOVEMENT_PRIMITIVES_SMOOTH, "movement_primitives with smooth scaling"),
        ):
            if mp_label in averages:
                sentence += f"; against {name} it {_verdict_text(_verdicts(averages, label, [mp_label]))}"
        text.append(sentence + ".")
        text.append(beside_paper(averages[label], case, label))
    return text


#: (name, column, unit, format) of the indicators set beside the published Avg.
_BESIDE = (
    ("θ APE", "ape_theta_deg", "°", ".4f"),
    ("θ RPE", "rpe_theta", "", ".4f"),
    ("θ PCCc", "pccc_theta", "", ".4f"),
    ("AAE", "aae_deg", "°", ".4f"),
    ("PCCr", "pccr", "", ".4f"),
    *((f"APE {a}", f"ape_{a}_mm", " mm", ".4f") for a in "xyz"),
    *((f"RPE {a}", f"rpe_{a}", "", ".4f") for a in "xyz"),
    *((f"PCCc {a}", f"pccc_{a}", "", ".4f") for a in "xyz"),
)


def satisfactory_by_sec_2_4(row: dict) -> dict[str, bool]:
    """Which of Sec. 2.4's bars an Avg ``row`` meets: RPE < 0.005 (each of x, y, z, θ), θ APE and AAE within 5°,
    PCCc (x, y, z, θ) and PCCr above 0.8. NaN (a still coordinate) is not judged (reported True)."""

    def ok(value, good):
        return (not np.isfinite(value)) or bool(good(value))

    bars = {f"RPE {a}": ok(row[f"rpe_{a}"], lambda v: v < published.SEC2C_RPE_MAX) for a in ("x", "y", "z", "theta")}
    bars["θ APE"] = ok(row["ape_theta_deg"], lambda v: v <= published.SEC2C_APE_MAX_DEG)
    bars["AAE"] = ok(row["aae_deg"], lambda v: v <= published.SEC2C_APE_MAX_DEG)
    bars.update(
        {f"PCCc {a}": ok(row[f"pccc_{a}"], lambda v: v > published.SEC2C_PCC_MIN) for a in ("x", "y", "z", "theta")}
    )
    bars["PCCr"] = ok(row["pccr"], lambda v: v > published.SEC2C_PCC_MIN)
    return {name.replace("theta", "θ"): good for name, good in bars.items()}


def beside_paper(avg: dict, case: str, label: str) -> str:
    """``label``'s Avg beside the paper's published one, and which of Sec. 2.4's bars each misses."""
    paper = {**published.TABLE2[AVG], **published.TABLE3[AVG]}
    pairs = ", ".join(
        f"{name} {_fmt(avg[column], unit, fmt)} vs "
        + (
            f"{paper[column]:{fmt}}{AS_PRINTED}"
            if column in published.UNIT_AS_PRINTED
            else _fmt(paper[column], unit, fmt)
        )
        for name, column, unit, fmt in _BESIDE
    )
    missed = [name for name, good in satisfactory_by_sec_2_4(avg).items() if not good]
    paper_missed = [name for name, good in satisfactory_by_sec_2_4(paper).items() if not good]

    def misses(names):
        return "meets every bar" if not names else "misses " + ", ".join(names)

    return (
        f"{case}: {label} Avg beside the paper's published Avg ({published.CITATION}, Tables 2-3; its own "
        f"demonstrations and goals, a reference point rather than a contest): {pairs} ({AS_PRINTED} "
        f"{published.UNIT_AS_PRINTED['ape_theta_deg']}). By Sec. 2.4's bars (RPE < {published.SEC2C_RPE_MAX:g}, "
        f"angle errors within {published.SEC2C_APE_MAX_DEG:g}°, PCCs > {published.SEC2C_PCC_MIN:g}) {label} "
        f"{misses(missed)}; the paper's own Avg {misses(paper_missed)}."
    )


POSITION_COLUMNS = ("ape_x_mm", "ape_y_mm", "ape_z_mm", "pccc_x", "pccc_y", "pccc_z")


def same_positions(rows: Sequence[dict], case: str, tolerance: float = 1e-3) -> list[str]:
    """Models whose position columns (APE, PCCc) agree with EDMP (tangent)'s on every row within ``tolerance``."""
    members = [r for r in rows if r["case"] == case and r["row"] != AVG]
    mine = {r["row"]: r for r in members if r["model"] == EDMP_TANGENT}
    same = []
    for label in dict.fromkeys(r["model"] for r in members):
        theirs = {r["row"]: r for r in members if r["model"] == label}
        if (
            label != EDMP_TANGENT
            and mine
            and all(
                np.allclose(
                    [mine[k][c] for c in POSITION_COLUMNS],
                    [theirs[k][c] for c in POSITION_COLUMNS],
                    atol=tolerance,
                    equal_nan=True,
                )
                for k in mine
            )
        ):
            same.append(label)
    return same


def findings(rows: Sequence[dict], case: str) -> list[str]:
    """What the diagnostics say about low PCCr and negative θ PCCc in ``case`` (measured, not assumed)."""
    members = [r for r in rows if r["case"] == case and r["row"] in ROWS[1:]]
    text = []
    same = same_positions(rows, case)
    if same:
        text.append(
            f"{case}: the position columns of {', '.join(same)} equal EDMP (tangent)'s within 0.001 on "
            "every row: they share the position system, so they differ only in θ and v."
        )
    low = [r for r in members if np.isfinite(r["pccr"]) and r["pccr"] < published.FIG5_PCC_R_MIN]
    if low:
        items = ", ".join(
            f"{r['model']} {r['row']} (PCCr {r['pccr']:.2f}, "
            f"arc {r['axis_arc_deg']:.1f}° for a travel of {r['axis_travel_deg']:.1f}°)"
            for r in low
        )
        ratios = {
            label: np.mean(
                [r["axis_arc_deg"] / max(r["axis_travel_deg"], 1e-9) for r in members if r["model"] == label]
            )
            for label in dict.fromkeys(r["model"] for r in members)
        }
        ratio_text = ", ".join(f"{label} {ratio:.2f}" for label, ratio in ratios.items())
        reference = [r for r in rows if r["case"] == case and r["row"] == "R"][0]
        text.append(
            f"{case}: PCCr below the paper's {published.FIG5_PCC_R_MIN:g} in {len(low)} of {len(members)} "
            f"generalizations: {items}. The reproduction's axis path (R, {reference['model']}) is "
            f"{reference['axis_arc_deg']:.1f}° long for a travel of {reference['axis_travel_deg']:.1f}°; the "
            f"ratio of arc length to commanded travel over G1-G3 is {ratio_text}. PCCr correlates the path "
            "with the demonstrated one turned by R_o^ô, and a correlation ignores scale, so a path that "
            "shrinks with the travel scores near 1 while one that keeps the demonstrated excursion does "
            "not: a low PCCr with a large ratio is the model's path, not the score's."
        )
    negative = [r for r in members if np.isfinite(r["pccc_theta"]) and r["pccc_theta"] < 0.0]
    if negative:
        opposite = [r for r in negative if r["eta_theta"] < 0.0]
        same_way = [r for r in negative if not r["eta_theta"] < 0.0]
        theta_range = (min(r["theta_min_deg"] for r in members), max(r["theta_max_deg"] for r in members))
        sentence = f"{case}: θ PCCc is negative in {len(negative)} of {len(members)} generalizations."
        if opposite:
            leaning = [-r["pccc_theta"] for r in opposite]
            sentence += (
                f" In {len(opposite)} of them the goal's θ change runs opposite to the demonstrated one ("
                + ", ".join(sorted({f"{r['row']} signed η_θ = {r['eta_theta']:.2f}" for r in opposite}))
                + f"): their θ path leans toward the mirrored demonstration (correlation with it "
                f"{min(leaning):.2f}-{max(leaning):.2f}), which the paper's PCCc (η = |·| > 0) scores as a "
                "negative correlation, as the paper's Fig. 5 discussion expects of goals whose direction "
                "is opposite to the demonstration's."
            )
        kept = [r for r in members if r["eta_theta"] < 0.0 and np.isfinite(r["pccc_theta"]) and r["pccc_theta"] > 0.0]
        if kept:
            sentence += (
                " On such goals "
                + ", ".join(sorted({f"{r['model']} {r['row']} ({r['pccc_theta']:.2f})" for r in kept}))
                + " keep the demonstrated direction of the θ excursion instead (positive PCCc)."
            )
        if same_way:
            names = ", ".join(f"{r['model']} {r['row']}" for r in same_way)
            sentence += (
                f" In {len(same_way)} ({names}) the goal's θ change has the demonstrated sign: the θ path "
                "runs against the demonstrated one (the model's behaviour)."
            )
        clear = theta_range[0] > 10.0 and theta_range[1] < 170.0
        sentence += f" |θ| stays within {theta_range[0]:.1f}°-{theta_range[1]:.1f}° in every generalization" + (
            ", clear of 0 and 180°, so the θ/axis branch chosen by evaluate is unambiguous there."
            if clear
            else ", near 0 or 180°, where the θ/axis branch is ambiguous: read θ and v with care."
        )
        text.append(sentence)
    return text


def frame_diagnostic(case: ExperimentCase, rows: Sequence[dict]) -> str:
    """How θ PCCc and PCCr (Avg) change when EDMP learns in its own "auto" frame instead of the scored one."""
    labels = edmp_labels(dict.fromkeys(r["model"] for r in rows if r["case"] == case.name))
    labels = [label for label in labels if label in models.EDMP_LABELS]
    auto = with_averages(score_case(case, labels, edmp_reference="auto"))
    parts = []
    for label in labels:
        mine = next(r for r in rows if r["case"] == case.name and r["model"] == label and r["row"] == AVG)
        other = next(r for r in auto if r["model"] == label and r["row"] == AVG)
        parts.append(
            f"{label} θ PCCc {_fmt(mine['pccc_theta'], '')} -> {_fmt(other['pccc_theta'], '')}, PCCr "
            f"{_fmt(mine['pccr'], '')} -> {_fmt(other['pccr'], '')}, AAE "
            f"{_fmt(mine['aae_deg'], '°')} -> {_fmt(other['aae_deg'], '°')}"
        )
    model = fit_model(EDMP_TANGENT, case, "auto")
    angle = float(quat.angular_distance(model.reference_quaternion_, np.asarray(case.frame_quaternion, float)))
    return (
        f"{case.name}: frame check. EDMP learns θ and v relative to its reference_quaternion; the tables "
        "set it to the frame the indicators score in (the skill's q_ref). With the library's default "
        f"('auto', here {angle * _DEG:.1f}° from the skill's q_ref) the scored θ and v would not be the "
        "learned ones, and the Avg indicators would move: " + "; ".join(parts) + "."
    )


#: (file stem, table key, title) of the stage's tables, in the order the page shows them.
TABLE_FILES = (
    ("table2", 2, "Table 2 - orientation: angle θ and axis v"),
    ("table3", 3, "Table 3 - positions"),
    ("table_project", "project", "The project's variants (not the paper's definitions)"),
)


def run(ctx: ExperimentContext) -> Section:
    """Tables 2 and 3 for every case: ``table2.*``, ``table3.*`` (CSV and Markdown) and ``table_project.*``.

    The section's tables open with each table's Avg rows of every case beside the paper's published Avg,
    then the full tables per case; the paragraphs (generated from the numbers) follow.
    """
    start = time.perf_counter()
    rows = []
    labels = model_labels()
    for case in ctx.cases:
        rows += with_averages(score_case(case, labels))
        ctx.progress(f"tables: {case.name} scored ({len(labels)} models × {len(ROWS)} rows)")
    rows = with_paper_rows(rows)
    out = Path(ctx.out)
    cases = list(dict.fromkeys(r["case"] for r in rows))
    section = Section("tables", "Tables 2 and 3: reachability and similarity of every model, beside the paper's")
    for stem, table, title in TABLE_FILES:
        kept = rows if table != "project" else [r for r in rows if r["model"] != PAPER_MODEL]
        write_csv(kept, table, out / f"{stem}.csv")
        blocks = []
        if table != "project":
            caption = f"{title}: Avg over R-G3 of every model and case, beside the paper's published Avg"
            body = markdown(kept, table, only=AVG)
            section.tables.append((caption, body))
            blocks.append(f"## {caption}\n\n{body}\n")
        for case in cases:
            caption = f"{title}, {case}" + (f" ({PROJECT_LABEL})" if table == "project" else "")
            body = markdown(kept, table, case, only=AVG if table == "project" else None)
            section.tables.append((caption, body))
            blocks.append(f"## {caption}\n\n{body}\n")
        write_text(out / f"{stem}.md", "\n".join(blocks))
        section.files += [f"{stem}.csv", f"{stem}.md"]
    section.text.append(
        "The indicators follow the paper's definitions (Eq. 28-32): APE in mm and degrees, RPE the end error over "
        "the largest distance between two samples of the generalized trajectory along that axis (dimensionless), "
        "PCCc the correlation with the demonstration scaled by the positive η = |ĝ - ŷ0| / |g - y0|, AAE in "
        "degrees, PCCr one correlation of the axis paths (the demonstration turned by the paper's R_o^ô). Every "
        "model is fitted on the case's reference (the learned mean) with 25 basis functions and generalized from "
        "its start over the demonstrated duration. Avg is the mean over R-G3 of the rows that have a number (n/a: "
        "a still coordinate; † marks an Avg over fewer rows). The paper row is the published Avg of "
        f"{published.CITATION}, Tables 2 and 3 (its own demonstrations and goals); {AS_PRINTED} "
        f"{published.UNIT_AS_PRINTED['ape_theta_deg']}. Axis arc and travel (Table 2, not in the paper) are "
        "diagnostics of the axis path. table_project holds the project's earlier variants, "
        f"labelled: {PROJECT_LABEL}."
    )
    for case in cases:
        section.text += summary(rows, case) + findings(rows, case)
    section.text += warnings_text(rows)
    for case in ctx.cases:
        section.text.append(frame_diagnostic(case, rows))
    section.seconds = time.perf_counter() - start
    return section
