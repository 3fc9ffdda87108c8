"""Running a study: :func:`batch_axes` collects the trials, reuses what ``resume`` can, runs
the rest (:mod:`~dualkin.study.executors`) and rewrites the table atomically as rows
complete."""

from __future__ import annotations

import math
import os
import re
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from numbers import Integral
from pathlib import Path
from typing import Any, Literal

from ..biomech.trial import AxesOptions
from ..errors import DataFileError
from ..io.tables import TABLE_FORMATS, sidecar_path
from . import executors
from .columns import COMPUTED, HEAD, IDENTITY, RESULTS, UNCERTAINTY, table_meta
from .inputs import KNOWN_EXTENSIONS, PathLike, Trial, collect_trials, patterns
from .table import BatchTable
from .trials import FRAME_NUMBERING, StudyOptions, error_line

__all__ = ["OUTPUT_FORMATS", "BatchInterrupted", "batch_axes"]

#: Output formats, by file extension.
OUTPUT_FORMATS: tuple[str, ...] = TABLE_FORMATS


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
    options: AxesOptions | None = None,
    seed: int = 0,
    units: Literal["mm", "m"] = "mm",
    start: int | None = None,
    stop: int | None = None,
    reference_frame: int | None = None,
    extensions: Sequence[str] = KNOWN_EXTENSIONS,
    strict: bool | None = None,
    workers: int | None = None,
    client: Any = None,
    output: PathLike | None = None,
    force: bool = False,
    resume: bool = False,
    chunk: int | None = None,
    plots: PathLike | None = None,
    progress: Callable[[int, int, int], None] | None = None,
    **changes: Any,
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
    options : AxesOptions, optional
        The analysis of every trial (:class:`~dualkin.biomech.trial.AxesOptions`: angles in
        radians, speeds in rad/s, smoothing in Hz, sigma in ``units``); default
        ``AxesOptions(bootstrap=0)`` — no bootstrap, as each replicate costs about one more
        analysis.  A bootstrap adds the uncertainty columns.  Its ``reference_frame`` (a row
        of one recording in memory) must stay 0: give ``reference_frame`` below.
    seed : int, default 0
        Study-wide seed: trial ``t`` uses ``trial_seed(t, seed)`` (the ``seed`` column).
    units : {"mm", "m"}, default "mm"
        Length units of the table (every file is converted).
    start, stop : int, optional
        The first and the last frame of each recording to use, **both included**, as
        numbered in the file (:attr:`MarkerData.frame_numbers`: the C3D header's first
        frame, the TRC/CSV ``Frame`` column, what Nexus and QTM show) — the numbers of
        ``dualkin batch --start/--stop`` and ``dualkin axes``, not rows: this function reads
        the files, whose first frames may differ.  Default: the first, the last frame.  A
        frame outside a recording makes that trial an error row naming its valid range.
    reference_frame : int, optional
        The frame the poses are relative to, as numbered in the file (like ``start``; default
        the first frame used; if a marker is missing there, the next complete frame, as
        ``notes`` says).  Outside the frames used: an error row.  (In
        :func:`~dualkin.biomech.trial.analyse_axes`, which takes a recording already in
        memory, ``reference_frame`` is a row; :meth:`MarkerData.rows_of_frames` converts.)
    extensions : sequence of str
        What directories are searched for (default ``.c3d``, ``.trc``).
    strict : bool, optional
        Refuse a file that holds fewer frames than it announces (an interrupted recording:
        that trial's row is an error) instead of reading its complete frames with a
        warning; as :func:`~dualkin.io.read_markers`.  None: as set by
        :func:`~dualkin.io.read.strict_reading` around the call (the CLI's ``--strict``).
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
    **changes
        Fields of :class:`~dualkin.biomech.trial.AxesOptions` that replace those of
        ``options``, as in :func:`~dualkin.biomech.trial.analyse_axes`: ``kind``, ``mode``,
        ``min_angle``, ``max_step``, ``min_speed``, ``smoothing``, ``sigma``, ``robust``,
        ``bootstrap`` … (``reference_frame`` is the parameter above, a file's frame number).

    Returns
    -------
    BatchTable
        Rows in input order (manifest rows first).

    Raises
    ------
    TypeError
        A keyword that is not an option; ``start``, ``stop`` or ``reference_frame`` not an
        integer.
    ValueError, DataFileError
        Bad options, a bad manifest, nothing to analyse, an output that exists (without
        ``force``/``resume``) or that resume cannot use (other options, or a table of an
        older dualkin, whose frame options and columns counted 0-based rows).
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

    Frames are the file's numbers, in and out (a recording trimmed to start at frame 101):

    >>> from dataclasses import replace
    >>> from dualkin.io import write_trc
    >>> trimmed = pathlib.Path(tempfile.mkdtemp()) / "trimmed.trc"
    >>> write_trc(trimmed, replace(simulate_joint(n_frames=60).markers, first_frame=100))
    >>> (r,) = batch_axes(trimmed, "ForearmR*", "ArmR*", start=110, stop=150,
    ...                   reference_frame=120, workers=1)
    >>> r["status"], r["frames"], r["first_frame"], r["last_frame"], r["reference_frame"]
    ('ok', 41, 110, 150, 120)
    >>> (r,) = batch_axes(trimmed, "ForearmR*", "ArmR*", start=10, workers=1)
    >>> r["error"]  # doctest: +ELLIPSIS
    "--start 10 is outside the recording: '...trimmed.trc' has frames 101 to 160"
    """
    if isinstance(inputs, (str, os.PathLike)):
        inputs = [inputs]
    analysis = (options if options is not None else AxesOptions(bootstrap=0)).replace(**changes)
    bootstrap = analysis.bootstrap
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
    if analysis.reference_frame != 0:
        raise ValueError("batch_axes: give the reference frame as reference_frame= (the "
                         "file's frame number), not in options (a row of one recording)")
    frames = {"start": start, "stop": stop, "reference_frame": reference_frame}
    for name, value in frames.items():
        if value is not None and (isinstance(value, bool) or not isinstance(value, Integral)):
            raise TypeError(f"{name} must be a frame number (an integer) or None, got "
                            f"{value!r}")
    exts = tuple(e.lower() if e.startswith(".") else "." + e.lower() for e in extensions)
    if strict is None:
        from ..io.read import strict_default

        strict = strict_default()
    opts = StudyOptions(analysis=analysis, units=units, plots=plots is not None,
                        strict=bool(strict),
                        **{k: None if v is None else int(v) for k, v in frames.items()})
    own = [] if output is None else [Path(output), sidecar_path(Path(output))]
    trials, extras = collect_trials(inputs, manifest, patterns(segment, "segment"),
                                     patterns(reference, "reference"), exts, int(seed), own)
    columns = [*HEAD, *extras, *IDENTITY, *RESULTS,
               *(UNCERTAINTY if bootstrap else ()), "notes",
               *(("plot",) if plots is not None else ()), "seed", "run", "elapsed_s"]
    stated = opts.meta(int(seed))

    # -- the output and what can be reused from it
    out = None if output is None else Path(output)
    previous: BatchTable | None = None
    if out is not None:
        if out.suffix.lower() not in OUTPUT_FORMATS:
            raise ValueError(f"output '{out}': use a {', '.join(OUTPUT_FORMATS)} file name")
        if out.suffix.lower() == ".parquet":
            from ..io.tables import require_pyarrow

            require_pyarrow()
        if not out.parent.is_dir():
            raise DataFileError(f"cannot write '{out}': directory '{out.parent}' does not exist")
        for t in trials:
            if os.path.exists(t.file) and out.exists() and os.path.samefile(t.file, out):
                raise ValueError(f"refusing to write the table over the input file '{t.file}'")
        if out.exists():
            if resume:
                previous = BatchTable.read(out)
                _check_resumable(out, previous.meta, stated)
            elif not force:
                from ..io import OutputExistsError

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
    todo: list[tuple[int, Trial]] = []
    for i, t in enumerate(trials):
        old = reusable.get(t.identity)
        if old is not None:
            rec = _identity_columns(t)
            rec.update({c: old[c] for c in COMPUTED if c in old})
            if plot_dir is not None:
                rec["plot"] = old.get("plot", "") or ""
            records[i] = rec
        else:
            todo.append((i, t))
    if plot_dir is not None and not (force or resume):
        for _, t in todo:
            if t.plot and Path(t.plot).exists():
                from ..io import OutputExistsError

                raise OutputExistsError(f"'{t.plot}' exists; use --force to overwrite")

    every = int(chunk) if chunk is not None else max(10, math.ceil(len(todo) / 100))
    n_workers = executors.available_cpus() if workers is None else int(workers)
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
        meta = table_meta(columns, stated, [*runs, entry], opts.units)
        return BatchTable([records[i] for i in sorted(records)], columns, meta)

    def write() -> None:
        if out is not None:
            table().write(out, force=True)

    runner: executors.Serial | executors.Pool | executors.Dask | None = None
    interrupted = False
    try:
        if todo:
            if client is not None:
                runner = executors.Dask(todo, opts, client)
            elif n_workers > 1:
                runner = executors.Pool(todo, opts, n_workers)
            else:
                runner = executors.Serial(todo, opts)
            since = 0
            for i, rec in runner.results():
                t = trials[i]
                png = rec.pop("_png", None)
                row = _identity_columns(t)
                row.update(rec)
                row["run"] = run
                if png is not None and t.plot:
                    try:
                        from ..io import atomic_write_bytes

                        atomic_write_bytes(t.plot, png, force=True)
                        row["plot"] = t.plot
                    except (OSError, ValueError) as exc:
                        row.update(status="error", error=error_line(exc))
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


def _identity_columns(t: Trial) -> dict[str, Any]:
    rec: dict[str, Any] = {"file": t.file, "trial": t.trial, **dict(t.extras),
                           "segment": " ".join(t.segment),
                           "reference": " ".join(t.reference or ()), "seed": t.seed,
                           "plot": ""}
    return rec


def _name_plots(trials: list[Trial], folder: Path) -> list[Trial]:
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




def _check_resumable(out: Path, meta: dict[str, Any], options: dict[str, Any]) -> None:
    """Refuse to resume a table made with other options, or by an older dualkin whose frame
    options and columns counted 0-based rows (its options do not state ``frame_numbering``:
    its rows cannot be mixed with rows that count the file's frame numbers)."""
    old = meta.get("options")
    if not isinstance(old, dict):
        raise DataFileError(f"cannot resume '{out}': its metadata has no options")
    if old.get("frame_numbering") != FRAME_NUMBERING:
        raise ValueError(f"cannot resume '{out}': its start, stop and reference_frame count "
                         f"0-based rows (written by dualkin {meta.get('dualkin', '0.1')}), "
                         "this version the file's frame numbers; use --force to start again")
    diff = [k for k in options if old.get(k) != options[k]]
    if diff:
        k = diff[0]
        raise ValueError(f"cannot resume '{out}': it was made with {k} = {old.get(k)!r}, this "
                         f"run asks {options[k]!r}; use the same options, or --force to start "
                         "again")
