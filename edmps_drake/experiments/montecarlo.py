"""Monte-Carlo pick-ups: randomized scenes through the closed-loop pick-up, success with Wilson intervals.

Each scene draws, from one seeded generator:

- a **placement seed** (:func:`~edmps_drake.pickup.plan_targets`: the three
  yellow bottles, their yaw and the hand yaw),
- a **demo seed** (the five built-in synthetic demonstrations the reach is
  learned from, which also moves the blue bottle under their goal),
- on :data:`PUSH_SHARE` of the scenes, a **push** of the hand along world +y
  for 0.2 s: force uniform in :data:`PUSH_FORCE_N`, during the reach of a
  random bottle, at a uniform fraction :data:`PUSH_REACH_FRACTION` of that
  reach's planned duration. These are pushes the controller is meant to
  reject: the bench's 30 N push moves the hand 8 cm and it is back within
  3 mm 1.5 s later, before the grasp.
- on :data:`MODEL_ERROR_SHARE` of the scenes (drawn independently of the
  pushes, from a generator of its own, so the other draws are those of a
  sweep without it), a **model error** F uniform in
  :data:`MODEL_ERROR_RANGE` and the seed of its factors: the controller's
  link masses and inertias are off by factors in [1 - F, 1 + F] and the
  simulated arm has joint friction the controller does not know
  (:class:`~edmps_drake.systems.robot.model_error.ModelError`). The other
  scenes have the exact model.

Every scene is one task on the run's Dask engine (the task learns its own
skill from the demo seed: 0.5 s, far less than shipping a learned skill) and
picks up all four bottles in one continuous simulation without Meshcat.
Each bottle gets one outcome, the first failure along the pick-up
(:data:`REASONS`). Success rates come with Wilson 95 % intervals
(``scipy.stats.binomtest``); the bottles of one scene share a run, so the
per-bottle interval treats correlated trials as independent and is the
optimistic one, the per-scene interval the honest one.

``montecarlo.parquet``, one row per bottle: the scene's draws (``scene``,
``placement_seed``, ``demo_seed``, ``pushed``, ``push_force_N``,
``push_fraction``, ``push_onset_s``, ``model_error`` (F, 0 for the exact
model), ``model_error_seed``) and what the run measured of the push
(``push_target``, ``push_stage``, ``push_max_deviation_m``,
``push_recovery_time_s``); the bottle (``bottle``, ``slot`` in the run
order, ``x_m``, ``y_m``, ``yaw_rad``, ``hand_yaw_rad``, ``pushed_bottle``);
its outcome (``success``, ``reason``, ``completed``, ``tracked``,
``in_hand``, ``lift_height_m``, ``lifted`` (completed, in hand and high
enough, whatever the tracking), tracking RMS outside the push window,
``max_tilt_before_grasp_rad``, ``phase_delay_s``); the run (``run_error``,
``message`` of a scene never simulated, ``sim_time_s``, ``wall_time_s``,
``cpu_time_s``, ``worker_pid``).
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, replace
from typing import Optional, Sequence

import numpy as np

from ..pickup.assess import RECOVERED_WITHIN, SUCCESS_HEIGHT, TRACKING_BAR_ORIENTATION, TRACKING_BAR_POSITION
from ..pickup.run import PickupOptions, learn_pickup_skill, planned_reach_windows, robot_start_pose, run_pickups
from ..pickup.targets import N_TARGETS, WORKSPACE_X, WORKSPACE_Y, UnreachableTargetError, plan_targets
from .plotting import pyplot, save
from .section import Section
from .sweep import write_parquet

#: Scenes of the full run and of ``--quick``.
N_SCENES, N_SCENES_QUICK = 40, 2
#: Share of the scenes with a push; the pushed ones are a seeded random subset of that size.
PUSH_SHARE = 0.5
#: Push force range, N (along world +y, for 0.2 s).
PUSH_FORCE_N = (10.0, 50.0)
#: Push onset within the pushed reach, as a fraction of its planned duration: early enough that the
#: hand is back on its path before the grasp.
PUSH_REACH_FRACTION = (0.1, 0.6)
#: Share of the scenes whose controller has a model error, and the range F is drawn from (uniform).
MODEL_ERROR_SHARE = 0.5
MODEL_ERROR_RANGE = (0.05, 0.2)
#: Seed of the generator that draws the scenes.
SEED = 0
#: Mixed with the sweep's seed for the model-error draws (their own stream: the other draws stay as they were).
_MODEL_ERROR_STREAM = 1

#: Names of the scene's bottles by slot (plan_targets' order), for scenes whose targets were never planned.
TARGET_NAMES = ("blue",) + tuple(f"yellow_{i}" for i in range(1, N_TARGETS))

#: Outcomes of one bottle, in the order the pick-up gets to them (the first that applies).
SUCCESS = "lifted"
REFUSED = "refused before simulating (unreachable target)"
NOT_SET_UP = "scene not set up (learning, planning or checks failed)"
SIM_ERROR = "simulation error"
TIME_LIMIT = "time limit"
NOT_REACHED = "reach not completed"
NOT_TRACKED = (
    f"reach not tracked (RMS over {1e3 * TRACKING_BAR_POSITION:.0f} mm / "
    f"{np.degrees(TRACKING_BAR_ORIENTATION):.0f} deg)"
)
SLIPPED = "grasp slipped (bottle not in hand)"
NOT_LIFTED = f"not lifted ({100 * SUCCESS_HEIGHT:.0f} cm)"
REASONS = (SUCCESS, REFUSED, NOT_SET_UP, SIM_ERROR, TIME_LIMIT, NOT_REACHED, NOT_TRACKED, SLIPPED, NOT_LIFTED)


@dataclass(frozen=True)
class Scene:
    """One randomized scene (what a task receives; a few numbers, cheap to ship).

    Attributes:
        index: scene number in the sweep.
        placement_seed: :func:`plan_targets` seed.
        demo_seed: seed of the built-in demonstrations.
        push_force_N: push force (N), or None for no push.
        push_slot: which reach of the run (0 = the first bottle picked up) is pushed.
        push_fraction: onset within that reach, as a fraction of its planned duration.
        only: bottles to pick up (indices into the four targets, in order); None for all.
        model_error: F of the controller's model error, in [0, 1); 0 for the exact model.
        model_error_seed: seed of its link factors.
    """

    index: int
    placement_seed: int
    demo_seed: int
    push_force_N: Optional[float] = None
    push_slot: int = 0
    push_fraction: float = 0.0
    only: Optional[tuple[int, ...]] = None
    model_error: float = 0.0
    model_error_seed: int = 0


def draw_scenes(
    n_scenes: int,
    seed: int = SEED,
    push_share: float = PUSH_SHARE,
    model_error_share: float = MODEL_ERROR_SHARE,
    model_error_range: tuple[float, float] = MODEL_ERROR_RANGE,
) -> list[Scene]:
    """``n_scenes`` scenes from one seeded generator; ``round(push_share * n_scenes)`` of them pushed, and
    ``round(model_error_share * n_scenes)`` (chosen independently) with a model error F uniform in
    ``model_error_range`` (0 <= low <= high < 1)."""
    if isinstance(n_scenes, bool) or not isinstance(n_scenes, (int, np.integer)) or n_scenes < 1:
        raise ValueError(f"n_scenes must be a positive int; got {n_scenes!r}")
    if not 0.0 <= push_share <= 1.0:
        raise ValueError(f"push_share must be in [0, 1]; got {push_share!r}")
    if not 0.0 <= model_error_share <= 1.0:
        raise ValueError(f"model_error_share must be in [0, 1]; got {model_error_share!r}")
    low, high = (float(x) for x in model_error_range)
    if not 0.0 <= low <= high < 1.0:
        raise ValueError(f"model_error_range must be (low, high) with 0 <= low <= high < 1; got {model_error_range!r}")
    rng = np.random.default_rng(seed)
    pushed = set(rng.permutation(n_scenes)[: int(round(push_share * n_scenes))].tolist())
    scenes = []
    for index in range(n_scenes):
        placement_seed, demo_seed = (int(s) for s in rng.integers(0, 2**31, size=2))
        force, slot, fraction = rng.uniform(*PUSH_FORCE_N), int(rng.integers(0, 4)), rng.uniform(*PUSH_REACH_FRACTION)
        scenes.append(
            Scene(
                index,
                placement_seed,
                demo_seed,
                float(force) if index in pushed else None,
                slot if index in pushed else 0,
                float(fraction) if index in pushed else 0.0,
            )
        )
    rng = np.random.default_rng([seed, _MODEL_ERROR_STREAM])
    mismatched = set(rng.permutation(n_scenes)[: int(round(model_error_share * n_scenes))].tolist())
    for index in range(n_scenes):
        fraction, factor_seed = float(rng.uniform(low, high)), int(rng.integers(0, 2**31))
        if index in mismatched:
            scenes[index] = replace(scenes[index], model_error=fraction, model_error_seed=factor_seed)
    return scenes


def failure_reason(success: bool, completed: bool, tracked: bool, in_hand: bool, run_error: Optional[str]) -> str:
    """The first thing that went wrong with one bottle (one of :data:`REASONS`), or :data:`SUCCESS`."""
    if success:
        return SUCCESS
    if not completed:
        if run_error and run_error.startswith("stopped at"):
            return TIME_LIMIT
        return SIM_ERROR if run_error else NOT_REACHED
    if not tracked:
        return NOT_TRACKED
    if not in_hand:
        return SLIPPED
    return NOT_LIFTED


def simulate_scene(scene: Scene) -> list[dict]:
    """Learns, plans and picks up one scene (a Dask task); one row per bottle with the scene's draws."""
    start, start_cpu = time.perf_counter(), time.process_time()
    draws = {
        "scene": scene.index,
        "placement_seed": scene.placement_seed,
        "demo_seed": scene.demo_seed,
        "pushed": scene.push_force_N is not None,
        "push_force_N": np.nan if scene.push_force_N is None else scene.push_force_N,
        "push_fraction": np.nan if scene.push_force_N is None else scene.push_fraction,
        "model_error": scene.model_error,
        "model_error_seed": scene.model_error_seed,
    }
    quiet = lambda message: None  # noqa: E731  the parent reports progress, not the workers
    try:
        start_pose = robot_start_pose()
        skill = learn_pickup_skill("synthetic", seed=scene.demo_seed, start_pose=start_pose, progress=quiet)
        targets = plan_targets(skill.edmp.generalize().goal_pose, seed=scene.placement_seed)
    except ValueError as error:
        # Every bottle the scene would have had counts as a trial that failed to be set up.
        order = list(range(N_TARGETS)) if scene.only is None else list(scene.only)
        return [
            _unsimulated_row(draws, None, NOT_SET_UP, f"{type(error).__name__}: {error}", start, slot=i) for i in order
        ]
    order = list(range(len(targets))) if scene.only is None else list(scene.only)
    model = {"model_error": scene.model_error, "model_error_seed": scene.model_error_seed}
    options, push_target, onset = PickupOptions(**model), None, np.nan
    try:
        if scene.push_force_N is not None:
            slot = scene.push_slot % len(order)
            a, b = planned_reach_windows(skill, targets, order)[slot]
            onset, push_target = a + scene.push_fraction * (b - a), targets[order[slot]].name
            options = PickupOptions(push=(scene.push_force_N, onset), **model)
        outcome = run_pickups(skill, targets, options=options, progress=quiet, only=scene.only)
    except UnreachableTargetError as error:  # the reachability check refuses the scene before simulating
        return [_unsimulated_row(draws, targets[i], REFUSED, str(error), start) for i in order]
    except ValueError as error:  # anything else refused before simulating is not the target's fault
        return [_unsimulated_row(draws, targets[i], NOT_SET_UP, f"ValueError: {error}", start) for i in order]
    except RuntimeError as error:  # Drake failing while the diagram is built (inside it, run["error"])
        return [_unsimulated_row(draws, targets[i], SIM_ERROR, f"RuntimeError: {error}", start) for i in order]
    run, push = outcome.run, outcome.perturbations.get("push", {})
    # Who was pushed, as the run measured it (the plan's reach windows are nominal).
    push_target = push.get("target", push_target)
    scene_facts = {
        **draws,
        "push_onset_s": onset,
        "push_target": push_target,
        "push_stage": push.get("stage"),
        "push_max_deviation_m": push.get("max_deviation_m", np.nan),
        "push_recovery_time_s": push.get("recovery_time_s", np.nan),
        "run_error": run["error"] or "",
        "sim_time_s": run["sim_time_s"],
        "wall_time_s": time.perf_counter() - start,
        # CPU seconds of the task: its wall time on a core of its own (the benchmark compares).
        "cpu_time_s": time.process_time() - start_cpu,
        "worker_pid": os.getpid(),
    }
    rows = []
    for result, index in zip(outcome.targets, order):
        target = targets[index]
        rows.append(
            {
                **scene_facts,
                "bottle": result.name,
                "slot": order.index(index),
                "x_m": target.placement[0],
                "y_m": target.placement[1],
                "yaw_rad": target.placement[2],
                "hand_yaw_rad": target.hand_yaw,
                "pushed_bottle": result.name == push_target,
                "success": bool(result.success),
                "reason": failure_reason(
                    result.success, result.completed, result.tracked, result.in_hand, run["error"]
                ),
                "completed": bool(result.completed),
                "tracked": bool(result.tracked),
                "in_hand": bool(result.in_hand),
                "lift_height_m": result.lift_height_m,
                "lifted": result.lifted,
                "tracking_rms_position_unperturbed_m": result.tracking_rms_position_unperturbed_m,
                "tracking_rms_orientation_unperturbed_rad": result.tracking_rms_orientation_unperturbed_rad,
                "max_tilt_before_grasp_rad": result.max_tilt_before_grasp_rad,
                "phase_delay_s": result.phase_delay_s,
                "message": "",
            }
        )
    return rows


