"""Benchmark of one DisturbanceObserver update in the pick-up's plant and controller (model 10 % off):
the model's dynamics read from the controller's ``model_dynamics`` output (as the pick-up wires it) beside
the observer computing them itself on its own model context (``model_dynamics`` unconnected), in the same
process, interleaved, upstream caches warm (the controller's model is computed once per step either way).

Prints the CPU µs per update (time.process_time, min and median of the rounds) and the residuals' largest
difference between the two. The machine is shared: the load average is printed with the figures.

Run: ``.venv/bin/python benchmarks/bench_observer.py [--rounds R] [--updates N]``
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
from pydrake.math import RigidTransform
from pydrake.systems.framework import DiagramBuilder

from edmps_drake.pickup.scene import AddPandaPickupPlant
from edmps_drake.systems.robot.controllers import AddPandaControllers
from edmps_drake.systems.robot.disturbance_observer import AddDisturbanceObserver
from edmps_drake.systems.robot.model_error import ModelError
from edmps_drake.systems.robot.panda import HOME_Q

TIME_STEP = 2e-3


def build(shared: bool, seed: int = 3):
    """(observer, its context, a discrete-state buffer) in a pick-up plant with the arm off home, moving."""
    builder = DiagramBuilder()
    plant, _, panda, _ = AddPandaPickupPlant(builder, time_step=TIME_STEP)
    controller, gripper = AddPandaControllers(builder, plant, panda, model_error=ModelError(0.1, seed))
    observer = AddDisturbanceObserver(builder, plant, panda.arm, controller, period=TIME_STEP)
    if not shared:
        builder.Disconnect(controller.GetOutputPort("model_dynamics"), observer.GetInputPort("model_dynamics"))
    diagram = builder.Build()
    root = diagram.CreateDefaultContext()
    rng = np.random.default_rng(seed)
    plant_context = plant.GetMyMutableContextFromRoot(root)
    plant.SetPositions(plant_context, panda.arm, HOME_Q + rng.uniform(-0.2, 0.2, 7))
    plant.SetVelocities(plant_context, panda.arm, rng.uniform(-0.5, 0.5, 7))
    controller_context = controller.GetMyMutableContextFromRoot(root)
    controller.GetInputPort("desired_pose").FixValue(controller_context, RigidTransform([0.5, 0.0, 0.4]))
    controller.GetInputPort("desired_spatial_velocity").FixValue(controller_context, np.zeros(6))
    gripper.GetInputPort("width_command").FixValue(gripper.GetMyMutableContextFromRoot(root), [0.04])
    context = observer.GetMyMutableContextFromRoot(root)
    # One update from rest-state zero, so the next ones compute a residual (the observer is started).
    values = observer.AllocateDiscreteVariables()
    observer._update(context, values)
    context.SetDiscreteState(values)
    return observer, context, values


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=15)
    parser.add_argument("--updates", type=int, default=2000)
    args = parser.parse_args()
    systems = {"controller's model_dynamics": build(True), "own model context": build(False)}
    results = {}
    for name, (observer, context, values) in systems.items():
        observer._update(context, values)
        results[name] = values.get_vector(0).get_value()[14:21].copy()  # d after one residual
    times = {name: [] for name in systems}
    for r in range(args.rounds):
        for name in list(systems) if r % 2 == 0 else list(reversed(list(systems))):
            observer, context, values = systems[name]
            start = time.process_time()
            for _ in range(args.updates):
                observer._update(context, values)  # the periodic event's callback, as the simulator calls it
            times[name].append((time.process_time() - start) / args.updates * 1e6)
    print(
        f"DisturbanceObserver update, {args.rounds} rounds x {args.updates} (load average "
        + " ".join(f"{x:.2f}" for x in os.getloadavg())
        + ")"
    )
    for name, t in times.items():
        print(
            f"  {name:28s} CPU µs per update: min {min(t):6.1f}, median {np.median(t):6.1f}"
            f"  ({500 * min(t) / 1e3:.1f} ms per simulated second at 2 ms steps)"
        )
    a, b = results.values()
    print(f"  estimates' largest difference after one update: {np.abs(a - b).max():.2e} N·m (of {np.abs(b).max():.2f})")


if __name__ == "__main__":
    main()
