"""Benchmark of the numerical core on the reference demonstration.

Prints timings (median and best of repeated runs, time.perf_counter) and
accuracy figures against the bars of the core and generalization issues. When the optional
``movement_primitives`` package is installed (``pip install -e '.[bench]'``)
its CartesianDMP runs on the same demonstration, side by side.

Run: ``.venv/bin/python benchmarks/bench_core.py``
"""

from __future__ import annotations

import time

import numpy as np

from edmps_drake.dmp import EDMP, transformation
from edmps_drake.math import quaternion as quat
from edmps_drake.reference import reference_demonstration, single_axis_rotation


def timed(function, repeats: int) -> tuple[float, float]:
    """(median, best) wall time of ``function()`` in seconds."""
    samples = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        samples.append(time.perf_counter() - start)
    return float(np.median(samples)), float(np.min(samples))


def changed_goals(demo):
    """Goals moved by ±10 cm per axis and rotated by ±30° about each world axis."""
    goals = []
    p_g, q_g = demo.goal_pose
    for axis in range(3):
        for sign in (-1.0, 1.0):
            offset = np.zeros(3)
            offset[axis] = 0.1 * sign
            rotation = np.zeros(3)
            rotation[axis] = np.radians(30.0) * sign
            goals.append((p_g + offset, quat.multiply(quat.from_rotation_vector(rotation), q_g)))
    return goals


def accuracy(model, demo) -> None:
    n = demo.n_samples
    reproduction = model.generalize(settle_time=1.0)
    e_p = np.linalg.norm(reproduction.position[:n] - demo.position, axis=1)
    e_q = quat.angular_distance(reproduction.quaternion[:n], demo.quaternion)
    print(
        f"reproduction RMS          {1e3 * np.sqrt(np.mean(e_p**2)):8.4f} mm   "
        f"{np.degrees(np.sqrt(np.mean(e_q**2))):8.5f} deg   (bar 0.5 mm, 0.1 deg)"
    )
    worst = np.zeros(4)
    for goal in [demo.goal_pose] + changed_goals(demo):
        g = model.generalize(goal, settle_time=1.0)
        d_p = np.linalg.norm(g.position[n - 1 :] - goal[0], axis=1)
        d_q = quat.angular_distance(g.quaternion[n - 1 :], goal[1])
        worst = np.maximum(worst, [d_p[0], d_q[0], d_p.max(), d_q.max()])
    print(
        f"goal error at t = tau     {1e3 * worst[0]:8.4f} mm   {np.degrees(worst[1]):8.5f} deg   "
        "(worst of 13 goals; bar 0.1 mm, 0.05 deg)"
    )
    print(
        f"max excursion after tau   {1e3 * worst[2]:8.4f} mm   {np.degrees(worst[3]):8.5f} deg   "
        "(1 s after tau; bar 0.05 mm, 0.02 deg)"
    )
    for degrees in (181, 240, 300):
        big = single_axis_rotation(np.radians(degrees))
        g = EDMP().fit(big).generalize()
        print(
            f"{degrees} deg single-axis rotation: max orientation error "
            f"{np.degrees(quat.angular_distance(g.quaternion, big.quaternion).max()):.5f} deg (bar 0.1 deg)"
        )


def speed(model, demo) -> None:
    median, best = timed(lambda: EDMP().fit(demo), 50)
    print(
        f"fit, 1000 samples          median {1e3 * median:6.2f} ms  best {1e3 * best:6.2f} ms  (bar 3 ms; "
        "grid responses shared with the previous fit)"
    )

    def cold_fit():
        # Forget the shared grid responses: a demonstration of a new duration or sampling.
        transformation._unit_responses.cache_clear()
        transformation._terminal_constraints.cache_clear()
        EDMP().fit(demo)

    median, best = timed(cold_fit, 50)
    print(f"fit, 1000 samples, cold    median {1e3 * median:6.2f} ms  best {1e3 * best:6.2f} ms  (a new grid)")
    goal = changed_goals(demo)[0]
    fresh = EDMP().fit(demo)
    start = time.perf_counter()
    fresh.generalize(goal)
    print(f"generalize, first call     {1e3 * (time.perf_counter() - start):6.2f} ms (builds the response cache)")
    median, best = timed(lambda: model.generalize(goal), 50)
    print(f"generalize, 1000 steps     median {1e3 * median:6.2f} ms  best {1e3 * best:6.2f} ms  (bar 1.5 ms)")
    rng = np.random.default_rng(0)
    batch = 10_000
    goal_p = demo.position[-1] + rng.uniform(-0.1, 0.1, (batch, 3))
    goal_q = quat.multiply(quat.from_rotation_vector(rng.uniform(-0.5, 0.5, (batch, 3))), demo.quaternion[-1])
    median, best = timed(lambda: model.generalize_batch(goal_p, goal_q), 3)
    print(f"generalize_batch 10k x 1000 median {median:6.3f} s  best {best:6.3f} s   (bar 1 s)")
    paper = EDMP(axis_system="paper").fit(demo)
    median, best = timed(lambda: paper.generalize(goal), 5)
    print(f"generalize, paper axis     median {1e3 * median:6.2f} ms  best {1e3 * best:6.2f} ms  (no bar)")


