"""Ctrl-C and SIGTERM for the ``dualkin`` command (private; standard library only).

The command must answer an interrupt at any moment — during the imports of its first
few hundred milliseconds too, where a ``KeyboardInterrupt`` would surface as a traceback
from numpy's or matplotlib's import machinery — with exactly one line,
``dualkin: interrupted``, and exit status 130 (143 and ``dualkin: terminated`` for
SIGTERM), leaving no partial output.  :func:`install` replaces the handlers of SIGINT and
SIGTERM by one that runs the registered clean-ups (the temporary files of
:class:`dualkin.io.OutputSet`), writes that line straight to file descriptor 2 and ends
the process with ``os._exit`` — no exception travels through half-imported modules.

:func:`install_if_command` is called first thing by ``dualkin/__init__.py``: it installs
the handlers only when this process *is* the dualkin command (``python -m dualkin`` or the
``dualkin`` console script), never in a program that merely imports the library.
:func:`deferred` holds interrupts back while outputs are being renamed into place, so an
interrupt leaves either all outputs of a command or none.
"""

from __future__ import annotations

import os
import signal
import sys
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # imports kept to the minimum: this runs before numpy is imported
    from collections.abc import Callable
    from types import FrameType, TracebackType

__all__ = ["deferred", "install", "install_if_command", "installed", "register", "unregister"]

_cleanups: dict[int, Callable[[], None]] = {}
_next_token = 0
_defer_depth = 0
_pending: int | None = None
_installed = False

_MESSAGES: dict[int, tuple[bytes, int]] = {
    int(signal.SIGINT): (b"dualkin: interrupted\n", 130),
    int(signal.SIGTERM): (b"dualkin: terminated\n", 143),
}


def register(fn: Callable[[], None]) -> int:
    """Run ``fn`` (best effort) if the process is interrupted; returns a token."""
    global _next_token
    _next_token += 1
    _cleanups[_next_token] = fn
    return _next_token


def unregister(token: int) -> None:
    """Forget the clean-up registered under ``token``."""
    _cleanups.pop(token, None)


def _finish(signum: int) -> None:
    for fn in reversed(list(_cleanups.values())):
        try:
            fn()
        except BaseException:  # best effort while exiting
            pass
    message, status = _MESSAGES.get(signum, (b"dualkin: interrupted\n", 128 + signum))
    try:  # sys.stdout may be in the middle of a write: only try
        sys.stdout.flush()
    except BaseException:
        pass
    try:
        if os.isatty(2):
            message = b"\r\x1b[K" + message  # clear a progress line
        os.write(2, message)
    except OSError:
        pass
    os._exit(status)


def _handler(signum: int, frame: FrameType | None) -> None:
    global _pending
    if _defer_depth > 0:
        _pending = signum
        return
    _finish(signum)


class deferred:
    """Hold SIGINT/SIGTERM back inside the ``with`` block; act on one that came once it ends.

    Only effective once :func:`install` ran; otherwise a plain block (the caller's
    ``KeyboardInterrupt`` handling applies).
    """

    def __enter__(self) -> None:
        global _defer_depth
        _defer_depth += 1

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        global _defer_depth, _pending
        _defer_depth -= 1
        if _defer_depth == 0 and _pending is not None:
            signum, _pending = _pending, None
            _finish(signum)


def installed() -> bool:
    """Whether :func:`install` has replaced the handlers in this process."""
    return _installed


def install() -> bool:
    """Install the exiting handlers for SIGINT and SIGTERM (main thread only).

    Returns
    -------
    bool
        True if the handlers are in place.
    """
    global _installed
    if _installed:
        return True
    try:
        for sig in _MESSAGES:
            signal.signal(sig, _handler)
    except (ValueError, OSError):  # not the main thread (or interpreter)
        return False
    _installed = True
    return True


def _is_command() -> bool:
    """Whether this process is ``python -m dualkin`` or the ``dualkin`` console script."""
    argv = list(getattr(sys, "orig_argv", []))
    skip = False
    for i, arg in enumerate(argv[1:], start=1):
        if skip:  # the value of -X / -W
            skip = False
            continue
        if arg in ("-X", "-W"):
            skip = True
            continue
        if arg == "-m":
            return argv[i + 1 : i + 2] == ["dualkin"]
        if arg.startswith("-m"):
            return arg == "-mdualkin"
        if arg in ("-c", "-") or not arg.startswith("-"):
            break  # a script or -c code: look at the script's name below
    name = os.path.basename(sys.argv[0]) if sys.argv and sys.argv[0] else ""
    main = sys.modules.get("__main__")
    if getattr(main, "__spec__", None) is not None:
        return False
    if name in ("dualkin", "dualkin.exe", "dualkin-script.py"):
        return True
    return _script_imports_entry(getattr(main, "__file__", None))


def _script_imports_entry(path: object) -> bool:
    """Whether the running script (a console script under another name) imports
    ``dualkin.cli._entry``: its first kilobyte is looked at."""
    if not isinstance(path, str) or not path:
        return False
    try:
        with open(path, "rb") as fh:
            head = fh.read(1024)
    except OSError:
        return False
    return b"from dualkin.cli._entry import" in head or b"import dualkin.cli._entry" in head


def install_if_command() -> None:
    """:func:`install` when this process is the dualkin command (see the module docstring)."""
    try:
        if _is_command():
            install()
    except Exception:  # never break ``import dualkin``
        pass
