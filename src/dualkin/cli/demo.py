"""``dualkin demo``: the helical axis of the built-in simulated elbow, against the truth."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from ._common import CLIError, bootstrap_count, check_output, fmt_vec, nonnegative_int
from .axes import _render_axes


def add_parser(sub: Any) -> None:
    """Register ``dualkin demo``."""
    pd = sub.add_parser("demo", help="the helical axis of a simulated elbow, against the truth")
    pd.add_argument("--plot", default=None,
                    help="figure to save (default: dualkin-demo.png, or -2, -3… if it exists)")
    pd.add_argument("--no-plot", action="store_true", help="do not save a figure")
    pd.add_argument("--seed", type=nonnegative_int, default=0,
                    help="seed of the marker noise (default 0)")
    pd.add_argument("--bootstrap", type=bootstrap_count, default=30, metavar="N",
                    help="replicates of the parametric bootstrap of the error (default 30)")
    pd.add_argument("--force", action="store_true", help="overwrite an existing --plot file")
    pd.set_defaults(func=_cmd_demo)



def _free_name(path: Path) -> Path:
    if not path.exists():
        return path
    for i in range(2, 1000):
        cand = path.with_name(f"{path.stem}-{i}{path.suffix}")
        if not cand.exists():
            return cand
    raise CLIError(f"no free file name like '{path}'")


def _cmd_demo(args: argparse.Namespace) -> int:
    from ..biomech import finite_helical_axes, mean_axis_uncertainty, segment_poses
    from ..biomech.demo import ARM_LABELS, FOREARM_LABELS, simulate_joint
    from ..io import atomic_write_bytes

    plot: Path | None = None
    if not args.no_plot:
        plot = (check_output(args.plot, [], args.force, (".png",)) if args.plot
                else _free_name(Path("dualkin-demo.png")))
    demo = simulate_joint(seed=args.seed)
    data = demo.markers
    seg, ref = data.select(list(FOREARM_LABELS)), data.select(list(ARM_LABELS))
    rel = segment_poses(seg, ref)
    axes = finite_helical_axes(rel, mode="reference", min_angle=float(np.radians(10.0)),
                               times=data.times)
    unc = mean_axis_uncertainty(seg, ref, n_boot=args.bootstrap, seed=args.seed + 1,
                                mode="reference", min_angle=float(np.radians(10.0)))
    mean = unc.mean  # the inverse-variance weighted mean axis of these same axes
    k0 = rel.reference_frame
    true_dir, true_pt = demo.axis_in_lab(k0)
    direction = mean.direction * (1.0 if float(mean.direction @ true_dir) >= 0 else -1.0)
    dir_err = float(np.degrees(np.arccos(np.clip(abs(mean.direction @ true_dir), -1, 1))))
    pos_err = float(mean.distance_to(true_pt))
    per_axis_dir = float(np.degrees(np.nanmedian(axes.direction_error[axes.valid])))
    per_axis_pos = float(np.nanmedian(axes.position_error[axes.valid]))
    n_valid = int(np.count_nonzero(axes.valid))
    stated_dir = unc.direction_95_deg
    stated_pos = unc.position_95
    gap = demo.gap
    gap_txt = f"a gap in {gap[2]} frames {gap[0]}–{gap[1] - 1}" if gap else "no gap"
    pitch = axes.pitch[axes.valid]
    lines = [
        "dualkin demo: the elbow of a simulated arm (built-in data, no file read)",
        f"  {data.n_frames} frames at {data.rate:g} Hz; arm {', '.join(ref.labels)}; forearm "
        f"{', '.join(seg.labels)}; marker noise {demo.noise_mm} mm; {gap_txt}",
        f"  finite helical axes from frame {k0}, >= 10 deg: {n_valid} valid of {len(axes)}, "
        f"{int(np.count_nonzero(axes.gap))} touching the gap (reported, not filled)",
        f"coordinates: the laboratory's with the arm as at frame {k0}, mm; points: the "
        "true hinge point and its nearest point on the recovered axis",
        f"  true axis       direction {fmt_vec(true_dir)}  point "
        f"{fmt_vec(true_pt, 2)}  pitch {demo.pitch:.3g} mm/rad",
        f"  recovered axis  direction {fmt_vec(direction)}  point "
        f"{fmt_vec(_nearest_on_line(mean.point, mean.direction, true_pt), 2)}  "
        f"pitch {np.nanmedian(pitch):.3g} "
        f"mm/rad (per-axis scatter {_iqr(pitch):.2g} mm/rad IQR: the slide is near the noise)",
        f"  error           direction {dir_err:.3f} deg, position {pos_err:.3f} mm",
        f"  stated error    direction {stated_dir:.3f} deg, position {stated_pos:.3f} mm "
        f"(95 % bound of the mean axis, parametric bootstrap of {unc.n} replicates)",
        f"  one axis        direction {per_axis_dir:.3f} deg, position {per_axis_pos:.3f} mm "
        "(median first-order error, Woltring et al. 1985)",
        f"  dispersion      {mean.angular_spread_deg:.3f} deg, {mean.distance_spread:.3f} mm (RMS)",
        "  verdict         " + ("recovered axis within the stated error"
                                if dir_err <= stated_dir and pos_err <= stated_pos
                                else "recovered axis OUTSIDE the stated error"),
    ]
    if plot is not None:
        png = _render_axes(axes, rel, seg, mean, "mm", False,
                           title="dualkin demo: simulated elbow, forearm relative to the arm")
        atomic_write_bytes(plot, png, force=args.force)
        lines.append(f"plot: {plot}")
    print("\n".join(lines))
    return 0


def _iqr(x: np.ndarray) -> float:
    x = x[np.isfinite(x)]
    if not x.size:
        return float("nan")
    q1, q3 = np.percentile(x, [25, 75])
    return float(q3 - q1)


def _nearest_on_line(point: np.ndarray, direction: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The point of the line (point, direction) nearest to x."""
    u = direction / np.linalg.norm(direction)
    out: np.ndarray = point + float((x - point) @ u) * u
    return out


