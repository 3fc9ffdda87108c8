"""``dualkin axes FILE --segment P --reference P``: helical axes of a segment, per frame."""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..biomech.trial import AxesOptions
from ._common import (
    EXIT_FAILURE,
    TABLE_SUFFIXES,
    Progress,
    bootstrap_count,
    need_module,
    nonnegative_float,
    nonnegative_int,
    number,
    output_set,
    positive_float,
    typed,
    write_table,
)

#: The options of the analysis (AxesOptions' fields), gathered by :func:`analysis_options`.
ANALYSIS_OPTIONS = ("kind", "mode", "min_angle", "max_step", "min_speed", "smoothing",
                    "reference_frame", "sigma", "robust", "bootstrap")


class _DeprecatedMethod(argparse.Action):
    """``--method`` (dualkin 0.1): the old name of ``--kind``, with a one-line note."""

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: Any, option_string: str | None = None) -> None:
        sys.stderr.write("dualkin: note: --method is deprecated (it goes in the next release); "
                         "use --kind\n")
        setattr(namespace, self.dest, values)


def analysis_options(ns: argparse.Namespace) -> argparse.Namespace:
    """The namespace with the options of the analysis gathered into one ``analysis``
    (:class:`~dualkin.biomech.trial.AxesOptions`; degrees and deg/s made radians)."""
    d = dict(vars(ns))
    a = {k: d.pop(k) for k in ANALYSIS_OPTIONS}
    d["analysis"] = AxesOptions(
        kind=a["kind"], mode=a["mode"], min_angle=float(np.radians(a["min_angle"])),
        max_step=a["max_step"], min_speed=float(np.radians(a["min_speed"])),
        smoothing=a["smoothing"] or None, reference_frame=a["reference_frame"],
        sigma=a["sigma"], robust=a["robust"], bootstrap=a["bootstrap"])
    return argparse.Namespace(**d)


#: ``dualkin axes`` and ``batch`` count frames as the file does (what Nexus and QTM show).
FRAME_HELP = {
    "reference_frame_help": "frame the poses are relative to, as numbered in the file (what "
    "Nexus and QTM show; default the first frame used; if a marker is missing there, the next "
    "complete frame, as the report says)",
    "start_help": "first frame to use, as numbered in the file (default the first)",
    "stop_help": "last frame to use, as numbered in the file (included; default the last)",
}


def add_analysis_options(p: argparse.ArgumentParser,
                         reference_frame_help: str = FRAME_HELP["reference_frame_help"],
                         start_help: str = FRAME_HELP["start_help"],
                         stop_help: str = FRAME_HELP["stop_help"],
                         reference_default: int | None = None) -> None:
    """The options of the helical-axis analysis shared by ``dualkin axes`` and ``batch``."""
    p.add_argument("--kind", choices=("fha", "isa"), default="fha",
                   help="finite helical axes (default) or instantaneous screw axes")
    p.add_argument("--method", choices=("fha", "isa"), dest="kind", action=_DeprecatedMethod,
                   help="deprecated name of --kind")
    p.add_argument("--mode", choices=("reference", "step"), default="reference",
                   help="fha: each frame relative to the reference frame (default), or frame "
                   "pairs at least --min-angle apart")
    p.add_argument("--min-angle", type=nonnegative_float, default=5.0, metavar="DEG",
                   help="fha: smallest rotation for a meaningful axis (default 5 degrees)")
    p.add_argument("--max-step", type=number(int, 1, strict=False), default=None,
                   metavar="FRAMES",
                   help="fha --mode step: largest frame step searched (default: no limit)")
    p.add_argument("--min-speed", type=nonnegative_float, default=30.0, metavar="DEG_PER_S",
                   help="isa: smallest angular speed for a meaningful axis (default 30 deg/s)")
    p.add_argument("--smoothing", type=nonnegative_float, default=6.0, metavar="HZ",
                   help="isa: cutoff frequency of the twist smoother (default 6 Hz, a common "
                   "choice for human movement; 0: plain central differences)")
    p.add_argument("--reference-frame", type=int, default=reference_default, metavar="K",
                   help=reference_frame_help)
    p.add_argument("--start", type=int, default=None, metavar="FRAME", help=start_help)
    p.add_argument("--stop", type=int, default=None, metavar="FRAME", help=stop_help)


