"""Input and output: marker files (C3D, TRC, Vicon CSV), pose files, atomic writing.

Marker files are written by :func:`write_c3d` and :func:`write_trc`.

Typical use::

    from dualkin.io import read_markers
    md = read_markers("trial.c3d", units="m")   # MarkerData, points (T, n, 3)
    arm = md.select("ArmR*")                    # (T, 3, 3) for ArmR1..3

Every reader returns a :class:`MarkerData` with ``points`` of shape (T, n, 3) and NaN
where a marker is missing, and raises :class:`~dualkin.errors.DataFileError` with a
one-line message for a file it cannot use (only regular files are read, their size
checked first; C3D files go through dualkin's own strict reader).  Suspicious but
readable content gives a :class:`~dualkin.errors.DataWarning`.  Labels and file names
from files are shown through :func:`printable`.  Writers go through :class:`OutputSet`
(:func:`atomic_write_bytes` for one file): every output of a command is checked before
any work and all are committed together, so a failed or interrupted run never leaves a
partial file.  :func:`write_table` writes result tables (CSV, JSON or parquet; CSV text
in chunks), with one rule for JSON: non-finite numbers are null.
"""

from __future__ import annotations

from .._markers import MarkerData, label_groups
from ._common import printable
from .atomic import OutputExistsError, OutputSet, atomic_write_bytes, atomic_write_text
from .c3d import read_c3d
from .poses import read_poses, write_poses
from .read import read_markers, strict_reading
from .tables import write_table
from .trc import read_trc
from .vicon import read_vicon_csv
from .write import write_c3d, write_trc

__all__ = [
    "MarkerData",
    "OutputExistsError",
    "OutputSet",
    "atomic_write_bytes",
    "atomic_write_text",
    "label_groups",
    "printable",
    "read_c3d",
    "read_markers",
    "read_poses",
    "read_trc",
    "read_vicon_csv",
    "strict_reading",
    "write_c3d",
    "write_poses",
    "write_table",
    "write_trc",
]
