"""Writing marker trajectories: C3D (Intel floating-point) and TRC files.

Both writers take a :class:`~dualkin.io.MarkerData`, write atomically (a temporary
file renamed into place, never a partial file) and refuse to overwrite an existing
file unless ``force=True``.  Missing markers (NaN) are written as the format's
"missing" value, so that :func:`~dualkin.io.read_markers` gives the same NaN back.

The C3D writer needs no third-party package: it writes the header, a parameter
section (groups ``POINT``, ``ANALOG`` and ``TRIAL``) and the point data in the
Intel (little-endian) floating-point layout, ``POINT:SCALE = -1``.  Files are read
back by ezc3d, by the ``c3d`` package and by dualkin's own reader.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence

import numpy as np

from .._markers import MarkerData
from ._common import PathLike
from .atomic import OutputSet, atomic_write_bytes

__all__ = ["write_c3d", "write_trc"]

_BLOCK = 512
_INTEL = 84  # processor type: Intel (little-endian integers, IEEE floats)
#: Most frames the C3D header can count (16-bit last-frame word).
C3D_MAX_FRAMES = 65535
_MAX_DIM = 255  # one parameter dimension is one byte


def _check(markers: object, fmt: str) -> MarkerData:
    if not isinstance(markers, MarkerData):
        raise TypeError(f"write_{fmt}: expected a MarkerData, got {type(markers).__name__}")
    if markers.n_markers == 0:
        raise ValueError(f"write_{fmt}: no markers to write")
    if markers.n_frames == 0:
        raise ValueError(f"write_{fmt}: no frames to write")
    return markers


# ------------------------------------------------------------------------ C3D
def _name(text: str) -> bytes:
    raw = text.upper().encode("ascii")
    if not 0 < len(raw) <= 127:
        raise ValueError(f"C3D parameter name {text!r}: 1 to 127 ASCII characters")
    return raw


def _param(group_id: int, name: str, kind: str, value: object) -> bytes:
    """One parameter record, without its 'offset to next' field filled in (0)."""
    if kind == "int16":
        vals = np.asarray(value, dtype="<i2").reshape(-1)
        dims = [] if vals.size == 1 else [vals.size]
        body = struct.pack("<bB", 2, len(dims)) + bytes(dims) + vals.tobytes()
    elif kind == "float":
        vals = np.asarray(value, dtype="<f4").reshape(-1)
        dims = [] if vals.size == 1 else [vals.size]
        body = struct.pack("<bB", 4, len(dims)) + bytes(dims) + vals.tobytes()
    else:  # "char": a string, or a column of equal-width strings
        strings = [value] if isinstance(value, str) else list(value)  # type: ignore[call-overload]
        enc = [s.encode("ascii") for s in strings]
        width = max(1, max(len(e) for e in enc))
        if width > _MAX_DIM:
            raise ValueError(f"C3D parameter {name}: text longer than {_MAX_DIM} bytes")
        data = b"".join(e.ljust(width) for e in enc)
        dims = [width] if isinstance(value, str) else [width, len(enc)]
        body = struct.pack("<bB", -1, len(dims)) + bytes(dims) + data
    nm = _name(name)
    return struct.pack("<bb", len(nm), group_id) + nm + b"\0\0" + body + b"\0"


def _group(group_id: int, name: str) -> bytes:
    nm = _name(name)
    return struct.pack("<bb", len(nm), -group_id) + nm + b"\0\0" + b"\0"


def _chain(records: Sequence[bytes]) -> bytes:
    """Fill in each record's offset to the next one (0 for the last: end of parameters)."""
    out = bytearray()
    for i, rec in enumerate(records):
        n = rec[0]
        offset_at = 2 + n  # after nchars, id and the name
        nxt = 0 if i == len(records) - 1 else len(rec) - offset_at
        out += rec[:offset_at] + struct.pack("<h", nxt) + rec[offset_at + 2:]
    return bytes(out)


def _chunks(labels: Sequence[str]) -> list[list[str]]:
    return [list(labels[i:i + _MAX_DIM]) for i in range(0, len(labels), _MAX_DIM)]