def _unsimulated_row(draws: dict, target, reason: str, message: str, start: float, slot: int = -1) -> dict:
    """A bottle of a scene that was never simulated (``reason``; NaN where nothing was measured).

    ``target`` None: the scene's targets were never planned; the row stands for the bottle at ``slot``.
    """
    nan = np.nan
    return {
        **draws,
        "push_onset_s": nan,
        "push_target": None,
        "push_stage": None,
        "push_max_deviation_m": nan,
        "push_recovery_time_s": nan,
        "run_error": "",
        "sim_time_s": 0.0,
        "wall_time_s": time.perf_counter() - start,
        "cpu_time_s": math.nan,
        "worker_pid": os.getpid(),
        "bottle": TARGET_NAMES[slot] if target is None else target.name,
        "slot": slot,
        "x_m": nan if target is None else target.placement[0],
        "y_m": nan if target is None else target.placement[1],
        "yaw_rad": nan if target is None else target.placement[2],
        "hand_yaw_rad": nan if target is None else target.hand_yaw,
        "pushed_bottle": False,
        "success": False,
        "reason": reason,
        "completed": False,
        "tracked": False,
        "in_hand": False,
        "lift_height_m": nan,
        "lifted": False,
        "tracking_rms_position_unperturbed_m": nan,
        "tracking_rms_orientation_unperturbed_rad": nan,
        "max_tilt_before_grasp_rad": nan,
        "phase_delay_s": nan,
        "message": message,
    }


