"""Screw parameters: the finite screw (Mozzi–Chasles) and the instantaneous screw axis.

Both are batched, immutable records of a unit line (the axis, Plücker
direction u and moment u0), a magnitude about it (angle α, or angular speed
‖ω‖) and a slide along it (the slide d, or the sliding speed); pitch = slide /
magnitude.  (``slide`` is a signed length along the axis; ``translation`` is the vector ρ of a
:class:`~dualkin.Displacement`.)
"""

from __future__ import annotations

from typing import Any, ClassVar, TypeVar

import numpy as np

from .. import _kernels as K
from .._base import as_float_array, batch_key, result_dtype
from .._deprecate import warn_renamed
from .._validate import frozen_getstate, frozen_setstate
from ..algebra.number import DualNumber
from ..algebra.vector import DualVector

__all__ = ["InstantaneousScrew", "Screw"]

_S = TypeVar("_S", bound="_ScrewBase")


class _ScrewBase:
    """Shared storage: axis direction u, moment u0, magnitude, slide."""

    __slots__ = ("_mag", "_slide", "_u", "_u0")
    _mag_name: ClassVar[str] = "magnitude"
    _slide_name: ClassVar[str] = "slide"
    __hash__ = None  # type: ignore[assignment]

    _u: np.ndarray
    _u0: np.ndarray
    _mag: np.ndarray
    _slide: np.ndarray

    @classmethod
    def _new(cls: type[_S], u: np.ndarray, u0: np.ndarray, mag: np.ndarray,
             slide: np.ndarray) -> _S:
        obj = object.__new__(cls)
        shape = np.broadcast_shapes(u.shape[:-1], u0.shape[:-1], np.shape(mag), np.shape(slide))
        dt = result_dtype(u, u0, mag, slide)
        for name, a, core in (("_u", u, (3,)), ("_u0", u0, (3,)), ("_mag", mag, ()),
                              ("_slide", slide, ())):
            arr = np.broadcast_to(np.asarray(a, dtype=dt), shape + core).view()
            arr.setflags(write=False)
            object.__setattr__(obj, name, arr)
        return obj

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError(f"{type(self).__name__} is immutable")

    __getstate__ = frozen_getstate  # pickle and copy
    __setstate__ = frozen_setstate

    # ----------------------------------------------------------- batch
    @property
    def shape(self) -> tuple[int, ...]:
        """Batch shape."""
        return self._mag.shape

    def __len__(self) -> int:
        if not self.shape:
            raise TypeError(f"len() of an unbatched {type(self).__name__}")
        return self.shape[0]

    def __getitem__(self: _S, key: Any) -> _S:
        k = batch_key(key, self.shape, type(self).__name__, 0)
        return type(self)._new(self._u[k + (slice(None),)], self._u0[k + (slice(None),)],
                               self._mag[k], self._slide[k])

    # ------------------------------------------------------------ axis
    @property
    def axis(self) -> DualVector:
        """The screw axis as a unit dual vector (line) u + ε u0, shape (..., 3)."""
        return DualVector._new(self._u, self._u0)

    @property
    def direction(self) -> np.ndarray:
        """Unit direction u of the axis, shape (..., 3)."""
        return self._u

    @property
    def moment(self) -> np.ndarray:
        """Moment u0 = p × u of the axis, shape (..., 3)."""
        return self._u0

    @property
    def point(self) -> np.ndarray:
        """The point of the axis closest to the origin, u × u0, shape (..., 3)."""
        return K.cross(self._u, self._u0) + 0.0  # + 0.0: no negative zeros

    @property
    def pitch(self) -> np.ndarray:
        """Signed pitch slide/magnitude, shape (...): +inf for pure translations."""
        with np.errstate(invalid="ignore", divide="ignore"):
            return self._slide / self._mag

    def _as_dual_vector(self) -> DualVector:
        """magnitude·u + ε(slide·u + magnitude·u0), 0 where magnitude = slide = 0."""
        m = self._mag[..., None]
        s = self._slide[..., None]
        none = ((self._mag == 0) & (self._slide == 0))[..., None]
        real = np.where(none, 0.0, m * self._u)
        dual = np.where(none, 0.0, s * self._u + np.where(m == 0, 0.0, m * self._u0))
        return DualVector._new(real.astype(self._u.dtype), dual.astype(self._u.dtype))

    def distance_to(self, point: Any) -> np.ndarray:
        """Distance from ``point`` (shape (..., 3)) to the axis, shape (...).

        Examples
        --------
        >>> s = Screw.from_point_direction([1.0, 0.0, 0.0], [0.0, 0.0, 1.0], np.pi / 2, 0.0)
        >>> s.distance_to([[1.0, 0.0, 7.0], [4.0, 4.0, 0.0]])
        array([0., 5.])
        """
        p = as_float_array(point)
        return K.norm(K.cross(p, self._u) - self._u0)

    def _fields(self) -> dict[str, np.ndarray]:
        return {
            "direction": self._u, "point": self.point, self._mag_name: self._mag,
            self._slide_name: self._slide, "pitch": self.pitch,
        }

    def __repr__(self) -> str:
        name = type(self).__name__
        if int(np.prod(self.shape)) > 4:
            return f"<{name} batch shape {self.shape}>"
        with np.printoptions(precision=6, suppress=True):
            body = ", ".join(f"{k}={np.array2string(np.asarray(v), separator=', ')}"
                             for k, v in self._fields().items())
        return f"{name}({body})"


