"""Exact discretization of the DMP spring-damper τ² z̈ + α τ ż + α β z = u(t).

z = y - g is the distance to the goal. On a uniform grid t_k = k·dt the input
is held over each step at its midpoint value u(t_k + dt/2) (second order in
dt), and the state follows the exact recurrence x_{k+1} = A_d x_k + B_d u_k.
The whole trajectory is then linear in the initial state and the input, so
instead of stepping in Python it is evaluated at once: the free motion in
closed form and the forced motion by an IIR filter (``scipy.signal.lfilter``)
over all input columns. The Drake systems step the same recurrence, which is
why they produce the same numbers.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.signal import lfilter


@dataclass(frozen=True)
class SpringDamper:
    """The second-order system of one transformation system on one time grid.

    Attributes:
        alpha: damping gain α (1/s·τ); β = ``beta``; τ = ``tau`` (s); dt (s).
    """

    alpha: float
    beta: float
    tau: float
    dt: float

    @cached_property
    def continuous_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """A (2, 2) and B (2,) of ẋ = A x + B u with x = (z, ż)."""
        tau2 = self.tau**2
        A = np.array([[0.0, 1.0], [-self.alpha * self.beta / tau2, -self.alpha / self.tau]])
        B = np.array([0.0, 1.0 / tau2])
        return A, B

    @cached_property
    def discrete_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """A_d (2, 2) and B_d (2,) of the zero-order-hold recurrence over ``dt``."""
        A, B = self.continuous_matrices
        Ad = _expm_2x2(A, np.array([self.dt]))[0]
        # ∫_0^dt e^{Aσ} dσ B = A⁻¹ (e^{A dt} - I) B; A is invertible because αβ > 0.
        return Ad, np.linalg.solve(A, (Ad - np.eye(2)) @ B)

    def step(self, state: np.ndarray, u: np.ndarray) -> np.ndarray:
        """One step of the recurrence: ``state (..., 2)`` = (z, ż), input ``u (...)``."""
        Ad, Bd = self.discrete_matrices
        return state @ Ad.T + u[..., None] * Bd

    def free_response(self, n_steps: int) -> np.ndarray:
        """Φ ``(n_steps, 2, 2)`` with x_k = Φ_k x_0 for zero input (Φ_k = A_d^k)."""
        A, _ = self.continuous_matrices
        return _expm_2x2(A, np.arange(n_steps) * self.dt)

    @cached_property
    def _filter(self) -> tuple[np.ndarray, np.ndarray]:
        """Numerators ``(2, 3)`` (for z and ż) and denominator ``(3,)`` of the recurrence's transfer functions.

        C (zI - A_d)⁻¹ B_d in closed form for the 2×2 system (what
        ``scipy.signal.ss2tf`` computes, without its generic overhead).
        """
        (a00, a01), (a10, a11) = self.discrete_matrices[0]
        b0, b1 = self.discrete_matrices[1]
        numerators = np.array([[0.0, b0, a01 * b1 - a11 * b0], [0.0, b1, a10 * b0 - a00 * b1]])
        return numerators, np.array([1.0, -(a00 + a11), a00 * a11 - a01 * a10])

    def forced_response(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """z and ż ``(n_steps, K)`` from x_0 = 0 for input columns ``u (n_steps, K)``.

        u[k] is the input held over [t_k, t_{k+1}); x_0 = 0 at t_0.
        """
        b, a = self._filter
        z = lfilter(b[0], a, u, axis=0)
        zdot = lfilter(b[1], a, u, axis=0)
        return z, zdot


def _expm_2x2(A: np.ndarray, t: np.ndarray) -> np.ndarray:
    """e^{A t} ``(len(t), 2, 2)`` in closed form (Putzer): e^{μt}(cosh(δt) I + sinh(δt)/δ (A - μI)).

    μ = tr(A)/2, δ² = μ² - det(A); δ is imaginary for an underdamped system and
    0 for a critically damped one, where sinh(δt)/δ → t.
    """
    mu = 0.5 * np.trace(A)
    delta = np.sqrt(complex(mu**2 - np.linalg.det(A)))
    x = delta * t
    sinhc = t if abs(delta) < 1e-12 else np.sinh(x) / delta
    E = np.exp(mu * t)[:, None, None] * (
        np.cosh(x)[:, None, None] * np.eye(2) + np.asarray(sinhc)[:, None, None] * (A - mu * np.eye(2))
    )
    return E.real
