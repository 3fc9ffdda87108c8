"""Reading the ``Trajectories`` section of Vicon Nexus CSV exports."""

from __future__ import annotations

import csv
import os
from io import StringIO

import numpy as np

from .._markers import MarkerData
from ..errors import DataFileError
from ._common import PathLike, one_line, printable, read_text, rows_to_array, show_path, unit_factor

__all__ = ["read_vicon_csv"]


def _is_blank(row: list[str]) -> bool:
    return not any(c.strip() for c in row)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def read_vicon_csv(path: PathLike, *, strict: bool = False) -> MarkerData:
    """Read the marker trajectories of a Vicon Nexus CSV export.

    The file is a series of sections (``Devices``, ``Trajectories``, ``Model Outputs``…)
    separated by blank lines; only ``Trajectories`` is read.  It consists of the section
    name, the rate, a row of labels (one every three columns, e.g. ``Subject:LELB``), a
    ``Frame, Sub Frame, X, Y, Z…`` row, an optional units row (``mm``) and the data
    rows.  Empty cells (gaps) are NaN.

    Parameters
    ----------
    path : str or os.PathLike
        A ``.csv`` file exported by Vicon Nexus.
    strict : bool, default False
        Accepted for :func:`~dualkin.io.read_markers`; a Vicon CSV announces no frame
        count, so there is nothing more to refuse.

    Returns
    -------
    MarkerData
        ``points`` of shape (T, n, 3) in the units of the units row (``"mm"`` if it is
        absent); ``first_frame`` is the first row's ``Frame`` minus one.

    Raises
    ------
    DataFileError
        Missing, empty or binary file; no ``Trajectories`` section (e.g. some other
        CSV); a malformed header; no data rows; a non-numeric cell (with its line).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "trial.csv"
    >>> _ = path.write_text("Trajectories\\n100\\n,,S:LELB,,\\nFrame,Sub Frame,X,Y,Z\\n"
    ...                     ",,mm,mm,mm\\n1,0,10.5,20.0,30.0\\n2,0,,,\\n")
    >>> md = read_vicon_csv(path)
    >>> md.labels, md.units, md.points[:, 0].tolist()
    (('S:LELB',), 'mm', [[10.5, 20.0, 30.0], [nan, nan, nan]])
    """
    text = read_text(path, "Vicon CSV")
    where = f"cannot read '{show_path(path)}' as a Vicon CSV file"
    try:
        rows = list(csv.reader(StringIO(text, newline="")))
    except csv.Error as exc:
        raise DataFileError(f"{where}: {one_line(exc)}") from None

    start = next(
        (i for i, r in enumerate(rows) if r and r[0].strip().lower() == "trajectories"), None
    )
    if start is None:
        first = one_line(",".join(rows[0]).rstrip(",\t ") if rows else "", 60)
        hint = " (it looks like a TRC file)" if first.lower().startswith("pathfiletype") else ""
        raise DataFileError(
            f"{where}: no 'Trajectories' section{hint}; the file starts with {first!r}"
        )
    header = rows[start + 1 : start + 4]
    if len(header) < 3:
        raise DataFileError(f"{where}: the Trajectories header is cut short")
    rate_row, label_row, column_row = header
    lineno = start + 2  # 1-based line of the rate row
    rate_text = rate_row[0].strip() if rate_row else ""
    rate = float(rate_text) if _is_number(rate_text) else float("nan")
    if not (np.isfinite(rate) and 0 < rate <= 1e9):
        raise DataFileError(
            f"{where}: line {lineno} should give the rate in Hz, found {one_line(rate_text, 40)!r}"
        )
    if not column_row or not column_row[0].strip().lower().startswith("frame"):
        found = one_line(",".join(column_row[:3]), 60)
        raise DataFileError(
            f"{where}: line {lineno + 2} should start with 'Frame', found {found!r}"
        )
    columns = [j for j, c in enumerate(label_row) if c.strip()]
    if not columns:
        raise DataFileError(f"{where}: line {lineno + 1} names no markers")
    labels = [label_row[j].strip() for j in columns]
    col0 = columns[0]
    n = len(labels)
    if columns != list(range(col0, col0 + 3 * n, 3)):
        raise DataFileError(
            f"{where}: line {lineno + 1}: marker labels should sit every third column"
        )
    width = 3 * n

    data_start = start + 4
    unit_text = "mm"
    if data_start < len(rows) and rows[data_start] and not _is_number(rows[data_start][0]):
        unit_row = rows[data_start]
        if not _is_blank(unit_row) and not unit_row[0].strip():
            unit_text = next((c.strip() for c in unit_row[col0:] if c.strip()), "mm")
            data_start += 1
    try:
        units, factor = unit_factor(unit_text)
    except ValueError as exc:
        raise DataFileError(f"{where}: line {data_start}: {exc}") from None

    cells: list[list[str]] = []
    linenos: list[int] = []
    frame0: float | None = None
    for i in range(data_start, len(rows)):
        row = rows[i]
        if _is_blank(row):
            break  # end of the section
        first_cell = row[0].strip()
        if not _is_number(first_cell):
            if cells:
                break  # next section without a blank line
            raise DataFileError(
                f"{where}: line {i + 1} should start with a frame number, "
                f"found '{printable(one_line(first_cell, 40))}'"
            )
        if frame0 is None:
            frame0 = float(first_cell)
        cells.append(row[col0:])
        linenos.append(i + 1)
    if not cells:
        raise DataFileError(f"{where}: the Trajectories section holds no data rows")
    values = rows_to_array(cells, width, where, linenos)
    del cells, rows
    points = values.reshape(len(values), n, 3)
    if factor != 1.0:
        points *= factor
    first_row = int(frame0) - 1 if frame0 is not None and abs(frame0) < 2**62 else 0
    return MarkerData(labels=tuple(labels), points=points, rate=rate, units=units,
                      first_frame=max(first_row, 0), source=os.fsdecode(path))
