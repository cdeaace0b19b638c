"""The plant's own speed for a pick-up scene: a recorded run replayed by Drake's C++ systems only.

The same plant as the pick-up (:func:`~edmps_drake.pickup.scene.AddPandaPickupPlant`: the Panda, the
table, the floor and the four bottles where the run had them; the same contact model and time step).
The arm is driven by Drake's C++ ``InverseDynamicsController`` along the joint trajectory the run
recorded (its telemetry's ``arm_state``: q and v at 100 Hz, a cubic Hermite in q with v as its
derivative, whose second derivative is the desired acceleration); the fingers by the gripper's law
(:func:`~edmps_drake.systems.robot.gripper.MakePandaGripperLaw`, C++ primitives, as in the pick-up)
on the recorded ``width_command``, so the hand closes on the bottles and lifts
them as in the run. No Python runs inside the simulation: what the pick-up takes beyond this replay
is the cost of its own systems (:func:`overhead` in ``benchmarks/bench_simulation.py``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.controllers import InverseDynamicsController
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, MatrixGain, Multiplexer, TrajectorySource, VectorLogSink
from pydrake.trajectories import PiecewisePolynomial
from threadpoolctl import threadpool_limits

from ..systems.robot.gripper import MakePandaGripperLaw
from ..systems.robot.panda import MakePandaControllerPlant
from .assess import Telemetry
from .scene import AddPandaPickupPlant
from .targets import PickupTarget

#: The replay's joint-space gains: ω = 20 rad/s, critically damped (kd = 2 ω), no integral.
REPLAY_KP = 400.0
REPLAY_KD = 40.0
#: The replay advances in chunks of this many seconds, as the pick-up does (``run.CHUNK``).
CHUNK = 0.5
#: Period (s) of the replay's arm-state log: the pick-up's telemetry rate.
LOG_PERIOD = 0.01


@dataclass
class ReplayDiagram:
    """The replay's diagram and what a run of it needs."""

    diagram: Diagram
    plant: object
    panda: object
    log: VectorLogSink
    end_time: float
    #: The controller's model: the IDC keeps a reference to it, so it lives as long as the diagram.
    model_plant: object


@dataclass
class ReplayResult:
    """A replay's timing (s: simulated, wall and process CPU around ``AdvanceTo``) and tracking."""

    sim_time_s: float
    wall_time_s: float
    cpu_time_s: float
    #: Log times (N,) s and the arm's positions there (N, 7) rad: replayed and recorded.
    t: np.ndarray
    q: np.ndarray
    q_recorded: np.ndarray

    @property
    def final_error_rad(self) -> float:
        """Largest joint difference (rad) between the replayed and the recorded q at the last sample."""
        return float(np.abs(self.q[-1] - self.q_recorded[-1]).max())

    @property
    def rms_error_rad(self) -> float:
        """RMS over samples and joints (rad) of replayed minus recorded q."""
        return float(np.sqrt(np.mean((self.q - self.q_recorded) ** 2)))


def _arm_trajectory(log: Telemetry) -> PiecewisePolynomial:
    """q(t) through the recorded samples, with the recorded v as its derivative there."""
    if log.arm_state is None or len(log.t) < 2:
        raise ValueError("log: a replay needs the run's arm_state telemetry (at least two samples)")
    q, v = log.arm_state[:, :7], log.arm_state[:, 7:]
    return PiecewisePolynomial.CubicHermite(log.t, q.T, v.T)


def _selection(rows: int, columns: int, pairs: Sequence[tuple[int, int]]) -> np.ndarray:
    """A 0/1 matrix whose row r picks column c for each (r, c) of ``pairs``."""
    S = np.zeros((rows, columns))
    for r, c in pairs:
        S[r, c] = 1.0
    return S


