"""Labelled 3-D marker trajectories from a motion-capture system, in SI units."""

from __future__ import annotations

import difflib
from dataclasses import dataclass, field, replace

import numpy as np

from .._validation import as_float_array

#: Separator between the subject name and the marker name in Vicon labels (``ADL001:RHAN1``).
SUBJECT_SEPARATOR = ":"


def strip_subject(label: str) -> str:
    """``'ADL001:RHAN1'`` -> ``'RHAN1'``; labels without a subject prefix are returned unchanged."""
    return label.rsplit(SUBJECT_SEPARATOR, 1)[-1]


@dataclass(frozen=True)
class MarkerTrajectories:
    """Positions of L labelled markers over M frames.

    Attributes:
        t: frame times ``(M,)`` in s, strictly increasing.
        labels: the L marker labels, unique (e.g. ``'ADL001:RHAN1'``).
        data: positions ``(M, L, 3)`` in m; NaN marks a gap (marker not seen).
        source: file path or name, quoted in error messages.
        first_frame: frame number of the first sample in the source file, so
            errors can name frames the way the capture software shows them.
    """

    t: np.ndarray
    labels: tuple[str, ...]
    data: np.ndarray
    source: str = "<memory>"
    first_frame: int = 0
    _index: dict = field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        try:
            t = as_float_array("t", self.t, ndim=1)
        except ValueError as error:
            raise ValueError(f"{error} ({self.source})") from None
        labels = tuple(str(label) for label in self.labels)
        data = np.array(self.data, dtype=float)
        if data.ndim != 3 or data.shape[2] != 3 or data.shape[:2] != (len(t), len(labels)):
            raise ValueError(
                f"data must have shape (M, L, 3) = ({len(t)}, {len(labels)}, 3) to match t and "
                f"labels; got {data.shape} ({self.source})"
            )
        if np.isinf(data).any():
            raise ValueError(f"data contains infinite values ({self.source}); use NaN for gaps")
        if len(t) > 1 and np.any(np.diff(t) <= 0.0):
            k = int(np.argmax(np.diff(t) <= 0.0))
            raise ValueError(
                f"t must be strictly increasing; t[{k + 1}] = {t[k + 1]} follows t[{k}] = {t[k]} ({self.source})"
            )
        duplicates = sorted({label for label in labels if labels.count(label) > 1})
        if duplicates:
            raise ValueError(f"labels must be unique; {duplicates} appear more than once ({self.source})")
        data.setflags(write=False)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "labels", labels)
        object.__setattr__(self, "data", data)
        object.__setattr__(self, "source", str(self.source))
        object.__setattr__(self, "_index", {label: i for i, label in enumerate(labels)})

    @property
    def n_frames(self) -> int:
        return len(self.t)

    @property
    def frame_rate(self) -> float:
        """Sampling rate in Hz (from the median frame interval, robust to a dropped frame)."""
        if self.n_frames < 2:
            raise ValueError(f"{self.source}: a frame rate needs at least 2 frames; got {self.n_frames}")
        return float(1.0 / np.median(np.diff(self.t)))

    def frame_number(self, index: int) -> int:
        """Frame number in the source file of the sample ``index``."""
        return self.first_frame + int(index)

    def resolve(self, label: str) -> str:
        """The stored label matching ``label``, given with or without the subject prefix.

        ``'RHAN1'`` matches ``'ADL001:RHAN1'`` (unless several subjects have
        an ``RHAN1``), and ``'ADL001:RHAN1'`` matches a stored ``'RHAN1'``.
        Raises ``ValueError`` listing close matches when nothing fits.
        """
        if label in self._index:
            return label
        bare = strip_subject(label)
        candidates = [
            stored
            for stored in self.labels
            if strip_subject(stored) == bare and (SUBJECT_SEPARATOR not in label or SUBJECT_SEPARATOR not in stored)
        ]
        if len(candidates) == 1:
            return candidates[0]
        if len(candidates) > 1:
            raise ValueError(
                f"marker {label!r} is ambiguous in {self.source}: {candidates}; give the label with its subject prefix"
            )
        bare_labels = {strip_subject(stored): stored for stored in self.labels}
        close = difflib.get_close_matches(bare, list(bare_labels), n=5, cutoff=0.5)
        hint = f"close matches: {[bare_labels[c] for c in close]}" if close else f"available: {list(self.labels)}"
        raise ValueError(f"no marker {label!r} in {self.source}; {hint}")

    def index(self, label: str) -> int:
        """Column of ``label`` in ``data`` (see :meth:`resolve` for the matching rules)."""
        return self._index[self.resolve(label)]

    def positions(self, label: str) -> np.ndarray:
        """Positions ``(M, 3)`` in m of one marker, NaN where it was not seen.

        Raises ``ValueError`` if the label is unknown or the marker is never
        seen in the whole trial (nothing downstream could use it).
        """
        column = self.data[:, self.index(label)]
        if np.isnan(column).all():
            raise ValueError(
                f"marker {self.resolve(label)!r} is never seen in {self.source} (all frames are "
                "gaps); choose another marker, or take it from a static trial through a rigid "
                "cluster (see edmps_drake.mocap.hand_frame.styloids)"
            )
        return column.copy()

    def gap_mask(self, label: str) -> np.ndarray:
        """Boolean ``(M,)``: True where the marker was not seen in any coordinate."""
        return np.isnan(self.data[:, self.index(label)]).any(axis=1)

    def with_data(self, data: np.ndarray) -> "MarkerTrajectories":
        """A copy with new positions ``(M, L, 3)`` (same times, labels and source)."""
        return replace(self, data=data)

    def slice_frames(self, start: int, stop: int) -> "MarkerTrajectories":
        """Frames ``start:stop`` (sample indices, not frame numbers), times kept as they are."""
        if not 0 <= start < stop <= self.n_frames:
            raise ValueError(f"need 0 <= start < stop <= {self.n_frames}; got start={start}, stop={stop}")
        return replace(self, t=self.t[start:stop], data=self.data[start:stop], first_frame=self.first_frame + start)
