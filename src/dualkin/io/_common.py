"""Helpers shared by the readers of :mod:`dualkin.io` (private).

Everything that can go wrong while opening or decoding a file is turned into a
one-line :class:`~dualkin.errors.DataFileError` here, so no raw ``OSError`` or
``UnicodeDecodeError`` reaches the caller.
"""

from __future__ import annotations

import errno
import math
import os
import stat
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from .._text import UNIT_ALIASES, one_line, printable, unit_factor
from ..errors import DataFileError

__all__ = [
    "HEAD_BYTES",
    "MAX_ABS_VALUE",
    "MAX_FILE_BYTES",
    "UNIT_ALIASES",
    "PathLike",
    "bad_cell",
    "cells_to_array",
    "check_readable",
    "check_values",
    "describe_os_error",
    "one_line",
    "parse_row",
    "printable",
    "read_bytes",
    "read_text",
    "rows_to_array",
    "show_path",
    "unit_factor",
]

PathLike = str | os.PathLike[str]

#: Largest input file read (bytes): a bigger one is refused before anything is read.
MAX_FILE_BYTES = 2**31

#: How much of a text file is looked at for binary content before the rest is read.
HEAD_BYTES = 65536

#: Largest magnitude accepted for a coordinate or pose entry, in the file's units; a
#: larger (or infinite) value marks a corrupt file and is refused with a clear error
#: rather than passed on to overflow in later arithmetic.
MAX_ABS_VALUE = 1e9


def show_path(path: PathLike | bytes) -> str:
    """A file name as shown in messages: :func:`printable` of ``os.fsdecode(path)``.

    Parameters
    ----------
    path : str, bytes or os.PathLike
        A file name.

    Returns
    -------
    str
        The name with non-printable characters escaped.
    """
    return printable(os.fsdecode(path))


def describe_os_error(exc: OSError) -> str:
    """Short lower-case reason for an ``OSError`` (``"no such file"``, ``"permission denied"``).

    Parameters
    ----------
    exc : OSError
        The error.

    Returns
    -------
    str
        One line, without the file name.
    """
    if isinstance(exc, FileNotFoundError) or exc.errno == errno.ENOENT:
        return "no such file"
    if isinstance(exc, IsADirectoryError) or exc.errno == errno.EISDIR:
        return "it is a directory"
    if isinstance(exc, PermissionError) or exc.errno in (errno.EACCES, errno.EPERM):
        return "permission denied"
    return one_line(exc.strerror or exc).lower()


def _file_kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "it is a directory"
    if stat.S_ISFIFO(mode):
        return "it is a pipe (FIFO), not a regular file"
    if stat.S_ISCHR(mode):
        return "it is a character device, not a regular file"
    if stat.S_ISBLK(mode):
        return "it is a block device, not a regular file"
    if stat.S_ISSOCK(mode):
        return "it is a socket, not a regular file"
    return "it is not a regular file"


def check_readable(path: PathLike) -> Path:
    """Check that ``path`` names an existing regular file (without opening it).

    Parameters
    ----------
    path : str or os.PathLike
        File to read.

    Returns
    -------
    Path
        ``path`` as a :class:`~pathlib.Path`.

    Raises
    ------
    DataFileError
        ``"cannot read 'x.c3d': no such file"`` (or: it is a directory, a pipe (FIFO),
        a character device…: only regular files are read, so ``/dev/zero`` or a FIFO
        can neither exhaust memory nor block).
    """
    p = Path(path)
    try:
        mode = p.stat().st_mode
    except OSError as exc:
        raise DataFileError(f"cannot read '{show_path(path)}': {describe_os_error(exc)}") from exc
    except ValueError as exc:  # embedded NUL character
        raise DataFileError(f"cannot read '{show_path(path)}': {one_line(exc)}") from exc
    if not stat.S_ISREG(mode):
        raise DataFileError(f"cannot read '{show_path(path)}': {_file_kind(mode)}")
    return p


