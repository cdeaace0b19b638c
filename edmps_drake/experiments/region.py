"""Fig. 5, the satisfactory region: which goal axes on the whole sphere each model generalizes to well.

For each case and model: fit on the case's reference (the learned mean;
EDMP as published: its own GMR mean, ``ExperimentCase.reference_for``;
``ExperimentCase.fit_model``: EDMP learns θ and v in the case's frame),
generalize with one ``generalize_batch`` call to a Fibonacci grid of goal axes
v_g over S² (:data:`N_GOALS`), each goal keeping the demonstrated goal angle
θ_g, position and start: goal quaternion q_f ⊗ [cos θ_g/2, sin θ_g/2 v_g] in
the case's frame q_f. Every generalization is scored with
:func:`~edmps_drake.metrics.evaluate_batch` in that frame (the paper's
definitions) and judged by two sets of criteria:

- :data:`PAPER_CRITERIA`, the headline: the paper's Fig. 5, AAE within 5° and
  PCCr ≥ 0.8 (its caption; Sec. 2.4 names the same bars for the axis);
- :data:`STRICT_CRITERIA`, the project's stricter set (labelled, not the
  paper's): AAE ≤ 1°, APE θ ≤ 1° and every moving coordinate of the
  per-coordinate PCCr (metrics ``definitions="project"``) ≥ 0.9.

The time grid is each model's own (``dt=None``: the reference's median sample
period, ~10 ms).

The paper finds every satisfactory goal on the demonstrated goal's
hemisphere; :func:`hemisphere_findings` measures where the satisfactory goals
lie here and why (reachability, similarity, the path's shape, the reading of
PCCr), and :func:`draw_hemisphere` plots it.

movement_primitives' ``CartesianDMP`` rolls out one goal after the other
(~25-80 ms a goal), so it is mapped on a seeded random 1/:data:`MP_STRIDE` of
the same grid (1/:data:`MP_STRIDE_QUICK` with ``--quick``), in chunks on the
run's Dask engine, submitted before the vectorized models are mapped so that
the workers roll them out meanwhile; its fraction is that subset's, printed
beside the other models' fractions on the same goals.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Sequence

import numpy as np
from threadpoolctl import threadpool_limits

from .._atomic import atomic_open
from .. import metrics
from ..math import quaternion as quat
from ..math import sphere
from ..math.sphere import fibonacci_sphere
from ..metrics import IndicatorsBatch, evaluate_batch_each
from ..trajectory import PoseTrajectory
from . import models, published
from .cases import ExperimentCase
from .models import VECTORIZED
from .plotting import pyplot, save, slug
from .section import Section

#: Goal axes of the map (the issue's bar: at least 10,000 over the whole sphere). --quick maps the same
#: 10,000 with the vectorized models (about a second each); only movement_primitives gets fewer.
N_GOALS = 10_000
N_GOALS_QUICK = 10_000
#: movement_primitives is mapped on a seeded random 1/MP_STRIDE of the grid's goals (1/MP_STRIDE_QUICK with
#: --quick): 1,000 and 50 goals a case (50 keeps --quick within its 5 minutes). Random, not every k-th: a Fibonacci lattice's every k-th point can
#: fall on a few meridians (every 250th does), which biased the fraction by 10 points.
MP_STRIDE = 10
MP_STRIDE_QUICK = 200
MP_SUBSET_SEED = 0
#: Chunks of the movement_primitives subset per case on the engine (a few per worker, for balance).
MP_CHUNKS = 8
#: Far-hemisphere goals per vectorized model whose axis-path length is measured (hemisphere_findings).
N_PATH_SAMPLES = 400
PATH_SAMPLE_SEED = 1
CSV = "region_map.csv"


@dataclass(frozen=True)
class Criteria:
    """One set of bars for a satisfactory goal axis.

    Attributes:
        key: short name (``"paper"``, ``"strict"``), the CSV verdict column's suffix.
        label: how it is printed.
        aae_max_deg: reachability: AAE at most this (deg).
        ape_theta_max_deg: reachability of the angle: APE θ at most this (deg); None: not judged.
        pcc_r_min: similarity: every moving (finite) PCCr coordinate at least this, and one at least.
        definitions: whose PCCr is judged: metrics' ``"paper"`` (one coefficient) or ``"project"`` (per
            coordinate).
    """

    key: str
    label: str
    aae_max_deg: float
    ape_theta_max_deg: Optional[float]
    pcc_r_min: float
    definitions: str

    def reached(self, aae: np.ndarray, ape_theta: np.ndarray) -> np.ndarray:
        """Reachability ``(B,)`` from AAE and APE θ ``(B,)`` (rad)."""
        ok = np.asarray(aae) <= np.radians(self.aae_max_deg)
        if self.ape_theta_max_deg is not None:
            ok = ok & (np.asarray(ape_theta) <= np.radians(self.ape_theta_max_deg))
        return ok

    def similar(self, pcc_r: np.ndarray) -> np.ndarray:
        """Similarity ``(B,)`` from PCCr ``(B, K)`` (NaN: a still coordinate, not judged; all NaN fails)."""
        pcc_r = np.asarray(pcc_r, dtype=float)
        moving = np.isfinite(pcc_r)
        return np.all(~moving | (pcc_r >= self.pcc_r_min), axis=-1) & np.any(moving, axis=-1)

    def verdict(self, aae: np.ndarray, ape_theta: np.ndarray, pcc_r: np.ndarray) -> np.ndarray:
        return self.reached(aae, ape_theta) & self.similar(pcc_r)


#: The headline: the paper's Fig. 5 (caption: "-5° - 5° AAE and 0.8-1 PCCr"), on its one PCCr.
PAPER_CRITERIA = Criteria(
    "paper",
    f"the paper's (Fig. 5): AAE ≤ {published.FIG5_AAE_MAX_DEG:g}° and PCCr ≥ {published.FIG5_PCC_R_MIN:g}",
    published.FIG5_AAE_MAX_DEG,
    None,
    published.FIG5_PCC_R_MIN,
    metrics.PAPER,
)
#: The project's stricter set, as the project judged before it read the paper's bars (not the paper's).
STRICT_CRITERIA = Criteria(
    "strict",
    "the project's stricter set (not the paper's): AAE ≤ 1°, APE θ ≤ 1° and "
    "every moving coordinate of the per-coordinate PCCr ≥ 0.9",
    1.0,
    1.0,
    0.9,
    metrics.PROJECT,
)
CRITERIA_SETS = (PAPER_CRITERIA, STRICT_CRITERIA)
CRITERIA = (
    f"headline, {PAPER_CRITERIA.label}, PCCr being the paper's one coefficient; second, "
    f"{STRICT_CRITERIA.label} (a coordinate moving less than 1 % of the largest axis coordinate's range is "
    "not judged, a row with no moving coordinate fails)"
)


@dataclass(frozen=True)
class RegionMap:
    """One model's map on one case.

    Attributes:
        case, model: labels.
        index: grid indices ``(n,)`` of the mapped goals (all of them, or the movement_primitives subset).
        stride: the subset's step through the grid (1: every goal).
        axes: their goal axes ``(n, 3)`` in the case's frame.
        indicators: :class:`~edmps_drake.metrics.IndicatorsBatch` of the n generalizations (the paper's).
        project_pcc_r: the per-coordinate PCCr ``(n, 3)`` of metrics' ``definitions="project"``.
        seconds: time of generalize_batch + scoring + verdict (summed over the chunks for a chunked map).
        wall_seconds: wall time of the map (the engine's for a chunked map).
        dt: the model's sample period, s.
        start_axis, goal_axis: the demonstrated start and goal axes ``(3,)`` in the case's frame.
    """

    case: str
    model: str
    index: np.ndarray
    stride: int
    axes: np.ndarray
    indicators: IndicatorsBatch
    project_pcc_r: np.ndarray
    seconds: float
    wall_seconds: float
    dt: float
    start_axis: np.ndarray
    goal_axis: np.ndarray

    def verdict_of(self, criteria: Criteria) -> np.ndarray:
        """``(n,)``: which goals meet ``criteria``."""
        pcc_r = self.indicators.pcc_r if criteria.definitions == metrics.PAPER else self.project_pcc_r
        return criteria.verdict(self.indicators.aae, self.indicators.ape[:, 3], pcc_r)

    @property
    def verdict(self) -> np.ndarray:
        """The headline verdict ``(n,)`` (:data:`PAPER_CRITERIA`)."""
        return self.verdict_of(PAPER_CRITERIA)

    @property
    def strict_verdict(self) -> np.ndarray:
        return self.verdict_of(STRICT_CRITERIA)

    @property
    def fraction(self) -> float:
        """The headline fraction: goals satisfactory by the paper's criteria."""
        return float(np.mean(self.verdict))

    @property
    def strict_fraction(self) -> float:
        return float(np.mean(self.strict_verdict))

    @property
    def from_goal(self) -> np.ndarray:
        """Angle ``(n,)`` (rad) of each goal axis from the demonstrated goal axis; > π/2: the far hemisphere."""
        return sphere.geodesic_distance(self.axes, self.goal_axis)

    @property
    def travel(self) -> np.ndarray:
        """Angle ``(n,)`` (rad) from the demonstrated start axis (where every movement starts) to each goal."""
        return sphere.geodesic_distance(self.axes, self.start_axis)

    @property
    def far(self) -> np.ndarray:
        """``(n,)``: the goal lies on the hemisphere opposite the demonstrated goal axis."""
        return self.from_goal > 0.5 * np.pi


def satisfactory(
    aae: np.ndarray, ape_theta: np.ndarray, pcc_r: np.ndarray, criteria: Criteria = PAPER_CRITERIA
) -> np.ndarray:
    """The verdict ``(B,)`` from AAE ``(B,)`` rad, APE θ ``(B,)`` rad and PCCr ``(B, K)`` (NaN = still)."""
    return criteria.verdict(aae, ape_theta, pcc_r)


def reached(aae: np.ndarray, ape_theta: np.ndarray, criteria: Criteria = PAPER_CRITERIA) -> np.ndarray:
    """Reachability ``(B,)`` by ``criteria`` (AAE and APE θ in rad)."""
    return criteria.reached(aae, ape_theta)


def similar(pcc_r: np.ndarray, criteria: Criteria = PAPER_CRITERIA) -> np.ndarray:
    """Similarity ``(B,)`` by ``criteria``: every moving (finite) PCCr coordinate ``(B, K)`` at its bar, one at least."""
    return criteria.similar(pcc_r)


def demonstrated_axes(reference: PoseTrajectory, frame: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """θ_g (rad) and the start and goal axes ``(3,)`` of ``reference`` in ``frame``."""
    theta, axis = quat.to_angle_axis(quat.multiply(quat.conjugate(frame), reference.quaternion))
    return float(theta[-1]), axis[0], axis[-1]


def map_goals(
    model, reference: PoseTrajectory, frame: np.ndarray, axes: np.ndarray, theta_g: float, timings: dict | None = None
) -> tuple[IndicatorsBatch, np.ndarray, float]:
    """Generalizes a fitted ``model`` to the goal axes ``(n, 3)`` (one call), scores and judges them.

    Returns the indicators (the paper's definitions), the headline verdict ``(n,)`` (:data:`PAPER_CRITERIA`)
    and the seconds these three steps took; ``timings``, when given, receives the split, ``"generalize"``
    and ``"score"`` (evaluate_batch + verdict), and the model's sample period ``"dt"``, all in s.
    """
    rows, verdict, seconds, _ = _map(model, reference, frame, axes, theta_g, False, timings)
    return rows, verdict, seconds


def score_goals(
    model, reference: PoseTrajectory, frame: np.ndarray, axes: np.ndarray, theta_g: float, timings: dict | None = None
) -> tuple[IndicatorsBatch, np.ndarray, float]:
    """:func:`map_goals`' indicators and seconds, with the per-coordinate PCCr ``(n, 3)`` of metrics'
    ``definitions="project"`` (the stricter set's), scored from the same decomposition as the paper's
    (:func:`~edmps_drake.metrics.evaluate_batch_each`: the seconds and ``timings["score"]`` cover both)."""
    rows, _, seconds, project_pcc_r = _map(model, reference, frame, axes, theta_g, True, timings)
    return rows, project_pcc_r, seconds


def _map(model, reference, frame, axes, theta_g, project: bool, timings):
    # One BLAS thread: the map's matrix products are thin (4×4 or basis-sized blocks over 10⁵-10⁶ rows),
    # where BLAS threads only synchronise; on the shared 2-core machine they doubled the generalize time.
    with threadpool_limits(limits=1, user_api="blas"):
        start = time.perf_counter()
        goal_p = np.broadcast_to(reference.position[-1], axes.shape)
        goal_q = quat.multiply(frame, quat.from_angle_axis(np.full(len(axes), theta_g), axes))
        batch = model.generalize_batch(goal_p, goal_q, *reference.start_pose)
        generalized = time.perf_counter()
        # Both sets of definitions from one decomposition of the batch (its angle and axis are the costly part).
        scored = evaluate_batch_each(
            reference,
            batch,
            goal_p,
            goal_q,
            frame_quaternion=frame,
            definitions=(metrics.PAPER, metrics.PROJECT) if project else (metrics.PAPER,),
        )
        rows = scored[metrics.PAPER]
        verdict = PAPER_CRITERIA.verdict(rows.aae, rows.ape[:, 3], rows.pcc_r)
        end = time.perf_counter()
        project_pcc_r = scored[metrics.PROJECT].pcc_r if project else None
    if timings is not None:
        timings.update(generalize=generalized - start, score=end - generalized, dt=float(batch.t[1] - batch.t[0]))
    return rows, verdict, end - start, project_pcc_r


def _map_chunk(item: tuple) -> tuple[IndicatorsBatch, np.ndarray, float, dict]:
    """Engine task: fit ``label`` on the case's reference and map one chunk of goal axes."""
    case, label, axes, theta_g = item
    # Wall-clock start and end (time.time: comparable across the workers of one machine) for the map's wall.
    timings = {"started": time.time()}
    scored = score_goals(
        case.fit_model(label), case.reference_for(label), case.frame_quaternion, axes, theta_g, timings
    )
    timings["ended"] = time.time()
    return (*scored, timings)


def case_maps(
    case: ExperimentCase, labels: Sequence[str], axes: np.ndarray, mp_stride: int, engine=None, progress=print
) -> list[RegionMap]:
    """The region map of each model in ``labels`` on ``case``; the looping models on a random 1/``mp_stride``
    of the goals (:func:`subset_indices`), in chunks on ``engine`` (a :class:`~edmps_drake.experiments.sweep.SweepEngine`)."""
    # Each model's own reference (EDMP as published: the paper's GMR mean) gives θ_g, the goal and start.
    demonstrated = {label: demonstrated_axes(case.reference_for(label), case.frame_quaternion) for label in labels}
    stride = {label: 1 if label in VECTORIZED else mp_stride for label in labels}
    index = {label: subset_indices(len(axes), stride[label]) for label in labels}
    # The looping models' chunks go to the engine first: its workers roll them out while this process maps
    # the vectorized models, and they are gathered in the order of the labels.
    sweeps = {
        label: _submit_chunks(case, label, axes[index[label]], demonstrated[label][0], engine)
        for label in labels
        if stride[label] != 1
    }
    maps = []
    for label in labels:
        theta_g, start_axis, goal_axis = demonstrated[label]
        if stride[label] == 1:
            timings = {}
            rows, project_pcc_r, seconds = score_goals(
                case.fit_model(label), case.reference_for(label), case.frame_quaternion, axes, theta_g, timings
            )
            wall = seconds
        else:
            rows, project_pcc_r, seconds, timings, wall = _gather_chunks(sweeps[label])
        maps.append(
            RegionMap(
                case.name,
                label,
                index[label],
                stride[label],
                axes[index[label]],
                rows,
                project_pcc_r,
                seconds,
                wall,
                timings["dt"],
                start_axis,
                goal_axis,
            )
        )
        progress(f"region {case.name}: {label}: {_coverage(maps[-1])}")
    return maps


def subset_indices(n: int, stride: int) -> np.ndarray:
    """Sorted indices of a seeded random ``n // stride`` of ``n`` goals (all of them for ``stride`` 1)."""
    if stride == 1:
        return np.arange(n)
    return np.sort(np.random.default_rng(MP_SUBSET_SEED).choice(n, n // stride, replace=False))


def same_goals(maps: Sequence[RegionMap]) -> list[str]:
    """For each subset map: the whole-grid maps' fractions on the very goals of that subset (one case)."""
    lines = []
    for m in (m for m in maps if m.stride != 1):
        whole = [w for w in maps if w.stride == 1 and w.case == m.case]
        if whole:
            lines.append(
                f"{m.case}: on the {len(m.verdict):,} goals {m.model} was mapped on, by the paper's criteria, "
                + ", ".join(f"{w.model} {100.0 * w.verdict[m.index].mean():.1f} %" for w in whole)
                + f" (against {100.0 * m.fraction:.1f} %)."
            )
    return lines


def _submit_chunks(case: ExperimentCase, label: str, axes: np.ndarray, theta_g: float, engine):
    """:func:`score_goals` of ``axes`` in :data:`MP_CHUNKS` tasks submitted to ``engine`` (a running sweep)."""
    chunks = np.array_split(axes, min(MP_CHUNKS, len(axes)))
    return engine.submit(
        _map_chunk, [(case, label, chunk, theta_g) for chunk in chunks], name=f"region {case.name} {label}"
    )


def _gather_chunks(sweep):
    """The parts of a :func:`_submit_chunks` sweep joined in order: indicators, per-coordinate PCCr, the
    workers' summed seconds, the first part's timings and the map's wall time on the engine (its first
    task's start to its last task's end, so the time the tasks waited behind others is not counted)."""
    parts = sweep.gather()
    rows = IndicatorsBatch.concatenate([part[0] for part in parts])
    project_pcc_r = np.concatenate([part[1] for part in parts])
    wall = max(part[3]["ended"] for part in parts) - min(part[3]["started"] for part in parts)
    return rows, project_pcc_r, float(sum(part[2] for part in parts)), parts[0][3], wall


def _coverage(m: RegionMap) -> str:
    n = len(m.verdict)
    timing = (
        f"map {m.seconds:.2f} s for {n:,} goals at dt = {1e3 * m.dt:.2f} ms"
        if m.stride == 1
        else f"a random 1/{m.stride} of the grid at dt = {1e3 * m.dt:.2f} ms; "
        f"{1e3 * m.seconds / n:.1f} ms a goal in a worker, {m.wall_seconds:.1f} s wall on the engine, "
        f"≈ {m.seconds / n * N_GOALS:.0f} s for {N_GOALS:,} goals on one worker"
    )
    reach = 100.0 * np.mean(PAPER_CRITERIA.reached(m.indicators.aae, m.indicators.ape[:, 3]))
    shape = 100.0 * np.mean(PAPER_CRITERIA.similar(m.indicators.pcc_r))
    strict = m.strict_verdict
    return (
        f"{int(m.verdict.sum()):,} of {n:,} goal axes satisfactory by the paper's criteria "
        f"({100.0 * m.fraction:.1f} %; reached {reach:.1f} %, similar {shape:.1f} %; "
        f"{int(np.sum(m.verdict & m.far)):,} of them on the far hemisphere); by the project's stricter set "
        f"{int(strict.sum()):,} ({100.0 * m.strict_fraction:.1f} %; {int(np.sum(strict & m.far)):,} on the "
        f"far hemisphere); {timing}"
    )


def write_csv(maps: Sequence[RegionMap], path: Path) -> Path:
    """``region_map.csv``: one row per (case, model, goal axis): the axis, where it lies (its angle from the
    demonstrated goal and start axes, the far hemisphere), its indicators (SI; the paper's definitions, and the
    per-coordinate PCCr of the project's) and both verdicts."""
    import pandas as pd

    frames = []
    for m in maps:
        rows = m.indicators
        columns = {
            "case": m.case,
            "model": m.model,
            "goal": m.index,
            "axis_x": m.axes[:, 0],
            "axis_y": m.axes[:, 1],
            "axis_z": m.axes[:, 2],
            "from_goal_rad": m.from_goal,
            "travel_rad": m.travel,
            "far_hemisphere": m.far,
        }
        # Column names carry their SI unit (rpe is a ratio; the PCCs have none).
        for name, units in (("ape", ("m", "m", "m", "rad")), ("rpe", ("ratio",) * 4), ("pcc_c", ("",) * 4)):
            for j, (coordinate, unit) in enumerate(zip(("x", "y", "z", "theta"), units)):
                columns[f"{name}_{coordinate}" + (f"_{unit}" if unit else "")] = getattr(rows, name)[:, j]
        columns["aae_rad"] = rows.aae
        columns["pcc_r"] = rows.pcc_r[:, 0]
        for j, coordinate in enumerate("xyz"):
            columns[f"pcc_r_{coordinate}_project"] = m.project_pcc_r[:, j]
        columns["orientation_error_rad"] = rows.orientation_error
        columns["satisfactory"] = m.verdict
        columns["satisfactory_strict"] = m.strict_verdict
        frames.append(pd.DataFrame(columns))
    # Full precision (the shortest repr that reads back exactly): the verdict recomputed from the file
    # must be the printed one, even for indicators on a threshold.
    with atomic_open(path) as stream:
        pd.concat(frames, ignore_index=True).to_csv(stream, index=False)
    return Path(path)


def plot_case(
    maps: Sequence[RegionMap], reference: PoseTrajectory, frame: np.ndarray, out: Path, stem: str
) -> list[str]:
    """:func:`draw_case` written as ``stem``.png and .svg in ``out``; returns the PNG's name."""
    return [save(draw_case(maps, reference, frame), out, stem)]


#: Colours of the map: satisfactory by both sets, by the paper's only, by the stricter set only, by neither.
COLOURS = {"both": "#2a9d3a", "paper": "#a6d96a", "strict": "#fdae61", "neither": "#c8c8c8"}


def draw_case(maps: Sequence[RegionMap], reference: PoseTrajectory, frame: np.ndarray):
    """The maps of one case as Mollweide panels of the goal-axis sphere (a matplotlib Figure).

    Green: satisfactory by the paper's criteria (dark: by the stricter set too); orange: by the stricter
    set only; grey: by neither. The dashed curve bounds the demonstrated goal's hemisphere.
    """
    plt = pyplot()
    from matplotlib.lines import Line2D

    theta_g, start_axis, goal_axis = demonstrated_axes(reference, frame)
    columns = min(3, len(maps))
    rows = -(-len(maps) // columns)
    figure = plt.figure(figsize=(5.2 * columns, 3.3 * rows + 1.5))
    for k, m in enumerate(maps):
        ax = figure.add_subplot(rows, columns, k + 1, projection="mollweide")
        longitude, latitude = _lon_lat(m.axes)
        size = float(np.clip(2e4 / len(m.axes), 2.0, 40.0))  # dot area ∝ sphere area per goal (pt²)
        paper, strict = m.verdict, m.strict_verdict
        for mask, colour in (
            (~paper & ~strict, COLOURS["neither"]),
            (paper & ~strict, COLOURS["paper"]),
            (~paper & strict, COLOURS["strict"]),
            (paper & strict, COLOURS["both"]),
        ):
            ax.scatter(longitude[mask], latitude[mask], s=size, c=colour, linewidths=0, rasterized=True)
        for lon, lat in _boundary(goal_axis):
            ax.plot(lon, lat, ls="--", lw=1.0, c="black", alpha=0.7)
        for axis, marker in ((goal_axis, "*"), (start_axis, "^")):
            lon, lat = _lon_lat(axis[None])
            ax.scatter(lon, lat, s=140, marker=marker, c="#d62728", edgecolors="black", linewidths=0.8, zorder=3)
        subset = "" if m.stride == 1 else f" (random 1/{m.stride})"
        ax.set_title(
            f"{m.model}\npaper's criteria {100.0 * m.fraction:.1f} %, stricter set "
            f"{100.0 * m.strict_fraction:.1f} % of {len(m.verdict):,}{subset}",
            fontsize=9.5,
        )
        ax.tick_params(labelsize=7)
        ax.grid(True, alpha=0.4)
        if k % columns == 0:
            ax.set_ylabel("elevation asin(v_z) (deg)", fontsize=8)
        if k >= len(maps) - columns:
            ax.set_xlabel("azimuth atan2(v_y, v_x) (deg)", fontsize=8)
    handles = [
        Line2D([], [], ls="", marker="o", color=COLOURS["both"], label="satisfactory by both sets"),
        Line2D([], [], ls="", marker="o", color=COLOURS["paper"], label="by the paper's criteria only"),
        Line2D([], [], ls="", marker="o", color=COLOURS["strict"], label="by the stricter set only"),
        Line2D([], [], ls="", marker="o", color=COLOURS["neither"], label="by neither"),
        Line2D([], [], ls="--", color="black", label="edge of the demonstrated goal's hemisphere"),
        Line2D([], [], ls="", marker="*", ms=12, mfc="#d62728", mec="black", label="demonstrated goal axis"),
        Line2D([], [], ls="", marker="^", ms=9, mfc="#d62728", mec="black", label="demonstrated start axis"),
    ]
    figure.legend(handles=handles, loc="lower center", ncol=4, fontsize=8.5, frameon=False)
    figure.suptitle(
        f"Satisfactory region, {maps[0].case}: goal axis v_g in the skill's frame "
        f"(θ_g = {np.degrees(theta_g):.1f}°, demonstrated goal position and start)\n"
        f"headline: {PAPER_CRITERIA.label}; second: {STRICT_CRITERIA.label}",
        fontsize=10,
    )
    figure.tight_layout(rect=(0.0, 0.08, 1.0, 0.94))
    return figure


def _lon_lat(axes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return np.arctan2(axes[:, 1], axes[:, 0]), np.arcsin(np.clip(axes[:, 2], -1.0, 1.0))


def _boundary(goal_axis: np.ndarray, n: int = 721) -> list[tuple[np.ndarray, np.ndarray]]:
    """The great circle 90° from ``goal_axis`` as (longitude, latitude) pieces, split where it wraps at ±180°."""
    u = sphere.perpendicular(goal_axis)
    w = np.cross(goal_axis, u)
    angle = np.linspace(0.0, 2.0 * np.pi, n)
    lon, lat = _lon_lat(np.cos(angle)[:, None] * u + np.sin(angle)[:, None] * w)
    cuts = np.flatnonzero(np.abs(np.diff(lon)) > np.pi) + 1
    return [(a, b) for a, b in zip(np.split(lon, cuts), np.split(lat, cuts)) if len(a) > 1]


# -- the far hemisphere: where the satisfactory goals lie, and why -------------------------------------

#: Bins of the goal's angle from the demonstrated goal axis (deg) for the hemisphere figure.
HEMISPHERE_BINS = np.arange(0.0, 181.0, 10.0)


@dataclass(frozen=True)
class PathShapes:
    """The axis paths of some generalizations, measured (:func:`path_shapes`).

    Attributes:
        ratio: ``(n,)`` arc length over the commanded travel (start axis to goal axis): 1 for a geodesic.
        turn_back: ``(n, 3)`` per axis coordinate, the share of its range that is not net change (0: it moves
            one way; near 1: it comes back to where it started).
        reference_turn_back: ``(n, 3)`` the same of the demonstration turned goal onto goal (the rotation of
            the project's per-coordinate PCCr, :func:`~edmps_drake.metrics.reference_rotation`).
    """

    ratio: np.ndarray
    turn_back: np.ndarray
    reference_turn_back: np.ndarray


def _turn_back(path: np.ndarray) -> np.ndarray:
    """``(..., M, 3)`` -> ``(..., 3)``: 1 - |end - start| / range per coordinate (0 where it does not move)."""
    span = np.ptp(path, axis=-2)
    net = np.abs(path[..., -1, :] - path[..., 0, :])
    return np.where(span > 1e-12, 1.0 - net / np.maximum(span, 1e-12), 0.0)


def path_shapes(case: ExperimentCase, label: str, axes: np.ndarray) -> PathShapes:
    """:class:`PathShapes` of ``label``'s generalizations to the goal axes ``(n, 3)`` of ``case``, against the
    trajectory the model is fitted on and mapped from (:meth:`ExperimentCase.reference_for`)."""
    own = case.reference_for(label)
    theta_g, _, _ = demonstrated_axes(own, case.frame_quaternion)
    goal_p = np.broadcast_to(own.position[-1], axes.shape)
    goal_q = quat.multiply(case.frame_quaternion, quat.from_angle_axis(np.full(len(axes), theta_g), axes))
    batch = case.fit_model(label).generalize_batch(goal_p, goal_q, *own.start_pose)
    _, axis = quat.to_angle_axis(quat.multiply(quat.conjugate(case.frame_quaternion), batch.quaternion))
    # The arc length is the same on either (θ, v) branch; the travel and the coordinates on the goal's.
    axis = axis * np.where(np.einsum("bi,bi->b", axis[:, -1], axes) < 0.0, -1.0, 1.0)[:, None, None]
    arc = np.sum(sphere.geodesic_distance(axis[:, 1:], axis[:, :-1]), axis=1)
    ratio = arc / np.maximum(sphere.geodesic_distance(axis[:, 0], axes), 1e-9)
    reference = own.relative_to(case.frame_quaternion)
    phase = (reference.t - reference.t[0]) / reference.duration
    fraction = (batch.t - batch.t[0]) / (batch.t[-1] - batch.t[0])
    ref_axis = np.column_stack([np.interp(fraction, phase, reference.axis[:, j]) for j in range(3)])
    R = metrics.reference_rotation(ref_axis[0], ref_axis[-1], axis[:, 0], axes)
    turned = np.einsum("bij,mj->bmi", R, ref_axis)
    return PathShapes(ratio, _turn_back(axis), _turn_back(turned))


def demonstrated_ratio(case: ExperimentCase) -> float:
    """Arc length over travel of the demonstration itself (the reference's axis path)."""
    reference = case.reference.relative_to(case.frame_quaternion)
    axis = reference.axis
    arc = float(np.sum(sphere.geodesic_distance(axis[1:], axis[:-1])))
    return arc / max(float(sphere.geodesic_distance(axis[0], axis[-1])), 1e-9)


def far_samples(m: RegionMap, n: int = N_PATH_SAMPLES) -> np.ndarray:
    """Sorted positions in ``m`` of a seeded random ``n`` of its far-hemisphere goals (all when fewer)."""
    far = np.flatnonzero(m.far)
    return np.sort(np.random.default_rng(PATH_SAMPLE_SEED).choice(far, min(n, len(far)), replace=False))


def hemisphere_findings(
    maps: Sequence[RegionMap], shapes: dict[str, tuple[np.ndarray, PathShapes]], demonstrated: float
) -> list[str]:
    """What the maps of one case say about the far hemisphere (measured): per model, how many satisfactory
    goals lie there, and the reachability, similarity and path shape behind it. ``shapes``: model -> (the
    positions in its map of sampled far goals, :func:`path_shapes` of them), for the vectorized models;
    ``demonstrated``: the demonstration's own arc length over travel."""
    case = maps[0].case
    n_far = int(np.sum(maps[0].far)) if maps[0].stride == 1 else None
    counts = "; ".join(
        f"{m.model} {int(np.sum(m.verdict & m.far)):,} of its {int(m.verdict.sum()):,} satisfactory "
        f"goals ({100.0 * np.mean(m.verdict[m.far]):.1f} % of the far goals it was mapped on)"
        for m in maps
    )
    text = [
        f"{case}: the paper (Sec. 3.1, Fig. 5) finds every reachable goal on the demonstrated goal's "
        "hemisphere and expects the others to correlate negatively. Here the far hemisphere (goal axis more "
        "than 90° from the demonstrated one) holds "
        + (f"{n_far:,} of the {len(maps[0].verdict):,} grid goals" if n_far is not None else "half the goals")
        + f", and by the paper's criteria: {counts}."
    ]
    why = []
    for m in maps:
        far, rows = m.far, m.indicators
        if not far.any():
            continue
        reached_far = PAPER_CRITERIA.reached(rows.aae[far], rows.ape[far, 3])
        similar_far = PAPER_CRITERIA.similar(rows.pcc_r[far])
        worst_coordinate = np.nanmin(np.where(np.isfinite(m.project_pcc_r), m.project_pcc_r, np.inf), axis=1)
        negative = worst_coordinate < 0.0
        per_coordinate = PAPER_CRITERIA.reached(rows.aae, rows.ape[:, 3]) & Criteria(
            "", "", 0.0, None, published.FIG5_PCC_R_MIN, metrics.PROJECT
        ).similar(m.project_pcc_r)
        item = (
            f"{m.model}: reached (AAE ≤ {PAPER_CRITERIA.aae_max_deg:g}°) {100.0 * reached_far.mean():.1f} %, "
            f"largest AAE {np.degrees(np.nanmax(rows.aae[far])):.2f}°; similar (PCCr ≥ "
            f"{PAPER_CRITERIA.pcc_r_min:g}) {100.0 * similar_far.mean():.1f} %, median PCCr "
            f"{np.nanmedian(rows.pcc_r[far, 0]):.3f}"
        )
        if m.model in shapes and len(shapes[m.model][0]):
            where, shape = shapes[m.model]
            item += (
                f"; axis-path length over commanded travel median {np.median(shape.ratio):.3f} (90th "
                f"percentile {np.percentile(shape.ratio, 90):.3f}) over {len(where)} sampled far goals"
            )
        item += (
            f"; a negative coordinate in the per-coordinate PCCr on {100.0 * negative[far].mean():.1f} % of the "
            f"far goals and {100.0 * negative[~far].mean():.1f} % of the near ones, and with that PCCr the "
            f"paper's bars would keep {int(np.sum(per_coordinate & far)):,} far goals"
        )
        if m.model in shapes and len(shapes[m.model][0]):
            where, shape = shapes[m.model]
            below = m.project_pcc_r[where] < 0.0
            others = ~below & np.isfinite(m.project_pcc_r[where])
            if below.any():
                item += (
                    f"; on the sampled far goals, a coordinate whose per-coordinate PCCr is negative turns "
                    f"back over a median {100.0 * np.median(shape.turn_back[below]):.0f} % of its range, the "
                    f"turned demonstration's over {100.0 * np.median(shape.reference_turn_back[below]):.0f} %, "
                    f"against {100.0 * np.median(shape.turn_back[others]):.0f} % for the other coordinates"
                )
        why.append(item)
    text.append(
        f"{case}, measured on the far hemisphere, per model: "
        + "; ".join(why)
        + f". The demonstration's own axis path is {demonstrated:.3f} times its travel."
    )
    edmp = [m for m in maps if (m.model in models.EDMP_LABELS or m.model.startswith("EDMP")) and m.far.any()]
    if edmp:
        text.append(f"{case}: why. " + _why(edmp))
    return text


def _why(edmp: Sequence[RegionMap]) -> str:
    """The far-hemisphere explanation for the EDMP variants' maps ``edmp``, from their numbers."""

    def far_reached(m):
        return PAPER_CRITERIA.reached(m.indicators.aae[m.far], m.indicators.ape[m.far, 3])

    reaching = [m for m in edmp if far_reached(m).all()]
    missing = [m for m in edmp if not far_reached(m).all()]
    text = (
        "Neither of the paper's bars depends on the hemisphere: a far goal fails only when the model misses it "
        "(AAE) or its axis path stops correlating with the demonstration turned by R_o^ô (PCCr)."
    )
    if reaching:
        largest = max(np.degrees(np.nanmax(m.indicators.aae[m.far])) for m in reaching)
        share = min(100.0 * np.mean(PAPER_CRITERIA.similar(m.indicators.pcc_r[m.far])) for m in reaching)
        exact = [m.model for m in reaching if np.degrees(np.nanmax(m.indicators.aae[m.far])) < 0.01]
        text += (
            f" {', '.join(m.model for m in reaching)} end on their goal axis wherever it lies (largest AAE on "
            f"the far hemisphere {largest:.2f}°"
            + (f"; {', '.join(exact)} within 0.01°, as a terminal projection onto the goal makes it" if exact else "")
            + f"), and their PCCr stays at {PAPER_CRITERIA.pcc_r_min:g} or more on at least "
            f"{share:.1f} % of the far goals: the turned demonstration moves along ô, the start-to-goal "
            "chord, as the generalized path does, and the vector correlation measures that common motion "
            "(path lengths above)."
        )
    for m in missing:
        text += (
            f" {m.model} misses {100.0 * np.mean(~far_reached(m)):.1f} % of the far goals by more than "
            f"{PAPER_CRITERIA.aae_max_deg:g}° AAE."
        )
    return text + (
        " The negative correlations the paper reports for the far side appear here only in the "
        "per-coordinate reading of PCCr (the hemisphere figure): on a long arc an axis coordinate turns "
        "back while the turned demonstration's goes mostly one way (the shares above). Which reading "
        "gives the paper one PCCr for a 3-D path it does not say (metrics module doc); the hemisphere "
        "claim follows the reading, not the criteria."
    )


def draw_hemisphere(by_case: dict[str, Sequence[RegionMap]]):
    """Per case (rows): the paper-satisfactory fraction, the reached fraction and the median PCCr (the paper's
    one, and the per-coordinate reading's worst coordinate) against the goal's angle from the demonstrated
    goal axis, per model (a matplotlib Figure)."""
    plt = pyplot()
    figure, axes = plt.subplots(len(by_case), 3, figsize=(15.5, 3.6 * len(by_case) + 0.8), squeeze=False)
    centres = 0.5 * (HEMISPHERE_BINS[1:] + HEMISPHERE_BINS[:-1])
    colours = plt.get_cmap("tab10")
    for row, (case, maps) in enumerate(by_case.items()):
        for k, m in enumerate(maps):
            which = np.digitize(np.degrees(m.from_goal), HEMISPHERE_BINS[1:-1])
            rows = m.indicators
            worst = np.nanmin(np.where(np.isfinite(m.project_pcc_r), m.project_pcc_r, np.inf), axis=1)
            worst = np.where(np.isfinite(worst), worst, np.nan)
            series = [
                (m.verdict, np.mean),
                (PAPER_CRITERIA.reached(rows.aae, rows.ape[:, 3]), np.mean),
                (rows.pcc_r[:, 0], np.nanmedian),
            ]
            for col, (values, stat) in enumerate(series):
                curve = [stat(values[which == b]) if np.any(which == b) else np.nan for b in range(len(centres))]
                axes[row, col].plot(
                    centres,
                    100.0 * np.asarray(curve, float) if col < 2 else curve,
                    "-o",
                    ms=3,
                    color=colours(k),
                    label=m.model,
                )
            per = [np.nanmedian(worst[which == b]) if np.any(which == b) else np.nan for b in range(len(centres))]
            axes[row, 2].plot(centres, per, "--", color=colours(k), lw=1.0)
        titles = (
            "satisfactory by the paper's criteria (%)",
            f"reached: AAE ≤ {PAPER_CRITERIA.aae_max_deg:g}° (%)",
            "median PCCr: the paper's (solid),\nthe per-coordinate reading's worst coordinate (dashed)",
        )
        for col, title in enumerate(titles):
            ax = axes[row, col]
            ax.axvline(90.0, color="black", ls=":", lw=1.0)
            ax.set_title(f"{case}: {title}", fontsize=9)
            if col < 2:
                ax.set_ylim(-3.0, 103.0)
            ax.set_xlim(0.0, 180.0)
            ax.grid(True, alpha=0.3)
            ax.set_xlabel(
                "goal axis from the demonstrated goal axis (deg); right of 90°: the far hemisphere", fontsize=8
            )
        axes[row, 2].axhline(PAPER_CRITERIA.pcc_r_min, color="#2a9d3a", lw=1.0)
        axes[row, 2].axhline(0.0, color="grey", lw=0.8)
        axes[row, 2].set_ylim(-1.05, 1.05)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    figure.legend(handles, labels, loc="lower center", ncol=4, fontsize=8.5, frameon=False)
    figure.suptitle("The far hemisphere: the paper finds nothing satisfactory right of 90°", fontsize=11)
    figure.tight_layout(rect=(0.0, 0.07, 1.0, 0.96))
    return figure


def _table(maps: Sequence[RegionMap]) -> str:
    lines = [
        "| case | model | goals mapped | satisfactory (paper's criteria) | covered | of them on the far "
        "hemisphere | covered (stricter set) | map time (s) |",
        "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for m in maps:
        goals = f"{len(m.verdict):,}" + ("" if m.stride == 1 else f" (random 1/{m.stride})")
        seconds = (
            f"{m.seconds:.2f}"
            if m.stride == 1
            else f"{m.seconds:.1f} in workers ({1e3 * m.seconds / len(m.verdict):.1f} ms a goal), "
            f"{m.wall_seconds:.1f} wall"
        )
        lines.append(
            f"| {m.case} | {m.model} | {goals} | {int(m.verdict.sum()):,} | "
            f"{100.0 * m.fraction:.1f} % | {int(np.sum(m.verdict & m.far)):,} | "
            f"{100.0 * m.strict_fraction:.1f} % | {seconds} |"
        )
    return "\n".join(lines)


def run(ctx, labels: Optional[Sequence[str]] = None, n_goals: int | None = None) -> Section:
    """Fig. 5 for every case of ``ctx``: ``region_map.csv``, one map per case, the hemisphere figure and the
    covered fractions.

    ``labels`` (default: whatever :data:`.models.MODEL_LABELS` lists) and ``n_goals`` (default
    :data:`N_GOALS`, :data:`N_GOALS_QUICK` with ``ctx.quick``) narrow the run (tests); the engine is started
    only when a looping model is among the labels.
    """
    start = time.perf_counter()
    labels = tuple(models.MODEL_LABELS) if labels is None else tuple(labels)
    n_goals = (N_GOALS_QUICK if ctx.quick else N_GOALS) if n_goals is None else n_goals
    axes = fibonacci_sphere(n_goals)
    stride = MP_STRIDE_QUICK if ctx.quick else MP_STRIDE
    engine = ctx.engine if any(label not in VECTORIZED for label in labels) else None
    maps, figures, by_case, hemisphere = [], [], {}, []
    for case in ctx.cases:
        ctx.progress(f"region {case.name}: {len(labels)} models on {n_goals:,} goal axes")
        case_list = case_maps(case, labels, axes, stride, engine, ctx.progress)
        maps += case_list
        by_case[case.name] = case_list
        figures += plot_case(case_list, case.reference, case.frame_quaternion, ctx.out, f"region_map_{slug(case.name)}")
        shapes = {}
        for m in case_list:
            if m.stride == 1 and m.far.any():
                where = far_samples(m)
                shapes[m.model] = (where, path_shapes(case, m.model, m.axes[where]))
        hemisphere += hemisphere_findings(case_list, shapes, demonstrated_ratio(case))
    figures.append(save(draw_hemisphere(by_case), ctx.out, "region_hemisphere"))
    write_csv(maps, ctx.out / CSV)
    text = [
        f"Goal axes: a Fibonacci grid of {n_goals:,} unit vectors over the whole sphere in each case's frame "
        "(the frame the skill learned θ and v in); each goal keeps the demonstrated goal angle θ_g, goal "
        "position and start. One generalize_batch call per model, on the model's own time grid (dt = None: the "
        "reference's median sample period, fitted to τ; printed per map), scored at τ with evaluate_batch "
        "(the paper's definitions; the per-coordinate PCCr of the project's for the stricter set).",
        f"Criteria: {CRITERIA}. The headline map and fraction are the paper's; the stricter set is the "
        "project's own, shown second.",
        f"movement_primitives' CartesianDMP loops per goal: it is mapped on a seeded random 1/{stride} of the "
        "same grid, in chunks on the Dask engine; its fraction is that subset's (the other models' fractions on "
        "the same goals are given beside it) and its time is the workers' summed compute (fit excluded) and "
        "the map's wall time.",
        "Map time = generalize_batch + evaluate_batch + verdict, fit excluded, measured in this run (a busy "
        "machine makes it longer).",
    ]
    text += [f"{m.case}, {m.model}: {_coverage(m)}." for m in maps]
    text += same_goals(maps)
    text += hemisphere
    return Section(
        "region",
        "Fig. 5 — the satisfactory region",
        text,
        figures=figures,
        tables=[
            (
                "Covered fraction of the goal-axis sphere per case and model, by the paper's criteria "
                "(headline) and by the project's stricter set",
                _table(maps),
            )
        ],
        files=[CSV],
        seconds=time.perf_counter() - start,
    )
