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
_jit_inline: Any = numba.njit(cache=True, error_model="numpy", nogil=True, inline="always")
_near_pi_omega: Any = _numba.compiled("near_pi_omega")  # _kernels' formula, compiled once
_NEAR_PI_COS = K.NEAR_PI_COS
_PI_NOISE = K.PI_NOISE


_CK = _numba.compile_functions(CK, (
    "joint_sc", "joint_rotation", "row_times", "mat_vec", "forward_one", "joint_column",
    "columns_one"))
_forward: Any = _CK["forward_one"]
_columns: Any = _CK["columns_one"]
_joint_sc: Any = _CK["joint_sc"]
_joint_rotation: Any = _CK["joint_rotation"]
_row_times: Any = _CK["row_times"]
_mat_vec: Any = _CK["mat_vec"]
_joint_column: Any = _CK["joint_column"]

#: Configurations per block of the batch kernels: the block's work rows (~25 kB with the
#: Jacobian's joint axes and origins of a 7-joint arm) stay in the L1/L2 caches, and every
#: step of forward_one becomes a loop over the block that the compiler vectorises.
_L = 64
#: Below this many configurations the batch kernels run forward_one per configuration (the
#: blocks' vector loops cost more to set up than one configuration's arithmetic).
_FEW = 8


@_jit
def _forward_block(q: Any, i0: int, nb: int, P: Any, Xp: Any, Xa: Any, rev: Any, src: Any,
                   mult: Any, off: Any, a: Any, pp: Any, s: Any, c1: Any, th: Any, w: Any,
                   W: Any, PJ: Any) -> None:
    """forward_one for the configurations i0 … i0 + nb − 1 at once, batch last: the running
    rotation a (9, L) and origin pp (3, L); W, PJ (m, 3, L) written when W has m rows."""
    m = P.shape[0]
    want = W.shape[0] == m
    for k in range(nb):
        a[0, k], a[1, k], a[2, k] = 1.0, 0.0, 0.0
        a[3, k], a[4, k], a[5, k] = 0.0, 1.0, 0.0
        a[6, k], a[7, k], a[8, k] = 0.0, 0.0, 1.0
        pp[0, k], pp[1, k], pp[2, k] = 0.0, 0.0, 0.0
    for j in range(m):
        x0, x1, x2 = Xp[j, 0], Xp[j, 1], Xp[j, 2]
        for k in range(nb):
            d0, d1, d2 = _mat_vec(a[0, k], a[1, k], a[2, k], a[3, k], a[4, k], a[5, k],
                                  a[6, k], a[7, k], a[8, k], x0, x1, x2)
            pp[0, k] += d0
            pp[1, k] += d1
            pp[2, k] += d2
        mj, oj, sj = mult[j], off[j], src[j]
        for k in range(nb):
            th[k] = mj * q[i0 + k, sj] + oj
        if want or not rev[j]:
            e0, e1, e2 = Xa[j, 0], Xa[j, 1], Xa[j, 2]
            for k in range(nb):
                w[0, k], w[1, k], w[2, k] = _mat_vec(a[0, k], a[1, k], a[2, k], a[3, k],
                                                     a[4, k], a[5, k], a[6, k], a[7, k],
                                                     a[8, k], e0, e1, e2)
        if rev[j]:
            for k in range(nb):
                s[k], c1[k] = _joint_sc(th[k])
        else:
            for k in range(nb):
                s[k] = 0.0
                c1[k] = 0.0
                pp[0, k] += th[k] * w[0, k]
                pp[1, k] += th[k] * w[1, k]
                pp[2, k] += th[k] * w[2, k]
        Pj = P[j]  # as a tuple: the compiler keeps the constants in registers over the loop
        Pt = (Pj[0], Pj[1], Pj[2], Pj[3], Pj[4], Pj[5], Pj[6], Pj[7], Pj[8], Pj[9], Pj[10],
              Pj[11], Pj[12], Pj[13], Pj[14], Pj[15], Pj[16], Pj[17], Pj[18], Pj[19], Pj[20],
              Pj[21], Pj[22], Pj[23], Pj[24], Pj[25], Pj[26])
        for k in range(nb):
            m00, m01, m02, m10, m11, m12, m20, m21, m22 = _joint_rotation(s[k], c1[k], Pt)
            a[0, k], a[1, k], a[2, k] = _row_times(a[0, k], a[1, k], a[2, k], m00, m01, m02,
                                                   m10, m11, m12, m20, m21, m22)
            a[3, k], a[4, k], a[5, k] = _row_times(a[3, k], a[4, k], a[5, k], m00, m01, m02,
                                                   m10, m11, m12, m20, m21, m22)
            a[6, k], a[7, k], a[8, k] = _row_times(a[6, k], a[7, k], a[8, k], m00, m01, m02,
                                                   m10, m11, m12, m20, m21, m22)
        if want:
            for c in range(3):
                for k in range(nb):
                    W[j, c, k] = w[c, k]
                    PJ[j, c, k] = pp[c, k]


