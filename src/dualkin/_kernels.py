"""Real-array kernels shared by every module (batched over leading axes).

Everything here takes and returns plain ndarrays; the dual classes are built
on top.  Singular factors (functions of an angle with a removable singularity
at 0) are all in this file, each with its series branch and the reason for its
threshold.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache, lru_cache
from math import comb, factorial
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from fractions import Fraction

__all__ = [
    "cross",
    "dot",
    "matmul",
    "matvec",
    "norm",
    "skew",
    "vee",
]


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Dot product over the last axis, shape (...)."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def _safe_range(dtype: np.dtype) -> tuple[float, float]:
    """Norms inside this range have squares that neither under- nor overflow."""
    fi = np.finfo(dtype)
    return float(np.sqrt(fi.tiny)) * 4.0, float(np.sqrt(fi.max)) / 4.0


def norm(a: np.ndarray) -> np.ndarray:
    """Euclidean norm over the last axis, shape (...).

    The fast sum of squares is used where it is safe; elements whose norm is
    outside about [1e-154, 1e154] in float64 ([1e-19, 1e19] in float32), where the
    squares could under- or overflow, are recomputed with ``hypot``.
    """
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    with np.errstate(over="ignore", under="ignore"):
        n = np.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
    tiny, huge = _safe_range(n.dtype if n.dtype.kind == "f" else np.dtype(np.float64))
    risky = ((n < tiny) & (n != 0)) | (n > huge) | ((n == 0) & np.any(a != 0, axis=-1))
    if np.any(risky):
        n = np.array(n)
        n[risky] = np.hypot(np.hypot(a0[risky], a1[risky]), a2[risky])
    return n


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product over the last axis, shape (..., 3)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape), dtype=np.result_type(a, b))
    out[..., 0] = a1 * b2 - a2 * b1
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out


def skew(a: np.ndarray) -> np.ndarray:
    """The skew matrix ã with ã b = a × b, shape (..., 3, 3)."""
    z = np.zeros_like(a[..., 0])
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    return np.stack(
        [
            np.stack([z, -a2, a1], axis=-1),
            np.stack([a2, z, -a0], axis=-1),
            np.stack([-a1, a0, z], axis=-1),
        ],
        axis=-2,
    )


def vee(m: np.ndarray) -> np.ndarray:
    """Axial vector of the skew part of m: ½(m32 − m23, m13 − m31, m21 − m12)."""
    return 0.5 * np.stack(
        [m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0], m[..., 1, 0] - m[..., 0, 1]],
        axis=-1,
    )


def matvec(m: np.ndarray, v: np.ndarray) -> np.ndarray:
    """m @ v over batch axes, shape (..., 3) (component form: faster than matmul)."""
    v0, v1, v2 = v[..., None, 0], v[..., None, 1], v[..., None, 2]
    return m[..., 0] * v0 + m[..., 1] * v1 + m[..., 2] * v2


def matmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a @ b over batch axes, shape (..., 3, 3)."""
    return np.matmul(a, b)


# ----------------------------------------------------------------------------
# Singular factors.  Each is evaluated by its closed form above a threshold and
# by its Taylor series below it.  The thresholds are where the truncated series
# error (first omitted term) falls below one ulp of the factor's value in
# float64, while the closed form still has relative error ≲ 1e-12 there
# (its cancellation loses ~ eps/x² relative).
# ----------------------------------------------------------------------------

_SMALL = 2e-3  # x⁶ term of each series below is < 1e-19 relative at x = 2e-3


