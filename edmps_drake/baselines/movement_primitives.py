"""movement_primitives' ``CartesianDMP`` behind the EDMP API, for the experiments' comparisons.

movement_primitives (DFKI, BSD-3) is the field's reference Python DMP
package; its ``CartesianDMP`` pairs a position DMP with Ude et al.'s
quaternion DMP. It is an optional dependency (the ``experiments`` and
``bench`` extras). Its rollout is a Python loop per goal, so
:meth:`MovementPrimitivesCartesianDMP.generalize_batch` loops over the goals
(about 50 ms a goal on 1000 samples): it keeps the EDMP API, not its speed.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .. import _validation
from .._validation import as_pose, check_real
from ..dmp.grid import batch_poses, check_demonstration, time_grid
from ..trajectory import PoseLike, PoseTrajectory, PoseTrajectoryBatch


def _cartesian_dmp_class():
    try:
        from movement_primitives.dmp import CartesianDMP
    except ImportError as error:  # optional dependency: say how to get it
        raise ImportError(
            "MovementPrimitivesCartesianDMP needs the movement_primitives package: pip install -e '.[experiments]'"
        ) from error
    return CartesianDMP


class MovementPrimitivesCartesianDMP:
    """``movement_primitives.dmp.CartesianDMP`` with ``fit``/``generalize``/``generalize_batch``.

    Args:
        n_basis: weights per dimension (``n_weights_per_dim``; 25 as the other models).
        alpha_y: its transformation-system gain α (β = α/4); 25 is the package default.
        smooth_scaling: the package's ``smooth_scaling`` option (off by default, as published).
    """

    def __init__(self, n_basis: int = 25, alpha_y: float = 25.0, smooth_scaling: bool = False):
        self.n_basis = n_basis
        self.alpha_y = alpha_y
        self.smooth_scaling = smooth_scaling

    def get_params(self) -> dict:
        return {"n_basis": self.n_basis, "alpha_y": self.alpha_y, "smooth_scaling": self.smooth_scaling}

    def fit(self, trajectory: PoseTrajectory) -> "MovementPrimitivesCartesianDMP":
        """Imitates one demonstration (its quaternions as given, sign-continuous); returns self."""
        _validation.check_integer("n_basis", self.n_basis, minimum=2)
        check_real("alpha_y", self.alpha_y, 0.0, strict_minimum=True)
        check_demonstration(trajectory, self.n_basis)
        t = trajectory.t - trajectory.t[0]
        self.tau_ = float(t[-1])
        self.dt_ = float(np.median(np.diff(t)))
        dmp = self._new_dmp(self.tau_, self.dt_)
        dmp.imitate(t, np.hstack([trajectory.position, trajectory.quaternion]))
        self.weights_ = (dmp.forcing_term_pos.weights_.copy(), dmp.forcing_term_rot.weights_.copy())
        self.start_pose_ = trajectory.start_pose
        self.goal_pose_ = trajectory.goal_pose
        return self

    def _new_dmp(self, tau: float, dt: float):
        cls = _cartesian_dmp_class()
        return cls(
            execution_time=tau,
            dt=dt,
            n_weights_per_dim=self.n_basis,
            smooth_scaling=self.smooth_scaling,
            alpha_y=float(self.alpha_y),
            beta_y=float(self.alpha_y) / 4.0,
        )

    def _check_fitted(self) -> None:
        if not hasattr(self, "weights_"):
            raise ValueError("this MovementPrimitivesCartesianDMP is not fitted yet; call fit(trajectory) first")

    def generalize_batch(
        self,
        goal_positions: ArrayLike,
        goal_quaternions: ArrayLike,
        start_position: ArrayLike | None = None,
        start_quaternion: ArrayLike | None = None,
        duration: float | None = None,
        dt: float | None = None,
        settle_time: float = 0.0,
    ) -> PoseTrajectoryBatch:
        """B rollouts, one after the other; arguments, shapes and grid as :meth:`edmps_drake.dmp.EDMP.generalize_batch`."""
        self._check_fitted()
        goal_p, goal_q, start_p, start_q = batch_poses(
            goal_positions, goal_quaternions, start_position, start_quaternion, self.start_pose_[0], self.start_pose_[1]
        )
        tau, dt, n_steps = time_grid(self.tau_, self.dt_, duration, dt, settle_time)
        dmp = self._new_dmp(tau, dt)
        # Weights are per phase, so they carry over to another duration and step unchanged.
        dmp.forcing_term_pos.weights_[:] = self.weights_[0]
        dmp.forcing_term_rot.weights_[:] = self.weights_[1]
        position = np.empty((len(goal_p), n_steps, 3))
        quaternion = np.empty((len(goal_p), n_steps, 4))
        for b in range(len(goal_p)):
            dmp.configure(start_y=np.hstack([start_p[b], start_q[b]]), goal_y=np.hstack([goal_p[b], goal_q[b]]))
            _, y = dmp.open_loop(run_t=(n_steps - 1) * dt + 0.5 * dt)
            y = _on_grid(y, n_steps)
            position[b], quaternion[b] = y[:, :3], y[:, 3:] / np.linalg.norm(y[:, 3:], axis=-1, keepdims=True)
        return PoseTrajectoryBatch(np.arange(n_steps) * dt, position, quaternion)

    def generalize(
        self,
        goal_pose: PoseLike | None = None,
        start_pose: PoseLike | None = None,
        duration: float | None = None,
        dt: float | None = None,
        settle_time: float = 0.0,
    ) -> PoseTrajectory:
        """One goal pose; see :meth:`generalize_batch`."""
        self._check_fitted()
        goal_p, goal_q = as_pose("goal_pose", goal_pose, self.goal_pose_)
        start_p, start_q = as_pose("start_pose", start_pose, self.start_pose_)
        return self.generalize_batch(goal_p[None], goal_q[None], start_p, start_q, duration, dt, settle_time)[0]


def _on_grid(y: np.ndarray, n_steps: int) -> np.ndarray:
    """The package's samples on our grid t_k = k·dt: it may return one sample more or less (float steps)."""
    if len(y) >= n_steps:
        return y[:n_steps]
    return np.vstack([y, np.repeat(y[-1:], n_steps - len(y), axis=0)])
