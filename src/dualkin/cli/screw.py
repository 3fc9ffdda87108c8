"""``dualkin screw POSES``: the screw parameters of each 4×4 pose in a file."""

from __future__ import annotations

import argparse
import sys
from typing import Any

import numpy as np

from ._common import check_output, positive_float, write_table


def add_parser(sub: Any) -> None:
    """Register ``dualkin screw``."""
    ps = sub.add_parser("screw", help="screw parameters of each 4x4 pose in a file")
    ps.add_argument("poses", help="a .npy (T, 4, 4) or .csv/.txt file of 16 (or 12) numbers a row")
    ps.add_argument("-o", "--output", help="write a .csv or .json table instead of printing")
    ps.add_argument("--tol", type=positive_float, default=None,
                    help="orthogonality tolerance (default 1e-6)")
    ps.add_argument("--force", action="store_true", help="overwrite an existing output")
    ps.set_defaults(func=_cmd_screw)


def _screw_columns(screws: Any) -> dict[str, np.ndarray]:
    d, p = screws.direction, screws.point
    return {
        "index": np.arange(len(screws)),
        "angle_deg": np.degrees(screws.angle),
        "translation": screws.translation,
        "pitch": screws.pitch,
        "dir_x": d[:, 0], "dir_y": d[:, 1], "dir_z": d[:, 2],
        "point_x": p[:, 0], "point_y": p[:, 1], "point_z": p[:, 2],
        "is_identity": screws.is_identity,
        "is_translation": screws.is_translation,
    }


def _cmd_screw(args: argparse.Namespace) -> int:
    from ..io import read_poses
    from ..kinematics import Displacement

    out = check_output(args.output, [args.poses], args.force)
    T = read_poses(args.poses)
    R = Displacement.from_matrix(T, tol=args.tol)
    s = R.screw()
    cols = _screw_columns(s)
    if out is not None:
        write_table(out, cols, args.force, {"source": str(args.poses), "poses": len(s)})
        print(f"wrote {len(s)} screws to {out}")
    else:
        from ..io.tables import table_text

        sys.stdout.write(table_text(cols, "csv"))
    return 0


