"""Axis transformation system on S², the paper's variant (Eq. 9–14), stepped with the exp map.

State: the axis v ∈ S² and a scalar geodesic speed λ. Each step

    r  = d(v̂_g, v)                                   geodesic distance to the goal (atan2 form)
    τ λ̇ = α (β r - λ) + f(s)                         the speed is driven by the distance (Eq. 9)
    u  = R γ̂_i                                       demonstrated step direction, rotated (Eq. 10–13)
    v ← Exp_v(λ dt / τ · u)                           next axis by the exp map (Eq. 14)

γ̂_i is the unit log map Log_{v_i}(v_{i+1}) of the demonstration at the same
phase, and R is the rotation (Rodrigues) that takes the demonstration's local
frame (v_i, o, v_i × o) to the current one (v, ô, v × ô), where o and ô are
the unit directions toward the demonstrated and the new goal. Applying R to a
tangent vector keeps its toward-goal and sideways components, which is how it
is computed here.

Where the equations are ill-posed this implementation decides:
- o ≈ 0 or ô ≈ 0 (the demonstration or the state is at its goal, so "toward
  the goal" has no direction): u = ô, or no step when the state is at the goal;
- o parallel to ô needs nothing special in the frame form (R is the identity
  on the tangent components);
- a rotated direction that does not lead to the goal (u·ô < 0) is kept
  while the forcing is active, as the paper does, but from t = τ on u = ô, so
  the axis converges along the geodesic and cannot orbit the goal;
- a step longer than the remaining distance is shortened to it (no overshoot).
The forcing is scaled by r̂0 / r0 when the demonstration's start distance r0 is
above ``scale_free_threshold``, and unscaled otherwise. The speed λ always
starts at 0: this variant starts at rest whatever ``start_at_rest`` says.
"""

from __future__ import annotations

import numpy as np

from ..math import sphere
from ..math.holding import hold_last_defined
from ._state import fitted_arrays, restore_arrays
from .basis import basis_centres, basis_widths, fit_forcing_weights, normalized_features
from .canonical import gate, phase
from .parameters import AXIS_DEFAULTS, DMPParameters

_AT_GOAL = 1e-9


