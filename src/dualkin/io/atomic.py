"""Atomic output: every output of a command checked before any work, committed all or none.

:class:`OutputSet` is the one place where dualkin writes files.  A command creates one,
:meth:`~OutputSet.add`\\ s every output path *before doing any work* — each is checked
then (allowed extension, not a directory or a special file, not an input, not given
twice, its directory exists, it does not exist unless ``force``) and a hidden temporary
file is created beside it, which proves the directory writable — then writes each
output into its temporary file, whole or in chunks (:meth:`~OutputSet.write_bytes`,
:meth:`~OutputSet.write_text`, :meth:`~OutputSet.open`), and leaves the ``with`` block:
the temporary files are then renamed into place together.  If anything fails — a
check, the computation, a write (disk full), a rename, Ctrl-C — every temporary file is
removed and no output is left (outputs already renamed are taken back; a file that
``force`` replaced is restored)::

    from dualkin.io import OutputSet

    with OutputSet(force=args.force, inputs=[args.file]) as outputs:
        table = outputs.add(args.output, suffixes=(".csv", ".json"))  # None if not asked
        plot = outputs.add(args.plot, suffixes=(".png",))
        result = work()                                   # only after every check passed
        if table is not None:
            with outputs.open(table) as fh:               # stream: bounded memory
                for chunk in result.chunks():
                    fh.write(chunk)
        if plot is not None:
            outputs.write_bytes(plot, result.png())
    # here every output exists, complete; or none does

:func:`atomic_write_bytes` and :func:`atomic_write_text` are the one-file shorthands.
"""

from __future__ import annotations

import contextlib
import os
import stat
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from types import TracebackType
from typing import IO

from .. import _interrupt
from .._text import printable
from ..errors import DataFileError
from ._common import PathLike, _file_kind, describe_os_error

__all__ = ["OutputExistsError", "OutputSet", "atomic_write_bytes", "atomic_write_text"]


class OutputExistsError(DataFileError, FileExistsError):
    """The output file exists and overwriting was not asked for (``force=False``).

    Both a :class:`~dualkin.errors.DataFileError` (hence a ``ValueError``) and a
    ``FileExistsError``.
    """


_FLAGS = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0)


def _temp_name(target: Path) -> Path:
    return target.with_name(f".{target.name}.{os.urandom(4).hex()}.tmp")


def _create_temp(target: Path) -> Path:
    """Create an empty temporary file beside ``target`` (O_EXCL, random name)."""
    while True:
        tmp = _temp_name(target)
        try:
            fd = os.open(tmp, _FLAGS, 0o666)  # filtered by the umask: ordinary permissions
        except FileExistsError:
            continue
        os.close(fd)
        return tmp


