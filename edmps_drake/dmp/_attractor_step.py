"""One transformation system's step on the stepper's grid, in Python floats (the per-tick hot path).

:class:`~edmps_drake.dmp.transformation.DiscreteStep` is the general,
numpy form of the same recurrence; a control tick calls it for three small
systems (position 3, θ 1, axis plane 2), and its numpy calls on 1- to
3-vectors cost more than the arithmetic. Here everything that depends only on
the model and the grid is precomputed once: the spring-damper step at κ = 1
(the rollout's, taken from the model so that the stepper matches
``generalize``), the per-κ steps (closed form, cached per κ value), the
weights of all systems side by side so that one product with the features
gives every forcing term (:class:`Forcing`), and the goal-shift constants.
"""

from __future__ import annotations

from math import cos, cosh, exp, sin, sinh, sqrt

import numpy as np

from .transformation import DiscreteStep

#: (a00, a01, a10, a11, b0, b1): x' = A_d x + B_d u for x = (z, ż).
Matrices = tuple[float, float, float, float, float, float]
#: Distinct κ values whose step matrices are kept; a continuously varying κ (coupled phase) is computed afresh.
_MAX_CACHED_SPEEDS = 64


class Forcing:
    """The gated, normalized basis activations γ(s) φ(s) times all systems' weights, as one product.

    ``columns`` are the (N, Dᵢ) weight blocks of the systems, in order; :meth:`at` returns one flat
    sequence of their products with the features (zeros from τ on, where the gate is 0).
    """

    def __init__(self, centres: np.ndarray, widths: np.ndarray, alpha_s: float, columns: list[np.ndarray]):
        self._centres = np.asarray(centres, dtype=float)
        self._neg_widths = -np.asarray(widths, dtype=float)
        # A last column of ones gives Σψ in the same product (the normalization) at no extra call.
        self._weights = np.ascontiguousarray(np.column_stack(columns + [np.ones(len(centres))]))
        self._s_end = exp(-alpha_s)
        self._zeros = (0.0,) * (self._weights.shape[1] - 1)

    def at(self, s: float) -> list[float] | tuple[float, ...]:
        """Σᵢ γ(s) φᵢ(s) Wᵢⱼ for every column j (the gate × the normalized features of :mod:`.basis`)."""
        gate = (s - self._s_end) / (1.0 - self._s_end)
        if gate <= 0.0:
            return self._zeros
        d = s - self._centres
        products = (np.exp(self._neg_widths * (d * d)) @ self._weights).tolist()
        total = products.pop()
        if total < 1e-200:
            # Far outside the centres every ψ underflows: normalize from the log-weights' maximum instead.
            log_psi = self._neg_widths * (d * d)
            products = (np.exp(log_psi - log_psi.max()) @ self._weights).tolist()
            total = products.pop()
        scale = min(gate, 1.0) / total
        return [p * scale for p in products]


def minimum_jerk_terms(x: float) -> tuple[float, float, float]:
    """(m, dm/dx, d²m/dx²) of the minimum-jerk profile at x clipped to [0, 1] (:mod:`edmps_drake.reference`)."""
    x = min(max(x, 0.0), 1.0)
    x2, y = x * x, 1.0 - x
    return x2 * x * (10.0 - 15.0 * x + 6.0 * x2), 30.0 * x2 * (y * y), 60.0 * x * y * (1.0 - 2.0 * x)


class Attractor:
    """The point attractor of one D-dimensional transformation system, stepped in floats.

    Built from the system's :class:`DiscreteStep` on the stepper's grid; the stepper's kernels do
    the arithmetic per coordinate with these constants.
    """

    def __init__(self, discrete: DiscreteStep):
        self.dim = int(discrete.weights.shape[1])
        self.alpha, self.k, self.tau, self.dt = float(discrete.alpha), float(discrete.k), discrete.tau, discrete.dt
        self.scale_free = tuple(bool(f) for f in np.broadcast_to(discrete.scale_free, (self.dim,)))
        self.unit_velocity = tuple(float(v) for v in np.broadcast_to(discrete.unit_velocity, (self.dim,)))
        Ad, Bd = discrete.Ad, discrete.Bd
        # κ = 1 takes the rollout's own matrices, so the stepper reproduces generalize to rounding.
        self.unit: Matrices = (
            float(Ad[0, 0]),
            float(Ad[0, 1]),
            float(Ad[1, 0]),
            float(Ad[1, 1]),
            float(Bd[0]),
            float(Bd[1]),
        )
        self._matrices: dict[float, Matrices] = {1.0: self.unit}

    @staticmethod
    def weight_columns(discrete: DiscreteStep) -> list[np.ndarray]:
        """The (N, D) forcing weights and the goal-shift weights broadcast to (N, D)."""
        n, dim = discrete.weights.shape
        return [discrete.weights, np.broadcast_to(np.reshape(discrete.shift_weights, (n, -1)), (n, dim))]

    def matrices(self, kappa: float) -> Matrices:
        """(A_d, B_d) of a step over κ·dt of movement time, cached per κ value."""
        if kappa == 1.0:
            return self.unit
        cached = self._matrices.get(kappa)
        if cached is None:
            cached = self._step_matrices(kappa * self.dt)
            if len(self._matrices) < _MAX_CACHED_SPEEDS:
                self._matrices[kappa] = cached
        return cached

    def _step_matrices(self, h: float) -> Matrices:
        """e^{A h} in closed form (Putzer, as :class:`SpringDamper`) and B_d = A⁻¹(e^{A h} - I) B.

        A = [[0, 1], [-k/τ², -α/τ]], B = (0, 1/τ²); e^{Ah} = e^{μh}(c I + S (A - μI)) with
        μ = -α/(2τ), δ² = μ² - k/τ², c = cosh δh and S = sinh(δh)/δ (cos, sin for δ² < 0; 1, h at δ = 0).
        """
        tau2 = self.tau * self.tau
        mu = -0.5 * self.alpha / self.tau
        delta2 = mu * mu - self.k / tau2
        if abs(delta2) < 1e-24:
            c, S = 1.0, h
        elif delta2 > 0.0:
            delta = sqrt(delta2)
            c, S = cosh(delta * h), sinh(delta * h) / delta
        else:
            omega = sqrt(-delta2)
            c, S = cos(omega * h), sin(omega * h) / omega
        e = exp(mu * h)
        a00, a01 = e * (c - mu * S), e * S
        a10, a11 = -e * S * self.k / tau2, e * (c + S * (-self.alpha / self.tau - mu))
        return a00, a01, a10, a11, (1.0 - a11 - self.alpha / self.tau * a01) / self.k, a01 / tau2

    def start_velocity(self, y0, goal) -> list[float]:
        """ẏ(0) (:meth:`DiscreteStep.start_velocity`)."""
        return [(self.k if free else g - y) * v for free, v, y, g in zip(self.scale_free, self.unit_velocity, y0, goal)]
