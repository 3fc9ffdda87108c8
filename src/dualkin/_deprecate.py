"""Deprecated names (private): one warning text for every renamed or moved name.

Every name of the last release keeps working for one more release; using it gives a
:class:`~dualkin.errors.DualkinDeprecationWarning` that names the replacement.
"""

from __future__ import annotations

import warnings

from .errors import DualkinDeprecationWarning

__all__ = ["warn_renamed"]


def warn_renamed(old: str, new: str, *, stacklevel: int = 3) -> None:
    """Warn that ``old`` is deprecated in favour of ``new`` (both as the user writes them).

    ``stacklevel`` 3 points at the caller of the function that calls this one.
    """
    warnings.warn(f"{old} is deprecated and will be removed in the next release; use {new}",
                  DualkinDeprecationWarning, stacklevel=stacklevel)
