"""Sensitivity of EDMP to the number of RBFs and to α, per system (position, θ, axis).

The paper fixes 25 RBFs, α_p = 25 and α_θ = α_v = 5 without saying how its
results depend on them. Here each grid point (n_basis, α of one system, the
other two α at their defaults) fits the default EDMP (tangent axis system,
learning θ and v in the case's frame as
:meth:`~.cases.ExperimentCase.fit_model` builds it for the tables) on each
case's reference and generalizes it to R and G1-G3.

Every EDMP rollout is on its goal at τ by construction (APE ≈ 0), so the end
error cannot tell grid points apart. What can vary, per system:

- the reproduction error: RMS distance between the rollout to R and the
  reference, by phase (mm for the position, degrees for θ and for the axis
  on S²) — how well the RBFs represent the demonstration;
- the similarity: the worst PCCc (x, y, z; θ) or PCCr (axis coordinates)
  over G1-G3, by the project's variants of the indicators
  (:data:`SIMILARITY_DEFINITIONS`: signed η, PCCr per coordinate), not the
  paper's: with the paper's positive η a goal that mirrors an axis of the
  demonstration scores about -1 on that axis at every grid point, which
  would hide how the fit's shape depends on the grid;
- the peak rate: the largest speed of the system over R and G1-G3 relative to
  the reference's own (position speed, |dθ/dt|, the axis' angular speed on
  S²) — a fit that rings or smooths the movement away shows here;
- GeneralizationWarnings raised by fit and generalize, and fits that fail
  (a ValueError, e.g. more RBFs than samples).

A grid point is *good* for a system when its fit succeeds without warnings,
it reproduces within :data:`REPRODUCTION_TOLERANCE`, its worst similarity is
at most :data:`PCC_MARGIN` below, and its peak rate within
:data:`PEAK_MARGIN` of, those of the grid point that reproduces the
demonstration best (the generalization the demonstration itself implies).
The section's text is generated from these verdicts.

``sensitivity.parquet``, one row per case and grid point: ``case``, ``system``,
``n_basis``, ``alpha``, ``alpha_parameter``, ``is_default``, ``fit_ok``,
``error`` (the ValueError of a failed fit), ``warnings`` (how many
GeneralizationWarnings) and ``warning`` (the first), the indicators
(``rep_rms_*``, ``rep_max_position_mm``, ``pcc_*_min``, ``peak_*_ratio``;
NaN where the fit failed), the end errors (``ape_max_position_mm``,
``ape_max_theta_deg``, ``aae_max_deg``: largest over R, G1-G3), ``seconds``
(the point's fit and rollout) and ``verdict``.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass
from itertools import product
from pathlib import Path
from typing import Sequence

import numpy as np

from ..dmp import EDMP
from ..dmp.quality import GeneralizationWarning
from ..math import quaternion as quat
from ..math import sphere
from ..metrics import DEFINITION_LABELS, PROJECT, evaluate
from ..trajectory import PoseTrajectory
from .cases import ROWS, ExperimentCase
from .models import EDMP_TANGENT, make_model
from .plotting import pyplot, save, slug
from .section import Section
from .sweep import write_parquet

#: The systems studied and the EDMP parameter holding each one's α.
SYSTEMS = ("position", "theta", "axis")
ALPHA_PARAMETER = {"position": "alpha_p", "theta": "alpha_theta", "axis": "alpha_v"}
SYSTEM_LABEL = {"position": "position", "theta": "angle θ", "axis": "axis v on S²"}
_DEFAULT_PARAMS = EDMP().get_params()
DEFAULT_N_BASIS = int(_DEFAULT_PARAMS["n_basis"])
DEFAULT_ALPHA = {system: float(_DEFAULT_PARAMS[name]) for system, name in ALPHA_PARAMETER.items()}

FULL_N_BASIS = (5, 10, 15, 25, 35, 50, 75, 100)
FULL_ALPHA = (1.0, 2.0, 5.0, 10.0, 25.0, 50.0)
QUICK_N_BASIS = (5, 10, 25, 50, 100)
QUICK_ALPHA = (1.0, 5.0, 25.0, 50.0)
#: Grid points per Dask task by default: one; :func:`run` sends one row (every α at one RBF count) per task,
#: which measured faster than one point per task (a fit takes ~10 ms, near Dask's per-task cost).
POINTS_PER_TASK = 1

#: Largest RMS reproduction error of a good point: mm (position), degrees (θ, axis).
REPRODUCTION_TOLERANCE = {"position": 1.0, "theta": 0.5, "axis": 0.5}
#: A good point's worst similarity is at most this much below the best-reproducing point's.
PCC_MARGIN = 0.01
#: The indicators' definitions of the similarity columns (module doc): the project's variants.
SIMILARITY_DEFINITIONS = PROJECT
#: A good point's peak rate differs from the best-reproducing point's by at most this fraction.
PEAK_MARGIN = 0.05

#: Per system: (column, label, kind) of the heat maps' indicator panels.
INDICATORS = {
    "position": (
        ("rep_rms_position_mm", "reproduction RMS error (mm)", "error"),
        ("pcc_position_min", "worst PCCc x,y,z over G1–G3", "pcc"),
        ("peak_position_ratio", "peak speed / reference's", "ratio"),
    ),
    "theta": (
        ("rep_rms_theta_deg", "reproduction RMS error (°)", "error"),
        ("pcc_theta_min", "worst PCCc θ over G1–G3", "pcc"),
        ("peak_theta_ratio", "peak |dθ/dt| / reference's", "ratio"),
    ),
    "axis": (
        ("rep_rms_axis_deg", "reproduction RMS error (°)", "error"),
        ("pcc_axis_min", "worst PCCr over G1–G3", "pcc"),
        ("peak_axis_ratio", "peak axis speed / reference's", "ratio"),
    ),
}
#: Verdicts, in the order they are checked (the first failing one is reported).
VERDICTS = ("good", "fit fails", "warning", "reproduction", "similarity", "peak rate")


@dataclass(frozen=True)
class CaseSpec:
    """What a worker needs of a case (small and picklable: arrays, not the learned skill).

    ``t (M,)`` s, ``position (M, 3)`` m, ``quaternion (M, 4)``: the reference;
    ``goal_positions (4, 3)``, ``goal_quaternions (4, 4)``: R, G1-G3 in :data:`ROWS` order;
    ``frame_quaternion (4,)``: the frame θ and v are scored in.
    """

    name: str
    t: np.ndarray
    position: np.ndarray
    quaternion: np.ndarray
    goal_positions: np.ndarray
    goal_quaternions: np.ndarray
    frame_quaternion: np.ndarray

    @classmethod
    def of(cls, case: ExperimentCase) -> "CaseSpec":
        goals = case.goals
        ref = case.reference
        return cls(
            case.name,
            ref.t,
            ref.position,
            ref.quaternion,
            np.array([goals[row][0] for row in ROWS]),
            np.array([goals[row][1] for row in ROWS]),
            np.asarray(case.frame_quaternion, float),
        )

    @property
    def reference(self) -> PoseTrajectory:
        return PoseTrajectory(self.t, self.position, self.quaternion)


@dataclass(frozen=True)
class GridPoint:
    """One grid point: ``system``'s α set to ``alpha``, ``n_basis`` RBFs, the other α at their defaults."""

    system: str
    n_basis: int
    alpha: float

    @property
    def params(self) -> dict:
        return {"n_basis": self.n_basis, ALPHA_PARAMETER[self.system]: self.alpha}

    @property
    def is_default(self) -> bool:
        return self.n_basis == DEFAULT_N_BASIS and self.alpha == DEFAULT_ALPHA[self.system]


