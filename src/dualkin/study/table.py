"""The table of a study: one read-only record per trial, its metadata, its files and its
per-group summary."""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping, Sequence
from types import MappingProxyType
from typing import Any

import numpy as np

from ..biomech.groups import GroupSummary
from ..errors import DataFileError
from .columns import FORMAT_NAME, coerce, column_type
from .inputs import PathLike
from .trials import error_line

__all__ = ["BatchTable"]


class BatchTable(Sequence[Mapping[str, Any]]):
    """The result of :func:`batch_axes`: one read-only record (a mapping) per trial.

    Records map column names (:attr:`columns`, described in :data:`~dualkin.study.COLUMNS` and
    ``meta["columns"]``) to plain Python values: ``str``, ``int`` (None where unknown) and
    ``float`` (NaN where unknown).  Lengths are in ``meta["units"]``, angles in degrees.

    Parameters
    ----------
    records : iterable of mapping
        The rows.
    columns : sequence of str
        Column names, in order (default: the keys of the first record).
    meta : mapping, optional
        Metadata (units, frame, options, runs …), JSON-ready.

    Examples
    --------
    >>> t = BatchTable([{"file": "a.trc", "status": "ok", "direction_x": 1.0},
    ...                 {"file": "b.trc", "status": "error", "direction_x": float("nan")}])
    >>> len(t), t.n_ok, t.n_failed, t[0]["file"]
    (2, 1, 1, 'a.trc')
    >>> t.column("direction_x")
    array([ 1., nan])
    """

    def __init__(self, records: Iterable[Mapping[str, Any]], columns: Sequence[str] | None = None,
                 meta: Mapping[str, Any] | None = None) -> None:
        recs = [dict(r) for r in records]
        cols = tuple(columns) if columns is not None else (tuple(recs[0]) if recs else ())
        self._records = tuple(
            MappingProxyType({c: coerce(c, r.get(c)) for c in cols}) for r in recs)
        self._columns = cols
        from ..io.tables import json_text

        self._meta = json.loads(json_text(dict(meta or {}), indent=None))  # strict: NaN → None

    # -- sequence
    def __len__(self) -> int:
        return len(self._records)

    def __getitem__(self, i: Any) -> Any:
        if isinstance(i, slice):
            return BatchTable(self._records[i], self._columns, self._meta)
        return self._records[i]

    def __repr__(self) -> str:
        return (f"BatchTable({len(self)} trials: {self.n_ok} ok, {self.n_failed} failed; "
                f"{len(self._columns)} columns)")

    # -- contents
    @property
    def columns(self) -> tuple[str, ...]:
        """Column names, in order."""
        return self._columns

    @property
    def records(self) -> tuple[Mapping[str, Any], ...]:
        """The rows (read-only mappings)."""
        return self._records

    @property
    def meta(self) -> dict[str, Any]:
        """A copy of the metadata: format, units, frame, columns (unit, description), options,
        runs (computed, reused, failed per run)."""
        out: dict[str, Any] = json.loads(json.dumps(self._meta))
        return out

    @property
    def n_ok(self) -> int:
        """Rows with status ok."""
        return sum(1 for r in self._records if r.get("status") == "ok")

    @property
    def n_failed(self) -> int:
        """Rows with status error."""
        return sum(1 for r in self._records if r.get("status") == "error")

    @property
    def failed(self) -> tuple[Mapping[str, Any], ...]:
        """The rows with status error."""
        return tuple(r for r in self._records if r.get("status") == "error")

    def _last_run(self, key: str) -> int:
        runs = self._meta.get("runs") or [{}]
        return int(runs[-1].get(key, 0))

    @property
    def computed(self) -> int:
        """Trials computed by the run that produced this table (the others were reused)."""
        return self._last_run("computed")

    @property
    def reused(self) -> int:
        """Trials taken from the previous table by ``resume`` (status ok, not recomputed)."""
        return self._last_run("reused")

    def column(self, name: str) -> np.ndarray:
        """One column as an array, shape (len(self),): float64 for numbers (NaN where missing),
        int64 for whole numbers without a missing one, object for text.

        Raises
        ------
        KeyError
            No such column.

        Examples
        --------
        >>> t = BatchTable([{"file": "a.trc", "frames": 120}, {"file": "b.trc", "frames": None}])
        >>> t.column("frames"), t.column("file")
        (array([120.,  nan]), array(['a.trc', 'b.trc'], dtype=object))
        """
        if name not in self._columns:
            raise KeyError(f"no column {name!r}; the table has {', '.join(self._columns)}")
        vals = [r[name] for r in self._records]
        kind = column_type(name)
        if kind == "str":
            return np.array(vals, dtype=object)
        if kind == "int" and all(v is not None for v in vals):
            return np.array(vals, dtype=np.int64)
        return np.array([np.nan if v is None else v for v in vals], dtype=np.float64)

    def to_pandas(self) -> Any:
        """The table as a :class:`pandas.DataFrame` (needs pandas: ``dualkin[pandas]``); integer
        columns are pandas' nullable ``Int64``; the metadata is in ``df.attrs["dualkin"]``.

        Examples
        --------
        >>> t = BatchTable([{"file": "a.trc", "frames": 120}, {"file": "b.trc", "frames": None}],
        ...                meta={"units": "mm"})
        >>> df = t.to_pandas()  # doctest: +SKIP
        >>> df["frames"].tolist(), df.attrs["dualkin"]["units"]  # doctest: +SKIP
        ([120, <NA>], 'mm')
        """
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("BatchTable.to_pandas needs pandas: "
                              "pip install 'dualkin[pandas]'") from None
        data: dict[str, Any] = {}
        for c in self._columns:
            vals = [r[c] for r in self._records]
            kind = column_type(c)
            if kind == "int":
                data[c] = pd.array(vals, dtype="Int64")
            elif kind == "float":
                data[c] = np.array(vals, dtype=np.float64)
            else:
                data[c] = vals
        df = pd.DataFrame(data, columns=list(self._columns))
        df.attrs["dualkin"] = self.meta
        return df

    # -- files
    def _arrays(self) -> dict[str, np.ndarray]:
        """The columns as arrays for the writer: float64, or object (text; ints with None)."""
        out: dict[str, np.ndarray] = {}
        for c in self._columns:
            vals = [r[c] for r in self._records]
            if column_type(c) == "float":
                out[c] = np.array(vals, dtype=np.float64).reshape(len(vals))
            else:
                a = np.empty(len(vals), dtype=object)
                a[:] = vals
                out[c] = a
        return out

    def write(self, path: PathLike, *, force: bool = False) -> None:
        """Write the table atomically: .csv (with the metadata in the sidecar ``path + .json``),
        .json (``{"meta": …, "rows": […]}``) or .parquet (metadata under the schema key
        ``dualkin``; needs pyarrow), by :func:`dualkin.io.write_table`.  NaN and ±inf are
        written ``nan``/``inf`` in CSV and null in JSON.

        Raises
        ------
        ValueError
            Another extension.
        OutputExistsError
            ``path`` exists and ``force`` is False.

        Examples
        --------
        >>> import tempfile, pathlib
        >>> out = pathlib.Path(tempfile.mkdtemp()) / "study.csv"
        >>> t = BatchTable([{"file": "a.trc", "status": "ok", "direction_x": 0.5}],
        ...                meta={"format": "dualkin batch table", "units": "mm"})
        >>> t.write(out)
        >>> print(out.read_text(), end="")
        file,status,direction_x
        a.trc,ok,0.5
        >>> sorted(p.name for p in out.parent.iterdir())
        ['study.csv', 'study.csv.json']
        """
        from ..io.tables import write_table

        write_table(path, self._arrays(), force=force, meta=self._meta, sidecar=True,
                    types={c: column_type(c) for c in self._columns})

    @classmethod
    def read(cls, path: PathLike) -> BatchTable:
        """Read a table written by :meth:`write` (or ``dualkin batch``, also by earlier versions:
        the strings ``"inf"`` of their JSON tables read as floats).

        Raises
        ------
        DataFileError
            Missing or unreadable file, not a dualkin batch table, missing CSV sidecar.

        Examples
        --------
        >>> import tempfile, pathlib
        >>> out = pathlib.Path(tempfile.mkdtemp()) / "study.json"
        >>> BatchTable([{"file": "a.trc", "frames": 120}],
        ...            meta={"format": "dualkin batch table"}).write(out)
        >>> BatchTable.read(out)[0]
        mappingproxy({'file': 'a.trc', 'frames': 120})
        """
        from ..io.tables import read_table

        where = f"cannot read '{path}' as a dualkin batch table"
        columns, rows, meta = read_table(path, what="a dualkin batch table")
        if not isinstance(meta, dict) or meta.get("format") != FORMAT_NAME:
            raise DataFileError(f"{where}: its metadata does not say '{FORMAT_NAME}'")
        try:
            return cls(rows, columns, meta)
        except (TypeError, ValueError) as exc:
            raise DataFileError(f"{where}: {error_line(exc)}") from None

    # -- study summary
    def groups(self, by: str | None = None) -> tuple[GroupSummary, ...]:
        """Per-group mean directions, their angular dispersion and the outlier trials.

        Parameters
        ----------
        by : str, optional
            A text column (a manifest column such as ``subject``, or ``segment`` …); groups are
            in order of first appearance.  None: one group, the whole table.

        Returns
        -------
        tuple of GroupSummary

        Notes
        -----
        Within a group, the ok trials with a mean axis are averaged as undirected lines through
        the origin (directions only: points are in each trial's own reference frame) by
        :func:`dualkin.mean_axis` (:func:`dualkin.biomech.groups.group_summary`).  Outliers
        (with 3 trials or more): starting from the medoid (the trial with the smallest median
        angle to the others, so that one wild trial cannot drag the start), a trial farther
        than 3 robust standard deviations from the mean of the kept trials is left out and the
        mean recomputed, until the set is stable.  The robust σ is that of a 2-D deviation
        (an angle between axes is the norm of one): median angle / 1.1774, the median of a
        Rayleigh law being σ·sqrt(2 ln 2); the cut leaves out 1.1 % of isotropic Gaussian
        scatter.

        Examples
        --------
        >>> rows = [{"trial": f"t{k}", "subject": "S1", "status": "ok", "direction_x": 0.0,
        ...          "direction_y": y, "direction_z": 1.0}
        ...         for k, y in enumerate([0.01, -0.01, 0.0, 0.02, 0.5])]
        >>> (g,) = BatchTable(rows).groups("subject")
        >>> g.n_used, [(name, round(angle)) for name, angle in g.outliers]
        (4, [('t4', 26)])
        >>> round(g.angular_dispersion_deg, 2), g.line().splitlines()[1]
        (0.64, '  outlier: t4 (26.28 deg from the group mean)')
        """
        if by is not None and by not in self._columns:
            raise KeyError(f"no column {by!r} to group by; the table has "
                           f"{', '.join(self._columns)}")
        from .groups import table_groups

        return table_groups(self._records, by)

    def summary(self, by: str | None = None) -> str:
        """The text of :meth:`groups`: a line per group, one per outlier trial.

        Examples
        --------
        >>> t = BatchTable([{"trial": "t1", "status": "ok", "direction_x": 0.0,
        ...                  "direction_y": 0.0, "direction_z": 1.0}])
        >>> print(t.summary())
        all trials: 1 trials, 1 ok; mean direction (0.0000, 0.0000, 1.0000),
        angular dispersion 0.00 deg (RMS over 1 trials)
        """
        return "\n".join(g.line() for g in self.groups(by))
