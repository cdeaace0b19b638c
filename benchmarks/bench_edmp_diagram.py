"""Benchmark of the EDMP block alone (``EdmpDiagram``) under the pick-up's conditions.

Four movements over 10 s simulated at the pick-up's 50 Hz, a live goal that
moves at every tick and jitters between ticks (as the measured bottle pose,
which changes at every plant step), phase stopping on a hand held 1 cm off
the desired pose, and the desired pose, twist and acceleration read at 500 Hz
(the controller's rate). Prints the wall and CPU time per 10 s simulated
(median of a few runs, time.perf_counter / time.process_time) and how often
the goal pose was decomposed per tick.

Run: ``.venv/bin/python benchmarks/bench_edmp_diagram.py [repeats]``
"""

from __future__ import annotations

import sys
import time

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantValueSource

from edmps_drake.dmp import EDMP
from edmps_drake.dmp.stepper import EDMPStepper
from edmps_drake.math import quaternion as quat
from edmps_drake.reference import reference_demonstration
from edmps_drake.systems.edmp.edmp_diagram import EdmpDiagram
from edmps_drake.systems.pose import pose_transform

#: The pick-up's movement period (s), controller period (s), movements and their duration (s).
PERIOD, CONTROL_PERIOD, MOVEMENTS, TAU = 0.02, 0.002, 4, 2.0
SIMULATED = 10.0


class _LiveGoal(LeafSystem):
    """A goal circling 2 cm about the demonstrated one, turning ±0.05 rad, plus 1 µm of jitter between
    ticks; and the movement counter, one movement per 2.5 s."""

    def __init__(self, position, quaternion):
        LeafSystem.__init__(self)
        self._p, self._q = position, quaternion
        self._state = self.DeclareDiscreteState(np.concatenate([position, quaternion]))
        self.DeclarePeriodicDiscreteUpdateEvent(PERIOD, 0.0, self._update)
        self.DeclareAbstractOutputPort(
            "pose",
            lambda: AbstractValue.Make(RigidTransform()),
            self._calc_pose,
            prerequisites_of_calc={self.xd_ticket(), self.time_ticket()},
        )
        self.DeclareVectorOutputPort(
            "movement",
            1,
            lambda context, out: out.SetAtIndex(0, float(int(context.get_time() / (SIMULATED / MOVEMENTS)))),
            prerequisites_of_calc={self.time_ticket()},
        )

    def _update(self, context, discrete_state) -> None:
        t = context.get_time()
        turn = quat.from_angle_axis(0.05 * np.sin(t), np.array([0.0, 0.6, 0.8]))
        discrete_state.get_mutable_vector(self._state).SetFromVector(
            np.concatenate([self._p + 0.02 * np.array([np.sin(t), np.cos(t), 0.0]), quat.multiply(turn, self._q)])
        )

    def _calc_pose(self, context, out) -> None:
        x = context.get_discrete_state(self._state).get_value() + 1e-6 * np.sin(1e3 * context.get_time())
        out.set_value(pose_transform(x[:3], x[3:]))


class _Hand(LeafSystem):
    """The desired pose 1 cm off along y: a constant error for phase stopping."""

    def __init__(self):
        LeafSystem.__init__(self)
        self._desired = self.DeclareAbstractInputPort("desired_pose", AbstractValue.Make(RigidTransform()))
        self.DeclareAbstractOutputPort(
            "pose",
            lambda: AbstractValue.Make(RigidTransform()),
            lambda context, out: out.set_value(RigidTransform([0.0, 0.01, 0.0]) @ self._desired.Eval(context)),
        )


class _Reader(LeafSystem):
    """Reads the desired pose, twist and acceleration at the controller's rate."""

    def __init__(self):
        LeafSystem.__init__(self)
        self._ports = (
            self.DeclareAbstractInputPort("pose", AbstractValue.Make(RigidTransform())),
            self.DeclareVectorInputPort("velocity", 6),
            self.DeclareVectorInputPort("acceleration", 6),
        )
        self.DeclarePeriodicPublishEvent(CONTROL_PERIOD, 0.0, self._read)

    def _read(self, context) -> None:
        for port in self._ports:
            port.Eval(context)


def build(edmp):
    builder = DiagramBuilder()
    block = builder.AddNamedSystem("reach", EdmpDiagram(edmp, PERIOD, [TAU] * MOVEMENTS))
    goal = builder.AddSystem(_LiveGoal(edmp.position_.goal_, edmp.goal_quaternion_))
    start = builder.AddSystem(
        ConstantValueSource(AbstractValue.Make(pose_transform(edmp.position_.y0_, edmp.start_quaternion_)))
    )
    hand, reader = builder.AddSystem(_Hand()), builder.AddSystem(_Reader())
    builder.Connect(goal.GetOutputPort("pose"), block.get_goal_pose_input_port())
    builder.Connect(goal.GetOutputPort("movement"), block.get_movement_input_port())
    builder.Connect(start.get_output_port(0), block.get_start_pose_input_port())
    builder.Connect(block.get_desired_pose_output_port(), hand.get_input_port(0))
    builder.Connect(hand.get_output_port(0), block.get_measured_pose_input_port())
    for name, port in (("desired_pose", 0), ("desired_spatial_velocity", 1), ("desired_spatial_acceleration", 2)):
        builder.Connect(block.GetOutputPort(name), reader.get_input_port(port))
    return builder.Build()


def main(repeats: int = 3) -> None:
    edmp = EDMP(reference_quaternion=quat.from_rotation_vector(np.array([0.4, -1.1, 0.7])).tolist()).fit(
        reference_demonstration()
    )
    decompositions = [0]
    goal = EDMPStepper.goal

    def counted(self, *args, **kwargs):
        decompositions[0] += 1
        return goal(self, *args, **kwargs)

    wall, cpu = [], []
    for _ in range(repeats):
        simulator = Simulator(build(edmp))
        simulator.Initialize()
        EDMPStepper.goal, decompositions[0] = counted, 0
        start, start_cpu = time.perf_counter(), time.process_time()
        simulator.AdvanceTo(SIMULATED)
        wall.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
        EDMPStepper.goal = goal
    ticks = round(SIMULATED / PERIOD)
    print(
        f"EdmpDiagram, {MOVEMENTS} movements, {SIMULATED:.0f} s simulated at {1 / PERIOD:.0f} Hz, "
        f"outputs read at {1 / CONTROL_PERIOD:.0f} Hz ({repeats} runs)"
    )
    print(f"wall {np.median(wall):7.3f} s   CPU {np.median(cpu):7.3f} s   (median per {SIMULATED:.0f} s simulated)")
    print(f"goal decompositions per tick  {decompositions[0] / ticks:.2f}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