def read_bytes(path: PathLike, limit: int = MAX_FILE_BYTES, *,
               check_head: Callable[[bytes], None] | None = None) -> bytes:
    """Read a whole regular file, its size checked first.

    The file is opened without blocking (a FIFO substituted after the check cannot
    hang the reader), checked again to be a regular file of at most ``limit`` bytes,
    and read in full; every ``OSError`` becomes a :class:`DataFileError`.

    Parameters
    ----------
    path : str or os.PathLike
        File to read.
    limit : int
        Largest size accepted, in bytes.
    check_head : callable, optional
        Called with the first ``HEAD_BYTES`` of the file before the rest is read; it
        raises to refuse the file (e.g. binary content) without reading all of it.

    Returns
    -------
    bytes
        The contents.

    Raises
    ------
    DataFileError
        Missing, unreadable or not a regular file; larger than ``limit``.
    """
    check_readable(path)
    name = show_path(path)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0)
    try:
        fd = os.open(path, flags)
    except OSError as exc:
        raise DataFileError(f"cannot read '{name}': {describe_os_error(exc)}") from exc
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise DataFileError(f"cannot read '{name}': {_file_kind(info.st_mode)}")
        size = info.st_size
        if size > limit:
            raise DataFileError(
                f"cannot read '{name}': it is {size:,} bytes, more than the {limit:,} "
                "bytes accepted"
            )
        chunks = []
        remaining = size
        if check_head is not None and remaining > 0:
            head = os.read(fd, min(remaining, HEAD_BYTES))
            check_head(head)
            chunks.append(head)
            remaining -= len(head)
            if not head:
                remaining = 0
        while remaining > 0:
            chunk = os.read(fd, min(remaining, 1 << 24))
            if not chunk:
                break  # the file shrank while being read
            chunks.append(chunk)
            remaining -= len(chunk)
        return b"".join(chunks)
    except OSError as exc:
        raise DataFileError(f"cannot read '{name}': {describe_os_error(exc)}") from exc
    finally:
        os.close(fd)


def read_text(path: PathLike, kind: str, *, limit: int | None = None) -> str:
    """Read a text file (UTF-8 with or without BOM, else Latin-1).

    Binary content (a NUL byte in the first ``HEAD_BYTES``) is refused before the
    rest of the file is read.

    Parameters
    ----------
    path : str or os.PathLike
        File to read.
    kind : str
        What the file should be, for messages (``"TRC"``, ``"Vicon CSV"``).
    limit : int, optional
        Largest size accepted, in bytes (default: that of :func:`read_bytes`).

    Returns
    -------
    str
        The decoded text.

    Raises
    ------
    DataFileError
        Missing, empty or not a regular file, or binary content (NUL bytes).
    """
    def no_nul(head: bytes) -> None:
        if b"\x00" in head:
            raise DataFileError(
                f"cannot read '{show_path(path)}' as a {kind} file: it holds binary data, "
                "not text"
            )

    data = (read_bytes(path, check_head=no_nul) if limit is None
            else read_bytes(path, limit, check_head=no_nul))
    if not data.strip():
        raise DataFileError(
            f"cannot read '{show_path(path)}' as a {kind} file: the file is empty"
        )
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        return data.decode("latin-1")


def check_values(values: np.ndarray, where: str, lines: Sequence[int] | None = None) -> None:
    """Refuse infinite values and values beyond ``MAX_ABS_VALUE`` (NaN is allowed: a gap).

    Parameters
    ----------
    values : ndarray, shape (rows, ...)
        Numbers read from a file.
    where : str
        Start of the message (``"cannot read 'x.trc' as a TRC file"``).
    lines : sequence of int, optional
        1-based line number of each row, for the message.

    Raises
    ------
    DataFileError
        ``"...: line 7 holds the value inf; values beyond ±1e+09 are refused as corrupt"``.

    Examples
    --------
    >>> check_values(np.array([[1.0, np.nan]]), "x")
    >>> check_values(np.array([[1.0], [np.inf]]), "x", lines=[3, 4])
    Traceback (most recent call last):
    ...
    dualkin.errors.DataFileError: x: line 4 holds the value inf; values beyond ±1e+09 are \
refused as corrupt
    """
    values = np.asarray(values)
    with np.errstate(invalid="ignore"):
        bad = np.abs(values) > MAX_ABS_VALUE  # NaN compares False
    if not bad.any():
        return
    idx = np.unravel_index(int(np.argmax(bad.ravel())), values.shape)
    value = float(values[idx])
    at = f" line {lines[int(idx[0])]}" if lines is not None and values.ndim >= 1 else ""
    raise DataFileError(
        f"{where}:{at} holds the value {value:g}; values beyond ±{MAX_ABS_VALUE:g} are "
        "refused as corrupt"
    )


