"""Reading and writing sequences of 4x4 homogeneous poses (``.npy``, ``.csv``, ``.txt``)."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from io import BytesIO
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from .._hints import Hint, Hinted
from ..errors import DataFileError, NotOrthogonalError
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

if TYPE_CHECKING:
    from ..kinematics.displacement import Displacement

__all__ = ["MAX_POSE_TEXT_BYTES", "POSE_COLUMNS", "read_npy_rows", "read_poses", "write_poses"]

#: Header written by :func:`write_poses` for CSV files: the 16 entries, row-major.
POSE_COLUMNS: tuple[str, ...] = tuple(f"T{i}{j}" for i in range(4) for j in range(4))

_TEXT_SUFFIXES = (".csv", ".txt")
_SEPARATORS = re.compile(r"[\s;]+")
_BOTTOM_ROW = np.array([0.0, 0.0, 0.0, 1.0])


def _split(line: str) -> list[str]:
    if "," in line:
        return [c.strip() for c in line.split(",")]
    return _SEPARATORS.split(line.strip())


def _read_npy(path: Path, name: str, core: tuple[int, ...] = (4, 4),
              what: str = "poses") -> np.ndarray:
    """A (T, *core) float64 array from a .npy file (or one of shape ``core``), hardened: the
    header is read and checked against the file's size before anything is allocated."""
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
        raise DataFileError(f"cannot read '{name}': {what} must be numbers, not {dtype}")
    shape = tuple(int(d) for d in shape)
    if any(d < 0 for d in shape):
        raise DataFileError(f"{where}: its header declares the negative shape {shape}")
    if shape == core:
        shape = (1, *core)
    if len(shape) != 1 + len(core) or shape[1:] != core:
        one = ", ".join(map(str, core)) + ("," if len(core) == 1 else "")
        raise DataFileError(
            f"cannot read '{name}': expected an array of shape (T, {', '.join(map(str, core))})"
            f" or ({one}), got {shape}"
        )
    if shape[0] == 0:
        raise DataFileError(f"cannot read '{name}': the file holds no {what} (shape {shape})")
    size = int(np.prod(core))
    offset = buf.tell()
    need = shape[0] * size * dtype.itemsize  # checked against the bytes before any allocation
    if need > len(data) - offset:
        raise DataFileError(
            f"{where}: the file is truncated (its header announces {shape[0]} {what}, "
            f"{(len(data) - offset) // (size * dtype.itemsize)} are complete)"
        )
    arr = np.frombuffer(data, dtype=dtype, count=shape[0] * size, offset=offset)
    axes = tuple(range(len(shape)))[::-1]
    arr = arr.reshape(shape[::-1]).transpose(axes) if fortran else arr.reshape(shape)
    with np.errstate(over="ignore", invalid="ignore"):
        out = np.array(arr, dtype=np.float64)
    check_values(out.reshape(len(out), -1), f"cannot read '{name}' as {what}")
    return out


def read_npy_rows(path: PathLike, width: int, what: str = "rows") -> np.ndarray:
    """Rows (T, width) of numbers from a ``.npy`` file, read as :func:`read_poses` reads one
    (its size checked against the header first, no pickles, finite numbers).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "q.npy"
    >>> np.save(f, np.zeros((5, 7)))
    >>> read_npy_rows(f, 7, "configurations").shape
    (5, 7)
    """
    p = check_readable(path)
    return _read_npy(p, show_path(path), (int(width),), what)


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

# ---------------------------------------------------------------- pose streams
#: The time units of time-stamped pose files, in seconds.
TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}

#: Time stamps (in seconds) beyond this, or a median step beyond MAX_STEP_S, are not seconds:
#: 1e11 s is 3000 years (epoch milliseconds are about 1.7e12), 1e6 s is 11 days.
MAX_TIME_S = 1e11
MAX_STEP_S = 1e6

_UNIT_NAMES = {"s": "seconds", "ms": "milliseconds", "us": "microseconds", "ns": "nanoseconds"}

#: Rotation blocks of pose files that are orthogonal only to this (numbers printed with
#: few decimals) are projected to the nearest rotation, with a note; worse ones are errors.
TEXT_ROTATION_TOL = 1e-3

#: The pose formats of :func:`read_pose_stream`.
POSE_FORMATS = ("auto", "matrix", "tum", "quat")


def _plausible(t_s: np.ndarray) -> tuple[bool, float, float]:
    big = float(np.max(np.abs(t_s))) if t_s.size else 0.0
    d = np.diff(t_s)
    d = d[d > 0]
    step = float(np.median(d)) if d.size else 0.0
    return big <= MAX_TIME_S and step <= MAX_STEP_S, big, step


