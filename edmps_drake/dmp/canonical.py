"""Canonical system (paper Eq. 17), its inverse (phase -> time) and the gate that ends the forcing at t = τ."""

from __future__ import annotations

import math

import numpy as np

#: Default decay rate of the phase: s(τ) = exp(-4) ≈ 0.018.
DEFAULT_ALPHA_S = 4.0


def phase(t: np.ndarray, tau: float, alpha_s: float = DEFAULT_ALPHA_S) -> np.ndarray:
    """Phase s(t) = exp(-α_s t / τ), the solution of τ ṡ = -α_s s with s(0) = 1."""
    return np.exp(-alpha_s * np.asarray(t, dtype=float) / tau)


#: Smallest phase :func:`phase_time` takes the logarithm of (a stopped or underflowed phase stays finite).
PHASE_MIN = 1e-300


def phase_time(s, tau: float, alpha_s: float = DEFAULT_ALPHA_S):
    """Time t (s) at which the undisturbed phase equals s: t = -τ ln(s) / α_s, the inverse of :func:`phase`.

    ``s`` a float (returns a float: the per-step path of the steppers and Drake systems) or an array;
    values below :data:`PHASE_MIN` are taken as it. With ``tau = 1`` this is the normalized time u = t/τ.
    """
    if isinstance(s, (float, int)):
        return -tau * math.log(max(s, PHASE_MIN)) / alpha_s
    return -tau * np.log(np.maximum(s, PHASE_MIN)) / alpha_s


def gate(s: np.ndarray, alpha_s: float = DEFAULT_ALPHA_S) -> np.ndarray:
    """Forcing gate, 1 at s = 1 and exactly 0 from s(τ) = exp(-α_s) on.

    Gating by s alone (Eq. 15) leaves the forcing at s(τ) ≈ 2 % of its scale
    when the movement should be over, and the spring-damper then drifts by
    tenths of a millimetre after τ. This gate is linear in s, so it keeps the
    shape of s-gating while vanishing at τ.
    """
    s_end = np.exp(-alpha_s)
    return np.clip((np.asarray(s, dtype=float) - s_end) / (1.0 - s_end), 0.0, 1.0)