class Screw(_ScrewBase):
    """Finite screw (Mozzi–Chasles) parameters of rigid displacements, batched.

    ``R = exp((α + ε d) u)``: a rotation by ``angle`` α about the ``axis`` u
    and a ``slide`` d along it.  From :meth:`Displacement.screw`
    α ∈ [0, π]; pure translations (α = 0, d > 0) have an axis through the
    origin along ρ and pitch +inf; the identity has α = d = 0, a NaN axis and
    NaN pitch.

    Examples
    --------
    >>> s = Screw.from_point_direction([1.0, 0.0, 0.0], [0.0, 0.0, 1.0], np.pi / 2, 0.3)
    >>> s.point, float(s.pitch)
    (array([1., 0., 0.]), 0.1909859317102744)
    """

    __slots__ = ()
    _mag_name = "angle"
    _slide_name = "slide"

    @classmethod
    def from_point_direction(cls, point: Any, direction: Any, angle: Any, slide: Any = None, *,
                             translation: Any = None) -> Screw:
        """A screw from a point of its axis, the axis direction, angle and slide.

        Parameters
        ----------
        point, direction : array_like, shape (..., 3)
        angle, slide : array_like, shape (...)
            Radians and length units; broadcast with the others.
        translation : array_like, optional
            Deprecated name of ``slide`` (a DeprecationWarning).

        Examples
        --------
        >>> s = Screw.from_point_direction([1.0, 5.0, 3.0], [0.0, 0.0, 2.0], np.pi / 2, 0.5)
        >>> s.direction, s.point  # normalised; the axis point closest to the origin
        (array([0., 0., 1.]), array([1., 5., 0.]))
        >>> Screw.from_point_direction([0.0, 0, 0], [0, 0, 1.0], [0.5, 1.0, 1.5], 0.0).shape
        (3,)
        """
        if translation is not None:
            warn_renamed("Screw.from_point_direction(translation=...)",
                         "slide= (a signed length along the axis)")
            if slide is not None:
                raise TypeError("Screw.from_point_direction: give slide, not also translation")
            slide = translation
        if slide is None:
            raise TypeError("Screw.from_point_direction: missing the argument 'slide'")
        line = DualVector.from_line(point, direction)
        a = as_float_array(angle, line.dtype)
        d = as_float_array(slide, line.dtype)
        return cls._new(line.real, line.dual, a, d)

    @property
    def angle(self) -> np.ndarray:
        """Rotation angle α about the axis, shape (...)."""
        return self._mag

    @property
    def slide(self) -> np.ndarray:
        """Slide d along the axis, shape (...) (signed; length units).

        Examples
        --------
        >>> s = Screw.from_point_direction([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], np.pi / 2, 0.3)
        >>> float(s.slide)
        0.3
        """
        return self._slide

    @property
    def translation(self) -> np.ndarray:
        """Deprecated name of :attr:`slide` (a DeprecationWarning)."""
        warn_renamed("Screw.translation", "Screw.slide (the signed slide along the axis)",
                     stacklevel=3)
        return self._slide

    @property
    def dual_angle(self) -> DualNumber:
        """α + ε d, shape (...)."""
        return DualNumber._new(self._mag, self._slide)

    @property
    def is_identity(self) -> np.ndarray:
        """True where angle and slide are both exactly 0, shape (...)."""
        return (self._mag == 0) & (self._slide == 0)

    @property
    def is_translation(self) -> np.ndarray:
        """True where the angle is exactly 0 and the slide is not, shape (...).

        False where the slide is NaN (an unknown pose is never a translation).
        """
        return (self._mag == 0) & (np.abs(self._slide) > 0)

    def as_dual_vector(self) -> DualVector:
        """ψ = α u = αu + ε(d u + α u0), the logarithm of the displacement.

        Examples
        --------
        >>> s = Screw.from_point_direction([1.0, 0.0, 0.0], [0.0, 0.0, 1.0], 2.0, 0.5)
        >>> s.as_dual_vector()  # u0 = p × u = (0, −1, 0)
        DualVector(real=[0., 0., 2.], dual=[ 0. , -2. ,  0.5])
        >>> import dualkin as dk
        >>> dk.Displacement.identity().screw().as_dual_vector()  # NaN axis, zero ψ
        DualVector(real=[0., 0., 0.], dual=[0., 0., 0.])
        """
        return self._as_dual_vector()

    def transform(self, R: Any) -> Screw:
        """The same screw seen after moving space by the displacement R.

        If S is the screw of D, ``S.transform(R)`` is the screw of R D R⁻¹:
        the axis moves as a line (R @ axis), angle and slide stay.

        Examples
        --------
        >>> import dualkin as dk
        >>> s = Screw.from_point_direction([1.0, 0.0, 0.0], [0.0, 0.0, 1.0], np.pi / 2, 0.5)
        >>> M = dk.Displacement.from_rotation_translation(np.eye(3), [0.0, 2.0, 0.0])
        >>> t = s.transform(M)  # the screw of M D M⁻¹
        >>> t.point, float(t.slide)
        (array([1., 2., 0.]), 0.5)
        """
        ax = R @ self.axis
        return Screw._new(ax.real, ax.dual, self._mag, self._slide)