class PaperAxisSystem:
    """Paper-faithful axis system; same interface as :class:`PolarAxisSystem`.

    Args:
        params: reads ``n_basis``, ``alpha`` (α_v; β = ``beta`` or α/4), ``alpha_s``,
            ``weight_method``, ``ridge`` and ``scale_free_threshold`` (module doc); the speed
            starts at 0 whatever ``start_at_rest`` says.
    """

    kind = "paper"

    def __init__(self, params: DMPParameters | None = None):
        self.params = AXIS_DEFAULTS if params is None else params

    def fit(self, t: np.ndarray, axis: np.ndarray) -> "PaperAxisSystem":
        """Learns from unit axes ``(M, 3)`` on S² sampled at increasing times ``t (M,)`` s."""
        t = np.asarray(t, dtype=float) - t[0]
        self.tau_, self.goal_, self.start_ = float(t[-1]), axis[-1].copy(), axis[0].copy()
        steps = sphere.log_map(axis[:-1], axis[1:])  # γ_i, (M-1, 3)
        length = np.linalg.norm(steps, axis=-1)
        self.times_ = t.copy()
        self.axes_ = axis.copy()
        self.directions_ = unit_step_directions(steps, length)
        # Demonstrated geodesic speed λ = τ |γ_i| / Δt at the sample times.
        speed = np.concatenate([[0.0], length / np.diff(t)])
        speed = 0.5 * (speed + np.append(speed[1:], 0.0))
        lam = self.tau_ * speed
        r = sphere.geodesic_distance(self.goal_, axis)
        target = self.tau_ * np.gradient(lam, t, edge_order=2) - self.params.alpha * (self.params.beta_ * r - lam)
        self.r0_ = float(r[0])
        target /= self._amplitude(self.r0_)
        self.centres_ = basis_centres(int(self.params.n_basis), self.params.alpha_s)
        self.widths_ = basis_widths(self.centres_)
        s = phase(t, self.tau_, self.params.alpha_s)
        self.weights_ = fit_forcing_weights(
            self.params.weight_method,
            s,
            self.centres_,
            self.widths_,
            gate(s, self.params.alpha_s),
            target[:, None],
            self.params.ridge,
        )[:, 0]
        return self

    def _amplitude(self, r0):
        return np.where(self.r0_ > self.params.scale_free_threshold, r0, 1.0)

    _STATE = ("tau_", "goal_", "start_", "times_", "axes_", "directions_", "r0_", "centres_", "widths_", "weights_")

    def state(self) -> dict[str, np.ndarray]:
        """The fitted attributes by name (what ``EDMP.save`` stores)."""
        return fitted_arrays(self, self._STATE)

    def set_state(self, state: dict[str, np.ndarray]) -> "PaperAxisSystem":
        """Restores :meth:`state`'s attributes; returns self."""
        restore_arrays(self, self._STATE, state)
        return self

    def forcing(self, t: np.ndarray, tau: float, r0: np.ndarray) -> np.ndarray:
        """f(t) for times ``t (...)`` and start distances ``r0`` broadcasting with t (rad)."""
        s = phase(t, tau, self.params.alpha_s)
        f = gate(s, self.params.alpha_s) * (normalized_features(s, self.centres_, self.widths_) @ self.weights_)
        return self._amplitude(r0) * f

    def direction(self, v: np.ndarray, goal: np.ndarray, t: float, tau: float) -> np.ndarray:
        """Unit step directions u ``(B, 3)`` at axes ``v (B, 3)`` toward goals ``(B, 3)`` at time t."""
        to_goal = sphere.log_map(v, goal)
        r = np.linalg.norm(to_goal, axis=-1, keepdims=True)
        o_hat = np.where(r > _AT_GOAL, to_goal / np.where(r > _AT_GOAL, r, 1.0), 0.0)
        if t >= tau:
            return o_hat
        # The demonstration's step at the same fraction of the movement (its samples may be uneven).
        i = int(
            np.clip(np.searchsorted(self.times_, t / tau * self.tau_, side="right") - 1, 0, len(self.directions_) - 1)
        )
        v_demo = self.axes_[i]
        o = sphere.log_map(v_demo, self.goal_)
        o_norm = np.linalg.norm(o)
        if o_norm < _AT_GOAL:
            return o_hat
        o /= o_norm
        gamma = self.directions_[i]
        along, across = gamma @ o, gamma @ np.cross(v_demo, o)
        return along * o_hat + across * np.cross(v, o_hat)

    def rollout(self, start: np.ndarray, goal: np.ndarray, tau: float, dt: float, n_steps: int) -> np.ndarray:
        """Axes ``(B, n_steps, 3)``; a loop over time steps, vectorized over B."""
        v = start.copy()
        lam = np.zeros(len(start))
        r0 = sphere.geodesic_distance(goal, start)
        # The forcing depends on time only: evaluate it for all steps at once.
        forcing = self.forcing((np.arange(n_steps) + 0.5) * dt, tau, r0[:, None])
        out = np.empty((len(start), n_steps, 3))
        for k in range(n_steps):
            out[:, k] = v
            v, lam = self.step(v, lam, goal, forcing[:, k], k * dt, tau, dt)
        return out

    def step(
        self, v: np.ndarray, lam: np.ndarray, goal: np.ndarray, forcing: np.ndarray, t: float, tau: float, dt: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """One step from time t (s) with the forcing f(t + dt/2) ``(B,)``: the next (v ``(B, 3)``, λ ``(B,)``).

        ``v`` and ``goal`` are unit axes ``(B, 3)``, ``lam`` the speeds ``(B,)`` (rad, scaled by τ).
        """
        r = sphere.geodesic_distance(goal, v)
        u = self.direction(v, goal, t, tau)
        length = np.minimum(lam * dt / tau, r)
        v_next = sphere.exp_map(v, length[:, None] * u)
        lam_next = lam + dt / tau * (self.params.alpha * (self.params.beta_ * r - lam) + forcing)
        return v_next, lam_next


def unit_step_directions(steps: np.ndarray, length: np.ndarray) -> np.ndarray:
    """Unit step directions; where the demonstration stands still, the last defined one."""
    defined = length > 1e-12
    unit = np.zeros_like(steps)
    unit[defined] = steps[defined] / length[defined, None]
    if not np.any(defined):
        return unit
    return unit[hold_last_defined(defined)]