# --- bookkeeping -----------------------------------------------------------------------------------------


def wilson_interval(successes: int, trials: int, confidence: float = 0.95) -> tuple[float, float, float]:
    """(rate, low, high) of ``successes`` out of ``trials``: Wilson score interval (``scipy.stats.binomtest``)."""
    from scipy.stats import binomtest

    if trials < 1 or not 0 <= successes <= trials:
        raise ValueError(f"successes/trials: need 0 <= successes <= trials and trials >= 1; got {successes}/{trials}")
    ci = binomtest(int(successes), int(trials)).proportion_ci(confidence_level=confidence, method="wilson")
    return successes / trials, float(ci.low), float(ci.high)


def scene_outcomes(rows: Sequence[dict]) -> dict[int, bool]:
    """Scene index -> every bottle of it lifted (a refused or failed bottle fails the scene)."""
    outcome: dict[int, bool] = {}
    for row in rows:
        outcome[row["scene"]] = outcome.get(row["scene"], True) and bool(row["success"])
    return outcome


def breakdown(reasons: Sequence[str]) -> list[tuple[str, int, float]]:
    """(outcome, count, share of all) for every outcome of :data:`REASONS` that occurs, in pipeline order."""
    if not reasons:
        raise ValueError("reasons: no outcomes to break down (the sweep returned no bottles)")
    unknown = set(reasons) - set(REASONS)
    if unknown:
        raise ValueError(f"reasons: unknown outcome(s) {sorted(unknown)}; expected one of {REASONS}")
    counts = [(reason, sum(r == reason for r in reasons)) for reason in REASONS]
    return [(reason, count, count / len(reasons)) for reason, count in counts if count]


