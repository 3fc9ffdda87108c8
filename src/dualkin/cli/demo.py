"""``dualkin demo``: the helical axis of the built-in simulated elbow, against the truth."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ._common import CLIError, bootstrap_count, check_output, nonnegative_int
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
    from ..biomech.demo import FOREARM_LABELS, run_demo
    from ..io import atomic_write_bytes

    plot: Path | None = None
    if not args.no_plot:
        plot = (check_output(args.plot, [], args.force, (".png",)) if args.plot
                else _free_name(Path("dualkin-demo.png")))
    run = run_demo(seed=args.seed, n_boot=args.bootstrap)
    lines = [run.summary()]
    if plot is not None:
        forearm = run.demo.markers.select(list(FOREARM_LABELS))
        png = _render_axes(run.axes, run.rel, forearm, run.uncertainty.mean, "mm", False,
                           title="dualkin demo: simulated elbow, forearm relative to the arm")
        atomic_write_bytes(plot, png, force=args.force)
        lines.append(f"plot: {plot}")
    print("\n".join(lines))
    return 0
