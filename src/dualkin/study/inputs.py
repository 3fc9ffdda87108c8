"""The trials of a study: files, directories and glob patterns, a manifest, and each trial's
seed (a hash of its name)."""

from __future__ import annotations

import csv
import hashlib
import io
import os
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import DataFileError
from .columns import COLUMNS

__all__ = ["KNOWN_EXTENSIONS", "Trial", "collect_trials", "manifest_columns", "patterns",
           "trial_seed"]

PathLike = str | os.PathLike[str]

#: Extensions searched for in directories (a glob pattern or a file name can name any other).
KNOWN_EXTENSIONS: tuple[str, ...] = (".c3d", ".trc")


# ------------------------------------------------------------------------------ seeds
def trial_seed(trial: str, base: int = 0) -> int:
    """The bootstrap seed of a trial: a stable hash of its name, in [0, 2³²).

    ``int(sha256(f"{base}:{trial}"), first 4 bytes, big-endian)``, where ``trial`` is the
    file's path relative to its input root with ``/`` separators (the ``trial`` column).  It
    depends on nothing else — not on the order of the trials, the worker or the machine — so a
    trial gets the same bootstrap replicates in every run; ``base`` (``dualkin batch --seed``)
    draws a new set for the whole study.

    Parameters
    ----------
    trial : str
        The trial's name.
    base : int, default 0
        Study-wide seed.

    Returns
    -------
    int

    Examples
    --------
    >>> trial_seed("S01/elbow_1.trc")
    323717079
    >>> trial_seed("S01/elbow_1.trc", base=1) != trial_seed("S01/elbow_1.trc")
    True
    """
    digest = hashlib.sha256(f"{int(base)}:{trial}".encode()).digest()
    return int.from_bytes(digest[:4], "big")


# ------------------------------------------------------------------------------ trials
@dataclass(frozen=True)
class Trial:
    """One trial to analyse (picklable: it travels to the workers)."""

    file: str
    trial: str
    segment: tuple[str, ...]
    reference: tuple[str, ...] | None
    extras: tuple[tuple[str, str], ...]
    seed: int
    plot: str | None = None

    @property
    def identity(self) -> tuple[str, str, str]:
        """What resume matches rows by: file, segment and reference patterns."""
        return (self.file, " ".join(self.segment), " ".join(self.reference or ()))



_MAGIC = re.compile(r"[*?[]")


def _posix(rel: str) -> str:
    return rel.replace(os.sep, "/")


def _glob_root(pattern: str) -> str:
    """The literal directory in front of the first wildcard of a glob pattern."""
    parts = Path(pattern).parts
    lead: list[str] = []
    for part in parts:
        if _MAGIC.search(part):
            break
        lead.append(part)
    return str(Path(*lead)) if lead else "."


def _scan_directory(root: str, extensions: Sequence[str]) -> list[str]:
    """Files under ``root`` with one of ``extensions``, recursively, sorted, no hidden ones."""
    found = []
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames[:] = sorted(d for d in dirnames if not d.startswith("."))
        for name in sorted(filenames):
            if not name.startswith(".") and Path(name).suffix.lower() in extensions:
                found.append(os.path.join(dirpath, name))
    return found


def _expand_inputs(inputs: Iterable[PathLike], extensions: Sequence[str],
                   exclude: Iterable[PathLike] = ()) -> list[tuple[str, str]]:
    """(file, trial name) of every input: files, directories (recursive) and glob patterns.

    Files in ``exclude`` (the output table, its sidecar, the manifest) are left out of what
    directories and patterns give.
    """
    skip = {os.path.normcase(os.path.abspath(os.fspath(e))) for e in exclude}

    def keep(f: str) -> bool:
        return os.path.normcase(os.path.abspath(f)) not in skip

    out: list[tuple[str, str]] = []
    for item in inputs:
        text = os.fspath(item)
        if _MAGIC.search(text):
            import glob

            matches = sorted(m for m in glob.glob(text, recursive=True)
                             if os.path.isfile(m) and keep(m))
            if not matches:
                raise ValueError(f"no file matches the pattern {text!r}")
            root = _glob_root(text)
            out += [(m, _posix(os.path.relpath(m, root))) for m in matches]
        elif os.path.isdir(text):
            files = [f for f in _scan_directory(text, extensions) if keep(f)]
            if not files:
                raise ValueError(f"directory '{text}' holds no {' or '.join(extensions)} file")
            out += [(f, _posix(os.path.relpath(f, text))) for f in files]
        elif text.endswith(("/", os.sep)):  # meant as a directory: a typo, not a trial
            raise ValueError(f"directory '{text}' does not exist")
        else:  # a file (an unreadable or missing one gets an error row, as in dualkin axes)
            out.append((text, os.path.basename(text) or text))
    return out


def patterns(value: Any, what: str) -> tuple[str, ...] | None:
    if value is None:
        return None
    if isinstance(value, str):
        value = value.split()
    pats = tuple(str(v) for v in value)
    if not pats or not all(pats):
        raise ValueError(f"{what}: give one or more label patterns, got {value!r}")
    return pats