def breakdown_table(rows: Sequence[dict]) -> str:
    """Markdown: outcome, bottles (all / unpushed scenes / pushed scenes), share of all bottles."""
    groups = {
        "all": list(rows),
        "unpushed scenes": [r for r in rows if not r["pushed"]],
        "pushed scenes": [r for r in rows if r["pushed"]],
    }
    lines = ["| outcome | bottles | in unpushed scenes | in pushed scenes | share |", "|---|---|---|---|---|"]
    for reason, count, share in breakdown([r["reason"] for r in rows]):
        by = [sum(r["reason"] == reason for r in groups[g]) for g in ("unpushed scenes", "pushed scenes")]
        lines.append(f"| {reason} | {count} | {by[0]} | {by[1]} | {100 * share:.1f} % |")
    lines.append(f"| total | {len(rows)} | {len(groups['unpushed scenes'])} | {len(groups['pushed scenes'])} | 100 % |")
    return "\n".join(lines)


def rate_text(label: str, successes: int, trials: int) -> str:
    """``label: k of n (p %, Wilson 95 % [lo, hi] %)``, or a note when there is nothing to count."""
    if trials == 0:
        return f"{label}: none"
    rate, low, high = wilson_interval(successes, trials)
    return f"{label}: {successes} of {trials} ({100 * rate:.1f} %, Wilson 95 % [{100 * low:.1f}, {100 * high:.1f}] %)"


