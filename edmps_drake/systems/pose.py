"""RigidTransform <-> (position, quaternion): the one conversion every system of the package uses at its ports."""

from __future__ import annotations

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform, RotationMatrix


def pose_vectors(X: RigidTransform) -> tuple[np.ndarray, np.ndarray]:
    """(position (3,) m, unit quaternion (4,) [w, x, y, z]) of a RigidTransform."""
    q = X.rotation().ToQuaternion()
    return X.translation().copy(), np.array([q.w(), q.x(), q.y(), q.z()])


def pose_transform(position: np.ndarray, quaternion: np.ndarray) -> RigidTransform:
    """The RigidTransform of (position (3,), quaternion (4,) [w, x, y, z])."""
    q = np.asarray(quaternion, dtype=float)
    return RigidTransform(RotationMatrix(Quaternion(q / np.linalg.norm(q))), np.asarray(position, dtype=float))