def _c3d_bytes(md: MarkerData) -> bytes:
    n, T = md.n_markers, md.n_frames
    if T > C3D_MAX_FRAMES:
        raise ValueError(f"write_c3d: {T} frames; a C3D header counts at most {C3D_MAX_FRAMES}")
    first = md.first_frame + 1  # C3D frames count from 1
    last = first + T - 1
    if last > C3D_MAX_FRAMES:
        first, last = 1, T  # keep the header's 16-bit frame numbers valid
    rate = float(md.rate)

    def records(data_start: int) -> list[bytes]:
        recs = [_group(1, "POINT"),
                _param(1, "USED", "int16", n),
                _param(1, "SCALE", "float", -1.0),
                _param(1, "RATE", "float", rate),
                _param(1, "DATA_START", "int16", data_start),
                _param(1, "FRAMES", "int16", min(T, 32767)),
                _param(1, "UNITS", "char", md.units)]
        for k, chunk in enumerate(_chunks(md.labels)):
            suffix = "" if k == 0 else str(k + 1)
            recs.append(_param(1, f"LABELS{suffix}", "char", chunk))
            recs.append(_param(1, f"DESCRIPTIONS{suffix}", "char", [""] * len(chunk)))
        recs += [_group(2, "ANALOG"),
                 _param(2, "USED", "int16", 0),
                 _group(3, "TRIAL"),
                 _param(3, "ACTUAL_START_FIELD", "int16", [first, 0]),
                 _param(3, "ACTUAL_END_FIELD", "int16", [last, 0])]
        return recs

    # the parameter section's size does not depend on DATA_START's value
    size = 4 + len(_chain(records(0)))
    n_param_blocks = math.ceil(size / _BLOCK)
    data_start = 2 + n_param_blocks
    params = struct.pack("<BBBB", 1, 0x50, n_param_blocks, _INTEL) + _chain(records(data_start))
    params = params.ljust(n_param_blocks * _BLOCK, b"\0")

    header = bytearray(_BLOCK)
    struct.pack_into("<BB", header, 0, 2, 0x50)
    struct.pack_into("<HHHHH", header, 2, n, 0, first, last, 0)
    struct.pack_into("<f", header, 12, -1.0)
    struct.pack_into("<HH", header, 16, data_start, 0)
    struct.pack_into("<f", header, 20, rate)
    struct.pack_into("<H", header, 2 * 149, 0x3039)  # the "4-character labels" key

    pts = np.asarray(md.points, dtype=np.float64)
    missing = np.asarray(np.isnan(pts).any(axis=2), dtype=bool)  # (T, n)
    frame = np.zeros((T, n, 4), dtype="<f4")
    frame[..., :3] = np.where(missing[..., None], 0.0, pts)
    frame[..., 3] = np.where(missing, -1.0, 0.0)  # residual: -1 = invalid, 0 = valid
    data = frame.tobytes()
    data = data.ljust(math.ceil(len(data) / _BLOCK) * _BLOCK, b"\0")
    return bytes(header) + params + data


def _emit(path: PathLike, payload: bytes, force: bool, outputs: OutputSet | None) -> None:
    """Write ``payload`` at once (atomically), or into ``outputs`` to commit with the rest."""
    if outputs is None:
        atomic_write_bytes(path, payload, force=force)
        return
    if path not in outputs:
        outputs.add(path)
    outputs.write_bytes(path, payload)


def write_c3d(path: PathLike, markers: MarkerData, *, force: bool = False,
              outputs: OutputSet | None = None) -> None:
    """Write marker trajectories as a C3D file (Intel floating-point format).

    Parameters
    ----------
    path : str or os.PathLike
        Output file (``.c3d``); its directory must exist.
    markers : MarkerData
        Points of shape (T, n, 3) in ``markers.units`` (written as POINT:UNITS),
        NaN where a marker is missing (written with residual −1: invalid).  At most
        65535 frames (the header's frame count is 16-bit).
    force : bool, default False
        Overwrite ``path`` if it exists.
    outputs : OutputSet, optional
        Write into this set of a command's outputs (``path`` added to it if need be),
        committed with the others; ``force`` is then the set's.

    Notes
    -----
    POINT:LABELS (then LABELS2… beyond 255 markers), POINT:UNITS, POINT:RATE,
    POINT:SCALE = −1 (floating point), POINT:DATA_START and POINT:USED are written;
    the header's first frame is ``markers.first_frame + 1`` (C3D counts from 1).
    Coordinates are stored as 32-bit floats (about 7 significant digits: 0.1 µm at
    1.4 m).  No analog data.  As in TRC files, a marker at exactly (0, 0, 0) reads back
    as a gap.

    Raises
    ------
    OutputExistsError
        ``path`` exists and ``force`` is false.
    DataFileError
        The file cannot be written.
    TypeError
        ``markers`` is not a :class:`MarkerData`.
    ValueError
        No markers or frames, more than 65535 frames, or a label that is not ASCII
        or longer than 255 characters.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from dualkin.io import MarkerData, read_markers
    >>> pts = np.array([[[0.25, 0.0, 0.0], [1.0, 2.0, 3.0]],
    ...                 [[0.5, 0.0, 0.0], [np.nan, np.nan, np.nan]]])
    >>> md = MarkerData(["A", "B"], pts, rate=100.0, units="mm")
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "trial.c3d"
    >>> write_c3d(out, md)
    >>> back = read_markers(out)
    >>> back.labels, bool(np.array_equal(back.points, pts, equal_nan=True))
    (('A', 'B'), True)
    """
    md = _check(markers, "c3d")
    try:
        payload = _c3d_bytes(md)
    except UnicodeEncodeError as exc:
        raise ValueError(f"write_c3d: a label is not ASCII ({exc.object!r})") from None
    _emit(path, payload, force, outputs)


