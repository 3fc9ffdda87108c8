"""Shared machinery of the ``dualkin`` subcommands: errors, outputs, argument types, progress."""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NoReturn, TypeVar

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


def output_set(args: Any, inputs: Sequence[str | Path] = ()) -> Any:
    """The :class:`~dualkin.io.OutputSet` of a command: ``--force`` and its input files.

    Every subcommand that writes files does::

        with output_set(args, [args.file]) as outputs:
            table = outputs.add(args.output, suffixes=TABLE_SUFFIXES)   # checks, first
            plot = outputs.add(args.plot, suffixes=(".png",))
            ...                                                        # then the work
            write_table(table, columns, meta, outputs)                 # into the set
        print(...)                                                     # all committed
    """
    from ..io import OutputSet

    return OutputSet(force=bool(getattr(args, "force", False)), inputs=inputs)


#: Extensions of result tables.
TABLE_SUFFIXES = (".csv", ".json")


def check_output(path: str | None, inputs: Sequence[str], force: bool,
                 suffixes: Sequence[str] = TABLE_SUFFIXES) -> Path | None:
    """Check one output path as :meth:`OutputSet.add` does, without reserving it.

    Prefer :func:`output_set`, which also commits a command's outputs together.
    """
    from ..io import OutputSet

    outputs = OutputSet(force=force, inputs=inputs)
    try:
        return outputs.add(path, suffixes=suffixes)
    finally:
        outputs.discard()


def need_module(module: str, what: str, hint: str = "") -> None:
    """Refuse ``what`` before any work when ``module`` (matplotlib, plotly) is not installed."""
    import importlib.util

    if importlib.util.find_spec(module) is None:
        raise CLIError(f"{what} needs {module}: pip install 'dualkin[plot]'{hint}")


def write_table(path: Path, columns: dict[str, np.ndarray], force: bool = False,
                meta: dict[str, Any] | None = None, outputs: Any = None) -> None:
    """Write a result table (``.csv`` or ``.json``), into ``outputs`` when given."""
    from ..io.tables import write_table

    if path.suffix.lower() not in TABLE_SUFFIXES:
        raise CLIError(f"output '{path}': use a .csv or .json file name")
    write_table(path, columns, force=force, meta=meta, outputs=outputs)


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


_T = TypeVar("_T")


def typed(cls: type[_T], ns: argparse.Namespace) -> _T:
    """The typed, frozen options of a subcommand from argparse's namespace.

    ``cls`` is a frozen dataclass whose fields are the subcommand's option names; every
    option the parser defines must be a field and every field an option (so the commands use
    checked attributes, not a bag of strings).
    """
    names = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    given = set(vars(ns)) - {"func", "command"}
    if names != given:
        raise AssertionError(f"{cls.__name__}: fields {sorted(names ^ given)} do not match the "
                             "parser's options")
    return cls(**{k: getattr(ns, k) for k in names})
