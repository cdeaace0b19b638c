"""Axis transformation system on S², tangent-plane variant (the default).

The axis path v(t) is written in Cartesian coordinates of the tangent plane
at the goal axis v_g:

    Log_{v_g}(v(t)) = x1(t) b1 + x2(t) b2,     x(τ) = 0,

and x ∈ R² is learned by a two-dimensional point-attractor DMP with goal 0
(:class:`TransformationSystem`, so the same scale-free formulation and the same
exact terminal constraints). For a new goal axis the tangent basis (b1, b2)
is carried to it by the minimal rotation that takes the demonstrated goal
axis to the new one, the new start is written in that basis, and

    v(t) = Exp_{v̂_g}(x1(t) b1' + x2(t) b2'),

which is the new goal exactly when x = 0, i.e. at τ by construction.

Why not polar coordinates (ρ, φ) of the same plane: φ is undefined where the
path passes the goal axis (ρ = 0), jumps by π there, and no smooth forcing
can follow the jump. Cartesian coordinates of the tangent plane are smooth
everywhere except at the antipode of the goal axis, which the demonstration
must keep clear of (refused, by name, when it does not).
"""

from __future__ import annotations

import numpy as np

from ..math import sphere
from ._state import fitted_arrays, nested, restore_arrays
from .parameters import AXIS_DEFAULTS, DMPParameters
from .transformation import TransformationSystem

#: Closest a demonstrated or requested axis may come to the antipode of its goal axis (rad).
_ANTIPODE_MARGIN = 1e-6


