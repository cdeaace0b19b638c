"""Versioned ``.npz`` files: generic writing, reading and checking of named arrays.

Every model file holds a ``format`` tag and a ``version`` next to its arrays,
so a foreign, corrupt or newer file is rejected with a message instead of
being half read. No pickles: ``allow_pickle=False`` throughout.

Reading goes through :func:`read_npz`, which turns every way a damaged zip
can fail (``BadZipFile``, ``EOFError``, ``NotImplementedError`` for a
mangled compression field, ``zlib.error``, a bare ``.npy`` renamed ``.npz``,
...) into one ``ValueError`` naming the file. :func:`check_array_shapes`
and :func:`check_finite_arrays` then check the arrays against a schema given
by the caller (each model keeps its own next to its class: ``dmp/_schema.py``,
``learning/_schema.py``), so a damaged or hand-edited file fails on load, not
deep inside numpy later.
"""

from __future__ import annotations

import struct
import zipfile
import zlib
from pathlib import Path

import numpy as np

from ._atomic import atomic_open

#: Everything numpy's and zipfile's readers raise for a damaged archive. KeyError:
#: a member listed in the directory but missing; RuntimeError: encrypted members;
#: NotImplementedError: an unknown compression method; struct.error / zlib.error:
#: truncated headers or compressed data.
_READ_ERRORS = (
    zipfile.BadZipFile,
    zipfile.LargeZipFile,
    ValueError,
    OSError,
    EOFError,
    KeyError,
    RuntimeError,
    NotImplementedError,
    struct.error,
    zlib.error,
    TypeError,
)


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
        return ValueError(
            f"{path} is not a readable {what} file ({type(error).__name__}: {error}); it is "
            f"damaged or truncated, or was not written by {writer}; write it again"
        )

    try:
        data = np.load(path, allow_pickle=False)
    except _READ_ERRORS as error:
        raise damaged(error) from error
    if not isinstance(data, np.lib.npyio.NpzFile):  # a bare .npy array
        raise ValueError(
            f"{path} holds a single array, not a readable {what} file (an .npz archive); was it written by {writer}?"
        )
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
        raise ValueError(
            f"{source} was written by an older edmps_drake (file version {found} of {tag!r}; this "
            f"one reads version {version}, whose models differ): fit the model again from its "
            "demonstrations and save it"
        )
    if found != version:
        raise ValueError(
            f"{source} has file version {found} of {tag!r}, newer than this edmps_drake reads "
            f"({version}); upgrade edmps_drake"
        )


def check_finite_arrays(contents: dict, source: str) -> None:
    """Every numeric array of ``contents`` is finite; ``ValueError`` naming ``source`` and the key otherwise."""
    for key, value in contents.items():
        value = np.asarray(value)
        if value.dtype.kind in "fc" and not np.all(np.isfinite(value)):
            raise ValueError(
                f"{source} is a corrupt model file: array {key!r} holds NaN or infinite values; "
                "write the file again from a fitted model"
            )
        if value.dtype.kind == "c":
            raise ValueError(
                f"{source} is a corrupt model file: array {key!r} has the complex dtype "
                f"{value.dtype}; model arrays are real: write the file again from a fitted model"
            )
        if value.dtype.kind not in "fiub" and not (value.dtype.kind == "U" and value.ndim == 0):
            raise ValueError(
                f"{source} is a corrupt model file: array {key!r} has dtype {value.dtype}, expected numbers"
            )


def check_array_shapes(
    contents: dict, source: str, shapes: dict[str, tuple | list], key_name=lambda key: key.rpartition(".")
) -> list[tuple[str, str, np.ndarray]]:
    """Checks the arrays of ``contents`` against ``shapes``, by the attribute name of each key.

    Args:
        contents: the arrays by key.
        source: file or argument name for the message.
        shapes: expected shape per attribute name: a tuple of ints (fixed sizes)
            and letters (sizes that must agree within one prefix), ending in
            ``"..."`` for any further axes; a list gives alternatives.
        key_name: key -> (prefix, separator, attribute name); by default the
            prefix is what stands before the last ".".

    Returns the ``(key, name, array)`` checked (numeric keys whose name is in
    ``shapes``), for the caller's checks of their values. ``ValueError``
    naming ``source``, the key, its shape and the expected one.
    """
    sizes: dict[tuple[str, str], tuple[int, str]] = {}
    checked = []
    for key, value in contents.items():
        prefix, _, name = key_name(key)
        expected = shapes.get(name)
        value = np.asarray(value)
        if expected is None or value.dtype.kind == "U":
            continue
        _check_shape(source, key, prefix, value.shape, expected, sizes)
        checked.append((key, name, value))
    return checked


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
    raise ValueError(
        f"{source} is a corrupt model file: {key!r} has shape {shape}, expected "
        f"{' or '.join(_describe(a) for a in alternatives)}; {problems[0]}"
    )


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
