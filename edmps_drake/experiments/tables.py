"""The paper's Tables 2 and 3: every model's indicators on R, G1-G3 and their average, per case.

Each model of :data:`~.models.MODEL_LABELS` is fitted on the case's
reference (the learned mean; EDMP as published on its own GMR mean,
``ExperimentCase.reference_for``; EDMP with θ and v relative to the skill's q_ref,
the frame they are scored in: :func:`fit_model`) and generalized from the reference's start to
each row's goal (R: the demonstrated goal; G1-G3: the pick-up scene's other
bottles) over the demonstrated duration, on the reference's own time step;
:func:`edmps_drake.metrics.evaluate` scores it against the reference, with θ
and v in the frame the skill learned them in.

**Avg** is the mean over R-G3 of the rows that have a number: a coefficient
of a still coordinate is NaN (``n/a``, see :mod:`edmps_drake.metrics`) and is
skipped (NaN only when every row is); an Avg over fewer than four rows is
marked ``†`` in the Markdown.

Beside the paper's columns, Table 3 carries two diagnostics of the axis path
(not in the paper): its arc length on S² and the commanded travel (the
geodesic from the start axis to the goal axis), both in degrees. They tell a
path that shrinks with the commanded travel (a rotated, scaled copy: PCCr
near 1) from one that keeps the demonstrated excursion.
"""
from __future__ import annotations

import csv
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from .. import metrics
from ..math import quaternion as quat
from ..math import sphere
from ..trajectory import PoseTrajectory
from .cases import ROWS, ExperimentCase
from .context import ExperimentContext
from .models import (EDMP_LABELS, EDMP_TANGENT, KOUTRAS, KOUTRAS_GLOBAL, MODEL_LABELS, MOVEMENT_PRIMITIVES,
                     MOVEMENT_PRIMITIVES_SMOOTH, UDE, make_model)
from .section import Section

AVG = "Avg"
KEYS = ("case", "model", "row")
QUATERNION_DMPS = (UDE, KOUTRAS, KOUTRAS_GLOBAL)
_DEG = float(np.degrees(1.0))


@dataclass(frozen=True)
class Column:
    """One indicator column: CSV name (with its unit), Markdown header, value from Indicators, print format."""

    name: str
    header: str
    value: Callable[[metrics.Indicators], float]
    fmt: str


def _cartesian(i: int) -> list[Column]:
    axis = "xyz"[i] if i < 3 else "theta"
    label = "xyz"[i] if i < 3 else "θ"
    ape_unit, ape_scale = ("mm", 1e3) if i < 3 else ("deg", _DEG)
    return [Column(f"ape_{axis}_{ape_unit}", f"APE {label} ({ape_unit})", lambda r, i=i, s=ape_scale: r.ape[i] * s,
                   ".4f"),
            Column(f"rpe_{axis}_pct", f"RPE {label} (%)", lambda r, i=i: r.rpe[i] * 100.0, ".3f"),
            Column(f"pccc_{axis}", f"PCCc {label}", lambda r, i=i: r.pcc_c[i], ".4f")]


_PER_AXIS = [_cartesian(i) for i in range(4)]
#: Table 2: APE x, y, z (mm), θ (deg); RPE x, y, z, θ (%); PCCc x, y, z, θ (the paper's order).
TABLE2 = tuple(group[k] for k in range(3) for group in _PER_AXIS)
#: Table 3: AAE (deg), PCCr x, y, z.
TABLE3 = (Column("aae_deg", "AAE (deg)", lambda r: r.aae * _DEG, ".4f"),
          *(Column(f"pccr_{a}", f"PCCr {a}", lambda r, j=j: r.pcc_r[j], ".4f") for j, a in enumerate("xyz")))
#: Table 3's diagnostics of the axis path (module doc), filled by :func:`path_diagnostics`.
DIAGNOSTICS = (("axis_arc_deg", "axis arc (deg)", ".2f"), ("axis_travel_deg", "axis travel (deg)", ".2f"))


