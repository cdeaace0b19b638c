"""Atomic output files: a write that fails part-way leaves the previous file as it was.

Every output goes to a temporary file in the target's own folder (so the
final :func:`os.replace` is a rename within one file system, atomic on POSIX
and Windows), is flushed and ``fsync``-ed, and only then takes the target's
name. A full disk, a file-size limit (``ulimit -f``), Ctrl-C or a bug in the
writer while the data is written leave the previous file readable and
unchanged; the temporary file is removed.

A run folder whose files belong together (``report.json`` beside the
``meshcat.html`` of the same run) is written with :func:`replace_together`:
every file is first written in full to its temporary file; only when all of
them are, they are renamed into place one after the other (renames write no
data, so they do not fail for lack of space), and the files of the set that
this run does not produce are removed, so an old page never stays beside a
new report. The set's first file (its index, ``report.json``) is removed
before and renamed last, so even a process killed between two renames leaves
no index beside another run's files.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path
from typing import IO, Callable, Iterator, Mapping

__all__ = ["atomic_open", "write_text", "write_bytes", "replace_together"]

#: Prefix of the temporary files (hidden, and recognizably ours if a killed process leaves one).
TEMP_PREFIX = ".edmps-tmp-"


def _temporary(path: Path, binary: bool) -> tuple[IO, Path]:
    handle, name = tempfile.mkstemp(prefix=f"{TEMP_PREFIX}{path.name}.", dir=path.parent)
    mode = "wb" if binary else "w"
    return os.fdopen(handle, mode, **({} if binary else {"encoding": "utf-8", "newline": ""})), Path(name)


def _finish(stream: IO) -> None:
    stream.flush()
    os.fsync(stream.fileno())


def _keep_mode(temporary: Path, target: Path) -> None:
    """The new file gets the old one's permissions (mkstemp makes 0600), or the umask's default."""
    try:
        mode = target.stat().st_mode & 0o7777
    except FileNotFoundError:
        umask = os.umask(0)
        os.umask(umask)
        mode = 0o666 & ~umask
    os.chmod(temporary, mode)


@contextlib.contextmanager
def atomic_open(path, binary: bool = False) -> Iterator[IO]:
    """A stream whose contents replace ``path`` only when the ``with`` block ends without an exception.

    ``binary`` selects bytes (``"wb"``) or UTF-8 text (``"w"``). On any
    exception (including ``KeyboardInterrupt``) the temporary file is removed
    and ``path`` keeps its previous contents.
    """
    path = Path(path)
    stream, temporary = _temporary(path, binary)
    try:
        with stream:
            yield stream
            _finish(stream)
        _keep_mode(temporary, path)
        os.replace(temporary, path)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise


def write_text(path, text: str) -> None:
    """``path`` holds ``text`` (UTF-8) afterwards, or its previous contents if the write failed."""
    with atomic_open(path) as stream:
        stream.write(text)


def write_bytes(path, data: bytes) -> None:
    """``path`` holds ``data`` afterwards, or its previous contents if the write failed."""
    with atomic_open(path, binary=True) as stream:
        stream.write(data)


def replace_together(
    folder, writers: Mapping[str, Callable[[IO], None] | None], binary: Mapping[str, bool] = {}
) -> list[Path]:
    """Writes the files of one set into ``folder``: all of them, or (on a failure) none.

    Args:
        folder: an existing folder.
        writers: file name -> a function writing the file's contents to the
            stream it is given, or None for a file of the set that this run
            does not produce (an older one is removed, so it cannot be taken
            for this run's).
        binary: file name -> True for a binary stream (default: text, UTF-8).

    The first name is the set's index: removed first, renamed into place last.
    Returns the paths written. If a writer raises, every temporary file is
    removed and every file in ``folder`` is left as it was.
    """
    folder = Path(folder)
    staged: list[tuple[Path, Path]] = []
    try:
        for name, writer in writers.items():
            if writer is None:
                continue
            stream, temporary = _temporary(folder / name, binary.get(name, False))
            staged.append((temporary, folder / name))
            with stream:
                writer(stream)
                _finish(stream)
            _keep_mode(temporary, folder / name)
    except BaseException:
        for temporary, _ in staged:
            temporary.unlink(missing_ok=True)
        raise
    # Everything is on disk; no data is written any more, only names change. The first file (the
    # set's index, e.g. report.json) goes first and comes back last, so at no moment does an index
    # sit beside files of another run, even if the process dies between two renames.
    first = folder / next(iter(writers))
    first.unlink(missing_ok=True)
    for name, writer in writers.items():
        if writer is None:
            (folder / name).unlink(missing_ok=True)
    for temporary, target in sorted(staged, key=lambda pair: pair[1] == first):
        os.replace(temporary, target)
    return [target for _, target in staged]
