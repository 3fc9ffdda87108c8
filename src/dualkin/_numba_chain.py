"""Compiled kernels of serial chains (numba): fused FK, FK + Jacobian, and the IK solver.

Imported only when a :class:`~dualkin.Chain` runs with ``dk.set_backend("numba")`` (never by
``import dualkin``).  The kernels evaluate, one configuration at a time, the formulas of the
numpy path in :mod:`dualkin.kinematics.chain` and :mod:`dualkin.kinematics.ik` — joint frame
after joint frame with R = I + sin θ K + (1 − cos θ) K² folded into the constant (3, 9)
blocks, the rotation error by the logarithm of :mod:`dualkin._se3` (its near-π branch is
:func:`dualkin._kernels.near_pi_omega`), the same damping, active set, restart and stall
rules, the same random starts (drawn by the caller) — so the two backends agree to rounding.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np

from . import _chain_kernels as CK
from . import _kernels as K
from . import _numba

__all__ = ["fk", "ik", "jacobian"]

_jit: Any = numba.njit(cache=True, error_model="numpy", nogil=True)
_near_pi_omega: Any = _numba.compiled("near_pi_omega")  # _kernels' formula, compiled once
_NEAR_PI_COS = K.NEAR_PI_COS
_PI_NOISE = K.PI_NOISE


_forward: Any = _jit(CK.forward_one)
_columns: Any = _jit(CK.columns_one)


@_jit
def _fk_batch(q: Any, P: Any, XQ: Any, Xp: Any, Xa: Any, rev: Any, src: Any, mult: Any,
              off: Any, tipQ: Any, tipp: Any, Q: Any, p: Any) -> None:
    W = np.empty((0, 3))
    for i in range(q.shape[0]):
        _forward(q[i], P, XQ, Xp, Xa, rev, src, mult, off, tipQ, tipp, Q[i], p[i], W, W)


@_jit
def _jac_batch(q: Any, P: Any, XQ: Any, Xp: Any, Xa: Any, rev: Any, src: Any, mult: Any,
               off: Any, tipQ: Any, tipp: Any, frame: int, Jw: Any, Jv: Any) -> None:
    m = P.shape[0]
    W = np.empty((m, 3))
    PJ = np.empty((m, 3))
    Q = np.empty((3, 3))
    p = np.empty(3)
    for i in range(q.shape[0]):
        _forward(q[i], P, XQ, Xp, Xa, rev, src, mult, off, tipQ, tipp, Q, p, W, PJ)
        _columns(W, PJ, rev, src, mult, Q, p, frame, Jw[i], Jv[i])


def _args(chain: Any) -> tuple[Any, ...]:
    a = chain._cache.get("numba")
    if a is None:
        a = tuple(np.ascontiguousarray(x) for x in (
            chain._P, chain._XQ, chain._Xp, chain._Xa, chain._rev, chain._src, chain._mult,
            chain._off, chain._tipQ, chain._tipp))
        chain._cache["numba"] = a
    return a


_ENTRY: dict[str, Any] = {}


def _canonical(q: np.ndarray) -> np.ndarray:
    """q as a C-contiguous writable float64 array (a copy only when it is not one)."""
    f = q.flags
    if q.dtype == np.float64 and f.c_contiguous and f.writeable:
        return q
    return np.array(q, dtype=np.float64, order="C")


def _call(kernel: Any, name: str, *args: Any) -> None:
    """Call a kernel through its compiled entry point once its one signature is known.

    The arguments always have the same types (C-contiguous writable float64 inputs and
    outputs, the chain's read-only arrays), so after the first call (which compiles or loads
    the cache) the dispatcher's type resolution is skipped: ~1 µs of a single call.
    """
    ep = _ENTRY.get(name)
    if ep is None:
        kernel(*args)
        sig = tuple(numba.typeof(a) for a in args)
        over = kernel.overloads.get(sig)
        if over is not None:
            _ENTRY[name] = over.entry_point
        return
    ep(*args)


def fk(chain: Any, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(Q (B, 3, 3), p (B, 3)) of a flat batch of configurations."""
    B = q.shape[0]
    Q = np.empty((B, 3, 3))
    p = np.empty((B, 3))
    _call(_fk_batch, "fk", _canonical(q), *_args(chain), Q, p)
    return Q, p


def jacobian(chain: Any, q: np.ndarray, frame: int) -> tuple[np.ndarray, np.ndarray]:
    """(ω, v) columns (B, n, 3) in frame 0 spatial, 1 body, 2 hybrid."""
    B = q.shape[0]
    Jw = np.empty((B, chain.dof, 3))
    Jv = np.empty((B, chain.dof, 3))
    _call(_jac_batch, "jac", _canonical(q), *_args(chain), int(frame),
          Jw, Jv)
    return Jw, Jv


