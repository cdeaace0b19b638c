"""The skill library's region map beside its single skills' (issue 20; the paper's Sec. IV proposal).

Two libraries (:mod:`edmps_drake.learning.library`): the pick-up's
(:func:`~edmps_drake.pickup.library.pickup_library`: the built-in skill and
three synthetic skills toward the other vertices of a goal-axis tetrahedron)
and, when the shared data are present, the UE-ADL one (ADL001 right, ADL001
left, ADL002 right). Each single skill's map and the library's are on the same
Fibonacci grid of :data:`~edmps_drake.learning.library.N_GOALS` goal axes of
the library's sphere (the first skill's frame and goal angle), judged by the
paper's bars (AAE ≤ 5°, PCCr ≥ 0.8) in both readings of PCCr. The maps are
made at ``fit`` (about a second a skill), so ``--quick`` keeps all 10,000 goals.
"""

from __future__ import annotations

import time
import warnings

import numpy as np

from ..learning import SkillLibrary
from ..learning.library import PER_COORDINATE, VECTOR
from .plotting import pyplot, save, slug
from .region import _lon_lat
from .section import Section

#: Colours of the library panel, one per skill (covered goals), and of uncovered goals.
SKILL_COLOURS = ("#1b9e77", "#d95f02", "#7570b3", "#e7298a", "#66a61e", "#e6ab02")
UNCOVERED = "#c8c8c8"
N_SUGGESTIONS = 4


def demonstrated_goal_axes(library: SkillLibrary) -> np.ndarray:
    """``(K, 3)`` each skill's demonstrated goal axis in the library frame (on the branch nearest θ_g)."""
    axes, _ = library.goal_axes(np.array([s.mean.quaternion[-1] for s in library.skills_]))
    return axes


