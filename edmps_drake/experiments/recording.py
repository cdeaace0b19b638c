"""The pick-up stage (key ``pickup``): one recorded closed-loop run of the pick-up scene, with a push.

The built-in demonstrations (seed 0) are learned and the Panda picks up all
four bottles in one continuous simulation while the hand is pushed with
:data:`PUSH` during the first reach; phase stopping is on. Written into
``DIR/pickup/``: the Meshcat recording ``meshcat.html`` (opens offline in a
browser), ``report.json`` and the 100 Hz telemetry ``trajectory.npz``; the
phase and tracking error over the run are drawn as ``DIR/pickup_telemetry.png``
(+ SVG). ``--quick`` runs the same scenario: it fits the stage's budget
(about 17 s of wall time measured under load), and a shorter one would not
show the push and the four pick-ups the page links to.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..pickup import PickupOptions, run_pickup_scenario
from ..pickup.diagram import PUSH_DURATION
from ..pickup.run import was_interrupted
from .context import ExperimentContext
from .plotting import pyplot, save
from .section import Section

KEY = "pickup"
FOLDER = "pickup"
#: (force N along world +y, start s): a push in the middle of the first reach.
PUSH = (30.0, 0.8)
SEED = 0
FIGURE = "pickup_telemetry"


def run(ctx: ExperimentContext) -> Section:
    folder = Path(ctx.out) / FOLDER
    if folder.exists() and not folder.is_dir():
        raise ValueError(f"{folder} is a file, but the pick-up recording goes into a folder there; remove it")
    ctx.progress(f"pickup: four bottles, one continuous run, {PUSH[0]:.0f} N push at {PUSH[1]} s (Meshcat recording)")
    report = run_pickup_scenario(
        "synthetic",
        seed=SEED,
        out_dir=folder,
        with_meshcat=True,
        options=PickupOptions(push=PUSH),
        progress=lambda message: None,
    )
    if was_interrupted(report):  # its files are written; the run stops as after any Ctrl-C
        raise KeyboardInterrupt
    figures = _telemetry_figure(ctx.out, folder / "trajectory.npz", report)
    files = [
        f"{FOLDER}/{name}" for name in ("meshcat.html", "report.json", "trajectory.npz") if (folder / name).is_file()
    ]
    return Section(KEY, "Closed-loop pick-up (Meshcat recording)", text=_text(report), figures=figures, files=files)


def _text(report) -> list[str]:
    lifted = sum(t.success for t in report.targets)
    text = [
        f"{lifted} of {len(report.targets)} bottles lifted in one continuous run ({report.run['stiffness']} "
        f"stiffness, phase stopping α_e = {report.run['phase_stopping_gain']:g} 1/m²): "
        f"{report.sim_time_s:.1f} s simulated in {report.wall_time_s:.1f} s of wall time "
        f"(real-time factor {report.realtime_factor:.2f}, measured on this machine as it was loaded)."
    ]
    for t in report.targets:
        text.append(
            f"{t.name}: {'lifted' if t.success else 'NOT lifted'}, bottle {100 * t.lift_height_m:.1f} cm "
            f"above the table; reach tracking RMS {1e3 * t.tracking_rms_position_m:.2f} mm / "
            f"{np.degrees(t.tracking_rms_orientation_rad):.2f}° (outside the push: "
            f"{1e3 * t.tracking_rms_position_unperturbed_m:.2f} mm); phase delay {t.phase_delay_s:.3f} s."
        )
    push = report.perturbations.get("push")
    if push:
        text.append(
            f"Push: {push['force_N']:.0f} N for {push['duration_s']:.1f} s at {push['time_s']:.1f} s, "
            f"during the {push['stage']} of {push['target']}: the hand left the commanded path by up to "
            f"{1e3 * push['max_deviation_m']:.1f} mm and was back within "
            f"{1e3 * push['recovered_within_m']:.0f} mm {push['recovery_time_s']:.2f} s after the push ended."
        )
    if report.run.get("error"):
        text.append(f"The run stopped early: {report.run['error']}")
    return text


def _telemetry_figure(out: Path, npz: Path, report) -> list[str]:
    """Phase and tracking error over the run, the push shaded; PNG + SVG in ``out``; returns the PNG."""
    if not npz.is_file():
        return []
    with np.load(npz, allow_pickle=False) as data:
        t, phase, target = data["t"], data["phase"], data["target_index"]
        error = np.linalg.norm(data["desired_position"] - data["hand_position"], axis=1)
    fig, (ax_phase, ax_error) = pyplot().subplots(2, 1, figsize=(10, 5.5), sharex=True)
    for index, result in enumerate(report.targets):
        mine = target == index
        ax_phase.plot(t[mine], phase[mine], lw=1.4, label=result.name)
        ax_error.plot(t[mine], 1e3 * error[mine], lw=1.0)
    push = report.perturbations.get("push")
    if push:
        for ax in (ax_phase, ax_error):
            ax.axvspan(
                push["time_s"],
                push["time_s"] + PUSH_DURATION,
                color="tab:red",
                alpha=0.25,
                label=f"push {push['force_N']:.0f} N" if ax is ax_phase else None,
            )
    ax_phase.set(ylabel="phase s", title="Canonical phase per bottle (phase stopping slows it under the push)")
    ax_phase.legend(loc="upper right", ncol=5, fontsize=8)
    ax_error.set(
        xlabel="simulated time (s)", ylabel="|p_d − p| (mm)", yscale="log", title="Hand position tracking error"
    )
    ax_error.set_ylim(bottom=1e-2)
    for ax in (ax_phase, ax_error):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return [save(fig, out, FIGURE)]