def _time_unit_hint(unit: str) -> Hint:
    return Hint("time_unit", f"time_unit={unit!r}", value=unit)


def check_time_unit(t_raw: np.ndarray, unit: str, what: str) -> np.ndarray:
    """Time stamps in seconds from stamps in ``unit`` (a key of :data:`TIME_UNITS`).

    A :class:`~dualkin.errors.DataFileError` when they cannot be seconds (nanoseconds read
    as seconds …); its message names the unit that makes them plausible whose median step
    is nearest 30 ms (a pose stream's), as a hint on ``time_unit``.
    """
    t_s = t_raw * TIME_UNITS[unit]
    ok, big, step = _plausible(t_s)
    if ok:
        return t_s
    fits = []
    for u, f in TIME_UNITS.items():
        good, _, st = _plausible(t_raw * f)
        if good:
            fits.append((abs(math.log10(st / 0.03)) if st > 0 else math.inf, u))
    hint: tuple[str | Hint, ...] = ()
    if fits:
        best = min(fits)[1]
        hint = (f"; if they are {_UNIT_NAMES[best]}, give ", _time_unit_hint(best))
    raise DataFileError(Hinted(
        f"{what}: the time stamps do not look like {_UNIT_NAMES[unit]} (",
        _time_unit_hint(unit), f"): they reach {big:.3g} s, median step {step:.3g} s", *hint))


def poses_from_matrices(M: np.ndarray, what: str) -> tuple[Displacement, str | None]:
    """Displacements from the 4x4 matrices of a pose file, and a note or None.

    Exact rotations are taken as they are; rotation blocks orthogonal only to
    :data:`TEXT_ROTATION_TOL` (numbers printed with a few decimals) are projected to the
    nearest rotation, which the note says; worse ones are a DataFileError naming the pose.
    """
    from ..kinematics.displacement import Displacement

    try:
        return Displacement.from_matrix(M), None
    except NotOrthogonalError as e:
        exact = e
    M = np.asarray(M, dtype=np.float64)
    Q = M[..., :3, :3]
    dev = np.abs(np.swapaxes(Q, -1, -2) @ Q - np.eye(3)).max(axis=(-2, -1))
    det = np.linalg.det(Q)
    bottom = np.abs(M[..., 3, :] - [0.0, 0.0, 0.0, 1.0]).max(axis=-1)
    ok = (dev <= TEXT_ROTATION_TOL) & (det > 0) & (bottom <= TEXT_ROTATION_TOL)
    if not np.all(ok):
        k = int(np.flatnonzero(~ok)[0])
        raise DataFileError(f"{what}: pose {k + 1} is not a rigid displacement "
                            f"(max|QᵀQ − I| = {dev[k]:.3g}, det Q = {det[k]:.3g}, bottom row "
                            f"off by {bottom[k]:.3g}; {exact})") from exact
    note = (f"{what}: {int((dev > 1e-6).sum())} rotation block(s) orthogonal only to "
            f"{float(dev.max()):.2g} (numbers rounded in the file): projected to the nearest "
            "rotations")
    return Displacement.from_matrix(np.where(np.isfinite(M), M, np.nan), project=True), note


@dataclass(frozen=True)
class PoseStream:
    """What :func:`read_pose_stream` read.

    Attributes
    ----------
    times : ndarray, shape (N,), or None
        Time stamps in seconds (time-stamped rows), else None.
    poses : Displacement, batch shape (N,)
    notes : tuple of str
        What the reader did to the rows (sorted them, dropped duplicates, projected rounded
        rotations), one sentence each, naming the file.
    """

    times: np.ndarray | None
    poses: Displacement
    notes: tuple[str, ...] = ()


def _fmt_hint(fmt: str) -> Hint:
    return Hint("fmt", f"fmt={fmt!r}", value=fmt)