def _same_file(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except (OSError, ValueError):
        try:
            return a.resolve() == b.resolve()
        except (OSError, RuntimeError, ValueError):
            return False


class _Output:
    __slots__ = ("backup", "existed", "force", "path", "placed", "shown", "tmp", "written")

    def __init__(self, path: Path, tmp: Path, existed: bool, force: bool) -> None:
        self.force = force
        self.path = path
        self.tmp = tmp
        self.existed = existed
        self.shown = printable(os.fspath(path))
        self.written = False
        self.placed = False
        self.backup: Path | None = None


class OutputSet:
    """The outputs of one command: checked before any work, then written all or none.

    See the module docstring for the pattern.  Use it as a context manager: leaving the
    block normally commits (renames every written output into place), leaving it by an
    exception (``KeyboardInterrupt`` included) discards everything.  An output that was
    added but never written is not created.

    Parameters
    ----------
    force : bool, default False
        Outputs may replace existing files.
    inputs : iterable of path-like, optional
        The command's input files: an output naming one of them (by any name, e.g. a
        symbolic link) is refused, with or without ``force``.

    Raises
    ------
    OutputExistsError
        From :meth:`add`, when the output exists and ``force`` is false.
    DataFileError
        From :meth:`add` for every other refused path, from the writes and from
        :meth:`commit` when the file system fails (the message names the path and
        the reason: ``"cannot write 'a.csv': no space left on device"``).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> with OutputSet() as out:
    ...     a = out.add(d / "a.txt")
    ...     b = out.add(d / "b.txt")
    ...     out.write_text(a, "one")
    ...     out.write_text(b, "two")
    >>> sorted(p.name for p in d.iterdir())
    ['a.txt', 'b.txt']
    >>> with OutputSet(force=True) as out:
    ...     a = out.add(d / "a.txt")
    ...     c = out.add(d / "c.txt")
    ...     out.write_text(a, "changed")
    ...     raise RuntimeError("the computation failed")
    Traceback (most recent call last):
    ...
    RuntimeError: the computation failed
    >>> sorted(p.name for p in d.iterdir()), (d / "a.txt").read_text()
    (['a.txt', 'b.txt'], 'one')
    >>> OutputSet().add(d)
    Traceback (most recent call last):
    ...
    dualkin.errors.DataFileError: cannot write '...': it is a directory
    """

    def __init__(self, *, force: bool = False, inputs: Iterable[PathLike] = ()) -> None:
        self.force = bool(force)
        self.inputs = [Path(p) for p in inputs]
        self._outputs: dict[Path, _Output] = {}
        self._token: int | None = None
        self._closed = False

    # ----------------------------------------------------------------- checks
    def add(self, path: PathLike | None, *, suffixes: Sequence[str] | None = None,
            force: bool | None = None) -> Path | None:
        """Check ``path`` as an output and reserve its temporary file; None passes through.

        Parameters
        ----------
        path : path-like or None
            The output file (None: this output was not asked for; returns None).
        suffixes : sequence of str, optional
            Allowed extensions, lower case with the dot (``(".csv", ".json")``).
        force : bool, optional
            Overwrite this output if it exists (default: the set's ``force``), e.g. a
            metadata sidecar that always follows its table.

        Returns
        -------
        Path or None
            ``Path(path)``, the key for the write methods.

        Examples
        --------
        >>> import tempfile, pathlib
        >>> d = pathlib.Path(tempfile.mkdtemp())
        >>> out = OutputSet()
        >>> out.add(d / "a.csv", suffixes=(".csv",)).name, out.add(None)
        ('a.csv', None)
        >>> out.add(d / "a.txt", suffixes=(".csv",))
        Traceback (most recent call last):
        ...
        dualkin.errors.DataFileError: output '...a.txt': use a .csv file name
        >>> out.discard()
        """
        if path is None:
            return None
        if self._closed:
            raise RuntimeError("OutputSet: add() after commit or discard")
        target = Path(path)
        shown = printable(os.fspath(target))
        if suffixes is not None and target.suffix.lower() not in suffixes:
            raise DataFileError(f"output '{shown}': use a {' or '.join(suffixes)} file name")
        try:
            info: os.stat_result | None = target.lstat()
        except FileNotFoundError:
            info = None
        except (OSError, ValueError) as exc:
            why = describe_os_error(exc) if isinstance(exc, OSError) else str(exc)
            raise DataFileError(f"cannot write '{shown}': {why}") from exc
        if info is not None:
            mode = info.st_mode
            if stat.S_ISLNK(mode):  # a link: judge what it points to (if anything)
                with contextlib.suppress(OSError):
                    mode = target.stat().st_mode
            if not stat.S_ISREG(mode) and not stat.S_ISLNK(mode):
                raise DataFileError(f"cannot write '{shown}': {_file_kind(mode)}")
            for i in self.inputs:
                if _same_file(target, i):
                    raise DataFileError(
                        f"refusing to write output over the input file '{printable(str(i))}'")
            if not (self.force if force is None else force):
                raise OutputExistsError(f"'{shown}' exists; use --force to overwrite")
        for other in self._outputs.values():
            if other.path == target or (info is not None and _same_file(other.path, target)):
                raise DataFileError(f"'{shown}' names the same file as another output")
        parent = target.parent
        if not parent.is_dir():
            what = "is not a directory" if parent.exists() else "does not exist"
            raise DataFileError(
                f"cannot write '{shown}': directory '{printable(str(parent))}' {what}")
        try:
            tmp = _create_temp(target)
        except OSError as exc:
            raise DataFileError(f"cannot write '{shown}': {describe_os_error(exc)}") from exc
        self._outputs[target] = _Output(target, tmp, info is not None,
                                        self.force if force is None else force)
        if self._token is None:
            self._token = _interrupt.register(self._remove_temps)
        return target

    def __contains__(self, path: object) -> bool:
        return isinstance(path, (str, os.PathLike)) and Path(path) in self._outputs

    @property
    def paths(self) -> list[Path]:
        """The outputs added so far, in order."""
        return list(self._outputs)

    # ----------------------------------------------------------------- writes
    def _get(self, path: PathLike) -> _Output:
        try:
            return self._outputs[Path(path)]
        except KeyError:
            raise KeyError(f"OutputSet: {os.fspath(path)!r} was not added") from None

    @contextlib.contextmanager
    def open(self, path: PathLike) -> Iterator[IO[bytes]]:
        """A binary file open on the temporary file of ``path`` (write, or stream, into it).

        The output counts as written when the block ends without an exception; the
        data are flushed to disk then.

        Examples
        --------
        >>> import tempfile, pathlib
        >>> d = pathlib.Path(tempfile.mkdtemp())
        >>> with OutputSet() as out:
        ...     p = out.add(d / "big.txt")
        ...     with out.open(p) as fh:
        ...         for i in range(3):
        ...             _ = fh.write(f"chunk {i}\\n".encode())
        >>> (d / "big.txt").read_text().splitlines()
        ['chunk 0', 'chunk 1', 'chunk 2']
        """
        out = self._get(path)
        try:
            fh = open(out.tmp, "wb")
        except OSError as exc:
            raise DataFileError(f"cannot write '{out.shown}': {describe_os_error(exc)}") from exc
        ok = False
        try:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
            ok = True
        except OSError as exc:
            raise DataFileError(f"cannot write '{out.shown}': {describe_os_error(exc)}") from exc
        finally:
            with contextlib.suppress(OSError):
                fh.close()
            out.written = ok

    def write_bytes(self, path: PathLike, data: bytes) -> None:
        """The whole content of output ``path``.

        Examples
        --------
        >>> import tempfile, pathlib
        >>> d = pathlib.Path(tempfile.mkdtemp())
        >>> with OutputSet() as out:
        ...     out.write_bytes(out.add(d / "a.bin"), b"\\x00\\x01")
        >>> (d / "a.bin").read_bytes()
        b'\\x00\\x01'
        """
        with self.open(path) as fh:
            fh.write(bytes(data))

    def write_text(self, path: PathLike, text: str) -> None:
        """The whole content of output ``path``, as UTF-8 (newlines as given).

        Examples
        --------
        >>> import tempfile, pathlib
        >>> d = pathlib.Path(tempfile.mkdtemp())
        >>> with OutputSet() as out:
        ...     out.write_text(out.add(d / "a.txt"), "µm\\n")
        >>> (d / "a.txt").read_text(encoding="utf-8")
        'µm\\n'
        """
        self.write_bytes(path, text.encode("utf-8"))

    # ------------------------------------------------------- commit / discard
    def commit(self) -> list[Path]:
        """Rename every written output into place (all, or none on failure).

        Interrupts are held back meanwhile.  Returns the paths written, in order.
        (Leaving a ``with`` block normally calls it.)

        Examples
        --------
        >>> import tempfile, pathlib
        >>> d = pathlib.Path(tempfile.mkdtemp())
        >>> out = OutputSet()
        >>> out.write_text(out.add(d / "a.txt"), "a")
        >>> sorted(p.name for p in d.iterdir() if not p.name.startswith("."))
        []
        >>> [p.name for p in out.commit()]
        ['a.txt']
        """
        if self._closed:
            return [o.path for o in self._outputs.values() if o.placed]
        done: list[_Output] = []
        with _interrupt.deferred():
            try:
                for out in self._outputs.values():
                    if out.written:
                        self._place(out)
                        done.append(out)
            except BaseException:
                self._roll_back(done)
                self.discard()
                raise
            for out in done:
                if out.backup is not None:
                    with contextlib.suppress(OSError):
                        os.unlink(out.backup)
                    out.backup = None
            self.discard()  # temporaries of outputs never written
        return [o.path for o in done]

    def _place(self, out: _Output) -> None:
        try:
            if out.force:
                if out.path.exists():  # keep the old file until every output is in place
                    backup = _temp_name(out.path)
                    try:
                        os.link(out.path, backup)
                        out.backup = backup
                    except OSError:
                        out.backup = None
                else:
                    out.existed = False
                os.replace(out.tmp, out.path)
            else:
                try:  # a hard link fails if the target appeared meanwhile: no silent overwrite
                    os.link(out.tmp, out.path)
                except FileExistsError:
                    raise OutputExistsError(
                        f"'{out.shown}' exists; use --force to overwrite") from None
                except OSError:  # a file system without hard links
                    if out.path.exists():
                        raise OutputExistsError(
                            f"'{out.shown}' exists; use --force to overwrite") from None
                    os.replace(out.tmp, out.path)
                else:
                    os.unlink(out.tmp)
                out.existed = False
        except OutputExistsError:
            raise
        except OSError as exc:
            raise DataFileError(f"cannot write '{out.shown}': {describe_os_error(exc)}") from exc
        out.placed = True

    @staticmethod
    def _roll_back(done: list[_Output]) -> None:
        for out in reversed(done):
            with contextlib.suppress(OSError):
                if out.backup is not None:
                    os.replace(out.backup, out.path)
                    out.backup = None
                elif not out.existed:
                    os.unlink(out.path)
            out.placed = False

    def _remove_temps(self) -> None:
        """The clean-up run by the interrupt handler (never during a commit)."""
        for out in self._outputs.values():
            for p in (None if out.placed else out.tmp, out.backup):
                if p is not None:
                    with contextlib.suppress(OSError):
                        os.unlink(p)

    def discard(self) -> None:
        """Remove every temporary file (outputs already committed stay).

        (Leaving a ``with`` block by an exception calls it.)

        Examples
        --------
        >>> import tempfile, pathlib
        >>> d = pathlib.Path(tempfile.mkdtemp())
        >>> out = OutputSet()
        >>> out.write_text(out.add(d / "a.txt"), "a")
        >>> out.discard()
        >>> list(d.iterdir())
        []
        """
        for out in self._outputs.values():
            if not out.placed:
                with contextlib.suppress(OSError):
                    os.unlink(out.tmp)
            if out.backup is not None:
                with contextlib.suppress(OSError):
                    os.unlink(out.backup)
                out.backup = None
        self._closed = True
        if self._token is not None:
            _interrupt.unregister(self._token)
            self._token = None

    def __enter__(self) -> OutputSet:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if exc_type is None:
            self.commit()
        else:
            self.discard()


def atomic_write_bytes(path: PathLike, data: bytes, *, force: bool = False) -> None:
    """Write ``data`` to ``path`` atomically.

    The bytes go to a hidden temporary file in the same directory, which is flushed
    to disk and then renamed over ``path``: readers see either the old file or the
    complete new one, and on any error (including ``KeyboardInterrupt``) the
    temporary file is removed and ``path`` is left untouched.  (An
    :class:`OutputSet` of one file.)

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
        ``path`` is a directory or a special file, its directory does not exist, or
        writing fails.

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
    with OutputSet(force=force) as outputs:
        target = outputs.add(path)
        assert target is not None
        outputs.write_bytes(target, data)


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

