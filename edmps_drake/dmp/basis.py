"""Radial basis functions over the phase (paper Eq. 15–16) and their weight fits."""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from .canonical import DEFAULT_ALPHA_S


def basis_centres(n_basis: int, alpha_s: float = DEFAULT_ALPHA_S) -> np.ndarray:
    """Centres ``(N,)`` in phase, evenly spaced in time over [0, τ]."""
    return np.exp(-alpha_s * np.linspace(0.0, 1.0, n_basis))


def basis_widths(centres: np.ndarray, overlap: float = 1.0) -> np.ndarray:
    """Widths ``(N,)`` from the spacing of neighbours: h_i = overlap / (c_{i+1} - c_i)².

    The last basis takes its neighbour's width; with centres evenly spaced in
    time this keeps every basis about one time step wide in its own region.
    """
    gaps = np.abs(np.diff(centres))
    gaps = np.append(gaps, gaps[-1])
    return overlap / gaps**2


def normalized_features(s: np.ndarray, centres: np.ndarray, widths: np.ndarray) -> np.ndarray:
    """ψ_i(s) / Σ_j ψ_j(s), shape ``s.shape + (N,)`` (read-only).

    Computed from log-weights shifted by their maximum so that phases far
    outside the centres (after τ) still give a finite partition of unity.
    Memoized: fitting an EDMP evaluates the same features for all its systems.
    """
    s = np.asarray(s, dtype=float)
    return _normalized_features(s.tobytes(), s.shape, centres.tobytes(), widths.tobytes())


@lru_cache(maxsize=32)
def _normalized_features(s_bytes: bytes, shape: tuple, centres_bytes: bytes, widths_bytes: bytes) -> np.ndarray:
    s = np.frombuffer(s_bytes).reshape(shape)[..., None]
    centres, widths = np.frombuffer(centres_bytes), np.frombuffer(widths_bytes)
    log_psi = -widths * (s - centres) ** 2
    log_psi -= log_psi.max(axis=-1, keepdims=True)
    psi = np.exp(log_psi)
    psi /= psi.sum(axis=-1, keepdims=True)
    psi.flags.writeable = False
    return psi


def raw_features(s: np.ndarray, centres: np.ndarray, widths: np.ndarray) -> np.ndarray:
    """Unnormalized ψ_i(s) = exp(-h_i (s - c_i)²), shape ``s.shape + (N,)``."""
    s = np.asarray(s, dtype=float)[..., None]
    return np.exp(-widths * (s - centres) ** 2)


def fit_locally_weighted(psi: np.ndarray, gate: np.ndarray, target: np.ndarray, ridge: float = 0.0) -> np.ndarray:
    """Locally weighted regression of forcing weights, one independent fit per basis.

    Model: target ≈ γ Σ_i ψ_i w_i / Σ_i ψ_i (per output column). Each basis
    solves its own weighted least squares, w_i = Σ_t ψ_i γ f / (Σ_t ψ_i γ² + ridge).

    Args:
        psi: raw basis activations ``(M, N)``.
        gate: regressor ``(M,)`` (the gate γ(s)).
        target: forcing targets ``(M, D)``, already divided by each dimension's amplitude.
        ridge: non-negative ridge term added to each denominator.

    Returns:
        weights ``(N, D)``.
    """
    numerator = psi.T @ (gate[:, None] * target)
    denominator = psi.T @ (gate * gate) + ridge
    return numerator / np.where(denominator > 0.0, denominator, 1.0)[:, None]


def fit_least_squares(features: np.ndarray, gate: np.ndarray, target: np.ndarray, ridge: float = 1e-10) -> np.ndarray:
    """Global ridge regression for the same model, all bases (and all dimensions) at once.

    Solves min_w Σ_t (γ_t φ(s_t)·w - f_t)² + λ|w|² with normalized features
    φ ``(M, N)``, gate γ ``(M,)`` and targets ``(M, D)``; λ = ridge · trace(G)/N
    is relative to the Gram matrix G, so the fit does not depend on units.
    Returns weights ``(N, D)``.
    """
    design = features * gate[:, None]
    gram = design.T @ design
    n = gram.shape[0]
    scale = np.trace(gram) / n if np.trace(gram) > 0 else 1.0
    return np.linalg.solve(gram + ridge * scale * np.eye(n), design.T @ target)


def fit_forcing_weights(
    method: str,
    s: np.ndarray,
    centres: np.ndarray,
    widths: np.ndarray,
    gate: np.ndarray,
    target: np.ndarray,
    ridge: float,
) -> np.ndarray:
    """Weights ``(N, D)`` of forcing targets ``(M, D)`` at phases ``s (M,)`` by ``method``.

    ``"lwr"``: :func:`fit_locally_weighted` on the raw activations; anything
    else (``"least_squares"``): :func:`fit_least_squares` on the normalized ones.
    """
    if method == "lwr":
        return fit_locally_weighted(raw_features(s, centres, widths), gate, target, ridge)
    return fit_least_squares(normalized_features(s, centres, widths), gate, target, ridge)
