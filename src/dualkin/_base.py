"""Shared machinery of the array-backed dual objects.

A dual object is a pair of arrays ``real`` and ``dual`` of one shape
``batch_shape + core_shape``, where the core shape is ``()`` for dual numbers,
``(3,)`` for dual vectors and ``(3, 3)`` for dual tensors.  Both arrays are
read-only after construction; the objects are immutable.

dtype rule: if both parts are float32 the object is float32, otherwise float64.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any, ClassVar, TypeVar

import numpy as np

__all__ = ["DualArray", "as_float_array", "result_dtype"]

_T = TypeVar("_T", bound="DualArray")


def result_dtype(*arrays: Any) -> np.dtype[Any]:
    """float32 when every floating input is float32, else float64.

    Python scalars do not promote float32 data to float64.
    """
    dts = [np.asarray(a).dtype for a in arrays if not isinstance(a, (int, float))]
    if dts and all(d == np.float32 for d in dts):
        return np.dtype(np.float32)
    return np.dtype(np.float64)


def as_float_array(x: Any, dtype: np.dtype[Any] | None = None) -> np.ndarray:
    """``x`` as a float array (float32 kept, everything else float64)."""
    if isinstance(x, DualArray):
        raise TypeError(f"expected a real array, got {type(x).__name__}")
    a = np.asarray(x)
    if a.dtype.kind == "c":
        raise TypeError("complex input is not supported; dual objects have real parts")
    if a.dtype.kind not in "fiub":
        raise TypeError(f"expected a real numeric array, got dtype {a.dtype}")
    if dtype is None:
        dtype = np.dtype(np.float32) if a.dtype == np.float32 else np.dtype(np.float64)
    return a.astype(dtype, copy=False)


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, copy=True)  # never alias the caller's (mutable) array
    a.setflags(write=False)
    return a


class DualArray:
    """Base class: an immutable pair ``real + ε dual`` with leading batch axes."""

    __slots__ = ("_dual", "_real")
    _core_shape: ClassVar[tuple[int, ...]] = ()
    _kind: ClassVar[str] = "dual object"
    __array_priority__ = 1000.0
    __array_ufunc__: Any = None  # ndarray (op) dual object defers to our reflected operators
    __hash__ = None  # type: ignore[assignment]
    #: The class of sums, differences, negatives and scalings (None: this class).
    _algebra_type: ClassVar[type[DualArray] | None] = None

    _real: np.ndarray
    _dual: np.ndarray

    def __init__(self, real: Any, dual: Any = 0.0) -> None:
        dt = result_dtype(real, dual)
        r = as_float_array(real, dt)
        d = as_float_array(dual, dt)
        core = self._core_shape
        nc = len(core)
        for name, a in (("real", r), ("dual", d)):
            if name == "dual" and a.ndim == 0:
                continue  # a scalar dual part broadcasts
            if a.shape[a.ndim - nc :] != core or a.ndim < nc:
                expected = "(..., " + ", ".join(map(str, core)) + ")" if nc else "(...)"
                raise ValueError(
                    f"{type(self).__name__}: {name} part must have shape {expected}, "
                    f"got {a.shape}"
                )
        try:
            r, d = np.broadcast_arrays(r, d)
        except ValueError:
            raise ValueError(
                f"{type(self).__name__}: real part of shape {r.shape} and dual part of shape "
                f"{d.shape} do not broadcast"
            ) from None
        object.__setattr__(self, "_real", _readonly(r))
        object.__setattr__(self, "_dual", _readonly(d))

    @classmethod
    def _new(cls: type[_T], real: np.ndarray, dual: np.ndarray) -> _T:
        """Construct without checks (internal: parts already float arrays of one shape)."""
        obj = object.__new__(cls)
        if real.shape != dual.shape:
            real, dual = np.broadcast_arrays(real, dual)
        if real.dtype != dual.dtype:
            dt = result_dtype(real, dual)
            real, dual = real.astype(dt), dual.astype(dt)
        real = np.asarray(real).view()
        dual = np.asarray(dual).view()
        real.setflags(write=False)
        dual.setflags(write=False)
        object.__setattr__(obj, "_real", real)
        object.__setattr__(obj, "_dual", dual)
        return obj

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError(f"{type(self).__name__} is immutable")

    def __delattr__(self, name: str) -> None:
        raise AttributeError(f"{type(self).__name__} is immutable")

    def __reduce__(self) -> tuple[Any, ...]:
        return (type(self)._new, (np.array(self._real), np.array(self._dual)))

    # ------------------------------------------------------------------ views
    @property
    def real(self) -> np.ndarray:
        """Real part, read-only array of shape ``batch_shape + core_shape``."""
        return self._real

    @property
    def dual(self) -> np.ndarray:
        """Dual part, read-only array of shape ``batch_shape + core_shape``."""
        return self._dual

    @property
    def shape(self) -> tuple[int, ...]:
        """Batch shape (the leading axes; the 3 or 3×3 core is not included)."""
        nc = len(self._core_shape)
        return self._real.shape[: self._real.ndim - nc]

    @property
    def ndim(self) -> int:
        """Number of batch axes."""
        return len(self.shape)

    @property
    def size(self) -> int:
        """Number of batch elements."""
        return int(np.prod(self.shape, dtype=np.int64))

    @property
    def dtype(self) -> np.dtype[Any]:
        """Floating dtype of both parts (float32 or float64)."""
        return self._real.dtype

    def __bool__(self) -> bool:
        raise TypeError(
            f"the truth value of a {type(self).__name__} is ambiguous; compare .real/.dual, "
            "or use allclose()"
        )

    def __len__(self) -> int:
        if not self.shape:
            raise TypeError(f"len() of an unbatched {type(self).__name__}")
        return self.shape[0]

    def __iter__(self) -> Iterator[Any]:
        for i in range(len(self)):
            yield self[i]

    def _key(self, key: Any) -> tuple[Any, ...]:
        return batch_key(key, self.shape, type(self).__name__, len(self._core_shape))

    def __getitem__(self: _T, key: Any) -> _T:
        """Index the batch axes (the core axes are never indexed)."""
        k = self._key(key)
        return type(self)._new(self._real[k], self._dual[k])

    def reshape(self: _T, *shape: Any) -> _T:
        """Reshape the batch axes (numpy semantics, ``-1`` allowed).

        Examples
        --------
        >>> import dualkin as dk
        >>> v = dk.DualVector(np.zeros((6, 3)), np.ones((6, 3)))
        >>> v.reshape(2, 3).shape, v.reshape((3, -1)).shape
        ((2, 3), (3, 2))
        """
        if len(shape) == 1 and isinstance(shape[0], (tuple, list)):
            shape = tuple(shape[0])
        core = self._core_shape
        return type(self)._new(
            self._real.reshape(tuple(shape) + core), self._dual.reshape(tuple(shape) + core)
        )

    def broadcast_to(self: _T, shape: int | tuple[int, ...]) -> _T:
        """Broadcast the batch axes to ``shape`` (an int or a tuple).

        Examples
        --------
        >>> import dualkin as dk
        >>> a = dk.DualNumber(1.0, 2.0)
        >>> a.broadcast_to(3).shape, a.broadcast_to((2, 4)).dual.shape
        ((3,), (2, 4))
        """
        shape = (shape,) if isinstance(shape, (int, np.integer)) else tuple(shape)
        core = self._core_shape
        return type(self)._new(
            np.broadcast_to(self._real, tuple(shape) + core),
            np.broadcast_to(self._dual, tuple(shape) + core),
        )

    def astype(self: _T, dtype: Any) -> _T:
        """Convert both parts to ``float32`` or ``float64``.

        Examples
        --------
        >>> import dualkin as dk
        >>> dk.DualVector([1.0, 0.0, 0.0], [0.0, 0.0, 0.0]).astype(np.float32).dtype
        dtype('float32')
        >>> dk.DualNumber(1.0, 0.0).astype(int)
        Traceback (most recent call last):
        ...
        TypeError: dual objects are float32 or float64, not int64
        """
        dt = np.dtype(dtype)
        if dt not in (np.float32, np.float64):
            raise TypeError(f"dual objects are float32 or float64, not {dt}")
        return type(self)._new(self._real.astype(dt), self._dual.astype(dt))

    def isnan(self) -> np.ndarray:
        """Boolean array of batch shape: True where any entry of either part is NaN.

        Examples
        --------
        >>> import dualkin as dk
        >>> v = dk.DualVector([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], [[0.0, np.nan, 0.0], [0.0] * 3])
        >>> v.isnan()
        array([ True, False])
        """
        ax = tuple(range(-len(self._core_shape), 0))
        m = np.isnan(self._real) | np.isnan(self._dual)
        return m.any(axis=ax) if ax else m

    def allclose(self, other: DualArray, rtol: float = 1e-9, atol: float = 1e-12) -> bool:
        """True when both parts are close to ``other``'s (numpy ``allclose``).

        Examples
        --------
        >>> import dualkin as dk
        >>> a = dk.DualNumber(1.0, 2.0)
        >>> a.allclose(dk.DualNumber(1.0 + 1e-13, 2.0)), a.allclose(dk.DualNumber(1.0, 2.1))
        (True, False)
        """
        return bool(
            np.allclose(self._real, other.real, rtol=rtol, atol=atol)
            and np.allclose(self._dual, other.dual, rtol=rtol, atol=atol)
        )

    def __eq__(self, other: object) -> bool:
        """Exact equality of both parts (a single bool; use ``allclose`` for tolerance)."""
        if not isinstance(other, DualArray) or other._core_shape != self._core_shape:
            return NotImplemented
        return bool(
            self._real.shape == other.real.shape
            and np.array_equal(self._real, other.real, equal_nan=True)
            and np.array_equal(self._dual, other.dual, equal_nan=True)
        )

    def __ne__(self, other: object) -> bool:
        eq = self.__eq__(other)
        return eq if eq is NotImplemented else not eq

    def __repr__(self) -> str:
        name = type(self).__name__
        if self.size > 12:
            return f"<{name} batch shape {self.shape}, {self.dtype}>"
        with np.printoptions(precision=6, suppress=True):
            r = np.array2string(self._real, separator=", ", prefix=name + "(real=")
            d = np.array2string(self._dual, separator=", ", prefix=name + "(real=")
        if self._real.ndim <= 1:
            return f"{name}(real={r}, dual={d})"
        return f"{name}(real={r},\n{' ' * len(name)} dual={d})"

    # ------------------------------------------------- linear structure (+, -)
    def _same_kind(self, other: Any) -> DualArray | None:
        if isinstance(other, DualArray) and other._core_shape == self._core_shape:
            return other
        return None

    def __add__(self: _T, other: Any) -> _T:
        o = self._same_kind(other)
        if o is None:
            return NotImplemented
        return _linear_result(self, o)._new(self._real + o.real, self._dual + o.dual)

    def __sub__(self: _T, other: Any) -> _T:
        o = self._same_kind(other)
        if o is None:
            return NotImplemented
        return _linear_result(self, o)._new(self._real - o.real, self._dual - o.dual)

    def __neg__(self: _T) -> _T:
        return _plain(self)._new(-self._real, -self._dual)

    def __pos__(self: _T) -> _T:
        return self


def batch_key(key: Any, batch_shape: tuple[int, ...], name: str,
              n_core: int) -> tuple[Any, ...]:
    """An index over the batch axes only, extended with full slices over the core axes."""
    if not isinstance(key, tuple):
        key = (key,)
    if any(isinstance(k, DualArray) for k in key):
        raise TypeError("cannot index with a dual object")
    n_idx = sum(
        (np.ndim(k) if isinstance(k, np.ndarray) and k.dtype == bool else 1)
        for k in key
        if k is not None and k is not Ellipsis
    )
    if n_idx > len(batch_shape):
        raise IndexError(
            f"too many indices for {name} with batch shape {batch_shape} "
            "(only batch axes can be indexed)"
        )
    return key + (slice(None),) * n_core


def _plain(a: DualArray) -> type[Any]:
    """The class of algebraic results (sums, negation, scaling) of ``a``.

    A class states it as ``_algebra_type`` when it is not closed under the
    algebra (a Displacement plus anything is a DualTensor); otherwise its own.
    """
    return a._algebra_type or type(a)


def _linear_result(a: DualArray, b: DualArray) -> type[Any]:
    return _plain(a)
