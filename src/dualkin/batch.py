"""Deprecated: the study runner is :mod:`dualkin.study` (``dualkin.batch`` goes in the next
release).

Its public names still resolve here, each with a :class:`DeprecationWarning` naming the new
place: ``dualkin.batch.batch_axes`` is ``dualkin.study.batch_axes`` (and ``dk.batch_axes``),
likewise ``BatchTable``, ``GroupSummary``, ``BatchInterrupted``, ``trial_seed``, ``COLUMNS``,
``KNOWN_EXTENSIONS`` and ``OUTPUT_FORMATS``.
"""

from __future__ import annotations

#: The names that moved to dualkin.study (resolved lazily, with the warning).
_MOVED = (
    "COLUMNS",
    "KNOWN_EXTENSIONS",
    "OUTPUT_FORMATS",
    "BatchInterrupted",
    "BatchTable",
    "GroupSummary",
    "batch_axes",
    "trial_seed",
)
__all__ = list(_MOVED)


def __getattr__(name: str) -> object:
    if name in _MOVED:
        import warnings

        from . import study

        warnings.warn(f"dualkin.batch.{name} is deprecated; use dualkin.study.{name}",
                      DeprecationWarning, stacklevel=2)
        return getattr(study, name)
    raise AttributeError(f"module 'dualkin.batch' has no attribute {name!r}; the study runner "
                         "is dualkin.study")

