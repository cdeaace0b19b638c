"""Versioned ``.npz`` files: how ``EDMP``, ``LearnedSkill`` and pose files are written and read.

Every model file holds a ``format`` tag and a ``version`` next to its arrays,
so a foreign, corrupt or newer file is rejected with a message instead of
being half read. No pickles: ``allow_pickle=False`` throughout.

Reading goes through :func:`read_npz`, which turns every way a damaged zip
can fail (``BadZipFile``, ``EOFError``, ``NotImplementedError`` for a
mangled compression field, ``zlib.error``, a bare ``.npy`` renamed ``.npz``,
...) into one ``ValueError`` naming the file. :func:`check_fitted_arrays`
then checks the shapes and finiteness of the arrays, so a damaged or
hand-edited file fails on load, not deep inside numpy later.
"""
from __future__ import annotations

import json
import struct
import zipfile
import zlib
from pathlib import Path

import numpy as np

from ._atomic import atomic_open
from ._validation import check_edmp_params

#: Everything numpy's and zipfile's readers raise for a damaged archive. KeyError:
#: a member listed in the directory but missing; RuntimeError: encrypted members;
#: NotImplementedError: an unknown compression method; struct.error / zlib.error:
#: truncated headers or compressed data.
_READ_ERRORS = (zipfile.BadZipFile, zipfile.LargeZipFile, ValueError, OSError, EOFError, KeyError,
                RuntimeError, NotImplementedError, struct.error, zlib.error, TypeError)


def write_npz(path, arrays: dict[str, np.ndarray]) -> None:
    """Writes ``arrays`` to ``path`` exactly as named (no ``.npz`` suffix is appended), atomically: a
    write that fails part-way (a full disk, ``ulimit -f``, Ctrl-C) leaves the previous file intact."""
    with atomic_open(path, binary=True) as stream:
        write_npz_stream(stream, arrays)


def write_npz_stream(stream, arrays: dict[str, np.ndarray]) -> None:
    """``arrays`` as an ``.npz`` archive into the open binary ``stream`` (for :func:`replace_together`)."""
    np.savez(stream, **arrays)


