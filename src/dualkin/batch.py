"""A whole study at once: the helical-axis analysis of many recordings, one row per trial.

:func:`batch_axes` runs :func:`dualkin.biomech.trial.analyse_axes` — the very function behind
``dualkin axes`` — on every recording of a study, in local processes or on a Dask cluster, and
returns a :class:`BatchTable`: one record per trial with the trial's mean axis, its spread and
(with a bootstrap) its uncertainty, plus the columns of a manifest (subject, side, condition …).
``dualkin batch`` is its command line.  Guarantees:

* A bad or unreadable file never stops the batch: its row has ``status`` ``"error"`` and the one
  line ``dualkin axes`` would print after ``dualkin: error:``.
* Every ok row equals what ``dualkin axes FILE --seed SEED`` reports for that file (same options;
  ``SEED`` is the row's ``seed`` column): both call the same function on the same data.
* Results do not depend on the number of workers, their order or the scheduler: rows are in input
  order, and each trial's bootstrap seed is derived from its name (:func:`trial_seed`).
* With an ``output`` the table is rewritten atomically after every ``chunk`` completed trials and
  when interrupted, so a killed batch loses at most one chunk and Ctrl-C leaves a valid table;
  ``resume=True`` recomputes only the trials that are new or failed.

Units: every length is in ``units`` (default mm, whatever the files use), angles in degrees.
Coordinates: each trial's axis is expressed in its reference segment's frame, with the
laboratory's coordinates at the trial's ``reference_frame`` (the laboratory frame when there is
no reference segment).  See ``docs/batch.md``.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import os
import re
import threading
import time
import uuid
import warnings
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any, Literal

import numpy as np

from .errors import DataFileError, DualkinError

__all__ = [
    "COLUMNS",
    "KNOWN_EXTENSIONS",
    "BatchInterrupted",
    "BatchTable",
    "GroupSummary",
    "batch_axes",
    "trial_seed",
]

PathLike = str | os.PathLike[str]

#: Extensions searched for in directories (a glob pattern or a file name can name any other).
KNOWN_EXTENSIONS: tuple[str, ...] = (".c3d", ".trc")
#: Output formats, by file extension.
OUTPUT_FORMATS: tuple[str, ...] = (".csv", ".json", ".parquet")
#: Name of the sidecar of a CSV table: ``study.csv`` → ``study.csv.json``.
SIDECAR_SUFFIX = ".json"
_FORMAT_NAME = "dualkin batch table"
_FORMAT_VERSION = 1

_S, _I, _F = "str", "int", "float"
#: The output columns: name → (type, unit, description).  ``L`` stands for the length units of
#: the table (``meta["units"]``).  Manifest columns come after ``trial``; the uncertainty columns
#: only with a bootstrap, ``plot`` only with plots.
COLUMNS: Mapping[str, tuple[str, str, str]] = MappingProxyType({
    "file": (_S, "", "the recording, as given to the reader"),
    "trial": (_S, "", "the file's path relative to its input root (the directory or glob "
              "prefix it was found under, the manifest's folder, or its own folder); gives the "
              "trial's seed and plot name"),
    "segment": (_S, "", "label patterns of the moving segment (separated by spaces)"),
    "reference": (_S, "", "label patterns of the reference segment (empty: the laboratory)"),
    "status": (_S, "", '"ok" or "error"'),
    "error": (_S, "", "why the trial failed: the line dualkin axes prints after "
              "'dualkin: error: ' (empty when ok)"),
    "frames": (_I, "", "frames analysed"),
    "rate": (_F, "Hz", "sampling rate"),
    "reference_frame": (_I, "", "frame (0-based, after start) at which the reference "
                        "segment's frame has the laboratory's coordinates"),
    "valid_axes": (_I, "", "frames with a valid axis"),
    "axes_in_mean": (_I, "", "axes averaged into the mean axis (valid_axes - n_outliers)"),
    "n_outliers": (_I, "", "axes left out of the mean as outliers (robust mean only)"),
    "direction_x": (_F, "", "unit direction of the trial's mean axis, x"),
    "direction_y": (_F, "", "unit direction of the trial's mean axis, y"),
    "direction_z": (_F, "", "unit direction of the trial's mean axis, z"),
    "point_x": (_F, "L", "point of the mean axis (waist of the axis bundle), x"),
    "point_y": (_F, "L", "point of the mean axis (waist of the axis bundle), y"),
    "point_z": (_F, "L", "point of the mean axis (waist of the axis bundle), z"),
    "angular_spread_deg": (_F, "deg", "weighted RMS angle between the axes and the mean axis"),
    "distance_spread": (_F, "L", "weighted RMS distance from the point to the axes"),
    "pitch_median": (_F, "L/rad", "median pitch of the valid axes"),
    "expected_error_deg": (_F, "deg", "median first-order direction error of one axis"),
    "direction_rms_deg": (_F, "deg", "bootstrap: RMS direction error of the mean axis"),
    "direction_95_deg": (_F, "deg", "bootstrap: 95 % bound of the direction error"),
    "position_rms": (_F, "L", "bootstrap: RMS position error of the mean axis"),
    "position_95": (_F, "L", "bootstrap: 95 % bound of the position error"),
    "replicates": (_I, "", "bootstrap replicates"),
    "notes": (_S, "", "what the user must know (markers left out, reference frame moved, no "
              "valid axis, warnings — not recorded by threaded Dask workers), separated by '; '"),
    "plot": (_S, "", "the trial's figure (with plots)"),
    "seed": (_I, "", "bootstrap seed of the trial (dualkin axes --seed SEED reproduces the row)"),
    "run": (_I, "", "the batch run that computed the row: 1, then 2, 3 ... with resume"),
    "elapsed_s": (_F, "s", "time to read and analyse the trial (the one column that differs "
                  "between identical runs)"),
})
_HEAD = ("file", "trial")
_IDENTITY = ("segment", "reference", "status", "error")
_RESULTS = ("frames", "rate", "reference_frame", "valid_axes", "axes_in_mean", "n_outliers",
            "direction_x", "direction_y", "direction_z", "point_x", "point_y", "point_z",
            "angular_spread_deg", "distance_spread", "pitch_median", "expected_error_deg")
_UNCERTAINTY = ("direction_rms_deg", "direction_95_deg", "position_rms", "position_95",
                "replicates")
_COMPUTED = (*_RESULTS, *_UNCERTAINTY, "notes", "status", "error", "elapsed_s", "run")

#: The coordinate frame, as stated in the metadata.
FRAME_TEXT = ("each trial's reference segment frame, with the laboratory's coordinates at the "
              "trial's reference_frame (the laboratory frame when there is no reference)")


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
class _Trial:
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


@dataclass(frozen=True)
class _Options:
    """The analysis options, shared by every trial (picklable)."""

    kind: str
    mode: str
    min_angle: float
    max_step: int | None
    min_speed: float
    smoothing: float | None
    reference_frame: int
    sigma: float | None
    robust: bool
    bootstrap: int
    units: str
    start: int | None
    stop: int | None
    plots: bool = False

    def meta(self, seed: int) -> dict[str, Any]:
        """The options as stated in (and compared against by resume) the table's metadata."""
        return {
            "method": self.kind, "mode": self.mode,
            "min_angle_deg": float(np.degrees(self.min_angle)), "max_step": self.max_step,
            "min_speed_deg_s": float(np.degrees(self.min_speed)),
            "smoothing_hz": self.smoothing, "reference_frame": self.reference_frame,
            "sigma": self.sigma, "robust": self.robust, "bootstrap": self.bootstrap,
            "seed": int(seed), "units": self.units, "start": self.start, "stop": self.stop,
        }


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


