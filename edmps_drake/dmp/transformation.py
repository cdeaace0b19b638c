"""Point-attractor transformation system (paper Eq. 8) for positions, the angle θ and tangent coordinates.

    τ² ÿ = α (β (g - y) - τ ẏ) + u(t),

with the learned forcing scaled per dimension in one of two formulations:

- ``"scale_free"`` (the default, after Hoffmann et al. 2009 / Pastor et al. 2009):
  u = α β γ(s) Σψ_i w_i / Σψ_i - α β (g - y0) q(t); the demonstrated shape is
  kept in absolute units and the (g - y0) term moves the system to the goal.
  Where Hoffmann shifts the goal by (g - y0)·s, which the spring-damper
  follows with a lag and so misses the goal at τ by about 2 % of the change,
  here q(t) = 1 - h(t)/(αβ) with h = τ² r̈ + α τ ṙ + α β r for the
  minimum-jerk r(t) = m(t/τ): the exact input under which the spring-damper
  itself follows r. A new start or goal then moves the trajectory by
  (Δg - Δy0)·r(t) on top of the demonstrated shape: the path grows by at most
  the change of goal, never by a factor, and it is the same in every frame.
  With ``shift_profile="demonstrated"`` (the default) the profile is the
  demonstration's own progress ρ(t) (:mod:`edmps_drake.dmp.progress`) instead
  of r: q gets a learned correction γ(s) Σψ_i c_i / Σψ_i, fitted so that the
  spring-damper follows ρ, and a new start's offset is used up where the
  demonstration comes close to its goal rather than on a generic schedule
  (``"minimum_jerk"`` keeps r).
- ``"scaled"`` (classic, Ijspeert 2013): u = (g - y0) · γ(s) Σψ_i w_i / Σψ_i,
  so a new goal stretches the shape per coordinate. It is kept for
  comparison: when a demonstration barely moves in a coordinate, a new goal
  multiplies the shape by a large factor or mirrors it. ``"auto"`` uses it
  for the coordinates whose demonstrated |g - y0| exceeds
  ``scale_free_threshold``.

**At the goal at τ, on every grid.** The forcing is gated to zero from τ on
(γ of :mod:`canonical`), but the state at τ is whatever the fitted weights
leave: a regression of the forcing does not see the terminal state. A rollout
is linear in the weights, so for every time grid (τ, dt) the weights are
projected onto the two constraints z(τ) = 0 and ż(τ) = v_end (z = y - g) — the
smallest change of the weights that satisfies them, measured by how much it
moves the path — and the goal-shift input gets the same two-constraint
correction.
Every rollout therefore reaches its goal at the first sample at or after τ,
whatever the goal, the duration or the sampling of the demonstration. v_end
is 0 (arrive at rest and stay: no forcing after τ) unless the demonstration
ends while still moving: then (``end_velocity="auto"`` or
``"demonstrated"``) the rollout crosses the goal at τ at the demonstrated
final velocity, and the spring-damper brings it back after τ, overshooting by
:attr:`TransformationSystem.overshoot_after_tau_`. Stopping it at τ instead
(``end_velocity="rest"``) bends the last few percent of the path: stopping
from speed v within the last δt moves it by about v·δt/2.
"""

from __future__ import annotations

from collections import OrderedDict
from functools import lru_cache
from typing import NamedTuple

import numpy as np

from .._validation import as_float_array, as_sample_times
from ..reference import minimum_jerk_with_derivatives
from ._state import fitted_arrays, restore_arrays
from .basis import basis_centres, basis_widths, fit_forcing_weights, normalized_features
from .canonical import gate, phase
from .grid import tau_index
from .parameters import DMPParameters
from .progress import progress
from .spring_damper import SpringDamper

#: Rollout steps of the path fit for uniformly sampled demonstrations (at least 10 per basis).
_FIT_STEPS = 250
#: Final speed, as a fraction of the peak speed, above which ``end_velocity="auto"`` keeps it,
#: both measured over windows of this fraction of the movement.
_MOVING_END = 0.05
_END_WINDOW = 0.05
_SHIFT_RIDGE = 1e-6


class GridResponse(NamedTuple):
    """What a rollout on one time grid needs, computed once per (τ, dt, n_steps).

    ``z_basis``/``zd_basis`` ``(n_steps, N + 1)``: forced responses (z, ż) of the
    N gated features and of the goal-shift input; ``free`` ``(n_steps, 2, 2)``:
    Φ_k of the free motion; ``weights`` ``(N, D)``: the fitted weights projected
    onto the terminal constraints of this grid; ``shift_weights`` ``(N, 1)`` (or
    ``(N, D)``, one profile per dimension): the
    feature combination added to the goal shift's minimum-jerk input: the
    learned correction toward the demonstrated progress, if any, made to end
    at rest on this grid; ``n_tau``: index of the first sample at or after τ.
    """

    z_basis: np.ndarray
    zd_basis: np.ndarray
    free: np.ndarray
    weights: np.ndarray
    shift_weights: np.ndarray
    n_tau: int


