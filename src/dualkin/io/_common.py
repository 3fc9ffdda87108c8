"""Helpers shared by the readers of :mod:`dualkin.io` (private).

Everything that can go wrong while opening or decoding a file is turned into a
one-line :class:`~dualkin.errors.DataFileError` here, so no raw ``OSError`` or
``UnicodeDecodeError`` reaches the caller.
"""

from __future__ import annotations

import errno
import math
import os
from collections.abc import Sequence
from pathlib import Path

from ..errors import DataFileError

__all__ = [
    "UNIT_ALIASES",
    "PathLike",
    "bad_cell",
    "check_readable",
    "describe_os_error",
    "one_line",
    "parse_row",
    "read_bytes",
    "read_text",
    "unit_factor",
]

from .._text import UNIT_ALIASES, one_line, unit_factor

PathLike = str | os.PathLike[str]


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


def check_readable(path: PathLike) -> Path:
    """Check that ``path`` names an existing regular file.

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
        ``"cannot read 'x.c3d': no such file"`` (or: it is a directory).
    """
    p = Path(path)
    if p.is_dir():
        raise DataFileError(f"cannot read '{path}': it is a directory")
    if not p.exists():
        raise DataFileError(f"cannot read '{path}': no such file")
    return p


def read_bytes(path: PathLike) -> bytes:
    """Read a whole file, turning every ``OSError`` into a :class:`DataFileError`.

    Parameters
    ----------
    path : str or os.PathLike
        File to read.

    Returns
    -------
    bytes
        The contents.

    Raises
    ------
    DataFileError
        Missing, unreadable file.
    """
    p = check_readable(path)
    try:
        return p.read_bytes()
    except OSError as exc:
        raise DataFileError(f"cannot read '{path}': {describe_os_error(exc)}") from exc


def read_text(path: PathLike, kind: str) -> str:
    """Read a text file (UTF-8 with or without BOM, else Latin-1).

    Parameters
    ----------
    path : str or os.PathLike
        File to read.
    kind : str
        What the file should be, for messages (``"TRC"``, ``"Vicon CSV"``).

    Returns
    -------
    str
        The decoded text.

    Raises
    ------
    DataFileError
        Missing or empty file, or binary content (NUL bytes).
    """
    data = read_bytes(path)
    if not data.strip():
        raise DataFileError(f"cannot read '{path}' as a {kind} file: the file is empty")
    if b"\x00" in data[:65536]:
        raise DataFileError(
            f"cannot read '{path}' as a {kind} file: it holds binary data, not text"
        )
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        return data.decode("latin-1")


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