def path_diagnostics(reference: PoseTrajectory, generalized: PoseTrajectory, goal_quaternion: np.ndarray,
                          frame_quaternion: np.ndarray) -> dict[str, float]:
    """Arc length of the generalized axis path and the start-to-goal axis travel (deg); η_θ; the range of |θ|.

    η_θ = (θ_g - θ_0) / (θ_ref(τ) - θ_ref(0)) is PCCc θ's scaling of the
    reference (metrics module doc): negative means the reference is mirrored.
    θ and v are taken on the reference's branch as ``metrics.evaluate`` does.
    """
    ref, gen = reference.relative_to(frame_quaternion), generalized.relative_to(frame_quaternion)
    q_goal = quat.multiply(quat.conjugate(np.asarray(frame_quaternion, float)), goal_quaternion)
    theta_g, axis_g = quat.to_angle_axis_near(q_goal, ref.quaternion[-1], ref.angle[-1], ref.axis[-1])
    # The arc length does not depend on the (θ, v) / (-θ, -v) branch; the travel does, so start on the goal's.
    start_axis = gen.axis[0] if gen.axis[-1] @ axis_g >= 0.0 else -gen.axis[0]
    arc = float(np.sum(sphere.geodesic_distance(gen.axis[1:], gen.axis[:-1])))
    demonstrated = ref.angle[-1] - ref.angle[0]
    eta = (theta_g - ref.angle[0]) / demonstrated if abs(demonstrated) > 1e-9 else np.nan
    return {"axis_arc_deg": arc * _DEG,
            "axis_travel_deg": float(sphere.geodesic_distance(start_axis, axis_g)) * _DEG,
            "eta_theta": float(eta), "theta_min_deg": float(np.abs(gen.angle).min() * _DEG),
            "theta_max_deg": float(np.abs(gen.angle).max() * _DEG)}


def fit_model(label: str, case: ExperimentCase, edmp_reference: str = "skill"):
    """The model of ``label`` fitted on the case's reference (:meth:`ExperimentCase.fit_model`).

    ``edmp_reference="skill"`` (the tables): EDMP learns θ and v in the
    frame they are scored in. ``"auto"``: the library's own choice, kept for
    the frame diagnostic (θ and v scored in another frame than the one
    learned are not the model's).
    """
    if edmp_reference not in ("skill", "auto"):
        raise ValueError(f"edmp_reference must be 'skill' or 'auto'; got {edmp_reference!r}")
    if label in EDMP_LABELS and edmp_reference == "auto":
        return make_model(label).fit(case.reference)
    return case.fit_model(label)


def score_case(case: ExperimentCase, labels: Sequence[str] = MODEL_LABELS, edmp_reference: str = "skill"
               ) -> list[dict]:
    """One dict per model × row (R, G1-G3): the keys, Table 2's and 3's columns and the diagnostics."""
    rows = []
    for label in labels:
        # EDMP as published has its own reference (the paper's GMR mean): cases.ExperimentCase.reference_for.
        reference = case.reference_for(label)
        dt = float(np.median(np.diff(reference.t)))
        model = fit_model(label, case, edmp_reference)
        for row in ROWS:
            goal = case.goals_for(label)[row]
            out = model.generalize(goal, reference.start_pose, reference.duration, dt)
            scored = metrics.evaluate(reference, out, goal_pose=goal, frame_quaternion=case.frame_quaternion)
            record = {"case": case.name, "model": label, "row": row}
            record.update({c.name: float(c.value(scored)) for c in TABLE2 + TABLE3})
            record.update(path_diagnostics(reference, out, goal[1], case.frame_quaternion))
            rows.append(record)
    return rows


