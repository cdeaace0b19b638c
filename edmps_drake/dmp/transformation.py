"""Point-attractor transformation system (paper Eq. 8) for positions and the angle θ.

    τ² ÿ = α (β (g - y) - τ ẏ) + f(s),

with the learned forcing f scaled per dimension in one of two formulations:

- ``"scaled"`` (classic, Ijspeert 2013): f = (g - y0) · γ(s) Σψ_i w_i / Σψ_i,
  so a new goal stretches the demonstrated shape. It breaks when the
  demonstration barely moves in a dimension: |g - y0| → 0 makes the weights
  explode when learning and the shape vanish when generalizing.
- ``"scale_free"`` (after Hoffmann et al. 2009 / Pastor et al. 2009):
  f = α β γ(s) Σψ_i w_i / Σψ_i - α β (g - y0) q(t); the shape is kept in
  absolute units and the (g - y0) term moves the system to the goal. Where
  Hoffmann shifts the goal by (g - y0)·s, which the spring-damper follows with
  a lag and so misses the goal at τ by about 2 % of the change, here
  q(t) = 1 - h(t)/(αβ) with h = τ² r̈ + α τ ṙ + α β r for the minimum-jerk
  r(t) = m(t/τ): the exact input under which the spring-damper itself follows
  r. A change of goal or start then moves the trajectory by (Δg - Δy0)·r(t) on
  top of the demonstrated shape, and lands on the new goal at τ (q = 0 from τ on).

``formulation="auto"`` picks ``"scale_free"`` for the dimensions whose
demonstrated |g - y0| is below ``scale_free_threshold`` and ``"scaled"`` for
the others. γ(s) is the gate of :mod:`canonical`, zero from t = τ on.
"""
from __future__ import annotations

from collections import OrderedDict

import numpy as np

from .. import _validation
from .._validation import as_float_array, as_sample_times
from ..reference import minimum_jerk_with_derivatives
from .basis import basis_centres, basis_widths, fit_forcing_weights, normalized_features
from .canonical import DEFAULT_ALPHA_S, gate, phase
from .spring_damper import SpringDamper

_FORMULATIONS = ("auto", "scaled", "scale_free")
_WEIGHT_METHODS = ("lwr", "least_squares")


def check_system_params(system) -> None:
    """Rejects bad hyper-parameters shared by the transformation and axis systems, by name."""
    _validation.check_dmp_system_params(vars(system))
    if int(system.n_basis) != system.n_basis or system.n_basis < 2:
        raise ValueError(f"n_basis must be an integer of at least 2; got {system.n_basis}")
    if system.weight_method not in _WEIGHT_METHODS:
        raise ValueError(f"weight_method must be one of {_WEIGHT_METHODS}; got {system.weight_method!r}")
    for name in ("alpha", "alpha_s"):
        value = getattr(system, name)
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"{name} must be a positive number; got {value}")
    beta = getattr(system, "beta", None)
    if beta is not None and not (np.isfinite(beta) and beta > 0):
        raise ValueError(f"beta must be a positive number or None (for alpha / 4); got {beta}")
    if not (np.isfinite(system.ridge) and system.ridge >= 0):
        raise ValueError(f"ridge must be a non-negative number; got {system.ridge}")


