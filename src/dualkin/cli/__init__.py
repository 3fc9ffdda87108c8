"""The ``dualkin`` command: argparse subcommands over the library (no maths in here).

``dualkin info FILE``, ``dualkin axes FILE --segment P --reference P``,
``dualkin batch INPUTS… --segment P --reference P -o study.csv``, ``dualkin screw POSES``,
``dualkin handeye ROBOT CAMERA``, ``dualkin robot ROBOT.urdf``, ``dualkin demo``.  Errors print
one line on stderr and exit
with status 2 (bad input) or 1 (anything unexpected); Ctrl-C prints
``dualkin: interrupted`` and exits with 130.  Every output of a command is checked
before any work and all are written together or none (:class:`dualkin.io.OutputSet`),
never over an existing file without ``--force``.  Labels and file names are printed
with control characters escaped.

One module per subcommand; each registers its parser with ``add_parser(sub)``.
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from collections.abc import Sequence
from typing import TextIO

from . import axes, batch, demo, handeye, info, robot, screw
from ._common import EXIT_BAD_INPUT, EXIT_FAILURE, CLIError, Parser

__all__ = ["build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``dualkin`` command."""
    from .. import __version__

    p = Parser(prog="dualkin", description="Screw axes and helical axes of rigid-body motion.")
    p.add_argument("--version", action="version", version=f"dualkin {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=Parser)

    for command in (info, screw, axes, batch, handeye, robot, demo):
        command.add_parser(sub)
    for name in _READS_MARKERS:  # one option, the same everywhere: the commands' own
        sub.choices[name].add_argument(  # options stay theirs (main takes it off)
            "--strict", dest=_STRICT, action="store_true",
            help="refuse a marker file that holds fewer frames than it announces (an "
                 "interrupted recording), instead of reading its complete frames")
    return p


#: The subcommands that read marker files and take ``--strict`` (batch hands it to its workers).
_READS_MARKERS = ("info", "axes", "batch")
_STRICT = "_strict_input"


class _Warnings:
    """Warnings said by a command, printed as one ``dualkin: warning: ...`` line each once it
    has finished (no file names, no source lines): an error line is never preceded by them."""

    def __init__(self) -> None:
        self.lines: list[str] = []

    def show(self, message: Warning | str, category: type[Warning], filename: str,
             lineno: int, file: TextIO | None = None, line: str | None = None) -> None:
        from .._text import one_line, printable

        text = f"dualkin: warning: {printable(one_line(message, 500))}\n"
        if text not in self.lines:
            self.lines.append(text)

    def flush(self) -> None:
        try:
            for text in self.lines:
                sys.stderr.write(text)
        except (OSError, ValueError):
            pass
        self.lines.clear()


def _error_text(exc: BaseException) -> str:
    from .._text import one_line, printable

    lines = str(exc).strip().splitlines()
    return printable(one_line(lines[0], 1000)) if lines else type(exc).__name__


def main(argv: Sequence[str] | None = None) -> int:
    r"""Run the ``dualkin`` command; returns the exit status.

    With ``argv`` None (the command line) Ctrl-C and SIGTERM are handled by
    :mod:`dualkin._interrupt` from the first moment: one line, status 130 (143), no
    partial output.  Called with an ``argv`` list (from Python) a ``KeyboardInterrupt``
    gives the same line and status.  Numpy's floating-point ``RuntimeWarning``\ s are
    not shown (the values they concern are validated, or reported as NaN); every other
    warning is printed as one ``dualkin: warning:`` line.
    """
    from ..errors import DualkinError

    if argv is None:
        from .. import _interrupt

        _interrupt.install()
    said = _Warnings()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            warnings.showwarning = said.show
            parser = build_parser()
            try:
                args = parser.parse_args(list(argv) if argv is not None else None)
            except SystemExit as exc:  # --help, --version and usage errors: the status
                return int(exc.code) if isinstance(exc.code, int) else EXIT_BAD_INPUT
            strict = bool(getattr(args, _STRICT, False))
            if hasattr(args, _STRICT):
                delattr(args, _STRICT)
            from ..io.read import strict_reading

            with strict_reading(strict):
                status = int(args.func(args))
        said.flush()
        return status
    except BrokenPipeError:  # e.g. `dualkin info f.c3d | head`: the reader left; stay quiet
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        return EXIT_FAILURE
    except (CLIError, DualkinError, ValueError, OSError, ImportError) as exc:
        sys.stderr.write(f"dualkin: error: {_error_text(exc)}\n")
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        sys.stderr.write("dualkin: interrupted\n")
        return 130
    except MemoryError:
        sys.stderr.write("dualkin: error: out of memory\n")
        return EXIT_FAILURE
    except Exception as exc:  # a bug: still one line, but say so
        if os.environ.get("DUALKIN_DEBUG"):
            raise
        sys.stderr.write(f"dualkin: internal error: {type(exc).__name__}: {_error_text(exc)}\n")
        return EXIT_FAILURE
