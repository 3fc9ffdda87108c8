"""Writing result tables: CSV (one header row, one row per record), JSON (``meta`` + ``rows``)
and an aligned text table for terminals.

Columns are 1-D arrays of equal length; booleans are written as 1/0 in CSV and true/false in
JSON, integers as integers, floats with the shortest repr that reads back exactly (``nan``,
``inf`` in CSV; ``null`` for NaN and the strings ``"inf"``/``"-inf"`` in JSON).  The text is
built column by column (no per-cell Python branching) and written in chunks of
:data:`CHUNK_ROWS` rows by a :class:`TableWriter`, so memory stays bounded however long the
table; :func:`write_table` writes a file atomically (through an
:class:`~dualkin.io.OutputSet`).

The JSON layout is ``{"meta": {...}, "rows": [{...}, {...}]}`` with one row object per line.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import IO, Any, Literal

import numpy as np

from ._common import PathLike
from .atomic import OutputSet

__all__ = ["CHUNK_ROWS", "TableWriter", "table_text", "write_table"]

#: Rows formatted at a time by :func:`write_table` and the command line.
CHUNK_ROWS = 1 << 16

#: Column width of floats in the aligned text table (``%.6g`` fits in 12 characters except
#: for 3-digit exponents).
_FLOAT_WIDTH = 12


def _csv_cells(col: np.ndarray) -> list[str]:
    a = np.asarray(col)
    if a.dtype == np.bool_:
        return np.where(a, "1", "0").tolist()
    if a.dtype.kind in "iu":
        return [str(v) for v in a.tolist()]
    return [repr(v) for v in a.astype(np.float64).tolist()]


def _json_cells(col: np.ndarray) -> list[str]:
    """The JSON text of each value of a column."""
    a = np.asarray(col)
    if a.dtype == np.bool_:
        return np.where(a, "true", "false").tolist()
    if a.dtype.kind in "iu":
        return [str(v) for v in a.tolist()]
    f = a.astype(np.float64)
    cells = [repr(v) for v in f.tolist()]
    for i in np.flatnonzero(~np.isfinite(f)).tolist():
        v = f[i]
        cells[i] = "null" if math.isnan(v) else ('"inf"' if v > 0 else '"-inf"')
    return cells


def _json_values(col: np.ndarray) -> list[Any]:
    a = np.asarray(col)
    if a.dtype == np.bool_ or a.dtype.kind in "iu":
        return a.tolist()
    vals = a.astype(np.float64).tolist()
    return [v if math.isfinite(v) else (None if math.isnan(v) else str(v)) for v in vals]


def _text_cells(col: np.ndarray, width: int) -> list[str]:
    a = np.asarray(col)
    if a.dtype == np.bool_:
        return [s.rjust(width) for s in np.where(a, "yes", "no").tolist()]
    if a.dtype.kind in "iu":
        return [str(v).rjust(width) for v in a.tolist()]
    return [f"{v:>{width}.6g}" for v in a.astype(np.float64).tolist()]


class TableWriter:
    """Write a table to a binary file chunk by chunk: CSV, JSON or aligned text.

    Call :meth:`write` with successive chunks of rows (the same column names each
    time), then :meth:`close` (also done by leaving a ``with`` block), which writes
    the end of the JSON document.  Memory is bounded by the largest chunk.

    Parameters
    ----------
    fh : binary file
        Where to write (e.g. from :meth:`OutputSet.open`, or ``sys.stdout.buffer``).
    fmt : {"csv", "json", "text"}
        CSV (header row, one row per record), JSON (``{"meta": ..., "rows": [...]}``,
        one row object per line), or a text table with right-aligned columns for a
        terminal (floats with 6 significant digits, booleans yes/no).
    meta : mapping, optional
        JSON only: the ``meta`` object (JSON-ready values).

    Examples
    --------
    >>> import io
    >>> buf = io.BytesIO()
    >>> with TableWriter(buf, "json", meta={"units": "mm"}) as w:
    ...     w.write({"frame": np.array([0, 1]), "x": np.array([0.5, np.nan])})
    ...     w.write({"frame": np.array([2]), "x": np.array([np.inf])})
    >>> doc = json.loads(buf.getvalue())
    >>> doc["meta"], doc["rows"][1], doc["rows"][2]
    ({'units': 'mm'}, {'frame': 1, 'x': None}, {'frame': 2, 'x': 'inf'})
    >>> buf = io.BytesIO()
    >>> with TableWriter(buf, "text") as w:
    ...     w.write({"index": np.array([0, 1]), "angle": np.array([90.0, 1e-9]),
    ...              "ok": np.array([True, False])})
    >>> print(buf.getvalue().decode(), end="")
      index         angle   ok
          0            90  yes
          1         1e-09   no
    """

    def __init__(self, fh: IO[bytes], fmt: Literal["csv", "json", "text"] = "csv", *,
                 meta: Mapping[str, Any] | None = None) -> None:
        if fmt not in ("csv", "json", "text"):
            raise ValueError(f"table format must be 'csv', 'json' or 'text', got {fmt!r}")
        self.fh = fh
        self.fmt = fmt
        self.meta = dict(meta or {})
        self.names: list[str] | None = None
        self.rows = 0
        self._widths: list[int] = []
        self._template = ""
        self._closed = False

    def _start(self, columns: Mapping[str, Any]) -> None:
        names = list(columns)
        self.names = names
        if self.fmt == "csv":
            self._emit(",".join(names) + "\n")
        elif self.fmt == "json":
            head = json.dumps({"meta": self.meta}, indent=1)
            self._emit(head[: head.rindex("}")].rstrip() + ',\n "rows": [\n')
            self._template = "  {" + ", ".join(
                json.dumps(k).replace("%", "%%") + ": %s" for k in names) + "}"
        else:
            for k in names:
                a = np.asarray(columns[k])
                if a.dtype == np.bool_:
                    w = 3
                elif a.dtype.kind in "iu":
                    w = max(len(str(int(a.max()))) if a.size else 1, 5)
                else:
                    w = _FLOAT_WIDTH
                self._widths.append(max(w, len(k)) + 2)
            self._emit("".join(k.rjust(w) for k, w in zip(names, self._widths, strict=True))
                       + "\n")

    def _emit(self, text: str) -> None:
        self.fh.write(text.encode("utf-8"))

    def write(self, columns: Mapping[str, Any]) -> None:
        """Append the rows of ``columns`` (1-D arrays of equal length)."""
        if self._closed:
            raise ValueError("TableWriter: write() after close()")
        if self.names is None:
            self._start(columns)
        elif list(columns) != self.names:
            raise ValueError(f"TableWriter: columns {list(columns)} differ from {self.names}")
        names = self.names
        assert names is not None
        lengths = {len(np.asarray(columns[k])) for k in names}
        if len(lengths) > 1:
            raise ValueError(f"TableWriter: columns of different lengths {sorted(lengths)}")
        n = lengths.pop() if lengths else 0
        if n == 0:
            return
        if self.fmt == "csv":
            cells = [_csv_cells(columns[k]) for k in names]
            self._emit("".join([",".join(row) + "\n" for row in zip(*cells, strict=True)]))
        elif self.fmt == "json":
            cells = [_json_cells(columns[k]) for k in names]
            tpl = self._template
            body = ",\n".join([tpl % row for row in zip(*cells, strict=True)])
            self._emit((",\n" if self.rows else "") + body)
        else:
            cells = [_text_cells(columns[k], w) for k, w in zip(names, self._widths,
                                                                 strict=True)]
            self._emit("".join(["".join(row) + "\n" for row in zip(*cells, strict=True)]))
        self.rows += n

    def close(self) -> None:
        """Finish the document (JSON: close the rows and the object)."""
        if self._closed:
            return
        if self.names is None and self.fmt == "json":
            head = json.dumps({"meta": self.meta}, indent=1)
            self._emit(head[: head.rindex("}")].rstrip() + ',\n "rows": [')
        if self.fmt == "json":
            self._emit("\n ]\n}\n")
        self._closed = True

    def __enter__(self) -> TableWriter:
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        if exc_type is None:
            self.close()


def _chunks(columns: Mapping[str, Any], rows: int) -> Iterable[dict[str, np.ndarray]]:
    arrays = {k: np.asarray(v) for k, v in columns.items()}
    n = max((len(a) for a in arrays.values()), default=0)
    for lo in range(0, max(n, 1), rows):
        yield {k: a[lo: lo + rows] for k, a in arrays.items()}


def table_text(columns: Mapping[str, Any], fmt: str = "csv") -> str:
    """The text of a table in ``fmt`` ("csv", "text", or "json": a list of row objects).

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
    if fmt not in ("csv", "text"):
        raise ValueError(f"table format must be 'csv', 'text' or 'json', got {fmt!r}")
    import io

    buf = io.BytesIO()
    with TableWriter(buf, fmt) as w:  # type: ignore[arg-type]
        w.write(columns)
    return buf.getvalue().decode("utf-8")


