"""Reading and writing sequences of 4x4 homogeneous poses (``.npy``, ``.csv``, ``.txt``)."""

from __future__ import annotations

import re
from io import BytesIO
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from ..errors import DataFileError
from ._common import (
    PathLike,
    cells_to_array,
    check_readable,
    check_values,
    one_line,
    read_bytes,
    read_text,
    show_path,
)
from .atomic import atomic_write_bytes

__all__ = ["MAX_POSE_TEXT_BYTES", "POSE_COLUMNS", "read_poses", "write_poses"]

#: Header written by :func:`write_poses` for CSV files: the 16 entries, row-major.
POSE_COLUMNS: tuple[str, ...] = tuple(f"T{i}{j}" for i in range(4) for j in range(4))

_TEXT_SUFFIXES = (".csv", ".txt")
_SEPARATORS = re.compile(r"[\s;]+")
_BOTTOM_ROW = np.array([0.0, 0.0, 0.0, 1.0])


def _split(line: str) -> list[str]:
    if "," in line:
        return [c.strip() for c in line.split(",")]
    return _SEPARATORS.split(line.strip())


def _read_npy(path: Path, name: str) -> np.ndarray:
    data = read_bytes(path)  # a regular file, its size checked
    where = f"cannot read '{name}' as a .npy array"
    if data[:2] == b"PK":  # an .npz archive renamed .npy
        raise DataFileError(f"{where}: it is an .npz archive")
    buf = BytesIO(data)
    try:
        version = np.lib.format.read_magic(buf)
        if version == (1, 0):
            shape, fortran, dtype = np.lib.format.read_array_header_1_0(buf)
        else:
            shape, fortran, dtype = np.lib.format.read_array_header_2_0(buf)
    except Exception as exc:  # ValueError (bad magic or header), EOFError (truncated)…
        raise DataFileError(f"{where}: {one_line(exc)}") from exc
    if dtype.hasobject or dtype.kind not in "biuf":
        raise DataFileError(f"cannot read '{name}': poses must be numbers, not {dtype}")
    shape = tuple(int(d) for d in shape)
    if shape == (4, 4):
        shape = (1, 4, 4)
    if len(shape) != 3 or shape[1:] != (4, 4):
        raise DataFileError(
            f"cannot read '{name}': expected an array of shape (T, 4, 4) or (4, 4), "
            f"got {shape}"
        )
    if shape[0] == 0:
        raise DataFileError(f"cannot read '{name}': the file holds no poses (shape {shape})")
    offset = buf.tell()
    need = shape[0] * 16 * dtype.itemsize  # checked against the bytes before any allocation
    if need > len(data) - offset:
        raise DataFileError(
            f"{where}: the file is truncated (its header announces {shape[0]} poses, "
            f"{(len(data) - offset) // (16 * dtype.itemsize)} are complete)"
        )
    arr = np.frombuffer(data, dtype=dtype, count=shape[0] * 16, offset=offset)
    arr = arr.reshape(shape[::-1]).transpose(2, 1, 0) if fortran else arr.reshape(shape)
    with np.errstate(over="ignore", invalid="ignore"):
        out = np.array(arr, dtype=np.float64)
    check_values(out.reshape(len(out), -1), f"cannot read '{name}' as poses")
    return out


#: Largest text pose file read (bytes).  Text rows cost far more to parse than a binary
#: ``.npy`` of the same poses; longer sequences belong in ``.npy`` (up to
#: :data:`~dualkin.io._common.MAX_FILE_BYTES`).
MAX_POSE_TEXT_BYTES = 2**28

#: Data rows converted to numbers at a time (bounds the memory of the parse).
_CHUNK_ROWS = 1 << 16


def _looks_like_names(cells: list[str]) -> bool:
    """A header line: no cell is a number, and the cells hold letters (names)."""
    names = [c for c in cells if c]
    if not names:
        return False
    for c in names:
        try:
            float(c)
        except ValueError:
            continue
        return False
    return any(ch.isalpha() for c in names for ch in c)


def _to_array(rows: list[list[str]], width: int, where: str, lines: list[int]) -> np.ndarray:
    """Cells (every row ``width`` long) to float64 in one numpy call, empty cells NaN."""
    return cells_to_array([c for cells in rows for c in cells], rows, width, where, lines)