def build_replay_diagram(
    targets: Sequence[PickupTarget],
    log: Telemetry,
    *,
    time_step: float = 2e-3,
    drake_models_path=None,
    joint_friction=None,
    end_time: Optional[float] = None,
) -> ReplayDiagram:
    """The pick-up's plant with ``targets``' bottles, replaying ``log`` (a run's telemetry, with its
    ``arm_state`` and ``width_command``) up to ``end_time`` (s; default its last sample).

    ``time_step`` and ``joint_friction`` must be the run's (its ``PickupOptions``) for the same plant.
    """
    if log.width_command is None:
        raise ValueError("log: a replay needs the run's width_command telemetry (record it with this version)")
    builder = DiagramBuilder()
    plant, _, panda, _ = AddPandaPickupPlant(
        builder,
        time_step=time_step,
        bottle_placements=[t.placement for t in targets],
        drake_models_path=drake_models_path,
        joint_friction=joint_friction,
    )
    model, model_panda = MakePandaControllerPlant(drake_models_path)
    # The model's q and v: the arm's 7 joints then the two fingers (checked, not assumed).
    arm_q = [
        model.GetJointByName(n, model_panda.arm).position_start()
        for n in [
            model.get_joint(j).name()
            for j in model.GetJointIndices(model_panda.arm)
            if model.get_joint(j).num_positions() == 1
        ]
    ]
    if arm_q != list(range(7)) or model.num_positions() != 9:
        raise ValueError("the controller model's positions must be the 7 arm joints then the 2 fingers")
    # Fingers: no gain in the IDC (its finger output is dropped; the gripper law drives them).
    idc = builder.AddSystem(
        InverseDynamicsController(
            model,
            kp=np.r_[np.full(7, REPLAY_KP), 0.0, 0.0],
            ki=np.zeros(9),
            kd=np.r_[np.full(7, REPLAY_KD), 0.0, 0.0],
            has_reference_acceleration=True,
        )
    )

    # Estimated state: [q_arm, q_fingers, v_arm, v_fingers] from the plant's arm (q 7, v 7) and hand (4).
    measured = builder.AddSystem(Multiplexer([14, 4]))
    builder.Connect(plant.get_state_output_port(panda.arm), measured.get_input_port(0))
    builder.Connect(plant.get_state_output_port(panda.hand), measured.get_input_port(1))
    order = [*range(7), 14, 15, *range(7, 14), 16, 17]
    estimated = builder.AddSystem(MatrixGain(_selection(18, 18, list(enumerate(order)))))
    builder.Connect(measured.get_output_port(), estimated.get_input_port())
    builder.Connect(estimated.get_output_port(), idc.get_input_port_estimated_state())

    # Desired state and acceleration: the recorded arm trajectory (q, q̇, q̈: 21), the fingers as measured.
    trajectory = builder.AddSystem(TrajectorySource(_arm_trajectory(log), output_derivative_order=2))
    reference = builder.AddSystem(Multiplexer([21, 4]))
    builder.Connect(trajectory.get_output_port(), reference.get_input_port(0))
    builder.Connect(plant.get_state_output_port(panda.hand), reference.get_input_port(1))
    desired_order = [*range(7), 21, 22, *range(7, 14), 23, 24]
    desired = builder.AddSystem(MatrixGain(_selection(18, 25, list(enumerate(desired_order)))))
    builder.Connect(reference.get_output_port(), desired.get_input_port())
    builder.Connect(desired.get_output_port(), idc.get_input_port_desired_state())
    acceleration = builder.AddSystem(MatrixGain(_selection(9, 25, [(i, 14 + i) for i in range(7)])))
    builder.Connect(reference.get_output_port(), acceleration.get_input_port())
    builder.Connect(acceleration.get_output_port(), idc.get_input_port_desired_acceleration())

    # The model's actuators are the arm's 7 then the fingers' 2 (AddPanda): the arm takes the first 7.
    arm_torque = builder.AddSystem(MatrixGain(_selection(7, 9, [(i, i) for i in range(7)])))
    builder.Connect(idc.get_output_port_control(), arm_torque.get_input_port())
    builder.Connect(arm_torque.get_output_port(), plant.get_actuation_input_port(panda.arm))

    width = builder.AddSystem(
        TrajectorySource(PiecewisePolynomial.ZeroOrderHold(log.t, np.asarray(log.width_command, float)[None, :]))
    )
    gripper = builder.AddSystem(MakePandaGripperLaw())
    builder.Connect(width.get_output_port(), gripper.GetInputPort("width_command"))
    builder.Connect(plant.get_state_output_port(panda.hand), gripper.GetInputPort("hand_state"))
    builder.Connect(gripper.GetOutputPort("finger_force"), plant.get_actuation_input_port(panda.hand))
    arm_log = LogVectorOutput(plant.get_state_output_port(panda.arm), builder, publish_period=LOG_PERIOD)
    diagram = builder.Build()
    diagram.set_name("pickup_replay")
    end = float(log.t[-1]) if end_time is None else float(end_time)
    return ReplayDiagram(diagram, plant, panda, arm_log, end, model)


def run_replay(replay: ReplayDiagram, recorded: Telemetry) -> ReplayResult:
    """Simulates ``replay`` to its end time as the pick-up is simulated (one BLAS thread, chunks of
    :data:`CHUNK` s, wall and CPU time around ``AdvanceTo`` only) and compares its arm with ``recorded``."""
    simulator = Simulator(replay.diagram)
    context = simulator.get_mutable_context()
    wall = cpu = 0.0
    simulator.Initialize()
    with threadpool_limits(limits=1, user_api="blas"):
        t = context.get_time()
        while t < replay.end_time - 1e-9:
            stop = min(t + CHUNK, replay.end_time)
            start, start_cpu = time.perf_counter(), time.process_time()
            simulator.AdvanceTo(stop)
            wall += time.perf_counter() - start
            cpu += time.process_time() - start_cpu
            t = context.get_time()
    log = replay.log.FindLog(context)
    times = np.asarray(log.sample_times()).copy()
    q = np.asarray(log.data())[:7].T.copy()
    q_recorded = np.array([np.interp(times, recorded.t, recorded.arm_state[:, j]) for j in range(7)]).T
    return ReplayResult(float(context.get_time()), wall, cpu, times, q, q_recorded)
