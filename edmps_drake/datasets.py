"""Readers for the public demonstration data sets kept beside the project.

The data is not shipped: by default it is looked up in ``../shared/data``
from the project root, or wherever the ``EDMPS_SHARED_DATA`` environment
variable points.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from ._validation import check_positive
from .trajectory import PoseTrajectory

#: ../shared/data beside the project root (this file is edmps_drake/datasets.py).
DEFAULT_SHARED_DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"

LASA_S2_SHAPES = ("Angle", "CShape", "Line", "Sine", "WShape")
RLASA_UQ_SHAPES = ("Angle", "CShape", "Sine", "WShape")


def shared_data_dir() -> Path:
    """The folder holding ``vicon_ue_adl/``, ``lasa_s2/`` and ``rlasa_uq/``."""
    return Path(os.environ.get("EDMPS_SHARED_DATA", DEFAULT_SHARED_DATA))


def shared_file(*parts: str) -> Path:
    """Path of a file of the shared data; ``FileNotFoundError`` saying how to point to it."""
    path = shared_data_dir().joinpath(*parts)
    if not path.is_file():
        raise FileNotFoundError(
            f"shared data file {path} not found; set EDMPS_SHARED_DATA to the folder "
            "that holds vicon_ue_adl/, lasa_s2/ and rlasa_uq/"
        )
    return path


def load_lasa_s2(shape: str, duration: float = 2.0) -> tuple[np.ndarray, list[np.ndarray]]:
    """LASA handwriting shape on S²: ``(t (T,), [axes (T, 3), ...])`` for each demo.

    The files carry no time stamps; the demos are given ``duration`` seconds.
    The unit vectors are renormalized (they are stored to a few digits).
    """
    if shape not in LASA_S2_SHAPES:
        raise ValueError(f"shape must be one of {LASA_S2_SHAPES}; got {shape!r}")
    duration = check_positive("duration", duration)
    data = json.loads(shared_file("lasa_s2", f"S2_{shape}.txt").read_text())
    demos = np.asarray(data["xyz"], dtype=float)
    demos /= np.linalg.norm(demos, axis=-1, keepdims=True)
    return np.linspace(0.0, duration, demos.shape[1]), list(demos)


def load_rlasa_uq(shape: str) -> list[PoseTrajectory]:
    """Riemannian LASA unit-quaternion demos as pose trajectories (position = ``tsPos``)."""
    from scipy.io import loadmat

    if shape not in RLASA_UQ_SHAPES:
        raise ValueError(f"shape must be one of {RLASA_UQ_SHAPES}; got {shape!r}")
    mat = loadmat(shared_file("rlasa_uq", f"{shape}_UQ.mat"))
    demos = []
    for k in range(mat["demoUQ"].shape[1]):
        demo = mat["demoUQ"][0, k][0, 0]
        q = np.asarray(demo["quat"], dtype=float).T
        t = np.arange(len(q)) * float(np.squeeze(demo["dt"]))
        demos.append(PoseTrajectory(t, np.asarray(demo["tsPos"], dtype=float).T, q))
    return demos
