"""Input checks shared by the public API.

Every check raises ``ValueError`` whose message names the argument and says
how to fix it, so that bad input never turns into a silent NaN downstream.
"""

from __future__ import annotations

import numpy as np

#: Largest deviation of a quaternion's norm from 1 that is repaired by
#: normalization; anything further away is rejected as not a rotation.
QUATERNION_NORM_TOLERANCE = 1e-3


def as_float_array(
    name: str, value, trailing_shape: tuple[int, ...] = (), min_ndim: int | None = None, ndim: int | None = None
) -> np.ndarray:
    """Converts ``value`` to a finite float array whose last axes are ``trailing_shape``."""
    if np.iscomplexobj(value):
        # asarray(dtype=float) would drop the imaginary part with only a ComplexWarning.
        raise ValueError(
            f"{name} must hold real numbers; got complex values (dtype "
            f"{np.asarray(value).dtype}); pass the real part (np.real) if the imaginary one is noise"
        )
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name} must be numeric array-like; got {type(value).__name__}") from error
    n_trailing = len(trailing_shape)
    if ndim is not None and array.ndim != ndim:
        raise ValueError(
            f"{name} must have {ndim} dimension(s) with trailing shape {trailing_shape}; got shape {array.shape}"
        )
    if min_ndim is not None and array.ndim < min_ndim:
        raise ValueError(f"{name} must have at least {min_ndim} dimension(s); got shape {array.shape}")
    if n_trailing and (array.ndim < n_trailing or array.shape[array.ndim - n_trailing :] != trailing_shape):
        raise ValueError(f"{name} must have trailing shape {trailing_shape}; got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        bad = np.argwhere(~np.isfinite(array))[0]
        raise ValueError(
            f"{name} contains NaN or infinite values (first at index {tuple(bad)}); fill or remove those samples first"
        )
    return array


def as_unit_quaternions(name: str, value, tolerance: float = QUATERNION_NORM_TOLERANCE) -> np.ndarray:
    """Checks scalar-first quaternions ``(..., 4)`` and normalizes them.

    Norms within ``tolerance`` of 1 are normalized (rounding from file formats
    and float32 sources); any other norm is rejected, because it means the
    data is not a rotation at all (wrong column order, a position, zeros).
    """
    q = as_float_array(name, value, (4,))
    norms = np.linalg.norm(q, axis=-1)
    bad = np.abs(norms - 1.0) > tolerance
    if np.any(bad):
        index = tuple(np.argwhere(bad)[0]) if q.ndim > 1 else ()
        raise ValueError(
            f"{name} must hold unit quaternions [w, x, y, z] (|q| within {tolerance} of 1); "
            f"found norm {norms[index] if index else float(norms):.6g} at index {index}; "
            "normalize with q / np.linalg.norm(q, axis=-1, keepdims=True) if the data is a "
            "rotation, or check the column order"
        )
    return q / norms[..., None]


def as_pose(name: str, pose, default=None) -> tuple[np.ndarray, np.ndarray]:
    """Checks a pose ``(position (3,) m, unit quaternion (4,) [w, x, y, z])``; None gives ``default``."""
    if pose is None:
        if default is None:
            raise ValueError(f"{name} is required: a pair (position (3,), quaternion (4,))")
        pose = default
    try:
        position, quaternion = pose
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name} must be a pair (position (3,), quaternion (4,)); got {pose!r}") from error
    return (
        as_float_array(f"{name} position", position, (3,), ndim=1),
        as_unit_quaternions(f"{name} quaternion", as_float_array(f"{name} quaternion", quaternion, (4,), ndim=1)),
    )


def as_unit_vectors(name: str, value, tolerance: float = 1e-6) -> np.ndarray:
    """Checks vectors ``(..., 3)`` on the unit sphere, normalizing within ``tolerance``."""
    v = as_float_array(name, value, (3,))
    norms = np.linalg.norm(v, axis=-1)
    if np.any(np.abs(norms - 1.0) > tolerance):
        raise ValueError(
            f"{name} must hold unit vectors (|v| within {tolerance} of 1); got norms in "
            f"[{norms.min():.6g}, {norms.max():.6g}]; normalize them first"
        )
    return v / norms[..., None]