def read_pose_stream(path: PathLike, fmt: str = "auto", *, time_unit: str = "s",
                     what: str | None = None) -> PoseStream:
    """Poses (and time stamps) from a pose file of any of the usual layouts.

    Parameters
    ----------
    path : str or os.PathLike
        ``.npy`` (4x4 matrices, as :func:`read_poses`), or ``.csv`` / ``.txt`` rows (as
        :func:`read_number_rows`) of 16 or 12 numbers (a 4x4 matrix row-major, or its top
        three rows), 8 (``t x y z qx qy qz qw``, time-stamped, TUM) or 7
        (``x y z qx qy qz qw``).
    fmt : {"auto", "matrix", "tum", "quat"}
        The row layout; ``"auto"`` from the number of columns.
    time_unit : {"s", "ms", "us", "ns"}
        The unit of the time column; stamps that cannot be in it are an error that names
        the unit they fit.
    what : str, optional
        How messages name the file (default ``'<path>'``).

    Returns
    -------
    PoseStream
        Time-stamped rows that go backwards are sorted by time and exact duplicates
        dropped (recordings replayed from bags repeat rows); matrices rounded in the file
        are projected to the nearest rotation; both are said in ``notes``.

    Raises
    ------
    DataFileError
        Unknown file type, a layout that does not fit the file, a line that is not
        numbers, non-finite times, a quaternion that is not of unit norm (within 0.5), a
        matrix that is not a rigid displacement.  Messages that name ``fmt`` or
        ``time_unit`` carry them as hints (:mod:`dualkin._hints`).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "p.txt"
    >>> _ = f.write_text("0.1 1 2 3 0 0 0 1\\n0.0 1 2 3 0 0 0 1\\n")
    >>> s = read_pose_stream(f)
    >>> s.times, s.poses.shape, len(s.notes)
    (array([0. , 0.1]), (2,), 1)
    """
    from ..kinematics.displacement import Displacement

    p = Path(path)
    name = what if what is not None else f"'{show_path(path)}'"
    suffix = p.suffix.lower()
    if suffix not in (".npy", *_TEXT_SUFFIXES):
        raise DataFileError(f"{name}: unknown pose file type {suffix or '(none)'!r}; "
                            "use .npy, .csv or .txt")
    if fmt not in POSE_FORMATS:
        raise ValueError(f"read_pose_stream: fmt must be one of {POSE_FORMATS}, got {fmt!r}")
    if time_unit not in TIME_UNITS:
        raise ValueError(f"read_pose_stream: time_unit must be one of {tuple(TIME_UNITS)}, "
                         f"got {time_unit!r}")
    if suffix == ".npy":
        if fmt in ("tum", "quat"):
            raise DataFileError(Hinted(f"{name}: a .npy file holds 4x4 matrices, not ",
                                       _fmt_hint(fmt), " rows"))
        D, note = poses_from_matrices(read_poses(p), name)
        return PoseStream(None, D, () if note is None else (note,))
    rows, lines = read_number_rows(p)
    width = rows.shape[1]
    if fmt == "auto":
        fmt = {16: "matrix", 12: "matrix", 8: "tum", 7: "quat"}.get(width, "")
        if not fmt:
            raise DataFileError(f"{name}: rows of {width} numbers; expected 16 or 12 (4x4 "
                                "matrix), 8 (t x y z qx qy qz qw) or 7 (x y z qx qy qz qw)")
    if fmt == "matrix":
        D, note = poses_from_matrices(
            matrix_rows(rows, lines, f"cannot read '{show_path(path)}' as poses"), name)
        return PoseStream(None, D, () if note is None else (note,))
    need = 8 if fmt == "tum" else 7
    if width != need:
        raise DataFileError(Hinted(f"{name}: ", _fmt_hint(fmt), f" needs {need} numbers a row, "
                                   f"the file has {width}"))
    notes: list[str] = []
    t = rows[:, 0] if fmt == "tum" else None
    if t is not None and np.any(np.diff(t) < 0):
        # recordings replayed from bags repeat rows: sort by time, drop exact duplicates
        order = np.argsort(t, kind="stable")
        rows, lines = rows[order], lines[order]
        same = np.concatenate([[False], (rows[1:] == rows[:-1]).all(axis=1)])
        n_back = int((np.diff(t) < 0).sum())
        rows, lines = rows[~same], lines[~same]
        t = rows[:, 0]
        notes.append(f"{name}: {n_back} time step(s) go backwards; rows sorted by time and "
                     f"{int(same.sum())} exact duplicate row(s) dropped")
    check_values(rows[:, width - 7:], f"cannot read '{show_path(path)}' as poses",
                 lines.tolist())
    if t is not None:
        if not np.all(np.isfinite(t)):
            k = int(np.flatnonzero(~np.isfinite(t))[0])
            raise DataFileError(f"{name}: line {int(lines[k])} has no finite time ({t[k]})")
        t = check_time_unit(t, time_unit, name)
    xyz = rows[:, width - 7: width - 4]
    q = rows[:, width - 4:]
    norm = np.linalg.norm(q, axis=1)
    bad = ~(np.isfinite(norm) & (norm > 0.5) & (norm < 1.5))
    if np.any(bad):
        k = int(np.flatnonzero(bad)[0])
        raise DataFileError(f"{name}: line {int(lines[k])} does not hold a unit quaternion "
                            f"(norm {norm[k]:.3g})")
    D = Displacement.from_quaternion_translation(q / norm[:, None], xyz, scalar_first=False)
    return PoseStream(t, D, tuple(notes))
