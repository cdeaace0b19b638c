"""Draws the README's figures into notebooks/figures/ (run: .venv/bin/python notebooks/figures.py).

With ``out/meshcat.html`` from ``make demo`` and Debian's ``chromium`` present,
it also screenshots the recorded pick-up in headless Chromium.
"""
from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from edmps_drake.dmp import EDMP  # noqa: E402
from edmps_drake.learning import learn_from_demonstrations  # noqa: E402
from edmps_drake.mocap import demonstrations_as_poses  # noqa: E402
from edmps_drake.math import quaternion as quat  # noqa: E402
from edmps_drake.mocap import synthetic_pickup_demonstrations  # noqa: E402
from edmps_drake.reference import reference_demonstration  # noqa: E402

OUT = Path(__file__).resolve().parent / "figures"
MESHCAT_HTML = Path(__file__).resolve().parents[1] / "out" / "meshcat.html"
#: Recording time (s) of the screenshot: the third pick-up, bottle lifted.
SCREENSHOT_TIME = 22.0
# Once the page has loaded, pause the recorded animation at SCREENSHOT_TIME.
_SEEK = """<script>
window.setTimeout(function () { viewer.animator.seek(%s); viewer.animator.pause(); }, 2500);
</script>
"""


def generalization_figure() -> None:
    demo = reference_demonstration()
    model = EDMP().fit(demo)
    p_g, q_g = demo.goal_pose
    rng = np.random.default_rng(4)
    fig = plt.figure(figsize=(11, 4.2))
    ax = fig.add_subplot(1, 3, 1, projection="3d")
    ax2 = fig.add_subplot(1, 3, 2)
    ax3 = fig.add_subplot(1, 3, 3, projection="3d")
    ax.plot(*demo.position.T, "k", lw=3, label="demonstration")
    ax2.plot(demo.t, np.degrees(demo.angle), "k", lw=3)
    ax3.plot(*demo.axis.T, "k", lw=3)
    for _ in range(6):
        goal = (p_g + rng.uniform(-0.1, 0.1, 3),
                quat.multiply(quat.from_rotation_vector(rng.uniform(-0.5, 0.5, 3)), q_g))
        out = model.generalize(goal)
        ax.plot(*out.position.T, lw=1.2)
        ax.scatter(*goal[0], s=12)
        ax2.plot(out.t, np.degrees(out.angle), lw=1.2)
        ax3.plot(*out.axis.T, lw=1.2)
    ax.set_title("position (m)")
    ax.legend(loc="upper left", fontsize=8)
    ax2.set_title("rotation angle θ (deg)")
    ax2.set_xlabel("t (s)")
    ax3.set_title("rotation axis v on S²")
    u, w = np.mgrid[0:2 * np.pi:30j, 0:np.pi:15j]
    ax3.plot_wireframe(np.cos(u) * np.sin(w), np.sin(u) * np.sin(w), np.cos(w), color="0.85", lw=0.4)
    fig.suptitle("EDMP: one demonstration generalized to six new goal poses (±10 cm, ±30°)")
    fig.tight_layout()
    fig.savefig(OUT / "generalization.png", dpi=110)


def gmr_figure() -> None:
    synthetic = synthetic_pickup_demonstrations(n_demos=5, seed=0)
    skill = learn_from_demonstrations(demonstrations_as_poses(synthetic.markers, synthetic.spec))
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    std = np.sqrt(np.diagonal(skill.covariance[:, :3, :3], axis1=1, axis2=2))
    t = skill.mean.t
    for demo in demonstrations_as_poses(synthetic.markers, synthetic.spec):
        axes[0].plot(demo.t - demo.t[0], demo.position[:, 2], "0.6", lw=1)
    axes[0].plot(t, skill.mean.position[:, 2], "C0", lw=2, label="mean (smoothed average)")
    axes[0].fill_between(t, skill.mean.position[:, 2] - 2 * std[:, 2], skill.mean.position[:, 2] + 2 * std[:, 2],
                         color="C0", alpha=0.25, label="±2σ of the demos aligned at the goal")
    axes[0].set_title("5 segmented demonstrations (grey), height z (m)")
    axes[0].set_xlabel("t (s)")
    axes[0].legend(fontsize=8)
    axes[1].plot(t, skill.stiffness.translational_stiffness, lw=1.5)
    axes[1].set_title("translational stiffness from the covariance (N/m)")
    axes[1].legend(["x", "y", "z"], fontsize=8)
    axes[1].set_xlabel("t (s)")
    fig.tight_layout()
    fig.savefig(OUT / "gmr_stiffness.png", dpi=110)


def region_figure() -> None:
    """Fig. 5 of the experiments for the built-in skill: the five vectorized models on 10,000 goal axes."""
    from edmps_drake.experiments import load_cases
    from edmps_drake.experiments.models import VECTORIZED
    from edmps_drake.experiments.region import N_GOALS, case_maps, draw_case, fibonacci_sphere

    case = load_cases(progress=lambda message: None, include_shared=False)[0]
    maps = case_maps(case, VECTORIZED, fibonacci_sphere(N_GOALS), mp_stride=1, progress=lambda message: None)
    figure = draw_case(maps, case.reference, case.frame_quaternion)
    figure.savefig(OUT / "region_map.png", dpi=80)
    plt.close(figure)


def meshcat_screenshot(html: Path = MESHCAT_HTML) -> None:
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None or not html.exists():
        print(f"no Meshcat screenshot: needs chromium and {html} (make demo)")
        return
    page = html.read_text()
    end = page.rfind("</body>")
    with tempfile.TemporaryDirectory() as folder:
        seeking = Path(folder) / "page.html"
        seeking.write_text(page[:end] + _SEEK % SCREENSHOT_TIME + page[end:])
        subprocess.run([chromium, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                        "--window-size=1100,700", "--virtual-time-budget=20000",
                        f"--screenshot={OUT / 'pickup_meshcat.png'}", seeking.as_uri()],
                       check=True, capture_output=True, timeout=600)


if __name__ == "__main__":
    OUT.mkdir(exist_ok=True)
    generalization_figure()
    gmr_figure()
    region_figure()
    meshcat_screenshot()
    print(f"wrote figures to {OUT}")
