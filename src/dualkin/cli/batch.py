"""``dualkin batch INPUTS… --segment P --reference P -o study.csv``: one row per trial."""

from __future__ import annotations

import argparse
import os
import signal
import sys
import textwrap
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from .. import _interrupt
from ..biomech.trial import AxesOptions
from ._common import (
    CLIError,
    bootstrap_count,
    nonnegative_int,
    number,
    positive_float,
    typed,
)
from .axes import FRAME_HELP, add_analysis_options, analysis_options

positive_int = number(int, 1, strict=False)


def _fill(*paragraphs: str) -> str:
    """Paragraphs wrapped to 79 columns (lines starting with two spaces are kept as they are)."""
    out = []
    for para in paragraphs:
        if para.startswith("  ") or "\n" in para:
            out.append(para)
        else:
            out.append(textwrap.fill(para, 79))
    return "\n\n".join(out)


def _epilog() -> str:
    from ..study.columns import COLUMNS

    names = [c for c in COLUMNS if c not in ("file", "trial")]
    return _fill(
        "output: one row per trial -- file, trial, the manifest's extra columns, "
        + ", ".join(names) + " (the uncertainty columns direction_rms_deg ... replicates "
        "with --bootstrap, plot with --plots). Units: every length (point_*, distance_spread, "
        "position_*, pitch_median per radian) in --units (mm by default, whatever the files "
        "use), angles in degrees, rate in Hz. Coordinates: each trial's reference segment "
        "frame, with the laboratory's coordinates at the trial's reference_frame (the "
        "laboratory's when there is no --reference). Units, frame, column descriptions and "
        "options are also in the table's metadata: the sidecar STUDY.csv.json of a .csv, the "
        "'meta' object of a .json, the 'dualkin' key of a .parquet schema.",
        "frames: --start, --stop (included) and --reference-frame are each file's frame "
        "numbers (what Nexus and QTM show), as in dualkin axes; so are the first_frame, "
        "last_frame and reference_frame columns. A frame outside a trial's recording makes "
        "that trial an error row naming its frames.",
        "failures: a bad or unreadable file gets a row with status 'error' and the message "
        "dualkin axes would print; the batch goes on, and exits with status 1 (the table is "
        "still written); 0 when every trial is ok.",
        "examples:\n"
        "  dualkin batch data/ --segment 'ForearmR*' --reference 'ArmR*' -o study.csv\n"
        "  dualkin batch 'data/**/*.c3d' --segment 'ForearmR*' --reference 'ArmR*' \\\n"
        "      --bootstrap 20 -o study.parquet --resume\n"
        "  dualkin batch --manifest trials.csv --segment 'ForearmR*' --reference 'ArmR*' \\\n"
        "      -o study.csv --summary --group-by subject\n"
        "  dualkin batch data/ --segment 'ForearmR*' --reference 'ArmR*' -o study.csv \\\n"
        "      --scheduler tcp://scheduler-host:8786",
        "see docs/batch.md",
    )


