"""Dual numbers a + ε a0 (ε² = 0) and the dual functions f(a) + ε a0 f′(a).

Seed paper, section 2, eq. 1–2.  A dual number with zero real part is a *zero
divisor*: it has no inverse, and dividing by it raises
:class:`~dualkin.errors.ZeroDivisorError`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from .._base import DualArray, _plain, as_float_array, result_dtype
from ..errors import ZeroDivisorError, format_indices

__all__ = [
    "DualNumber",
    "arccos",
    "arcsin",
    "arctan",
    "arctan2",
    "as_dual_number",
    "cos",
    "exp",
    "log",
    "sin",
    "sqrt",
    "tan",
]


def _is_real_operand(x: Any) -> bool:
    if isinstance(x, DualArray):
        return False
    if isinstance(x, (int, float, np.number, np.bool_)):
        return True
    return isinstance(x, (np.ndarray, list, tuple))


def as_dual_number(x: Any) -> DualNumber:
    """``x`` as a :class:`DualNumber` (a real array becomes ``x + ε 0``).

    Examples
    --------
    >>> as_dual_number(2.0)
    DualNumber(real=2., dual=0.)
    """
    if isinstance(x, DualNumber):
        return x
    if isinstance(x, DualArray):
        raise TypeError(f"expected a dual number or real array, got {type(x).__name__}")
    r = np.array(as_float_array(x))  # a copy: never alias the caller's array
    return DualNumber._new(r, np.zeros_like(r))


class DualNumber(DualArray):
    """Batched dual numbers ``real + ε dual``.

    Parameters
    ----------
    real : array_like, shape (...)
        Real parts.
    dual : array_like, shape (...), optional
        Dual parts (default 0); broadcast against ``real``.

    Examples
    --------
    >>> a = DualNumber(2.0, 3.0)
    >>> b = DualNumber(1.0, -1.0)
    >>> a * b
    DualNumber(real=2., dual=1.)
    >>> (a / b).real, (a / b).dual
    (array(2.), array(5.))
    >>> DualNumber([1.0, 0.0], 1.0).is_zero_divisor
    array([False,  True])
    """

    __slots__ = ()
    _core_shape = ()
    _kind = "dual number"

    @property
    def is_zero_divisor(self) -> np.ndarray:
        """Boolean array of batch shape: True where the real part is zero (no inverse), or so
        close to zero (a subnormal below 1 / the largest float, ~5.6e-309 in float64) that
        its inverse is not representable."""
        with np.errstate(invalid="ignore"):
            return np.asarray(np.abs(self._real) < _smallest_invertible(self.dtype))

    def _check_invertible(self, what: str = "invert") -> None:
        zd = self.is_zero_divisor
        if np.any(zd):
            tiny = bool(np.any(zd & (self._real != 0)))
            kind = ("zero real part, or one so small that its inverse overflows"
                    if tiny else "zero real part")
            raise ZeroDivisorError(
                f"cannot {what} a zero divisor (dual number with {kind}) "
                f"{format_indices(zd)}"
            )

    def inv(self) -> DualNumber:
        """The inverse 1/a − ε a0/a².

        Raises
        ------
        ZeroDivisorError
            Where the real part is zero, or so small (abs(a) < 1 / the largest float) that
            1/a overflows, naming those batch entries.

        Notes
        -----
        Parts of the inverse (or of a quotient ``a / b``) beyond the float range are
        ±inf, as in numpy, without a warning; a part that IEEE arithmetic leaves
        undefined (``inf - inf``, ``0 * inf``, from infinite inputs) is NaN.

        Examples
        --------
        >>> a = DualNumber(2.0, 3.0)
        >>> a.inv(), a * a.inv()  # 1/2 − ε 3/4
        (DualNumber(real=0.5, dual=-0.75), DualNumber(real=1., dual=0.))
        >>> DualNumber([1.0, 0.0], 1.0).inv()
        Traceback (most recent call last):
            ...
        dualkin.errors.ZeroDivisorError: cannot invert a zero divisor ... at batch index (1,)
        """
        self._check_invertible()
        with np.errstate(over="ignore", invalid="ignore"):  # documented: beyond range, ±inf
            r = 1.0 / self._real
            return DualNumber._new(r, -self._dual * r * r)

    def conjugate(self) -> DualNumber:
        """The dual conjugate a − ε a0.

        Examples
        --------
        >>> a = DualNumber(2.0, 3.0)
        >>> a.conjugate(), a * a.conjugate()  # a ā = a² is real
        (DualNumber(real=2., dual=-3.), DualNumber(real=4., dual=0.))
        """
        return DualNumber._new(self._real, -self._dual)

    # ------------------------------------------------------------ arithmetic
    def _coerce(self, other: Any) -> DualNumber | None:
        return _scalar_operand(self._real, other)

    def __add__(self, other: Any) -> DualNumber:
        o = self._coerce(other)
        if o is None:
            return NotImplemented
        return DualNumber._new(self._real + o.real, self._dual + o.dual)

    __radd__ = __add__

    def __sub__(self, other: Any) -> DualNumber:
        o = self._coerce(other)
        if o is None:
            return NotImplemented
        return DualNumber._new(self._real - o.real, self._dual - o.dual)

    def __rsub__(self, other: Any) -> DualNumber:
        o = self._coerce(other)
        if o is None:
            return NotImplemented
        return o - self

    def __mul__(self, other: Any) -> DualNumber:
        o = self._coerce(other)
        if o is None:
            return NotImplemented
        return DualNumber._new(self._real * o.real, self._real * o.dual + self._dual * o.real)

    __rmul__ = __mul__

    def __truediv__(self, other: Any) -> DualNumber:
        o = self._coerce(other)
        if o is None:
            return NotImplemented
        o._check_invertible("divide by")
        with np.errstate(over="ignore", invalid="ignore"):  # documented: beyond range, ±inf
            r = self._real / o.real
            return DualNumber._new(r, (self._dual - r * o.dual) / o.real)

    def __rtruediv__(self, other: Any) -> DualNumber:
        o = self._coerce(other)
        if o is None:
            return NotImplemented
        return o / self

    def __pow__(self, p: Any) -> DualNumber:
        """``a ** p`` for a real exponent: a^p + ε p a^(p−1) a0."""
        if isinstance(p, DualArray):
            return NotImplemented
        p = np.asarray(p, dtype=self.dtype)
        with np.errstate(invalid="ignore", divide="ignore"):
            r = self._real**p
            fprime = np.where(p == 0, 0.0, p * self._real ** (p - 1)).astype(self.dtype)
        return DualNumber._new(*np.broadcast_arrays(r, _chain(self._dual, fprime)))

    def __abs__(self) -> DualNumber:
        """abs(a): a with the sign of the real part, sign(a)(a + ε a0)."""
        s = np.where(self._real < 0, -1.0, 1.0).astype(self.dtype)
        return DualNumber._new(s * self._real, s * self._dual)

    def __float__(self) -> float:
        raise TypeError("a DualNumber has two parts; use .real or .dual")

    # ------------------------------------------------------------ numpy ufuncs
    def __array_ufunc__(self, ufunc: Any, method: str, *inputs: Any, **kwargs: Any) -> Any:
        if method != "__call__" or kwargs.get("out") is not None:
            return NotImplemented
        f = _UFUNCS.get(ufunc)
        if f is None:
            return NotImplemented
        return f(*inputs)


def _scalar_operand(like: np.ndarray, other: Any) -> DualNumber | None:
    """``other`` as a dual number operand of an object with real part ``like``, or None.

    A real scalar or array becomes ``other + ε 0`` in the result dtype (Python
    scalars do not promote float32); anything but a dual number or real gives None.
    """
    if isinstance(other, DualNumber):
        return other
    if _is_real_operand(other):
        r = as_float_array(other, result_dtype(like, other))
        return DualNumber._new(r, np.zeros_like(r))
    return None


def scale(obj: DualArray, other: Any) -> Any:
    """``obj * other`` for a dual vector or tensor and a dual number or real array of batch shape.

    Returns ``NotImplemented`` for other operands.  The result is of the plain
    class of ``obj`` (a Displacement times 2 is a DualTensor).
    """
    lam = _scalar_operand(obj.real, other)
    if lam is None:
        return NotImplemented
    idx = (Ellipsis,) + (None,) * len(obj._core_shape)
    lr, ld = lam.real[idx], lam.dual[idx]
    return _plain(obj)._new(lr * obj.real, lr * obj.dual + ld * obj.real)


def divide(obj: DualArray, other: Any) -> Any:
    """``obj / other``: times the inverse (ZeroDivisorError at zero divisors)."""
    if isinstance(other, DualNumber) or _is_real_operand(other):
        return scale(obj, as_dual_number(other).inv())
    return NotImplemented


def _smallest_invertible(dtype: np.dtype) -> float:
    """Smallest magnitude whose inverse is a finite float of ``dtype``."""
    kind = np.dtype(dtype)
    finfo = np.finfo(kind if kind.kind == "f" else np.float64)
    return float(1.0 / finfo.max)


def _chain(a0: np.ndarray, fprime: np.ndarray) -> np.ndarray:
    """a0 * f′(a), with 0 where a0 is 0 (so that 0 · inf is 0, not NaN)."""
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        out = a0 * fprime
    return np.where(a0 == 0, np.zeros((), dtype=out.dtype), out)


def _unary(f: Callable[[np.ndarray], np.ndarray],
           fprime: Callable[[np.ndarray, np.ndarray], np.ndarray]) -> Callable[[Any], DualNumber]:
    def g(x: Any) -> DualNumber:
        a = as_dual_number(x)
        with np.errstate(invalid="ignore", divide="ignore"):
            v = f(a.real)
            dp = fprime(a.real, v)
        d = _chain(a.dual, dp)
        # outside the real domain (NaN value from a finite input) a non-zero dual part is NaN
        d = np.where(np.isnan(v) & ~np.isnan(a.real) & (a.dual != 0), np.nan, d).astype(v.dtype)
        return DualNumber._new(v, d)

    return g


sin = _unary(np.sin, lambda a, v: np.cos(a))
cos = _unary(np.cos, lambda a, v: -np.sin(a))
tan = _unary(np.tan, lambda a, v: 1.0 + v * v)
arcsin = _unary(np.arcsin, lambda a, v: 1.0 / np.sqrt(1.0 - a * a))
arccos = _unary(np.arccos, lambda a, v: -1.0 / np.sqrt(1.0 - a * a))
arctan = _unary(np.arctan, lambda a, v: 1.0 / (1.0 + a * a))
exp = _unary(np.exp, lambda a, v: v)
log = _unary(np.log, lambda a, v: 1.0 / a)
sqrt = _unary(np.sqrt, lambda a, v: 0.5 / v)

for _f, _name in [(sin, "sin"), (cos, "cos"), (tan, "tan"), (arcsin, "arcsin"),
                  (arccos, "arccos"), (arctan, "arctan"), (exp, "exp"), (log, "log"),
                  (sqrt, "sqrt")]:
    _f.__name__ = _f.__qualname__ = _name
    _f.__doc__ = (
        f"Dual {_name}: {_name}(a) + ε a0 {_name}′(a), elementwise over batch axes.\n\n"
        "Accepts a DualNumber or a real array (dual part 0).  Outside the real\n"
        "domain the result is NaN/inf as with numpy; the dual part is 0 wherever\n"
        "the input's dual part is 0.\n"
    )
sin.__doc__ = (sin.__doc__ or "") + """
Examples
--------
>>> import numpy as np
>>> s = sin(DualNumber(np.pi / 3, 1.0))
>>> bool(np.isclose(s.dual, 0.5))
True
"""

_EXAMPLES = {
    cos: """