def read_number_rows(path: PathLike, kind: str = "pose") -> tuple[np.ndarray, np.ndarray]:
    """Rows of numbers from a text pose file, every row as wide as the first.

    The reader behind :func:`read_poses` (text files) and ``dualkin handeye``.  Cells
    are separated by commas (a line with a comma) or else by spaces, tabs or
    semicolons; empty cells and ``nan`` are NaN.  ``#`` lines and blank lines are
    skipped, and so is the first other line when it is a header: names only (no cell
    is a number, letters present); any other line that does not parse is an error
    naming it.  The file is refused before it is read when it is larger than
    :data:`MAX_POSE_TEXT_BYTES`, and when its first bytes are binary (NUL); the
    numbers are parsed in vectorised chunks.

    Parameters
    ----------
    path : str or os.PathLike
        A ``.csv`` or ``.txt`` file.
    kind : str
        What the file holds, for messages (``"pose"``).

    Returns
    -------
    rows : ndarray, shape (R, W)
        float64 values, NaN for empty cells (not checked for size: a time column of
        epoch stamps exceeds what a coordinate may be; the callers check).
    lines : ndarray of int, shape (R,)
        The 1-based line number of each row.

    Raises
    ------
    DataFileError
        Missing, empty, binary or too large a file; a line that is not numbers (with
        its number), rows of different widths, no rows.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "p.csv"
    >>> _ = f.write_text("t,x,y\\n# a comment\\n0.0,1,2\\n0.1,,3\\n")
    >>> rows, lines = read_number_rows(f)
    >>> rows, lines
    (array([[0. , 1. , 2. ],
           [0.1, nan, 3. ]]), array([3, 4]))
    """
    p = check_readable(path)
    name = show_path(path)
    where = f"cannot read '{name}' as {kind}s"
    size = p.stat().st_size
    if size > MAX_POSE_TEXT_BYTES:
        raise DataFileError(
            f"{where}: it is {size:,} bytes, more than the {MAX_POSE_TEXT_BYTES:,} bytes "
            "accepted for a text pose file; store long pose sequences as .npy"
        )
    text = read_text(p, kind, limit=MAX_POSE_TEXT_BYTES)
    blocks: list[np.ndarray] = []
    numbers: list[int] = []
    rows: list[list[str]] = []
    linenos: list[int] = []
    width: int | None = None
    first = True
    lineno = 0
    pos, n = 0, len(text)
    while pos < n:  # pieces of about 4 MB cut at line ends: no list of every line at once
        cut = text.find("\n", min(pos + (1 << 22), n))
        stop = n if cut < 0 else cut + 1
        for line in text[pos:stop].splitlines():
            lineno += 1
            stripped = line.strip()
            if not stripped or stripped.startswith("#"):
                continue
            cells = _split(stripped)
            if cells and not cells[-1]:
                cells = cells[:-1]  # trailing separator
            if first:
                first = False
                if _looks_like_names(cells):
                    continue
            if width is None:
                width = len(cells)
            elif len(cells) != width:
                raise DataFileError(
                    f"{where}: line {lineno} has {len(cells)} numbers but earlier lines have "
                    f"{width}"
                )
            rows.append(cells)
            linenos.append(lineno)
            if len(rows) >= _CHUNK_ROWS:
                blocks.append(_to_array(rows, width, where, linenos))
                numbers.extend(linenos)
                rows, linenos = [], []
        pos = stop
    if rows and width is not None:
        blocks.append(_to_array(rows, width, where, linenos))
        numbers.extend(linenos)
    if not blocks:
        raise DataFileError(f"{where}: it holds no {kind}s")
    return np.concatenate(blocks), np.array(numbers, dtype=np.int64)


def matrix_rows(rows: np.ndarray, lines: np.ndarray, where: str) -> np.ndarray:
    """(T, 4, 4) poses from rows of 16 numbers (row-major) or 12 (the top three rows)."""
    check_values(rows, where, lines.tolist())
    width = rows.shape[1]
    if width not in (12, 16):
        raise DataFileError(
            f"{where}: line {int(lines[0])} has {width} numbers; expected 16 (a 4x4 "
            "matrix, row-major) or 12 (its top three rows)"
        )
    if width == 12:
        rows = np.concatenate([rows, np.broadcast_to(_BOTTOM_ROW, (len(rows), 4))], axis=1)
    return np.ascontiguousarray(rows).reshape(-1, 4, 4)


def _read_text_poses(path: Path, name: str) -> np.ndarray:
    rows, lines = read_number_rows(path)
    return matrix_rows(rows, lines, f"cannot read '{name}' as poses")


