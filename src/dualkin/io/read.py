"""Reading marker files of any supported format: :func:`read_markers`."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from .._markers import MarkerData
from ..errors import DataFileError
from ._common import PathLike, check_readable
from .c3d import read_c3d
from .trc import read_trc
from .vicon import read_vicon_csv

__all__ = ["MARKER_READERS", "read_markers"]

#: Reader of each supported (lower-case) extension.
MARKER_READERS: dict[str, Callable[[PathLike], MarkerData]] = {
    ".c3d": read_c3d,
    ".trc": read_trc,
    ".csv": read_vicon_csv,
}


def read_markers(path: PathLike, *, units: str | None = None) -> MarkerData:
    """Read marker trajectories, choosing the reader from the file extension.

    Parameters
    ----------
    path : str or os.PathLike
        A ``.c3d`` (:func:`read_c3d`), ``.trc`` (:func:`read_trc`) or ``.csv``
        (:func:`read_vicon_csv`) file; the extension is case-insensitive.
    units : {None, "mm", "m"}, optional
        Convert the points to these units; None keeps the file's units.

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
    >>> write_trc(path, MarkerData(["A", "B", "C"], np.zeros((5, 3, 3)), rate=50, units="mm"))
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
    data = reader(path)
    return data if units is None else data.to_units(units)