def write_table(path: PathLike, columns: Mapping[str, Any], *, force: bool = False,
                meta: Mapping[str, Any] | None = None,
                outputs: OutputSet | None = None) -> None:
    """Write a table to ``path`` (.csv, or .json with a ``meta`` object), atomically.

    The text is written in chunks of :data:`CHUNK_ROWS` rows (bounded memory) into a
    temporary file renamed into place at the end.

    Parameters
    ----------
    path : str or os.PathLike
        A ``.csv`` or ``.json`` file.
    columns : mapping of str to array, each shape (K,)
        The table.
    force : bool
        Overwrite an existing file (ignored with ``outputs``: the set's ``force`` applies).
    meta : mapping, optional
        JSON only: the ``meta`` object.
    outputs : OutputSet, optional
        Write into this set (``path`` added to it if it is not yet), to be committed with
        the command's other outputs; by default the file is committed at once.

    Raises
    ------
    ValueError
        Another extension.
    OutputExistsError
        ``path`` exists and ``force`` is False.

    Examples
    --------
    >>> import tempfile, pathlib, json
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> cols = {"frame": np.arange(3), "angle": np.array([0.5, np.nan, 2.0])}
    >>> write_table(d / "t.csv", cols)
    >>> print((d / "t.csv").read_text(), end="")
    frame,angle
    0,0.5
    1,nan
    2,2.0
    >>> write_table(d / "t.json", cols, meta={"units": "mm"})
    >>> json.loads((d / "t.json").read_text())["rows"][1]
    {'frame': 1, 'angle': None}
    """
    p = Path(path)
    ext = p.suffix.lower()
    if ext not in (".csv", ".json"):
        raise ValueError(f"output '{p}': use a .csv or .json file name")
    fmt: Literal["csv", "json"] = "json" if ext == ".json" else "csv"
    if outputs is None:
        with OutputSet(force=force) as own:
            write_table(p, columns, meta=meta, outputs=own)
        return
    if p not in outputs:
        outputs.add(p)
    with outputs.open(p) as fh, TableWriter(fh, fmt, meta=meta) as w:
        for chunk in _chunks(columns, CHUNK_ROWS):
            w.write(chunk)