@_jit
def _tip_block(i0: int, nb: int, a: Any, pp: Any, tipQ: Any, tipp: Any, Q: Any,
               p: Any) -> None:
    """Q[i0 + k], p[i0 + k] of the tip from the block's last frame, as forward_one ends."""
    x0, x1, x2 = tipp[0], tipp[1], tipp[2]
    t00, t01, t02 = tipQ[0, 0], tipQ[0, 1], tipQ[0, 2]
    t10, t11, t12 = tipQ[1, 0], tipQ[1, 1], tipQ[1, 2]
    t20, t21, t22 = tipQ[2, 0], tipQ[2, 1], tipQ[2, 2]
    for k in range(nb):
        i = i0 + k
        d0, d1, d2 = _mat_vec(a[0, k], a[1, k], a[2, k], a[3, k], a[4, k], a[5, k], a[6, k],
                              a[7, k], a[8, k], x0, x1, x2)
        p[i, 0] = pp[0, k] + d0
        p[i, 1] = pp[1, k] + d1
        p[i, 2] = pp[2, k] + d2
        Q[i, 0, 0], Q[i, 0, 1], Q[i, 0, 2] = _row_times(a[0, k], a[1, k], a[2, k], t00, t01,
                                                        t02, t10, t11, t12, t20, t21, t22)
        Q[i, 1, 0], Q[i, 1, 1], Q[i, 1, 2] = _row_times(a[3, k], a[4, k], a[5, k], t00, t01,
                                                        t02, t10, t11, t12, t20, t21, t22)
        Q[i, 2, 0], Q[i, 2, 1], Q[i, 2, 2] = _row_times(a[6, k], a[7, k], a[8, k], t00, t01,
                                                        t02, t10, t11, t12, t20, t21, t22)


@_jit_inline
def _unpack(F: Any, I: Any, T: Any) -> tuple[Any, ...]:
    """The chain's constants (P, Xp, Xa, rev, src, mult, off, tipQ, tipp) from the packed
    arrays of :func:`_args` (views: nothing is copied)."""
    return (F[:, 0:27], F[:, 27:30], F[:, 30:33], I[1], I[0], F[:, 33], F[:, 34], T[0:3],
            T[3])


@_jit
def _fk_batch(q: Any, F: Any, I: Any, T: Any, Q: Any, p: Any) -> None:
    P, Xp, Xa, rev, src, mult, off, tipQ, tipp = _unpack(F, I, T)
    if q.shape[0] < _FEW:  # forward_one itself: no block set-up for a few configurations
        W0 = np.empty((0, 3))
        for i in range(q.shape[0]):
            _forward(q[i], P, Xp, Xa, rev, src, mult, off, tipQ, tipp, Q[i], p[i], W0, W0)
        return
    a = np.empty((9, _L))
    pp = np.empty((3, _L))
    s = np.empty(_L)
    c1 = np.empty(_L)
    th = np.empty(_L)
    w = np.empty((3, _L))
    W = np.empty((0, 3, _L))
    for i0 in range(0, q.shape[0], _L):
        nb = min(_L, q.shape[0] - i0)
        _forward_block(q, i0, nb, P, Xp, Xa, rev, src, mult, off, a, pp, s, c1, th, w, W, W)
        _tip_block(i0, nb, a, pp, tipQ, tipp, Q, p)