def check_positive(name: str, value: float) -> float:
    """Returns ``value`` as a float after checking it is finite and > 0."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite positive number; got {value!r}") from None
    if not np.isfinite(number) or number <= 0.0:
        raise ValueError(f"{name} must be a finite positive number; got {value!r}")
    return number


def as_sample_times(name: str, value, min_samples: int = 2) -> np.ndarray:
    """Checks sample times ``(M,)`` in s: finite, strictly increasing, at least ``min_samples``."""
    t = as_float_array(name, value, ndim=1)
    if len(t) < min_samples:
        raise ValueError(f"{name} needs at least {min_samples} samples; got {len(t)}")
    steps = np.diff(t)
    if np.any(steps <= 0.0):
        k = int(np.argmax(steps <= 0.0))
        raise ValueError(
            f"{name} must be strictly increasing; {name}[{k + 1}] = {t[k + 1]} follows "
            f"{name}[{k}] = {t[k]}; sort the samples and drop duplicates"
        )
    return t


# -- scalars ------------------------------------------------------------------
#: Shortest movement duration accepted, s: τ² appears in denominators.
MIN_DURATION = 1e-6


def _is_real_number(value) -> bool:
    # Strings ("5") and booleans are refused rather than coerced: a string in a
    # parameter is a mistake (a value read from a file unparsed) and True == 1.
    if isinstance(value, np.ndarray) and value.ndim == 0:  # a 0-d array from numpy arithmetic
        return value.dtype.kind in "iuf"
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))


def check_real(
    name: str,
    value,
    minimum: float | None = None,
    maximum: float | None = None,
    strict_minimum: bool = False,
    hint: str = "",
) -> float:
    """``value`` as a float after checking it is a finite real number within [minimum, maximum].

    ``strict_minimum`` makes the lower bound exclusive. Strings and booleans
    are refused (``ValueError`` naming ``name``).
    """
    if minimum == 0.0:
        what = f"{name} must be a {'positive' if strict_minimum else 'non-negative'} finite number"
    else:
        what = f"{name} must be a finite number" + (
            f" {'>' if strict_minimum else '>='} {minimum:g}" if minimum is not None else ""
        )
    if maximum is not None:
        what += f" of at most {maximum:g}"
    if not _is_real_number(value):
        raise ValueError(f"{what}; got {value!r} ({type(value).__name__}){'; ' + hint if hint else ''}")
    number = float(value)
    if (
        not np.isfinite(number)
        or (minimum is not None and (number < minimum or strict_minimum and number == minimum))
        or (maximum is not None and number > maximum)
    ):
        raise ValueError(f"{what}; got {value!r}{'; ' + hint if hint else ''}")
    return number


def check_integer(name: str, value, minimum: int) -> int:
    """``value`` as an int after checking it is an integer (or integral float, not a bool or str) >= ``minimum``."""
    integral = _is_real_number(value) and np.isfinite(value) and float(value).is_integer()
    if not integral or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}; got {value!r} ({type(value).__name__})")
    return int(value)


def check_bool(name: str, value) -> bool:
    """``value`` after checking it is a bool: ``"no"`` must not silently count as True."""
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False; got {value!r} ({type(value).__name__})")
    return bool(value)


def check_choice(name: str, value, choices: tuple) -> str:
    """``value`` after checking it is one of ``choices``."""
    if not isinstance(value, str) or value not in choices:
        raise ValueError(f"{name} must be one of {choices}; got {value!r}")
    return value


def check_time_grid(duration, dt, settle_time) -> None:
    """Arguments of ``EDMP.generalize``: ``duration`` and ``dt`` None or > 0, ``settle_time`` >= 0 (s)."""
    if duration is not None:
        check_real(
            "duration", duration, MIN_DURATION, hint="the movement duration τ in s, or None for the demonstrated one"
        )
    if dt is not None:
        check_real("dt", dt, 0.0, strict_minimum=True, hint="the sample period in s, or None")
    check_real("settle_time", settle_time, 0.0, hint="extra seconds after τ; 0 for none")