Examples
--------
>>> import numpy as np
>>> c = cos(DualNumber(np.pi / 2, 2.0))  # cos θ − ε d sin θ: lines at 90°, 2 apart
>>> print(f"{c.real:.6f} {c.dual:+.6f}")
0.000000 -2.000000
""",
    tan: """
Examples
--------
>>> import numpy as np
>>> t = tan(DualNumber(np.pi / 4, 1.0))  # tan′ = 1 + tan² = 2
>>> print(f"{t.real:.6f} {t.dual:.6f}")
1.000000 2.000000
""",
    arcsin: """
Examples
--------
>>> import numpy as np
>>> a = arcsin(DualNumber(0.6, 0.8))  # arcsin′(0.6) = 1/0.8
>>> print(f"{np.sin(a.real):.6f} {a.dual:.6f}")
0.600000 1.000000
>>> arcsin(2.0)  # outside [-1, 1]
DualNumber(real=nan, dual=0.)
""",
    arccos: """
Examples
--------
>>> import numpy as np
>>> a = arccos(DualNumber(0.0, 1.0))  # arccos′(0) = −1
>>> float(a.real) == np.pi / 2, float(a.dual)
(True, -1.0)
>>> a = arccos(cos(DualNumber(1.0, 2.0)))
>>> bool(np.isclose(a.real, 1.0) and np.isclose(a.dual, 2.0))
True
""",
    arctan: """
