"""``dualkin demo``: the helical axis of the built-in simulated elbow, against the truth."""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ._common import CLIError, need_module, nonnegative_int, number, output_set, typed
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


@dataclass(frozen=True)
class DemoArgs:
    """The options of ``dualkin demo``."""

    plot: str | None
    no_plot: bool
    seed: int
    bootstrap: int
    save: list[str]
    force: bool


def _cmd_demo(ns: argparse.Namespace) -> int:
    args = typed(DemoArgs, ns)
    from .._text import printable
    from ..biomech.demo import ARM_LABELS, FOREARM_LABELS, run_demo
    from ..io import write_c3d, write_trc

    with output_set(args) as outputs:  # every output checked before any work
        plot: Path | None = None
        if not args.no_plot:
            plot = outputs.add(args.plot if args.plot else _free_name(Path("dualkin-demo.png")),
                               suffixes=(".png",))
            need_module("matplotlib", "the demo's figure", " (or use --no-plot)")
        saves = [outputs.add(f, suffixes=(".c3d", ".trc")) for f in args.save]
        run = run_demo(seed=args.seed, n_boot=args.bootstrap)
        lines = [run.summary()]
        data = run.demo.markers
        if plot is not None:
            forearm = data.select(list(FOREARM_LABELS))
            arm = data.select(list(ARM_LABELS))
            png = _render_axes(run.axes, run.rel, forearm, run.uncertainty.mean, "mm", False,
                               title="dualkin demo: simulated elbow, forearm relative to the arm",
                               ref=arm, true_axis=run.demo.axis_in_lab(run.rel.reference_frame))
            outputs.write_bytes(plot, png)
            lines.append(f"plot: {printable(str(plot))}")
        for out in saves:
            assert out is not None
            writer = write_c3d if out.suffix.lower() == ".c3d" else write_trc
            writer(out, data, outputs=outputs)
            lines.append(f"recording: {printable(str(out))} ({data.n_markers} markers, "
                         f"{data.n_frames} frames, {data.units})")
    print("\n".join(lines))
    return 0
