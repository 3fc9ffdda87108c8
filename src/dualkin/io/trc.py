"""Reading OpenSim / Motion Analysis TRC marker files."""

from __future__ import annotations

import os
import re
import warnings

import numpy as np

from .._markers import MarkerData
from ..errors import DataFileError, DataWarning
from ._common import (
    PathLike,
    one_line,
    printable,
    read_text,
    rows_to_array,
    show_path,
    unit_factor,
)

__all__ = ["read_trc"]

_N_HEADER_LINES = 5


def _splitter(lines: list[str]) -> re.Pattern[str] | str:
    """Cell separator of the header lines: tab (standard), comma, or runs of spaces."""
    head = "".join(lines[:_N_HEADER_LINES])
    if "\t" in head:
        return "\t"
    if "," in head:
        return ","
    return re.compile(r"\s+")


def _split(line: str, sep: re.Pattern[str] | str) -> list[str]:
    if isinstance(sep, str):
        return [c.strip() for c in line.split(sep)]
    return sep.split(line.strip())


def _header_info(keys: list[str], values: list[str]) -> dict[str, str]:
    """Pair the names of line 2 with the values of line 3.

    Some writers (OpenSim) leave empty cells between values (``100.0<tab><tab>100.0``)
    but not between names: when both lines hold as many non-empty cells, those are
    paired; otherwise cells are paired by position.
    """
    named = [k for k in keys if k]
    given = [v for v in values if v]
    if len(named) == len(given) and (len(named) != len(keys) or len(given) != len(values)):
        pairs = zip(named, given, strict=True)
    else:
        pairs = zip(keys, values, strict=False)
    return {k.lower(): v for k, v in pairs if k}


def _time_rate(frames: np.ndarray, times: np.ndarray) -> float | None:
    """Rate implied by the Time column (per frame number), None if it cannot say."""
    ok = np.isfinite(times) & np.isfinite(frames)
    if ok.sum() < 2:
        return None
    t, f = times[ok], frames[ok]
    steps = f[-1] - f[0]
    if not steps > 0:
        steps = float(ok.sum() - 1)
    span = t[-1] - t[0]
    if not span > 0:
        return None
    rate = float(steps / span)
    nearest = round(rate)
    if nearest > 0 and abs(rate - nearest) <= 1e-3 * rate:
        rate = float(nearest)
    return rate


#: Largest number of cells accepted on a header line (a label line of ~33000 markers).
_MAX_HEADER_CELLS = 100_000


