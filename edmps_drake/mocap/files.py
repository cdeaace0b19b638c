"""Reading a demonstration file of any supported kind, chosen by its contents and suffix."""

from __future__ import annotations

from pathlib import Path

from ..trajectory import PoseTrajectory
from .c3d import load_c3d
from .markers import MarkerTrajectories
from .posefile import load_pose_file
from .units import unit_scale
from .vicon import load_vicon_csv, not_utf8_error


def load_demonstration_file(path: str | Path, units: str | None = None) -> PoseTrajectory | MarkerTrajectories:
    """A Vicon Trajectories CSV or C3D file (markers) or a pose CSV/NPZ file (poses).

    A ``.csv`` whose first line is ``Trajectories`` is a Vicon export; any other
    ``.csv`` must be a pose file with the header ``t,x,y,z,qw,qx,qy,qz``.
    ``units`` (``'m'``, ``'cm'``, ``'mm'``): the positions' length unit; None
    takes the file's (marker files state it; pose files are in m).
    """
    if units is not None:
        unit_scale(units)
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no demonstration file at {path}")
    suffix = path.suffix.lower()
    if suffix == ".c3d":
        return load_c3d(path, units)
    if suffix == ".csv":
        try:
            with path.open(encoding="utf-8-sig") as stream:
                first = stream.readline().strip().strip(",")
        except UnicodeDecodeError as error:
            raise not_utf8_error(path, error) from None
        return load_vicon_csv(path, units) if first == "Trajectories" else load_pose_file(path, units or "m")
    if suffix == ".npz":
        return load_pose_file(path, units or "m")
    raise ValueError(
        f"{path}: unknown demonstration file type {suffix!r}; use a Vicon .csv, a .c3d, or a pose .csv/.npz"
    )