def _read_manifest(path: PathLike) -> tuple[list[str], list[tuple[int, dict[str, str]]]]:
    """The extra column names and the (line number, row) pairs of a manifest CSV."""
    from ..io._common import read_text

    where = f"manifest '{path}'"
    text = read_text(path, "CSV")
    lines = text.splitlines()
    first = next((ln for ln in lines if ln.strip() and not ln.lstrip().startswith("#")), "")
    delimiter = "\t" if "\t" in first and "," not in first else ","
    reader = csv.reader(io.StringIO(text), delimiter=delimiter)
    header: list[str] | None = None
    rows: list[tuple[int, dict[str, str]]] = []
    for cells in reader:
        lineno = reader.line_num
        if not any(c.strip() for c in cells) or cells[0].lstrip().startswith("#"):
            continue
        cells = [c.strip() for c in cells]
        if header is None:
            header = [c.lstrip("\ufeff") for c in cells]
            if "file" not in header:
                raise DataFileError(f"{where}: the header (line {lineno}) has no 'file' column; "
                                    f"found {', '.join(header) or 'nothing'}")
            dup = sorted({c for c in header if header.count(c) > 1})
            if dup or "" in header:
                raise DataFileError(f"{where}: the header (line {lineno}) has "
                                    + (f"repeated columns {', '.join(dup)}" if dup
                                       else "an empty column name"))
            clash = [c for c in header if c in COLUMNS and c not in ("file", "segment",
                                                                      "reference")]
            if clash:
                raise DataFileError(f"{where}: column {clash[0]!r} is an output column of "
                                    "dualkin batch; rename it")
            continue
        if len(cells) > len(header):
            raise DataFileError(f"{where}: line {lineno} has {len(cells)} cells, the header "
                                f"{len(header)}")
        row = dict(zip(header, cells + [""] * (len(header) - len(cells)), strict=True))
        if not row["file"]:
            raise DataFileError(f"{where}: line {lineno} has no file")
        rows.append((lineno, row))
    if header is None:
        raise DataFileError(f"{where}: it is empty (expected a header with a 'file' column)")
    if not rows:
        raise DataFileError(f"{where}: it names no trial")
    extras = [c for c in header if c not in ("file", "segment", "reference")]
    return extras, rows


def manifest_columns(path: PathLike) -> list[str]:
    """The extra columns a manifest carries into the table (used to check ``--group-by``)."""
    return _read_manifest(path)[0]


def collect_trials(inputs: Iterable[PathLike], manifest: PathLike | None,
                    segment: tuple[str, ...] | None, reference: tuple[str, ...] | None,
                    extensions: Sequence[str], base_seed: int,
                    exclude: Iterable[PathLike] = ()) -> tuple[list[Trial], list[str]]:
    """Every trial to analyse, in input order, and the manifest's extra column names."""
    trials: list[Trial] = []
    extras: list[str] = []
    if manifest is not None:
        extras, rows = _read_manifest(manifest)
        folder = os.path.dirname(os.fspath(manifest))
        seen: dict[tuple[str, str, str], int] = {}
        for lineno, row in rows:
            cell = row["file"]
            file = cell if os.path.isabs(cell) else os.path.join(folder, cell)
            seg = patterns(row.get("segment") or None, f"manifest line {lineno}") or segment
            ref = patterns(row.get("reference") or None,
                            f"manifest line {lineno}") or reference
            if seg is None:
                raise DataFileError(f"manifest '{manifest}' line {lineno}: no segment (give a "
                                    "segment column or --segment)")
            name = _posix(os.path.normpath(cell))
            t = Trial(file=file, trial=name, segment=seg, reference=ref,
                       extras=tuple((c, row[c]) for c in extras),
                       seed=trial_seed(name, base_seed))
            if t.identity in seen:
                raise DataFileError(f"manifest '{manifest}' line {lineno} repeats line "
                                    f"{seen[t.identity]} (same file, segment and reference)")
            seen[t.identity] = lineno
            trials.append(t)
    excluded = [*exclude, *([manifest] if manifest is not None else [])]
    files = _expand_inputs(inputs, extensions, excluded)
    if files and segment is None:
        raise ValueError("no segment: give the moving segment's label patterns (--segment)")
    known = {os.path.normcase(os.path.abspath(t.file)) for t in trials}
    for file, name in files:
        key = os.path.normcase(os.path.abspath(file))
        if key in known:  # the same file reached twice (a directory and a pattern …)
            continue
        known.add(key)
        assert segment is not None
        trials.append(Trial(file=file, trial=name, segment=segment, reference=reference,
                             extras=tuple((c, "") for c in extras),
                             seed=trial_seed(name, base_seed)))
    if not trials:
        raise ValueError("no trials: give files, directories or patterns, or a manifest")
    return trials, extras
