"""Benchmark of ``edmps-drake experiments --quick``: wall and CPU time per stage, this tree beside a peer tree.

Each run is a fresh interpreter (``python -m edmps_drake.cli``'s own entry point,
:func:`edmps_drake.experiments.run_experiments`, quick mode, into a temporary
folder) with ``PYTHONPATH`` set to the tree measured, so the peer (e.g. the main
branch's worktree) and this tree are timed alike, one after the other and
alternating when ``--repeat`` > 1. Per stage it records:

- the wall time (``time.perf_counter`` between the stage's progress lines);
- the CPU time, user + system, of the run's process and of every process it
  started that is alive at the stage's end (the Dask workers and their nannies),
  from ``psutil`` at the stage's start and end: a worker started during the
  stage counts from zero. Dask's own threads and the nannies count too: they
  are what the cluster costs.

The run's whole CPU time (``resource.getrusage`` of the finished child, which
includes every process it reaped) is printed beside the sum of the stages.
The machine is shared: the load average is printed before and after each
run, and the CPU time is the figure to compare (a loaded machine stretches
the wall time far more than the CPU time).

Run: ``.venv/bin/python benchmarks/bench_experiments.py [--peer /path/to/other/tree] [--repeat N] [--this-first]``
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent.parent


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def _cpu_seconds() -> float:
    """User + system seconds of this process and of its live descendants (their reaped children included)."""
    import psutil

    total = 0.0
    me = psutil.Process()
    for process in [me] + me.children(recursive=True):
        try:
            times = process.cpu_times()
        except psutil.Error:  # a process that ended between the listing and the reading
            continue
        total += times.user + times.system + times.children_user + times.children_system
    return total


def inner(out: str, result: str) -> None:
    """One quick run in this interpreter; writes ``{stage: {wall, cpu}}`` and the stages' own seconds to ``result``."""
    from edmps_drake.experiments import run_experiments

    stages: dict[str, dict] = {}
    current: list = []

    def progress(message: str) -> None:
        print(message, flush=True)
        # run.py's stage lines: "[k/n] key (quick)" when a stage starts, "key done in" / "key FAILED" at its end.
        if message.startswith("[") and "] " in message:
            current[:] = [message.split("] ", 1)[1].split()[0], time.perf_counter(), _cpu_seconds()]
        elif current and (message.startswith((f"{current[0]} done in", f"{current[0]} FAILED"))):
            key, wall, cpu = current
            stages[key] = {
                "wall": time.perf_counter() - wall,
                "cpu": _cpu_seconds() - cpu,
                "failed": "FAILED" in message,
            }
            current.clear()

    start = time.perf_counter()
    run_experiments(out, quick=True, progress=progress)
    Path(result).write_text(json.dumps({"stages": stages, "total_wall": time.perf_counter() - start}))


def measure(tree: Path) -> dict:
    """One quick run of the tree ``tree`` in a fresh interpreter: per-stage figures, the whole run's CPU and wall."""
    with tempfile.TemporaryDirectory(prefix="bench_experiments_") as folder:
        result = Path(folder) / "result.json"
        env = {**os.environ, "PYTHONPATH": str(tree)}
        before, load_before, start = resource.getrusage(resource.RUSAGE_CHILDREN), _load(), time.perf_counter()
        completed = subprocess.run(
            [sys.executable, __file__, "--inner", str(Path(folder) / "out"), str(result)],
            env=env,
            cwd=tree,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        wall = time.perf_counter() - start
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        if completed.returncode != 0 or not result.is_file():
            raise SystemExit(f"the run of {tree} failed (exit {completed.returncode}):\n{completed.stdout[-3000:]}")
        data = json.loads(result.read_text())
    data.update(
        command_wall=wall,
        load=f"{load_before} -> {_load()}",
        command_cpu=(after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime),
    )
    return data


def _report(label: str, data: dict) -> None:
    stages = data["stages"]
    print(
        f"  {label}: command {data['command_wall']:.1f} s wall, {data['command_cpu']:.1f} s CPU (user+sys of "
        f"every process); stages {sum(s['wall'] for s in stages.values()):.1f} s wall, "
        f"{sum(s['cpu'] for s in stages.values()):.1f} s CPU; load average {data['load']}",
        flush=True,
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--peer", type=Path, help="another source tree to time beside this one (run first)")
    parser.add_argument("--repeat", type=int, default=1, help="runs of each tree, alternating")
    parser.add_argument(
        "--this-first",
        action="store_true",
        help="run this tree before the peer in each round (pairs in both orders even out a load drift)",
    )
    parser.add_argument("--inner", nargs=2, metavar=("OUT", "RESULT"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.inner:
        inner(*args.inner)
        return
    trees = ([("peer", args.peer.resolve())] if args.peer else []) + [("this tree", HERE)]
    print(
        f"bench_experiments: `experiments --quick`, {args.repeat} run(s) of "
        + " and ".join(f"{label} ({tree})" for label, tree in trees)
        + f"; {os.cpu_count()} cores",
        flush=True,
    )
    runs: dict[str, list[dict]] = {label: [] for label, _ in trees}
    for k in range(args.repeat):
        for label, tree in trees[::-1] if args.this_first else trees:
            runs[label].append(measure(tree))
            _report(f"{label}, run {k + 1}", runs[label][-1])
    keys = list(dict.fromkeys(key for label in runs for data in runs[label] for key in data["stages"]))
    header = "".join(f" | {label} wall | {label} CPU" for label in runs)
    print(f"\nper stage, median over the runs (s)\n| stage{header} |" + ("" if len(runs) < 2 else " CPU ratio |"))
    medians = {}
    for key in keys + ["total"]:
        cells, cpu = "", []
        for label, data in runs.items():
            if key == "total":
                wall = sorted(d["command_wall"] for d in data)[len(data) // 2]
                value = sorted(d["command_cpu"] for d in data)[len(data) // 2]
            else:
                wall = sorted(d["stages"][key]["wall"] for d in data)[len(data) // 2]
                value = sorted(d["stages"][key]["cpu"] for d in data)[len(data) // 2]
            cells += f" | {wall:.1f} | {value:.1f}"
            cpu.append(value)
        medians[key] = cpu
        ratio = f" {cpu[-1] / cpu[0]:.2f} |" if len(cpu) == 2 and cpu[0] > 0 else ""
        print(f"| {key}{cells} |{ratio}")
    if len(runs) == 2:
        peer, mine = (sum(medians[key][i] for key in keys) for i in (0, 1))
        print(
            f"\nsum of the stages' CPU: peer {peer:.1f} s, this tree {mine:.1f} s ({100 * (1 - mine / peer):.0f} % "
            f"less); load average now {_load()}"
        )


if __name__ == "__main__":
    main()
