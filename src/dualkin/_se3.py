"""Lean batched SE(3) primitives on flat arrays: exp, log, compose, apply, inverse (private).

Each primitive takes Q (N, 3, 3) / ρ (N, 3) or ω, v (N, 3) and writes into
output arrays.  The numpy path works in chunks of :data:`dualkin._backend.CHUNK`
poses (temporaries stay in cache, memory stays bounded), computes the factors
of a pose from as few transcendental calls as the formulas allow (exp: one
tan of α/4; log: one arctan2, the cotangent from the matrix itself), and runs
the near-π axis extraction only on the poses that need it.  With
``set_backend("numba")`` and batches of at least ``NUMBA_MIN_BATCH`` poses,
float64 work goes to the fused kernels of :mod:`dualkin._numba`, which
compile the same formulas of :mod:`dualkin._kernels` (same thresholds, same
branches).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from . import _backend
from . import _kernels as K

__all__ = ["apply", "compose", "exp", "inverse", "log", "log_rotation_flat"]


def _chunks(n: int) -> range:
    return range(0, n, _backend.CHUNK)


def _run(n: int, fn: Callable[..., Any], *arrays: np.ndarray) -> None:
    """fn(*(a[s:e] for a in arrays)) over the chunks of n elements."""
    if n <= _backend.CHUNK:
        fn(*arrays)
        return
    for s in _chunks(n):
        e = min(n, s + _backend.CHUNK)
        fn(*(a[s:e] for a in arrays))


def _fast(n: int, *arrays: np.ndarray) -> bool:
    return _backend.use_numba(n) and all(a.dtype == np.float64 for a in arrays)


# -------------------------------------------------------------------- exp
def _small_thresholds(dtype: np.dtype[Any]) -> tuple[float, float]:
    return K.SMALL, (K.SMALL_CANCEL_F32 if dtype == np.float32 else K.SMALL_CANCEL)


def _exp_block(w: np.ndarray, v: np.ndarray, Q: np.ndarray, rho: np.ndarray) -> None:
    m = w.shape[0]
    wt = np.ascontiguousarray(w.T)  # (3, m): every operation below on contiguous rows
    vt = np.ascontiguousarray(v.T)
    w0, w1, w2 = wt
    a2 = w0 * w0
    a2 += w1 * w1
    a2 += w2 * w2
    alpha = np.sqrt(a2)
    small, cancel = _small_thresholds(w.dtype)
    with np.errstate(invalid="ignore", divide="ignore"):
        sa, cb, ca, sc3 = K.exp_factors(alpha, np.tan(0.25 * alpha))
    lo = np.flatnonzero(alpha < cancel)
    if lo.size:
        y2 = a2[lo]
        sc3[lo] = K.sinc3_series(y2)
        lo2 = lo[alpha[lo] < small]
        if lo2.size:
            y2 = a2[lo2]
            sa[lo2] = K.sinc_series(y2)
            cb[lo2] = K.cosc_series(y2)
    q = np.empty((9, m), dtype=w.dtype)
    bw0, bw1, bw2 = cb * w0, cb * w1, cb * w2
    aw0, aw1, aw2 = sa * w0, sa * w1, sa * w2
    t = bw0 * w1
    np.subtract(t, aw2, out=q[1])
    np.add(t, aw2, out=q[3])
    np.multiply(bw0, w2, out=t)
    np.add(t, aw1, out=q[2])
    np.subtract(t, aw1, out=q[6])
    np.multiply(bw1, w2, out=t)
    np.subtract(t, aw0, out=q[5])
    np.add(t, aw0, out=q[7])
    np.multiply(bw0, w0, out=q[0])
    q[0] += ca
    np.multiply(bw1, w1, out=q[4])
    q[4] += ca
    np.multiply(bw2, w2, out=q[8])
    q[8] += ca
    np.copyto(Q.reshape(m, 9), q.T)
    # ρ = v + b (ω × v) + c (ω × (ω × v))
    v0, v1, v2 = vt
    x0 = w1 * v2 - w2 * v1
    x1 = w2 * v0 - w0 * v2
    x2 = w0 * v1 - w1 * v0
    y0 = w1 * x2 - w2 * x1
    y1 = w2 * x0 - w0 * x2
    y2_ = w0 * x1 - w1 * x0
    r = np.empty((3, m), dtype=w.dtype)
    for i, (vi, xi, yi) in enumerate(((v0, x0, y0), (v1, x1, y1), (v2, x2, y2_))):
        xi *= cb
        yi *= sc3
        xi += yi
        np.add(vi, xi, out=r[i])
    np.copyto(rho, r.T)


def exp(w: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(Q (N, 3, 3), ρ (N, 3)) = exp(ω + ε v) for flat ω, v (N, 3) of one dtype."""
    n = w.shape[0]
    Q = np.empty((n, 3, 3), dtype=w.dtype)
    rho = np.empty((n, 3), dtype=w.dtype)
    if _fast(n, w, v):
        _backend.numba_kernels().exp(w, v, Q, rho)
    else:
        _run(n, _exp_block, w, v, Q, rho)
    return Q, rho