class TransformationSystem:
    """A D-dimensional discrete DMP, learned from one trajectory, rolled out in batches.

    Args:
        n_basis: number of RBFs N (centres evenly spaced in time).
        alpha: spring-damper gain α; β defaults to α/4 (critical damping).
        beta: stiffness gain β, or None for α/4.
        alpha_s: decay rate of the canonical system.
        weight_method: ``"lwr"`` (locally weighted regression, one fit per
            basis) or ``"least_squares"`` (global ridge regression).
        ridge: ridge term of the weight fit.
        formulation: ``"auto"``, ``"scaled"`` or ``"scale_free"`` (module doc).
        scale_free_threshold: |g - y0| (units of y) below which ``"auto"``
            uses the scale-free form for that dimension.
        start_at_rest: start every rollout with zero velocity instead of the
            demonstrated (scaled) start velocity — for a robot that starts at rest.
    """

    def __init__(self, n_basis: int = 25, alpha: float = 25.0, beta: float | None = None,
                 alpha_s: float = DEFAULT_ALPHA_S, weight_method: str = "least_squares",
                 ridge: float = 1e-10, formulation: str = "auto", scale_free_threshold: float = 1e-2,
                 start_at_rest: bool = False):
        self.n_basis = n_basis
        self.alpha = alpha
        self.beta = beta
        self.alpha_s = alpha_s
        self.weight_method = weight_method
        self.ridge = ridge
        self.formulation = formulation
        self.scale_free_threshold = scale_free_threshold
        self.start_at_rest = start_at_rest

    # -- learning -----------------------------------------------------------
    def _check_params(self) -> None:
        check_system_params(self)
        if self.formulation not in _FORMULATIONS:
            raise ValueError(f"formulation must be one of {_FORMULATIONS}; got {self.formulation!r}")

    @property
    def beta_(self) -> float:
        return self.alpha / 4.0 if self.beta is None else float(self.beta)

    def fit(self, t: np.ndarray, y: np.ndarray) -> "TransformationSystem":
        """Learns the forcing weights from a demonstration ``y (M, D)`` sampled at ``t (M,)`` s."""
        self._check_params()
        t = as_sample_times("t", t, min_samples=3)     # second derivatives need 3 samples
        y = as_float_array("y", y, ndim=2)
        if len(y) != len(t):
            raise ValueError(f"y must have one row per sample time: shape ({len(t)}, D); got {y.shape}")
        t = t - t[0]
        tau = float(t[-1])
        self.tau_, self.y0_, self.goal_ = tau, y[0].copy(), y[-1].copy()
        self.centres_ = basis_centres(int(self.n_basis), self.alpha_s)
        self.widths_ = basis_widths(self.centres_)
        if self.formulation == "auto":
            self.scale_free_ = np.abs(self.goal_ - self.y0_) < self.scale_free_threshold
        else:
            self.scale_free_ = np.full(y.shape[1], self.formulation == "scale_free")
        tiny = ~self.scale_free_ & (np.abs(self.goal_ - self.y0_) < 1e-9)
        if np.any(tiny):
            raise ValueError(f"dimension(s) {np.flatnonzero(tiny).tolist()} of y end (within 1e-9) where they "
                             "start, so the scaled formulation (forcing times g - y0) cannot learn them; use "
                             "formulation='auto' or 'scale_free'")

        yd = np.gradient(y, t, axis=0, edge_order=2)
        ydd = np.gradient(yd, t, axis=0, edge_order=2)
        self.yd0_ = yd[0].copy()
        alpha, beta = self.alpha, self.beta_
        z = y - self.goal_
        target = tau**2 * ydd + alpha * tau * yd + alpha * beta * z
        s = phase(t, tau, self.alpha_s)
        g = gate(s, self.alpha_s)
        amplitude, offset = self._amplitude_offset(self.y0_[None], self.goal_[None])
        # u = A (γ φ·w) + C q, so (u - C q) / A is the same regression for every dimension.
        target = (target - offset * self.goal_shift(t, tau)[:, None]) / amplitude
        self.weights_ = fit_forcing_weights(self.weight_method, s, self.centres_, self.widths_, g, target,
                                            self.ridge)
        self._responses = OrderedDict()
        if self.start_at_rest and np.any(np.abs(self.yd0_) > 0.0):
            self._fit_from_rest(t, y)
        return self

    def _fit_from_rest(self, t: np.ndarray, y: np.ndarray) -> None:
        """Refits the weights so that the rollout *from rest* matches the demonstration.

        The forcing fit assumes the demonstrated start velocity; a robot that
        starts at rest would carry that mismatch through the whole movement
        (for α = 5 a third of it is left at τ). The rollout is linear in the
        weights, so least squares on the trajectory itself removes it.
        """
        dt = float(np.median(np.diff(t)))
        grid = np.arange(int(round(t[-1] / dt)) + 1) * dt
        y = np.column_stack([np.interp(grid, t, y[:, d]) for d in range(y.shape[1])])
        z_basis, _, free = self._response(self.tau_, dt, len(grid))
        amplitude, offset = self._amplitude_offset(self.y0_[None], self.goal_[None])
        residual = (y - self.goal_ - free[:, 0, 0, None] * (self.y0_ - self.goal_)
                    - offset * z_basis[:, -1:]) / amplitude
        design = z_basis[:, :-1]
        gram = design.T @ design
        n = gram.shape[0]
        self.weights_ = np.linalg.solve(gram + self.ridge * np.trace(gram) / n * np.eye(n), design.T @ residual)

    def _amplitude_offset(self, y0: np.ndarray, goal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per-dimension factors A, C of the forcing u = A·(γ φ·w) + C·q, shapes ``(B, D)``."""
        k = self.alpha * self.beta_
        delta = goal - y0
        amplitude = np.where(self.scale_free_, k, delta)
        offset = np.where(self.scale_free_, -k * delta, 0.0)
        return amplitude, offset

    _STATE = ("tau_", "y0_", "yd0_", "goal_", "centres_", "widths_", "scale_free_", "weights_")

    def state(self) -> dict[str, np.ndarray]:
        """The fitted arrays, by attribute name (for saving)."""
        return {name: np.asarray(getattr(self, name)) for name in self._STATE}

    def set_state(self, state: dict[str, np.ndarray]) -> "TransformationSystem":
        """Restores what :meth:`state` returned; raises ``KeyError`` for a missing entry."""
        for name in self._STATE:
            value = np.asarray(state[name])
            setattr(self, name, float(value) if value.ndim == 0 else value)
        self._responses = OrderedDict()
        return self

    # -- generation ---------------------------------------------------------
    def goal_shift(self, t: np.ndarray, tau: float) -> np.ndarray:
        """q(t) of the scale-free formulation: 1 at t = 0, exactly 0 from τ on (module doc)."""
        r, r_dot, r_ddot = minimum_jerk_with_derivatives(np.asarray(t, dtype=float) / tau)
        r_dot, r_ddot = r_dot / tau, r_ddot / tau**2
        k = self.alpha * self.beta_
        return 1.0 - (tau**2 * r_ddot + self.alpha * tau * r_dot + k * r) / k

    def forcing(self, t: np.ndarray, y0: np.ndarray, goal: np.ndarray, tau: float) -> np.ndarray:
        """Forcing input u(t) ``(..., D)`` for times ``t (...)``, start/goal ``(D,)``."""
        s = phase(t, tau, self.alpha_s)
        g = gate(s, self.alpha_s)
        f = normalized_features(s, self.centres_, self.widths_) @ self.weights_
        amplitude, offset = self._amplitude_offset(np.asarray(y0)[None], np.asarray(goal)[None])
        return amplitude[0] * g[..., None] * f + offset[0] * self.goal_shift(t, tau)[..., None]

    def spring_damper(self, tau: float, dt: float) -> SpringDamper:
        return SpringDamper(self.alpha, self.beta_, tau, dt)

    def _response(self, tau: float, dt: float, n_steps: int):
        """Cached forced responses of the feature and gate inputs on one grid."""
        key = (tau, dt, n_steps)
        if key not in self._responses:
            system = self.spring_damper(tau, dt)
            t_mid = (np.arange(n_steps) + 0.5) * dt
            s = phase(t_mid, tau, self.alpha_s)
            g = gate(s, self.alpha_s)
            columns = np.column_stack([g[:, None] * normalized_features(s, self.centres_, self.widths_),
                                       self.goal_shift(t_mid, tau)])
            z, zd = system.forced_response(columns)
            free = system.free_response(n_steps)
            self._responses[key] = (z, zd, free)
            while len(self._responses) > 8:
                self._responses.popitem(last=False)
        return self._responses[key]

    def rollout(self, y0: np.ndarray, goal: np.ndarray, tau: float, dt: float, n_steps: int,
                with_velocity: bool = False) -> tuple[np.ndarray, np.ndarray | None]:
        """Positions (and velocities if asked) ``(B, n_steps, D)`` for starts and goals ``(B, D)``.

        Samples t_k = k·dt. The start velocity is the demonstrated one, scaled
        like the forcing (by (ĝ - ŷ0) / (g - y0) in the scaled formulation)
        and by τ_demo / τ. Vectorized over B: y is linear in
        (g, y0 - g, ẏ0, A, C), so the whole batch is one matrix product with
        the cached unit responses.
        """
        z_basis, zd_basis, free = self._response(tau, dt, n_steps)
        amplitude, offset = self._amplitude_offset(y0, goal)
        coefficients = np.stack([goal, y0 - goal, self.start_velocity(y0, goal, tau), amplitude, offset],
                                axis=1)                                       # (B, 5, D)
        ones = np.ones(n_steps)
        y = self._combine(coefficients, [ones, free[:, 0, 0], free[:, 0, 1],
                                         z_basis[:, :-1] @ self.weights_, z_basis[:, -1]])
        if not with_velocity:
            return y, None
        zeros = np.zeros(n_steps)
        yd = self._combine(coefficients, [zeros, free[:, 1, 0], free[:, 1, 1],
                                          zd_basis[:, :-1] @ self.weights_, zd_basis[:, -1]])
        return y, yd

    def start_velocity(self, y0: np.ndarray, goal: np.ndarray, tau: float) -> np.ndarray:
        """ẏ(0) ``(B, D)`` for starts and goals ``(B, D)``: the demonstrated one, scaled (or 0)."""
        if self.start_at_rest:
            return np.zeros_like(np.asarray(y0, dtype=float))
        demo_delta = self.goal_ - self.y0_
        ratio = np.where(self.scale_free_, 1.0, (goal - y0) / np.where(self.scale_free_, 1.0, demo_delta))
        return ratio * self.yd0_ * (self.tau_ / tau)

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