# ------------------------------------------------------------------------- IK
@_jit
def _residual(q: Any, P: Any, XQ: Any, Xp: Any, Xa: Any, rev: Any, src: Any, mult: Any,
              off: Any, tipQ: Any, tipp: Any, Qt: Any, pt: Any, Q: Any, p: Any, W: Any,
              PJ: Any, Jw: Any, Jv: Any, r: Any) -> None:
    """r (6,) = (log(Q* Qᵀ), p* − p) and the hybrid Jacobian columns at q."""
    _forward(q, P, XQ, Xp, Xa, rev, src, mult, off, tipQ, tipp, Q, p, W, PJ)
    _columns(W, PJ, rev, src, mult, Q, p, 2, Jw, Jv)
    e00 = Qt[0, 0] * Q[0, 0] + Qt[0, 1] * Q[0, 1] + Qt[0, 2] * Q[0, 2]
    e01 = Qt[0, 0] * Q[1, 0] + Qt[0, 1] * Q[1, 1] + Qt[0, 2] * Q[1, 2]
    e02 = Qt[0, 0] * Q[2, 0] + Qt[0, 1] * Q[2, 1] + Qt[0, 2] * Q[2, 2]
    e10 = Qt[1, 0] * Q[0, 0] + Qt[1, 1] * Q[0, 1] + Qt[1, 2] * Q[0, 2]
    e11 = Qt[1, 0] * Q[1, 0] + Qt[1, 1] * Q[1, 1] + Qt[1, 2] * Q[1, 2]
    e12 = Qt[1, 0] * Q[2, 0] + Qt[1, 1] * Q[2, 1] + Qt[1, 2] * Q[2, 2]
    e20 = Qt[2, 0] * Q[0, 0] + Qt[2, 1] * Q[0, 1] + Qt[2, 2] * Q[0, 2]
    e21 = Qt[2, 0] * Q[1, 0] + Qt[2, 1] * Q[1, 1] + Qt[2, 2] * Q[1, 2]
    e22 = Qt[2, 0] * Q[2, 0] + Qt[2, 1] * Q[2, 1] + Qt[2, 2] * Q[2, 2]
    c = 0.5 * (e00 + e11 + e22 - 1.0)
    c = min(max(c, -1.0), 1.0)
    x0 = 0.5 * (e21 - e12)
    x1 = 0.5 * (e02 - e20)
    x2 = 0.5 * (e10 - e01)
    s = math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
    alpha = math.atan2(s, c)
    ratio = alpha / s if s != 0.0 else 1.0
    x0 *= ratio
    x1 *= ratio
    x2 *= ratio
    if c < _NEAR_PI_COS:
        x0, x1, x2 = _near_pi_omega(e00, e01, e02, e10, e11, e12, e20, e21, e22, c, alpha,
                                    x0, x1, x2, s > _PI_NOISE)
    r[0], r[1], r[2] = x0, x1, x2
    r[3], r[4], r[5] = pt[0] - p[0], pt[1] - p[1], pt[2] - p[2]


@_jit
def _solve_spd(A: Any, g: Any, x: Any) -> None:
    """x = A⁻¹ g by Cholesky (A symmetric positive definite, n × n; A is overwritten by L)."""
    n = A.shape[0]
    L = A
    for i in range(n):
        for j in range(i + 1):
            acc = A[i, j]
            for k in range(j):
                acc -= L[i, k] * L[j, k]
            if i == j:
                L[i, i] = math.sqrt(acc) if acc > 0.0 else 1e-300
            else:
                L[i, j] = acc / L[j, j]
    for i in range(n):
        acc = g[i]
        for k in range(i):
            acc -= L[i, k] * x[k]
        x[i] = acc / L[i, i]
    for i in range(n - 1, -1, -1):
        acc = x[i]
        for k in range(i + 1, n):
            acc -= L[k, i] * x[k]
        x[i] = acc / L[i, i]


@_jit
def _lm_step(Jw: Any, Jv: Any, r: Any, sw: Any, mu: float, held: Any, dq: Any, A: Any,
             g: Any) -> None:
    """(JᵀWJ + μ I) Δq = JᵀW r over the joints not held (held ones get Δq = 0)."""
    n = Jw.shape[0]
    for i in range(n):
        g[i] = 0.0
        for k in range(n):
            A[i, k] = 0.0
    for i in range(n):
        if held[i]:
            continue
        for k in range(n):
            if held[k]:
                continue
            acc = 0.0
            for a in range(3):
                acc += sw[a] * sw[a] * Jw[i, a] * Jw[k, a] + sw[3 + a] * sw[3 + a] * Jv[i, a] * Jv[
                    k, a]
            A[i, k] = acc
        acc = 0.0
        for a in range(3):
            acc += sw[a] * sw[a] * Jw[i, a] * r[a] + sw[3 + a] * sw[3 + a] * Jv[i, a] * r[3 + a]
        g[i] = acc
    for i in range(n):
        A[i, i] += mu
    _solve_spd(A, g, dq)
    for i in range(n):
        if held[i]:
            dq[i] = 0.0


