"""Benchmark of the Dask sweep engine: the Monte-Carlo pick-up sweep on one and on two LocalCluster workers.

The same scenes (``edmps_drake.experiments.montecarlo.draw_scenes``: placement
seed, demo seed, a push on half of them; each a continuous four-bottle
pick-up, learned inside its task) run on a one-worker and then on a
two-worker LocalCluster, in one process. Each cluster is started and its
workers have imported the simulation stack (``client.run``) before the clock
starts, so the wall times are the sweeps' own (``time.perf_counter`` around
``SweepEngine.map``). Prints both wall times, the speed-up (bar: >= 1.5x on
two workers), whether both runs gave the same outcomes, the tasks' CPU
seconds against their wall seconds (the share of a core each worker really
had) and the load average before and after each sweep: the machine is
shared, and a speed-up measured while other work holds a core says little.

Run: ``.venv/bin/python benchmarks/bench_sweep.py [--scenes N] [--seed S]``
"""

from __future__ import annotations

import argparse
import os
import time

from edmps_drake.experiments.montecarlo import draw_scenes, simulate_scene
from edmps_drake.experiments.sweep import SweepEngine

#: Speed-up of two workers over one that the issue asks for.
BAR = 1.5


def _load() -> str:
    return "load average " + " ".join(f"{x:.2f}" for x in os.getloadavg())


def _warm_up() -> int:
    """On a worker: import the simulation stack and parse the robot once (not part of the timed sweep)."""
    from edmps_drake.pickup.run import robot_start_pose

    robot_start_pose()
    return os.getpid()


def sweep(scenes, n_workers: int) -> tuple[float, list]:
    """(wall time s, rows) of the sweep on an ``n_workers`` LocalCluster."""
    with SweepEngine(n_workers=n_workers, progress_bar=False) as engine:
        pids = engine.client.run(_warm_up)
        print(f"\n{n_workers} worker(s) up and warm (pids {sorted(pids.values())}); {_load()}", flush=True)
        start = time.perf_counter()
        rows = engine.map(simulate_scene, scenes, f"bench-{n_workers}")
        wall = time.perf_counter() - start
        workers = {r["worker_pid"] for scene in rows for r in scene}
    busy = sum(scene[0]["wall_time_s"] for scene in rows)
    cpu = sum(scene[0]["cpu_time_s"] for scene in rows)
    # CPU over wall of the tasks: the share of a core each worker got (1.0 on an otherwise idle machine).
    print(
        f"  {len(scenes)} scenes in {wall:.1f} s wall on {len(workers)} worker process(es); tasks' own wall "
        f"times add up to {busy:.1f} s, their CPU times to {cpu:.1f} s (each worker had {cpu / busy:.2f} of a "
        f"core); {_load()}",
        flush=True,
    )
    return wall, rows


def _outcomes(rows) -> list:
    return [(r["scene"], r["bottle"], r["reason"]) for scene in rows for r in scene]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--scenes", type=int, default=6, help="scenes in the sweep (even: both workers finish together)"
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the scene draws")
    args = parser.parse_args()
    scenes = draw_scenes(args.scenes, seed=args.seed)
    print(
        f"bench_sweep: Monte-Carlo sweep of {len(scenes)} scenes "
        f"({sum(s.push_force_N is not None for s in scenes)} pushed), {os.cpu_count()} cores; {_load()}"
    )
    one, rows_one = sweep(scenes, 1)
    two, rows_two = sweep(scenes, 2)
    lifted = sum(r["success"] for scene in rows_two for r in scene)
    bottles = sum(len(scene) for scene in rows_two)
    print(
        f"\none worker {one:.1f} s, two workers {two:.1f} s: speed-up {one / two:.2f}x (bar >= {BAR}x: "
        f"{'met' if one / two >= BAR else 'NOT met'}); {lifted} of {bottles} bottles lifted; same outcomes on "
        f"one and two workers: {'yes' if _outcomes(rows_one) == _outcomes(rows_two) else 'NO'}; {_load()}"
    )


if __name__ == "__main__":
    main()
