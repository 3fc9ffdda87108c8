"""``dualkin demo``: the helical axis of the built-in simulated elbow, against the truth."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ._common import CLIError, check_output, nonnegative_int, number
from .axes import _render_axes


def add_parser(sub: Any) -> None:
    """Register ``dualkin demo``."""
    pd = sub.add_parser("demo", help="the helical axis of a simulated elbow, against the truth")
    pd.add_argument("--plot", default=None,
                    help="figure to save (default: dualkin-demo.png, or -2, -3… if it exists)")
    pd.add_argument("--no-plot", action="store_true", help="do not save a figure")
    pd.add_argument("--seed", type=nonnegative_int, default=0,
                    help="seed of the marker noise (default 0)")
    pd.add_argument("--bootstrap", type=number(int, 2, strict=False), default=30, metavar="N",
                    help="replicates of the parametric bootstrap of the stated error (default "
                    "30, at least 2: the demo compares the recovered axis with it)")
    pd.add_argument("--save", action="extend", nargs="+", default=[], metavar="FILE",
                    help="also write the simulated recording as a marker file (.c3d or .trc; "
                    "one or both), e.g. to try 'dualkin axes' on it")
    pd.add_argument("--force", action="store_true",
                    help="overwrite an existing --plot or --save file")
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
    from ..biomech.demo import ARM_LABELS, FOREARM_LABELS, run_demo
    from ..io import atomic_write_bytes

    plot: Path | None = None
    if not args.no_plot:
        plot = (check_output(args.plot, [], args.force, (".png",)) if args.plot
                else _free_name(Path("dualkin-demo.png")))
    saves = [check_output(f, [], args.force, (".c3d", ".trc")) for f in args.save]
    names = [Path(f).resolve() for f in args.save] + ([plot.resolve()] if plot else [])
    if len(set(names)) < len(names):
        raise CLIError("--save and --plot name the same file twice")
    run = run_demo(seed=args.seed, n_boot=args.bootstrap)
    lines = [run.summary()]
    data = run.demo.markers
    if plot is not None:
        forearm = data.select(list(FOREARM_LABELS))
        arm = data.select(list(ARM_LABELS))
        png = _render_axes(run.axes, run.rel, forearm, run.uncertainty.mean, "mm", False,
                           title="dualkin demo: simulated elbow, forearm relative to the arm",
                           ref=arm)
        atomic_write_bytes(plot, png, force=args.force)
        lines.append(f"plot: {plot}")
    from ..io import write_c3d, write_trc

    for out in saves:
        assert out is not None
        (write_c3d if out.suffix.lower() == ".c3d" else write_trc)(out, data, force=args.force)
        lines.append(f"recording: {out} ({data.n_markers} markers, {data.n_frames} frames, "
                     f"{data.units})")
    print("\n".join(lines))
    return 0
