"""Exception classes of dualkin.

Every error that dualkin raises for bad input is one of these (or a plain
``ValueError``/``TypeError`` for wrong shapes and types).  Each is a subclass
of a built-in exception, so ``except ValueError`` keeps working, and each
message says what was wrong and where (which batch index, by how much).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = [
    "ChainError",
    "DataFileError",
    "DataWarning",
    "DegenerateBasisError",
    "DegenerateMarkersError",
    "DegenerateMotionError",
    "DegenerateMotionWarning",
    "DualkinDeprecationWarning",
    "DualkinError",
    "FrameGraphError",
    "FrameRangeError",
    "LabelNotFoundError",
    "LoopClosureWarning",
    "NotConvergedError",
    "NotOrthogonalError",
    "URDFError",
    "ZeroDivisorError",
]  # format_indices is a helper of the messages (importable, not part of the namespace)


class DualkinError(Exception):
    """Base class of every dualkin-specific error."""


class ZeroDivisorError(DualkinError, ZeroDivisionError):
    """Inverting or dividing by a zero divisor (a dual number with zero real part,
    or a dual tensor whose real part is singular)."""


class DegenerateBasisError(DualkinError, ValueError):
    """Three dual vectors whose real parts do not span space (no dual basis)."""


class NotOrthogonalError(DualkinError, ValueError):
    """A matrix or tensor that is not a proper rigid displacement within tolerance."""


class NotConvergedError(DualkinError, ValueError):
    """An iteration (a mean, a spline's rates) that did not converge for this input."""


class DegenerateMarkersError(DualkinError, ValueError):
    """Too few, collinear or missing markers to define a rigid pose."""


class LoopClosureWarning(UserWarning):
    """The station loops of a hand-eye calibration do not close.

    Emitted by :func:`~dualkin.calibrate_hand_eye` when the loop residuals are far above
    what pose noise gives (RMS rotation above 5°, or RMS translation above 10 % of the
    typical camera–target distance): the poses probably follow another convention (an
    inverted robot or camera pose, the other setup) or contain outliers.  The message names
    the convention that closes the loops, when one of the alternatives does.
    """


class DegenerateMotionWarning(UserWarning):
    """The motions of a calibration do not determine every unknown.

    Emitted by :func:`~dualkin.calibrate_hand_eye` (and the lower-level solvers)
    when some direction of the unknown transforms is not determined by the
    stations — e.g. all rotations about parallel axes (planar motion) leave the
    translation along that axis free.  The message says what is not determined,
    why, and to what reference the estimate sets it.
    """


class DegenerateMotionError(DualkinError, ValueError):
    """A calibration whose stations do not move at all: nothing can be determined.

    Raised by :func:`~dualkin.calibrate_hand_eye` and the lower-level solvers when every
    robot pose (or every motion) is the same, to rounding.  Stations that move too little
    to determine some directions get a :class:`DegenerateMotionWarning` instead.
    """


class DataFileError(DualkinError, ValueError):
    """A data file that is missing, unreadable, or not what its extension says."""


class DataWarning(UserWarning):
    """Suspicious content in an input file that was read anyway.

    Issued, with a one-line message naming the file, when a file contradicts itself
    and dualkin had to choose (a C3D header frame count that the parameters and the
    data size contradict; a TRC ``DataRate`` that its ``Time`` column contradicts; a
    TRC ``NumFrames`` different from the rows present; bytes left over after the last
    frame).  The message says which value was used.  Turn it into an error with
    ``warnings.simplefilter("error", dualkin.errors.DataWarning)``.
    """


class ChainError(DualkinError, ValueError):
    """A serial chain that cannot be built or used as given.

    Raised by :class:`~dualkin.Chain` for joint tables, screws, limits, masks or
    configurations of the wrong form (a zero joint axis, a helical joint, a limit with
    lower > upper, a link name that is not on the robot, a branch without a tip).
    """


class URDFError(ChainError):
    """A URDF robot description that is not read: hostile, malformed or unsupported.

    Raised by :meth:`~dualkin.Chain.from_urdf` with a one-line message for files too large,
    documents with a DOCTYPE or entities (never expanded), xacro sources, cycles, missing
    parents, zero or non-finite axes and origins, and floating or planar joints on the path.
    """


class FrameGraphError(DualkinError, LookupError):
    """An unknown frame, frames that are not connected, or an edge that would close a cycle.

    Raised by :class:`~dualkin.FrameGraph`; the message names the frames (and lists the
    known ones for an unknown name).
    """


class FrameRangeError(DualkinError, ValueError, IndexError):
    """A frame number outside the recording (the message names the valid range)."""


class LabelNotFoundError(DualkinError, KeyError):
    """Marker labels or patterns that match nothing in a file."""

    def __str__(self) -> str:  # KeyError quotes its message; we do not want that
        return str(self.args[0]) if self.args else ""


class DualkinDeprecationWarning(DeprecationWarning):
    """A name or argument of dualkin that is deprecated: it still works for one release.

    The message names what to use instead (e.g. ``dualkin.exp`` → ``dualkin.dual.exp``).
    Turn these into errors, to find the old names in your code, with
    ``warnings.simplefilter("error", dualkin.errors.DualkinDeprecationWarning)``.
    """


def format_indices(mask: np.ndarray, limit: int = 5) -> str:
    """Describe where a boolean mask is true, e.g. ``"at batch index (0, 2) and 3 more"``.

    Parameters
    ----------
    mask : ndarray of bool
        Mask over batch axes.
    limit : int
        How many indices to list before summarising.

    Examples
    --------
    >>> format_indices(np.array([False, True, True]))
    'at batch indices (1,), (2,)'
    >>> format_indices(np.array(True))
    'at batch index ()'
    """
    mask = np.asarray(mask, dtype=bool)
    idx: Sequence[tuple[int, ...]] = [tuple(int(i) for i in t) for t in np.argwhere(mask)]
    n = len(idx)
    if n == 0:
        return "nowhere"
    shown = ", ".join(str(t) for t in idx[:limit])
    more = f" and {n - limit} more" if n > limit else ""
    word = "index" if n == 1 else "indices"
    return f"at batch {word} {shown}{more}"