class InstantaneousScrew(_ScrewBase):
    """Instantaneous screw axis (ISA) of twists ω + ε v, batched.

    ``axis`` is the line of ω (Theorem 1 on the twist), ``angular_speed`` ‖ω‖,
    ``sliding_speed`` (v·ω)/‖ω‖ (the speed of the body points on the axis,
    signed along the axis direction), ``pitch`` their ratio.  Where ω = 0
    (``is_translation``, true also at rest) and v ≠ 0 the direction is v/‖v‖,
    the axis passes through the origin, the sliding speed is ‖v‖ and the pitch
    +inf.  Where the twist is zero (``is_rest``) everything but the speeds is NaN.

    Examples
    --------
    >>> import dualkin as dk
    >>> isa = dk.kinematics.instantaneous_screw(DualVector([0.0, 0.0, 2.0], [0.0, -2.0, 0.5]))
    >>> isa.point, float(isa.angular_speed), float(isa.sliding_speed), float(isa.pitch)
    (array([1., 0., 0.]), 2.0, 0.5, 0.25)
    >>> rest = dk.kinematics.instantaneous_screw(DualVector([0.0, 0.0, 0.0], [0.0, 0.0, 0.0]))
    >>> bool(rest.is_rest), bool(rest.is_translation), rest.direction
    (True, True, array([nan, nan, nan]))
    """

    __slots__ = ()
    _mag_name = "angular_speed"
    _slide_name = "sliding_speed"

    @property
    def angular_speed(self) -> np.ndarray:
        """‖ω‖, shape (...)."""
        return self._mag

    @property
    def sliding_speed(self) -> np.ndarray:
        """Speed along the axis (signed, along ``direction``), shape (...)."""
        return self._slide

    @property
    def is_translation(self) -> np.ndarray:
        """True where ω = 0 exactly (instantaneous translation or rest), shape (...).

        False where the sliding speed is NaN (an unknown twist).
        """
        return (self._mag == 0) & ~np.isnan(self._slide)

    @property
    def is_rest(self) -> np.ndarray:
        """True where the twist is exactly zero, shape (...)."""
        return (self._mag == 0) & (self._slide == 0)

    def as_twist(self) -> DualVector:
        """The twist ω + ε v rebuilt from the axis and the speeds.

        Examples
        --------
        >>> from dualkin import DualVector
        >>> from dualkin.kinematics import instantaneous_screw
        >>> twist = DualVector([0.0, 0.0, 2.0], [0.0, 1.0, 0.5])
        >>> instantaneous_screw(twist).as_twist().allclose(twist)
        True
        """
        return self._as_dual_vector()
