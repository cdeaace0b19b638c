"""Plain pose-trajectory files in SI units: CSV or NumPy ``.npz``.

* CSV: header line exactly ``t,x,y,z,qw,qx,qy,qz`` (s, m, scalar-first unit
  quaternion), then one row per sample.
* NPZ: arrays ``t (M,)``, ``position (M, 3)``, ``quaternion (M, 4)``.

The format is chosen by the file suffix.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._atomic import atomic_open
from .._npz import read_npz, write_npz
from ..trajectory import PoseTrajectory
from .units import check_plausible_units, unit_scale
from .vicon import number_text_ok, read_csv_text, split_csv_rows

CSV_HEADER = ("t", "x", "y", "z", "qw", "qx", "qy", "qz")
NPZ_KEYS = ("t", "position", "quaternion")
SUFFIXES = (".csv", ".npz")


def load_pose_file(path: str | Path, units: str = "m", check_units: bool = True) -> PoseTrajectory:
    """Reads a pose trajectory from ``.csv`` or ``.npz`` (see module doc).

    ``units``: the length unit of the positions in the file (``'m'``, the
    format's, or ``'cm'``, ``'mm'``); positions spanning more than a room or
    moving faster than a hand are refused, naming the unit that would fit
    (:mod:`edmps_drake.mocap.units`); ``check_units=False`` skips that check.
    """
    scale = unit_scale(units)
    path = Path(path)
    suffix = _suffix(path)
    if not path.is_file():
        raise FileNotFoundError(f"no pose file at {path}")
    if suffix == ".csv":
        table = _read_csv(path)
        arrays = {"t": table[:, 0], "position": table[:, 1:4], "quaternion": table[:, 4:8]}
    else:
        arrays = read_npz(path, "pose", "save_pose_file")  # names the file in its errors
    try:
        missing = [key for key in NPZ_KEYS if key not in arrays]
        if missing:
            raise ValueError(f"missing array(s) {missing}; a pose .npz needs {list(NPZ_KEYS)}, found {list(arrays)}")
        trajectory = PoseTrajectory(arrays["t"], arrays["position"], arrays["quaternion"])
    except ValueError as error:
        raise ValueError(f"{path}: {error}") from error
    if scale != 1.0:
        trajectory = PoseTrajectory(trajectory.t, trajectory.position * scale, trajectory.quaternion)
    if check_units:
        check_plausible_units(str(path), trajectory.t, trajectory.position, units)
    return trajectory


def save_pose_file(path: str | Path, trajectory: PoseTrajectory) -> None:
    """Writes ``trajectory`` to ``.csv`` (17 significant digits, lossless) or ``.npz``."""
    path = Path(path)
    if _suffix(path) == ".csv":
        table = np.column_stack([trajectory.t, trajectory.position, trajectory.quaternion])
        with atomic_open(path) as stream:
            np.savetxt(stream, table, delimiter=",", header=",".join(CSV_HEADER), comments="", fmt="%.17g")
    else:
        write_npz(path, {"t": trajectory.t, "position": trajectory.position, "quaternion": trajectory.quaternion})


def _suffix(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix not in SUFFIXES:
        raise ValueError(f"pose file {path} must end in one of {SUFFIXES}; got {path.suffix!r}")
    return suffix


def _read_csv(path: Path) -> np.ndarray:
    text = read_csv_text(path)  # ValueError naming the file if it is not UTF-8
    rows = [row for row in split_csv_rows(text) if any(cell.strip() for cell in row)]
    if not rows:
        raise ValueError(f"{path}: empty file; expected the header {','.join(CSV_HEADER)}")
    header = tuple(cell.strip() for cell in rows[0])
    if header != CSV_HEADER:
        raise ValueError(
            f"{path}: line 1 must be exactly {','.join(CSV_HEADER)} (t in s, position in m, "
            f"unit quaternion w first); got {','.join(header)}"
        )
    if len(rows) < 2:
        raise ValueError(f"{path}: the file has a header but no samples")
    table = np.empty((len(rows) - 1, len(CSV_HEADER)))
    for k, row in enumerate(rows[1:]):
        table[k] = _parse_row(path, k + 2, row)
    return table


def _parse_row(path: Path, line: int, row: list[str]) -> list[float]:
    if len(row) != len(CSV_HEADER):
        raise ValueError(
            f"{path}: line {line} has {len(row)} columns, expected {len(CSV_HEADER)} ({','.join(CSV_HEADER)})"
        )
    values = []
    for name, cell in zip(CSV_HEADER, row):
        try:
            value = float(cell) if number_text_ok(cell) else np.nan
        except ValueError:
            value = np.nan
        if not np.isfinite(value):
            shown = repr(cell.strip()[:40]) + ("..." if len(cell.strip()) > 40 else "")
            raise ValueError(f"{path}: line {line}, column {name!r}: {shown} is not a finite number")
        values.append(value)
    return values
