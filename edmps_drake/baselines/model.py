"""Pose models of the quaternion-DMP baselines, behind the same API as :class:`edmps_drake.dmp.EDMP`.

Positions use the library's own point attractor
(:class:`edmps_drake.dmp.TransformationSystem`, as in EDMP), so a comparison
with EDMP differs only in the orientation part: a unit-quaternion DMP of
:mod:`edmps_drake.baselines.orientation` instead of EDMP's θ and axis systems.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .. import _memory, _validation
from .._validation import as_float_array, as_pose, as_unit_quaternions, check_real
from ..dmp.canonical import DEFAULT_ALPHA_S
from ..dmp.grid import batch_poses, check_demonstration, time_grid
from ..dmp.parameters import DMPParameters, check_alpha
from ..dmp.transformation import TransformationSystem
from ..trajectory import PoseLike, PoseTrajectory, PoseTrajectoryBatch
from .orientation import FORCING_SCALES, KoutrasOrientation, UdeOrientation, _OrientationSystem


class _QuaternionDMP:
    """Position point attractor + a unit-quaternion orientation DMP (scikit-learn conventions).

    Args:
        n_basis: RBFs per forcing term (25).
        alpha_p: α of the position system, β = α/4.
        alpha_q: α of the orientation system, β = α/4.
        alpha_s: decay rate of the canonical system.
        forcing_scale: ``"diagonal"`` (as published), ``"global"`` (Koutras &
            Doulgeri's frame-independent rotation and scale, RO-MAN 2020) or
            ``"identity"`` (see :mod:`edmps_drake.baselines.orientation`).
        ridge: ridge term of the least-squares weight fits.
        start_at_rest: start generalizations with zero velocity instead of
            the demonstrated start velocity.
    """

    _orientation_class: type[_OrientationSystem]

    def __init__(
        self,
        n_basis: int = 25,
        alpha_p: float = 25.0,
        alpha_q: float = 25.0,
        alpha_s: float = DEFAULT_ALPHA_S,
        forcing_scale: str = "diagonal",
        ridge: float = 1e-10,
        start_at_rest: bool = False,
    ):
        self.n_basis = n_basis
        self.alpha_p = alpha_p
        self.alpha_q = alpha_q
        self.alpha_s = alpha_s
        self.forcing_scale = forcing_scale
        self.ridge = ridge
        self.start_at_rest = start_at_rest

    def get_params(self) -> dict:
        return {
            name: getattr(self, name)
            for name in ("n_basis", "alpha_p", "alpha_q", "alpha_s", "forcing_scale", "ridge", "start_at_rest")
        }

    # -- learning -----------------------------------------------------------
    def fit(self, trajectory: PoseTrajectory) -> "_QuaternionDMP":
        """Learns from one demonstration; returns self.

        Raises ``ValueError`` for bad parameters, fewer than ``max(10, n_basis)``
        samples or a demonstration that does not move.
        """
        alpha_p, alpha_q = check_alpha("alpha_p", self.alpha_p), check_alpha("alpha_q", self.alpha_q)
        shared = DMPParameters(
            n_basis=self.n_basis,
            alpha=alpha_p,
            alpha_s=self.alpha_s,
            ridge=self.ridge,
            start_at_rest=self.start_at_rest,
        )
        orientation_params = shared.replace(alpha=alpha_q)
        _validation.check_choice("forcing_scale", self.forcing_scale, FORCING_SCALES)
        check_demonstration(trajectory, self.n_basis)
        t = trajectory.t - trajectory.t[0]
        position = TransformationSystem(shared)
        orientation = self._orientation_class(orientation_params, self.forcing_scale)
        position.fit(t, trajectory.position)
        orientation.fit(t, trajectory.quaternion)
        # Assigned only once both fits succeeded: a failed refit leaves the old model intact.
        self.position_, self.orientation_ = position, orientation
        self.tau_ = float(t[-1])
        self.dt_ = float(np.median(np.diff(t)))
        return self

    def _check_fitted(self) -> None:
        if not hasattr(self, "orientation_"):
            raise ValueError(f"this {type(self).__name__} is not fitted yet; call fit(trajectory) first")

    # -- generalization -----------------------------------------------------
    def _time_grid(self, duration, dt, settle_time) -> tuple[float, float, int]:
        """(τ, dt, n_steps) by EDMP's rule (:func:`edmps_drake.dmp.grid.time_grid`)."""
        return time_grid(self.tau_, self.dt_, duration, dt, settle_time)

    def _inputs(self, goal_positions, goal_quaternions, start_position, start_quaternion):
        self._check_fitted()
        return batch_poses(
            goal_positions,
            goal_quaternions,
            start_position,
            start_quaternion,
            self.position_.y0_,
            self.orientation_.start_,
        )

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
        """Generalizes to B goals at once, vectorized over B (one loop over the time steps).

        Arguments, shapes, units and the time grid as :meth:`edmps_drake.dmp.EDMP.generalize_batch`.
        The orientation converges to the goal asymptotically (it is near, not at, the goal at τ).
        """
        goal_p, goal_q, start_p, start_q = self._inputs(
            goal_positions, goal_quaternions, start_position, start_quaternion
        )
        tau, dt, n_steps = self._time_grid(duration, dt, settle_time)
        # Outputs (7 floats a sample) plus the rollouts' temporaries of the same size.
        _memory.guard_allocation(
            2 * 7 * 8 * len(goal_p) * n_steps,
            f"generalizing {len(goal_p)} goal(s) over {n_steps} samples (dt = {dt:g} s)",
            hint="use a larger dt, a shorter settle_time or duration, or fewer goals per call",
        )
        position = self.position_.rollout(start_p, goal_p, tau, dt, n_steps)[0]
        quaternion = self.orientation_.rollout(start_q, goal_q, tau, dt, n_steps)
        return PoseTrajectoryBatch(np.arange(n_steps) * dt, position, quaternion)

    def generalize(
        self,
        goal_pose: PoseLike | None = None,
        start_pose: PoseLike | None = None,
        duration: float | None = None,
        dt: float | None = None,
        settle_time: float = 0.0,
    ) -> PoseTrajectory:
        """Generalizes to one goal pose ``(position (3,), quaternion (4,))``; None means as demonstrated.

        See :meth:`generalize_batch` for the arguments; returns a :class:`PoseTrajectory`.
        """
        self._check_fitted()
        goal_p, goal_q = as_pose("goal_pose", goal_pose, (self.position_.goal_, self.orientation_.goal_))
        start_p, start_q = as_pose("start_pose", start_pose, (self.position_.y0_, self.orientation_.start_))
        return self.generalize_batch(goal_p[None], goal_q[None], start_p, start_q, duration, dt, settle_time)[0]

    def orientation_with_goal_switch(
        self,
        goal_quaternion: ArrayLike,
        new_goal_quaternion: ArrayLike,
        switch_time: float,
        start_quaternion: ArrayLike | None = None,
        duration: float | None = None,
        dt: float | None = None,
        settle_time: float = 0.0,
    ) -> tuple[np.ndarray, np.ndarray]:
        """(t ``(M,)`` s, quaternions ``(M, 4)``) of a rollout whose goal switches at ``switch_time`` s.

        The orientation state is kept across the switch (pose and angular
        velocity continuous); the grid is that of :meth:`generalize`.
        """
        self._check_fitted()
        tau, dt, n_steps = self._time_grid(duration, dt, settle_time)
        switch_time = check_real("switch_time", switch_time, 0.0, hint="seconds from the start of the movement")
        goal_q = as_unit_quaternions(
            "goal_quaternion", as_float_array("goal_quaternion", goal_quaternion, (4,), ndim=1)
        )
        new_q = as_unit_quaternions(
            "new_goal_quaternion", as_float_array("new_goal_quaternion", new_goal_quaternion, (4,), ndim=1)
        )
        start_q = (
            self.orientation_.start_
            if start_quaternion is None
            else as_unit_quaternions(
                "start_quaternion", as_float_array("start_quaternion", start_quaternion, (4,), ndim=1)
            )
        )
        k_switch = min(n_steps, int(np.ceil(switch_time / dt - 1e-9)))
        q = self.orientation_.rollout(start_q[None], goal_q[None], tau, dt, n_steps, (k_switch, new_q[None]))
        return np.arange(n_steps) * dt, q[0]


class UdeQuaternionDMP(_QuaternionDMP):
    """Unit-quaternion DMP of Ude, Nemec, Petrič and Morimoto (ICRA 2014); see :class:`_QuaternionDMP`."""

    _orientation_class = UdeOrientation


class KoutrasQuaternionDMP(_QuaternionDMP):
    """The corrected quaternion DMP of Koutras and Doulgeri (CoRL 2019 / 2020); see :class:`_QuaternionDMP`."""

    _orientation_class = KoutrasOrientation
