"""Result classes of the helical-axis analyses: finite and instantaneous helical axes."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import _kernels as K
from .._text import summary_repr
from .._validate import freeze as _freeze
from ..algebra.vector import DualVector
from .mean_axis import MeanAxis, mean_axis

__all__ = ["HelicalAxes", "InstantaneousHelicalAxes"]


@dataclass(frozen=True, eq=False)
class _AxesBase:
    """Fields shared by finite and instantaneous helical axes (K axes)."""

    screws: Any
    start: np.ndarray
    end: np.ndarray
    times: np.ndarray
    valid: np.ndarray
    gap: np.ndarray
    direction_error: np.ndarray
    position_error: np.ndarray
    reference_frame: int

    def __post_init__(self) -> None:
        _freeze(self)

    def __len__(self) -> int:
        return int(self.valid.shape[0])

    @property
    def direction(self) -> np.ndarray:
        """Unit axis directions, shape (K, 3)."""
        return np.asarray(self.screws.direction)

    @property
    def point(self) -> np.ndarray:
        """Axis points closest to the origin, shape (K, 3)."""
        return np.asarray(self.screws.point)

    @property
    def axis(self) -> DualVector:
        """The axes as unit lines, shape (K, 3)."""
        ax: DualVector = self.screws.axis
        return ax

    @property
    def pitch(self) -> np.ndarray:
        """Signed pitch (slide per radian), shape (K,)."""
        return np.asarray(self.screws.pitch)

    def closest_points(self, point: Any) -> np.ndarray:
        """The point of each axis closest to ``point`` (shape (3,) or (K, 3)), shape (K, 3).

        Examples
        --------
        >>> import dualkin as dk
        >>> tpl = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
        >>> w = np.radians([0.0, 30, 60])[:, None] * [0.0, 0.0, 1.0]
        >>> R = dk.Displacement.exp(dk.DualVector(w, 0.0))
        >>> fha = dk.finite_helical_axes(R[:, None].apply(tpl))  # about the z axis
        >>> print(np.array2string(fha.closest_points([0.0, 0.0, 5.0])[1:], precision=6,
        ...                       suppress_small=True))
        [[0. 0. 5.]
         [0. 0. 5.]]
        """
        x = np.asarray(point, dtype=np.float64)
        u = self.direction
        p = self.point
        return p + K.dot(x - p, u)[..., None] * u

    def mean(self, weights: Any = None, *, orient: Any = None, at: Any = None,
             robust: bool = False) -> MeanAxis:
        """The mean axis of the ``valid`` axes (see :func:`mean_axis`).

        Examples
        --------
        >>> import dualkin as dk
        >>> tpl = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])
        >>> w = np.radians([0.0, 30, 60])[:, None] * [0.0, 0.0, 1.0]
        >>> R = dk.Displacement.exp(dk.DualVector(w, 0.0))
        >>> m = dk.finite_helical_axes(R[:, None].apply(tpl)).mean()
        >>> m.n, bool(np.allclose(abs(m.direction), [0.0, 0.0, 1.0]))
        (2, True)
        """
        w = self.valid.astype(np.float64)
        if weights is not None:
            w = w * np.broadcast_to(np.asarray(weights, dtype=np.float64), w.shape)
        return mean_axis(self.screws, w, orient=orient, at=at, robust=robust)


@dataclass(frozen=True, eq=False)
class HelicalAxes(_AxesBase):
    """Finite helical axes (FHA) of K frame pairs: the result of :func:`finite_helical_axes`.

    Attributes
    ----------
    screws : Screw, shape (K,)
        Screw of the relative displacement from frame ``start`` to frame
        ``end``, in the reference segment's frame.  NaN where a pose is missing.
    start, end : ndarray of int, shape (K,)
        The frame pair (``end`` = -1 where the step search found no partner).
    times : ndarray, shape (K,)
        Time of each axis: the end frame's time in mode "reference", the
        midpoint of the pair in mode "step".
    valid : ndarray of bool, shape (K,)
        Both poses exist and the angle is ≥ ``min_angle``.
    gap : ndarray of bool, shape (K,)
        A marker of either cluster is missing in the start or the end frame
        (mode "reference") or in any frame from start to end (mode "step").
    small_angle : ndarray of bool, shape (K,)
        The rotation is below ``min_angle`` (the axis is reported but is
        noise-dominated and not ``valid``), or no partner frame was found.
    direction_error, position_error : ndarray, shape (K,)
        First-order RMS errors (:func:`fha_error`, both clusters combined),
        radians and length units; NaN when unknown.
    sigma : tuple of float
        Marker noise used for the errors (segment, reference), given or
        estimated from the fit residuals.
    mode : str
    min_angle : float
    reference_frame : int
    """

    __repr__ = summary_repr  # numpy-like summary, not every array in full

    small_angle: np.ndarray
    sigma: tuple[float, float]
    mode: str
    min_angle: float

    @property
    def angle(self) -> np.ndarray:
        """Rotation angle about the axis, radians in [0, π], shape (K,)."""
        return np.asarray(self.screws.angle)

    @property
    def translation(self) -> np.ndarray:
        """Slide along the axis (signed), shape (K,)."""
        return np.asarray(self.screws.translation)


@dataclass(frozen=True, eq=False)
class InstantaneousHelicalAxes(_AxesBase):
    """Instantaneous helical axes (ISA) per frame: the result of :func:`instantaneous_helical_axes`.

    Attributes
    ----------
    screws : InstantaneousScrew, shape (T,)
        The ISA of the relative twist, in the reference segment's frame.
    start, end : ndarray of int, shape (T,)
        Both equal to the frame index.
    times : ndarray, shape (T,)
    valid : ndarray of bool, shape (T,)
        The twist exists and the angular speed is ≥ ``min_speed``.
    gap : ndarray of bool, shape (T,)
        A marker is missing in the frame or in a frame next to it.
    slow : ndarray of bool, shape (T,)
        Angular speed below ``min_speed`` (axis reported, not ``valid``).
    direction_error, position_error : ndarray, shape (T,)
        First-order RMS errors (see Notes of :func:`instantaneous_helical_axes`),
        NaN when unknown.
    sigma : tuple of float
        Marker noise used for the errors (segment, reference).
    reference_frame : int
    min_speed : float
    """

    __repr__ = summary_repr  # numpy-like summary, not every array in full

    slow: np.ndarray
    sigma: tuple[float, float]
    min_speed: float

    @property
    def angular_speed(self) -> np.ndarray:
        """‖ω‖, radians per time unit, shape (T,)."""
        return np.asarray(self.screws.angular_speed)

    @property
    def sliding_speed(self) -> np.ndarray:
        """Speed along the axis (signed), shape (T,)."""
        return np.asarray(self.screws.sliding_speed)


