"""``dualkin screw POSES``: the screw parameters of each 4×4 pose in a file."""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._common import TABLE_SUFFIXES, CLIError, output_set, positive_float, typed


def add_parser(sub: Any) -> None:
    """Register ``dualkin screw``."""
    ps = sub.add_parser(
        "screw", help="screw parameters of each 4x4 pose in a file",
        description="The screw axis of each pose: angle, slide, pitch, direction and the axis "
        "point closest to the origin. Printed as an aligned table on a terminal, as CSV when "
        "the output is piped, or written to a .csv or .json file with -o. Poses with NaN "
        "entries (missing) give rows of NaN and are counted on stderr.",
    )
    ps.add_argument("poses", help="a .npy (T, 4, 4) or .csv/.txt file of 16 (or 12) numbers a row")
    ps.add_argument("-o", "--output", help="write a .csv or .json table instead of printing")
    ps.add_argument("--tol", type=positive_float, default=None,
                    help="orthogonality tolerance (default 1e-6)")
    ps.add_argument("--force", action="store_true", help="overwrite an existing output")
    ps.set_defaults(func=_cmd_screw)


def _screw_columns(screws: Any, first: int = 0) -> dict[str, np.ndarray]:
    d, p = screws.direction, screws.point
    return {
        "index": np.arange(first, first + len(screws)),
        "angle_deg": np.degrees(screws.angle),
        "slide": screws.slide,
        "pitch": screws.pitch,
        "dir_x": d[:, 0], "dir_y": d[:, 1], "dir_z": d[:, 2],
        "point_x": p[:, 0], "point_y": p[:, 1], "point_z": p[:, 2],
        "is_identity": screws.is_identity,
        "is_translation": screws.is_translation,
    }


class _BinaryOut:
    """A binary ``write`` onto a text stream (its buffer when it has one)."""

    def __init__(self, stream: Any) -> None:
        self.stream = stream
        self.buffer = getattr(stream, "buffer", None)

    def write(self, data: bytes) -> int:
        if self.buffer is not None:
            return int(self.buffer.write(data))
        return int(self.stream.write(data.decode("utf-8")))


def _write_screws(fh: Any, R: Any, fmt: Any, meta: dict[str, Any] | None) -> None:
    """Stream the screw table of the poses ``R`` (T,) in chunks (bounded memory)."""
    from ..io.tables import CHUNK_ROWS, TableWriter

    with TableWriter(fh, fmt, meta=meta) as w:
        for lo in range(0, len(R), CHUNK_ROWS):
            w.write(_screw_columns(R[lo: lo + CHUNK_ROWS].screw(), lo))


@dataclass(frozen=True)
class ScrewArgs:
    """The options of ``dualkin screw``."""

    poses: str
    output: str | None
    tol: float | None
    force: bool


def _cmd_screw(ns: argparse.Namespace) -> int:
    args = typed(ScrewArgs, ns)
    from .._text import printable
    from ..errors import NotOrthogonalError
    from ..io import read_poses
    from ..kinematics import Displacement

    with output_set(args, [args.poses]) as outputs:  # checked before any work
        out = outputs.add(args.output, suffixes=TABLE_SUFFIXES)
        T = read_poses(args.poses)
        if len(T) == 0:
            raise CLIError(f"'{printable(args.poses)}' holds no poses")
        try:  # every pose validated before output
            R = Displacement.from_matrix(T, tol=args.tol)
        except NotOrthogonalError as exc:
            raise CLIError(f"'{printable(args.poses)}': {exc}") from None
        n = len(R)
        missing = int(np.count_nonzero(np.isnan(T).any(axis=(-2, -1))))
        del T
        if out is not None:
            meta = {"source": str(args.poses), "poses": n, "missing": missing}
            fmt = "json" if out.suffix.lower() == ".json" else "csv"
            with outputs.open(out) as fh:
                _write_screws(fh, R, fmt, meta)
        else:
            stdout = sys.stdout
            fmt = "text" if stdout.isatty() else "csv"
            stdout.flush()
            _write_screws(_BinaryOut(stdout), R, fmt, None)
            stdout.flush()
    if missing:
        sys.stderr.write(f"dualkin: note: {missing} of {n} poses have NaN entries (missing); "
                         "their rows are NaN\n")
    if out is not None:
        print(f"wrote {n} screws to {printable(str(out))}")
    return 0
