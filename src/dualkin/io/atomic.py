"""Atomic output: write a temporary file beside the target, then rename it into place."""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

from ..errors import DataFileError
from ._common import PathLike, describe_os_error

__all__ = ["OutputExistsError", "atomic_write_bytes", "atomic_write_text"]


class OutputExistsError(DataFileError, FileExistsError):
    """The output file exists and overwriting was not asked for (``force=False``).

    Both a :class:`~dualkin.errors.DataFileError` (hence a ``ValueError``) and a
    ``FileExistsError``.
    """


_FLAGS = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0)


def _temp_name(target: Path) -> Path:
    return target.with_name(f".{target.name}.{os.urandom(4).hex()}.tmp")


def atomic_write_bytes(path: PathLike, data: bytes, *, force: bool = False) -> None:
    """Write ``data`` to ``path`` atomically.

    The bytes go to a hidden temporary file in the same directory, which is flushed
    to disk and then renamed over ``path``: readers see either the old file or the
    complete new one, and on any error (including ``KeyboardInterrupt``) the
    temporary file is removed and ``path`` is left untouched.

    Parameters
    ----------
    path : str or os.PathLike
        Output file; its directory must exist.
    data : bytes
        The contents, shape (n_bytes,).
    force : bool, default False
        Overwrite ``path`` if it exists.

    Raises
    ------
    OutputExistsError
        ``path`` exists and ``force`` is false (``"... exists; use --force to
        overwrite"``); a subclass of both ``DataFileError`` and ``FileExistsError``.
    DataFileError
        ``path`` is a directory, its directory does not exist, or writing fails.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "a.bin"
    >>> atomic_write_bytes(out, b"abc")
    >>> atomic_write_bytes(out, b"xyz")
    Traceback (most recent call last):
    ...
    dualkin.io.atomic.OutputExistsError: '...a.bin' exists; use --force to overwrite
    >>> atomic_write_bytes(out, b"xyz", force=True); out.read_bytes()
    b'xyz'
    """
    target = Path(path)
    if target.is_dir():
        raise DataFileError(f"cannot write '{path}': it is a directory")
    parent = target.parent
    if not parent.is_dir():
        raise DataFileError(f"cannot write '{path}': directory '{parent}' does not exist")
    if not force and (target.exists() or target.is_symlink()):
        raise OutputExistsError(f"'{path}' exists; use --force to overwrite")
    payload = bytes(data)

    tmp: Path | None = None
    try:
        # O_EXCL + a random name: never clobber another writer's temporary file; mode 0o666
        # is filtered by the umask, so the result has ordinary permissions
        while True:
            tmp = _temp_name(target)
            try:
                fd = os.open(tmp, _FLAGS, 0o666)
                break
            except FileExistsError:
                continue
        with os.fdopen(fd, "wb") as fh:
            fh.write(payload)
            fh.flush()
            os.fsync(fh.fileno())
        if force:
            os.replace(tmp, target)
        else:
            try:  # hard link fails if the target appeared meanwhile: no silent overwrite
                os.link(tmp, target)
            except FileExistsError:
                raise OutputExistsError(f"'{path}' exists; use --force to overwrite") from None
            except OSError:  # file system without hard links
                os.replace(tmp, target)
            else:
                os.unlink(tmp)
        tmp = None
    except OutputExistsError:
        raise
    except OSError as exc:
        raise DataFileError(f"cannot write '{path}': {describe_os_error(exc)}") from exc
    finally:
        if tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp)


def atomic_write_text(path: PathLike, text: str, *, force: bool = False) -> None:
    """Write ``text`` (UTF-8, newlines as given) to ``path`` atomically.

    Parameters
    ----------
    path : str or os.PathLike
        Output file; its directory must exist.
    text : str
        The contents.
    force : bool, default False
        Overwrite ``path`` if it exists.

    Raises
    ------
    OutputExistsError
        ``path`` exists and ``force`` is false.
    DataFileError
        ``path`` is a directory, its directory does not exist, or writing fails.

    See Also
    --------
    atomic_write_bytes : the same for bytes.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "notes.txt"
    >>> atomic_write_text(out, "elbow, trial 3\\n")
    >>> out.read_text()
    'elbow, trial 3\\n'
    """
    atomic_write_bytes(path, text.encode("utf-8"), force=force)
