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
branches).  Batches of fewer than :data:`dualkin._backend.SMALL_BATCH` poses (a
single pose) take the per-pose path: exp and log by the one-pose formulas of
:mod:`dualkin._kernels` on plain floats (the compiled kernels with the numba
backend), compose, apply and inv by a few whole-batch numpy calls (the same
operations, in the same order, as the chunked path).
"""

from __future__ import annotations

import numpy as np

from . import _backend, _so3
from . import _kernels as K

__all__ = ["apply", "compose", "exp", "inverse", "log"]


_run = _so3.run_chunked

#: The rotation logarithm of flat rotations lives in :mod:`dualkin._so3` (``_se3`` builds on
#: ``_so3``); this name stays for the callers that reach it through ``_se3``.
log_rotation_flat = _so3.log_rotation_flat


def _fast(n: int, *arrays: np.ndarray) -> bool:
    return _backend.use_numba(n) and all(a.dtype == np.float64 for a in arrays)


def _small(n: int, *arrays: np.ndarray) -> bool:
    """A batch for the per-pose path (float64, fewer than :data:`_backend.SMALL_BATCH` poses)."""
    return n < _backend.SMALL_BATCH and all(a.dtype == np.float64 for a in arrays)


# -------------------------------------------------------------------- exp
def _exp_block(w: np.ndarray, v: np.ndarray, Q: np.ndarray, rho: np.ndarray) -> None:
    w0, w1, w2 = np.ascontiguousarray(w.T)  # (3, m): every operation on contiguous rows
    v0, v1, v2 = np.ascontiguousarray(v.T)
    _, sa, cb, ca, sc3 = _so3.exp_factors_rows(w0, w1, w2)
    Qf = Q.reshape(-1, 9)
    for i, e in enumerate(K.rodrigues_entries(sa, cb, ca, w0, w1, w2)):
        Qf[:, i] = e
    # ρ = v + cosc α (ω × v) + sinc3 α (ω × (ω × v))
    for i, e in enumerate(K.series_cross_terms(cb, sc3, w0, w1, w2, v0, v1, v2)):
        rho[:, i] = e


def exp(w: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(Q (N, 3, 3), ρ (N, 3)) = exp(ω + ε v) for flat ω, v (N, 3) of one dtype."""
    n = w.shape[0]
    if _small(n, w, v) and not _backend.numba_on():  # the one-pose formula, plain floats
        try:
            e = np.array([K.se3_exp_entries(*a, *b) for a, b in zip(w.tolist(), v.tolist(),
                                                                     strict=True)]).reshape(n, 12)
        except ValueError:  # math.tan(±inf): the whole-array path gives NaN, as for batches
            pass
        else:
            return e[:, :9].reshape(n, 3, 3), e[:, 9:]
    Q = np.empty((n, 3, 3), dtype=w.dtype)
    rho = np.empty((n, 3), dtype=w.dtype)
    if _fast(n, w, v) or (_small(n, w, v) and _backend.numba_on()):
        _backend.numba_kernels().exp(w, v, Q, rho)
    else:
        _run(n, _exp_block, w, v, Q, rho)
    return Q, rho


# -------------------------------------------------------------------- log
def _log_block(Q: np.ndarray, rho: np.ndarray, omega: np.ndarray, v: np.ndarray,
               alpha: np.ndarray) -> None:
    n = Q.shape[0]
    s = np.empty(n, dtype=Q.dtype)
    c = np.empty(n, dtype=Q.dtype)
    w0, w1, w2 = _so3.log_rotation_block(Q, omega, alpha, s, c)
    _, cancel = _so3.small_thresholds(Q.dtype)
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
    np.copyto(v, np.stack(K.series_cross_terms(-0.5, k, w0, w1, w2, r0, r1, r2)).T)


def log(Q: np.ndarray, rho: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(ω, v, α) = log of flat displacements Q (N, 3, 3), ρ (N, 3) of one dtype."""
    n = Q.shape[0]
    if _small(n, Q, rho) and not _backend.numba_on():  # the one-pose formula, plain floats
        e = np.array([K.se3_log_entries(*q, *r) for q, r in zip(Q.reshape(n, 9).tolist(),
                                                                 rho.tolist(), strict=True)])
        e = e.reshape(n, 7)
        return e[:, :3], e[:, 3:6], e[:, 6]
    omega = np.empty((n, 3), dtype=Q.dtype)
    v = np.empty((n, 3), dtype=Q.dtype)
    alpha = np.empty(n, dtype=Q.dtype)
    if _fast(n, Q, rho) or _small(n, Q, rho):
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
    if n < _backend.SMALL_BATCH and not _backend.numba_on():  # a few numpy calls, not ~20
        return np.matmul(QA, QB), rA + K.matvec(QA, rB)
    Q = np.empty((n, 3, 3), dtype=QA.dtype)
    rho = np.empty((n, 3), dtype=QA.dtype)
    if _fast(n, QA, rA, QB, rB) or _small(n, QA, rA, QB, rB):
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
    if n < _backend.SMALL_BATCH and not _backend.numba_on():
        return K.matvec(Q, p) + rho
    out = np.empty((n, 3), dtype=Q.dtype)
    if _fast(n, Q, rho, p) or _small(n, Q, rho, p):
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
    if n < _backend.SMALL_BATCH and not _backend.numba_on():
        Qt = np.ascontiguousarray(np.swapaxes(Q, -1, -2))  # a fresh array, never a view
        return Qt, -K.matvec(Qt, rho)
    Qt = np.empty((n, 3, 3), dtype=Q.dtype)
    r = np.empty((n, 3), dtype=Q.dtype)
    if _fast(n, Q, rho) or _small(n, Q, rho):
        _backend.numba_kernels().inverse(Q, rho, Qt, r)
    else:
        _run(n, _inverse_block, Q, rho, Qt, r)
    return Qt, r
