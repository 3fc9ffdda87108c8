"""Writing result tables: CSV (one header row, one row per record) and JSON (``meta`` + ``rows``).

Columns are 1-D arrays of equal length; booleans are written as 1/0 in CSV and true/false in
JSON, integers as integers, floats with the shortest repr that reads back exactly (``nan``,
``inf`` in CSV; ``null`` for NaN and the strings ``"inf"``/``"-inf"`` in JSON).  The text is
built column by column (no per-cell Python branching) and written atomically.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ._common import PathLike
from .atomic import atomic_write_text

__all__ = ["table_text", "write_table"]


def _csv_cells(col: np.ndarray) -> list[str]:
    a = np.asarray(col)
    if a.dtype == np.bool_:
        return np.where(a, "1", "0").tolist()
    if a.dtype.kind in "iu":
        return [str(v) for v in a.tolist()]
    return [repr(v) for v in a.astype(np.float64).tolist()]


def _json_values(col: np.ndarray) -> list[Any]:
    a = np.asarray(col)
    if a.dtype == np.bool_ or a.dtype.kind in "iu":
        return a.tolist()
    vals = a.astype(np.float64).tolist()
    return [v if math.isfinite(v) else (None if math.isnan(v) else str(v)) for v in vals]


def table_text(columns: Mapping[str, Any], fmt: str = "csv") -> str:
    """The text of a table in ``fmt`` ("csv" or "json": a list of row objects).

    Examples
    --------
    >>> print(table_text({"frame": np.array([0, 1]), "ok": np.array([True, False]),
    ...                   "x": np.array([0.5, np.nan])}), end="")
    frame,ok,x
    0,1,0.5
    1,0,nan
    """
    names = list(columns)
    if fmt == "json":
        cols = [_json_values(columns[k]) for k in names]
        rows = [dict(zip(names, vals, strict=True)) for vals in zip(*cols, strict=True)]
        return json.dumps(rows, indent=1) + "\n"
    if fmt != "csv":
        raise ValueError(f"table format must be 'csv' or 'json', got {fmt!r}")
    cols = [_csv_cells(columns[k]) for k in names]
    body = "".join(",".join(row) + "\n" for row in zip(*cols, strict=True))
    return ",".join(names) + "\n" + body


def write_table(path: PathLike, columns: Mapping[str, Any], *, force: bool = False,
                meta: Mapping[str, Any] | None = None) -> None:
    """Write a table to ``path`` (.csv, or .json with a ``meta`` object), atomically.

    Raises
    ------
    ValueError
        Another extension.
    OutputExistsError
        ``path`` exists and ``force`` is False.
    """
    p = Path(path)
    ext = p.suffix.lower()
    if ext == ".json":
        rows = json.loads(table_text(columns, "json"))
        text = json.dumps({"meta": dict(meta or {}), "rows": rows}, indent=1) + "\n"
    elif ext == ".csv":
        text = table_text(columns, "csv")
    else:
        raise ValueError(f"output '{p}': use a .csv or .json file name")
    atomic_write_text(p, text, force=force)