# -------------------------------------------------------------------- log
def _log_rotation_block(Q: np.ndarray, omega: np.ndarray, alpha: np.ndarray, s: np.ndarray,
                        c: np.ndarray) -> tuple[np.ndarray, ...]:
    """ω, α, and the (s, c) = (‖vect Q‖, ½(tr Q − 1)) the angle was taken from.

    Returns the rows ω (3, m) (a contiguous copy of what is written to omega).
    """
    m = Q.shape[0]
    q = np.ascontiguousarray(Q.reshape(m, 9).T)  # (9, m): contiguous rows
    q00, q01, q02, q10, q11, q12, q20, q21, q22 = q
    np.add(q00, q11, out=c)
    c += q22
    c -= 1.0
    c *= 0.5
    np.clip(c, -1.0, 1.0, out=c)
    x0 = q21 - q12
    x0 *= 0.5
    x1 = q02 - q20
    x1 *= 0.5
    x2 = q10 - q01
    x2 *= 0.5
    t = x0 * x0
    t += x1 * x1
    t += x2 * x2
    np.sqrt(t, out=s)
    np.arctan2(s, c, out=alpha)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.divide(alpha, s, out=t)
    zero = np.flatnonzero(s == 0)
    if zero.size:
        ratio[zero[~np.isnan(alpha[zero])]] = 1.0  # α = 0: ω = 0; NaN input stays NaN
    x0 *= ratio
    x1 *= ratio
    x2 *= ratio
    near = np.flatnonzero(c < K.NEAR_PI_COS)
    if near.size:
        qn = q[:, near]
        with np.errstate(invalid="ignore", divide="ignore"):
            o0, o1, o2 = K.near_pi_omega(qn[0], qn[1], qn[2], qn[3], qn[4], qn[5], qn[6],
                                         qn[7], qn[8], c[near], alpha[near], x0[near], x1[near],
                                         x2[near], s[near] > K.PI_NOISE, _pick_numpy)
        x0[near] = o0
        x1[near] = o1
        x2[near] = o2
    w = np.stack((x0, x1, x2))
    np.copyto(omega, w.T)
    return tuple(w)


def _pick_numpy(k0: np.ndarray, a: Any, k1: np.ndarray, b: Any, c: Any) -> Any:
    """Per element: a where k0, else b where k1, else c."""
    return np.where(k0, a, np.where(k1, b, c))