def read_poses(path: PathLike) -> np.ndarray:
    """Read a sequence of homogeneous 4x4 poses.

    Parameters
    ----------
    path : str or os.PathLike
        ``.npy`` holding an array of shape (T, 4, 4) or (4, 4); or ``.csv`` / ``.txt``
        with one pose per line: 16 numbers (the matrix row-major) or 12 (its top three
        rows, the bottom row ``0 0 0 1`` is added), separated by commas, spaces, tabs
        or semicolons.  A first line of names (a header: no cell is a number) and
        ``#`` comments are skipped; empty cells and ``nan`` are NaN.  Text files
        over :data:`MAX_POSE_TEXT_BYTES` (256 MiB) are refused before they are read.

    Returns
    -------
    ndarray, shape (T, 4, 4)
        float64 poses (not checked for rigidity; NaN rows are kept).

    Raises
    ------
    DataFileError
        Missing file, unknown extension, wrong shape or row length, non-numeric
        content (the line is named), empty, binary or too large a file.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "poses.csv"
    >>> _ = out.write_text("1,0,0,5, 0,1,0,6, 0,0,1,7\\n")
    >>> read_poses(out)
    array([[[1., 0., 0., 5.],
            [0., 1., 0., 6.],
            [0., 0., 1., 7.],
            [0., 0., 0., 1.]]])
    """
    suffix = Path(path).suffix.lower()
    if suffix not in (".npy", *_TEXT_SUFFIXES):
        raise DataFileError(
            f"cannot read '{show_path(path)}': unknown pose file type {suffix or '(none)'!r}; "
            "supported: .npy, .csv, .txt"
        )
    p = check_readable(path)
    if suffix == ".npy":
        return _read_npy(p, show_path(path))
    return _read_text_poses(p, show_path(path))


def write_poses(path: PathLike, T: ArrayLike, *, force: bool = False) -> None:
    """Write poses atomically as ``.npy`` or as text (``.csv``, ``.txt``).

    Parameters
    ----------
    path : str or os.PathLike
        Output file.  ``.npy``: a float64 array of shape (T, 4, 4).  ``.csv``: a header
        ``T00,T01,…,T33`` then one line of 16 comma-separated numbers per pose
        (row-major, shortest round-trip repr, NaN as ``nan``); ``.txt``: the same
        with spaces.
    T : array_like, shape (T, 4, 4) or (4, 4)
        The poses.
    force : bool, default False
        Overwrite an existing file.

    Raises
    ------
    ValueError
        ``T`` is not of shape (T, 4, 4) or (4, 4).
    DataFileError
        Unknown extension; the file exists and ``force`` is false; writing fails.

    Examples
    --------
    >>> import numpy as np, tempfile, pathlib
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "poses.npy"
    >>> write_poses(out, np.eye(4))
    >>> read_poses(out).shape
    (1, 4, 4)
    """
    atomic_write_bytes(path, pose_file_bytes(path, T), force=force)


def pose_file_bytes(path: PathLike, T: ArrayLike) -> bytes:
    """The bytes :func:`write_poses` writes to ``path`` (its suffix picks the format).

    Examples
    --------
    >>> pose_file_bytes("p.csv", np.eye(4)).decode().splitlines()[1]
    '1.0,0.0,0.0,0.0,0.0,1.0,0.0,0.0,0.0,0.0,1.0,0.0,0.0,0.0,0.0,1.0'
    """
    arr = np.asarray(T, dtype=np.float64)
    if arr.shape == (4, 4):
        arr = arr[None]
    if arr.ndim != 3 or arr.shape[1:] != (4, 4):
        raise ValueError(f"poses must have shape (T, 4, 4) or (4, 4), got {arr.shape}")
    suffix = Path(path).suffix.lower()
    if suffix == ".npy":
        buf = BytesIO()
        np.save(buf, np.ascontiguousarray(arr), allow_pickle=False)
        return buf.getvalue()
    if suffix in _TEXT_SUFFIXES:
        sep = "," if suffix == ".csv" else " "
        lines = [sep.join(POSE_COLUMNS)]
        lines.extend(sep.join(repr(float(v)) for v in pose.ravel()) for pose in arr)
        return ("\n".join(lines) + "\n").encode("utf-8")
    raise DataFileError(
        f"cannot write '{path}': unknown pose file type {suffix or '(none)'!r}; "
        "supported: .npy, .csv, .txt"
    )
