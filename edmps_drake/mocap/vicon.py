"""Reader for the Vicon Nexus "Trajectories" CSV export.

Layout (one section, as Nexus writes it)::

    Trajectories                      <- line 1: section name
    100                               <- line 2: frame rate, Hz
    ,,ADL001:RSHO1,,,ADL001:RSHO2,... <- line 3: each label over 3 columns
    Frame,Sub Frame,X,Y,Z,X,Y,Z,...   <- line 4
    ,,mm,mm,mm,...                    <- line 5: units per column
    1,0,127.09,-276.93,354.72,...     <- one row per frame; empty cells = gap

Positions are converted to metres here, at the edge of the library.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .markers import MarkerTrajectories
from .units import check_plausible_units, unit_scale

#: Length units understood in the units line, as metres per unit.
UNIT_SCALE = {"mm": 1e-3, "cm": 1e-2, "m": 1.0}

_HEADER_LINES = 5
_FIRST_MARKER_COLUMN = 2
#: Plausible frame rates, Hz: motion capture runs at tens to thousands of Hz; a
#: rate outside this range is a damaged or mis-edited line 2 (1e-320 Hz would
#: make every time infinite).
MIN_FRAME_RATE_HZ, MAX_FRAME_RATE_HZ = 1.0, 100_000.0
#: Separators other than the comma that spreadsheet exports use.
_OTHER_DELIMITERS = {";": "semicolon", "\t": "tab"}


def load_vicon_csv(path: str | Path, units: str | None = None, check_units: bool = True) -> MarkerTrajectories:
    """Loads a Nexus Trajectories CSV export; positions in m, times in s from the first frame.

    ``units`` (``'m'``, ``'cm'``, ``'mm'``) overrides the file's units line
    (for a file whose line is wrong); None reads it. Positions spanning more
    than a room or moving faster than a hand are refused, naming the unit
    that would fit (:mod:`edmps_drake.mocap.units`); ``check_units=False``
    skips that check (a file that is not a recording of a person).

    Raises ``FileNotFoundError`` for a missing file and ``ValueError`` naming
    the file and line for a file that is not UTF-8 text, a wrong header, a
    missing units line, unknown units, a file cut short (no final newline), a
    truncated or ragged row, a non-numeric cell, a half-empty X/Y/Z triple,
    frame numbers that are not consecutive, or a file without frames.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no Vicon CSV file at {path}")
    text = read_csv_text(path)
    # Nexus ends every row with a newline. Without one, the copy or export may
    # have stopped inside the last cell, and "12.3" cut from "12.345" still
    # parses: refuse rather than load a wrong number.
    if text and not text.endswith(("\n", "\r")):
        last_line = text.count("\n") + 1
        raise ValueError(
            f"{path}: the last line (line {last_line}) does not end with a newline, so the file "
            "looks truncated (an interrupted export or copy); export or copy it again, or, if "
            "it is complete, add a final newline"
        )
    rows = _strip_trailing_blank_rows(split_csv_rows(text))
    _check_delimiter(path, rows[:_HEADER_LINES])
    if len(rows) < _HEADER_LINES:
        raise ValueError(
            f"{path}: truncated header: {len(rows)} line(s), a Trajectories export has "
            f"{_HEADER_LINES} header lines (name, rate, labels, axes, units) before the frames"
        )
    _check_section(path, rows[0])
    rate = _parse_rate(path, rows[1])
    labels = _parse_labels(path, rows[2])
    _check_axes(path, rows[3], labels)
    scale = _parse_units(path, rows[4], labels)
    declared = next(name for name, value in UNIT_SCALE.items() if value == scale)
    if units is not None:
        scale, declared = unit_scale(units), units
    frames, positions = _parse_frames(path, rows[_HEADER_LINES:], len(labels))
    t = (frames - frames[0]) / rate
    if check_units:
        check_plausible_units(str(path), t, positions * scale, declared)
    return MarkerTrajectories(t=t, labels=labels, data=positions * scale, source=str(path), first_frame=int(frames[0]))


def read_csv_text(path: Path) -> str:
    """The whole text of a CSV file; ``ValueError`` naming the file if it is not UTF-8."""
    try:
        # utf-8-sig: Nexus writes a byte-order mark before 'Trajectories'.
        with path.open(newline="", encoding="utf-8-sig") as stream:
            return stream.read()
    except UnicodeDecodeError as error:
        raise not_utf8_error(path, error) from None