Examples
--------
>>> import numpy as np
>>> a = arctan(DualNumber(1.0, 2.0))  # arctan′(1) = 1/2
>>> float(np.degrees(a.real)), float(a.dual)
(45.0, 1.0)
""",
    exp: """
Examples
--------
>>> import numpy as np
>>> e = exp(DualNumber(np.log(2.0), 3.0))  # e^a (1 + ε a0)
>>> print(f"{e.real:.6f} {e.dual:.6f}")
2.000000 6.000000
""",
    log: """
Examples
--------
>>> log(DualNumber(1.0, 3.0))  # log′(1) = 1
DualNumber(real=0., dual=3.)
>>> float(log(DualNumber(4.0, 1.0)).dual)  # a0 / a
0.25
""",
    sqrt: """
Examples
--------
>>> sqrt(DualNumber(4.0, 1.0))  # 2 + ε 1/(2·2)
DualNumber(real=2., dual=0.25)
>>> sqrt(DualNumber(4.0, 1.0)) ** 2
DualNumber(real=4., dual=1.)
""",
}
for _f, _ex in _EXAMPLES.items():
    _f.__doc__ = (_f.__doc__ or "") + _ex


def arctan2(y: Any, x: Any) -> DualNumber:
    """Dual atan2: α = atan2(y, x), α0 = (x y0 − y x0)/(x² + y²).

    Parameters
    ----------
    y, x : DualNumber or array_like, shape (...)
        Broadcast against each other.

    Returns
    -------
    DualNumber, shape (...)
        The dual angle; its dual part is 0 where both dual parts are 0.

    Examples
    --------
    >>> a = arctan2(DualNumber(1.0, 2.0), DualNumber(0.0, 1.0))
    >>> float(a.real), float(a.dual)
    (1.5707963267948966, -1.0)
    """
    yy, xx = as_dual_number(y), as_dual_number(x)
    r = np.arctan2(yy.real, xx.real)
    num = xx.real * yy.dual - yy.real * xx.dual
    den = xx.real * xx.real + yy.real * yy.real
    with np.errstate(invalid="ignore", divide="ignore"):
        d = num / den
    d = np.where(num == 0, np.zeros((), dtype=d.dtype), d)
    return DualNumber._new(*np.broadcast_arrays(r, d))


_UFUNCS: dict[Any, Callable[..., Any]] = {
    np.sin: sin, np.cos: cos, np.tan: tan, np.arcsin: arcsin, np.arccos: arccos,
    np.arctan: arctan, np.arctan2: arctan2, np.exp: exp, np.log: log, np.sqrt: sqrt,
    np.add: lambda a, b: as_dual_number(a) + b if isinstance(a, DualNumber) else b + a,
    np.subtract: lambda a, b: a - b if isinstance(a, DualNumber) else (-b) + a,
    np.multiply: lambda a, b: a * b if isinstance(a, DualNumber) else b * a,
    np.true_divide: lambda a, b: a / b if isinstance(a, DualNumber) else b.__rtruediv__(a),
    np.negative: lambda a: -a,
    np.power: lambda a, p: a**p,
}
