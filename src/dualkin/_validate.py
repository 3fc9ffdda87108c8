"""Validation and freezing helpers shared by every layer (private).

One place for the things every result class and constructor does: make array
fields read-only (:func:`freeze`), check tolerances (:func:`tolerance`), check the
core shape of an input (:func:`check_core_shape`), and raise naming the worst batch
element of a check (:func:`raise_at_worst`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from .errors import NotOrthogonalError, format_indices

__all__ = [
    "check_core_shape",
    "freeze",
    "frozen_array",
    "frozen_getstate",
    "frozen_setstate",
    "raise_at_worst",
    "tolerance",
    "worst_index",
]


def tolerance(value: Any, name: str, where: str, *, allow_zero: bool = False) -> float:
    """``float(value)``, refused unless a finite number > 0 (>= 0 with ``allow_zero``).

    A NaN tolerance would turn every ``deviation > tol`` test False and so accept
    anything; an infinite or negative one is as meaningless.

    Raises
    ------
    ValueError
        ``"from_matrix: tol must be a finite number > 0, got nan"``.

    Examples
    --------
    >>> tolerance(1e-6, "tol", "from_matrix")
    1e-06
    >>> tolerance(float("nan"), "tol", "from_matrix")
    Traceback (most recent call last):
    ...
    ValueError: from_matrix: tol must be a finite number > 0, got nan
    """
    try:
        t = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{where}: {name} must be a number, got {value!r}") from None
    ok = np.isfinite(t) and (t >= 0 if allow_zero else t > 0)
    if not ok:
        raise ValueError(
            f"{where}: {name} must be a finite number {'>=' if allow_zero else '>'} 0, "
            f"got {value!r}"
        )
    return t


def frozen_array(value: Any) -> np.ndarray:
    """A read-only ndarray holding ``value`` (owned: views and foreign buffers are copied)."""
    arr = np.asarray(value)
    if not arr.flags.owndata or arr.base is not None:
        arr = arr.copy()
    arr.setflags(write=False)
    return arr


def freeze(obj: Any) -> None:
    """Make every ndarray attribute of a (frozen) dataclass instance read-only.

    Views are copied first, so that freezing never changes the caller's array.
    """
    for name, value in vars(obj).items():
        if isinstance(value, np.ndarray):
            object.__setattr__(obj, name, frozen_array(value))


def _slot_names(cls: type) -> list[str]:
    names: list[str] = []
    for klass in cls.__mro__:
        slots = klass.__dict__.get("__slots__", ())
        for name in (slots,) if isinstance(slots, str) else slots:
            if name not in ("__dict__", "__weakref__") and name not in names:
                names.append(name)
    return names


def frozen_getstate(obj: Any, reset: dict[str, Any] | None = None) -> dict[str, Any]:
    """The state of a frozen object with ``__slots__`` for pickle and copy: every set
    slot (and ``__dict__`` entry), with the fields in ``reset`` replaced (e.g. caches)."""
    state = dict(getattr(obj, "__dict__", {}))
    for name in _slot_names(type(obj)):
        if hasattr(obj, name):
            state[name] = getattr(obj, name)
    state.update(reset or {})
    return state


def _read_only(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        value.setflags(write=False)  # unpickled arrays own their data
    elif isinstance(value, (tuple, list)):
        for v in value:
            _read_only(v)
    elif isinstance(value, dict):
        for v in value.values():
            _read_only(v)
    return value


def frozen_setstate(obj: Any, state: Any) -> None:
    """Restore :func:`frozen_getstate`'s state past a frozen ``__setattr__``; arrays are
    read-only again.

    Examples
    --------
    >>> import copy, pickle, numpy as np, dualkin as dk
    >>> class Frozen:
    ...     __slots__ = ("a",)
    ...     def __init__(self, a):
    ...         object.__setattr__(self, "a", a)
    ...     def __setattr__(self, name, value):
    ...         raise AttributeError("immutable")
    ...     __getstate__ = frozen_getstate
    ...     __setstate__ = frozen_setstate
    >>> b = copy.deepcopy(Frozen(np.arange(3.0)))
    >>> b.a, b.a.flags.writeable
    (array([0., 1., 2.]), False)
    >>> arm = pickle.loads(pickle.dumps(dk.Chain.from_dh([[0, 0, 1, 0]])))
    >>> arm.fk([0.0]).translation, arm.limits.flags.writeable
    (array([1., 0., 0.]), False)
    """
    if isinstance(state, tuple) and len(state) == 2:  # (__dict__, slots): the default form
        merged = {**(state[0] or {}), **(state[1] or {})}
    else:
        merged = dict(state)
    for name, value in merged.items():
        object.__setattr__(obj, name, _read_only(value))


def check_core_shape(a: np.ndarray, core: tuple[int, ...], what: str) -> None:
    """Raise ValueError unless ``a`` has shape ``(..., *core)``: "{what} must have shape …"."""
    n = len(core)
    if a.ndim < n or a.shape[a.ndim - n:] != core:
        raise ValueError(f"{what} must have shape (..., {', '.join(map(str, core))}), "
                         f"got {a.shape}")


def worst_index(bad: np.ndarray, dev: np.ndarray) -> tuple[int, ...]:
    """The batch index of the largest ``dev`` among the ``bad`` elements."""
    flat = int(np.argmax(np.where(bad, dev, -np.inf)))
    return tuple(int(i) for i in np.unravel_index(flat, dev.shape))


def raise_at_worst(bad: np.ndarray, dev: np.ndarray,
                   message: Callable[[tuple[int, ...], str], str],
                   exc: type[Exception] = NotOrthogonalError) -> None:
    """Raise ``exc(message(worst, where))`` if any element is ``bad``.

    ``worst`` is the batch index of the largest deviation ``dev`` among the bad
    elements, ``where`` the text of :func:`~dualkin.errors.format_indices` for
    all of them ("at batch indices (1,), (4,) and 3 more").
    """
    if np.any(bad):
        raise exc(message(worst_index(bad, dev), format_indices(bad)))
