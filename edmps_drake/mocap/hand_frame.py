"""The hand frame from markers (paper Sec. 3.1, Eq. 1–3).

A frame is defined by an origin (the mean of one or more markers) and two
measured directions, x (from point A to point B) and y (from C to D), where
each point is itself the mean of one or more markers. The measured directions
are not orthogonal; Gram–Schmidt (:func:`edmps_drake.math.gram_schmidt`) keeps
x, removes the x part from y and completes z = x × y.

Markers that are not visible in a moving trial (anatomical landmarks such as
the styloids, only measured in the static trial) enter as *virtual markers*:
fixed offsets in the frame of a rigid cluster, reconstructed frame by frame.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..math import gram_schmidt
from ..trajectory import PoseTrajectory
from .markers import MarkerTrajectories

Points = tuple[str, ...]


def _as_points(name: str, value: str | Sequence[str]) -> Points:
    labels = (value,) if isinstance(value, str) else tuple(value)
    if not labels or not all(isinstance(label, str) and label for label in labels):
        raise ValueError(f"{name} must be a marker label or a non-empty sequence of labels; got {value!r}")
    return labels


@dataclass(frozen=True)
class VirtualMarker:
    """A point fixed in the frame of a rigid cluster, e.g. a styloid measured in a static trial.

    Attributes:
        label: the name it is referred to by in a :class:`HandFrameSpec`.
        cluster: the frame of the rigid cluster that carries it.
        offset: its position ``(3,)`` in m in the cluster frame.
    """

    label: str
    cluster: "HandFrameSpec"
    offset: np.ndarray

    def __post_init__(self) -> None:
        offset = np.asarray(self.offset, dtype=float)
        if offset.shape != (3,) or not np.all(np.isfinite(offset)):
            raise ValueError(f"offset of virtual marker {self.label!r} must be 3 finite numbers (m); got {offset}")
        object.__setattr__(self, "offset", offset)


@dataclass(frozen=True)
class HandFrameSpec:
    """Which markers define the hand frame.

    Attributes:
        origin: label(s) whose mean is the frame origin.
        x_from, x_to: label(s) whose means give the x direction (from -> to).
        y_from, y_to: label(s) whose means give the measured y direction; only
            its part orthogonal to x is used.
        virtual_markers: markers reconstructed through a rigid cluster; their
            labels may be used in the fields above.
        name: a short description quoted in error messages.
    """

    origin: Points
    x_from: Points
    x_to: Points
    y_from: Points
    y_to: Points
    virtual_markers: tuple[VirtualMarker, ...] = ()
    name: str = "hand frame"

    def __post_init__(self) -> None:
        for field_name in ("origin", "x_from", "x_to", "y_from", "y_to"):
            object.__setattr__(self, field_name, _as_points(field_name, getattr(self, field_name)))
        object.__setattr__(self, "virtual_markers", tuple(self.virtual_markers))

    @property
    def marker_labels(self) -> tuple[str, ...]:
        """The recorded markers this frame needs (virtual ones replaced by their clusters' markers)."""
        virtual = {v.label: v for v in self.virtual_markers}
        needed: list[str] = []
        for label in self.origin + self.x_from + self.x_to + self.y_from + self.y_to:
            for real in virtual[label].cluster.marker_labels if label in virtual else (label,):
                if real not in needed:
                    needed.append(real)
        return tuple(needed)


def frames_from_markers(markers: MarkerTrajectories, spec: HandFrameSpec) -> tuple[np.ndarray, np.ndarray]:
    """Origins ``(M, 3)`` in m and rotation matrices ``(M, 3, 3)`` (columns = axes) of ``spec``.

    Raises ``ValueError`` naming the marker, file and frames when a needed
    marker has gaps (fill them first with :func:`edmps_drake.mocap.fill_gaps`).
    """
    virtual = {v.label: v for v in spec.virtual_markers}

    def point(labels: Points) -> np.ndarray:
        return np.mean([_position(markers, label, virtual) for label in labels], axis=0)

    origin = point(spec.origin)
    try:
        rotation = gram_schmidt(point(spec.x_to) - point(spec.x_from), point(spec.y_to) - point(spec.y_from))
    except ValueError as error:
        raise ValueError(f"{spec.name} in {markers.source}: {error}") from error
    return origin, rotation


def hand_poses(markers: MarkerTrajectories, spec: HandFrameSpec) -> PoseTrajectory:
    """The pose trajectory (t in s, position in m, orientation) of the frame ``spec``."""
    origin, rotation = frames_from_markers(markers, spec)
    return PoseTrajectory.from_rotation_matrices(markers.t, origin, rotation)


def _position(markers: MarkerTrajectories, label: str, virtual: dict[str, VirtualMarker]) -> np.ndarray:
    if label in virtual:
        origin, rotation = frames_from_markers(markers, virtual[label].cluster)
        return origin + rotation @ virtual[label].offset
    p = markers.positions(label)
    gaps = np.isnan(p).any(axis=1)
    if gaps.any():
        first = int(np.argmax(gaps))
        last = first + int(np.argmin(gaps[first:])) - 1 if not gaps[first:].all() else len(gaps) - 1
        raise ValueError(
            f"marker {markers.resolve(label)!r} in {markers.source} has {int(gaps.sum())} missing "
            f"frame(s), the first run at frames {markers.frame_number(first)}-"
            f"{markers.frame_number(last)}; fill the gaps first (edmps_drake.mocap.fill_gaps)"
        )
    return p


def hand_cluster(side: str = "R") -> HandFrameSpec:
    """The frame of the rigid 4-marker cluster on the back of the hand (``HAN1-4``).

    Layout measured in the shared VICON data (ADL001/ADL002): HAN1 radial-
    proximal, HAN2 ulnar-proximal, HAN3 ulnar-distal, HAN4 radial-distal
    (edges 30-57 mm, not a rectangle). Origin: centroid of HAN1-4. x: from
    the radial edge's midpoint (HAN1, HAN4) to the ulnar edge's (HAN2, HAN3).
    y: from the proximal edge's midpoint (HAN1, HAN2) to the distal edge's
    (HAN3, HAN4), i.e. towards the fingers; z = x × y (out of the back of a
    right hand). Using edge midpoints averages marker noise and skin motion:
    on ADL001DR1/DR3 this frame stays within 2-3° (95th percentile) of the
    least-squares (Kabsch) cluster orientation, against 4-7° for frames from
    single marker pairs. Labels are given without subject prefix.
    """
    s = _side(side)
    han = [f"{s}HAN{i}" for i in range(1, 5)]
    return HandFrameSpec(
        origin=tuple(han),
        x_from=(han[0], han[3]),
        x_to=(han[1], han[2]),
        y_from=(han[0], han[1]),
        y_to=(han[2], han[3]),
        name=f"{s} hand cluster frame",
    )


def styloids(side: str = "R", static: MarkerTrajectories | None = None) -> HandFrameSpec:
    """A wrist frame at the styloids, carried into moving trials by the hand cluster.

    The radial and ulnar styloids (``SPR``, ``SPU``) are only recorded in the
    static trial ``static``; their mean position there is expressed in the
    :func:`hand_cluster` frame (the wrist is assumed rigid with the back of the
    hand, which holds for the hand but ignores wrist flexion). In a moving
    trial they are reconstructed through the cluster. Origin: midpoint of
    SPR and SPU. x: SPU -> SPR (ulnar to radial). y: from the styloids'
    midpoint to the cluster centroid (roughly along the hand), orthogonalized.
    """
    if static is None:
        raise ValueError("styloids() needs the static trial: pass static=load_vicon_csv('..._static.csv')")
    s = _side(side)
    cluster = hand_cluster(s)
    origins, rotations = frames_from_markers(static, cluster)
    virtual = []
    for name in ("SPR", "SPU"):
        local = np.einsum("mji,mj->mi", rotations, static.positions(f"{s}{name}") - origins)
        _check_static(static, f"{s}{name}", local)
        virtual.append(VirtualMarker(f"{s}{name}", cluster, np.nanmean(local, axis=0)))
    return HandFrameSpec(
        origin=(f"{s}SPR", f"{s}SPU"),
        x_from=f"{s}SPU",
        x_to=f"{s}SPR",
        y_from=(f"{s}SPR", f"{s}SPU"),
        y_to=cluster.origin,
        virtual_markers=tuple(virtual),
        name=f"{s} styloid frame",
    )


#: Largest spread (m) of a landmark in the cluster frame over a static trial;
#: more means the subject moved or the landmark was mislabelled.
STATIC_SPREAD_TOLERANCE = 0.005


def _check_static(static: MarkerTrajectories, label: str, local: np.ndarray) -> None:
    if np.isnan(local).all():
        raise ValueError(f"marker {label!r} is never seen in the static trial {static.source}")
    spread = float(np.nanmax(np.linalg.norm(local - np.nanmean(local, axis=0), axis=1)))
    if spread > STATIC_SPREAD_TOLERANCE:
        raise ValueError(
            f"marker {label!r} moves by {spread * 1000:.1f} mm relative to the hand cluster in the "
            f"static trial {static.source} (tolerance {STATIC_SPREAD_TOLERANCE * 1000:.0f} mm); "
            "use a static trial in which the subject holds still"
        )


def _side(side: str) -> str:
    if side not in ("R", "L"):
        raise ValueError(f"side must be 'R' or 'L'; got {side!r}")
    return side


__all__ = ["HandFrameSpec", "VirtualMarker", "hand_cluster", "styloids", "hand_poses", "frames_from_markers"]