# --- the experiment --------------------------------------------------------------------------------------


def run(
    ctx,
    n_scenes: Optional[int] = None,
    seed: int = SEED,
    push_share: float = PUSH_SHARE,
    model_error_share: float = MODEL_ERROR_SHARE,
    model_error_range: tuple[float, float] = MODEL_ERROR_RANGE,
) -> Section:
    """The Monte-Carlo pick-up sweep on ``ctx.engine``: ``montecarlo.parquet``, the figure, the breakdown."""
    start = time.perf_counter()
    n = n_scenes if n_scenes is not None else (N_SCENES_QUICK if ctx.quick else N_SCENES)
    scenes = draw_scenes(n, seed, push_share, model_error_share, model_error_range)
    n_pushed = sum(s.push_force_N is not None for s in scenes)
    n_mismatched = sum(s.model_error > 0.0 for s in scenes)
    ctx.progress(
        f"montecarlo: {n} scenes ({n_pushed} pushed, {n_mismatched} with a model error), one continuous "
        "4-bottle pick-up each"
    )
    rows = [row for scene_rows in ctx.engine.map(simulate_scene, scenes, "montecarlo") for row in scene_rows]
    write_parquet(rows, ctx.out / "montecarlo.parquet")
    scenes_ok = scene_outcomes(rows)
    pushed_scene = {r["scene"]: r["pushed"] for r in rows}
    text = [
        f"{n} randomized scenes (placement seed, demo seed, push on {n_pushed}: "
        f"{PUSH_FORCE_N[0]:.0f}-{PUSH_FORCE_N[1]:.0f} N along +y for 0.2 s, at "
        f"{PUSH_REACH_FRACTION[0]:.0%}-{PUSH_REACH_FRACTION[1]:.0%} of a random bottle's reach; "
        f"model error on {n_mismatched}: F uniform in [{model_error_range[0]:g}, {model_error_range[1]:g}], "
        "the controller's link masses and inertias off by factors in [1 - F, 1 + F] and joint friction in "
        f"the simulated arm only, the others with the exact model), {len(rows)} bottles, generator seed {seed}.",
        rate_text("Bottles lifted", sum(r["success"] for r in rows), len(rows)),
        rate_text("Scenes with every bottle lifted", sum(scenes_ok.values()), len(scenes_ok)),
        rate_text(
            "Bottles lifted of those simulated (scenes refused before simulating left out)",
            sum(r["success"] for r in rows),
            sum(r["reason"] not in (REFUSED, NOT_SET_UP) for r in rows),
        ),
        rate_text(
            "Bottles lifted in unpushed scenes",
            sum(r["success"] for r in rows if not r["pushed"]),
            sum(not r["pushed"] for r in rows),
        ),
        rate_text(
            "Bottles lifted in pushed scenes (every bottle of them; one reach of each was pushed)",
            sum(r["success"] for r in rows if r["pushed"]),
            sum(r["pushed"] for r in rows),
        ),
        rate_text(
            "Pushed bottles lifted (the bottle whose reach was pushed)",
            sum(r["success"] for r in rows if r["pushed_bottle"]),
            sum(r["pushed_bottle"] for r in rows),
        ),
        rate_text(
            "Pushed scenes with every bottle lifted",
            sum(ok for s, ok in scenes_ok.items() if pushed_scene[s]),
            sum(pushed_scene.values()),
        ),
        *_model_error_text(rows),
        "Failures by cause: "
        + (
            "; ".join(
                f"{reason}: {count}" for reason, count, _ in breakdown([r["reason"] for r in rows]) if reason != SUCCESS
            )
            or "none"
        )
        + ".",
        _push_text(rows),
    ]
    unsimulated = sorted({(r["scene"], r["reason"], r["message"]) for r in rows if r["message"]})
    text += [f"Scene {scene} not simulated ({reason}): {message}" for scene, reason, message in unsimulated]
    errors = sorted({f"scene {r['scene']}: {r['run_error']}" for r in rows if r["run_error"]})
    text += [f"Run error, {message}" for message in errors]
    seconds = time.perf_counter() - start
    simulated = sum({r["scene"]: r["sim_time_s"] for r in rows}.values())
    text.append(
        f"Wall time {seconds:.1f} s for the sweep on {ctx.engine.n_running_workers} Dask workers and its "
        f"bookkeeping (the cluster's start included when this stage started it) "
        f"({simulated:.0f} s simulated in all; load average " + " ".join(f"{x:.2f}" for x in os.getloadavg()) + ")."
    )
    for line in text:
        ctx.progress(f"montecarlo: {line}")
    figure = _figure(rows, ctx.out / "montecarlo.png")
    return Section(
        "montecarlo",
        "Monte-Carlo pick-ups",
        text=text,
        figures=[figure.name],
        tables=[
            ("Outcome of every bottle, by the first thing that went wrong", breakdown_table(rows)),
            ("Outcome of every bottle, exact model against model error", model_error_table(rows)),
        ],
        files=["montecarlo.parquet"],
        seconds=seconds,
    )