class TangentAxisSystem:
    """Learns a path of unit axes ``(M, 3)`` and generalizes it to new start/goal axes.

    Args:
        params: the hyper-parameters of the tangent-plane DMP (``alpha`` is α_v); its formulation is
            always scale free, the others are read as :class:`TransformationSystem` reads them.
    """

    kind = "tangent"

    def __init__(self, params: DMPParameters | None = None):
        # The goal of x is 0 and x(0) is usually not small: the scaled form would
        # stretch the shape by |x̂0| / |x0| per coordinate, the very failure it has.
        self.params = (AXIS_DEFAULTS if params is None else params).replace(formulation="scale_free")

    def _plane_system(self) -> TransformationSystem:
        return TransformationSystem(self.params)

    def fit(self, t: np.ndarray, axis: np.ndarray, progress: np.ndarray | None = None) -> "TangentAxisSystem":
        """Learns from unit axes ``(M, 3)`` on S² sampled at ``t (M,)`` s.

        ``progress`` ``(M,)``: the profile of the goal shift (as :meth:`TransformationSystem.fit`).
        """
        t = np.asarray(t, dtype=float) - t[0]
        goal = axis[-1]
        if np.min(axis @ goal) < np.cos(np.pi - _ANTIPODE_MARGIN):
            raise ValueError(
                "axis: a demonstrated axis is antipodal to the goal axis, where the tangent plane "
                "at the goal cannot describe it; express the rotations relative to another "
                "reference (EDMP(reference_quaternion=...))"
            )
        tangent = sphere.log_map(goal, axis)
        self.goal_, self.start_, self.tau_ = goal.copy(), axis[0].copy(), float(t[-1])
        self.b1_ = self._first_direction(goal, tangent)
        self.b2_ = np.cross(goal, self.b1_)
        self.plane_ = self._plane_system().fit(t, self.coordinates(tangent, self.b1_, self.b2_), progress)
        return self

    @staticmethod
    def _first_direction(goal: np.ndarray, tangent: np.ndarray) -> np.ndarray:
        """b1 toward the start (any unit tangent at the goal if the axis never leaves it)."""
        norm = np.linalg.norm(tangent, axis=-1)
        moved = np.flatnonzero(norm > 1e-9)
        if len(moved):
            return tangent[moved[0]] / norm[moved[0]]
        return sphere.perpendicular(goal)

    @staticmethod
    def coordinates(tangent: np.ndarray, b1: np.ndarray, b2: np.ndarray) -> np.ndarray:
        """(x1, x2) ``(..., 2)`` of tangent vectors ``(..., 3)`` in the basis b1, b2 (``(..., 3)`` each)."""
        return np.stack([np.sum(tangent * b1, -1), np.sum(tangent * b2, -1)], axis=-1)

    _STATE = ("goal_", "start_", "tau_", "b1_", "b2_")

    def state(self) -> dict[str, np.ndarray]:
        """The fitted arrays, by name (for saving)."""
        state = fitted_arrays(self, self._STATE)
        state.update({f"plane.{k}": v for k, v in self.plane_.state().items()})
        return state

    def set_state(self, state: dict[str, np.ndarray]) -> "TangentAxisSystem":
        """Restores what :meth:`state` returned; returns self."""
        restore_arrays(self, self._STATE, state)
        self.plane_ = self._plane_system().set_state(nested(state, "plane"))
        return self

    def frame(self, start: np.ndarray, goal: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per-goal constants for unit starts and goals ``(B, 3)``: start coordinates ``(B, 2)``, b1', b2' ``(B, 3)``."""
        if np.any(sphere.geodesic_distance(self.goal_, goal) > np.pi - _ANTIPODE_MARGIN):
            raise ValueError(
                "goal axis is antipodal to the demonstrated goal axis, so the tangent basis "
                "cannot be carried to it uniquely; choose the goal quaternion's branch with "
                "the axis on the demonstrated side (negate θ and v)"
            )
        if np.any(sphere.geodesic_distance(goal, start) > np.pi - _ANTIPODE_MARGIN):
            raise ValueError(
                "start axis is antipodal to the goal axis: the geodesic between them is not "
                "unique; change the start or goal orientation"
            )
        rotation = sphere.minimal_rotation(self.goal_, goal)
        b1, b2 = rotation @ self.b1_, rotation @ self.b2_
        return self.coordinates(sphere.log_map(goal, start), b1, b2), b1, b2

    @staticmethod
    def exp_coefficients(x: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """c ``(..., 3)`` with Exp_goal(x1 b1 + x2 b2) = c0 goal + c1 b1 + c2 b2, for ``x (..., 2)``.

        (goal, b1, b2) is orthonormal, so Exp is cos|x| goal + sin|x|/|x| (x1 b1 + x2 b2):
        the axis is one product with the frame, on the sphere without renormalizing.
        ``out`` (any ``(..., 3)`` view) receives the result without a copy.
        """
        x1, x2 = x[..., 0], x[..., 1]
        out = np.empty(x.shape[:-1] + (3,)) if out is None else out
        norm = np.sqrt(x1 * x1 + x2 * x2)
        np.cos(norm, out=out[..., 0])
        sinc = np.sin(norm)
        np.divide(sinc, norm, out=sinc, where=norm > 1e-8)
        sinc[norm <= 1e-8] = 1.0
        np.multiply(sinc, x1, out=out[..., 1])
        np.multiply(sinc, x2, out=out[..., 2])
        return out

    def rollout_in_frame(
        self, start: np.ndarray, goal: np.ndarray, tau: float, dt: float, n_steps: int, out: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """(c ``(B, n_steps, 3)``, frame ``(B, 3, 3)``) with the axes = c @ frame (rows goal, b1', b2').

        The factored form of :meth:`rollout`: a caller that maps the axes on
        (the EDMP composes quaternions) folds its map into the frame once per
        goal; ``out`` receives c.
        """
        x0, b1, b2 = self.frame(start, goal)
        x, _ = self.plane_.rollout(x0, np.zeros_like(x0), tau, dt, n_steps)
        return self.exp_coefficients(x, out), np.stack([goal, b1, b2], axis=-2)

    def rollout(self, start: np.ndarray, goal: np.ndarray, tau: float, dt: float, n_steps: int) -> np.ndarray:
        """Axes ``(B, n_steps, 3)`` from unit start axes ``(B, 3)`` to unit goal axes ``(B, 3)``."""
        coefficients, frame = self.rollout_in_frame(start, goal, tau, dt, n_steps)
        return coefficients @ frame
