"""Variable impedance schedule from the covariance of the demonstrations (paper Eq. 27).

Where the demonstrations agree (small covariance) the robot should track
stiffly; where they disagree it may comply.  Given the 6x6 covariance ``S(s)``
of the pose ``[position (m), rotation vector (rad)]`` over a phase grid, this
module produces per-axis diagonal stiffness for the translational and
rotational parts of a Cartesian impedance controller, and a nominal damping
for an assumed point mass (``d`` below). The pick-up's controller does not use
that damping: it makes its own critical for the arm's task-space inertia Λ(q).

Rule (per block b in {translation: rows 0-2, rotation: rows 3-5})::

    p_b,j(s) = 1 / S_jj(s)                         axis precision, j in block b
    k_b,j(s) = k_min,b + (k_max,b - k_min,b)
               * (p_b,j(s) - min p_b) / (max p_b - min p_b)
    d_b,j(s) = 2 * zeta * sqrt(k_b,j(s) * m_b)     critical damping for zeta = 1

where ``min p_b`` / ``max p_b`` are taken over the whole schedule *and* the
three axes of the block, so the least variable axis/phase of the block gets
``k_max`` and the most variable one ``k_min``.

Why the diagonal of ``S`` and not of ``S^-1``: the controller applies a
diagonal stiffness along each task axis, so what matters is how much each
axis varies across the demonstrations, i.e. the marginal variance ``S_jj``.
The diagonal of the block inverse is a *conditional* precision (given the
other two axes) and blows up for correlated axes, e.g. demonstrations that
spread along a diagonal direction would look certain along every axis.  The
marginal rule is also strictly monotone: a larger variance never gives a
larger stiffness.  Normalising per block (not per axis) keeps an axis that is
uncertain over the whole movement compliant over the whole movement.

Linear in precision (``stiffness ~ S^-1``) follows Eq. 27; note it puts the
high stiffness only where the variance is close to its minimum (twice the
minimum variance already gives about the midpoint).

What the covariance should measure: the demonstrations' spread. The GMR
covariance (Eq. 26) also holds the mixture's own approximation error, since
each Gaussian is linear in its input: five identical copies of the built-in
reach still give a position std of 1.3-11 mm with 5 components. The
learning stage therefore passes the demonstrations' own covariance
(``edmps_drake.learning.spread``), which for identical copies is its floor,
0.1 mm; the GMR's covariance can still be mapped with
:func:`stiffness_schedule_from_gmr`.

Where the schedule is stiff: with the demonstrations merged relative to where
each one ends (the object), their spread vanishes at the grasp and grows
towards the start, so the schedule is softest at the start and stiffest at
the grasp. Being linear in precision, it stays near ``k_min`` until the
variance approaches its minimum: on the built-in demonstrations it is at
200-213 N/m over the first 80 % of the reach, 534 N/m on average over the
last tenth and 532-1000 N/m (per axis) at the grasp (the experiments' Fig. 6
sets beside it the paper's input to the same rule, the GMR covariance of
Eq. 26 with 5 components, whose precision varies by a factor ~30 instead of
~6000 and which leaves k_min over the second half). Orientations are not
turned onto a common end orientation (see ``edmps_drake.learning.demonstrations``):
the rotational schedule follows their spread as angles from the mean
orientation (``edmps_drake.learning.spread``), so it is stiffest at the grasp
when the demonstrations agree there and at ``k_min`` where they start
apart (tens of degrees: a precision hundreds of times below the grasp's).

Degenerate case: if the precision of a block is constant over the schedule
(relative spread <= 1e-9, e.g. a covariance at its floor everywhere), there
is no evidence of uncertainty anywhere and the whole block gets ``k_max``
(no division by zero).

Ordering of 6-vectors: rotational first, then translational, like Drake's
``SpatialVelocity`` ``[w; v]`` and ``SpatialForce`` ``[tau; f]``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:  # pragma: no cover
    from edmps_drake.learning.gmr import GaussianMixtureRegression

__all__ = [
    "StiffnessSchedule",
    "stiffness_schedule_from_covariance",
    "stiffness_schedule_from_gmr",
]

#: Relative spread of the precision below which a block is treated as constant.
_DEGENERATE_RTOL = 1e-9


def _float_array(value: ArrayLike, name: str) -> NDArray[np.float64]:
    try:
        arr = np.array(value, dtype=np.float64)  # copy: the schedule owns its data
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a real numeric array ({exc}).") from exc
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or infinite values; pass finite values only.")
    return arr


def _check_phase(phase: NDArray[np.float64], name: str = "phase") -> None:
    if phase.ndim != 1 or phase.size < 1:
        raise ValueError(f"{name} must have shape (M,) with M >= 1, got shape {phase.shape}.")
    if phase.size > 1:
        step = np.diff(phase)
        if not (np.all(step > 0) or np.all(step < 0)):
            raise ValueError(
                f"{name} must be strictly monotonic (increasing or decreasing, no repeats); "
                "sort the schedule and drop duplicate phases."
            )


@dataclass(frozen=True, eq=False)
class StiffnessSchedule:
    """Diagonal Cartesian stiffness and damping over the phase.

    Attributes
    ----------
    phase : ndarray of shape (M,)
        Phase values ``s`` (dimensionless), strictly monotonic (either direction;
        DMP phases usually run from 1 down to 0).
    translational_stiffness : ndarray of shape (M, 3)
        Diagonal translational stiffness along x, y, z, N/m.
    rotational_stiffness : ndarray of shape (M, 3)
        Diagonal rotational stiffness about x, y, z, N*m/rad.
    translational_damping : ndarray of shape (M, 3)
        Diagonal translational damping, N*s/m.
    rotational_damping : ndarray of shape (M, 3)
        Diagonal rotational damping, N*m*s/rad.
    """

    phase: NDArray[np.float64]
    translational_stiffness: NDArray[np.float64]
    rotational_stiffness: NDArray[np.float64]
    translational_damping: NDArray[np.float64]
    rotational_damping: NDArray[np.float64]
    _table: NDArray[np.float64] = field(init=False, repr=False, compare=False)
    _sorted_phase: NDArray[np.float64] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        phase = _float_array(self.phase, "phase")
        _check_phase(phase)
        m = phase.size
        arrays = {}
        for name in (
            "translational_stiffness",
            "rotational_stiffness",
            "translational_damping",
            "rotational_damping",
        ):
            arr = _float_array(getattr(self, name), name)
            if arr.shape != (m, 3):
                raise ValueError(f"{name} must have shape (M, 3) = ({m}, 3) to match phase, got {arr.shape}.")
            if np.any(arr < 0):
                raise ValueError(f"{name} must be non-negative.")
            arr.setflags(write=False)
            arrays[name] = arr
            object.__setattr__(self, name, arr)
        phase.setflags(write=False)
        object.__setattr__(self, "phase", phase)
        # Table in the returned 6-vector order: [k_rot, k_trans, d_rot, d_trans], ascending phase.
        table = np.hstack(
            [
                arrays["rotational_stiffness"],
                arrays["translational_stiffness"],
                arrays["rotational_damping"],
                arrays["translational_damping"],
            ]
        )
        order = np.argsort(phase)
        object.__setattr__(self, "_table", table[order])
        object.__setattr__(self, "_sorted_phase", phase[order])

    @property
    def stiffness(self) -> NDArray[np.float64]:
        """Stiffness 6-vectors ``[k_rot (N*m/rad), k_trans (N/m)]`` at ``phase``, shape (M, 6)."""
        return np.hstack([self.rotational_stiffness, self.translational_stiffness])

    @property
    def damping(self) -> NDArray[np.float64]:
        """Damping 6-vectors ``[d_rot (N*m*s/rad), d_trans (N*s/m)]`` at ``phase``, shape (M, 6)."""
        return np.hstack([self.rotational_damping, self.translational_damping])

    def at(self, s: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Piecewise-linear interpolation of stiffness and damping at phase ``s``.

        Phases outside the schedule's range are clamped to its end values.
        Damping is interpolated linearly as well; for a critically damped
        schedule this is within ``(dk/k)^2 / 32`` (relative) of the critical
        damping of the interpolated stiffness, i.e. negligible on a dense grid.

        Parameters
        ----------
        s : float or array-like of shape (Q,)
            Query phase(s), dimensionless.

        Returns
        -------
        stiffness : ndarray of shape (6,) for scalar ``s``, else (Q, 6)
            ``[k_rot_x, k_rot_y, k_rot_z, k_x, k_y, k_z]`` (N*m/rad, then N/m).
        damping : ndarray of shape (6,) for scalar ``s``, else (Q, 6)
            ``[d_rot_x, d_rot_y, d_rot_z, d_x, d_y, d_z]`` (N*m*s/rad, then N*s/m).
        """
        q = _float_array(s, "s")
        scalar = q.ndim == 0
        if q.ndim > 1:
            raise ValueError(f"s must be a scalar or have shape (Q,), got shape {q.shape}.")
        q = np.atleast_1d(q)
        ph = self._sorted_phase
        table = self._table
        if ph.size == 1:
            out = np.broadcast_to(table[0], (q.size, table.shape[1])).copy()
        else:
            qc = np.clip(q, ph[0], ph[-1])
            idx = np.clip(np.searchsorted(ph, qc, side="right") - 1, 0, ph.size - 2)
            t = ((qc - ph[idx]) / (ph[idx + 1] - ph[idx]))[:, None]
            out = table[idx] * (1.0 - t) + table[idx + 1] * t
        stiffness, damping = out[:, :6], out[:, 6:]
        if scalar:
            return stiffness[0], damping[0]
        return stiffness, damping


