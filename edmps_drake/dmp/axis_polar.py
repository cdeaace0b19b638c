"""Axis transformation system on S², polar variant (the default).

The axis path v(t) is written in polar coordinates of the tangent plane at
the goal axis v_g: Log_{v_g}(v) = ρ (cos φ b1 + sin φ b2). The geodesic
distance ρ(t) is learned by a 1-D DMP with goal 0 (the paper's scalar
geodesic system), the direction φ as a function of phase. For a new goal the
tangent basis is transported to it and φ is offset so that the new start is
matched exactly; then

    v(t) = Exp_{v̂_g}(ρ(t) (cos(φ + Δφ) b1' + sin(φ + Δφ) b2')),

which reaches v̂_g when ρ reaches 0, by construction, and reproduces the
demonstration when start and goal are unchanged.
"""

from __future__ import annotations

import numpy as np

from ..math import sphere
from ._state import fitted_arrays, nested, restore_arrays
from ..math.holding import hold_last_defined
from .basis import basis_centres, basis_widths, normalized_features
from .canonical import phase
from .parameters import AXIS_DEFAULTS, DMPParameters
from .transformation import TransformationSystem

#: Distances (rad) below which a polar direction is undefined.
_RHO_DEFINED = 1e-9


class PolarAxisSystem:
    """Learns a path of unit axes ``(M, 3)`` and generalizes it to new start/goal axes.

    Args:
        params: the hyper-parameters of the distance DMP (``alpha`` is α_v) and of the direction's
            regression (``n_basis``, ``alpha_s``, ``ridge``). The distance ρ keeps the default
            ``formulation``, ``end_velocity`` and ``shift_profile``: it is learned toward the goal
            ρ = 0 from wherever it starts, and an estimator's choices for positions do not apply.
    """

    kind = "polar"

    def __init__(self, params: DMPParameters | None = None):
        params = AXIS_DEFAULTS if params is None else params
        self.params = params.with_defaults("formulation", "end_velocity", "shift_profile")

    def _radial_system(self) -> TransformationSystem:
        return TransformationSystem(self.params)

    def fit(self, t: np.ndarray, axis: np.ndarray) -> "PolarAxisSystem":
        """Learns from axes ``(M, 3)`` on S² sampled at ``t (M,)`` s."""
        t = np.asarray(t, dtype=float) - t[0]
        goal = axis[-1]
        if np.any(sphere.geodesic_distance(goal, axis) > np.pi - 1e-6):
            raise ValueError(
                "axis: a demonstrated axis is antipodal to the goal axis, where its polar "
                "direction is undefined; express the rotations relative to another reference"
            )
        tangent = sphere.log_map(goal, axis)
        rho = np.linalg.norm(tangent, axis=-1)
        self.goal_, self.start_, self.tau_ = goal.copy(), axis[0].copy(), float(t[-1])
        self.b1_, self.b2_ = self._basis(goal, tangent, rho)
        phi = self._polar_angle(tangent, rho)
        self.radial_ = self._radial_system()
        self.radial_.fit(t, rho[:, None])
        self._fit_direction(t, phi, rho)
        return self

    @staticmethod
    def _basis(goal: np.ndarray, tangent: np.ndarray, rho: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """b1 along the first defined direction from the goal (the start's, normally)."""
        defined = np.flatnonzero(rho > _RHO_DEFINED)
        if len(defined):
            b1 = tangent[defined[0]] / rho[defined[0]]
        else:  # the axis never moves: any tangent basis will do
            b1 = sphere.perpendicular(goal)
        return b1, np.cross(goal, b1)

    def _polar_angle(self, tangent: np.ndarray, rho: np.ndarray) -> np.ndarray:
        phi = np.arctan2(tangent @ self.b2_, tangent @ self.b1_)
        # At ρ ≈ 0 the angle is noise: hold the last defined value.
        defined = rho > _RHO_DEFINED
        if not np.any(defined):  # the axis never leaves the goal: φ plays no part
            return np.zeros_like(phi)
        return np.unwrap(phi[hold_last_defined(defined)])

    def _fit_direction(self, t: np.ndarray, phi: np.ndarray, rho: np.ndarray) -> None:
        """Weighted ridge regression of φ(s): weights ρ², the squared angular error φ causes."""
        self.centres_ = basis_centres(int(self.params.n_basis), self.params.alpha_s)
        self.widths_ = basis_widths(self.centres_)
        features = normalized_features(phase(t, self.tau_, self.params.alpha_s), self.centres_, self.widths_)
        weight = rho**2
        if weight.max() <= _RHO_DEFINED**2:
            self.direction_weights_ = np.zeros(len(self.centres_))
            return
        weight = weight / weight.max() + 1e-8
        A = features * weight[:, None]
        gram = features.T @ A
        reg = self.params.ridge * np.trace(gram) / len(self.centres_) + 1e-12
        self.direction_weights_ = np.linalg.solve(gram + reg * np.eye(len(self.centres_)), A.T @ phi)

    _STATE = ("goal_", "start_", "tau_", "b1_", "b2_", "centres_", "widths_", "direction_weights_")

    def state(self) -> dict[str, np.ndarray]:
        """The fitted arrays, by name (for saving)."""
        state = fitted_arrays(self, self._STATE)
        state.update({f"radial.{k}": v for k, v in self.radial_.state().items()})
        return state

    def set_state(self, state: dict[str, np.ndarray]) -> "PolarAxisSystem":
        """Restores what :meth:`state` returned; returns self."""
        restore_arrays(self, self._STATE, state)
        self.radial_ = self._radial_system().set_state(nested(state, "radial"))
        return self

    def direction(self, t: np.ndarray, tau: float) -> np.ndarray:
        """Learned polar angle φ ``(...)`` (rad) at times ``t`` for duration ``tau``."""
        s = phase(t, tau, self.params.alpha_s)
        return normalized_features(s, self.centres_, self.widths_) @ self.direction_weights_

    def frame(self, start: np.ndarray, goal: np.ndarray, tau: float):
        """Per-goal constants: start distance ``(B,)``, transported basis ``(B, 3)`` ×2, offset Δφ ``(B,)``."""
        rotation = sphere.minimal_rotation(self.goal_, goal)
        if np.any(sphere.geodesic_distance(self.goal_, goal) > np.pi - 1e-6):
            raise ValueError(
                "goal axis is antipodal to the demonstrated goal axis, so the tangent basis "
                "cannot be transported uniquely; choose the goal quaternion's branch with "
                "the axis on the demonstrated side (negate θ and v)"
            )
        b1 = rotation @ self.b1_
        b2 = rotation @ self.b2_
        if np.any(sphere.geodesic_distance(goal, start) > np.pi - 1e-6):
            raise ValueError(
                "start axis is antipodal to the goal axis: the geodesic between them is not "
                "unique; change the start or goal orientation"
            )
        tangent = sphere.log_map(goal, start)
        rho0 = np.linalg.norm(tangent, axis=-1)
        phi0 = np.arctan2(np.sum(tangent * b2, -1), np.sum(tangent * b1, -1))
        phi_fit0 = self.direction(np.zeros(1), tau)[0]
        # Wrap the offset so the new start direction is reached by the shortest turn.
        offset = np.where(rho0 > _RHO_DEFINED, np.angle(np.exp(1j * (phi0 - phi_fit0))), 0.0)
        return rho0, b1, b2, offset

    def rollout(self, start: np.ndarray, goal: np.ndarray, tau: float, dt: float, n_steps: int) -> np.ndarray:
        """Axes ``(B, n_steps, 3)`` from start axes ``(B, 3)`` to goal axes ``(B, 3)``."""
        rho0, b1, b2, offset = self.frame(start, goal, tau)
        rho, _ = self.radial_.rollout(rho0[:, None], np.zeros((len(rho0), 1)), tau, dt, n_steps)
        rho = rho[..., 0]
        phi = self.direction(np.arange(n_steps) * dt, tau)
        # Exp_g(ρ u) = cos ρ g + sin ρ u with the unit u = cos φ' b1 + sin φ' b2 and
        # φ' = φ + Δφ; expanding the sum keeps the trigonometry of φ per step, not per goal.
        sin_rho = np.sin(rho)
        cos_phi, sin_phi = np.cos(phi), np.sin(phi)
        cos_off, sin_off = np.cos(offset)[:, None], np.sin(offset)[:, None]
        coefficients = np.stack(
            [
                np.cos(rho),
                sin_rho * (cos_phi * cos_off - sin_phi * sin_off),
                sin_rho * (sin_phi * cos_off + cos_phi * sin_off),
            ],
            axis=-1,
        )
        frames = np.stack([goal, b1, b2], axis=1)  # (B, 3, 3)
        return coefficients @ frames