def grid(quick: bool) -> list[GridPoint]:
    """Every grid point of the run, system by system."""
    n_basis, alphas = (QUICK_N_BASIS, QUICK_ALPHA) if quick else (FULL_N_BASIS, FULL_ALPHA)
    return [GridPoint(system, n, a) for system in SYSTEMS for n, a in product(n_basis, alphas)]


# -- one grid point ---------------------------------------------------------
def evaluate_task(task: tuple[CaseSpec, tuple[GridPoint, ...]]) -> list[dict]:
    """The rows of a chunk of grid points on one case (module-level: runs on a Dask worker)."""
    case, points = task
    reference = case.reference
    return [evaluate_point(case, reference, point) for point in points]


def evaluate_point(case: CaseSpec, reference: PoseTrajectory, point: GridPoint) -> dict:
    """One Parquet row: the grid point, its indicators (NaN where the fit failed) and its warnings."""
    row = {
        "case": case.name,
        "system": point.system,
        "n_basis": point.n_basis,
        "alpha": point.alpha,
        "alpha_parameter": ALPHA_PARAMETER[point.system],
        "is_default": point.is_default,
        "fit_ok": False,
        "error": "",
        "warnings": 0,
        "warning": "",
    }
    started = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", GeneralizationWarning)
        try:
            # θ and v learned in the frame they are scored in, as ExperimentCase.fit_model does.
            model = make_model(EDMP_TANGENT, reference_quaternion=case.frame_quaternion, **point.params).fit(reference)
            batch = model.generalize_batch(
                case.goal_positions, case.goal_quaternions, reference.position[0], reference.quaternion[0]
            )
        except ValueError as error:
            row["error"] = str(error)
            batch = None
    raised = [str(w.message) for w in caught if issubclass(w.category, GeneralizationWarning)]
    row.update(warnings=len(raised), warning=raised[0] if raised else "")
    if batch is not None:
        row["fit_ok"] = True
        row.update(_indicators(case, reference, batch))
    row["seconds"] = time.perf_counter() - started
    return row


