"""Fig. 5, the satisfactory region: which goal axes on the whole sphere each model generalizes to well.

For each case and model: fit on the case's reference (the learned mean;
EDMP as published: its own GMR mean, ``ExperimentCase.reference_for``;
``ExperimentCase.fit_model``: EDMP learns θ and v in the case's frame),
generalize with one ``generalize_batch`` call to a Fibonacci grid of goal axes
v_g over S² (:data:`N_GOALS`), each goal keeping the demonstrated goal angle
θ_g, position and start: goal quaternion q_f ⊗ [cos θ_g/2, sin θ_g/2 v_g] in
the case's frame q_f. Every generalization is scored with
:func:`~edmps_drake.metrics.evaluate_batch` in that frame and judged by
:func:`satisfactory`. The time grid is each model's own (``dt=None``: the
reference's median sample period, ~10 ms).

movement_primitives' ``CartesianDMP`` rolls out one goal after the other
(~25-80 ms a goal), so it is mapped on a seeded random 1/:data:`MP_STRIDE` of
the same grid (1/:data:`MP_STRIDE_QUICK` with ``--quick``), in chunks on the
run's Dask engine; its fraction is that subset's, printed beside the other
models' fractions on the same goals.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
from threadpoolctl import threadpool_limits

from ..math import quaternion as quat
from ..metrics import IndicatorsBatch, evaluate_batch
from ..trajectory import PoseTrajectory
from .cases import ExperimentCase
from .models import MODEL_LABELS, VECTORIZED
from .plotting import pyplot, save, slug
from .section import Section

#: Goal axes of the map (the issue's bar: at least 10,000 over the whole sphere). --quick maps the same
#: 10,000 with the vectorized models (about a second each); only movement_primitives gets fewer.
N_GOALS = 10_000
N_GOALS_QUICK = 10_000
#: movement_primitives is mapped on a seeded random 1/MP_STRIDE of the grid's goals (1/MP_STRIDE_QUICK with
#: --quick): 1,000 and 100 goals a case. Random, not every k-th: a Fibonacci lattice's every k-th point can
#: fall on a few meridians (every 250th does), which biased the fraction by 10 points.
MP_STRIDE = 10
MP_STRIDE_QUICK = 100
MP_SUBSET_SEED = 0
#: Chunks of the movement_primitives subset per case on the engine (a few per worker, for balance).
MP_CHUNKS = 8
#: The paper's bars for a good generalization: errors below 1.0° and correlations above 0.9.
#: Reachability: the final axis within AAE_MAX_DEG of the goal axis and the final angle within
#: APE_THETA_MAX_DEG of θ_g. Similarity: every moving coordinate of the axis path correlates with
#: the rotated reference (PCCr) at PCC_R_MIN or more.
AAE_MAX_DEG = 1.0
APE_THETA_MAX_DEG = 1.0
PCC_R_MIN = 0.9
CRITERIA = (f"a goal axis is satisfactory when AAE ≤ {AAE_MAX_DEG:g}°, APE θ ≤ {APE_THETA_MAX_DEG:g}° and "
            f"every moving PCCr coordinate ≥ {PCC_R_MIN:g}; a still coordinate (PCCr n/a: it moves less than "
            "1 % of the largest axis coordinate's range) is not judged, and a row with no moving coordinate "
            "fails")
CSV = "region_map.csv"


@dataclass(frozen=True)
class RegionMap:
    """One model's map on one case.

    Attributes:
        case, model: labels.
        index: grid indices ``(n,)`` of the mapped goals (all of them, or the movement_primitives subset).
        stride: the subset's step through the grid (1: every goal).
        axes: their goal axes ``(n, 3)`` in the case's frame.
        indicators: :class:`~edmps_drake.metrics.IndicatorsBatch` of the n generalizations.
        verdict: :func:`satisfactory` ``(n,)``.
        seconds: time of generalize_batch + scoring + verdict (summed over the chunks for a chunked map).
        wall_seconds: wall time of the map (the engine's for a chunked map).
        dt: the model's sample period, s.
    """

    case: str
    model: str
    index: np.ndarray
    stride: int
    axes: np.ndarray
    indicators: IndicatorsBatch
    verdict: np.ndarray
    seconds: float
    wall_seconds: float
    dt: float

    @property
    def fraction(self) -> float:
        return float(np.mean(self.verdict))


def fibonacci_sphere(n: int) -> np.ndarray:
    """``n`` nearly uniform unit vectors ``(n, 3)`` (Fibonacci lattice: equal-area bands in z, golden-angle turns)."""
    if int(n) < 1:
        raise ValueError(f"n must be a positive number of goal axes; got {n!r}")
    k = np.arange(int(n)) + 0.5
    z = 1.0 - 2.0 * k / n
    phi = np.pi * (3.0 - np.sqrt(5.0)) * k
    r = np.sqrt(1.0 - z * z)
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


def satisfactory(aae: np.ndarray, ape_theta: np.ndarray, pcc_r: np.ndarray) -> np.ndarray:
    """The verdict ``(B,)`` from AAE ``(B,)`` rad, APE θ ``(B,)`` rad and PCCr ``(B, 3)`` (NaN = still); see :data:`CRITERIA`."""
    return reached(aae, ape_theta) & similar(pcc_r)


def reached(aae: np.ndarray, ape_theta: np.ndarray) -> np.ndarray:
    """Reachability ``(B,)``: AAE ≤ :data:`AAE_MAX_DEG` and APE θ ≤ :data:`APE_THETA_MAX_DEG` (both rad)."""
    return (np.asarray(aae) <= np.radians(AAE_MAX_DEG)) & (np.asarray(ape_theta) <= np.radians(APE_THETA_MAX_DEG))


def similar(pcc_r: np.ndarray) -> np.ndarray:
    """Similarity ``(B,)``: every moving (finite) PCCr coordinate ``(B, 3)`` ≥ :data:`PCC_R_MIN`, and one at least."""
    pcc_r = np.asarray(pcc_r, dtype=float)
    moving = np.isfinite(pcc_r)
    return np.all(~moving | (pcc_r >= PCC_R_MIN), axis=-1) & np.any(moving, axis=-1)


def demonstrated_axes(reference: PoseTrajectory, frame: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """θ_g (rad) and the start and goal axes ``(3,)`` of ``reference`` in ``frame``."""
    theta, axis = quat.to_angle_axis(quat.multiply(quat.conjugate(frame), reference.quaternion))
    return float(theta[-1]), axis[0], axis[-1]


def map_goals(model, reference: PoseTrajectory, frame: np.ndarray, axes: np.ndarray, theta_g: float,
              timings: dict | None = None) -> tuple[IndicatorsBatch, np.ndarray, float]:
    """Generalizes a fitted ``model`` to the goal axes ``(n, 3)`` (one call), scores and judges them.

    Returns the indicators, the verdict ``(n,)`` and the seconds these three steps took; ``timings``,
    when given, receives the split, ``"generalize"`` and ``"score"`` (evaluate_batch + verdict), and the
    model's sample period ``"dt"``, all in s.
    """
    # One BLAS thread: the map's matrix products are thin (4×4 or basis-sized blocks over 10⁵-10⁶ rows),
    # where BLAS threads only synchronise; on the shared 2-core machine they doubled the generalize time.
    with threadpool_limits(limits=1, user_api="blas"):
        start = time.perf_counter()
        goal_p = np.broadcast_to(reference.position[-1], axes.shape)
        goal_q = quat.multiply(frame, quat.from_angle_axis(np.full(len(axes), theta_g), axes))
        batch = model.generalize_batch(goal_p, goal_q, *reference.start_pose)
        generalized = time.perf_counter()
        rows = evaluate_batch(reference, batch, goal_p, goal_q, frame_quaternion=frame)
        verdict = satisfactory(rows.aae, rows.ape[:, 3], rows.pcc_r)
        end = time.perf_counter()
    if timings is not None:
        timings.update(generalize=generalized - start, score=end - generalized, dt=float(batch.t[1] - batch.t[0]))
    return rows, verdict, end - start


def _map_chunk(item: tuple) -> tuple[IndicatorsBatch, np.ndarray, float, dict]:
    """Engine task: fit ``label`` on the case's reference and map one chunk of goal axes."""
    case, label, axes, theta_g = item
    timings = {}
    return (*map_goals(case.fit_model(label), case.reference_for(label), case.frame_quaternion, axes, theta_g,
                       timings),
            timings)


def case_maps(case: ExperimentCase, labels: Sequence[str], axes: np.ndarray, mp_stride: int,
              engine=None, progress=print) -> list[RegionMap]:
    """The region map of each model in ``labels`` on ``case``; the looping models on a random 1/``mp_stride``
    of the goals (:func:`subset_indices`), in chunks on ``engine`` (a :class:`~edmps_drake.experiments.sweep.SweepEngine`)."""
    maps = []
    for label in labels:
        # Each model's own reference (EDMP as published: the paper's GMR mean) gives θ_g, the goal and start.
        theta_g, _, _ = demonstrated_axes(case.reference_for(label), case.frame_quaternion)
        stride = 1 if label in VECTORIZED else mp_stride
        index = subset_indices(len(axes), stride)
        if stride == 1:
            timings = {}
            rows, verdict, seconds = map_goals(case.fit_model(label), case.reference_for(label),
                                               case.frame_quaternion, axes, theta_g, timings)
            wall = seconds
        else:
            start = time.perf_counter()
            rows, verdict, seconds, timings = _chunked_map(case, label, axes[index], theta_g, engine)
            wall = time.perf_counter() - start
        maps.append(RegionMap(case.name, label, index, stride, axes[index], rows, verdict, seconds, wall,
                              timings["dt"]))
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
            lines.append(f"{m.case}: on the {len(m.verdict):,} goals {m.model} was mapped on, "
                         + ", ".join(f"{w.model} {100.0 * w.verdict[m.index].mean():.1f} %" for w in whole)
                         + f" (against {100.0 * m.fraction:.1f} %).")
    return lines


def _chunked_map(case: ExperimentCase, label: str, axes: np.ndarray, theta_g: float, engine):
    """:func:`map_goals` of ``axes`` in :data:`MP_CHUNKS` tasks on ``engine``; the parts joined in order."""
    chunks = np.array_split(axes, min(MP_CHUNKS, len(axes)))
    parts = engine.map(_map_chunk, [(case, label, chunk, theta_g) for chunk in chunks],
                       name=f"region {case.name} {label}")
    rows = IndicatorsBatch(*(np.concatenate([getattr(part[0], name) for part in parts])
                             for name in IndicatorsBatch.__dataclass_fields__))
    verdict = np.concatenate([part[1] for part in parts])
    return rows, verdict, float(sum(part[2] for part in parts)), parts[0][3]


def _coverage(m: RegionMap) -> str:
    n = len(m.verdict)
    timing = (f"map {m.seconds:.2f} s for {n:,} goals at dt = {1e3 * m.dt:.2f} ms" if m.stride == 1 else
              f"a random 1/{m.stride} of the grid at dt = {1e3 * m.dt:.2f} ms; "
              f"{1e3 * m.seconds / n:.1f} ms a goal in a worker, {m.wall_seconds:.1f} s wall on the engine, "
              f"≈ {m.seconds / n * N_GOALS:.0f} s for {N_GOALS:,} goals on one worker")
    reach = 100.0 * np.mean(reached(m.indicators.aae, m.indicators.ape[:, 3]))
    shape = 100.0 * np.mean(similar(m.indicators.pcc_r))
    return (f"{int(m.verdict.sum()):,} of {n:,} goal axes satisfactory ({100.0 * m.fraction:.1f} %; reached "
            f"{reach:.1f} %, similar {shape:.1f} %); {timing}")


def write_csv(maps: Sequence[RegionMap], path: Path) -> Path:
    """``region_map.csv``: one row per (case, model, goal axis): the axis, its indicators (SI) and the verdict."""
    import pandas as pd

    frames = []
    for m in maps:
        rows = m.indicators
        columns = {"case": m.case, "model": m.model, "goal": m.index,
                   "axis_x": m.axes[:, 0], "axis_y": m.axes[:, 1], "axis_z": m.axes[:, 2]}
        # Column names carry their SI unit (rpe is a ratio; the PCCs have none).
        for name, units in (("ape", ("m", "m", "m", "rad")), ("rpe", ("ratio",) * 4), ("pcc_c", ("",) * 4)):
            for j, (coordinate, unit) in enumerate(zip(("x", "y", "z", "theta"), units)):
                columns[f"{name}_{coordinate}" + (f"_{unit}" if unit else "")] = getattr(rows, name)[:, j]
        columns["aae_rad"] = rows.aae
        for j, coordinate in enumerate("xyz"):
            columns[f"pcc_r_{coordinate}"] = rows.pcc_r[:, j]
        columns["orientation_error_rad"] = rows.orientation_error
        columns["satisfactory"] = m.verdict
        frames.append(pd.DataFrame(columns))
    # Full precision (the shortest repr that reads back exactly): the verdict recomputed from the file
    # must be the printed one, even for indicators on a threshold.
    pd.concat(frames, ignore_index=True).to_csv(path, index=False)
    return Path(path)


def plot_case(maps: Sequence[RegionMap], reference: PoseTrajectory, frame: np.ndarray, out: Path,
              stem: str) -> list[str]:
    """:func:`draw_case` written as ``stem``.png and .svg in ``out``; returns the PNG's name."""
    return [save(draw_case(maps, reference, frame), out, stem)]


def draw_case(maps: Sequence[RegionMap], reference: PoseTrajectory, frame: np.ndarray):
    """The maps of one case as Mollweide panels of the goal-axis sphere (a matplotlib Figure)."""
    plt = pyplot()
    from matplotlib.lines import Line2D

    theta_g, start_axis, goal_axis = demonstrated_axes(reference, frame)
    columns = min(3, len(maps))
    rows = -(-len(maps) // columns)
    figure = plt.figure(figsize=(5.2 * columns, 3.3 * rows + 1.3))
    for k, m in enumerate(maps):
        ax = figure.add_subplot(rows, columns, k + 1, projection="mollweide")
        longitude, latitude = _lon_lat(m.axes)
        size = float(np.clip(2e4 / len(m.axes), 2.0, 40.0))   # dot area ∝ sphere area per goal (pt²)
        for mask, colour in ((~m.verdict, "#c8c8c8"), (m.verdict, "#2a9d3a")):
            ax.scatter(longitude[mask], latitude[mask], s=size, c=colour, linewidths=0, rasterized=True)
        for axis, marker in ((goal_axis, "*"), (start_axis, "^")):
            lon, lat = _lon_lat(axis[None])
            ax.scatter(lon, lat, s=140, marker=marker, c="#d62728", edgecolors="black", linewidths=0.8, zorder=3)
        subset = "" if m.stride == 1 else f" (random 1/{m.stride})"
        ax.set_title(f"{m.model}\n{100.0 * m.fraction:.1f} % of {len(m.verdict):,} goal axes{subset}", fontsize=10)
        ax.tick_params(labelsize=7)
        ax.grid(True, alpha=0.4)
        if k % columns == 0:
            ax.set_ylabel("elevation asin(v_z) (deg)", fontsize=8)
        if k >= len(maps) - columns:
            ax.set_xlabel("azimuth atan2(v_y, v_x) (deg)", fontsize=8)
    handles = [Line2D([], [], ls="", marker="o", color="#2a9d3a", label="satisfactory"),
               Line2D([], [], ls="", marker="o", color="#c8c8c8", label="not satisfactory"),
               Line2D([], [], ls="", marker="*", ms=12, mfc="#d62728", mec="black", label="demonstrated goal axis"),
               Line2D([], [], ls="", marker="^", ms=9, mfc="#d62728", mec="black", label="demonstrated start axis")]
    figure.legend(handles=handles, loc="lower center", ncol=4, fontsize=9, frameon=False)
    figure.suptitle(f"Satisfactory region, {maps[0].case}: goal axis v_g in the skill's frame "
                    f"(θ_g = {np.degrees(theta_g):.1f}°, demonstrated goal position and start)\n"
                    f"satisfactory: AAE ≤ {AAE_MAX_DEG:g}°, APE θ ≤ {APE_THETA_MAX_DEG:g}°, "
                    f"moving PCCr ≥ {PCC_R_MIN:g}", fontsize=11)
    figure.tight_layout(rect=(0.0, 0.05, 1.0, 0.95))
    return figure


def _lon_lat(axes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return np.arctan2(axes[:, 1], axes[:, 0]), np.arcsin(np.clip(axes[:, 2], -1.0, 1.0))


def _table(maps: Sequence[RegionMap]) -> str:
    lines = ["| case | model | goals mapped | satisfactory | covered | map time (s) |",
             "| --- | --- | ---: | ---: | ---: | ---: |"]
    for m in maps:
        goals = f"{len(m.verdict):,}" + ("" if m.stride == 1 else f" (random 1/{m.stride})")
        seconds = (f"{m.seconds:.2f}" if m.stride == 1 else
                   f"{m.seconds:.1f} in workers ({1e3 * m.seconds / len(m.verdict):.1f} ms a goal), "
                   f"{m.wall_seconds:.1f} wall")
        lines.append(f"| {m.case} | {m.model} | {goals} | {int(m.verdict.sum()):,} | "
                     f"{100.0 * m.fraction:.1f} % | {seconds} |")
    return "\n".join(lines)


def run(ctx, labels: Sequence[str] = MODEL_LABELS, n_goals: int | None = None) -> Section:
    """Fig. 5 for every case of ``ctx``: ``region_map.csv``, one figure per case and the covered fractions.

    ``labels`` and ``n_goals`` (default :data:`N_GOALS`, :data:`N_GOALS_QUICK` with ``ctx.quick``) narrow
    the run (tests); the engine is started only when a looping model is among the labels.
    """
    start = time.perf_counter()
    n_goals = (N_GOALS_QUICK if ctx.quick else N_GOALS) if n_goals is None else n_goals
    axes = fibonacci_sphere(n_goals)
    stride = MP_STRIDE_QUICK if ctx.quick else MP_STRIDE
    engine = ctx.engine if any(label not in VECTORIZED for label in labels) else None
    maps, figures = [], []
    for case in ctx.cases:
        ctx.progress(f"region {case.name}: {len(labels)} models on {n_goals:,} goal axes")
        case_list = case_maps(case, labels, axes, stride, engine, ctx.progress)
        maps += case_list
        stem = f"region_map_{slug(case.name)}"
        figures += plot_case(case_list, case.reference, case.frame_quaternion, ctx.out, stem)
    write_csv(maps, ctx.out / CSV)
    text = [f"Goal axes: a Fibonacci grid of {n_goals:,} unit vectors over the whole sphere in each case's frame "
            "(the frame the skill learned θ and v in); each goal keeps the demonstrated goal angle θ_g, goal "
            "position and start. One generalize_batch call per model, on the model's own time grid (dt = None: the "
            "reference's median sample period, fitted to τ; printed per map), scored at τ with evaluate_batch.",
            f"Criteria (the paper's: errors below 1.0°, correlations above 0.9): {CRITERIA}.",
            f"movement_primitives' CartesianDMP loops per goal: it is mapped on a seeded random 1/{stride} of the "
            "same grid, in chunks on the Dask engine; its fraction is that subset's (the other models' fractions on "
            "the same goals are given beside it) and its time is the workers' summed compute (fit excluded) and "
            "the map's wall time.",
            "Map time = generalize_batch + evaluate_batch + verdict, fit excluded, measured in this run (a busy "
            "machine makes it longer)."]
    text += [f"{m.case}, {m.model}: {_coverage(m)}." for m in maps]
    text += same_goals(maps)
    return Section("region", "Fig. 5 — the satisfactory region", text, figures=figures,
                   tables=[("Covered fraction of the goal-axis sphere per case and model", _table(maps))],
                   files=[CSV], seconds=time.perf_counter() - start)