def add_parser(sub: Any) -> None:
    """Register ``dualkin axes``."""
    pa = sub.add_parser(
        "axes", help="helical axes of a segment relative to a reference segment, per frame",
        description="Finite (fha) or instantaneous (isa) helical axes of the segment's marker "
        "cluster relative to the reference segment's, per frame, with their first-order errors, "
        "the mean axis of the trial, its dispersion and its uncertainty. Axes are expressed in "
        "the reference segment's frame, with the laboratory's coordinates at the reference "
        "frame. Frames with marker gaps are reported, never filled. The table has a row per "
        "axis; its frame column numbers the frames as the file does (like --start, --stop and "
        "--reference-frame: what Nexus and QTM show), "
        "and the fit residual of each cluster per frame, with frames beyond 5 x its median "
        "flagged (residual_flag). All outputs are written together at the end, or none.",
        epilog="example: dualkin axes trial.c3d --segment 'ForearmR*' --reference 'ArmR*' "
        "--min-angle 10 -o elbow.csv --plot elbow.png. Exit status: 0; 1 when no axis is "
        "valid (the report and the outputs are written, and stderr says why); 2 for bad input.",
    )
    pa.add_argument("file", help="a .c3d, .trc or Vicon .csv marker file")
    pa.add_argument("--segment", required=True, nargs="+", metavar="PATTERN",
                    help="labels or globs of the moving segment's markers, e.g. 'ForearmR*' "
                    "(case-sensitive; a pattern that matches no label exactly is matched "
                    "ignoring case, and the report says so)")
    pa.add_argument("--reference", nargs="+", metavar="PATTERN",
                    help="labels or globs of the reference segment's markers (default: the "
                    "lab); matched like --segment")
    add_analysis_options(pa)
    pa.add_argument("--units", choices=("mm", "m"), default=None,
                    help="length units of the results (default: the file's)")
    pa.add_argument("--sigma", type=positive_float, default=None,
                    help="marker noise per coordinate, in the result units (default: estimated "
                    "from the fits); it sets the per-axis errors and the marker precision, and "
                    "a value more than 10x off what the fits show is an error")
    pa.add_argument("--robust", action="store_true",
                    help="leave outlying axes (beyond 3 robust standard deviations from the "
                    "mean axis, e.g. marker swaps) out of the mean axis; they are counted and "
                    "flagged in the table")
    pa.add_argument("--bootstrap", type=bootstrap_count, default=20, metavar="N",
                    help="replicates of the parametric bootstrap of the mean axis' uncertainty "
                    "(default 20; 0 to skip)")
    pa.add_argument("--seed", type=nonnegative_int, default=0,
                    help="seed of the bootstrap (default 0); dualkin batch gives each trial "
                    "its own (its seed column), so --seed SEED reproduces a batch row")
    pa.add_argument("-o", "--output", help="write the per-frame table (.csv or .json)")
    pa.add_argument("--plot", action="append", default=[], metavar="FILE",
                    help="save a figure of the markers, axes and angles: a .png, or an "
                    "interactive, self-contained .html page (needs plotly); repeat to write "
                    "several (--plot a.png --plot a.html)")
    pa.add_argument("--force", action="store_true", help="overwrite existing outputs")
    pa.set_defaults(func=_cmd_axes)



@dataclass(frozen=True)
class AxesArgs:
    """The options of ``dualkin axes``."""

    file: str
    segment: list[str]
    reference: list[str] | None
    analysis: AxesOptions
    units: str | None
    start: int | None
    stop: int | None
    seed: int
    output: str | None
    plot: list[str]
    force: bool


