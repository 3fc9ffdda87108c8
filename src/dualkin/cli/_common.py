"""Shared machinery of the ``dualkin`` subcommands: errors, outputs, argument types, progress."""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

EXIT_BAD_INPUT = 2
EXIT_FAILURE = 1


class CLIError(Exception):
    """A user-facing error: printed as one line, exit status 2."""


class Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        parts = self.prog.split(" ", 1)
        where = f"{parts[1]}: " if len(parts) > 1 else ""
        self.exit(EXIT_BAD_INPUT,
                  f"dualkin: error: {where}{message} (see '{self.prog} --help')\n")


class Progress:
    """Stage messages on stderr, only when stderr is a terminal."""

    def __init__(self, enabled: bool | None = None) -> None:
        self.enabled = sys.stderr.isatty() if enabled is None else enabled
        self.t0 = time.perf_counter()

    def __call__(self, msg: str) -> None:
        if self.enabled:
            dt = time.perf_counter() - self.t0
            sys.stderr.write(f"\r\x1b[K[{dt:6.1f} s] {msg}")
            sys.stderr.flush()

    def done(self) -> None:
        if self.enabled:
            sys.stderr.write("\r\x1b[K")
            sys.stderr.flush()


def check_output(path: str | None, inputs: Sequence[str], force: bool,
                  suffixes: Sequence[str] = (".csv", ".json")) -> Path | None:
    """Refuse outputs that are inputs, have the wrong extension, or exist without --force,
    before any work."""
    if path is None:
        return None
    out = Path(path)
    if out.suffix.lower() not in suffixes:
        raise CLIError(f"output '{out}': use a {' or '.join(suffixes)} file name")
    for i in inputs:
        try:
            if out.exists() and Path(i).exists() and out.resolve() == Path(i).resolve():
                raise CLIError(f"refusing to write output over the input file '{i}'")
        except OSError:
            pass
    if out.exists() and not force:
        raise CLIError(f"'{out}' exists; use --force to overwrite")
    if out.parent and not out.parent.exists():
        raise CLIError(f"cannot write '{out}': directory '{out.parent}' does not exist")
    return out


def write_table(path: Path, columns: dict[str, np.ndarray], force: bool,
                 meta: dict[str, Any] | None = None) -> None:
    from ..io.tables import write_table

    if path.suffix.lower() not in (".csv", ".json"):
        raise CLIError(f"output '{path}': use a .csv or .json file name")
    write_table(path, columns, force=force, meta=meta)


def number(cast: type, low: float, *, strict: bool) -> Any:
    """An argparse type: a finite number of type ``cast``, > low (strict) or >= low."""
    word = "a whole number" if cast is int else "a finite number"

    def parse(text: str) -> Any:
        try:
            v = cast(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {word}, got {text!r}") from None
        ok = math.isfinite(v) and (v > low if strict else v >= low)
        if not ok:
            raise argparse.ArgumentTypeError(
                f"expected {word} {'>' if strict else '>='} {low:g}, got {text}")
        return v

    return parse


nonnegative_int = number(int, 0, strict=False)
positive_float = number(float, 0.0, strict=True)
nonnegative_float = number(float, 0.0, strict=False)


def bootstrap_count(text: str) -> int:
    v: int = nonnegative_int(text)
    if v == 1:
        raise argparse.ArgumentTypeError("the bootstrap needs 0 (off) or at least 2 replicates")
    return v


def fmt_vec(v: np.ndarray, prec: int = 4) -> str:
    """A vector as ``(x, y, z)`` with ``prec`` decimals."""
    return "(" + ", ".join(f"{float(x):.{prec}f}" for x in v) + ")"
