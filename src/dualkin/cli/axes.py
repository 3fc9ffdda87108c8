"""``dualkin axes FILE --segment P --reference P``: helical axes of a segment, per frame."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from ._common import (
    CLIError,
    Progress,
    bootstrap_count,
    check_output,
    fmt_vec,
    nonnegative_float,
    number,
    positive_float,
    select_markers,
    write_table,
)


def add_parser(sub: Any) -> None:
    """Register ``dualkin axes``."""
    pa = sub.add_parser(
        "axes", help="helical axes of a segment relative to a reference segment, per frame",
        description="Finite (fha) or instantaneous (isa) helical axes of the segment's marker "
        "cluster relative to the reference segment's, per frame, with their first-order errors, "
        "the mean axis of the trial, its dispersion and its uncertainty. Axes are expressed in "
        "the reference segment's frame, with the laboratory's coordinates at the reference "
        "frame. Frames with marker gaps are reported, never filled.",
        epilog="example: dualkin axes trial.c3d --segment 'ForearmR*' --reference 'ArmR*' "
        "--min-angle 10 -o elbow.csv --plot elbow.png",
    )
    pa.add_argument("file", help="a .c3d, .trc or Vicon .csv marker file")
    pa.add_argument("--segment", required=True, nargs="+", metavar="PATTERN",
                    help="labels or globs of the moving segment's markers, e.g. 'ForearmR*'")
    pa.add_argument("--reference", nargs="+", metavar="PATTERN",
                    help="labels or globs of the reference segment's markers (default: the lab)")
    pa.add_argument("--method", choices=("fha", "isa"), default="fha",
                    help="finite helical axes (default) or instantaneous screw axes")
    pa.add_argument("--mode", choices=("reference", "step"), default="reference",
                    help="fha: each frame relative to the reference frame (default), or frame "
                    "pairs at least --min-angle apart")
    pa.add_argument("--min-angle", type=nonnegative_float, default=5.0, metavar="DEG",
                    help="fha: smallest rotation for a meaningful axis (default 5 degrees)")
    pa.add_argument("--max-step", type=number(int, 1, strict=False), default=None,
                    metavar="FRAMES",
                    help="fha --mode step: largest frame step searched (default: no limit)")
    pa.add_argument("--min-speed", type=nonnegative_float, default=30.0, metavar="DEG_PER_S",
                    help="isa: smallest angular speed for a meaningful axis (default 30 deg/s)")
    pa.add_argument("--smoothing", type=nonnegative_float, default=6.0, metavar="HZ",
                    help="isa: cutoff frequency of the twist smoother (default 6 Hz, a common "
                    "choice for human movement; 0: plain central differences)")
    pa.add_argument("--reference-frame", type=int, default=0, metavar="K",
                    help="frame (0-based, after --start) the poses are relative to (default 0)")
    pa.add_argument("--units", choices=("mm", "m"), default=None,
                    help="length units of the results (default: the file's)")
    pa.add_argument("--start", type=int, default=None, help="first frame to use (0-based)")
    pa.add_argument("--stop", type=int, default=None, help="frame to stop before (0-based)")
    pa.add_argument("--sigma", type=positive_float, default=None,
                    help="marker noise per coordinate, in the result units (default: estimated "
                    "from the fits)")
    pa.add_argument("--robust", action="store_true",
                    help="leave outlying axes (beyond 3 robust standard deviations from the "
                    "mean axis, e.g. marker swaps) out of the mean axis; they are counted and "
                    "flagged in the table")
    pa.add_argument("--bootstrap", type=bootstrap_count, default=20, metavar="N",
                    help="replicates of the parametric bootstrap of the mean axis' uncertainty "
                    "(default 20; 0 to skip)")
    pa.add_argument("-o", "--output", help="write the per-frame table (.csv or .json)")
    pa.add_argument("--plot", help="save a figure (.png) of the markers, axes and angles")
    pa.add_argument("--force", action="store_true", help="overwrite existing outputs")
    pa.set_defaults(func=_cmd_axes)



def _axes_columns(axes: Any, isa: bool, mean: Any = None) -> dict[str, np.ndarray]:
    d, p = axes.direction, axes.point
    cols: dict[str, np.ndarray] = {
        "frame": np.asarray(axes.end),
        "start_frame": np.asarray(axes.start),
        "time": np.asarray(axes.times),
    }
    if isa:
        cols["angular_speed_deg_s"] = np.degrees(axes.angular_speed)
        cols["sliding_speed"] = np.asarray(axes.sliding_speed)
    else:
        cols["angle_deg"] = np.degrees(axes.angle)
        cols["translation"] = np.asarray(axes.translation)
    cols.update({
        "pitch": axes.pitch,
        "dir_x": d[:, 0], "dir_y": d[:, 1], "dir_z": d[:, 2],
        "point_x": p[:, 0], "point_y": p[:, 1], "point_z": p[:, 2],
        "dir_error_deg": np.degrees(axes.direction_error),
        "pos_error": np.asarray(axes.position_error),
        "valid": np.asarray(axes.valid),
        ("slow" if isa else "small_angle"): np.asarray(axes.slow if isa else axes.small_angle),
        "gap": np.asarray(axes.gap),
        "outlier": (np.zeros(len(axes), dtype=bool) if mean is None or mean.outliers is None
                    else np.asarray(mean.outliers)),
    })
    return cols


def _mean_report(mean: Any, units: str, frame: int) -> list[str]:
    return [
        f"mean axis (coordinates of the reference segment at frame {frame}, {units}):",
        f"  direction        {fmt_vec(mean.direction)}",
        f"  point            {fmt_vec(mean.point, 5 if units == 'm' else 2)} "
        "(waist of the axis bundle)",
        f"  angular spread   {mean.angular_spread_deg:.2f} deg (weighted RMS over {mean.n} axes)",
        f"  distance spread  {mean.distance_spread:.3g} {units} (RMS)",
    ]


def _cmd_axes(args: argparse.Namespace) -> int:
    from ..biomech import (
        finite_helical_axes,
        instantaneous_helical_axes,
        inverse_variance_weights,
        mean_axis_uncertainty,
        segment_poses,
    )
    from ..io import atomic_write_bytes, read_markers

    out = check_output(args.output, [args.file], args.force)
    plot = check_output(args.plot, [args.file], args.force, (".png",))
    progress = Progress()
    progress(f"reading {args.file}")
    data = read_markers(args.file, units=args.units)
    if args.start is not None or args.stop is not None:
        data = data.frames(args.start, args.stop)
    if data.n_frames < 2:
        raise CLIError(f"'{args.file}': {data.n_frames} frame(s) selected; need at least 2")
    notes: list[str] = []
    seg = select_markers(data, args.segment, "--segment", notes)
    ref = select_markers(data, args.reference, "--reference", notes) if args.reference else None
    if ref is not None and set(seg.labels) & set(ref.labels):
        shared = ", ".join(sorted(set(seg.labels) & set(ref.labels)))
        raise CLIError(f"--segment and --reference share markers: {shared}")
    progress(f"fitting {data.n_frames} poses")
    rel = segment_poses(seg, ref, reference_frame=args.reference_frame)
    progress("computing helical axes")
    isa = args.method == "isa"
    axes: Any
    if isa:
        smoothing = args.smoothing or None  # 0 means no smoothing
        axes = instantaneous_helical_axes(
            rel, times=data.times, smoothing=smoothing,
            min_speed=float(np.radians(args.min_speed)), sigma=args.sigma,
        )
    else:
        axes = finite_helical_axes(
            rel, mode=args.mode, min_angle=float(np.radians(args.min_angle)),
            max_step=args.max_step, times=data.times, sigma=args.sigma,
        )
    n_valid = int(np.count_nonzero(axes.valid))
    progress.done()
    units = data.units
    bootstrap_meta: dict[str, Any] | None = None
    what = "instantaneous screw axes" if isa else f"finite helical axes (mode {args.mode})"
    lines = [
        f"{data.source or args.file}: {data.n_frames} frames at {data.rate:g} Hz, units {units}",
        f"segment:   {', '.join(seg.labels)}",
        f"reference: {', '.join(ref.labels) if ref is not None else '(laboratory)'}",
        *notes,
        f"{what}: {n_valid} of {len(axes)} frames valid; "
        f"{int(np.count_nonzero(axes.gap))} frames with marker gaps (not filled); "
        f"{int(np.count_nonzero(~rel.valid))} frames without a pose",
    ]
    if n_valid:
        mean = axes.mean(weights=inverse_variance_weights(axes), robust=args.robust)
        lines += _mean_report(mean, units, rel.reference_frame)
        if args.robust:
            n_out = int(np.count_nonzero(mean.outliers))
            lines.append(f"  outliers         {n_out} axes left out (beyond 3 robust standard "
                         "deviations)")
        if isa:
            sp = np.degrees(axes.angular_speed[axes.valid])
            lines.append(f"  angular speed    {np.median(sp):.1f} deg/s median, "
                         f"{np.max(sp):.1f} max")
        else:
            ang = np.degrees(axes.angle[axes.valid])
            lines.append(f"  angle            {np.min(ang):.1f} to {np.max(ang):.1f} deg")
        pitch = axes.pitch[axes.valid]
        pitch = pitch[np.isfinite(pitch)]
        if pitch.size:
            lines.append(f"  pitch            {np.median(pitch):.3g} {units}/rad (median)")
        err = np.degrees(axes.direction_error[axes.valid])
        if np.isfinite(err).any():
            lines.append(f"  expected error   {np.nanmedian(err):.2f} deg per axis (median, "
                         f"marker noise {axes.sigma[0]:.2g}/{axes.sigma[1]:.2g} {units})")
        if args.bootstrap:
            progress(f"bootstrap ({args.bootstrap} replicates)")
            kw: dict[str, Any] = (
                {"smoothing": args.smoothing or None,
                 "min_speed": float(np.radians(args.min_speed))}
                if isa else {"mode": args.mode, "min_angle": float(np.radians(args.min_angle)),
                             "max_step": args.max_step}
            )
            try:
                unc = mean_axis_uncertainty(
                    seg, ref, method=args.method, n_boot=args.bootstrap, sigma=args.sigma,
                    reference_frame=args.reference_frame, times=data.times,
                    robust=args.robust, **kw)
            except ValueError as exc:
                lines.append(f"  uncertainty      not available ({exc})")
                unc = None
            progress.done()
            if unc is not None:
                lines.append(
                    f"  uncertainty      direction {unc.direction_rms_deg:.2f} deg RMS "
                    f"(95 %: {unc.direction_95_deg:.2f}), position {unc.position_rms:.3g} {units} "
                    f"RMS (95 %: {unc.position_95:.3g}) from marker noise; parametric bootstrap, "
                    f"{unc.n} replicates"
                )
                bootstrap_meta = {"direction_rms_deg": unc.direction_rms_deg,
                                  "direction_95_deg": unc.direction_95_deg,
                                  "position_rms": unc.position_rms,
                                  "position_95": unc.position_95, "replicates": unc.n}
    else:
        lines.append("no valid axis: the rotation never reaches the minimum angle or speed "
                     "(try a smaller --min-angle / --min-speed)")
        mean = None
    png = None
    if plot is not None:  # render before writing anything: a failure leaves no output
        progress("drawing")
        png = _render_axes(axes, rel, seg, mean, units, isa,
                           title=f"{Path(args.file).name}: {' '.join(args.segment)} relative to "
                           f"{' '.join(args.reference) if args.reference else 'the lab'}")
        progress.done()
    if out is not None:
        meta = {"source": str(args.file), "units": units, "method": args.method,
                "segment": list(seg.labels),
                "reference": list(ref.labels) if ref is not None else None,
                "reference_frame": rel.reference_frame}
        if mean is not None:
            meta["mean_axis"] = {"direction": mean.direction.tolist(),
                                 "point": mean.point.tolist(),
                                 "angular_spread_deg": mean.angular_spread_deg,
                                 "distance_spread": mean.distance_spread, "n": mean.n,
                                 "robust": bool(args.robust),
                                 "uncertainty": bootstrap_meta}
        write_table(out, _axes_columns(axes, isa, mean), args.force, meta)
        lines.append(f"wrote {out}")
    if plot is not None and png is not None:
        atomic_write_bytes(plot, png, force=args.force)
        lines.append(f"wrote {plot}")
    print("\n".join(lines))
    return 0


def _markers_in_reference(rel: Any, seg: Any) -> np.ndarray:
    """Segment marker trajectories in the reference segment's frame at the reference frame."""
    pts = np.asarray(seg.points)
    if rel.reference is None:
        return pts
    P = rel.reference.displacement
    out: np.ndarray = P.inv()[:, None].apply(pts)
    return out


def _render_axes(axes: Any, rel: Any, seg: Any, mean: Any, units: str, isa: bool,
                 title: str) -> bytes:
    """The PNG of the helical-axes figure (rendered in memory)."""
    from ..plot import figure_png, helical_axes_figure

    markers = _markers_in_reference(rel, seg)
    if isa:
        angle = np.degrees(axes.angular_speed)
        label = "angular speed [deg/s]"
        translation = None
    else:
        angle = np.degrees(axes.angle)
        label = "angle [deg]"
        translation = axes.translation
    # draw each axis around its point nearest the mean axis, so the bundle overlays it
    points = axes.point if mean is None else axes.closest_points(mean.point)
    fig = helical_axes_figure(
        times=axes.times, angle=angle, directions=axes.direction, points=points,
        markers=markers, pitch=axes.pitch, translation=translation, valid=axes.valid,
        gap=axes.gap,
        mean_direction=None if mean is None else mean.direction,
        mean_point=None if mean is None else mean.point,
        title=title, units=units, angle_label=label,
    )
    return figure_png(fig)