def draw_library(library: SkillLibrary, title: str):
    """One Mollweide panel per skill (green: covered) and one for the library (coloured by the chosen skill)."""
    plt = pyplot()
    cover = library.coverage()
    goals = demonstrated_goal_axes(library)
    n = len(library.skills_) + 1
    columns = min(3, n)
    rows = -(-n // columns)
    figure = plt.figure(figsize=(5.2 * columns, 3.3 * rows + 1.0))
    lon, lat = _lon_lat(cover.axes)
    size = float(np.clip(2e4 / len(cover.axes), 2.0, 40.0))
    margins = library.margins()
    for k in range(n):
        ax = figure.add_subplot(rows, columns, k + 1, projection="mollweide")
        if k < len(library.skills_):
            covered = margins[k] >= 0.0
            ax.scatter(lon[~covered], lat[~covered], s=size, c=UNCOVERED, linewidths=0, rasterized=True)
            ax.scatter(
                lon[covered],
                lat[covered],
                s=size,
                c=SKILL_COLOURS[k % len(SKILL_COLOURS)],
                linewidths=0,
                rasterized=True,
            )
            ax.set_title(f"single skill: {library.names_[k]}\n{100.0 * cover.per_skill[k]:.1f} % covered", fontsize=9.5)
            g_lon, g_lat = _lon_lat(goals[k : k + 1])
            ax.scatter(g_lon, g_lat, s=140, marker="*", c="#d62728", edgecolors="black", linewidths=0.8, zorder=3)
        else:
            ax.scatter(lon[~cover.covered], lat[~cover.covered], s=size, c=UNCOVERED, linewidths=0, rasterized=True)
            for j in range(len(library.skills_)):
                mask = cover.covered & (cover.best_skill == j)
                ax.scatter(
                    lon[mask], lat[mask], s=size, c=SKILL_COLOURS[j % len(SKILL_COLOURS)], linewidths=0, rasterized=True
                )
            g_lon, g_lat = _lon_lat(goals)
            ax.scatter(g_lon, g_lat, s=140, marker="*", c="#d62728", edgecolors="black", linewidths=0.8, zorder=3)
            s_lon, s_lat = _lon_lat(library.suggest_goals(N_SUGGESTIONS))
            ax.scatter(s_lon, s_lat, s=90, marker="X", c="black", zorder=3)
            ax.set_title(
                f"library of {len(library.skills_)}: {100.0 * cover.fraction:.1f} % covered\n(colour: "
                f"the chosen skill; X: suggest_goals({N_SUGGESTIONS}))",
                fontsize=9.5,
            )
        ax.tick_params(labelsize=7)
        ax.grid(True, alpha=0.4)
    figure.suptitle(
        f"{title}: goal axes in the library frame, the paper's bars (AAE ≤ 5°, PCCr ≥ 0.8) on the "
        f"{library.criteria_.replace('_', '-')} PCCr; ★ demonstrated goal axes",
        fontsize=10,
    )
    figure.tight_layout(rect=(0.0, 0.0, 1.0, 0.93))
    return figure


def _libraries(progress) -> list[tuple[str, list, list[str]]]:
    from ..pickup.library import pickup_library, ue_adl_skills

    found = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        pickup = pickup_library(progress=lambda m: None)
        found.append(("pick-up (built-in + 3 synthetic hemisphere skills)", pickup.skills_, pickup.names_))
        try:
            skills, names = ue_adl_skills()
            found.append(("UE-ADL (ADL001 right, ADL001 left, ADL002 right)", skills, names))
        except FileNotFoundError as error:
            progress(f"library region: UE-ADL library skipped: {error}")
    return found


def _rows(title: str, libraries: dict) -> tuple[list[str], list[str]]:
    per, vec = libraries[PER_COORDINATE].coverage(), libraries[VECTOR].coverage()
    names = libraries[PER_COORDINATE].names_
    rows = [
        f"| {title} | {name} | {100 * per.per_skill[k]:.1f} % | {100 * vec.per_skill[k]:.1f} % |"
        for k, name in enumerate(names)
    ]
    rows.append(
        f"| {title} | **library of {len(names)}** | **{100 * per.fraction:.1f} %** | **{100 * vec.fraction:.1f} %** |"
    )
    singles = ", ".join(f"{n} {100 * f:.1f} %" for n, f in zip(names, per.per_skill))
    text = [
        f"{title}: the library of {len(names)} skills covers {100 * per.fraction:.1f} % of {len(per.axes):,} "
        f"goal axes with the per-coordinate PCCr against {100 * max(per.per_skill):.1f} % for its best single "
        f"skill ({singles}); with the vector PCCr {100 * vec.fraction:.1f} % against "
        f"{100 * max(vec.per_skill):.1f} %."
    ]
    return rows, text


def run(ctx) -> Section:
    """The libraries' maps and fractions, and the time to choose and generalize 10,000 goals."""
    start = time.perf_counter()
    table = ["| library | skill | per-coordinate PCCr | vector PCCr |", "|---|---|---:|---:|"]
    text = [
        "Each skill's map: one generalize_batch call to the library sphere's 10,000 goal axes (the first "
        "skill's frame and goal angle; the skill's own goal position and start), scored against its own mean "
        "in its own frame as the region map scores a model. A goal is covered by the library when some skill "
        "meets the paper's bars there (AAE ≤ 5°, PCCr ≥ 0.8), read per coordinate (every moving coordinate "
        "of the per-coordinate PCCr, the reading in which one skill covers about half the sphere, the paper's "
        "limitation) or as the one vector coefficient (the region section's headline)."
    ]
    figures = []
    for title, skills, names in _libraries(ctx.progress):
        # Coverage is the sphere's; the per-coordinate library keeps its SO(3) grid (what the pick-up uses, and
        # what the timed choice looks up) unless --quick, the vector one is mapped on the sphere only.
        libraries = {
            c: SkillLibrary(
                skills, names, criteria=c, **({} if c == PER_COORDINATE and not ctx.quick else {"n_orientations": 0})
            ).fit()
            for c in (PER_COORDINATE, VECTOR)
        }
        rows, lines = _rows(title, libraries)
        table += rows
        text += lines
        library = libraries[PER_COORDINATE]
        axes = np.random.default_rng(0).normal(size=(len(library.axes_), 3))
        axes /= np.linalg.norm(axes, axis=1, keepdims=True)
        goal_q = library.goal_orientations(axes)
        goal_p = np.broadcast_to(skills[0].mean.position[-1], axes.shape)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            began, cpu = time.perf_counter(), time.process_time()
            out = library.generalize_batch(goal_p, goal_q)
            wall, cpu = time.perf_counter() - began, time.process_time() - cpu
        text.append(
            f"{title}: choosing the skill for {len(axes):,} random goal axes and generalizing them took "
            f"{wall:.2f} s wall ({cpu:.2f} s CPU) in this run; {100 * out.covered.mean():.1f} % of them "
            "predicted covered; weakest goal axes (suggest_goals, library frame): "
            + "; ".join(np.array2string(a, precision=2) for a in library.suggest_goals(N_SUGGESTIONS))
            + "."
        )
        figures.append(save(draw_library(library, title), ctx.out, f"library_region_{slug(title.split(' (')[0])}"))
        ctx.progress(f"library region: {lines[0]}")
    return Section(
        "library",
        "The skill library — the region map of several skills",
        text,
        figures=figures,
        tables=[
            (
                "Covered fraction of the goal-axis sphere: single skills and the library, by the "
                "paper's bars in both PCCr readings",
                "\n".join(table),
            )
        ],
        seconds=time.perf_counter() - start,
    )