def _check_range(value: tuple[float, float], name: str) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a pair (k_min, k_max) of numbers, got {value!r}.") from exc
    if not (np.isfinite(lo) and np.isfinite(hi)) or lo < 0 or hi < lo:
        raise ValueError(f"{name} must satisfy 0 <= k_min <= k_max (finite), got ({lo}, {hi}).")
    return lo, hi


def _check_positive(value: float, name: str, allow_zero: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a number, got {value!r}.") from exc
    if not np.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        bound = "non-negative" if allow_zero else "positive"
        raise ValueError(f"{name} must be a finite, {bound} number, got {value!r}.")
    return v


def _map_block(variance: NDArray[np.float64], k_min: float, k_max: float) -> NDArray[np.float64]:
    """Linear map of precision ``1 / variance`` (M, 3) onto [k_min, k_max], shared over the block."""
    precision = 1.0 / variance
    p_lo = float(np.min(precision))
    p_hi = float(np.max(precision))
    spread = p_hi - p_lo
    if spread <= _DEGENERATE_RTOL * p_hi:
        return np.full_like(precision, k_max)
    k = k_min + (k_max - k_min) * ((precision - p_lo) / spread)
    return np.clip(k, k_min, k_max)  # guard rounding at the endpoints


def stiffness_schedule_from_covariance(
    phase: ArrayLike,
    covariance: ArrayLike,
    *,
    translational_stiffness_range: tuple[float, float] = (200.0, 1000.0),
    rotational_stiffness_range: tuple[float, float] = (10.0, 50.0),
    translational_mass: float = 2.0,
    rotational_inertia: float = 0.1,
    damping_ratio: float = 1.0,
) -> StiffnessSchedule:
    """Stiffness/damping schedule from the conditional pose covariance (paper Eq. 27).

    Parameters
    ----------
    phase : array-like of shape (M,)
        Phase grid ``s``, strictly monotonic.
    covariance : array-like of shape (M, 6, 6)
        Conditional covariance of ``[position (m), rotation vector (rad)]``
        at each phase, e.g. ``GaussianMixtureRegression.predict(s, return_cov=True)[1]``.
        Only the diagonal is used (see module docstring); it must be > 0.
    translational_stiffness_range : (float, float), default=(200, 1000)
        ``(k_min, k_max)`` for the translational stiffness, N/m.
    rotational_stiffness_range : (float, float), default=(10, 50)
        ``(k_min, k_max)`` for the rotational stiffness, N*m/rad.
    translational_mass : float, default=2.0
        Effective end-effector mass ``m`` assumed for the damping, kg.
    rotational_inertia : float, default=0.1
        Effective end-effector rotational inertia ``I`` assumed for the damping, kg*m^2.
    damping_ratio : float, default=1.0
        ``zeta``; ``d = 2 zeta sqrt(k m)`` (1.0 = critically damped).

    Returns
    -------
    StiffnessSchedule
    """
    ph = _float_array(phase, "phase")
    _check_phase(ph)
    cov = _float_array(covariance, "covariance")
    if cov.ndim != 3 or cov.shape[1:] != (6, 6) or cov.shape[0] != ph.size:
        raise ValueError(
            f"covariance must have shape (M, 6, 6) = ({ph.size}, 6, 6) to match phase "
            f"(position block first, rotation block last), got {cov.shape}."
        )
    variance = np.diagonal(cov, axis1=1, axis2=2)  # (M, 6)
    if np.any(variance <= 0):
        raise ValueError(
            "covariance must have a strictly positive diagonal (variances); add a "
            "covariance floor (e.g. GaussianMixtureRegression(covariance_floor=...))."
        )
    kt_min, kt_max = _check_range(translational_stiffness_range, "translational_stiffness_range")
    kr_min, kr_max = _check_range(rotational_stiffness_range, "rotational_stiffness_range")
    mass = _check_positive(translational_mass, "translational_mass")
    inertia = _check_positive(rotational_inertia, "rotational_inertia")
    zeta = _check_positive(damping_ratio, "damping_ratio", allow_zero=True)

    k_trans = _map_block(variance[:, :3], kt_min, kt_max)
    k_rot = _map_block(variance[:, 3:], kr_min, kr_max)
    return StiffnessSchedule(
        phase=ph,
        translational_stiffness=k_trans,
        rotational_stiffness=k_rot,
        translational_damping=2.0 * zeta * np.sqrt(k_trans * mass),
        rotational_damping=2.0 * zeta * np.sqrt(k_rot * inertia),
    )


def stiffness_schedule_from_gmr(
    gmr: "GaussianMixtureRegression",
    phase: ArrayLike,
    **kwargs: Any,
) -> StiffnessSchedule:
    """Convenience: query a fitted 1-input, 6-output GMR at ``phase`` (M,) and map its covariance.

    Keyword arguments are passed to :func:`stiffness_schedule_from_covariance`.
    """
    ph = _float_array(phase, "phase")
    _check_phase(ph)
    if getattr(gmr, "n_features_in_", None) != 1 or getattr(gmr, "n_outputs_", None) != 6:
        raise ValueError(
            "gmr must be a fitted GaussianMixtureRegression with a 1-D input (phase) and a "
            "6-D output (position 3 + rotation vector 3)."
        )
    _, cov = gmr.predict(ph[:, None], return_cov=True)
    return stiffness_schedule_from_covariance(ph, cov, **kwargs)