def _mismatched(row: dict) -> bool:
    """The row's scene had a model error (rows without the column: the exact model)."""
    return float(row.get("model_error", 0.0)) > 0.0


def _model_error_text(rows: Sequence[dict]) -> list[str]:
    """Success with the exact model against with a model error, and the lifts the tracking bar leaves out."""
    exact = [r for r in rows if not _mismatched(r)]
    mismatched = [r for r in rows if _mismatched(r)]
    lines = [
        rate_text("Bottles lifted in exact-model scenes", sum(r["success"] for r in exact), len(exact)),
        rate_text("Bottles lifted in model-error scenes", sum(r["success"] for r in mismatched), len(mismatched)),
    ]
    if mismatched:
        levels = [float(r["model_error"]) for r in mismatched]
        lines.append(
            rate_text(
                f"Bottles lifted in model-error scenes (F {min(levels):.3f}-{max(levels):.3f}), "
                f"the {1e3 * TRACKING_BAR_POSITION:.0f} mm / "
                f"{np.degrees(TRACKING_BAR_ORIENTATION):.0f} deg tracking bar aside",
                sum(bool(r.get("lifted", r["success"])) for r in mismatched),
                len(mismatched),
            )
        )
        rms = np.array([r.get("tracking_rms_position_unperturbed_m", np.nan) for r in mismatched], float)
        rms = rms[np.isfinite(rms)]
        if rms.size:
            lines.append(
                f"Reach tracking RMS (outside pushes) in model-error scenes: median "
                f"{1e3 * np.median(rms):.1f} mm, largest {1e3 * rms.max():.1f} mm over {rms.size} reaches."
            )
    return lines