def split_csv_rows(text: str) -> list[list[str]]:
    """Rows of cells of a comma-separated text without quoting (``\\n``, ``\\r\\n`` or ``\\r`` line ends).

    Vicon and pose exports never quote. A ``csv`` reader would take a stray
    ``"`` as the start of a quoted cell running over the following lines, or
    stop with ``csv.Error`` on a long one; split plainly, such a cell is just
    text that is not a number, reported with its line and column.
    """
    lines = text.replace("\r\n", "\n").replace("\r", "\n").split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    return [line.split(",") for line in lines]


def number_text_ok(cell: str) -> bool:
    """False for texts that ``float``/``int`` accept but no export writes: ``1_000``, non-ASCII digits.

    Python reads ``"1_000"`` as 1000 and Arabic-Indic ``"١٢"`` as 12; in a data
    file they are damage or a foreign locale, not numbers.
    """
    return cell.isascii() and "_" not in cell


def not_utf8_error(path: Path, error: UnicodeDecodeError) -> ValueError:
    """The error for a file that does not decode as UTF-8 (the bare decode error names neither file nor fix)."""
    return ValueError(
        f"{path}: not a UTF-8 text CSV (undecodable bytes {error.object[error.start : error.end]!r}); "
        "export it again as CSV, or re-save it as UTF-8 text"
    )


def _strip_trailing_blank_rows(rows: list[list[str]]) -> list[list[str]]:
    while rows and not any(cell.strip() for cell in rows[-1]):
        rows.pop()
    return rows


def _check_delimiter(path: Path, rows: list[list[str]]) -> None:
    """A file separated by ';' or tabs: say so, instead of a confusing error about its labels."""
    header = [row[0] for row in rows[2:] if len(row) == 1]
    for delimiter, name in _OTHER_DELIMITERS.items():
        if header and any(delimiter in line for line in header):
            raise ValueError(
                f"{path}: the header lines are separated by {name}s ({delimiter!r}), not commas; "
                "export the trajectories again as comma-separated CSV, or replace the "
                f"{name}s by commas (and decimal commas by points)"
            )


def _check_section(path: Path, row: list[str]) -> None:
    name = row[0].strip() if row else ""
    if name != "Trajectories":
        raise ValueError(
            f"{path}: not a Vicon Trajectories export: line 1 is {name!r}, expected "
            "'Trajectories'; export the trajectories section from Nexus as CSV"
        )


def _parse_rate(path: Path, row: list[str]) -> float:
    text = row[0].strip() if row else ""
    try:
        rate = float(text) if number_text_ok(text) else float("nan")
    except ValueError:
        rate = float("nan")
    if not MIN_FRAME_RATE_HZ <= rate <= MAX_FRAME_RATE_HZ:  # False for NaN too
        raise ValueError(
            f"{path}: line 2 must hold the frame rate in Hz, between {MIN_FRAME_RATE_HZ:g} and "
            f"{MAX_FRAME_RATE_HZ:g} (e.g. '100'); got {text!r}"
        )
    return rate


def _parse_labels(path: Path, row: list[str]) -> list[str]:
    cells = [cell.strip() for cell in row]
    while cells and not cells[-1]:
        cells.pop()
    labels = []
    for column, cell in enumerate(cells):
        offset = column - _FIRST_MARKER_COLUMN
        if not cell:
            continue
        if offset < 0 or offset % 3:
            raise ValueError(
                f"{path}: line 3, column {column + 1}: label {cell!r} is not at the start of an "
                "X,Y,Z column triple; the labels line is malformed"
            )
        if offset // 3 != len(labels):
            raise ValueError(f"{path}: line 3: a marker label is missing before column {column + 1}")
        labels.append(cell)
    if not labels:
        raise ValueError(f"{path}: line 3 holds no marker labels")
    return labels


def _check_axes(path: Path, row: list[str], labels: list[str]) -> None:
    cells = [cell.strip() for cell in row]
    while cells and not cells[-1]:
        cells.pop()
    expected = ["Frame", "Sub Frame"] + ["X", "Y", "Z"] * len(labels)
    if cells != expected:
        # Only the start of the line: a whole wrong line can be hundreds of cells.
        shown = ",".join(cells[:8]) + (",..." if len(cells) > 8 else "")
        raise ValueError(
            f"{path}: line 4 must be the column header 'Frame,Sub Frame' followed by X,Y,Z for each "
            f"of the {len(labels)} markers of line 3 ({len(expected)} cells); got {shown!r} "
            f"({len(cells)} cells); the header is malformed or a header line is missing"
        )


