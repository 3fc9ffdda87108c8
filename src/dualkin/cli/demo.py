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
    pd.add_argument("--save", action="extend", nargs="*", default=None, metavar="FILE",
                    help="also write the demo's data: the simulated recording as a marker "
                    "file (.c3d, .trc), the forearm's poses relative to the arm (.npy, 4x4); "
                    "--save alone writes the files of the README's examples in the current "
                    f"folder: {', '.join(DEFAULT_SAVES)}")
    pd.add_argument("--force", action="store_true",
                    help="overwrite an existing --plot or --save file")
    pd.set_defaults(func=_cmd_demo)



#: What ``dualkin demo --save`` (without FILE) writes: the inputs of the README's examples.
DEFAULT_SAVES = ("arm.c3d", "arm.trc", "poses.npy", "robot.csv", "camera.csv")
#: The simulated hand-eye stations of ``robot.csv`` and ``camera.csv`` (the README's example).
HANDEYE_STATIONS = 20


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
    save: list[str] | None
    force: bool


def _cmd_demo(ns: argparse.Namespace) -> int:
    args = typed(DemoArgs, ns)
    from .._text import printable
    from ..biomech.demo import ARM_LABELS, FOREARM_LABELS, run_demo

    with output_set(args) as outputs:  # every output checked before any work
        plot: Path | None = None
        if not args.no_plot:
            plot = outputs.add(args.plot if args.plot else _free_name(Path("dualkin-demo.png")),
                               suffixes=(".png",))
            need_module("matplotlib", "the demo's figure", " (or use --no-plot)")
        saves = []
        if args.save is not None and not args.save:  # --save alone: the README's files
            saves = [outputs.add(f) for f in DEFAULT_SAVES]
        elif args.save:
            saves = [outputs.add(f, suffixes=(".c3d", ".trc", ".npy")) for f in args.save]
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
            lines.append(_save(out, run, outputs))
    print("\n".join(lines))
    return 0


def _save(out: Path, run: Any, outputs: Any) -> str:
    """Write one file of the demo's data (its kind from its name); the report's line."""
    from .._text import printable
    from ..io import write_c3d, write_trc
    from ..io.poses import pose_file_bytes

    data = run.demo.markers
    suffix = out.suffix.lower()
    if suffix in (".c3d", ".trc"):
        (write_c3d if suffix == ".c3d" else write_trc)(out, data, outputs=outputs)
        return (f"recording: {printable(str(out))} ({data.n_markers} markers, "
                f"{data.n_frames} frames, {data.units})")
    if suffix == ".npy":
        T = run.rel.poses.as_matrix()
        outputs.write_bytes(out, pose_file_bytes(out, T))
        return (f"poses: {printable(str(out))} ({len(T)} 4x4 poses of the forearm relative to "
                f"the arm, {data.units}; try: dualkin screw {printable(str(out))})")
    # robot.csv / camera.csv: simulated hand-eye stations (eye-in-hand), metres
    from ..estimate.handeye_demo import simulate_hand_eye

    he = simulate_hand_eye(HANDEYE_STATIONS, seed=0)
    robot = out.stem.lower() == "robot"
    poses = (he.robot if robot else he.camera).as_matrix()
    outputs.write_bytes(out, pose_file_bytes(out, poses))
    what = "gripper2base (robot)" if robot else "target2cam (camera)"
    return (f"hand-eye: {printable(str(out))} ({len(poses)} simulated {what} poses, m; try: "
            "dualkin handeye robot.csv camera.csv)")