def _resampled(reference: PoseTrajectory, fraction: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Reference position ``(n, 3)``, θ ``(n,)`` and axis ``(n, 3)`` at normalized times ``fraction``."""
    tr = (reference.t - reference.t[0]) / reference.duration
    columns = np.column_stack([reference.position, reference.angle, reference.axis])
    values = np.column_stack([np.interp(fraction, tr, c) for c in columns.T])
    axis = values[:, 4:] / np.linalg.norm(values[:, 4:], axis=-1, keepdims=True)
    return values[:, :3], values[:, 3], axis


def _angle_axis_like(trajectory: PoseTrajectory, theta_ref: float, axis_ref: np.ndarray, q_ref: np.ndarray):
    """(θ, v) of ``trajectory`` on the reference's branch at the first sample (q and -q, (θ, v) and (-θ, -v))."""
    q = trajectory.quaternion if trajectory.quaternion[0] @ q_ref >= 0 else -trajectory.quaternion
    theta, axis = quat.to_angle_axis(q, name="generalized quaternion")
    if axis[0] @ axis_ref < 0:
        theta, axis = -theta, -axis
    return theta + 4.0 * np.pi * np.round((theta_ref - theta[0]) / (4.0 * np.pi)), axis


def _peak_rates(position: np.ndarray, theta: np.ndarray, axis: np.ndarray, dt: np.ndarray) -> np.ndarray:
    """Largest speed (m/s), |dθ/dt| and axis angular speed (rad/s) of one sampled path."""
    return np.array(
        [
            np.max(np.linalg.norm(np.diff(position, axis=0), axis=-1) / dt),
            np.max(np.abs(np.diff(theta)) / dt),
            np.max(sphere.geodesic_distance(axis[1:], axis[:-1]) / dt),
        ]
    )


def _indicators(case: CaseSpec, reference: PoseTrajectory, batch) -> dict:
    """Reproduction errors, worst similarities over G1-G3 and peak rates over R, G1-G3."""
    ref = reference.relative_to(case.frame_quaternion)
    ref_rates = _peak_rates(ref.position, ref.angle, ref.axis, np.diff(ref.t))
    peaks, pcc_position, pcc_theta, pcc_axis, ends = [], [], [], [], []
    for k, row in enumerate(ROWS):
        generalized = batch[k].relative_to(case.frame_quaternion)
        theta, axis = _angle_axis_like(generalized, ref.angle[0], ref.axis[0], ref.quaternion[0])
        peaks.append(_peak_rates(generalized.position, theta, axis, np.diff(generalized.t)) / ref_rates)
        scores = evaluate(
            reference,
            batch[k],
            (case.goal_positions[k], case.goal_quaternions[k]),
            reference.start_pose,
            frame_quaternion=case.frame_quaternion,
            definitions=SIMILARITY_DEFINITIONS,
        )
        ends.append([np.linalg.norm(scores.ape[:3]), scores.ape[3], scores.aae])
        if row == "R":
            reproduction = _reproduction_errors(ref, generalized, theta, axis)
        else:
            pcc_position.append(scores.pcc_c[:3])
            pcc_theta.append(scores.pcc_c[3])
            pcc_axis.append(scores.pcc_r)
    ends = np.max(ends, axis=0)
    peaks = np.max(peaks, axis=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN: a coordinate that does not move
        worst = [
            float(np.nanmin(values)) if np.any(np.isfinite(values)) else np.nan
            for values in (np.ravel(pcc_position), np.ravel(pcc_theta), np.ravel(pcc_axis))
        ]
    return {
        **reproduction,
        "pcc_position_min": worst[0],
        "pcc_theta_min": worst[1],
        "pcc_axis_min": worst[2],
        "peak_position_ratio": peaks[0],
        "peak_theta_ratio": peaks[1],
        "peak_axis_ratio": peaks[2],
        "ape_max_position_mm": float(ends[0] * 1e3),
        "ape_max_theta_deg": float(np.degrees(ends[1])),
        "aae_max_deg": float(np.degrees(ends[2])),
    }


def _reproduction_errors(ref: PoseTrajectory, rollout: PoseTrajectory, theta: np.ndarray, axis: np.ndarray) -> dict:
    """RMS (and largest) distance of the reproduction from the reference, by phase; both in the frame."""
    t = rollout.t - rollout.t[0]
    position, ref_theta, ref_axis = _resampled(ref, t / t[-1])
    distance = np.linalg.norm(rollout.position - position, axis=-1)
    theta_error = np.abs(theta - ref_theta)
    axis_error = sphere.geodesic_distance(axis, ref_axis)
    rms = lambda x: float(np.sqrt(np.mean(x**2)))  # noqa: E731 (three uses, one line)
    return {
        "rep_rms_position_mm": rms(distance) * 1e3,
        "rep_max_position_mm": float(distance.max()) * 1e3,
        "rep_rms_theta_deg": np.degrees(rms(theta_error)),
        "rep_rms_axis_deg": np.degrees(rms(axis_error)),
    }


# -- the sweep --------------------------------------------------------------
def tasks(
    cases: Sequence[ExperimentCase], points: Sequence[GridPoint], per_task: int = POINTS_PER_TASK
) -> list[tuple[CaseSpec, tuple[GridPoint, ...]]]:
    """The grid points of every case, ``per_task`` at a time (one case per task)."""
    out = []
    for case in cases:
        spec = CaseSpec.of(case)
        out += [(spec, tuple(points[i : i + per_task])) for i in range(0, len(points), per_task)]
    return out


def sweep(
    engine,
    cases: Sequence[ExperimentCase],
    points: Sequence[GridPoint],
    per_task: int = POINTS_PER_TASK,
    name: str = "sensitivity",
) -> list[dict]:
    """Every (case, grid point) row, computed on ``engine`` (a :class:`~.sweep.SweepEngine`).

    ``name`` names the sweep's tasks: the engine keys them by name and index, so
    two sweeps on one engine need distinct names.
    """
    results = engine.map(evaluate_task, tasks(cases, points, per_task), name=name)
    return [row for chunk in results for row in chunk]


# -- verdicts ---------------------------------------------------------------
def verdicts(frame) -> "np.ndarray":
    """The first failing criterion of each row of ``frame`` (:data:`VERDICTS`; "good" if none).

    The similarity and peak rate are judged against the grid point of the same
    case and system that reproduces the demonstration best.
    """
    out = np.full(len(frame), "good", dtype=object)
    for (case, system), group in frame.groupby(["case", "system"], sort=False):
        error, pcc, peak = (column for column, _, _ in INDICATORS[system])
        fitted = group[group["fit_ok"]]
        best = fitted.loc[fitted[error].idxmin()] if len(fitted) else None
        for index, row in group.iterrows():
            out[frame.index.get_loc(index)] = _verdict(row, best, error, pcc, peak, system)
    return out


def _verdict(row, best, error: str, pcc: str, peak: str, system: str) -> str:
    if not row["fit_ok"]:
        return "fit fails"
    if row["warnings"] > 0:
        return "warning"
    if not row[error] <= REPRODUCTION_TOLERANCE[system]:
        return "reproduction"
    if np.isfinite(best[pcc]) and not row[pcc] >= best[pcc] - PCC_MARGIN:
        return "similarity"
    if not abs(row[peak] / best[peak] - 1.0) <= PEAK_MARGIN:
        return "peak rate"
    return "good"


def good_table(frame) -> dict[str, "object"]:
    """Per system: a boolean table (n_basis × α) of the points good in every case."""
    good = frame.assign(good=frame["verdict"] == "good")
    return {
        system: good[good["system"] == system].pivot_table(
            index="n_basis", columns="alpha", values="good", aggfunc="all"
        )
        for system in SYSTEMS
    }


def recommend(tables: dict) -> tuple[int | None, dict[str, float | None]]:
    """(n_basis, α per system) the study points to, or None where no grid point is good.

    n_basis is shared by the three systems: the fewest RBFs at which every
    system has a good α (fewer weights, fewer samples needed). Each system's α:
    among those good at that n_basis, the one good for the most n_basis values
    (the most robust to the choice of RBFs); ties go to the α nearest the
    default (on a log scale).
    """
    candidates = [
        n for n in tables[SYSTEMS[0]].index if all(table.loc[n].any() for table in tables.values() if n in table.index)
    ]
    if not candidates:
        return None, {system: None for system in SYSTEMS}
    n_basis = int(min(candidates))
    alphas = {}
    for system, table in tables.items():
        good = [a for a in table.columns if table.loc[n_basis, a]]
        alphas[system] = min(good, key=lambda a: (-int(table[a].sum()), abs(np.log(a / DEFAULT_ALPHA[system]))))
    return n_basis, alphas


# -- figures ----------------------------------------------------------------
_VERDICT_COLOURS = {
    "good": "#4daf4a",
    "fit fails": "#bdbdbd",
    "warning": "#ff7f00",
    "reproduction": "#e41a1c",
    "similarity": "#984ea3",
    "peak rate": "#377eb8",
}
#: What a verdict cell says (short enough for a cell of the four-column figures).
_VERDICT_SHORT = {
    "good": "ok",
    "fit fails": "fails",
    "warning": "warn",
    "reproduction": "repr.",
    "similarity": "sim.",
    "peak rate": "peak",
}


def _cell(table, n_basis, alpha) -> tuple[int, int] | None:
    """(row, column) of a grid point in ``table``, or None when it is not on the grid."""
    if n_basis in table.index and alpha in table.columns:
        return table.index.get_loc(n_basis), table.columns.get_loc(alpha)
    return None


def _grid_axes(axes, table, system: str, title: str, best: tuple | None = None) -> None:
    """Ticks (α across, n_basis down), the title, the default outlined and the best-reproducing point dotted."""
    from matplotlib.patches import Rectangle

    axes.set_xticks(range(table.shape[1]), [f"{a:g}" for a in table.columns])
    axes.set_yticks(range(table.shape[0]), [str(n) for n in table.index])
    axes.set_xlabel(f"α of the {SYSTEM_LABEL[system]} system ({ALPHA_PARAMETER[system]})")
    axes.set_ylabel("RBFs (n_basis)")
    axes.set_title(title, fontsize=10)
    default = _cell(table, DEFAULT_N_BASIS, DEFAULT_ALPHA[system])
    if default is not None:
        axes.add_patch(
            Rectangle((default[1] - 0.5, default[0] - 0.5), 1, 1, fill=False, edgecolor="black", linewidth=2.5)
        )
    best = _cell(table, *best) if best is not None else None
    if best is not None:
        axes.plot(best[1] + 0.36, best[0] - 0.3, marker="*", color="black", markersize=7)


def _annotate(axes, image, values: np.ndarray, text) -> None:
    """Each cell's value, in black or white, whichever reads on the cell's colour."""
    colours = image.to_rgba(image.get_array())
    for (i, j), value in np.ndenumerate(values):
        r, g, b, _ = colours[i, j]
        dark = 0.299 * r + 0.587 * g + 0.114 * b < 0.5
        axes.text(j, i, text(value), ha="center", va="center", fontsize=7, color="white" if dark else "black")


def _norm(kind: str, values: np.ndarray, anchor: float):
    """Colour scale: log for errors; for PCC and peak rates one at least as wide as the criteria's margins,
    so that differences far inside a margin do not look like contrasts."""
    from matplotlib.colors import LogNorm, Normalize, TwoSlopeNorm

    finite = values[np.isfinite(values)]
    if not finite.size:
        return Normalize(0.0, 1.0)
    if kind == "error":
        return LogNorm(max(finite.min(), 1e-6), max(finite.max(), 1.01 * max(finite.min(), 1e-6)))
    if kind == "pcc":
        top = max(finite.max(), anchor if np.isfinite(anchor) else finite.max())
        return Normalize(min(finite.min(), top - 2 * PCC_MARGIN), top)
    span = max(np.abs(finite - anchor).max(), 2 * PEAK_MARGIN * abs(anchor))
    return TwoSlopeNorm(anchor, anchor - span, anchor + span)


def _indicator_panel(figure, axes, table, system: str, label: str, kind: str, best: tuple) -> None:
    plt = pyplot()

    values = table.to_numpy(float)
    cell = _cell(table, *best)
    anchor = values[cell] if cell is not None else np.nan
    cmap = plt.get_cmap({"error": "YlOrRd", "pcc": "YlGn", "ratio": "RdBu_r"}[kind]).with_extremes(bad="#dddddd")
    image = axes.imshow(np.ma.masked_invalid(values), cmap=cmap, norm=_norm(kind, values, anchor), aspect="auto")
    figure.colorbar(image, ax=axes, fraction=0.046, pad=0.03)
    digits = {"error": ".2g", "pcc": ".3f", "ratio": ".3f"}[kind]
    _annotate(axes, image, values, lambda v: "fails" if not np.isfinite(v) else format(v, digits))
    _grid_axes(axes, table, system, f"{SYSTEM_LABEL[system]}: {label}", best)


def _verdict_panel(axes, table, system: str, title: str, best: tuple | None = None) -> None:
    from matplotlib.colors import ListedColormap

    codes = np.vectorize(VERDICTS.index)(table.to_numpy(object))
    image = axes.imshow(
        codes,
        cmap=ListedColormap([_VERDICT_COLOURS[v] for v in VERDICTS]),
        vmin=-0.5,
        vmax=len(VERDICTS) - 0.5,
        aspect="auto",
    )
    _annotate(axes, image, table.to_numpy(object), lambda v: _VERDICT_SHORT[v])
    _grid_axes(axes, table, system, title, best)


def _legend(figure, extra=(), star: bool = True) -> None:
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles = [Patch(facecolor=_VERDICT_COLOURS[v], label=f"{v} ({_VERDICT_SHORT[v]})") for v in VERDICTS]
    handles.append(
        Patch(
            facecolor="none",
            edgecolor="black",
            linewidth=2.5,
            label=f"library default ({DEFAULT_N_BASIS} RBFs, α_p = {DEFAULT_ALPHA['position']:g}, "
            f"α_θ = {DEFAULT_ALPHA['theta']:g}, α_v = {DEFAULT_ALPHA['axis']:g})",
        )
    )
    handles += list(extra)
    handles += (
        []
        if not star
        else [
            Line2D(
                [],
                [],
                marker="*",
                color="black",
                linestyle="none",
                label="best reproduction (the criteria's reference)",
            )
        ]
    )
    figure.legend(handles=handles, loc="lower center", ncol=5, frameon=False, fontsize=9)


def _best_point(group, system: str) -> tuple | None:
    """(n_basis, α) of the fitted point of one case and system with the smallest reproduction error."""
    fitted = group[group["fit_ok"]]
    if not len(fitted):
        return None
    best = fitted.loc[fitted[INDICATORS[system][0][0]].idxmin()]
    return int(best["n_basis"]), float(best["alpha"])


def case_figure(frame, case: str, out: Path, stem: str) -> str:
    """One panel per system × indicator (and the verdict) for ``case``; returns the PNG's name."""
    plt = pyplot()

    figure, axes = plt.subplots(len(SYSTEMS), 4, figsize=(20, 4.2 * len(SYSTEMS) + 0.6))
    for row, system in enumerate(SYSTEMS):
        group = frame[(frame["case"] == case) & (frame["system"] == system)]
        best = _best_point(group, system)
        for column, (name, label, kind) in enumerate(INDICATORS[system]):
            table = group.pivot(index="n_basis", columns="alpha", values=name)
            _indicator_panel(figure, axes[row, column], table, system, label, kind, best)
        _verdict_panel(
            axes[row, 3],
            group.pivot(index="n_basis", columns="alpha", values="verdict"),
            system,
            f"{SYSTEM_LABEL[system]}: verdict",
            best,
        )
    figure.suptitle(
        f"EDMP sensitivity, {case}: reproduction error (R), worst similarity (G1–G3) and peak rate "
        f"(largest over R, G1–G3) against the RBFs and the system's α (the other α at their defaults)",
        fontsize=12,
    )
    _legend(figure)
    figure.tight_layout(rect=(0, 0.05, 1, 0.97))
    return save(figure, out, stem, svg_text=True)


def region_figure(frame, out: Path, stem: str, recommended: tuple) -> str:
    """The verdict over every case (the worst case's first failing criterion) per system."""
    plt = pyplot()
    from matplotlib.patches import Patch, Rectangle

    n_basis, alphas = recommended
    figure, axes = plt.subplots(1, len(SYSTEMS), figsize=(16, 5.6))
    cases = ", ".join(frame["case"].unique())
    for axis, system in zip(axes, SYSTEMS):
        group = frame[frame["system"] == system]
        table = group.pivot_table(index="n_basis", columns="alpha", values="verdict", aggfunc=_worst_verdict)
        _verdict_panel(axis, table, system, f"{SYSTEM_LABEL[system]} ({ALPHA_PARAMETER[system]})")
        pick = _cell(table, n_basis, alphas[system]) if n_basis is not None else None
        if pick is not None:
            axis.add_patch(
                Rectangle(
                    (pick[1] - 0.38, pick[0] - 0.38),
                    0.76,
                    0.76,
                    fill=False,
                    edgecolor="white",
                    linewidth=2,
                    linestyle="--",
                )
            )
    figure.suptitle(
        f"Where EDMP's parameters are good in every case ({cases}); a cell names the first failing "
        f"criterion of the worst case",
        fontsize=12,
    )
    pick = Patch(facecolor="#4daf4a", edgecolor="white", linestyle="--", linewidth=2, label="the study's pick")
    _legend(figure, [pick], star=False)
    figure.tight_layout(rect=(0, 0.1, 1, 0.95))
    return save(figure, out, stem, svg_text=True)


def _worst_verdict(values) -> str:
    """Of several cases' verdicts, the first non-good one (fit failures first)."""
    bad = [v for v in values if v != "good"]
    return min(bad, key=VERDICTS.index) if bad else "good"


# -- the section's text -----------------------------------------------------
def _point(n_basis, alpha) -> str:
    return f"({n_basis} RBFs, α = {alpha:g})"


def _unit(system: str) -> str:
    return " mm" if system == "position" else "°"


def describe_failures(frame) -> list[str]:
    """Reachability, fit failures and warnings over the whole grid."""
    fitted = frame[frame["fit_ok"]]
    lines = [
        f"Reachability does not discriminate: over all {len(fitted)} fitted grid points and the rows R, G1–G3 "
        f"the largest end error is {fitted['ape_max_position_mm'].max():.2g} mm in position, "
        f"{fitted['ape_max_theta_deg'].max():.2g}° in θ and {fitted['aae_max_deg'].max():.2g}° on the axis "
        f"(AAE): EDMP ends on its goal at τ by construction, so the study judges reproduction, similarity "
        f"and peak rates instead."
    ]
    failed = frame[~frame["fit_ok"]]
    if len(failed):
        for case, group in failed.groupby("case", sort=False):
            counts = ", ".join(map(str, sorted(group["n_basis"].unique())))
            lines.append(f"{case}: {len(group)} fits fail, at n_basis ∈ {{{counts}}} (\"{group['error'].iloc[0]}\").")
    else:
        lines.append("Every fit succeeds.")
    warned = frame[frame["warnings"] > 0]
    lines.append(
        "No GeneralizationWarning is raised at any grid point."
        if not len(warned)
        else f"{len(warned)} grid points raise GeneralizationWarnings ({int(warned['warnings'].sum())} in all), "
        f"e.g. {warned['system'].iloc[0]} {_point(warned['n_basis'].iloc[0], warned['alpha'].iloc[0])} "
        f"on {warned['case'].iloc[0]}: \"{warned['warning'].iloc[0][:160]}\"."
    )
    return lines


def describe_system(frame, system: str, table) -> str:
    """What the grid says about one system: the default's numbers and verdicts, the best point, the good region."""
    error = INDICATORS[system][0][0]
    group = frame[frame["system"] == system]
    default = group[group["is_default"]]
    parts = []
    for _, row in default.iterrows():
        fitted = group[(group["case"] == row["case"]) & group["fit_ok"]]
        best = fitted.loc[fitted[error].idxmin()]
        growth = _error_minimum_by_alpha(fitted, error)
        parts.append(
            f"{row['case']}: {row[error]:.3g}{_unit(system)} RMS at the default, "
            f"{best[error]:.3g}{_unit(system)} at best {_point(best['n_basis'], best['alpha'])}, verdict "
            f"'{row['verdict']}'; {growth}"
        )
    n_good, n_all = int(table.to_numpy().sum()), table.size
    default_alpha = DEFAULT_ALPHA[system]
    inside = bool(table.loc[DEFAULT_N_BASIS, default_alpha]) if DEFAULT_N_BASIS in table.index else False
    at_default_n = [a for a in table.columns if table.loc[DEFAULT_N_BASIS, a]] if DEFAULT_N_BASIS in table.index else []
    at_default_a = [n for n in table.index if table.loc[n, default_alpha]] if default_alpha in table.columns else []
    label = SYSTEM_LABEL[system][0].upper() + SYSTEM_LABEL[system][1:]
    return (
        f"{label} ({ALPHA_PARAMETER[system]}, default {_point(DEFAULT_N_BASIS, default_alpha)}): "
        + "; ".join(parts)
        + f". Good in every case: {n_good} of {n_all} grid points; the default is "
        + ("inside" if inside else "outside")
        + " the good region. At the default RBFs the good α are "
        + f"{{{', '.join(f'{a:g}' for a in at_default_n) or 'none'}}}, at the default α the good RBF counts "
        + f"{{{', '.join(map(str, at_default_a)) or 'none'}}}."
    )


def _error_minimum_by_alpha(fitted, error: str) -> str:
    """How the RBF count that reproduces best moves with α (the U-shape of the error over the RBFs)."""
    best = fitted.loc[fitted.groupby("alpha")[error].idxmin()]
    pairs = ", ".join(f"α = {a:g}: {n}" for a, n in zip(best["alpha"], best["n_basis"]))
    return f"the RBF count that reproduces best per α is {pairs}"


def describe_recommendation(recommended: tuple) -> str:
    n_basis, alphas = recommended
    if n_basis is None:
        return "No RBF count is good for all three systems in every case: the study cannot recommend a setting."
    picks = ", ".join(f"{ALPHA_PARAMETER[s]} = {alphas[s]:g}" for s in SYSTEMS)
    same = n_basis == DEFAULT_N_BASIS and all(alphas[s] == DEFAULT_ALPHA[s] for s in SYSTEMS)
    return (
        f"The study points to {n_basis} RBFs (the fewest at which every system has a good α in every case) with "
        f"{picks} (the α good for the most RBF counts, ties to the nearest default): "
        + (
            "the library's defaults."
            if same
            else f"not the library's defaults ({DEFAULT_N_BASIS} RBFs, "
            + ", ".join(f"{ALPHA_PARAMETER[s]} = {DEFAULT_ALPHA[s]:g}" for s in SYSTEMS)
            + ")."
        )
    )


def criteria_text() -> str:
    return (
        "A grid point is good when its fit succeeds without GeneralizationWarning, it reproduces R within "
        f"{REPRODUCTION_TOLERANCE['position']:g} mm (position) or {REPRODUCTION_TOLERANCE['theta']:g}° "
        f"(θ, axis) RMS, its worst PCC over G1–G3 is at most {PCC_MARGIN:g} below, and its peak rate "
        f"within {PEAK_MARGIN:.0%} of, those of the grid point that reproduces best (same case and system)."
    )


# -- the stage --------------------------------------------------------------
def run(ctx) -> Section:
    """The sensitivity study of one ``edmps-drake experiments`` run (see the module doc)."""
    import pandas as pd

    started = time.perf_counter()
    points = grid(ctx.quick)
    cases = ctx.cases
    ctx.progress(f"sensitivity: {len(points)} grid points × {len(cases)} cases")
    n_basis, alphas = (QUICK_N_BASIS, QUICK_ALPHA) if ctx.quick else (FULL_N_BASIS, FULL_ALPHA)
    engine = ctx.engine
    swept = time.perf_counter()
    rows = sweep(engine, cases, points, per_task=len(alphas))  # grid() runs α fastest: a task is a row
    swept = time.perf_counter() - swept
    frame = pd.DataFrame(rows)
    frame["verdict"] = verdicts(frame)
    write_parquet(frame.to_dict("records"), ctx.out / "sensitivity.parquet")
    tables = good_table(frame)
    recommended = recommend(tables)
    figures = [region_figure(frame, ctx.out, "sensitivity_region", recommended)]
    figures += [case_figure(frame, case.name, ctx.out, f"sensitivity_{slug(case.name)}") for case in cases]
    text = [
        f"Grid: n_basis ∈ {{{', '.join(map(str, n_basis))}}} × α ∈ {{{', '.join(f'{a:g}' for a in alphas)}}} "
        f"for each of the {len(SYSTEMS)} systems (the others at their defaults), EDMP with the tangent axis "
        f"system, fitted on each case's reference and generalized to R, G1–G3: {len(frame)} fits in "
        f"{swept:.1f} s on {engine.n_running_workers} Dask workers (one task per case, system and RBF count: "
        f"{len(alphas)} grid points).",
        criteria_text(),
        f"The similarity columns (worst PCCc, PCCr) follow the {DEFINITION_LABELS[SIMILARITY_DEFINITIONS]}: a "
        "goal that mirrors an axis of the demonstration would otherwise score about -1 on it at every grid point.",
        *describe_failures(frame),
    ]
    text += [describe_system(frame, system, tables[system]) for system in SYSTEMS]
    text.append(describe_recommendation(recommended))
    ctx.progress(f"sensitivity: {text[-1]}")
    return Section(
        "sensitivity",
        "Sensitivity to the number of RBFs and α",
        text=text,
        figures=figures,
        files=["sensitivity.parquet"],
        seconds=time.perf_counter() - started,
    )