def _patch(x: np.ndarray, threshold: float | tuple[float, float],
           closed: Callable[[np.ndarray], np.ndarray],
           series: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    """closed(x) where |x| >= threshold, series(x²) below (computed only where needed).

    ``threshold`` may be a pair (float64, float32): a closed form that cancels
    needs a larger series range in float32.
    """
    if isinstance(threshold, tuple):
        threshold = threshold[1] if x.dtype == np.float32 else threshold[0]
    small = np.abs(x) < threshold
    if not np.any(small):
        with np.errstate(invalid="ignore", divide="ignore"):
            return closed(x)
    if x.ndim == 0:
        return np.asarray(series(x * x))
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.array(closed(x))
    xs = x[small]
    out[small] = series(xs * xs)
    return out


def sinc(x: np.ndarray) -> np.ndarray:
    """sin(x)/x, 1 at 0 (series 1 − x²/6 + x⁴/120 below 2e-3)."""
    x = np.asarray(x)
    return _patch(x, _SMALL, lambda y: np.sin(y) / y,
                  lambda y2: 1.0 - y2 / 6.0 + y2 * y2 / 120.0)


def cosc(x: np.ndarray) -> np.ndarray:
    """(1 − cos x)/x², ½ at 0.  Closed form written as 2 sin²(x/2)/x² (no cancellation)."""
    x = np.asarray(x)

    def closed(y: np.ndarray) -> np.ndarray:
        h = np.sin(0.5 * y) / y
        return 2.0 * h * h

    return _patch(x, _SMALL, closed, lambda y2: 0.5 - y2 / 24.0 + y2 * y2 / 720.0)


def sinc3(x: np.ndarray) -> np.ndarray:
    """(x − sin x)/x³, 1/6 at 0.

    The closed form cancels badly: relative error ≈ eps/x² · 6, so the series
    (1/6 − x²/120 + x⁴/5040 − x⁶/362880) is used below 0.05 in float64, where
    its first omitted term x⁸/39916800 is < 1e-18 relative and the closed form
    would already lose ~2e-12; in float32 below 1.0 (omitted term 1.5e-7
    relative there, the closed form ~7e-7).
    """
    x = np.asarray(x)
    return _patch(x, (0.05, 1.0), lambda y: (y - np.sin(y)) / (y * y * y),
                  lambda y2: 1.0 / 6.0 - y2 / 120.0 + y2 * y2 / 5040.0 - y2 * y2 * y2 / 362880.0)


def log_coeff(x: np.ndarray) -> np.ndarray:
    """(1/x²)(1 − (x/2) cot(x/2)), 1/12 at 0: the ω̃² coefficient of V⁻¹.

    (x/2)cot(x/2) is written x sin x / (2(1 − cos x)) = (x/2) cos(x/2)/sin(x/2),
    which is exact near π (never (1 + cos x)/sin x: docs/theory.md, "Numerics").  The difference
    1 − (x/2)cot(x/2) cancels near 0, so the series
    1/12 + x²/720 + x⁴/30240 + x⁶/1209600 is used below 0.05 in float64 (first
    omitted term x⁸/47900160 < 1e-18 relative), below 1.0 in float32 (2.5e-7).
    """
    x = np.asarray(x)

    def closed(y: np.ndarray) -> np.ndarray:
        h = 0.5 * y
        return (1.0 - h * np.cos(h) / np.sin(h)) / (y * y)

    return _patch(x, (0.05, 1.0), closed,
                  lambda y2: 1.0 / 12.0 + y2 / 720.0 + y2 * y2 / 30240.0 + y2 * y2 * y2 / 1209600.0)


def half_cot_half(x: np.ndarray) -> np.ndarray:
    """(x/2) cot(x/2), 1 at 0 (series 1 − x²/12 − x⁴/720 below 2e-3)."""
    x = np.asarray(x)

    def closed(y: np.ndarray) -> np.ndarray:
        h = 0.5 * y
        return h * np.cos(h) / np.sin(h)

    return _patch(x, _SMALL, closed, lambda y2: 1.0 - y2 / 12.0 - y2 * y2 / 720.0)


# ----------------------------------------------------------------------------
# Derivatives of the even factors, for their values at a dual angle.
#
# Every factor f above is even, f(x) = g(x²).  At a dual angle α̂ = α + ε d with
# α̂² = ψ·ψ = ω·ω + 2ε ω·v, the transfer principle gives
#     f(α̂) = g(α̂²) = f(α) + ε (ω·v) Df(α),   Df(x) := f′(x)/x = 2 g′(x²),
# which never divides by α (d = ω·v/α is singular at α = 0, Df is not).  D of
# an even analytic function is again even and analytic, so D²f is defined the
# same way.  The closed forms below follow from D(u/x²) = (Du − 2u/x²)/x²; each
# application of D cancels more (relative error ~ eps/x^(2k+2) near 0), so
# these use their Taylor series (20 terms in x², exact rational coefficients
# generated below) on a wide range: |x| < 2.5 (2.0 for the log_coeff family,
# whose series converges only for |x| < 2π) in float64, where the first omitted
# term is < 1e-17 relative and the closed forms above have relative error
# ≲ 2e-14 (measured against 50-digit mpmath); in float32 the series covers
# |x| < 4 (3.5), i.e. all of [0, π].
# ----------------------------------------------------------------------------

_N_TERMS = 20


def _bernoulli(n: int) -> list[Fraction]:
    """B_0 … B_n (B_1 = −½), exact."""
    from fractions import Fraction  # lazily: import dualkin stays light

    b = [Fraction(1)]
    for m in range(1, n + 1):
        b.append(-sum(comb(m + 1, k) * b[k] for k in range(m)) / Fraction(m + 1))
    return b


@lru_cache(maxsize=1)
def _taylor() -> dict[str, list[Fraction]]:
    """Exact Taylor coefficients in x² of the even factors (enough for two D's)."""
    from fractions import Fraction

    n = _N_TERMS + 2
    bern = _bernoulli(2 * n + 2)
    return {
        "sinc": [Fraction((-1) ** k, factorial(2 * k + 1)) for k in range(n)],
        "cosc": [Fraction((-1) ** k, factorial(2 * k + 2)) for k in range(n)],
        "sinc3": [Fraction((-1) ** k, factorial(2 * k + 3)) for k in range(n)],
        # (1 − (x/2)cot(x/2))/x² = −Σ_{m≥1} (−1)^m B_2m x^(2m−2)/(2m)!
        "log_coeff": [-((-1) ** m) * bern[2 * m] / factorial(2 * m) for m in range(1, n + 1)],
        # x/sin x = Σ_{m≥0} (−1)^(m+1) (2^(2m) − 2) B_2m x^(2m)/(2m)!
        "arc_ratio": [(-1) ** (m + 1) * (2 ** (2 * m) - 2) * bern[2 * m] / factorial(2 * m)
                      for m in range(n)],
    }


@cache
def _d_series(name: str, order: int) -> tuple[float, ...]:
    """The first _N_TERMS coefficients (in x²) of D^order of a factor (computed on first use)."""
    c = _taylor()[name]
    for _ in range(order):
        c = [2 * (k + 1) * c[k + 1] for k in range(len(c) - 1)]
    return tuple(float(a) for a in c[:_N_TERMS])


_WIDE = (2.5, 4.0)  # series range of the D factors (float64, float32)
_WIDE_LOG = (2.0, 3.5)  # log_coeff family: its series converges for |x| < 2π only


def _horner(coeffs: tuple[float, ...], y2: np.ndarray) -> np.ndarray:
    out = np.full_like(y2, coeffs[-1])
    for a in coeffs[-2::-1]:
        out = out * y2 + a
    return out


def sinc_d1(x: np.ndarray) -> np.ndarray:
    """D sinc = (cos x − sin x/x)/x², −1/3 at 0 (sinc at a dual angle)."""
    x = np.asarray(x)
    return _patch(x, _WIDE, lambda y: (np.cos(y) - sinc(y)) / (y * y),
                  lambda y2: _horner(_d_series("sinc", 1), y2))


def cosc_d1(x: np.ndarray) -> np.ndarray:
    """D cosc = (sinc x − 2 cosc x)/x², −1/12 at 0: (1 − cos α)/α² at a dual angle."""
    x = np.asarray(x)
    return _patch(x, _WIDE, lambda y: (sinc(y) - 2.0 * cosc(y)) / (y * y),
                  lambda y2: _horner(_d_series("cosc", 1), y2))


def cosc_d2(x: np.ndarray) -> np.ndarray:
    """D² cosc = (D sinc − 4 D cosc)/x², 1/90 at 0."""
    x = np.asarray(x)
    return _patch(x, _WIDE, lambda y: (sinc_d1(y) - 4.0 * cosc_d1(y)) / (y * y),
                  lambda y2: _horner(_d_series("cosc", 2), y2))


def sinc3_d1(x: np.ndarray) -> np.ndarray:
    """D sinc3 = (cosc x − 3 sinc3 x)/x², −1/60 at 0: (α − sin α)/α³ at a dual angle."""
    x = np.asarray(x)
    return _patch(x, _WIDE, lambda y: (cosc(y) - 3.0 * sinc3(y)) / (y * y),
                  lambda y2: _horner(_d_series("sinc3", 1), y2))


def sinc3_d2(x: np.ndarray) -> np.ndarray:
    """D² sinc3 = (D cosc − 5 D sinc3)/x², 1/630 at 0."""
    x = np.asarray(x)
    return _patch(x, _WIDE, lambda y: (cosc_d1(y) - 5.0 * sinc3_d1(y)) / (y * y),
                  lambda y2: _horner(_d_series("sinc3", 2), y2))


def log_coeff_d1(x: np.ndarray) -> np.ndarray:
    """D log_coeff = (sinc3/(2 cosc) − 2 log_coeff)/x², 1/360 at 0 (the inverse Jacobians).

    From (x/2)cot(x/2) = 1 − x² log_coeff and its derivative
    (sin x − x)/(2(1 − cos x)) = −x sinc3/(2 cosc); finite up to the pole at 2π.
    """
    x = np.asarray(x)
    return _patch(x, _WIDE_LOG,
                  lambda y: (0.5 * sinc3(y) / cosc(y) - 2.0 * log_coeff(y)) / (y * y),
                  lambda y2: _horner(_d_series("log_coeff", 1), y2))


def arc_ratio(x: np.ndarray) -> np.ndarray:
    """x/sin x, 1 at 0 (the logarithm of a unit quaternion, half-angle x ∈ [0, π)).

    The closed form does not cancel; the series only avoids 0/0 (below 2e-3).
    """
    x = np.asarray(x)
    return _patch(x, _SMALL, lambda y: y / np.sin(y),
                  lambda y2: _horner(_d_series("arc_ratio", 0)[:4], y2))


def arc_ratio_dcos(x: np.ndarray) -> np.ndarray:
    """d(x/sin x)/d(cos x) = (x cos x − sin x)/sin³ x, −1/3 at 0.

    The derivative of the quaternion-log factor with respect to the scalar
    part w = cos x, written −(x/sin x)·D(x/sin x) for the series.  The closed
    form cancels (relative error ~ eps/x²): the series (poles at ±π, 20 terms)
    is used below 0.5, where its first omitted term is < 1e-30 relative and the
    closed form is accurate to ~1e-15; below 1.5 in float32.
    """
    x = np.asarray(x)

    def closed(y: np.ndarray) -> np.ndarray:
        s = np.sin(y)
        return (y * np.cos(y) - s) / (s * s * s)

    return _patch(x, (0.5, 1.5), closed,
                  lambda y2: -_horner(_d_series("arc_ratio", 1), y2)
                  * _horner(_d_series("arc_ratio", 0), y2))


def dot4(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Dot product of 4-vectors (quaternions) over the last axis, shape (...)."""
    return (a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]
            + a[..., 2] * b[..., 2] + a[..., 3] * b[..., 3])
