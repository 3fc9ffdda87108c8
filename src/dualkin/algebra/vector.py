"""Dual vectors a + ε a0: lines with labels, twists (seed eq. 3–4, Theorem 1).

A unit dual vector ``u + ε u0`` (‖u‖ = 1, u · u0 = 0) is a line with direction
``u`` and moment ``u0 = p × u`` (Plücker coordinates, direction first).  A
general dual vector with non-zero real part is a *labelled* line: a = λ u with a
dual number λ (Theorem 1).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _kernels as K
from .._base import DualArray, as_float_array, result_dtype
from .number import DualNumber, arctan2, divide, scale

__all__ = ["DualVector", "line_dual_angle", "triple"]


class DualVector(DualArray):
    """Batched dual vectors ``real + ε dual`` of shape ``(..., 3)``.

    Parameters
    ----------
    real : array_like, shape (..., 3)
        Real part (for a line: its direction).
    dual : array_like, shape (..., 3), optional
        Dual part (for a line: its moment); default 0.

    Examples
    --------
    >>> a = DualVector([1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    >>> b = DualVector([0.0, 1.0, 0.0], [0.0, 0.0, 2.0])
    >>> a.dot(b)
    DualNumber(real=0., dual=1.)
    >>> a.cross(b).real
    array([0., 0., 1.])
    """

    __slots__ = ()
    _core_shape = (3,)
    _kind = "dual vector"

    # ---------------------------------------------------------- constructors
    @classmethod
    def from_line(cls, point: Any, direction: Any) -> DualVector:
        """The unit dual vector (Plücker line) through ``point`` along ``direction``.

        Parameters
        ----------
        point : array_like, shape (..., 3)
            Any point of the line.
        direction : array_like, shape (..., 3)
            Non-zero direction; it is normalised.

        Returns
        -------
        DualVector, shape (..., 3)
            ``u + ε p × u`` with ``u = direction/‖direction‖``.

        Raises
        ------
        ValueError
            If a direction is zero (or not finite), naming the batch index.

        Examples
        --------
        >>> line = DualVector.from_line([0.0, 1.0, 0.0], [0.0, 0.0, 2.0])
        >>> line.real, line.dual
        (array([0., 0., 1.]), array([1., 0., 0.]))
        >>> line.line_point()
        array([0., 1., 0.])
        """
        dt = result_dtype(point, direction)
        p = as_float_array(point, dt)
        d = as_float_array(direction, dt)
        _check_last(p, "point")
        _check_last(d, "direction")
        n = K.norm(d)
        bad = (n == 0) | ~np.isfinite(n)
        bad &= ~np.isnan(n)  # NaN in, NaN out
        if np.any(bad):
            from ..errors import format_indices

            raise ValueError(f"from_line: zero or infinite direction {format_indices(bad)}")
        u = d / n[..., None]
        p, u = np.broadcast_arrays(p, u)
        return cls._new(u, K.cross(p, u))

    # ------------------------------------------------------------ products
    def _other(self, other: Any, op: str) -> DualVector:
        if isinstance(other, DualVector):
            return other
        if isinstance(other, DualArray):
            raise TypeError(f"{op}: expected a DualVector, got {type(other).__name__}")
        return DualVector(other)

    def dot(self, other: Any) -> DualNumber:
        """Scalar product a·b + ε(a·b0 + a0·b), shape (...).

        For unit lines this is cos(θ + ε d) = cos θ − ε d sin θ.

        Examples
        --------
        >>> x = DualVector.from_line([0.0, 0.0, 0.0], [1.0, 0.0, 0.0])  # the x axis
        >>> y = DualVector.from_line([0.0, 0.0, 2.0], [0.0, 1.0, 0.0])  # along y, 2 above it
        >>> x.dot(y)  # θ = 90°, d = 2
        DualNumber(real=0., dual=-2.)
        """
        o = self._other(other, "dot")
        return DualNumber._new(
            K.dot(self._real, o.real), K.dot(self._real, o.dual) + K.dot(self._dual, o.real)
        )

    def cross(self, other: Any) -> DualVector:
        """Cross product a×b + ε(a×b0 + a0×b), shape (..., 3).

        For unit lines this is sin(θ + ε d) times their common normal line.

        Examples
        --------
        >>> x = DualVector.from_line([0.0, 0.0, 0.0], [1.0, 0.0, 0.0])  # the x axis
        >>> y = DualVector.from_line([0.0, 0.0, 2.0], [0.0, 1.0, 0.0])  # along y, 2 above it
        >>> x.cross(y)  # sin(90° + ε 2) = 1: the z axis, their common normal
        DualVector(real=[0., 0., 1.], dual=[0., 0., 0.])
        """
        o = self._other(other, "cross")
        return DualVector._new(
            K.cross(self._real, o.real),
            K.cross(self._real, o.dual) + K.cross(self._dual, o.real),
        )

    def norm(self) -> DualNumber:
        """The magnitude ‖a‖ (a dual number) with ‖a‖·‖a‖ = a·a (seed eq. 4).

        ``‖a‖ + ε (a·a0)/‖a‖`` where a ≠ 0, and ``ε ‖a0‖`` where a = 0.

        Examples
        --------
        >>> DualVector([3.0, 4.0, 0.0], [1.0, 0.0, 0.0]).norm()
        DualNumber(real=5., dual=0.6)
        >>> DualVector([0.0, 0.0, 0.0], [3.0, 4.0, 0.0]).norm()
        DualNumber(real=0., dual=5.)
        """
        n = K.norm(self._real)
        zero = n == 0
        safe = np.where(zero, 1.0, n)
        d = np.where(zero, K.norm(self._dual), K.dot(self._real, self._dual) / safe)
        return DualNumber._new(n, d)

    def decompose(self) -> tuple[DualNumber, DualVector]:
        """Theorem 1: a = λ u with a dual number λ (the label) and a unit dual vector u.

        Where a ≠ 0: λ = ‖a‖ + ε (a·a0)/‖a‖ and u = a/‖a‖ + ε a×(a0×a)/‖a‖³.
        Where a = 0 and a0 ≠ 0: λ = ε‖a0‖ and u = a0/‖a0‖ (the free choice
        of the theorem is made as a line through the origin, moment 0).
        Where a = a0 = 0: λ = 0 and u is NaN (no direction).

        Returns
        -------
        label : DualNumber, shape (...)
        unit : DualVector, shape (..., 3)

        Examples
        --------
        >>> lam, u = DualVector([0.0, 0.0, 2.0], [2.0, 0.0, 1.0]).decompose()
        >>> lam
        DualNumber(real=2., dual=1.)
        >>> u.real, u.dual + 0.0
        (array([0., 0., 1.]), array([1., 0., 0.]))
        """
        a, a0 = self._real, self._dual
        n = K.norm(a)
        zero = (n == 0)[..., None]
        safe = np.where(n == 0, 1.0, n)
        u_gen = a / safe[..., None]
        u0_gen = K.cross(a, K.cross(a0, a)) / (safe * safe * safe)[..., None]
        n0 = K.norm(a0)
        with np.errstate(invalid="ignore", divide="ignore"):
            u_free = a0 / n0[..., None]
        u = np.where(zero, u_free, u_gen)
        u0 = np.where(zero, np.where(np.isnan(u_free), np.nan, 0.0), u0_gen)
        return self.norm(), DualVector._new(u, u0.astype(u.dtype))

    def normalized(self) -> DualVector:
        """The unit dual vector u of :meth:`decompose` (a / ‖a‖).

        Examples
        --------
        >>> a = DualVector([0.0, 3.0, 4.0], [5.0, 0.0, 0.0])
        >>> u = a.normalized()
        >>> u.real, u.dual + 0.0
        (array([0. , 0.6, 0.8]), array([1., 0., 0.]))
        >>> bool(a.is_unit()), bool(u.is_unit())
        (False, True)
        """
        return self.decompose()[1]

    def line_point(self) -> np.ndarray:
        """The point of the line closest to the origin, shape (..., 3).

        For a unit line this is u × u0; for a labelled line a×a0/‖a‖².
        NaN where the real part is zero (no line).

        Examples
        --------
        >>> DualVector.from_line([1.0, 2.0, 5.0], [0.0, 0.0, 1.0]).line_point() + 0.0
        array([1., 2., 0.])
        >>> DualVector([0.0, 0.0, 2.0], [2.0, 0.0, 0.0]).line_point()  # labelled: a × a0/‖a‖²
        array([0., 1., 0.])
        >>> DualVector([0.0, 0.0, 0.0], [1.0, 0.0, 0.0]).line_point()
        array([nan, nan, nan])
        """
        n2 = K.dot(self._real, self._real)
        with np.errstate(invalid="ignore", divide="ignore"):
            return K.cross(self._real, self._dual) / n2[..., None]

    @property
    def direction(self) -> np.ndarray:
        """Unit direction of the real part, shape (..., 3) (NaN where it is zero)."""
        with np.errstate(invalid="ignore", divide="ignore"):
            return self._real / K.norm(self._real)[..., None]

    def is_unit(self, atol: float = 1e-9) -> np.ndarray:
        """Boolean array of batch shape: ‖real‖ = 1 and real·dual = 0 within ``atol``.

        Examples
        --------
        >>> bool(DualVector.from_line([1.0, 2.0, 3.0], [0.0, 0.0, 5.0]).is_unit())
        True
        >>> DualVector([[0.0, 0, 1], [0, 0, 2], [0, 0, 1]],
        ...            [[1.0, 0, 0], [0, 0, 0], [0, 0, 1]]).is_unit()  # ‖a‖ = 2; a·a0 ≠ 0
        array([ True, False, False])
        """
        return (np.abs(K.norm(self._real) - 1.0) <= atol) & (
            np.abs(K.dot(self._real, self._dual)) <= atol * (1.0 + K.norm(self._dual))
        )

    # ----------------------------------------------------- scalar products
    def __mul__(self, other: Any) -> DualVector:
        """Product with a dual number or a real scalar/array of batch shape."""
        return scale(self, other)

    __rmul__ = __mul__

    def __truediv__(self, other: Any) -> DualVector:
        """Division by a dual number (raises ZeroDivisorError at zero divisors)."""
        return divide(self, other)


def triple(a: Any, b: Any, c: Any) -> DualNumber:
    """The dual triple product ⟨a, b, c⟩ = a·(b×c), shape (...).

    Examples
    --------
    >>> e = np.eye(3)
    >>> triple(DualVector(e[0]), DualVector(e[1]), DualVector(e[2]))
    DualNumber(real=1., dual=0.)
    """
    a, b, c = (x if isinstance(x, DualVector) else DualVector(x) for x in (a, b, c))
    return a.dot(b.cross(c))


def line_dual_angle(l1: DualVector, l2: DualVector) -> DualNumber:
    """The dual angle θ + ε d between two lines.

    θ ∈ [0, π] is the angle between the directions.  For skew or intersecting
    lines d is the signed distance from ``l1`` to ``l2`` along their common
    normal oriented as u1 × u2 (so that u1·u2 = cos(θ + ε d) holds exactly,
    and abs(d) is the distance; d = 0 for intersecting lines).  For parallel or
    antiparallel lines (θ = 0 or π) d is their distance, d ≥ 0.

    Both inputs are normalised first (Theorem 1), so labelled lines are accepted.

    Parameters
    ----------
    l1, l2 : DualVector, shape (..., 3)
        Lines (real parts non-zero); batch shapes broadcast.

    Returns
    -------
    DualNumber, shape (...)

    Examples
    --------
    >>> x_axis = DualVector.from_line([0, 0, 0], [1, 0, 0])
    >>> y_high = DualVector.from_line([0, 0, 2], [0, 1, 0])
    >>> a = line_dual_angle(x_axis, y_high)
    >>> float(a.real), float(a.dual)
    (1.5707963267948966, 2.0)
    >>> parallel = DualVector.from_line([0, 3, 4], [1, 0, 0])
    >>> float(line_dual_angle(x_axis, parallel).dual)
    5.0
    """
    u1, u2 = l1.normalized(), l2.normalized()
    c = u1.dot(u2)  # cos θ − ε d sin θ
    s_vec = u1.cross(u2)
    s = s_vec.norm()  # |sin θ| + ε d cos θ, real part ≥ 0
    ang = arctan2(s, c)
    # parallel lines: the cross product's real part vanishes and its dual part
    # (u1 × (p2 − p1) × u2 …) has norm equal to the distance.
    par = K.norm(s_vec.real) <= 1e-12 * np.maximum(1.0, K.norm(s_vec.dual))
    dist_par = K.norm(K.cross(u1.line_point() - u2.line_point(), u1.real))
    d = np.where(par, dist_par, ang.dual)
    return DualNumber._new(*np.broadcast_arrays(ang.real, d))


def _check_last(a: np.ndarray, name: str) -> None:
    if a.ndim < 1 or a.shape[-1] != 3:
        raise ValueError(f"{name} must have shape (..., 3), got {a.shape}")
