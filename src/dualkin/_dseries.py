"""Derivatives of the singular factors of :mod:`dualkin._kernels`, for their values at a
dual angle (private; the Jacobians of exp/log, the dual-quaternion log, the means).

Each takes and returns plain ndarrays, batched over leading axes, with its series branch
and the reason for its threshold, like the factors themselves.
"""

from __future__ import annotations

from functools import cache, lru_cache
from math import comb, factorial
from typing import TYPE_CHECKING

import numpy as np

from ._kernels import _SMALL, _patch, cosc, log_coeff, sinc, sinc3

if TYPE_CHECKING:
    from fractions import Fraction

__all__ = ["arc_ratio", "arc_ratio_dcos", "cosc_d1", "cosc_d2", "log_coeff_d1", "sinc3_d1",
           "sinc3_d2", "sinc_d1"]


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
