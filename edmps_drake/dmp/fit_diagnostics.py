"""What ``EDMP.fit`` made of a demonstration: its timing, and how its own reproduction follows it.

:class:`FitDiagnostics` (``EDMP.fit_diagnostics_``) reports the sampling
(median period, largest gap, irregularity, whether the fit interpolated the
samples onto a uniform grid), the holds (:mod:`edmps_drake.dmp.timing`) and
the reproduction — the rollout from the demonstrated start to the
demonstrated goal — measured against every sample: the largest distance and
angle from a sample at its time (the samples of a removed hold at the hold's
instant), the path and rotation path over the demonstration's, how far it
leaves the samples' bounding box, and how far it moves from the held pose
during a hold.

A reproduction whose path exceeds :data:`PATH_FACTOR` times the
demonstration's (and by more than 5 mm or 2°), or that leaves the samples'
bounding box by more than :data:`BOX_TOLERANCE`, has left the demonstrated
envelope: ``fit`` raises a :class:`GeneralizationWarning` naming the quantity.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from ..math import quaternion as quat
from ..trajectory import PoseTrajectory
from .timing import Sampling, rotation_steps, time_map

#: Largest reproduction path over the demonstration's before ``fit`` warns (position and rotation).
PATH_FACTOR = 1.1
#: Excess that a longer path must also exceed (m, rad): a demonstration that hardly moves
#: in a quantity does not alarm on the reproduction error alone.
_PATH_FLOOR_M, _PATH_FLOOR_RAD = 5e-3, np.radians(2.0)
#: How far the reproduction may leave the bounding box of the demonstrated positions, m.
BOX_TOLERANCE = 5e-3


@dataclass(frozen=True)
class FitDiagnostics:
    """The fit's report on one demonstration (module doc). Times in s from the first sample, SI units.

    Attributes:
        pauses: the ``EDMP.pauses`` the model was fitted with.
        period: median sample period; ``largest_gap`` the longest step, starting at ``largest_gap_at``.
        irregularity: largest |step / period - 1| (0: uniform samples).
        resampled: whether the systems were fitted on a uniform grid interpolated from the samples.
        holds: ``(K, 2)`` start and end of each hold in the demonstration's time.
        removed_time: time taken out of the timeline (``pauses="remove"``), s.
        demo_path_position, demo_path_rotation: the demonstration's path (m) and rotation path (rad).
        path_ratio_position, path_ratio_rotation: reproduction path / demonstrated path
            (NaN where the demonstration does not move in it).
        reproduction_error_position, reproduction_error_rotation: largest distance (m) and angle
            (rad) of the reproduction from a sample at the sample's time.
        box_excess: largest distance (m) of the reproduction outside the samples' bounding box.
        hold_swing_position, hold_swing_rotation: largest distance (m) and angle (rad) of the
            reproduction from the held pose during a hold (0 without holds).
    """

    pauses: str
    period: float
    largest_gap: float
    largest_gap_at: float
    irregularity: float
    resampled: bool
    holds: np.ndarray
    removed_time: float
    demo_path_position: float
    demo_path_rotation: float
    path_ratio_position: float
    path_ratio_rotation: float
    reproduction_error_position: float
    reproduction_error_rotation: float
    box_excess: float
    hold_swing_position: float
    hold_swing_rotation: float

    @property
    def n_holds(self) -> int:
        return len(self.holds)

    _SCALARS = (
        "period",
        "largest_gap",
        "largest_gap_at",
        "irregularity",
        "resampled",
        "removed_time",
        "demo_path_position",
        "demo_path_rotation",
        "path_ratio_position",
        "path_ratio_rotation",
        "reproduction_error_position",
        "reproduction_error_rotation",
        "box_excess",
        "hold_swing_position",
        "hold_swing_rotation",
    )

    def to_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """(the scalar fields ``(15,)`` in ``_SCALARS`` order, NaN kept as -1; ``holds (K, 2)``), for saving."""
        values = np.array([float(getattr(self, name)) for name in self._SCALARS])
        # Model files hold finite numbers only; every reported figure is >= 0, so -1 stands for NaN.
        return np.where(np.isnan(values), -1.0, values), np.asarray(self.holds, float).reshape(-1, 2)

    @classmethod
    def from_arrays(cls, values: np.ndarray, holds: np.ndarray, pauses: str) -> "FitDiagnostics":
        values = np.asarray(values, float).reshape(len(cls._SCALARS))
        scalars = dict(zip(cls._SCALARS, np.where(values < 0.0, np.nan, values).tolist()))
        scalars["resampled"] = bool(scalars["resampled"])
        return cls(pauses=pauses, holds=np.asarray(holds, float).reshape(-1, 2), **scalars)

    def __eq__(self, other) -> bool:
        if not isinstance(other, FitDiagnostics):
            return NotImplemented
        return all(
            np.array_equal(getattr(self, f.name), getattr(other, f.name), equal_nan=f.name != "pauses")
            for f in fields(self)
        )

    __hash__ = None  # type: ignore[assignment]  # equal by value, mutable arrays: unhashable

    # -- the warnings ----------------------------------------------------------------------------
    def envelope_message(self, n_basis: int) -> str | None:
        """Why the reproduction leaves the demonstrated envelope, or None (module doc)."""
        problems = []
        for name, ratio, demo, floor in (
            ("position path", self.path_ratio_position, self.demo_path_position, _PATH_FLOOR_M),
            ("rotation path", self.path_ratio_rotation, self.demo_path_rotation, _PATH_FLOOR_RAD),
        ):
            if ratio > PATH_FACTOR and (ratio - PATH_FACTOR) * demo > floor:
                problems.append(f"its {name} is {ratio:.2f}x the demonstration's (limit {PATH_FACTOR}x)")
        if self.box_excess > BOX_TOLERANCE:
            problems.append(
                f"it leaves the demonstrated positions' bounding box by {self.box_excess * 1e3:.1f} mm "
                f"(limit {BOX_TOLERANCE * 1e3:g} mm)"
            )
        if not problems:
            return None
        fix = (
            ", or take the demonstration's holds out (pauses='remove')"
            if self.n_holds and self.pauses == "keep"
            else ""
        )
        return (
            "the reproduction of the demonstration leaves the demonstrated envelope: "
            + "; ".join(problems)
            + f" (reproduced within {self.reproduction_error_position * 1e3:.1f} mm and "
            f"{np.degrees(self.reproduction_error_rotation):.2f}° of the samples); the {n_basis} basis "
            f"functions cannot follow the demonstration as sampled: raise n_basis{fix}"
        )

    def pause_message(self, tau: float, n_basis: int) -> str | None:
        """The holds found and what was done with them (``pauses``), or None when there are none.

        ``tau`` is the model's τ (s): the full timeline under ``"keep"``, the
        shortened one under ``"remove"``.
        """
        if not self.n_holds:
            return None
        durations = self.holds[:, 1] - self.holds[:, 0]
        listed = ", ".join(f"{d:.2g} s from t = {a:.3g} s" for (a, _), d in zip(self.holds[:4], durations[:4]))
        more = f" and {self.n_holds - 4} more" if self.n_holds > 4 else ""
        if self.pauses == "remove":
            return (
                f"the demonstration holds still in {self.n_holds} pause(s) of {durations.sum():.3g} s in all "
                f"({listed}{more}); they were taken out of the timeline (pauses='remove', the default: τ "
                f"{tau + self.removed_time:.3g} s -> {tau:.3g} s, reproduced within "
                f"{self.reproduction_error_position * 1e3:.1f} mm and "
                f"{np.degrees(self.reproduction_error_rotation):.2f}° of the moving samples); "
                "EDMP(pauses='keep') reproduces the demonstrated timing, holds included"
            )
        return (
            f"the demonstration holds still in {self.n_holds} pause(s) of {durations.sum():.3g} s in all "
            f"({listed}{more}); with pauses='keep' (time is data) the rollouts hold still there too and "
            f"the {n_basis} basis functions are spread over all {tau:.3g} s (reproduced within "
            f"{self.reproduction_error_position * 1e3:.1f} mm and "
            f"{np.degrees(self.reproduction_error_rotation):.2f}° of the samples); "
            f"EDMP(pauses='remove') takes the holds out (τ {tau:.3g} s -> {tau - durations.sum():.3g} s)"
        )


def measure(
    demo: PoseTrajectory,
    sampling: Sampling,
    pauses: str,
    resampled: bool,
    t: np.ndarray,
    position: np.ndarray,
    quaternion: np.ndarray,
) -> FitDiagnostics:
    """The :class:`FitDiagnostics` of a reproduction on the grid ``t (n,)`` (s, from 0 to τ) with
    ``position (n, 3)``, ``quaternion (n, 4)``, against the (original) demonstration ``demo``.

    The reproduction is interpolated linearly at the samples' times (on the model's
    timeline: a removed hold's samples at its instant). O(M + n).
    """
    removed = pauses == "remove" and len(sampling.holds) > 0
    holds = sampling.holds
    at = time_map(demo.t - demo.t[0], holds) if removed else demo.t - demo.t[0]
    p, q = _interpolate(t, position, quaternion, at)
    error_p = float(np.linalg.norm(p - demo.position, axis=1).max())
    error_r = float(quat.angular_distance(q, demo.quaternion).max())
    demo_path = np.linalg.norm(np.diff(demo.position, axis=0), axis=1).sum()
    demo_rotation = rotation_steps(demo.quaternion).sum()
    path = np.linalg.norm(np.diff(position, axis=0), axis=1).sum()
    rotation = rotation_steps(quaternion).sum()
    low, high = demo.position.min(axis=0), demo.position.max(axis=0)
    box = float(np.linalg.norm(np.maximum(position - high, 0.0) + np.maximum(low - position, 0.0), axis=1).max())
    swing_p, swing_r = _hold_swing(demo, holds, removed, t, position, quaternion)
    return FitDiagnostics(
        pauses,
        sampling.period,
        sampling.largest_gap,
        sampling.largest_gap_at,
        sampling.irregularity,
        resampled,
        holds.copy(),
        sampling.hold_time if removed else 0.0,
        float(demo_path),
        float(demo_rotation),
        float(path / demo_path) if demo_path > 0 else float("nan"),
        float(rotation / demo_rotation) if demo_rotation > 0 else float("nan"),
        error_p,
        error_r,
        box,
        swing_p,
        swing_r,
    )


def _interpolate(
    t: np.ndarray, position: np.ndarray, quaternion: np.ndarray, at: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Positions and (normalized linear) quaternions of the grid ``t`` at the times ``at``."""
    k = np.clip(np.searchsorted(t, at, side="right") - 1, 0, len(t) - 2)
    f = np.clip((at - t[k]) / (t[k + 1] - t[k]), 0.0, 1.0)[:, None]
    p = (1.0 - f) * position[k] + f * position[k + 1]
    q = (1.0 - f) * quaternion[k] + f * quaternion[k + 1]
    return p, q / np.linalg.norm(q, axis=1, keepdims=True)


def _hold_swing(
    demo: PoseTrajectory, holds: np.ndarray, removed: bool, t: np.ndarray, position: np.ndarray, quaternion: np.ndarray
) -> tuple[float, float]:
    """Largest distance and angle of the reproduction from the held pose during the holds (at a removed
    hold's instant)."""
    swing_p = swing_r = 0.0
    demo_t = demo.t - demo.t[0]
    for start, end in holds:
        held = int(np.searchsorted(demo_t, start))
        if removed:
            window = time_map(np.array([start]), holds)
        else:
            window = np.concatenate([[start], t[(t > start) & (t < end)], [end]])
        p, q = _interpolate(t, position, quaternion, window)
        swing_p = max(swing_p, float(np.linalg.norm(p - demo.position[held], axis=1).max()))
        swing_r = max(swing_r, float(quat.angular_distance(q, demo.quaternion[held]).max()))
    return swing_p, swing_r
