"""The ``dualkin`` command: argparse subcommands over the library (no maths in here).

``dualkin info FILE``, ``dualkin axes FILE --segment P --reference P``,
``dualkin screw POSES``, ``dualkin handeye ROBOT CAMERA``, ``dualkin demo``.  Errors print
one line on stderr and exit with status 2 (bad input) or 1 (anything unexpected); outputs
are written atomically and never overwrite a file without ``--force``.

One module per subcommand; each registers its parser with ``add_parser(sub)``.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from . import axes, demo, handeye, info, screw
from ._common import EXIT_BAD_INPUT, EXIT_FAILURE, CLIError, Parser

__all__ = ["build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``dualkin`` command."""
    from .. import __version__

    p = Parser(prog="dualkin", description="Screw axes and helical axes of rigid-body motion.")
    p.add_argument("--version", action="version", version=f"dualkin {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=Parser)

    for command in (info, screw, axes, handeye, demo):
        command.add_parser(sub)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``dualkin`` command; returns the exit status."""
    from ..errors import DualkinError

    parser = build_parser()
    try:
        args = parser.parse_args(list(argv) if argv is not None else None)
    except SystemExit as exc:  # --help, --version and usage errors: return the status
        return int(exc.code) if isinstance(exc.code, int) else EXIT_BAD_INPUT
    try:
        return int(args.func(args))
    except BrokenPipeError:  # e.g. `dualkin info f.c3d | head`: the reader left; stay quiet
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        return EXIT_FAILURE
    except (CLIError, DualkinError, ValueError, OSError, ImportError) as exc:
        msg = str(exc).strip().splitlines()
        text = msg[0] if msg else type(exc).__name__
        sys.stderr.write(f"dualkin: error: {text}\n")
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        sys.stderr.write("dualkin: interrupted\n")
        return 130
    except Exception as exc:  # a bug: still one line, but say so
        sys.stderr.write(f"dualkin: internal error: {type(exc).__name__}: {exc}\n")
        if os.environ.get("DUALKIN_DEBUG"):
            raise
        return EXIT_FAILURE
