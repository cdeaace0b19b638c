"""The saved-array schema of an EDMP file (``EDMP.save``): which arrays, of what shapes and values.

The on-disk format (``edmps_drake.EDMP``, version 3) is unchanged; the generic
reading and shape matching are :mod:`edmps_drake._npz`'s.
"""

from __future__ import annotations

import json

import numpy as np

from .._npz import check_array_shapes, check_finite_arrays
from .parameters import check_edmp_params

#: Expected shapes of the fitted arrays of a DMP system, by attribute name (the
#: part of the key after the last "."). Letters are sizes that must agree within
#: one system (the key's prefix): N basis functions, D dimensions; "..." allows
#: any further axes; a list gives alternatives. Keys not listed are only checked to be finite.
EDMP_ARRAY_SHAPES: dict[str, tuple | list] = {
    "tau_": (),
    "dt_": (),
    "r0_": (),
    "start_quaternion_": (4,),
    "goal_quaternion_": (4,),
    "reference_quaternion_": (4,),
    "y0_": ("D",),
    "yd0_": ("D",),
    "yd_end_": ("D",),
    "goal_": ("D",),
    "start_": ("D",),
    "scale_free_": ("D",),
    "envelope_": (6,),
    "fit_diagnostics_": (15,),
    "holds_": ("K", 2),
    "b1_": (3,),
    "b2_": (3,),
    "centres_": ("N",),
    "widths_": ("N",),
    "weights_": [("N", "D"), ("N",)],
    "direction_weights_": ("N",),
    "times_": ("M",),
    "axes_": ("M", 3),
}
#: Attributes that must be > 0 (durations and sample periods, divided by).
_POSITIVE = ("tau_", "dt_", "widths_")
_UNIT_NORM = ("start_quaternion_", "goal_quaternion_", "reference_quaternion_", "b1_", "b2_")
#: Longest movement duration τ (s) a model file may hold: a rollout of a longer one asks for
#: gigabytes at any usable dt (1e308 s loaded, then failed in generalize).
MAX_MODEL_DURATION = 1e5


def check_fitted_arrays(contents: dict, source: str) -> None:
    """Checks the shapes (:data:`EDMP_ARRAY_SHAPES`), values and finiteness of an EDMP's saved arrays.

    Args:
        contents: the arrays by key, e.g. ``"position_.weights_"``; a key's
            prefix (up to its last ".") names the system whose sizes must agree.
        source: file or argument name for the message.

    Raises ``ValueError`` naming ``source``, the key, its shape and the
    expected one. O(number of arrays) plus one pass over the data.
    """
    check_finite_arrays(contents, source)
    if "params" in contents:
        _check_params_entry(contents["params"], source)
    for key, name, value in check_array_shapes(contents, source, EDMP_ARRAY_SHAPES):
        if name in _POSITIVE and np.any(value <= 0):
            raise ValueError(f"{source} is a corrupt model file: {key!r} must be > 0; got {value.min()}")
        if name == "tau_" and float(value) > MAX_MODEL_DURATION:
            raise ValueError(
                f"{source} is a corrupt model file: {key!r} = {float(value):g} s, longer than any "
                f"movement ({MAX_MODEL_DURATION:g} s, about a day, at most); write the file again from a "
                "fitted model"
            )
        if name in _UNIT_NORM and abs(float(np.linalg.norm(value)) - 1.0) > 1e-6:
            raise ValueError(
                f"{source} is a corrupt model file: {key!r} must be a unit vector; "
                f"its norm is {np.linalg.norm(value):.6g}"
            )


def _check_params_entry(entry, source: str) -> None:
    """The constructor arguments saved as JSON in ``params`` pass the same checks as ``EDMP.fit``'s."""
    try:
        params = json.loads(str(entry))
    except json.JSONDecodeError as error:
        raise ValueError(f"{source} is a corrupt model file: its 'params' entry is not JSON ({error})") from None
    if not isinstance(params, dict):
        raise ValueError(f"{source} is a corrupt model file: its 'params' entry is not a JSON object")
    try:
        check_edmp_params(params)
    except ValueError as error:
        raise ValueError(f"{source} is a corrupt model file: its parameters are invalid: {error}") from None