def log_rotation_flat(Q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(ω (N, 3), α (N,), s, c) of flat rotations Q (N, 3, 3) (numpy path, chunked)."""
    n = Q.shape[0]
    omega = np.empty((n, 3), dtype=Q.dtype)
    alpha = np.empty(n, dtype=Q.dtype)
    s = np.empty(n, dtype=Q.dtype)
    c = np.empty(n, dtype=Q.dtype)
    _run(n, _log_rotation_block, Q, omega, alpha, s, c)
    return omega, alpha, s, c


def _log_block(Q: np.ndarray, rho: np.ndarray, omega: np.ndarray, v: np.ndarray,
               alpha: np.ndarray) -> None:
    n = Q.shape[0]
    s = np.empty(n, dtype=Q.dtype)
    c = np.empty(n, dtype=Q.dtype)
    w0, w1, w2 = _log_rotation_block(Q, omega, alpha, s, c)
    _, cancel = _small_thresholds(Q.dtype)
    with np.errstate(invalid="ignore", divide="ignore"):
        r = np.sqrt(s * s + c * c)
        hch = np.where(c > 0, K.log_half_cot_pos(alpha, s, c, r),
                       K.log_half_cot_neg(alpha, s, c, r))
        k = K.log_coeff_from_half_cot(alpha, hch)
    lo = np.flatnonzero(~(alpha >= cancel))
    if lo.size:
        a = alpha[lo]
        k[lo] = np.where(np.isnan(a), a, K.log_coeff_series(a * a))
    # v = ρ − ½ ω × ρ + k ω × (ω × ρ)
    r0, r1, r2 = np.ascontiguousarray(rho.T)
    x0 = w1 * r2 - w2 * r1
    x1 = w2 * r0 - w0 * r2
    x2 = w0 * r1 - w1 * r0
    y0 = w1 * x2 - w2 * x1
    y1 = w2 * x0 - w0 * x2
    y2 = w0 * x1 - w1 * x0
    out = np.empty((3, n), dtype=Q.dtype)
    for i, (ri, xi, yi) in enumerate(((r0, x0, y0), (r1, x1, y1), (r2, x2, y2))):
        xi *= -0.5
        yi *= k
        xi += yi
        np.add(ri, xi, out=out[i])
    np.copyto(v, out.T)


def log(Q: np.ndarray, rho: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(ω, v, α) = log of flat displacements Q (N, 3, 3), ρ (N, 3) of one dtype."""
    n = Q.shape[0]
    omega = np.empty((n, 3), dtype=Q.dtype)
    v = np.empty((n, 3), dtype=Q.dtype)
    alpha = np.empty(n, dtype=Q.dtype)
    if _fast(n, Q, rho):
        _backend.numba_kernels().log(Q, rho, omega, v, alpha)
    else:
        _run(n, _log_block, Q, rho, omega, v, alpha)
    return omega, v, alpha


# ------------------------------------------------------ compose, apply, inv
def _compose_block(QA: np.ndarray, rA: np.ndarray, QB: np.ndarray, rB: np.ndarray,
                   Q: np.ndarray, rho: np.ndarray) -> None:
    np.matmul(QA, QB, out=Q)
    for i in range(3):
        t = QA[:, i, 0] * rB[:, 0]
        t += QA[:, i, 1] * rB[:, 1]
        t += QA[:, i, 2] * rB[:, 2]
        np.add(rA[:, i], t, out=rho[:, i])


def compose(QA: np.ndarray, rA: np.ndarray, QB: np.ndarray,
            rB: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(Q_A Q_B, ρ_A + Q_A ρ_B) of flat displacements of one length and dtype."""
    n = QA.shape[0]
    Q = np.empty((n, 3, 3), dtype=QA.dtype)
    rho = np.empty((n, 3), dtype=QA.dtype)
    if _fast(n, QA, rA, QB, rB):
        _backend.numba_kernels().compose(QA, rA, QB, rB, Q, rho)
    else:
        _run(n, _compose_block, QA, rA, QB, rB, Q, rho)
    return Q, rho


def _apply_block(Q: np.ndarray, rho: np.ndarray, p: np.ndarray, out: np.ndarray) -> None:
    p0, p1, p2 = p[:, 0], p[:, 1], p[:, 2]
    for i in range(3):
        o = out[:, i]
        np.multiply(Q[:, i, 0], p0, out=o)
        o += Q[:, i, 1] * p1
        o += Q[:, i, 2] * p2
        o += rho[:, i]


def apply(Q: np.ndarray, rho: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Q p + ρ for flat Q (N, 3, 3), ρ (N, 3) and points p (N, 3) of one dtype."""
    n = Q.shape[0]
    out = np.empty((n, 3), dtype=Q.dtype)
    if _fast(n, Q, rho, p):
        _backend.numba_kernels().apply(Q, rho, p, out)
    else:
        _run(n, _apply_block, Q, rho, p, out)
    return out


def _inverse_block(Q: np.ndarray, rho: np.ndarray, Qt: np.ndarray, r: np.ndarray) -> None:
    Qt[...] = np.swapaxes(Q, -1, -2)
    for i in range(3):
        t = Q[:, 0, i] * rho[:, 0]
        t += Q[:, 1, i] * rho[:, 1]
        t += Q[:, 2, i] * rho[:, 2]
        np.negative(t, out=r[:, i])


def inverse(Q: np.ndarray, rho: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(Qᵀ, −Qᵀ ρ) of flat displacements."""
    n = Q.shape[0]
    Qt = np.empty((n, 3, 3), dtype=Q.dtype)
    r = np.empty((n, 3), dtype=Q.dtype)
    if _fast(n, Q, rho):
        _backend.numba_kernels().inverse(Q, rho, Qt, r)
    else:
        _run(n, _inverse_block, Q, rho, Qt, r)
    return Qt, r
