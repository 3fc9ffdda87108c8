"""Reading marker files of any supported format: :func:`read_markers`."""

from __future__ import annotations

import contextvars
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

from .._markers import MarkerData
from ..errors import DataFileError
from ._common import PathLike, check_readable
from .c3d import read_c3d
from .trc import read_trc
from .vicon import read_vicon_csv

__all__ = ["MARKER_READERS", "read_markers", "strict_default", "strict_reading"]

#: Reader of each supported (lower-case) extension; each takes ``strict=``.
MARKER_READERS: dict[str, Callable[..., MarkerData]] = {
    ".c3d": read_c3d,
    ".trc": read_trc,
    ".csv": read_vicon_csv,
}


_STRICT: contextvars.ContextVar[bool] = contextvars.ContextVar("dualkin_strict", default=False)


@contextmanager
def strict_reading(strict: bool = True) -> Iterator[None]:
    """Make :func:`read_markers` strict (its default ``strict=None``) inside the block.

    The CLI's ``--strict`` uses it around a command.

    Examples
    --------
    >>> with strict_reading():
    ...     pass
    """
    token = _STRICT.set(bool(strict))
    try:
        yield
    finally:
        _STRICT.reset(token)


def strict_default() -> bool:
    """Whether :func:`read_markers` is strict by default here (inside :func:`strict_reading`).

    Examples
    --------
    >>> with strict_reading():
    ...     strict_default()
    True
    """
    return _STRICT.get()


def read_markers(path: PathLike, *, units: str | None = None,
                 strict: bool | None = None) -> MarkerData:
    """Read marker trajectories, choosing the reader from the file extension.

    Parameters
    ----------
    path : str or os.PathLike
        A ``.c3d`` (:func:`read_c3d`), ``.trc`` (:func:`read_trc`) or ``.csv``
        (:func:`read_vicon_csv`) file; the extension is case-insensitive.
    units : {None, "mm", "m"}, optional
        Convert the points to these units; None keeps the file's units.
    strict : bool, optional
        Refuse a recording that holds fewer frames than it announces (a C3D file whose
        header and POINT:FRAMES announce more frames than its data hold; a TRC file cut
        inside its last row), instead of reading its complete frames with a
        :class:`~dualkin.errors.DataWarning`.  None: False, or True inside
        :func:`strict_reading` (the CLI's ``--strict``).

    Returns
    -------
    MarkerData
        ``points`` of shape (T, n, 3), NaN where a marker is missing.

    Raises
    ------
    DataFileError
        Missing file, unsupported extension (the message lists the supported ones),
        or a file that is not what its extension says.
    ValueError
        ``units`` other than mm or m.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from dualkin.io import MarkerData, write_trc
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "trial.trc"
    >>> write_trc(path, MarkerData(["A", "B", "C"], np.ones((5, 3, 3)), rate=50, units="mm"))
    >>> read_markers(path, units="m")
    MarkerData(3 markers x 5 frames at 50 Hz in m from '...trial.trc')
    """
    suffix = Path(path).suffix.lower()
    reader = MARKER_READERS.get(suffix)
    if reader is None:
        check_readable(path)
        supported = ", ".join(MARKER_READERS)
        raise DataFileError(
            f"cannot read '{path}': unknown marker file type {suffix or '(no extension)'!r}; "
            f"supported: {supported}"
        )
    data = reader(path, strict=_STRICT.get() if strict is None else bool(strict))
    return data if units is None else data.to_units(units)