def with_averages(rows: Sequence[dict]) -> list[dict]:
    """``rows`` with an Avg row after each case × model: the NaN-skipping mean of its R-G3 rows."""
    out = []
    groups: dict[tuple, list[dict]] = {}
    for row in rows:
        groups.setdefault((row["case"], row["model"]), []).append(row)
    for (case, model), members in groups.items():
        avg = {"case": case, "model": model, "row": AVG}
        for name in members[0]:
            if name not in KEYS:
                values = np.array([m[name] for m in members], dtype=float)
                avg[name] = float(np.nanmean(values)) if np.isfinite(values).any() else float("nan")
        out += list(members) + [avg]
    return out


def _columns(table: int) -> list[tuple[str, str, str]]:
    """(CSV name, Markdown header, format) of Table 2 or 3."""
    if table == 2:
        return [(c.name, c.header, c.fmt) for c in TABLE2]
    return [(c.name, c.header, c.fmt) for c in TABLE3] + list(DIAGNOSTICS)


def write_csv(rows: Sequence[dict], table: int, path: Path) -> Path:
    """Tidy CSV: case, model, row, then one column per indicator (unit in the name); NaN as empty."""
    names = [name for name, _, _ in _columns(table)]
    with open(path, "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(list(KEYS) + names)
        for row in rows:
            writer.writerow([row[k] for k in KEYS]
                            + ["" if not np.isfinite(row[n]) else repr(float(row[n])) for n in names])
    return path


def _cell(value: float, fmt: str, partial: bool) -> str:
    if not np.isfinite(value):
        return "n/a"
    return f"{value:{fmt}}" + ("†" if partial else "")


def markdown(rows: Sequence[dict], table: int, case: str) -> str:
    """The paper's layout for one case: rows R, G1-G3, Avg per model; n/a for still coordinates."""
    columns = _columns(table)
    lines = ["| Model | Row | " + " | ".join(h for _, h, _ in columns) + " |",
             "|---|---|" + "---:|" * len(columns)]
    members = [r for r in rows if r["case"] == case]
    for row in members:
        same = [m for m in members if m["model"] == row["model"] and m["row"] != AVG]
        cells = []
        for name, _, fmt in columns:
            partial = row["row"] == AVG and sum(np.isfinite(m[name]) for m in same) < len(same)
            cells.append(_cell(row[name], fmt, partial))
        lines.append(f"| {row['model']} | {row['row']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


# -- the wins/losses statement, generated from the numbers --------------------------------------------

#: (name, columns averaged, lower is better, tie tolerance, unit) of each indicator group.
GROUPS = (("position APE", ("ape_x_mm", "ape_y_mm", "ape_z_mm"), True, 0.01, " mm"),
          ("θ APE", ("ape_theta_deg",), True, 0.01, "°"),
          ("AAE", ("aae_deg",), True, 0.01, "°"),
          ("position PCCc", ("pccc_x", "pccc_y", "pccc_z"), False, 0.005, ""),
          ("θ PCCc", ("pccc_theta",), False, 0.005, ""),
          ("PCCr", ("pccr_x", "pccr_y", "pccr_z"), False, 0.005, ""))


def group_value(row: dict, columns: Sequence[str]) -> float:
    values = np.array([row[c] for c in columns], dtype=float)
    return float(np.nanmean(values)) if np.isfinite(values).any() else float("nan")


def _fmt(value: float, unit: str) -> str:
    return "n/a" if not np.isfinite(value) else (f"{value:.3f}{unit}" if unit else f"{value:.3f}")


def compare(ours: float, theirs: float, lower: bool, tolerance: float) -> str:
    """"win", "tie" or "loss" of ``ours`` against ``theirs`` (NaN on either side: "n/a")."""
    if not (np.isfinite(ours) and np.isfinite(theirs)):
        return "n/a"
    if abs(ours - theirs) <= tolerance:
        return "tie"
    return "win" if (ours < theirs) == lower else "loss"


def _best_worst(averages: dict[str, dict], columns, lower: bool, tolerance: float, unit: str) -> str:
    values = {label: group_value(row, columns) for label, row in averages.items()}
    finite = {k: v for k, v in values.items() if np.isfinite(v)}
    if not finite:
        return "n/a for every model"
    best = min(finite.values()) if lower else max(finite.values())
    worst = max(finite.values()) if lower else min(finite.values())
    tied_best = [k for k, v in finite.items() if abs(v - best) <= tolerance]
    tied_worst = [k for k, v in finite.items() if abs(v - worst) <= tolerance]
    if len(tied_best) == len(finite):
        return f"all models tie ({_fmt(best, unit)})"
    return f"best {_who(tied_best, finite)} ({_fmt(best, unit)}), worst {_who(tied_worst, finite)} ({_fmt(worst, unit)})"


def _who(labels: Sequence[str], every: Sequence[str]) -> str:
    """``labels`` by name, or as "all but ..." when that is shorter."""
    rest = [k for k in every if k not in labels]
    if len(labels) > 2 and len(rest) < len(labels):
        return "all but " + ", ".join(rest)
    return ", ".join(labels)


def _verdicts(averages: dict[str, dict], ours: str, others: Sequence[str]) -> dict[str, list[str]]:
    """Indicator groups by verdict of ``ours`` against the best of ``others`` per group."""
    verdicts: dict[str, list[str]] = {"win": [], "tie": [], "loss": [], "n/a": []}
    for name, columns, lower, tolerance, unit in GROUPS:
        mine = group_value(averages[ours], columns)
        theirs = [group_value(averages[o], columns) for o in others]
        theirs = [v for v in theirs if np.isfinite(v)]
        best = (min(theirs) if lower else max(theirs)) if theirs else float("nan")
        verdict = compare(mine, best, lower, tolerance)
        detail = name if verdict == "tie" else f"{name} ({_fmt(mine, unit)} vs {_fmt(best, unit)})"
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
    parts = [f"{word} on {', '.join(verdicts[key])}" for key, word in
             (("win", "wins"), ("tie", "ties"), ("loss", "loses")) if verdicts[key]]
    return "; ".join(parts) if parts else "no indicator to compare"


def summary(rows: Sequence[dict], case: str) -> list[str]:
    """Paragraphs, from the Avg rows of ``case``: best/worst per indicator group and EDMP's wins and losses."""
    averages = {r["model"]: r for r in rows if r["case"] == case and r["row"] == AVG}
    text = [f"{case}, Avg over R-G3 per indicator group (ties within 0.01 mm or 0.01° for APE and AAE, 0.005 "
            "for the PCCs): " + "; ".join(
        f"{name}: {_best_worst(averages, columns, lower, tolerance, unit)}"
        for name, columns, lower, tolerance, unit in GROUPS) + "."]
    for label in EDMP_LABELS:
        if label not in averages:
            continue
        against_q = _verdicts(averages, label, [q for q in QUATERNION_DMPS if q in averages])
        sentence = (f"{case}: {label} against the better of the quaternion DMPs per group "
                    f"{_verdict_text(against_q)}")
        for mp_label, name in ((MOVEMENT_PRIMITIVES, "movement_primitives"),
                               (MOVEMENT_PRIMITIVES_SMOOTH, "movement_primitives with smooth scaling")):
            if mp_label in averages:
                sentence += f"; against {name} it {_verdict_text(_verdicts(averages, label, [mp_label]))}"
        text.append(sentence + ".")
    return text


POSITION_COLUMNS = ("ape_x_mm", "ape_y_mm", "ape_z_mm", "pccc_x", "pccc_y", "pccc_z")


def same_positions(rows: Sequence[dict], case: str, tolerance: float = 1e-3) -> list[str]:
    """Models whose position columns (APE, PCCc) agree with EDMP (tangent)'s on every row within ``tolerance``."""
    members = [r for r in rows if r["case"] == case and r["row"] != AVG]
    mine = {r["row"]: r for r in members if r["model"] == EDMP_TANGENT}
    same = []
    for label in dict.fromkeys(r["model"] for r in members):
        theirs = {r["row"]: r for r in members if r["model"] == label}
        if label != EDMP_TANGENT and mine and all(
                np.allclose([mine[k][c] for c in POSITION_COLUMNS], [theirs[k][c] for c in POSITION_COLUMNS],
                            atol=tolerance, equal_nan=True) for k in mine):
            same.append(label)
    return same


def findings(rows: Sequence[dict], case: str) -> list[str]:
    """What the diagnostics say about low PCCr and negative θ PCCc in ``case`` (measured, not assumed)."""
    members = [r for r in rows if r["case"] == case and r["row"] in ROWS[1:]]
    text = []
    same = same_positions(rows, case)
    if same:
        text.append(f"{case}: the position columns of {', '.join(same)} equal EDMP (tangent)'s within 0.001 on "
                    "every row: they share the position system, so they differ only in θ and v.")
    low = [r for r in members if group_value(r, ("pccr_x", "pccr_y", "pccr_z")) < 0.9]
    if low:
        items = ", ".join(f"{r['model']} {r['row']} (PCCr {group_value(r, ('pccr_x', 'pccr_y', 'pccr_z')):.2f}, "
                          f"arc {r['axis_arc_deg']:.1f}° for a travel of {r['axis_travel_deg']:.1f}°)"
                          for r in low)
        ratios = {label: np.mean([r["axis_arc_deg"] / max(r["axis_travel_deg"], 1e-9)
                                  for r in members if r["model"] == label])
                  for label in dict.fromkeys(r["model"] for r in members)}
        ratio_text = ", ".join(f"{label} {ratio:.2f}" for label, ratio in ratios.items())
        reference = [r for r in rows if r["case"] == case and r["row"] == "R"][0]
        text.append(f"{case}: mean PCCr below 0.9 in {len(low)} of {len(members)} generalizations: {items}. "
                    f"The reproduction's axis path (R, {reference['model']}) is {reference['axis_arc_deg']:.1f}° "
                    "long for a travel of "
                    f"{reference['axis_travel_deg']:.1f}°; the ratio of arc length to commanded travel over G1-G3 "
                    f"is {ratio_text}. PCCr is invariant to scaling each coordinate, so a path that shrinks with "
                    "the travel scores near 1 while one that keeps the demonstrated excursion does not: a low "
                    "PCCr with a large ratio is the model's path, not the score's.")
    negative = [r for r in members if np.isfinite(r["pccc_theta"]) and r["pccc_theta"] < 0.0]
    if negative:
        mirrored = [r for r in negative if r["eta_theta"] < 0.0]
        unmirrored = [r for r in negative if not r["eta_theta"] < 0.0]
        theta_range = (min(r["theta_min_deg"] for r in members), max(r["theta_max_deg"] for r in members))
        sentence = f"{case}: θ PCCc is negative in {len(negative)} of {len(members)} generalizations."
        if mirrored:
            sentence += (f" In {len(mirrored)} of them η_θ < 0 (" + ", ".join(
                sorted({f"{r['row']} η_θ = {r['eta_theta']:.2f}" for r in mirrored})) + "): the goal's θ change "
                "has the opposite sign of the demonstrated one, so the indicator's η-scaled reference is mirrored, "
                "and a generalization that keeps the direction of the demonstrated θ excursion instead of "
                "mirroring it scores negative (the sign comes from the indicator's convention rather than from a "
                "failure to reach).")
        if unmirrored:
            names = ", ".join(f"{r['model']} {r['row']}" for r in unmirrored)
            sentence += (f" In {len(unmirrored)} ({names}) η_θ > 0: the θ path runs against the demonstrated "
                         "one (the model's behaviour).")
        clear = theta_range[0] > 10.0 and theta_range[1] < 170.0
        sentence += (f" |θ| stays within {theta_range[0]:.1f}°-{theta_range[1]:.1f}° in every generalization"
                     + (", clear of 0 and 180°, so the θ/axis branch chosen by evaluate is unambiguous there."
                        if clear else ", near 0 or 180°, where the θ/axis branch is ambiguous: read θ and v "
                        "with care."))
        text.append(sentence)
    return text


def frame_diagnostic(case: ExperimentCase, rows: Sequence[dict]) -> str:
    """How θ PCCc and PCCr (Avg) change when EDMP learns in its own "auto" frame instead of the scored one."""
    auto = with_averages(score_case(case, EDMP_LABELS, edmp_reference="auto"))
    parts = []
    for label in EDMP_LABELS:
        mine = next(r for r in rows if r["case"] == case.name and r["model"] == label and r["row"] == AVG)
        other = next(r for r in auto if r["model"] == label and r["row"] == AVG)
        parts.append(f"{label} θ PCCc {_fmt(mine['pccc_theta'], '')} -> {_fmt(other['pccc_theta'], '')}, PCCr "
                     f"{_fmt(group_value(mine, PCCR), '')} -> {_fmt(group_value(other, PCCR), '')}, AAE "
                     f"{_fmt(mine['aae_deg'], '°')} -> {_fmt(other['aae_deg'], '°')}")
    model = fit_model(EDMP_TANGENT, case, "auto")
    angle = float(quat.angular_distance(model.reference_quaternion_, np.asarray(case.frame_quaternion, float)))
    return (f"{case.name}: frame check. EDMP learns θ and v relative to its reference_quaternion; the tables "
            "set it to the frame the indicators score in (the skill's q_ref). With the library's default "
            f"('auto', here {angle * _DEG:.1f}° from the skill's q_ref) the scored θ and v would not be the "
            "learned ones, and the Avg indicators would move: " + "; ".join(parts) + ".")


PCCR = ("pccr_x", "pccr_y", "pccr_z")


def run(ctx: ExperimentContext) -> Section:
    """Tables 2 and 3 for every case: ``table2.csv``, ``table3.csv``, ``table2.md``, ``table3.md``."""
    start = time.perf_counter()
    rows = []
    for case in ctx.cases:
        rows += with_averages(score_case(case))
        ctx.progress(f"tables: {case.name} scored ({len(MODEL_LABELS)} models × {len(ROWS)} rows)")
    out = Path(ctx.out)
    cases = list(dict.fromkeys(r["case"] for r in rows))
    section = Section("tables", "Tables 2 and 3: reachability and similarity of every model")
    for table, title in ((2, "Table 2 - Cartesian space"), (3, "Table 3 - sphere S²")):
        write_csv(rows, table, out / f"table{table}.csv")
        blocks = []
        for case in cases:
            caption = f"{title}, {case}"
            body = markdown(rows, table, case)
            section.tables.append((caption, body))
            blocks.append(f"## {caption}\n\n{body}\n")
        (out / f"table{table}.md").write_text("\n".join(blocks))
        section.files += [f"table{table}.csv", f"table{table}.md"]
    section.text.append("Every model is fitted on the case's reference (the learned mean) with 25 basis functions "
                        "and generalized from its start over the demonstrated duration; APE in mm and degrees, "
                        "RPE in % of the commanded movement, AAE in degrees. Avg is the mean over R-G3 of the "
                        "rows that have a number (n/a: a still coordinate; † marks an Avg over fewer rows). "
                        "Axis arc and travel (Table 3, not in the paper) are diagnostics of the axis path.")
    for case in cases:
        section.text += summary(rows, case) + findings(rows, case)
    for case in ctx.cases:
        section.text.append(frame_diagnostic(case, rows))
    section.seconds = time.perf_counter() - start
    return section