# ------------------------------------------------------------------------ TRC
def _cell(v: float) -> str:
    return "" if math.isnan(v) else repr(v)


def write_trc(path: PathLike, markers: MarkerData, *, force: bool = False,
              outputs: OutputSet | None = None) -> None:
    """Write marker trajectories as a TRC file (tab-separated, OpenSim's layout).

    Parameters
    ----------
    path : str or os.PathLike
        Output file (``.trc``); its directory must exist.
    markers : MarkerData
        Points of shape (T, n, 3) in ``markers.units``; NaN (a missing marker) is
        written as empty cells.
    force : bool, default False
        Overwrite ``path`` if it exists.
    outputs : OutputSet, optional
        Write into this set of a command's outputs (``path`` added to it if need be),
        committed with the others; ``force`` is then the set's.

    Notes
    -----
    Five header lines (``PathFileType 4 (X/Y/Z)``, the names and values of
    ``DataRate``, ``CameraRate``, ``NumFrames``, ``NumMarkers``, ``Units``…, the
    ``Frame#  Time  label…`` line and the ``X1 Y1 Z1…`` line), a blank line, then one
    row per frame: ``Frame#`` = ``first_frame + 1 + t`` (TRC counts from 1), the time
    in seconds and the coordinates (shortest exact decimal form: a lossless round trip).
    A marker at exactly (0, 0, 0) is written as such, but dualkin's readers take three
    exact zeros for a gap (as many capture systems write them; see docs/file-formats.md).

    Raises
    ------
    OutputExistsError
        ``path`` exists and ``force`` is false.
    DataFileError
        The file cannot be written.
    TypeError
        ``markers`` is not a :class:`MarkerData`.
    ValueError
        No markers or frames, or a label with a tab or a line break.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from dualkin.io import MarkerData, read_markers
    >>> pts = np.array([[[0.25, 0.0, 0.0], [1.0, 2.0, 3.0]],
    ...                 [[0.5, 0.0, 0.0], [np.nan, np.nan, np.nan]]])
    >>> md = MarkerData(["A", "B"], pts, rate=100.0, units="mm")
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "trial.trc"
    >>> write_trc(out, md)
    >>> back = read_markers(out)
    >>> back.labels, bool(np.array_equal(back.points, pts, equal_nan=True))
    (('A', 'B'), True)
    """
    md = _check(markers, "trc")
    for lab in md.labels:
        if any(c in lab for c in "\t\r\n"):
            raise ValueError(f"write_trc: label {lab!r} holds a tab or a line break")
    n, T = md.n_markers, md.n_frames
    name = str(path).replace("\\", "/").rsplit("/", 1)[-1]
    rate = f"{md.rate:g}"
    first = md.first_frame + 1
    lines = [
        f"PathFileType\t4\t(X/Y/Z)\t{name}",
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\t"
        "OrigDataStartFrame\tOrigNumFrames",
        f"{rate}\t{rate}\t{T}\t{n}\t{md.units}\t{rate}\t{first}\t{T}",
        "Frame#\tTime\t" + "\t".join(f"{lab}\t\t" for lab in md.labels).rstrip("\t"),
        "\t\t" + "\t".join(f"X{k}\tY{k}\tZ{k}" for k in range(1, n + 1)),
        "",
    ]
    pts = np.asarray(md.points, dtype=np.float64).reshape(T, 3 * n)
    times = md.times
    for t in range(T):
        cells = [_cell(float(v)) for v in pts[t]]
        lines.append(f"{first + t}\t{float(times[t])!r}\t" + "\t".join(cells))
    _emit(path, ("\n".join(lines) + "\n").encode("utf-8"), force, outputs)