def _patterns(value: Any, what: str) -> tuple[str, ...] | None:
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
    from .io._common import read_text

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


def _manifest_columns(path: PathLike) -> list[str]:
    """The extra columns a manifest carries into the table (used to check ``--group-by``)."""
    return _read_manifest(path)[0]


def _collect_trials(inputs: Iterable[PathLike], manifest: PathLike | None,
                    segment: tuple[str, ...] | None, reference: tuple[str, ...] | None,
                    extensions: Sequence[str], base_seed: int,
                    exclude: Iterable[PathLike] = ()) -> tuple[list[_Trial], list[str]]:
    """Every trial to analyse, in input order, and the manifest's extra column names."""
    trials: list[_Trial] = []
    extras: list[str] = []
    if manifest is not None:
        extras, rows = _read_manifest(manifest)
        folder = os.path.dirname(os.fspath(manifest))
        seen: dict[tuple[str, str, str], int] = {}
        for lineno, row in rows:
            cell = row["file"]
            file = cell if os.path.isabs(cell) else os.path.join(folder, cell)
            seg = _patterns(row.get("segment") or None, f"manifest line {lineno}") or segment
            ref = _patterns(row.get("reference") or None,
                            f"manifest line {lineno}") or reference
            if seg is None:
                raise DataFileError(f"manifest '{manifest}' line {lineno}: no segment (give a "
                                    "segment column or --segment)")
            name = _posix(os.path.normpath(cell))
            t = _Trial(file=file, trial=name, segment=seg, reference=ref,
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
        trials.append(_Trial(file=file, trial=name, segment=segment, reference=reference,
                             extras=tuple((c, "") for c in extras),
                             seed=trial_seed(name, base_seed)))
    if not trials:
        raise ValueError("no trials: give files, directories or patterns, or a manifest")
    return trials, extras


# ------------------------------------------------------------------------------ one trial
class _TrialError(ValueError):
    """A trial's data cannot be analysed (the message is the row's error)."""


def _error_text(exc: object) -> str:
    """The first line of an error's message, as the command line prints it (control
    characters escaped, at most 1000 characters)."""
    from ._text import one_line, printable

    lines = str(exc).strip().splitlines()
    return printable(one_line(lines[0], 1000)) if lines else type(exc).__name__


def _error_line(exc: BaseException) -> str:
    """The one line ``dualkin axes`` prints after ``dualkin: error: `` for ``exc`` (after
    ``dualkin: `` for an internal error)."""
    if isinstance(exc, (DualkinError, ValueError, OSError, ImportError)):
        return _error_text(exc)
    if isinstance(exc, MemoryError):
        return "out of memory"
    return f"internal error: {type(exc).__name__}: {_error_text(exc)}"


def _analyse(trial: _Trial, opts: _Options) -> tuple[Any, bytes | None]:
    """Read and analyse one trial exactly as ``dualkin axes`` does; the figure if asked."""
    from ._text import printable
    from .biomech.trial import analyse_axes
    from .io import read_markers

    data = read_markers(trial.file, units=opts.units)
    if opts.start is not None or opts.stop is not None:
        data = data.frames(opts.start, opts.stop)
    if data.n_frames < 2:
        raise _TrialError(f"'{printable(trial.file)}': {data.n_frames} frame(s) selected; "
                          "need at least 2")
    res = analyse_axes(
        data, trial.segment, trial.reference, kind=opts.kind,  # type: ignore[arg-type]
        mode=opts.mode,  # type: ignore[arg-type]
        min_angle=opts.min_angle, max_step=opts.max_step, min_speed=opts.min_speed,
        smoothing=opts.smoothing, reference_frame=opts.reference_frame, sigma=opts.sigma,
        robust=opts.robust, bootstrap=opts.bootstrap, seed=trial.seed)
    png = None
    if opts.plots:
        from .plot import axes_figure, figure_png

        ref = " ".join(trial.reference) if trial.reference else "the lab"
        png = figure_png(axes_figure(
            res.axes, res.rel, res.segment, res.reference, mean=res.mean, units=res.units,
            title=printable(f"{Path(trial.file).name}: {' '.join(trial.segment)} relative to "
                            f"{ref}")))
    return res, png


def _result_columns(res: Any, opts: _Options) -> dict[str, Any]:
    """The row of an analysed trial (plain Python numbers)."""
    mean, unc, axes = res.mean, res.uncertainty, res.axes
    nan = float("nan")
    row: dict[str, Any] = {
        "frames": int(res.n_frames), "rate": float(res.rate),
        "reference_frame": int(res.rel.reference_frame), "valid_axes": res.n_valid,
        "axes_in_mean": 0 if mean is None else int(mean.n),
        "n_outliers": 0 if mean is None or mean.outliers is None
        else int(np.count_nonzero(mean.outliers)),
    }
    d = [nan] * 3 if mean is None else [float(v) for v in mean.direction]
    p = [nan] * 3 if mean is None else [float(v) for v in mean.point]
    err = np.degrees(np.asarray(axes.direction_error)[np.asarray(axes.valid)])
    err = err[np.isfinite(err)]
    row.update({
        "direction_x": d[0], "direction_y": d[1], "direction_z": d[2],
        "point_x": p[0], "point_y": p[1], "point_z": p[2],
        "angular_spread_deg": nan if mean is None else float(mean.angular_spread_deg),
        "distance_spread": nan if mean is None else float(mean.distance_spread),
        "pitch_median": float(res.pitch_median),
        "expected_error_deg": float(np.median(err)) if err.size else nan,
    })
    if opts.bootstrap:
        row.update({
            "direction_rms_deg": nan if unc is None else float(unc.direction_rms_deg),
            "direction_95_deg": nan if unc is None else float(unc.direction_95_deg),
            "position_rms": nan if unc is None else float(unc.position_rms),
            "position_95": nan if unc is None else float(unc.position_95),
            "replicates": None if unc is None else int(unc.n),
        })
    notes = list(res.notes)
    if mean is None:
        notes.append("no valid axis: the rotation never reaches the minimum angle or speed")
    if res.uncertainty_note:
        notes.append(f"uncertainty not available: {res.uncertainty_note}")
    row["notes"] = "; ".join(notes)
    return row


def _run_trial(trial: _Trial, opts: _Options) -> dict[str, Any]:
    """Analyse one trial; never raises (but KeyboardInterrupt): failures become error rows.

    Runs in the workers.  Warnings are recorded into the row's notes when the trial runs in the
    main thread of its process (in-process and process-pool runs); in a threaded worker (Dask)
    they are left to the worker's own handling, since recording them is not thread-safe.
    Numpy's floating-point ``RuntimeWarning`` s are left out, as ``dualkin axes`` leaves them
    out of its report (the values they concern are validated, or NaN).
    """
    t0 = time.perf_counter()
    record: dict[str, Any]
    caught: list[warnings.WarningMessage] = []
    try:
        if threading.current_thread() is threading.main_thread():
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                res, png = _analyse(trial, opts)
        else:
            res, png = _analyse(trial, opts)
        record = {"status": "ok", "error": "", **_result_columns(res, opts), "_png": png}
        caught = [w for w in caught if not issubclass(w.category, RuntimeWarning)]
        if caught:
            seen = dict.fromkeys(f"warning: {_error_text(w.message)}" for w in caught)
            record["notes"] = "; ".join(filter(None, [record["notes"], *seen]))
    except Exception as exc:
        record = {"status": "error", "error": _error_line(exc)}
    record["elapsed_s"] = time.perf_counter() - t0
    return record


def _failure(exc: BaseException, where: str) -> dict[str, Any]:
    """The row of a trial whose worker failed (the trial itself never ran to its end)."""
    return {"status": "error", "elapsed_s": float("nan"),
            "error": f"{where} failed: {type(exc).__name__}: "
            f"{_error_text(exc) if str(exc).strip() else 'no message'}"}


# ------------------------------------------------------------------------------ executors
def _available_cpus() -> int:
    """The CPUs this process may run on (its affinity mask where the OS has one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))  # type: ignore[attr-defined,unused-ignore]
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def _init_worker() -> None:
    """Process-pool workers ignore Ctrl-C: the main process stops the batch and writes."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _pool_context() -> Any:
    """forkserver where the OS has it (workers fork from a clean server that has imported
    dualkin once: cheap starts, no threads inherited), spawn elsewhere."""
    import multiprocessing as mp

    if "forkserver" in mp.get_all_start_methods():
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(["dualkin.batch", "dualkin.biomech.trial", "dualkin.io"])
        return ctx
    return mp.get_context("spawn")


class _Serial:
    """Trials one after the other in this process."""

    def __init__(self, todo: list[tuple[int, _Trial]], opts: _Options) -> None:
        self.todo, self.opts = todo, opts

    def results(self) -> Iterator[tuple[int, dict[str, Any]]]:
        for i, trial in self.todo:
            yield i, _run_trial(trial, self.opts)

    def close(self, interrupted: bool) -> None:
        pass


class _Pool:
    """Trials in local worker processes (concurrent.futures.ProcessPoolExecutor)."""

    def __init__(self, todo: list[tuple[int, _Trial]], opts: _Options, workers: int) -> None:
        from concurrent.futures import ProcessPoolExecutor

        self.pool = ProcessPoolExecutor(max_workers=workers, mp_context=_pool_context(),
                                        initializer=_init_worker)
        try:
            self.futures = {self.pool.submit(_run_trial, t, opts): i for i, t in todo}
        except BaseException:  # Ctrl-C while the workers start: nobody else can close the pool
            self.close(True)
            raise

    def results(self) -> Iterator[tuple[int, dict[str, Any]]]:
        from concurrent.futures import as_completed

        for fut in as_completed(self.futures):
            try:
                rec = fut.result()
            except Exception as exc:  # the worker process died (BrokenProcessPool …)
                rec = _failure(exc, "worker process")
                if type(exc).__name__ == "BrokenProcessPool":
                    rec["error"] += (" (killed, out of memory, or started from a script "
                                     "without 'if __name__ == \"__main__\":')")
            yield self.futures[fut], rec

    def close(self, interrupted: bool) -> None:
        if interrupted:  # Ctrl-C: the workers ignore SIGINT; stop the trials they are running
            # (the executor has no public way to; the table of what was done is written)
            for proc in list((getattr(self.pool, "_processes", None) or {}).values()):
                if proc.is_alive():
                    proc.terminate()
        # always wait for the executor's manager thread (it sees the terminated workers and
        # closes its pipes): left running, it races the interpreter's exit, whose wake-up
        # write can meet a pipe it is closing ("Bad file descriptor", Python < 3.12)
        self.pool.shutdown(wait=True, cancel_futures=True)


class _Dask:
    """Trials on a dask.distributed cluster, through the caller's Client."""

    def __init__(self, todo: list[tuple[int, _Trial]], opts: _Options, client: Any) -> None:
        self.client = client
        tag = uuid.uuid4().hex[:12]
        self.futures = {}
        for i, t in todo:
            fut = client.submit(_run_trial, t, opts, key=f"dualkin-batch-{tag}-{i}", pure=False)
            self.futures[fut.key] = (i, fut)

    def results(self) -> Iterator[tuple[int, dict[str, Any]]]:
        from distributed import as_completed

        for fut in as_completed([f for _, f in self.futures.values()]):
            i = self.futures[fut.key][0]
            try:
                rec = fut.result()
            except Exception as exc:  # KilledWorker, a worker without dualkin …
                rec = _failure(exc, "dask worker")
            yield i, rec

    def close(self, interrupted: bool) -> None:
        if interrupted:
            self.client.cancel([f for _, f in self.futures.values()])


# ------------------------------------------------------------------------------ the table
def _coerce(name: str, value: Any) -> Any:
    """A cell as its column's type: str, int or None, float (NaN for missing)."""
    kind = COLUMNS.get(name, (_S,))[0]
    if kind == _F:
        if value is None or value == "":
            return float("nan")
        return float(value)
    if kind == _I:
        if value is None or value == "" or (isinstance(value, float) and math.isnan(value)):
            return None
        return int(value)
    return "" if value is None else str(value)


def _column_meta(columns: Sequence[str], units: str) -> dict[str, dict[str, str]]:
    out = {}
    for c in columns:
        kind, unit, text = COLUMNS.get(c, (_S, "", "from the manifest"))
        unit = unit.replace("L", units)
        out[c] = {"type": kind, "unit": unit, "description": text}
    return out


@dataclass(frozen=True, eq=False)
class GroupSummary:
    """One group of trials in a study summary (:meth:`BatchTable.groups`).

    Attributes
    ----------
    by : str or None
        The grouping column (None: the whole table).
    value : str or None
        The group's value of ``by``.
    n_trials, n_ok : int
        Rows in the group, and rows with status ok.
    n_used : int
        Ok rows with a mean axis that entered the group mean (outliers excluded).
    direction : ndarray, shape (3,)
        Mean direction of the trials' mean axes (axes are lines: u and −u agree; sign: the
        majority's), NaN when no trial has an axis.
    angular_dispersion_deg : float
        RMS angle between the trials' directions (outliers excluded) and the group mean, degrees.
    trials : tuple of str
        The ``trial`` names of the rows with an axis, in table order.
    angles_deg : ndarray, shape (len(trials),)
        Angle of each of them to the group mean direction, degrees (in [0, 90]).
    outliers : tuple of (str, float)
        Trials whose direction is an outlier within the group (see :meth:`BatchTable.groups`),
        with their angle to the group mean in degrees; they are left out of the mean and the
        dispersion.
    """

    by: str | None
    value: str | None
    n_trials: int
    n_ok: int
    n_used: int
    direction: np.ndarray
    angular_dispersion_deg: float
    trials: tuple[str, ...]
    angles_deg: np.ndarray
    outliers: tuple[tuple[str, float], ...]

    def __post_init__(self) -> None:
        for name in ("direction", "angles_deg"):
            a = np.array(getattr(self, name), dtype=np.float64)
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    def line(self) -> str:
        """The group's line(s) of the text summary (see :meth:`BatchTable.summary`)."""
        label = "all trials" if self.by is None else f"{self.by} = {self.value}"
        head = f"{label}: {self.n_trials} trials, {self.n_ok} ok"
        if not np.isfinite(self.direction).all():
            return head + "; no mean axis"
        d = ", ".join(f"{v:.4f}" for v in self.direction)
        out = [f"{head}; mean direction ({d}), angular dispersion "
               f"{self.angular_dispersion_deg:.2f} deg (RMS over {self.n_used} trials)"]
        for name, ang in self.outliers:
            out.append(f"  outlier: {name} ({ang:.2f} deg from the group mean)")
        return "\n".join(out)


class BatchTable(Sequence[Mapping[str, Any]]):
    """The result of :func:`batch_axes`: one read-only record (a mapping) per trial.

    Records map column names (:attr:`columns`, described in :data:`COLUMNS` and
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
            MappingProxyType({c: _coerce(c, r.get(c)) for c in cols}) for r in recs)
        self._columns = cols
        self._meta = json.loads(json.dumps(dict(meta or {})))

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
        kind = COLUMNS.get(name, (_S,))[0]
        if kind == _S:
            return np.array(vals, dtype=object)
        if kind == _I and all(v is not None for v in vals):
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
            kind = COLUMNS.get(c, (_S,))[0]
            if kind == _I:
                data[c] = pd.array(vals, dtype="Int64")
            elif kind == _F:
                data[c] = np.array(vals, dtype=np.float64)
            else:
                data[c] = vals
        df = pd.DataFrame(data, columns=list(self._columns))
        df.attrs["dualkin"] = self.meta
        return df

    # -- files
    def write(self, path: PathLike, *, force: bool = False) -> None:
        """Write the table atomically: .csv (with the metadata in the sidecar ``path + .json``),
        .json (``{"meta": …, "rows": […]}``) or .parquet (metadata under the schema key
        ``dualkin``; needs pyarrow).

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
        from .io import OutputSet, atomic_write_bytes, atomic_write_text

        p = Path(path)
        ext = p.suffix.lower()
        if ext == ".csv":
            buf = io.StringIO()
            w = csv.writer(buf, lineterminator="\n")
            w.writerow(self._columns)
            for r in self._records:
                w.writerow(["" if r[c] is None else (repr(r[c]) if isinstance(r[c], float)
                                                     else r[c]) for c in self._columns])
            with OutputSet(force=force) as outputs:  # the table and its sidecar, both or none
                outputs.add(p)
                outputs.add(_sidecar(p), force=True)
                outputs.write_text(p, buf.getvalue())
                outputs.write_text(_sidecar(p), json.dumps(self._meta, indent=1) + "\n")
        elif ext == ".json":
            rows = [{c: _json_value(r[c]) for c in self._columns} for r in self._records]
            atomic_write_text(p, json.dumps({"meta": self._meta, "rows": rows}, indent=1)
                              + "\n", force=force)
        elif ext == ".parquet":
            atomic_write_bytes(p, self._parquet_bytes(), force=force)
        else:
            raise ValueError(f"output '{p}': use a {', '.join(OUTPUT_FORMATS)} file name")

    def _parquet_bytes(self) -> bytes:
        pa = _pyarrow()
        types = {_S: pa.string(), _I: pa.int64(), _F: pa.float64()}
        arrays = [pa.array([r[c] for r in self._records],
                           type=types[COLUMNS.get(c, (_S,))[0]]) for c in self._columns]
        table = pa.Table.from_arrays(arrays, names=list(self._columns))
        table = table.replace_schema_metadata({"dualkin": json.dumps(self._meta)})
        import pyarrow.parquet as pq

        sink = pa.BufferOutputStream()
        pq.write_table(table, sink)
        return bytes(sink.getvalue().to_pybytes())

    @classmethod
    def read(cls, path: PathLike) -> BatchTable:
        """Read a table written by :meth:`write` (or ``dualkin batch``).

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
        from .io._common import read_bytes, read_text

        p = Path(path)
        ext = p.suffix.lower()
        where = f"cannot read '{p}' as a dualkin batch table"
        meta: Any
        try:
            if ext == ".csv":
                side = _sidecar(p)
                text = read_text(p, "CSV")
                if not side.exists():
                    raise DataFileError(f"{where}: its metadata sidecar '{side}' is missing")
                meta = json.loads(read_text(side, "JSON"))
                reader = csv.DictReader(io.StringIO(text))
                rows = list(reader)
                columns = list(reader.fieldnames or ())
            elif ext == ".json":
                obj = json.loads(read_text(p, "JSON"))
                if not isinstance(obj, dict):
                    raise DataFileError(f"{where}: no meta and rows")
                meta, rows_ = obj.get("meta"), obj.get("rows")
                if not isinstance(meta, dict) or not isinstance(rows_, list):
                    raise DataFileError(f"{where}: no meta and rows")
                rows = rows_
                columns = list(meta.get("columns") or (rows[0] if rows else ()))
            elif ext == ".parquet":
                pa = _pyarrow()
                import pyarrow.parquet as pq

                table = pq.read_table(pa.BufferReader(read_bytes(p)))
                raw = (table.schema.metadata or {}).get(b"dualkin")
                meta = json.loads(raw) if raw else None
                rows = table.to_pylist()
                columns = list(table.column_names)
            else:
                raise DataFileError(f"{where}: use a {', '.join(OUTPUT_FORMATS)} file")
        except json.JSONDecodeError as exc:
            raise DataFileError(f"{where}: bad JSON ({exc.msg}, line {exc.lineno})") from None
        except (ValueError, OSError) as exc:
            if isinstance(exc, DataFileError):
                raise
            raise DataFileError(f"{where}: {_error_line(exc)}") from None
        if not isinstance(meta, dict) or meta.get("format") != _FORMAT_NAME:
            raise DataFileError(f"{where}: its metadata does not say '{_FORMAT_NAME}'")
        try:
            return cls(rows, columns, meta)
        except (TypeError, ValueError) as exc:
            raise DataFileError(f"{where}: {_error_line(exc)}") from None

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
        :func:`dualkin.mean_axis`.  Outliers (with 3 trials or more): starting from the medoid
        (the trial with the smallest median angle to the others, so that one wild trial cannot
        drag the start), a trial farther than 3 robust standard deviations — 3 × 1.4826 × the
        median angle of the kept trials — is left out and the mean recomputed, until the set is
        stable.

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
        order: dict[Any, list[Mapping[str, Any]]] = {}
        for r in self._records:
            order.setdefault(None if by is None else r[by], []).append(r)
        return tuple(_group_summary(by, value, rows) for value, rows in order.items())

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


#: Outliers of a group: beyond this many robust standard deviations (1.4826 × the median angle).
_GROUP_K = 3.0


def _undirected_angles(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angles in [0, π/2] between the lines along unit vectors ``a`` and ``b`` (atan2)."""
    from . import _kernels as K

    a, b = np.broadcast_arrays(a, b)
    out: np.ndarray = np.arctan2(K.norm(K.cross(a, b)), np.abs(K.dot(a, b)))
    return out


def _group_summary(by: str | None, value: Any, rows: list[Mapping[str, Any]]) -> GroupSummary:
    """Robust mean direction of a group of trials; see :meth:`BatchTable.groups`."""
    from .algebra.vector import DualVector
    from .biomech.mean_axis import mean_axis

    ok = [r for r in rows if r.get("status") == "ok"]
    dirs = np.array([[r.get(f"direction_{c}", np.nan) for c in "xyz"] for r in ok],
                    dtype=np.float64).reshape(-1, 3)
    has = np.asarray(np.isfinite(dirs).all(axis=1), dtype=bool)
    names = tuple(str(r.get("trial", r.get("file", ""))) for r, h in zip(ok, has.tolist(),
                                                                          strict=True) if h)
    if not has.any():
        return GroupSummary(by, value, len(rows), len(ok), 0, np.full(3, np.nan),
                            float("nan"), (), np.zeros(0), ())
    u = dirs[has] / np.linalg.norm(dirs[has], axis=1, keepdims=True)
    k = len(u)
    lines = DualVector.from_line(np.zeros_like(u), u)
    keep = np.ones(k, dtype=bool)
    if k >= 3:
        # a robust start (the medoid: the trial with the smallest median angle to the others),
        # then 3 robust standard deviations about the mean of the kept trials, until stable
        pair = _undirected_angles(u[:, None, :], u[None, :, :])
        np.fill_diagonal(pair, np.nan)
        ang = pair[int(np.argmin(np.nanmedian(pair, axis=1)))]
        ang = np.nan_to_num(ang, nan=0.0)
        for _ in range(10):
            limit = _GROUP_K * 1.4826 * float(np.median(ang[keep]))
            new = (ang <= limit) | (ang <= 1e-12)
            if np.count_nonzero(new) < 2 or np.array_equal(new, keep):
                break
            keep = new
            m = mean_axis(lines, weights=keep.astype(np.float64))
            ang = np.asarray(m.angle_to(u))
    m = mean_axis(lines, weights=keep.astype(np.float64))
    angles = np.degrees(m.angle_to(u))
    outliers = tuple((n, float(a)) for n, a, o in zip(names, angles, (~keep).tolist(),
                                                     strict=True) if o)
    return GroupSummary(by, value, len(rows), len(ok), int(m.n), m.direction,
                        float(m.angular_spread_deg), names, angles, outliers)


def _json_value(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return None if math.isnan(v) else str(v)
    return v


def _sidecar(path: Path) -> Path:
    return path.with_name(path.name + SIDECAR_SUFFIX)


def _pyarrow() -> Any:
    try:
        import pyarrow as pa
    except ImportError:
        raise ImportError("parquet tables need pyarrow: pip install 'dualkin[parquet]'") from None
    return pa


# ------------------------------------------------------------------------------ the batch
class BatchInterrupted(KeyboardInterrupt):
    """Ctrl-C during :func:`batch_axes`: the table of what was done is in :attr:`table` (and,
    with an output, written)."""

    def __init__(self, table: BatchTable) -> None:
        super().__init__("batch interrupted")
        self.table = table


def batch_axes(
    inputs: PathLike | Iterable[PathLike] = (),
    segment: str | Sequence[str] | None = None,
    reference: str | Sequence[str] | None = None,
    *,
    manifest: PathLike | None = None,
    kind: Literal["fha", "isa"] = "fha",
    mode: Literal["reference", "step"] = "reference",
    min_angle: float = float(np.radians(5.0)),
    max_step: int | None = None,
    min_speed: float = float(np.radians(30.0)),
    smoothing: float | None = 6.0,
    reference_frame: int = 0,
    sigma: float | None = None,
    robust: bool = False,
    bootstrap: int = 0,
    seed: int = 0,
    units: Literal["mm", "m"] = "mm",
    start: int | None = None,
    stop: int | None = None,
    extensions: Sequence[str] = KNOWN_EXTENSIONS,
    workers: int | None = None,
    client: Any = None,
    output: PathLike | None = None,
    force: bool = False,
    resume: bool = False,
    chunk: int | None = None,
    plots: PathLike | None = None,
    progress: Callable[[int, int, int], None] | None = None,
) -> BatchTable:
    """Helical axes of many trials: :func:`~dualkin.biomech.trial.analyse_axes` on each, one row
    per trial.

    Parameters
    ----------
    inputs : path or iterable of paths
        Files, directories (searched recursively for ``extensions``; hidden entries skipped) and
        glob patterns (``"data/**/*.c3d"``, expanded here).  A missing or bad file is a trial
        that fails, a pattern or directory that gives nothing is an error.
    segment, reference : str or sequence of str, optional
        Label patterns of the moving and the reference segment (a string is split on spaces);
        ``reference`` None: the laboratory.  A manifest's segment/reference cells override them.
    manifest : path, optional
        A CSV with a header: ``file`` (relative to the manifest's folder), optional ``segment``
        and ``reference`` (space-separated patterns; empty: the arguments) and any other columns
        (subject, side …), which are carried into the table after ``trial``.
    kind, mode, min_angle, max_step, min_speed, smoothing, reference_frame, sigma, robust
        As in :func:`~dualkin.biomech.trial.analyse_axes` (angles in radians, speeds in rad/s,
        smoothing in Hz, sigma in ``units``).
    bootstrap : int, default 0
        Bootstrap replicates per trial (0: none; each costs about one more analysis); adds the
        uncertainty columns.
    seed : int, default 0
        Study-wide seed: trial ``t`` uses ``trial_seed(t, seed)`` (the ``seed`` column).
    units : {"mm", "m"}, default "mm"
        Length units of the table (every file is converted).
    start, stop : int, optional
        Frames ``start:stop`` of each recording.
    extensions : sequence of str
        What directories are searched for (default ``.c3d``, ``.trc``).
    workers : int, optional
        Local worker processes (default: the CPUs available); 1 runs in this process.
    client : dask.distributed.Client, optional
        Run the trials on its cluster instead (the workers need dualkin and the files).
    output : path, optional
        Write the table there (.csv + .csv.json sidecar, .json or .parquet), atomically, after
        every ``chunk`` completed trials, at the end, and on Ctrl-C.
    force : bool
        Overwrite an existing ``output`` (and plots).
    resume : bool
        Reuse the rows of an existing ``output`` whose status is ok (matched by file, segment and
        reference); compute the others.  Refused if its options differ.
    chunk : int, optional
        Completed trials between two rewrites of ``output`` (default: 10, or 1 % of the trials
        to compute when there are more than 1000, so that rewriting the table stays a small
        part of the work).
    plots : path, optional
        Directory for each ok trial's figure (``trial`` with ``/`` → ``__``, .png; needs
        matplotlib); created if missing.
    progress : callable, optional
        Called as ``progress(done, total, failed)`` after each computed trial.

    Returns
    -------
    BatchTable
        Rows in input order (manifest rows first).

    Raises
    ------
    ValueError, DataFileError
        Bad options, a bad manifest, nothing to analyse, an output that exists (without
        ``force``/``resume``) or that resume cannot use.
    BatchInterrupted
        Ctrl-C (a KeyboardInterrupt); its ``table`` holds the rows done (written to ``output``).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from dualkin.demo import simulate_joint
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> (folder / "bad.trc").write_text("not a TRC file")
    14
    >>> t = batch_axes(folder, "ForearmR*", "ArmR*", workers=1)
    >>> t[0]["status"], t[0]["error"].split(": ")[1]
    ('error', "the first line should start with 'PathFileType', found 'not a TRC file'")
    """
    if isinstance(inputs, (str, os.PathLike)):
        inputs = [inputs]
    if kind not in ("fha", "isa"):
        raise ValueError(f"kind must be 'fha' or 'isa', got {kind!r}")
    if mode not in ("reference", "step"):
        raise ValueError(f"mode must be 'reference' or 'step', got {mode!r}")
    if units not in ("mm", "m"):
        raise ValueError(f"units must be 'mm' or 'm', got {units!r}")
    if bootstrap == 1 or bootstrap < 0:
        raise ValueError("bootstrap: 0 (off) or at least 2 replicates")
    if chunk is not None and int(chunk) < 1:
        raise ValueError(f"chunk must be at least 1, got {chunk}")
    if workers is not None and client is not None:
        raise ValueError("give workers (local processes) or client (Dask), not both")
    if workers is not None and int(workers) < 1:
        raise ValueError(f"workers must be at least 1, got {workers}")
    exts = tuple(e.lower() if e.startswith(".") else "." + e.lower() for e in extensions)
    opts = _Options(kind=kind, mode=mode, min_angle=float(min_angle), max_step=max_step,
                    min_speed=float(min_speed), smoothing=smoothing or None,
                    reference_frame=int(reference_frame), sigma=sigma, robust=bool(robust),
                    bootstrap=int(bootstrap), units=units, start=start, stop=stop,
                    plots=plots is not None)
    own = [] if output is None else [Path(output), _sidecar(Path(output))]
    trials, extras = _collect_trials(inputs, manifest, _patterns(segment, "segment"),
                                     _patterns(reference, "reference"), exts, int(seed), own)
    columns = [*_HEAD, *extras, *_IDENTITY, *_RESULTS,
               *(_UNCERTAINTY if bootstrap else ()), "notes",
               *(("plot",) if plots is not None else ()), "seed", "run", "elapsed_s"]
    options = opts.meta(int(seed))

    # -- the output and what can be reused from it
    out = None if output is None else Path(output)
    previous: BatchTable | None = None
    if out is not None:
        if out.suffix.lower() not in OUTPUT_FORMATS:
            raise ValueError(f"output '{out}': use a {', '.join(OUTPUT_FORMATS)} file name")
        if out.suffix.lower() == ".parquet":
            _pyarrow()
        if not out.parent.is_dir():
            raise DataFileError(f"cannot write '{out}': directory '{out.parent}' does not exist")
        for t in trials:
            if os.path.exists(t.file) and out.exists() and os.path.samefile(t.file, out):
                raise ValueError(f"refusing to write the table over the input file '{t.file}'")
        if out.exists():
            if resume:
                previous = BatchTable.read(out)
                _check_resumable(out, previous.meta, options)
            elif not force:
                from .io import OutputExistsError

                raise OutputExistsError(f"'{out}' exists; use --force to overwrite or --resume "
                                        "to continue it")
    reusable: dict[tuple[str, str, str], Mapping[str, Any]] = {}
    if previous is not None:
        for r in previous:
            if r.get("status") == "ok":
                reusable[(r["file"], r["segment"], r["reference"])] = r
    runs = list(previous.meta.get("runs", [])) if previous is not None else []
    current = {t.identity for t in trials}
    dropped = 0 if previous is None else sum(
        1 for r in previous if (r["file"], r["segment"], r["reference"]) not in current)
    run = len(runs) + 1

    # -- plots
    plot_dir = None if plots is None else Path(plots)
    if plot_dir is not None:
        _require_matplotlib()
        if not plot_dir.is_dir():
            if not plot_dir.parent.is_dir():
                raise DataFileError(f"cannot write plots to '{plot_dir}': directory "
                                    f"'{plot_dir.parent}' does not exist")
            plot_dir.mkdir(exist_ok=True)
        trials = _name_plots(trials, plot_dir)

    records: dict[int, dict[str, Any]] = {}
    todo: list[tuple[int, _Trial]] = []
    for i, t in enumerate(trials):
        old = reusable.get(t.identity)
        if old is not None:
            rec = _identity_columns(t)
            rec.update({c: old[c] for c in _COMPUTED if c in old})
            if plot_dir is not None:
                rec["plot"] = old.get("plot", "") or ""
            records[i] = rec
        else:
            todo.append((i, t))
    if plot_dir is not None and not (force or resume):
        for _, t in todo:
            if t.plot and Path(t.plot).exists():
                from .io import OutputExistsError

                raise OutputExistsError(f"'{t.plot}' exists; use --force to overwrite")

    every = int(chunk) if chunk is not None else max(10, math.ceil(len(todo) / 100))
    n_workers = _available_cpus() if workers is None else int(workers)
    n_workers = max(1, min(n_workers, len(todo)))
    where = "dask" if client is not None else ("in-process" if n_workers == 1 else "processes")
    t_start = time.perf_counter()
    failed = 0

    def table() -> BatchTable:
        entry = {"run": run, "computed": sum(1 for r in records.values() if r.get("run") == run),
                 "reused": len(records) - sum(1 for r in records.values() if r.get("run") == run),
                 "failed": failed, "trials": len(trials), "executor": where,
                 "workers": None if client is not None else n_workers,
                 "elapsed_s": time.perf_counter() - t_start, "dropped": dropped,
                 "complete": len(records) == len(trials)}
        meta = _table_meta(columns, options, [*runs, entry], opts.units)
        return BatchTable([records[i] for i in sorted(records)], columns, meta)

    def write() -> None:
        if out is not None:
            table().write(out, force=True)

    runner: _Serial | _Pool | _Dask | None = None
    interrupted = False
    try:
        if todo:
            if client is not None:
                runner = _Dask(todo, opts, client)
            elif n_workers > 1:
                runner = _Pool(todo, opts, n_workers)
            else:
                runner = _Serial(todo, opts)
            since = 0
            for i, rec in runner.results():
                t = trials[i]
                png = rec.pop("_png", None)
                row = _identity_columns(t)
                row.update(rec)
                row["run"] = run
                if png is not None and t.plot:
                    try:
                        from .io import atomic_write_bytes

                        atomic_write_bytes(t.plot, png, force=True)
                        row["plot"] = t.plot
                    except (OSError, ValueError) as exc:
                        row.update(status="error", error=_error_line(exc))
                if row["status"] != "ok":
                    failed += 1
                records[i] = row
                since += 1
                if progress is not None:
                    progress(len(records) - (len(trials) - len(todo)), len(todo), failed)
                if since >= every:
                    write()
                    since = 0
        write()
    except KeyboardInterrupt:
        interrupted = True
        write()
        raise BatchInterrupted(table()) from None
    finally:
        if runner is not None:
            runner.close(interrupted)
    return table()


def _identity_columns(t: _Trial) -> dict[str, Any]:
    rec: dict[str, Any] = {"file": t.file, "trial": t.trial, **dict(t.extras),
                           "segment": " ".join(t.segment),
                           "reference": " ".join(t.reference or ()), "seed": t.seed,
                           "plot": ""}
    return rec


def _name_plots(trials: list[_Trial], folder: Path) -> list[_Trial]:
    """Give each trial a unique figure name in ``folder``."""
    from dataclasses import replace

    used: set[str] = set()
    out = []
    for t in trials:
        stem = re.sub(r"[^\w.-]+", "_", Path(t.trial).with_suffix("").as_posix()
                      .replace("/", "__")) or "trial"
        name, k = stem, 1
        while name.lower() in used:
            k += 1
            name = f"{stem}-{k}"
        used.add(name.lower())
        out.append(replace(t, plot=str(folder / f"{name}.png")))
    return out


def _require_matplotlib() -> None:
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise ImportError("plots need matplotlib: pip install 'dualkin[plot]'") from None


def _table_meta(columns: Sequence[str], options: dict[str, Any], runs: list[dict[str, Any]],
                units: str) -> dict[str, Any]:
    from . import __version__

    return {
        "format": _FORMAT_NAME, "format_version": _FORMAT_VERSION, "dualkin": __version__,
        "units": units, "angles": "degrees", "frame": FRAME_TEXT,
        "columns": _column_meta(columns, units), "options": options, "runs": runs,
    }


def _check_resumable(out: Path, meta: dict[str, Any], options: dict[str, Any]) -> None:
    old = meta.get("options")
    if not isinstance(old, dict):
        raise DataFileError(f"cannot resume '{out}': its metadata has no options")
    diff = [k for k in options if old.get(k) != options[k]]
    if diff:
        k = diff[0]
        raise ValueError(f"cannot resume '{out}': it was made with {k} = {old.get(k)!r}, this "
                         f"run asks {options[k]!r}; use the same options, or --force to start "
                         "again")