class DiscreteStep(NamedTuple):
    """One step of a :class:`TransformationSystem`'s rollout, for a caller that keeps the state.

    The same recurrence as :meth:`TransformationSystem.rollout`: the input is
    held over the step, the spring-damper advances exactly (``Ad``, ``Bd``).
    ``features`` below are the gated, normalized RBFs γ(s) φ(s) ``(N,)`` at
    the phase where the input is held; ``t`` the movement time there.
    """

    Ad: np.ndarray
    Bd: np.ndarray
    weights: np.ndarray
    shift_weights: np.ndarray
    alpha: float
    k: float
    tau: float
    dt: float
    scale_free: np.ndarray
    unit_velocity: np.ndarray

    def input(self, features: np.ndarray, t: float, y0: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """u ``(D,)`` for start and goal ``(D,)``."""
        delta = goal - y0
        free = self.scale_free
        amplitude = np.where(free, self.k, delta)
        offset = np.where(free, -self.k * delta, 0.0)
        shift = goal_shift(float(t), self.tau, self.alpha, self.k)  # a float stays a float (hot path)
        return amplitude * (features @ self.weights) + offset * (shift + features @ self.shift_weights)

    def start_velocity(self, y0: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """ẏ(0) ``(D,)`` as :meth:`TransformationSystem.start_velocity`."""
        return np.where(self.scale_free, self.k, goal - y0) * self.unit_velocity

    def advance(self, y: np.ndarray, yd: np.ndarray, u: np.ndarray, goal: np.ndarray, speed: float = 1.0):
        """(y, ẏ) ``(D,)`` each after one step from (y, ẏ) under the held input u, toward ``goal``.

        ``speed`` κ ≥ 0 runs the step over κ·dt of movement time (κ = 1: the
        rollout's step; κ = 0: the system stands still). ẏ stays a rate per
        unit of movement time; the real rate is κ ẏ.
        """
        if speed == 1.0:
            Ad, Bd = self.Ad, self.Bd
        elif speed <= 0.0:
            return y.copy(), yd.copy()
        else:
            Ad, Bd = SpringDamper(self.alpha, self.k / self.alpha, self.tau, speed * self.dt).discrete_matrices
        z, zd = y - goal, yd
        return (Ad[0, 0] * z + Ad[0, 1] * zd + Bd[0] * u + goal, Ad[1, 0] * z + Ad[1, 1] * zd + Bd[1] * u)

    def acceleration(self, y: np.ndarray, yd: np.ndarray, u: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """ÿ ``(D,)`` of τ² ÿ = αβ (g - y) - α τ ẏ + u."""
        return (self.k * (goal - y) - self.alpha * self.tau * yd + u) / self.tau**2


class TransformationSystem:
    """A D-dimensional discrete DMP, learned from one trajectory, rolled out in batches.

    Args:
        params: the hyper-parameters (:class:`~edmps_drake.dmp.parameters.DMPParameters`), all of
            which this system reads: ``alpha`` and ``beta`` (None: α/4) of the spring-damper,
            ``formulation`` and ``scale_free_threshold`` of the forcing's scaling (module doc),
            ``start_at_rest``, and ``end_velocity``: ``"rest"``, every rollout arrives at rest at τ;
            ``"demonstrated"``, at the demonstrated final velocity (times τ_demo/τ), for
            demonstrations cut off while still moving — the spring-damper then overshoots the goal
            after τ and comes back (:attr:`overshoot_after_tau_`); ``"auto"``: demonstrated when
            the final speed exceeds 5 % of the peak speed, else rest. ``shift_profile``: the profile
            ρ(t) along which the scale-free goal shift moves a rollout by the change of start and
            goal (module doc): ``"demonstrated"`` the demonstration's own progress
            (:mod:`edmps_drake.dmp.progress`), ``"minimum_jerk"`` m(t/τ). None: the defaults.
    """

    def __init__(self, params: DMPParameters | None = None):
        self.params = DMPParameters() if params is None else _checked(params)

    def fit(self, t: np.ndarray, y: np.ndarray, progress: np.ndarray | None = None) -> "TransformationSystem":
        """Learns the forcing weights from a demonstration ``y (M, D)`` sampled at ``t (M,)`` s.

        ``progress`` ``(M,)`` (shared) or ``(M, D)`` (per dimension): the
        demonstration's progress ρ (0 at the start, 1 at the goal) for
        ``shift_profile="demonstrated"``, when it is measured elsewhere (an EDMP
        measures the orientation's once for θ and the axis); None: measured
        from ``y`` (:func:`~edmps_drake.dmp.progress.progress`).
        """
        t = as_sample_times("t", t, min_samples=3)  # second derivatives need 3 samples
        y = as_float_array("y", y, ndim=2)
        if len(y) != len(t):
            raise ValueError(f"y must have one row per sample time: shape ({len(t)}, D); got {y.shape}")
        t = t - t[0]
        tau = float(t[-1])
        self.tau_, self.y0_, self.goal_ = tau, y[0].copy(), y[-1].copy()
        self.centres_ = basis_centres(int(self.params.n_basis), self.params.alpha_s)
        self.widths_ = basis_widths(self.centres_)
        if self.params.formulation == "auto":
            self.scale_free_ = np.abs(self.goal_ - self.y0_) < self.params.scale_free_threshold
        else:
            self.scale_free_ = np.full(y.shape[1], self.params.formulation == "scale_free")
        tiny = ~self.scale_free_ & (np.abs(self.goal_ - self.y0_) < 1e-9)
        if np.any(tiny):
            raise ValueError(
                f"dimension(s) {np.flatnonzero(tiny).tolist()} of y end (within 1e-9) where they "
                "start, so the scaled formulation (forcing times g - y0) cannot learn them; use "
                "formulation='scale_free'"
            )

        self.yd0_ = _first_derivative(t, y)
        self.yd_end_ = self._end_velocity(t, y)
        self._responses: OrderedDict = OrderedDict()
        rho = self._demonstrated_progress(t, y, progress)
        # The goal shift's correction of the minimum-jerk profile toward ρ (none without one).
        self.shift_weights_ = np.zeros((int(self.params.n_basis), 1))
        if self.params.weight_method == "lwr":
            if rho is not None:
                self.shift_weights_ = self._fit_shift(t, rho)
            self.weights_ = self._fit_forcing(t, y)
        else:
            self.weights_ = self._fit_path(t, y, rho)
        return self

    def _demonstrated_progress(self, t: np.ndarray, y: np.ndarray, given: np.ndarray | None) -> np.ndarray | None:
        """ρ ``(M,)`` the goal shift follows, or None for the minimum-jerk profile.

        Only the scale-free dimensions have a goal shift. A demonstration that
        does not move (by more than ``scale_free_threshold``) has no progress to
        follow and keeps the minimum-jerk profile.
        """
        if self.params.shift_profile == "minimum_jerk" or not np.any(self.scale_free_):
            return None
        if given is not None:
            rho = np.asarray(given, dtype=float)
            if rho.shape not in ((len(y),), (len(y), y.shape[1])) or not np.all(np.isfinite(rho)):
                raise ValueError(
                    f"progress must hold finite values, one per sample: shape ({len(y)},) or "
                    f"({len(y)}, {y.shape[1]}); got {rho.shape}"
                )
            return rho
        # Measured on the dimensions that have a goal shift (the scaled ones have none).
        return progress(t, y[:, self.scale_free_], scale=float(self.params.scale_free_threshold))

    def _fit_shift(self, t: np.ndarray, rho: np.ndarray) -> np.ndarray:
        """Feature weights c ``(N,)`` of the goal shift q = q_mj + γφ·c whose unit response follows ρ
        (:meth:`_solve_shift`), on the grid of the path fit (for the LWR weights, which have none)."""
        tau = self.tau_
        t, rho, n_grid = self._fit_samples(t, rho.reshape(len(rho), -1))
        z_basis, zd_basis, free_basis = self._unit_responses(tau, tau / n_grid, n_grid + 1)
        at_samples = _sampler(t, tau / n_grid, n_grid)
        design = at_samples(z_basis[:, :-1])
        return self._solve_shift(
            rho, design, _ridged_gram(design, self.params.ridge), at_samples, z_basis, zd_basis, free_basis, n_grid
        )

    def _solve_shift(
        self,
        rho: np.ndarray,
        design: np.ndarray,
        gram: np.ndarray,
        at_samples,
        z_basis: np.ndarray,
        zd_basis: np.ndarray,
        free_basis: np.ndarray,
        end: int,
    ) -> np.ndarray:
        """c ``(N, K)``: least squares of the goal shift's unit response on ρ ``(M, K)`` at the samples (one
        profile shared by the dimensions, K = 1, or one per dimension), at rest on the goal at τ.

        With z = y - g, the goal-proportional part of a rollout is
        z = -Δ (Φ00(t) + αβ Z_q(t)), Z_q the response to q; Z_q = (1 - ρ - Φ00)/αβ
        makes it -Δ (1 - ρ): the offset is used up as the demonstration
        progresses. The minimum-jerk input q_mj already gives Z_q for ρ = m(t/τ);
        c is the (ridge-regularized) correction toward the demonstrated ρ, on
        the path (``design`` = the features' responses at the samples, ``gram``
        its ridged Gram matrix) with the shift's own state at τ (sample ``end``)
        held at rest on the goal (a KKT solve). Every rollout keeps the
        minimum-jerk response among its columns, as with the minimum-jerk profile.
        """
        k = self.params.alpha * self.params.beta_
        gram = gram + (_SHIFT_RIDGE * np.trace(gram) / len(gram)) * np.eye(len(gram))
        target = (1.0 - rho - at_samples(free_basis[:, 0, 0])[:, None]) / k - at_samples(z_basis[:, -1])[:, None]
        constraint = np.stack([z_basis[end, :-1], zd_basis[end, :-1]])
        rhs = -free_basis[end, :, 0] / k - np.array([z_basis[end, -1], zd_basis[end, -1]])
        return _kkt_solve(gram, constraint, design.T @ target, np.repeat(rhs[:, None], target.shape[1], axis=1))

    def _end_velocity(self, t: np.ndarray, y: np.ndarray) -> np.ndarray:
        """The final velocity ``(D,)`` the rollouts arrive with: the demonstrated one, or 0 (``end_velocity``).

        Measured over the last ``_END_WINDOW`` of the movement by least squares
        (at least 4 samples), and compared with the peak speed over windows of
        the same length: a finite difference at the last sample would let
        sensor noise decide whether a demonstration ends at rest.
        """
        if self.params.end_velocity == "rest":
            return np.zeros(y.shape[1])
        width = _END_WINDOW * t[-1]
        last = t >= t[-1] - width
        sparse = last.sum() < 4
        if sparse:
            last[-4:] = True
        # The parabola's end slope follows a decelerating end; the straight line's (its mean
        # over the window) is the robust one to decide whether the end moves at all.
        x = t[last] - t[-1]
        final = np.linalg.lstsq(np.column_stack([np.ones_like(x), x, x * x]), y[last], rcond=None)[0][1]
        if self.params.end_velocity == "demonstrated":
            return final
        mean = np.linalg.lstsq(np.column_stack([np.ones_like(x), x]), y[last], rcond=None)[0][1]
        lag = max(1, int(last.sum()) - 1)
        peak = (np.linalg.norm(y[lag:] - y[:-lag], axis=1) / (t[lag:] - t[:-lag])).max()
        # Sparse samples stretch the window beyond the last 5 %, where even an end at rest still
        # moves on average (7 % of the peak over the last 12.5 % of a minimum-jerk profile): judge
        # by the parabola's end slope there.
        judged = final if sparse else mean
        return final if np.linalg.norm(judged) > _MOVING_END * peak else np.zeros(y.shape[1])

    def _fit_forcing(self, t: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Weights ``(N, D)`` regressed on the demonstrated forcing (Eq. 15–16, for LWR).

        The forcing target needs the demonstration's second derivative, and
        the fit never sees the path the spring-damper integrates from it; the
        terminal projection of :meth:`grid` still puts every rollout on its goal.
        """
        tau = self.tau_
        yd = np.gradient(y, t, axis=0, edge_order=2)
        ydd = np.gradient(yd, t, axis=0, edge_order=2)
        target = tau**2 * ydd + self.params.alpha * tau * yd + self.params.alpha * self.params.beta_ * (y - self.goal_)
        s = phase(t, tau, self.params.alpha_s)
        amplitude, offset = self._amplitude_offset(self.y0_[None], self.goal_[None])
        # u = A (γ φ·w) + C q, so (u - C q) / A is the same regression for every dimension.
        features = gate(s, self.params.alpha_s)[:, None] * normalized_features(s, self.centres_, self.widths_)
        shift = self.goal_shift(t, tau)[:, None] + features @ self.shift_weights_  # (M, 1 or D)
        target = (target - offset * shift) / amplitude
        return fit_forcing_weights(
            self.params.weight_method,
            s,
            self.centres_,
            self.widths_,
            gate(s, self.params.alpha_s),
            target,
            self.params.ridge,
        )

    def _fit_path(self, t: np.ndarray, y: np.ndarray, rho: np.ndarray | None = None) -> np.ndarray:
        """Weights ``(N, D)`` whose rollout is closest to the demonstrated samples, ending on the goal at τ.

        The rollout is linear in the weights, so this is least squares on the
        path itself, with z(τ) = 0 and ż(τ) = v_end as exact constraints (a KKT solve):
        no second derivatives of noisy samples, any sampling (uneven, sparse),
        and the start velocity fitted with the weights (zero with
        ``start_at_rest``), on the grid of :meth:`_fit_samples`. With a
        progress ρ ``(M,)`` the goal shift's correction (:meth:`_solve_shift`)
        is fitted first, on the same samples.
        """
        tau = self.tau_
        if rho is not None:
            rho = rho.reshape(len(rho), -1)
            t, y, n_grid = self._fit_samples(t, np.column_stack([y, rho]))
            y, rho = y[:, : -rho.shape[1]], y[:, -rho.shape[1] :]
        else:
            t, y, n_grid = self._fit_samples(t, y)
        dt = tau / n_grid
        z_basis, zd_basis, free_basis = self._unit_responses(tau, dt, n_grid + 1)
        at_samples = _sampler(t, dt, n_grid)
        design = at_samples(z_basis[:, :-1])  # (M, N)
        n = design.shape[1]
        weights_gram = _ridged_gram(design, self.params.ridge)
        if rho is not None:
            self.shift_weights_ = self._solve_shift(
                rho, design, weights_gram, at_samples, z_basis, zd_basis, free_basis, n_grid
            )
        M, projector, _ = _terminal_constraints(*self._grid_key, float(tau), float(dt), n_grid)
        shift_path = z_basis[:, -1:] + z_basis[:, :-1] @ self._shift_on_grid(
            M, projector, z_basis, zd_basis, free_basis, n_grid
        )

        amplitude, offset = self._amplitude_offset(self.y0_[None], self.goal_[None])
        free = at_samples(free_basis[:, 0, :])  # (M, 2)
        shift = at_samples(shift_path)
        target = (y - self.goal_ - free[:, :1] * (self.y0_ - self.goal_) - offset * shift) / amplitude
        end = n_grid  # τ is the grid's last sample
        constraint = np.stack([z_basis[end, :-1], zd_basis[end, :-1]])
        gram = weights_gram
        fit_velocity = not self.params.start_at_rest
        if fit_velocity:
            # The start velocity is one more unknown of the same least squares: a finite
            # difference at the first sample is at the mercy of its noise. The ridge stays
            # on the weights' block only (the velocity column has other units).
            velocity = free[:, 1]
            cross = design.T @ velocity
            gram = np.empty((n + 1, n + 1))
            gram[:n, :n], gram[:n, n], gram[n, :n], gram[n, n] = weights_gram, cross, cross, velocity @ velocity
            design = np.column_stack([design, velocity])
            constraint = np.column_stack([constraint, free_basis[end, :, 1]])
        self.yd0_ = np.zeros_like(self.yd0_)  # the terminal terms below without it
        # Terminal rows: the same constraints as the projection of grid(), so that
        # grid() leaves these weights unchanged on this grid.
        rhs = -self._terminal_free(free_basis[end], tau)
        solution = _kkt_solve(gram, constraint, design.T @ target, rhs)
        if fit_velocity:
            self.yd0_ = solution[n] * amplitude[0]
        return solution[:n]

    def _fit_samples(self, t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
        """The samples the path fit uses and the number of steps of its rollout grid.

        Uniform samples lie on the grid. Beyond ``_FIT_STEPS`` steps every k-th
        sample is enough for N basis functions (k dividing the step count, so
        the samples stay on the grid), which keeps the fit's cost flat in the
        sampling rate; fewer samples get a grid refined between them. Uneven
        samples are interpolated from a grid of at least 1000 steps.
        """
        steps = len(t) - 1
        target = max(_FIT_STEPS, 10 * int(self.params.n_basis))
        uniform = np.abs(np.diff(t) - t[-1] / steps).max() < 1e-9 * max(t[-1], 1.0)
        if not uniform:
            return t, y, max(1000, steps)
        if steps < target:
            return t, y, steps * int(np.ceil(target / steps))
        stride = next(k for k in range(steps // target, 0, -1) if steps % k == 0)
        return t[::stride], y[::stride], steps // stride

    def _amplitude_offset(self, y0: np.ndarray, goal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per-dimension factors A, C of the forcing u = A·(γ φ·w) + C·q, shapes ``(B, D)``."""
        k = self.params.alpha * self.params.beta_
        delta = goal - y0
        amplitude = np.where(self.scale_free_, k, delta)
        offset = np.where(self.scale_free_, -k * delta, 0.0)
        return amplitude, offset

    _STATE = ("tau_", "y0_", "yd0_", "yd_end_", "goal_", "centres_", "widths_", "scale_free_", "weights_")
    #: Saved since the learned goal shift; a model saved before it follows the minimum-jerk profile.
    _SHIFT_STATE = ("shift_weights_",)

    @property
    def overshoot_after_tau_(self) -> float:
        """How far (units of y) a rollout arriving at the demonstrated final speed overshoots after τ.

        The free, critically damped spring-damper from (0, v) peaks at
        v τ / (√(αβ) e); 0 when the rollouts arrive at rest.
        """
        return float(np.linalg.norm(self.yd_end_) * self.tau_ / (np.sqrt(self.params.alpha * self.params.beta_) * np.e))

    def state(self) -> dict[str, np.ndarray]:
        """The fitted arrays, by attribute name (for saving)."""
        return fitted_arrays(self, self._STATE + self._SHIFT_STATE)

    def set_state(self, state: dict[str, np.ndarray]) -> "TransformationSystem":
        """Restores what :meth:`state` returned; raises ``KeyError`` for a missing entry."""
        restore_arrays(self, self._STATE, state)
        weights = np.asarray(state.get("shift_weights_", np.zeros(len(self.centres_))), dtype=float)
        self.shift_weights_ = weights.reshape(len(weights), -1)
        self._responses = OrderedDict()
        return self

    # -- generation ---------------------------------------------------------
    def goal_shift(self, t: np.ndarray, tau: float) -> np.ndarray:
        """q(t) of the scale-free formulation: 1 at t = 0, exactly 0 from τ on (module doc)."""
        return goal_shift(np.asarray(t, dtype=float), tau, self.params.alpha, self.params.alpha * self.params.beta_)

    def spring_damper(self, tau: float, dt: float) -> SpringDamper:
        return SpringDamper(self.params.alpha, self.params.beta_, tau, dt)

    def _unit_responses(self, tau: float, dt: float, n_steps: int):
        """Forced responses of the gated features and the goal shift, and the free response, on one grid.

        They depend only on (α, β, α_s, N) and the grid, so they are shared (read-only)
        by every system with those parameters: an EDMP's θ and axis systems, and
        refits of demonstrations of the same duration and sampling.
        """
        return _unit_responses(*self._grid_key, float(tau), float(dt), int(n_steps))

    @property
    def _grid_key(self) -> tuple[float, float, float, int]:
        """(α, β, α_s, N): what the cached responses of a grid depend on besides the grid."""
        p = self.params
        return p.alpha, p.beta_, p.alpha_s, p.n_basis

    def grid(self, tau: float, dt: float, n_steps: int | None = None) -> GridResponse:
        """The :class:`GridResponse` of the grid t_k = k·dt (cached; at least up to τ)."""
        n_tau = tau_index(tau, dt)
        n_steps = n_tau + 1 if n_steps is None else int(n_steps)
        key = (tau, dt, n_steps)
        if key not in self._responses:
            n_solve = max(n_steps, n_tau + 1)
            z, zd, free = self._unit_responses(tau, dt, n_solve)
            M, projector, shift_weights = _terminal_constraints(*self._grid_key, float(tau), float(dt), n_tau)
            # Terminal state per unit amplitude, to be cancelled by the weight correction.
            weights = self.weights_ - projector @ (M @ self.weights_ + self._terminal_free(free[n_tau], tau))
            shift_weights = self._shift_on_grid(M, projector, z, zd, free, n_tau)
            self._responses[key] = GridResponse(
                z[:n_steps], zd[:n_steps], free[:n_steps], weights, shift_weights, n_tau
            )
            while len(self._responses) > 8:
                self._responses.popitem(last=False)
        return self._responses[key]

    def _shift_on_grid(
        self, M: np.ndarray, projector: np.ndarray, z: np.ndarray, zd: np.ndarray, free: np.ndarray, n_tau: int
    ) -> np.ndarray:
        """The goal shift's feature weights ``(N,)`` on one grid: the fitted correction, changed so that
        the shift's own state at τ (start offset, minimum-jerk input and features) is at rest on the goal.
        Without a correction (c = 0) these are the minimum-jerk profile's weights of the grid."""
        terminal = (
            M @ self.shift_weights_
            + np.array([z[n_tau, -1], zd[n_tau, -1]])[:, None]
            + free[n_tau, :, 0][:, None] / (self.params.alpha * self.params.beta_)
        )
        return self.shift_weights_ - projector @ terminal

    def _terminal_free(self, free_end: np.ndarray, tau: float) -> np.ndarray:
        """(z, ż) at τ ``(2, D)`` per unit amplitude that the weights must cancel: the free motion
        from the start velocity and, in the scaled formulation, from the start offset z0 = -A (the
        scale-free offset has its own correction), less the required final velocity."""
        velocity = self._unit_start_velocity(tau)
        scaled = np.where(self.scale_free_, 0.0, 1.0)
        demo_amplitude, _ = self._amplitude_offset(self.y0_[None], self.goal_[None])
        end = np.stack([np.zeros_like(self.yd_end_), self.yd_end_ * (self.tau_ / tau) / demo_amplitude[0]])
        return free_end[:, 1:2] * velocity[None] - free_end[:, 0:1] * scaled[None] - end

    def _unit_start_velocity(self, tau: float) -> np.ndarray:
        """ż0 / A ``(D,)``: the start velocity per unit forcing amplitude (goal independent)."""
        if self.params.start_at_rest:
            return np.zeros(len(self.y0_))
        demo_amplitude, _ = self._amplitude_offset(self.y0_[None], self.goal_[None])
        return self.yd0_ * (self.tau_ / tau) / demo_amplitude[0]

    def discrete_step(self, tau: float, dt: float) -> "DiscreteStep":
        """The constants of one step of the rollout on the grid (τ, dt), for step-wise use."""
        response = self.grid(tau, dt)
        Ad, Bd = self.spring_damper(tau, dt).discrete_matrices
        alpha = self.params.alpha
        return DiscreteStep(
            Ad,
            Bd,
            response.weights,
            response.shift_weights,
            alpha,
            alpha * self.params.beta_,
            tau,
            dt,
            self.scale_free_,
            self._unit_start_velocity(tau),
        )

    def rollout(
        self, y0: np.ndarray, goal: np.ndarray, tau: float, dt: float, n_steps: int, with_velocity: bool = False
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """Positions (and velocities if asked) ``(B, n_steps, D)`` for starts and goals ``(B, D)``.

        Samples t_k = k·dt. The start velocity is the demonstrated one (scaled
        like the forcing in the scaled formulation) times τ_demo / τ, or zero
        with ``start_at_rest``. Vectorized over B: y is linear in
        (g, y0 - g, ẏ0, A, C), so the whole batch is one matrix product with
        the cached unit responses.
        """
        response = self.grid(tau, dt, n_steps)
        z_basis, zd_basis, free = response.z_basis, response.zd_basis, response.free
        amplitude, offset = self._amplitude_offset(y0, goal)
        coefficients = np.stack(
            [goal, y0 - goal, self.start_velocity(y0, goal, tau), amplitude, offset], axis=1
        )  # (B, 5, D)
        shift = z_basis[:, -1:] + z_basis[:, :-1] @ response.shift_weights  # (n, 1 or D)
        ones = np.ones(n_steps)
        y = self._combine(coefficients, [ones, free[:, 0, 0], free[:, 0, 1], z_basis[:, :-1] @ response.weights, shift])
        if not with_velocity:
            return y, None
        shift_d = zd_basis[:, -1:] + zd_basis[:, :-1] @ response.shift_weights
        zeros = np.zeros(n_steps)
        yd = self._combine(
            coefficients, [zeros, free[:, 1, 0], free[:, 1, 1], zd_basis[:, :-1] @ response.weights, shift_d]
        )
        return y, yd

    def start_velocity(self, y0: np.ndarray, goal: np.ndarray, tau: float) -> np.ndarray:
        """ẏ(0) ``(B, D)`` for starts and goals ``(B, D)``: the demonstrated one, scaled (or 0)."""
        amplitude, _ = self._amplitude_offset(np.asarray(y0, dtype=float), np.asarray(goal, dtype=float))
        return amplitude * self._unit_start_velocity(tau)

    @staticmethod
    def _combine(coefficients: np.ndarray, responses: list) -> np.ndarray:
        """Σ_j coefficients[b, j, d] · responses[j][k, d] as one BLAS product, ``(B, n, D)``."""
        batch, n_terms, dim = coefficients.shape
        n_steps = len(responses[0])
        # Block-diagonal kernel: row (j, d') feeds column (k, d) only when d' = d.
        kernel = np.zeros((n_terms, dim, n_steps, dim))
        for j, response in enumerate(responses):
            response = np.broadcast_to(np.asarray(response).reshape(n_steps, -1), (n_steps, dim))
            for d in range(dim):
                kernel[j, d, :, d] = response[:, d]
        product = coefficients.reshape(batch, n_terms * dim) @ kernel.reshape(n_terms * dim, n_steps * dim)
        return product.reshape(batch, n_steps, dim)


@lru_cache(maxsize=16)
def _unit_responses(
    alpha: float, beta: float, alpha_s: float, n_basis: int, tau: float, dt: float, n_steps: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(z, ż) ``(n_steps, N + 1)`` of the gated features and the goal shift, Φ ``(n_steps, 2, 2)`` (read-only)."""
    system = SpringDamper(alpha, beta, tau, dt)
    centres = basis_centres(n_basis, alpha_s)
    t_mid = (np.arange(n_steps) + 0.5) * dt
    s = phase(t_mid, tau, alpha_s)
    columns = np.column_stack(
        [
            gate(s, alpha_s)[:, None] * normalized_features(s, centres, basis_widths(centres)),
            goal_shift(t_mid, tau, alpha, alpha * beta),
        ]
    )
    z, zd = system.forced_response(columns)
    responses = (z, zd, system.free_response(n_steps))
    for array in responses:
        array.flags.writeable = False
    return responses


def _sampler(t: np.ndarray, dt: float, n_grid: int):
    """values ``(n_grid + 1, ...)`` on the grid k·dt -> their values at the sample times ``t (M,)``.

    Samples on the grid are read off; others are interpolated linearly.
    """
    position = t / dt
    index = np.clip(np.round(position).astype(int), 0, n_grid)
    if np.abs(position - index).max() < 1e-6:  # uniform samples: on the grid

        def on_grid(values: np.ndarray) -> np.ndarray:
            return values[index]

        return on_grid
    index = np.clip(np.floor(position).astype(int), 0, n_grid - 1)
    frac = position - index

    def at_samples(values: np.ndarray) -> np.ndarray:
        f = frac.reshape((-1,) + (1,) * (values.ndim - 1))
        return (1.0 - f) * values[index] + f * values[index + 1]

    return at_samples


def _ridged_gram(design: np.ndarray, ridge: float) -> np.ndarray:
    """designᵀ·design plus the ridge relative to its trace, ``(n, n)``."""
    gram = design.T @ design
    gram[np.diag_indices_from(gram)] += ridge * np.trace(gram) / len(gram) + 1e-300
    return gram


def _kkt_solve(gram: np.ndarray, constraint: np.ndarray, projected: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """x ``(n, ...)`` minimizing the quadratic with Gram ``gram`` and linear term ``projected`` = designᵀ·target,
    subject to constraint·x = rhs (``(m, n)``, ``(m, ...)``): one solve of the KKT system."""
    n, m = len(gram), len(constraint)
    kkt = np.zeros((n + m, n + m))
    kkt[:n, :n], kkt[:n, n:], kkt[n:, :n] = gram, constraint.T, constraint
    return np.linalg.solve(kkt, np.concatenate([projected, rhs]))[:n]


def _first_derivative(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """dy/dt ``(D,)`` at the first sample, second order on uneven samples (``np.gradient``'s edge formula)."""
    h1, h2 = t[1] - t[0], t[2] - t[1]
    return -(2 * h1 + h2) / (h1 * (h1 + h2)) * y[0] + (h1 + h2) / (h1 * h2) * y[1] - h1 / (h2 * (h1 + h2)) * y[2]


def _checked(params) -> DMPParameters:
    """``params`` after checking it is a :class:`DMPParameters` (the hyper-parameters one by one are the
    public estimators' arguments)."""
    if not isinstance(params, DMPParameters):
        raise ValueError(
            f"params must be a DMPParameters (edmps_drake.dmp.DMPParameters(n_basis=..., alpha=...)); "
            f"got {type(params).__name__}"
        )
    return params


def goal_shift(t, tau: float, alpha: float, k: float):
    """q(t) = 1 - h(t)/(αβ), h = τ² r̈ + α τ ṙ + αβ r for the minimum-jerk r(t/τ) (module doc); k = αβ.

    ``t`` a float or an array (s).
    """
    r, r_dot, r_ddot = minimum_jerk_with_derivatives(t / tau)  # derivatives in t/τ: τ cancels
    return 1.0 - (r_ddot + alpha * r_dot + k * r) / k


@lru_cache(maxsize=16)
def _terminal_constraints(
    alpha: float, beta: float, alpha_s: float, n_basis: int, tau: float, dt: float, n_tau: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """M ``(2, N)``, the projector ``(N, 2)`` and the shift weights ``(N,)`` of one grid (read-only).

    With z = y - g, the state at τ (sample ``n_tau``) is Φ·(z0, ż0) + A·M·w +
    C·(m_q + M·c), where M maps the weights to (z, ż) at τ and m_q is the goal
    shift's. The goal-proportional part (z0 = -Δ, C = αβ z0 in the scale-free
    form; A = Δ, z0 = -A in the scaled form) and the start-velocity part
    (ż0 = A·v with a goal-independent v) must meet the terminal constraints
    separately, so both corrections are fixed per grid. Each is the change of
    the weights that moves the *path* least (metric H = ZᵀZ of the features'
    responses on the grid up to τ): δ = H⁻¹Mᵀ(MH⁻¹Mᵀ)⁻¹ r =: P r. A change
    small in the forcing (the regression's own metric) can still bend the
    whole path, because the spring-damper integrates it. The shift weights c
    make the goal shift's own terminal state vanish: c = -P (Φ[:, 0]/αβ + m_q).
    """
    z, zd, free = _unit_responses(alpha, beta, alpha_s, n_basis, tau, dt, n_tau + 1)
    M = np.stack([z[n_tau, :-1], zd[n_tau, :-1]])
    basis_path = z[:, :-1]
    metric = basis_path.T @ basis_path
    metric += (1e-9 * np.trace(metric) / n_basis + 1e-300) * np.eye(n_basis)
    h_inv_mt = np.linalg.solve(metric, M.T)
    projector = h_inv_mt @ np.linalg.inv(M @ h_inv_mt)
    shift_weights = -projector @ (free[n_tau, :, 0] / (alpha * beta) + np.array([z[n_tau, -1], zd[n_tau, -1]]))
    for array in (M, projector, shift_weights):
        array.flags.writeable = False
    return M, projector, shift_weights
