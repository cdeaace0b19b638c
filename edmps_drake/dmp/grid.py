"""The demonstration check, the time grid and the goal and start poses, shared by every model with EDMP's API."""

from __future__ import annotations

import numpy as np

from .. import _validation
from .._validation import as_float_array, as_unit_quaternions, check_positive
from ..math import quaternion as quat
from ..trajectory import PoseTrajectory


def check_demonstration(trajectory, n_basis: int) -> None:
    """``ValueError`` unless ``trajectory`` is a :class:`PoseTrajectory` of at least ``max(10, n_basis)``
    samples that moves (some pose differs from the first)."""
    if not isinstance(trajectory, PoseTrajectory):
        raise ValueError(f"trajectory must be a PoseTrajectory; got {type(trajectory).__name__}")
    needed = max(10, int(n_basis))
    if trajectory.n_samples < needed:
        raise ValueError(
            f"trajectory has {trajectory.n_samples} samples; at least {needed} are needed "
            f"to fit {n_basis} basis functions (resample it or lower n_basis)"
        )
    if (
        np.ptp(trajectory.position, axis=0).max() < 1e-9
        and quat.angular_distance(trajectory.quaternion[0], trajectory.quaternion).max() < 1e-9
    ):
        raise ValueError(
            "trajectory does not move: every pose equals the first; a movement "
            "primitive needs a demonstration of a movement"
        )


def time_grid(demo_tau: float, demo_dt: float, duration, dt, settle_time) -> tuple[float, float, int]:
    """(τ, dt, n_steps) of a rollout: samples t_k = k·dt up to the first at or after τ, plus ``settle_time``.

    ``duration`` None is the demonstrated ``demo_tau``; ``dt`` None is as dense
    as the demonstration (median period ``demo_dt``) on a grid that ends exactly
    at τ. ``ValueError`` naming the argument for bad values.
    """
    _validation.check_time_grid(duration, dt, settle_time)
    tau = demo_tau if duration is None else check_positive("duration", duration)
    if dt is None:
        dt = tau / max(1, round(tau / demo_dt))
    dt = check_positive("dt", dt)
    if dt > tau:
        raise ValueError(f"dt ({dt} s) must not exceed the duration ({tau} s)")
    return tau, dt, tau_index(tau, dt) + 1 + int(round(float(settle_time) / dt))


def tau_index(tau: float, dt: float) -> int:
    """Index of the first sample k·dt at or after τ: a grid that stopped short of τ would end before
    the forcing has died out; the tolerance keeps τ = k·dt exact."""
    return int(np.ceil(tau / dt - 1e-9))


def broadcast_start(value, default: np.ndarray, name: str, shape: tuple, batch: int) -> np.ndarray:
    """``value`` (``shape`` or ``(batch,) + shape``, or None for ``default``) as a ``(batch,) + shape`` array."""
    if value is None:
        return np.broadcast_to(default, (batch,) + shape).copy()
    value = as_float_array(name, value, shape)
    if value.ndim == 1:
        return np.broadcast_to(value, (batch,) + shape).copy()
    if value.shape != (batch,) + shape:
        raise ValueError(f"{name} must have shape {shape} or {(batch,) + shape}; got {value.shape}")
    return value


def batch_poses(
    goal_positions, goal_quaternions, start_position, start_quaternion, default_start_position, default_start_quaternion
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Checked goals ``(B, 3)``, ``(B, 4)`` and starts broadcast to ``(B, 3)``, ``(B, 4)`` (None: the defaults).

    ``ValueError`` naming the argument for wrong shapes, non-unit quaternions or no goal at all.
    """
    goal_p = as_float_array("goal_positions", goal_positions, (3,), ndim=2)
    goal_q = as_unit_quaternions("goal_quaternions", goal_quaternions)
    if goal_q.ndim != 2 or len(goal_q) != len(goal_p):
        raise ValueError(
            f"goal_quaternions must have shape ({len(goal_p)}, 4) to match goal_positions; got {goal_q.shape}"
        )
    batch = len(goal_p)
    if batch == 0:
        raise ValueError("goal_positions holds no goal: pass an array of shape (B, 3) with B >= 1")
    start_p = broadcast_start(start_position, default_start_position, "start_position", (3,), batch)
    start_q = as_unit_quaternions(
        "start_quaternion", broadcast_start(start_quaternion, default_start_quaternion, "start_quaternion", (4,), batch)
    )
    return goal_p, goal_q, start_p, start_q