@_jit
def _jac_batch(q: Any, F: Any, I: Any, T: Any, frame: int, Jw: Any, Jv: Any) -> None:
    P, Xp, Xa, rev, src, mult, off, tipQ, tipp = _unpack(F, I, T)
    m = P.shape[0]
    n = Jw.shape[1]
    if q.shape[0] < _FEW:
        W1 = np.empty((m, 3))
        PJ1 = np.empty((m, 3))
        Q1 = np.empty((3, 3))
        p1 = np.empty(3)
        for i in range(q.shape[0]):
            _forward(q[i], P, Xp, Xa, rev, src, mult, off, tipQ, tipp, Q1, p1, W1, PJ1)
            _columns(W1, PJ1, rev, src, mult, Q1, p1, frame, Jw[i], Jv[i])
        return
    a = np.empty((9, _L))
    pp = np.empty((3, _L))
    s = np.empty(_L)
    c1 = np.empty(_L)
    th = np.empty(_L)
    w = np.empty((3, _L))
    W = np.empty((m, 3, _L))
    PJ = np.empty((m, 3, _L))
    Qb = np.empty((_L, 3, 3))
    pb = np.empty((_L, 3))
    for i0 in range(0, q.shape[0], _L):
        nb = min(_L, q.shape[0] - i0)
        _forward_block(q, i0, nb, P, Xp, Xa, rev, src, mult, off, a, pp, s, c1, th, w, W, PJ)
        _tip_block(0, nb, a, pp, tipQ, tipp, Qb, pb)
        for k in range(nb):  # columns_one, joint after joint
            for i in range(n):
                for c in range(3):
                    Jw[i0 + k, i, c] = 0.0
                    Jv[i0 + k, i, c] = 0.0
        for j in range(m):
            kk, f, rj = src[j], mult[j], rev[j]
            for k in range(nb):
                w0, w1, w2, v0, v1, v2 = _joint_column(
                    W[j, 0, k], W[j, 1, k], W[j, 2, k], PJ[j, 0, k], PJ[j, 1, k], PJ[j, 2, k],
                    pb[k, 0], pb[k, 1], pb[k, 2], rj, frame, Qb[k, 0, 0], Qb[k, 0, 1],
                    Qb[k, 0, 2], Qb[k, 1, 0], Qb[k, 1, 1], Qb[k, 1, 2], Qb[k, 2, 0],
                    Qb[k, 2, 1], Qb[k, 2, 2])
                i = i0 + k
                Jw[i, kk, 0] += f * w0
                Jw[i, kk, 1] += f * w1
                Jw[i, kk, 2] += f * w2
                Jv[i, kk, 0] += f * v0
                Jv[i, kk, 1] += f * v1
                Jv[i, kk, 2] += f * v2


def _args(chain: Any) -> tuple[Any, ...]:
    """The chain's constants packed in three arrays (F (m, 35): the rows P, the offsets Xp,
    the axes Xa, the mimic multipliers and offsets; I (2, m): the joint variable of each
    joint and whether it turns; T (4, 3): the tip's rotation and origin), so that a call
    of a kernel unboxes few arguments (each costs ~0.1 µs of a single configuration)."""
    a = chain._cache.get("numba")
    if a is None:
        m = len(chain._P)
        F = np.concatenate([chain._P.reshape(m, 27), chain._Xp, chain._Xa,
                            chain._mult[:, None], chain._off[:, None]], axis=1)
        I = np.stack([chain._src, chain._rev]).astype(np.int64)
        T = np.concatenate([chain._tipQ, chain._tipp[None]], axis=0)
        a = tuple(np.ascontiguousarray(x) for x in (F, I, T))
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
    outputs, the chain's packed arrays of :func:`_args`), so after the first call (which
    compiles or loads the cache) the dispatcher's type resolution is skipped: ~1 µs of a
    single call.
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
def _residual(q: Any, P: Any, Xp: Any, Xa: Any, rev: Any, src: Any, mult: Any,
              off: Any, tipQ: Any, tipp: Any, Qt: Any, pt: Any, Q: Any, p: Any, W: Any,
              PJ: Any, Jw: Any, Jv: Any, r: Any) -> None:
    """r (6,) = (log(Q* Qᵀ), p* − p) and the hybrid Jacobian columns at q."""
    _forward(q, P, Xp, Xa, rev, src, mult, off, tipQ, tipp, Q, p, W, PJ)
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
def _errors(r: Any, sw: Any) -> tuple[float, float, float]:
    """(½ rᵀW r, squared position error, squared rotation error) of the unmasked rows."""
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
    return 0.5 * cost, pos, rot