def _cmd_axes(ns: argparse.Namespace) -> int:
    frame_number = ns.reference_frame  # the file's number (None: the first frame used)
    ns = argparse.Namespace(**{**vars(ns), "reference_frame": 0})  # its row, found below
    args = typed(AxesArgs, analysis_options(ns))
    from .._text import printable
    from ..biomech.trial import analyse_axes, select_frames
    from ..io import read_markers

    with output_set(args, [args.file]) as outputs:  # every output checked before any work
        out = outputs.add(args.output, suffixes=TABLE_SUFFIXES)
        plots = [outputs.add(p, suffixes=(".png", ".html")) for p in args.plot]
        for plot in plots:
            assert plot is not None
            html = plot.suffix.lower() == ".html"
            need_module("plotly" if html else "matplotlib", f"--plot {plot.suffix.lower()}")
        progress = Progress()
        progress(f"reading {printable(args.file)}")
        data = read_markers(args.file, units=args.units)
        data, reference_row = select_frames(data, args.start, args.stop, frame_number)
        res = analyse_axes(data, args.segment, args.reference,
                           options=replace(args.analysis, reference_frame=reference_row),
                           seed=args.seed, progress=progress)
        progress.done()
        if res.source == "(in memory)":
            object.__setattr__(res, "source", str(args.file))
        lines = [res.summary()]
        for plot in plots:
            assert plot is not None
            progress("drawing")
            ref = " ".join(args.reference) if args.reference else "the lab"
            png = _render_axes(res.axes, res.rel, res.segment, res.mean, res.units,
                               res.kind == "isa",
                               title=printable(f"{Path(args.file).name}: "
                                               f"{' '.join(args.segment)} relative to {ref}"),
                               ref=res.reference, html=plot.suffix.lower() == ".html")
            progress.done()
            outputs.write_bytes(plot, png)
        if out is not None:
            meta = res.meta()
            meta["source"] = str(args.file)
            write_table(out, res.columns(), meta=meta, outputs=outputs)
    # leaving the block committed the outputs: all are in place
    lines += [f"wrote {printable(str(p))}" for p in (out, *plots) if p is not None]
    print("\n".join(lines))
    if res.mean is None:  # the outputs are written (they show why), but there is no result
        why = printable(no_axis_reason(res, args.analysis))
        sys.stderr.write(f"dualkin: no valid axis: {why}\n")
        return EXIT_FAILURE
    return 0


def no_axis_reason(res: Any, opts: AxesOptions) -> str:
    """Why no axis of the analysis is valid, in terms of the options."""
    rel, axes = res.rel, res.axes
    min_angle, min_speed = float(np.degrees(opts.min_angle)), float(np.degrees(opts.min_speed))
    posed = np.asarray(rel.valid, dtype=bool)
    if int(np.count_nonzero(posed)) < 2:
        return "fewer than two frames have a pose (markers missing: see dualkin info)"
    if res.kind == "isa":
        speed = np.degrees(np.asarray(axes.angular_speed, dtype=np.float64))
        top = float(np.nanmax(speed)) if np.isfinite(speed).any() else float("nan")
        if not np.isfinite(top) or top < min_speed:
            return (f"the angular speed never reaches --min-speed {min_speed:.6g} deg/s "
                    f"(largest {top:.3g} deg/s)")
    else:
        angle = np.degrees(np.asarray(axes.angle, dtype=np.float64))
        top = float(np.nanmax(angle)) if np.isfinite(angle).any() else float("nan")
        what = ("the rotation from the reference pose" if opts.mode == "reference"
                else "no frame pair's rotation")
        if not np.isfinite(top) or top < min_angle:
            return (f"{what} never reaches --min-angle {min_angle:.6g} deg (largest "
                    f"{top:.3g} deg)")
    return "every frame with enough rotation has a marker gap or no pose"


def _render_axes(axes: Any, rel: Any, seg: Any, mean: Any, units: str, isa: bool,
                 title: str, ref: Any = None, html: bool = False,
                 true_axis: Any = None) -> bytes:
    """The PNG (or the interactive HTML page) of the helical-axes figure, in memory."""
    from ..plot import axes_figure, axes_html, figure_png

    if html:
        return axes_html(axes, rel, seg, ref, mean=mean, title=title, units=units,
                         true_axis=true_axis).encode()
    return figure_png(axes_figure(axes, rel, seg, ref, mean=mean, title=title, units=units,
                                  true_axis=true_axis))
