"""C3D marker files through ``ezc3d`` (optional dependency, extra ``mocap``).

Reading honours ``POINT:UNITS`` (mm, cm or m) and ``POINT:RATE``; points
whose residual is negative (the C3D convention for "not seen") are gaps,
which ezc3d returns as NaN. Writing stores metres and marks gaps with a
residual of -1.

Frame numbers: ``MarkerTrajectories.first_frame`` counts frames as Nexus
shows them, from 1 (as the CSV reader and the C3D file header do); ezc3d's
``header['points']['first_frame']`` is that number minus 1. The time of the
first frame is not in the C3D standard, so ``save_c3d`` keeps it in the
parameter ``EDMPS_DRAKE:T0_IN_FRAMES`` (``t[0] * POINT:RATE``); files without
it (from other software) start at 0 s, as the CSV reader does.
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np

from .markers import MarkerTrajectories
from .units import check_plausible_units, unit_scale
from .vicon import MAX_FRAME_RATE_HZ, MIN_FRAME_RATE_HZ, UNIT_SCALE

#: Group and name of the parameter holding the time of the first frame, in frames.
T0_PARAMETER = ("EDMPS_DRAKE", "T0_IN_FRAMES")
_MAX_HEADER_FRAME = 65535
#: Processor type byte of the parameter section: byte order of the header words.
_BIG_ENDIAN_PROCESSOR = 86  # MIPS; 84 (Intel) and 85 (DEC) are little-endian


def _ezc3d():
    try:
        import ezc3d
    except ImportError as error:
        raise ImportError(
            "reading and writing C3D files needs the optional dependency ezc3d; install it "
            "with: pip install 'edmps-drake[mocap]'"
        ) from error
    return ezc3d


def load_c3d(path: str | Path, units: str | None = None, check_units: bool = True) -> MarkerTrajectories:
    """Loads the 3-D points of a C3D file; positions in m, times in s from the first frame.

    ``units`` (``'m'``, ``'cm'``, ``'mm'``) overrides ``POINT:UNITS``; None reads it. Implausible
    positions or speeds are refused naming the unit that would fit (:mod:`edmps_drake.mocap.units`);
    ``check_units=False`` skips that check.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no C3D file at {path}")
    ezc3d = _ezc3d()
    try:
        c3d = ezc3d.c3d(str(path))
    except Exception as error:  # ezc3d raises bare RuntimeErrors for malformed files
        raise ValueError(f"{path}: not a readable C3D file ({error})") from error
    try:
        point = c3d["parameters"]["POINT"]
        labels = [str(label).strip() for label in point["LABELS"]["value"]]
        rate = float(np.ravel(point["RATE"]["value"])[0])
        xyz = np.asarray(c3d["data"]["points"], dtype=float)[:3]  # (3, L, M)
    except (KeyError, IndexError, TypeError, ValueError) as error:
        raise ValueError(
            f"{path}: a C3D file needs the parameters POINT:LABELS and POINT:RATE and 3-D points; "
            f"missing or malformed: {error!r}"
        ) from None
    scale = _unit_scale(path, point)
    declared = next(name for name, value in UNIT_SCALE.items() if value == scale)
    if units is not None:
        scale, declared = unit_scale(units), units
    data = np.transpose(xyz, (2, 1, 0)) * scale
    if data.shape[0] == 0:
        raise ValueError(f"{path}: the file holds no frames")
    if not MIN_FRAME_RATE_HZ <= rate <= MAX_FRAME_RATE_HZ:
        raise ValueError(
            f"{path}: POINT:RATE must be a frame rate between {MIN_FRAME_RATE_HZ:g} and "
            f"{MAX_FRAME_RATE_HZ:g} Hz; got {rate}"
        )
    _check_not_truncated(path, data.shape[0])
    t = (_t0_in_frames(c3d) + np.arange(data.shape[0])) / rate
    if check_units:
        check_plausible_units(str(path), t, data, declared)
    # ezc3d counts from 0; the file header and Nexus (and the CSV reader) from 1.
    return MarkerTrajectories(
        t=t, labels=labels, data=data, source=str(path), first_frame=int(c3d["header"]["points"]["first_frame"]) + 1
    )


