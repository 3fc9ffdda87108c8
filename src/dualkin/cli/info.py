"""``dualkin info FILE``: markers, rate, frames, units and gaps of a marker file."""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from typing import Any

from ._common import typed


def add_parser(sub: Any) -> None:
    """Register ``dualkin info``."""
    pi = sub.add_parser("info", help="markers, rate, frames, units and gaps of a marker file")
    pi.add_argument("file", help="a .c3d, .trc or Vicon .csv marker file")
    pi.set_defaults(func=_cmd_info)


@dataclass(frozen=True)
class InfoArgs:
    """The options of ``dualkin info``."""

    file: str


def _cmd_info(ns: argparse.Namespace) -> int:
    args = typed(InfoArgs, ns)
    from ..io import read_markers

    data = read_markers(args.file)
    print(data.summary())
    return 0


