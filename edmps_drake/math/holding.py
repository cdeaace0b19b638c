"""Filling the samples of a sequence where a quantity is undefined."""

from __future__ import annotations

import numpy as np


def hold_last_defined(defined: np.ndarray) -> np.ndarray:
    """Indices ``(..., M)`` along the last axis that replace each undefined sample by the last defined one.

    Samples before the first defined one take the first defined one. ``defined``
    is a boolean ``(..., M)`` with at least one True per sequence (the callers
    raise their own error otherwise, since only they know what the quantity is).
    """
    defined = np.asarray(defined, dtype=bool)
    index = np.maximum.accumulate(np.where(defined, np.arange(defined.shape[-1]), -1), axis=-1)
    return np.where(index < 0, np.argmax(defined, axis=-1)[..., None], index)
