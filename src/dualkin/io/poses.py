"""Reading and writing sequences of 4x4 homogeneous poses (``.npy``, ``.csv``, ``.txt``)."""

from __future__ import annotations

import math
import re
from io import BytesIO
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from ..errors import DataFileError
from ._common import (
    PathLike,
    check_readable,
    check_values,
    one_line,
    read_bytes,
    read_text,
    show_path,
)
from .atomic import atomic_write_bytes, atomic_write_text

__all__ = ["POSE_COLUMNS", "read_poses", "write_poses"]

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


def _read_text_poses(path: Path, name: str) -> np.ndarray:
    text = read_text(path, "pose")
    where = f"cannot read '{name}' as poses"
    rows: list[list[float]] = []
    linenos: list[int] = []
    width: int | None = None
    seen_content = False
    for lineno, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        cells = _split(stripped)
        if cells and not cells[-1]:
            cells = cells[:-1]  # trailing separator
        try:
            vals = [float(c) if c else math.nan for c in cells]
        except ValueError:
            if not seen_content:  # a header line
                seen_content = True
                continue
            raise DataFileError(
                f"{where}: line {lineno} holds something that is not a number"
            ) from None
        seen_content = True
        if len(vals) not in (12, 16):
            raise DataFileError(
                f"{where}: line {lineno} has {len(vals)} numbers; expected 16 (a 4x4 "
                "matrix, row-major) or 12 (its top three rows)"
            )
        if width is None:
            width = len(vals)
        elif len(vals) != width:
            raise DataFileError(
                f"{where}: line {lineno} has {len(vals)} numbers but earlier lines have {width}"
            )
        rows.append(vals)
        linenos.append(lineno)
    if not rows:
        raise DataFileError(f"{where}: it holds no poses")
    arr = np.array(rows, dtype=np.float64)
    check_values(arr, where, linenos)
    if width == 12:
        arr = np.concatenate([arr, np.broadcast_to(_BOTTOM_ROW, (len(rows), 4))], axis=1)
    return arr.reshape(-1, 4, 4)


def read_poses(path: PathLike) -> np.ndarray:
    """Read a sequence of homogeneous 4x4 poses.

    Parameters
    ----------
    path : str or os.PathLike
        ``.npy`` holding an array of shape (T, 4, 4) or (4, 4); or ``.csv`` / ``.txt``
        with one pose per line: 16 numbers (the matrix row-major) or 12 (its top three
        rows, the bottom row ``0 0 0 1`` is added), separated by commas, spaces, tabs
        or semicolons.  A first non-numeric line (header) and ``#`` comments are
        skipped; empty cells and ``nan`` are NaN.

    Returns
    -------
    ndarray, shape (T, 4, 4)
        float64 poses (not checked for rigidity; NaN rows are kept).

    Raises
    ------
    DataFileError
        Missing file, unknown extension, wrong shape or row length, non-numeric
        content, empty or binary file.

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
    arr = np.asarray(T, dtype=np.float64)
    if arr.shape == (4, 4):
        arr = arr[None]
    if arr.ndim != 3 or arr.shape[1:] != (4, 4):
        raise ValueError(f"poses must have shape (T, 4, 4) or (4, 4), got {arr.shape}")
    suffix = Path(path).suffix.lower()
    if suffix == ".npy":
        buf = BytesIO()
        np.save(buf, np.ascontiguousarray(arr), allow_pickle=False)
        atomic_write_bytes(path, buf.getvalue(), force=force)
    elif suffix in _TEXT_SUFFIXES:
        sep = "," if suffix == ".csv" else " "
        lines = [sep.join(POSE_COLUMNS)]
        lines.extend(sep.join(repr(float(v)) for v in pose.ravel()) for pose in arr)
        atomic_write_text(path, "\n".join(lines) + "\n", force=force)
    else:
        raise DataFileError(
            f"cannot write '{path}': unknown pose file type {suffix or '(none)'!r}; "
            "supported: .npy, .csv, .txt"
        )