def parse_row(cells: Sequence[str], width: int) -> list[float] | None:
    """Parse cells into exactly ``width`` floats, empty cells and missing trailing cells as NaN.

    Parameters
    ----------
    cells : sequence of str
        The numeric cells of one row.
    width : int
        How many values the row should hold; extra cells must be empty.

    Returns
    -------
    list of float or None
        ``None`` when a cell is not a number or there are extra non-empty cells
        (the caller reports where).

    Examples
    --------
    >>> parse_row(["1", "", " 2.5", "NaN"], 5)
    [1.0, nan, 2.5, nan, nan]
    >>> parse_row(["1", "x"], 2) is None
    True
    """
    nan = math.nan
    try:
        vals = [float(c) if c.strip() else nan for c in cells[:width]]
    except ValueError:
        return None
    if len(vals) < width:
        vals.extend([nan] * (width - len(vals)))
    elif any(c.strip() for c in cells[width:]):
        return None
    return vals


def bad_cell(cells: Sequence[str], width: int) -> str:
    """Describe the first offending cell of a row that :func:`parse_row` refused.

    Parameters
    ----------
    cells : sequence of str
        The numeric cells of the row.
    width : int
        Expected number of values.

    Returns
    -------
    str
        E.g. ``"cell 4 is 'abc', not a number"``.
    """
    for i, c in enumerate(cells[:width]):
        if c.strip():
            try:
                float(c)
            except ValueError:
                return f"value {i + 1} is {one_line(c, 40)!r}, not a number"
    extra = sum(1 for c in cells[width:] if c.strip())
    return f"{extra} more value(s) than the {width} expected"


def rows_to_array(rows: Sequence[Sequence[str]], width: int, where: str,
                  lines: Sequence[int]) -> np.ndarray:
    """Parse rows of text cells into a float array, vectorised.

    Each row gives its first ``width`` cells (missing trailing cells and empty cells are
    NaN; cells past ``width`` must be empty).  All cells are converted in one numpy call;
    only when that fails is the offending row looked for.

    Parameters
    ----------
    rows : sequence of sequence of str
        The cells of each data row.
    width : int
        Number of values per row.
    where : str
        Start of the error messages.
    lines : sequence of int
        1-based line number of each row, for the messages.

    Returns
    -------
    ndarray, shape (len(rows), width)
        float64 values, NaN for empty cells.

    Raises
    ------
    DataFileError
        A cell that is not a number, non-empty extra cells, or a value that is infinite
        or beyond ±``MAX_ABS_VALUE`` (the message gives the line).

    Examples
    --------
    >>> rows_to_array([["1", "", "2"], ["3"]], 3, "x", [1, 2])
    array([[ 1., nan,  2.],
           [ 3., nan, nan]])
    """
    flat: list[str] = []
    pad = [""] * width
    for k, cells in enumerate(rows):
        m = len(cells)
        if m == width:
            flat.extend(cells)
        elif m < width:
            flat.extend(cells)
            flat.extend(pad[: width - m])
        else:
            if any(c.strip() for c in cells[width:]):
                raise DataFileError(f"{where}: line {lines[k]}: {bad_cell(cells, width)}")
            flat.extend(cells[:width])
    values = cells_to_array(flat, rows, width, where, lines)
    check_values(values, where, lines)
    return values


def cells_to_array(flat: list[str], rows: Sequence[Sequence[str]], width: int, where: str,
                   lines: Sequence[int]) -> np.ndarray:
    """The cells ``flat`` (``rows`` laid end to end, each ``width`` long) as float64 of
    shape (len(rows), width) in one numpy call, empty cells NaN; a cell that is not a
    number is a DataFileError naming its line (found only then, row by row)."""
    try:
        values = np.array(flat, dtype=np.float64)
    except ValueError:
        try:
            values = np.array([c if c.strip() else "nan" for c in flat], dtype=np.float64)
        except ValueError:
            for k, cells in enumerate(rows):
                if parse_row(cells, width) is None:
                    raise DataFileError(
                        f"{where}: line {lines[k]}: {bad_cell(cells, width)}"
                    ) from None
            raise DataFileError(f"{where}: a value is not a number") from None
    return values.reshape(len(rows), width)
