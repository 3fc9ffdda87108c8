"""A 40-digit Taylor-arithmetic reference for jets of rigid motion (nothing here uses dualkin).

A motion is T(t0 + s) = exp(X(s)) with X(s) the 4×4 twist matrix of a polynomial
ξ(s) = Σ cᵢ sⁱ (six-vectors ω + ε v).  Every quantity is a truncated power
series in s whose coefficients are 4×4 mpmath matrices (numpy object arrays):

* exp(X(s)) by scaling and squaring on the series (X/2^m summed to 1e-45, then m
  squarings), so no finite difference is ever taken;
* Q(s) and ρ(s) are its blocks, R(s) = Q + ε ρ̃ Q, and R⁽ᵏ⁾ = k!·[sᵏ]R(s);
* the spatial twist Ξ(s) = T′(s) T(s)⁻¹ by series inversion, ξ⁽ʲ⁾ = j!·[sʲ]Ξ.

Products of motions multiply the series.
"""

from __future__ import annotations

from math import factorial
from typing import Any

import numpy as np
from mpmath import mp, mpf

DPS = 40


def _zeros(n: int) -> np.ndarray:
    out = np.empty((n + 1, 4, 4), dtype=object)
    out[...] = mpf(0)
    return out


def series_mul(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    n = A.shape[0] - 1
    C = _zeros(n)
    for d in range(n + 1):
        acc = A[0].dot(B[d])
        for i in range(1, d + 1):
            acc = acc + A[i].dot(B[d - i])
        C[d] = acc
    return C


def hat(w: Any, v: Any) -> np.ndarray:
    X = np.empty((4, 4), dtype=object)
    X[...] = mpf(0)
    X[0, 1], X[0, 2], X[1, 2] = -w[2], w[1], -w[0]
    X[1, 0], X[2, 0], X[2, 1] = w[2], -w[1], w[0]
    X[0, 3], X[1, 3], X[2, 3] = v[0], v[1], v[2]
    return X


class Motion:
    """exp(X(s)) as a truncated series of degree n, from polynomial twist coefficients."""

    def __init__(self, coeffs: np.ndarray, n: int) -> None:
        with mp.workdps(DPS + 10):
            X = _zeros(n)
            for i, c in enumerate(np.asarray(coeffs, dtype=float)):
                if i > n:
                    break
                X[i] = hat([mpf(x) for x in c[:3]], [mpf(x) for x in c[3:]])
            self.T = self._exp(X)
        self.n = n

    @staticmethod
    def _exp(X: np.ndarray) -> np.ndarray:
        n = X.shape[0] - 1
        size = max(abs(x) for x in X[0].ravel()) + 1
        m = max(0, int(mp.ceil(mp.log(size * 16, 2))))
        Y = X / mpf(2) ** m
        E = _zeros(n)
        E[0] = np.eye(4, dtype=int).astype(object) * mpf(1)
        term = E.copy()
        for j in range(1, 60):
            term = series_mul(term, Y) / j
            E = E + term
            if max(abs(x) for x in term.ravel()) < mpf(10) ** (-DPS - 8):
                break
        for _ in range(m):
            E = series_mul(E, E)
        return E

    def __matmul__(self, other: Motion) -> Motion:
        out = object.__new__(Motion)
        with mp.workdps(DPS + 10):
            out.T = series_mul(self.T, other.T)
        out.n = min(self.n, other.n)
        return out

    # ------------------------------------------------------------ outputs
    def pose(self) -> tuple[np.ndarray, np.ndarray]:
        """(Q, ρ) at s = 0 as float64."""
        T0 = self.T[0]
        return (np.array(T0[:3, :3], dtype=float), np.array(T0[:3, 3], dtype=float))

    def dual_series(self) -> tuple[np.ndarray, np.ndarray]:
        """Series of Q(s) and D(s) = ρ̃(s) Q(s) (object arrays (n+1, 3, 3))."""
        cached = self.__dict__.get("_dual_series")
        if cached is not None:
            return cached
        n = self.n
        Q = self.T[:, :3, :3]
        rho = self.T[:, :3, 3]
        S = np.empty((n + 1, 3, 3), dtype=object)
        S[...] = mpf(0)
        for d in range(n + 1):
            r = rho[d]
            S[d] = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]], dtype=object)
        D = np.empty_like(Q)
        for d in range(n + 1):
            acc = S[0].dot(Q[d])
            for i in range(1, d + 1):
                acc = acc + S[i].dot(Q[d - i])
            D[d] = acc
        self.__dict__["_dual_series"] = (Q, D)
        return Q, D

    def derivative(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """R⁽ᵏ⁾ (real, dual) as float64."""
        Q, D = self.dual_series()
        f = factorial(k)
        return np.array(Q[k] * f, dtype=float), np.array(D[k] * f, dtype=float)

    def tensor(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Φₖ = R⁽ᵏ⁾ R⁽⁰⁾ᵀ (real, dual) as float64, computed in mpmath."""
        with mp.workdps(DPS + 10):
            Q, D = self.dual_series()
            f = factorial(k)
            A = (Q[k] * f).dot(Q[0].T)
            B = (Q[k] * f).dot(D[0].T) + (D[k] * f).dot(Q[0].T)
        return np.array(A, dtype=float), np.array(B, dtype=float)

    def twists(self, count: int) -> list[tuple[np.ndarray, np.ndarray]]:
        """ξ⁽ʲ⁾ (ω, v) for j < count as float64: Ξ(s) = T′(s) T(s)⁻¹."""
        key = ("_twists", count)
        if key in self.__dict__:
            return self.__dict__[key]
        n = self.n
        B = inverse(self).T
        with mp.workdps(DPS + 10):
            T = self.T
            Td = _zeros(n)
            for d in range(n):
                Td[d] = T[d + 1] * (d + 1)
            Xi = series_mul(Td, B)
            out = []
            for j in range(count):
                M = Xi[j] * factorial(j)
                w = np.array([M[2, 1], M[0, 2], M[1, 0]], dtype=float)
                v = np.array(M[:3, 3], dtype=float)
                out.append((w, v))
        self.__dict__[key] = out
        return out

    def point_derivative(self, p: np.ndarray, k: int) -> np.ndarray:
        """x⁽ᵏ⁾ for the body point now at p (float64 in, mpmath inside)."""
        with mp.workdps(DPS + 10):
            T = self.T
            Q0, r0 = T[0][:3, :3], T[0][:3, 3]
            pm = np.array([mpf(float(x)) for x in p], dtype=object)
            xb = Q0.T.dot(pm - r0)
            f = factorial(k)
            x = (T[k][:3, :3].dot(xb) + T[k][:3, 3]) * f
        return np.array(x, dtype=float)


def random_coeffs(rng: np.random.Generator, degree: int, angle: float,
                  translation: float = 1.0) -> np.ndarray:
    """Coefficients (degree + 1, 6) of ξ(s): ξ(0) of rotation angle ``angle``."""
    c = rng.normal(size=(degree + 1, 6)) * 0.6
    u = rng.normal(size=3)
    u /= np.linalg.norm(u)
    c[0, :3] = angle * u
    c[0, 3:] *= translation
    return c


def inverse(m: Motion) -> Motion:
    """The motion T(s)⁻¹ (series inversion)."""
    n = m.n
    out = object.__new__(Motion)
    with mp.workdps(DPS + 10):
        T = m.T
        Q0, r0 = T[0][:3, :3], T[0][:3, 3]
        inv0 = _zeros(0)[0]
        inv0[:3, :3] = Q0.T
        inv0[:3, 3] = -Q0.T.dot(r0)
        inv0[3, 3] = mpf(1)
        B = _zeros(n)
        B[0] = inv0
        for d in range(1, n + 1):
            acc = T[1].dot(B[d - 1])
            for i in range(2, d + 1):
                acc = acc + T[i].dot(B[d - i])
            B[d] = -inv0.dot(acc)
    out.T = B
    out.n = n
    return out


def shifted(coeffs: np.ndarray, h: float) -> np.ndarray:
    """Coefficients of ξ(h + s) from those of ξ(s) (binomial expansion, float64)."""
    c = np.asarray(coeffs, dtype=float)
    out = np.zeros_like(c)
    from math import comb
    for i in range(c.shape[0]):
        for j in range(i + 1):
            out[j] += comb(i, j) * h ** (i - j) * c[i]
    return out