def movement_primitives_comparison(model, demo) -> None:
    try:
        from movement_primitives.dmp import CartesianDMP
    except ImportError:
        print("movement_primitives not installed: pip install -e '.[bench]' for the side-by-side run")
        return
    Y = np.column_stack([demo.position, demo.quaternion])
    dt = float(demo.t[1] - demo.t[0])

    def fit_theirs():
        dmp = CartesianDMP(execution_time=demo.duration, dt=dt, n_weights_per_dim=25)
        dmp.imitate(demo.t, Y)
        return dmp

    theirs = fit_theirs()
    fit_m, _ = timed(fit_theirs, 5)
    ours_fit, _ = timed(lambda: EDMP().fit(demo), 20)

    def run_theirs():
        theirs.configure(start_y=Y[0], goal_y=Y[-1])
        return theirs.open_loop()

    gen_m, _ = timed(run_theirs, 3)
    ours_gen, _ = timed(lambda: model.generalize(), 20)
    _, Y_theirs = run_theirs()
    n = min(len(Y_theirs), demo.n_samples)
    e_p = np.linalg.norm(Y_theirs[:n, :3] - demo.position[:n], axis=1)
    e_q = quat.angular_distance(Y_theirs[:n, 3:], demo.quaternion[:n])
    ours = model.generalize()
    o_p = np.linalg.norm(ours.position - demo.position, axis=1)
    o_q = quat.angular_distance(ours.quaternion, demo.quaternion)
    print("\nside by side on the reference demonstration (movement_primitives CartesianDMP, 25 weights/dim)")
    print(f"{'':24s}{'edmps_drake':>14s}{'movement_prim.':>16s}{'ratio':>8s}")
    print(f"{'fit [ms]':24s}{1e3 * ours_fit:14.2f}{1e3 * fit_m:16.2f}{fit_m / ours_fit:8.1f}")
    print(f"{'reproduce [ms]':24s}{1e3 * ours_gen:14.2f}{1e3 * gen_m:16.2f}{gen_m / ours_gen:8.1f}")
    print(f"{'position RMS [mm]':24s}{1e3 * np.sqrt(np.mean(o_p**2)):14.4f}{1e3 * np.sqrt(np.mean(e_p**2)):16.4f}")
    print(
        f"{'orientation RMS [deg]':24s}{np.degrees(np.sqrt(np.mean(o_q**2))):14.5f}"
        f"{np.degrees(np.sqrt(np.mean(e_q**2))):16.5f}"
    )
    big = single_axis_rotation(np.radians(300.0))
    Yb = np.column_stack([big.position, big.quaternion])
    dmp = CartesianDMP(execution_time=big.duration, dt=dt, n_weights_per_dim=25)
    dmp.imitate(big.t, Yb)
    dmp.configure(start_y=Yb[0], goal_y=Yb[-1])
    _, Yb_theirs = dmp.open_loop()
    n = min(len(Yb_theirs), big.n_samples)
    ours_big = EDMP().fit(big).generalize()
    print(
        f"{'300 deg max error [deg]':24s}"
        f"{np.degrees(quat.angular_distance(ours_big.quaternion, big.quaternion).max()):14.4f}"
        f"{np.degrees(quat.angular_distance(Yb_theirs[:n, 3:], big.quaternion[:n]).max()):16.4f}"
    )


def main() -> None:
    demo = reference_demonstration()
    model = EDMP().fit(demo)
    print("edmps_drake core benchmark: reference demonstration, 1000 samples over 2 s\n")
    accuracy(model, demo)
    print()
    speed(model, demo)
    movement_primitives_comparison(model, demo)


if __name__ == "__main__":
    main()
