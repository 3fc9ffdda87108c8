"""Result tables: CSV (one header row, one row per record), JSON (``meta`` + ``rows``),
parquet, and an aligned text table for terminals — written by one writer, read back by
:func:`read_table`.

Columns are 1-D arrays of equal length: booleans are written as 1/0 in CSV and true/false in
JSON, integers as integers, floats with the shortest repr that reads back exactly; text
(object) columns as strings (CSV-quoted where needed), with None for a missing cell (empty in
CSV, null in JSON).  Non-finite numbers follow **one rule for every JSON document dualkin
writes** (tables, their metadata, the hand-eye report): NaN and ±inf are ``null`` (strict JSON,
RFC 8259, which has no such numbers; :func:`json_ready`); CSV writes ``nan``, ``inf`` and
``-inf``.  The readers also accept the strings ``"inf"``, ``"-inf"`` and ``"nan"`` that earlier
versions wrote in JSON tables (:func:`json_float`).

The text is built column by column (no per-cell Python branching for numbers) and written in
chunks of :data:`CHUNK_ROWS` rows by a :class:`TableWriter`, so memory stays bounded however
long the table; :func:`write_table` writes a file atomically (through an
:class:`~dualkin.io.OutputSet`), with the metadata of a CSV in its sidecar
(:func:`sidecar_path`) when asked.

The JSON layout is ``{"meta": {...}, "rows": [{...}, {...}]}`` with one row object per line.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import IO, Any, Literal

import numpy as np

from ..errors import DataFileError
from ._common import PathLike
from .atomic import OutputSet

__all__ = ["CHUNK_ROWS", "SIDECAR_SUFFIX", "TABLE_FORMATS", "TableWriter", "json_float",
           "json_ready", "json_text", "read_table", "require_pyarrow", "sidecar_path",
           "table_text", "write_table"]

#: Rows formatted at a time by :func:`write_table` and the command line.
CHUNK_ROWS = 1 << 16

#: The file formats of :func:`write_table` and :func:`read_table`, by extension.
TABLE_FORMATS: tuple[str, ...] = (".csv", ".json", ".parquet")

#: Name of the metadata sidecar of a CSV table: ``study.csv`` → ``study.csv.json``.
SIDECAR_SUFFIX = ".json"

#: Column width of floats in the aligned text table (``%.6g`` fits in 12 characters except
#: for 3-digit exponents).
_FLOAT_WIDTH = 12


# ------------------------------------------------------------------------------ JSON values
def json_ready(obj: Any) -> Any:
    """Plain JSON values: arrays and tuples as lists, numpy scalars as Python numbers, and
    every non-finite number (NaN, ±inf) as None — ``null``, the package's one rule.

    Examples
    --------
    >>> json_ready({"a": np.array([1.0, np.inf]), "b": (float("nan"), 2), "c": np.int64(3)})
    {'a': [1.0, None], 'b': [None, 2], 'c': 3}
    """
    if isinstance(obj, Mapping):
        return {str(k): json_ready(v) for k, v in obj.items()}
    if isinstance(obj, np.ndarray):
        return json_ready(obj.tolist())
    if isinstance(obj, (list, tuple)):
        return [json_ready(v) for v in obj]
    if isinstance(obj, np.generic):
        return json_ready(obj.item())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def json_text(obj: Any, indent: int | None = 1) -> str:
    """``obj`` as strict JSON text (:func:`json_ready`; never ``NaN`` or ``Infinity``).

    Examples
    --------
    >>> json_text({"x": float("inf"), "y": [0.5]}, indent=None)
    '{"x": null, "y": [0.5]}'
    """
    return json.dumps(json_ready(obj), indent=indent, allow_nan=False)


def json_float(v: Any) -> float:
    """A number read from JSON: None (null) is NaN; the strings ``"inf"``, ``"-inf"`` and
    ``"nan"`` (written by dualkin before null became the rule) are those floats.

    Raises
    ------
    ValueError
        Anything else that is not a number.

    Examples
    --------
    >>> json_float(None), json_float("-inf"), json_float(2)
    (nan, -inf, 2.0)
    """
    if v is None:
        return float("nan")
    if isinstance(v, str):
        t = v.strip().lower()
        if t in ("inf", "+inf", "-inf", "nan", "infinity", "-infinity"):
            return float(t)
        raise ValueError(f"expected a number, got {v!r}")
    if isinstance(v, bool):
        raise ValueError(f"expected a number, got {v!r}")
    return float(v)


# ------------------------------------------------------------------------------ cells
def _csv_quote(text: str) -> str:
    """A CSV field (RFC 4180: quoted when it holds a comma, a quote or a line break)."""
    if any(c in text for c in ',"\r\n'):
        return '"' + text.replace('"', '""') + '"'
    return text


def _object_cells(col: np.ndarray, fmt: str) -> list[str]:
    """Cells of a text column (str, int, float or None values)."""
    out = []
    for v in col.tolist():
        if v is None:
            out.append("" if fmt == "csv" else "null")
        elif isinstance(v, str):
            out.append(_csv_quote(v) if fmt == "csv" else json.dumps(v))
        elif isinstance(v, bool):
            out.append(("1" if v else "0") if fmt == "csv" else ("true" if v else "false"))
        elif isinstance(v, float):
            out.append(repr(v) if fmt == "csv" or math.isfinite(v) else "null")
        else:
            out.append(str(v))
    return out


def _csv_cells(col: np.ndarray) -> list[str]:
    a = np.asarray(col)
    if a.dtype == np.bool_:
        return np.where(a, "1", "0").tolist()
    if a.dtype.kind in "iu":
        return [str(v) for v in a.tolist()]
    if a.dtype.kind in "OUS":
        return _object_cells(a.astype(object), "csv")
    return [repr(v) for v in a.astype(np.float64).tolist()]


def _json_cells(col: np.ndarray) -> list[str]:
    """The JSON text of each value of a column."""
    a = np.asarray(col)
    if a.dtype == np.bool_:
        return np.where(a, "true", "false").tolist()
    if a.dtype.kind in "iu":
        return [str(v) for v in a.tolist()]
    if a.dtype.kind in "OUS":
        return _object_cells(a.astype(object), "json")
    f = a.astype(np.float64)
    cells = [repr(v) for v in f.tolist()]
    for i in np.flatnonzero(~np.isfinite(f)).tolist():
        cells[i] = "null"
    return cells


def _json_values(col: np.ndarray) -> list[Any]:
    a = np.asarray(col)
    if a.dtype == np.bool_ or a.dtype.kind in "iuOUS":
        return list(json_ready(a.tolist()))
    vals = a.astype(np.float64).tolist()
    return [v if math.isfinite(v) else None for v in vals]


def _text_cells(col: np.ndarray, width: int) -> list[str]:
    a = np.asarray(col)
    if a.dtype == np.bool_:
        return [s.rjust(width) for s in np.where(a, "yes", "no").tolist()]
    if a.dtype.kind in "iu":
        return [str(v).rjust(width) for v in a.tolist()]
    if a.dtype.kind in "OUS":
        return [_text_value(v).rjust(width) for v in a.tolist()]
    return [f"{v:>{width}.6g}" for v in a.astype(np.float64).tolist()]


def _text_value(v: Any) -> str:
    if v is None:
        return ""
    return f"{v:.6g}" if isinstance(v, float) else str(v)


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
    ({'units': 'mm'}, {'frame': 1, 'x': None}, {'frame': 2, 'x': None})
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
            self._emit(",".join(_csv_quote(k) for k in names) + "\n")
        elif self.fmt == "json":
            head = json_text({"meta": self.meta})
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
                elif a.dtype.kind in "OUS":
                    w = max((len(_text_value(v)) for v in a.tolist()), default=1)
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
            head = json_text({"meta": self.meta})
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


def sidecar_path(path: PathLike) -> Path:
    """The metadata sidecar of a CSV table: ``study.csv`` → ``study.csv.json``.

    Examples
    --------
    >>> sidecar_path("out/study.csv").as_posix()
    'out/study.csv.json'
    """
    p = Path(path)
    return p.with_name(p.name + SIDECAR_SUFFIX)


def require_pyarrow() -> Any:
    """The pyarrow module, or an ImportError saying how to install it."""
    try:
        import pyarrow as pa
    except ImportError:
        raise ImportError("parquet tables need pyarrow: pip install 'dualkin[parquet]'") from None
    return pa


_ARROW_TYPES = {"str": "string", "int": "int64", "float": "float64", "bool": "bool_"}


def _parquet_bytes(columns: Mapping[str, Any], meta: Mapping[str, Any] | None,
                   types: Mapping[str, str] | None) -> bytes:
    """A parquet file of the table, its metadata under the schema key ``dualkin``."""
    pa = require_pyarrow()
    import pyarrow.parquet as pq

    arrays = []
    for name, col in columns.items():
        a = np.asarray(col)
        kind = (types or {}).get(name)
        if kind is None:
            kind = ("bool" if a.dtype == np.bool_ else "int" if a.dtype.kind in "iu"
                    else "str" if a.dtype.kind in "OUS" else "float")
        arrays.append(pa.array(a.tolist(), type=getattr(pa, _ARROW_TYPES[kind])()))
    table = pa.Table.from_arrays(arrays, names=list(columns))
    table = table.replace_schema_metadata({"dualkin": json_text(meta or {}, indent=None)})
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    return bytes(sink.getvalue().to_pybytes())


def write_table(path: PathLike, columns: Mapping[str, Any], *, force: bool = False,
                meta: Mapping[str, Any] | None = None,
                outputs: OutputSet | None = None, sidecar: bool = False,
                types: Mapping[str, str] | None = None) -> None:
    """Write a table to ``path`` (.csv, .json with a ``meta`` object, or .parquet), atomically.

    CSV and JSON text is written in chunks of :data:`CHUNK_ROWS` rows (bounded memory) into a
    temporary file renamed into place at the end.

    Parameters
    ----------
    path : str or os.PathLike
        A ``.csv``, ``.json`` or ``.parquet`` (needs pyarrow) file.
    columns : mapping of str to array, each shape (K,)
        The table: numbers, booleans, or text (object arrays of str, with None for missing
        cells, which may also hold ints).
    force : bool
        Overwrite an existing file (ignored with ``outputs``: the set's ``force`` applies).
    meta : mapping, optional
        The metadata: the ``meta`` object of a JSON table, the schema key ``dualkin`` of a
        parquet one, and with ``sidecar`` the sidecar of a CSV table (non-finite numbers as
        null, like every JSON value).
    outputs : OutputSet, optional
        Write into this set (``path`` added to it if it is not yet), to be committed with
        the command's other outputs; by default the file is committed at once.
    sidecar : bool
        CSV: also write ``meta`` to :func:`sidecar_path` (committed with the table; an
        existing sidecar is replaced).
    types : mapping of str to {"str", "int", "float", "bool"}, optional
        Parquet: the column types (default: from each array's dtype).

    Raises
    ------
    ValueError
        Another extension.
    OutputExistsError
        ``path`` exists and ``force`` is False.
    ImportError
        A parquet table without pyarrow.

    Examples
    --------
    >>> import tempfile, pathlib, json
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> cols = {"frame": np.arange(3), "angle": np.array([0.5, np.nan, np.inf]),
    ...         "name": np.array(["a", "b,c", None], dtype=object)}
    >>> write_table(d / "t.csv", cols)
    >>> print((d / "t.csv").read_text(), end="")
    frame,angle,name
    0,0.5,a
    1,nan,"b,c"
    2,inf,
    >>> write_table(d / "t.json", cols, meta={"units": "mm"})
    >>> json.loads((d / "t.json").read_text())["rows"][2]
    {'frame': 2, 'angle': None, 'name': None}
    """
    p = Path(path)
    ext = p.suffix.lower()
    if ext not in TABLE_FORMATS:
        raise ValueError(f"output '{p}': use a .csv, .json or .parquet file name")
    if ext == ".parquet":
        require_pyarrow()
    if outputs is None:
        with OutputSet(force=force) as own:
            write_table(p, columns, meta=meta, outputs=own, sidecar=sidecar, types=types)
        return
    if p not in outputs:
        outputs.add(p)
    if ext == ".parquet":
        outputs.write_bytes(p, _parquet_bytes(columns, meta, types))
        return
    fmt: Literal["csv", "json"] = "json" if ext == ".json" else "csv"
    if fmt == "csv" and sidecar:
        side = sidecar_path(p)
        if side not in outputs:
            outputs.add(side, force=True)
        outputs.write_text(side, json_text(dict(meta or {})) + "\n")
    with outputs.open(p) as fh, TableWriter(fh, fmt, meta=meta) as w:
        for chunk in _chunks(columns, CHUNK_ROWS):
            w.write(chunk)


def read_table(path: PathLike, *, sidecar: bool = True, what: str = "a table"
               ) -> tuple[list[str], list[dict[str, Any]], Any]:
    """Read a table written by :func:`write_table`: its column names, rows and metadata.

    Cells are as the format stores them — CSV: strings (``""`` for an empty cell); JSON:
    JSON values (null for a missing or non-finite number; older files may hold the strings
    ``"inf"``/``"-inf"``, which :func:`json_float` reads); parquet: Python values (None where
    missing).  The caller converts them to its columns' types.

    Parameters
    ----------
    path : str or os.PathLike
        A .csv (with its sidecar when ``sidecar``), .json or .parquet table.
    sidecar : bool
        CSV: the metadata sidecar must exist (else the metadata is None).
    what : str
        What the file should be, for messages: "cannot read 'PATH' as WHAT: ...".

    Returns
    -------
    columns : list of str
    rows : list of dict
    meta : object
        The metadata (a dict for the files :func:`write_table` writes; None when absent).

    Raises
    ------
    DataFileError
        Missing or unreadable file, bad JSON, no ``meta`` and ``rows`` in a JSON table, a
        missing sidecar, another extension.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "t.csv"
    >>> write_table(out, {"n": np.array([1, 2])}, meta={"units": "mm"}, sidecar=True)
    >>> read_table(out)
    (['n'], [{'n': '1'}, {'n': '2'}], {'units': 'mm'})
    """
    import csv
    import io

    from ._common import read_bytes, read_text

    p = Path(path)
    ext = p.suffix.lower()
    where = f"cannot read '{p}' as {what}"
    meta: Any = None
    try:
        if ext == ".csv":
            text = read_text(p, "CSV")
            side = sidecar_path(p)
            if sidecar:
                if not side.exists():
                    raise DataFileError(f"{where}: its metadata sidecar '{side}' is missing")
                meta = json.loads(read_text(side, "JSON"))
            reader = csv.DictReader(io.StringIO(text))
            rows: list[dict[str, Any]] = [dict(r) for r in reader]
            columns = list(reader.fieldnames or ())
        elif ext == ".json":
            obj = json.loads(read_text(p, "JSON"))
            meta = obj.get("meta") if isinstance(obj, dict) else None
            rows_ = obj.get("rows") if isinstance(obj, dict) else None
            if not isinstance(meta, dict) or not isinstance(rows_, list) or not all(
                    isinstance(r, dict) for r in rows_):
                raise DataFileError(f"{where}: no meta and rows")
            rows = rows_
            named = meta.get("columns")
            columns = list(named) if isinstance(named, (dict, list)) else (
                list(rows[0]) if rows else [])
        elif ext == ".parquet":
            pa = require_pyarrow()
            import pyarrow.parquet as pq

            table = pq.read_table(pa.BufferReader(read_bytes(p)))
            raw = (table.schema.metadata or {}).get(b"dualkin")
            meta = json.loads(raw) if raw else None
            rows = table.to_pylist()
            columns = list(table.column_names)
        else:
            raise DataFileError(f"{where}: use a .csv, .json or .parquet file")
    except json.JSONDecodeError as exc:
        raise DataFileError(f"{where}: bad JSON ({exc.msg}, line {exc.lineno})") from None
    except (ValueError, OSError) as exc:
        if isinstance(exc, DataFileError):
            raise
        from .._text import one_line
        from ._common import printable

        first = str(exc).strip().splitlines()
        why = printable(one_line(first[0], 1000)) if first else type(exc).__name__
        raise DataFileError(f"{where}: {why}") from None
    return columns, rows, meta
