"""The paper's Figs. 3, 4 and 6 for every case, as PNG with an SVG twin.

- **Fig. 3**, the learning: the demonstrations in the coordinates the GMM
  was fitted in (normalized time u, positions moved to the goal frame, the
  rotation vector θv relative to the skill's q_ref), each GMM component as
  its 2σ ellipse projected onto the (u, coordinate) plane, and the GMR mean
  ± 2σ (the conditional covariance's diagonal). The GMM is the paper's, with
  N2 = 5 Gaussians (``ExperimentCase.published_skill``: its GMR mean is what
  EDMP as published learns); the library's skill chooses its number by BIC
  (printed beside it) and uses the GMM for neither its mean nor its spread.
- **Fig. 4**, the generalization: position and θ over time, and the axis v
  on the sphere, of the library's default EDMP (tangent axis system, the
  model of the tables) for R and G1-G3, beside the reference; θ and v in the
  skill's frame, as the tables score them.
- **Fig. 6**, the stiffness schedule over time (the EDMP's phase on the top
  axis): translational in N/m, rotational in N·m/rad; on top the paper's
  (Eq. 27 of the GMR covariance Eq. 26 of the N2 = 5 GMM), below the
  library's, which the pick-up runs (Eq. 27 of the demonstrations' own spread
  in the goal frame). Both map precision linearly onto [k_min, k_max] as
  Eq. 27 says. The library's spread vanishes at the grasp to its floor,
  (0.1 mm)², some 10⁴ times below its value at the start, so the linear map
  keeps it within 2 % of k_min over most of the reach
  (:func:`time_at_floor`, printed); the GMR covariance keeps the mixture's
  approximation error (mm) at the grasp, its precision varies less, and the
  paper's schedule rises gradually, as the paper describes its Fig. 6.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from ..dmp import canonical
from ..math import quaternion as quat
from ..learning.demonstrations import merge_coordinates, resample_normalized
from ..learning.stiffness import StiffnessSchedule, stiffness_schedule_from_covariance
from ..trajectory import PoseTrajectory
from .cases import ROWS, ExperimentCase
from .context import ExperimentContext
from .models import EDMP_TANGENT, KOUTRAS
from .plotting import pyplot, save, slug
from .section import Section

_DEG = float(np.degrees(1.0))
#: (label, unit, scale from SI) of the GMM's six output coordinates.
GMM_COORDINATES = (
    ("x", "mm", 1e3),
    ("y", "mm", 1e3),
    ("z", "mm", 1e3),
    ("θv x", "deg", _DEG),
    ("θv y", "deg", _DEG),
    ("θv z", "deg", _DEG),
)
ROW_COLOURS = {"R": "tab:blue", "G1": "tab:orange", "G2": "tab:green", "G3": "tab:red"}


# -- Fig. 3 ------------------------------------------------------------------------------------------


def gmm_coordinates(case: ExperimentCase) -> tuple[np.ndarray, np.ndarray]:
    """u ``(M,)`` and the demonstrations' ``[position (m), δ (rad)]`` ``(N, M, 6)`` as the GMM saw them.

    The learning's own steps (edmps_drake.learning.demonstrations): one grid
    of normalized time, positions moved to the goal frame, δ = log(q̄_g* ⊗ q)
    in the chart at the mean goal orientation.
    """
    u, positions, quaternions = resample_normalized(case.demonstrations, case.reference.n_samples)
    return u, merge_coordinates(u, positions, quaternions, "goal")[1]


def _ellipse(ax, mean: np.ndarray, covariance: np.ndarray, **style) -> None:
    """The 2σ ellipse of a 2-D Gaussian ``mean (2,)``, ``covariance (2, 2)`` (plot units)."""
    from matplotlib.patches import Ellipse

    values, vectors = np.linalg.eigh(covariance)
    angle = np.degrees(np.arctan2(vectors[1, -1], vectors[0, -1]))
    width, height = 2.0 * 2.0 * np.sqrt(np.maximum(values[::-1], 0.0))
    ax.add_patch(Ellipse(mean, width, height, angle=angle, **style))


def _phase_axis(ax, alpha_s: float, span: float, unit: str) -> None:
    """A top axis with the canonical phase s = exp(-α_s x/span) over the bottom axis x (time or u)."""
    top = ax.secondary_xaxis(
        "top",
        functions=(
            lambda x: canonical.phase(x, span, alpha_s),
            lambda p: canonical.phase_time(np.clip(p, 1e-12, None), span, alpha_s),
        ),
    )
    top.set_xticks([p for p in (1.0, 0.5, 0.2, 0.1, 0.05, 0.02) if p >= np.exp(-alpha_s)])
    top.set_xlabel(f"phase s = exp(-{alpha_s:g} {unit})")


def figure3(case: ExperimentCase, out: Path) -> str:
    """Fig. 3 of ``case``: demonstrations, the paper's N2 = 5 GMM's 2σ ellipses and GMR mean ± 2σ per coordinate."""
    plt = pyplot()
    u, demos = gmm_coordinates(case)
    gmr = case.published_skill.gmr
    grid = np.linspace(0.0, 1.0, 200)
    mean, covariance = gmr.predict(grid[:, None], return_cov=True)
    sigma = np.sqrt(np.diagonal(covariance, axis1=1, axis2=2))
    figure, axes = plt.subplots(2, 3, figsize=(13, 7.5), sharex=True, constrained_layout=True)
    for j, (ax, (label, unit, scale)) in enumerate(zip(axes.flat, GMM_COORDINATES)):
        for k, demo in enumerate(demos):
            ax.plot(u, demo[:, j] * scale, color="0.35", lw=0.9, zorder=3, label="demonstrations" if k == 0 else None)
        for k in range(gmr.n_components_):
            pair = [0, j + 1]
            cov = gmr.covariances_[k][np.ix_(pair, pair)] * np.array([1.0, scale])[:, None] * np.array([1.0, scale])
            _ellipse(
                ax,
                gmr.means_[k, pair] * np.array([1.0, scale]),
                cov,
                facecolor=(0.58, 0.40, 0.74, 0.10),
                edgecolor=(0.58, 0.40, 0.74, 0.9),
                lw=1.0,
                zorder=2,
                label="GMM components (2σ)" if k == 0 else None,
            )
        ax.fill_between(
            grid,
            (mean[:, j] - 2 * sigma[:, j]) * scale,
            (mean[:, j] + 2 * sigma[:, j]) * scale,
            color="tab:cyan",
            alpha=0.25,
            lw=0,
            zorder=1,
            label="GMR mean ± 2σ",
        )
        ax.plot(grid, mean[:, j] * scale, color="tab:blue", lw=2.2, zorder=4, label="GMR mean")
        ax.set_title(label)
        ax.set_ylabel(f"{label} ({unit})")
        ax.grid(alpha=0.3)
        ax.autoscale_view()
    for ax in axes[-1]:
        ax.set_xlabel("normalized time u")
    for ax in axes[0]:
        _phase_axis(ax, float(case.skill.edmp.alpha_s), 1.0, "u")
    handles, labels = axes.flat[0].get_legend_handles_labels()
    figure.legend(handles, labels, loc="outside lower center", ncol=4, fontsize=9)
    figure.suptitle(
        f"Fig. 3 - {case.name}: {len(demos)} demonstrations, {gmr.n_components_}-component GMM (the "
        f"paper's N2; BIC picks {case.skill.gmr.n_components_}) and GMR (positions in the goal frame, "
        "θv relative to the mean goal orientation)"
    )
    return save(figure, out, f"fig3_{slug(case.name)}")


# -- Fig. 4 ------------------------------------------------------------------------------------------


def generalizations(case: ExperimentCase, label: str = EDMP_TANGENT) -> dict[str, PoseTrajectory]:
    """Model ``label`` fitted on the reference as the tables fit it, generalized to R, G1-G3 as they do."""
    reference = case.reference
    model = case.fit_model(label)
    dt = float(np.median(np.diff(reference.t)))
    return {row: model.generalize(case.goals[row], reference.start_pose, reference.duration, dt) for row in ROWS}


def angle_axis(trajectory: PoseTrajectory, case: ExperimentCase, near: PoseTrajectory) -> tuple[np.ndarray, np.ndarray]:
    """θ ``(M,)`` rad and v ``(M, 3)`` relative to the skill's frame, on the branch of ``near``'s end."""
    q_f = quat.conjugate(case.frame_quaternion)
    local = PoseTrajectory(trajectory.t, trajectory.position, quat.multiply(q_f, trajectory.quaternion))
    ref = PoseTrajectory(near.t, near.position, quat.multiply(q_f, near.quaternion))
    flip = -1.0 if local.axis[-1] @ ref.axis[-1] < 0.0 else 1.0
    return flip * local.angle, flip * local.axis


def _sphere(ax, centre: np.ndarray) -> None:
    """A light unit sphere with labelled x, y, z directions, viewed from ``centre`` (the paths' mean direction).

    The 3-D box and its ticks are hidden: seen face-on they overlap into an unreadable band.
    """
    lon, lat = np.meshgrid(np.linspace(0, 2 * np.pi, 25), np.linspace(-np.pi / 2, np.pi / 2, 13))
    ax.plot_wireframe(np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat), color="0.82", lw=0.4)
    for j, name in enumerate("xyz"):
        tip = np.eye(3)[j] * 1.15
        ax.plot(*np.stack([np.zeros(3), tip]).T, color="0.3", lw=1.0)
        ax.text(*(tip * 1.08), name, color="0.2", fontsize=11)
    ax.view_init(
        elev=np.degrees(np.arcsin(np.clip(centre[2], -1, 1))), azim=np.degrees(np.arctan2(centre[1], centre[0]))
    )
    lim = 1.0
    ax.set(xlim=(-lim, lim), ylim=(-lim, lim), zlim=(-lim, lim))
    ax.set_box_aspect((1, 1, 1), zoom=1.2)
    ax.set_axis_off()


def figure4(case: ExperimentCase, out: Path) -> str:
    """Fig. 4 of ``case``: positions, θ and the axis on the sphere for R and G1-G3 (EDMP tangent)."""
    plt = pyplot()
    reference = case.reference
    paths = generalizations(case)
    figure = plt.figure(figsize=(14, 7.5), constrained_layout=True)
    grid = figure.add_gridspec(2, 4)
    panels = [figure.add_subplot(grid[i, j]) for i, j in ((0, 0), (0, 1), (1, 0), (1, 1))]
    sphere_ax = figure.add_subplot(grid[:, 2:], projection="3d")
    ref_theta, ref_axis = angle_axis(reference, case, reference)
    # Decreasing widths so that coinciding paths (G1-G3 share their goal height) show as nested stripes.
    series = [("reference", reference, "black", "--", 2.2)] + [
        (f"{row} (EDMP tangent)", paths[row], ROW_COLOURS[row], "-", width)
        for row, width in zip(ROWS, (1.4, 3.2, 2.3, 1.4))
    ]
    centre = np.zeros(3)
    for label, trajectory, colour, style, width in series:
        t = trajectory.t - trajectory.t[0]
        theta, axis = angle_axis(trajectory, case, reference)
        for j in range(3):
            panels[j].plot(t, trajectory.position[:, j] * 1e3, color=colour, ls=style, lw=width, label=label)
        panels[3].plot(t, theta * _DEG, color=colour, ls=style, lw=width, label=label)
        sphere_ax.plot(*axis.T, color=colour, ls=style, lw=max(width, 1.8), label=label)
        sphere_ax.scatter(*axis[0], color=colour, marker="o", s=25)
        sphere_ax.scatter(*axis[-1], color=colour, marker="*", s=90)
        centre += axis.mean(axis=0)
    # The quaternion DMP's axis paths for contrast (Table 3: they shrink with the commanded travel).
    for row, trajectory in generalizations(case, KOUTRAS).items():
        if row != "R":
            _, axis = angle_axis(trajectory, case, reference)
            sphere_ax.plot(*axis.T, color=ROW_COLOURS[row], ls=":", lw=1.6)
    for j, name in enumerate(("x (mm)", "y (mm)", "z (mm)", "θ (deg)")):
        panels[j].set_ylabel(name)
        panels[j].set_xlabel("time (s)")
        panels[j].set_title(name.split()[0] + (" relative to q_ref" if j == 3 else ""))
        panels[j].grid(alpha=0.3)
    panels[0].legend(fontsize=8, loc="best")
    _sphere(sphere_ax, centre / np.linalg.norm(centre))
    sphere_ax.set_title(
        "axis v on S² relative to q_ref (o start, * goal)\nsolid: EDMP (tangent); dotted: Koutras 2020 quaternion DMP"
    )
    figure.suptitle(f"Fig. 4 - {case.name}: reproduction R and generalizations G1-G3 of EDMP (tangent)")
    return save(figure, out, f"fig4_{slug(case.name)}")


# -- Fig. 6 ------------------------------------------------------------------------------------------

#: A stiffness within this fraction of (k_max - k_min) above k_min counts as at the floor.
FLOOR_TOLERANCE = 0.02


def paper_stiffness(case: ExperimentCase) -> StiffnessSchedule:
    """The paper's schedule: Eq. 27 of the GMR covariance (Eq. 26) of the N2 = 5 GMM, over the skill's phases."""
    skill = case.skill
    _, covariance = case.published_skill.gmr.predict(skill.normalized_time[:, None], return_cov=True)
    return stiffness_schedule_from_covariance(skill.phase, covariance)


def time_at_floor(values: np.ndarray, tolerance: float = FLOOR_TOLERANCE) -> np.ndarray:
    """Fraction ``(3,)`` of the samples (uniform in time) of each axis's stiffness ``(M, 3)`` within
    ``tolerance`` of its block's range above the block's minimum."""
    low, high = float(values.min()), float(values.max())
    return np.mean(values <= low + tolerance * (high - low), axis=0)


def figure6(case: ExperimentCase, out: Path) -> str:
    """Fig. 6 of ``case``: the paper's and the library's stiffness (N/m, N·m/rad) over time and phase."""
    plt = pyplot()
    skill = case.skill
    t = skill.mean.t - skill.mean.t[0]
    tau = skill.mean.duration
    alpha_s = float(skill.edmp.alpha_s)
    figure, axes = plt.subplots(2, 2, figsize=(12, 8.4), sharex=True, constrained_layout=True)
    schedules = (
        (
            f"paper: Eq. 27 of the GMR covariance (Eq. 26), N2 = {case.published_skill.gmr.n_components_}",
            paper_stiffness(case),
        ),
        ("library (the pick-up's): Eq. 27 of the demonstrations' spread in the goal frame", skill.stiffness),
    )
    for row, (title, schedule) in zip(axes, schedules):
        blocks = (
            (row[0], schedule.translational_stiffness, "translational stiffness (N/m)", "K"),
            (row[1], schedule.rotational_stiffness, "rotational stiffness (N·m/rad)", "K_rot"),
        )
        for ax, values, name, symbol in blocks:
            floor = time_at_floor(values)
            for j, colour in enumerate(("tab:red", "tab:green", "tab:blue")):
                ax.plot(
                    t,
                    values[:, j],
                    color=colour,
                    lw=1.8,
                    label=f"{symbol} {'xyz'[j]} ({100 * floor[j]:.0f} % of the time at k_min)",
                )
            ax.set_ylabel(name)
            ax.set_title(title, fontsize=9)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8, loc="best")
            _phase_axis(ax, alpha_s, tau, "t/τ")
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    figure.suptitle(f"Fig. 6 - {case.name}: stiffness schedules (τ = {tau:.2f} s)")
    return save(figure, out, f"fig6_{slug(case.name)}")


def stiffness_text(case: ExperimentCase) -> str:
    """The two schedules' ranges and time at the floor, and why they differ (module doc)."""
    paper, library = paper_stiffness(case), case.skill.stiffness

    def describe(k: StiffnessSchedule) -> str:
        floor = ", ".join(f"{'xyz'[j]} {100 * f:.0f} %" for j, f in enumerate(time_at_floor(k.translational_stiffness)))
        return (
            f"translational {k.translational_stiffness.min():.0f}-{k.translational_stiffness.max():.0f} N/m "
            f"(within {100 * FLOOR_TOLERANCE:.0f} % of k_min for {floor} of the movement), rotational "
            f"{k.rotational_stiffness.min():.1f}-{k.rotational_stiffness.max():.1f} N·m/rad"
        )

    _, gmr_cov = case.published_skill.gmr.predict(case.skill.normalized_time[:, None], return_cov=True)
    spreads = {
        "library": np.diagonal(case.skill.covariance, axis1=1, axis2=2)[:, :3],
        "paper": np.diagonal(gmr_cov, axis1=1, axis2=2)[:, :3],
    }
    # Eq. 27 normalizes over the whole block: the ratio of its largest to its smallest precision.
    ratio = {name: float(variance.max() / variance.min()) for name, variance in spreads.items()}
    std = {name: 1e3 * np.sqrt(variance) for name, variance in spreads.items()}
    return (
        f"{case.name}, Fig. 6: the library's schedule (what the pick-up runs) {describe(library)}; the paper's "
        f"(Eq. 27 of the N2 = 5 GMR covariance, Eq. 26) {describe(paper)}. Both are Eq. 27, linear in the "
        "precision and normalized over the translational block. The library's covariance is the "
        f"demonstrations' spread in the goal frame: its position std falls from {std['library'][0].max():.1f} mm "
        f"at the start to {std['library'][-1].min():.2f} mm at the grasp (its floor is 0.1 mm), so the block's "
        f"precision spans a factor {ratio['library']:,.0f} and the linear map leaves the reach near k_min. The "
        f"GMR covariance keeps the mixture's approximation error (std {std['paper'][0].max():.1f} mm at the "
        f"start, {std['paper'][-1].min():.1f} mm at the grasp), its precision spans a factor "
        f"{ratio['paper']:,.0f}, and its schedule leaves k_min earlier, closer to the gradual rise the paper "
        "describes for its Fig. 6."
    )


def run(ctx: ExperimentContext) -> Section:
    """Figs. 3, 4 and 6 for every case (PNG + SVG in ``ctx.out``)."""
    start = time.perf_counter()
    out = Path(ctx.out)
    section = Section("figures", "Figs. 3, 4 and 6: learning, generalization and stiffness")
    for case in ctx.cases:
        for figure in (figure3, figure4, figure6):
            section.figures.append(figure(case, out))
        k = case.skill.stiffness
        low, high = case.skill.gmr.n_components_range
        section.text.append(
            f"{case.name}: {len(case.demonstrations)} demonstrations; Fig. 3 shows the paper's "
            f"{case.published_skill.gmr.n_components_}-component GMM (BIC over {low}-{high} picks "
            f"{case.skill.gmr.n_components_} for the library's skill); translational stiffness "
            f"{k.translational_stiffness.min():.0f}-{k.translational_stiffness.max():.0f} N/m, rotational "
            f"{k.rotational_stiffness.min():.1f}-{k.rotational_stiffness.max():.1f} N·m/rad over the movement."
        )
        section.text.append(stiffness_text(case))
        ctx.progress(f"figures: {case.name} drawn (Figs. 3, 4, 6)")
    section.seconds = time.perf_counter() - start
    return section
