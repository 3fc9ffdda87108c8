"""Batched kernels on rotation matrices and quaternions (plain ndarrays).

The rotation logarithm here is the one place where the singular cases of
eq. 30 are handled: see :func:`log_rotation`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from . import _backend
from . import _kernels as K

__all__ = [
    "exp_rotation",
    "exp_rotation_flat",
    "log_rotation",
    "log_rotation_flat",
    "matrix_from_quat",
    "nearest_rotation",
    "quat_from_matrix",
    "quat_mul",
]


def _chunks(n: int) -> range:
    return range(0, n, _backend.CHUNK)


def run_chunked(n: int, fn: Callable[..., Any], *arrays: np.ndarray) -> None:
    """fn(*(a[s:e] for a in arrays)) over the chunks of n elements (:data:`_backend.CHUNK`)."""
    if n <= _backend.CHUNK:
        fn(*arrays)
        return
    for s in _chunks(n):
        e = min(n, s + _backend.CHUNK)
        fn(*(a[s:e] for a in arrays))


def small_thresholds(dtype: np.dtype[Any]) -> tuple[float, float]:
    """The series thresholds (SMALL, SMALL_CANCEL) for a dtype (float32: a wider cancel range)."""
    return K.SMALL, (K.SMALL_CANCEL_F32 if dtype == np.float32 else K.SMALL_CANCEL)


def exp_factors_rows(w0: np.ndarray, w1: np.ndarray, w2: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(α², sinc α, cosc α, cos α, sinc3 α) of rows ω (numpy form of K.exp_pose_factors)."""
    a2 = w0 * w0
    a2 += w1 * w1
    a2 += w2 * w2
    alpha = np.sqrt(a2)
    small, cancel = small_thresholds(a2.dtype)
    with np.errstate(invalid="ignore", divide="ignore"):
        sa, cb, ca, sc3 = K.exp_factors(alpha, *K.half_angle(np.tan(0.25 * alpha)))
    lo = np.flatnonzero(alpha < cancel)
    if lo.size:
        y2 = a2[lo]
        sc3[lo] = K.sinc3_series(y2)
        lo2 = lo[alpha[lo] < small]
        if lo2.size:
            y2 = a2[lo2]
            sa[lo2] = K.sinc_series(y2)
            cb[lo2] = K.cosc_series(y2)
    return a2, sa, cb, ca, sc3


def _exp_rotation_block(w: np.ndarray, Q: np.ndarray) -> None:
    w0, w1, w2 = np.ascontiguousarray(w.T)
    _, sa, cb, ca, _ = exp_factors_rows(w0, w1, w2)
    np.copyto(Q.reshape(-1, 9), np.stack(K.rodrigues_entries(sa, cb, ca, w0, w1, w2)).T)


def exp_rotation_flat(w: np.ndarray) -> np.ndarray:
    """Q (N, 3, 3) = exp(ω̃) of flat rotation vectors ω (N, 3) (numpy path, chunked)."""
    Q = np.empty((w.shape[0], 3, 3), dtype=w.dtype)
    run_chunked(w.shape[0], _exp_rotation_block, w, Q)
    return Q


def exp_rotation(omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rodrigues: Q = cos α I + sinc(α) ω̃ + cosc(α) ω ωᵀ, α = ‖ω‖.

    Returns ``(Q, alpha)`` with Q of shape (..., 3, 3) and alpha of shape (...).
    The rotation part of :func:`dualkin._se3.exp` (one formula for both:
    :func:`dualkin._kernels.rodrigues_entries`).
    """
    shape = omega.shape[:-1]
    w = omega.reshape(-1, 3)
    Q = exp_rotation_flat(w)
    alpha = np.sqrt(w[:, 0] * w[:, 0] + w[:, 1] * w[:, 1] + w[:, 2] * w[:, 2])
    return Q.reshape(shape + (3, 3)), alpha.reshape(shape)


#: Below this sin α (≈ 4 ulp of the entries of Q), vect Q is rounding noise:
#: the rotation is π within rounding and the sign rule of log_rotation applies.
_PI_NOISE = K.PI_NOISE


def log_rotation_block(Q: np.ndarray, omega: np.ndarray, alpha: np.ndarray, s: np.ndarray,
                       c: np.ndarray) -> tuple[np.ndarray, ...]:
    """ω, α, and the (s, c) = (‖vect Q‖, ½(tr Q − 1)) the angle was taken from.

    The numpy form of :func:`dualkin._kernels.so3_log_entries` (same steps, whole
    arrays; the near-π branch only on the poses that need it).  Returns the rows
    ω (3, m) (a contiguous copy of what is written to omega).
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
                                         x2[near], s[near] > K.PI_NOISE)
        x0[near] = o0
        x1[near] = o1
        x2[near] = o2
    w = np.stack((x0, x1, x2))
    np.copyto(omega, w.T)
    return tuple(w)