def model_error_table(rows: Sequence[dict]) -> str:
    """Markdown: outcome, bottles in exact-model scenes, in model-error scenes."""
    lines = ["| outcome | in exact-model scenes | in model-error scenes |", "|---|---|---|"]
    for reason, _, _ in breakdown([r["reason"] for r in rows]):
        by = [sum(r["reason"] == reason for r in rows if _mismatched(r) == m) for m in (False, True)]
        lines.append(f"| {reason} | {by[0]} | {by[1]} |")
    lines.append(f"| total | {sum(not _mismatched(r) for r in rows)} | {sum(_mismatched(r) for r in rows)} |")
    return "\n".join(lines)


def _push_text(rows: Sequence[dict]) -> str:
    pushed = {r["scene"]: r for r in rows if r["pushed"] and np.isfinite(r["push_max_deviation_m"])}
    if not pushed:
        return "No push was simulated."
    deviation = np.array([r["push_max_deviation_m"] for r in pushed.values()])
    recovery = np.array([r["push_recovery_time_s"] for r in pushed.values()])
    finite = recovery[np.isfinite(recovery)]
    in_reach = sum(r.get("push_stage") == "reach" for r in pushed.values())
    return (
        f"Pushes ({in_reach} of {len(pushed)} during a reach): largest deviation from the commanded path "
        f"{1e3 * deviation.min():.0f}-{1e3 * deviation.max():.0f} mm; back within "
        f"{1e3 * RECOVERED_WITHIN:g} mm after "
        + (f"{finite.min():.2f}-{finite.max():.2f} s" if finite.size else "-")
        + f" ({finite.size} of {len(recovery)} recovered before the pushed bottle's part of the run ended)."
    )


def rate_bars(rows: Sequence[dict]) -> list[tuple[str, list[bool]]]:
    """(label, outcomes) of the success-rate bars; each label says what it counts.

    Bottles (blue) and whole scenes (orange), of all scenes, of the unpushed
    ones and of the pushed ones, then the pushed bottles themselves: in a
    pushed scene only one of its bottles' reaches is pushed; then the bottles
    of the scenes with the exact controller model and with a model error.
    """
    scenes_ok = scene_outcomes(rows)
    pushed_scene = {r["scene"]: r["pushed"] for r in rows}
    bars = []
    for group, keep in (
        ("all scenes", lambda p: True),
        ("unpushed scenes", lambda p: not p),
        ("pushed scenes", lambda p: p),
    ):
        bars += [
            (f"bottles in\n{group}", [r["success"] for r in rows if keep(r["pushed"])]),
            (f"{group}\n(all lifted)", [ok for s, ok in scenes_ok.items() if keep(pushed_scene[s])]),
        ]
    bars.append(("pushed\nbottles", [r["success"] for r in rows if r["pushed_bottle"]]))
    for group, mismatched in (("exact-model", False), ("model-error", True)):
        bars.append((f"bottles in\n{group} scenes", [r["success"] for r in rows if _mismatched(r) == mismatched]))
    return bars


