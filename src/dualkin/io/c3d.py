"""Reading marker trajectories from C3D files (through the optional ``ezc3d`` package)."""

from __future__ import annotations

import re
import struct
from typing import Any, BinaryIO

import numpy as np

from .._markers import MarkerData
from ..errors import DataFileError
from ._common import PathLike, check_readable, describe_os_error, one_line, unit_factor

__all__ = ["read_c3d"]

_HEADER_BYTES = 512
_C3D_SIGNATURE = 0x50  # second byte of every C3D file
_BIG_ENDIAN_PROCESSOR = 86  # MIPS; 84 (Intel) and 85 (DEC) store integers little-endian


def _header_frame_count(fh: BinaryIO, head: bytes) -> int | None:
    """Number of frames the raw C3D header announces (words 4 and 5), None if unreadable.

    ezc3d silently reads what is there and rewrites its header to match, so a
    truncated file can only be detected from the raw bytes.
    """
    try:
        fh.seek((head[0] - 1) * _HEADER_BYTES + 3)  # parameter section, processor type
        proc = fh.read(1)
    except (OSError, ValueError):
        return None
    if len(proc) != 1:
        return None
    order = ">" if proc[0] == _BIG_ENDIAN_PROCESSOR else "<"
    first, last = struct.unpack(f"{order}HH", head[6:10])
    return last - first + 1 if last >= first >= 0 else None  # some writers count from 0


def _ezc3d_message(exc: BaseException) -> str:
    """ezc3d's message without its advice about ``ignoreBadFormatting`` and iostream noise."""
    msg = re.sub(r"(?i)\s*if you want to ignore this error.*?(?=:|$)", "", str(exc))
    msg = re.sub(r"(?i):?\s*iostream error", "", msg).strip(" .:")
    return one_line(f"ezc3d says {msg!r}" if msg else f"ezc3d failed ({type(exc).__name__})")


def _param(params: Any, group: str, name: str) -> list[Any] | None:
    """``params[group][name]["value"]`` as a list, or None when absent or empty."""
    try:
        value = params[group][name]["value"]
    except (KeyError, TypeError, IndexError):
        return None
    if isinstance(value, np.ndarray):
        value = value.ravel().tolist()
    elif isinstance(value, (str, bytes)):
        value = [value]
    else:
        value = list(value)
    return value or None


def _labels(params: Any, n: int) -> list[str]:
    """POINT:LABELS, continued by LABELS2, LABELS3… (files with more than 255 markers)."""
    labels = [str(v) for v in (_param(params, "POINT", "LABELS") or [])]
    k = 2
    while len(labels) < n:
        more = _param(params, "POINT", f"LABELS{k}")
        if more is None:
            break
        labels.extend(str(v) for v in more)
        k += 1
    labels = labels[:n]
    labels.extend("" for _ in range(n - len(labels)))  # unnamed -> "M0xx" in MarkerData
    return labels


def read_c3d(path: PathLike) -> MarkerData:
    """Read the marker trajectories (POINT data) of a C3D file.

    Needs the optional dependency ``ezc3d`` (``pip install 'dualkin[c3d]'``).  Samples
    that the file marks invalid (negative residual) are NaN; analog data are ignored.

    Parameters
    ----------
    path : str or os.PathLike
        A ``.c3d`` file.

    Returns
    -------
    MarkerData
        ``points`` of shape (T, n, 3) in the file's units (POINT:UNITS, ``"mm"`` if the
        file does not say), ``rate`` from POINT:RATE, ``first_frame`` from the header
        (0-based), labels from POINT:LABELS (and LABELS2…).

    Raises
    ------
    DataFileError
        Missing file; ``ezc3d`` not installed; a file that is not a C3D (wrong signature,
        text), is truncated, holds no markers, or has an unusable rate or units.
    """
    p = check_readable(path)
    where = f"cannot read '{path}' as a C3D file"
    try:
        size = p.stat().st_size
        with p.open("rb") as fh:
            head = fh.read(_HEADER_BYTES)
            announced = (
                _header_frame_count(fh, head)
                if len(head) == _HEADER_BYTES and head[0] >= 2
                else None
            )
    except OSError as exc:
        raise DataFileError(f"cannot read '{path}': {describe_os_error(exc)}") from exc
    if size == 0:
        raise DataFileError(f"{where}: the file is empty")
    if len(head) < _HEADER_BYTES or head[1] != _C3D_SIGNATURE:
        kind = "text" if b"\x00" not in head else "binary data"
        raise DataFileError(
            f"{where}: no C3D header signature (it looks like {kind}, {size} bytes)"
        )
    try:
        import ezc3d  # optional dependency, imported lazily
    except ImportError as exc:
        raise DataFileError(
            f"cannot read '{path}': reading C3D files needs ezc3d; "
            "install it with pip install 'dualkin[c3d]'"
        ) from exc
    try:
        c3d = ezc3d.c3d(str(path))
        raw = np.asarray(c3d["data"]["points"], dtype=np.float64)
        params = c3d["parameters"]
        header = c3d["header"]["points"]
        try:
            residuals = np.asarray(c3d["data"]["meta_points"]["residuals"], dtype=np.float64)
        except (KeyError, TypeError):
            residuals = None
    except Exception as exc:  # ezc3d raises RuntimeError / IOError with C++ messages
        if isinstance(exc, OSError) and exc.errno is not None:
            raise DataFileError(f"{where}: {describe_os_error(exc)}") from exc
        raise DataFileError(f"{where}: {_ezc3d_message(exc)}") from exc

    if raw.ndim != 3 or raw.shape[0] < 3:
        raise DataFileError(f"{where}: unexpected point array of shape {raw.shape}")
    n_markers, n_frames = raw.shape[1], raw.shape[2]
    if n_markers == 0:
        raise DataFileError(f"{where}: it holds no marker trajectories (POINT:USED = 0)")

    first = int(header.get("first_frame", 0))
    # (a header count below what ezc3d found is the 16-bit overflow of long recordings)
    if announced is not None and n_frames < announced:
        raise DataFileError(
            f"{where}: the file is truncated (its header announces {announced} frames, "
            f"only {n_frames} are complete)"
        )
    if n_frames == 0:
        raise DataFileError(f"{where}: it holds no frames")

    points = np.ascontiguousarray(np.transpose(raw[:3], (2, 1, 0)))  # (3, n, T) -> (T, n, 3)
    if residuals is not None and residuals.shape[-2:] == (n_markers, n_frames):
        invalid = (residuals.reshape(-1, n_markers, n_frames)[0] < 0).T  # (T, n)
        points[invalid] = np.nan

    rate_values = _param(params, "POINT", "RATE")
    rate = float(rate_values[0]) if rate_values else float(header.get("frame_rate", 0.0))
    if not (np.isfinite(rate) and rate > 0):
        raise DataFileError(f"{where}: the point rate is {rate:g} Hz")

    unit_values = _param(params, "POINT", "UNITS")
    unit_text = str(unit_values[0]).strip() if unit_values else ""
    try:
        units, factor = unit_factor(unit_text or "mm")
    except ValueError as exc:
        raise DataFileError(f"{where}: {exc}") from None
    if factor != 1.0:
        points *= factor

    return MarkerData(
        labels=tuple(_labels(params, n_markers)),
        points=points,
        rate=rate,
        units=units,
        first_frame=first,
        source=str(path),
    )