def log_rotation_flat(Q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(ω (N, 3), α (N,), s, c) of flat rotations Q (N, 3, 3) (numpy path, chunked)."""
    n = Q.shape[0]
    omega = np.empty((n, 3), dtype=Q.dtype)
    alpha = np.empty(n, dtype=Q.dtype)
    s = np.empty(n, dtype=Q.dtype)
    c = np.empty(n, dtype=Q.dtype)
    run_chunked(n, log_rotation_block, Q, omega, alpha, s, c)
    return omega, alpha, s, c


def log_rotation(Q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The rotation vector of Q ∈ SO(3), robust on all of [0, π].

    Returns ``(u, alpha, omega)``: unit axis u (shape (..., 3), NaN where
    α = 0), angle α ∈ [0, π] (shape (...)) and ω = α u (zero where α = 0).

    Method.  α = atan2(‖vect Q‖, ½(trace Q − 1)), accurate on the whole range
    (never acos).  Where cos α ≥ ``NEAR_PI_COS`` (−0.9, i.e. α ≲ 154°),
    ω = vect Q · α/sin α, well conditioned (sin α ≥ 0.43).  Nearer π,
    vect Q = sin α u loses the axis, so u is taken from the symmetric part,
    ½(Q + Qᵀ) − cos α I = (1 − cos α) u uᵀ, through its largest diagonal pivot,
    and its sign from vect Q (u · vect Q ≥ 0); this branch runs only on those
    poses (:func:`dualkin._kernels.near_pi_omega`).

    Sign rule at π: where ‖vect Q‖ is at rounding level (≤ 4 eps, so α is π
    within rounding and vect Q carries no sign), u is the one of ±u whose
    component of largest magnitude is positive (the first such on ties).  This
    is deterministic and is the rule of ``Displacement.log`` and
    ``Displacement.screw`` everywhere.
    """
    batch = Q.shape[:-2]
    omega, alpha, _, _ = log_rotation_flat(Q.reshape(-1, 3, 3))
    with np.errstate(invalid="ignore", divide="ignore"):
        u = omega / alpha[..., None]
    return u.reshape(batch + (3,)), alpha.reshape(batch), omega.reshape(batch + (3,))


def quat_mul(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product of scalar-first quaternions, shape (..., 4)."""
    pw, pv = p[..., 0], p[..., 1:]
    qw, qv = q[..., 0], q[..., 1:]
    w = pw * qw - K.dot(pv, qv)
    v = pw[..., None] * qv + qw[..., None] * pv + K.cross(pv, qv)
    return np.concatenate([w[..., None], v], axis=-1)


def quat_from_matrix(Q: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z), w ≥ 0, of a rotation matrix (Shepperd's method).

    Of the four algebraically equal formulas, the one with the largest
    pivot (1 + trace, or 1 + 2 Q_ii − trace) is used in each batch element.
    """
    q00, q11, q22 = Q[..., 0, 0], Q[..., 1, 1], Q[..., 2, 2]
    tr = q00 + q11 + q22
    d21 = Q[..., 2, 1] - Q[..., 1, 2]
    d02 = Q[..., 0, 2] - Q[..., 2, 0]
    d10 = Q[..., 1, 0] - Q[..., 0, 1]
    s01 = Q[..., 0, 1] + Q[..., 1, 0]
    s02 = Q[..., 0, 2] + Q[..., 2, 0]
    s12 = Q[..., 1, 2] + Q[..., 2, 1]
    cands = np.stack(
        [
            np.stack([1.0 + tr, d21, d02, d10], axis=-1),
            np.stack([d21, 1.0 + 2 * q00 - tr, s01, s02], axis=-1),
            np.stack([d02, s01, 1.0 + 2 * q11 - tr, s12], axis=-1),
            np.stack([d10, s02, s12, 1.0 + 2 * q22 - tr], axis=-1),
        ],
        axis=-2,
    )
    choice = np.argmax(np.stack([tr, q00, q11, q22], axis=-1), axis=-1)
    q = np.take_along_axis(cands, choice[..., None, None], axis=-2)[..., 0, :]
    q = q / np.sqrt(K.dot4(q, q))[..., None]
    return np.where(q[..., :1] < 0, -q, q)


def matrix_from_quat(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a unit quaternion (w, x, y, z), shape (..., 3, 3)."""
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    return np.stack(
        [
            np.stack([1 - 2 * (yy + zz), 2 * (xy - wz), 2 * (xz + wy)], axis=-1),
            np.stack([2 * (xy + wz), 1 - 2 * (xx + zz), 2 * (yz - wx)], axis=-1),
            np.stack([2 * (xz - wy), 2 * (yz + wx), 1 - 2 * (xx + yy)], axis=-1),
        ],
        axis=-2,
    )


#: Relative gap below which the nearest rotation of a matrix is not unique:
#: σ₂ + det(UVᵀ) σ₃ ≤ NEAREST_ROTATION_GAP · σ₁.
NEAREST_ROTATION_GAP = 1e-12


def nearest_rotation(M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The rotation nearest to each 3×3 matrix in the Frobenius norm (the polar factor).

    With M = U diag(σ) Vᵀ (σ₁ ≥ σ₂ ≥ σ₃ ≥ 0), the maximiser of trace(QᵀM) over
    SO(3) is Q = U diag(1, 1, d) Vᵀ with d = det(U Vᵀ) = ±1 (the reflection is
    moved to the smallest singular value).  It is unique iff σ₂ + d σ₃ > 0.

    Returns ``(Q, unique)``: Q of shape (..., 3, 3) (NaN where M has a
    non-finite entry) and a boolean array (...) that is False where
    σ₂ + d σ₃ ≤ 1e-12 σ₁ (rank ≤ 1, or det < 0 with σ₂ = σ₃: the nearest
    rotation is not determined).
    """
    finite = np.isfinite(M).all(axis=(-2, -1))
    if not np.all(finite):
        M = np.where(finite[..., None, None], M, np.eye(3, dtype=M.dtype))
    U, s, Vt = np.linalg.svd(M)
    d = np.where(np.linalg.det(np.matmul(U, Vt)) < 0, -1.0, 1.0).astype(M.dtype)
    unique = (s[..., 1] + d * s[..., 2] > NEAREST_ROTATION_GAP * s[..., 0]) | ~finite
    U = np.array(U)
    U[..., :, 2] *= d[..., None]
    Q = np.matmul(U, Vt)
    if not np.all(finite):
        Q = np.where(finite[..., None, None], Q, np.nan)
    return Q, np.asarray(unique)


def left_jacobian_inv(r: np.ndarray) -> np.ndarray:
    """Inverse left Jacobian of SO(3), I − ½ r̃ + c(α) r̃² with c the log series factor, (..., 3, 3).

    d log(exp(δ) M)/dδ at δ = 0 for log M = r: the real part of
    :func:`dualkin.kinematics.left_jacobian_inv` (the same factor,
    :func:`~dualkin._kernels.log_coeff`), for solvers that need only the rotation (the
    hand-eye loops).
    """
    a2 = np.einsum("...i,...i->...", r, r)
    S = K.skew(r)
    if np.all(a2 < K.SMALL_CANCEL ** 2):  # all on the series branch (small loop residuals)
        c = np.asarray(K.log_coeff_series(a2))[..., None, None]
    else:
        c = np.asarray(K.log_coeff(np.sqrt(a2)))[..., None, None]
    return np.eye(3) - 0.5 * S + c * (S @ S)