@_jit
def _ik_batch(Qt: Any, pt: Any, starts: Any, lo: Any, hi: Any, sw: Any, tol: Any,
              max_iter: int, stall_max: int, polish: int, gain: float, lam_min: float,
              bad: Any, F: Any, I: Any, T: Any, q_out: Any, it_out: Any,
              att_out: Any) -> None:
    P, Xp, Xa, rev, src, mult, off, tipQ, tipp = _unpack(F, I, T)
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
                _residual(q, P, Xp, Xa, rev, src, mult, off, tipQ, tipp, Qt[b], pt[b], Q,
                          p, W, PJ, Jw, Jv, r)
                cost, pos, rot = _errors(r, sw)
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
                    # polish (kinematics.ik.POLISH_STEPS): steps at the least damping from
                    # the solution, kept while the error falls and the tolerances hold
                    for _k in range(polish):
                        _lm_step(Jw, Jv, r, sw, lam_min * cost + 1e-12, none, dq, A, g)
                        any_held = False
                        for i in range(n):
                            held[i] = (q[i] <= lo[i] and dq[i] < 0) or (q[i] >= hi[i]
                                                                       and dq[i] > 0)
                            any_held = any_held or held[i]
                        if any_held:
                            _lm_step(Jw, Jv, r, sw, lam_min * cost + 1e-12, held, dq, A, g)
                        for i in range(n):
                            pq[i] = min(max(q[i] + dq[i], lo[i]), hi[i])
                        _residual(pq, P, Xp, Xa, rev, src, mult, off, tipQ, tipp, Qt[b],
                                  pt[b], Q, p, W, PJ, Jw, Jv, r)
                        it_total += 1
                        c2, pos, rot = _errors(r, sw)
                        if not (c2 < cost and math.sqrt(pos) <= tol[3]
                                and math.sqrt(rot) <= tol[0]):
                            break
                        for i in range(n):
                            q[i] = pq[i]
                            q_out[b, i] = q[i]
                        fast = c2 < gain * cost
                        cost = c2
                        if not fast:
                            break
                    break
                worse = cost > prev_cost
                if worse:
                    lam *= 4.0
                    for i in range(n):
                        q[i] = pq[i]
                    cost = prev_cost
                else:
                    lam = max(lam * 0.5, lam_min)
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
       wmask: np.ndarray, tol6: np.ndarray, max_iterations: int, stall: int, polish: int,
       gain: float, lam_min: float,
       bad: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(q (B, n), iterations (B,), attempts (B,)) of the batched LM (see kinematics.ik)."""
    _, B, n = starts.shape
    q = np.empty((B, n))
    it = np.zeros(B, dtype=np.int64)
    att = np.zeros(B, dtype=np.int64)
    _ik_batch(Qt, pt, np.ascontiguousarray(starts), np.ascontiguousarray(lim[:, 0]),
              np.ascontiguousarray(lim[:, 1]), np.sqrt(wmask), tol6, int(max_iterations),
              int(stall), int(polish), float(gain), float(lam_min), bad, *_args(chain), q, it,
              att)
    return q, it, att
