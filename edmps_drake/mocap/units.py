"""Are these positions in metres? A plausibility check every demonstration loader makes.

A hand reach spans well under a metre and moves at most a few metres per
second (the VICON UE-ADL recordings: at most 0.6 m from the lab origin,
1.3 m/s). A file in millimetres labelled as metres (a pose CSV exported in
mm, a Vicon units line edited to ``m``) loads 1000 times too large: learning
then "succeeds" with a 0.9 m position spread, and the failure shows up far
away (gap filling blames a gap, the pick-up finds a bottle off the table).
Here the loaded positions are checked against :data:`MAX_EXTENT_M` (the
extent of all positions, robust to where the lab's origin is) and
:data:`MAX_SPEED_M_PER_S`, and the unit that would make them plausible is named.
"""

from __future__ import annotations

import numpy as np

#: Length units a loader takes, as metres per unit.
LENGTH_UNITS = {"m": 1.0, "cm": 1e-2, "mm": 1e-3}
#: Largest extent (m) of a recording's positions (per axis, 1st to 99th percentile): a room, not a reach.
MAX_EXTENT_M = 5.0
#: Largest typical speed (m/s, 95th percentile over frames) of a recorded point: far beyond a hand.
MAX_SPEED_M_PER_S = 10.0
#: What the unit guess aims at: the extent and 95th-percentile speed of a reach recording (UE-ADL:
#: about 0.5 m across all markers, 0.25-0.35 m/s).
TYPICAL_EXTENT_M = 0.5
TYPICAL_SPEED_M_PER_S = 0.3


def unit_scale(units: str, name: str = "units") -> float:
    """Metres per unit of ``units`` (``'m'``, ``'cm'``, ``'mm'``); ``ValueError`` naming ``name`` otherwise."""
    if not isinstance(units, str) or units not in LENGTH_UNITS:
        raise ValueError(f"{name} must be one of {sorted(LENGTH_UNITS)}; got {units!r}")
    return LENGTH_UNITS[units]


def check_plausible_units(source: str, t: np.ndarray, positions: np.ndarray, units: str) -> None:
    """``ValueError`` naming ``source`` if ``positions`` (``(M, 3)`` or ``(M, L, 3)``, m, read as ``units``)
    span more than a room or move faster than a hand can; NaN (gaps) are ignored. O(M L)."""
    points = np.asarray(positions, dtype=float).reshape(len(t), -1, 3)
    finite = points[np.all(np.isfinite(points), axis=-1)]
    if len(finite) < 2:
        return
    extent = float(np.max(np.percentile(finite, 99, axis=0) - np.percentile(finite, 1, axis=0)))
    if extent > MAX_EXTENT_M:
        raise ValueError(
            f"{source}: the positions span {extent:.4g} m when read as {units!r}, more than any "
            f"recording of a reach ({MAX_EXTENT_M:g} m); {_guess(extent, TYPICAL_EXTENT_M, units)}"
        )
    steps = np.linalg.norm(np.diff(points, axis=0), axis=-1) / np.diff(t)[:, None]
    steps = steps[np.isfinite(steps)]
    if len(steps):
        speed = float(np.percentile(steps, 95))
        if speed > MAX_SPEED_M_PER_S:
            raise ValueError(
                f"{source}: the points move at {speed:.4g} m/s (95th percentile) when read as "
                f"{units!r} over the file's times, faster than a hand ({MAX_SPEED_M_PER_S:g} m/s); "
                f"{_guess(speed, TYPICAL_SPEED_M_PER_S, units)}, or the times are not in seconds "
                "(check the frame rate / the t column)"
            )


def _guess(value: float, typical: float, units: str) -> str:
    """'these look like millimetres; pass units='mm'' for the smaller unit that brings ``value`` nearest
    (in ratio) to ``typical``."""
    here = LENGTH_UNITS[units]
    smaller = {name: scale for name, scale in LENGTH_UNITS.items() if scale < here}
    if not smaller:
        return "check the file's length unit"
    name = min(smaller, key=lambda unit: abs(np.log(value * smaller[unit] / here / typical)))
    word = {"cm": "centimetres", "mm": "millimetres"}[name]
    return f"these look like {word}; pass units={name!r} (edmps-drake learn --units {name})"