def _parse_units(path: Path, row: list[str], labels: list[str]) -> float:
    if row and row[0].strip().isdigit():
        # A frame row where the units belong: say so instead of listing its numbers.
        raise ValueError(
            f"{path}: units line missing: line 5 starts with frame number {row[0].strip()}, but it "
            "must give the unit of each column (',,mm,mm,mm,...'); insert the units line after "
            "the 'Frame,Sub Frame,X,Y,Z,...' line"
        )
    cells = [cell.strip() for cell in row[_FIRST_MARKER_COLUMN : _FIRST_MARKER_COLUMN + 3 * len(labels)]]
    units = set(cells)
    if len(cells) != 3 * len(labels) or len(units) != 1 or units - set(UNIT_SCALE):
        raise ValueError(
            f"{path}: line 5 must give one length unit for all {3 * len(labels)} coordinate "
            f"columns, one of {sorted(UNIT_SCALE)}; got {sorted(units)} over {len(cells)} columns"
        )
    return UNIT_SCALE[units.pop()]


def _parse_frames(path: Path, rows: list[list[str]], n_markers: int) -> tuple[np.ndarray, np.ndarray]:
    if not rows:
        raise ValueError(f"{path}: the file has a header but no frames")
    width = _FIRST_MARKER_COLUMN + 3 * n_markers
    frames = np.empty(len(rows))
    positions = np.empty((len(rows), 3 * n_markers))
    for k, row in enumerate(rows):
        line = _HEADER_LINES + k + 1
        if len(row) < width or any(cell.strip() for cell in row[width:]):
            raise ValueError(
                f"{path}: line {line} has {len(row)} columns, expected {width} (Frame, Sub Frame "
                f"and X,Y,Z for {n_markers} markers); the file is truncated or its rows are ragged"
            )
        frames[k] = _parse_frame_number(path, line, row)
        positions[k] = [
            _parse_cell(path, line, column, cell)
            for column, cell in enumerate(row[_FIRST_MARKER_COLUMN:width], _FIRST_MARKER_COLUMN)
        ]
    # Consecutive, not just increasing: the times, the Butterworth filter and
    # the gap limits all assume one row per frame at the file's rate.
    if np.any(np.diff(frames) != 1):
        k = int(np.argmax(np.diff(frames) != 1))
        raise ValueError(
            f"{path}: frame numbers must be consecutive (one row per frame); line "
            f"{_HEADER_LINES + k + 2} has frame {frames[k + 1]:.0f} after frame {frames[k]:.0f}; "
            "export the trial again, or put missing frames back as rows with empty cells (gaps)"
        )
    positions = positions.reshape(len(rows), n_markers, 3)
    _check_complete_triples(path, positions)
    return frames, positions


def _parse_frame_number(path: Path, line: int, row: list[str]) -> float:
    try:
        if not (number_text_ok(row[0]) and number_text_ok(row[1])):
            raise ValueError
        frame, sub_frame = int(row[0]), int(row[1])
    except ValueError:
        raise ValueError(
            f"{path}: line {line}: Frame and Sub Frame must be integers; got {_shown(row[0])}, {_shown(row[1])}"
        ) from None
    if sub_frame != 0:
        raise ValueError(
            f"{path}: line {line}: Sub Frame {sub_frame} is not supported (trajectories are "
            "sampled once per frame); export the Trajectories section without sub-frames"
        )
    return float(frame)


def _parse_cell(path: Path, line: int, column: int, cell: str) -> float:
    cell = cell.strip()
    if not cell:
        return np.nan
    try:
        value = float(cell) if number_text_ok(cell) else np.nan
    except ValueError:
        value = np.nan
    if not np.isfinite(value):
        raise ValueError(
            f"{path}: line {line}, column {column + 1}: {_shown(cell)} is not a finite number "
            "(digits 0-9, '.', 'e' and a sign; leave the cell empty for a gap)"
        )
    return value


def _shown(cell: str, limit: int = 40) -> str:
    """``repr`` of a cell, cut to ``limit`` characters (a damaged cell can be megabytes long)."""
    return repr(cell) if len(cell) <= limit else repr(cell[:limit]) + f"... ({len(cell)} characters)"


def _check_complete_triples(path: Path, positions: np.ndarray) -> None:
    gaps = np.isnan(positions)
    partial = gaps.any(axis=2) & ~gaps.all(axis=2)
    if partial.any():
        k, marker = np.argwhere(partial)[0]
        raise ValueError(
            f"{path}: line {_HEADER_LINES + k + 1}: marker number {marker + 1} has only some of "
            "X, Y, Z; a gap must leave all three cells empty"
        )
