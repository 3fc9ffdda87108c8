"""Reading OpenSim / Motion Analysis TRC marker files."""

from __future__ import annotations

import re

import numpy as np

from .._markers import MarkerData
from ..errors import DataFileError
from ._common import PathLike, bad_cell, one_line, parse_row, read_text, unit_factor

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


def read_trc(path: PathLike) -> MarkerData:
    """Read a TRC (track row column) marker file.

    The five header lines are ``PathFileType…``, the names and the values of
    ``DataRate``, ``Units``, ``NumMarkers``…, the ``Frame#  Time  label…`` line and the
    ``X1 Y1 Z1…`` line; data rows follow (blank rows are skipped).  Cells may be
    separated by tabs (the OpenSim standard), commas or spaces.  Empty cells, ``NaN``
    and rows cut short (trailing missing markers) are NaN.  ``NumFrames`` in the
    header is not trusted: every data row is read.

    Parameters
    ----------
    path : str or os.PathLike
        A ``.trc`` file.

    Returns
    -------
    MarkerData
        ``points`` of shape (T, n, 3) in the header's ``Units`` (``"mm"`` if absent);
        ``rate`` is ``DataRate`` (else ``CameraRate``); ``first_frame`` is the first
        row's ``Frame#`` minus one.

    Raises
    ------
    DataFileError
        Missing, empty or binary file; a first line that is not ``PathFileType``; a
        missing rate, unknown units, no labels, no data rows, or a non-numeric cell
        (the message gives its line).
    """
    text = read_text(path, "TRC")
    where = f"cannot read '{path}' as a TRC file"
    lines = text.splitlines()
    if not lines or not lines[0].lstrip().lower().startswith("pathfiletype"):
        first = one_line((lines[0] if lines else "").rstrip(",\t "), 60)
        raise DataFileError(
            f"{where}: the first line should start with 'PathFileType', found {first!r}"
        )
    if len(lines) < _N_HEADER_LINES:
        raise DataFileError(f"{where}: the header is cut short ({len(lines)} lines)")
    sep = _splitter(lines)

    keys = _split(lines[1], sep)
    values = _split(lines[2], sep)
    info = {k.lower(): v for k, v in zip(keys, values, strict=False) if k}
    rate_text = info.get("datarate") or info.get("camerarate") or ""
    try:
        rate = float(rate_text)
    except ValueError:
        rate = float("nan")
    if not (np.isfinite(rate) and rate > 0):
        raise DataFileError(
            f"{where}: line 3 should give a positive DataRate, found {one_line(rate_text, 40)!r}"
        )
    try:
        units, factor = unit_factor(info.get("units") or "mm")
    except ValueError as exc:
        raise DataFileError(f"{where}: {exc}") from None

    label_cells = _split(lines[3], sep)
    if not label_cells or not label_cells[0].lower().startswith("frame"):
        raise DataFileError(
            f"{where}: line 4 should start with 'Frame#', found {one_line(lines[3], 60)!r}"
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
    width = 3 * n

    rows: list[list[float]] = []
    frame0: float | None = None
    for lineno, line in enumerate(lines[_N_HEADER_LINES:], start=_N_HEADER_LINES + 1):
        if not line.strip():
            continue
        cells = _split(line, sep)
        if not any(cells):
            continue
        if frame0 is None:
            try:
                frame0 = float(cells[0])
            except ValueError:
                raise DataFileError(
                    f"{where}: line {lineno} should start with a frame number, "
                    f"found {one_line(cells[0], 40)!r}"
                ) from None
        vals = parse_row(cells[2:], width)
        if vals is None:
            raise DataFileError(f"{where}: line {lineno}: {bad_cell(cells[2:], width)}")
        rows.append(vals)
    if not rows:
        raise DataFileError(f"{where}: it holds no data rows")

    return MarkerData.from_rows(rows, labels, rate=rate, units=units, factor=factor,
                                frame0=frame0, source=str(path))
