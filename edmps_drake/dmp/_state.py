"""Saving and restoring the fitted arrays of the DMP systems (what ``EDMP.save`` writes)."""

from __future__ import annotations

import numpy as np


def fitted_arrays(system, names: tuple[str, ...]) -> dict[str, np.ndarray]:
    """The attributes ``names`` of ``system`` as arrays, by name."""
    return {name: np.asarray(getattr(system, name)) for name in names}


def restore_arrays(system, names: tuple[str, ...], state: dict) -> None:
    """Sets the attributes ``names`` from ``state`` (0-d arrays as floats); ``KeyError`` for a missing one."""
    for name in names:
        value = np.asarray(state[name])
        setattr(system, name, float(value) if value.ndim == 0 else value)


def nested(state: dict, prefix: str) -> dict:
    """The entries of ``state`` under ``prefix.``, with the prefix removed."""
    prefix = prefix + "."
    return {key[len(prefix) :]: value for key, value in state.items() if key.startswith(prefix)}
