"""Validation and freezing helpers shared by every layer (private).

One place for the things every result class and constructor does: make array
fields read-only (:func:`freeze`), and name the worst batch element of a check.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["freeze", "frozen_array"]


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