def _kind(row: dict) -> str:
    return "lifted" if row["success"] else "refused" if row["reason"] == REFUSED else "failed"


def _figure(rows: Sequence[dict], png):
    """Placements by outcome, pushed bottles by force and deviation, success rates with Wilson intervals."""
    fig, (ax_table, ax_push, ax_rate) = pyplot().subplots(1, 3, figsize=(15, 4.8))
    placed = [r for r in rows if np.isfinite(r["x_m"])]
    for kind, style in (
        ("lifted", dict(marker="o", color="tab:green", label="lifted")),
        ("failed", dict(marker="x", color="tab:red", label="failed in the simulation")),
        ("refused", dict(marker="^", color="0.6", edgecolors="k", zorder=3, label="scene refused before simulating")),
    ):
        pts = [(r["x_m"], r["y_m"]) for r in placed if _kind(r) == kind]
        if pts:
            x, y = np.array(pts).T
            ax_table.scatter(x, y, s=70 if kind == "refused" else 36, linewidths=1.2, **style)
    ax_table.scatter([0.0], [0.0], marker="s", color="k", s=60, label="robot base")
    (x0, x1), (y0, y1) = WORKSPACE_X, WORKSPACE_Y
    ax_table.plot([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0], "k--", lw=0.8, label="yellow bottles' region")
    ax_table.set(xlabel="x (m)", ylabel="y (m)", title="Bottle placements by outcome", aspect="equal")
    ax_table.legend(loc="best", fontsize=8)
    ax_table.grid(alpha=0.3)

    pushed = [r for r in rows if r["pushed_bottle"]]
    for ok, style in (
        (True, dict(marker="o", color="tab:green", label="pushed bottle lifted")),
        (False, dict(marker="x", color="tab:red", label="pushed bottle failed")),
    ):
        pts = [(r["push_force_N"], 1e3 * r["push_max_deviation_m"]) for r in pushed if r["success"] == ok]
        if pts:
            x, y = np.array(pts).T
            ax_push.scatter(x, y, s=40, linewidths=1.5, **style)
    ax_push.set(
        xlabel="push force (N, 0.2 s along +y)",
        ylabel="largest deviation from the path (mm)",
        title="Pushed reaches",
        xlim=(0.9 * PUSH_FORCE_N[0], 1.05 * PUSH_FORCE_N[1]),
    )
    ax_push.set_ylim(bottom=0.0)
    if pushed:
        ax_push.legend(loc="best", fontsize=8)
    else:
        ax_push.text(0.5, 0.5, "no push in this sweep", ha="center", transform=ax_push.transAxes)
    ax_push.grid(alpha=0.3)

    scenes_ok = scene_outcomes(rows)
    bars = rate_bars(rows)
    for k, (label, outcomes) in enumerate(bars):
        if not outcomes:
            continue
        rate, low, high = wilson_interval(sum(outcomes), len(outcomes))
        ax_rate.bar(k, 100 * rate, color="tab:orange" if "(all lifted)" in label else "tab:blue", alpha=0.8)
        ax_rate.errorbar(k, 100 * rate, yerr=[[100 * (rate - low)], [100 * (high - rate)]], color="k", capsize=4)
        ax_rate.text(k, 100 * high + 1.5, f"{sum(outcomes)}/{len(outcomes)}", ha="center", fontsize=8)
    ax_rate.set_xticks(range(len(bars)), [label for label, _ in bars], fontsize=7, rotation=35, ha="right")
    ax_rate.set(ylabel="success (%)", ylim=(0, 110), title="Success rate, Wilson 95 % interval")
    ax_rate.grid(axis="y", alpha=0.3)
    n_mismatched = len({r["scene"] for r in rows if _mismatched(r)})
    fig.suptitle(
        f"Monte-Carlo pick-ups: {len(scenes_ok)} scenes ({n_mismatched} with a controller model error), "
        f"{len(rows)} bottles"
    )
    fig.tight_layout()
    save(fig, png.parent, png.stem)
    return png