def header_frame_range(path: Path) -> tuple[int, int] | None:
    """(first, last) frame numbers written in the C3D file header (words 4 and 5), None if unreadable.

    ezc3d reads a file cut short without complaint and rewrites its own copy
    of the header and of ``POINT:FRAMES`` to the frames it found, so the
    frame count the writer meant is only in the raw bytes.
    """
    with path.open("rb") as stream:
        header = stream.read(512)
        if len(header) < 10:
            return None
        stream.seek(512 * (header[0] - 1) + 3 if header[0] >= 1 else 3)
        processor = stream.read(1)
    order = ">" if processor and processor[0] == _BIG_ENDIAN_PROCESSOR else "<"
    first, last = struct.unpack(order + "HH", header[6:10])
    return int(first), int(last)


def _check_not_truncated(path: Path, n_frames: int) -> None:
    """``ValueError`` if the file holds fewer frames than its header announces (a cut-short copy)."""
    frames = header_frame_range(path)
    if frames is None or frames[1] >= _MAX_HEADER_FRAME:
        return  # no header, or more frames than its 16-bit word can count: nothing to compare
    expected = frames[1] - frames[0] + 1
    if n_frames < expected:
        raise ValueError(
            f"{path}: truncated C3D file: its header announces {expected} frames "
            f"({frames[0]}-{frames[1]}) but only {n_frames} are in the file (an interrupted "
            "export or copy); export or copy it again"
        )


def _t0_in_frames(c3d) -> float:
    group, name = T0_PARAMETER
    parameters = c3d["parameters"]
    if group not in parameters or name not in parameters[group]:
        return 0.0
    return float(np.ravel(parameters[group][name]["value"])[0])


def _unit_scale(path: Path, point: dict) -> float:
    units = [str(u).strip() for u in point["UNITS"]["value"]] if "UNITS" in point else []
    if len(units) != 1 or units[0] not in UNIT_SCALE:
        raise ValueError(f"{path}: POINT:UNITS must be one of {sorted(UNIT_SCALE)}; got {units}")
    return UNIT_SCALE[units[0]]


def save_c3d(path: str | Path, markers: MarkerTrajectories) -> None:
    """Writes ``markers`` to a C3D file (metres, ``POINT:UNITS = 'm'``; gaps with residual -1).

    The frame rate is ``markers.frame_rate``; C3D stores uniformly sampled
    frames, so times that are not uniform raise ``ValueError``. The header's
    first frame is ``markers.first_frame`` and ``t[0]`` is kept (see the module
    doc), so loading the file gives back both. C3D numbers frames from 1:
    in-memory trajectories numbered from 0 are written from frame 1.
    """
    ezc3d = _ezc3d()
    rate = markers.frame_rate
    expected = markers.t[0] + np.arange(markers.n_frames) / rate
    if not np.allclose(markers.t, expected, rtol=0.0, atol=1e-6):
        raise ValueError(f"{markers.source}: C3D needs uniformly sampled frames; resample first")
    if markers.first_frame > _MAX_HEADER_FRAME:
        # The header's 16-bit word would wrap round to a wrong frame number.
        raise ValueError(
            f"{markers.source}: first frame {markers.first_frame} does not fit the C3D header (at most "
            f"{_MAX_HEADER_FRAME}); renumber it first (dataclasses.replace(markers, first_frame=1))"
        )
    c3d = ezc3d.c3d()
    c3d["parameters"]["POINT"]["RATE"]["value"] = [rate]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = list(markers.labels)
    c3d["parameters"]["POINT"]["UNITS"]["value"] = ["m"]
    # Without these the reloaded file starts at frame 0, 0 s, whatever slice was saved.
    c3d["header"]["points"]["first_frame"] = max(markers.first_frame, 1) - 1  # ezc3d counts from 0
    c3d.add_parameter(
        *T0_PARAMETER, [markers.t[0] * rate], "time of the first frame in frames: t[0] = T0_IN_FRAMES / POINT:RATE"
    )
    points = np.ones((4, len(markers.labels), markers.n_frames))
    points[:3] = np.transpose(markers.data, (2, 1, 0))
    c3d["data"]["points"] = points
    residuals = np.zeros((1, len(markers.labels), markers.n_frames))
    residuals[0][np.isnan(points[:3]).any(axis=0)] = -1.0
    c3d["data"]["meta_points"] = {"residuals": residuals}
    c3d.write(str(path))