def read_npz(path, what: str, writer: str) -> dict[str, np.ndarray]:
    """All arrays of ``path``; ``ValueError`` naming ``what`` and ``writer`` when it is no readable npz archive.

    ``FileNotFoundError`` is passed on for a missing file (the CLI reports it
    like a ``ValueError``).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no {what} file at {path}")

    def damaged(error: BaseException) -> ValueError:
        return ValueError(f"{path} is not a readable {what} file ({type(error).__name__}: {error}); it is "
                          f"damaged or truncated, or was not written by {writer}; write it again")

    try:
        data = np.load(path, allow_pickle=False)
    except _READ_ERRORS as error:
        raise damaged(error) from error
    if not isinstance(data, np.lib.npyio.NpzFile):   # a bare .npy array
        raise ValueError(f"{path} holds a single array, not a readable {what} file (an .npz archive); "
                         f"was it written by {writer}?")
    try:
        with data:
            # Reading every member checks each one's CRC-32 too.
            return {key: data[key] for key in data.files}
    except _READ_ERRORS as error:
        raise damaged(error) from error


def check_format(contents: dict, source: str, tag: str, version: int, what: str) -> None:
    """Rejects ``contents`` whose ``format`` is not ``tag`` or whose ``version`` is not ``version``."""
    if str(contents.get("format", "")) != tag:
        raise ValueError(f"{source} is not {what} file (format tag {contents.get('format')!r}, expected {tag!r})")
    try:
        found = int(contents.get("version", -1))
    except (TypeError, ValueError):
        raise ValueError(f"{source} has an unreadable file version {contents.get('version')!r}") from None
    if found < version:
        raise ValueError(f"{source} was written by an older edmps_drake (file version {found} of {tag!r}; this "
                         f"one reads version {version}, whose models differ): fit the model again from its "
                         "demonstrations and save it")
    if found != version:
        raise ValueError(f"{source} has file version {found} of {tag!r}, newer than this edmps_drake reads "
                         f"({version}); upgrade edmps_drake")


#: Expected shapes of the fitted arrays of a DMP system, by attribute name (the
#: part of the key after the last "."). Letters are sizes that must agree within
#: one system (the key's prefix): N basis functions, D dimensions; "..." allows
#: any further axes; a list gives alternatives. Keys not listed are only checked to be finite.
EDMP_ARRAY_SHAPES: dict[str, tuple | list] = {
    "tau_": (), "dt_": (), "r0_": (),
    "start_quaternion_": (4,), "goal_quaternion_": (4,), "reference_quaternion_": (4,),
    "y0_": ("D",), "yd0_": ("D",), "yd_end_": ("D",), "goal_": ("D",), "start_": ("D",), "scale_free_": ("D",),
    "envelope_": (6,), "fit_diagnostics_": (15,), "holds_": ("K", 2),
    "b1_": (3,), "b2_": (3,),
    "centres_": ("N",), "widths_": ("N",), "weights_": [("N", "D"), ("N",)], "direction_weights_": ("N",),
    "times_": ("M",), "axes_": ("M", 3),
}
#: Attributes that must be > 0 (durations and sample periods, divided by).
_POSITIVE = ("tau_", "dt_", "widths_")
_UNIT_NORM = ("start_quaternion_", "goal_quaternion_", "reference_quaternion_", "b1_", "b2_")
#: Longest movement duration τ (s) a model file may hold: a rollout of a longer one asks for
#: gigabytes at any usable dt (1e308 s loaded, then failed in generalize).
MAX_MODEL_DURATION = 1e5
#: Stiffness a skill file may hold: (0, max] N/m and N·m/rad. Learned schedules lie within
#: translational_stiffness_range / rotational_stiffness_range (default 200-1000 N/m, 10-50 N·m/rad);
#: these caps are ten (translation) and twenty (rotation) times the default's top.
MAX_TRANSLATIONAL_STIFFNESS = 1e4
MAX_ROTATIONAL_STIFFNESS = 1e3
_SKILL_QUATERNIONS = ("reference_quaternion", "chart_quaternion", "mean.quaternion")


def check_finite_arrays(contents: dict, source: str) -> None:
    """Every numeric array of ``contents`` is finite; ``ValueError`` naming ``source`` and the key otherwise."""
    for key, value in contents.items():
        value = np.asarray(value)
        if value.dtype.kind in "fc" and not np.all(np.isfinite(value)):
            raise ValueError(f"{source} is a corrupt model file: array {key!r} holds NaN or infinite values; "
                             "write the file again from a fitted model")
        if value.dtype.kind == "c":
            raise ValueError(f"{source} is a corrupt model file: array {key!r} has the complex dtype "
                             f"{value.dtype}; model arrays are real: write the file again from a fitted model")
        if value.dtype.kind not in "fiub" and not (value.dtype.kind == "U" and value.ndim == 0):
            raise ValueError(f"{source} is a corrupt model file: array {key!r} has dtype {value.dtype}, "
                             "expected numbers")


def check_fitted_arrays(contents: dict, source: str,
                        shapes: dict[str, tuple | list] = EDMP_ARRAY_SHAPES) -> None:
    """Checks the shapes (``shapes``, by attribute name), values and finiteness of saved fitted arrays.

    Args:
        contents: the arrays by key, e.g. ``"position_.weights_"``; a key's
            prefix (up to its last ".") names the system whose sizes must agree.
        source: file or argument name for the message.
        shapes: expected shape per attribute name (see ``EDMP_ARRAY_SHAPES``).

    Raises ``ValueError`` naming ``source``, the key, its shape and the
    expected one. O(number of arrays) plus one pass over the data.
    """
    check_finite_arrays(contents, source)
    if "params" in contents:
        _check_params_entry(contents["params"], source)
    sizes: dict[tuple[str, str], tuple[int, str]] = {}
    for key, value in contents.items():
        prefix, _, name = key.rpartition(".")
        expected = shapes.get(name)
        value = np.asarray(value)
        if expected is None or value.dtype.kind == "U":
            continue
        _check_shape(source, key, prefix, value.shape, expected, sizes)
        if name in _POSITIVE and np.any(value <= 0):
            raise ValueError(f"{source} is a corrupt model file: {key!r} must be > 0; got {value.min()}")
        if name == "tau_" and float(value) > MAX_MODEL_DURATION:
            raise ValueError(f"{source} is a corrupt model file: {key!r} = {float(value):g} s, longer than any "
                             f"movement ({MAX_MODEL_DURATION:g} s, about a day, at most); write the file again from a "
                             "fitted model")
        if name in _UNIT_NORM and abs(float(np.linalg.norm(value)) - 1.0) > 1e-6:
            raise ValueError(f"{source} is a corrupt model file: {key!r} must be a unit vector; "
                             f"its norm is {np.linalg.norm(value):.6g}")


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


def _check_shape(source: str, key: str, prefix: str, shape: tuple, expected, sizes: dict) -> None:
    """Matches ``shape`` against one expected shape or a list of alternatives, binding the letter sizes."""
    alternatives = expected if isinstance(expected, list) else [expected]
    problems = []
    for alternative in alternatives:
        bound = _match(key, shape, alternative, prefix, sizes)
        if isinstance(bound, dict):
            sizes.update(bound)
            return
        problems.append(bound)
    raise ValueError(f"{source} is a corrupt model file: {key!r} has shape {shape}, expected "
                     f"{' or '.join(_describe(a) for a in alternatives)}; {problems[0]}")


def _match(key: str, shape: tuple, expected: tuple, prefix: str, sizes: dict) -> dict | str:
    """New letter bindings if ``shape`` fits ``expected``, else the reason it does not."""
    open_ended = expected[-1:] == ("...",)
    fixed = expected[:-1] if open_ended else expected
    if len(shape) < len(fixed) or (not open_ended and len(shape) != len(fixed)):
        return f"it has {len(shape)} axes"
    new: dict = {}
    for size, want in zip(shape, fixed):
        if isinstance(want, int):
            if size != want:
                return f"an axis of size {size} should be {want}"
            continue
        known = new.get((prefix, want)) or sizes.get((prefix, want))
        if known is not None and known[0] != size:
            return f"{known[1]!r} gives {want} = {known[0]}, so the arrays do not belong together"
        if known is None:
            new[(prefix, want)] = (size, key)
    return new


def _describe(expected: tuple) -> str:
    return "(" + ", ".join(str(e) for e in expected) + ("," if len(expected) == 1 else "") + ")"




#: Shapes of the mixture arrays in a skill file: K components over F = inputs + outputs features.
GMR_ARRAY_SHAPES: dict[str, tuple | list] = {"weights_": ("K",), "means_": ("K", "F"),
                                              "covariances_": ("K", "F", "F"), "n_features_in_": ()}


def check_skill_arrays(contents: dict, source: str) -> None:
    """What ``LearnedSkill.load`` reads beyond the EDMP: finite arrays, a consistent, valid mixture.

    The EDMP part (``edmp.`` keys) is checked by ``EDMP.from_arrays``; here:
    every array finite, the GMM's weights/means/covariances of one size K and
    feature count F, weights >= 0, covariances positive definite (a Cholesky
    factor exists), at least one demonstration. ``ValueError`` naming ``source``.
    """
    check_finite_arrays(contents, source)
    mixture = {key: value for key, value in contents.items() if key.startswith("gmr.") and key != "gmr.params"}
    sizes: dict = {}
    for key, value in mixture.items():
        expected = GMR_ARRAY_SHAPES.get(key[len("gmr."):])
        if expected is not None:
            _check_shape(source, key, "gmr", np.shape(value), expected, sizes)
    if "gmr.weights_" in mixture and np.any(np.asarray(mixture["gmr.weights_"]) < 0):
        raise ValueError(f"{source} is a corrupt model file: 'gmr.weights_' holds negative mixture weights")
    if "gmr.covariances_" in mixture:
        try:
            np.linalg.cholesky(np.asarray(mixture["gmr.covariances_"], dtype=float))
        except np.linalg.LinAlgError:
            raise ValueError(f"{source} is a corrupt model file: 'gmr.covariances_' are not all positive "
                             "definite") from None
    if "n_demonstrations" in contents:
        count = np.asarray(contents["n_demonstrations"])
        if count.shape != () or count.dtype.kind not in "iu" or int(count) < 1:
            raise ValueError(f"{source} is a corrupt model file: 'n_demonstrations' must be at least 1 (one "
                             f"integer); got {count!r}")
    _check_skill_meaning(contents, source)


def _check_skill_meaning(contents: dict, source: str) -> None:
    """What a skill's arrays mean, beyond their shapes: a positive definite covariance at every sample,
    stiffness within (0, max], unit quaternions. ``ValueError`` naming ``source`` and the key. O(M)."""
    if "covariance" in contents:
        covariance = np.asarray(contents["covariance"], dtype=float)
        if covariance.ndim != 3 or covariance.shape[1:] != (6, 6):
            raise ValueError(f"{source} is a corrupt model file: 'covariance' has shape {covariance.shape}, "
                             "expected (M, 6, 6)")
        if not np.allclose(covariance, np.swapaxes(covariance, 1, 2), rtol=1e-9, atol=1e-15):
            raise ValueError(f"{source} is a corrupt model file: 'covariance' is not symmetric")
        try:
            np.linalg.cholesky(covariance)
        except np.linalg.LinAlgError:
            raise ValueError(f"{source} is a corrupt model file: 'covariance' is not positive definite at every "
                             "sample (a covariance is); write the file again from a learned skill") from None
    for name, largest, unit in (("translational_stiffness", MAX_TRANSLATIONAL_STIFFNESS, "N/m"),
                                ("rotational_stiffness", MAX_ROTATIONAL_STIFFNESS, "N·m/rad")):
        key = f"stiffness.{name}"
        if key in contents:
            value = np.asarray(contents[key], dtype=float)
            if value.size and not (np.all(value > 0) and np.all(value <= largest)):
                raise ValueError(f"{source} is a corrupt model file: {key!r} must lie in (0, {largest:g}] {unit}; "
                                 f"it holds {value.min():g} to {value.max():g}; learn the skill again")
    for key in _SKILL_QUATERNIONS:
        if key in contents:
            norms = np.linalg.norm(np.asarray(contents[key], dtype=float), axis=-1)
            if np.any(np.abs(norms - 1.0) > 1e-6):
                raise ValueError(f"{source} is a corrupt model file: {key!r} must hold unit quaternions; a norm "
                                 f"of {norms.flat[np.argmax(np.abs(norms - 1.0))]:.6g} was found")