def read_trc(path: PathLike, *, strict: bool = False) -> MarkerData:
    """Read a TRC (track row column) marker file.

    The five header lines are ``PathFileType…``, the names and the values of
    ``DataRate``, ``Units``, ``NumMarkers``…, the ``Frame#  Time  label…`` line and the
    ``X1 Y1 Z1…`` line; data rows follow (blank rows are skipped).  Cells may be
    separated by tabs (the OpenSim standard), commas or spaces; empty cells between the
    header values (as OpenSim writes them) are allowed.  Empty cells, ``NaN`` and rows
    cut short (trailing missing markers) are NaN.

    Honest about what the file holds:

    - a marker whose three coordinates are exactly 0 is missing (NaN, a gap): TRC has no
      other way to write a gap and OpenSim writes missing markers as ``0 0 0``; but a
      marker at exactly 0, 0, 0 in *every* frame (of two or more) is the origin of the
      frame the markers are given in (a segment frame), not a gap: it is kept, with a
      DataWarning;
    - when the ``Time`` column contradicts ``DataRate`` (by more than 0.5 % and 1.5 ms
      over the recording), the Time column's rate is used, with a
      :class:`~dualkin.errors.DataWarning`;
    - a last row that the file ends inside (no final newline, cells missing) is dropped
      with a DataWarning (a truncated file), never read with NaN or cut values;
      ``strict=True`` refuses the file;
    - a ``NumFrames`` different from the rows present gives a DataWarning; the rows are
      read (``strict=True`` refuses a file with fewer rows than ``NumFrames``).

    Parameters
    ----------
    path : str or os.PathLike
        A ``.trc`` file.
    strict : bool, default False
        Refuse a file that holds fewer frames than it announces or that ends inside its
        last row.

    Returns
    -------
    MarkerData
        ``points`` of shape (T, n, 3) in the header's ``Units`` (``"mm"`` if absent);
        ``rate`` is ``DataRate`` (else ``CameraRate``) unless the Time column says
        otherwise; ``first_frame`` is the first row's ``Frame#`` minus one.

    Raises
    ------
    DataFileError
        Missing, non-regular, empty or binary file; a first line that is not
        ``PathFileType``; a missing rate, unknown units, no labels, no data rows, a
        non-numeric cell, or an infinite value or one beyond ±1e9 (the message gives its
        line).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "trial.trc"
    >>> _ = path.write_text("PathFileType\\t4\\t(X/Y/Z)\\ttrial.trc\\n"
    ...                     "DataRate\\tUnits\\tNumMarkers\\n100\\tmm\\t1\\n"
    ...                     "Frame#\\tTime\\tRKNE\\n\\t\\tX1\\tY1\\tZ1\\n"
    ...                     "1\\t0.00\\t1.0\\t2.0\\t3.0\\n2\\t0.01\\t\\t\\t\\n")
    >>> md = read_trc(path)
    >>> md.labels, md.points[:, 0].tolist()
    (('RKNE',), [[1.0, 2.0, 3.0], [nan, nan, nan]])
    """
    name = show_path(path)
    text = read_text(path, "TRC")
    where = f"cannot read '{name}' as a TRC file"
    unterminated = bool(text) and not text.endswith(("\n", "\r"))
    lines = text.splitlines()
    del text
    if not lines or not lines[0].lstrip().lower().startswith("pathfiletype"):
        first = one_line((lines[0] if lines else "").rstrip(",\t "), 60)
        raise DataFileError(
            f"{where}: the first line should start with 'PathFileType', "
            f"found '{printable(first)}'"
        )
    if len(lines) < _N_HEADER_LINES:
        raise DataFileError(f"{where}: the header is cut short ({len(lines)} lines)")
    sep = _splitter(lines)
    for k in range(1, _N_HEADER_LINES):
        line = lines[k]
        n_cells = line.count(sep) if isinstance(sep, str) else len(line) // 2
        if n_cells > _MAX_HEADER_CELLS and (isinstance(sep, str) or len(line.split()) >
                                          _MAX_HEADER_CELLS):
            raise DataFileError(
                f"{where}: line {k + 1} has more than {_MAX_HEADER_CELLS} cells"
            )

    info = _header_info(_split(lines[1], sep), _split(lines[2], sep))
    rate_text = info.get("datarate") or info.get("camerarate") or ""
    try:
        rate = float(rate_text)
    except ValueError:
        rate = float("nan")
    if not (np.isfinite(rate) and 0 < rate <= 1e9):
        raise DataFileError(
            f"{where}: line 3 should give a positive DataRate, "
            f"found '{printable(one_line(rate_text, 40))}'"
        )
    unit_text = info.get("units") or "mm"
    try:
        units, factor = unit_factor(unit_text)
    except ValueError:
        raise DataFileError(
            f"{where}: unknown length units '{printable(one_line(unit_text, 40))}' "
            "in line 3; expected 'mm' or 'm'"
        ) from None

    label_cells = _split(lines[3], sep)
    if not label_cells or not label_cells[0].lower().startswith("frame"):
        raise DataFileError(
            f"{where}: line 4 should start with 'Frame#', "
            f"found '{printable(one_line(lines[3], 60))}'"
        )
    labels = [c for c in label_cells[2:] if c]
    if not labels:
        raise DataFileError(f"{where}: line 4 names no markers")
    n_declared = info.get("nummarkers", "")
    if n_declared.strip().isdigit() and int(n_declared) != len(labels):
        raise DataFileError(
            f"{where}: the header says {int(n_declared)} markers but line 4 names {len(labels)}"
        )
    n = len(labels)
    width = 2 + 3 * n  # Frame#, Time, coordinates

    rows: list[list[str]] = []
    linenos: list[int] = []
    limit = width + 1000  # separators allowed on a row (trailing empty cells)
    for lineno, line in enumerate(lines[_N_HEADER_LINES:], start=_N_HEADER_LINES + 1):
        stripped = line.strip()
        if not stripped or (isinstance(sep, str) and not stripped.strip(sep + " ")):
            continue  # blank, or only separators
        if isinstance(sep, str):
            if line.count(sep) > limit:
                raise DataFileError(
                    f"{where}: line {lineno} has {line.count(sep) + 1} cells; "
                    f"expected {width}"
                )
            row = line.split(sep)
        else:
            row = line.split()
        rows.append(row)
        linenos.append(lineno)
    del lines
    if rows and unterminated:  # the file ends inside its last row: it may have been cut
        cells = [c for c in rows[-1] if c.strip()]
        if len(cells) < width:
            if strict:
                raise DataFileError(f"{where}: the file ends inside its last row (line "
                                    f"{linenos[-1]}, {len(cells)} of {width} cells; strict "
                                    "reading)")
            warnings.warn(f"'{name}': the file ends inside its last row (line {linenos[-1]}, "
                          f"{len(cells)} of {width} cells): that row is left out, the "
                          f"{len(rows) - 1} rows before it are read (a truncated file?)",
                          DataWarning, stacklevel=2)
            rows.pop()
            linenos.pop()
        else:
            warnings.warn(f"'{name}': the file does not end with a newline; its last row "
                          f"(line {linenos[-1]}) is read as it is: check that the file was "
                          "not cut", DataWarning, stacklevel=2)
    if not rows:
        raise DataFileError(f"{where}: it holds no data rows")
    first_cell = rows[0][0].strip()
    try:
        float(first_cell)
    except ValueError:
        raise DataFileError(
            f"{where}: line {linenos[0]} should start with a frame number, "
            f"found '{printable(one_line(first_cell, 40))}'"
        ) from None
    table = rows_to_array(rows, width, where, linenos)
    del rows
    frames, times = table[:, 0], table[:, 1]
    points = table[:, 2:].reshape(len(table), n, 3)
    zero = (points == 0.0).all(axis=2)
    # 0, 0, 0 in every frame (of two or more): a segment frame's origin, not a gap
    origin = zero.all(axis=0) & (len(zero) >= 2)
    points[zero & ~origin] = np.nan  # "0 0 0" is how TRC writes a gap
    if origin.any():
        shown = ", ".join(f"'{printable(labels[i])}'" for i in np.flatnonzero(origin)[:5])
        more = "" if origin.sum() <= 5 else f" and {int(origin.sum()) - 5} more"
        warnings.warn(
            f"'{name}': marker {shown}{more} is at exactly 0, 0, 0 in every frame: read as "
            "the origin of the frame the markers are given in, not as a gap",
            DataWarning,
            stacklevel=2,
        )

    n_frames_text = info.get("numframes", "").strip()
    if n_frames_text.isdigit() and int(n_frames_text) != len(table):
        announced = int(n_frames_text)
        if strict and announced > len(table):
            raise DataFileError(f"{where}: the header announces {announced} frames "
                                f"(NumFrames), only {len(table)} rows are present (strict "
                                "reading)")
        present = (f"the header announces {announced} frames (NumFrames) but "
                   f"{len(table)} data rows are present")
        if announced > len(table):
            present += f" ({len(table)} of {announced} announced frames are present)"
        warnings.warn(
            f"'{name}': {present}; reading the {len(table)} rows",
            DataWarning,
            stacklevel=2,
        )
    time_rate = _time_rate(frames, times)
    if time_rate is not None:
        steps = len(table) - 1
        expected, observed = steps / rate, steps / time_rate
        if abs(observed - expected) > max(1.5e-3, 5e-3 * expected):
            warnings.warn(
                f"'{name}': DataRate is {rate:g} Hz but the Time column advances "
                f"{1.0 / time_rate:.6g} s per frame ({time_rate:g} Hz); using {time_rate:g} Hz",
                DataWarning,
                stacklevel=2,
            )
            rate = time_rate

    frame0 = float(frames[0])
    if factor != 1.0:
        points *= factor
    first_row = int(frame0) - 1 if np.isfinite(frame0) and abs(frame0) < 2**62 else 0
    return MarkerData(labels=tuple(labels), points=points, rate=rate, units=units,
                      first_frame=max(first_row, 0), source=os.fsdecode(path))