@_jit
def _ik_batch(Qt: Any, pt: Any, starts: Any, lo: Any, hi: Any, sw: Any, tol: Any,
              max_iter: int, stall_max: int, bad: Any, P: Any, XQ: Any, Xp: Any, Xa: Any,
              rev: Any, src: Any, mult: Any, off: Any, tipQ: Any, tipp: Any, q_out: Any,
              it_out: Any, att_out: Any) -> None:
    R1, B, n = starts.shape
    m = P.shape[0]
    W = np.empty((m, 3))
    PJ = np.empty((m, 3))
    Q = np.empty((3, 3))
    p = np.empty(3)
    Jw = np.empty((n, 3))
    Jv = np.empty((n, 3))
    pJw = np.empty((n, 3))
    pJv = np.empty((n, 3))
    r = np.empty(6)
    pr = np.empty(6)
    q = np.empty(n)
    pq = np.empty(n)
    dq = np.empty(n)
    held = np.zeros(n, dtype=np.bool_)
    none = np.zeros(n, dtype=np.bool_)
    A = np.empty((n, n))
    g = np.empty(n)
    for b in range(B):
        best_cost = np.inf
        for i in range(n):
            q_out[b, i] = starts[0, b, i]
        it_total = 0
        attempt = 0
        if bad[b]:
            it_out[b] = 0
            att_out[b] = 0
            continue
        while attempt < R1:
            for i in range(n):
                q[i] = starts[attempt, b, i]
            lam = 1.0
            prev_cost = np.inf
            att_best = np.inf
            stall = 0
            it = 0
            solved = False
            while True:
                _residual(q, P, XQ, Xp, Xa, rev, src, mult, off, tipQ, tipp, Qt[b], pt[b], Q,
                          p, W, PJ, Jw, Jv, r)
                cost = 0.0
                pos = 0.0
                rot = 0.0
                for a in range(6):
                    cost += sw[a] * sw[a] * r[a] * r[a]
                for a in range(3):
                    if sw[a] > 0:
                        rot += r[a] * r[a]
                    if sw[3 + a] > 0:
                        pos += r[3 + a] * r[3 + a]
                cost *= 0.5
                it += 1
                it_total += 1
                if cost < best_cost:
                    best_cost = cost
                    for i in range(n):
                        q_out[b, i] = q[i]
                if math.sqrt(pos) <= tol[3] and math.sqrt(rot) <= tol[0]:
                    for i in range(n):
                        q_out[b, i] = q[i]
                    solved = True
                    break
                worse = cost > prev_cost
                if worse:
                    lam *= 4.0
                    for i in range(n):
                        q[i] = pq[i]
                    cost = prev_cost
                else:
                    lam = max(lam * 0.5, 1e-6)
                    prev_cost = cost
                    for i in range(n):
                        pq[i] = q[i]
                        for a in range(3):
                            pJw[i, a] = Jw[i, a]
                            pJv[i, a] = Jv[i, a]
                    for a in range(6):
                        pr[a] = r[a]
                if cost < 0.99 * att_best:
                    att_best = cost
                    stall = 0
                else:
                    stall += 1
                if stall >= stall_max or it >= max_iter or lam > 1e8:
                    break
                mu = lam * prev_cost + 1e-12
                _lm_step(pJw, pJv, pr, sw, mu, none, dq, A, g)
                any_held = False
                for i in range(n):
                    held[i] = (q[i] <= lo[i] and dq[i] < 0) or (q[i] >= hi[i] and dq[i] > 0)
                    any_held = any_held or held[i]
                if any_held:
                    _lm_step(pJw, pJv, pr, sw, mu, held, dq, A, g)
                for i in range(n):
                    q[i] = min(max(q[i] + dq[i], lo[i]), hi[i])
            attempt += 1
            if solved:
                break
        it_out[b] = it_total
        att_out[b] = min(attempt, R1)


def ik(chain: Any, Qt: np.ndarray, pt: np.ndarray, starts: np.ndarray, lim: np.ndarray,
       wmask: np.ndarray, tol6: np.ndarray, max_iterations: int, stall: int,
       bad: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(q (B, n), iterations (B,), attempts (B,)) of the batched LM (see kinematics.ik)."""
    _, B, n = starts.shape
    q = np.empty((B, n))
    it = np.zeros(B, dtype=np.int64)
    att = np.zeros(B, dtype=np.int64)
    _ik_batch(Qt, pt, np.ascontiguousarray(starts), np.ascontiguousarray(lim[:, 0]),
              np.ascontiguousarray(lim[:, 1]), np.sqrt(wmask), tol6, int(max_iterations),
              int(stall), bad, *_args(chain), q, it, att)
    return q, it, att
