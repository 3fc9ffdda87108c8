"""The compute backend switch: plain numpy (default) or the compiled numba kernels.

``set_backend("numba")`` (or the environment variable ``DUALKIN_BACKEND=numba``
read at import) routes the per-pose primitives (log, exp, compose, apply, inv)
and the marker fit to fused kernels in :mod:`dualkin._numba`, for batches of at
least :data:`NUMBA_MIN_BATCH` elements; smaller batches stay on numpy, where the
kernels would not pay for their call overhead — except batches below
:data:`SMALL_BATCH` (a single pose), which take the per-pose path on either
backend: plain-float formulas with numpy, the compiled kernels with numba.
numba is imported only the first time a kernel is needed (``import dualkin``
never loads it).

Long batches are evaluated in chunks of :data:`CHUNK` elements on the numpy
path: the temporaries of a chunk stay in the CPU caches and memory stays bounded
(a few hundred bytes per element of a chunk, whatever the batch size).
"""

from __future__ import annotations

import os
import warnings
from types import ModuleType
from typing import Literal

__all__ = ["CHUNK", "NUMBA_MIN_BATCH", "SMALL_BATCH", "get_backend", "numba_kernels",
           "set_backend", "use_numba"]

#: Batch elements per chunk of the numpy path's long evaluations (fits, log, exp).
CHUNK = 8192

#: Smallest batch (number of poses or frames) for which the numba kernels are used.
NUMBA_MIN_BATCH = 2048

#: Batches of fewer poses than this (float64) take the per-pose path: the one-pose formulas of
#: :mod:`dualkin._kernels` on plain Python floats (the compiled kernels with the numba
#: backend), whose cost is a few µs per pose, where the whole-array path pays ~100 numpy calls
#: of fixed overhead whatever the batch size.
SMALL_BATCH = 32

_NAMES = ("numpy", "numba")
_state: dict[str, object] = {"backend": "numpy", "module": None}


def _load() -> ModuleType:
    mod = _state["module"]
    if mod is None:
        from importlib import import_module

        mod = import_module("dualkin._numba")  # imports numba (lazily: only here)
        _state["module"] = mod
    assert isinstance(mod, ModuleType)
    return mod


def set_backend(name: Literal["numpy", "numba"]) -> None:
    """Select the compute backend: ``"numpy"`` (default) or ``"numba"`` (``dualkin[fast]``).

    With ``"numba"``, batches of at least ``NUMBA_MIN_BATCH`` (2048) poses or
    frames use compiled per-pose kernels (same formulas, same results to
    rounding); smaller ones stay on numpy.  The environment variable
    ``DUALKIN_BACKEND`` sets the backend at import.

    Raises
    ------
    ValueError
        For a name other than "numpy" or "numba".
    ImportError
        For "numba" when numba is not installed.

    Examples
    --------
    >>> import dualkin as dk
    >>> dk.set_backend("numpy")
    >>> dk.get_backend()
    'numpy'
    """
    if name not in _NAMES:
        raise ValueError(f"set_backend: backend must be 'numpy' or 'numba', got {name!r}")
    if name == "numba":
        try:
            _load()
        except ImportError as exc:
            raise ImportError(
                "set_backend('numba') needs numba: pip install 'dualkin[fast]'"
            ) from exc
    _state["backend"] = name


def get_backend() -> str:
    """The name of the current compute backend ("numpy" or "numba").

    Examples
    --------
    >>> import dualkin as dk
    >>> dk.get_backend() in ("numpy", "numba")  # "numpy" unless DUALKIN_BACKEND says otherwise
    True
    """
    return str(_state["backend"])


def use_numba(n: int) -> bool:
    """Whether a batch of ``n`` elements goes to the numba kernels."""
    return _state["backend"] == "numba" and n >= NUMBA_MIN_BATCH


def numba_on() -> bool:
    """Whether the numba backend is selected (whatever the batch size)."""
    return _state["backend"] == "numba"


def numba_kernels() -> ModuleType:
    """The module of compiled kernels (imports numba on first use)."""
    return _load()


def _from_environment() -> None:
    name = os.environ.get("DUALKIN_BACKEND", "").strip().lower()
    if not name or name == "numpy":
        return
    if name != "numba":
        warnings.warn(f"DUALKIN_BACKEND={name!r} is not 'numpy' or 'numba'; using numpy",
                      RuntimeWarning, stacklevel=2)
        return
    try:  # numba itself is imported on first use, not here
        import importlib.util

        found = importlib.util.find_spec("numba") is not None
    except (ImportError, ValueError):
        found = False
    if not found:
        warnings.warn("DUALKIN_BACKEND=numba but numba is not installed "
                      "(pip install 'dualkin[fast]'); using numpy", RuntimeWarning, stacklevel=2)
        return
    _state["backend"] = "numba"


_from_environment()