def add_parser(sub: Any) -> None:
    """Register ``dualkin batch``."""
    from ..study.executors import available_cpus

    pb = sub.add_parser(
        "batch", help="helical axes of many trials at once: one row per trial (in parallel, "
        "or on a Dask cluster)",
        description=_fill("The analysis of dualkin axes on every recording of a study, in local "
        "worker processes or on a Dask cluster: one row per trial with its mean axis, "
        "spread and (with --bootstrap) uncertainty. Each ok row equals what 'dualkin axes FILE "
        "--seed SEED' reports for that file with the same options (SEED: the row's seed "
        "column, derived from the file name). The table is rewritten atomically after each "
        "chunk of trials, so a killed batch loses at most one chunk and Ctrl-C leaves a "
        "valid table; --resume recomputes only new and failed trials."),
        epilog=_epilog(), formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    pb.add_argument("inputs", nargs="*", metavar="INPUT",
                    help="marker files, directories (searched recursively for --ext files) "
                    "and glob patterns, quoted so that dualkin expands them ('data/**/*.c3d')")
    pb.add_argument("--manifest", metavar="CSV",
                    help="a CSV with columns file (relative to the manifest's folder), "
                    "optional segment and reference (override the options for that row; "
                    "patterns separated by spaces) and any others (subject, side ...), carried "
                    "into the table")
    pb.add_argument("--segment", nargs="+", metavar="PATTERN",
                    help="labels or globs of the moving segment's markers, e.g. 'ForearmR*'")
    pb.add_argument("--reference", nargs="+", metavar="PATTERN",
                    help="labels or globs of the reference segment's markers (default: the lab)")
    # frames: the file's numbers, as in dualkin axes
    add_analysis_options(pb, reference_frame_help=FRAME_HELP["reference_frame_help"].replace(
        "as the report says", "as the notes column says"))
    pb.add_argument("--units", choices=("mm", "m"), default="mm",
                    help="length units of the table; every file is converted (default mm)")
    pb.add_argument("--sigma", type=positive_float, default=None,
                    help="marker noise per coordinate, in --units (default: estimated from "
                    "each trial's fits)")
    pb.add_argument("--robust", action="store_true",
                    help="leave outlying axes out of each trial's mean axis (counted in "
                    "n_outliers)")
    pb.add_argument("--bootstrap", type=bootstrap_count, default=0, metavar="N",
                    help="replicates of the parametric bootstrap of each trial's mean axis "
                    "(default 0: none, as each replicate costs about one more analysis; "
                    "dualkin axes uses 20); adds the uncertainty columns")
    pb.add_argument("--seed", type=nonnegative_int, default=0, metavar="BASE",
                    help="study-wide seed (default 0): trial T bootstraps with the seed "
                    "sha256('BASE:T') (first 4 bytes), its seed column, whatever the order "
                    "or the worker")
    pb.add_argument("--ext", nargs="+", default=["c3d", "trc"], metavar="EXT",
                    help="extensions searched for in directories (default: c3d trc)")
    pb.add_argument("-o", "--output", required=True, metavar="TABLE",
                    help="the table: .csv (metadata in TABLE.json beside it), .json or "
                    ".parquet (needs pyarrow)")
    pb.add_argument("--force", action="store_true",
                    help="overwrite an existing table (and figures)")
    pb.add_argument("--resume", action="store_true",
                    help="keep the ok rows of an existing table and compute only new and "
                    "failed trials (the options must be the same; the run column says which "
                    "run computed a row)")
    pb.add_argument("--workers", type=positive_int, default=None, metavar="N",
                    help=f"local worker processes (default: the CPUs available, here "
                    f"{available_cpus()}); 1 runs in this process; results are identical")
    pb.add_argument("--scheduler", metavar="ADDRESS",
                    help="run the trials on a running dask.distributed cluster "
                    "(e.g. tcp://host:8786; pip install 'dualkin[dask]'); its workers need "
                    "dualkin and the files at the same paths")
    pb.add_argument("--chunk", type=positive_int, default=None, metavar="N",
                    help="rewrite the table after every N completed trials (default 10, or 1 %% "
                    "of the trials when there are more than 1000)")
    pb.add_argument("--plots", metavar="DIR",
                    help="write each ok trial's figure there (TRIAL.png, '/' -> '__'; needs "
                    "matplotlib)")
    pb.add_argument("--summary", action="store_true",
                    help="print the study's mean direction(s), their angular dispersion and "
                    "the outlier trials")
    pb.add_argument("--group-by", metavar="COLUMN",
                    help="with --summary (implied): one mean per value of this column "
                    "(a manifest column such as subject, or segment)")
    pb.set_defaults(func=_cmd_batch)


class _Bar:
    """A progress bar on stderr (trials done, failures, rate, ETA), only on a terminal."""

    def __init__(self, enabled: bool | None = None) -> None:
        self.enabled = sys.stderr.isatty() if enabled is None else enabled
        self.t0 = time.perf_counter()
        self.shown = False

    def __call__(self, done: int, total: int, failed: int) -> None:
        if not self.enabled or total <= 0:
            return
        dt = time.perf_counter() - self.t0
        width = 24
        full = int(width * done / total)
        eta = "--:--"
        if done:
            left = dt / done * (total - done)
            eta = f"{int(left // 60):02d}:{int(left % 60):02d}"
        sys.stderr.write(f"\r\x1b[K[{'#' * full}{'.' * (width - full)}] {done}/{total} trials, "
                         f"{failed} failed, {done / dt if dt > 0 else 0.0:.2f}/s, ETA {eta}")
        sys.stderr.flush()
        self.shown = True

    def done(self) -> None:
        if self.enabled and self.shown:
            sys.stderr.write("\r\x1b[K")
            sys.stderr.flush()


def _in_main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


def _connect(address: str) -> Any:
    try:
        from distributed import Client
    except ImportError:
        raise CLIError("--scheduler needs dask.distributed: pip install 'dualkin[dask]'") from None
    try:
        return Client(address, timeout="10s")
    except (OSError, TimeoutError, ValueError) as exc:
        text = str(exc).strip().splitlines()
        raise CLIError(f"cannot reach the Dask scheduler at {address}: "
                       f"{text[0] if text else type(exc).__name__}") from None


@dataclass(frozen=True)
class BatchArgs:
    """The options of ``dualkin batch``."""

    inputs: list[str]
    manifest: str | None
    segment: list[str] | None
    reference: list[str] | None
    analysis: AxesOptions
    units: Literal["mm", "m"]
    start: int | None
    stop: int | None
    seed: int
    ext: list[str]
    output: str
    force: bool
    resume: bool
    workers: int | None
    scheduler: str | None
    chunk: int | None
    plots: str | None
    summary: bool
    group_by: str | None


def _cmd_batch(ns: argparse.Namespace) -> int:
    # --reference-frame is each file's frame number (None: the first frame used), found per
    # trial; the analysis' reference_frame (a row) is set from it in the workers
    frame_number = ns.reference_frame
    args = typed(BatchArgs, analysis_options(
        argparse.Namespace(**{**vars(ns), "reference_frame": 0})))
    from .._text import printable
    from ..study.inputs import manifest_columns
    from ..study.run import OUTPUT_FORMATS, BatchInterrupted, batch_axes

    if not args.inputs and not args.manifest:
        for opt, values in (("--segment", args.segment), ("--reference", args.reference),
                            ("--ext", args.ext)):
            for v in values or ():
                if os.path.exists(v) or "/" in v or os.sep in v:
                    raise CLIError(f"no inputs: {v!r} was taken as a {opt} value; put the "
                                   f"inputs before {opt}, or after '--'")
        raise CLIError("give marker files, directories or patterns, or --manifest")
    if args.workers is not None and args.scheduler:
        raise CLIError("--workers and --scheduler exclude each other")
    out = Path(args.output)
    if out.suffix.lower() not in OUTPUT_FORMATS:
        raise CLIError(f"output '{out}': use a {' or '.join(OUTPUT_FORMATS)} file name")
    if out.exists() and not (args.force or args.resume):
        raise CLIError(f"'{out}' exists; use --force to overwrite or --resume to continue it")
    if args.group_by:
        from ..study.columns import COLUMNS

        known = [c for c, (kind, _, _) in COLUMNS.items() if kind == "str"]
        if args.manifest:
            known += manifest_columns(args.manifest)
        if args.group_by not in known:
            raise CLIError(f"--group-by {args.group_by}: no such text column; use one of "
                           f"{', '.join(known)}")
    client = _connect(args.scheduler) if args.scheduler else None
    bar = _Bar()
    t0 = time.perf_counter()
    # Ctrl-C: the command's handler (dualkin._interrupt) would end the process at once; during
    # the batch it raises KeyboardInterrupt instead, so that the table of the trials done is
    # written before the command exits with 130
    previous = signal.getsignal(signal.SIGINT)
    own_sigint = _interrupt.installed() and _in_main_thread()
    if own_sigint:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        table = batch_axes(
            args.inputs, args.segment, args.reference, manifest=args.manifest,
            options=args.analysis, seed=args.seed, units=args.units, start=args.start,
            stop=args.stop, reference_frame=frame_number, extensions=args.ext,
            workers=args.workers, client=client,
            output=out, force=args.force, resume=args.resume, chunk=args.chunk,
            plots=args.plots, progress=bar)
    except BatchInterrupted as exc:
        bar.done()
        t = exc.table
        sys.stderr.write(f"dualkin: interrupted: wrote {len(t)} of {t.meta['runs'][-1]['trials']} "
                         f"trials to {printable(str(out))}; run again with --resume to finish\n")
        return 130
    finally:
        if own_sigint:
            signal.signal(signal.SIGINT, previous)
        bar.done()
        if client is not None:
            client.close()
    dt = time.perf_counter() - t0
    last = table.meta["runs"][-1]
    lines = [
        f"{len(table)} trials: {table.n_ok} ok, {table.n_failed} failed; computed "
        f"{table.computed}, reused {table.reused} (run {last['run']}, "
        + (f"{last['workers']} worker{'s' if last['workers'] != 1 else ''}"
           if last["workers"] is not None else "dask")
        + f", {dt:.1f} s)",
    ]
    if last.get("dropped"):
        lines.append(f"dropped {last['dropped']} rows of the old table whose trials are not "
                     "among the inputs")
    failures = table.failed
    for r in failures[:20]:
        lines.append(f"  failed: {printable(r['file'])}: {r['error']}")
    if len(failures) > 20:
        lines.append(f"  ... and {len(failures) - 20} more (status 'error' in the table)")
    side = " and its metadata " + out.name + ".json" if out.suffix.lower() == ".csv" else ""
    lines.append(f"wrote {printable(str(out))}{side}")
    if args.summary or args.group_by:
        lines.append("summary (directions in each trial's reference frame; outliers: beyond 3 "
                     "robust standard deviations within their group):")
        lines.append(table.summary(args.group_by))
    print("\n".join(lines))
    return 1 if table.n_failed else 0
